//! Iso-contours of Reeb arcs (paper §4.1), embedded into the mesh as loops of edges.
//!
//! For every Reeb arc two levels are chosen by the paper's adaptive rule: split the arc's range
//! into `n` bins and take the first bin boundaries below which `a%` and `b%` of the arc's
//! vertices lie. Arcs with too few vertices (e.g. between adjacent saddles) use the same
//! fractions of the value range instead. A level is then moved to the middle of the gap between
//! the two consecutive vertex values around it, so no vertex lies on a contour. The contour
//! that bounds a cap (the region of an arc's extremum) can be moved towards the extremum when
//! the cap it would make is a long tube rather than a dome ([`ContourOptions::cap_roundness`]):
//! the spokes that split a cap are as long as the cap, and each shares its chain with a short
//! piece of the cap's contour.
//!
//! The contour of arc `e` at level `c` is the one component of `f⁻¹(c)` inside `e`'s region:
//! the Reeb sweep is probed for one edge crossing it, and the loop is walked from there
//! through the triangles with two crossing edges. Contours are embedded one after the other
//! on the current mesh (earlier splits never change the PL function), by splitting the
//! crossed edges; a crossing within `snap` of an edge end snaps onto that vertex when this
//! cannot change the topology (the vertex is regular, on no other contour, and no other
//! contour level lies between its value and `c`), so no sliver triangles are made.

use crate::mesh::ids::{IdHashMap as HashMap, IdHashSet as HashSet};

use crate::field::SimpleFunction;
use crate::mesh::trimesh::{lerp, norm, sub};
use crate::mesh::{EditError, FaceId, TriMesh, VertexId};
use crate::topology::reeb::ReebPlace;
use crate::topology::{CriticalKind, ReebError, ReebGraph, classify};

/// Options of the coarse chartification contours. Defaults: `a = 15`, `b = 85`, `bins = 30`,
/// `snap = 0.05`, `min_arc_vertices = 8`, `cap_roundness = ∞` (off; see
/// [`LIMB_CAP_ROUNDNESS`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContourOptions {
    /// Percentage of an arc's vertices below the lower contour (paper's `a`).
    pub a: f64,
    /// Percentage of an arc's vertices below the upper contour (paper's `b`).
    pub b: f64,
    /// Number of bins of the arc's range (paper's `n`).
    pub bins: usize,
    /// Crossings closer than this fraction of the edge to an end snap onto it.
    pub snap: f64,
    /// Arcs with fewer vertices place their contours by value instead of by quantile.
    pub min_arc_vertices: usize,
    /// A cap (the region between an extremum and its arc's contour) is kept no longer than
    /// this: its area `A` at most `cap_roundness · P² / 2π` for a contour of length `P` (a
    /// hemisphere has 1, a tube of radius `R` and length `h` closed by one `1 + h/R`). Where
    /// the `a%` (`b%`) level makes a longer cap, the contour moves towards the extremum to
    /// where the ratio (measured at the bin boundaries, linear between them) meets the bound.
    /// `f64::INFINITY` (default): the paper's rule alone.
    pub cap_roundness: f64,
}

/// Default [`ContourOptions::cap_roundness`]: off, the paper's levels.
pub const DEFAULT_CAP_ROUNDNESS: f64 = f64::INFINITY;

/// A [`ContourOptions::cap_roundness`] for shapes with limbs meshed densely (a tube at most 1.5
/// radii long beyond its dome). The paper's `b = 85%` of a limb's vertices makes horse.ply's
/// hoof cap a tube 8 radii long split by 8 spokes 13 quad edges long against contour pieces of
/// 0.6: every spoke shares its chain with a piece, and no count serves both (Hausdorff 2.8% at
/// 6000 and at 20000 quads; 1.8% and 1.3% with this bound, and the quad stage 2 to 4 times
/// faster: fewer poor quads to repair). Not the default: the strips then run down into the
/// hoof, where the flow lines converge, and the mean angle deviation rises from 13–14° to 16°
/// at every density (and at 3000 quads the Hausdorff distance gains nothing: the ear is worst).
pub const LIMB_CAP_ROUNDNESS: f64 = 2.5;

