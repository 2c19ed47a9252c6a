//! Quad meshing from a layout (paper §5): every chart is mapped to an integer rectangle, the
//! rectangles' side counts are chosen so that neighbours agree, and the integer grid of every
//! chart is mapped back onto the surface.
//!
//! - [`sides`]: the layout's sides (corner-to-corner boundary pieces, each shared by two
//!   charts), their pairing inside each chart's rectangle, the chains of paired sides and one
//!   subdivision count per chain.
//! - [`map`]: the harmonic map of one chart onto its rectangle, guaranteed to be a bijection,
//!   stretch-reweighted so protrusions are not compressed, and the surface points of its
//!   interior grid points.
//! - [`density`]: optional error-driven refinement of the chain counts.
//! - [`extract`]: the conforming quad mesh (shared sides sampled once).
//! - [`smooth`]: repair of poorly shaped quads and optional tangential relaxation, both
//!   reprojected onto the input surface.
//! - [`quality`]: quad-mesh checks and statistics (topology, angles, scaled Jacobians).
//!
//! With no T-junctions, every side is paired with exactly one other side in each of its two
//! charts, so sides fall into independent chains; one integer per chain (the rounded mean
//! length over the target edge length, at least 1) is optimal for that target and no integer
//! program is needed; [`density`] can move part of a quad budget to where it is measured to
//! be needed.

pub mod density;
pub mod extract;
pub mod map;
pub mod quality;
pub use crate::chart::sides;
pub mod smooth;

use std::time::Instant;

use crate::chart::Layout;

pub use extract::QuadMesh;
pub use quality::{QuadQuality, QuadTopology, quad_quality, quad_topology};
pub use sides::{ChartRect, SideLayout};

/// Default number of quads aimed at when neither an edge length nor a count is given.
pub const DEFAULT_QUADS: usize = 3000;

/// Largest quad mesh we agree to build.
pub const MAX_QUADS: u64 = 50_000_000;

/// How dense the quad mesh is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Density {
    /// Target edge length in model units.
    EdgeLength(f64),
    /// Aim at about this many quads (the edge length is searched so the total lands as close
    /// as the integer counts allow; within 10% whenever the layout's minimum allows it).
    Quads(usize),
}

impl Default for Density {
    /// [`DEFAULT_QUADS`] quads.
    fn default() -> Self {
        Density::Quads(DEFAULT_QUADS)
    }
}

/// Options of the quad meshing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadOptions {
    /// Density (default: about [`DEFAULT_QUADS`] quads).
    pub density: Density,
    /// Tangential relaxation steps after extraction (default 0).
    pub smooth: usize,
    /// Repair poorly shaped quads by moving their non-corner vertices on the surface
    /// ([`smooth::untangle`]; default on).
    pub untangle: bool,
    /// Steps of stretch reweighting of every chart map at most (default
    /// [`DEFAULT_STRETCH_ITERATIONS`]; 0: plain harmonic maps).
    pub stretch_iterations: usize,
    /// Rounds of error-driven count refinement ([`density`]) when the density is a quad
    /// count (default [`DEFAULT_REFINE_ROUNDS`]; 0: every chain gets its rounded mean length
    /// over the edge length, as with [`Density::EdgeLength`]).
    pub refine_rounds: usize,
}

/// With `--quads N` (and no count refinement), the counts rounded at the best edge length are
/// moved chain by chain until the total lies within this share of `N` (where the layout allows):
/// see [`crate::chart::sides::SideLayout::adjust_total`].
pub const QUADS_TOLERANCE: f64 = 0.05;

/// Default [`QuadOptions::refine_rounds`].
pub const DEFAULT_REFINE_ROUNDS: usize = 0;

/// With count refinement, the share of the quad budget placed by the rounded mean lengths
/// before the measured errors place the rest.
pub const REFINE_START: f64 = 0.5;

/// Default [`QuadOptions::stretch_iterations`].
pub const DEFAULT_STRETCH_ITERATIONS: usize = 4;

impl Default for QuadOptions {
    fn default() -> Self {
        Self {
            density: Density::default(),
            smooth: 0,
            untangle: true,
            stretch_iterations: DEFAULT_STRETCH_ITERATIONS,
            refine_rounds: DEFAULT_REFINE_ROUNDS,
        }
    }
}

