//! Sparse symmetric linear algebra: symmetric matrices, sparse Cholesky
//! (factor once, solve many) and Dirichlet-constrained solves.
//!
//! This module knows nothing about meshes. It works on plain `n × n`
//! symmetric matrices given by triplets and wraps [`faer`]'s supernodal /
//! simplicial sparse Cholesky (supernodal from [`SUPERNODAL_MIN`] unknowns) with an AMD
//! fill-reducing ordering. All faer
//! calls run with [`faer::Par::Seq`]: callers parallelize at a higher level
//! (e.g. independent solves of a shared [`Cholesky`] across rayon tasks;
//! [`Cholesky`] and [`DirichletSolver`] are `Send + Sync`).

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky, supernodal,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use std::borrow::Cow;
use std::sync::Arc;
use thiserror::Error;

/// Errors of the sparse solver and eigen solver layers.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolverError {
    /// A vector or matrix had the wrong length / dimension.
    #[error("dimension mismatch: expected {expected}, found {found}")]
    DimensionMismatch {
        /// Expected length.
        expected: usize,
        /// Length that was provided.
        found: usize,
    },
    /// An index (triplet row/column or constrained index) is `>= n`.
    #[error("index {index} out of range for dimension {n}")]
    IndexOutOfRange {
        /// Offending index.
        index: usize,
        /// Matrix dimension.
        n: usize,
    },
    /// A matrix entry or input value is NaN or infinite.
    #[error("non-finite value at ({row}, {col})")]
    NonFinite {
        /// Row of the entry (or position in the input vector).
        row: usize,
        /// Column of the entry (0 for vectors).
        col: usize,
    },
    /// Full-storage input was not symmetric.
    #[error("matrix is not symmetric at ({row}, {col})")]
    NotSymmetric {
        /// Row of the first asymmetric entry found.
        row: usize,
        /// Column of the first asymmetric entry found.
        col: usize,
    },
    /// The matrix is not (numerically) positive definite: Cholesky met a
    /// non-positive pivot, or the factor is numerically singular.
    #[error("matrix is not positive definite (or is numerically singular)")]
    NotPositiveDefinite,
    /// The same index was constrained twice in a Dirichlet problem.
    #[error("index {index} is constrained more than once")]
    DuplicateConstraint {
        /// Index listed more than once.
        index: usize,
    },
    /// A connected block of free unknowns has no coupling to any constrained
    /// index and zero row sums, so the reduced system is singular.
    #[error("free index {vertex} lies in a component without constraints (singular system)")]
    UnconstrainedComponent {
        /// One free index of the offending component.
        vertex: usize,
    },
    /// A lumped mass entry is not finite and strictly positive.
    #[error("mass entry {index} is not finite and positive")]
    InvalidMass {
        /// Offending position in the mass vector.
        index: usize,
    },
    /// More eigenpairs were requested than the dimension allows.
    #[error("requested {requested} eigenpairs but the dimension is {n}")]
    TooManyEigenpairs {
        /// Number of eigenpairs requested (k + 1).
        requested: usize,
        /// Matrix dimension.
        n: usize,
    },
    /// An invalid option value was given.
    #[error("invalid option: {0}")]
    InvalidOption(&'static str),
    /// The iterative eigensolver did not reach the tolerance.
    #[error("eigensolver did not converge after {iterations} iterations (residual {residual:e})")]
    NotConverged {
        /// Number of block iterations performed.
        iterations: usize,
        /// Largest relative residual among the wanted pairs at exit.
        residual: f64,
    },
    /// A mixed-precision solve did not reach `f64` accuracy.
    #[error(
        "mixed-precision solve did not converge after {iterations} iterations (relative residual {residual:e})"
    )]
    SolveNotConverged {
        /// Iterations performed.
        iterations: usize,
        /// Relative residual at exit.
        residual: f64,
    },
    /// Workspace allocation failed.
    #[error("out of memory")]
    OutOfMemory,
    /// Other internal error reported by faer.
    #[error("internal linear algebra error: {0}")]
    Internal(String),
}

/// Sparse symmetric `n × n` matrix in compressed-column form with **full**
/// storage (both triangles stored, rows sorted within each column, no
/// duplicates).
#[derive(Debug, Clone, PartialEq)]
pub struct SymmetricMatrix {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
}

/// Builds a CSC matrix from (row, col, value) entries, summing duplicates.
/// Entries must already be validated (in range, finite).
/// Parallelism of the numeric factorization: sequential below 150 000 unknowns (threads cost
/// more than they save there), all rayon threads above — the field solve is the one big
/// sequential step of the pipeline, so nothing else competes for the cores then.
fn factor_par(n: usize) -> Par {
    if n >= 150_000 {
        Par::rayon(0)
    } else {
        Par::Seq
    }
}

fn build_csc(n: usize, entries: &[(usize, usize, f64)]) -> SymmetricMatrix {
    let mut count = vec![0usize; n + 1];
    for &(_, j, _) in entries {
        count[j + 1] += 1;
    }
    for j in 0..n {
        count[j + 1] += count[j];
    }
    let mut next = count.clone();
    let mut rows = vec![0usize; entries.len()];
    let mut vals = vec![0.0f64; entries.len()];
    for &(i, j, v) in entries {
        let p = next[j];
        rows[p] = i;
        vals[p] = v;
        next[j] += 1;
    }
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::with_capacity(entries.len());
    let mut values = Vec::with_capacity(entries.len());
    col_ptr.push(0);
    let mut scratch: Vec<(usize, f64)> = Vec::new();
    for j in 0..n {
        scratch.clear();
        scratch.extend(
            rows[count[j]..count[j + 1]]
                .iter()
                .copied()
                .zip(vals[count[j]..count[j + 1]].iter().copied()),
        );
        scratch.sort_unstable_by_key(|&(i, _)| i);
        for &(i, v) in &scratch {
            match row_idx.last() {
                Some(&last) if last == i && row_idx.len() > col_ptr[j] => {
                    if let Some(lv) = values.last_mut() {
                        *lv += v;
                    }
                }
                _ => {
                    row_idx.push(i);
                    values.push(v);
                }
            }
        }
        col_ptr.push(row_idx.len());
    }
    SymmetricMatrix {
        n,
        col_ptr,
        row_idx,
        values,
    }
}

fn check_entries(n: usize, entries: &[(usize, usize, f64)]) -> Result<(), SolverError> {
    for &(i, j, v) in entries {
        if i >= n {
            return Err(SolverError::IndexOutOfRange { index: i, n });
        }
        if j >= n {
            return Err(SolverError::IndexOutOfRange { index: j, n });
        }
        if !v.is_finite() {
            return Err(SolverError::NonFinite { row: i, col: j });
        }
    }
    Ok(())
}

fn check_len(expected: usize, found: usize) -> Result<(), SolverError> {
    if expected == found {
        Ok(())
    } else {
        Err(SolverError::DimensionMismatch { expected, found })
    }
}

/// Checks that a lumped mass vector has length `n` and positive finite entries.
pub(crate) fn check_mass(n: usize, mass: &[f64]) -> Result<(), SolverError> {
    check_len(n, mass.len())?;
    match mass.iter().position(|&m| !(m.is_finite() && m > 0.0)) {
        Some(index) => Err(SolverError::InvalidMass { index }),
        None => Ok(()),
    }
}

impl SymmetricMatrix {
    /// Builds a symmetric matrix from triplets giving **each unordered pair
    /// once**: an off-diagonal `(i, j, v)` adds `v` to both `(i, j)` and
    /// `(j, i)` (orientation may be mixed freely, e.g. the upper triangle, the
    /// lower triangle, or any mix); a diagonal `(i, i, v)` adds `v` once.
    /// Duplicates are summed.
    pub fn from_triangle_triplets(
        n: usize,
        triplets: &[(usize, usize, f64)],
    ) -> Result<Self, SolverError> {
        check_entries(n, triplets)?;
        let mut full = Vec::with_capacity(2 * triplets.len());
        for &(i, j, v) in triplets {
            full.push((i, j, v));
            if i != j {
                full.push((j, i, v));
            }
        }
        Ok(build_csc(n, &full))
    }

    /// Builds a symmetric matrix from triplets of the **full** matrix (both
    /// `(i, j)` and `(j, i)` given). Duplicates are summed; the result must be
    /// symmetric up to a relative tolerance of `1e-12`, otherwise
    /// [`SolverError::NotSymmetric`]. Tiny asymmetries are averaged away.
    pub fn from_full_triplets(
        n: usize,
        triplets: &[(usize, usize, f64)],
    ) -> Result<Self, SolverError> {
        check_entries(n, triplets)?;
        let mut m = build_csc(n, triplets);
        let t = m.transpose();
        // Same pattern and values (within tolerance) as the transpose.
        if t.col_ptr != m.col_ptr || t.row_idx != m.row_idx {
            let (row, col) = m.first_pattern_difference(&t);
            return Err(SolverError::NotSymmetric { row, col });
        }
        for j in 0..n {
            for p in m.col_ptr[j]..m.col_ptr[j + 1] {
                let (a, b) = (m.values[p], t.values[p]);
                if (a - b).abs() > 1e-12 * a.abs().max(b.abs()) {
                    return Err(SolverError::NotSymmetric {
                        row: m.row_idx[p],
                        col: j,
                    });
                }
                m.values[p] = 0.5 * (a + b);
            }
        }
        Ok(m)
    }

    /// [`SymmetricMatrix::from_laplacian_edges`] for `edges` of this matrix's pattern (e.g. the
    /// same edges re-weighted), filling the values into a copy of the pattern instead of
    /// building and sorting it again: the same matrix, bit for bit. `None` when the edges do
    /// not make exactly this pattern, or one is listed twice (whose sum the full build orders
    /// by its sort). Errors: an index out of range or a weight not finite.
    pub fn with_laplacian_weights(
        &self,
        edges: &[(usize, usize, f64)],
    ) -> Result<Option<Self>, SolverError> {
        let n = self.n;
        check_entries(n, edges)?;
        let slot = |col: usize, row: usize| -> Option<usize> {
            let (s, e) = (self.col_ptr[col], self.col_ptr[col + 1]);
            self.row_idx[s..e].binary_search(&row).ok().map(|k| s + k)
        };
        let mut diag = Vec::with_capacity(n);
        for j in 0..n {
            match slot(j, j) {
                Some(p) => diag.push(p),
                None => return Ok(None),
            }
        }
        let mut values = vec![0.0f64; self.values.len()];
        let mut written = vec![false; self.values.len()];
        let mut off = 0usize;
        for &(u, v, w) in edges {
            if u == v {
                continue;
            }
            for (a, b) in [(u, v), (v, u)] {
                let Some(p) = slot(a, b) else {
                    return Ok(None);
                };
                if std::mem::replace(&mut written[p], true) {
                    return Ok(None);
                }
                values[p] = -w;
                off += 1;
                values[diag[a]] += w;
            }
        }
        if off + n != self.values.len() {
            return Ok(None);
        }
        Ok(Some(SymmetricMatrix {
            n,
            col_ptr: self.col_ptr.clone(),
            row_idx: self.row_idx.clone(),
            values,
        }))
    }