impl Default for ContourOptions {
    fn default() -> Self {
        Self {
            a: 15.0,
            b: 85.0,
            bins: 30,
            snap: 0.05,
            min_arc_vertices: 8,
            cap_roundness: DEFAULT_CAP_ROUNDNESS,
        }
    }
}

/// Errors of contour extraction and embedding.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ContourError {
    /// The Reeb sweep failed.
    #[error("{0}")]
    Reeb(#[from] ReebError),
    /// No edge of the arc crosses the level (should not happen on a simple function).
    #[error("no contour of Reeb arc {arc} at level {level}")]
    NotFound {
        /// The arc.
        arc: u32,
        /// The level.
        level: f64,
    },
    /// Walking the level set did not close.
    #[error("contour of Reeb arc {arc} does not close")]
    Open {
        /// The arc.
        arc: u32,
    },
    /// A mesh edit failed.
    #[error("{0}")]
    Edit(#[from] EditError),
    /// The mesh has no attribute `f`.
    #[error("mesh has no vertex attribute '{0}'")]
    NoAttribute(String),
    /// A contour came out self-touching (a bug).
    #[error("contour of Reeb arc {arc} is not a simple loop")]
    NotSimple {
        /// The arc.
        arc: u32,
    },
}

/// A contour to embed: the arc it cuts, its level, and where to start walking it (an edge of
/// the original mesh crossing the level).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContourSpec {
    /// The Reeb arc.
    pub arc: u32,
    /// The level.
    pub level: f64,
    /// Endpoints of an original edge crossing the level in the arc's region.
    pub start: (VertexId, VertexId),
    /// `0` for the lower contour of the arc, `1` for the upper.
    pub which: u8,
}

/// An embedded contour.
#[derive(Clone, Debug, PartialEq)]
pub struct Contour {
    /// The Reeb arc.
    pub arc: u32,
    /// The level.
    pub level: f64,
    /// `0` lower, `1` upper contour of its arc.
    pub which: u8,
    /// The loop of mesh vertices (closing edge from last to first implied), oriented so that
    /// the higher side is on the left, seen from outside.
    pub vertices: Vec<VertexId>,
}

/// The middle of the gap between consecutive sorted values around `x` (values sorted
/// ascending), and the index of the last value below it.
fn gap_mid(sorted: &[f64], x: f64) -> (f64, usize) {
    let k = sorted.partition_point(|&v| v <= x);
    match (k, sorted.len()) {
        (0, _) => (x, 0),
        (k, n) if k >= n => (x, n - 1),
        (k, _) => (0.5 * (sorted[k - 1] + sorted[k]), k - 1),
    }
}

