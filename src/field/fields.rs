//! The guiding fields: harmonic, bi-harmonic, height, Laplacian eigenfunctions, distance,
//! and user-supplied values.

use crate::mesh::trimesh::{dot, norm, sub};
use crate::mesh::{TriMesh, VertexId};

use super::geodesic::{diameter_endpoints, nearest_vertex};
use super::grounded::GroundedSolver;
use super::laplacian::{LaplacianKind, laplacian, laplacian_pattern, lumped_mass};
use super::solver::{Cholesky, DirichletSolver, MIXED_PRECISION_MIN, SolverError, SymmetricMatrix};

/// Which function drives the layout.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum FieldKind {
    /// `Δf = 0` with Dirichlet values at the chosen extrema (1 at maxima, 0 at minima).
    #[default]
    Harmonic,
    /// `Δ²f = 0` with the same constraints.
    Biharmonic,
    /// Height along a direction (need not be unit).
    Height([f64; 3]),
    /// The K-th non-trivial eigenfunction of `L φ = λ M φ` (K ≥ 1).
    Eigen(usize),
    /// Euclidean distance from the barycentre of the vertices.
    Distance,
    /// One value per vertex, given by the user.
    Values(Vec<f64>),
}

impl FieldKind {
    /// Whether the field interpolates Dirichlet constraints at chosen extrema.
    pub fn uses_extrema(&self) -> bool {
        matches!(self, FieldKind::Harmonic | FieldKind::Biharmonic)
    }

    /// Short name (`harmonic`, `height`, `eigen:2`, ...).
    pub fn name(&self) -> String {
        match self {
            FieldKind::Harmonic => "harmonic".into(),
            FieldKind::Biharmonic => "biharmonic".into(),
            FieldKind::Height(d) => format!("height:{},{},{}", d[0], d[1], d[2]),
            FieldKind::Eigen(k) => format!("eigen:{k}"),
            FieldKind::Distance => "distance".into(),
            FieldKind::Values(_) => "file".into(),
        }
    }
}

/// A place for an extremum: a vertex or a 3D point (snapped to the nearest vertex).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Anchor {
    /// A vertex index.
    Vertex(usize),
    /// A point in space.
    Point([f64; 3]),
}

impl std::str::FromStr for Anchor {
    type Err = String;
    /// `17` is a vertex; `0.1,2,-3` is a point.
    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        if s.contains(',') {
            let p: Vec<f64> = s
                .split(',')
                .map(|c| c.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| format!("'{s}' is not a point x,y,z"))?;
            match p.as_slice() {
                [x, y, z] if p.iter().all(|c| c.is_finite()) => Ok(Anchor::Point([*x, *y, *z])),
                _ => Err(format!("'{s}' is not a point x,y,z")),
            }
        } else {
            s.parse::<usize>()
                .map(Anchor::Vertex)
                .map_err(|_| format!("'{s}' is neither a vertex index nor a point x,y,z"))
        }
    }
}

/// How to compute the field. Defaults: harmonic, clamped Laplacian, extrema at the two ends
/// of the shape's longest extent.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct FieldOptions {
    /// The function.
    pub kind: FieldKind,
    /// Laplacian for harmonic, bi-harmonic and eigen fields. Default clamped cotangent.
    pub laplacian: LaplacianKind,
    /// Maxima (value 1). Empty with `minima` empty: the diameter default.
    pub maxima: Vec<Anchor>,
    /// Minima (value 0).
    pub minima: Vec<Anchor>,
    /// Explicit Dirichlet values `(anchor, value)`, in addition to maxima/minima.
    pub values: Vec<(Anchor, f64)>,
    /// How extrema are chosen when none are given. [`compute_field`] itself always uses the
    /// diameter rule; [`crate::pipeline::topology`] resolves [`ExtremaRule::Tips`] (the default)
    /// into explicit maxima and minima first.
    pub extrema: ExtremaRule,
}

impl FieldOptions {
    /// Whether no maximum, minimum or value is given (the extrema are then chosen by a rule).
    pub fn needs_default_extrema(&self) -> bool {
        self.maxima.is_empty() && self.minima.is_empty() && self.values.is_empty()
    }

