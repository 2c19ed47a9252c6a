//! Discrete Laplacians and the lumped mass matrix of a triangle mesh.
//!
//! All Laplacians are assembled as graph Laplacians `L = D − W` over the mesh's own edges
//! (positive semidefinite, rows summing to zero), so `L f = 0` at a free vertex means
//! `f_i = Σ_j w_ij f_j / Σ_j w_ij`.
//!
//! - [`LaplacianKind::Cotangent`]: `w_ij = (cot α_ij + cot β_ij) / 2`. Exact for linear
//!   functions and convergent, but negative on edges opposite obtuse angles, where the
//!   discrete maximum principle fails and harmonic fields grow spurious extrema.
//! - [`LaplacianKind::Clamped`] (default for harmonic fields): the cotangent weight, floored at
//!   a small positive fraction [`CLAMP_FRACTION`] of the mean positive weight at that edge's
//!   scale. Every weight is then strictly positive on the mesh's own edges, so each free
//!   vertex is a strict convex combination of its link: a harmonic field has no interior
//!   extremum (no spurious max/min), on any mesh. On meshes without obtuse angles it equals
//!   the cotangent Laplacian.
//! - [`LaplacianKind::Uniform`]: `w_ij = 1` (combinatorial; ignores geometry).

use crate::mesh::TriMesh;
use crate::mesh::trimesh::{cross, dot, norm, sub};

use super::solver::{SolverError, SymmetricMatrix};

/// Weights are floored at this fraction of the mean absolute cotangent weight.
pub const CLAMP_FRACTION: f64 = 1e-3;

/// Which edge weights to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LaplacianKind {
    /// Cotangent weights floored to stay positive (keeps the maximum principle). Default.
    #[default]
    Clamped,
    /// Plain cotangent weights (may be negative on obtuse triangles).
    Cotangent,
    /// Uniform weights.
    Uniform,
}

impl std::str::FromStr for LaplacianKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "clamped" => Ok(Self::Clamped),
            "cotan" | "cotangent" => Ok(Self::Cotangent),
            "uniform" => Ok(Self::Uniform),
            _ => Err(format!(
                "unknown Laplacian '{s}' (expected clamped, cotan or uniform)"
            )),
        }
    }
}

/// Cotangent of the angle at `c` in triangle `a b c` (opposite edge `ab`).
#[inline]
pub fn cot_at(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let (u, v) = (sub(a, c), sub(b, c));
    let s = norm(cross(u, v));
    if s <= f64::MIN_POSITIVE {
        // Degenerate angle: treat as a right angle's neighbour (weight 0 from this side).
        return 0.0;
    }
    dot(u, v) / s
}

/// Per-edge weights `(i, j, w_ij)`, one entry per undirected edge, for `kind`.
pub fn edge_weights(mesh: &TriMesh, kind: LaplacianKind) -> Vec<(usize, usize, f64)> {
    let mut w: Vec<(usize, usize, f64)> = Vec::with_capacity(mesh.halfedge_count() / 2 + 1);
    for h in mesh.edges() {
        let (i, j) = (mesh.from(h), mesh.to(h));
        let weight = match kind {
            LaplacianKind::Uniform => 1.0,
            _ => {
                let (pi, pj) = (mesh.position(i), mesh.position(j));
                let mut c = 0.5 * cot_at(pi, pj, mesh.position(mesh.opposite_vertex(h)));
                let t = mesh.twin(h);
                if t.is_valid() {
                    c += 0.5 * cot_at(pj, pi, mesh.position(mesh.opposite_vertex(t)));
                }
                c
            }
        };
        w.push((i.idx(), j.idx(), weight));
    }
    if kind == LaplacianKind::Clamped && !w.is_empty() {
        let mean = w.iter().map(|e| e.2.abs()).sum::<f64>() / w.len() as f64;
        let floor = CLAMP_FRACTION * if mean > 0.0 { mean } else { 1.0 };
        for e in &mut w {
            if !(e.2 >= floor) {
                e.2 = floor;
            }
        }
    }
    w
}

/// The Laplacian `L = D − W` of `mesh` with the given weights (positive semidefinite when
/// all weights are positive).
pub fn laplacian(mesh: &TriMesh, kind: LaplacianKind) -> Result<SymmetricMatrix, SolverError> {
    SymmetricMatrix::from_laplacian_edges(mesh.vertex_count(), &edge_weights(mesh, kind))
}

