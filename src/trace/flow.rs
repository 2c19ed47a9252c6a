//! Steepest ascent and descent paths ("flow paths", paper §3.3) of a piecewise-linear function,
//! kept apart from earlier paths by barriers (paper §4.4).
//!
//! A path is a list of [`SurfacePoint`]s; consecutive points lie in one face (the segment
//! crosses it) or on one edge (the segment runs along it), so the path can be inserted into
//! the mesh with [`embed_polyline`]. The function strictly increases (ascending) or decreases
//! (descending) from each point to the next.
//!
//! # Walking
//!
//! At every point all *moves* are enumerated: along an incident edge to one of its endpoints,
//! or through the interior of an incident face to a point on the part of its boundary that
//! does not contain the current point. Each move has a *steepness*, the change of `f` per unit
//! length (the paper's `δf = |f(vi) − f(vj)| / |vi − vj|` for edges; `|∇f|` for a move along
//! the face gradient). The steepest admissible move is taken. Without barriers this is the
//! plain steepest path: inside a face the path follows the gradient to the exit edge; on an
//! edge whose two faces both flow back into it (a valley or ridge edge) it follows the edge; at
//! a vertex it takes the steepest edge or the steepest face wedge whose gradient points into
//! the wedge. A vertex with no strictly monotone move is an extremum ([`FlowEnd::Critical`]).
//! Edge points closer than [`FlowOptions::snap`] to an end become that vertex.
//!
//! # Barriers
//!
//! [`FlowOptions::barrier_vertices`] and [`FlowOptions::barrier_edges`] (earlier embedded paths,
//! saddles) may not be touched: no move may end at a barrier vertex, run along a barrier edge
//! or end on (that is, cross) a barrier edge. Stops take precedence: a stop vertex or a point
//! on a stop edge may always be reached, which ends the path. Besides the gradient exit point
//! each face offers *deviating* moves: on every admissible part of its boundary where `f` is
//! higher (lower) than at the current point, the points at [`FlowOptions::offset`] of that
//! interval from its ends, its middle and the points at `offset` of the edge from its ends
//! (all at least `4 · snap` from the edge ends). So a path pushed by the flow against an earlier
//! path runs beside it, through the faces next to it, crossing their edges a fraction of their
//! length away from it, instead of merging into it.
//!
//! Moves are tried in this order: first those ending at least `offset` (relative to the edge)
//! away from barrier vertices — at least `(1 − offset) / 2` when both ends of the edge are
//! barriers, i.e. near the middle of a gap between two paths — and at least
//! [`FlowOptions::min_gap`] (absolute) from them, steepest first; then the others, farthest from
//! the barrier first. Without barriers this is the plain steepest path. The absolute floor
//! matters where paths crowd: edges split by earlier paths get ever shorter, and each path
//! pushed against the previous one would otherwise take a fixed fraction of an ever smaller gap,
//! until embedding makes a sliver.
//!
//! # Search
//!
//! Greedy choices can lead into a pocket (a region closed by barriers whose only way up runs
//! ever closer to a barrier vertex), so the walk is a depth-first search: when no move is left
//! at a point it backtracks and tries the next move of the previous point. Points proven dead
//! are remembered: the moves from a point on an edge are the points of the two faces' other
//! edges above its level, so any point of that edge at a level at least as high is dead too
//! (likewise for vertices and faces). A move never crosses the face that was just crossed
//! (whatever it could reach was reachable directly, and zig-zagging inside one face only makes
//! slivers). The total number of moves, including undone ones, is bounded by
//! [`FlowOptions::max_steps`]. Only when every admissible strictly monotone continuation of
//! every point on the way has been exhausted is [`TraceError::Blocked`] returned.

use crate::mesh::ids::{IdHashMap, IdHashSet};
use crate::mesh::trimesh::{cross, dot, norm, scale, sub};
use crate::mesh::{EditError, FaceId, HalfedgeId, SurfacePoint, TriMesh, VertexId};

use super::embed::{EmbedOptions, embed_polyline, normalize_point};

/// Errors of flow tracing and polyline embedding.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TraceError {
    /// Every strictly monotone continuation touches a barrier (the point is not an extremum).
    #[error("flow path blocked by barriers at {at} after {steps} steps")]
    Blocked {
        /// Where the path got stuck.
        at: SurfacePoint,
        /// Number of moves made before.
        steps: usize,
    },
    /// Two consecutive vertices of an embedded chain are not joined by an edge.
    #[error("embedded chain is broken: {a} and {b} are not joined by an edge")]
    NotConnected {
        /// The first vertex.
        a: VertexId,
        /// The second vertex.
        b: VertexId,
    },
    /// Two consecutive polyline points share no face (or edge) of the mesh.
    #[error("polyline points {index} and {} share no face of the mesh", .index + 1)]
    NotAdjacent {
        /// Index of the first point.
        index: usize,
    },
    /// A polyline point could not be located on the mesh as modified by earlier insertions.
    #[error("polyline point {index} could not be embedded")]
    EmbedFailed {
        /// Index of the point.
        index: usize,
    },
    /// The path needed more than [`FlowOptions::max_steps`] moves.
    #[error("flow path exceeded {limit} steps")]
    TooManySteps {
        /// The limit.
        limit: usize,
    },
    /// The mesh has no vertex attribute of this name.
    #[error("mesh has no vertex attribute '{0}'")]
    NoAttribute(String),
    /// A point refers to a missing element or has an invalid parameter.
    #[error("point {index} ({point}) is not on the mesh")]
    InvalidPoint {
        /// Index of the point (0 for a start point).
        index: usize,
        /// The point.
        point: SurfacePoint,
    },
    /// The function does not have one value per vertex.
    #[error("function has {found} values for {expected} vertices")]
    FunctionLength {
        /// Number of vertices.
        expected: usize,
        /// Number of values.
        found: usize,
    },
    /// The function is NaN or infinite at a vertex.
    #[error("function value at {0} is not finite")]
    NonFinite(VertexId),
    /// A mesh edit failed.
    #[error("{0}")]
    Edit(#[from] EditError),
}

/// Which way a flow path goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Steepest ascent: `f` strictly increases; ends at a maximum.
    Ascend,
    /// Steepest descent: `f` strictly decreases; ends at a minimum.
    Descend,
}

impl Direction {
    /// `+1` for [`Direction::Ascend`], `-1` for [`Direction::Descend`].
    pub fn sign(self) -> f64 {
        match self {
            Direction::Ascend => 1.0,
            Direction::Descend => -1.0,
        }
    }

    /// The other direction.
    pub fn reverse(self) -> Self {
        match self {
            Direction::Ascend => Direction::Descend,
            Direction::Descend => Direction::Ascend,
        }
    }
}

/// Where flow paths end (besides extrema): e.g. embedded contours.
///
/// A vertex counts as reached when it is a stop vertex *or* an endpoint of a stop edge.
pub trait StopSet {
    /// Whether the (undirected) edge of `h` belongs to the stop set.
    fn is_stop_edge(&self, mesh: &TriMesh, h: HalfedgeId) -> bool;
    /// Whether `v` belongs to the stop set.
    fn is_stop_vertex(&self, v: VertexId) -> bool;
}

/// A set of undirected edges, stored as sorted vertex pairs packed into one word (one
/// hashing round per lookup instead of two).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EdgeSet {
    edges: IdHashSet<u64>,
}

#[inline]
fn edge_key(a: VertexId, b: VertexId) -> u64 {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    (u64::from(a.0) << 32) | u64::from(b.0)
}