    /// Builds the weighted graph Laplacian `L = D − W` from undirected edges
    /// `(u, v, w)` (each edge once; duplicates summed; self-loops ignored).
    /// `L` is positive semidefinite when all weights are positive.
    pub fn from_laplacian_edges(
        n: usize,
        edges: &[(usize, usize, f64)],
    ) -> Result<Self, SolverError> {
        check_entries(n, edges)?;
        // Straight into compressed columns (no triplet list): the diagonal first, then the
        // neighbours, each column sorted and its duplicates summed.
        let mut col_ptr = vec![0usize; n + 1];
        for &(u, v, _) in edges {
            if u != v {
                col_ptr[u + 1] += 1;
                col_ptr[v + 1] += 1;
            }
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j] + 1;
        }
        let total = col_ptr[n];
        let mut row_idx = vec![0usize; total];
        let mut values = vec![0.0f64; total];
        let mut next: Vec<usize> = col_ptr[..n].iter().map(|&p| p + 1).collect();
        for j in 0..n {
            row_idx[col_ptr[j]] = j;
        }
        for &(u, v, w) in edges {
            if u == v {
                continue;
            }
            for (a, b) in [(u, v), (v, u)] {
                let p = next[a];
                row_idx[p] = b;
                values[p] = -w;
                next[a] += 1;
                values[col_ptr[a]] += w;
            }
        }
        // Sort every column by row and merge duplicates, compacting in place.
        let mut scratch: Vec<(usize, f64)> = Vec::new();
        let mut out = 0usize;
        let mut start = 0usize;
        for j in 0..n {
            let end = col_ptr[j + 1];
            scratch.clear();
            scratch.extend(
                row_idx[start..end]
                    .iter()
                    .copied()
                    .zip(values[start..end].iter().copied()),
            );
            scratch.sort_unstable_by_key(|e| e.0);
            col_ptr[j] = out;
            let mut k = 0;
            while k < scratch.len() {
                let (i, mut x) = scratch[k];
                k += 1;
                while k < scratch.len() && scratch[k].0 == i {
                    x += scratch[k].1;
                    k += 1;
                }
                row_idx[out] = i;
                values[out] = x;
                out += 1;
            }
            start = end;
        }
        col_ptr[n] = out;
        row_idx.truncate(out);
        values.truncate(out);
        Ok(SymmetricMatrix {
            n,
            col_ptr,
            row_idx,
            values,
        })
    }

    /// The matrix of compressed columns `col_ptr`, `row_idx`, `values` (full storage: both
    /// triangles, rows strictly ascending within each column). Errors: inconsistent lengths or
    /// column pointers, an index out of range, unsorted or repeated rows, a non-finite value
    /// (symmetry is the caller's: it is not checked).
    pub(crate) fn from_sorted_columns(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        values: Vec<f64>,
    ) -> Result<Self, SolverError> {
        check_len(n + 1, col_ptr.len())?;
        check_len(row_idx.len(), values.len())?;
        check_len(col_ptr[n], row_idx.len())?;
        if col_ptr[0] != 0 || col_ptr.windows(2).any(|w| w[0] > w[1]) {
            return Err(SolverError::Internal("column pointers decrease".into()));
        }
        for j in 0..n {
            let col = &row_idx[col_ptr[j]..col_ptr[j + 1]];
            if let Some(&i) = col.iter().find(|&&i| i >= n) {
                return Err(SolverError::IndexOutOfRange { index: i, n });
            }
            if col.windows(2).any(|w| w[0] >= w[1]) {
                return Err(SolverError::Internal(format!("column {j} is not sorted")));
            }
            if let Some(k) = values[col_ptr[j]..col_ptr[j + 1]]
                .iter()
                .position(|v| !v.is_finite())
            {
                return Err(SolverError::NonFinite {
                    row: col[k],
                    col: j,
                });
            }
        }
        Ok(SymmetricMatrix {
            n,
            col_ptr,
            row_idx,
            values,
        })
    }

    /// Diagonal matrix with the given entries.
    pub fn from_diagonal(diag: &[f64]) -> Result<Self, SolverError> {
        let entries: Vec<_> = diag.iter().enumerate().map(|(i, &v)| (i, i, v)).collect();
        check_entries(diag.len(), &entries)?;
        Ok(build_csc(diag.len(), &entries))
    }

    /// Dimension `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Column pointers, row indices and values (full storage, rows sorted per column).
    #[cfg(test)]
    pub(crate) fn parts(&self) -> (&[usize], &[usize], &[f64]) {
        (&self.col_ptr, &self.row_idx, &self.values)
    }

    /// Number of stored entries (full storage, both triangles).
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Entry `(i, j)` (0 if not stored or out of range).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i >= self.n || j >= self.n {
            return 0.0;
        }
        let (rows, vals) = self.col(j);
        match rows.binary_search(&i) {
            Ok(p) => vals[p],
            Err(_) => 0.0,
        }
    }

    /// Row indices and values of column `j` (equal to row `j` by symmetry).
    /// Panics-free: an out-of-range `j` yields empty slices.
    pub fn col(&self, j: usize) -> (&[usize], &[f64]) {
        if j >= self.n {
            return (&[], &[]);
        }
        let r = self.col_ptr[j]..self.col_ptr[j + 1];
        (&self.row_idx[r.clone()], &self.values[r])
    }

    /// The diagonal as a dense vector.
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n).map(|j| self.get(j, j)).collect()
    }

    /// Sum of diagonal entries.
    pub fn trace(&self) -> f64 {
        self.diagonal().iter().sum()
    }

    /// Infinity norm (maximum absolute row sum).
    pub fn norm_inf(&self) -> f64 {
        (0..self.n)
            .map(|j| self.col(j).1.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// `y = A x`.
    pub fn mul_vec(&self, x: &[f64]) -> Result<Vec<f64>, SolverError> {
        let mut y = vec![0.0; self.n];
        self.mul_vec_into(x, &mut y)?;
        Ok(y)
    }

    /// `y = A x` into a caller-provided buffer (`x`, `y` of length `n`).
    pub fn mul_vec_into(&self, x: &[f64], y: &mut [f64]) -> Result<(), SolverError> {
        check_len(self.n, x.len())?;
        check_len(self.n, y.len())?;
        // Symmetric: (A x)_j = sum_i A_ij x_i over column j.
        for (j, yj) in y.iter_mut().enumerate() {
            let (rows, vals) = self.col(j);
            *yj = rows.iter().zip(vals).map(|(&i, &v)| v * x[i]).sum();
        }
        Ok(())
    }

    /// `A + diag(d)` (`d` of length `n`).
    pub fn add_diagonal(&self, d: &[f64]) -> Result<Self, SolverError> {
        check_len(self.n, d.len())?;
        if let Some(i) = d.iter().position(|v| !v.is_finite()) {
            return Err(SolverError::NonFinite { row: i, col: i });
        }
        let mut entries = self.triplets();
        entries.extend(d.iter().enumerate().map(|(i, &v)| (i, i, v)));
        Ok(build_csc(self.n, &entries))
    }

    /// This matrix with `w` added to the diagonal entry `(i, i)` (stored or not).
    pub fn with_diagonal_entry_added(&self, i: usize, w: f64) -> Result<Self, SolverError> {
        if i >= self.n {
            return Err(SolverError::IndexOutOfRange {
                index: i,
                n: self.n,
            });
        }
        if !w.is_finite() {
            return Err(SolverError::NonFinite { row: i, col: i });
        }
        let (a, b) = (self.col_ptr[i], self.col_ptr[i + 1]);
        match self.row_idx[a..b].binary_search(&i) {
            Ok(k) => {
                let mut out = self.clone();
                out.values[a + k] += w;
                Ok(out)
            }
            Err(_) => {
                let mut d = vec![0.0; self.n];
                d[i] = w;
                self.add_diagonal(&d)
            }
        }
    }

    /// All stored entries as full-storage triplets.
    pub fn triplets(&self) -> Vec<(usize, usize, f64)> {
        let mut out = Vec::with_capacity(self.nnz());
        for j in 0..self.n {
            let (rows, vals) = self.col(j);
            out.extend(rows.iter().zip(vals).map(|(&i, &v)| (i, j, v)));
        }
        out
    }

    /// Bi-Laplacian `L M⁻¹ L` for a symmetric `L` and a positive diagonal
    /// (lumped) mass vector `M`. The result is exactly symmetric (the lower
    /// triangle is computed and mirrored). Use it with [`DirichletSolver`] for
    /// bi-harmonic problems.
    pub fn bilaplacian(l: &SymmetricMatrix, mass: &[f64]) -> Result<Self, SolverError> {
        let n = l.n;
        check_mass(n, mass)?;
        let mut acc = vec![0.0f64; n];
        let mut mark = vec![usize::MAX; n];
        let mut touched: Vec<usize> = Vec::new();
        let mut entries: Vec<(usize, usize, f64)> = Vec::new();
        for j in 0..n {
            touched.clear();
            let (krows, kvals) = l.col(j);
            for (&k, &lkj) in krows.iter().zip(kvals) {
                let s = lkj / mass[k];
                let (irows, ivals) = l.col(k);
                // Only i >= j (lower triangle); rows are sorted.
                let start = irows.partition_point(|&i| i < j);
                for (&i, &lik) in irows[start..].iter().zip(&ivals[start..]) {
                    if mark[i] != j {
                        mark[i] = j;
                        acc[i] = 0.0;
                        touched.push(i);
                    }
                    acc[i] += lik * s;
                }
            }
            for &i in &touched {
                entries.push((i, j, acc[i]));
            }
        }
        Self::from_triangle_triplets(n, &entries)
    }

    /// Principal submatrix on `idx` (must be sorted ascending, unique, in
    /// range — guaranteed by callers in this crate).
    fn principal_submatrix(&self, idx: &[usize], local: &[usize]) -> Self {
        let m = idx.len();
        let mut col_ptr = Vec::with_capacity(m + 1);
        let mut row_idx = Vec::new();
        let mut values = Vec::new();
        col_ptr.push(0);
        for &j in idx {
            let (rows, vals) = self.col(j);
            for (&i, &v) in rows.iter().zip(vals) {
                let li = local[i];
                if li != usize::MAX {
                    row_idx.push(li);
                    values.push(v);
                }
            }
            col_ptr.push(row_idx.len());
        }
        SymmetricMatrix {
            n: m,
            col_ptr,
            row_idx,
            values,
        }
    }

    fn transpose(&self) -> Self {
        let mut entries = Vec::with_capacity(self.nnz());
        for j in 0..self.n {
            let (rows, vals) = self.col(j);
            entries.extend(rows.iter().zip(vals).map(|(&i, &v)| (j, i, v)));
        }
        build_csc(self.n, &entries)
    }

    fn first_pattern_difference(&self, other: &Self) -> (usize, usize) {
        for j in 0..self.n {
            let (a, _) = self.col(j);
            let (b, _) = other.col(j);
            if a != b {
                let row = a
                    .iter()
                    .zip(b)
                    .find(|(x, y)| x != y)
                    .map(|(x, _)| *x)
                    .or_else(|| a.get(b.len()).copied())
                    .or_else(|| b.get(a.len()).copied())
                    .unwrap_or(0);
                return (row, j);
            }
        }
        (0, 0)
    }

    /// Borrowed faer view (full storage, sorted, no duplicates).
    pub fn as_faer(&self) -> SparseColMatRef<'_, usize, f64> {
        let sym = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        SparseColMatRef::new(sym, &self.values)
    }
}

