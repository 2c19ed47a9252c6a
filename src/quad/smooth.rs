//! Tangential relaxation of the quad mesh, reprojected onto the input surface.
//!
//! Every step visits the vertices in order (Gauss–Seidel) and moves each one towards the mean
//! of its neighbours, keeping only the component tangent to the surface there, then snaps it
//! to the closest point of the surface. Layout corners never move; side points may leave their
//! layout curve (that is what straightens the nearly flat corners a layout has, e.g. where a
//! flow path meets a cap contour), but stay on the surface. A move is rejected when it would
//! lower the smallest scaled Jacobian of the quads around the vertex below both its current
//! value and [`GOOD_JACOBIAN`], so smoothing never inverts or degrades the worst element it touches.

use rayon::prelude::*;

use crate::mesh::bvh::{Bvh, NearSet};
use crate::mesh::descend::closest_by_descent;
use crate::mesh::trimesh::{add, cross, dot, norm, scale, sub};
use crate::mesh::union_find::UnionFind;
use crate::mesh::{FaceId, TriMesh};

use super::extract::{QuadMesh, VertexKind};

/// Moves may lower the local smallest scaled Jacobian as long as it stays above this.
pub const GOOD_JACOBIAN: f64 = 0.3;

/// Smallest scaled Jacobian of quad `q` (corners against its Newell normal).
pub fn quad_min_scaled_jacobian(p: &[[f64; 3]; 4]) -> f64 {
    let mut nrm = [0.0; 3];
    for i in 0..4 {
        nrm = add(nrm, cross(p[i], p[(i + 1) % 4]));
    }
    let nl = norm(nrm);
    if !(nl > 0.0) {
        return -1.0;
    }
    let nrm = scale(nrm, 1.0 / nl);
    let mut m = f64::INFINITY;
    for i in 0..4 {
        let e1 = sub(p[(i + 1) % 4], p[i]);
        let e2 = sub(p[(i + 3) % 4], p[i]);
        let (l1, l2) = (norm(e1), norm(e2));
        if !(l1 > 0.0 && l2 > 0.0) {
            return -1.0;
        }
        m = m.min(dot(cross(e1, e2), nrm) / (l1 * l2));
    }
    m
}

/// Smallest scaled Jacobian of a quad's corners measured against the normal `n`.
pub fn scaled_jacobian_against(p: &[[f64; 3]; 4], n: [f64; 3]) -> f64 {
    let mut m = f64::INFINITY;
    for i in 0..4 {
        match corner_jacobian_against(p, i, n) {
            Some(j) => m = m.min(j),
            None => return -1.0,
        }
    }
    m
}

/// The scaled Jacobian of corner `i` of a quad against the normal `n` (`None` when an edge
/// at the corner has zero length).
fn corner_jacobian_against(p: &[[f64; 3]; 4], i: usize, n: [f64; 3]) -> Option<f64> {
    let e1 = sub(p[(i + 1) % 4], p[i]);
    let e2 = sub(p[(i + 3) % 4], p[i]);
    let (l1, l2) = (norm(e1), norm(e2));
    (l1 > 0.0 && l2 > 0.0).then(|| dot(cross(e1, e2), n) / (l1 * l2))
}

/// A quad's quality under `metric` against its reference normal `r` (see [`RepairMetric`]):
/// under `Reference`, `scaled_jacobian_against(p, r).min(quad_min_scaled_jacobian(p))`; under
/// `OwnNormal`, `quad_min_scaled_jacobian(p)` capped by the cosine between the quad's Newell
/// normal and `r`. Bit for bit those expressions, with the corners' edges, lengths and the
/// Newell normal worked out once.
fn repair_quality(p: &[[f64; 3]; 4], r: [f64; 3], metric: RepairMetric) -> f64 {
    let mut raw = [0.0; 3];
    for i in 0..4 {
        raw = add(raw, cross(p[i], p[(i + 1) % 4]));
    }
    let nl = norm(raw);
    // Every corner's edge cross product and length product (`None`: an edge of length 0).
    let mut corners = [None; 4];
    for (i, c) in corners.iter_mut().enumerate() {
        let e1 = sub(p[(i + 1) % 4], p[i]);
        let e2 = sub(p[(i + 3) % 4], p[i]);
        let (l1, l2) = (norm(e1), norm(e2));
        *c = (l1 > 0.0 && l2 > 0.0).then(|| (cross(e1, e2), l1 * l2));
    }
    let against = |n: [f64; 3]| {
        let mut m = f64::INFINITY;
        for c in &corners {
            match c {
                Some((x, l)) => m = m.min(dot(*x, n) / l),
                None => return -1.0,
            }
        }
        m
    };
    let own = if nl > 0.0 {
        against(scale(raw, 1.0 / nl))
    } else {
        -1.0
    };
    match metric {
        RepairMetric::Reference => against(r).min(own),
        RepairMetric::OwnNormal => own.min(dot(raw, r) / nl.max(f64::MIN_POSITIVE)),
    }
}