impl EdgeSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds edge `a–b`; returns whether it was new.
    pub fn insert(&mut self, a: VertexId, b: VertexId) -> bool {
        self.edges.insert(edge_key(a, b))
    }

    /// Removes edge `a–b`; returns whether it was present.
    pub fn remove(&mut self, a: VertexId, b: VertexId) -> bool {
        self.edges.remove(&edge_key(a, b))
    }

    /// Whether edge `a–b` is in the set.
    pub fn contains(&self, a: VertexId, b: VertexId) -> bool {
        self.edges.contains(&edge_key(a, b))
    }

    /// Whether the edge of half-edge `h` is in the set (`false` for a missing half-edge).
    pub fn contains_halfedge(&self, mesh: &TriMesh, h: HalfedgeId) -> bool {
        h.idx() < mesh.halfedge_count() && self.contains(mesh.from(h), mesh.to(h))
    }

    /// Adds every edge `chain[i]–chain[i + 1]` of a vertex chain.
    pub fn insert_chain(&mut self, chain: &[VertexId]) {
        for w in chain.windows(2) {
            if w[0] != w[1] {
                self.insert(w[0], w[1]);
            }
        }
    }

    /// Keeps the set in sync with edge splits: for every `[a, b, m]` (edge `a–b` became
    /// `a–m–b`, see [`TriMesh::edge_split_log`]) an `a–b` in the set is replaced by `a–m`
    /// and `m–b`. Returns how many edges were replaced.
    pub fn replay_splits(&mut self, log: &[[VertexId; 3]]) -> usize {
        let mut n = 0;
        for &[a, b, m] in log {
            if self.remove(a, b) {
                self.insert(a, m);
                self.insert(m, b);
                n += 1;
            }
        }
        n
    }

    /// Number of edges.
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// Makes room for `additional` more edges (clones keep the room).
    pub fn reserve(&mut self, additional: usize) {
        self.edges.reserve(additional);
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// The edges as sorted pairs, in no particular order.
    pub fn iter(&self) -> impl Iterator<Item = (VertexId, VertexId)> + '_ {
        self.edges
            .iter()
            .map(|&k| (VertexId((k >> 32) as u32), VertexId(k as u32)))
    }
}

impl FromIterator<(VertexId, VertexId)> for EdgeSet {
    fn from_iter<I: IntoIterator<Item = (VertexId, VertexId)>>(iter: I) -> Self {
        let mut s = Self::new();
        for (a, b) in iter {
            s.insert(a, b);
        }
        s
    }
}

impl StopSet for EdgeSet {
    fn is_stop_edge(&self, mesh: &TriMesh, h: HalfedgeId) -> bool {
        self.contains_halfedge(mesh, h)
    }

    fn is_stop_vertex(&self, _v: VertexId) -> bool {
        false
    }
}

/// A set of vertices: one bit per vertex id (ids are dense; the flow tracer asks membership
/// at every step, and the layout builds barrier sets of every embedded curve before each
/// path — hashing dominated both).
#[derive(Clone, Debug, Default)]
pub struct VertexSet {
    words: Vec<u64>,
    len: usize,
}

impl PartialEq for VertexSet {
    fn eq(&self, other: &Self) -> bool {
        let n = self.words.len().max(other.words.len());
        self.len == other.len
            && (0..n).all(|k| {
                self.words.get(k).copied().unwrap_or(0) == other.words.get(k).copied().unwrap_or(0)
            })
    }
}

impl Eq for VertexSet {}

impl VertexSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `v`; returns whether it was new.
    pub fn insert(&mut self, v: VertexId) -> bool {
        let (w, bit) = (v.idx() >> 6, 1u64 << (v.idx() & 63));
        if w >= self.words.len() {
            self.words.resize(w + 1, 0);
        }
        let fresh = self.words[w] & bit == 0;
        self.words[w] |= bit;
        self.len += usize::from(fresh);
        fresh
    }

    /// Removes `v`; returns whether it was present.
    pub fn remove(&mut self, v: VertexId) -> bool {
        let (w, bit) = (v.idx() >> 6, 1u64 << (v.idx() & 63));
        match self.words.get_mut(w) {
            Some(x) if *x & bit != 0 => {
                *x &= !bit;
                self.len -= 1;
                true
            }
            _ => false,
        }
    }

    /// Whether `v` is in the set.
    #[inline]
    pub fn contains(&self, v: VertexId) -> bool {
        self.words
            .get(v.idx() >> 6)
            .is_some_and(|x| x & (1u64 << (v.idx() & 63)) != 0)
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The vertices, in ascending order.
    pub fn iter(&self) -> impl Iterator<Item = VertexId> + '_ {
        self.words.iter().enumerate().flat_map(|(k, &w)| {
            let mut w = w;
            std::iter::from_fn(move || {
                (w != 0).then(|| {
                    let b = w.trailing_zeros() as usize;
                    w &= w - 1;
                    VertexId::new(k * 64 + b)
                })
            })
        })
    }
}

impl FromIterator<VertexId> for VertexSet {
    fn from_iter<I: IntoIterator<Item = VertexId>>(iter: I) -> Self {
        let mut s = Self::new();
        s.extend(iter);
        s
    }
}

impl Extend<VertexId> for VertexSet {
    fn extend<I: IntoIterator<Item = VertexId>>(&mut self, iter: I) {
        for v in iter {
            self.insert(v);
        }
    }
}

impl StopSet for VertexSet {
    fn is_stop_edge(&self, _mesh: &TriMesh, _h: HalfedgeId) -> bool {
        false
    }

    fn is_stop_vertex(&self, v: VertexId) -> bool {
        self.contains(v)
    }
}

/// The empty stop set: paths run to an extremum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoStop;

impl StopSet for NoStop {
    fn is_stop_edge(&self, _mesh: &TriMesh, _h: HalfedgeId) -> bool {
        false
    }

    fn is_stop_vertex(&self, _v: VertexId) -> bool {
        false
    }
}

/// Stop edges and stop vertices together.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Stops {
    /// Stop edges (e.g. embedded contours).
    pub edges: EdgeSet,
    /// Stop vertices.
    pub vertices: VertexSet,
}

impl StopSet for Stops {
    fn is_stop_edge(&self, mesh: &TriMesh, h: HalfedgeId) -> bool {
        self.edges.contains_halfedge(mesh, h)
    }

    fn is_stop_vertex(&self, v: VertexId) -> bool {
        self.vertices.contains(v)
    }
}

/// Curves a flow path may meet at most once, by id: after a path has touched one (reached a
/// point on one of its edges or vertices, e.g. crossing an iso-contour), no later point of the
/// path may lie on it. Embedded iso-contours run through input vertices snapped onto them,
/// which are a little off the level, so a monotone path running near the level could
/// otherwise cross one back and forth — each crossing a chart corner. Stop points are exempt.
#[derive(Clone, Debug, Default)]
pub struct CrossOnce {
    edges: IdHashMap<u64, u32>,
    /// The curve of every vertex by id ([`NO_CURVE`]: none; ids are dense).
    vertices: Vec<u32>,
    /// How many vertices have a curve.
    on_curves: usize,
}

/// No curve, in [`CrossOnce`]'s vertex table.
const NO_CURVE: u32 = u32::MAX;

impl PartialEq for CrossOnce {
    fn eq(&self, other: &Self) -> bool {
        let n = self.vertices.len().max(other.vertices.len());
        let at = |t: &[u32], k: usize| t.get(k).copied().unwrap_or(NO_CURVE);
        self.edges == other.edges
            && self.on_curves == other.on_curves
            && (0..n).all(|k| at(&self.vertices, k) == at(&other.vertices, k))
    }
}

impl Eq for CrossOnce {}

impl CrossOnce {
    /// No curves.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the curve `id` given as a vertex chain (closed: the last vertex joins the first).
    pub fn insert_chain(&mut self, id: u32, chain: &[VertexId], closed: bool) {
        let n = chain.len();
        let m = if closed { n } else { n.saturating_sub(1) };
        for i in 0..m {
            self.edges
                .insert(edge_key(chain[i], chain[(i + 1) % n]), id);
        }
        for &v in chain {
            if v.idx() >= self.vertices.len() {
                self.vertices.resize(v.idx() + 1, NO_CURVE);
            }
            let slot = &mut self.vertices[v.idx()];
            if *slot == NO_CURVE {
                *slot = id;
                self.on_curves += 1;
            }
        }
    }

