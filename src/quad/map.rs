//! The map of every chart onto its integer rectangle (paper §5, "Map generation") and the
//! surface points of the rectangle's interior grid points.
//!
//! The boundary goes to the rectangle by arc length along every side (side `i` with count
//! `k` covers `k` units of the rectangle's boundary); interior vertices solve `L u = 0`.
//! With positive weights this is a Tutte embedding onto a convex polygon, a bijection
//! (Floater 2003) provided no interior edge joins two points of the same straight rectangle
//! side — such *dividing* edges are split first ([`prepare`]). We use the clamped cotangent
//! weights (harmonic, nearly conformal, never negative); if floating point still leaves a
//! triangle with non-positive area, the chart is redone with uniform weights, and a chart
//! that still folds is an error, never a silently broken mesh.
//!
//! Interior grid points are found by rasterizing the map's triangles over the integer lattice
//! and interpolating the 3D positions barycentrically.

use rayon::prelude::*;

use crate::chart::Layout;
use crate::field::laplacian::{CLAMP_FRACTION, cot_at};
use crate::field::solver::{DirichletSolver, SymmetricMatrix};
use crate::mesh::ids::IdHashMap;
use crate::mesh::trimesh::{norm, sub};
use crate::mesh::{FaceId, TriMesh, VertexId};

use super::QuadError;
use super::sides::{ChartRect, DIRS, SideLayout};

/// The layout mesh with dividing edges split, and the faces of every chart.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The refined mesh (the layout's, plus the splits).
    pub mesh: TriMesh,
    /// Chart of every face.
    pub chart_of_face: Vec<u32>,
    /// Faces of every chart.
    pub faces: Vec<Vec<FaceId>>,
    /// Number of edges split.
    pub split_edges: usize,
}

/// Bit mask of the rectangle sides (by direction) every boundary vertex of the chart lies on.
fn side_masks(rect: &ChartRect) -> IdHashMap<u32, u8> {
    let mut mask: IdHashMap<u32, u8> = IdHashMap::default();
    let n = rect.corners.len();
    for i in 0..n {
        // One bit per chart side: every side is its own straight segment of the map's domain
        // (flat octagon corners are pushed out, see [`FLAT_CORNER_OFFSET`]).
        let bit = 1u8 << (i % 8);
        for v in rect.side_vertices(i) {
            *mask.entry(v.0).or_insert(0) |= bit;
        }
    }
    mask
}

/// Splits every interior edge of a chart whose two ends lie on one straight side of the
/// chart's rectangle (the condition for the Tutte map to be a bijection).
pub fn prepare(layout: &Layout, sides: &SideLayout) -> Result<Prepared, QuadError> {
    // The edges to split, chart by chart side by side (in chart order), beside the copies.
    let m = &layout.mesh;
    let ((mut mesh, mut chart_of_face, mut faces), per_chart) = rayon::join(
        || {
            let faces: Vec<Vec<FaceId>> = layout.charts.iter().map(|c| c.faces.clone()).collect();
            (m.clone(), layout.chart_of_face.clone(), faces)
        },
        || -> Vec<Vec<(u32, VertexId, VertexId)>> {
            sides
                .charts
                .par_iter()
                .enumerate()
                .map(|(ci, rect)| {
                    let mask = side_masks(rect);
                    let mut todo = Vec::new();
                    let Some(chart) = layout.charts.get(ci) else {
                        return todo;
                    };
                    for &f in &chart.faces {
                        for h in m.face_halfedges(f) {
                            let t = m.twin(h);
                            if !t.is_valid() || t.0 < h.0 {
                                continue;
                            }
                            if layout.chart_of_face.get(m.face(t).idx()) != Some(&rect.chart) {
                                continue; // a chart boundary edge
                            }
                            let (a, b) = (m.from(h), m.to(h));
                            if let (Some(ma), Some(mb)) = (mask.get(&a.0), mask.get(&b.0))
                                && ma & mb != 0
                            {
                                todo.push((ci as u32, a, b));
                            }
                        }
                    }
                    todo
                })
                .collect()
        },
    );
    let todo: Vec<(u32, VertexId, VertexId)> = per_chart.into_iter().flatten().collect();
    let split_edges = todo.len();
    for (ci, a, b) in todo {
        let h = mesh
            .find_halfedge(a, b)
            .ok_or_else(|| QuadError::Layout(format!("edge {}–{} vanished", a.0, b.0)))?;
        let nf = mesh.face_count();
        mesh.split_edge(h, 0.5)
            .map_err(|e| QuadError::Layout(format!("splitting edge {}–{}: {e}", a.0, b.0)))?;
        for f in nf..mesh.face_count() {
            chart_of_face.push(sides.charts[ci as usize].chart);
            faces[ci as usize].push(FaceId(f as u32));
        }
    }
    Ok(Prepared {
        mesh,
        chart_of_face,
        faces,
        split_edges,
    })
}

/// How far (in grid units) flat octagon corners are pushed out of the rectangle's side in the
/// map's domain. Less than 1, so every interior lattice point stays inside the domain.
pub const FLAT_CORNER_OFFSET: f64 = 0.3;

/// Height (grid units) of the outward bow of a chart's sides when even the uniform map folds
/// ([`ChartMap::bowed`]); below 1, so every interior lattice point stays inside the domain.
pub const BOW: f64 = 0.3;

/// The bow is at most this fraction of the side's length (keeps the domain convex).
pub const BOW_SLOPE: f64 = 0.1;

