//! Guiding fields: discrete operators, sparse solvers and the scalar functions that drive the
//! layout.
//!
//! - [`solver`]: sparse symmetric matrices, Cholesky (factor once, solve many), Dirichlet
//!   elimination.
//! - [`eigen`]: smallest generalized eigenpairs `L φ = λ M φ` (shift-invert).
//! - [`grounded`]: Dirichlet problems with constraints chosen after the factorization
//!   (capacitance matrix on the grounded Laplacian).
//! - [`ordering`]: nested dissection by coordinate planes (fill-reducing ordering).
//! - [`laplacian`]: cotangent / clamped / uniform Laplacians and the lumped mass.
//! - [`geodesic`]: edge-graph distances, diameter endpoints, farthest-point sampling.
//! - [`fields`]: harmonic, bi-harmonic, height, eigen, distance and user fields.
//! - [`simple`]: symbolic perturbation so no two vertices share a value.

pub mod eigen;
pub mod fields;
pub mod geodesic;
pub mod grounded;
pub mod laplacian;
pub mod ordering;
pub mod simple;
pub mod solver;

pub use fields::{
    Anchor, ExtremaRule, Field, FieldError, FieldKind, FieldOptions, FieldPrep, compute_field,
    compute_field_prepared, prepare_field, prepare_field_with, prepares_grounded,
};
pub use laplacian::LaplacianKind;
pub use simple::SimpleFunction;
