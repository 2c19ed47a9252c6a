//! One step of Catmull–Clark refinement of a chartification (paper §4.4): the fallback for
//! caps with an odd number of corners.
//!
//! The paper: "In case \[odd\] caps arise, a valid chartification can always be produced by
//! refining the chartification with a step of Catmull-Clark subdivision (i.e. halving all the
//! chart sides and adding one new vertex per chart)." [`refine`] does this on the layout
//! curves before chart extraction, with the caps still unsplit:
//!
//! 1. **Sides**: the curves are cut at their corners (vertices where three or more curve edges
//!    meet) into sides; every side gets a midpoint near half its arc length (an interior
//!    vertex of the side within [`MIDPOINT_SNAP`] of an edge from that point, or else the
//!    middle of the longest edge within [`MIDPOINT_WINDOW`] of the side's length from it,
//!    split; see `midpoint`), so no sliver is made.
//! 2. **Charts**: every chart with `k` sides (quads and octagons; caps, any `k ≥ 3`) now has
//!    `2k` boundary marks alternating old corner, midpoint. It is mapped to the unit disk
//!    (the Tutte map of [`DiskMap::new`], boundary by arc length; on a retry,
//!    [`DiskMap::centred`]: the marks evenly spread on the circle, then Möbius maps of the
//!    boundary move the centre to the origin) and cut by straight chords from its centre to
//!    the `k` midpoints. A cap's centre is its extremum; any other chart gets a new vertex
//!    where its arc-length Tutte map has the origin (the barycentre of the triangle there, a
//!    face split). The arc-length map comes first: with it the worst scaled Jacobian of the
//!    quad meshes was higher (cactus 0.11 instead of −0.002, torus 0.06 instead of −0.01) and
//!    horse needed no retry. Chords from one point of a convex map to distinct boundary points cannot
//!    cross; each snaps only inside its own cone of directions (as cap spokes do), so the
//!    snapped ones cannot either.
//!
//! Every chart so becomes `k` quads (a quad 4, an octagon 8, a cap with `k` sides `k`), each
//! with corners old corner, midpoint, centre, midpoint: the layout's corners are the old ones
//! plus the midpoints (degree 4) and the centres (degree `k`), all found again by chart
//! extraction as vertices where three or more curve edges meet, and there is no T-junction.

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

use crate::mesh::trimesh::{norm, sub};
use crate::mesh::{FaceId, TriMesh, VertexId};
use crate::trace::embed::{EmbedOptions, embed_polyline};

use super::curves::{CurveKind, Curves, key};
use super::disk::{DiskMap, chord_cones};
use super::layout::{LayoutError, MIN_AREA};
use super::regions::Regions;

/// What the chartification does with caps whose number of corners stays odd (a cap can only
/// be split into quads around its extremum with an even number of corners).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum OddCaps {
    /// Pair odd caps by extra flow paths between them; where that fails, or the caps then
    /// cannot be split into quads (or the charts after the cap splits fail), refine the layout
    /// once by Catmull–Clark subdivision instead (the default).
    #[default]
    Pair,
    /// Always refine the layout once by Catmull–Clark subdivision (no pairing): every chart
    /// becomes quads.
    Subdivide,
}

impl std::str::FromStr for OddCaps {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "pair" => Ok(Self::Pair),
            "subdivide" => Ok(Self::Subdivide),
            _ => Err(format!(
                "unknown odd-cap rule '{s}' (expected pair or subdivide)"
            )),
        }
    }
}

impl std::fmt::Display for OddCaps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Pair => "pair",
            Self::Subdivide => "subdivide",
        })
    }
}

/// The chartification a Catmull–Clark refinement started from (recorded in the layout, and in
/// `layout.json` as `unrefined`): the refined layout has `4 · quads + 8 · octagons + Σ
/// cap_sides` charts, all quads.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Subdivision {
    /// Quad charts before the refinement.
    pub quads: usize,
    /// Octagon charts (one per saddle) before the refinement.
    pub octagons: usize,
    /// Number of sides of every (unsplit) cap, in the order of the extrema given to
    /// [`refine`].
    pub cap_sides: Vec<usize>,
}

