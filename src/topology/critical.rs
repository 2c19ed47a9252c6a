//! Critical points of a simple PL function, classified from each vertex's link.
//!
//! Walking the one-ring of `v` counter-clockwise, mark each neighbour upper or lower. With
//! `c` sign changes: `c = 0` and all upper is a minimum, all lower a maximum; `c = 2` is
//! regular; `c = 2 + 2m` is a saddle of multiplicity `m`. On a closed surface
//! `#max + #min − Σ m = χ`.

use serde::Serialize;

use crate::field::SimpleFunction;
use crate::mesh::{TriMesh, VertexId};

/// The kind of a vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CriticalKind {
    /// Not critical.
    Regular,
    /// Local minimum.
    Minimum,
    /// Local maximum.
    Maximum,
    /// Saddle (its multiplicity is in [`CriticalPoint::multiplicity`]).
    Saddle,
}

/// A critical vertex.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CriticalPoint {
    /// The vertex.
    pub vertex: VertexId,
    /// Its kind.
    pub kind: CriticalKind,
    /// Saddle multiplicity `m` (1 for simple saddles, 0 for extrema).
    pub multiplicity: u32,
    /// Its function value.
    pub value: f64,
}

/// Kind and multiplicity of `v` (interior vertices; boundary vertices count as regular).
pub fn classify(mesh: &TriMesh, f: &SimpleFunction, v: VertexId) -> (CriticalKind, u32) {
    if mesh.is_boundary_vertex(v) {
        return (CriticalKind::Regular, 0);
    }
    let r = f.rank[v.idx()];
    let mut first = None;
    let mut prev = false;
    let mut changes = 0u32;
    let mut any_upper = false;
    for u in mesh.neighbors(v) {
        let up = f.rank[u.idx()] > r;
        any_upper |= up;
        match first {
            None => first = Some(up),
            Some(_) => {
                if up != prev {
                    changes += 1;
                }
            }
        }
        prev = up;
    }
    if first.is_some_and(|fu| fu != prev) {
        changes += 1;
    }
    match changes {
        0 if any_upper => (CriticalKind::Minimum, 0),
        0 => (CriticalKind::Maximum, 0),
        2 => (CriticalKind::Regular, 0),
        c => (CriticalKind::Saddle, (c - 2) / 2),
    }
}

/// [`classify`] from the link of an interior vertex: whether each neighbour, in order around
/// it, lies above it.
pub fn classify_link(up: &[bool]) -> (CriticalKind, u32) {
    let Some((&first, &last)) = up.first().zip(up.last()) else {
        return (CriticalKind::Maximum, 0);
    };
    let changes = up.windows(2).filter(|w| w[0] != w[1]).count() as u32 + u32::from(first != last);
    match changes {
        0 if first => (CriticalKind::Minimum, 0),
        0 => (CriticalKind::Maximum, 0),
        2 => (CriticalKind::Regular, 0),
        c => (CriticalKind::Saddle, (c - 2) / 2),
    }
}

/// All critical points, in ascending order of the function.
pub fn critical_points(mesh: &TriMesh, f: &SimpleFunction) -> Vec<CriticalPoint> {
    use rayon::prelude::*;
    f.order
        .par_iter()
        .filter_map(|&v| {
            let (kind, m) = classify(mesh, f, v);
            (kind != CriticalKind::Regular).then_some(CriticalPoint {
                vertex: v,
                kind,
                multiplicity: m,
                value: f.values[v.idx()],
            })
        })
        .collect()
}

/// Counts `(minima, maxima, saddles counted with multiplicity)`.
pub fn count(points: &[CriticalPoint]) -> (usize, usize, usize) {
    let mut c = (0, 0, 0);
    for p in points {
        match p.kind {
            CriticalKind::Minimum => c.0 += 1,
            CriticalKind::Maximum => c.1 += 1,
            CriticalKind::Saddle => c.2 += p.multiplicity as usize,
            CriticalKind::Regular => {}
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The link rule gives what the mesh walk does, at every vertex of a bumpy sphere (all
    /// kinds, saddles of several multiplicities).
    #[test]
    fn link_flags_classify_like_the_mesh_walk() {
        let soup = crate::mesh::shapes::icosphere(3);
        let (m, _) = TriMesh::from_soup(&soup).expect("icosphere");
        let values: Vec<f64> = m
            .positions()
            .iter()
            .map(|p| (5.0 * p[0]).sin() * (4.0 * p[1]).cos() + (7.0 * p[2]).sin())
            .collect();
        let f = SimpleFunction::new(&values);
        let mut kinds = std::collections::BTreeSet::new();
        for v in (0..m.vertex_count()).map(|i| VertexId(i as u32)) {
            let r = f.rank[v.idx()];
            let up: Vec<bool> = m.neighbors(v).map(|u| f.rank[u.idx()] > r).collect();
            let k = classify(&m, &f, v);
            assert_eq!(classify_link(&up), k, "vertex {v}");
            kinds.insert(format!("{:?}{}", k.0, k.1));
        }
        assert!(kinds.len() >= 4, "{kinds:?}");
        assert_eq!(classify_link(&[]), (CriticalKind::Maximum, 0));
    }
}
