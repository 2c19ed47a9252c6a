//! Smallest eigenpairs of the generalized symmetric problem `L φ = λ M φ`
//! with a diagonal (lumped) mass matrix `M`.
//!
//! Method: shift-invert block Lanczos with full reorthogonalization in the
//! `M`-inner product. `L + σM` is factored once with sparse Cholesky; the
//! operator `Op = (L + σM)⁻¹ M` is self-adjoint in the `M`-inner product and
//! its largest eigenvalues `θ = 1/(λ + σ)` belong to the smallest `λ`. A block
//! Krylov basis of `Op` is built (block size larger than the number of wanted
//! pairs, so multiple eigenvalues are found with their multiplicity), the
//! projected matrix is diagonalized with faer's dense self-adjoint
//! eigendecomposition, and the basis is explicitly restarted from the best
//! Ritz vectors if the wanted pairs have not converged when the basis is full.
//! Small problems (`n <= dense_threshold`) are solved densely.

use crate::field::solver::{
    Cholesky, Precision, SolverError, SymmetricMatrix, check_mass, hash_unit,
};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::linalg::matmul::matmul;
use faer::{Accum, Col, Mat, MatMut, MatRef, Par};

/// Options for [`smallest_generalized_eigenpairs`].
#[derive(Debug, Clone, PartialEq)]
pub struct EigenOptions {
    /// Relative residual tolerance: a Ritz pair `(θ, y)` of the shift-invert
    /// operator is accepted when `‖Op y − θ y‖_M ≤ tol · θ`. Default `1e-8`.
    pub tol: f64,
    /// Shift `σ > 0` of `L + σM`. `None` (default) uses
    /// `σ = 1e-8 · trace(L) / trace(M)` (scale invariant; falls back to
    /// `1e-8 · n / trace(M)` when `trace(L) = 0`).
    pub shift: Option<f64>,
    /// Block size. `None` (default) uses `k + 1 + 2`, capped by `n`.
    pub block_size: Option<usize>,
    /// Maximum Krylov basis dimension before an explicit restart. `None`
    /// (default) uses `max(12 · block, 96)`, capped by `n − block`.
    pub max_basis: Option<usize>,
    /// Maximum number of explicit restarts before
    /// [`SolverError::NotConverged`]. Default 30.
    pub max_restarts: usize,
    /// Problems with `n <= dense_threshold` are solved with a dense
    /// eigendecomposition. Default 300.
    pub dense_threshold: usize,
}

impl Default for EigenOptions {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            shift: None,
            block_size: None,
            max_basis: None,
            max_restarts: 30,
            dense_threshold: 300,
        }
    }
}

/// Relative residual `‖Lφ − λMφ‖₂ / ((‖L‖_∞ + |λ| max M) ‖φ‖₂)` of an
/// approximate eigenpair (0 for a zero vector).
pub fn generalized_residual(
    l: &SymmetricMatrix,
    mass: &[f64],
    lambda: f64,
    phi: &[f64],
) -> Result<f64, SolverError> {
    check_mass(l.n(), mass)?;
    let lphi = l.mul_vec(phi)?;
    let r: f64 = lphi
        .iter()
        .zip(mass.iter().zip(phi))
        .map(|(a, (m, p))| (a - lambda * m * p).powi(2))
        .sum::<f64>()
        .sqrt();
    let nphi = phi.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mmax = mass.iter().fold(0.0f64, |a, &b| a.max(b));
    let denom = (l.norm_inf() + lambda.abs() * mmax) * nphi;
    Ok(if denom > 0.0 { r / denom } else { 0.0 })
}

