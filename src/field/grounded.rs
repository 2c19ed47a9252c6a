//! Dirichlet problems of a Laplacian whose constraints are chosen after it is factored: the
//! capacitance-matrix method on the grounded Laplacian.
//!
//! A connected mesh's Laplacian `L` is singular (constants are in its kernel); grounded at one
//! vertex `g`, `L_g = L + w e_g e_gᵀ` is positive definite and can be factored before anyone
//! knows where the field's extrema go — on one core while the other core looks for them. A
//! Dirichlet problem `x_C = v`, `(L x)_i = b_i` off `C` is then solved with an `|S| × |S|`
//! dense system (`S = C ∪ {g}`): `L_g x` differs from `b` only on `S`, so
//! `x = L_g⁻¹ (b̃ + E_S μ)` with `b̃` the right-hand side zeroed on `S` and `μ` fixed by the
//! `|S|` conditions `x_c = v_c` (and, when `g` is free, `(L x)_g = b_g`, i.e.
//! `μ_g − w x_g = b_g`). Those conditions need only the block `(L_g⁻¹)_{S,S}`, which the
//! factor gives from forward solves along elimination-tree paths
//! ([`Cholesky::inverse_block`]), so a field costs one solve, not `|S|`. A step of iterative
//! refinement follows where the residual asks for it ([`REFINE_ABOVE`]).
//!
//! The result is the solution of the same linear system as
//! [`super::solver::DirichletSolver`] gives (they differ at round-off level).

use super::solver::{Analysis, Cholesky, SolverError, SymmetricMatrix};

/// Largest free-row residual `|L x|` accepted, relative to `‖L‖∞ ‖x‖∞` (elimination with one
/// refinement step reaches about 1e-16 on the shared meshes).
pub const RESIDUAL_TOLERANCE: f64 = 1e-12;

/// Relative residual (as for [`RESIDUAL_TOLERANCE`]) above which a solution gets a step of
/// iterative refinement. The first solution is at 1e-16–1e-15 on the shared meshes, where a
/// step does not improve it: it is for systems whose capacitance matrix or factor lost
/// digits.
pub const REFINE_ABOVE: f64 = 1e-14;

/// `L_g = L + w e_g e_gᵀ`, factored. Made by [`GroundedSolver::new_unchecked`]; see the
/// module documentation.
#[derive(Debug)]
pub struct GroundedSolver {
    n: usize,
    ground: usize,
    weight: f64,
    factor: Cholesky,
}

impl GroundedSolver {
    /// Grounds `l` at its vertex `ground` with weight `l[g][g]` (so the system stays as well
    /// scaled as `l`) and factors it with the fill-reducing `ordering` of `l` (minimum degree
    /// when `None`). Without the condition check: [`GroundedSolver::dirichlet`] runs it.
    /// Errors: `ground` out of range, a non-positive diagonal there, or the factorization's.
    pub fn new_unchecked(
        l: &SymmetricMatrix,
        ground: usize,
        ordering: Option<&[usize]>,
    ) -> Result<Self, SolverError> {
        let n = l.n();
        if ground >= n {
            return Err(SolverError::IndexOutOfRange { index: ground, n });
        }
        let weight = l.get(ground, ground);
        if !(weight > 0.0 && weight.is_finite()) {
            return Err(SolverError::NotPositiveDefinite);
        }
        let lg = l.with_diagonal_entry_added(ground, weight)?;
        let factor = Cholesky::factor_ordered_unchecked(lg, ordering)?;
        Ok(Self {
            n,
            ground,
            weight,
            factor,
        })
    }

    /// [`GroundedSolver::new_unchecked`] with the symbolic analysis `analysis` of `l`'s
    /// pattern ([`Cholesky::analyse`], made e.g. from the mesh's connectivity before `l`'s
    /// weights were known): the same factor. Grounding adds to an existing diagonal entry, so
    /// the grounded matrix has `l`'s pattern. `None` when `l`'s pattern is not the analysed
    /// one (the caller then factors without it).
    pub fn new_analysed_unchecked(
        l: &SymmetricMatrix,
        ground: usize,
        analysis: &Analysis,
    ) -> Option<Result<Self, SolverError>> {
        let n = l.n();
        if ground >= n {
            return Some(Err(SolverError::IndexOutOfRange { index: ground, n }));
        }
        let weight = l.get(ground, ground);
        if !(weight > 0.0 && weight.is_finite()) {
            return Some(Err(SolverError::NotPositiveDefinite));
        }
        let lg = match l.with_diagonal_entry_added(ground, weight) {
            Ok(lg) => lg,
            Err(e) => return Some(Err(e)),
        };
        let factor = Cholesky::factor_analysed_unchecked(lg, analysis)?;
        Some(factor.map(|factor| Self {
            n,
            ground,
            weight,
            factor,
        }))
    }

