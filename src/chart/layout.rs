//! The chartification algorithm (paper §4), end to end.
//!
//! 1. **Coarse charts** (§4.1): two iso-contours per Reeb arc ([`crate::trace::contour`])
//!    cut the surface into caps (one per extremum), cylinders (one per arc) and saddle
//!    regions (one per saddle).
//! 2. **Rhombus charts** (§4.2): around each saddle `s`, the two separatrices that go to the
//!    side of `s` with a single contour `C1` meet it at `p1`, `p2`; stepping `r = d · mean edge
//!    length` along `C1` either way gives `a, b` and `a', b'`, and the flow paths from these
//!    four points into the saddle region end on the other contours at four more corners.
//!    Separatrices that merge (steepest PL paths can run down one valley) meet `C1` at one
//!    point: the second is then traced again with the first as a barrier.
//!    When a dry run of some corner's continuation (step 3) is blocked, the rhombus is
//!    rebuilt with its sides cut from paths traced on to the caps (so each side ends where it
//!    can go on) and with other sizes.
//! 3. **T-junction removal** (§4.4): every rhombus corner is continued along the flow, away
//!    from its saddle, until it reaches the contour of a cap. Caps that receive no path get
//!    four (traced to the caps they flow to), caps with two get two more, and caps with an odd
//!    count are paired through extra paths (routed over the caps that dry runs from their
//!    contours reach). Flow paths never cross or touch each other: each
//!    is traced with all earlier ones as barriers, keeping at least [`MIN_GAP`] of the mean
//!    edge from them where it can.
//! 4. **Caps** are split into quads around their extremum by a ring of quads (or, where it
//!    does not fit, by spokes to every other boundary corner — the even-numbered ones, or the
//!    others when those make a sliver).
//! 5. When odd caps cannot all be paired, or the caps cannot be split (or with
//!    [`OddCaps::Subdivide`]), the rest of step 3's pairing and step 4 are replaced by one
//!    step of Catmull–Clark refinement of the layout (the paper's fallback,
//!    [`super::subdivide`]): every chart side is halved, every chart cut from a new centre (a
//!    cap's: its extremum) to its side midpoints, so every chart becomes quads.
//!
//! The charts are the regions left by all curves; corners are the vertices where three or
//! more curve edges meet, plus the cap centres.

use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::rc::Rc;

use rayon::prelude::*;

use crate::mesh::ids::IdHashMap;
use crate::mesh::surface_point::SurfacePoint;
use crate::mesh::trimesh::{norm, sub};
use crate::mesh::{EditMark, FaceId, TriMesh, VertexId};
use crate::pipeline::Topology;
use crate::topology::CriticalKind;
use crate::trace::contour::{
    Contour, ContourError, ContourOptions, contour_specs, embed_contours_avoiding,
};
use crate::trace::embed::EmbedOptions;
use crate::trace::flow::{
    Direction, FlowEnd, FlowOptions, Stops, TraceError, steepest_neighbor, trace_flow,
};

use super::curves::{CurveKind, Curves};
use super::regions::Regions;
use super::subdivide::{OddCaps, Subdivision};

/// Smallest triangle area a layout may contain, relative to the squared bounding-box diagonal.
pub const MIN_AREA: f64 = 1e-14;

/// Flow paths keep at least this fraction of the mean input edge length from earlier ones
/// where they can ([`FlowOptions::min_gap`]): paths pushed one beside the other along a valley
/// would otherwise take ever smaller fractions of ever shorter split edges, until a sliver.
pub const MIN_GAP: f64 = 0.05;

/// How many start points an extra path from a cap is tried from.
const EXTRA_PATH_TRIES: usize = 4;

/// How often the continuation paths are retraced with a blocked one moved to the front.
const MAX_REORDERS: usize = 8;

/// Name of the function attribute on the refined mesh.
pub const F: &str = "f";

/// Options of the chartification. Defaults: contours `a = 15`, `b = 85`, `n = 30`; `d = 3`;
/// odd caps [`OddCaps::Pair`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayoutOptions {
    /// Contour placement.
    pub contours: ContourOptions,
    /// Rhombus size: `r = d · mean edge length` (paper's `d`).
    pub d: f64,
    /// Caps with an odd number of corners: paired by extra paths (falling back to a
    /// Catmull–Clark refinement of the layout where that fails or the caps cannot be split),
    /// or always refined.
    pub odd_caps: OddCaps,
}

impl Default for LayoutOptions {
    fn default() -> Self {
        Self {
            contours: ContourOptions::default(),
            d: 3.0,
            odd_caps: OddCaps::Pair,
        }
    }
}

/// Errors of the chartification.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    /// Contours failed.
    #[error("{0}")]
    Contour(#[from] ContourError),
    /// A flow path failed.
    #[error("flow path: {0}")]
    Trace(#[from] TraceError),
    /// A saddle of multiplicity above 1.
    #[error("saddle at vertex {vertex} has multiplicity {m}; only simple saddles are supported")]
    MultiSaddle {
        /// The saddle.
        vertex: VertexId,
        /// Its multiplicity.
        m: u32,
    },
    /// The construction reached a state it cannot resolve (with what happened).
    #[error("chartification failed: {0}")]
    Failed(String),
    /// The layout failed and the function is degenerate: two critical points joined by a Reeb
    /// arc differ by less than [`DEGENERATE_GAP`] of its range.
    #[error(
        "the field is degenerate: critical points at {a} and {b} differ by {gap:.1e} of its range (a level circle or plateau, e.g. a height field along a symmetry axis); choose another field or direction"
    )]
    DegenerateField {
        /// One end of the arc.
        a: VertexId,
        /// The other end.
        b: VertexId,
        /// Their value difference relative to the range of the function.
        gap: f64,
    },
}

/// A chart's kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ChartKind {
    /// Four corners.
    Quad,
    /// Eight corners (a rhombus chart around a saddle).
    Octagon,
}

/// One chart of the layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// Its id (the `chart` value of its faces).
    pub id: u32,
    /// Quad or octagon.
    pub kind: ChartKind,
    /// Corners in boundary order (counter-clockwise seen from outside).
    pub corners: Vec<VertexId>,
    /// Its boundary loop (counter-clockwise), corners included.
    pub boundary: Vec<VertexId>,
    /// Its faces.
    pub faces: Vec<FaceId>,
}

/// The layout: the refined mesh and its charts.
#[derive(Clone, Debug)]
pub struct Layout {
    /// The input mesh with all contours and flow paths embedded (attribute `f` holds the
    /// function).
    pub mesh: TriMesh,
    /// The charts.
    pub charts: Vec<Chart>,
    /// Chart of every face.
    pub chart_of_face: Vec<u32>,
    /// Seconds for coarse charts + rhombi.
    pub chart_seconds: f64,
    /// Seconds for T-junction removal and cap splitting.
    pub t_removal_seconds: f64,
    /// When the layout was refined by Catmull–Clark subdivision (odd caps, see
    /// [`super::subdivide`]): the chartification it was refined from. All charts are quads
    /// then.
    pub subdivision: Option<Subdivision>,
    /// The rhombus size factor it was built with: [`LayoutOptions::d`], or the retry of
    /// [`D_RETRIES`] that succeeded where the asked size failed.
    pub d: f64,
}

#[derive(Clone)]
struct Builder {
    mesh: TriMesh,
    curves: Curves,
    /// Curve id of every contour.
    contour_curve: Vec<u32>,
    contours: Vec<Contour>,
    saddles: Vec<VertexId>,
    embed: EmbedOptions,
    /// The squared bounding-box diagonal (splits never change the bounding box).
    diag2: f64,
    /// [`FlowOptions::min_gap`] of every flow path: [`MIN_GAP`] of the mean input edge.
    min_gap: f64,
    /// The last [`Builder::barriers`] without exceptions and the curves it was made from:
    /// rebuilding the sets from every curve for every path dominated chartification, and
    /// the curves change far less often than paths are traced. Shared by clones.
    barrier_cache: RefCell<Option<Rc<BarrierCache>>>,
}

/// [`Builder::barriers`] with no exceptions, for the curves in state `state` (it depends on nothing
/// else that changes: saddles, the input vertex count and the gap are fixed).
#[derive(Debug)]
struct BarrierCache {
    /// [`Curves::state`] of the curves the options were made from.
    state: u64,
    /// Their number of chains and [`Curves::synced`].
    chains: usize,
    synced: usize,
    options: FlowOptions,
}

/// Grown barrier sets checked against a rebuild (the library's tests).
#[cfg(test)]
static GROWN_CHECKED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// A state of a [`Builder`] to return to ([`Builder::mark`]): the mesh's mark (its edits
/// since are undone, not copied) and a copy of the curves, small beside the mesh. The rest
/// of a builder never changes once it is made (the contours' vertices are curves, the
/// barrier cache is keyed by the curves' state).
struct BuilderMark {
    mesh: EditMark,
    curves: Curves,
}

fn fail(s: impl Into<String>) -> LayoutError {
    LayoutError::Failed(s.into())
}

impl Builder {
    /// Names the current state ([`Builder::restore`] returns to it). The mesh records its
    /// edits from the first mark on.
    fn mark(&mut self) -> BuilderMark {
        BuilderMark {
            mesh: self.mesh.mark(),
            curves: self.curves.clone(),
        }
    }

    /// Returns to the state `m` names (the same as a copy of the builder taken then: the
    /// mesh's arrays and the curves are equal to what they were). Marks taken after `m` are
    /// no longer usable; `m` is.
    fn restore(&mut self, m: &BuilderMark) -> Result<(), LayoutError> {
        self.mesh
            .undo_to(&m.mesh)
            .map_err(|e| fail(format!("returning to an earlier layout state: {e}")))?;
        self.curves = m.curves.clone();
        Ok(())
    }

    /// A face at a vertex of `chain` with area at most [`MIN_AREA`] of the squared
    /// bounding-box diagonal (embedding a chain makes new faces only at its vertices).
    fn sliver_at(&self, chain: &[VertexId]) -> Option<FaceId> {
        let min = MIN_AREA * self.diag2;
        chain.iter().find_map(|&v| {
            self.mesh
                .outgoing(v)
                .map(|h| self.mesh.face(h))
                .find(|&f| !(self.mesh.face_area(f) > min))
        })
    }

    fn f(&self) -> &[f64] {
        self.mesh.attribute(F).unwrap_or(&[])
    }

    fn contour_vertices(&self, c: usize) -> &[VertexId] {
        &self.curves.chains[self.contour_curve[c] as usize].vertices
    }

    /// Stop set: the edges and vertices of the given contours.
    fn contour_stops(&self, contours: &[usize]) -> Stops {
        let mut s = Stops::default();
        let total: usize = contours
            .iter()
            .map(|&c| self.contour_vertices(c).len())
            .sum();
        s.edges.reserve(total);
        for &c in contours {
            let vs = self.contour_vertices(c);
            for i in 0..vs.len() {
                s.edges.insert(vs[i], vs[(i + 1) % vs.len()]);
                s.vertices.insert(vs[i]);
            }
        }
        s
    }

    /// Barriers: every flow/spoke curve and every saddle, minus `allow` vertices.
    fn barriers(&self, allow: &[VertexId]) -> FlowOptions {
        let base = self.barrier_base();
        let mut o = base.options.clone();
        for &v in allow {
            o.barrier_vertices.remove(v);
        }
        o
    }

