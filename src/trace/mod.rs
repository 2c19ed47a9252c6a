//! Curves on the surface, embedded as mesh edges: iso-contours and gradient flow paths.
//!
//! - [`contour`]: iso-contours of a Reeb arc, extracted by the level-set sweep and embedded.
//! - [`flow`]: strictly monotone steepest ascent/descent paths that never merge.
//! - [`embed`]: inserting a polyline of surface points as a chain of mesh edges.

pub mod contour;
pub mod embed;
pub mod flow;