/// The `k + 1` smallest eigenpairs of `L φ = λ M φ`, sorted by ascending `λ`,
/// with `M`-orthonormal eigenvectors (`φᵢᵀ M φⱼ = δᵢⱼ`).
///
/// `L` must be symmetric positive semidefinite (e.g. a mesh Laplacian, whose
/// first pair is `λ ≈ 0` with a constant vector on a connected mesh) and
/// `mass` a positive lumped mass vector. Eigenvalues are Rayleigh quotients
/// `φᵀLφ`. Each eigenvector's sign is fixed so that its largest-magnitude
/// entry is positive. Errors: wrong `mass` → [`SolverError::InvalidMass`] /
/// [`SolverError::DimensionMismatch`]; `k + 1 > n` →
/// [`SolverError::TooManyEigenpairs`]; `L + σM` not PD (L indefinite) →
/// [`SolverError::NotPositiveDefinite`]; no convergence →
/// [`SolverError::NotConverged`].
pub fn smallest_generalized_eigenpairs(
    l: &SymmetricMatrix,
    mass: &[f64],
    k: usize,
    opts: &EigenOptions,
) -> Result<Vec<(f64, Vec<f64>)>, SolverError> {
    let n = l.n();
    check_mass(n, mass)?;
    let nw = k.saturating_add(1);
    if nw > n {
        return Err(SolverError::TooManyEigenpairs { requested: nw, n });
    }
    if !(opts.tol.is_finite() && opts.tol > 0.0) {
        return Err(SolverError::InvalidOption(
            "tol must be finite and positive",
        ));
    }
    let mut pairs = if n <= opts.dense_threshold.max(2 * nw) {
        dense_eigenpairs(l, mass, nw)?
    } else {
        krylov_eigenpairs(l, mass, nw, opts)?
    };
    for (_, phi) in &mut pairs {
        let mut best = 0usize;
        for (i, v) in phi.iter().enumerate() {
            if v.abs() > phi[best].abs() {
                best = i;
            }
        }
        if phi.get(best).is_some_and(|&v| v < 0.0) {
            phi.iter_mut().for_each(|v| *v = -*v);
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(pairs)
}

/// Dense symmetric eigendecomposition (ascending eigenvalues, eigenvectors as
/// columns).
fn dense_evd(a: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>), SolverError> {
    let d = a.nrows();
    let mut s = Col::<f64>::zeros(d);
    let mut u = Mat::<f64>::zeros(d, d);
    let req =
        self_adjoint_evd_scratch::<f64>(d, ComputeEigenvectors::Yes, Par::Seq, Default::default());
    let mut buf = MemBuffer::try_new(req).map_err(|_| SolverError::OutOfMemory)?;
    self_adjoint_evd(
        a,
        s.as_diagonal_mut(),
        Some(u.as_mut()),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|e| SolverError::Internal(format!("dense eigendecomposition: {e:?}")))?;
    Ok(((0..d).map(|i| s[i]).collect(), u))
}

fn dense_eigenpairs(
    l: &SymmetricMatrix,
    mass: &[f64],
    nw: usize,
) -> Result<Vec<(f64, Vec<f64>)>, SolverError> {
    let n = l.n();
    let isq: Vec<f64> = mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    let mut a = Mat::<f64>::zeros(n, n);
    for (i, j, v) in l.triplets() {
        a[(i, j)] = v * isq[i] * isq[j];
    }
    let (w, u) = dense_evd(a.as_ref())?;
    let scale = l.norm_inf().max(f64::MIN_POSITIVE);
    if w.first().is_some_and(|&w0| w0 < -1e-10 * scale) {
        return Err(SolverError::NotPositiveDefinite);
    }
    let mut out = Vec::with_capacity(nw);
    for (c, _) in w.iter().enumerate().take(nw) {
        let phi: Vec<f64> = (0..n).map(|i| u[(i, c)] * isq[i]).collect();
        let lam = rayleigh(l, mass, &phi)?;
        out.push((lam, phi));
    }
    Ok(out)
}

/// `φᵀLφ / φᵀMφ`.
fn rayleigh(l: &SymmetricMatrix, mass: &[f64], phi: &[f64]) -> Result<f64, SolverError> {
    let lp = l.mul_vec(phi)?;
    let num: f64 = lp.iter().zip(phi).map(|(a, b)| a * b).sum();
    let den: f64 = phi.iter().zip(mass).map(|(p, m)| p * p * m).sum();
    Ok(if den > 0.0 { num / den } else { 0.0 })
}

/// Column-major `n × cols` view of `buf[off*n ..]`.
fn view(buf: &[f64], n: usize, off: usize, cols: usize) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(&buf[off * n..(off + cols) * n], n, cols)
}

fn view_mut(buf: &mut [f64], n: usize, off: usize, cols: usize) -> MatMut<'_, f64> {
    MatMut::from_column_major_slice_mut(&mut buf[off * n..(off + cols) * n], n, cols)
}