    /// [`Builder::barriers`] with no exceptions, from the cache (made first if the curves
    /// changed since).
    fn barrier_base(&self) -> Rc<BarrierCache> {
        let cached = self
            .barrier_cache
            .borrow()
            .as_ref()
            .filter(|c| c.state == self.curves.state())
            .cloned();
        if let Some(c) = cached {
            return c;
        }
        // Curves that grew from the cached ones (chains added, splits replayed): the same
        // changes made to the cached sets.
        let older = self
            .barrier_cache
            .borrow()
            .as_ref()
            .filter(|c| {
                self.curves.descends_from(c.state)
                    && c.chains <= self.curves.chains.len()
                    && c.synced <= self.curves.synced()
            })
            .is_some();
        let taken = if older {
            self.barrier_cache.borrow_mut().take()
        } else {
            None
        };
        if let Some(rc) = taken {
            let mut c = Rc::try_unwrap(rc).unwrap_or_else(|rc| BarrierCache {
                state: rc.state,
                chains: rc.chains,
                synced: rc.synced,
                options: rc.options.clone(),
            });
            self.grow_barriers(&mut c);
            // In the library's own tests every grown set is checked against a rebuild.
            #[cfg(test)]
            {
                let fresh = self.build_barriers();
                assert!(
                    fresh.barrier_edges == c.options.barrier_edges
                        && fresh.barrier_vertices == c.options.barrier_vertices
                        && fresh.no_along == c.options.no_along
                        && fresh.cross_once == c.options.cross_once,
                    "grown barriers differ from rebuilt ones"
                );
                GROWN_CHECKED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            let c = Rc::new(c);
            *self.barrier_cache.borrow_mut() = Some(Rc::clone(&c));
            return c;
        }
        {
            {
                let mut options = self.build_barriers();
                // Room for [`Builder::barriers_from`]'s contour, so that adding it to a
                // clone does not rehash the whole table.
                let longest = self
                    .curves
                    .chains
                    .iter()
                    .filter(|c| matches!(c.kind, CurveKind::Contour(_)))
                    .map(|c| c.vertices.len())
                    .max()
                    .unwrap_or(0);
                options.barrier_edges.reserve(longest);
                let c = Rc::new(BarrierCache {
                    state: self.curves.state(),
                    chains: self.curves.chains.len(),
                    synced: self.curves.synced(),
                    options,
                });
                *self.barrier_cache.borrow_mut() = Some(Rc::clone(&c));
                c
            }
        }
    }

    /// Brings barriers made from an earlier state of the curves (`c`) up to their current
    /// state: the edge splits replayed since split the sets' edges the same way (a split flow
    /// edge's new vertex is a barrier; a split contour edge's is on its contour), and the
    /// chains added since are added as [`Builder::build_barriers`] adds every chain. The sets
    /// then hold what a rebuild would put in them.
    fn grow_barriers(&self, c: &mut BarrierCache) {
        let o = &mut c.options;
        let log = self.mesh.edge_split_log();
        let end = self.curves.synced().min(log.len());
        for &[a, b, m] in log.get(c.synced..end).unwrap_or(&[]) {
            if o.barrier_edges.remove(a, b) {
                o.barrier_edges.insert(a, m);
                o.barrier_edges.insert(m, b);
                o.barrier_vertices.insert(m);
            } else if o.no_along.remove(a, b) {
                o.no_along.insert(a, m);
                o.no_along.insert(m, b);
                o.cross_once.split_edge(a, b, m);
            }
        }
        let n0 = self.mesh.input_vertex_count();
        for (id, ch) in self.curves.chains.iter().enumerate().skip(c.chains) {
            add_chain_barriers(o, id as u32, ch, n0);
        }
        c.state = self.curves.state();
        c.chains = self.curves.chains.len();
        c.synced = self.curves.synced();
    }

    /// [`Builder::barriers`] with no exceptions, built from the curves.
    fn build_barriers(&self) -> FlowOptions {
        let mut o = FlowOptions {
            max_steps: 1_000_000,
            min_gap: self.min_gap,
            ..FlowOptions::default()
        };
        // Sized up front (growing the tables rehashed them several times).
        let (mut paths, mut contours) = (0, 0);
        for ch in &self.curves.chains {
            match ch.kind {
                CurveKind::Flow | CurveKind::Spoke => paths += ch.vertices.len(),
                CurveKind::Contour(_) => contours += ch.vertices.len(),
            }
        }
        o.barrier_edges.reserve(paths);
        o.no_along.reserve(contours);
        o.cross_once.reserve(contours);
        let n0 = self.mesh.input_vertex_count();
        let is_contour = |ch: &super::curves::Chain| matches!(ch.kind, CurveKind::Contour(_));
        for (id, ch) in self.curves.chains.iter().enumerate() {
            if !is_contour(ch) {
                add_chain_barriers(&mut o, id as u32, ch, n0);
            }
        }
        for &s in &self.saddles {
            o.barrier_vertices.insert(s);
        }
        for (id, ch) in self.curves.chains.iter().enumerate() {
            if is_contour(ch) {
                add_chain_barriers(&mut o, id as u32, ch, n0);
            }
        }
        o
    }

    /// Barriers for a path starting at `x` on a contour: the usual ones, plus every contour
    /// through `x` (all its edges, all its vertices but `x`). Embedded contours pass through
    /// snapped vertices a little off their level, so a monotone path could otherwise cross its
    /// own contour twice; walled off, it must leave on the right side at once (the tracer
    /// backtracks out of the wrong one).
    fn barriers_from(&self, x: VertexId, allow: &[VertexId]) -> FlowOptions {
        let mut o = self.barriers(allow);
        wall_contours_through(&mut o, &self.curves, x);
        o
    }

    /// Traces from `start` and embeds the path as a flow curve; returns its chain.
    fn flow(
        &mut self,
        start: VertexId,
        dir: Direction,
        stops: &Stops,
        opts: &FlowOptions,
        kind: CurveKind,
    ) -> Result<Vec<VertexId>, LayoutError> {
        let path = trace_flow(
            &self.mesh,
            self.f(),
            SurfacePoint::Vertex(start),
            dir,
            stops,
            opts,
        )?;
        if let FlowEnd::Critical(v) = path.end
            && !stops.vertices.contains(v)
        {
            return Err(fail(format!(
                "flow path from vertex {start} reached critical vertex {v} instead of its target"
            )));
        }
        self.embed_path(start, &path.points, kind)
    }

    /// Embeds traced points (starting at vertex `start`) as a curve; returns its chain.
    fn embed_path(
        &mut self,
        start: VertexId,
        points: &[SurfacePoint],
        kind: CurveKind,
    ) -> Result<Vec<VertexId>, LayoutError> {
        let chain = crate::trace::embed::embed_polyline(&mut self.mesh, points, &self.embed)?;
        self.curves.sync(&self.mesh);
        if chain.len() < 2 {
            return Err(fail(format!(
                "flow path from vertex {start} is empty (traced {points:?})"
            )));
        }
        self.curves.add(chain.clone(), false, kind);
        Ok(chain)
    }

    /// The rhombus side from corner `x` as the part, up to its first point on an `others`
    /// contour, of a path traced on through that contour to a cap contour (`caps`): so the
    /// side ends where its continuation can go on. `None` when no such path is found.
    fn side_through(
        &self,
        x: VertexId,
        into: Direction,
        others: &[usize],
        caps: &[usize],
    ) -> Option<Vec<SurfacePoint>> {
        let stops = self.contour_stops(caps);
        let o = self.barriers_from(x, &[x]);
        let path = trace_flow(
            &self.mesh,
            self.f(),
            SurfacePoint::Vertex(x),
            into,
            &stops,
            &o,
        )
        .ok()?;
        if !matches!(path.end, FlowEnd::Stop(_)) {
            return None;
        }
        let on_other = self.contour_stops(others);
        let i = path.points.iter().skip(1).position(|&p| match p {
            SurfacePoint::Vertex(v) => on_other.vertices.contains(v),
            SurfacePoint::Edge(h, _) => on_other.edges.contains_halfedge(&self.mesh, h),
            SurfacePoint::Face(..) => false,
        })?;
        Some(path.points[..i + 2].to_vec())
    }

    /// Cumulative arc length around a closed chain.
    fn arclength(&self, vs: &[VertexId]) -> Vec<f64> {
        let mut s = vec![0.0; vs.len() + 1];
        for i in 0..vs.len() {
            let (a, b) = (vs[i], vs[(i + 1) % vs.len()]);
            s[i + 1] = s[i] + norm(sub(self.mesh.position(b), self.mesh.position(a)));
        }
        s
    }

    /// Where arc length `t` (mod length) falls on contour `c`: an existing chain vertex if it is
    /// close (within a quarter of the edge) and was made by the contour (input vertices on a
    /// contour were snapped onto it and are a little off its level), else a point of the
    /// contour edge `a–b` at parameter `u` (kept within `[0.2, 0.8]`).
    fn contour_spot(&self, c: usize, t: f64) -> Result<(VertexId, VertexId, f64), VertexId> {
        let vs = self.contour_vertices(c);
        let s = self.arclength(vs);
        let len = s[vs.len()];
        let t = t.rem_euclid(len.max(f64::MIN_POSITIVE));
        let i = s
            .partition_point(|&x| x <= t)
            .saturating_sub(1)
            .min(vs.len() - 1);
        let (a, b) = (vs[i], vs[(i + 1) % vs.len()]);
        let el = s[i + 1] - s[i];
        let u = if el > 0.0 { (t - s[i]) / el } else { 0.0 };
        let n0 = self.mesh.input_vertex_count();
        if u < 0.25 && a.idx() >= n0 {
            return Err(a);
        }
        if u > 0.75 && b.idx() >= n0 {
            return Err(b);
        }
        Ok((a, b, u.clamp(0.2, 0.8)))
    }

    /// A vertex on contour `c` at arc length `t` (see [`Builder::contour_spot`]), splitting the
    /// contour edge when needed.
    fn point_on_contour(&mut self, c: usize, t: f64) -> Result<VertexId, LayoutError> {
        let (a, b, u) = match self.contour_spot(c, t) {
            Err(v) => return Ok(v),
            Ok(x) => x,
        };
        let h = self
            .mesh
            .find_halfedge(a, b)
            .ok_or_else(|| fail("contour edge vanished"))?;
        let m = self
            .mesh
            .split_edge(h, u)
            .map_err(|e| fail(e.to_string()))?;
        self.curves.sync(&self.mesh);
        Ok(m)
    }

    /// The surface point [`Builder::point_on_contour`] would insert, without inserting it.
    fn contour_point(&self, c: usize, t: f64) -> Option<SurfacePoint> {
        match self.contour_spot(c, t) {
            Err(v) => Some(SurfacePoint::Vertex(v)),
            Ok((a, b, u)) => self
                .mesh
                .find_halfedge(a, b)
                .map(|h| SurfacePoint::Edge(h, u)),
        }
    }

    /// The separatrix of saddle `s` starting with its edge to `u` (traced with `opts` down or
    /// up to contour `c1`): the arc-length position of its end on `c1` and its points from `u`.
    fn separatrix_end(
        &self,
        s: VertexId,
        u: VertexId,
        dir: Direction,
        c1: usize,
        opts: &FlowOptions,
    ) -> Result<(f64, Vec<SurfacePoint>), LayoutError> {
        let stops1 = self.contour_stops(&[c1]);
        let (end, points) = if stops1.vertices.contains(u) {
            // The saddle touches its contour: the separatrix ends after one edge.
            (
                FlowEnd::Stop(SurfacePoint::Vertex(u)),
                vec![SurfacePoint::Vertex(u)],
            )
        } else {
            let path = trace_flow(
                &self.mesh,
                self.f(),
                SurfacePoint::Vertex(u),
                dir,
                &stops1,
                opts,
            )?;
            (path.end, path.points)
        };
        let end = match end {
            FlowEnd::Stop(p) => p,
            FlowEnd::Critical(v) => {
                return Err(fail(format!(
                    "separatrix of saddle {s} reached critical vertex {v} before its contour"
                )));
            }
        };
        let pos = match end {
            SurfacePoint::Vertex(v) => self.position_on_contour(c1, v),
            SurfacePoint::Edge(h, t) => {
                let (x, y) = (self.mesh.from(h), self.mesh.to(h));
                match (
                    self.position_on_contour(c1, x),
                    self.position_on_contour(c1, y),
                ) {
                    (Some(px), Some(py)) => {
                        let vs = self.contour_vertices(c1);
                        let len = self.arclength(vs)[vs.len()];
                        let d = (py - px).rem_euclid(len);
                        if d < len / 2.0 {
                            Some(px + t * d)
                        } else {
                            Some(py + (1.0 - t) * (len - d))
                        }
                    }
                    _ => None,
                }
            }
            SurfacePoint::Face(..) => None,
        }
        .ok_or_else(|| fail(format!("separatrix of saddle {s} missed its contour")))?;
        Ok((pos, points))
    }

    /// Arc-length position of vertex `v` on contour `c`.
    fn position_on_contour(&self, c: usize, v: VertexId) -> Option<f64> {
        let vs = self.contour_vertices(c);
        let s = self.arclength(vs);
        vs.iter().position(|&x| x == v).map(|i| s[i])
    }
}

/// The coarse chartification: which contours bound each Reeb node's region (cap or saddle
/// region).
struct Coarse {
    /// Contours bounding each node's region (contour indices).
    node_contours: Vec<Vec<usize>>,
}

/// Builds the layout of `mesh` for the function and Reeb graph in `topo`.
pub fn build_layout(
    mesh: &TriMesh,
    topo: &Topology,
    opts: &LayoutOptions,
) -> Result<Layout, LayoutError> {
    crate::parallel::on_pool(|| build_layout_here(mesh, topo, opts))
}

/// [`build_layout`] on the calling thread.
fn build_layout_here(
    mesh: &TriMesh,
    topo: &Topology,
    opts: &LayoutOptions,
) -> Result<Layout, LayoutError> {
    let t0 = std::time::Instant::now();
    // Saddles of multiplicity m > 1 are first unfolded into m simple ones (new vertices on
    // existing edges, so the first vertices stay the input's), flat Reeb arcs (critical points
    // at one level, joined by an arc) are given some height, and the topology is recomputed.
    let unfolded;
    let multi = topo
        .reeb
        .nodes
        .iter()
        .any(|n| n.kind == CriticalKind::Saddle && n.multiplicity > 1);
    let (mesh, topo) = if multi
        || !crate::topology::unfold::flat_arcs(&topo.reeb, &topo.function.values).is_empty()
    {
        let mut m2 = mesh.clone();
        let mut f = topo.function.values.clone();
        if multi {
            crate::topology::unfold::unfold_multi_saddles(&mut m2, &mut f)
                .map_err(|e| fail(format!("unfolding saddles: {e}")))?;
        }
        let (function, reeb) = crate::topology::unfold::lift_flat_arcs(&m2, &f)
            .map_err(|e| fail(format!("Reeb graph after unfolding saddles: {e}")))?;
        for n in &reeb.nodes {
            if n.kind == CriticalKind::Saddle && n.multiplicity > 1 {
                return Err(LayoutError::MultiSaddle {
                    vertex: n.vertex,
                    m: n.multiplicity,
                });
            }
        }
        let t = with_function(&m2, topo, function, reeb);
        unfolded = (m2, t);
        (&unfolded.0, &unfolded.1)
    } else {
        (mesh, topo)
    };
    let first = match at_every_size(mesh, topo, opts, t0) {
        Ok(l) => return Ok(l),
        Err(e) => e,
    };
    let Some((a, b, gap)) = degenerate_field(topo)
        .filter(|_| matches!(first, LayoutError::Trace(_) | LayoutError::Failed(_)))
    else {
        return Err(first);
    };
    // Two critical points nearly tied (not within the round-off `flat_arcs` lifts, but too
    // close for two contours between their levels, e.g. the saddles of two handles 1e-6 of
    // the range apart): lift the arcs that low as flat ones are and try again before
    // reporting the field as degenerate. Layouts that succeed are never changed by this.
    if let Ok((function, reeb)) =
        crate::topology::unfold::lift_arcs_below(mesh, &topo.function.values, DEGENERATE_GAP)
        && function.values != topo.function.values
    {
        let lifted = with_function(mesh, topo, function, reeb);
        match at_every_size(mesh, &lifted, opts, t0) {
            Ok(l) => {
                debug_note(format_args!(
                    "layout failed ({first}); built after lifting arcs below {DEGENERATE_GAP} of the range"
                ));
                return Ok(l);
            }
            Err(e) => debug_note(format_args!("after lifting nearly flat arcs: {e}")),
        }
    }
    Err(LayoutError::DegenerateField { a, b, gap })
}

/// `topo` with another (unfolded or lifted) simple function on `mesh` and its Reeb graph:
/// the critical points are recomputed, the field and timings kept.
fn with_function(
    mesh: &TriMesh,
    topo: &Topology,
    function: crate::field::SimpleFunction,
    reeb: crate::topology::ReebGraph,
) -> Topology {
    Topology {
        field: topo.field.clone(),
        critical_points: crate::topology::critical::critical_points(mesh, &function),
        function,
        simplification: topo.simplification.clone(),
        reeb,
        field_seconds: topo.field_seconds,
        reeb_seconds: topo.reeb_seconds,
    }
}

/// [`build_unfolded`] at the asked rhombus size, then at the [`D_RETRIES`] sizes: a flow path
/// that cannot be traced or embedded at one size (paths crowded into one corridor, blocked by
/// barriers, or a sliver) usually can at another — the paper's `d` sets the distance between
/// adjacent flow paths. The layout records the size it was built with; the error is the one
/// at the asked size.
fn at_every_size(
    mesh: &TriMesh,
    topo: &Topology,
    opts: &LayoutOptions,
    t0: std::time::Instant,
) -> Result<Layout, LayoutError> {
    let at = |o: &LayoutOptions| {
        build_unfolded(mesh, topo, o, t0).map(|mut l| {
            l.d = o.d;
            l
        })
    };
    let first = match at(opts) {
        Ok(l) => return Ok(l),
        Err(e) => e,
    };
    if !matches!(first, LayoutError::Trace(_) | LayoutError::Failed(_)) {
        return Err(first);
    }
    for factor in D_RETRIES {
        let o = LayoutOptions {
            d: opts.d * factor,
            ..*opts
        };
        match at(&o) {
            Ok(l) => {
                debug_note(format_args!(
                    "layout with d = {} failed ({first}); built with d = {}",
                    opts.d, o.d
                ));
                return Ok(l);
            }
            Err(e) => debug_note(format_args!("retry with d = {}: {e}", o.d)),
        }
    }
    Err(first)
}

/// Relative gap (of the function's range) below which two critical points joined by a Reeb
/// arc make the function degenerate for the layout ([`LayoutError::DegenerateField`]).
/// Before reporting it, [`build_layout`] lifts the arcs this low
/// ([`crate::topology::unfold::lift_arcs_below`]) and tries again.
pub const DEGENERATE_GAP: f64 = 1e-5;

/// The two ends of the Reeb arc of smallest value gap, when that gap is below
/// [`DEGENERATE_GAP`] of the function's range: a critical circle or plateau broken only by the
/// symbolic perturbation or round-off in the coordinates (a height field along a torus's axis: 1e-7), where contours run along a
/// level set that is flat to round-off and flow paths cannot be kept apart from them.
fn degenerate_field(topo: &Topology) -> Option<(VertexId, VertexId, f64)> {
    let f = &topo.function.values;
    let (lo, hi) = f
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let range = hi - lo;
    if !(range > 0.0) {
        return None;
    }
    let nodes = &topo.reeb.nodes;
    topo.reeb
        .arcs
        .iter()
        .filter(|a| a.lower != a.upper)
        .filter_map(|a| {
            let (l, u) = (nodes.get(a.lower as usize)?, nodes.get(a.upper as usize)?);
            Some((l.vertex, u.vertex, (u.value - l.value).abs() / range))
        })
        .min_by(|x, y| x.2.total_cmp(&y.2))
        .filter(|x| x.2 < DEGENERATE_GAP)
}

/// Factors of [`LayoutOptions::d`] [`build_layout`] retries with, in order, when the layout
/// fails at the asked size.
pub const D_RETRIES: [f64; 4] = [0.75, 1.33, 0.5, 2.0];

/// [`build_layout`] at one rhombus size, on a mesh whose saddles are simple (`t0`: when the
/// layout began, for its timings).
fn build_unfolded(
    mesh: &TriMesh,
    topo: &Topology,
    opts: &LayoutOptions,
    t0: std::time::Instant,
) -> Result<Layout, LayoutError> {
    // The copy of the mesh to refine and the contours' levels and starts, side by side.
    let ((m, with_f, mean_edge), specs) = rayon::join(
        || {
            let mut m = mesh.clone();
            let with_f = m.set_attribute(F, topo.function.values.clone()).is_some();
            (m, with_f, mesh.mean_edge_length())
        },
        || contour_specs(mesh, &topo.function, &topo.reeb, &opts.contours),
    );
    if !with_f {
        return Err(fail("function length"));
    }
    let mut m = m;
    let specs = specs?;
    // The attribute is the simple function itself: its critical points are the topology's.
    let critical: crate::mesh::ids::IdHashSet<u32> =
        topo.critical_points.iter().map(|c| c.vertex.0).collect();
    let contours = embed_contours_avoiding(&mut m, F, &specs, &opts.contours, &critical)?;
    let mut curves = Curves::new(&m);
    let contour_curve: Vec<u32> = contours
        .iter()
        .enumerate()
        .map(|(i, c)| curves.add(c.vertices.clone(), true, CurveKind::Contour(i as u32)))
        .collect();
    let saddles: Vec<VertexId> = topo
        .reeb
        .nodes
        .iter()
        .filter(|n| n.kind == CriticalKind::Saddle)
        .map(|n| n.vertex)
        .collect();
    let (lo, hi) = m.bounding_box();
    let diag2 = (0..3).map(|k| (hi[k] - lo[k]) * (hi[k] - lo[k])).sum();
    let mut b = Builder {
        mesh: m,
        curves,
        contour_curve,
        contours,
        saddles,
        embed: EmbedOptions::default(),
        diag2,
        min_gap: MIN_GAP * mean_edge,
        barrier_cache: RefCell::new(None),
    };

    // Contours bounding each node's region.
    let reeb = &topo.reeb;
    let mut node_contours: Vec<Vec<usize>> = vec![Vec::new(); reeb.nodes.len()];
    for (ci, c) in b.contours.iter().enumerate() {
        let arc = reeb.arcs[c.arc as usize];
        if c.which == 0 {
            node_contours[arc.lower as usize].push(ci);
        } else {
            node_contours[arc.upper as usize].push(ci);
        }
    }
    let coarse = Coarse { node_contours };

    let cap_nodes: Vec<usize> = (0..reeb.nodes.len())
        .filter(|&i| reeb.nodes[i].kind != CriticalKind::Saddle)
        .collect();
    let cap_contour: BTreeMap<usize, usize> = cap_nodes
        .iter()
        .filter_map(|&i| coarse.node_contours[i].first().map(|&c| (i, c)))
        .collect();
    if let Some(&n) = cap_nodes.iter().find(|n| !cap_contour.contains_key(n)) {
        return Err(fail(format!(
            "extremum at vertex {} has no contour around it",
            reeb.nodes[n].vertex
        )));
    }
    let all_cap_contours: Vec<usize> = cap_contour.values().copied().collect();

    // ---- Rhombus charts ----
    // Rhombus corners and the direction to continue each away from its saddle.
    let mut continuations: Vec<(VertexId, Direction, usize)> = Vec::new();
    // The rank of each continuation's saddle among the saddles (by value): with the kind of
    // corner, a label of the path that does not depend on the triangulation (see
    // [`canonical_parity`]).
    let mut origin: Vec<usize> = Vec::new();
    let saddle_rank: HashMap<usize, usize> = {
        let mut s: Vec<usize> = (0..reeb.nodes.len())
            .filter(|&i| reeb.nodes[i].kind == CriticalKind::Saddle)
            .collect();
        let f = b.f();
        s.sort_by(|&x, &y| f[reeb.nodes[x].vertex.idx()].total_cmp(&f[reeb.nodes[y].vertex.idx()]));
        s.into_iter().enumerate().map(|(r, n)| (n, r)).collect()
    };
    for (ni, node) in reeb.nodes.iter().enumerate() {
        if node.kind != CriticalKind::Saddle {
            continue;
        }
        let s = node.vertex;
        let lower: Vec<usize> = coarse.node_contours[ni]
            .iter()
            .copied()
            .filter(|&c| b.contours[c].which == 1)
            .collect();
        let upper: Vec<usize> = coarse.node_contours[ni]
            .iter()
            .copied()
            .filter(|&c| b.contours[c].which == 0)
            .collect();
        let (c1, others, to_single) = match (lower.len(), upper.len()) {
            (1, 2) => (lower[0], upper.clone(), Direction::Descend),
            (2, 1) => (upper[0], lower.clone(), Direction::Ascend),
            (l, u) => {
                return Err(fail(format!(
                    "saddle at vertex {s} has {l} lower and {u} upper contours"
                )));
            }
        };
        // Separatrices to C1: from the steepest edge of each wedge on C1's side.
        let f = b.f().to_vec();
        let ring: Vec<_> = b.mesh.outgoing(s).collect();
        let on_side = |h: crate::mesh::HalfedgeId| {
            let w = f[b.mesh.to(h).idx()];
            if to_single == Direction::Descend {
                w < f[s.idx()]
            } else {
                w > f[s.idx()]
            }
        };
        let mut wedges: Vec<(usize, usize)> = Vec::new();
        let k = ring.len();
        let startw = (0..k).find(|&i| on_side(ring[i]) && !on_side(ring[(i + k - 1) % k]));
        let Some(startw) = startw else {
            return Err(fail(format!("saddle at vertex {s} has no wedges")));
        };
        let mut i = 0;
        while i < k {
            let j0 = (startw + i) % k;
            if on_side(ring[j0]) {
                let mut len = 1;
                while len < k && on_side(ring[(j0 + len) % k]) {
                    len += 1;
                }
                wedges.push((j0, (j0 + len - 1) % k));
                i += len;
            } else {
                i += 1;
            }
        }
        if wedges.len() != 2 {
            return Err(fail(format!(
                "saddle at vertex {s} has {} wedges toward its single contour",
                wedges.len()
            )));
        }
        let mut ps: Vec<f64> = Vec::new();
        let mut first_path: Vec<SurfacePoint> = Vec::new();
        for &(w0, w1) in &wedges {
            let h = steepest_neighbor(&b.mesh, &f, s, to_single, Some((ring[w0], ring[w1])))
                .ok_or_else(|| fail(format!("no steepest edge at saddle {s}")))?;
            let u = b.mesh.to(h);
            let (pos, points) = b.separatrix_end(s, u, to_single, c1, &FlowOptions::default())?;
            if first_path.is_empty() {
                first_path = points;
            }
            ps.push(pos);
        }
        let vs = b.contour_vertices(c1).to_vec();
        let len = b.arclength(&vs)[vs.len()];
        let apart = |ps: &[f64]| {
            let gap = (ps[1] - ps[0]).rem_euclid(len);
            gap.min(len - gap)
        };
        if apart(&ps) < 1e-12 * len {
            // Steepest paths of a PL function can merge (both separatrices running down one
            // valley), but flow paths never merge: the second separatrix is traced again with
            // the first as a barrier (embedded in a copy of the mesh; splits keep arc lengths
            // on the contour), so it runs beside it and meets the contour at its own point.
            let h = steepest_neighbor(
                &b.mesh,
                &f,
                s,
                to_single,
                Some((ring[wedges[1].0], ring[wedges[1].1])),
            )
            .ok_or_else(|| fail(format!("no steepest edge at saddle {s}")))?;
            let u = b.mesh.to(h);
            // The first path goes into the mesh only for this trace: undone after it.
            let unmerged = b.mark();
            let copy = &mut b;
            let points: Vec<SurfacePoint> = std::iter::once(SurfacePoint::Vertex(s))
                .chain(first_path.iter().copied())
                .collect();
            let chain = crate::trace::embed::embed_polyline(&mut copy.mesh, &points, &copy.embed)?;
            copy.curves.sync(&copy.mesh);
            let mut o = FlowOptions::default();
            for w in chain.windows(2) {
                o.barrier_edges.insert(w[0], w[1]);
            }
            for &v in &chain {
                o.barrier_vertices.insert(v);
            }
            if let Ok((pos, _)) = copy.separatrix_end(s, u, to_single, c1, &o) {
                ps[1] = pos;
            }
            b.restore(&unmerged)?;
            if std::env::var_os("TOPCHART_DEBUG").is_some() {
                eprintln!(
                    "separatrices of saddle {s} merged; retraced apart: {:.3e} of the contour",
                    apart(&ps) / len
                );
            }
        }
        let (p1, p2) = (ps[0].rem_euclid(len), ps[1].rem_euclid(len));
        let gap = apart(&ps);
        if gap < 1e-12 * len {
            return Err(fail(format!(
                "both separatrices of saddle {s} meet one point"
            )));
        }
        // The rhombus, retried with other sizes when a continuation from one of its eight
        // corners would be blocked at once (e.g. a far-side corner landing where the contour
        // runs through snapped input vertices, leaving no monotone way across it); if every
        // size is blocked, the first one is kept and the continuation stage reports it.
        let into = to_single.reverse();
        let snapshot = b.mark();
        let mut first: Option<(Builder, [VertexId; 4], [VertexId; 4])> = None;
        let mut first_err: Option<LayoutError> = None;
        let mut chosen: Option<([VertexId; 4], [VertexId; 4])> = None;
        // Separatrix ends closer than a few edges (both separatrices run down one valley of
        // the PL field, the second retraced beside the first) may leave no room for the two
        // corners between them at any size: then, and only if no rhombus could be built at
        // all, the second end is moved away from the first, on its side, to
        // `WIDENED_ENDS` mean edges (the corners' sides are traced from the corners, so the
        // ends only place them; a rhombus whose sides end wrongly fails its chart check).
        let ahead = (p2 - p1).rem_euclid(len) < 0.5 * len;
        let widened = WIDENED_ENDS
            .iter()
            .map(|&k| k * mean_edge)
            .filter(|&g| g > gap && g < 0.25 * len)
            .map(|g| {
                let q = if ahead { p1 + g } else { p1 - g };
                (q.rem_euclid(len), g)
            });
        let end_choices: Vec<(f64, f64)> = std::iter::once((p2, gap)).chain(widened).collect();
        let attempts = end_choices
            .iter()
            .enumerate()
            .flat_map(|(i, &e)| RHOMBUS_ATTEMPTS.iter().map(move |&a| (i, e, a)));
        for (attempt, (widening, (p2, gap), (scale, through))) in attempts.enumerate() {
            if widening > 0 && (chosen.is_some() || first.is_some()) {
                break;
            }
            if attempt > 0 {
                b.restore(&snapshot)?;
            }
            let r = (scale * opts.d * mean_edge).min(0.3 * gap);
            let caps = through.then_some(&all_cap_contours[..]);
            let site = RhombusSite {
                saddle: s,
                c1,
                others: &others,
                ends: [p1, p2],
                into,
            };
            match rhombus(&mut b, &site, r, caps) {
                Err(e) => {
                    first_err.get_or_insert(e);
                }
                Ok((corners, ends)) => {
                    let starts: Vec<(VertexId, Direction)> = corners
                        .iter()
                        .map(|&x| (x, to_single))
                        .chain(ends.iter().map(|&q| (q, into)))
                        .collect();
                    let clear = !any_continuation_blocked(&b, &starts, &all_cap_contours);
                    if clear {
                        chosen = Some((corners, ends));
                        break;
                    }
                    if first.is_none() {
                        first = Some((b.clone(), corners, ends));
                    }
                }
            }
        }
        let (corners, ends) = match (chosen, first, first_err) {
            (Some(x), _, _) => x,
            (None, Some((kept, corners, ends)), _) => {
                b = kept;
                (corners, ends)
            }
            (None, None, Some(e)) => return Err(e),
            (None, None, None) => return Err(fail(format!("rhombus of saddle {s}: no size"))),
        };
        let rank = saddle_rank.get(&ni).copied().unwrap_or(usize::MAX);
        for &x in &corners {
            continuations.push((x, to_single, 0));
            origin.push(rank);
        }
        for &q in &ends {
            continuations.push((q, into, 1));
            origin.push(rank);
        }
    }
    let chart_seconds = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();

    // ---- T-junction removal: continue every rhombus corner to a cap ----
    // Points on each cap contour.
    let mut cap_points: BTreeMap<usize, Vec<VertexId>> = BTreeMap::new();
    let record_end = |b: &Builder, v: VertexId, cap_points: &mut BTreeMap<usize, Vec<VertexId>>| {
        for (&node, &c) in &cap_contour {
            if b.contour_vertices(c).contains(&v) {
                cap_points.entry(node).or_default().push(v);
                return true;
            }
        }
        false
    };
    // Paths are traced in order, each with the earlier ones as barriers; a path the earlier
    // ones block is moved to the front and all are traced again from the state before them.
    let before = b.mark();
    let mut order: Vec<usize> = (0..continuations.len()).collect();
    // The label of every cap point a continuation put there.
    let mut point_key: HashMap<VertexId, String> = HashMap::new();
    for attempt in 0.. {
        let mut failed = None;
        for (pos, &k) in order.iter().enumerate() {
            let (x, dir, tag) = continuations[k];
            let key = format!("{}{}", if tag == 0 { 'c' } else { 'e' }, origin[k]);
            // A corner already on a cap contour needs no continuation.
            if record_end(&b, x, &mut cap_points) {
                point_key.insert(x, key);
                continue;
            }
            let stops = b.contour_stops(&all_cap_contours);
            let o = b.barriers_from(x, &[x]);
            let traced = b
                .flow(x, dir, &stops, &o, CurveKind::Flow)
                .and_then(|chain| {
                    // Faces only get smaller: a sliver now fails the layout later anyway, so it
                    // counts as blocked (this path is moved to the front and all are retraced).
                    let Some(f) = b.sliver_at(&chain) else {
                        return Ok(chain);
                    };
                    if std::env::var_os("TOPCHART_DEBUG").is_some() {
                        eprintln!("continuation from {x} made a sliver");
                        debug_sliver(&b.mesh, &b.curves, f);
                    }
                    Err(fail(format!(
                        "embedding made a near-degenerate triangle ({f}, area {:.3e} of the \
                         squared bounding-box diagonal)",
                        b.mesh.face_area(f) / b.diag2
                    )))
                });
            let chain = match traced {
                Ok(chain) => chain,
                Err(e) => {
                    failed = Some((
                        pos,
                        fail(format!(
                            "continuation from rhombus {} corner {x}: {e}",
                            if tag == 0 { "single-side" } else { "far-side" }
                        )),
                    ));
                    break;
                }
            };
            let end = *chain.last().unwrap_or(&x);
            if !record_end(&b, end, &mut cap_points) {
                return Err(fail(format!(
                    "flow path from rhombus corner {x} ended at vertex {end}, not on a cap"
                )));
            }
            point_key.insert(end, key);
        }
        let Some((pos, e)) = failed else { break };
        if pos == 0 || attempt >= MAX_REORDERS {
            return Err(e);
        }
        let k = order.remove(pos);
        order.insert(0, k);
        b.restore(&before)?;
        cap_points.clear();
        point_key.clear();
    }

    // Caps with 0 or 2 points get 4; odd caps are paired by extra paths.
    let dir_out = |node: usize| {
        if reeb.nodes[node].kind == CriticalKind::Minimum {
            Direction::Ascend
        } else {
            Direction::Descend
        }
    };
    // The cap whose contour holds the end of a (dry-run) path.
    let cap_of_point = |b: &Builder, p: SurfacePoint| -> Option<usize> {
        let vs: Vec<VertexId> = match p {
            SurfacePoint::Vertex(v) => vec![v],
            SurfacePoint::Edge(h, _) => vec![b.mesh.from(h), b.mesh.to(h)],
            SurfacePoint::Face(..) => vec![],
        };
        cap_contour.iter().find_map(|(&n, &c)| {
            let cv = b.contour_vertices(c);
            vs.iter().all(|v| cv.contains(v)).then_some(n)
        })
    };
    // Candidate new points on a cap's contour (middles of the largest gaps between its points,
    // largest first, at most 8; `dense`: the middle and both quarter points of every gap, at
    // most 96) with the cap a dry-run flow path from each reaches.
    // `guards`: the stops at all cap contours and the barriers of `b` (the same for every cap
    // of one state, so built once for all of them).
    let candidates = |b: &Builder,
                      guards: &(Stops, FlowOptions),
                      node: usize,
                      cap_points: &BTreeMap<usize, Vec<VertexId>>,
                      dense: bool|
     -> Vec<(f64, Option<usize>)> {
        let c = cap_contour[&node];
        let vs = b.contour_vertices(c).to_vec();
        let s = b.arclength(&vs);
        let len = s[vs.len()];
        let mut pos: Vec<f64> = cap_points
            .get(&node)
            .map(|p| {
                p.iter()
                    .filter_map(|&v| b.position_on_contour(c, v))
                    .collect()
            })
            .unwrap_or_default();
        pos.sort_by(f64::total_cmp);
        let mut gaps: Vec<(f64, f64)> = Vec::new();
        if pos.is_empty() {
            gaps.push((len, 0.0));
        } else {
            for i in 0..pos.len() {
                let next = if i + 1 < pos.len() {
                    pos[i + 1]
                } else {
                    pos[0] + len
                };
                let g = next - pos[i];
                gaps.push((g, pos[i] + g / 2.0));
            }
        }
        gaps.sort_by(|x, y| y.0.total_cmp(&x.0));
        let f = b.f();
        let (stops, o) = guards;
        let spots: Vec<f64> = if dense {
            gaps.iter()
                .flat_map(|&(g, mid)| [mid, mid - g / 4.0, mid + g / 4.0])
                .take(96)
                .collect()
        } else {
            gaps.iter().take(8).map(|x| x.1).collect()
        };
        // The dry runs only read the mesh: side by side.
        let starts: Vec<Option<SurfacePoint>> =
            spots.iter().map(|&tc| b.contour_point(c, tc)).collect();
        let (mesh, dir) = (&b.mesh, dir_out(node));
        let ends: Vec<Option<SurfacePoint>> = starts
            .par_iter()
            .map(|p| {
                let path = trace_flow(mesh, f, (*p)?, dir, stops, o).ok()?;
                match path.end {
                    FlowEnd::Stop(q) => Some(q),
                    FlowEnd::Critical(_) => None,
                }
            })
            .collect();
        spots
            .into_iter()
            .zip(ends)
            .map(|(tc, end)| {
                let dest = end.and_then(|q| cap_of_point(b, q));
                (tc, dest.filter(|&d| d != node))
            })
            .collect()
    };
    // One extra path from arc length `t` on the cap's contour out to another cap: its start,
    // the cap it reaches and its end.
    let extra_path = |b: &mut Builder,
                      node: usize,
                      t: f64|
     -> Result<(VertexId, usize, VertexId), LayoutError> {
        let c = cap_contour[&node];
        let x = b.point_on_contour(c, t)?;
        let others: Vec<usize> = all_cap_contours
            .iter()
            .copied()
            .filter(|&k| k != c)
            .collect();
        let stops = b.contour_stops(&others);
        let o = b.barriers_from(x, &[x]);
        let chain = b
            .flow(x, dir_out(node), &stops, &o, CurveKind::Flow)
            .map_err(|e| fail(format!("extra path from cap vertex {x}: {e}")))?;
        if let Some(f) = b.sliver_at(&chain) {
            if std::env::var_os("TOPCHART_DEBUG").is_some() {
                eprintln!("extra path from {x} made a sliver");
                debug_sliver(&b.mesh, &b.curves, f);
            }
            return Err(fail(format!(
                "embedding made a near-degenerate triangle ({f}, area {:.3e} of the squared \
                 bounding-box diagonal)",
                b.mesh.face_area(f) / b.diag2
            )));
        }
        let end = *chain.last().unwrap_or(&x);
        cap_contour
            .iter()
            .find(|&(&n2, &c2)| n2 != node && b.contour_vertices(c2).contains(&end))
            .map(|(&n2, _)| (x, n2, end))
            .ok_or_else(|| {
                fail(format!(
                    "extra flow path from cap vertex {x} ended at {end}, not on another cap"
                ))
            })
    };
    // Adds `count` points on the cap's contour and traces them out to other caps; the first
    // candidate whose dry-run path reaches a cap accepted by `prefer` is taken.
    let add_points = |b: &mut Builder,
                      node: usize,
                      count: usize,
                      prefer: &dyn Fn(usize) -> bool,
                      cap_points: &mut BTreeMap<usize, Vec<VertexId>>,
                      extras: &mut Vec<(usize, VertexId, VertexId)>,
                      dense: bool|
     -> Result<(), LayoutError> {
        for _ in 0..count {
            let guards = (b.contour_stops(&all_cap_contours), b.barriers(&[]));
            let cands = candidates(b, &guards, node, cap_points, dense);
            // Preferred destinations first; the next candidate is tried when a path is blocked
            // or its embedding makes a near-degenerate triangle.
            let mut order: Vec<f64> = cands
                .iter()
                .filter(|(_, d)| d.is_some_and(prefer))
                .chain(cands.iter().filter(|(_, d)| !d.is_some_and(prefer)))
                .map(|x| x.0)
                .take(EXTRA_PATH_TRIES)
                .collect();
            if order.is_empty() {
                order.push(0.0);
            }
            let snapshot = (order.len() > 1).then(|| b.mark());
            let mut first_err = None;
            let mut done = None;
            for (i, &t) in order.iter().enumerate() {
                if i > 0
                    && let Some(snap) = &snapshot
                {
                    b.restore(snap)?;
                }
                match extra_path(b, node, t) {
                    Ok(r) => {
                        done = Some(r);
                        break;
                    }
                    Err(e) => {
                        first_err.get_or_insert(e);
                    }
                }
            }
            let Some((x, n2, end)) = done else {
                return Err(first_err.unwrap_or_else(|| fail("no extra path")));
            };
            cap_points.entry(node).or_default().push(x);
            cap_points.entry(n2).or_default().push(end);
            extras.push((node, x, end));
        }
        Ok(())
    };
    // Rounds: pairing odd caps can leave a cap with 2 points (it had 1), and the two paths it
    // then gets change the parity of the caps they reach.
    // With `subdivide` (asked for, or odd caps that cannot be paired) there is no pairing: the
    // layout is refined by Catmull–Clark subdivision, which needs caps of 3 or more sides.
    let mut subdivide = opts.odd_caps == OddCaps::Subdivide;
    // Extra paths: (the cap they start from, start, end).
    let mut extras: Vec<(usize, VertexId, VertexId)> = Vec::new();
    for _round in 0..4 {
        for &node in &cap_nodes {
            let k = cap_points.get(&node).map_or(0, |p| p.len());
            // None: four evenly spread (one, then three in the largest gaps); two: two more.
            let more = match k {
                0 => 4,
                2 => 2,
                1 if subdivide => 2,
                _ => 0,
            };
            if more > 0 {
                add_points(
                    &mut b,
                    node,
                    more,
                    &|_| true,
                    &mut cap_points,
                    &mut extras,
                    false,
                )?;
            }
        }
        // Odd caps: route a chain of extra paths from an odd cap to another odd cap through the
        // caps the flow reaches (breadth-first over dry runs); each hop fixes the parity of its
        // start and flips that of its end.
        for _ in 0..4 * cap_nodes.len() + 4 {
            if subdivide {
                break;
            }
            let count =
                |n: usize, cp: &BTreeMap<usize, Vec<VertexId>>| cp.get(&n).map_or(0, |p| p.len());
            let odd: Vec<usize> = cap_nodes
                .iter()
                .copied()
                .filter(|&n| count(n, &cap_points) % 2 == 1)
                .collect();
            let Some(&first) = odd.first() else { break };
            // Reach by dry runs from the largest gaps first; only if that joins no two odd caps,
            // from three points of every gap (a cap's contour may reach some caps only from a
            // few places).
            let mut route = None;
            for dense in [false, true] {
                let guards = (b.contour_stops(&all_cap_contours), b.barriers(&[]));
                let reach: BTreeMap<usize, Vec<usize>> = cap_nodes
                    .iter()
                    .map(|&n| {
                        let mut d: Vec<usize> = candidates(&b, &guards, n, &cap_points, dense)
                            .into_iter()
                            .filter_map(|x| x.1)
                            .collect();
                        d.sort_unstable();
                        d.dedup();
                        (n, d)
                    })
                    .collect();
                // BFS from `start` to the nearest other odd cap: (target, BFS parents).
                let search = |start: usize| -> Option<(usize, BTreeMap<usize, usize>)> {
                    let mut prev: BTreeMap<usize, usize> = BTreeMap::new();
                    let mut queue = std::collections::VecDeque::from([start]);
                    while let Some(n) = queue.pop_front() {
                        if n != start && count(n, &cap_points) % 2 == 1 {
                            return Some((n, prev));
                        }
                        for &m in reach.get(&n).map_or(&[][..], |v| v.as_slice()) {
                            if m != start && !prev.contains_key(&m) {
                                prev.insert(m, n);
                                queue.push_back(m);
                            }
                        }
                    }
                    None
                };
                // Reach is directed (minima flow to maxima and back along different paths): start
                // from the first odd cap that reaches another one.
                if let Some((start, (target, prev))) = odd
                    .iter()
                    .find_map(|&start| search(start).map(|r| (start, r)))
                {
                    // First hop on the way from start to target.
                    let mut hop = target;
                    while prev.get(&hop) != Some(&start) {
                        match prev.get(&hop) {
                            Some(&p) => hop = p,
                            None => break,
                        }
                    }
                    route = Some((start, hop, dense));
                    break;
                }
            }
            let Some((start, hop, dense)) = route else {
                // The cap of vertex `first` has an odd number of corners and its flow reaches
                // no other odd cap: Catmull–Clark refinement instead.
                debug_note(format_args!(
                    "cap of vertex {} cannot be paired: Catmull-Clark refinement",
                    reeb.nodes[first].vertex
                ));
                subdivide = true;
                break;
            };
            // A pairing path that cannot be embedded leaves the caps as they were, refined.
            let before = b.mark();
            let kept = cap_points.clone();
            if let Err(e) = add_points(
                &mut b,
                start,
                1,
                &|d| d == hop,
                &mut cap_points,
                &mut extras,
                dense,
            ) {
                debug_note(format_args!(
                    "pairing failed ({e}): Catmull-Clark refinement"
                ));
                b.restore(&before)?;
                cap_points = kept;
                subdivide = true;
                break;
            }
        }
        let short = cap_nodes.iter().any(|n| {
            cap_points
                .get(n)
                .is_none_or(|p| p.len() == 2 || (subdivide && p.len() == 1))
        });
        if !short {
            break;
        }
    }
    // Pairing rounds that ran out with odd caps left: refined instead.
    let count = |n: &usize| cap_points.get(n).map_or(0, |p| p.len());
    if !subdivide
        && opts.odd_caps == OddCaps::Pair
        && cap_nodes.iter().any(|n| count(n) % 2 == 1)
        && cap_nodes.iter().all(|n| count(n) >= 3)
    {
        subdivide = true;
    }
    for &node in &cap_nodes {
        let k = cap_points.get(&node).map_or(0, |p| p.len());
        let uniq: HashSet<u32> = cap_points
            .get(&node)
            .map(|p| p.iter().map(|v| v.0).collect())
            .unwrap_or_default();
        if uniq.len() != k {
            return Err(fail(format!(
                "two flow paths end at the same point of the cap of vertex {}",
                reeb.nodes[node].vertex
            )));
        }
        if subdivide && k < 3 {
            return Err(fail(format!(
                "cap of vertex {} has {k} boundary corners (Catmull-Clark refinement needs 3 or more)",
                reeb.nodes[node].vertex
            )));
        }
        if !subdivide && (k % 2 == 1 || k < 4) {
            return Err(fail(format!(
                "cap of vertex {} has {k} boundary corners (needs an even number >= 4)",
                reeb.nodes[node].vertex
            )));
        }
    }
    // Caps stay whole in a refinement: it splits them around their extrema.
    let extrema: Vec<VertexId> = cap_nodes.iter().map(|&n| reeb.nodes[n].vertex).collect();
    if subdivide {
        return subdivided_layout(b, &extrema, chart_seconds, t1);
    }
    // With `pair`, a layout whose caps cannot be split (or whose charts then fail) is refined
    // instead, from the state before the cap splits; if that fails too, the first error stands.
    // (`subdivide` returned above: this is the `pair` mode.) The state before the splits also
    // serves a second split with other chord halves: it is made when needed, from a copy of
    // the state after the rings returned to this mark.
    let caps_mark = b.mark();

    // ---- Caps into quads: a ring of quads around a central patch ----
    // In one Tutte embedding of the cap in the unit disk, centred on the extremum, every
    // boundary corner b_i gets a ring point r_i halfway to the centre on the same ray; radial
    // chords b_i → r_i and the ring's chords r_i → r_(i+1) make n quads around a central
    // n-gon, which stays one quad chart for n = 4 and is split by chords from the extremum to
    // every other ring point for n ≥ 6. Every boundary corner so gets a spoke (no flat
    // ~180° chart corner on the contour) and no chart corner has a straight angle at the
    // extremum. All chords are straight segments of one map meeting only at their ends, traced
    // and embedded exactly (up to [`CAP_CHORD_SNAP`] of an edge, onto free vertices only), so
    // they can neither cross nor touch.
    //
    // Which half of the ring points (or, split by spokes, of the corners) gets the chords
    // from the extremum decides which strips of charts entering the cap continue into which
    // (the chains of sides that share one subdivision count). Each cap's *canonical* half
    // follows the corners' labels in the contour's direction ([`canonical_parity`]), not
    // where the contour happens to start. Then flipping the caps whose half matters (all
    // combinations of up to [`MAX_FLIPPED_CAPS`], else one at a time) is scored on the
    // canonical layout's sides ([`predicted_mismatch`], [`choose_flips`]); a clearly better
    // choice is split again from the state before the caps. Ties (within [`MISMATCH_TIE`])
    // go to the fewest flips, then to the flipped caps whose labels come first, so the choice
    // depends on the layout's structure and lengths only.
    let mut plans: Vec<CapPlan> = Vec::with_capacity(cap_nodes.len());
    for &node in &cap_nodes {
        let c = cap_contour[&node];
        let center = reeb.nodes[node].vertex;
        let mut pts: Vec<(f64, VertexId)> = cap_points[&node]
            .iter()
            .filter_map(|&v| b.position_on_contour(c, v).map(|p| (p, v)))
            .collect();
        pts.sort_by(|x, y| x.0.total_cmp(&y.0));
        let corners: Vec<VertexId> = pts.iter().map(|x| x.1).collect();
        let n = corners.len();
        if n < 4 || n % 2 == 1 {
            return Err(fail(format!(
                "cap of vertex {center} has {n} corners (needs an even number >= 4)"
            )));
        }
        // A corner's label: where its path comes from (the continuation of a rhombus corner
        // or end of the saddle of that rank; an extra path from the cap with those labels).
        let keys: Vec<String> = corners
            .iter()
            .map(|v| {
                point_key.get(v).cloned().unwrap_or_else(|| {
                    let from = extras.iter().find(|e| e.1 == *v || e.2 == *v).map(|e| e.0);
                    let mut sig: Vec<&str> = from
                        .and_then(|m| cap_points.get(&m))
                        .into_iter()
                        .flatten()
                        .filter_map(|w| point_key.get(w).map(String::as_str))
                        .collect();
                    sig.sort_unstable();
                    format!("x[{}]", sig.join(","))
                })
            })
            .collect();
        let odd = canonical_parity(&keys).unwrap_or(false);
        let signature = smallest_rotation(&keys).join(" ");
        if std::env::var_os("TOPCHART_DEBUG").is_some() {
            eprintln!("cap of vertex {center}: {n} corners {keys:?}, odd {odd}");
        }
        plans.push(CapPlan {
            c,
            center,
            corners,
            odd,
            signature,
        });
    }
    let canonical = vec![false; plans.len()];
    let (ringed, rings) = ring_caps(b, &plans)?;
    let spare = ringed.clone();
    let before_caps = || -> Result<Builder, LayoutError> {
        let mut x = spare.clone();
        x.restore(&caps_mark)?;
        Ok(x)
    };
    let legacy = |flips: &[bool]| split_caps(before_caps()?, &plans, flips, chart_seconds, t1);
    // The rings do not depend on the chord halves: every cap's ring is embedded once, and
    // only the chords from the extrema (and caps split by spokes) are made per choice. When
    // that fails, every cap is split again in one go from the state before the caps, with
    // every ring radius tried against its chords ([`split_caps`]).
    let any_free = plans
        .iter()
        .zip(&rings)
        .any(|(p, r)| r.is_none() || p.corners.len() >= 6);
    let after_rings = any_free.then_some(&spare);
    let finish =
        |b: Builder, flips: &[bool]| finish_caps(b, &plans, &rings, flips, chart_seconds, t1);
    let layout = match finish(ringed, &canonical) {
        Ok((first, used)) => with_best_flips(first, &used, &plans, t1, &mut |flips| {
            let again = after_rings
                .cloned()
                .ok_or_else(|| fail("no free cap to split again"))?;
            match finish(again, flips) {
                Ok(l) => Ok(l.0),
                Err(e) if flips.iter().any(|&f| f) => {
                    debug_note(format_args!("chords of the flipped caps failed: {e}"));
                    legacy(flips).map(|l| l.0)
                }
                Err(e) => Err(e),
            }
        }),
        Err(e) => {
            debug_note(format_args!("chords after the rings failed: {e}"));
            match legacy(&canonical) {
                Ok((first, used)) => with_best_flips(first, &used, &plans, t1, &mut |flips| {
                    legacy(flips).map(|l| l.0)
                }),
                Err(e) => Err(e),
            }
        }
    };
    match layout {
        Err(e) => {
            debug_note(format_args!("{e}: Catmull-Clark refinement"));
            match before_caps() {
                Ok(x) => subdivided_layout(x, &extrema, chart_seconds, t1).map_err(|_| e),
                Err(_) => Err(e),
            }
        }
        layout => layout,
    }
}

/// The canonical layout `first` (whose caps `used` had their chord half matter), or the
/// layout of a clearly better choice of flipped caps ([`choose_flips`]) made by `split`. The
/// others are scored on the canonical layout's sides, with the chords of the flipped caps
/// moved combinatorially ([`predicted_mismatch`]); only a winner is embedded. Should its split
/// fail, the canonical one is made again (deterministic: it succeeded).
fn with_best_flips(
    first: Layout,
    used: &[bool],
    plans: &[CapPlan],
    t1: std::time::Instant,
    split: &mut dyn FnMut(&[bool]) -> Result<Layout, LayoutError>,
) -> Result<Layout, LayoutError> {
    let free: Vec<usize> = (0..plans.len()).filter(|&i| used[i]).collect();
    let choice = if free.is_empty() {
        None
    } else {
        super::sides::SideLayout::new(&first)
            .ok()
            .and_then(|sides| choose_flips(&sides, plans, &free))
    };
    let mut layout = match choice {
        Some(flips) => {
            // The canonical layout is dropped first (at millions of vertices each copy of
            // the refined mesh counts).
            drop(first);
            match split(&flips) {
                Ok(chosen) => chosen,
                Err(e) => {
                    debug_note(format_args!("flipped cap split failed: {e}"));
                    split(&vec![false; plans.len()])?
                }
            }
        }
        None => first,
    };
    layout.t_removal_seconds = t1.elapsed().as_secs_f64();
    Ok(layout)
}

/// How a cap is split: its contour, extremum, corners in the contour's direction, the
/// canonical half for chords from the extremum ([`canonical_parity`]) and its corners' labels
/// from their smallest rotation (which orders caps when choices tie).
struct CapPlan {
    c: usize,
    center: VertexId,
    corners: Vec<VertexId>,
    odd: bool,
    signature: String,
}

/// Relative difference of [`predicted_mismatch`] under which two cap splits tie. The mismatch is
/// one side's length against its chain's mean, so poses and triangulations of one layout
/// move it by a few percent, while a split that makes a chain mix long and short sides
/// raises it by a factor (1.5–3 on the shared meshes): only a clear gain flips a cap.
const MISMATCH_TIE: f64 = 0.2;

/// The caps whose chord half is tried flipped in every combination (more: one at a time).
const MAX_FLIPPED_CAPS: usize = 8;

/// The flips of the caps `free` (whose chord half mattered) that make the chains of the
/// canonical layout's `sides` mix side lengths clearly less than it does; `None` to keep it.
/// Among scores within [`MISMATCH_TIE`] of the best the fewest flips win, then the flipped
/// caps whose labels come first.
fn choose_flips(
    sides: &super::sides::SideLayout,
    plans: &[CapPlan],
    free: &[usize],
) -> Option<Vec<bool>> {
    let masks: Vec<Vec<usize>> = if free.len() <= MAX_FLIPPED_CAPS {
        (1..1usize << free.len())
            .map(|m| {
                (0..free.len())
                    .filter(|j| m >> j & 1 == 1)
                    .map(|j| free[j])
                    .collect()
            })
            .collect()
    } else {
        free.iter().map(|&i| vec![i]).collect()
    };
    let rank = |flips: &[bool]| -> (usize, Vec<&str>) {
        let mut sigs: Vec<&str> = (0..plans.len())
            .filter(|&i| flips[i])
            .map(|i| plans[i].signature.as_str())
            .collect();
        sigs.sort_unstable();
        (sigs.len(), sigs)
    };
    let canonical = vec![false; plans.len()];
    let mut best = (predicted_mismatch(sides, &[])?, canonical);
    for mask in masks {
        let centers: Vec<VertexId> = mask.iter().map(|&i| plans[i].center).collect();
        let Some(score) = predicted_mismatch(sides, &centers) else {
            continue;
        };
        let mut flips = vec![false; plans.len()];
        for &i in &mask {
            flips[i] = true;
        }
        if std::env::var_os("TOPCHART_DEBUG").is_some() {
            eprintln!(
                "caps flipped {mask:?}: chain mismatch {score:.4} (best {:.4})",
                best.0
            );
        }
        let better = if score < best.0 * (1.0 - MISMATCH_TIE) {
            true
        } else if score <= best.0 * (1.0 + MISMATCH_TIE) {
            rank(&flips) < rank(&best.1)
        } else {
            false
        };
        if better {
            best = (score, flips);
        }
    }
    best.1.iter().any(|&f| f).then_some(best.1)
}

/// How badly the chains of a layout mix side lengths: the largest `length² / mean length of
/// its chain` over all sides (a length). One count per chain cuts a side into `count` pieces
/// of `length / count` with `count ≈ mean / L`, so this is the longest piece in units of `L`,
/// times `L`: the side a grid of any density samples worst.
///
/// Scored on `sides` as they are, except that the caps of the extrema `flipped` have their
/// chords from the extremum moved to the other half: the charts around each such extremum
/// (quads, two of whose sides are chords from it) are replaced by the charts of the shifted
/// grouping of their outer sides, whose new chords get the mean length of the old ones.
/// `None` when the charts around a flipped extremum do not form that fan.
fn predicted_mismatch(sides: &super::sides::SideLayout, flipped: &[VertexId]) -> Option<f64> {
    let n_real = sides.sides.len();
    let mut lengths: Vec<f64> = sides.sides.iter().map(|s| s.length).collect();
    let mut gone = vec![false; n_real];
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    let mut fan_chart = vec![false; sides.charts.len()];
    for &c in flipped {
        // The fan: (spoke in, outer, outer, spoke out) per chart, rotated to start at `c`.
        let mut fan: Vec<[usize; 4]> = Vec::new();
        for (ci, r) in sides.charts.iter().enumerate() {
            let Some(k) = r.corners.iter().position(|&v| v == c) else {
                continue;
            };
            if r.kind != ChartKind::Quad {
                return None;
            }
            fan_chart[ci] = true;
            fan.push([0, 1, 2, 3].map(|i| r.sides[(k + i) % 4].0 as usize));
        }
        // Cyclic order: a chart's last side (back to `c`) is the next one's first.
        let m = fan.len();
        if m < 2 {
            return None;
        }
        let mut order = vec![0usize];
        while order.len() < m {
            let last = fan[*order.last()?][3];
            let next = (0..m).find(|&j| fan[j][0] == last)?;
            if order.contains(&next) {
                return None;
            }
            order.push(next);
        }
        let spoke_len = order.iter().map(|&j| lengths[fan[j][0]]).sum::<f64>() / m as f64;
        for &j in &order {
            gone[fan[j][0]] = true;
        }
        let outer: Vec<usize> = order.iter().flat_map(|&j| [fan[j][1], fan[j][2]]).collect();
        // New chords: one between outer sides 2j and 2j + 1 (shifted by one from the old).
        let first_new = lengths.len();
        lengths.extend(std::iter::repeat_n(spoke_len, m));
        let n = outer.len();
        for j in 0..m {
            // Chart (chord j, outer 2j+1, outer 2j+2, chord j+1): opposite sides pair.
            let (a, b) = (outer[(2 * j + 1) % n], outer[(2 * j + 2) % n]);
            pairs.push((first_new + j, b));
            pairs.push((a, first_new + (j + 1) % m));
        }
    }
    for (ci, r) in sides.charts.iter().enumerate() {
        if !fan_chart[ci] {
            pairs.extend(
                r.pairs
                    .iter()
                    .map(|&(a, b)| (r.sides[a].0 as usize, r.sides[b].0 as usize)),
            );
        }
    }
    // Chains by union-find (as `SideLayout::new` makes them).
    let total = lengths.len();
    let mut uf = crate::mesh::union_find::UnionFind::new(total);
    for (a, b) in pairs {
        uf.union(a as u32, b as u32);
    }
    let mut sum = vec![0.0; total];
    let mut count = vec![0usize; total];
    for g in 0..total {
        if g < n_real && gone[g] {
            continue;
        }
        let r = uf.find(g as u32) as usize;
        sum[r] += lengths[g];
        count[r] += 1;
    }
    let mut worst = 0.0f64;
    for g in 0..total {
        if g < n_real && gone[g] {
            continue;
        }
        let r = uf.find(g as u32) as usize;
        let mean = sum[r] / count[r] as f64;
        if mean > 0.0 {
            worst = worst.max(lengths[g] * lengths[g] / mean);
        }
    }
    Some(worst)
}

/// Splits every cap of `plans` (the half of cap `i` flipped when `flips[i]`) and extracts the
/// charts, each ring radius tried with its chords from the extremum. Also says, per cap,
/// whether its half mattered (chords from the extremum were made: a ring of 6 or more
/// corners, or spokes).
fn split_caps(
    mut b: Builder,
    plans: &[CapPlan],
    flips: &[bool],
    chart_seconds: f64,
    t1: std::time::Instant,
) -> Result<(Layout, Vec<bool>), LayoutError> {
    let mut flat_centers: HashSet<u32> = HashSet::new();
    let mut used = vec![false; plans.len()];
    for (i, plan) in plans.iter().enumerate() {
        let odd = plan.odd ^ flips.get(i).copied().unwrap_or(false);
        match ring_with_radii(&mut b, plan, Some(odd), None)? {
            Some(_) if plan.corners.len() == 4 => {
                flat_centers.insert(plan.center.0);
            }
            Some(_) => used[i] = true,
            None => {
                used[i] = true;
                split_by_spokes(&mut b, plan, odd)?;
            }
        }
    }
    let layout = charts_after_caps(b, plans, &flat_centers, chart_seconds, t1)?;
    Ok((layout, used))
}

/// The ring split of one cap ([`split_cap_ring`]), ring radii tried in turn (exact chords can
/// pass too close to a vertex at one radius and not at another, so the split does not hinge
/// on one placement); with `centre`, each radius with its chords from the extremum to that
/// half ([`split_cap_center`]). `None`, with `b` as it was, when the corners leave a gap too
/// wide for a ring, or no radius fits; `Err` only when the state on entry cannot be restored.
/// `start`: the cap's [`CapStart`] in the state `b` is in, if the caller made it already.
fn ring_with_radii(
    b: &mut Builder,
    plan: &CapPlan,
    centre: Option<bool>,
    start: Option<CapStart>,
) -> Result<Option<RingCap>, LayoutError> {
    let (center, c, corners) = (plan.center, plan.c, &plan.corners);
    let entry = b.mark();
    // Every attempt starts from the state on entry: one start serves them all.
    let start =
        start.unwrap_or_else(|| CapStart::new(&b.mesh, &b.curves, b.contour_curve[c], plan));
    for &rho in &RING_RADII {
        // Every change a split makes adds faces or curves: an attempt that failed before
        // either left `b` as it was.
        let (faces, curves) = (b.mesh.face_count(), b.curves.chains.len());
        let attempt =
            split_cap_ring(b, center, corners, rho, &start).and_then(|r| match (r, centre) {
                (Some(ring), Some(odd)) => {
                    split_cap_center(b, center, c, &ring, odd).map(|()| Some(ring))
                }
                (r, _) => Ok(r),
            });
        match attempt {
            Ok(Some(ring)) => return Ok(Some(ring)),
            // Decided by the corners alone (nothing changed): no other radius changes it.
            Ok(None) => {
                debug_note(format_args!(
                    "cap of vertex {center}: its corners leave a gap over {RING_MAX_GAP} rad"
                ));
                break;
            }
            Err(e) => debug_note(format_args!("ring at radius {rho}: {e}")),
        }
        if b.mesh.face_count() != faces || b.curves.chains.len() != curves {
            b.restore(&entry)?;
        }
    }
    Ok(None)
}

/// Splits a cap by spokes to every other corner (from the second when `odd`); when those to
/// that half fail (e.g. one grazes a contour vertex next to its corner), from the state on
/// entry to the others. The first error when both fail (the caller then splits again or
/// refines the layout).
fn split_by_spokes(b: &mut Builder, plan: &CapPlan, odd: bool) -> Result<(), LayoutError> {
    let (center, c, corners) = (plan.center, plan.c, &plan.corners);
    let entry = b.mark();
    if let Err(e) = split_cap_spokes(b, center, c, corners, odd) {
        debug_note(format_args!(
            "spokes to the chosen half of the corners failed: {e}"
        ));
        b.restore(&entry)?;
        if split_cap_spokes(b, center, c, corners, !odd).is_err() {
            return Err(e);
        }
    }
    Ok(())
}

/// The charts once every cap is split (`flat`: the centres of caps left as one quad, which are
/// no chart corners).
fn charts_after_caps(
    b: Builder,
    plans: &[CapPlan],
    flat: &HashSet<u32>,
    chart_seconds: f64,
    t1: std::time::Instant,
) -> Result<Layout, LayoutError> {
    let t_removal_seconds = t1.elapsed().as_secs_f64();
    let centers: HashSet<u32> = plans
        .iter()
        .map(|p| p.center.0)
        .filter(|v| !flat.contains(v))
        .collect();
    extract_charts(
        b.mesh,
        &b.curves,
        &centers,
        chart_seconds,
        t_removal_seconds,
    )
}

/// The rings of every cap ([`ring_with_radii`] without the chords from the extremum), which
/// do not depend on the chord halves; `None` for a cap to be split by spokes (its corners
/// leave a gap too wide for a ring, or no radius fitted one).
fn ring_caps(
    mut b: Builder,
    plans: &[CapPlan],
) -> Result<(Builder, Vec<Option<RingCap>>), LayoutError> {
    // Every cap's start on the state before the rings, side by side: a ring changes nothing
    // in the other caps (see [`CapStart`]).
    let starts: Vec<CapStart> = {
        let (mesh, curves, ids) = (&b.mesh, &b.curves, &b.contour_curve);
        plans
            .par_iter()
            .map(|p| CapStart::new(mesh, curves, ids[p.c], p))
            .collect()
    };
    let mut rings = Vec::with_capacity(plans.len());
    for (plan, start) in plans.iter().zip(starts) {
        rings.push(ring_with_radii(&mut b, plan, None, Some(start))?);
    }
    Ok((b, rings))
}

/// The caps' split finished from the state [`ring_caps`] left (`rings`): chords from the
/// extremum in the ringed caps with 6 or more corners, spokes in the others, with each cap's
/// canonical half flipped where `flips` says; then the charts. Also returns which caps' half
/// mattered.
fn finish_caps(
    mut b: Builder,
    plans: &[CapPlan],
    rings: &[Option<RingCap>],
    flips: &[bool],
    chart_seconds: f64,
    t1: std::time::Instant,
) -> Result<(Layout, Vec<bool>), LayoutError> {
    let mut used = vec![false; plans.len()];
    let mut flat_centers: HashSet<u32> = HashSet::new();
    for (i, (plan, ringed)) in plans.iter().zip(rings).enumerate() {
        let odd = plan.odd ^ flips.get(i).copied().unwrap_or(false);
        match ringed {
            Some(_) if plan.corners.len() == 4 => {
                flat_centers.insert(plan.center.0);
            }
            Some(r) => {
                used[i] = true;
                split_cap_center(&mut b, plan.center, plan.c, r, odd)?;
            }
            None => {
                used[i] = true;
                split_by_spokes(&mut b, plan, odd)?;
            }
        }
    }
    let layout = charts_after_caps(b, plans, &flat_centers, chart_seconds, t1)?;
    Ok((layout, used))
}

/// The layout refined by Catmull–Clark subdivision ([`super::subdivide::refine`]) from the
/// state with all flow paths and whole caps (`extrema`: their centres).
fn subdivided_layout(
    mut b: Builder,
    extrema: &[VertexId],
    chart_seconds: f64,
    t1: std::time::Instant,
) -> Result<Layout, LayoutError> {
    let sub = super::subdivide::refine(&mut b.mesh, &mut b.curves, extrema)?;
    let t_removal_seconds = t1.elapsed().as_secs_f64();
    let mut layout = extract_charts(
        b.mesh,
        &b.curves,
        &HashSet::new(),
        chart_seconds,
        t_removal_seconds,
    )?;
    layout.subdivision = Some(sub);
    Ok(layout)
}

/// Rhombus attempts: the size factor of `d · mean edge` (the first is the paper's) and
/// whether the sides are cut from paths traced on to the caps.
const RHOMBUS_ATTEMPTS: [(f64, bool); 6] = [
    (1.0, false),
    (1.0, true),
    (0.7, false),
    (0.7, true),
    (0.5, true),
    (1.4, true),
];

/// Distances (in mean edges) the second separatrix end is moved to from the first, in
/// order, when the ends lie closer and no rhombus fits between them at any size.
const WIDENED_ENDS: [f64; 3] = [1.0, 2.0, 4.0];

/// Where a saddle's rhombus goes.
#[derive(Clone, Copy)]
struct RhombusSite<'a> {
    saddle: VertexId,
    /// The single contour.
    c1: usize,
    /// The contours on the other side.
    others: &'a [usize],
    /// Arc-length positions of the separatrix ends on `c1`.
    ends: [f64; 2],
    /// From `c1` into the saddle region.
    into: Direction,
}