/// Length of the level set `c` and area below it, per bin boundary, of the arcs that end at an
/// extremum: `(length[k], area_below[k])` at level `f1 + k·d` of arc `e` (`None` for other
/// arcs). A face counts for the arc holding at least two of its vertices.
fn cap_profiles(
    mesh: &TriMesh,
    reeb: &ReebGraph,
    f: &SimpleFunction,
    bins: usize,
) -> Vec<Option<(Vec<f64>, Vec<f64>)>> {
    let is_cap = |a: &crate::topology::ReebArc| {
        a.lower != a.upper
            && (reeb.nodes[a.lower as usize].multiplicity == 0
                || reeb.nodes[a.upper as usize].multiplicity == 0)
    };
    let mut out: Vec<Option<(Vec<f64>, Vec<f64>)>> = reeb
        .arcs
        .iter()
        .map(|a| is_cap(a).then(|| (vec![0.0; bins + 1], vec![0.0; bins + 1])))
        .collect();
    if out.iter().all(Option::is_none) {
        return out;
    }
    let arc_of = |v: VertexId| match reeb.place.get(v.idx()) {
        Some(ReebPlace::Arc(a)) => Some(*a as usize),
        _ => None,
    };
    let mut area_bin: Vec<Vec<f64>> = out
        .iter()
        .map(|o| {
            if o.is_some() {
                vec![0.0; bins + 2]
            } else {
                Vec::new()
            }
        })
        .collect();
    for fi in 0..mesh.face_count() {
        let face = FaceId::new(fi);
        let vs = mesh.face_vertices(face);
        let arcs = vs.map(arc_of);
        let a = match arcs {
            [Some(x), Some(y), _] if x == y => x,
            [Some(x), _, Some(z)] if x == z => x,
            [_, Some(y), Some(z)] if y == z => y,
            _ => continue,
        };
        let Some((len, _)) = out[a].as_mut() else {
            continue;
        };
        let arc = &reeb.arcs[a];
        let f1 = reeb.nodes[arc.lower as usize].value;
        let f2 = reeb.nodes[arc.upper as usize].value;
        let d = (f2 - f1) / bins as f64;
        if !(d > 0.0) {
            continue;
        }
        let p = vs.map(|v| mesh.position(v));
        let x = vs.map(|v| f.values[v.idx()]);
        let area = mesh.face_area(face);
        let centre = (x[0] + x[1] + x[2]) / 3.0;
        let cb = (((centre - f1) / d).floor().max(0.0) as usize).min(bins + 1);
        area_bin[a][cb] += area;
        let lo = x[0].min(x[1]).min(x[2]);
        let hi = x[0].max(x[1]).max(x[2]);
        let k0 = (((lo - f1) / d).ceil().max(1.0)) as usize;
        let k1 = (((hi - f1) / d).floor().min((bins - 1) as f64)).max(0.0) as usize;
        for (k, l) in len.iter_mut().enumerate().take(k1 + 1).skip(k0) {
            let c = f1 + d * k as f64;
            // The two crossings of edges whose ends lie on both sides of `c`.
            let mut pts = [[0.0; 3]; 2];
            let mut n = 0;
            for i in 0..3 {
                let j = (i + 1) % 3;
                if (x[i] < c) != (x[j] < c) && n < 2 {
                    let t = (c - x[i]) / (x[j] - x[i]);
                    pts[n] = lerp(p[i], p[j], t);
                    n += 1;
                }
            }
            if n == 2 {
                *l += norm(sub(pts[1], pts[0]));
            }
        }
    }
    for (o, bins_area) in out.iter_mut().zip(&area_bin) {
        if let Some((_, below)) = o.as_mut() {
            // Area of faces whose centre lies below level k: bins 0..k.
            let mut acc = 0.0;
            for k in 0..below.len() {
                below[k] = acc;
                acc += bins_area.get(k).copied().unwrap_or(0.0);
            }
            let total = bins_area.iter().sum::<f64>();
            // (`below` stays the area below; the area above is `total - below`.)
            below.push(total);
        }
    }
    out
}

