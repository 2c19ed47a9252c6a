//! Critical points and the Reeb graph of a simple piecewise-linear function.
//!
//! - [`critical`]: link-based classification (max, min, saddle with multiplicity).
//! - [`mod@simplify`]: persistence-driven cancellation of noisy extremum–saddle pairs.
//! - [`reeb`]: the Reeb graph by a level-set sweep; every vertex assigned to a node or arc.
//! - [`tips`]: protrusion tips (maxima of the average geodesic distance), the default extrema.
//! - [`unfold`]: saddles of multiplicity `m > 1` split into `m` simple saddles.

pub mod critical;
pub mod reeb;
pub mod simplify;
pub mod tips;
pub mod unfold;

pub use critical::{CriticalKind, CriticalPoint, classify, critical_points};
pub use reeb::{ReebArc, ReebError, ReebGraph, ReebNode, ReebPlace};
pub use simplify::{SimplifyReport, simplify};