/// Neighbours of every vertex and the quads around it.
fn adjacency(quads: &QuadMesh) -> (Vec<Vec<u32>>, Vec<Vec<u32>>) {
    let n = quads.positions.len();
    let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (qi, q) in quads.quads.iter().enumerate() {
        for i in 0..4 {
            around[q[i] as usize].push(qi as u32);
            let (a, b) = (q[i], q[(i + 1) % 4]);
            if !nbrs[a as usize].contains(&b) {
                nbrs[a as usize].push(b);
            }
            if !nbrs[b as usize].contains(&a) {
                nbrs[b as usize].push(a);
            }
        }
    }
    (nbrs, around)
}

/// Runs `steps` relaxation steps on the non-corner vertices of `quads`, reprojecting onto
/// `surface`.
pub fn smooth(quads: &mut QuadMesh, surface: &TriMesh, steps: usize) {
    if steps == 0 {
        return;
    }
    let faces = surface.face_indices();
    let bvh = Bvh::new(surface.positions(), &faces);
    let normals: Vec<[f64; 3]> = surface.face_ids().map(|f| surface.face_normal(f)).collect();
    let n = quads.positions.len();
    let (nbrs, around) = adjacency(quads);
    let local_min = |pos: &[[f64; 3]], v: usize| {
        around[v]
            .iter()
            .map(|&qi| {
                let q = quads.quads[qi as usize];
                quad_min_scaled_jacobian(&q.map(|i| pos[i as usize]))
            })
            .fold(f64::INFINITY, f64::min)
    };
    for _ in 0..steps {
        for v in 0..n {
            if quads.kind[v] == VertexKind::Node || nbrs[v].is_empty() {
                continue;
            }
            let p = quads.positions[v];
            let mut c = [0.0; 3];
            for &w in &nbrs[v] {
                c = add(c, quads.positions[w as usize]);
            }
            c = scale(c, 1.0 / nbrs[v].len() as f64);
            let Some(here) = bvh.closest(p) else {
                return;
            };
            let nrm = normals[here.triangle];
            let d = sub(c, p);
            let t = sub(d, scale(nrm, dot(d, nrm)));
            let Some(q) = bvh.closest(add(p, t)) else {
                return;
            };
            let before = local_min(&quads.positions, v);
            quads.positions[v] = q.point;
            let after = local_min(&quads.positions, v);
            if !(after >= before.min(GOOD_JACOBIAN)) {
                quads.positions[v] = p;
            }
        }
    }
}

/// Candidate rounds per vertex and sweep of [`untangle`] at most.
pub const UNTANGLE_STEPS: usize = 24;

/// Sweeps of [`untangle`] at most.
pub const UNTANGLE_SWEEPS: usize = 20;

/// A repair candidate (a step of length `h` off a vertex) is projected onto the surface by
/// descent from the vertex's face, which keeps it on the sheet the vertex lies on; only where
/// the point found is further than `DESCENT_TRUST · h` from the candidate (a crease or fold
/// between them, where the descent's local minimum can lie far from the nearest point) does
/// the tree search over the charts' faces check it. Until session 17 this was 0.01 (the tree's
/// results exactly; 0.05 already changed twirl.off's). 0.3 leaves 4–5% of the candidates to
/// the tree on rocker-arm and twirl (0.01: about 35%). Summed over 91 runs (13 shared meshes
/// at 3000 to 20000 quads) it took the quad stages from 9.63 to 8.20 s (0.85), with the
/// same quality there: 30 inverted quads left against 26, 2286 quads below a scaled
/// Jacobian of 0.2 against 2292, mean Hausdorff distance 1.456% against 1.463% (the descent
/// alone, no check: 21, 2329, 1.472%; tried and dropped in session 10 on twirl's smallest
/// scaled Jacobian).
pub const DESCENT_TRUST: f64 = 0.3;

/// Where the descent's closest point of a repair candidate needs checking, the triangles
/// within this many steps `h` of the vertex's current position are gathered once from the
/// tree and checked instead of the tree, for every candidate whose open ball they cover
/// (the candidates of one position lie a step `h` from it; the results are the tree's).
pub const NEAR_STEPS: f64 = 1.8;

/// With more triangles than this near a position (a fine surface under coarse quads), its
/// checks search the tree instead: one by one they cost more (horse.ply's quad stage 0.21 →
/// 0.23 s without the limit; 48 slowed twirl's, 96 neither).
pub const NEAR_MOST: usize = 96;

/// What [`untangle`] maximizes per quad.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RepairMetric {
    /// The smaller of the scaled Jacobians against the quad's own normal and against the
    /// surface normals at its corners (summed): strict where the surface turns.
    Reference,
    /// The scaled Jacobian against the quad's own normal (what [`super::quality`] reports),
    /// capped by the cosine between that normal and the surface's (so a quad cannot look
    /// good by flipping over as a whole).
    OwnNormal,
}

/// Which moves [`untangle_with`] accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Acceptance {
    /// Moves that raise the smallest quality of the vertex's quads (by more than 1e-3).
    RaiseSmallest,
    /// Moves that lower the number of inverted quads (quality < 0) around the vertex, or keep
    /// it and raise the smallest quality; never one that inverts a quad.
    FewerInverted,
}