/// One chart's map onto its rectangle and its interior grid points.
///
/// Made with its basis ([`map_chart`]), the map is also stored as the harmonic basis
/// functions of the chart's corners: the boundary data is linear in the corners' positions on
/// the rectangle, so the map for any other side counts is a linear combination
/// ([`remap_all`]) and needs no new solve. Without it, a remap solves the chart again.
#[derive(Clone, Debug)]
pub struct ChartMap {
    /// The chart.
    pub chart: u32,
    /// Whether the uniform-weight fallback was needed.
    pub uniform_fallback: bool,
    /// Whether even that folded and the sides were bowed outward ([`BOW`]).
    pub bowed: bool,
    /// Stretch reweighting steps kept.
    pub stretch_steps: usize,
    /// Surface positions of the interior grid points `(x, y)`, `0 < x < W`, `0 < y < H`,
    /// row by row (`index = (y − 1)(W − 1) + (x − 1)`).
    pub interior: Vec<[f64; 3]>,
    /// Smallest triangle area in the map divided by the mean (> 0: no flip).
    pub min_area_ratio: f64,
    /// Refined-mesh vertex of every local vertex (boundary loop first).
    global: Vec<VertexId>,
    /// Triangles in local numbering.
    tris: Vec<[usize; 3]>,
    /// Side and arc-length fraction of every boundary vertex.
    boundary_t: Vec<(usize, f64)>,
    /// `phi[v · nc + k]`: weight of corner `k`'s position in interior vertex `v`'s image
    /// (interior vertices only, `v` counted from the first interior one; empty for a chart
    /// without any); `None` when the map was made without its basis (see [`map_chart`]).
    phi: Option<Vec<f64>>,
    /// The map at the current counts.
    uv: Vec<[f64; 2]>,
}

/// Maps every chart (in parallel), with at most `stretch_iterations` steps of stretch
/// reweighting each, and samples the interior grid points. With `basis`, every map keeps
/// the corners' basis functions [`remap_all`] needs (without, it maps such charts afresh).
pub fn map_all(
    prep: &Prepared,
    sides: &SideLayout,
    stretch_iterations: usize,
    basis: bool,
) -> Result<Vec<ChartMap>, QuadError> {
    sides
        .charts
        .par_iter()
        .enumerate()
        // One chart per task: chart sizes vary by orders of magnitude, and bigger chunks left
        // one worker with most of the work when forked from the pool (kitten.nf20k.off's maps
        // 33.5 ms instead of 25; one per task: 23).
        .with_max_len(1)
        .map(|(ci, rect)| {
            let mut m = map_chart(prep, rect, &prep.faces[ci], stretch_iterations, basis)?;
            m.sample_interior(&prep.mesh, rect)?;
            Ok(m)
        })
        .collect()
}

/// Updates every chart's map to new side counts (a linear combination of its basis; a chart
/// whose combination folds — only possible by rounding — or that has no basis is solved
/// again, with its basis) and resamples the interior grid points.
pub fn remap_all(
    prep: &Prepared,
    sides: &SideLayout,
    maps: &mut [ChartMap],
    stretch_iterations: usize,
) -> Result<(), QuadError> {
    maps.par_iter_mut()
        .zip(sides.charts.par_iter())
        .enumerate()
        // One chart per task, as in `map_all`.
        .with_max_len(1)
        .try_for_each(|(ci, (m, rect))| {
            let uv = m.phi.is_some().then(|| m.uv_for(rect));
            match uv {
                Some(uv) if !m.folds(&uv) => m.uv = uv,
                _ => *m = map_chart(prep, rect, &prep.faces[ci], stretch_iterations, true)?,
            }
            m.sample_interior(&prep.mesh, rect)
        })
}

/// Positions of the corners in the map's domain: rectangle corners at their integer points,
/// flat octagon corners pushed outward so the domain is strictly convex there (an interior
/// region touching only the two sides at a flat corner would otherwise collapse onto the
/// rectangle's side).
fn corner_positions(rect: &ChartRect) -> Vec<[f64; 2]> {
    (0..rect.corners.len())
        .map(|i| {
            let p = rect.corner_uv[i];
            let p = [p[0] as f64, p[1] as f64];
            if rect.is_rectangle_corner(i) {
                p
            } else {
                let d = DIRS[rect.dirs[i] as usize];
                // Outward normal of a counter-clockwise side: its direction turned clockwise.
                [
                    p[0] + FLAT_CORNER_OFFSET * d[1] as f64,
                    p[1] - FLAT_CORNER_OFFSET * d[0] as f64,
                ]
            }
        })
        .collect()
}

impl ChartMap {
    /// The map for the counts of `rect`.
    fn uv_for(&self, rect: &ChartRect) -> Vec<[f64; 2]> {
        let cp = corner_positions(rect);
        let nc = cp.len();
        let nb = self.boundary_t.len();
        let mut uv = Vec::with_capacity(self.global.len());
        for &(i, t) in &self.boundary_t {
            let (start, end) = (cp[i], cp[(i + 1) % nc]);
            uv.push([
                start[0] + t * (end[0] - start[0]),
                start[1] + t * (end[1] - start[1]),
            ]);
        }
        for v in 0..self.global.len() - nb {
            // Before the basis is solved: only the boundary is meaningful.
            let Some(w) = self
                .phi
                .as_deref()
                .and_then(|p| p.get(v * nc..(v + 1) * nc))
            else {
                uv.push([0.0; 2]);
                continue;
            };
            let mut p = [0.0; 2];
            for k in 0..nc {
                p[0] += w[k] * cp[k][0];
                p[1] += w[k] * cp[k][1];
            }
            uv.push(p);
        }
        uv
    }

