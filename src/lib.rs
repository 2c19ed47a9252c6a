//! # topchart
//!
//! Function-driven, T-junction-free quad layouts of closed triangle meshes, after
//! "TopChart: from functions to quadrangulations".
//!
//! The crate is layered; each module depends only on those listed before it:
//!
//! 1. [`mesh`]: validated half-edge triangle mesh with typed ids and edits (edge/face split).
//! 2. [`io`]: OBJ, OFF, PLY and STL readers; OBJ and PLY writers.
//! 3. [`field`]: Laplacians, sparse solvers and guiding fields.
//! 4. [`topology`]: critical points and the Reeb graph.
//! 5. [`trace`]: contours and flow paths embedded as mesh edges.
//! 6. [`chart`]: the layout of 4- and 8-sided charts.
//! 7. [`quad`]: the conforming quad mesh.
//! 8. [`render`]: software-rendered pictures of an output folder.
//! 9. [`pipeline`]: the stages glued together and their output files.
//!
//! [`parallel`] (which thread runs the stages) is used by all of them.
//!
//! See `ARCHITECTURE.md` for the full picture.
#![warn(missing_docs)]
// `!(x > y)` is used on purpose: it is also true for NaN, which is what input checks want.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Mesh code indexes several parallel arrays by the same element index.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod chart;
pub mod field;
pub mod io;
pub mod mesh;
pub mod parallel;
pub mod pipeline;
pub mod quad;
pub mod render;
pub mod topology;
pub mod trace;