    /// Follows the split of edge `a–b` at the new vertex `m`: if `a–b` is an edge of a curve,
    /// `a–m` and `m–b` are, and `m` is on it (what [`CrossOnce::insert_chain`] of the split
    /// chain would give). Returns whether it was.
    pub fn split_edge(&mut self, a: VertexId, b: VertexId, m: VertexId) -> bool {
        let Some(id) = self.edges.remove(&edge_key(a, b)) else {
            return false;
        };
        self.edges.insert(edge_key(a, m), id);
        self.edges.insert(edge_key(m, b), id);
        if m.idx() >= self.vertices.len() {
            self.vertices.resize(m.idx() + 1, NO_CURVE);
        }
        let slot = &mut self.vertices[m.idx()];
        if *slot == NO_CURVE {
            *slot = id;
            self.on_curves += 1;
        }
        true
    }

    /// Whether no curve was added.
    pub fn is_empty(&self) -> bool {
        self.on_curves == 0
    }

    /// Makes room for curves with `additional` more edges in all (the vertex table grows
    /// with the largest id).
    pub fn reserve(&mut self, additional: usize) {
        self.edges.reserve(additional);
    }

    /// The curve point `p` lies on, if any.
    fn curve_of(&self, mesh: &TriMesh, p: SurfacePoint) -> Option<u32> {
        if self.is_empty() {
            return None;
        }
        match p {
            SurfacePoint::Vertex(v) => self
                .vertices
                .get(v.idx())
                .copied()
                .filter(|&c| c != NO_CURVE),
            SurfacePoint::Edge(h, _) => {
                // A curve's edges join two of its vertices (slots are never cleared): most
                // edges are ruled out by the table, without hashing.
                let (a, b) = (mesh.from(h), mesh.to(h));
                let on = |v: VertexId| self.vertices.get(v.idx()).is_some_and(|&c| c != NO_CURVE);
                if !(on(a) && on(b)) {
                    return None;
                }
                self.edges.get(&edge_key(a, b)).copied()
            }
            SurfacePoint::Face(..) => None,
        }
    }
}

/// Default of [`FlowOptions::max_steps`].
pub const DEFAULT_MAX_STEPS: usize = 100_000;
/// Default of [`FlowOptions::snap`].
pub const DEFAULT_FLOW_SNAP: f64 = 0.02;
/// Default of [`FlowOptions::offset`].
pub const DEFAULT_OFFSET: f64 = 0.2;

/// Options of [`trace_flow`].
///
/// Defaults: no barriers, `max_steps = 100_000`, `snap = 0.02`, `offset = 0.2`, `min_gap = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct FlowOptions {
    /// Vertices the path may not pass through (earlier paths, saddles) unless they are stops.
    pub barrier_vertices: VertexSet,
    /// Edges the path may not run along or cross (earlier paths) unless they are stops.
    pub barrier_edges: EdgeSet,
    /// Edges the path may cross but not run along (e.g. iso-contours: a path crossing a
    /// contour must cross it once, not follow it).
    pub no_along: EdgeSet,
    /// Curves a path may touch at most once (see [`CrossOnce`]).
    pub cross_once: CrossOnce,
    /// Maximum number of moves (including moves undone by backtracking) before
    /// [`TraceError::TooManySteps`].
    pub max_steps: usize,
    /// Edge points closer than this fraction of the edge to an end become that vertex; no
    /// point is ever produced strictly closer to a vertex. Keep it above
    /// [`EmbedOptions::snap`] so embedding never snaps a traced point (clamped to `[0, 0.1]`).
    pub snap: f64,
    /// Where deviating moves cross an admissible boundary interval: at this fraction of the
    /// interval (and of the edge) from its ends; moves ending closer than this to a barrier
    /// vertex are tried last (clamped to `[0.01, 0.5]`).
    pub offset: f64,
    /// Moves ending on an edge closer than this (absolute distance along the edge) to a
    /// barrier vertex are tried last too, however long the edge: a floor under the relative
    /// `offset`, so paths pushed one beside the other keep apart (0 for none).
    pub min_gap: f64,
}

impl Default for FlowOptions {
    fn default() -> Self {
        Self {
            barrier_vertices: VertexSet::new(),
            barrier_edges: EdgeSet::new(),
            no_along: EdgeSet::new(),
            cross_once: CrossOnce::new(),
            max_steps: DEFAULT_MAX_STEPS,
            snap: DEFAULT_FLOW_SNAP,
            offset: DEFAULT_OFFSET,
            min_gap: 0.0,
        }
    }
}

/// How a flow path ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlowEnd {
    /// The path reached the stop set at this point (the last point of the path).
    Stop(SurfacePoint),
    /// The path reached a vertex without strictly monotone continuation: a maximum when
    /// ascending, a minimum when descending.
    Critical(VertexId),
}

impl FlowEnd {
    /// The end point.
    pub fn point(&self) -> SurfacePoint {
        match *self {
            FlowEnd::Stop(p) => p,
            FlowEnd::Critical(v) => SurfacePoint::Vertex(v),
        }
    }
}

/// A traced flow path.
#[derive(Clone, Debug, PartialEq)]
pub struct FlowPath {
    /// The points from the start to the end; consecutive points share a face or an edge and
    /// `f` is strictly monotone along them.
    pub points: Vec<SurfacePoint>,
    /// How the path ended.
    pub end: FlowEnd,
}

/// The gradient of the piecewise-linear `f` on `face` (paper eq. 1: the vector in the face
/// plane whose dot products with the edges are the differences of `f`). `None` for a missing
/// face, a function of the wrong length or a degenerate face.
pub fn face_gradient(mesh: &TriMesh, f: &[f64], face: FaceId) -> Option<[f64; 3]> {
    if face.idx() >= mesh.face_count() || f.len() != mesh.vertex_count() {
        return None;
    }
    let v = mesh.face_vertices(face);
    let p = v.map(|x| mesh.position(x));
    let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
    let nn = dot(n, n);
    if !(nn > 0.0) {
        return None;
    }
    // ∇f = n × (Σ f_i e_i) / |n|², e_i the edge opposite corner i (counter-clockwise).
    let e = [sub(p[2], p[1]), sub(p[0], p[2]), sub(p[1], p[0])];
    let mut s = [0.0; 3];
    for i in 0..3 {
        let fi = f[v[i].idx()];
        for k in 0..3 {
            s[k] += fi * e[i][k];
        }
    }
    Some(scale(cross(n, s), 1.0 / nn))
}

/// The steepest strictly monotone edge out of `v` (largest `|f(w) − f(v)| / |w − v|` among
/// neighbours `w` with `f(w) > f(v)` ascending, `<` descending), as the outgoing half-edge
/// `v → w`. With `within = Some((first, last))` only the outgoing half-edges from `first` to
/// `last` counter-clockwise (inclusive) are considered, e.g. one lower or upper wedge of a
/// saddle. `None` when there is no such edge or the input is inconsistent (`v` missing, `f`
/// of the wrong length, `first`/`last` not outgoing from `v`).
pub fn steepest_neighbor(
    mesh: &TriMesh,
    f: &[f64],
    v: VertexId,
    dir: Direction,
    within: Option<(HalfedgeId, HalfedgeId)>,
) -> Option<HalfedgeId> {
    if v.idx() >= mesh.vertex_count() || f.len() != mesh.vertex_count() {
        return None;
    }
    let out: Vec<HalfedgeId> = mesh.outgoing(v).take(mesh.halfedge_count() + 1).collect();
    let range: Vec<HalfedgeId> = match within {
        None => out,
        Some((first, last)) => {
            let i0 = out.iter().position(|&h| h == first)?;
            out.iter().position(|&h| h == last)?;
            let mut r = Vec::new();
            for k in 0..out.len() {
                let h = out[(i0 + k) % out.len()];
                r.push(h);
                if h == last {
                    break;
                }
            }
            r
        }
    };
    let s = dir.sign();
    let fv = s * f[v.idx()];
    let mut best: Option<(f64, HalfedgeId)> = None;
    for h in range {
        let w = mesh.to(h);
        let df = s * f[w.idx()] - fv;
        let len = mesh.edge_length(h);
        if !(df > 0.0 && len > 0.0) {
            continue;
        }
        let slope = df / len;
        if best.is_none_or(|(b, _)| slope > b) {
            best = Some((slope, h));
        }
    }
    best.map(|(_, h)| h)
}