fn m_dot(mass: &[f64], a: &[f64], b: &[f64]) -> f64 {
    mass.iter()
        .zip(a.iter().zip(b))
        .map(|(m, (x, y))| m * x * y)
        .sum()
}

/// Orthogonalizes the `b` columns of `w` (column-major, `n × b`) against the
/// first `d` columns of the M-orthonormal basis `v`, two passes (CGS2).
/// Accumulates the projection coefficients into `h` (`d × b`, col-major).
fn orthogonalize_against(
    v: &[f64],
    d: usize,
    w: &mut [f64],
    b: usize,
    mass: &[f64],
    mw: &mut [f64],
    h: &mut [f64],
) {
    let n = mass.len();
    h[..d * b].iter_mut().for_each(|x| *x = 0.0);
    if d == 0 {
        return;
    }
    let mut tmp = vec![0.0f64; d * b];
    for _pass in 0..2 {
        for c in 0..b {
            for i in 0..n {
                mw[c * n + i] = mass[i] * w[c * n + i];
            }
        }
        let vb = view(v, n, 0, d);
        matmul(
            MatMut::from_column_major_slice_mut(&mut tmp, d, b),
            Accum::Replace,
            vb.transpose(),
            view(mw, n, 0, b),
            1.0,
            Par::Seq,
        );
        matmul(
            view_mut(w, n, 0, b),
            Accum::Add,
            vb,
            MatRef::from_column_major_slice(&tmp, d, b),
            -1.0,
            Par::Seq,
        );
        for (hx, t) in h.iter_mut().zip(&tmp) {
            *hx += t;
        }
    }
}