/// Builds the rhombus of saddle `s` with corners at arc length `p ± r` on its single contour
/// `c1` for both separatrix ends `p`, and its four sides into the saddle region, ending on the
/// `others` contours (with `through = Some(caps)`, each side is cut from a path traced on to
/// a cap contour where one is found, see [`Builder::side_through`]). Returns the corners and
/// the sides' ends.
fn rhombus(
    b: &mut Builder,
    site: &RhombusSite<'_>,
    r: f64,
    through: Option<&[usize]>,
) -> Result<([VertexId; 4], [VertexId; 4]), LayoutError> {
    let RhombusSite {
        saddle: s,
        c1,
        others,
        ends: [p1, p2],
        into,
    } = *site;
    // Corner points in cyclic order a, (p1), b, a', (p2), b'.
    let targets = [p1 - r, p1 + r, p2 - r, p2 + r];
    let mut corners = [VertexId::INVALID; 4];
    for (k, t) in targets.into_iter().enumerate() {
        corners[k] = b.point_on_contour(c1, t)?;
    }
    let uniq: HashSet<u32> = corners.iter().map(|v| v.0).collect();
    if uniq.len() != 4 {
        return Err(fail(format!(
            "rhombus of saddle {s}: contour too short for four corners"
        )));
    }
    // Four sides into the saddle region, ending on the other contours.
    let mut ends = [VertexId::INVALID; 4];
    for (k, &x) in corners.iter().enumerate() {
        let side = through.and_then(|caps| b.side_through(x, into, others, caps));
        let chain = match side {
            Some(points) => b.embed_path(x, &points, CurveKind::Flow),
            None => {
                // Recomputed for every side: the previous side split a contour edge.
                let stops = b.contour_stops(others);
                let o = b.barriers_from(x, &[x]);
                b.flow(x, into, &stops, &o, CurveKind::Flow)
            }
        }
        .map_err(|e| fail(format!("rhombus side of saddle {s}: {e}")))?;
        ends[k] = *chain.last().unwrap_or(&x);
    }
    Ok((corners, ends))
}