/// Traces the steepest ascending or descending path of `f` from `start` (see the module
/// documentation) until it reaches the stop set ([`FlowEnd::Stop`]) or an extremum
/// ([`FlowEnd::Critical`]). The start point is tested neither against the stop set nor
/// against the barriers. Costs `O(V)` for input checks plus `O(moves · valence)`.
///
/// # Errors
///
/// [`TraceError::FunctionLength`], [`TraceError::NonFinite`], [`TraceError::InvalidPoint`]
/// for bad input; [`TraceError::Blocked`] when barriers leave no strictly monotone move;
/// [`TraceError::TooManySteps`].
pub fn trace_flow(
    mesh: &TriMesh,
    f: &[f64],
    start: SurfacePoint,
    dir: Direction,
    stop: &dyn StopSet,
    opts: &FlowOptions,
) -> Result<FlowPath, TraceError> {
    if f.len() != mesh.vertex_count() {
        return Err(TraceError::FunctionLength {
            expected: mesh.vertex_count(),
            found: f.len(),
        });
    }
    if let Some(i) = f.iter().position(|x| !x.is_finite()) {
        return Err(TraceError::NonFinite(VertexId::new(i)));
    }
    let start = normalize_point(mesh, start).ok_or(TraceError::InvalidPoint {
        index: 0,
        point: start,
    })?;
    let snap = if opts.snap.is_finite() {
        opts.snap.clamp(0.0, 0.1)
    } else {
        DEFAULT_FLOW_SNAP
    };
    let offset = if opts.offset.is_finite() {
        opts.offset.clamp(0.01, 0.5)
    } else {
        DEFAULT_OFFSET
    };
    let ctx = Ctx {
        mesh,
        f,
        sign: dir.sign(),
        stop,
        opts,
        snap,
        offset,
    };
    let mut search = Search::default();
    let g0 = ctx.g_at(start);
    let crossed0: Vec<u32> = opts.cross_once.curve_of(mesh, start).into_iter().collect();
    let mut cands = Vec::new();
    ctx.candidates(start, g0, FaceId::INVALID, &mut cands);
    ctx.drop_crossed(&crossed0, &mut cands);
    if cands.is_empty()
        && let SurfacePoint::Vertex(v) = start
        && !ctx.has_higher_neighbor(v, g0)
    {
        return Ok(FlowPath {
            points: vec![start],
            end: FlowEnd::Critical(v),
        });
    }
    number_candidates(&mut cands);
    let mut stack = vec![Node {
        point: start,
        g: g0,
        via: FaceId::INVALID,
        sig: signature(&crossed0),
        crossed: crossed0,
        cands,
        next: 0,
    }];
    let mut moves = 0usize;
    let mut first_block: Option<SurfacePoint> = None;
    // Every iteration either pops a node or consumes one candidate of the top node, and
    // pushing is limited by `max_steps`, so this loop is bounded.
    loop {
        let Some(top) = stack.last_mut() else {
            return Err(TraceError::Blocked {
                at: first_block.unwrap_or(start),
                steps: moves,
            });
        };
        let Some(c) = select_next(&mut top.cands, top.next) else {
            // A dead end: everything reachable from here was tried.
            first_block.get_or_insert(top.point);
            search.mark_dead(&ctx, top.point, top.g, top.via, top.sig);
            stack.pop();
            continue;
        };
        top.next += 1;
        let mut crossed = top.crossed.clone();
        if let Some(id) = opts.cross_once.curve_of(mesh, c.target)
            && !crossed.contains(&id)
        {
            crossed.push(id);
            crossed.sort_unstable();
        }
        let sig = signature(&crossed);
        if search.is_dead(&ctx, c.target, c.g, c.via, sig) {
            continue;
        }
        if moves >= opts.max_steps {
            return Err(TraceError::TooManySteps {
                limit: opts.max_steps,
            });
        }
        moves += 1;
        let path = |stack: &[Node], last: SurfacePoint| -> Vec<SurfacePoint> {
            stack.iter().map(|n| n.point).chain([last]).collect()
        };
        if ctx.is_stop_point(c.target) {
            return Ok(FlowPath {
                points: path(&stack, c.target),
                end: FlowEnd::Stop(c.target),
            });
        }
        let mut cands = Vec::new();
        ctx.candidates(c.target, c.g, c.via, &mut cands);
        ctx.drop_crossed(&crossed, &mut cands);
        if cands.is_empty()
            && let SurfacePoint::Vertex(v) = c.target
            && !ctx.has_higher_neighbor(v, c.g)
        {
            return Ok(FlowPath {
                points: path(&stack, c.target),
                end: FlowEnd::Critical(v),
            });
        }
        number_candidates(&mut cands);
        stack.push(Node {
            point: c.target,
            g: c.g,
            via: c.via,
            crossed,
            sig,
            cands,
            next: 0,
        });
    }
}

/// Traces a flow path on the current mesh (reading `f` from the vertex attribute
/// `f_attribute`) and embeds it with [`embed_polyline`]. Returns the vertex chain (start
/// vertex first) and how the path ended, with [`FlowEnd::Stop`] holding the embedded end
/// vertex.
///
/// Embedding splits edges, so edge sets kept by the caller (stops, barriers) must be updated,
/// e.g. with [`EdgeSet::replay_splits`] over the new entries of [`TriMesh::edge_split_log`].
/// On an embedding error the mesh may already contain some of the path's vertices (it stays
/// valid).
pub fn trace_and_embed(
    mesh: &mut TriMesh,
    f_attribute: &str,
    start: SurfacePoint,
    dir: Direction,
    stop: &dyn StopSet,
    opts: &FlowOptions,
    embed_opts: &EmbedOptions,
) -> Result<(Vec<VertexId>, FlowEnd), TraceError> {
    let path = {
        let f = mesh
            .attribute(f_attribute)
            .ok_or_else(|| TraceError::NoAttribute(f_attribute.to_string()))?;
        trace_flow(mesh, f, start, dir, stop, opts)?
    };
    let chain = embed_polyline(mesh, &path.points, embed_opts)?;
    let last = *chain.last().ok_or(TraceError::EmbedFailed { index: 0 })?;
    let end = match path.end {
        FlowEnd::Stop(_) => FlowEnd::Stop(SurfacePoint::Vertex(last)),
        FlowEnd::Critical(v) => {
            if v != last {
                return Err(TraceError::NotConnected { a: last, b: v });
            }
            FlowEnd::Critical(v)
        }
    };
    Ok((chain, end))
}

// ----- internals -----

/// A possible move: its end point, the value of `s·f` there, its steepness and the face it
/// crosses (`INVALID` for a move along an edge).
#[derive(Clone, Copy, Debug)]
struct Cand {
    target: SurfacePoint,
    g: f64,
    score: f64,
    via: FaceId,
    /// Relative distance to a barrier vertex when below [`FlowOptions::offset`], else ∞.
    near: f64,
    /// Position among its node's candidates as generated (ties of [`try_order`] keep it).
    order: u32,
}

/// A point of the path being searched, with the face crossed to reach it and its candidate
/// moves (tried in [`try_order`]). Moves never cross the face just crossed: whatever they could reach
/// was reachable directly from the previous point (the face is convex and `f` linear on it),
/// and going back and forth inside one face only makes slivers.
struct Node {
    point: SurfacePoint,
    g: f64,
    via: FaceId,
    /// The [`CrossOnce`] curves touched so far (sorted) and their [`signature`].
    crossed: Vec<u32>,
    sig: u64,
    cands: Vec<Cand>,
    next: usize,
}

/// A hash of a sorted set of curve ids (0 for the empty set): dead marks are kept per set of
/// curves already crossed, as those change what is reachable.
fn signature(ids: &[u32]) -> u64 {
    ids.iter().fold(0u64, |h, &id| {
        (h ^ (u64::from(id) + 1)).wrapping_mul(0x9e37_79b9_7f4a_7c15)
    })
}