impl Subdivision {
    /// Number of charts after the refinement.
    pub fn refined_charts(&self) -> usize {
        4 * self.quads + 8 * self.octagons + self.cap_sides.iter().sum::<usize>()
    }
}

/// The ways a chart's split is tried, in turn: whether its map has the boundary marks evenly
/// spread and the centre moved to the origin (else the plain map, boundary by arc length;
/// tried first),
/// and how close (fraction of an edge) a chord's crossing must come to a vertex inside the
/// chord's cone to go through it instead.
const ATTEMPTS: [(bool, f64); 4] = [
    (false, super::disk::CHORD_SNAP),
    (false, 0.2),
    (true, super::disk::CHORD_SNAP),
    (true, 0.2),
];

/// A side's midpoint may be an existing interior vertex of the side within this fraction of an
/// edge from half the side's arc length; a split edge is split at least this fraction of it
/// from either end (see `midpoint`).
pub const MIDPOINT_SNAP: f64 = 0.25;

/// A side's midpoint lies within this fraction of the side's length from half its arc length.
pub const MIDPOINT_WINDOW: f64 = 0.1;

fn fail(s: impl Into<String>) -> LayoutError {
    LayoutError::Failed(s.into())
}

/// Refines the layout given by `curves` on `mesh` once by Catmull–Clark subdivision (see the
/// module documentation). `extrema` are the cap centres, one per cap (caps must be unsplit);
/// every cap must have at least 3 corners, every other chart 4 or 8. Afterwards every region
/// of `curves` is a quad. Returns the counts of the layout it started from.
pub fn refine(
    mesh: &mut TriMesh,
    curves: &mut Curves,
    extrema: &[VertexId],
) -> Result<Subdivision, LayoutError> {
    let (corners, sides) = sides(curves)?;
    let mut midpoints: HashSet<u32> = HashSet::with_capacity(sides.len());
    for side in &sides {
        let m = midpoint(mesh, curves, side)?;
        midpoints.insert(m.0);
    }
    let regions = Regions::compute(mesh, curves);
    let mut cap_of_region: HashMap<u32, usize> = HashMap::new();
    for (i, &e) in extrema.iter().enumerate() {
        let h = mesh.vertex_halfedge(e);
        if !h.is_valid() {
            return Err(fail(format!("extremum {e} has no faces")));
        }
        let r = regions.of_face[mesh.face(h).idx()];
        if let Some(j) = cap_of_region.insert(r, i) {
            return Err(fail(format!(
                "the extrema at vertices {} and {e} lie in one chart",
                extrema[j]
            )));
        }
    }
    let mut out = Subdivision {
        quads: 0,
        octagons: 0,
        cap_sides: vec![0; extrema.len()],
    };
    let mut plans = Vec::with_capacity(regions.len());
    for r in 0..regions.len() as u32 {
        let loops = regions
            .boundary_loops(mesh, r)
            .ok_or_else(|| fail(format!("subdivision: chart {r} has a pinched boundary")))?;
        let [boundary] = &loops[..] else {
            return Err(fail(format!(
                "subdivision: chart {r} has {} boundary loops (not a disk)",
                loops.len()
            )));
        };
        let mut marks: Vec<VertexId> = boundary
            .iter()
            .copied()
            .filter(|v| corners.contains(&v.0) || midpoints.contains(&v.0))
            .collect();
        let first = marks
            .iter()
            .position(|v| corners.contains(&v.0))
            .ok_or_else(|| fail(format!("subdivision: chart {r} has no corner")))?;
        marks.rotate_left(first);
        let k = marks.len() / 2;
        let alternating = marks.len().is_multiple_of(2)
            && marks.iter().enumerate().all(|(i, v)| {
                (i % 2 == 0 && corners.contains(&v.0)) || (i % 2 == 1 && midpoints.contains(&v.0))
            });
        if !alternating || k < 3 {
            return Err(fail(format!(
                "subdivision: chart {r} has {} corners and side midpoints, not alternating \
                 around at least 3 sides",
                marks.len()
            )));
        }
        let cap = cap_of_region.get(&r).copied();
        match (cap, k) {
            (Some(i), _) => out.cap_sides[i] = k,
            (None, 4) => out.quads += 1,
            (None, 8) => out.octagons += 1,
            (None, _) => {
                return Err(fail(format!(
                    "subdivision: chart {r} is no cap and has {k} sides (needs 4 or 8)"
                )));
            }
        }
        plans.push((r, cap.map(|i| extrema[i]), marks));
    }
    if let Some(i) = out.cap_sides.iter().position(|&k| k == 0) {
        return Err(fail(format!(
            "subdivision: the cap of vertex {} is no chart",
            extrema[i]
        )));
    }
    // Every split below stays inside its chart (chords never split a chart's boundary), so
    // the regions' faces, and the faces each split adds, stay the charts' faces. A chart whose
    // split fails or makes a triangle below the layout's area limit is split again in another
    // way ([`ATTEMPTS`]): from the state before the first chart, replaying the others' choices
    // (splits are deterministic), so no chart needs a snapshot of its own.
    let diag2 = {
        let (lo, hi) = mesh.bounding_box();
        (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>()
    };
    let start = (mesh.clone(), curves.clone());
    let mut attempt = vec![0usize; plans.len()];
    'retry: loop {
        for (j, (r, apex, marks)) in plans.iter().enumerate() {
            let mut faces = regions.faces[*r as usize].clone();
            faces.sort_unstable_by_key(|f| f.0);
            let known = mesh.face_count();
            // Triangles of the chart below the limit already (made by earlier curves) are not
            // this split's to fix: chart extraction reports them.
            let sliver = |mesh: &TriMesh, f: FaceId| !(mesh.face_area(f) > MIN_AREA * diag2);
            let before: HashSet<u32> = faces
                .iter()
                .filter(|&&f| sliver(mesh, f))
                .map(|f| f.0)
                .collect();
            let result = split_chart(mesh, curves, faces.clone(), *apex, marks, *r, attempt[j])
                .and_then(|()| {
                    let new = (known..mesh.face_count()).map(FaceId::new);
                    match faces
                        .into_iter()
                        .chain(new)
                        .find(|&f| sliver(mesh, f) && !before.contains(&f.0))
                    {
                        Some(f) => Err(fail(format!(
                            "subdivision of chart {r}: a near-degenerate triangle ({f}, area \
                             {:.3e} of the squared bounding-box diagonal)",
                            mesh.face_area(f) / diag2
                        ))),
                        None => Ok(()),
                    }
                });
            if let Err(e) = result {
                if std::env::var_os("TOPCHART_DEBUG").is_some() {
                    eprintln!("attempt {} failed: {e}", attempt[j]);
                }
                attempt[j] += 1;
                if attempt[j] >= ATTEMPTS.len() {
                    return Err(e);
                }
                (*mesh, *curves) = start.clone();
                continue 'retry;
            }
        }
        break;
    }
    Ok(out)
}