/// Repairs poorly shaped quads with [`untangle_with`]: under each [`RepairMetric`], and under
/// each followed by the other, raising the smallest quality around each vertex
/// ([`Acceptance::RaiseSmallest`]); the four results are combined region by region
/// (`merge_regions`: wherever the repair moved vertices, the result with the fewest inverted
/// quads there, scaled Jacobian ≤ 0 against their own normals as reported, and then the
/// largest smallest scaled Jacobian there; ties keep the earlier). Neither metric wins
/// everywhere: the strict one refuses moves the other needs on gently curved parts, the other
/// one can be too lenient where a quad spans a fold — and which one wins differs from one
/// part of a mesh to another (choosing one result for the whole mesh, as until session 18, left
/// 30 inverted quads and 2286 quads below a scaled Jacobian of 0.2 on the 91 runs of the 13
/// shared meshes at 3000 to 20000 quads; region by region 23 and 2238, in the same time).
/// Raising the smallest quality may invert a good quad to raise a worse one; when inverted
/// quads are left, both sequences are run again from the combination under
/// [`Acceptance::FewerInverted`], which never does, and their results are combined with it the
/// same way (at 6000 quads twirl.off kept 13 inverted quads and kitten 11 without that pass; 3
/// and 1 with it, run from the chart maps' grid, before session 15). Returns the number of
/// vertices moved.
pub fn untangle(quads: &mut QuadMesh, surface: &TriMesh, chart_faces: &[Vec<FaceId>]) -> usize {
    let Some(ctx) = Repair::new(quads, surface, chart_faces) else {
        return 0;
    };
    let raw = quads.positions.clone();
    // The two sequences are independent: run them side by side.
    let sequence = |start: &[[f64; 3]], first: RepairMetric, second: RepairMetric, rule| {
        let mut m = quads.clone();
        m.positions.copy_from_slice(start);
        ctx.run(&mut m, first, rule);
        let one = m.positions.clone();
        ctx.run(&mut m, second, rule);
        [one, m.positions]
    };
    let both = |start: &[[f64; 3]], rule: Acceptance| {
        use RepairMetric::{OwnNormal as Own, Reference as Ref};
        let (a, b) = rayon::join(
            || sequence(start, Ref, Own, rule),
            || sequence(start, Own, Ref, rule),
        );
        a.into_iter().chain(b)
    };
    let first: Vec<Vec<[f64; 3]>> = both(&raw, Acceptance::RaiseSmallest).collect();
    let mut best = merge_regions(&quads.quads, &ctx.around, &raw, &first);
    if inverted_and_smallest_at(&quads.quads, &best).0 > 0 {
        let mut second: Vec<Vec<[f64; 3]>> = vec![best.clone()];
        second.extend(both(&best, Acceptance::FewerInverted));
        best = merge_regions(&quads.quads, &ctx.around, &raw, &second);
    }
    quads.positions = best;
    (0..raw.len())
        .filter(|&v| raw[v] != quads.positions[v])
        .count()
}

/// Combines repair results region by region: the quads around vertices that some result
/// moved (off `raw`) fall into regions (connected through such vertices); in each region the
/// result with the fewest inverted quads there, then the largest smallest scaled Jacobian
/// there, is kept (ties keep the earlier). A region's quads have every moved vertex inside it,
/// so each region's quads are exactly those of the result chosen for it, and the combination
/// is at least as good as every result on every region (and so on the whole mesh).
fn merge_regions(
    quads: &[[u32; 4]],
    around: &[Vec<u32>],
    raw: &[[f64; 3]],
    results: &[Vec<[f64; 3]>],
) -> Vec<[f64; 3]> {
    let nq = quads.len();
    let mut regions = UnionFind::new(nq);
    let moved: Vec<usize> = (0..raw.len())
        .filter(|&v| results.iter().any(|r| r[v] != raw[v]))
        .collect();
    let mut touched = vec![false; nq];
    for &v in &moved {
        let qs = &around[v];
        for &q in qs {
            touched[q as usize] = true;
        }
        if let Some((&a, rest)) = qs.split_first() {
            for &b in rest {
                regions.union(a, b);
            }
        }
    }
    // Per region, per result: inverted quads and the smallest scaled Jacobian.
    let mut region_of = vec![u32::MAX; nq];
    let mut keys: Vec<Vec<(usize, f64)>> = Vec::new();
    for q in 0..nq {
        if !touched[q] {
            continue;
        }
        let root = regions.find(q as u32) as usize;
        if region_of[root] == u32::MAX {
            region_of[root] = keys.len() as u32;
            keys.push(vec![(0, f64::INFINITY); results.len()]);
        }
        let key = &mut keys[region_of[root] as usize];
        for (k, r) in results.iter().enumerate() {
            let sj = quad_min_scaled_jacobian(&quads[q].map(|i| r[i as usize]));
            key[k].0 += usize::from(sj <= 0.0);
            key[k].1 = key[k].1.min(sj);
        }
    }
    let chosen: Vec<usize> = keys
        .iter()
        .map(|key| {
            let mut b = 0;
            for (k, &(inv, m)) in key.iter().enumerate() {
                if inv < key[b].0 || (inv == key[b].0 && m > key[b].1) {
                    b = k;
                }
            }
            b
        })
        .collect();
    let mut out = raw.to_vec();
    for &v in &moved {
        if let Some(&q) = around[v].first() {
            let root = regions.find(q) as usize;
            out[v] = results[chosen[region_of[root] as usize]][v];
        }
    }
    out
}