/// The two contour levels of every arc and the sweep positions to probe them at.
pub fn arc_levels(
    mesh: &TriMesh,
    reeb: &ReebGraph,
    f: &SimpleFunction,
    opts: &ContourOptions,
) -> Vec<[(f64, u32); 2]> {
    let sorted: Vec<f64> = f.order.iter().map(|v| f.values[v.idx()]).collect();
    let per_arc = reeb.arc_vertices(f);
    let bins = opts.bins.max(3);
    let profiles = if opts.cap_roundness.is_finite() {
        cap_profiles(mesh, reeb, f, bins)
    } else {
        vec![None; reeb.arcs.len()]
    };
    let mut out = Vec::with_capacity(reeb.arcs.len());
    for (ai, arc) in reeb.arcs.iter().enumerate() {
        let f1 = reeb.nodes[arc.lower as usize].value;
        let f2 = reeb.nodes[arc.upper as usize].value;
        let d = (f2 - f1) / bins as f64;
        let vs = &per_arc[ai];
        let bin_of = |pct: f64| -> usize {
            if vs.len() < opts.min_arc_vertices.max(1) {
                return ((pct / 100.0) * bins as f64).round() as usize;
            }
            let need = ((pct / 100.0) * vs.len() as f64).ceil() as usize;
            // vs is ascending in f: the need-th vertex's bin.
            let idx = need.clamp(1, vs.len()) - 1;
            let x = f.values[vs[idx].idx()];
            (((x - f1) / d).ceil() as usize).max(1)
        };
        let mut ia = bin_of(opts.a).clamp(1, bins - 2);
        let mut ib = bin_of(opts.b).clamp(2, bins - 1);
        if ib <= ia {
            if ia < bins - 1 {
                ib = ia + 1;
            } else {
                ia = ib - 1;
            }
        }
        // The levels as positions in bins (fractional where a cap was shortened).
        let (mut xa, mut xb) = (ia as f64, ib as f64);
        if let Some((len, below)) = &profiles[ai]
            && vs.len() >= opts.min_arc_vertices.max(1)
        {
            let total = below[bins + 1];
            let ratio = |area: f64, k: usize| {
                if len[k] > 0.0 {
                    area * std::f64::consts::TAU / (len[k] * len[k])
                } else {
                    f64::INFINITY
                }
            };
            let r = opts.cap_roundness;
            // Where the ratio, linear between bin boundaries `k` (round enough, `rk`) and its
            // neighbour `rn` (not), reaches the bound: a level that moves continuously with
            // the shape, so a pose or another triangulation does not make it jump a bin.
            let cross = |rk: f64, rn: f64| {
                if rn.is_finite() && rn > rk {
                    ((r - rk) / (rn - rk)).clamp(0.0, 1.0)
                } else {
                    0.0
                }
            };
            // A minimum's cap lies below the lower contour: when it is too long there, the
            // contour moves down to where the cap is round enough (the first bin boundary if
            // it never is).
            let below_ratio = |k: usize| ratio(below[k], k);
            if reeb.nodes[arc.lower as usize].multiplicity == 0 && below_ratio(ia) > r {
                let mut k = ia - 1;
                while k > 1 && below_ratio(k) > r {
                    k -= 1;
                }
                xa = if below_ratio(k) <= r {
                    k as f64 + cross(below_ratio(k), below_ratio(k + 1))
                } else {
                    1.0
                };
            }
            // A maximum's cap lies above the upper contour.
            let above_ratio = |k: usize| ratio(total - below[k], k);
            if reeb.nodes[arc.upper as usize].multiplicity == 0 && above_ratio(ib) > r {
                let mut k = ib + 1;
                while k < bins - 1 && above_ratio(k) > r {
                    k += 1;
                }
                xb = if above_ratio(k) <= r {
                    k as f64 - cross(above_ratio(k), above_ratio(k - 1))
                } else {
                    (bins - 1) as f64
                };
            }
        }
        let (ca, ka) = gap_mid(&sorted, f1 + d * xa);
        let (cb, kb) = gap_mid(&sorted, f1 + d * xb);
        let (ca, cb) = if ka == kb {
            // Both in one gap (an arc with no vertex between the levels): thirds of the gap.
            let lo = sorted[ka];
            let hi = sorted.get(ka + 1).copied().unwrap_or(lo + 1.0);
            (lo + (hi - lo) / 3.0, lo + 2.0 * (hi - lo) / 3.0)
        } else {
            (ca, cb)
        };
        out.push([(ca, ka as u32), (cb, kb as u32)]);
    }
    out
}

/// Finds, for every arc, its two contours on the (unrefined) mesh: levels and start edges.
pub fn contour_specs(
    mesh: &TriMesh,
    f: &SimpleFunction,
    reeb: &ReebGraph,
    opts: &ContourOptions,
) -> Result<Vec<ContourSpec>, ContourError> {
    let levels = arc_levels(mesh, reeb, f, opts);
    let mut probes: Vec<(u32, u32, usize)> = Vec::new();
    for (arc, l) in levels.iter().enumerate() {
        // Self-loop arcs of degenerate saddles carry no contour.
        if reeb.arcs[arc].lower == reeb.arcs[arc].upper {
            continue;
        }
        for (w, &(_, k)) in l.iter().enumerate() {
            probes.push((k, arc as u32, w));
        }
    }
    probes.sort_unstable();
    let q: Vec<(u32, u32)> = probes.iter().map(|p| (p.0, p.1)).collect();
    let found = ReebGraph::probe(mesh, f, &q)?;
    let mut specs = Vec::with_capacity(probes.len());
    for (p, h) in probes.iter().zip(found) {
        let level = levels[p.1 as usize][p.2].0;
        let h = h.ok_or(ContourError::NotFound { arc: p.1, level })?;
        specs.push(ContourSpec {
            arc: p.1,
            level,
            start: (mesh.from(h), mesh.to(h)),
            which: p.2 as u8,
        });
    }
    specs.sort_by_key(|s| (s.arc, s.which));
    Ok(specs)
}

/// Where each vertex created by contour embedding lies: on which original edge.
#[derive(Default)]
struct Chains {
    /// Sorted original edge → vertices inserted on it.
    on: HashMap<(u32, u32), Vec<VertexId>>,
    /// New vertex → its original edge.
    edge_of: HashMap<u32, (u32, u32)>,
}