/// The order in which moves are tried: first those keeping at least `offset` (relative) away
/// from barrier vertices, steepest first; then the others, farthest from the barrier first.
/// Hugging a barrier vertex ever closer (e.g. going around it) would make slivers. Ties go in
/// the order the candidates were generated.
fn try_order(a: &Cand, b: &Cand) -> std::cmp::Ordering {
    let (sa, sb) = (a.near.is_finite(), b.near.is_finite());
    sa.cmp(&sb)
        .then_with(|| {
            if sa {
                b.near.total_cmp(&a.near)
            } else {
                b.score.total_cmp(&a.score)
            }
        })
        .then(a.order.cmp(&b.order))
}

/// Numbers a node's candidates in the order they were generated (for [`try_order`]).
fn number_candidates(c: &mut [Cand]) {
    for (i, x) in c.iter_mut().enumerate() {
        x.order = i as u32;
    }
}

/// The next move to try from a node: the first of `c[next..]` in [`try_order`], moved to
/// `next` (most searches take the first move of most nodes, so selecting beats sorting).
fn select_next(c: &mut [Cand], next: usize) -> Option<Cand> {
    let rest = c.get(next..)?;
    let best = (0..rest.len()).min_by(|&i, &j| try_order(&rest[i], &rest[j]))?;
    c.swap(next, next + best);
    Some(c[next])
}

/// Points known to lead nowhere. From a point on an edge the possible moves are the points of
/// the two faces' other edges (and the corners) above its level, so a point on the same edge at
/// a level at least as high can reach no more: it is dead too. Likewise for a face. As the
/// face a point was reached through is excluded, dead marks are kept per excluded face.
#[derive(Default)]
struct Search {
    dead_vertices: IdHashSet<(VertexId, FaceId, u64)>,
    dead_edges: IdHashMap<(u64, FaceId, u64), f64>,
    dead_faces: IdHashMap<(FaceId, u64), f64>,
}

impl Search {
    fn mark_dead(&mut self, ctx: &Ctx<'_>, p: SurfacePoint, g: f64, via: FaceId, sig: u64) {
        match p {
            SurfacePoint::Vertex(v) => {
                self.dead_vertices.insert((v, via, sig));
            }
            SurfacePoint::Edge(h, _) => {
                let k = (edge_key(ctx.mesh.from(h), ctx.mesh.to(h)), via, sig);
                let e = self.dead_edges.entry(k).or_insert(g);
                *e = e.min(g);
            }
            SurfacePoint::Face(f, _) => {
                let e = self.dead_faces.entry((f, sig)).or_insert(g);
                *e = e.min(g);
            }
        }
    }

    fn is_dead(&self, ctx: &Ctx<'_>, p: SurfacePoint, g: f64, via: FaceId, sig: u64) -> bool {
        let any = FaceId::INVALID;
        match p {
            SurfacePoint::Vertex(v) => {
                self.dead_vertices.contains(&(v, via, sig))
                    || self.dead_vertices.contains(&(v, any, sig))
            }
            SurfacePoint::Edge(h, _) => {
                let k = edge_key(ctx.mesh.from(h), ctx.mesh.to(h));
                [via, any]
                    .iter()
                    .any(|&x| self.dead_edges.get(&(k, x, sig)).is_some_and(|&d| g >= d))
            }
            SurfacePoint::Face(f, _) => self.dead_faces.get(&(f, sig)).is_some_and(|&d| g >= d),
        }
    }
}

/// Where the current point lies relative to one face.
#[derive(Clone, Copy, Debug)]
enum InFace {
    /// At corner `k`.
    Corner(usize),
    /// On half-edge `3f + k` (corner `k` to `k + 1`) at parameter `t`.
    OnEdge(usize, f64),
    /// Inside, with barycentric coordinates.
    Inside([f64; 3]),
}

/// A face in a local 2D frame with the values of `s·f` at its corners.
struct Frame {
    v: [VertexId; 3],
    q: [[f64; 2]; 3],
    g: [f64; 3],
}

#[inline]
fn cross2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
fn sub2(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline]
fn lerp2(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

#[inline]
fn norm2(a: [f64; 2]) -> f64 {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}

/// The smallest rise of `s·f` accepted as strictly monotone between values of this size.
#[inline]
fn rise_tol(range: f64, magnitude: f64) -> f64 {
    1e-10 * range.abs() + 8.0 * f64::EPSILON * magnitude.abs()
}

struct Ctx<'a> {
    mesh: &'a TriMesh,
    f: &'a [f64],
    sign: f64,
    stop: &'a dyn StopSet,
    opts: &'a FlowOptions,
    snap: f64,
    offset: f64,
}