    /// The boundary of `uv` (straight sides of the chart's domain) with every side whose
    /// ends are rectangle corners bowed outward into a parabolic arc of height
    /// `min(BOW, BOW_SLOPE · length)` grid units at its middle; the domain stays convex
    /// (at a corner the sides' tangents turn outward by at most `atan(4 · BOW_SLOPE)`
    /// each, 22°, so a right angle stays below 134°). Interior entries are copied.
    fn bowed_boundary(&self, rect: &ChartRect, uv: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let cp = corner_positions(rect);
        let nc = cp.len();
        let mut out = uv.to_vec();
        for (v, &(i, t)) in self.boundary_t.iter().enumerate() {
            let j = (i + 1) % nc;
            if !(rect.is_rectangle_corner(i) && rect.is_rectangle_corner(j)) {
                continue;
            }
            let d = [cp[j][0] - cp[i][0], cp[j][1] - cp[i][1]];
            let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
            if !(len > 0.0) {
                continue;
            }
            // Outward normal of a counter-clockwise side: its direction turned clockwise.
            let nrm = [d[1] / len, -d[0] / len];
            let h = BOW.min(BOW_SLOPE * len) * 4.0 * t * (1.0 - t);
            out[v] = [out[v][0] + h * nrm[0], out[v][1] + h * nrm[1]];
        }
        out
    }

    /// Whether some triangle has non-positive area under `uv`.
    fn folds(&self, uv: &[[f64; 2]]) -> bool {
        self.tris
            .iter()
            .any(|t| !(signed_area(uv[t[0]], uv[t[1]], uv[t[2]]) > 0.0))
    }

    /// Samples the interior grid points of `rect` (at the current map).
    fn sample_interior(&mut self, mesh: &TriMesh, rect: &ChartRect) -> Result<(), QuadError> {
        let areas: Vec<f64> = self
            .tris
            .iter()
            .map(|t| signed_area(self.uv[t[0]], self.uv[t[1]], self.uv[t[2]]))
            .collect();
        let flipped = areas.iter().filter(|&&a| !(a > 0.0)).count();
        if flipped > 0 {
            return Err(QuadError::Folded {
                chart: self.chart,
                flipped,
                triangles: areas.len(),
            });
        }
        let mean = areas.iter().sum::<f64>() / areas.len().max(1) as f64;
        self.min_area_ratio = areas.iter().cloned().fold(f64::INFINITY, f64::min) / mean;
        let [w, h] = rect.size;
        let (iw, ih) = (w.saturating_sub(1) as usize, h.saturating_sub(1) as usize);
        let (pts, _, missing) = self.lattice(mesh, 1.0, 1, [iw, ih], usize::MAX);
        if let Some(&idx) = missing.first() {
            return Err(QuadError::Layout(format!(
                "chart {}: grid point ({}, {}) lies outside its map",
                self.chart,
                idx % iw + 1,
                idx / iw + 1
            )));
        }
        self.interior = pts;
        Ok(())
    }