    /// Solves `(L x)_i = 0` off `constrained`, `x[constrained[k]] = values[k]`, for the `l` this
    /// solver was made from (with a step of iterative refinement above [`REFINE_ABOVE`]). The factor's condition
    /// check runs beside the first solve. Errors: lengths or indices wrong, a repeated
    /// constraint, no constraint, a numerically singular grounded Laplacian or capacitance
    /// system ([`SolverError::NotPositiveDefinite`]).
    pub fn dirichlet(
        &self,
        l: &SymmetricMatrix,
        constrained: &[usize],
        values: &[f64],
    ) -> Result<Vec<f64>, SolverError> {
        self.dirichlet_refining_above(l, constrained, values, REFINE_ABOVE)
    }

    /// [`GroundedSolver::dirichlet`] with a refinement step when the relative residual is above
    /// `refine_above` (a negative value always refines).
    fn dirichlet_refining_above(
        &self,
        l: &SymmetricMatrix,
        constrained: &[usize],
        values: &[f64],
        refine_above: f64,
    ) -> Result<Vec<f64>, SolverError> {
        let n = self.n;
        if l.n() != n {
            return Err(SolverError::DimensionMismatch {
                expected: n,
                found: l.n(),
            });
        }
        if constrained.len() != values.len() {
            return Err(SolverError::DimensionMismatch {
                expected: constrained.len(),
                found: values.len(),
            });
        }
        if constrained.is_empty() {
            return Err(SolverError::NotPositiveDefinite);
        }
        if let Some(p) = values.iter().position(|v| !v.is_finite()) {
            return Err(SolverError::NonFinite { row: p, col: 0 });
        }
        let mut seen = vec![false; n];
        for &c in constrained {
            if c >= n {
                return Err(SolverError::IndexOutOfRange { index: c, n });
            }
            if seen[c] {
                return Err(SolverError::DuplicateConstraint { index: c });
            }
            seen[c] = true;
        }
        // S = C, then g when it is free.
        let mut s: Vec<usize> = constrained.to_vec();
        let ground_free = !seen[self.ground];
        if ground_free {
            s.push(self.ground);
        }
        let m = s.len();
        // The capacitance matrix from (L_g⁻¹)_{S,S} (rows are the conditions, columns the
        // unknowns μ_s), and x = L_g⁻¹ E_S μ (b = 0, so L_g⁻¹ b̃ = 0) — one solve — beside
        // the condition check.
        let first = || -> Result<(Vec<f64>, DenseLu), SolverError> {
            let block = self.factor.inverse_block(&s)?;
            let mut cap = block;
            if ground_free {
                let r = m - 1;
                for k in 0..m {
                    cap[r * m + k] *= -self.weight;
                }
                cap[r * m + (m - 1)] += 1.0;
            }
            let lu = DenseLu::new(cap, m).ok_or(SolverError::NotPositiveDefinite)?;
            let mut rhs: Vec<f64> = values.to_vec();
            if ground_free {
                rhs.push(0.0);
            }
            let mu = lu.solve(&rhs);
            let mut x = vec![0.0f64; n];
            for (&v, &u) in s.iter().zip(&mu) {
                x[v] = u;
            }
            self.factor.solve_in_place(&mut x)?;
            Ok((x, lu))
        };
        let (checked, first) = rayon::join(|| self.factor.check_condition(), first);
        checked?;
        let (mut x, lu) = first?;
        for (&c, &v) in constrained.iter().zip(values) {
            x[c] = v;
        }
        // The largest free-row residual |L x| relative to ‖L‖∞ ‖x‖∞, and L x.
        let residual = |x: &[f64]| -> Result<(f64, Vec<f64>), SolverError> {
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                return Err(SolverError::NonFinite { row: i, col: 0 });
            }
            let r = l.mul_vec(x)?;
            let scale = l.norm_inf() * x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let worst = r
                .iter()
                .enumerate()
                .filter(|&(i, _)| !seen[i])
                .fold(0.0f64, |m, (_, v)| m.max(v.abs()));
            Ok((worst / scale.max(f64::MIN_POSITIVE), r))
        };
        let (mut worst, r) = residual(&x)?;
        if !(worst <= refine_above) {
            // Refinement: the correction d with d_C = 0 and (L d)_i = -(L x)_i off C:
            // y = L_g⁻¹ r̃ (r̃ = -L x zeroed on S), then d = y + L_g⁻¹ E_S μ' with μ' such
            // that d_C = 0 (and the ground row holds).
            let mut y: Vec<f64> = r.iter().map(|v| -v).collect();
            let b_g = y[self.ground];
            for &v in &s {
                y[v] = 0.0;
            }
            self.factor.solve_in_place(&mut y)?;
            let mut rhs: Vec<f64> = constrained.iter().map(|&c| -y[c]).collect();
            if ground_free {
                rhs.push(b_g + self.weight * y[self.ground]);
            }
            let mu = lu.solve(&rhs);
            let mut d = vec![0.0f64; n];
            for (&v, &u) in s.iter().zip(&mu) {
                d[v] = u;
            }
            self.factor.solve_in_place(&mut d)?;
            for ((xi, yi), di) in x.iter_mut().zip(&y).zip(&d) {
                *xi += yi + di;
            }
            for (&c, &v) in constrained.iter().zip(values) {
                x[c] = v;
            }
            worst = residual(&x)?.0;
        }
        // A badly conditioned capacitance system (constraints nearly dependent) leaves a
        // residual that one refinement step does not remove: say so (the caller then
        // eliminates the constraints instead).
        if !(worst <= RESIDUAL_TOLERANCE) {
            return Err(SolverError::SolveNotConverged {
                iterations: 1,
                residual: worst,
            });
        }
        Ok(x)
    }
}