/// Deterministic pseudo-random value in `[-1, 1)` (splitmix64 hash).
pub(crate) fn hash_unit(i: usize, salt: u64) -> f64 {
    let mut z = (i as u64)
        .wrapping_add(salt.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// Condition-number lower bound above which a factor is reported as
/// numerically singular.
const SINGULAR_CONDITION: f64 = 1e14;

/// Precision of a [`Cholesky`] factor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// `f64` factor: solves are two triangular solves.
    Double,
    /// `f32` factor (half the memory of the factor, which dominates the pipeline's peak on
    /// big meshes, and a faster factorization) kept with the `f64` matrix: every solve runs
    /// conjugate gradients in `f64` preconditioned by the `f32` factor until the residual is
    /// at `f64` round-off level (a few iterations), so results match [`Precision::Double`].
    Mixed,
}

/// Unknowns from which [`Cholesky::factor`] uses [`Precision::Mixed`]: 1 500 000 (a mesh of
/// three million triangles), where the `f64` factor of a mesh Laplacian passes a gigabyte (2.46
/// GB at 3.1M vertices). Below it, harmonic fields factor the grounded Laplacian in `f64` beside
/// the search for the extrema and solve by the capacitance method: on armadillo.obj subdivided
/// to 933K vertices the field takes 3.8 s instead of 4.6–5.1 s with the mixed factor (which
/// solves by iteration, too slow for several right-hand sides, so it waits for the extrema),
/// peak 1.2 GB.
pub const MIXED_PRECISION_MIN: usize = 1_500_000;

/// Relative residual at which mixed-precision solves stop.
const MIXED_TOLERANCE: f64 = 1e-14;

/// Iteration cap of mixed-precision solves (each is one pair of `f32` triangular solves).
const MIXED_MAX_ITERATIONS: usize = 60;

#[derive(Debug)]
enum Factor {
    Double(Vec<f64>),
    Mixed {
        values: Vec<f32>,
        a: SymmetricMatrix,
        /// The `f64` factor, made only if a solve does not converge with the `f32` one.
        fallback: std::sync::OnceLock<Result<Vec<f64>, SolverError>>,
    },
}

/// Numeric `f64` factorization of `a` for `symbolic`.
fn numeric_f64(
    symbolic: &SymbolicCholesky<usize>,
    a: &SymmetricMatrix,
) -> Result<Vec<f64>, SolverError> {
    let par = factor_par(a.n);
    let mut values = vec![0.0f64; symbolic.len_val()];
    let req = symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default());
    let mut buf = mem_buffer(req)?;
    // The low-level API reports the *dense* `LltError` (only `NonPositivePivot`).
    symbolic
        .factorize_numeric_llt::<f64>(
            &mut values,
            a.as_faer(),
            Side::Lower,
            LltRegularization::default(),
            par,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .map_err(|_| SolverError::NotPositiveDefinite)?;
    Ok(values)
}

/// Sparse Cholesky factor `A = P^T L L^T P` (AMD ordering), computed once and
/// reused for any number of right-hand sides.
#[derive(Debug)]
pub struct Cholesky {
    n: usize,
    /// `‖A‖∞` of the factored matrix (for [`Cholesky::check_condition`]).
    norm: f64,
    /// `None` only for `n == 0`. Shared (not copied) by [`Cholesky::refactor_owned`] factors
    /// of matrices with the same pattern.
    symbolic: Option<Arc<Symbolic>>,
    factor: Factor,
}

/// Whether a factorization reuses a symbolic analysis, or keeps its pattern for reuse.
enum Reuse {
    /// Analyse, and do not keep the pattern.
    No,
    /// Analyse, and keep the pattern.
    Keep,
    /// Reuse this analysis (made for the same pattern).
    Shared(Arc<Symbolic>),
}

/// A symbolic analysis and, for factors meant to be refactored, the sparsity pattern
/// `(col_ptr, row_idx)` of the matrix it was made for (so a matrix can be checked to have
/// the same pattern before the analysis is reused; not kept otherwise, it can be large).
#[derive(Debug)]
struct Symbolic {
    cholesky: SymbolicCholesky<usize>,
    pattern: Option<(Vec<usize>, Vec<usize>)>,
}

impl Symbolic {
    /// Whether this analysis was kept for `a`'s pattern (so it can factor `a`).
    fn is_for(&self, a: &SymmetricMatrix) -> bool {
        self.pattern
            .as_ref()
            .is_some_and(|(c, r)| *c == a.col_ptr && *r == a.row_idx)
    }
}

/// Unknowns from which the supernodal factorization is used whatever faer's own rule (its
/// flops per factor entry) would pick. Measured (quiet machine, AMD ordering, symbolic +
/// numeric, best of 30): 5261 unknowns (cactus.off) simplicial 1.73 + 4.52 ms, supernodal
/// 1.40 + 3.70; 10044 (rocker-arm.obj) 3.23 + 8.90 against 2.68 + 6.56; 14587
/// (armadillo.obj) 5.98 + 23.04 against 3.91 + 12.97 — all three where faer picks the
/// simplicial one; 2304 (torus.obj) 0.62 + 1.70 against 0.37 + 1.36; but 250 (bob_small.ply)
/// 0.06 + 0.08 against 0.06 + 0.12 (the chart maps' systems are of that size; from 400 or
/// 800 unknowns instead, horse.ply's chart maps took 115–120 ms instead of 111).
pub const SUPERNODAL_MIN: usize = 1500;

/// The symbolic analysis of `a`'s pattern with the fill-reducing ordering `perm` (minimum
/// degree when `None`); with the pattern kept when `keep`; supernodal from
/// [`SUPERNODAL_MIN`] unknowns.
fn symbolic_of(
    a: &SymmetricMatrix,
    perm: Option<&[usize]>,
    keep: bool,
) -> Result<Symbolic, SolverError> {
    let n = a.n;
    let perm = perm.filter(|p| p.len() == n);
    let inverse: Option<Vec<usize>> = perm.map(|p| {
        let mut inv = vec![0usize; n];
        for (k, &v) in p.iter().enumerate() {
            inv[v] = k;
        }
        inv
    });
    let ordering = match (perm, &inverse) {
        (Some(p), Some(inv)) => {
            SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(p, inv, n))
        }
        _ => SymmetricOrdering::Amd,
    };
    Ok(Symbolic {
        cholesky: factorize_symbolic_cholesky(
            a.as_faer().symbolic(),
            Side::Lower,
            ordering,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: if n >= SUPERNODAL_MIN {
                    SupernodalThreshold::FORCE_SUPERNODAL
                } else {
                    SupernodalThreshold::AUTO
                },
                ..Default::default()
            },
        )
        .map_err(|e| SolverError::Internal(format!("{e:?}")))?,
        pattern: keep.then(|| (a.col_ptr.clone(), a.row_idx.clone())),
    })
}

/// The symbolic Cholesky analysis of a sparsity pattern, made before the matrix's values
/// are known (a mesh Laplacian's pattern is its connectivity: analysed on one core while the
/// weights are computed on the other); `Cholesky::factor_analysed_unchecked` factors a
/// matrix of exactly that pattern with it. Made by [`Cholesky::analyse`].
#[derive(Clone, Debug)]
pub struct Analysis(Arc<Symbolic>);

fn mem_buffer(req: StackReq) -> Result<MemBuffer, SolverError> {
    MemBuffer::try_new(req).map_err(|_| SolverError::OutOfMemory)
}

impl Cholesky {
    /// Factors a symmetric positive definite matrix (symbolic analysis with
    /// AMD ordering, then numeric factorization, sequential below 150 000 unknowns), in
    /// [`Precision::Mixed`] from [`MIXED_PRECISION_MIN`] unknowns on, else in `f64`.
    ///
    /// Returns [`SolverError::NotPositiveDefinite`] if a non-positive pivot
    /// is met, or if a cheap condition estimate (one extra solve) exceeds
    /// `1e14`, i.e. the matrix is numerically singular (e.g. a Laplacian
    /// without constraints).
    pub fn factor(a: &SymmetricMatrix) -> Result<Self, SolverError> {
        Self::factor_cow(Cow::Borrowed(a), Self::auto_precision(a), None)
    }

    fn auto_precision(a: &SymmetricMatrix) -> Precision {
        if a.n >= MIXED_PRECISION_MIN {
            Precision::Mixed
        } else {
            Precision::Double
        }
    }

    /// [`Cholesky::factor`] taking the matrix (kept by mixed-precision factors, dropped
    /// otherwise).
    pub fn factor_owned(a: SymmetricMatrix) -> Result<Self, SolverError> {
        let precision = Self::auto_precision(&a);
        Self::factor_cow(Cow::Owned(a), precision, None)
    }

    /// Factors `a` in the given precision (see [`Cholesky::factor`]).
    pub fn factor_with(a: SymmetricMatrix, precision: Precision) -> Result<Self, SolverError> {
        Self::factor_cow(Cow::Owned(a), precision, None)
    }

    /// [`Cholesky::factor_owned`] with a fill-reducing ordering given by the caller
    /// (`perm[k]` is the unknown numbered `k`; ignored unless it has length `n`) instead of
    /// approximate minimum degree.
    pub fn factor_ordered(a: SymmetricMatrix, perm: &[usize]) -> Result<Self, SolverError> {
        let precision = Self::auto_precision(&a);
        Self::factor_cow(Cow::Owned(a), precision, Some(perm))
    }

    /// [`Cholesky::factor_ordered`] without the condition check (`perm` `None` or of another
    /// length: minimum degree): run [`Cholesky::check_condition`] before trusting solutions.
    pub(crate) fn factor_ordered_unchecked(
        a: SymmetricMatrix,
        perm: Option<&[usize]>,
    ) -> Result<Self, SolverError> {
        let precision = Self::auto_precision(&a);
        Self::factor_reusing(Cow::Owned(a), precision, perm, Reuse::No, false)
    }