/// Why quad meshing failed.
#[derive(Debug, thiserror::Error)]
pub enum QuadError {
    /// An option is out of range.
    #[error("{0}")]
    Option(String),
    /// The layout violates an invariant quad meshing relies on (a bug upstream).
    #[error("layout is not quad-meshable: {0}")]
    Layout(String),
    /// A chart could not be mapped bijectively onto its rectangle.
    #[error(
        "chart {chart}: map onto its rectangle folds ({flipped} of its {triangles} triangles flipped or degenerate) even with uniform weights"
    )]
    Folded {
        /// The chart.
        chart: u32,
        /// Triangles with non-positive area in the map.
        flipped: usize,
        /// The chart's triangles.
        triangles: usize,
    },
    /// The requested density would make too many quads.
    #[error(
        "the requested density would make {quads} quads (more than {max}); use a larger --edge-length or a smaller --quads"
    )]
    TooMany {
        /// Quads it would make.
        quads: u64,
        /// The limit ([`MAX_QUADS`]).
        max: u64,
    },
    /// A linear solve failed.
    #[error("chart {chart}: {message}")]
    Solve {
        /// The chart.
        chart: u32,
        /// What failed.
        message: String,
    },
}

impl From<sides::SidesError> for QuadError {
    fn from(e: sides::SidesError) -> Self {
        QuadError::Layout(e.0)
    }
}

/// The result of [`quadrangulate`].
#[derive(Clone, Debug)]
pub struct Quadrangulation {
    /// The quad mesh.
    pub mesh: QuadMesh,
    /// Sides, chains, counts and every chart's rectangle.
    pub sides: SideLayout,
    /// The edge length the counts were rounded against (with count refinement: before it).
    pub edge_length: f64,
    /// Charts whose map needed the uniform-weight fallback.
    pub uniform_fallbacks: usize,
    /// Interior edges split so no edge joins two points of one rectangle side.
    pub split_edges: usize,
    /// Vertices moved by the repair of poorly shaped quads.
    pub repaired: usize,
    /// Relaxation steps run.
    pub smooth: usize,
    /// Seconds spent.
    pub seconds: f64,
}

/// Turns a layout into a conforming quad mesh.
pub fn quadrangulate(layout: &Layout, opts: &QuadOptions) -> Result<Quadrangulation, QuadError> {
    crate::parallel::on_pool(|| quadrangulate_here(layout, opts))
}

/// [`quadrangulate`] on the calling thread.
fn quadrangulate_here(layout: &Layout, opts: &QuadOptions) -> Result<Quadrangulation, QuadError> {
    let t0 = Instant::now();
    let mut sides = SideLayout::new(layout)?;
    let (edge_length, target) = match opts.density {
        Density::EdgeLength(l) => {
            if !(l > 0.0 && l.is_finite()) {
                return Err(QuadError::Option(format!(
                    "--edge-length {l} must be a positive number"
                )));
            }
            (l, None)
        }
        Density::Quads(n) => {
            if n == 0 {
                return Err(QuadError::Option("--quads must be at least 1".into()));
            }
            let n = n as u64;
            if opts.refine_rounds > 0 {
                let start = ((n as f64 * REFINE_START).round() as u64).max(1);
                (sides.edge_length_for(start), Some(n))
            } else {
                (sides.edge_length_for(n), None)
            }
        }
    };
    sides.set_counts(edge_length);
    if let (Density::Quads(n), None) = (opts.density, target) {
        sides.adjust_total(n as u64, edge_length, QUADS_TOLERANCE);
    }
    let check_total = |sides: &SideLayout| {
        let total = sides.total_quads();
        if total > MAX_QUADS {
            Err(QuadError::TooMany {
                quads: total,
                max: MAX_QUADS,
            })
        } else {
            Ok(())
        }
    };
    check_total(&sides)?;
    let prep = map::prepare(layout, &sides)?;
    // The corners' basis functions only serve count refinement (`target` is set only with
    // refinement rounds).
    let basis = target.is_some();
    let mut maps = map::map_all(&prep, &sides, opts.stretch_iterations, basis)?;
    if let Some(n) = target {
        let start = sides.total_quads();
        let rounds = opts.refine_rounds;
        for k in 1..=rounds {
            let goal = start + (n.saturating_sub(start) * k as u64) / rounds as u64;
            let errors = density::chain_errors(&prep.mesh, &sides, &maps);
            if density::refine(&mut sides, &errors, goal) {
                check_total(&sides)?;
                map::remap_all(&prep, &sides, &mut maps, opts.stretch_iterations)?;
            }
        }
    }
    let uniform_fallbacks = maps.iter().filter(|m| m.uniform_fallback).count();
    let split_edges = prep.split_edges;
    let mut mesh = extract::extract(layout, &sides, &maps)?;
    if opts.smooth > 0 {
        smooth::smooth(&mut mesh, &prep.mesh, opts.smooth);
    }
    let repaired = if opts.untangle {
        smooth::untangle(&mut mesh, &prep.mesh, &prep.faces)
    } else {
        0
    };
    Ok(Quadrangulation {
        mesh,
        sides,
        edge_length,
        uniform_fallbacks,
        split_edges,
        smooth: opts.smooth,
        repaired,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