/// LU factorization with partial pivoting of a small dense row-major matrix.
struct DenseLu {
    m: usize,
    lu: Vec<f64>,
    piv: Vec<usize>,
}

impl DenseLu {
    /// `None` when a pivot is zero or not finite (singular to working precision).
    fn new(mut a: Vec<f64>, m: usize) -> Option<Self> {
        let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        if !(scale > 0.0 && scale.is_finite()) {
            return None;
        }
        let mut piv: Vec<usize> = (0..m).collect();
        for k in 0..m {
            let p = (k..m).max_by(|&i, &j| a[i * m + k].abs().total_cmp(&a[j * m + k].abs()))?;
            if !(a[p * m + k].abs() > 1e-13 * scale) {
                return None;
            }
            if p != k {
                for j in 0..m {
                    a.swap(k * m + j, p * m + j);
                }
                piv.swap(k, p);
            }
            for i in k + 1..m {
                let f = a[i * m + k] / a[k * m + k];
                a[i * m + k] = f;
                for j in k + 1..m {
                    a[i * m + j] -= f * a[k * m + j];
                }
            }
        }
        Some(Self { m, lu: a, piv })
    }

    fn solve(&self, b: &[f64]) -> Vec<f64> {
        let m = self.m;
        let mut x: Vec<f64> = self.piv.iter().map(|&p| b[p]).collect();
        for i in 0..m {
            for j in 0..i {
                x[i] -= self.lu[i * m + j] * x[j];
            }
        }
        for i in (0..m).rev() {
            for j in i + 1..m {
                x[i] -= self.lu[i * m + j] * x[j];
            }
            x[i] /= self.lu[i * m + i];
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::laplacian::{LaplacianKind, laplacian};
    use crate::field::solver::DirichletSolver;
    use crate::mesh::TriMesh;

    fn sphere() -> (TriMesh, SymmetricMatrix) {
        let soup = crate::mesh::shapes::icosphere(3);
        let (m, _) = TriMesh::from_soup(&soup).expect("icosphere");
        let l = laplacian(&m, LaplacianKind::Clamped).expect("L");
        (m, l)
    }

    /// The capacitance solve agrees with eliminating the constraints, whether or not the
    /// ground vertex is one of them.
    #[test]
    fn grounded_dirichlet_matches_elimination() {
        let (_, l) = sphere();
        let n = l.n();
        for ground in [0, 5, n - 1] {
            let gs = GroundedSolver::new_unchecked(&l, ground, None).expect("factor");
            for (cons, vals) in [
                (vec![3usize, 97], vec![1.0, 0.0]),
                (vec![0, 41, 300, 512], vec![1.0, 0.0, 0.0, 0.5]),
                (vec![n - 1, 7, 8], vec![0.0, 1.0, 0.25]),
                // Neighbours with different values (nearly dependent columns of G).
                (vec![0, 1, 2, 3, 4], vec![1.0, 0.0, 1.0, 0.0, 0.5]),
            ] {
                let x = gs.dirichlet(&l, &cons, &vals).expect("grounded");
                let ds = DirichletSolver::new(&l, &cons).expect("dirichlet");
                let y = ds.solve(&vals, None).expect("solve");
                for (a, b) in x.iter().zip(&y) {
                    assert!((a - b).abs() < 1e-11, "ground {ground}: {a} vs {b}");
                }
                for (&c, &v) in cons.iter().zip(&vals) {
                    assert_eq!(x[c], v);
                }
            }
        }
    }

    /// Analysed from the connectivity before the weights are known, the factor is the one
    /// made from the weighted Laplacian: the same solutions, bit for bit; a matrix of
    /// another pattern is refused.
    #[test]
    fn analysis_from_the_pattern_gives_the_same_factor() {
        use crate::field::laplacian::laplacian_pattern;
        let (m, l) = sphere();
        let p = laplacian_pattern(&m).expect("pattern");
        for kind in [
            LaplacianKind::Clamped,
            LaplacianKind::Cotangent,
            LaplacianKind::Uniform,
        ] {
            let lk = laplacian(&m, kind).expect("L");
            let ij = |t: Vec<(usize, usize, f64)>| -> Vec<(usize, usize)> {
                t.into_iter().map(|(i, j, _)| (i, j)).collect()
            };
            assert_eq!(ij(lk.triplets()), ij(p.triplets()), "{kind:?}");
        }
        let ordering = crate::field::ordering::fill_ordering(&p, Some(m.positions()));
        let analysis = Cholesky::analyse(&p, ordering.as_deref()).expect("analysis");
        let a = GroundedSolver::new_analysed_unchecked(&l, 0, &analysis)
            .expect("same pattern")
            .expect("factor");
        let b = GroundedSolver::new_unchecked(&l, 0, ordering.as_deref()).expect("factor");
        let (cons, vals) = ([3usize, 97, 400], [1.0, 0.0, 0.25]);
        let (xa, xb) = (
            a.dirichlet(&l, &cons, &vals).expect("solve"),
            b.dirichlet(&l, &cons, &vals).expect("solve"),
        );
        assert!(xa.iter().zip(&xb).all(|(u, v)| u.to_bits() == v.to_bits()));
        let other = SymmetricMatrix::from_laplacian_edges(l.n(), &[(0, 1, 1.0), (1, 2, 1.0)])
            .expect("path");
        assert!(GroundedSolver::new_analysed_unchecked(&other, 0, &analysis).is_none());
        assert!(
            GroundedSolver::new_analysed_unchecked(&l, l.n(), &analysis)
                .is_some_and(|r| r.is_err())
        );
    }

    /// The refinement step (which the shared meshes never need) keeps the solution: forced
    /// on, the capacitance solve still agrees with elimination, ground free or constrained.
    #[test]
    fn forced_refinement_matches_elimination() {
        let (_, l) = sphere();
        let n = l.n();
        for ground in [0, 5] {
            let gs = GroundedSolver::new_unchecked(&l, ground, None).expect("factor");
            let (cons, vals) = (vec![0usize, 41, 300, 512], vec![1.0, 0.0, 0.0, 0.5]);
            let x = gs
                .dirichlet_refining_above(&l, &cons, &vals, -1.0)
                .expect("refined");
            let plain = gs.dirichlet(&l, &cons, &vals).expect("plain");
            let y = DirichletSolver::new(&l, &cons)
                .expect("dirichlet")
                .solve(&vals, None)
                .expect("solve");
            for i in 0..n {
                assert!(
                    (x[i] - y[i]).abs() < 1e-11,
                    "ground {ground}: {} vs {}",
                    x[i],
                    y[i]
                );
                assert!((x[i] - plain[i]).abs() < 1e-11);
            }
            for (&c, &v) in cons.iter().zip(&vals) {
                assert_eq!(x[c], v);
            }
        }
    }

    /// Bad constraint lists are errors, not panics.
    #[test]
    fn grounded_dirichlet_rejects_bad_constraints() {
        let (_, l) = sphere();
        let n = l.n();
        let gs = GroundedSolver::new_unchecked(&l, 1, None).expect("factor");
        assert!(gs.dirichlet(&l, &[], &[]).is_err());
        assert!(gs.dirichlet(&l, &[n], &[1.0]).is_err());
        assert!(gs.dirichlet(&l, &[2, 2], &[1.0, 0.0]).is_err());
        assert!(gs.dirichlet(&l, &[2, 3], &[1.0]).is_err());
        assert!(gs.dirichlet(&l, &[2, 3], &[1.0, f64::NAN]).is_err());
        assert!(GroundedSolver::new_unchecked(&l, n, None).is_err());
    }
}