    /// The factorization; a borrowed matrix is copied only when a mixed-precision factor
    /// keeps it.
    fn factor_cow(
        a: Cow<'_, SymmetricMatrix>,
        precision: Precision,
        perm: Option<&[usize]>,
    ) -> Result<Self, SolverError> {
        Self::factor_reusing(a, precision, perm, Reuse::No, true)
    }

    /// The symbolic analysis of `pattern` (its values do not matter) with the fill-reducing
    /// ordering `perm` (minimum degree when `None`), for `Cholesky::factor_analysed_unchecked`.
    pub fn analyse(
        pattern: &SymmetricMatrix,
        perm: Option<&[usize]>,
    ) -> Result<Analysis, SolverError> {
        Ok(Analysis(Arc::new(symbolic_of(pattern, perm, true)?)))
    }

    /// Factors `a` with `analysis` — the same factor as [`Cholesky::factor_ordered_unchecked`]
    /// with the analysis's ordering — without the condition check. `None` (nothing factored)
    /// when `a`'s pattern is not the analysed one.
    pub(crate) fn factor_analysed_unchecked(
        a: SymmetricMatrix,
        analysis: &Analysis,
    ) -> Option<Result<Self, SolverError>> {
        if !analysis.0.is_for(&a) || a.n == 0 {
            return None;
        }
        let precision = Self::auto_precision(&a);
        Some(Self::factor_reusing(
            Cow::Owned(a),
            precision,
            None,
            Reuse::Shared(Arc::clone(&analysis.0)),
            false,
        ))
    }

    /// [`Cholesky::factor_owned`], keeping the matrix's pattern so that
    /// [`Cholesky::refactor_owned`] can reuse the symbolic analysis.
    pub fn factor_reusable(a: SymmetricMatrix) -> Result<Self, SolverError> {
        let precision = Self::auto_precision(&a);
        Self::factor_reusing(Cow::Owned(a), precision, None, Reuse::Keep, true)
    }

    /// [`Cholesky::factor_reusable`] of `a`, reusing this factor's symbolic analysis
    /// (ordering and elimination structure) when this factor was made by
    /// [`Cholesky::factor_reusable`] (or this function) for exactly `a`'s pattern, else
    /// analysing `a` afresh. The analysis depends on the pattern only, so the factor is the
    /// same, bit for bit, as a fresh [`Cholesky::factor_owned`] of `a`.
    pub fn refactor_owned(&self, a: SymmetricMatrix) -> Result<Self, SolverError> {
        self.refactor_owned_checked(a, true)
    }

    /// [`Cholesky::refactor_owned`], with the condition check ([`Cholesky::check_condition`],
    /// one solve) only when `check` is set.
    fn refactor_owned_checked(&self, a: SymmetricMatrix, check: bool) -> Result<Self, SolverError> {
        let precision = Self::auto_precision(&a);
        let reuse = match &self.symbolic {
            Some(s) if a.n == self.n && s.is_for(&a) => Reuse::Shared(Arc::clone(s)),
            _ => Reuse::Keep,
        };
        Self::factor_reusing(Cow::Owned(a), precision, None, reuse, check)
    }

    /// The factorization, with the symbolic analysis `reuse` (of `a`'s pattern) when given.
    /// With the condition check ([`Cholesky::check_condition`]) when `check` is set.
    fn factor_reusing(
        a: Cow<'_, SymmetricMatrix>,
        precision: Precision,
        perm: Option<&[usize]>,
        reuse: Reuse,
        check: bool,
    ) -> Result<Self, SolverError> {
        let n = a.n;
        let perm = perm.filter(|p| p.len() == n);
        if n == 0 {
            return Ok(Self {
                n,
                norm: 0.0,
                symbolic: None,
                factor: Factor::Double(Vec::new()),
            });
        }
        let t_sym = std::time::Instant::now();
        let shared = match reuse {
            Reuse::Shared(s) => s,
            Reuse::No | Reuse::Keep => {
                Arc::new(symbolic_of(&a, perm, matches!(reuse, Reuse::Keep))?)
            }
        };
        let symbolic = &shared.cholesky;
        let t_sym = t_sym.elapsed().as_secs_f64();
        let par = factor_par(n);
        let norm = a.norm_inf();
        let nnz_a = a.nnz();
        let debug_on = std::env::var_os("TOPCHART_DEBUG").is_some();
        let ordering = if perm.is_some() { "given" } else { "AMD" };
        let debug = |bytes: usize, scratch: usize| {
            if debug_on {
                eprintln!(
                    "cholesky: n {n}, nnz(A) {nnz_a}, nnz(L) {} ({} MB), scratch {} MB, {precision:?}, \
                     {ordering} ordering, symbolic analysis {t_sym:.3} s",
                    symbolic.len_val(),
                    (symbolic.len_val() * bytes) >> 20,
                    scratch >> 20
                );
            }
        };
        let factor = match precision {
            Precision::Double => {
                if debug_on {
                    let req =
                        symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default());
                    debug(8, req.unaligned_bytes_required());
                }
                Factor::Double(numeric_f64(symbolic, &a)?)
            }
            Precision::Mixed => {
                let mut values = vec![0.0f32; symbolic.len_val()];
                let a32: Vec<f32> = a.values.iter().map(|&v| v as f32).collect();
                let mat32 = SparseColMatRef::new(a.as_faer().symbolic(), &a32);
                let req = symbolic.factorize_numeric_llt_scratch::<f32>(par, Default::default());
                debug(4, req.unaligned_bytes_required());
                let mut buf = mem_buffer(req)?;
                let ok = symbolic
                    .factorize_numeric_llt::<f32>(
                        &mut values,
                        mat32,
                        Side::Lower,
                        LltRegularization::default(),
                        par,
                        MemStack::new(&mut buf),
                        Default::default(),
                    )
                    .is_ok()
                    && values.iter().all(|v| v.is_finite());
                drop((buf, a32));
                if ok {
                    Factor::Mixed {
                        values,
                        a: a.into_owned(),
                        fallback: std::sync::OnceLock::new(),
                    }
                } else {
                    // Too ill-conditioned for f32 pivots (or not positive definite,
                    // which the f64 factorization then reports).
                    drop(values);
                    Factor::Double(numeric_f64(symbolic, &a)?)
                }
            }
        };
        let chol = Self {
            n,
            norm,
            symbolic: Some(shared),
            factor,
        };
        if check {
            chol.check_condition()?;
        }
        Ok(chol)
    }

    /// Cheap singularity detection, one solve: `‖A‖ ‖A⁻¹ b‖ / ‖b‖` (a lower bound on
    /// `cond∞(A)`, exact for an M-matrix such as a Dirichlet Laplacian block, whose inverse
    /// is positive) above `1e14` → [`SolverError::NotPositiveDefinite`]. Every factorization
    /// runs it, except the unchecked constructors' ([`DirichletSolver::with_full_ordering_unchecked`],
    /// [`GroundedSolver::new_unchecked`](crate::field::grounded::GroundedSolver::new_unchecked)),
    /// whose callers run it beside their first solve.
    pub(crate) fn check_condition(&self) -> Result<(), SolverError> {
        let b: Vec<f64> = (0..self.n).map(|i| 1.0 + 0.5 * hash_unit(i, 7)).collect();
        let x = self.solve(&b)?;
        let xmax = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let bmax = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let est = self.norm * xmax / bmax;
        if !est.is_finite() || est > SINGULAR_CONDITION {
            return Err(SolverError::NotPositiveDefinite);
        }
        Ok(())
    }

    /// The factor's precision.
    pub fn precision(&self) -> Precision {
        match self.factor {
            Factor::Double(_) => Precision::Double,
            Factor::Mixed { .. } => Precision::Mixed,
        }
    }

    /// Dimension `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Solves `A x = rhs` in place (`rhs` of length `n`).
    pub fn solve_in_place(&self, rhs: &mut [f64]) -> Result<(), SolverError> {
        self.solve_many_in_place(rhs, 1)
    }

    /// Returns `A⁻¹ rhs`.
    pub fn solve(&self, rhs: &[f64]) -> Result<Vec<f64>, SolverError> {
        let mut x = rhs.to_vec();
        self.solve_in_place(&mut x)?;
        Ok(x)
    }

    /// The entries `(A⁻¹)_{ij}` for `i`, `j` in `idx`, row-major `m × m` (`m = idx.len()`).
    /// With `A = Pᵀ L Lᵀ P`, `(A⁻¹)_{ij} = y_iᵀ y_j` for the forward solves
    /// `y_i = L⁻¹ P e_i` — and `L⁻¹ P e_i` is zero off the path from `e_i`'s position to the
    /// root of the elimination tree, so each costs the few (super)nodes on that path, not a
    /// solve. A mixed-precision factor solves for the unit columns instead. Errors: an index
    /// out of range.
    pub fn inverse_block(&self, idx: &[usize]) -> Result<Vec<f64>, SolverError> {
        let (n, m) = (self.n, idx.len());
        if let Some(&i) = idx.iter().find(|&&i| i >= n) {
            return Err(SolverError::IndexOutOfRange { index: i, n });
        }
        let Some(symbolic) = self.symbolic.as_deref().map(|s| &s.cholesky) else {
            return Ok(vec![0.0; m * m]);
        };
        let values = match &self.factor {
            Factor::Double(values) => values,
            Factor::Mixed { .. } => {
                let mut g = vec![0.0f64; n * m];
                for (k, &i) in idx.iter().enumerate() {
                    g[k * n + i] = 1.0;
                }
                self.solve_many_in_place(&mut g, m)?;
                let mut out = vec![0.0f64; m * m];
                for (a, &i) in idx.iter().enumerate() {
                    for b in 0..m {
                        out[a * m + b] = g[b * n + i];
                    }
                }
                return Ok(out);
            }
        };
        let position = |i: usize| symbolic.perm().map_or(i, |p| p.arrays().1[i]);
        // Each forward solve in a dense scratch vector, kept as its non-zeros in ascending
        // position (the path visits positions in ascending order).
        let mut x = vec![0.0f64; n];
        let mut ys: Vec<Vec<(usize, f64)>> = Vec::with_capacity(m);
        for &i in idx {
            let k = position(i);
            x[k] = 1.0;
            let mut y: Vec<(usize, f64)> = Vec::new();
            match symbolic.raw() {
                SymbolicCholeskyRaw::Supernodal(sym) => {
                    let llt = supernodal::SupernodalLltRef::<'_, usize, f64>::new(sym, values);
                    let begin = sym.supernode_begin();
                    // The supernode holding position `k`.
                    let mut s = begin.partition_point(|&b| b <= k).saturating_sub(1);
                    loop {
                        let sn = llt.supernode(s);
                        let (start, l) = (sn.start(), sn.val());
                        let size = l.ncols();
                        let pattern = sn.pattern();
                        for j in 0..size {
                            let xj = x[start + j] / l[(j, j)];
                            x[start + j] = xj;
                            if xj != 0.0 {
                                for r in j + 1..size {
                                    x[start + r] -= l[(r, j)] * xj;
                                }
                                for (r, &row) in pattern.iter().enumerate() {
                                    x[row] -= l[(size + r, j)] * xj;
                                }
                            }
                        }
                        for j in start..start + size {
                            y.push((j, x[j]));
                            x[j] = 0.0;
                        }
                        let Some(&up) = pattern.iter().min() else {
                            break;
                        };
                        s = begin.partition_point(|&b| b <= up).saturating_sub(1);
                    }
                }
                SymbolicCholeskyRaw::Simplicial(sym) => {
                    let (col_ptr, row_idx) = (sym.col_ptr(), sym.row_idx());
                    let mut j = k;
                    loop {
                        let (lo, hi) = (col_ptr[j], col_ptr[j + 1]);
                        // The diagonal entry leads its column.
                        let xj = x[j] / values[lo];
                        x[j] = 0.0;
                        y.push((j, xj));
                        let mut up = usize::MAX;
                        for p in lo + 1..hi {
                            x[row_idx[p]] -= values[p] * xj;
                            up = up.min(row_idx[p]);
                        }
                        if up == usize::MAX {
                            break;
                        }
                        j = up;
                    }
                }
            }
            ys.push(y);
        }
        // Sparse dot products of the paths (both ascending).
        let dot = |a: &[(usize, f64)], b: &[(usize, f64)]| {
            let (mut p, mut q, mut sum) = (0, 0, 0.0f64);
            while p < a.len() && q < b.len() {
                match a[p].0.cmp(&b[q].0) {
                    std::cmp::Ordering::Less => p += 1,
                    std::cmp::Ordering::Greater => q += 1,
                    std::cmp::Ordering::Equal => {
                        sum += a[p].1 * b[q].1;
                        p += 1;
                        q += 1;
                    }
                }
            }
            sum
        };
        let mut out = vec![0.0f64; m * m];
        for a in 0..m {
            for b in a..m {
                let v = dot(&ys[a], &ys[b]);
                out[a * m + b] = v;
                out[b * m + a] = v;
            }
        }
        Ok(out)
    }

    /// Solves for `ncols` right-hand sides stored column-major in `rhs`
    /// (length `n * ncols`), in place, in one blocked pass.
    pub fn solve_many_in_place(&self, rhs: &mut [f64], ncols: usize) -> Result<(), SolverError> {
        check_len(self.n.saturating_mul(ncols), rhs.len())?;
        if self.n == 0 || ncols == 0 {
            return Ok(());
        }
        let mat = MatMut::from_column_major_slice_mut(rhs, self.n, ncols);
        self.solve_mat_in_place(mat)
    }

    /// Solves `A X = B` in place for a faer matrix `B` with `n` rows.
    pub fn solve_mat_in_place(&self, mut rhs: MatMut<'_, f64>) -> Result<(), SolverError> {
        check_len(self.n, rhs.nrows())?;
        let Some(symbolic) = self.symbolic.as_deref().map(|s| &s.cholesky) else {
            return Ok(());
        };
        if rhs.ncols() == 0 {
            return Ok(());
        }
        match &self.factor {
            Factor::Double(values) => {
                let req = symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq);
                let mut buf = mem_buffer(req)?;
                LltRef::<'_, usize, f64>::new(symbolic, values).solve_in_place_with_conj(
                    Conj::No,
                    rhs,
                    Par::Seq,
                    MemStack::new(&mut buf),
                );
            }
            Factor::Mixed {
                values,
                a,
                fallback,
            } => {
                let req = symbolic.solve_in_place_scratch::<f32>(1, Par::Seq);
                let mut buf = mem_buffer(req)?;
                let llt = LltRef::<'_, usize, f32>::new(symbolic, values);
                let mut z32 = vec![0.0f32; self.n];
                // z = M⁻¹ r with the f32 factor.
                let mut precondition = |r: &[f64], z: &mut [f64]| {
                    for (a, &b) in z32.iter_mut().zip(r) {
                        *a = b as f32;
                    }
                    llt.solve_in_place_with_conj(
                        Conj::No,
                        MatMut::from_column_major_slice_mut(&mut z32, self.n, 1),
                        Par::Seq,
                        MemStack::new(&mut buf),
                    );
                    for (a, &b) in z.iter_mut().zip(&z32) {
                        *a = b as f64;
                    }
                };
                let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
                let n = self.n;
                let (mut r, mut z, mut p, mut ap) =
                    (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                for j in 0..rhs.ncols() {
                    let b: Vec<f64> = (0..n).map(|i| rhs[(i, j)]).collect();
                    let bnorm = dot(&b, &b).sqrt();
                    let mut x = vec![0.0; n];
                    if bnorm > 0.0 {
                        r.copy_from_slice(&b);
                        precondition(&r, &mut z);
                        p.copy_from_slice(&z);
                        let mut rz = dot(&r, &z);
                        let mut converged = false;
                        let mut iterations = 0;
                        for _ in 0..MIXED_MAX_ITERATIONS {
                            iterations += 1;
                            a.mul_vec_into(&p, &mut ap)?;
                            let pap = dot(&p, &ap);
                            if !(pap > 0.0) {
                                break;
                            }
                            let alpha = rz / pap;
                            for i in 0..n {
                                x[i] += alpha * p[i];
                                r[i] -= alpha * ap[i];
                            }
                            if dot(&r, &r).sqrt() <= MIXED_TOLERANCE * bnorm {
                                converged = true;
                                break;
                            }
                            precondition(&r, &mut z);
                            let rz_next = dot(&r, &z);
                            let beta = rz_next / rz;
                            rz = rz_next;
                            for i in 0..n {
                                p[i] = z[i] + beta * p[i];
                            }
                        }
                        if std::env::var_os("TOPCHART_DEBUG").is_some() {
                            eprintln!(
                                "mixed solve: {iterations} iterations, residual {:e}",
                                dot(&r, &r).sqrt() / bnorm
                            );
                        }
                        // Round-off can stall the last digits: accept a residual within
                        // a thousand times the target; else (a matrix too ill-conditioned
                        // for an f32 preconditioner) solve with an f64 factor, made once.
                        if !converged && dot(&r, &r).sqrt() > 1e3 * MIXED_TOLERANCE * bnorm {
                            let f64_values = fallback
                                .get_or_init(|| numeric_f64(symbolic, a))
                                .as_ref()
                                .map_err(Clone::clone)?;
                            x.copy_from_slice(&b);
                            let req = symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
                            let mut buf64 = mem_buffer(req)?;
                            LltRef::<'_, usize, f64>::new(symbolic, f64_values)
                                .solve_in_place_with_conj(
                                    Conj::No,
                                    MatMut::from_column_major_slice_mut(&mut x, n, 1),
                                    Par::Seq,
                                    MemStack::new(&mut buf64),
                                );
                        }
                    }
                    for (i, v) in x.into_iter().enumerate() {
                        rhs[(i, j)] = v;
                    }
                }
            }
        }
        Ok(())
    }
}