impl Chains {
    fn key(a: VertexId, b: VertexId) -> (u32, u32) {
        (a.0.min(b.0), a.0.max(b.0))
    }

    /// The original edge a current edge `(a, b)` lies on, if any.
    fn original_edge(&self, n0: usize, a: VertexId, b: VertexId) -> Option<(u32, u32)> {
        let ea = if a.idx() < n0 {
            None
        } else {
            Some(*self.edge_of.get(&a.0)?)
        };
        let eb = if b.idx() < n0 {
            None
        } else {
            Some(*self.edge_of.get(&b.0)?)
        };
        match (ea, eb) {
            (None, None) => Some(Self::key(a, b)),
            (Some(e), None) if e.0 == b.0 || e.1 == b.0 => Some(e),
            (None, Some(e)) if e.0 == a.0 || e.1 == a.0 => Some(e),
            (Some(e), Some(g)) if e == g => Some(e),
            _ => None,
        }
    }
}

/// Embeds the contours one after the other. `f_attr` names the per-vertex function
/// attribute; contours keep off the critical points of its simple function (made here; see
/// [`embed_contours_avoiding`] when they are known).
pub fn embed_contours(
    mesh: &mut TriMesh,
    f_attr: &str,
    specs: &[ContourSpec],
    opts: &ContourOptions,
) -> Result<Vec<Contour>, ContourError> {
    let f0 = mesh
        .attribute(f_attr)
        .ok_or_else(|| ContourError::NoAttribute(f_attr.into()))?;
    let simple = SimpleFunction::new(f0);
    let critical: HashSet<u32> = mesh
        .vertices()
        .filter(|&v| classify(mesh, &simple, v).0 != CriticalKind::Regular)
        .map(|v| v.0)
        .collect();
    embed_contours_avoiding(mesh, f_attr, specs, opts, &critical)
}

