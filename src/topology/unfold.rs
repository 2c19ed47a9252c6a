//! Unfolding saddles of multiplicity `m > 1` into `m` simple saddles.
//!
//! Around a saddle `v` of multiplicity `m` the link alternates `m + 1` lower and `m + 1` upper
//! wedges. Take its smallest lower wedge `p_1 … p_k` (counter-clockwise) and split every edge
//! `v–p_j` close to `v`, giving the new vertex `w_j` the value `f(v) + (k − j + 1)·δ` (slightly
//! above `v`, decreasing along the wedge). The geometry does not change (the new vertices lie
//! on the old edges), only the function at the new vertices. Then `v` sees the wedge as upper,
//! so two upper wedges merge and its multiplicity drops by one; `w_1 … w_{k−1}` are regular
//! (links: lower, upper, lower, lower) and `w_k` is a simple saddle (lower, upper, lower,
//! upper). No other vertex changes kind: `p_j` still sees an upper neighbour where `v` was, and
//! the opposite corners see a lower one between two lower ones. Repeating `m − 1` times leaves
//! only simple saddles; `#max + #min − #saddles` is unchanged.

use crate::mesh::{EditError, TriMesh, VertexId};

/// Fraction of an edge from the saddle at which it is split.
pub const UNFOLD_T: f64 = 0.05;

fn above(f: &[f64], a: VertexId, b: VertexId) -> bool {
    (f[a.idx()], a.0) > (f[b.idx()], b.0)
}

/// Lower wedges of `v` as runs of ring vertices (counter-clockwise).
fn lower_wedges(mesh: &TriMesh, f: &[f64], v: VertexId) -> Vec<Vec<VertexId>> {
    let ring: Vec<VertexId> = mesh.neighbors(v).collect();
    let n = ring.len();
    let low: Vec<bool> = ring.iter().map(|&u| !above(f, u, v)).collect();
    let Some(start) = (0..n).find(|&i| low[i] && !low[(i + n - 1) % n]) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let j = (start + i) % n;
        if low[j] {
            let mut run = Vec::new();
            while i < n && low[(start + i) % n] {
                run.push(ring[(start + i) % n]);
                i += 1;
            }
            out.push(run);
        } else {
            i += 1;
        }
    }
    out
}

/// Unfolds every saddle of multiplicity above 1; `f` (one value per vertex) grows with the
/// new vertices. Returns how many vertices were added.
pub fn unfold_multi_saddles(mesh: &mut TriMesh, f: &mut Vec<f64>) -> Result<usize, EditError> {
    let n0 = mesh.vertex_count();
    let mut added = 0;
    for v in 0..n0 {
        let v = VertexId::new(v);
        // Bounded: each round lowers the multiplicity of v by one.
        for _ in 0..mesh.valence(v) {
            let wedges = lower_wedges(mesh, f, v);
            if wedges.len() <= 2 {
                break;
            }
            let Some(wedge) = wedges.iter().min_by_key(|w| w.len()).cloned() else {
                break;
            };
            // δ: a small fraction of the gap between f(v) and its lowest upper neighbour.
            let up_min = mesh
                .neighbors(v)
                .filter(|&u| above(f, u, v))
                .map(|u| f[u.idx()])
                .fold(f64::INFINITY, f64::min);
            let gap = up_min - f[v.idx()];
            let k = wedge.len();
            let delta = if gap.is_finite() && gap > 0.0 {
                gap / (4.0 * (k as f64 + 1.0))
            } else {
                f64::EPSILON * f[v.idx()].abs().max(1.0)
            };
            for (j, &p) in wedge.iter().enumerate() {
                let Some(h) = mesh.find_halfedge(v, p) else {
                    continue;
                };
                let w = mesh.split_edge(h, UNFOLD_T)?;
                let val = f[v.idx()] + (k - j) as f64 * delta;
                f.push(val);
                if let Some(a) = mesh.attribute_mut("f") {
                    a[w.idx()] = val;
                }
                added += 1;
            }
        }
    }
    Ok(added)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::SimpleFunction;
    use crate::mesh::shapes::icosphere;
    use crate::topology::critical::{count, critical_points};

    /// A monkey saddle at a valence-6 vertex of an icosphere.
    pub(crate) fn monkey() -> (TriMesh, Vec<f64>, VertexId) {
        let (m, _) = TriMesh::from_soup(&icosphere(2)).unwrap();
        let v = m.vertices().find(|&v| m.valence(v) == 6).unwrap();
        let n = m.position(v);
        let t1 = {
            let a = if n[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            let c = crate::mesh::trimesh::cross(n, a);
            crate::mesh::trimesh::scale(c, 1.0 / crate::mesh::trimesh::norm(c))
        };
        let t2 = crate::mesh::trimesh::cross(n, t1);
        let f: Vec<f64> = m
            .positions()
            .iter()
            .map(|p| {
                let d = crate::mesh::trimesh::sub(*p, n);
                let (x, y) = (
                    crate::mesh::trimesh::dot(d, t1),
                    crate::mesh::trimesh::dot(d, t2),
                );
                x * x * x - 3.0 * x * y * y
            })
            .collect();
        (m, f, v)
    }

    #[test]
    fn monkey_saddle_unfolds_into_simple_saddles() {
        let (mut m, mut f, v) = monkey();
        let sf = SimpleFunction::new(&f);
        let cps = critical_points(&m, &sf);
        let mv = cps.iter().find(|c| c.vertex == v).map(|c| c.multiplicity);
        assert_eq!(mv, Some(2), "fixture is not a monkey saddle");
        let (a0, b0, c0) = count(&cps);
        let added = unfold_multi_saddles(&mut m, &mut f).unwrap();
        assert!(added > 0);
        m.validate().unwrap();
        let sf = SimpleFunction::new(&f);
        let cps = critical_points(&m, &sf);
        assert!(cps.iter().all(|c| c.multiplicity <= 1));
        assert_eq!(count(&cps), (a0, b0, c0));
    }
}