    /// These options with the diameter rule made explicit: when a harmonic or bi-harmonic
    /// field has no extrema given, the maximum and minimum [`compute_field`] would put at the
    /// two ends of the diameter (the same field), else the options unchanged.
    pub fn with_diameter_extrema(&self, mesh: &TriMesh) -> Self {
        let mut o = self.clone();
        if o.kind.uses_extrema() && o.needs_default_extrema() {
            let (a, b) = diameter_endpoints(mesh);
            o.maxima = vec![Anchor::Vertex(b.idx())];
            o.minima = vec![Anchor::Vertex(a.idx())];
        }
        o
    }
}

/// How the extrema of harmonic and bi-harmonic fields are chosen when none are given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ExtremaRule {
    /// The maximum on the most prominent protrusion tip, minima on the other tips (at most
    /// `max_tips` tips of relative prominence ≥ `prominence`); the diameter rule when fewer
    /// than two tips are found. Default (8 tips, prominence 0.1).
    Tips {
        /// At most this many tips.
        max_tips: usize,
        /// Minimum relative prominence.
        prominence: f64,
    },
    /// One maximum and one minimum at the two ends of the approximate geodesic diameter.
    Diameter,
}

impl Default for ExtremaRule {
    fn default() -> Self {
        ExtremaRule::Tips {
            max_tips: 8,
            prominence: 0.1,
        }
    }
}