/// Adds chain `id` to the barriers `o` as [`Builder::build_barriers`] does (`n0`: the input
/// vertex count): a flow path's or spoke's edges and vertices are barriers; a contour is
/// crossed at most once, not run along, and its input vertices are barriers.
fn add_chain_barriers(o: &mut FlowOptions, id: u32, ch: &super::curves::Chain, n0: usize) {
    match ch.kind {
        CurveKind::Flow | CurveKind::Spoke => {
            for w in ch.vertices.windows(2) {
                o.barrier_edges.insert(w[0], w[1]);
            }
            for &v in &ch.vertices {
                o.barrier_vertices.insert(v);
            }
        }
        CurveKind::Contour(_) => {
            // A path meets a contour at most once (one chart corner per crossing).
            o.cross_once.insert_chain(id, &ch.vertices, true);
            let n = ch.vertices.len();
            for i in 0..n {
                o.no_along.insert(ch.vertices[i], ch.vertices[(i + 1) % n]);
                // Input vertices snapped onto a contour are a little off its level: paths
                // neither cross nor end there (their links may lie on the wrong side).
                if ch.vertices[i].idx() < n0 {
                    o.barrier_vertices.insert(ch.vertices[i]);
                }
            }
        }
    }
}

/// Adds every contour of `curves` through `x` to the barriers `o` (all its edges, all its
/// vertices but `x`: see [`Builder::barriers_from`]).
fn wall_contours_through(o: &mut FlowOptions, curves: &Curves, x: VertexId) {
    for ch in &curves.chains {
        if let CurveKind::Contour(_) = ch.kind
            && ch.vertices.contains(&x)
        {
            let n = ch.vertices.len();
            for i in 0..n {
                o.barrier_edges
                    .insert(ch.vertices[i], ch.vertices[(i + 1) % n]);
                if ch.vertices[i] != x {
                    o.barrier_vertices.insert(ch.vertices[i]);
                }
            }
        }
    }
}