impl Ctx<'_> {
    #[inline]
    fn g(&self, v: VertexId) -> f64 {
        self.sign * self.f[v.idx()]
    }

    fn g_at(&self, p: SurfacePoint) -> f64 {
        self.sign * p.interpolate(self.mesh, self.f)
    }

    /// Every half-edge at `v` with the neighbour it leads to (also the incoming boundary
    /// half-edge of a boundary vertex).
    fn vertex_edges(&self, v: VertexId) -> Vec<(HalfedgeId, VertexId)> {
        let m = self.mesh;
        let mut out = Vec::new();
        for h in m.outgoing(v).take(m.halfedge_count() + 1) {
            out.push((h, m.to(h)));
            let p = m.prev(h);
            if m.is_boundary_halfedge(p) {
                out.push((p, m.from(p)));
            }
        }
        out
    }

    fn stop_edge(&self, h: HalfedgeId) -> bool {
        self.stop.is_stop_edge(self.mesh, h)
    }

    fn stop_vertex(&self, v: VertexId) -> bool {
        self.stop.is_stop_vertex(v) || self.vertex_edges(v).iter().any(|&(h, _)| self.stop_edge(h))
    }

    fn is_stop_point(&self, p: SurfacePoint) -> bool {
        match p {
            SurfacePoint::Vertex(v) => self.stop_vertex(v),
            SurfacePoint::Edge(h, _) => self.stop_edge(h),
            SurfacePoint::Face(..) => false,
        }
    }

    /// Whether a path may run along the edge of `h` (not a `no_along` edge, unless a stop).
    fn along_ok(&self, h: HalfedgeId) -> bool {
        !self.opts.no_along.contains_halfedge(self.mesh, h) || self.stop_edge(h)
    }

    /// Whether a path may run along or end on the edge of `h`.
    fn edge_ok(&self, h: HalfedgeId) -> bool {
        !self.opts.barrier_edges.contains_halfedge(self.mesh, h) || self.stop_edge(h)
    }

    /// Whether a path may end a move at `v`. Barrier vertices are never admissible, not even
    /// when they are stops: two paths must not end at the same vertex (callers that want a
    /// shared endpoint, like spokes meeting at an extremum, leave it out of the barriers).
    fn vertex_ok(&self, v: VertexId) -> bool {
        !self.opts.barrier_vertices.contains(v)
    }

    fn has_higher_neighbor(&self, v: VertexId, g_v: f64) -> bool {
        self.vertex_edges(v).iter().any(|&(_, w)| {
            let gw = self.g(w);
            gw - g_v > rise_tol(gw - g_v, g_v.abs().max(gw.abs()))
        })
    }

    fn frame(&self, face: FaceId) -> Option<Frame> {
        let m = self.mesh;
        let v = m.face_vertices(face);
        let p = v.map(|x| m.position(x));
        let e1 = sub(p[1], p[0]);
        let l = norm(e1);
        let d2 = sub(p[2], p[0]);
        let n = cross(e1, d2);
        let nl = norm(n);
        if !(l > 0.0 && nl > 0.0) {
            return None;
        }
        let u = scale(e1, 1.0 / l);
        let w = cross(scale(n, 1.0 / nl), u);
        let q2 = [dot(d2, u), dot(d2, w)];
        if !(q2[1] > 0.0) {
            return None;
        }
        Some(Frame {
            v,
            q: [[0.0, 0.0], [l, 0.0], q2],
            g: v.map(|x| self.g(x)),
        })
    }

    /// All admissible strictly monotone moves from `cur`.
    /// Whether `p` lies on a `no_along` edge (or is an endpoint of one).
    fn on_no_along(&self, p: SurfacePoint) -> bool {
        let na = &self.opts.no_along;
        match p {
            SurfacePoint::Vertex(v) => self
                .vertex_edges(v)
                .iter()
                .any(|&(h, _)| na.contains_halfedge(self.mesh, h)),
            SurfacePoint::Edge(h, _) => na.contains_halfedge(self.mesh, h),
            SurfacePoint::Face(..) => false,
        }
    }

    /// Drops the moves onto a [`CrossOnce`] curve in `crossed` (the path met it already),
    /// except onto stops.
    fn drop_crossed(&self, crossed: &[u32], out: &mut Vec<Cand>) {
        if crossed.is_empty() {
            return;
        }
        out.retain(|c| {
            self.opts
                .cross_once
                .curve_of(self.mesh, c.target)
                .is_none_or(|id| !crossed.contains(&id))
                || self.is_stop_point(c.target)
        });
    }

    fn candidates(&self, cur: SurfacePoint, g_cur: f64, via: FaceId, out: &mut Vec<Cand>) {
        let first = out.len();
        self.candidates_unfiltered(cur, g_cur, via, out);
        // A path on a `no_along` curve (crossing a contour) must leave it: no move from one
        // point of such a curve to another, which could creep along it where its level is
        // only approximately constant.
        if !self.opts.no_along.is_empty() && self.on_no_along(cur) {
            let mut i = first;
            while i < out.len() {
                let t = out[i].target;
                if self.on_no_along(t) && !self.is_stop_point(t) {
                    out.swap_remove(i);
                } else {
                    i += 1;
                }
            }
        }
    }

    fn candidates_unfiltered(
        &self,
        cur: SurfacePoint,
        g_cur: f64,
        via: FaceId,
        out: &mut Vec<Cand>,
    ) {
        let m = self.mesh;
        let p3 = cur.position(m);
        match cur {
            SurfacePoint::Vertex(v) => {
                for (h, w) in self.vertex_edges(v) {
                    self.edge_move(p3, g_cur, h, w, out);
                }
                for h in m.outgoing(v).take(m.halfedge_count() + 1) {
                    if m.face(h) != via {
                        self.face_moves(m.face(h), InFace::Corner((h.0 % 3) as usize), g_cur, out);
                    }
                }
            }
            SurfacePoint::Edge(h, t) => {
                self.edge_move(p3, g_cur, h, m.from(h), out);
                self.edge_move(p3, g_cur, h, m.to(h), out);
                if m.face(h) != via {
                    self.face_moves(m.face(h), InFace::OnEdge((h.0 % 3) as usize, t), g_cur, out);
                }
                let tw = m.twin(h);
                if tw.is_valid() && m.face(tw) != via {
                    self.face_moves(
                        m.face(tw),
                        InFace::OnEdge((tw.0 % 3) as usize, 1.0 - t),
                        g_cur,
                        out,
                    );
                }
            }
            SurfacePoint::Face(face, b) => {
                self.face_moves(face, InFace::Inside(b), g_cur, out);
            }
        }
    }

    /// A move along the edge of `h` from `p` to its endpoint `w`.
    fn edge_move(&self, p: [f64; 3], g_cur: f64, h: HalfedgeId, w: VertexId, out: &mut Vec<Cand>) {
        let gw = self.g(w);
        let rise = gw - g_cur;
        if !(rise > rise_tol(rise, g_cur.abs().max(gw.abs()))) {
            return;
        }
        if !self.edge_ok(h) || !self.vertex_ok(w) || !self.along_ok(h) {
            return;
        }
        let d = norm(sub(self.mesh.position(w), p));
        if d > 0.0 {
            out.push(Cand {
                target: SurfacePoint::Vertex(w),
                g: gw,
                score: rise / d,
                via: FaceId::INVALID,
                near: f64::INFINITY,
                order: 0,
            });
        }
    }

    /// Moves through the interior of `face` from the current point (at `loc` in it).
    fn face_moves(&self, face: FaceId, loc: InFace, g_cur: f64, out: &mut Vec<Cand>) {
        let Some(fr) = self.frame(face) else {
            return;
        };
        let q = fr.q;
        let gv = fr.g;
        let gmax = gv[0].max(gv[1]).max(gv[2]);
        let gmin = gv[0].min(gv[1]).min(gv[2]);
        let rise = rise_tol(gmax - gmin, gmax.abs().max(gmin.abs()));
        let p = match loc {
            InFace::Corner(k) => q[k],
            InFace::OnEdge(k, t) => lerp2(q[k], q[(k + 1) % 3], t),
            InFace::Inside(b) => [
                b[0] * q[0][0] + b[1] * q[1][0] + b[2] * q[2][0],
                b[0] * q[0][1] + b[1] * q[1][1] + b[2] * q[2][1],
            ],
        };
        // Boundary edges (by corner index e: corner e to e + 1) a move may end on, and the
        // corners reachable through the interior.
        let (exits, corners): (&[usize], &[usize]) = match loc {
            InFace::Corner(k) => (&EXITS_CORNER[k], &[]),
            InFace::OnEdge(k, _) => (&EXITS_EDGE[k], &OPPOSITE[k]),
            InFace::Inside(_) => (&[0, 1, 2], &[0, 1, 2]),
        };
        let base = 3 * face.0;
        let try_target = |target: SurfacePoint, at: [f64; 2], g: f64, out: &mut Vec<Cand>| {
            if !(g - g_cur > rise) {
                return;
            }
            match target {
                SurfacePoint::Vertex(w) => {
                    if !self.vertex_ok(w) {
                        return;
                    }
                    // A move to a corner sharing an edge with the current point runs along it.
                    let c = fr.v.iter().position(|&x| x == w);
                    if let Some(c) = c
                        && let Some(e) = along_edge(loc, c)
                        && (!self.edge_ok(HalfedgeId(base + e as u32))
                            || !self.along_ok(HalfedgeId(base + e as u32)))
                    {
                        return;
                    }
                }
                SurfacePoint::Edge(h, _) => {
                    if !self.edge_ok(h) {
                        return;
                    }
                }
                SurfacePoint::Face(..) => {}
            }
            // How close (relative to the edge) the target is to a barrier vertex, if closer
            // than `offset`.
            let near = match target {
                SurfacePoint::Edge(h, s) => {
                    let m = self.mesh;
                    let bv = &self.opts.barrier_vertices;
                    let (ba, bb) = (bv.contains(m.from(h)), bv.contains(m.to(h)));
                    let d = match (ba, bb) {
                        (true, true) => s.min(1.0 - s),
                        (true, false) => s,
                        (false, true) => 1.0 - s,
                        (false, false) => f64::INFINITY,
                    };
                    // Between two barriers, squeezing toward one of them would make the gaps
                    // left for later paths shrink geometrically: only the middle is safe.
                    let safe = if ba && bb {
                        (0.5 - 0.5 * self.offset).max(self.offset)
                    } else {
                        self.offset
                    };
                    // Nor closer than `min_gap` (absolute): edges split by earlier paths get
                    // ever shorter, and relative offsets alone would let paths crowd without
                    // bound.
                    let close = d.is_finite()
                        && self.opts.min_gap > 0.0
                        && d * m.edge_length(h) < self.opts.min_gap;
                    if d < safe || close { d } else { f64::INFINITY }
                }
                _ => f64::INFINITY,
            };
            let d = norm2(sub2(at, p));
            if d > 0.0 {
                out.push(Cand {
                    target,
                    g,
                    score: (g - g_cur) / d,
                    via: face,
                    near,
                    order: 0,
                });
            }
        };
        // The point on edge e at parameter s, snapped to a corner near the ends.
        let edge_point = |e: usize, s: f64| -> (SurfacePoint, [f64; 2], f64) {
            let e1 = (e + 1) % 3;
            if s < self.snap {
                (SurfacePoint::Vertex(fr.v[e]), q[e], gv[e])
            } else if s > 1.0 - self.snap {
                (SurfacePoint::Vertex(fr.v[e1]), q[e1], gv[e1])
            } else {
                (
                    SurfacePoint::Edge(HalfedgeId(base + e as u32), s),
                    lerp2(q[e], q[e1], s),
                    (1.0 - s) * gv[e] + s * gv[e1],
                )
            }
        };

        // 1. Along the gradient, when it points into the face.
        let gx = (gv[1] - gv[0]) / q[1][0];
        let gy = (gv[2] - gv[0] - gx * q[2][0]) / q[2][1];
        let grad = [gx, gy];
        let enters = match loc {
            InFace::Corner(k) => {
                let (a, b) = (sub2(q[(k + 1) % 3], q[k]), sub2(q[(k + 2) % 3], q[k]));
                cross2(a, grad) > 0.0 && cross2(grad, b) > 0.0
            }
            InFace::OnEdge(k, _) => cross2(sub2(q[(k + 1) % 3], q[k]), grad) > 0.0,
            InFace::Inside(_) => true,
        };
        if enters && gx.is_finite() && gy.is_finite() && norm2(grad) > 0.0 {
            let mut exit: Option<(f64, usize, f64)> = None;
            for &e in exits {
                let (a, b) = (q[e], q[(e + 1) % 3]);
                let ab = sub2(b, a);
                let denom = cross2(grad, ab);
                if denom == 0.0 {
                    continue;
                }
                let tau = cross2(sub2(a, p), ab) / denom;
                let s = cross2(sub2(p, a), grad) / cross2(ab, grad);
                if tau > 0.0 && (-1e-9..=1.0 + 1e-9).contains(&s) && exit.is_none_or(|x| tau < x.0)
                {
                    exit = Some((tau, e, s.clamp(0.0, 1.0)));
                }
            }
            if let Some((_, e, s)) = exit {
                let (t, at, g) = edge_point(e, s);
                try_target(t, at, g, out);
            }
        }

        // 2. Corners reachable through the interior.
        for &c in corners {
            try_target(SurfacePoint::Vertex(fr.v[c]), q[c], gv[c], out);
        }

        // 3. Deviations: inside every admissible interval of an exit edge where s·f is higher,
        //    the points at `offset` of the interval from its ends.
        for &e in exits {
            let h = HalfedgeId(base + e as u32);
            if !self.edge_ok(h) {
                continue;
            }
            let e1 = (e + 1) % 3;
            let (ga, gb) = (gv[e], gv[e1]);
            let level = g_cur + rise;
            let (mut lo, mut hi) = if gb > ga {
                ((level - ga) / (gb - ga), 1.0)
            } else if ga > gb {
                (0.0, (level - ga) / (gb - ga))
            } else if ga > level {
                (0.0, 1.0)
            } else {
                continue;
            };
            // Deviation points keep 4 snaps from the edge ends; intervals narrower than a
            // snap are not worth a sliver.
            lo = lo.max(4.0 * self.snap);
            hi = hi.min(1.0 - 4.0 * self.snap);
            if !(hi - lo > self.snap.max(1e-9)) {
                continue;
            }
            let w = self.offset * (hi - lo);
            let fixed = [self.offset, 1.0 - self.offset];
            for s in [lo + w, 0.5 * (lo + hi), hi - w]
                .into_iter()
                .chain(fixed.into_iter().filter(|s| (lo..=hi).contains(s)))
            {
                let s = s.clamp(lo, hi);
                let target = SurfacePoint::Edge(h, s);
                try_target(target, lerp2(q[e], q[e1], s), (1.0 - s) * ga + s * gb, out);
            }
        }
    }
}