/// Errors of field computation.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// An extremum names a file vertex that no face uses (dropped when the mesh was built).
    #[error("vertex {vertex} is used by no face of the mesh")]
    UnusedVertex {
        /// The file vertex.
        vertex: usize,
    },
    /// An extremum names a vertex that does not exist.
    #[error("vertex {vertex} does not exist (the mesh has {count} vertices)")]
    NoSuchVertex {
        /// The index given.
        vertex: usize,
        /// Vertices in the mesh.
        count: usize,
    },
    /// The same vertex is asked to be a maximum and a minimum (or given two values).
    #[error("vertex {vertex} is constrained twice (e.g. both --max and --min)")]
    ConflictingConstraint {
        /// The vertex.
        vertex: usize,
    },
    /// A harmonic field needs at least one maximum and one minimum (two distinct values).
    #[error("a {0} field needs constraints with at least two distinct values")]
    TooFewConstraints(&'static str),
    /// User values have the wrong length.
    #[error("field has {found} values but the mesh has {expected} vertices")]
    WrongLength {
        /// Vertex count.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A value is NaN or infinite.
    #[error("field value at vertex {vertex} is not finite")]
    NonFinite {
        /// First offending vertex.
        vertex: usize,
    },
    /// All values are equal: no structure to follow.
    #[error("field is constant; it has no critical structure to follow")]
    Constant,
    /// The values span more than an `f64` difference can hold.
    #[error("field values range from {lo:e} to {hi:e}, too wide to subtract in f64; rescale them")]
    RangeOverflow {
        /// Smallest value.
        lo: f64,
        /// Largest value.
        hi: f64,
    },
    /// `eigen:K` with `K` at least the number of vertices.
    #[error("eigen:{k} needs K below the number of vertices ({vertices})")]
    EigenIndexTooLarge {
        /// The asked index.
        k: usize,
        /// Vertices of the mesh.
        vertices: usize,
    },
    /// The eigen index must be at least 1.
    #[error("eigen:K needs K >= 1 (K = 0 is the constant function)")]
    BadEigenIndex,
    /// A height direction of zero length.
    #[error("height direction must be non-zero and finite")]
    BadDirection,
    /// A field specification could not be understood.
    #[error("{0}")]
    Spec(String),
    /// The linear solver failed.
    #[error("linear solver failed: {0}")]
    Solver(#[from] SolverError),
}

/// A computed field with the constraints it honours.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// One value per vertex.
    pub values: Vec<f64>,
    /// Vertices constrained as maxima (value 1) — empty for unconstrained fields.
    pub maxima: Vec<VertexId>,
    /// Vertices constrained as minima (value 0).
    pub minima: Vec<VertexId>,
    /// All Dirichlet constraints `(vertex, value)`.
    pub constraints: Vec<(VertexId, f64)>,
    /// Name of the field kind.
    pub name: String,
}

fn resolve(mesh: &TriMesh, a: Anchor) -> Result<VertexId, FieldError> {
    match a {
        Anchor::Vertex(v) if v < mesh.vertex_count() => Ok(VertexId::new(v)),
        Anchor::Vertex(v) => Err(FieldError::NoSuchVertex {
            vertex: v,
            count: mesh.vertex_count(),
        }),
        Anchor::Point(p) => Ok(nearest_vertex(mesh, p)),
    }
}

/// Maxima, minima and all Dirichlet constraints `(vertex, value)`.
pub type Constraints = (Vec<VertexId>, Vec<VertexId>, Vec<(VertexId, f64)>);

/// The Dirichlet constraints of a harmonic/bi-harmonic field, with the diameter default.
pub fn constraints(mesh: &TriMesh, opts: &FieldOptions) -> Result<Constraints, FieldError> {
    let mut maxima: Vec<VertexId> = opts
        .maxima
        .iter()
        .map(|&a| resolve(mesh, a))
        .collect::<Result<_, _>>()?;
    let mut minima: Vec<VertexId> = opts
        .minima
        .iter()
        .map(|&a| resolve(mesh, a))
        .collect::<Result<_, _>>()?;
    if opts.needs_default_extrema() {
        let (a, b) = diameter_endpoints(mesh);
        minima.push(a);
        maxima.push(b);
    }
    let mut cons: Vec<(VertexId, f64)> = Vec::new();
    let mut seen = vec![false; mesh.vertex_count()];
    let mut push = |v: VertexId, x: f64, cons: &mut Vec<(VertexId, f64)>| {
        if seen[v.idx()] {
            return Err(FieldError::ConflictingConstraint { vertex: v.idx() });
        }
        seen[v.idx()] = true;
        cons.push((v, x));
        Ok(())
    };
    for &v in &maxima {
        push(v, 1.0, &mut cons)?;
    }
    for &v in &minima {
        push(v, 0.0, &mut cons)?;
    }
    for &(a, x) in &opts.values {
        if !x.is_finite() {
            return Err(FieldError::NonFinite { vertex: 0 });
        }
        push(resolve(mesh, a)?, x, &mut cons)?;
    }
    maxima.dedup();
    minima.dedup();
    Ok((maxima, minima, cons))
}

/// Vertex positions for the fill-reducing ordering (`TOPCHART_ORDERING=amd` turns it off,
/// for comparisons).
fn ordering_positions(mesh: &TriMesh) -> Option<&[[f64; 3]]> {
    (std::env::var("TOPCHART_ORDERING").as_deref() != Ok("amd")).then(|| mesh.positions())
}

/// Solves a Dirichlet problem for `matrix` with one step of iterative refinement (so the
/// solution is accurate to near machine precision, which keeps the maximum principle exact
/// in flat regions).
///
/// With `ordering` (a fill-reducing ordering of the whole of `matrix`, see
/// [`super::ordering::fill_ordering`]) the free block is ordered by it, and the factor's
/// condition check runs on the other core beside the solve.
fn dirichlet(
    matrix: &SymmetricMatrix,
    cons: &[(VertexId, f64)],
    ordering: Option<&[usize]>,
) -> Result<Vec<f64>, FieldError> {
    let idx: Vec<usize> = cons.iter().map(|c| c.0.idx()).collect();
    let vals: Vec<f64> = cons.iter().map(|c| c.1).collect();
    let solve = |solver: &DirichletSolver| -> Result<Vec<f64>, SolverError> {
        let mut x = solver.solve(&vals, None)?;
        let zeros = vec![0.0; vals.len()];
        // Mixed-precision solves iterate to f64 round-off themselves.
        let steps = usize::from(solver.precision() == crate::field::solver::Precision::Double);
        for _ in 0..steps {
            let mut r = matrix.mul_vec(&x)?;
            for v in &mut r {
                *v = -*v;
            }
            let d = solver.solve(&zeros, Some(&r))?;
            for (a, b) in x.iter_mut().zip(d) {
                *a += b;
            }
        }
        Ok(x)
    };
    let mut x = match ordering {
        Some(ord) => {
            let solver = DirichletSolver::with_full_ordering_unchecked(matrix, &idx, ord)?;
            let (checked, x) = rayon::join(|| solver.check_condition(), || solve(&solver));
            checked?;
            x?
        }
        None => solve(&DirichletSolver::new(matrix, &idx)?)?,
    };
    for &(v, val) in cons {
        x[v.idx()] = val;
    }
    Ok(x)
}

/// What a harmonic or bi-harmonic field's solve needs that does not depend on where its
/// extrema are: the Laplacian and (harmonic fields) a fill-reducing ordering of it. Made by
/// [`prepare_field`], e.g. on one core while the other finds the extrema, and used by
/// [`compute_field_prepared`].
#[derive(Debug)]
pub struct FieldPrep {
    kind: FieldKind,
    laplacian_kind: LaplacianKind,
    laplacian: SymmetricMatrix,
    ordering: Option<Vec<usize>>,
    /// Harmonic fields below [`MIXED_PRECISION_MIN`] unknowns: the Laplacian grounded at
    /// vertex 0, factored ([`GroundedSolver`]). `None` when that failed (e.g. a mesh of
    /// several components): the Dirichlet block is then factored once the extrema are known.
    grounded: Option<GroundedSolver>,
}

/// The constraint-independent part of `opts`'s field ([`FieldPrep`]); `Ok(None)` for fields
/// without extrema (height, eigen, distance, values), which need no preparation.
pub fn prepare_field(mesh: &TriMesh, opts: &FieldOptions) -> Result<Option<FieldPrep>, FieldError> {
    prepare_field_with(mesh, opts, || Ok(laplacian(mesh, opts.laplacian)?))
}

/// Whether [`prepare_field`] factors the grounded Laplacian for `opts` on a mesh of `n`
/// vertices (a harmonic field below [`MIXED_PRECISION_MIN`] vertices: mixed-precision factors
/// solve by iteration, too slow for the capacitance method's several right-hand sides, so big
/// meshes factor the Dirichlet block once the extrema are known) — and so whether
/// [`prepare_field_with`] asks for the weights only after its symbolic analysis.
pub fn prepares_grounded(opts: &FieldOptions, n: usize) -> bool {
    opts.kind == FieldKind::Harmonic && n > 1 && n < MIXED_PRECISION_MIN
}

/// [`prepare_field`] with the Laplacian (of `opts.laplacian`) from `weights`. For a harmonic
/// field below [`MIXED_PRECISION_MIN`] vertices the weights are asked for only once the
/// fill-reducing ordering and the symbolic factorization of the grounded Laplacian — which
/// need only the mesh's connectivity ([`laplacian_pattern`]) — are made: another core can
/// compute them meanwhile ([`crate::pipeline::topology`]). The same preparation, bit for bit.
pub fn prepare_field_with(
    mesh: &TriMesh,
    opts: &FieldOptions,
    weights: impl FnOnce() -> Result<SymmetricMatrix, FieldError>,
) -> Result<Option<FieldPrep>, FieldError> {
    if !opts.kind.uses_extrema() {
        return Ok(None);
    }
    let harmonic = opts.kind == FieldKind::Harmonic;
    let grounding = prepares_grounded(opts, mesh.vertex_count());
    if !grounding {
        // No factor to prepare (and, from MIXED_PRECISION_MIN vertices, no room for a second
        // matrix the size of the Laplacian beside it): the weights, then their ordering.
        let l = weights()?;
        let ordering = harmonic
            .then(|| super::ordering::fill_ordering(&l, ordering_positions(mesh)))
            .flatten();
        return Ok(Some(FieldPrep {
            kind: opts.kind.clone(),
            laplacian_kind: opts.laplacian,
            laplacian: l,
            ordering,
            grounded: None,
        }));
    }
    let pattern = laplacian_pattern(mesh).ok();
    let ordering = pattern
        .as_ref()
        .and_then(|p| super::ordering::fill_ordering(p, ordering_positions(mesh)));
    let analysis = pattern
        .as_ref()
        .and_then(|p| Cholesky::analyse(p, ordering.as_deref()).ok());
    drop(pattern);
    let l = weights()?;
    // (Should the pattern have failed, the ordering is the weights' own.)
    let ordering = match ordering {
        Some(o) => Some(o),
        None => super::ordering::fill_ordering(&l, ordering_positions(mesh)),
    };
    let grounded = analysis
        .as_ref()
        .and_then(|a| GroundedSolver::new_analysed_unchecked(&l, 0, a))
        .unwrap_or_else(|| GroundedSolver::new_unchecked(&l, 0, ordering.as_deref()))
        .ok();
    Ok(Some(FieldPrep {
        kind: opts.kind.clone(),
        laplacian_kind: opts.laplacian,
        laplacian: l,
        ordering,
        grounded,
    }))
}

/// [`dirichlet`] on the symmetrically scaled system `S A S y = S b`, `x = S y`, with
/// `S = diag(A)^(-1/2)`, for badly scaled matrices with a positive diagonal.
fn dirichlet_scaled(
    matrix: &SymmetricMatrix,
    cons: &[(VertexId, f64)],
) -> Result<Vec<f64>, FieldError> {
    let diag = matrix.diagonal();
    if let Some(i) = diag.iter().position(|d| !(*d > 0.0 && d.is_finite())) {
        return Err(FieldError::Solver(SolverError::NonFinite {
            row: i,
            col: i,
        }));
    }
    let s: Vec<f64> = diag.iter().map(|d| 1.0 / d.sqrt()).collect();
    // Each unordered pair once (lower triangle), scaled.
    let entries: Vec<(usize, usize, f64)> = matrix
        .triplets()
        .into_iter()
        .filter(|&(i, j, _)| i >= j)
        .map(|(i, j, v)| (i, j, v * s[i] * s[j]))
        .collect();
    let scaled = SymmetricMatrix::from_triangle_triplets(matrix.n(), &entries)?;
    let scaled_cons: Vec<(VertexId, f64)> =
        cons.iter().map(|&(v, x)| (v, x / s[v.idx()])).collect();
    let y = dirichlet(&scaled, &scaled_cons, None)?;
    let mut x: Vec<f64> = y.iter().zip(&s).map(|(y, s)| y * s).collect();
    for &(v, val) in cons {
        x[v.idx()] = val;
    }
    Ok(x)
}

/// Computes the field (without simplification or simple-making; see
/// [`mod@crate::topology::simplify`] and [`super::simple::SimpleFunction`]).
pub fn compute_field(mesh: &TriMesh, opts: &FieldOptions) -> Result<Field, FieldError> {
    compute_field_prepared(mesh, opts, None)
}

/// [`compute_field`] with the constraint-independent work already done ([`prepare_field`]
/// for the same mesh and options; ignored if made for another field or Laplacian). Without
/// it, a harmonic or bi-harmonic field prepares it on one core while the other finds the
/// extrema.
pub fn compute_field_prepared(
    mesh: &TriMesh,
    opts: &FieldOptions,
    prep: Option<FieldPrep>,
) -> Result<Field, FieldError> {
    let kind = &opts.kind;
    let n = mesh.vertex_count();
    let (values, maxima, minima, cons) = match kind {
        FieldKind::Harmonic | FieldKind::Biharmonic => {
            let prep = prep.filter(|p| {
                p.kind == *kind && p.laplacian_kind == opts.laplacian && p.laplacian.n() == n
            });
            let (cons, prep) = match prep {
                Some(p) => (constraints(mesh, opts), Ok(Some(p))),
                None => rayon::join(|| constraints(mesh, opts), || prepare_field(mesh, opts)),
            };
            let (maxima, minima, cons) = cons?;
            let first = cons.first().map(|c| c.1);
            if first.is_none() || cons.iter().all(|c| Some(c.1) == first) {
                return Err(FieldError::TooFewConstraints(
                    if *kind == FieldKind::Harmonic {
                        "harmonic"
                    } else {
                        "biharmonic"
                    },
                ));
            }
            let Some(FieldPrep {
                laplacian: l,
                ordering,
                grounded,
                ..
            }) = prep?
            else {
                return Err(FieldError::Solver(SolverError::Internal(
                    "no Laplacian for a field with extrema".into(),
                )));
            };
            let x = if *kind == FieldKind::Harmonic {
                let idx: Vec<usize> = cons.iter().map(|c| c.0.idx()).collect();
                let vals: Vec<f64> = cons.iter().map(|c| c.1).collect();
                // Any failure of the capacitance solve (a singular grounded Laplacian, a
                // badly conditioned capacitance system) falls back to eliminating the
                // constraints, which also names the problem precisely.
                match grounded.as_ref().map(|g| g.dirichlet(&l, &idx, &vals)) {
                    Some(Ok(x)) => x,
                    _ => dirichlet(&l, &cons, ordering.as_deref())?,
                }
            } else {
                let b = SymmetricMatrix::bilaplacian(&l, &lumped_mass(mesh))?;
                match dirichlet(&b, &cons, None) {
                    // The bi-Laplacian squares the Laplacian's condition number: needles and
                    // strong anisotropy can push it past the solver's singularity estimate
                    // (1e14). Its diagonal varies over orders of magnitude there; symmetric
                    // diagonal scaling removes that and the scaled system factors.
                    Err(FieldError::Solver(SolverError::NotPositiveDefinite)) => {
                        dirichlet_scaled(&b, &cons)?
                    }
                    r => r?,
                }
            };
            (x, maxima, minima, cons)
        }
        FieldKind::Height(d) => {
            let len = norm(*d);
            if !(len > 0.0 && len.is_finite()) {
                return Err(FieldError::BadDirection);
            }
            let x = mesh.positions().iter().map(|p| dot(*p, *d) / len).collect();
            (x, vec![], vec![], vec![])
        }
        FieldKind::Distance => {
            let mut c = [0.0; 3];
            for p in mesh.positions() {
                for k in 0..3 {
                    c[k] += p[k] / n.max(1) as f64;
                }
            }
            let x = mesh.positions().iter().map(|p| norm(sub(*p, c))).collect();
            (x, vec![], vec![], vec![])
        }
        FieldKind::Eigen(k) => {
            if *k == 0 {
                return Err(FieldError::BadEigenIndex);
            }
            if *k >= n {
                return Err(FieldError::EigenIndexTooLarge { k: *k, vertices: n });
            }
            let l = laplacian(mesh, opts.laplacian)?;
            let m = lumped_mass(mesh);
            let pairs = super::eigen::smallest_generalized_eigenpairs(
                &l,
                &m,
                *k,
                &super::eigen::EigenOptions::default(),
            )?;
            let x = pairs
                .into_iter()
                .nth(*k)
                .map(|p| p.1)
                .ok_or(FieldError::BadEigenIndex)?;
            (x, vec![], vec![], vec![])
        }
        FieldKind::Values(v) => {
            if v.len() != n {
                return Err(FieldError::WrongLength {
                    expected: n,
                    found: v.len(),
                });
            }
            (v.clone(), vec![], vec![], vec![])
        }
    };
    if let Some(v) = values.iter().position(|x| !x.is_finite()) {
        return Err(FieldError::NonFinite { vertex: v });
    }
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if !(hi > lo) {
        return Err(FieldError::Constant);
    }
    if !(hi - lo).is_finite() {
        return Err(FieldError::RangeOverflow { lo, hi });
    }
    Ok(Field {
        values,
        maxima,
        minima,
        constraints: cons,
        name: kind.name(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scaled fallback solves the same Dirichlet problem as the plain solve.
    #[test]
    fn scaled_dirichlet_matches_plain() {
        let soup = crate::mesh::shapes::icosphere(2);
        let (m, _) = TriMesh::from_soup(&soup).expect("icosphere");
        let l = laplacian(&m, LaplacianKind::Clamped).expect("L");
        let b = SymmetricMatrix::bilaplacian(&l, &lumped_mass(&m)).expect("B");
        let cons = [(VertexId::new(0), 1.0), (VertexId::new(7), 0.0)];
        let x = dirichlet(&b, &cons, None).expect("plain");
        let y = dirichlet_scaled(&b, &cons).expect("scaled");
        for (a, c) in x.iter().zip(&y) {
            assert!((a - c).abs() < 1e-9, "{a} {c}");
        }
    }
}