    /// Surface points and unit normals at the half-integer lattice of `rect`: `(i / 2, j / 2)`
    /// for `0 ≤ i ≤ 2W`, `0 ≤ j ≤ 2H`, row by row (NaN where a point could not be located).
    pub fn half_lattice(&self, mesh: &TriMesh, rect: &ChartRect) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let [w, h] = rect.size;
        let dims = [2 * w as usize + 1, 2 * h as usize + 1];
        let (pts, tri, _) = self.lattice(mesh, 0.5, 0, dims, 64);
        let normals = tri
            .iter()
            .map(|&t| match self.tris.get(t) {
                Some(t) => {
                    let [a, b, c] = t.map(|i| mesh.position(self.global[i]));
                    let n = crate::mesh::trimesh::cross(sub(b, a), sub(c, a));
                    let l = norm(n);
                    if l > 0.0 {
                        [n[0] / l, n[1] / l, n[2] / l]
                    } else {
                        [f64::NAN; 3]
                    }
                }
                None => [f64::NAN; 3],
            })
            .collect();
        (pts, normals)
    }

    /// Surface points of the lattice `((i0 + i) s, (i0 + j) s)`, `i < dims[0]`, `j < dims[1]`,
    /// row by row, by rasterizing the map's triangles; points no triangle contains (only by
    /// rounding) take the nearest triangle's point, for at most `fallbacks` points within
    /// 1e-6 of the map (the others stay NaN and are returned as missing).
    fn lattice(
        &self,
        mesh: &TriMesh,
        s: f64,
        i0: usize,
        dims: [usize; 2],
        fallbacks: usize,
    ) -> (Vec<[f64; 3]>, Vec<usize>, Vec<usize>) {
        let [ni, nj] = dims;
        let uv = &self.uv;
        let mut out: Vec<[f64; 3]> = vec![[f64::NAN; 3]; ni * nj];
        let mut found = vec![false; ni * nj];
        let mut tri_of = vec![usize::MAX; ni * nj];
        let pos = |li: usize| mesh.position(self.global[li]);
        let interp = |t: &[usize; 3], b: [f64; 3]| {
            let (p0, p1, p2) = (pos(t[0]), pos(t[1]), pos(t[2]));
            [
                b[0] * p0[0] + b[1] * p1[0] + b[2] * p2[0],
                b[0] * p0[1] + b[1] * p1[1] + b[2] * p2[1],
                b[0] * p0[2] + b[1] * p1[2] + b[2] * p2[2],
            ]
        };
        if ni == 0 || nj == 0 {
            return (out, tri_of, Vec::new());
        }
        let (lo, hi_i, hi_j) = (i0 as f64, (i0 + ni - 1) as f64, (i0 + nj - 1) as f64);
        for (ti, t) in self.tris.iter().enumerate() {
            let (a, b, c) = (uv[t[0]], uv[t[1]], uv[t[2]]);
            let area = signed_area(a, b, c);
            let x0 = (a[0].min(b[0]).min(c[0]) / s).ceil().max(lo);
            let x1 = (a[0].max(b[0]).max(c[0]) / s).floor().min(hi_i);
            let y0 = (a[1].min(b[1]).min(c[1]) / s).ceil().max(lo);
            let y1 = (a[1].max(b[1]).max(c[1]) / s).floor().min(hi_j);
            if x0 > x1 || y0 > y1 {
                continue;
            }
            let tol = -1e-12 * area.max(f64::MIN_POSITIVE);
            for y in (y0 as usize)..=(y1 as usize) {
                for x in (x0 as usize)..=(x1 as usize) {
                    let idx = (y - i0) * ni + (x - i0);
                    if found[idx] {
                        continue;
                    }
                    let p = [x as f64 * s, y as f64 * s];
                    let ba = signed_area(p, b, c);
                    let bb = signed_area(a, p, c);
                    let bc = signed_area(a, b, p);
                    if ba >= tol && bb >= tol && bc >= tol {
                        let sum = ba.max(0.0) + bb.max(0.0) + bc.max(0.0);
                        let bary = [ba.max(0.0) / sum, bb.max(0.0) / sum, bc.max(0.0) / sum];
                        out[idx] = interp(t, bary);
                        found[idx] = true;
                        tri_of[idx] = ti;
                    }
                }
            }
        }
        let mut missing = Vec::new();
        let mut tries = 0;
        for idx in 0..found.len() {
            if found[idx] {
                continue;
            }
            if tries >= fallbacks {
                missing.push(idx);
                continue;
            }
            tries += 1;
            let p = [(idx % ni + i0) as f64 * s, (idx / ni + i0) as f64 * s];
            let mut best: Option<(f64, usize, [f64; 3])> = None;
            for (ti, t) in self.tris.iter().enumerate() {
                let (b, d) = nearest_bary(p, uv[t[0]], uv[t[1]], uv[t[2]]);
                if best.is_none_or(|(bd, _, _)| d < bd) {
                    best = Some((d, ti, b));
                }
            }
            match best {
                Some((d, ti, b)) if d < 1e-6 => {
                    out[idx] = interp(&self.tris[ti], b);
                    tri_of[idx] = ti;
                }
                _ => missing.push(idx),
            }
        }
        (out, tri_of, missing)
    }
}

/// A stretch reweighting step is kept only if it lowers the stretch energy below this
/// fraction of the previous one.
pub const STRETCH_PROGRESS: f64 = 0.99;

/// Relative L2 stretch (Sander et al. 2001) of the map from `uv` onto the surface `pos`:
/// the energy `Σ A₃ σ² / Σ A₃ · Σ A₂ / Σ A₃` (1 for a map of uniform scale, larger the more
/// the map varies), and every vertex's stretch divided by the mean (area-weighted RMS over
/// its faces; `None` if some face is degenerate).
fn stretch_energy(
    pos: &[[f64; 3]],
    tris: &[[usize; 3]],
    uv: &[[f64; 2]],
) -> (f64, Option<Vec<f64>>) {
    let mut num = vec![0.0; pos.len()];
    let mut den = vec![0.0; pos.len()];
    let (mut e, mut a3, mut a2) = (0.0, 0.0, 0.0);
    let mut ok = true;
    for t in tris {
        let [q1, q2, q3] = t.map(|i| uv[i]);
        let [p1, p2, p3] = t.map(|i| pos[i]);
        let area2 = signed_area(q1, q2, q3);
        let area3 = 0.5 * norm(crate::mesh::trimesh::cross(sub(p2, p1), sub(p3, p1)));
        if !(area2 > 0.0 && area3 > 0.0) {
            ok = false;
            continue;
        }
        let mut ss = 0.0;
        let mut st = 0.0;
        for k in 0..3 {
            let ds = p1[k] * (q2[1] - q3[1]) + p2[k] * (q3[1] - q1[1]) + p3[k] * (q1[1] - q2[1]);
            let dt = p1[k] * (q3[0] - q2[0]) + p2[k] * (q1[0] - q3[0]) + p3[k] * (q2[0] - q1[0]);
            ss += ds * ds;
            st += dt * dt;
        }
        let sigma2 = 0.5 * (ss + st) / (4.0 * area2 * area2);
        e += area3 * sigma2;
        a3 += area3;
        a2 += area2;
        for &i in t {
            num[i] += area3 * sigma2;
            den[i] += area3;
        }
    }
    if !(a3 > 0.0) {
        return (f64::INFINITY, None);
    }
    let mean2 = e / a3;
    let energy = mean2 * a2 / a3;
    if !ok {
        return (energy, None);
    }
    let sigma: Vec<f64> = num
        .iter()
        .zip(&den)
        .map(|(&n, &d)| {
            if d > 0.0 {
                (n / d / mean2).sqrt().clamp(1e-3, 1e3)
            } else {
                1.0
            }
        })
        .collect();
    (energy, Some(sigma))
}

fn signed_area(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
}