/// Whether the continuation of any of `starts` (a rhombus corner or end and its direction)
/// would be blocked at once: traced (not embedded) to the caps' contours with the current
/// barriers and the contours through its start walled off, it fails. A start on a cap
/// contour needs no continuation. The dry runs only read the builder: they run side by side.
fn any_continuation_blocked(b: &Builder, starts: &[(VertexId, Direction)], caps: &[usize]) -> bool {
    let todo: Vec<(VertexId, Direction)> = starts
        .iter()
        .copied()
        .filter(|&(x, _)| !caps.iter().any(|&c| b.contour_vertices(c).contains(&x)))
        .collect();
    if todo.is_empty() {
        return false;
    }
    let stops = b.contour_stops(caps);
    // `barriers_from(x, &[x])` for each, made side by side from the cached barriers.
    let base = b.barrier_base();
    let (mesh, f, curves, base) = (&b.mesh, b.f(), &b.curves, &base.options);
    todo.par_iter().any(|&(x, dir)| {
        let mut o = base.clone();
        o.barrier_vertices.remove(x);
        wall_contours_through(&mut o, curves, x);
        trace_flow(mesh, f, SurfacePoint::Vertex(x), dir, &stops, &o).is_err()
    })
}

/// Embeds one chord of a cap map exactly, failing if it meets another curve anywhere but at
/// its ends; extends `uv` to the vertices it made.
#[allow(clippy::too_many_arguments)]
fn embed_cap_chord(
    b: &mut Builder,
    center: VertexId,
    uv: &mut IdHashMap<u32, [f64; 2]>,
    a: VertexId,
    z: VertexId,
    cone: Option<super::disk::Cone>,
    faces: &mut CapFaces,
) -> Result<(), LayoutError> {
    // The map of the last chord, following its splits, or else a new one.
    let mut map = match faces.map.take() {
        Some(map) => map,
        None => {
            let mut map = super::disk::DiskMap::with_uv(&b.mesh, &faces.faces, uv)
                .map_err(|e| fail(format!("cap of vertex {center}: {e}")))?;
            map.block_curves(&b.curves.vertices);
            map
        }
    };
    map.set_cone(cone);
    let line = if cone.is_some() {
        map.chord(&b.mesh, a, z)
            .or_else(|_| map.chord_snapped(&b.mesh, a, z, CAP_CHORD_SNAP))
    } else {
        map.chord_snapped(&b.mesh, a, z, CAP_CHORD_SNAP)
    }
    .map_err(|e| fail(format!("cap of vertex {center}: chord {a}–{z}: {e}")))?;
    let mark = b.mesh.edge_split_log().len();
    let exact = EmbedOptions { snap: 0.0 };
    let chain = crate::trace::embed::embed_polyline(&mut b.mesh, &line, &exact)?;
    super::disk::DiskMap::extend_uv(&b.mesh, &b.mesh.edge_split_log()[mark..], uv);
    faces.update(&b.mesh);
    b.curves.sync(&b.mesh);
    // Interior vertices of the chord must be new and must not have split another curve
    // (syncing only adds vertices, so the synced set holds the earlier one).
    if let Some(&v) = chain[1..chain.len().saturating_sub(1)]
        .iter()
        .find(|v| b.curves.vertices.contains(&v.0))
    {
        return Err(fail(format!(
            "cap of vertex {center}: chord {a}–{z} touches another curve at {v}"
        )));
    }
    // Kept for the next chord: the chord's vertices are curve vertices now (the only new
    // ones in the cap, as it split no other curve).
    if map
        .follow_splits(&b.mesh, &b.mesh.edge_split_log()[mark..], uv)
        .is_ok()
    {
        map.block(chain.iter().copied());
        faces.map = Some(map);
    }
    b.curves.add(chain, false, CurveKind::Spoke);
    Ok(())
}