/// Exit edges from corner k: the opposite edge.
const EXITS_CORNER: [[usize; 1]; 3] = [[1], [2], [0]];
/// Exit edges from a point on edge k: the other two.
const EXITS_EDGE: [[usize; 2]; 3] = [[1, 2], [2, 0], [0, 1]];
/// The corner opposite edge k.
const OPPOSITE: [[usize; 1]; 3] = [[2], [0], [1]];

/// The face edge (by corner index) a move from `loc` to corner `c` runs along, if any.
fn along_edge(loc: InFace, c: usize) -> Option<usize> {
    match loc {
        InFace::Corner(k) => {
            if c == (k + 1) % 3 {
                Some(k)
            } else if c == (k + 2) % 3 {
                Some((k + 2) % 3)
            } else {
                None
            }
        }
        InFace::OnEdge(k, _) => (c == k || c == (k + 1) % 3).then_some(k),
        InFace::Inside(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bitset vertex set behaves as a set: membership, removal, its size, ascending
    /// iteration, and equality that does not depend on how far it ever grew.
    #[test]
    fn vertex_bitset_is_a_set() {
        let mut s = VertexSet::new();
        assert!(s.is_empty() && !s.contains(VertexId::new(5)));
        for v in [130, 5, 64, 63, 5, 0] {
            s.insert(VertexId::new(v));
        }
        assert_eq!(s.len(), 5);
        let got: Vec<usize> = s.iter().map(|v| v.idx()).collect();
        assert_eq!(got, vec![0, 5, 63, 64, 130]);
        assert!(s.remove(VertexId::new(130)) && !s.remove(VertexId::new(130)));
        assert!(!s.remove(VertexId::new(100_000)));
        let small: VertexSet = [0, 5, 63, 64].map(VertexId::new).into_iter().collect();
        assert_eq!(s, small);
        assert!(!s.contains(VertexId::new(130)) && s.contains(VertexId::new(64)));
    }

    /// The cross-once table names the curve of a vertex or edge (the first curve a shared
    /// vertex was added with) and nothing else.
    #[test]
    fn cross_once_names_the_first_curve_of_a_point() {
        let m = match TriMesh::from_soup(&crate::mesh::shapes::octahedron()) {
            Ok((m, _)) => m,
            Err(e) => panic!("octahedron: {e}"),
        };
        let mut c = CrossOnce::new();
        assert!(c.is_empty());
        let (a, b, d) = (VertexId::new(0), VertexId::new(2), VertexId::new(1));
        c.insert_chain(7, &[a, b], false);
        c.insert_chain(9, &[b, d], false);
        assert!(!c.is_empty());
        assert_eq!(c.curve_of(&m, SurfacePoint::Vertex(b)), Some(7));
        assert_eq!(c.curve_of(&m, SurfacePoint::Vertex(d)), Some(9));
        assert_eq!(c.curve_of(&m, SurfacePoint::Vertex(VertexId::new(5))), None);
        if let Some(h) = m.find_halfedge(d, b) {
            assert_eq!(c.curve_of(&m, SurfacePoint::Edge(h, 0.5)), Some(9));
        }
        let mut same = CrossOnce::new();
        same.insert_chain(7, &[a, b], false);
        same.insert_chain(9, &[b, d], false);
        assert_eq!(c, same);
    }
    use crate::mesh::shapes;

    fn sphere(level: u32) -> TriMesh {
        TriMesh::from_soup(&shapes::icosphere(level)).unwrap().0
    }

    /// Height with a small tilt so that no two vertices share a value.
    fn height(m: &TriMesh) -> Vec<f64> {
        m.positions()
            .iter()
            .map(|p| p[2] + 1e-3 * p[0] + 1e-4 * p[1])
            .collect()
    }

    fn argmax(f: &[f64]) -> VertexId {
        let mut best = 0;
        for i in 0..f.len() {
            if f[i] > f[best] {
                best = i;
            }
        }
        VertexId::new(best)
    }

    #[test]
    fn gradient_of_linear_function_is_exact() {
        let m = sphere(1);
        let a = [0.3, -0.7, 0.2];
        let f: Vec<f64> = m.positions().iter().map(|p| dot(*p, a)).collect();
        for face in m.face_ids() {
            let g = face_gradient(&m, &f, face).unwrap();
            let n = m.face_normal(face);
            // The gradient is the projection of `a` onto the face plane.
            let proj = sub(a, scale(n, dot(a, n)));
            assert!(norm(sub(g, proj)) < 1e-12, "{g:?} vs {proj:?}");
        }
        assert!(face_gradient(&m, &f[1..], FaceId(0)).is_none());
        assert!(face_gradient(&m, &f, FaceId(u32::MAX - 1)).is_none());
    }

    #[test]
    fn ascending_from_faces_reaches_the_top() {
        let m = sphere(3);
        let f = height(&m);
        let top = argmax(&f);
        let bottom = argmax(&f.iter().map(|x| -x).collect::<Vec<_>>());
        for face in m.face_ids().step_by(37) {
            let start = SurfacePoint::Face(face, [0.2, 0.3, 0.5]);
            for (dir, end) in [(Direction::Ascend, top), (Direction::Descend, bottom)] {
                let p = trace_flow(&m, &f, start, dir, &NoStop, &FlowOptions::default()).unwrap();
                assert_eq!(p.end, FlowEnd::Critical(end));
                assert_eq!(p.points.last(), Some(&SurfacePoint::Vertex(end)));
                let vals: Vec<f64> = p
                    .points
                    .iter()
                    .map(|q| dir.sign() * q.interpolate(&m, &f))
                    .collect();
                assert!(vals.windows(2).all(|w| w[1] > w[0]), "{vals:?}");
            }
        }
    }

    #[test]
    fn stops_at_stop_vertices_and_edges() {
        let m = sphere(3);
        let f = height(&m);
        // Stop vertices: all vertices above z = 0.5.
        let stop: VertexSet = m.vertices().filter(|&v| m.position(v)[2] > 0.5).collect();
        // Stop edges: all edges crossing z = 0.
        let edges: EdgeSet = m
            .edges()
            .filter(|&h| (m.position(m.from(h))[2] > 0.0) != (m.position(m.to(h))[2] > 0.0))
            .map(|h| (m.from(h), m.to(h)))
            .collect();
        for face in m.face_ids().step_by(41) {
            let start = SurfacePoint::Face(face, [0.4, 0.3, 0.3]);
            let z0 = start.position(&m)[2];
            let p = trace_flow(
                &m,
                &f,
                start,
                Direction::Ascend,
                &stop,
                &FlowOptions::default(),
            )
            .unwrap();
            if z0 < 0.5 {
                let FlowEnd::Stop(SurfacePoint::Vertex(v)) = p.end else {
                    panic!("{:?}", p.end);
                };
                assert!(stop.contains(v));
            }
            if z0 < -0.05 {
                let p = trace_flow(
                    &m,
                    &f,
                    start,
                    Direction::Ascend,
                    &edges,
                    &FlowOptions::default(),
                )
                .unwrap();
                let FlowEnd::Stop(q) = p.end else {
                    panic!("{:?}", p.end)
                };
                assert!(q.position(&m)[2].abs() < 0.2);
                assert_eq!(p.points.last(), Some(&q));
            }
        }
    }

    #[test]
    fn barriers_are_avoided() {
        let m = sphere(3);
        let f = height(&m);
        let start = SurfacePoint::Face(FaceId(5), [0.2, 0.3, 0.5]);
        let free = trace_flow(
            &m,
            &f,
            start,
            Direction::Ascend,
            &NoStop,
            &FlowOptions::default(),
        )
        .unwrap();
        // Block every edge the free path crosses and every vertex it passes.
        let mut opts = FlowOptions::default();
        let n = free.points.len();
        for q in &free.points[1..n - 1] {
            match *q {
                SurfacePoint::Vertex(v) => {
                    opts.barrier_vertices.insert(v);
                }
                SurfacePoint::Edge(h, _) => {
                    opts.barrier_edges.insert(m.from(h), m.to(h));
                }
                SurfacePoint::Face(..) => {}
            }
        }
        assert!(opts.barrier_vertices.len() + opts.barrier_edges.len() > 3);
        let p = trace_flow(&m, &f, start, Direction::Ascend, &NoStop, &opts).unwrap();
        assert!(matches!(p.end, FlowEnd::Critical(_)));
        let vals: Vec<f64> = p.points.iter().map(|q| q.interpolate(&m, &f)).collect();
        assert!(vals.windows(2).all(|w| w[1] > w[0]));
        for q in &p.points[1..] {
            match *q {
                SurfacePoint::Vertex(v) => assert!(!opts.barrier_vertices.contains(v)),
                SurfacePoint::Edge(h, _) => assert!(!opts.barrier_edges.contains_halfedge(&m, h)),
                SurfacePoint::Face(..) => {}
            }
        }
        assert_ne!(p.points, free.points);
    }

    /// A path meets a cross-once curve at most once: here a "curve" holding two edges the
    /// free path crosses, so the restricted path must avoid one of them.
    #[test]
    fn cross_once_curves_are_met_once() {
        let m = sphere(3);
        let f = height(&m);
        let start = SurfacePoint::Face(FaceId(5), [0.2, 0.3, 0.5]);
        let free = trace_flow(
            &m,
            &f,
            start,
            Direction::Ascend,
            &NoStop,
            &FlowOptions::default(),
        )
        .unwrap();
        let crossed: Vec<HalfedgeId> = free
            .points
            .iter()
            .filter_map(|q| match *q {
                SurfacePoint::Edge(h, _) => Some(h),
                _ => None,
            })
            .collect();
        assert!(crossed.len() >= 4, "{:?}", free.points);
        let (h1, h2) = (crossed[1], crossed[crossed.len() - 2]);
        let mut opts = FlowOptions::default();
        opts.cross_once
            .insert_chain(7, &[m.from(h1), m.to(h1)], false);
        opts.cross_once
            .insert_chain(7, &[m.from(h2), m.to(h2)], false);
        let p = trace_flow(&m, &f, start, Direction::Ascend, &NoStop, &opts).unwrap();
        let meets = p
            .points
            .iter()
            .filter(|q| opts.cross_once.curve_of(&m, **q) == Some(7))
            .count();
        assert!(meets <= 1, "{:?}", p.points);
        let vals: Vec<f64> = p.points.iter().map(|q| q.interpolate(&m, &f)).collect();
        assert!(vals.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn steepest_neighbor_respects_wedges() {
        let m = sphere(2);
        let f = height(&m);
        let v = VertexId(20);
        let h = steepest_neighbor(&m, &f, v, Direction::Ascend, None).unwrap();
        assert_eq!(m.from(h), v);
        assert!(f[m.to(h).idx()] > f[v.idx()]);
        let out: Vec<_> = m.outgoing(v).collect();
        for &g in &out {
            let w = m.to(g);
            if f[w.idx()] > f[v.idx()] {
                let s = (f[w.idx()] - f[v.idx()]) / m.edge_length(g);
                let s0 = (f[m.to(h).idx()] - f[v.idx()]) / m.edge_length(h);
                assert!(s <= s0);
            }
        }
        // A one-edge wedge: that edge or nothing.
        for &g in &out {
            let r = steepest_neighbor(&m, &f, v, Direction::Descend, Some((g, g)));
            assert_eq!(r.is_some(), f[m.to(g).idx()] < f[v.idx()]);
        }
        assert!(steepest_neighbor(&m, &f, VertexId(1 << 30), Direction::Ascend, None).is_none());
        assert!(
            steepest_neighbor(
                &m,
                &f,
                v,
                Direction::Ascend,
                Some((HalfedgeId(0), HalfedgeId(0)))
            )
            .is_none()
                || m.from(HalfedgeId(0)) == v
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let m = sphere(1);
        let f = height(&m);
        let o = FlowOptions::default();
        let bad = SurfacePoint::Vertex(VertexId(9999));
        assert!(matches!(
            trace_flow(&m, &f, bad, Direction::Ascend, &NoStop, &o),
            Err(TraceError::InvalidPoint { .. })
        ));
        let bad = SurfacePoint::Edge(HalfedgeId(0), f64::NAN);
        assert!(trace_flow(&m, &f, bad, Direction::Ascend, &NoStop, &o).is_err());
        let start = SurfacePoint::Vertex(VertexId(0));
        assert!(matches!(
            trace_flow(&m, &f[1..], start, Direction::Ascend, &NoStop, &o),
            Err(TraceError::FunctionLength { .. })
        ));
        let mut g = f.clone();
        g[3] = f64::NAN;
        assert!(matches!(
            trace_flow(&m, &g, start, Direction::Ascend, &NoStop, &o),
            Err(TraceError::NonFinite(_))
        ));
    }
}
