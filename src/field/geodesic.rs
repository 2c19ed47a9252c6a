//! Approximate geodesic distances along edges (Dijkstra), used to place extrema.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::mesh::trimesh::{norm, sub};
use crate::mesh::{TriMesh, VertexId};

#[derive(PartialEq)]
struct Item(f64, u32);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on distance, ties by vertex id for determinism.
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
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
        let mut heap = BinaryHeap::with_capacity(self.len() / 8 + 16);
        for &s in sources {
            if s.idx() < d.len() {
                d[s.idx()] = 0.0;
                heap.push(Item(0.0, s.0));
            }
        }
        while let Some(Item(dv, v)) = heap.pop() {
            if dv > d[v as usize] {
                continue;
            }
            let (a, b) = (
                self.start[v as usize] as usize,
                self.start[v as usize + 1] as usize,
            );
            for k in a..b {
                let u = self.to[k] as usize;
                let nd = dv + self.len[k];
                if nd < d[u] {
                    d[u] = nd;
                    heap.push(Item(nd, u as u32));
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
    let n = mesh.vertex_count().max(1) as f64;
    let mut c = [0.0; 3];
    for p in mesh.positions() {
        for k in 0..3 {
            c[k] += p[k] / n;
        }
    }
    let far: Vec<f64> = mesh.positions().iter().map(|p| norm(sub(*p, c))).collect();
    let mut a = argmax(&far);
    let mut b = argmax(&graph.distances(&[a]));
    let mut len = 0.0;
    for _ in 0..2 {
        let d = graph.distances(&[b]);
        let c2 = argmax(&d);
        if d[c2.idx()] <= len * (1.0 + 1e-9) {
            break;
        }
        len = d[c2.idx()];
        a = b;
        b = c2;
    }
    (a, b)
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