/// [`embed_contours`] with the critical points of the attribute's simple function given
/// (`critical`: their vertex ids), e.g. when the attribute is a [`SimpleFunction`]'s values
/// and its critical points were found with it.
pub fn embed_contours_avoiding(
    mesh: &mut TriMesh,
    f_attr: &str,
    specs: &[ContourSpec],
    opts: &ContourOptions,
    critical: &HashSet<u32>,
) -> Result<Vec<Contour>, ContourError> {
    let n0 = mesh.vertex_count();
    let mut levels: Vec<f64> = specs.iter().map(|s| s.level).collect();
    levels.sort_by(f64::total_cmp);
    let mut on_contour: HashSet<u32> = HashSet::default();
    let mut chains = Chains::default();
    let mut out = Vec::with_capacity(specs.len());
    for spec in specs {
        let c = spec.level;
        let fv = mesh
            .attribute(f_attr)
            .ok_or_else(|| ContourError::NoAttribute(f_attr.into()))?
            .to_vec();
        // Locate the start on the current mesh: the sub-edge of the original edge bracketing c.
        let (u, w) = spec.start;
        let key = Chains::key(u, w);
        let mut chain: Vec<VertexId> = vec![u, w];
        if let Some(extra) = chains.on.get(&key) {
            chain.extend(extra.iter().copied());
        }
        chain.sort_by(|a, b| fv[a.idx()].total_cmp(&fv[b.idx()]));
        let start = chain
            .windows(2)
            .find(|p| fv[p[0].idx()] < c && c < fv[p[1].idx()])
            .and_then(|p| mesh.find_halfedge(p[0], p[1]))
            .ok_or(ContourError::NotFound {
                arc: spec.arc,
                level: c,
            })?;
        // Walk the level set: crossings as (below, above) endpoint pairs, in loop order.
        let below = |v: VertexId| fv[v.idx()] < c;
        let mut crossings: Vec<(VertexId, VertexId)> = Vec::new();
        let mut g = start;
        let limit = mesh.halfedge_count();
        let mut closed = false;
        for _ in 0..limit {
            let (a, b) = (mesh.from(g), mesh.to(g));
            crossings.push(if below(a) { (a, b) } else { (b, a) });
            let n = mesh.next(g);
            let g2 = if below(mesh.from(n)) != below(mesh.to(n)) {
                n
            } else {
                mesh.prev(g)
            };
            let t2 = mesh.twin(g2);
            if t2 == start || g2 == start || mesh.twin(start) == g2 {
                closed = true;
                break;
            }
            g = t2;
            if g == start {
                closed = true;
                break;
            }
        }
        if !closed {
            return Err(ContourError::Open { arc: spec.arc });
        }
        // Snapping decisions.
        let blocked_between = |x: f64| {
            let (lo, hi) = if x < c { (x, c) } else { (c, x) };
            let i = levels.partition_point(|&l| l < lo);
            levels[i..]
                .iter()
                .take_while(|&&l| l <= hi)
                .any(|&l| l != c)
        };
        let can_snap = |v: VertexId, on: &HashSet<u32>| {
            !critical.contains(&v.0) && !on.contains(&v.0) && !blocked_between(fv[v.idx()])
        };
        #[derive(Clone, Copy, PartialEq)]
        enum P {
            V(VertexId),
            E(VertexId, VertexId, f64),
        }
        let plan = |snap: f64| -> Vec<P> {
            let mut pts: Vec<P> = Vec::with_capacity(crossings.len());
            for &(a, b) in &crossings {
                let t = (c - fv[a.idx()]) / (fv[b.idx()] - fv[a.idx()]);
                let p = if t < snap && can_snap(a, &on_contour) {
                    P::V(a)
                } else if t > 1.0 - snap && can_snap(b, &on_contour) {
                    P::V(b)
                } else {
                    P::E(a, b, t)
                };
                if pts.last() != Some(&p) {
                    pts.push(p);
                }
            }
            while pts.len() > 1 && pts.first() == pts.last() {
                pts.pop();
            }
            pts
        };
        let mut pts = plan(opts.snap);
        let simple_loop = |pts: &[P]| {
            let mut seen = HashSet::default();
            pts.iter().all(|p| match p {
                P::V(v) => seen.insert(v.0),
                P::E(..) => true,
            }) && pts.len() >= 3
        };
        if !simple_loop(&pts) {
            pts = plan(0.0);
        }
        // Insert.
        let mut loop_vs: Vec<VertexId> = Vec::with_capacity(pts.len());
        for p in &pts {
            let v = match *p {
                P::V(v) => v,
                P::E(a, b, _) => {
                    let h = mesh.find_halfedge(a, b).ok_or(ContourError::NotFound {
                        arc: spec.arc,
                        level: c,
                    })?;
                    let fa = mesh.attribute(f_attr).map(|x| x[a.idx()]).unwrap_or(0.0);
                    let fb = mesh.attribute(f_attr).map(|x| x[b.idx()]).unwrap_or(1.0);
                    let t = ((c - fa) / (fb - fa)).clamp(1e-12, 1.0 - 1e-12);
                    let orig = chains.original_edge(n0, a, b);
                    let m = mesh.split_edge(h, t)?;
                    // Exactly on the level (interpolation is off by an ulp or two), so that no
                    // monotone path can zig-zag from one contour vertex to the next.
                    if let Some(fa) = mesh.attribute_mut(f_attr) {
                        fa[m.idx()] = c;
                    }
                    if let Some(e) = orig {
                        chains.on.entry(e).or_default().push(m);
                        chains.edge_of.insert(m.0, e);
                    }
                    m
                }
            };
            loop_vs.push(v);
        }
        for &v in &loop_vs {
            on_contour.insert(v.0);
        }
        // Every consecutive pair must now be an edge.
        for i in 0..loop_vs.len() {
            let (a, b) = (loop_vs[i], loop_vs[(i + 1) % loop_vs.len()]);
            if mesh.find_halfedge(a, b).is_none() {
                return Err(ContourError::NotSimple { arc: spec.arc });
            }
        }
        // Orient: the face left of the first edge must be on the higher side.
        let h = mesh.find_halfedge(loop_vs[0], loop_vs[1]);
        if let Some(h) = h {
            let fnow = mesh.attribute(f_attr).unwrap_or(&[]);
            let opp = mesh.opposite_vertex(h);
            if fnow.get(opp.idx()).is_some_and(|&x| x < c) {
                loop_vs.reverse();
            }
        }
        out.push(Contour {
            arc: spec.arc,
            level: c,
            which: spec.which,
            vertices: loop_vs,
        });
    }
    Ok(out)
}
