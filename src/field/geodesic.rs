//! Approximate geodesic distances along edges (Dijkstra), used to place extrema.

use crate::mesh::trimesh::{norm, sub};
use crate::mesh::{TriMesh, VertexId};

/// An indexed 4-ary min-heap of vertices with their tentative distances, with decrease-key:
/// every vertex enters once (a lazy binary heap pushed each improvement again and spent most
/// of its time popping stale entries). Dijkstra's distances do not depend on the order in
/// which equal keys pop, so any correct queue gives the same distances bit for bit.
struct DaryHeap {
    /// (distance, vertex) in heap order.
    heap: Vec<(f64, u32)>,
    /// Each vertex's place in `heap`; `NOT_IN` when it is not there.
    pos: Vec<u32>,
}

const NOT_IN: u32 = u32::MAX;

impl DaryHeap {
    fn new(n: usize) -> Self {
        Self {
            heap: Vec::with_capacity(n / 16 + 16),
            pos: vec![NOT_IN; n],
        }
    }

    #[inline]
    fn place(&mut self, i: usize, e: (f64, u32)) {
        self.heap[i] = e;
        self.pos[e.1 as usize] = i as u32;
    }

    /// Inserts `v` with distance `dv`, or lowers its distance to `dv`.
    #[inline]
    fn push_or_decrease(&mut self, v: u32, dv: f64) {
        let mut i = match self.pos[v as usize] {
            NOT_IN => {
                self.heap.push((dv, v));
                self.heap.len() - 1
            }
            i => i as usize,
        };
        while i > 0 {
            let p = (i - 1) / 4;
            let w = self.heap[p];
            if w.0 <= dv {
                break;
            }
            self.place(i, w);
            i = p;
        }
        self.place(i, (dv, v));
    }

    fn pop(&mut self) -> Option<(f64, u32)> {
        let top = *self.heap.first()?;
        self.pos[top.1 as usize] = NOT_IN;
        let last = self.heap.pop()?;
        let n = self.heap.len();
        if n == 0 {
            return Some(top);
        }
        let mut i = 0;
        loop {
            let c = 4 * i + 1;
            if c >= n {
                break;
            }
            let mut best = c;
            let mut db = self.heap[c].0;
            for k in c + 1..(c + 4).min(n) {
                let dk = self.heap[k].0;
                if dk < db {
                    best = k;
                    db = dk;
                }
            }
            if db >= last.0 {
                break;
            }
            let w = self.heap[best];
            self.place(i, w);
            i = best;
        }
        self.place(i, last);
        Some(top)
    }
}

/// The edge graph of a mesh in compressed rows (neighbours and edge lengths), built once for
/// many Dijkstra runs.
#[derive(Clone, Debug)]
pub struct EdgeGraph {
    start: Vec<u32>,
    to: Vec<u32>,
    len: Vec<f64>,
}

impl EdgeGraph {
    /// Builds the graph of `mesh`'s edges.
    pub fn new(mesh: &TriMesh) -> Self {
        let n = mesh.vertex_count();
        let mut start = Vec::with_capacity(n + 1);
        let mut to = Vec::with_capacity(mesh.halfedge_count() + n);
        let mut len = Vec::with_capacity(to.capacity());
        start.push(0);
        for v in mesh.vertices() {
            let pv = mesh.position(v);
            for u in mesh.neighbors(v) {
                to.push(u.0);
                len.push(norm(sub(mesh.position(u), pv)));
            }
            start.push(to.len() as u32);
        }
        Self { start, to, len }
    }

    /// Vertices.
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// Whether there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Distances from a set of sources (multi-source Dijkstra).
    pub fn distances(&self, sources: &[VertexId]) -> Vec<f64> {
        let mut d = vec![f64::INFINITY; self.len()];
        let mut heap = DaryHeap::new(self.len());
        for &s in sources {
            if s.idx() < d.len() {
                d[s.idx()] = 0.0;
                heap.push_or_decrease(s.0, 0.0);
            }
        }
        while let Some((dv, v)) = heap.pop() {
            let (a, b) = (
                self.start[v as usize] as usize,
                self.start[v as usize + 1] as usize,
            );
            for k in a..b {
                let u = self.to[k] as usize;
                let nd = dv + self.len[k];
                if nd < d[u] {
                    d[u] = nd;
                    heap.push_or_decrease(u as u32, nd);
                }
            }
        }
        d
    }
}

/// Edge-graph distances from a set of sources (multi-source Dijkstra).
pub fn edge_distances(mesh: &TriMesh, sources: &[VertexId]) -> Vec<f64> {
    EdgeGraph::new(mesh).distances(sources)
}

fn argmax(d: &[f64]) -> VertexId {
    let mut best = 0;
    for (i, &x) in d.iter().enumerate() {
        if x.is_finite() && x > d[best] {
            best = i;
        }
    }
    VertexId::new(best)
}

/// The two ends of the shape's longest extent: an approximate geodesic diameter by repeated
/// farthest-point sweeps (start at the vertex farthest from the centroid). Returns `(a, b)`
/// with `b` the farthest from `a`.
pub fn diameter_endpoints(mesh: &TriMesh) -> (VertexId, VertexId) {
    diameter_endpoints_in(mesh, &EdgeGraph::new(mesh))
}