/// How many quads of a quad mesh have a [`quad_min_scaled_jacobian`] of at most 0, and the
/// smallest one ([`min_scaled_jacobian`]), in one pass.
pub fn inverted_and_smallest(quads: &QuadMesh) -> (usize, f64) {
    inverted_and_smallest_at(&quads.quads, &quads.positions)
}

/// [`inverted_and_smallest`] of `quads` with the vertex positions `pos`.
fn inverted_and_smallest_at(quads: &[[u32; 4]], pos: &[[f64; 3]]) -> (usize, f64) {
    quads
        .iter()
        .map(|q| quad_min_scaled_jacobian(&q.map(|i| pos[i as usize])))
        .fold((0, f64::INFINITY), |(n, m), sj| {
            (n + usize::from(sj <= 0.0), m.min(sj))
        })
}

/// Smallest [`quad_min_scaled_jacobian`] of a quad mesh (+∞ without quads).
pub fn min_scaled_jacobian(quads: &QuadMesh) -> f64 {
    inverted_and_smallest(quads).1
}

/// Repairs poorly shaped quads: every non-corner vertex of a quad whose quality (`metric`)
/// is below [`GOOD_JACOBIAN`] is moved, on the surface, to the best of a few candidate
/// positions (the neighbours' mean, and steps along eight tangent directions, shrinking when
/// nothing helps) if `rule` accepts it: with [`Acceptance::RaiseSmallest`] if that raises the
/// smallest quality of its quads (so the smallest quality of the whole mesh never falls),
/// with [`Acceptance::FewerInverted`] also if it lowers the number of inverted ones (so that
/// number never rises). Only vertices of poor quads move, so the grid of the
/// chart maps is kept wherever it is good; no vertex strays further from its grid position
/// than 3 times its shortest incident edge or half its mean one. Returns the number of
/// vertices moved.
///
/// `chart_faces` are the surface faces of every chart: only the charts holding poor quads
/// are searched for closest points (vertices move less than a few edges).
pub fn untangle_with(
    quads: &mut QuadMesh,
    surface: &TriMesh,
    chart_faces: &[Vec<FaceId>],
    metric: RepairMetric,
    rule: Acceptance,
) -> usize {
    match Repair::new(quads, surface, chart_faces) {
        Some(ctx) => ctx.run(quads, metric, rule),
        None => 0,
    }
}

/// What every repair run of one quad mesh shares: the surface of the charts holding poor
/// quads (closest points), adjacency, the reference normals and how far vertices may move.
struct Repair<'a> {
    surface: &'a TriMesh,
    bvh: Bvh,
    /// The surface face of every triangle of `bvh`, and its unit normal.
    face_ids: Vec<FaceId>,
    /// The index in `face_ids` of each face of the surface (`u32::MAX`: not one of them).
    slot_of: Vec<u32>,
    normals: Vec<[f64; 3]>,
    nbrs: Vec<Vec<u32>>,
    around: Vec<Vec<u32>>,
    /// Surface normals at the corners of every quad (in a chart near a poor quad), summed.
    reference: Vec<[f64; 3]>,
    origin: Vec<[f64; 3]>,
    /// The closest triangle of every vertex (of a quad in a chart near a poor one) where
    /// the chart map put it.
    closest_of: Vec<Option<usize>>,
    reach: Vec<f64>,
}