/// Dirichlet solver for `L x = b` with prescribed values at constrained
/// indices: the free block `L_FF` is factored once in [`DirichletSolver::new`];
/// each [`DirichletSolver::solve`] is then two triangular solves.
///
/// `L` must be symmetric, and `L_FF` positive definite (true for a graph
/// Laplacian with positive weights when every connected component has at
/// least one constraint, and for the bi-Laplacian `L M⁻¹ L` likewise).
#[derive(Debug)]
pub struct DirichletSolver {
    n: usize,
    constrained: Vec<usize>,
    free: Vec<usize>,
    /// Coupling `L_FC` as (free local, constrained local, value).
    coupling: Vec<(usize, usize, f64)>,
    factor: Cholesky,
}

impl DirichletSolver {
    /// Eliminates the `constrained` indices and factors the free block.
    ///
    /// Errors: an index `>= n` → [`SolverError::IndexOutOfRange`]; an index
    /// listed twice → [`SolverError::DuplicateConstraint`] (duplicates are
    /// rejected, not merged, so that conflicting values cannot be given);
    /// a free component with no coupling to a constraint and zero row sums →
    /// [`SolverError::UnconstrainedComponent`]; otherwise a non-PD free block
    /// → [`SolverError::NotPositiveDefinite`]. Having no free index at all is
    /// valid (solves just return the constrained values).
    pub fn new(l: &SymmetricMatrix, constrained: &[usize]) -> Result<Self, SolverError> {
        Self::with_positions(l, constrained, None)
    }

    /// [`DirichletSolver::new`] for a matrix whose unknown `i` sits at `positions[i]` (a mesh
    /// Laplacian): large free blocks are then ordered by
    /// [`super::ordering::coordinate_nested_dissection`] instead of minimum degree.
    pub fn with_positions(
        l: &SymmetricMatrix,
        constrained: &[usize],
        positions: Option<&[[f64; 3]]>,
    ) -> Result<Self, SolverError> {
        Self::build(l, constrained, |sub, free| {
            match positions.filter(|p| p.len() == l.n) {
                Some(pos) if free.len() >= super::ordering::COORDINATE_ORDERING_MIN => {
                    let fpos: Vec<[f64; 3]> = free.iter().map(|&f| pos[f]).collect();
                    let t = std::time::Instant::now();
                    let perm = super::ordering::coordinate_nested_dissection(
                        &fpos,
                        super::ordering::Adjacency {
                            col_ptr: &sub.col_ptr,
                            row_idx: &sub.row_idx,
                        },
                    );
                    if std::env::var_os("TOPCHART_DEBUG").is_some() {
                        eprintln!("coordinate ordering {:.3} s", t.elapsed().as_secs_f64());
                    }
                    match perm {
                        Some(p) => Cholesky::factor_ordered(sub, &p),
                        None => Cholesky::factor_owned(sub),
                    }
                }
                _ => Cholesky::factor_owned(sub),
            }
        })
    }