/// A factored chart Laplacian and the map it gave.
type Solved = (DirichletSolver, Vec<[f64; 2]>);

/// Maps one chart onto its rectangle (the interior grid points are sampled by the caller).
/// With `basis`, also solves for the corners' basis functions, so that the map at other
/// side counts is a linear combination ([`remap_all`]); without, the map is the same and
/// costs `nc` fewer solves (`nc` = 4 or 8 corners).
pub fn map_chart(
    prep: &Prepared,
    rect: &ChartRect,
    faces: &[FaceId],
    stretch_iterations: usize,
    basis: bool,
) -> Result<ChartMap, QuadError> {
    let mesh = &prep.mesh;
    let chart = rect.chart;
    // Local numbering: boundary vertices first (constrained), then interior ones.
    // (A disk of F triangles has about F / 2 vertices: room up front, no rehashing.)
    let room = faces.len() / 2 + rect.boundary.len() + 2;
    let mut local: IdHashMap<u32, usize> =
        IdHashMap::with_capacity_and_hasher(room, Default::default());
    let mut global: Vec<VertexId> = Vec::with_capacity(room);
    for &v in &rect.boundary {
        local.insert(v.0, global.len());
        global.push(v);
    }
    let nb = global.len();
    let tris: Vec<[usize; 3]> = faces
        .iter()
        .map(|&f| {
            mesh.face_vertices(f).map(|v| {
                *local.entry(v.0).or_insert_with(|| {
                    global.push(v);
                    global.len() - 1
                })
            })
        })
        .collect();
    let n = global.len();
    // Boundary conditions by arc length along every side, between the corners' positions.
    let nc = rect.corners.len();
    let mut boundary_t = vec![(0usize, 0.0f64); nb];
    for i in 0..nc {
        let vs = rect.side_vertices(i);
        let mut acc = vec![0.0; vs.len()];
        for j in 1..vs.len() {
            acc[j] = acc[j - 1] + norm(sub(mesh.position(vs[j]), mesh.position(vs[j - 1])));
        }
        let total = acc[vs.len() - 1];
        // The side's last vertex is the next side's first (t = 0 there).
        for (j, v) in vs.iter().enumerate().take(vs.len() - 1) {
            let t = if total > 0.0 {
                acc[j] / total
            } else {
                j as f64 / (vs.len() - 1) as f64
            };
            boundary_t[local[&v.0]] = (i, t);
        }
    }
    let mut m = ChartMap {
        chart,
        uniform_fallback: false,
        bowed: false,
        stretch_steps: 0,
        interior: Vec::new(),
        min_area_ratio: 0.0,
        global,
        tris,
        boundary_t,
        phi: (n == nb).then(Vec::new),
        uv: Vec::new(),
    };
    let mut uv = m.uv_for(rect);
    if n > nb {
        let constrained: Vec<usize> = (0..nb).collect();
        let err = |e: crate::field::solver::SolverError| QuadError::Solve {
            chart,
            message: e.to_string(),
        };
        // Factors and solves with the given edge weights. Every solve of a chart has the same
        // edges, so a later factorization reuses the symbolic analysis of the `prior` one
        // (the factor is the same as a fresh one; only the analysis is saved).
        let tris = &m.tris;
        // The boundary data of a solve: the map's positions and their coordinates apart.
        let boundary = |uv: &[[f64; 2]]| {
            let xs: Vec<f64> = uv.iter().take(nb).map(|p| p[0]).collect();
            let ys: Vec<f64> = uv.iter().take(nb).map(|p| p[1]).collect();
            (uv.to_vec(), xs, ys)
        };
        // `Refactor::Unchecked` skips the factor's condition check (a stretch step, whose
        // map must keep the maximum principle instead).
        #[derive(Clone, Copy, PartialEq)]
        enum Refactor {
            Checked,
            Unchecked,
        }
        // Every solve has the chart's edges (re-weighted): the first Laplacian's pattern is
        // refilled for the later ones.
        let first_l: std::cell::OnceCell<SymmetricMatrix> = std::cell::OnceCell::new();
        let solve_for = |edges: &[(usize, usize, f64)],
                         prior: Option<(&DirichletSolver, Refactor)>,
                         (boundary_uv, xs, ys): &(Vec<[f64; 2]>, Vec<f64>, Vec<f64>)|
         -> Result<Solved, QuadError> {
            let owned;
            let l: &SymmetricMatrix = match first_l.get() {
                Some(first) => {
                    owned = match first.with_laplacian_weights(edges).map_err(err)? {
                        Some(l) => l,
                        None => SymmetricMatrix::from_laplacian_edges(n, edges).map_err(err)?,
                    };
                    &owned
                }
                None => {
                    let l = SymmetricMatrix::from_laplacian_edges(n, edges).map_err(err)?;
                    first_l.get_or_init(|| l)
                }
            };
            let solver = match prior {
                Some((p, Refactor::Checked)) => p.refactor(l),
                Some((p, Refactor::Unchecked)) => p.refactor_unchecked(l),
                None => DirichletSolver::new_reusable(l, &constrained),
            }
            .map_err(err)?;
            let sol = solver.solve_many(&[xs, ys], None).map_err(err)?;
            let mut out = boundary_uv.clone();
            for v in nb..n {
                out[v] = [sol[0][v], sol[1][v]];
            }
            Ok((solver, out))
        };
        let straight = boundary(&uv);
        let solve = |edges: &[(usize, usize, f64)], prior: Option<(&DirichletSolver, Refactor)>| {
            solve_for(edges, prior, &straight)
        };
        // The straight boundary's bounding box: a Tutte map with positive weights puts every
        // interior vertex inside it (maximum principle).
        let (lo, hi) = straight.0[..nb].iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(lo, hi), p| {
                (
                    [lo[0].min(p[0]), lo[1].min(p[1])],
                    [hi[0].max(p[0]), hi[1].max(p[1])],
                )
            },
        );
        let slack = 1e-9 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0);
        let within = |uv: &[[f64; 2]]| {
            uv[nb..]
                .iter()
                .all(|p| (0..2).all(|k| p[k] >= lo[k] - slack && p[k] <= hi[k] + slack))
        };
        // Whether a map folds.
        let folds = |uv: &[[f64; 2]]| {
            tris.iter()
                .any(|t| !(signed_area(uv[t[0]], uv[t[1]], uv[t[2]]) > 0.0))
        };
        let mut edges = weights(mesh, tris, &m.global, false);
        let (sv, sol) = solve(&edges, None)?;
        let mut solver = if !folds(&sol) {
            uv = sol;
            sv
        } else {
            edges = weights(mesh, tris, &m.global, true);
            let (mut sv, mut sol) = solve(&edges, Some((&sv, Refactor::Checked)))?;
            if folds(&sol) {
                // A part of the chart bounded on both flanks by one side (a peninsula) maps
                // onto that side's line: valid in exact arithmetic, but its images decay
                // exponentially away from the neck and fall below double precision (property
                // seed 8684: 58 triangles 4e-16 from the line). With the sides bowed outward
                // into convex arcs, the peninsula's boundary maps onto an arc and its
                // interior into the lens under it.
                let bowed = boundary(&m.bowed_boundary(rect, &straight.0));
                let (sv2, sol2) = solve_for(&edges, Some((&sv, Refactor::Checked)), &bowed)?;
                if folds(&sol2) {
                    // The triangles that fold or degenerate (the count, not the chart's size:
                    // it used to report every triangle of the chart).
                    let flipped = tris
                        .iter()
                        .filter(|t| !(signed_area(sol[t[0]], sol[t[1]], sol[t[2]]) > 0.0))
                        .count();
                    return Err(QuadError::Folded {
                        chart,
                        flipped,
                        triangles: tris.len(),
                    });
                }
                (sv, sol) = (sv2, sol2);
                m.bowed = true;
            }
            uv = sol;
            m.uniform_fallback = true;
            sv
        };
        // Stretch reweighting (Yoshizawa, Belyaev and Seidel 2004): the harmonic map
        // compresses protrusions, so they would get few grid lines. Dividing every edge
        // weight by the geometric mean of its ends' L2 stretch spreads compressed regions;
        // weights stay positive, so every step is still a Tutte map onto the convex domain.
        let pos3: Vec<[f64; 3]> = m.global.iter().map(|&v| mesh.position(v)).collect();
        let mut energy = stretch_energy(&pos3, tris, &uv).0;
        // (Reweighting re-solves with the straight sides' boundary data: not for a bowed map.)
        let stretch_iterations = if m.bowed { 0 } else { stretch_iterations };
        for _ in 0..stretch_iterations {
            let (_, sigma) = stretch_energy(&pos3, tris, &uv);
            let Some(sigma) = sigma else { break };
            let mut next = edges.clone();
            for e in &mut next {
                e.2 /= (sigma[e.0] * sigma[e.1]).sqrt();
            }
            // A step whose weights became numerically singular, that folds or that leaves
            // the boundary's box is dropped.
            let Ok((sv, sol)) = solve(&next, Some((&solver, Refactor::Unchecked))) else {
                break;
            };
            if folds(&sol) || !within(&sol) {
                break;
            }
            let e_new = stretch_energy(&pos3, tris, &sol).0;
            if !(e_new < STRETCH_PROGRESS * energy) {
                break;
            }
            energy = e_new;
            uv = sol;
            edges = next;
            solver = sv;
            m.stretch_steps += 1;
        }
        if !basis {
            m.uv = uv;
            return Ok(m);
        }
        // The corners' basis functions: boundary data 1 at corner k, falling linearly (by
        // arc length) to 0 at its neighbouring corners.
        let hats: Vec<Vec<f64>> = (0..nc)
            .map(|k| {
                m.boundary_t
                    .iter()
                    .map(|&(i, t)| {
                        if i == k {
                            1.0 - t
                        } else if (i + 1) % nc == k {
                            t
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect();
        let refs: Vec<&[f64]> = hats.iter().map(|h| h.as_slice()).collect();
        let basis = solver.solve_many(&refs, None).map_err(err)?;
        let mut phi = vec![0.0; (n - nb) * nc];
        for v in nb..n {
            for k in 0..nc {
                phi[(v - nb) * nc + k] = basis[k][v];
            }
        }
        m.phi = Some(phi);
    }
    m.uv = uv;
    Ok(m)
}

/// Barycentric coordinates of the point of triangle `abc` nearest to `p`, and the distance.
fn nearest_bary(p: [f64; 2], a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> ([f64; 3], f64) {
    let area = signed_area(a, b, c);
    if area > 0.0 {
        let l = [
            signed_area(p, b, c) / area,
            signed_area(a, p, c) / area,
            signed_area(a, b, p) / area,
        ];
        if l.iter().all(|&x| x >= 0.0) {
            return (l, 0.0);
        }
    }
    let mut best = ([1.0, 0.0, 0.0], f64::INFINITY);
    let pts = [a, b, c];
    for i in 0..3 {
        let (u, v) = (pts[i], pts[(i + 1) % 3]);
        let e = [v[0] - u[0], v[1] - u[1]];
        let ee = e[0] * e[0] + e[1] * e[1];
        let s = if ee > 0.0 {
            (((p[0] - u[0]) * e[0] + (p[1] - u[1]) * e[1]) / ee).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = [u[0] + s * e[0], u[1] + s * e[1]];
        let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
        if d < best.1 {
            let mut l = [0.0; 3];
            l[i] = 1.0 - s;
            l[(i + 1) % 3] = s;
            best = (l, d);
        }
    }
    best
}

/// Edge weights of the chart's triangles: clamped cotangent (`uniform = false`) or uniform.
fn weights(
    mesh: &TriMesh,
    tris: &[[usize; 3]],
    global: &[VertexId],
    uniform: bool,
) -> Vec<(usize, usize, f64)> {
    // Every triangle's three half-weights, then the ones of each edge summed in triangle
    // order (a stable sort keeps that order), starting from 0 as an accumulator would.
    let mut all: Vec<(usize, usize, f64)> = Vec::with_capacity(tris.len() * 3);
    for t in tris {
        let p = t.map(|i| mesh.position(global[i]));
        for k in 0..3 {
            let (i, j) = (t[(k + 1) % 3], t[(k + 2) % 3]);
            let (i, j) = if i < j { (i, j) } else { (j, i) };
            let c = if uniform {
                1.0
            } else {
                0.5 * cot_at(p[(k + 1) % 3], p[(k + 2) % 3], p[k])
            };
            all.push((i, j, c));
        }
    }
    let all = sorted_by_edge(&all);
    let mut out: Vec<(usize, usize, f64)> = Vec::with_capacity(all.len() / 2 + 1);
    for (i, j, c) in all {
        match out.last_mut() {
            Some(e) if (e.0, e.1) == (i, j) => {
                if uniform {
                    e.2 = 1.0;
                } else {
                    e.2 += c;
                }
            }
            _ => out.push((i, j, if uniform { 1.0 } else { 0.0 + c })),
        }
    }
    if !uniform && !out.is_empty() {
        let mean = out.iter().map(|e| e.2.abs()).sum::<f64>() / out.len() as f64;
        let floor = CLAMP_FRACTION * if mean > 0.0 { mean } else { 1.0 };
        for e in &mut out {
            if !(e.2 >= floor) {
                e.2 = floor;
            }
        }
    }
    out
}

/// `entries` stably sorted by `(i, j)`: counted into buckets by `i` in their order,
/// then each bucket (the few edges of one vertex) by `j` with a stable insertion sort — the
/// order a stable sort by the pair gives, without its merge passes (on horse.ply's charts the
/// sort was 2% of the whole pipeline's time).
fn sorted_by_edge(entries: &[(usize, usize, f64)]) -> Vec<(usize, usize, f64)> {
    let n = entries.iter().map(|e| e.0 + 1).max().unwrap_or(0);
    let mut start = vec![0usize; n + 1];
    for e in entries {
        start[e.0 + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut next = start.clone();
    let mut out = vec![(0usize, 0usize, 0.0f64); entries.len()];
    for &e in entries {
        let slot = &mut next[e.0];
        out[*slot] = e;
        *slot += 1;
    }
    for i in 0..n {
        let bucket = &mut out[start[i]..start[i + 1]];
        for k in 1..bucket.len() {
            let mut m = k;
            while m > 0 && (bucket[m - 1].0, bucket[m - 1].1) > (bucket[m].0, bucket[m].1) {
                bucket.swap(m - 1, m);
                m -= 1;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chart::ChartKind;

    /// The bucket sort is the stable sort by the pair (ties keep their order).
    #[test]
    fn edge_bucket_sort_is_the_stable_sort() {
        let mut entries = Vec::new();
        let mut x = 12345u64;
        for k in 0..500 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let i = (x >> 33) as usize % 40;
            let j = (x >> 13) as usize % 7 + i + 1;
            entries.push((i, j, k as f64));
        }
        let mut stable = entries.clone();
        stable.sort_by_key(|e| (e.0, e.1));
        let ours = sorted_by_edge(&entries);
        assert_eq!(ours.len(), stable.len());
        for (a, b) in ours.iter().zip(&stable) {
            assert!(a.0 == b.0 && a.1 == b.1 && a.2.to_bits() == b.2.to_bits());
        }
        assert!(sorted_by_edge(&[]).is_empty());
    }
    use crate::mesh::TriangleSoup;
    use std::collections::HashMap;

    /// A closed "pillow" whose top is one quad chart: the rectangle [0, 4] × [0, 1] with a
    /// tongue [4, 7] × [0.4, 0.6] sticking out of its right side (grid 0.1); the bottom has the
    /// same boundary and its interior pushed down. Side 1 of the top chart runs out along the
    /// tongue and back, so the tongue is bounded on both flanks by that one side.
    fn tongue_pillow() -> (Prepared, ChartRect) {
        let h = 0.1;
        let inside = |i: i64, j: i64| {
            let (cx, cy) = ((i as f64 + 0.5) * h, (j as f64 + 0.5) * h);
            ((0.0..4.0).contains(&cx) && (0.0..1.0).contains(&cy))
                || ((4.0..7.0).contains(&cx) && (0.4..0.6).contains(&cy))
        };
        let squares: Vec<(i64, i64)> = (0..70)
            .flat_map(|i| (0..10).map(move |j| (i, j)))
            .filter(|&(i, j)| inside(i, j))
            .collect();
        let mut top: HashMap<(i64, i64), u32> = HashMap::new();
        let mut pos: Vec<[f64; 3]> = Vec::new();
        for &(i, j) in &squares {
            for p in [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)] {
                top.entry(p).or_insert_with(|| {
                    pos.push([p.0 as f64 * h, p.1 as f64 * h, 0.0]);
                    (pos.len() - 1) as u32
                });
            }
        }
        let mut keys: Vec<(i64, i64)> = top.keys().copied().collect();
        keys.sort_unstable();
        let mut bottom: HashMap<(i64, i64), u32> = HashMap::new();
        for p in keys {
            pos.push([p.0 as f64 * h, p.1 as f64 * h, -0.5]);
            bottom.insert(p, (pos.len() - 1) as u32);
        }
        let mut tris = Vec::new();
        for &(i, j) in &squares {
            let q = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let t = q.map(|p| top[&p]);
            tris.push([t[0], t[1], t[2]]);
            tris.push([t[0], t[2], t[3]]);
        }
        let n_top = tris.len();
        let mut directed = std::collections::HashSet::new();
        for t in &tris {
            for k in 0..3 {
                directed.insert((t[k], t[(k + 1) % 3]));
            }
        }
        let grid_of: HashMap<u32, (i64, i64)> = top.iter().map(|(&p, &v)| (v, p)).collect();
        let mut walls: Vec<(u32, u32)> = directed
            .iter()
            .copied()
            .filter(|&(a, b)| !directed.contains(&(b, a)))
            .collect();
        walls.sort_unstable();
        for &(i, j) in &squares {
            let q = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let b = q.map(|p| bottom[&p]);
            tris.push([b[0], b[2], b[1]]);
            tris.push([b[0], b[3], b[2]]);
        }
        // Walls between the top's boundary and the bottom's.
        for &(a, b) in &walls {
            let (a2, b2) = (bottom[&grid_of[&a]], bottom[&grid_of[&b]]);
            tris.push([b, a, a2]);
            tris.push([b, a2, b2]);
        }
        let (mesh, _) = TriMesh::from_soup(&TriangleSoup::new(pos, tris)).unwrap();
        let top_faces: Vec<FaceId> = (0..n_top as u32).map(FaceId).collect();
        let bottom_faces: Vec<FaceId> = (n_top as u32..mesh.face_count() as u32)
            .map(FaceId)
            .collect();
        // The top's boundary loop (its unpaired half-edges, the walls' tops; the soup's vertex
        // numbers are the mesh's), counter-clockwise seen from above, from corner (0, 0).
        let next: HashMap<u32, u32> = walls.iter().copied().collect();
        let corners = [(0, 0), (40, 0), (40, 10), (0, 10)].map(|p| VertexId(top[&p]));
        let mut boundary = vec![corners[0]];
        while let Some(&n) = next.get(&boundary[boundary.len() - 1].0) {
            if n == corners[0].0 {
                break;
            }
            boundary.push(VertexId(n));
        }
        let corner_at: Vec<usize> = corners
            .iter()
            .map(|c| boundary.iter().position(|v| v == c).unwrap())
            .collect();
        let rect = ChartRect {
            chart: 0,
            kind: ChartKind::Quad,
            corners: corners.to_vec(),
            boundary,
            corner_at,
            sides: vec![(0, false), (1, false), (2, false), (3, false)],
            dirs: vec![0, 1, 2, 3],
            pairs: vec![(0, 2), (1, 3)],
            size: [8, 2],
            corner_uv: vec![[0, 0], [8, 0], [8, 2], [0, 2]],
        };
        let chart_of_face = (0..mesh.face_count())
            .map(|f| u32::from(f >= n_top))
            .collect();
        let prep = Prepared {
            mesh,
            chart_of_face,
            faces: vec![top_faces, bottom_faces],
            split_edges: 0,
        };
        (prep, rect)
    }

    /// Regression (property seed 8684): the tongue's images decay exponentially towards the
    /// line of side 1 (x = 8), below what a double next to 8 resolves, so the harmonic and the
    /// uniform map both fold; with the sides bowed outward the map is a bijection and the
    /// interior lattice is sampled.
    #[test]
    fn a_peninsula_bounded_by_one_side_maps_with_bowed_sides() {
        let (prep, rect) = tongue_pillow();
        let mut m = map_chart(&prep, &rect, &prep.faces[0], 4, true).unwrap();
        assert!(
            m.uniform_fallback && m.bowed,
            "the fixture must need the bowed sides"
        );
        assert!(!m.folds(&m.uv));
        m.sample_interior(&prep.mesh, &rect).unwrap();
        assert!(m.min_area_ratio > 0.0);
        assert_eq!(m.interior.len(), 7);
    }

    /// The bowed boundary keeps the domain convex: every boundary point turns left.
    #[test]
    fn bowed_sides_keep_the_domain_convex() {
        let (prep, rect) = tongue_pillow();
        let m = map_chart(&prep, &rect, &prep.faces[0], 0, true).unwrap();
        let b = m.bowed_boundary(&rect, &m.uv_for(&rect));
        let nb = m.boundary_t.len();
        for k in 0..nb {
            let (p, q, r) = (b[k], b[(k + 1) % nb], b[(k + 2) % nb]);
            assert!(
                signed_area(p, q, r) >= 0.0,
                "turns right at boundary vertex {k}"
            );
        }
    }
}