/// Crossings of a cap chord within this fraction of an edge from a free interior vertex go
/// through the vertex instead. The chords are straight in one map and meet only at their ends
/// (vertices already on a chord are never snapped onto), so this moves a chord by at most a
/// thousandth of an edge; exact crossings there made triangles a ten-millionth of the mean
/// area on a 3M-vertex horse (every ring radius failed the sliver check on its largest cap).
const CAP_CHORD_SNAP: f64 = 1e-3;

/// The cap's Tutte map centred on the extremum: every vertex's position, the extremum's, and
/// those of `targets`.
type CapMap = (IdHashMap<u32, [f64; 2]>, [f64; 2], Vec<[f64; 2]>);

fn centred_cap_map(
    b: &Builder,
    center: VertexId,
    faces: &CapFaces,
    corners: &[VertexId],
    targets: &[VertexId],
) -> Result<CapMap, LayoutError> {
    cap_map_in(&b.mesh, center, &faces.faces, corners, targets).map_err(fail)
}

/// [`centred_cap_map`] from the mesh and the cap's faces (the error: its message).
fn cap_map_in(
    mesh: &TriMesh,
    center: VertexId,
    faces: &[FaceId],
    corners: &[VertexId],
    targets: &[VertexId],
) -> Result<CapMap, String> {
    let map = super::disk::DiskMap::centred(mesh, faces, center, corners)
        .map_err(|e| format!("cap of vertex {center}: {e}"))?;
    let apex = map
        .uv_of(center)
        .ok_or_else(|| format!("cap of vertex {center} lost its centre"))?;
    let t = targets
        .iter()
        .map(|&p| map.uv_of(p))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| format!("cap of vertex {center} lost a corner"))?;
    Ok((map.global_uv(), apex, t))
}