/// The layout's corners (vertices where three or more curve edges meet) and its sides: the
/// curves cut at the corners, each as a vertex chain from corner to corner (both ends
/// included; the ends are one vertex for a side that is a loop through one corner).
fn sides(curves: &Curves) -> Result<(HashSet<u32>, Vec<Vec<VertexId>>), LayoutError> {
    let mut adj: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    let mut edges: Vec<(u32, u32)> = curves.edges.keys().copied().collect();
    edges.sort_unstable();
    for &(a, b) in &edges {
        adj.entry(a).or_default().push(b);
        adj.entry(b).or_default().push(a);
    }
    let corners: BTreeSet<u32> = adj
        .iter()
        .filter(|(_, n)| n.len() >= 3)
        .map(|(&v, _)| v)
        .collect();
    let mut used: HashSet<(u32, u32)> = HashSet::with_capacity(edges.len());
    let mut out = Vec::new();
    for &s in &corners {
        for &w0 in &adj[&s] {
            if !used.insert(key(VertexId(s), VertexId(w0))) {
                continue;
            }
            let mut chain = vec![VertexId(s)];
            let (mut prev, mut cur) = (s, w0);
            loop {
                chain.push(VertexId(cur));
                if corners.contains(&cur) {
                    break;
                }
                let next = match adj.get(&cur).map(Vec::as_slice) {
                    Some(&[x, y]) => {
                        if x == prev {
                            y
                        } else {
                            x
                        }
                    }
                    _ => {
                        return Err(fail(format!(
                            "subdivision: a layout curve ends at vertex {cur}, inside a chart"
                        )));
                    }
                };
                if !used.insert(key(VertexId(cur), VertexId(next))) {
                    return Err(fail(format!(
                        "subdivision: the side from corner {s} runs back on itself at {cur}"
                    )));
                }
                (prev, cur) = (cur, next);
            }
            out.push(chain);
        }
    }
    if let Some(&(a, b)) = edges.iter().find(|&&(a, b)| !used.contains(&(a, b))) {
        return Err(fail(format!(
            "subdivision: the layout curve through edge {a}–{b} meets no corner"
        )));
    }
    Ok((corners.into_iter().collect(), out))
}