/// M-orthonormalizes the `b` columns of `w` among themselves (after they were
/// orthogonalized against `v[.., ..d]`): `w_in = Q R`, `Q` written into `w`,
/// `R` (`b × b`, col-major) into `r`. Rank-deficient columns are replaced by
/// pseudo-random vectors orthogonal to everything (their `R` column stays
/// incomplete, i.e. the tiny remainder is dropped).
#[allow(clippy::too_many_arguments)]
fn block_qr(
    v: &[f64],
    d: usize,
    w: &mut [f64],
    b: usize,
    mass: &[f64],
    r: &mut [f64],
    ref_norms: &[f64],
    salt: &mut u64,
) -> Result<(), SolverError> {
    let n = mass.len();
    r.iter_mut().for_each(|x| *x = 0.0);
    let mut mw = vec![0.0f64; n];
    let mut h = vec![0.0f64; d];
    for c in 0..b {
        // Against previous columns of this block (two passes).
        for _ in 0..2 {
            for p in 0..c {
                let (prev, cur) = w.split_at_mut(c * n);
                let q = &prev[p * n..(p + 1) * n];
                let x = &mut cur[..n];
                let coef = m_dot(mass, q, x);
                x.iter_mut().zip(q).for_each(|(xi, qi)| *xi -= coef * qi);
                r[c * b + p] += coef;
            }
        }
        let x = &w[c * n..(c + 1) * n];
        let nrm = m_dot(mass, x, x).sqrt();
        if nrm.is_finite() && nrm > 1e-10 * ref_norms[c] && nrm > 0.0 {
            r[c * b + c] = nrm;
            w[c * n..(c + 1) * n].iter_mut().for_each(|xi| *xi /= nrm);
            continue;
        }
        // Deficient: replace by a random vector orthogonal to v and the block.
        let mut ok = false;
        for _attempt in 0..4 {
            *salt = salt.wrapping_add(1);
            let s = *salt;
            for (i, xi) in w[c * n..(c + 1) * n].iter_mut().enumerate() {
                *xi = hash_unit(i, s);
            }
            let x0 = {
                let x = &w[c * n..(c + 1) * n];
                m_dot(mass, x, x).sqrt()
            };
            for _ in 0..2 {
                orthogonalize_against(v, d, &mut w[c * n..(c + 1) * n], 1, mass, &mut mw, &mut h);
                for p in 0..c {
                    let (prev, cur) = w.split_at_mut(c * n);
                    let q = &prev[p * n..(p + 1) * n];
                    let x = &mut cur[..n];
                    let coef = m_dot(mass, q, x);
                    x.iter_mut().zip(q).for_each(|(xi, qi)| *xi -= coef * qi);
                }
            }
            let x = &w[c * n..(c + 1) * n];
            let nrm = m_dot(mass, x, x).sqrt();
            if nrm.is_finite() && nrm > 1e-6 * x0 {
                w[c * n..(c + 1) * n].iter_mut().for_each(|xi| *xi /= nrm);
                ok = true;
                break;
            }
        }
        if !ok {
            return Err(SolverError::Internal(
                "could not extend the Krylov basis".to_string(),
            ));
        }
    }
    Ok(())
}