/// [`diameter_endpoints`] on a prebuilt edge graph of `mesh`.
pub fn diameter_endpoints_in(mesh: &TriMesh, graph: &EdgeGraph) -> (VertexId, VertexId) {
    let d = diameter_sweeps(mesh, graph);
    (d.a, d.b)
}

/// The result of [`diameter_sweeps`]: the ends `a`, `b` and the distances from them that the
/// sweeps computed anyway.
#[derive(Clone, Debug)]
pub struct DiameterSweeps {
    /// One end.
    pub a: VertexId,
    /// The other end, farthest from `a`.
    pub b: VertexId,
    /// Edge-graph distances from `a`.
    pub from_a: Vec<f64>,
    /// Edge-graph distances from `b`, when the last sweep computed them.
    pub from_b: Option<Vec<f64>>,
}

/// [`diameter_endpoints_in`] keeping the distances from the ends (callers that need them, such
/// as farthest-point sampling from `a`, save one or two graph searches).
pub fn diameter_sweeps(mesh: &TriMesh, graph: &EdgeGraph) -> DiameterSweeps {
    let n = mesh.vertex_count().max(1) as f64;
    let mut c = [0.0; 3];
    for p in mesh.positions() {
        for k in 0..3 {
            c[k] += p[k] / n;
        }
    }
    let far: Vec<f64> = mesh.positions().iter().map(|p| norm(sub(*p, c))).collect();
    let mut a = argmax(&far);
    let mut from_a = graph.distances(&[a]);
    let mut b = argmax(&from_a);
    let mut from_b = None;
    let mut len = 0.0;
    for _ in 0..2 {
        let d = graph.distances(&[b]);
        let c2 = argmax(&d);
        if d[c2.idx()] <= len * (1.0 + 1e-9) {
            from_b = Some(d);
            break;
        }
        len = d[c2.idx()];
        a = b;
        from_a = d;
        b = c2;
    }
    DiameterSweeps {
        a,
        b,
        from_a,
        from_b,
    }
}

/// `k` vertices by farthest-point sampling (edge distances), starting at `start`.
pub fn farthest_point_sampling(mesh: &TriMesh, k: usize, start: VertexId) -> Vec<VertexId> {
    let mut out = vec![start];
    let graph = EdgeGraph::new(mesh);
    let mut d = graph.distances(&[start]);
    while out.len() < k.min(mesh.vertex_count()) {
        let v = argmax(&d);
        if d[v.idx()] <= 0.0 {
            break;
        }
        out.push(v);
        let dv = graph.distances(&[v]);
        for (a, b) in d.iter_mut().zip(dv) {
            *a = a.min(b);
        }
    }
    out
}

/// The vertex nearest to a 3D point (Euclidean).
pub fn nearest_vertex(mesh: &TriMesh, p: [f64; 3]) -> VertexId {
    let mut best = (f64::INFINITY, 0usize);
    for (i, q) in mesh.positions().iter().enumerate() {
        let d = norm(sub(*q, p));
        if d < best.0 {
            best = (d, i);
        }
    }
    VertexId::new(best.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    /// Plain O(n²) Dijkstra over the same graph: the reference the heap must reproduce.
    fn reference(g: &EdgeGraph, s: usize) -> Vec<f64> {
        let n = g.len();
        let mut d = vec![f64::INFINITY; n];
        let mut done = vec![false; n];
        d[s] = 0.0;
        for _ in 0..n {
            let Some(v) = (0..n)
                .filter(|&i| !done[i] && d[i].is_finite())
                .min_by(|&i, &j| d[i].total_cmp(&d[j]))
            else {
                break;
            };
            done[v] = true;
            for k in g.start[v] as usize..g.start[v + 1] as usize {
                let u = g.to[k] as usize;
                d[u] = d[u].min(d[v] + g.len[k]);
            }
        }
        d
    }

    #[test]
    fn heap_dijkstra_matches_the_quadratic_reference_bit_for_bit() {
        let (m, _) = TriMesh::from_soup(&shapes::torus(2.0, 0.7, 23, 11)).expect("torus");
        let g = EdgeGraph::new(&m);
        for s in [0, 7, 100, g.len() - 1] {
            let d = g.distances(&[VertexId::new(s)]);
            let r = reference(&g, s);
            assert!(d.iter().zip(&r).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
        // Several sources: the minimum over the single-source runs.
        let multi = g.distances(&[VertexId(3), VertexId(150)]);
        let (d3, d150) = (reference(&g, 3), reference(&g, 150));
        for i in 0..g.len() {
            assert_eq!(multi[i], d3[i].min(d150[i]));
        }
    }

    #[test]
    fn diameter_sweeps_hand_back_the_distances_from_their_ends() {
        let (m, _) = TriMesh::from_soup(&shapes::torus(2.0, 0.5, 30, 9)).expect("torus");
        let g = EdgeGraph::new(&m);
        let s = diameter_sweeps(&m, &g);
        assert_eq!((s.a, s.b), diameter_endpoints(&m));
        assert_eq!(s.from_a, g.distances(&[s.a]));
        if let Some(d) = &s.from_b {
            assert_eq!(d, &g.distances(&[s.b]));
        }
        assert_eq!(argmax(&s.from_a), s.b);
    }
}