impl<'a> Repair<'a> {
    /// `None` if no quad is poor.
    fn new(quads: &QuadMesh, surface: &'a TriMesh, chart_faces: &[Vec<FaceId>]) -> Option<Self> {
        // Charts with a poor quad (own normal only: cheap, before any search structure).
        let mut poor: std::collections::BTreeSet<u32> = std::collections::BTreeSet::new();
        for (qi, q) in quads.quads.iter().enumerate() {
            if quad_min_scaled_jacobian(&q.map(|i| quads.positions[i as usize]))
                < 2.0 * GOOD_JACOBIAN
            {
                poor.insert(quads.chart[qi]);
            }
        }
        if poor.is_empty() {
            return None;
        }
        // Their neighbours too: a vertex on a side belongs to two charts.
        let mut near = poor.clone();
        let mut side_charts: crate::mesh::ids::IdHashMap<u32, Vec<u32>> = Default::default();
        for (qi, q) in quads.quads.iter().enumerate() {
            for &v in q {
                if quads.kind[v as usize] != VertexKind::Interior {
                    side_charts.entry(v).or_default().push(quads.chart[qi]);
                }
            }
        }
        for cs in side_charts.values() {
            if cs.iter().any(|c| poor.contains(c)) {
                near.extend(cs.iter().copied());
            }
        }
        let face_ids: Vec<FaceId> = near
            .iter()
            .filter_map(|&c| chart_faces.get(c as usize))
            .flatten()
            .copied()
            .collect();
        let mut slot_of = vec![u32::MAX; surface.face_count()];
        for (k, f) in face_ids.iter().enumerate() {
            if let Some(x) = slot_of.get_mut(f.idx()) {
                *x = k as u32;
            }
        }
        let faces: Vec<[u32; 3]> = face_ids
            .iter()
            .map(|&f| surface.face_vertices(f).map(|v| v.0))
            .collect();
        // One after the other: the tree's build scratch and the normals are large on large
        // meshes (peak memory).
        let bvh = Bvh::new(surface.positions(), &faces);
        let normals: Vec<[f64; 3]> = face_ids
            .par_iter()
            .map(|&f| surface.face_normal(f))
            .collect();
        let n = quads.positions.len();
        let (nbrs, around) = adjacency(quads);
        // Reference normal of every quad: the surface normals at its corners, summed.
        // Measuring against it (not only against the quad's own normal) rejects moves that
        // would flip a whole quad over. Only quads of the near charts are ever measured.
        // The closest triangle of every vertex of those quads, looked up once (a vertex has
        // up to four quads), side by side.
        let mut needed = vec![false; n];
        for (q, c) in quads.quads.iter().zip(&quads.chart) {
            if near.contains(c) {
                for &i in q {
                    needed[i as usize] = true;
                }
            }
        }
        let closest_of: Vec<Option<usize>> = (0..n)
            .into_par_iter()
            .map(|v| {
                if needed[v] {
                    bvh.closest(quads.positions[v]).map(|c| c.triangle)
                } else {
                    None
                }
            })
            .collect();
        let reference: Vec<[f64; 3]> = quads
            .quads
            .iter()
            .zip(&quads.chart)
            .map(|(q, c)| {
                let mut r = [0.0; 3];
                if near.contains(c) {
                    for &i in q {
                        if let Some(t) = closest_of[i as usize] {
                            r = add(r, normals[t]);
                        }
                    }
                }
                scale(r, 1.0 / norm(r).max(f64::MIN_POSITIVE))
            })
            .collect();
        // No vertex strays further from where the chart map put it than 3 times its shortest
        // incident edge or half its mean one (slivers need room).
        let origin = quads.positions.clone();
        let reach: Vec<f64> = (0..n)
            .map(|v| {
                let lens: Vec<f64> = nbrs[v]
                    .iter()
                    .map(|&w| norm(sub(origin[w as usize], origin[v])))
                    .collect();
                let min = lens.iter().cloned().fold(f64::INFINITY, f64::min);
                let mean = lens.iter().sum::<f64>() / lens.len().max(1) as f64;
                if min.is_finite() {
                    (3.0 * min).max(0.5 * mean)
                } else {
                    0.0
                }
            })
            .collect();
        Some(Self {
            surface,
            bvh,
            face_ids,
            slot_of,
            normals,
            nbrs,
            around,
            reference,
            origin,
            closest_of,
            reach,
        })
    }