/// A cap's faces and its map centred on the extremum with the corners on the unit circle,
/// as a ring split starts from ([`split_cap_ring`]): the same for every ring radius tried
/// from one state, and for a cap whose neighbours in the layout got their rings first
/// (rings change nothing outside their caps, and caps share no face or contour).
struct CapStart {
    faces: Vec<FaceId>,
    map: Result<CapMap, String>,
}

impl CapStart {
    fn new(mesh: &TriMesh, curves: &Curves, curve: u32, plan: &CapPlan) -> Self {
        let faces = cap_faces_in(mesh, curves, curve, plan.center);
        let map = cap_map_in(mesh, plan.center, &faces, &plan.corners, &plan.corners);
        Self { faces, map }
    }
}

/// Splits a cap into a ring of `n` quads around a central patch (one quad for `n = 4`, else
/// `n / 2` quads around the extremum); see the caps step of [`build_layout`]. `Ok(false)`,
/// with nothing changed, when the corners leave a gap wider than [`RING_MAX_GAP`] as seen
/// from the extremum: such caps are split by spokes.
/// `start`: the cap's faces and map in the state `b` is in ([`CapStart`]).
fn split_cap_ring(
    b: &mut Builder,
    center: VertexId,
    corners: &[VertexId],
    rho: f64,
    start: &CapStart,
) -> Result<Option<RingCap>, LayoutError> {
    let n = corners.len();
    let mut faces = CapFaces {
        faces: start.faces.clone(),
        known: b.mesh.face_count(),
        map: None,
    };
    let (mut uv, apex, targets) = start.map.clone().map_err(fail)?;
    // The ring must be convex around the extremum: consecutive ring points less than half a
    // turn apart as seen from it. Ring points start on their corners' rays and are spread
    // towards equal angles as far as needed (corners of a cap often come in close pairs, a
    // half turn apart), as long as no chord corner → ring point crosses another or the ring
    // (checked in the map, where chords are straight).
    let tau = std::f64::consts::TAU;
    let ang: Vec<f64> = targets
        .iter()
        .map(|t| (t[1] - apex[1]).atan2(t[0] - apex[0]))
        .collect();
    // The corners' order may run either way around the map.
    let ccw = (0..n)
        .map(|i| (ang[(i + 1) % n] - ang[i]).rem_euclid(tau))
        .sum::<f64>()
        < 1.5 * tau;
    let sign = if ccw { 1.0 } else { -1.0 };
    // Unwrapped angles in the corners' direction of travel.
    let mut alpha = vec![0.0; n];
    for i in 1..n {
        let gap = (sign * (ang[i] - ang[i - 1])).rem_euclid(tau);
        if !(gap > 0.02) {
            return Err(fail(format!(
                "cap of vertex {center}: corners {} and {} are {gap:.2} rad apart",
                corners[i - 1],
                corners[i]
            )));
        }
        alpha[i] = alpha[i - 1] + gap;
    }
    if !(tau - alpha[n - 1] > 0.02) {
        return Err(fail(format!(
            "cap of vertex {center}: corners wind {:.2} rad around the extremum",
            alpha[n - 1]
        )));
    }
    let widest = (0..n)
        .map(|i| {
            if i + 1 < n {
                alpha[i + 1] - alpha[i]
            } else {
                tau - alpha[i]
            }
        })
        .fold(0.0, f64::max);
    if widest > RING_MAX_GAP {
        return Ok(None);
    }
    let phi = (0..n)
        .map(|i| alpha[i] - tau * i as f64 / n as f64)
        .sum::<f64>()
        / n as f64;
    let spread = |t: f64| -> Vec<f64> {
        (0..n)
            .map(|i| alpha[i] + t * (phi + tau * i as f64 / n as f64 - alpha[i]))
            .collect()
    };
    let fits = |beta: &[f64]| {
        (0..n).all(|i| {
            let gap = if i + 1 < n {
                beta[i + 1] - beta[i]
            } else {
                beta[0] + tau - beta[i]
            };
            gap > 0.05
                && gap < 0.9 * std::f64::consts::PI
                && (beta[i] - alpha[i]).abs() <= MAX_RING_TURN
        })
    };
    let towards = |beta: &[f64]| -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let t = targets[i];
                let theta = ang[0] + sign * beta[i];
                let len = ((t[0] - apex[0]).powi(2) + (t[1] - apex[1]).powi(2)).sqrt();
                [apex[0] + len * theta.cos(), apex[1] + len * theta.sin()]
            })
            .collect()
    };
    let untangled = |beta: &[f64]| {
        let ring: Vec<[f64; 2]> = towards(beta)
            .iter()
            .map(|q| {
                [
                    apex[0] + rho * (q[0] - apex[0]),
                    apex[1] + rho * (q[1] - apex[1]),
                ]
            })
            .collect();
        let mut segs: Vec<([f64; 2], [f64; 2], usize, usize)> = Vec::new();
        for i in 0..n {
            // Endpoint ids: corners 0..n, ring points n..2n.
            segs.push((targets[i], ring[i], i, n + i));
            segs.push((ring[i], ring[(i + 1) % n], n + i, n + (i + 1) % n));
        }
        segs.iter().enumerate().all(|(i, x)| {
            segs[i + 1..].iter().all(|y| {
                let shared = [x.2, x.3].iter().any(|e| *e == y.2 || *e == y.3);
                shared || !segments_cross(x.0, x.1, y.0, y.1)
            })
        })
    };
    let beta = (0..=20)
        .map(|k| spread(k as f64 / 20.0))
        .find(|b| fits(b) && untangled(b))
        .ok_or_else(|| {
            fail(format!(
                "cap of vertex {center}: no convex ring fits its {n} corners (gaps up to {:.2} rad)",
                (0..n)
                    .map(|i| if i + 1 < n { alpha[i + 1] - alpha[i] } else { tau - alpha[i] })
                    .fold(0.0, f64::max)
            ))
        })?;
    let mut ring = Vec::with_capacity(n);
    for (&p, &q) in corners.iter().zip(&towards(&beta)) {
        let r = insert_ring_point(&mut b.mesh, &faces.faces, &mut uv, apex, q, rho).ok_or_else(
            || {
                fail(format!(
                    "cap of vertex {center}: no room for a ring point towards corner {p}"
                ))
            },
        )?;
        faces.update(&b.mesh);
        ring.push(r);
    }
    for i in 0..n {
        embed_cap_chord(b, center, &mut uv, ring[i], corners[i], None, &mut faces)?;
    }
    for i in 0..n {
        embed_cap_chord(
            b,
            center,
            &mut uv,
            ring[i],
            ring[(i + 1) % n],
            None,
            &mut faces,
        )?;
    }
    // Exact chords may pass very close to vertices: no sliver below the layout's limit.
    if let Some(f) = cap_sliver(b, &faces) {
        if std::env::var_os("TOPCHART_DEBUG").is_some() {
            debug_sliver(&b.mesh, &b.curves, f);
        }
        return Err(fail(format!(
            "cap of vertex {center}: the ring made a near-degenerate triangle ({f})"
        )));
    }
    Ok(Some(RingCap { ring, uv, apex }))
}

/// A cap whose ring is embedded ([`split_cap_ring`]): its ring points in the corners' order
/// and the cap's map (every vertex's position, the extremum's).
#[derive(Clone)]
struct RingCap {
    ring: Vec<VertexId>,
    uv: IdHashMap<u32, [f64; 2]>,
    apex: [f64; 2],
}

/// Splits the central patch of a ringed cap with `n ≥ 6` corners by chords from the extremum
/// to every other ring point (from the second when `odd`); nothing for `n = 4`.
fn split_cap_center(
    b: &mut Builder,
    center: VertexId,
    c: usize,
    ringed: &RingCap,
    odd: bool,
) -> Result<(), LayoutError> {
    if ringed.ring.len() < 6 {
        return Ok(());
    }
    let mut faces = CapFaces::new(b, center, c);
    let mut uv = ringed.uv.clone();
    let apex = ringed.apex;
    // Chords from the extremum crowd around it: each may snap to vertices, but only inside
    // its own cone of directions, so they cannot touch.
    let spokes: Vec<VertexId> = ringed
        .ring
        .iter()
        .skip(usize::from(odd))
        .step_by(2)
        .copied()
        .collect();
    let ends: Vec<[f64; 2]> = spokes
        .iter()
        .map(|v| uv.get(&v.0).copied().unwrap_or(apex))
        .collect();
    let cones = super::disk::chord_cones(apex, &ends);
    for (k, &r) in spokes.iter().enumerate() {
        embed_cap_chord(b, center, &mut uv, center, r, Some(cones[k]), &mut faces)?;
    }
    if let Some(f) = cap_sliver(b, &faces) {
        if std::env::var_os("TOPCHART_DEBUG").is_some() {
            debug_sliver(&b.mesh, &b.curves, f);
        }
        return Err(fail(format!(
            "cap of vertex {center}: the chords from the extremum made a near-degenerate \
             triangle ({f})"
        )));
    }
    Ok(())
}

/// A face of the cap with area at most [`MIN_AREA`] of the squared bounding-box diagonal.
fn cap_sliver(b: &Builder, faces: &CapFaces) -> Option<FaceId> {
    let min = MIN_AREA * b.diag2;
    faces
        .faces
        .iter()
        .copied()
        .find(|&f| !(b.mesh.face_area(f) > min))
}

/// Splits a cap by spokes from the extremum to every other corner (the paper's split), as
/// chords of one centred map, each snapping only inside its own cone: to the even-numbered
/// corners, or with `odd` to the others.
/// Whether the chords from a cap's extremum go to its odd-numbered corners (or ring points):
/// the parity of the rotations that make the corners' labels (in the order of the contour)
/// lexicographically smallest. The labels say where each corner's path comes from, so the
/// choice follows the layout's structure, not the contour's arbitrary first vertex, and two
/// triangulations or poses of one shape split their caps alike. `None` when minimal
/// rotations of both parities exist (labels repeating with an odd period): then either
/// choice gives the same labelled structure.
/// The rotation of `keys` that is lexicographically smallest.
fn smallest_rotation(keys: &[String]) -> Vec<&str> {
    let n = keys.len();
    let rotated = |r: usize| (0..n).map(move |i| keys[(r + i) % n].as_str());
    let best = (0..n)
        .min_by(|&a, &b| rotated(a).cmp(rotated(b)))
        .unwrap_or(0);
    rotated(best).collect()
}

fn canonical_parity(keys: &[String]) -> Option<bool> {
    let n = keys.len();
    if n == 0 {
        return None;
    }
    let rotated = |r: usize| (0..n).map(move |i| &keys[(r + i) % n]);
    let mut best: Vec<usize> = vec![0];
    for r in 1..n {
        match rotated(r).cmp(rotated(best[0])) {
            std::cmp::Ordering::Less => best = vec![r],
            std::cmp::Ordering::Equal => best.push(r),
            std::cmp::Ordering::Greater => {}
        }
    }
    let odd = best[0] % 2 == 1;
    best.iter().all(|&r| (r % 2 == 1) == odd).then_some(odd)
}

