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

/// Edge-graph distances from a set of sources (multi-source Dijkstra).
pub fn edge_distances(mesh: &TriMesh, sources: &[VertexId]) -> Vec<f64> {
    let mut d = vec![f64::INFINITY; mesh.vertex_count()];
    let mut heap = BinaryHeap::new();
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
        let pv = mesh.position(VertexId(v));
        for u in mesh.neighbors(VertexId(v)) {
            let nd = dv + norm(sub(mesh.position(u), pv));
            if nd < d[u.idx()] {
                d[u.idx()] = nd;
                heap.push(Item(nd, u.0));
            }
        }
    }
    d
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
    let n = mesh.vertex_count().max(1) as f64;
    let mut c = [0.0; 3];
    for p in mesh.positions() {
        for k in 0..3 {
            c[k] += p[k] / n;
        }
    }
    let far: Vec<f64> = mesh.positions().iter().map(|p| norm(sub(*p, c))).collect();
    let mut a = argmax(&far);
    let mut b = argmax(&edge_distances(mesh, &[a]));
    let mut len = 0.0;
    for _ in 0..2 {
        let d = edge_distances(mesh, &[b]);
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
    let mut d = edge_distances(mesh, &[start]);
    while out.len() < k.min(mesh.vertex_count()) {
        let v = argmax(&d);
        if d[v.idx()] <= 0.0 {
            break;
        }
        out.push(v);
        let dv = edge_distances(mesh, &[v]);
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