    /// One repair run under `metric`; returns the number of vertices moved.
    fn run(&self, quads: &mut QuadMesh, metric: RepairMetric, rule: Acceptance) -> usize {
        let lex = rule == Acceptance::FewerInverted;
        let Self {
            surface,
            bvh,
            face_ids,
            slot_of,
            normals,
            nbrs,
            around,
            reference,
            origin,
            closest_of,
            reach,
        } = self;
        let quad_sj = |pos: &[[f64; 3]], qi: u32| {
            let q = quads.quads[qi as usize];
            repair_quality(&q.map(|i| pos[i as usize]), reference[qi as usize], metric)
        };
        // The qualities of the quads around `v`.
        let local = |pos: &[[f64; 3]], v: usize, out: &mut Vec<f64>| {
            out.clear();
            out.extend(around[v].iter().map(|&qi| quad_sj(pos, qi)));
        };
        // A move must raise the smallest quality around the vertex by more than 1e-3: a
        // candidate wins iff the smallest quality of its quads exceeds `bound` = the best
        // smallest quality so far + 1e-3 (under `Acceptance::FewerInverted`: iff it has
        // fewer inverted quads than the best so far, `cur`, or as many and that). `beats`
        // says so, measuring the quads one by one (the one that was worst first) and
        // stopping as soon as the verdict is known — the same verdict as measuring them all.
        let smallest = |q: &[f64]| q.iter().cloned().fold(f64::INFINITY, f64::min);
        // Quads of charts far from every poor one measure exactly 0 under the reference
        // metric whatever `v` does (no reference normal): inverted means below 0.
        let inverted = |q: &[f64]| q.iter().filter(|&&w| w < 0.0).count();
        let beats = |pos: &[[f64; 3]], v: usize, bound: f64, first: usize, cur: &[f64]| {
            let qs = &around[v];
            let was = if lex { inverted(cur) } else { 0 };
            let mut m = f64::INFINITY;
            let mut now = 0;
            for k in 0..qs.len() {
                let q = quad_sj(pos, qs[(first + k) % qs.len()]);
                m = m.min(q);
                if lex && q < 0.0 {
                    now += 1;
                    if now > was {
                        return false;
                    }
                }
                if was == 0 && m <= bound {
                    return false;
                }
            }
            now < was || m > bound
        };
        // Index (in `around[v]`) of the smallest of `q`.
        let worst = |q: &[f64]| {
            (0..q.len())
                .min_by(|&a, &b| q[a].total_cmp(&q[b]))
                .unwrap_or(0)
        };
        // Vertices moved (flags and count).
        let mut moved = vec![false; quads.positions.len()];
        let mut moved_count = 0;
        let mut is_bad = vec![false; quads.positions.len()];
        let mut best_q = Vec::new();
        // A vertex whose search failed stays settled until a vertex of its quads moves: the
        // search is deterministic, so trying again would fail the same way.
        let mut settled = vec![false; quads.positions.len()];
        let mut near = NearSet::default();
        // The index in `face_ids` (and the tree) of a face of the charts; `None` for another.
        let slot = |f: FaceId| {
            slot_of
                .get(f.idx())
                .copied()
                .filter(|&k| k != u32::MAX)
                .map(|k| k as usize)
        };
        // The eight step directions' cosines and sines (in the tangent basis).
        let directions: [(f64, f64); 8] = std::array::from_fn(|k| {
            let ang = std::f64::consts::TAU * k as f64 / 8.0;
            (ang.cos(), ang.sin())
        });
        // Every vertex's closest triangle where the chart map put it, and later the face the
        // repair last moved it onto (or where it last looked it up).
        let mut closest_at: Vec<Option<([f64; 3], usize)>> = origin
            .iter()
            .zip(closest_of)
            .map(|(&p, t)| t.map(|t| (p, t)))
            .collect();
        // Every quad's quality, brought up to date around each vertex that moves.
        let mut quality: Vec<f64> = (0..quads.quads.len() as u32)
            .map(|qi| quad_sj(&quads.positions, qi))
            .collect();
        for _ in 0..UNTANGLE_SWEEPS {
            // The non-corner vertices of poor quads, ascending.
            let bad: Vec<usize> = {
                is_bad.fill(false);
                for qi in 0..quads.quads.len() as u32 {
                    if quality[qi as usize] < GOOD_JACOBIAN {
                        for &v in &quads.quads[qi as usize] {
                            if quads.kind[v as usize] != VertexKind::Node {
                                is_bad[v as usize] = true;
                            }
                        }
                    }
                }
                (0..is_bad.len()).filter(|&v| is_bad[v]).collect()
            };
            if bad.is_empty() {
                break;
            }
            let mut improved = false;
            for &v in &bad {
                if settled[v] {
                    continue;
                }
                let p = quads.positions[v];
                best_q.clear();
                best_q.extend(around[v].iter().map(|&qi| quality[qi as usize]));
                if best_q.iter().all(|&w| w >= GOOD_JACOBIAN) {
                    continue;
                }
                // What any move of `v` can reach is capped by what does not move with it.
                // Under the reference metric: the Jacobian of the corner of each quad opposite
                // `v`. Under the own-normal metric: 0 for a quad with no reference normal (a
                // quad of a chart far from every poor one, whose agreement term is 0 wherever
                // `v` goes). When the best so far cannot be beaten by more than 1e-3 below the
                // cap, the search would fail: skip it (the same outcome; 1e-9 covers rounding).
                // Under `Acceptance::FewerInverted` a move may also win by righting an inverted
                // quad without raising the worst by 1e-3: skipped only without inverted quads,
                // or with one whose cap keeps it inverted.
                let cap = around[v]
                    .iter()
                    .filter_map(|&qi| {
                        let r = reference[qi as usize];
                        match metric {
                            RepairMetric::Reference => {
                                let q = quads.quads[qi as usize];
                                let k = q.iter().position(|&w| w as usize == v)?;
                                let pts = q.map(|i| quads.positions[i as usize]);
                                corner_jacobian_against(&pts, (k + 2) % 4, r)
                            }
                            RepairMetric::OwnNormal => (r == [0.0; 3]).then_some(0.0),
                        }
                    })
                    .fold(f64::INFINITY, f64::min);
                let inv = inverted(&best_q);
                if (!lex || inv == 0 || (inv == 1 && cap <= 0.0))
                    && smallest(&best_q) + 1e-3 >= cap + 1e-9
                {
                    settled[v] = true;
                    continue;
                }
                // The closest triangle of `p` (the tree's answer, kept per position; after a
                // move, the face the repair put the vertex on).
                let here = match closest_at[v] {
                    Some((at, t)) if at == p => t,
                    _ => {
                        let Some(c) = bvh.closest(p) else {
                            return moved_count;
                        };
                        closest_at[v] = Some((p, c.triangle));
                        c.triangle
                    }
                };
                let nrm = normals[here];
                // Tangent basis.
                let a = if nrm[0].abs() < 0.9 {
                    [1.0, 0.0, 0.0]
                } else {
                    [0.0, 1.0, 0.0]
                };
                let t1 = {
                    let c = cross(nrm, a);
                    scale(c, 1.0 / norm(c).max(f64::MIN_POSITIVE))
                };
                let t2 = cross(nrm, t1);
                let mean_edge = nbrs[v]
                    .iter()
                    .map(|&w| norm(sub(quads.positions[w as usize], p)))
                    .sum::<f64>()
                    / nbrs[v].len().max(1) as f64;
                let mut c = [0.0; 3];
                for &w in &nbrs[v] {
                    c = add(c, quads.positions[w as usize]);
                }
                c = scale(c, 1.0 / nbrs[v].len().max(1) as f64);
                let mut h = 0.3 * mean_edge;
                let mut cur = p;
                // Candidates lie within a few steps of `cur`: their closest points are found
                // by descent over the surface from its face (a few point-triangle tests, on
                // the sheet `v` lies on).
                let Some(&start_face) = face_ids.get(here) else {
                    return moved_count;
                };
                let mut cur_tri = start_face;
                // The triangles near `cur`, once a check needs them (see `NEAR_STEPS`).
                let mut near_fresh = false;
                let mut steps = 0;
                while h > 0.01 * mean_edge && steps < UNTANGLE_STEPS {
                    steps += 1;
                    // The neighbours' mean is the same candidate at every step (only `v`
                    // moves) with the same quality, and the best quality so far never falls:
                    // if it did not win at the first step it never will, and if it won, it
                    // cannot beat itself. Later steps skip it (same outcome, one query less).
                    let mean = (steps == 1).then_some(c);
                    let around_cur = directions
                        .iter()
                        .map(|&(cos, sin)| add(cur, add(scale(t1, cos * h), scale(t2, sin * h))));
                    let mut step_best: Option<([f64; 3], FaceId)> = None;
                    for cand in mean.into_iter().chain(around_cur) {
                        // The candidate's closest point on the charts' faces, by descent from
                        // the vertex's face: where the point found is near the candidate (most
                        // of the surface), no other face of the charts is nearer unless the
                        // surface folds back within that distance. Further off (creases,
                        // folds), or where the descent left the charts, the tree search over
                        // the charts' faces has the last word.
                        let Some(mut q) = closest_by_descent(surface, cand, cur_tri) else {
                            continue;
                        };
                        let inside = slot(q.face).is_some();
                        if !inside || q.distance_squared > DESCENT_TRUST * DESCENT_TRUST * h * h {
                            let bound = if inside {
                                q.distance_squared
                            } else {
                                f64::INFINITY
                            };
                            // Inside the charts, the triangles near `cur` (gathered at the
                            // first check from there) answer for the whole tree when they
                            // cover the ball the descent's point leaves open.
                            let found = if inside {
                                if !near_fresh {
                                    bvh.near_into(cur, NEAR_STEPS * h, NEAR_MOST, &mut near);
                                    near_fresh = true;
                                }
                                if near.covers(cand, bound) {
                                    bvh.closest_below_in(&near, cand, bound)
                                } else {
                                    bvh.closest_below_lowest(cand, bound)
                                }
                            } else {
                                bvh.closest_below_lowest(cand, bound)
                            };
                            if let Some(g) = found
                                && let Some(&f) = face_ids.get(g.triangle)
                            {
                                (q.point, q.face, q.distance_squared) =
                                    (g.point, f, g.distance_squared);
                            } else if !inside {
                                continue;
                            }
                        }
                        if norm(sub(q.point, origin[v])) > reach[v] {
                            continue;
                        }
                        quads.positions[v] = q.point;
                        let bound = smallest(&best_q) + 1e-3;
                        if beats(&quads.positions, v, bound, worst(&best_q), &best_q) {
                            local(&quads.positions, v, &mut best_q);
                            step_best = Some((q.point, q.face));
                        }
                    }
                    match step_best {
                        Some((q, t)) => {
                            cur = q;
                            cur_tri = t;
                            near_fresh = false;
                            quads.positions[v] = q;
                            if best_q.iter().all(|&w| w >= GOOD_JACOBIAN) {
                                break;
                            }
                        }
                        None => {
                            quads.positions[v] = cur;
                            h *= 0.5;
                        }
                    }
                }
                quads.positions[v] = cur;
                if cur == p {
                    settled[v] = true;
                } else {
                    // `cur` lies on `cur_tri`, a face of the charts: the closest triangle of
                    // its position for the next search from there (at a shared edge or
                    // corner the tree might have named a neighbour at the same distance).
                    if let Some(k) = slot(cur_tri) {
                        closest_at[v] = Some((cur, k));
                    }
                    for &qi in &around[v] {
                        quality[qi as usize] = quad_sj(&quads.positions, qi);
                        for &w in &quads.quads[qi as usize] {
                            settled[w as usize] = false;
                        }
                    }
                    improved = true;
                    if !moved[v] {
                        moved[v] = true;
                        moved_count += 1;
                    }
                }
            }
            if !improved {
                break;
            }
        }
        moved_count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat `n`×`n` grid of unit quads in the z = 0 plane (vertex `x + (n + 1) y`).
    fn grid(n: u32) -> QuadMesh {
        let w = n + 1;
        let positions = (0..w * w)
            .map(|i| [(i % w) as f64, (i / w) as f64, 0.0])
            .collect();
        let quads: Vec<[u32; 4]> = (0..n * n)
            .map(|k| {
                let (x, y) = (k % n, k / n);
                let a = x + w * y;
                [a, a + 1, a + 1 + w, a + w]
            })
            .collect();
        QuadMesh {
            positions,
            chart: vec![0; quads.len()],
            quads,
            kind: vec![VertexKind::Interior; (w * w) as usize],
            node_vertex: Default::default(),
            side_of: Default::default(),
        }
    }

    /// Two results, each good in one region and poor in the other: the combination takes
    /// each region from the result that is good there.
    #[test]
    fn merge_regions_takes_each_region_from_its_best_result() {
        // A 5×5 grid; vertices 7 (at 1, 1) and 16 (at 4, 2) share no quad: two regions.
        let m = grid(5);
        let (_, around) = adjacency(&m);
        let raw = m.positions.clone();
        let (a, b) = (7usize, 16usize);
        let mut r0 = raw.clone();
        let mut r1 = raw.clone();
        // r0: `a` nudged a little (still good), `b` pushed across a neighbour (inverts).
        r0[a][0] += 0.1;
        r0[b][0] += 1.6;
        // r1: the other way round.
        r1[a][0] += 1.6;
        r1[b][1] += 0.1;
        let merged = merge_regions(&m.quads, &around, &raw, &[r0.clone(), r1.clone()]);
        assert_eq!(merged[a], r0[a]);
        assert_eq!(merged[b], r1[b]);
        let (inv, _) = inverted_and_smallest_at(&m.quads, &merged);
        assert_eq!(inv, 0);
        assert!(inverted_and_smallest_at(&m.quads, &r0).0 > 0);
        assert!(inverted_and_smallest_at(&m.quads, &r1).0 > 0);
        // Every other vertex is where it was.
        for v in (0..raw.len()).filter(|&v| v != a && v != b) {
            assert_eq!(merged[v], raw[v]);
        }
    }

    /// On random perturbations the combination is never worse than any result: no more
    /// inverted quads, and with as many no smaller a smallest scaled Jacobian; every quad is
    /// some result's quad.
    #[test]
    fn merge_regions_is_never_worse_than_a_result() {
        let mut unit = crate::mesh::tests::uniform(20261214);
        let m = grid(6);
        let (_, around) = adjacency(&m);
        let raw = m.positions.clone();
        for _ in 0..200 {
            let results: Vec<Vec<[f64; 3]>> = (0..4)
                .map(|_| {
                    let mut r = raw.clone();
                    for _ in 0..5 {
                        let v = ((unit() * r.len() as f64) as usize).min(r.len() - 1);
                        r[v][0] += 1.6 * (unit() - 0.5);
                        r[v][1] += 1.6 * (unit() - 0.5);
                    }
                    r
                })
                .collect();
            let merged = merge_regions(&m.quads, &around, &raw, &results);
            let (inv, min) = inverted_and_smallest_at(&m.quads, &merged);
            for r in &results {
                let (ri, rm) = inverted_and_smallest_at(&m.quads, r);
                assert!(
                    inv < ri || (inv == ri && min >= rm),
                    "{inv} {min} vs {ri} {rm}"
                );
            }
            for q in &m.quads {
                let pts = q.map(|i| merged[i as usize]);
                assert!(
                    results.iter().any(|r| q.map(|i| r[i as usize]) == pts)
                        || q.map(|i| raw[i as usize]) == pts
                );
            }
        }
    }

    /// The fused quality is the composed one bit for bit, degenerate quads included.
    #[test]
    fn repair_quality_is_the_composed_metrics_bit_for_bit() {
        let mut unit = crate::mesh::tests::uniform(987654321);
        let mut rnd = || unit() * 2.0 - 1.0;
        let composed = |p: &[[f64; 3]; 4], r: [f64; 3], metric: RepairMetric| match metric {
            RepairMetric::Reference => {
                scaled_jacobian_against(p, r).min(quad_min_scaled_jacobian(p))
            }
            RepairMetric::OwnNormal => {
                let mut nrm = [0.0; 3];
                for i in 0..4 {
                    nrm = add(nrm, cross(p[i], p[(i + 1) % 4]));
                }
                let agree = dot(nrm, r) / norm(nrm).max(f64::MIN_POSITIVE);
                quad_min_scaled_jacobian(p).min(agree)
            }
        };
        for k in 0..2000 {
            let mut p = [[0.0; 3]; 4];
            for c in &mut p {
                *c = [rnd(), rnd(), 0.2 * rnd()];
            }
            // Degenerate ones: a repeated corner, all corners on a line, no reference normal.
            match k % 7 {
                0 => p[2] = p[1],
                1 => {
                    for (i, c) in p.iter_mut().enumerate() {
                        *c = [i as f64, 2.0 * i as f64, 0.0];
                    }
                }
                _ => {}
            }
            let r = if k % 5 == 0 {
                [0.0; 3]
            } else {
                let r = [rnd(), rnd(), 1.0];
                scale(r, 1.0 / norm(r))
            };
            for metric in [RepairMetric::Reference, RepairMetric::OwnNormal] {
                let (a, b) = (repair_quality(&p, r, metric), composed(&p, r, metric));
                assert_eq!(a.to_bits(), b.to_bits(), "quad {k} {metric:?}: {a} vs {b}");
            }
        }
    }
}