/// The sparsity pattern of [`laplacian`] (every kind has it: one entry per edge and vertex),
/// with unit weights: from the connectivity alone, so that its fill-reducing ordering and
/// symbolic factorization need not wait for the weights.
///
/// Built straight from the half-edges (each ordered vertex pair is one half-edge, a boundary
/// edge one half-edge whose twin is missing), the same matrix as
/// [`SymmetricMatrix::from_laplacian_edges`] with unit weights on the mesh's edges.
pub fn laplacian_pattern(mesh: &TriMesh) -> Result<SymmetricMatrix, SolverError> {
    let n = mesh.vertex_count();
    // Column `a` holds `a` and every `b` with a half-edge a→b or, on the boundary, b→a.
    let mut col_ptr = vec![0usize; n + 1];
    for (f, face) in mesh.faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (face[k].idx(), face[(k + 1) % 3].idx());
            col_ptr[a + 1] += 1;
            if !mesh.twin[3 * f + k].is_valid() {
                col_ptr[b + 1] += 1;
            }
        }
    }
    for j in 0..n {
        col_ptr[j + 1] += col_ptr[j] + 1;
    }
    let total = col_ptr[n];
    let mut row_idx = vec![0usize; total];
    let mut next: Vec<usize> = col_ptr[..n].iter().map(|&p| p + 1).collect();
    for j in 0..n {
        row_idx[col_ptr[j]] = j;
    }
    for (f, face) in mesh.faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (face[k].idx(), face[(k + 1) % 3].idx());
            row_idx[next[a]] = b;
            next[a] += 1;
            if !mesh.twin[3 * f + k].is_valid() {
                row_idx[next[b]] = a;
                next[b] += 1;
            }
        }
    }
    let mut values = vec![-1.0f64; total];
    for j in 0..n {
        let (s, e) = (col_ptr[j], col_ptr[j + 1]);
        let col = &mut row_idx[s..e];
        // (Two half-edges joining one pair would repeat a row: `from_sorted_columns` refuses it.)
        col.sort_unstable();
        let d = col.partition_point(|&i| i < j);
        values[s + d] = (e - s - 1) as f64;
    }
    SymmetricMatrix::from_sorted_columns(n, col_ptr, row_idx, values)
}

/// Lumped (barycentric) mass: one third of the area of the faces around each vertex.
/// Vertices whose faces are all degenerate get a tiny positive mass so `M` stays invertible.
pub fn lumped_mass(mesh: &TriMesh) -> Vec<f64> {
    let mut m = vec![0.0; mesh.vertex_count()];
    for f in mesh.face_ids() {
        let a = mesh.face_area(f) / 3.0;
        for v in mesh.face_vertices(f) {
            m[v.idx()] += a;
        }
    }
    let mean = m.iter().sum::<f64>() / m.len().max(1) as f64;
    let tiny = 1e-12 * if mean > 0.0 { mean } else { 1.0 };
    for x in &mut m {
        if !(*x > tiny) {
            *x = tiny;
        }
    }
    m
}

/// Number of edges whose plain cotangent weight is negative (obtuse on both sides, or
/// strongly obtuse on one): where the maximum principle can fail.
pub fn negative_cotangent_edges(mesh: &TriMesh) -> usize {
    edge_weights(mesh, LaplacianKind::Cotangent)
        .iter()
        .filter(|e| e.2 < 0.0)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The half-edge pattern is the unit-weight Laplacian of the mesh's edges, on a closed
    /// mesh and on a disk (boundary edges have one half-edge).
    #[test]
    fn pattern_from_halfedges_is_the_unit_edge_laplacian() {
        let soup = crate::mesh::shapes::icosphere(2);
        let (closed, _) = TriMesh::from_soup(&soup).expect("icosphere");
        // A disk: the cap above height 0.5.
        let (positions, tris) = crate::mesh::tests::faces_above(&closed, 0.5);
        let disk = TriMesh::from_region(positions, tris).expect("disk");
        assert!(!disk.is_closed());
        for m in [&closed, &disk] {
            let edges: Vec<(usize, usize, f64)> = m
                .edges()
                .map(|h| (m.from(h).idx(), m.to(h).idx(), 1.0))
                .collect();
            let expected =
                SymmetricMatrix::from_laplacian_edges(m.vertex_count(), &edges).expect("edges");
            assert_eq!(laplacian_pattern(m).expect("pattern"), expected);
        }
    }
}