fn split_cap_spokes(
    b: &mut Builder,
    center: VertexId,
    c: usize,
    corners: &[VertexId],
    odd: bool,
) -> Result<(), LayoutError> {
    let spokes: Vec<VertexId> = corners
        .iter()
        .skip(usize::from(odd))
        .step_by(2)
        .copied()
        .collect();
    let mut faces = CapFaces::new(b, center, c);
    let (mut uv, apex, targets) = centred_cap_map(b, center, &faces, corners, &spokes)?;
    let cones = super::disk::chord_cones(apex, &targets);
    for (i, &p) in spokes.iter().enumerate() {
        embed_cap_chord(b, center, &mut uv, center, p, Some(cones[i]), &mut faces)?;
    }
    // A spoke into a corner whose boundary the centred map squeezes (a short contour edge next
    // to it, on the side Möbius maps compress) grazes the neighbouring contour vertex.
    if let Some(f) = cap_sliver(b, &faces) {
        return Err(fail(format!(
            "embedding made a near-degenerate triangle ({f}, area {:.3e} of the squared \
             bounding-box diagonal) in the spokes of the cap of vertex {center}",
            b.mesh.face_area(f) / b.diag2
        )));
    }
    Ok(())
}

/// How far (radians) a ring point may turn away from its corner's ray: further, the outer
/// quads get too skewed to map well (an inverted quad on a horse hoof at 1.5).
const MAX_RING_TURN: f64 = 1.0;

/// Widest gap (radians) between consecutive corners of a cap, seen from its extremum in the
/// centred map, for which the ring split is tried; wider, the cap is split by spokes.
///
/// A ring can be made convex up to a gap of about `0.9π + 2 · MAX_RING_TURN` (4.8 rad for 4
/// corners). Caps whose corners all come in from one side (the four continuations of one
/// rhombus running down a leg) sit right at that edge — 4.3 to 4.9 rad on horse.ply's hind
/// hooves across poses and triangulations — so the ring fitted in one triangulation and not
/// in another, and the layouts differed. Every other cap of the shared meshes leaves gaps
/// under 3.6 rad: deciding at 4.0 keeps the choice away from where caps lie.
const RING_MAX_GAP: f64 = 4.0;

/// Fractions of the way from the extremum to a corner at which ring points go, in the
/// order tried.
const RING_RADII: [f64; 4] = [0.5, 0.4, 0.6, 0.3];

/// Whether the closed segments `a–b` and `c–d` of the plane intersect.
fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    (d1 * d2 <= 0.0) && (d3 * d4 <= 0.0)
}

/// Inserts a vertex at the point `apex + ρ (corner − apex)` of the cap map (`ρ` near
/// `radius`, nudged so the point is well inside a face), splitting the face there; records
/// its map position in `uv`.
fn insert_ring_point(
    mesh: &mut TriMesh,
    faces: &[FaceId],
    uv: &mut IdHashMap<u32, [f64; 2]>,
    apex: [f64; 2],
    corner: [f64; 2],
    radius: f64,
) -> Option<VertexId> {
    let area = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let mut best: Option<(f64, FaceId, [f64; 3], [f64; 2])> = None;
    for k in 0..15 {
        let step = 0.02 * (k as u32).div_ceil(2) as f64;
        let rho = if k % 2 == 0 {
            radius + step
        } else {
            radius - step
        };
        let q = [
            apex[0] + rho * (corner[0] - apex[0]),
            apex[1] + rho * (corner[1] - apex[1]),
        ];
        for &f in faces {
            let vs = mesh.face_vertices(f);
            let (Some(&a), Some(&b), Some(&c)) =
                (uv.get(&vs[0].0), uv.get(&vs[1].0), uv.get(&vs[2].0))
            else {
                continue;
            };
            let t = area(a, b, c);
            if t == 0.0 || !t.is_finite() {
                continue;
            }
            let w = [area(q, b, c) / t, area(a, q, c) / t, area(a, b, q) / t];
            let m = w[0].min(w[1]).min(w[2]);
            if m >= 0.0 {
                if best.is_none_or(|x| m > x.0) {
                    best = Some((m, f, w, q));
                }
                break;
            }
        }
        if best.is_some_and(|x| x.0 >= 0.05) {
            break;
        }
    }
    let (m, f, w, q) = best?;
    if !(m > 1e-6) {
        return None;
    }
    let s = w[0] + w[1] + w[2];
    let v = mesh.split_face(f, [w[0] / s, w[1] / s, w[2] / s]).ok()?;
    uv.insert(v.0, q);
    Some(v)
}

/// The faces of a cap (sorted by id), kept up to date across its splits without a new flood
/// fill: every split inside the cap (ring points, chords, which never split an edge of the
/// cap's boundary: a chord crossing it fails before anything is embedded) makes faces of the
/// cap only, and faces are never removed, so the cap's faces are the old ones plus every face
/// made since.
struct CapFaces {
    faces: Vec<FaceId>,
    /// The mesh's face count when `faces` was last brought up to date.
    known: usize,
    /// The disk map of the last chord, kept up to date with the splits since (chords are
    /// traced in it exactly as in a map rebuilt from `faces`, see
    /// [`super::disk::DiskMap::follow_splits`]).
    map: Option<super::disk::DiskMap>,
}

impl CapFaces {
    fn new(b: &Builder, center: VertexId, c: usize) -> Self {
        Self {
            faces: cap_faces(b, center, c),
            known: b.mesh.face_count(),
            map: None,
        }
    }

    /// Adds the faces made since the last update (new faces get increasing ids, so the list
    /// stays sorted).
    fn update(&mut self, mesh: &TriMesh) {
        let n = mesh.face_count();
        self.faces.extend((self.known..n).map(FaceId::new));
        self.known = n;
    }
}

/// The faces of the cap around `center` bounded by contour `c`: flood fill from the faces at
/// `center` across every edge but the contour's.
fn cap_faces(b: &Builder, center: VertexId, c: usize) -> Vec<FaceId> {
    cap_faces_in(&b.mesh, &b.curves, b.contour_curve[c], center)
}

/// [`cap_faces`] from the mesh and curves (`curve`: the contour's curve id).
fn cap_faces_in(mesh: &TriMesh, curves: &Curves, curve: u32, center: VertexId) -> Vec<FaceId> {
    let mut seen: crate::mesh::ids::IdHashSet<u32> = Default::default();
    let mut stack: Vec<FaceId> = Vec::new();
    for h in mesh.outgoing(center) {
        let f = mesh.face(h);
        if seen.insert(f.0) {
            stack.push(f);
        }
    }
    let mut out = Vec::new();
    while let Some(f) = stack.pop() {
        out.push(f);
        for h in mesh.face_halfedges(f) {
            let k = super::curves::key(mesh.from(h), mesh.to(h));
            if curves.edges.get(&k) == Some(&curve) {
                continue;
            }
            let t = mesh.twin(h);
            if t.is_valid() {
                let g = mesh.face(t);
                if seen.insert(g.0) {
                    stack.push(g);
                }
            }
        }
    }
    out.sort_unstable_by_key(|f| f.0);
    out
}

/// Splits the refined mesh into charts along the curves and finds their corners.
fn extract_charts(
    mesh: TriMesh,
    curves: &Curves,
    centers: &HashSet<u32>,
    chart_seconds: f64,
    t_removal_seconds: f64,
) -> Result<Layout, LayoutError> {
    // The layout's mesh is final: no marks to return to.
    let mut mesh = mesh;
    mesh.stop_recording();
    // Embedding must not have made (numerically) degenerate triangles.
    let (lo, hi) = mesh.bounding_box();
    let diag2 = (0..3)
        .map(|k| (hi[k] - lo[k]) * (hi[k] - lo[k]))
        .sum::<f64>();
    // The check and the charts' flood fill side by side (the fill is wasted if it fails).
    let (degenerate, regions) = rayon::join(
        || {
            mesh.face_ids()
                .find(|&f| !(mesh.face_area(f) > MIN_AREA * diag2))
        },
        || Regions::compute(&mesh, curves),
    );
    if let Some(f) = degenerate {
        if std::env::var_os("TOPCHART_DEBUG").is_some() {
            debug_sliver(&mesh, curves, f);
        }
        return Err(fail(format!(
            "embedding made a near-degenerate triangle ({f}, area {:.3e} of the squared \
             bounding-box diagonal)",
            mesh.face_area(f) / diag2
        )));
    }
    // Every chart's boundary loops, side by side (judged in order below).
    let all_loops: Vec<Option<Vec<Vec<VertexId>>>> = (0..regions.len() as u32)
        .into_par_iter()
        .map(|r| regions.boundary_loops(&mesh, r))
        .collect();
    let Regions { of_face, faces } = regions;
    // Cut-degree of every vertex (a table by id).
    let mut degree: Vec<u32> = vec![0; mesh.vertex_count()];
    for &(a, b) in curves.edges.keys() {
        for v in [a, b] {
            if let Some(d) = degree.get_mut(v as usize) {
                *d += 1;
            }
        }
    }
    let is_node =
        |v: VertexId| degree.get(v.idx()).copied().unwrap_or(0) >= 3 || centers.contains(&v.0);
    let mut charts = Vec::with_capacity(faces.len());
    for (r, (loops, faces)) in (0u32..).zip(all_loops.into_iter().zip(faces)) {
        let loops = loops.ok_or_else(|| fail(format!("chart {r} has a pinched boundary")))?;
        if loops.len() != 1 {
            return Err(fail(format!(
                "chart {r} has {} boundary loops (not a disk)",
                loops.len()
            )));
        }
        let boundary = loops.into_iter().next().unwrap_or_default();
        let corners: Vec<VertexId> = boundary.iter().copied().filter(|&v| is_node(v)).collect();
        let kind = match corners.len() {
            4 => ChartKind::Quad,
            8 => ChartKind::Octagon,
            n => {
                // Which curves meet at each corner (for the message).
                let describe = |v: VertexId| {
                    let mut kinds: Vec<String> = Vec::new();
                    for (&(a, b), &id) in &curves.edges {
                        if a == v.0 || b == v.0 {
                            let ch = &curves.chains[id as usize];
                            let end =
                                ch.vertices.first() == Some(&v) || ch.vertices.last() == Some(&v);
                            kinds.push(format!(
                                "{}{}",
                                match ch.kind {
                                    CurveKind::Contour(c) => format!("c{c}"),
                                    CurveKind::Flow => format!("f{id}"),
                                    CurveKind::Spoke => format!("s{id}"),
                                },
                                if end && !ch.closed { "*" } else { "" }
                            ));
                        }
                    }
                    kinds.sort();
                    format!("{v}[{}]", kinds.join(","))
                };
                let desc: Vec<String> = corners.iter().map(|&v| describe(v)).collect();
                return Err(fail(format!(
                    "chart {r} has {n} corners ({} faces, {} boundary vertices): {}",
                    faces.len(),
                    boundary.len(),
                    desc.join(" ")
                )));
            }
        };
        charts.push(Chart {
            id: r,
            kind,
            corners,
            boundary,
            faces,
        });
    }
    Ok(Layout {
        mesh,
        charts,
        chart_of_face: of_face,
        chart_seconds,
        t_removal_seconds,
        subdivision: None,
        d: 0.0,
    })
}

/// A line on stderr with `TOPCHART_DEBUG` set.
fn debug_note(what: std::fmt::Arguments<'_>) {
    if std::env::var_os("TOPCHART_DEBUG").is_some() {
        eprintln!("{what}");
    }
}

/// Debug output (`TOPCHART_DEBUG`): the curves through the corners of a sliver face and those
/// through the input face it lies in.
fn debug_sliver(mesh: &TriMesh, curves: &Curves, f: FaceId) {
    let vs = mesh.face_vertices(f);
    let origin = mesh.face_origin(f);
    let on = |v: VertexId| -> Vec<usize> {
        (0..curves.chains.len())
            .filter(|&i| curves.chains[i].vertices.contains(&v))
            .collect()
    };
    let through: Vec<usize> = (0..curves.chains.len())
        .filter(|&i| {
            curves.chains[i].vertices.iter().any(|&x| {
                mesh.outgoing(x)
                    .any(|h| mesh.face_origin(mesh.face(h)) == origin)
            })
        })
        .collect();
    eprintln!(
        "sliver {f} in input {origin}: corners {} on curves {:?}, {} on {:?}, {} on {:?}; curves \
         through the input face: {through:?}",
        vs[0],
        on(vs[0]),
        vs[1],
        on(vs[1]),
        vs[2],
        on(vs[2])
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Barriers grown from an earlier state of the curves hold what a rebuild would (checked
    /// inside `Builder::barrier_base` in test builds): the demo cactus's layout grows them.
    #[test]
    fn grown_barriers_are_the_rebuilt_ones() {
        let (mesh, _) = TriMesh::from_soup(&crate::mesh::implicit::cactus()).expect("cactus");
        let before = GROWN_CHECKED.load(std::sync::atomic::Ordering::Relaxed);
        let topo = crate::pipeline::topology(&mesh, &Default::default()).expect("topology");
        let layout = build_layout(&mesh, &topo, &Default::default()).expect("layout");
        assert!(!layout.charts.is_empty());
        assert!(GROWN_CHECKED.load(std::sync::atomic::Ordering::Relaxed) > before);
    }

    fn keys(s: &str) -> Vec<String> {
        s.split(' ').map(String::from).collect()
    }

    /// A cap's corners listed from another first vertex (another triangulation or pose of
    /// the shape) must get their chords at the same corners. Found by the horse pose family:
    /// its decimated members numbered one contour differently, and the half counted from
    /// the contour's first vertex differed.
    #[test]
    fn cap_chords_follow_the_corners_labels_not_the_contours_first_vertex() {
        let k = keys("c1 c1 x1 x1 c1 c1 c0 c0 c2 c2 x2 x2 c2 c2 c0 c0");
        let p0 = canonical_parity(&k).expect("labels without odd symmetry");
        for r in 1..k.len() {
            let mut rot = k.clone();
            rot.rotate_left(r);
            // Corner i of `k` is corner i - r of `rot`.
            assert_eq!(
                canonical_parity(&rot),
                Some(p0 ^ (r % 2 == 1)),
                "rotation {r}"
            );
            assert_eq!(smallest_rotation(&rot), smallest_rotation(&k));
        }
    }

    #[test]
    fn labels_repeating_with_an_odd_period_leave_the_half_open() {
        assert_eq!(canonical_parity(&keys("a b c a b c")), None);
        assert_eq!(canonical_parity(&keys("a a a a")), None);
        // An even period: every smallest rotation has the same parity.
        assert_eq!(canonical_parity(&keys("b a b a b a")), Some(true));
        assert_eq!(canonical_parity(&keys("a b a b a b")), Some(false));
        assert_eq!(canonical_parity(&[]), None);
    }
}