/// The midpoint of a side, splitting an edge of it when needed (the curves follow the split).
///
/// Near half the side's arc length (within [`MIDPOINT_WINDOW`] of the side's length either
/// way) the longest edge is split at the point closest to the middle (at least
/// [`MIDPOINT_SNAP`] of it from either end), unless an interior vertex of the side lies
/// within `MIDPOINT_SNAP` of an edge from the middle and both of its side edges are at least
/// half that long: a chord to a midpoint between much shorter edges passes close to their
/// other ends, which it may not snap onto, and makes slivers.
fn midpoint(
    mesh: &mut TriMesh,
    curves: &mut Curves,
    chain: &[VertexId],
) -> Result<VertexId, LayoutError> {
    let n = chain.len();
    if n < 2 {
        return Err(fail("subdivision: a side without edges"));
    }
    let mut s = vec![0.0; n];
    for i in 1..n {
        s[i] = s[i - 1] + norm(sub(mesh.position(chain[i]), mesh.position(chain[i - 1])));
    }
    let total = s[n - 1];
    let half = 0.5 * total;
    let (lo, hi) = (
        half - MIDPOINT_WINDOW * total,
        half + MIDPOINT_WINDOW * total,
    );
    // Edges i (chain[i]–chain[i+1]) meeting the window; the longest.
    let window: Vec<usize> = (0..n - 1)
        .filter(|&i| s[i + 1] >= lo && s[i] <= hi)
        .collect();
    let longest = window
        .iter()
        .copied()
        .max_by(|&i, &j| {
            (s[i + 1] - s[i])
                .total_cmp(&(s[j + 1] - s[j]))
                .then(j.cmp(&i))
        })
        .unwrap_or(0);
    let max_len = s[longest + 1] - s[longest];
    // An interior vertex at the middle, between edges that are not short.
    let i = s
        .partition_point(|&x| x <= half)
        .saturating_sub(1)
        .min(n - 2);
    let el = s[i + 1] - s[i];
    let u = if el > 0.0 { (half - s[i]) / el } else { 0.5 };
    let roomy =
        |k: usize| k > 0 && k + 1 < n && (s[k] - s[k - 1]).min(s[k + 1] - s[k]) >= 0.5 * max_len;
    if u < MIDPOINT_SNAP && roomy(i) {
        return Ok(chain[i]);
    }
    if u > 1.0 - MIDPOINT_SNAP && roomy(i + 1) {
        return Ok(chain[i + 1]);
    }
    let el = s[longest + 1] - s[longest];
    let u = if el > 0.0 {
        (half - s[longest]) / el
    } else {
        0.5
    };
    let (a, b) = (chain[longest], chain[longest + 1]);
    let h = mesh
        .find_halfedge(a, b)
        .ok_or_else(|| fail(format!("subdivision: side edge {a}–{b} is not in the mesh")))?;
    let m = mesh
        .split_edge(h, u.clamp(MIDPOINT_SNAP, 1.0 - MIDPOINT_SNAP))
        .map_err(|e| fail(format!("subdivision: splitting side edge {a}–{b}: {e}")))?;
    curves.sync(mesh);
    Ok(m)
}