    /// [`DirichletSolver::new`] ordered by `ordering`, a fill-reducing ordering of the whole
    /// of `l` (`ordering[k]` is the index numbered `k`, e.g. from
    /// [`super::ordering::fill_ordering`], computed before the constraints were known)
    /// restricted to the free indices; approximate minimum degree when its length is not
    /// `n`. Without the condition check of [`Cholesky::factor`]: run
    /// [`DirichletSolver::check_condition`] (e.g. beside the first solve) before trusting a
    /// solution.
    pub(crate) fn with_full_ordering_unchecked(
        l: &SymmetricMatrix,
        constrained: &[usize],
        ordering: &[usize],
    ) -> Result<Self, SolverError> {
        Self::build(l, constrained, |sub, free| {
            let perm: Option<Vec<usize>> = (ordering.len() == l.n).then(|| {
                let mut local = vec![usize::MAX; l.n];
                for (k, &f) in free.iter().enumerate() {
                    local[f] = k;
                }
                // Each free index once (a repeated entry is dropped: then the length is
                // short and minimum degree is used).
                ordering
                    .iter()
                    .filter_map(|&v| {
                        let k = local.get_mut(v)?;
                        let out = (*k != usize::MAX).then_some(*k);
                        *k = usize::MAX;
                        out
                    })
                    .collect()
            });
            let precision = Cholesky::auto_precision(&sub);
            Cholesky::factor_reusing(
                Cow::Owned(sub),
                precision,
                perm.as_deref(),
                Reuse::No,
                false,
            )
        })
    }

    /// The condition check that [`DirichletSolver::new`] runs and
    /// [`DirichletSolver::with_full_ordering_unchecked`] leaves out: one solve;
    /// [`SolverError::NotPositiveDefinite`] when the free block is numerically singular.
    pub(crate) fn check_condition(&self) -> Result<(), SolverError> {
        self.factor.check_condition()
    }

    /// [`DirichletSolver::new`], keeping what [`DirichletSolver::refactor`] needs to reuse
    /// the symbolic analysis of the free block.
    pub fn new_reusable(l: &SymmetricMatrix, constrained: &[usize]) -> Result<Self, SolverError> {
        Self::build(l, constrained, |sub, _| Cholesky::factor_reusable(sub))
    }

    /// [`DirichletSolver::new`] for `l` with this solver's constraints, reusing the symbolic
    /// analysis of the free block when this solver was made by
    /// [`DirichletSolver::new_reusable`] (or this function) and `l`'s free block has the
    /// same pattern (e.g. new weights on the same edges). The result is the same, bit for
    /// bit, as [`DirichletSolver::new`] would give; only the analysis is saved.
    pub fn refactor(&self, l: &SymmetricMatrix) -> Result<Self, SolverError> {
        Self::build(l, &self.constrained, |sub, _| {
            self.factor.refactor_owned(sub)
        })
    }

    /// [`DirichletSolver::refactor`] without the factor's condition check (one solve saved),
    /// for a caller that validates what it solves by other means — e.g. a re-weighted map
    /// whose every value must lie within its boundary values (the maximum principle), which
    /// a numerically singular system would not keep. The factor is the same.
    pub fn refactor_unchecked(&self, l: &SymmetricMatrix) -> Result<Self, SolverError> {
        Self::build(l, &self.constrained, |sub, _| {
            self.factor.refactor_owned_checked(sub, false)
        })
    }

    /// Eliminates the `constrained` indices and factors the free block with `factor`
    /// (given the block and the free indices).
    fn build(
        l: &SymmetricMatrix,
        constrained: &[usize],
        factor: impl FnOnce(SymmetricMatrix, &[usize]) -> Result<Cholesky, SolverError>,
    ) -> Result<Self, SolverError> {
        let n = l.n;
        let mut local = vec![0usize; n]; // 0 = free (temporarily), 1 = constrained
        for &c in constrained {
            if c >= n {
                return Err(SolverError::IndexOutOfRange { index: c, n });
            }
            if local[c] == 1 {
                return Err(SolverError::DuplicateConstraint { index: c });
            }
            local[c] = 1;
        }
        let mut cpos = vec![usize::MAX; n];
        for (k, &c) in constrained.iter().enumerate() {
            cpos[c] = k;
        }
        let free: Vec<usize> = (0..n).filter(|&i| local[i] == 0).collect();
        let mut flocal = vec![usize::MAX; n];
        for (k, &f) in free.iter().enumerate() {
            flocal[f] = k;
        }
        check_free_components(l, &free, &flocal)?;
        let mut coupling = Vec::new();
        for &c in constrained {
            let (rows, vals) = l.col(c);
            for (&i, &v) in rows.iter().zip(vals) {
                if flocal[i] != usize::MAX && v != 0.0 {
                    coupling.push((flocal[i], cpos[c], v));
                }
            }
        }
        let sub = l.principal_submatrix(&free, &flocal);
        let factor = factor(sub, &free)?;
        Ok(Self {
            n,
            constrained: constrained.to_vec(),
            free,
            coupling,
            factor,
        })
    }

    /// Dimension `n` of the full problem.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Precision of the free block's factor (mixed-precision solves are already refined
    /// to `f64` accuracy).
    pub fn precision(&self) -> Precision {
        self.factor.precision()
    }

    /// Constrained indices, in the order given to [`DirichletSolver::new`]
    /// (the order of `values` in [`DirichletSolver::solve`]).
    pub fn constrained(&self) -> &[usize] {
        &self.constrained
    }

    /// Free indices, ascending.
    pub fn free(&self) -> &[usize] {
        &self.free
    }

    /// Solves `L x = rhs` on the free rows with `x[constrained[k]] =
    /// values[k]`, returning the full `n`-vector.
    ///
    /// `rhs` (if given) has length `n`; its entries at constrained indices are
    /// ignored. `None` means a zero right-hand side (harmonic /
    /// bi-harmonic interpolation).
    pub fn solve(&self, values: &[f64], rhs: Option<&[f64]>) -> Result<Vec<f64>, SolverError> {
        let mut out = self.solve_many(&[values], rhs.map(|r| vec![r]).as_deref())?;
        Ok(out.pop().unwrap_or_default())
    }

    /// Batched [`DirichletSolver::solve`]: one blocked triangular solve for
    /// all value sets. `rhs`, if given, must have one entry per value set.
    pub fn solve_many(
        &self,
        values: &[&[f64]],
        rhs: Option<&[&[f64]]>,
    ) -> Result<Vec<Vec<f64>>, SolverError> {
        let k = values.len();
        if let Some(r) = rhs {
            check_len(k, r.len())?;
            for rr in r {
                check_len(self.n, rr.len())?;
            }
        }
        let nf = self.free.len();
        let mut b = vec![0.0f64; nf * k];
        for (col, vals) in values.iter().enumerate() {
            check_len(self.constrained.len(), vals.len())?;
            if let Some(p) = vals.iter().position(|v| !v.is_finite()) {
                return Err(SolverError::NonFinite { row: p, col });
            }
            let bc = &mut b[col * nf..(col + 1) * nf];
            if let Some(r) = rhs.and_then(|r| r.get(col)) {
                for (bi, &f) in bc.iter_mut().zip(&self.free) {
                    *bi = r[f];
                }
            }
            for &(fi, ci, v) in &self.coupling {
                bc[fi] -= v * vals[ci];
            }
        }
        self.factor.solve_many_in_place(&mut b, k)?;
        let mut out = Vec::with_capacity(k);
        for (col, vals) in values.iter().enumerate() {
            let mut x = vec![0.0f64; self.n];
            for (&c, &v) in self.constrained.iter().zip(vals.iter()) {
                x[c] = v;
            }
            for (&f, &v) in self.free.iter().zip(&b[col * nf..(col + 1) * nf]) {
                x[f] = v;
            }
            out.push(x);
        }
        Ok(out)
    }
}

