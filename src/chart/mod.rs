//! Chartification (paper §4): coarse Reeb charts, rhombus charts around saddles, T-junction
//! removal, and the resulting layout of 4- and 8-sided charts.
//!
//! - [`curves`]: layout curves as vertex chains, kept in sync with mesh edits.
//! - [`regions`]: faces grouped into regions bounded by curves.
//! - [`disk`]: disk regions mapped to the unit disk; straight chords back on the surface.
//! - [`layout`]: the algorithm end to end ([`build_layout`]).
//! - [`subdivide`]: one step of Catmull–Clark refinement of a layout (the fallback for odd caps).
//! - [`compare`]: structural equivalence of two layouts (isomorphic chart complexes).

pub mod compare;
pub mod curves;
pub mod disk;
pub mod regions;
pub mod sides;
pub mod subdivide;

pub mod layout;

pub use layout::{Chart, ChartKind, Layout, LayoutError, LayoutOptions, build_layout};
pub use subdivide::{OddCaps, Subdivision};