/// The face of a map holding `q` most deeply (largest smallest barycentric coordinate).
fn face_at(mesh: &TriMesh, map: &DiskMap, faces: &[FaceId], q: [f64; 2]) -> Option<FaceId> {
    let area = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let mut best: Option<(f64, FaceId)> = None;
    for &f in faces {
        let vs = mesh.face_vertices(f);
        let (Some(a), Some(b), Some(c)) = (map.uv_of(vs[0]), map.uv_of(vs[1]), map.uv_of(vs[2]))
        else {
            continue;
        };
        let t = area(a, b, c);
        if t == 0.0 || !t.is_finite() {
            continue;
        }
        let w = (area(q, b, c) / t)
            .min(area(a, q, c) / t)
            .min(area(a, b, q) / t);
        if best.is_none_or(|x| w > x.0) {
            best = Some((w, f));
        }
    }
    best.map(|x| x.1)
}

/// Splits chart `r` (its `faces`, sorted) by chords from its centre — `apex`, or a new vertex
/// where its arc-length Tutte map has the origin — to every other of its boundary `marks`
/// (the side midpoints), in one map of the chart chosen by `attempt` (see [`ATTEMPTS`]).
fn split_chart(
    mesh: &mut TriMesh,
    curves: &mut Curves,
    mut faces: Vec<FaceId>,
    apex: Option<VertexId>,
    marks: &[VertexId],
    r: u32,
    attempt: usize,
) -> Result<(), LayoutError> {
    let at = |e: LayoutError| fail(format!("subdivision of chart {r}: {e}"));
    let (centred, snap) = ATTEMPTS[attempt.min(ATTEMPTS.len() - 1)];
    let targets: Vec<VertexId> = marks.iter().skip(1).step_by(2).copied().collect();
    let apex = match apex {
        Some(v) => v,
        None => {
            let map = DiskMap::new(mesh, &faces).map_err(at)?;
            let f = face_at(mesh, &map, &faces, [0.0, 0.0])
                .ok_or_else(|| fail(format!("subdivision of chart {r}: no face in its map")))?;
            let known = mesh.face_count();
            let third = 1.0 / 3.0;
            let c = mesh
                .split_face(f, [third, third, 1.0 - 2.0 * third])
                .map_err(|e| fail(format!("subdivision of chart {r}: centre: {e}")))?;
            faces.extend((known..mesh.face_count()).map(FaceId::new));
            c
        }
    };
    let mut map = if centred {
        DiskMap::centred(mesh, &faces, apex, marks).map_err(at)?
    } else {
        DiskMap::new(mesh, &faces).map_err(at)?
    };
    let mut uv = map.global_uv();
    let centre = map
        .uv_of(apex)
        .ok_or_else(|| fail(format!("subdivision of chart {r}: centre {apex} lost")))?;
    let ends = targets
        .iter()
        .map(|&t| map.uv_of(t))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| fail(format!("subdivision of chart {r}: a side midpoint is lost")))?;
    let cones = chord_cones(centre, &ends);
    map.block_curves(&curves.vertices);
    let exact = EmbedOptions { snap: 0.0 };
    for (&t, &cone) in targets.iter().zip(&cones) {
        map.set_cone(Some(cone));
        let line = map
            .chord_snapped(mesh, apex, t, snap)
            .or_else(|_| map.chord_snapped(mesh, apex, t, 0.0))
            .map_err(|e| fail(format!("subdivision of chart {r}: chord {apex}–{t}: {e}")))?;
        let (mark, known) = (mesh.edge_split_log().len(), mesh.face_count());
        let chain = embed_polyline(mesh, &line, &exact)?;
        DiskMap::extend_uv(mesh, &mesh.edge_split_log()[mark..], &mut uv);
        faces.extend((known..mesh.face_count()).map(FaceId::new));
        curves.sync(mesh);
        // Interior vertices of the chord must be new and must not have split a curve
        // (syncing only adds vertices, so the synced set holds the one split).
        if let Some(&v) = chain[1..chain.len().saturating_sub(1)]
            .iter()
            .find(|v| curves.vertices.contains(&v.0))
        {
            return Err(fail(format!(
                "subdivision of chart {r}: chord {apex}–{t} touches another curve at {v}"
            )));
        }
        if map
            .follow_splits(mesh, &mesh.edge_split_log()[mark..], &uv)
            .is_err()
        {
            map = DiskMap::with_uv(mesh, &faces, &uv).map_err(at)?;
            map.block_curves(&curves.vertices);
        }
        map.block(chain.iter().copied());
        curves.add(chain, false, CurveKind::Spoke);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_caps_parses_and_prints() {
        for m in [OddCaps::Pair, OddCaps::Subdivide] {
            assert_eq!(m.to_string().parse::<OddCaps>(), Ok(m));
        }
        assert!("even".parse::<OddCaps>().is_err());
        assert_eq!(OddCaps::default(), OddCaps::Pair);
    }

    #[test]
    fn refined_chart_count() {
        let s = Subdivision {
            quads: 3,
            octagons: 1,
            cap_sides: vec![3, 5],
        };
        assert_eq!(s.refined_charts(), 12 + 8 + 8);
    }

    /// The closed edge loop bounding the faces whose centroid lies below height `z`, in order.
    fn level_loop(m: &TriMesh, z: f64) -> Vec<VertexId> {
        let below: HashSet<u32> = m
            .face_ids()
            .filter(|&f| {
                m.face_vertices(f)
                    .iter()
                    .map(|&v| m.position(v)[2])
                    .sum::<f64>()
                    < 3.0 * z
            })
            .map(|f| f.0)
            .collect();
        let mut next: HashMap<u32, VertexId> = HashMap::new();
        for &f in &below {
            for h in m.face_halfedges(FaceId(f)) {
                if !below.contains(&m.face(m.twin(h)).0) {
                    next.insert(m.from(h).0, m.to(h));
                }
            }
        }
        let start = VertexId(*next.keys().min().unwrap());
        let mut out = vec![start];
        let mut v = next[&start.0];
        while v != start {
            out.push(v);
            v = next[&v.0];
        }
        out
    }

    /// A shortest edge path from `a` to `b` through no curve vertex but its ends.
    fn graph_path(m: &TriMesh, a: VertexId, b: VertexId, curves: &Curves) -> Vec<VertexId> {
        let mut prev: HashMap<u32, u32> = HashMap::from([(a.0, a.0)]);
        let mut queue = std::collections::VecDeque::from([a]);
        while let Some(v) = queue.pop_front() {
            if v == b {
                break;
            }
            for w in m.neighbors(v) {
                if (w == b || !curves.vertices.contains(&w.0)) && !prev.contains_key(&w.0) {
                    prev.insert(w.0, v.0);
                    queue.push_back(w);
                }
            }
        }
        let mut out = vec![b];
        let mut v = b.0;
        while v != a.0 {
            v = prev[&v];
            out.push(VertexId(v));
        }
        out.reverse();
        out
    }

    fn angle(m: &TriMesh, v: VertexId) -> f64 {
        let p = m.position(v);
        p[1].atan2(p[0])
    }

    /// A sphere's layout by hand: two cap contours at `z = ±0.5` and four meridian pieces
    /// between them (two caps with 4 sides, 4 quads). The refinement makes 4 · 4 + 4 + 4 = 24
    /// quads, every region with exactly 4 corners.
    #[test]
    fn refining_a_sphere_layout_gives_24_quads() {
        let (mut mesh, _) = TriMesh::from_soup(&crate::mesh::shapes::icosphere(3)).unwrap();
        let mut curves = Curves::new(&mesh);
        let lower = level_loop(&mesh, -0.5);
        let upper = level_loop(&mesh, 0.5);
        curves.add(lower.clone(), true, CurveKind::Contour(0));
        curves.add(upper.clone(), true, CurveKind::Contour(1));
        let n = lower.len();
        for q in 0..4 {
            let a = lower[q * n / 4];
            let b = *upper
                .iter()
                .min_by(|&&x, &&y| {
                    let d = |v| (angle(&mesh, v) - angle(&mesh, a)).sin().abs();
                    d(x).total_cmp(&d(y))
                        .then(mesh.position(x)[0].total_cmp(&mesh.position(y)[0]))
                })
                .unwrap();
            let path = graph_path(&mesh, a, b, &curves);
            curves.add(path, false, CurveKind::Flow);
        }
        let top = mesh
            .vertices()
            .max_by(|&a, &b| mesh.position(a)[2].total_cmp(&mesh.position(b)[2]))
            .unwrap();
        let bottom = mesh
            .vertices()
            .min_by(|&a, &b| mesh.position(a)[2].total_cmp(&mesh.position(b)[2]))
            .unwrap();
        let before = Regions::compute(&mesh, &curves).len();
        assert_eq!(before, 6);
        let s = refine(&mut mesh, &mut curves, &[bottom, top]).unwrap();
        assert_eq!(
            s,
            Subdivision {
                quads: 4,
                octagons: 0,
                cap_sides: vec![4, 4]
            }
        );
        mesh.validate().unwrap();
        let regions = Regions::compute(&mesh, &curves);
        assert_eq!(regions.len(), s.refined_charts());
        let mut degree: HashMap<u32, usize> = HashMap::new();
        for &(a, b) in curves.edges.keys() {
            *degree.entry(a).or_default() += 1;
            *degree.entry(b).or_default() += 1;
        }
        for r in 0..regions.len() as u32 {
            let loops = regions.boundary_loops(&mesh, r).unwrap();
            assert_eq!(loops.len(), 1);
            let corners = loops[0]
                .iter()
                .filter(|v| degree.get(&v.0).copied().unwrap_or(0) >= 3)
                .count();
            assert_eq!(corners, 4, "region {r}");
        }
        // The poles are the caps' centres, with one chord to each of their 4 midpoints.
        assert_eq!(degree[&top.0], 4);
        assert_eq!(degree[&bottom.0], 4);
    }

    /// A curve loop that meets no other curve has no corner to cut it into sides.
    #[test]
    fn a_loop_without_corners_is_an_error() {
        let (mut mesh, _) = TriMesh::from_soup(&crate::mesh::shapes::icosphere(2)).unwrap();
        let mut curves = Curves::new(&mesh);
        curves.add(level_loop(&mesh, 0.0), true, CurveKind::Contour(0));
        let e = refine(&mut mesh, &mut curves, &[]).unwrap_err();
        assert!(e.to_string().contains("meets no corner"), "{e}");
    }
}