/// Rejects free components that are decoupled from all constraints and have
/// (numerically) zero row sums: their indicator vector is a null vector.
fn check_free_components(
    l: &SymmetricMatrix,
    free: &[usize],
    flocal: &[usize],
) -> Result<(), SolverError> {
    let mut seen = vec![false; free.len()];
    let mut stack = Vec::new();
    for start in 0..free.len() {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut anchored = false;
        while let Some(u) = stack.pop() {
            let (rows, vals) = l.col(free[u]);
            let mut sum = 0.0;
            let mut abs = 0.0;
            for (&i, &v) in rows.iter().zip(vals) {
                sum += v;
                abs += v.abs();
                if v == 0.0 {
                    continue;
                }
                let li = flocal[i];
                if li == usize::MAX {
                    anchored = true;
                } else if !seen[li] {
                    seen[li] = true;
                    stack.push(li);
                }
            }
            if sum.abs() > 1e-10 * abs {
                anchored = true;
            }
        }
        if !anchored {
            return Err(SolverError::UnconstrainedComponent {
                vertex: free[start],
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn grid_edges(nx: usize, ny: usize) -> Vec<(usize, usize, f64)> {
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
        e
    }

    /// From [`SUPERNODAL_MIN`] unknowns the factor is supernodal even where faer's rule picks
    /// the simplicial one (a 2D grid's low fill), below it faer's rule decides; both solve.
    #[test]
    fn supernodal_from_supernodal_min_unknowns() {
        let grid = |k: usize| {
            let mut e = Vec::new();
            for y in 0..k {
                for x in 0..k {
                    let i = y * k + x;
                    if x + 1 < k {
                        e.push((i, i + 1, 1.0 + 0.1 * ((i % 5) as f64)));
                    }
                    if y + 1 < k {
                        e.push((i, i + k, 1.0));
                    }
                }
            }
            SymmetricMatrix::from_laplacian_edges(k * k, &e)
                .expect("grid")
                .add_diagonal(&vec![1e-2; k * k])
                .expect("shift")
        };
        let supernodal = |c: &Cholesky| {
            matches!(
                c.symbolic.as_deref().map(|s| s.cholesky.raw()),
                Some(SymbolicCholeskyRaw::Supernodal(_))
            )
        };
        let small = grid(30);
        let large = grid(40);
        assert!(small.n() < SUPERNODAL_MIN && large.n() >= SUPERNODAL_MIN);
        let mut kinds = Vec::new();
        for a in [small, large] {
            let chol = Cholesky::factor(&a).expect("factor");
            kinds.push(supernodal(&chol));
            let x: Vec<f64> = (0..a.n()).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
            let b = a.mul_vec(&x).expect("product");
            let y = chol.solve(&b).expect("solve");
            let err = max_abs_diff(&x, &y);
            assert!(err < 1e-9, "n {}: error {err}", a.n());
        }
        // faer's own rule keeps the 900-unknown grid simplicial.
        assert_eq!(kinds, [false, true]);
    }

    /// The block of the inverse from forward solves along elimination-tree paths is the
    /// one unit-column solves give, for a simplicial factor (a path) and a supernodal one (a
    /// 3D grid, whose fill makes faer choose supernodes), with and without a shift.
    #[test]
    fn inverse_block_matches_unit_solves() {
        let mut grid3 = Vec::new();
        let k = 14;
        for z in 0..k {
            for y in 0..k {
                for x in 0..k {
                    let i = (z * k + y) * k + x;
                    for (d, ok) in [(1, x + 1 < k), (k, y + 1 < k), (k * k, z + 1 < k)] {
                        if ok {
                            grid3.push((i, i + d, 1.0 + 0.1 * ((i % 7) as f64)));
                        }
                    }
                }
            }
        }
        let cube = SymmetricMatrix::from_laplacian_edges(k * k * k, &grid3)
            .expect("grid")
            .add_diagonal(&vec![1e-3; k * k * k])
            .expect("shift");
        let line = path(300).add_diagonal(&vec![0.5; 300]).expect("shift");
        let mut kinds = Vec::new();
        for a in [line, cube] {
            let n = a.n();
            let chol = Cholesky::factor(&a).expect("factor");
            kinds.push(matches!(
                chol.symbolic.as_deref().map(|s| s.cholesky.raw()),
                Some(SymbolicCholeskyRaw::Supernodal(_))
            ));
            let idx = [0, n / 3, n - 1, 7, n / 2];
            let block = chol.inverse_block(&idx).expect("block");
            let m = idx.len();
            for (b, &j) in idx.iter().enumerate() {
                let mut e = vec![0.0; n];
                e[j] = 1.0;
                let col = chol.solve(&e).expect("solve");
                for (r, &i) in idx.iter().enumerate() {
                    let (got, want) = (block[r * m + b], col[i]);
                    assert!(
                        (got - want).abs() <= 1e-12 * want.abs().max(1e-300),
                        "n {n}: ({i}, {j}) {got} vs {want}"
                    );
                }
            }
            assert!(chol.inverse_block(&[n]).is_err());
        }
        assert_eq!(kinds, [false, true], "a simplicial and a supernodal factor");
    }

    /// The largest entrywise difference of two vectors (over their common length).
    fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .fold(0.0f64, |m, (u, v)| m.max((u - v).abs()))
    }

    fn path(n: usize) -> SymmetricMatrix {
        let e: Vec<_> = (0..n - 1).map(|i| (i, i + 1, 1.0)).collect();
        SymmetricMatrix::from_laplacian_edges(n, &e).expect("path")
    }

    fn dense(a: &SymmetricMatrix) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; a.n()]; a.n()];
        for (i, j, v) in a.triplets() {
            d[i][j] += v;
        }
        d
    }

    fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
        let n = b.len();
        for c in 0..n {
            let p = (c..n)
                .max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))
                .expect("nonempty");
            a.swap(c, p);
            b.swap(c, p);
            for r in c + 1..n {
                let f = a[r][c] / a[c][c];
                let pivot = a[c].clone();
                for (x, p) in a[r][c..].iter_mut().zip(&pivot[c..]) {
                    *x -= f * p;
                }
                b[r] -= f * b[c];
            }
        }
        let mut x = vec![0.0; n];
        for r in (0..n).rev() {
            let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
            x[r] = (b[r] - s) / a[r][r];
        }
        x
    }

    /// Refilling a pattern gives the full build's matrix bit for bit; edges that do not make
    /// the pattern (one missing, one extra, one twice) are refused.
    #[test]
    fn refilled_laplacian_is_the_built_one() {
        let edges = grid_edges(7, 5);
        let base = SymmetricMatrix::from_laplacian_edges(35, &edges).expect("built");
        let reweighted: Vec<(usize, usize, f64)> = edges
            .iter()
            .enumerate()
            .map(|(k, &(u, v, _))| (u, v, 0.1 + (k as f64 * 0.37).sin().abs()))
            .collect();
        let full = SymmetricMatrix::from_laplacian_edges(35, &reweighted).expect("built");
        let refilled = base
            .with_laplacian_weights(&reweighted)
            .expect("valid")
            .expect("same pattern");
        assert_eq!(refilled.col_ptr, full.col_ptr);
        assert_eq!(refilled.row_idx, full.row_idx);
        assert!(
            refilled
                .values
                .iter()
                .zip(&full.values)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        let missing = &reweighted[1..];
        assert!(
            base.with_laplacian_weights(missing)
                .expect("valid")
                .is_none()
        );
        let mut extra = reweighted.clone();
        extra.push((0, 34, 1.0));
        assert!(
            base.with_laplacian_weights(&extra)
                .expect("valid")
                .is_none()
        );
        let mut twice = reweighted.clone();
        twice.push(reweighted[3]);
        assert!(
            base.with_laplacian_weights(&twice)
                .expect("valid")
                .is_none()
        );
        assert!(base.with_laplacian_weights(&[(0, 99, 1.0)]).is_err());
        assert!(base.with_laplacian_weights(&[(0, 1, f64::NAN)]).is_err());
    }

    #[test]
    fn unchecked_refactor_is_the_checked_one() {
        // New weights on the same edges: the same free-block pattern, so both reuse the
        // analysis; the factors, hence the solutions, agree bit for bit.
        let e = grid_edges(30, 30);
        let l = SymmetricMatrix::from_laplacian_edges(900, &e).expect("laplacian");
        let constrained = [0, 899, 450];
        let first = DirichletSolver::new_reusable(&l, &constrained).expect("factor");
        let mut e2 = e.clone();
        for (k, x) in e2.iter_mut().enumerate() {
            x.2 = 1.0 + 0.9 * hash_unit(k, 17);
        }
        let l2 = SymmetricMatrix::from_laplacian_edges(900, &e2).expect("laplacian");
        let checked = first.refactor(&l2).expect("refactor");
        let unchecked = first.refactor_unchecked(&l2).expect("refactor");
        let values = [0.0, 1.0, 0.25];
        let (x, y) = (
            checked.solve(&values, None).expect("solve"),
            unchecked.solve(&values, None).expect("solve"),
        );
        assert_eq!(x, y);
    }

    #[test]
    fn mixed_precision_solves_match_double_precision() {
        // A badly scaled, ill-conditioned SPD matrix: a 60×60 grid Laplacian with random
        // positive weights over four orders of magnitude, plus a tiny diagonal.
        let mut e = grid_edges(60, 60);
        for (k, x) in e.iter_mut().enumerate() {
            x.2 = 10f64.powf(2.0 * hash_unit(k, 3));
        }
        let l = SymmetricMatrix::from_laplacian_edges(3600, &e).expect("laplacian");
        let a = l.add_diagonal(&vec![1e-4; 3600]).expect("shift");
        let double = Cholesky::factor_with(a.clone(), Precision::Double).expect("double");
        let mixed = Cholesky::factor_with(a.clone(), Precision::Mixed).expect("mixed");
        assert_eq!(mixed.precision(), Precision::Mixed);
        let b: Vec<f64> = (0..3600).map(|i| hash_unit(i, 11)).collect();
        let (x, y) = (
            double.solve(&b).expect("solve"),
            mixed.solve(&b).expect("solve"),
        );
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = max_abs_diff(&x, &y);
        assert!(
            err <= 1e-9 * scale,
            "mixed differs by {err:e} (scale {scale:e})"
        );
        // Several right-hand sides at once.
        let mut two: Vec<f64> = b.iter().chain(b.iter()).map(|v| 2.0 * v).collect();
        mixed.solve_many_in_place(&mut two, 2).expect("solve many");
        assert!(
            two[..3600]
                .iter()
                .zip(&y)
                .all(|(a, b)| (a - 2.0 * b).abs() <= 1e-9 * scale)
        );
        // Singular input is still rejected.
        assert!(Cholesky::factor_with(l.clone(), Precision::Mixed).is_err());
        // Beyond f32: weights over ten orders of magnitude. Whether the f32 factor fails
        // (f64 factor instead) or its solves stall (f64 fallback), the answers agree.
        let mut e = grid_edges(40, 40);
        for (k, x) in e.iter_mut().enumerate() {
            x.2 = 10f64.powf(5.0 * hash_unit(k, 5));
        }
        let l = SymmetricMatrix::from_laplacian_edges(1600, &e).expect("laplacian");
        let a = l.add_diagonal(&vec![1e-5; 1600]).expect("shift");
        let b: Vec<f64> = (0..1600).map(|i| hash_unit(i, 13)).collect();
        let x = Cholesky::factor_with(a.clone(), Precision::Double)
            .and_then(|c| c.solve(&b))
            .expect("double");
        let y = Cholesky::factor_with(a.clone(), Precision::Mixed)
            .and_then(|c| c.solve(&b))
            .expect("mixed");
        let r = a.mul_vec(&y).expect("residual");
        let res = max_abs_diff(&r, &b);
        assert!(res < 1e-6, "residual {res:e}");
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = max_abs_diff(&x, &y);
        assert!(err <= 1e-6 * scale, "{err:e} vs {scale:e}");
    }

    #[test]
    fn triplet_forms_agree_and_duplicates_sum() {
        let tri = SymmetricMatrix::from_triangle_triplets(
            3,
            &[
                (0, 0, 2.0),
                (1, 0, -1.0),
                (0, 1, -0.5),
                (1, 1, 3.0),
                (2, 2, 1.0),
                (2, 2, 1.0),
            ],
        )
        .expect("tri");
        let full = SymmetricMatrix::from_full_triplets(
            3,
            &[
                (0, 0, 2.0),
                (1, 0, -1.5),
                (0, 1, -1.5),
                (1, 1, 3.0),
                (2, 2, 2.0),
            ],
        )
        .expect("full");
        assert_eq!(tri, full);
        assert_eq!(tri.get(0, 1), -1.5);
        assert_eq!(tri.get(2, 2), 2.0);
        assert_eq!(tri.nnz(), 5);
        assert_eq!(
            tri.mul_vec(&[1.0, 1.0, 1.0]).expect("mv"),
            vec![0.5, 1.5, 2.0]
        );
        assert_eq!(tri.trace(), 7.0);
    }

    #[test]
    fn construction_errors() {
        assert_eq!(
            SymmetricMatrix::from_triangle_triplets(2, &[(0, 2, 1.0)]),
            Err(SolverError::IndexOutOfRange { index: 2, n: 2 })
        );
        assert_eq!(
            SymmetricMatrix::from_triangle_triplets(2, &[(0, 1, f64::NAN)]),
            Err(SolverError::NonFinite { row: 0, col: 1 })
        );
        assert!(matches!(
            SymmetricMatrix::from_full_triplets(2, &[(0, 1, 1.0)]),
            Err(SolverError::NotSymmetric { .. })
        ));
        assert!(matches!(
            SymmetricMatrix::from_full_triplets(2, &[(0, 1, 1.0), (1, 0, 2.0)]),
            Err(SolverError::NotSymmetric { .. })
        ));
        let a = path(3);
        assert_eq!(
            a.mul_vec(&[1.0]),
            Err(SolverError::DimensionMismatch {
                expected: 3,
                found: 1
            })
        );
    }

    #[test]
    fn laplacian_rows_sum_to_zero() {
        let l = SymmetricMatrix::from_laplacian_edges(100, &grid_edges(10, 10)).expect("grid");
        let y = l.mul_vec(&[1.0; 100]).expect("mv");
        assert!(y.iter().all(|v| v.abs() < 1e-14));
        assert_eq!(l.get(0, 0), 2.0);
        assert_eq!(l.get(11, 11), 4.0);
        assert_eq!(l.get(0, 1), -1.0);
    }

    #[test]
    fn random_spd_matches_dense_solve() {
        for (seed, n) in [(1u64, 1usize), (2, 5), (3, 40), (4, 200)] {
            // A = B^T B + I with sparse random B, assembled by triangle.
            let mut trips = Vec::new();
            let cols: Vec<Vec<(usize, f64)>> = (0..n)
                .map(|r| {
                    (0..3)
                        .map(|t| {
                            let c = ((hash_unit(r * 3 + t, seed) + 1.0) * 0.5 * n as f64) as usize;
                            (c.min(n - 1), hash_unit(r * 7 + t, seed + 100))
                        })
                        .collect()
                })
                .collect();
            for row in &cols {
                for &(a, va) in row {
                    for &(b, vb) in row {
                        if a >= b {
                            trips.push((a, b, va * vb));
                        }
                    }
                }
            }
            for i in 0..n {
                trips.push((i, i, 1.0));
            }
            let a = SymmetricMatrix::from_triangle_triplets(n, &trips).expect("a");
            let chol = Cholesky::factor(&a).expect("spd");
            let b: Vec<f64> = (0..n).map(|i| hash_unit(i, seed + 9)).collect();
            let x = chol.solve(&b).expect("solve");
            let xd = dense_solve(dense(&a), b.clone());
            for (u, v) in x.iter().zip(&xd) {
                assert!((u - v).abs() < 1e-10 * (1.0 + v.abs()), "{u} vs {v}");
            }
            // Multiple right-hand sides in one call.
            let mut many = b.clone();
            many.extend(b.iter().map(|v| 2.0 * v));
            chol.solve_many_in_place(&mut many, 2).expect("many");
            for i in 0..n {
                assert!((many[i] - x[i]).abs() < 1e-12 * (1.0 + x[i].abs()));
                assert!((many[n + i] - 2.0 * x[i]).abs() < 1e-12 * (1.0 + x[i].abs()));
            }
        }
    }

    #[test]
    fn not_positive_definite_detected() {
        // Indefinite.
        let a =
            SymmetricMatrix::from_triangle_triplets(2, &[(0, 0, 1.0), (1, 1, -1.0)]).expect("a");
        assert_eq!(
            Cholesky::factor(&a).err(),
            Some(SolverError::NotPositiveDefinite)
        );
        // Singular PSD: graph Laplacians (path, grid) without constraints.
        assert_eq!(
            Cholesky::factor(&path(50)).err(),
            Some(SolverError::NotPositiveDefinite)
        );
        let g = SymmetricMatrix::from_laplacian_edges(10_000, &grid_edges(100, 100)).expect("g");
        assert_eq!(
            Cholesky::factor(&g).err(),
            Some(SolverError::NotPositiveDefinite)
        );
        // Zero matrix.
        let z = SymmetricMatrix::from_triangle_triplets(3, &[]).expect("z");
        assert_eq!(
            Cholesky::factor(&z).err(),
            Some(SolverError::NotPositiveDefinite)
        );
    }

    #[test]
    fn cholesky_dimension_errors_and_empty() {
        let chol = Cholesky::factor(&path(4).add_diagonal(&[1.0; 4]).expect("d")).expect("c");
        assert!(matches!(
            chol.solve(&[1.0; 3]),
            Err(SolverError::DimensionMismatch { .. })
        ));
        assert!(matches!(
            chol.solve_many_in_place(&mut [1.0; 7], 2),
            Err(SolverError::DimensionMismatch { .. })
        ));
        let empty = SymmetricMatrix::from_triangle_triplets(0, &[]).expect("e");
        let c0 = Cholesky::factor(&empty).expect("c0");
        assert_eq!(c0.solve(&[]).expect("s"), Vec::<f64>::new());
    }

    #[test]
    fn dirichlet_path_gives_linear_interpolant() {
        let n = 101;
        let l = path(n);
        let d = DirichletSolver::new(&l, &[n - 1, 0]).expect("dir");
        let x = d.solve(&[3.0, -1.0], None).expect("solve");
        for (i, v) in x.iter().enumerate() {
            let t = i as f64 / (n - 1) as f64;
            assert!((v - (-1.0 + 4.0 * t)).abs() < 1e-12, "{i}: {v}");
        }
        assert_eq!(x[0], -1.0);
        assert_eq!(x[n - 1], 3.0);
        // With a right-hand side: -u'' = 1 discretely -> quadratic.
        let rhs = vec![1.0; n];
        let x = d.solve(&[0.0, 0.0], Some(&rhs)).expect("solve rhs");
        let r = l.mul_vec(&x).expect("mv");
        for v in &r[1..n - 1] {
            assert!((v - 1.0).abs() < 1e-9);
        }
        // Batched solve agrees.
        let many = d
            .solve_many(&[&[3.0, -1.0], &[1.0, 1.0]], None)
            .expect("many");
        assert!(many[1].iter().all(|v| (v - 1.0).abs() < 1e-12));
        assert_eq!(d.free().len(), n - 2);
        assert_eq!(d.constrained(), &[n - 1, 0]);
    }

    #[test]
    fn dirichlet_grid_harmonic_reproduces_linear_function() {
        let (nx, ny) = (30, 20);
        let l = SymmetricMatrix::from_laplacian_edges(nx * ny, &grid_edges(nx, ny)).expect("g");
        let boundary: Vec<usize> = (0..nx * ny)
            .filter(|&i| i % nx == 0 || i % nx == nx - 1 || i / nx == 0 || i / nx == ny - 1)
            .collect();
        let f = |i: usize| 2.0 * (i % nx) as f64 - 0.5 * (i / nx) as f64 + 1.0;
        let vals: Vec<f64> = boundary.iter().map(|&i| f(i)).collect();
        let d = DirichletSolver::new(&l, &boundary).expect("dir");
        let x = d.solve(&vals, None).expect("solve");
        for (i, v) in x.iter().enumerate() {
            assert!((v - f(i)).abs() < 1e-10);
        }
    }

    #[test]
    fn dirichlet_errors_and_edge_cases() {
        let l = path(5);
        assert_eq!(
            DirichletSolver::new(&l, &[0, 5]).err(),
            Some(SolverError::IndexOutOfRange { index: 5, n: 5 })
        );
        assert_eq!(
            DirichletSolver::new(&l, &[1, 1]).err(),
            Some(SolverError::DuplicateConstraint { index: 1 })
        );
        assert_eq!(
            DirichletSolver::new(&l, &[]).err(),
            Some(SolverError::UnconstrainedComponent { vertex: 0 })
        );
        // Two components, only one constrained.
        let two = SymmetricMatrix::from_laplacian_edges(4, &[(0, 1, 1.0), (2, 3, 1.0)]).expect("t");
        assert_eq!(
            DirichletSolver::new(&two, &[0]).err(),
            Some(SolverError::UnconstrainedComponent { vertex: 2 })
        );
        // Screened problem (L + I) needs no constraint.
        let screened = l.add_diagonal(&[1.0; 5]).expect("s");
        assert!(DirichletSolver::new(&screened, &[]).is_ok());
        // All constrained: no free vertex.
        let all = DirichletSolver::new(&l, &[4, 3, 2, 1, 0]).expect("all");
        assert_eq!(
            all.solve(&[5.0, 4.0, 3.0, 2.0, 1.0], None).expect("s"),
            vec![1.0, 2.0, 3.0, 4.0, 5.0]
        );
        let d = DirichletSolver::new(&l, &[0, 4]).expect("d");
        assert!(matches!(
            d.solve(&[1.0], None),
            Err(SolverError::DimensionMismatch { .. })
        ));
        assert!(matches!(
            d.solve(&[1.0, 2.0], Some(&[0.0; 3])),
            Err(SolverError::DimensionMismatch { .. })
        ));
        assert!(matches!(
            d.solve(&[1.0, f64::INFINITY], None),
            Err(SolverError::NonFinite { .. })
        ));
        // Indefinite free block.
        let ind =
            SymmetricMatrix::from_triangle_triplets(3, &[(0, 0, 1.0), (1, 1, -1.0), (2, 2, 1.0)])
                .expect("i");
        assert_eq!(
            DirichletSolver::new(&ind, &[2]).err(),
            Some(SolverError::NotPositiveDefinite)
        );
    }

    #[test]
    fn bilaplacian_matches_dense_product_and_solves() {
        let (nx, ny) = (7, 6);
        let n = nx * ny;
        let l = SymmetricMatrix::from_laplacian_edges(n, &grid_edges(nx, ny)).expect("g");
        let mass: Vec<f64> = (0..n).map(|i| 1.0 + 0.3 * hash_unit(i, 3)).collect();
        let b = SymmetricMatrix::bilaplacian(&l, &mass).expect("b");
        let dl = dense(&l);
        for i in 0..n {
            for j in 0..n {
                let e: f64 = (0..n).map(|k| dl[i][k] * dl[k][j] / mass[k]).sum();
                assert!((b.get(i, j) - e).abs() < 1e-12, "({i},{j})");
                assert_eq!(b.get(i, j), b.get(j, i));
            }
        }
        assert!(matches!(
            SymmetricMatrix::bilaplacian(&l, &mass[1..]),
            Err(SolverError::DimensionMismatch { .. })
        ));
        let mut bad = mass.clone();
        bad[3] = 0.0;
        assert_eq!(
            SymmetricMatrix::bilaplacian(&l, &bad).err(),
            Some(SolverError::InvalidMass { index: 3 })
        );
        // Bi-harmonic with point constraints reproduces constants and a
        // single constraint suffices for a PD free block.
        let d = DirichletSolver::new(&b, &[0]).expect("one constraint");
        let x = d.solve(&[2.5], None).expect("s");
        assert!(x.iter().all(|v| (v - 2.5).abs() < 1e-8));
        let d = DirichletSolver::new(&b, &[0, n - 1, 20]).expect("three");
        let x = d.solve(&[0.0, 1.0, 0.3], None).expect("s");
        let r = b.mul_vec(&x).expect("mv");
        for f in d.free() {
            assert!(r[*f].abs() < 1e-9);
        }
        // Bi-harmonic on the path: linear functions are bi-harmonic.
        let p = path(20);
        let bp = SymmetricMatrix::bilaplacian(&p, &[1.0; 20]).expect("bp");
        let d = DirichletSolver::new(&bp, &[0, 1, 18, 19]).expect("dp");
        let x = d.solve(&[0.0, 1.0, 18.0, 19.0], None).expect("s");
        for (i, v) in x.iter().enumerate() {
            assert!((v - i as f64).abs() < 1e-8, "{i} {v}");
        }
    }

    #[test]
    fn solvers_are_send_sync() {
        fn check<T: Send + Sync>() {}
        check::<Cholesky>();
        check::<DirichletSolver>();
        check::<SymmetricMatrix>();
    }
}