fn krylov_eigenpairs(
    l: &SymmetricMatrix,
    mass: &[f64],
    nw: usize,
    opts: &EigenOptions,
) -> Result<Vec<(f64, Vec<f64>)>, SolverError> {
    let n = l.n();
    let b = opts.block_size.unwrap_or(nw + 2).max(nw).min(n);
    if b == 0 {
        return Err(SolverError::InvalidOption("block size must be positive"));
    }
    let cap = n.saturating_sub(b);
    let dmax = opts.max_basis.unwrap_or((12 * b).max(96)).min(cap);
    let dmax = dmax - dmax % b;
    if dmax < 2 * b {
        return Err(SolverError::InvalidOption(
            "max_basis too small for the block size (or n too small: lower dense_threshold)",
        ));
    }
    let tr_l = l.trace();
    let tr_m: f64 = mass.iter().sum();
    let sigma = match opts.shift {
        Some(s) if s.is_finite() && s > 0.0 => s,
        Some(_) => {
            return Err(SolverError::InvalidOption(
                "shift must be finite and positive",
            ));
        }
        None if tr_l > 0.0 => 1e-8 * tr_l / tr_m,
        None => 1e-8 * n as f64 / tr_m,
    };
    let shifted_diag: Vec<f64> = mass.iter().map(|m| sigma * m).collect();
    // Double precision: Lanczos makes many solves, each several times slower in mixed
    // precision (which only the single solve of a harmonic field can afford).
    let factor = Cholesky::factor_with(l.add_diagonal(&shifted_diag)?, Precision::Double)?;

    let mut v = vec![0.0f64; n * (dmax + b)];
    let mut w = vec![0.0f64; n * b];
    let mut mw = vec![0.0f64; n * b];
    let mut h = vec![0.0f64; (dmax + b) * b];
    let mut r = vec![0.0f64; b * b];
    let mut t = Mat::<f64>::zeros(dmax, dmax);
    let mut salt = 0x5eed_u64;

    // Initial block: pseudo-random.
    for (p, x) in w.iter_mut().enumerate() {
        *x = hash_unit(p, 1);
    }
    let mut iterations = 0usize;
    let mut last_res = f64::INFINITY;
    for _restart in 0..=opts.max_restarts {
        // Start block -> V[:, 0..b].
        let start_norms: Vec<f64> = (0..b)
            .map(|c| {
                let x = &w[c * n..(c + 1) * n];
                m_dot(mass, x, x).sqrt()
            })
            .collect();
        block_qr(&v, 0, &mut w, b, mass, &mut r, &start_norms, &mut salt)?;
        v[..n * b].copy_from_slice(&w);
        t.fill(0.0);
        let mut d = b;
        loop {
            iterations += 1;
            // W = Op Q_j = (L + σM)⁻¹ M Q_j.
            for c in 0..b {
                for i in 0..n {
                    w[c * n + i] = mass[i] * v[(d - b + c) * n + i];
                }
            }
            factor.solve_many_in_place(&mut w, b)?;
            let ref_norms: Vec<f64> = (0..b)
                .map(|c| {
                    let x = &w[c * n..(c + 1) * n];
                    m_dot(mass, x, x).sqrt()
                })
                .collect();
            orthogonalize_against(&v, d, &mut w, b, mass, &mut mw, &mut h);
            for c in 0..b {
                for i in 0..d {
                    t[(i, d - b + c)] = h[c * d + i];
                }
            }
            block_qr(&v, d, &mut w, b, mass, &mut r, &ref_norms, &mut salt)?;

            // Rayleigh–Ritz on the symmetrized projected matrix.
            let mut ts = Mat::<f64>::zeros(d, d);
            for j in 0..d {
                for i in 0..d {
                    ts[(i, j)] = 0.5 * (t[(i, j)] + t[(j, i)]);
                }
            }
            let (theta, s) = dense_evd(ts.as_ref())?;
            // Wanted: the nw largest θ (last columns).
            let mut max_res = 0.0f64;
            for col in d - nw..d {
                let th = theta[col];
                let mut res2 = 0.0;
                for row in 0..b {
                    let mut acc = 0.0;
                    for q in 0..b {
                        acc += r[q * b + row] * s[(d - b + q, col)];
                    }
                    res2 += acc * acc;
                }
                let rel = if th > 0.0 {
                    res2.sqrt() / th
                } else {
                    f64::INFINITY
                };
                max_res = max_res.max(rel);
            }
            last_res = max_res;
            if max_res <= opts.tol {
                let mut out = Vec::with_capacity(nw);
                for col in (d - nw..d).rev() {
                    let mut phi = vec![0.0f64; n];
                    for q in 0..d {
                        let sq = s[(q, col)];
                        phi.iter_mut()
                            .zip(&v[q * n..(q + 1) * n])
                            .for_each(|(p, x)| *p += sq * x);
                    }
                    let lam = rayleigh(l, mass, &phi)?;
                    out.push((lam, phi));
                }
                return Ok(out);
            }
            if d + b > dmax {
                // Explicit restart from the b best Ritz vectors.
                let mut sel = Mat::<f64>::zeros(d, b);
                for c in 0..b {
                    for q in 0..d {
                        sel[(q, c)] = s[(q, d - b + c)];
                    }
                }
                matmul(
                    view_mut(&mut w, n, 0, b),
                    Accum::Replace,
                    view(&v, n, 0, d),
                    sel.as_ref(),
                    1.0,
                    Par::Seq,
                );
                break;
            }
            v[d * n..(d + b) * n].copy_from_slice(&w);
            for c in 0..b {
                for q in 0..b {
                    t[(d + q, d - b + c)] = r[c * b + q];
                }
            }
            d += b;
        }
    }
    Err(SolverError::NotConverged {
        iterations,
        residual: last_res,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn cycle(n: usize) -> SymmetricMatrix {
        let e: Vec<_> = (0..n).map(|i| (i, (i + 1) % n, 1.0)).collect();
        SymmetricMatrix::from_laplacian_edges(n, &e).expect("cycle")
    }

    fn grid(nx: usize, ny: usize) -> SymmetricMatrix {
        let mut e = Vec::new();
        for y in 0..ny {
            for x in 0..nx {
                let i = y * nx + x;
                if x + 1 < nx {
                    e.push((i, i + 1, 1.0));
                }
                if y + 1 < ny {
                    e.push((i, i + nx, 1.0));
                }
            }
        }
        SymmetricMatrix::from_laplacian_edges(nx * ny, &e).expect("grid")
    }

    fn path_eig(n: usize, j: usize) -> f64 {
        2.0 - 2.0 * (PI * j as f64 / n as f64).cos()
    }

    /// Sorted analytic grid eigenvalues (Neumann path ⊗ path).
    fn grid_eigs(nx: usize, ny: usize, count: usize) -> Vec<f64> {
        let mut all = Vec::new();
        for a in 0..nx.min(12) {
            for b in 0..ny.min(12) {
                all.push(path_eig(nx, a) + path_eig(ny, b));
            }
        }
        all.sort_by(f64::total_cmp);
        all.truncate(count);
        all
    }

    fn check_pairs(l: &SymmetricMatrix, mass: &[f64], pairs: &[(f64, Vec<f64>)], expected: &[f64]) {
        assert_eq!(pairs.len(), expected.len());
        for (i, ((lam, phi), ex)) in pairs.iter().zip(expected).enumerate() {
            assert!(
                (lam - ex).abs() < 1e-9 * (1.0 + ex.abs()),
                "pair {i}: {lam} vs {ex}"
            );
            let res = generalized_residual(l, mass, *lam, phi).expect("res");
            assert!(res < 1e-8, "pair {i}: residual {res:e}");
        }
        for (i, (_, a)) in pairs.iter().enumerate() {
            for (j, (_, b)) in pairs.iter().enumerate() {
                let dot = m_dot(mass, a, b);
                let want = if i == j { 1.0 } else { 0.0 };
                assert!(
                    (dot - want).abs() < 1e-9,
                    "M-orthonormality ({i},{j}): {dot}"
                );
            }
        }
        for w in pairs.windows(2) {
            assert!(w[0].0 <= w[1].0);
        }
    }

    #[test]
    fn cycle_eigenpairs_dense_and_krylov() {
        for n in [12usize, 1000, 4000] {
            let l = cycle(n);
            let mass = vec![1.0; n];
            let k = 4;
            let pairs = smallest_generalized_eigenpairs(&l, &mass, k, &EigenOptions::default())
                .expect("eig");
            // 0, λ1, λ1, λ2, λ2 (double eigenvalues).
            let expected: Vec<f64> = [0usize, 1, 1, 2, 2]
                .iter()
                .map(|&j| 2.0 - 2.0 * (2.0 * PI * j as f64 / n as f64).cos())
                .collect();
            check_pairs(&l, &mass, &pairs, &expected);
            // Constant first eigenvector.
            let c = 1.0 / (n as f64).sqrt();
            assert!(pairs[0].1.iter().all(|v| (v - c).abs() < 1e-7));
        }
    }

    #[test]
    fn grid_eigenpairs_match_analytic() {
        for (nx, ny) in [(9usize, 7usize), (60, 45), (40, 40)] {
            let l = grid(nx, ny);
            let mass = vec![1.0; nx * ny];
            let k = 5;
            let pairs = smallest_generalized_eigenpairs(&l, &mass, k, &EigenOptions::default())
                .expect("eig");
            check_pairs(&l, &mass, &pairs, &grid_eigs(nx, ny, k + 1));
        }
    }

    #[test]
    fn nonuniform_mass_is_m_orthonormal() {
        let (nx, ny) = (50, 30);
        let l = grid(nx, ny);
        let mass: Vec<f64> = (0..nx * ny)
            .map(|i| 0.5 + 0.25 * (hash_unit(i, 11) + 1.0))
            .collect();
        let pairs =
            smallest_generalized_eigenpairs(&l, &mass, 3, &EigenOptions::default()).expect("eig");
        assert!(pairs[0].0.abs() < 1e-9);
        for (lam, phi) in &pairs {
            assert!(generalized_residual(&l, &mass, *lam, phi).expect("r") < 1e-8);
        }
        for (i, (_, a)) in pairs.iter().enumerate() {
            for (j, (_, b)) in pairs.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((m_dot(&mass, a, b) - want).abs() < 1e-9);
            }
        }
        // Dense path agrees with the Krylov path on the same problem.
        let dense = smallest_generalized_eigenpairs(
            &l,
            &mass,
            3,
            &EigenOptions {
                dense_threshold: 2000,
                ..EigenOptions::default()
            },
        )
        .expect("dense");
        for ((a, _), (b, _)) in pairs.iter().zip(&dense) {
            assert!((a - b).abs() < 1e-10 * (1.0 + b.abs()));
        }
    }

    #[test]
    fn restarts_with_small_basis() {
        let l = cycle(2000);
        let mass = vec![1.0; 2000];
        let opts = EigenOptions {
            max_basis: Some(2 * 7),
            max_restarts: 500,
            ..EigenOptions::default()
        };
        let pairs = smallest_generalized_eigenpairs(&l, &mass, 2, &opts).expect("eig");
        let e1 = 2.0 - 2.0 * (2.0 * PI / 2000.0).cos();
        check_pairs(&l, &mass, &pairs, &[0.0, e1, e1]);
    }

    #[test]
    fn eigen_error_paths() {
        let l = cycle(400);
        let mass = vec![1.0; 400];
        let o = EigenOptions::default();
        assert!(matches!(
            smallest_generalized_eigenpairs(&l, &mass[1..], 2, &o),
            Err(SolverError::DimensionMismatch { .. })
        ));
        let mut bad = mass.clone();
        bad[7] = -1.0;
        assert_eq!(
            smallest_generalized_eigenpairs(&l, &bad, 2, &o).err(),
            Some(SolverError::InvalidMass { index: 7 })
        );
        assert_eq!(
            smallest_generalized_eigenpairs(&l, &mass, 400, &o).err(),
            Some(SolverError::TooManyEigenpairs {
                requested: 401,
                n: 400
            })
        );
        assert!(matches!(
            smallest_generalized_eigenpairs(
                &l,
                &mass,
                2,
                &EigenOptions {
                    tol: 0.0,
                    ..o.clone()
                }
            ),
            Err(SolverError::InvalidOption(_))
        ));
        // Indefinite L (Krylov and dense paths).
        let neg = l.add_diagonal(&vec![-1.0; 400]).expect("neg");
        assert_eq!(
            smallest_generalized_eigenpairs(&neg, &mass, 2, &o).err(),
            Some(SolverError::NotPositiveDefinite)
        );
        let small = cycle(10).add_diagonal(&[-1.0; 10]).expect("s");
        assert_eq!(
            smallest_generalized_eigenpairs(&small, &[1.0; 10], 2, &o).err(),
            Some(SolverError::NotPositiveDefinite)
        );
        // Iteration cap reached.
        let capped = EigenOptions {
            tol: 1e-15,
            max_basis: Some(14),
            max_restarts: 0,
            ..o
        };
        assert!(matches!(
            smallest_generalized_eigenpairs(&cycle(3000), &vec![1.0; 3000], 2, &capped),
            Err(SolverError::NotConverged { .. })
        ));
    }

    #[test]
    fn k_zero_and_tiny() {
        let l = cycle(3);
        let pairs = smallest_generalized_eigenpairs(&l, &[1.0; 3], 0, &EigenOptions::default())
            .expect("eig");
        assert_eq!(pairs.len(), 1);
        assert!(pairs[0].0.abs() < 1e-12);
        let pairs = smallest_generalized_eigenpairs(&l, &[1.0; 3], 2, &EigenOptions::default())
            .expect("eig");
        assert!((pairs[2].0 - 3.0).abs() < 1e-12);
    }
}
