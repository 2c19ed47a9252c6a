//! Unfolding saddles of multiplicity `m > 1` into `m` simple saddles, and lifting flat arcs.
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
//!
//! Flat Reeb arcs — two critical points at (numerically) one level joined by an arc, as two
//! saddles on one level-set component, or two unfolded saddles that got the same offset — have
//! contours that coincide. [`lift_flat_arcs`] lifts the upper end of each within the gap to its
//! neighbours' values, which changes no vertex's kind.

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

/// Reeb arcs lower than this fraction of the function's range are flat (see
/// [`separate_flat_arcs`]).
pub const FLAT_ARC: f64 = 1e-9;

/// The Reeb arcs (as `(lower, upper)` critical vertices) whose height is below
/// [`FLAT_ARC`] times the range of `f`.
pub fn flat_arcs(reeb: &super::ReebGraph, f: &[f64]) -> Vec<(VertexId, VertexId)> {
    arcs_below(reeb, f, FLAT_ARC)
}

/// The Reeb arcs (as `(lower, upper)` critical vertices) whose height is below `relative`
/// times the range of `f`.
pub fn arcs_below(reeb: &super::ReebGraph, f: &[f64], relative: f64) -> Vec<(VertexId, VertexId)> {
    let (lo, hi) = f
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let tol = relative * (hi - lo);
    reeb.arcs
        .iter()
        .filter(|a| a.lower != a.upper)
        .map(|a| {
            (
                reeb.nodes[a.lower as usize].vertex,
                reeb.nodes[a.upper as usize].vertex,
            )
        })
        .filter(|&(l, u)| f[u.idx()] - f[l.idx()] < tol)
        .collect()
}

/// Lifts the upper end of every flat arc (two critical points at one level joined by a Reeb
/// arc, e.g. two saddles on one level-set component, told apart only by the tie-breaking of
/// the symbolic perturbation) by half the gap to its lowest upper neighbour, or, for a
/// maximum, by half the gap to its highest neighbour. No comparison of neighbouring values
/// changes, so no vertex changes kind; the arc gets a height contours can resolve. Returns how
/// many vertices were lifted.
pub fn separate_flat_arcs(mesh: &TriMesh, f: &mut [f64], arcs: &[(VertexId, VertexId)]) -> usize {
    let mut lifted = std::collections::HashSet::new();
    for &(_, u) in arcs {
        if !lifted.insert(u.0) {
            continue;
        }
        let fu = f[u.idx()];
        let up_min = mesh
            .neighbors(u)
            .filter(|&w| above(f, w, u))
            .map(|w| f[w.idx()])
            .fold(f64::INFINITY, f64::min);
        let gap = if up_min.is_finite() {
            up_min - fu
        } else {
            // A maximum: as far up as its highest neighbour is below it.
            fu - mesh
                .neighbors(u)
                .map(|w| f[w.idx()])
                .fold(f64::NEG_INFINITY, f64::max)
        };
        if gap > 0.0 && gap.is_finite() {
            f[u.idx()] = fu + 0.5 * gap;
        }
    }
    lifted.len()
}

/// Rounds of [`lift_flat_arcs`] (a lift can leave the arc above the lifted point flat).
pub const FLAT_ROUNDS: usize = 8;

/// The simple function of `values` and its Reeb graph, after lifting flat arcs
/// ([`separate_flat_arcs`]) for up to [`FLAT_ROUNDS`] rounds (arcs a lift cannot fix are left).
pub fn lift_flat_arcs(
    mesh: &TriMesh,
    values: &[f64],
) -> Result<(crate::field::SimpleFunction, super::ReebGraph), super::ReebError> {
    lift_arcs_below(mesh, values, FLAT_ARC)
}

/// [`lift_flat_arcs`] for the arcs below `relative` times the range instead of
/// [`FLAT_ARC`]. The layout uses it as a last resort with a larger tolerance: two saddles of
/// different handles 1e-6 of the range apart (not tied, but leaving a band between their
/// levels too thin for two contours) are lifted to about half an edge's change of `f`
/// apart when their neighbours allow it.
pub fn lift_arcs_below(
    mesh: &TriMesh,
    values: &[f64],
    relative: f64,
) -> Result<(crate::field::SimpleFunction, super::ReebGraph), super::ReebError> {
    let mut function = crate::field::SimpleFunction::new(values);
    let mut reeb = super::ReebGraph::compute(mesh, &function)?;
    for _ in 0..FLAT_ROUNDS {
        let flat = arcs_below(&reeb, &function.values, relative);
        if flat.is_empty() {
            break;
        }
        let mut f = function.values.clone();
        if separate_flat_arcs(mesh, &mut f, &flat) == 0 {
            break;
        }
        function = crate::field::SimpleFunction::new(&f);
        reeb = super::ReebGraph::compute(mesh, &function)?;
    }
    Ok((function, reeb))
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

    /// The monkey saddle's antipode is a monkey saddle at the same level (the zero set is three
    /// great circles through both): after unfolding, a Reeb arc joins two saddles told apart
    /// only by the tie-breaking. Lifting gives it a real height and changes no critical point.
    #[test]
    fn tied_saddles_get_a_resolvable_arc() {
        let (mut m, mut f, _) = monkey();
        unfold_multi_saddles(&mut m, &mut f).unwrap();
        let sf = SimpleFunction::new(&f);
        let cps0 = critical_points(&m, &sf);
        let reeb = crate::topology::ReebGraph::compute(&m, &sf).unwrap();
        let flat = flat_arcs(&reeb, &sf.values);
        assert!(!flat.is_empty(), "fixture has no flat arc");
        let (sg, reeb) = lift_flat_arcs(&m, &sf.values).unwrap();
        let cps = critical_points(&m, &sg);
        let kinds = |c: &[crate::topology::critical::CriticalPoint]| {
            c.iter()
                .map(|c| (c.vertex, c.kind, c.multiplicity))
                .collect::<std::collections::HashSet<_>>()
        };
        assert_eq!(kinds(&cps), kinds(&cps0));
        assert!(flat_arcs(&reeb, &sg.values).is_empty());
    }
}
