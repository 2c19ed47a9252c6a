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

use std::collections::HashMap;

use rayon::prelude::*;

use crate::chart::Layout;
use crate::field::laplacian::{CLAMP_FRACTION, cot_at};
use crate::field::solver::{DirichletSolver, SymmetricMatrix};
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
fn side_masks(rect: &ChartRect) -> HashMap<u32, u8> {
    let mut mask: HashMap<u32, u8> = HashMap::new();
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
    let mut mesh = layout.mesh.clone();
    let mut chart_of_face = layout.chart_of_face.clone();
    let mut faces: Vec<Vec<FaceId>> = layout.charts.iter().map(|c| c.faces.clone()).collect();
    let mut todo: Vec<(u32, VertexId, VertexId)> = Vec::new();
    for (ci, rect) in sides.charts.iter().enumerate() {
        let mask = side_masks(rect);
        for &f in &faces[ci] {
            for h in mesh.face_halfedges(f) {
                let t = mesh.twin(h);
                if !t.is_valid() || t.0 < h.0 {
                    continue;
                }
                if chart_of_face.get(mesh.face(t).idx()) != Some(&rect.chart) {
                    continue; // a chart boundary edge
                }
                let (a, b) = (mesh.from(h), mesh.to(h));
                if let (Some(ma), Some(mb)) = (mask.get(&a.0), mask.get(&b.0))
                    && ma & mb != 0
                {
                    todo.push((ci as u32, a, b));
                }
            }
        }
    }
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

/// One chart's map and its interior grid points.
#[derive(Clone, Debug)]
pub struct ChartMap {
    /// The chart.
    pub chart: u32,
    /// Whether the uniform-weight fallback was needed.
    pub uniform_fallback: bool,
    /// Surface positions of the interior grid points `(x, y)`, `0 < x < W`, `0 < y < H`,
    /// row by row (`index = (y − 1)(W − 1) + (x − 1)`).
    pub interior: Vec<[f64; 3]>,
    /// Smallest triangle area in the map divided by the mean (> 0: no flip).
    pub min_area_ratio: f64,
}

/// Maps every chart (in parallel).
pub fn map_all(prep: &Prepared, sides: &SideLayout) -> Result<Vec<ChartMap>, QuadError> {
    sides
        .charts
        .par_iter()
        .enumerate()
        .map(|(ci, rect)| map_chart(prep, rect, &prep.faces[ci]))
        .collect()
}

fn signed_area(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
}

/// Maps one chart onto its rectangle and samples its interior grid points.
pub fn map_chart(
    prep: &Prepared,
    rect: &ChartRect,
    faces: &[FaceId],
) -> Result<ChartMap, QuadError> {
    let mesh = &prep.mesh;
    let chart = rect.chart;
    // Local numbering: boundary vertices first (constrained), then interior ones.
    let mut local: HashMap<u32, usize> = HashMap::new();
    let mut global: Vec<VertexId> = Vec::new();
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
    // Boundary conditions by arc length along every side, between the corners' positions:
    // rectangle corners at their integer points, flat octagon corners pushed outward so the
    // domain is strictly convex there (an interior region touching only the two sides at a
    // flat corner would otherwise collapse onto the rectangle's side).
    let nc = rect.corners.len();
    let corner_pos: Vec<[f64; 2]> = (0..nc)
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
        .collect();
    let mut uv = vec![[0.0f64; 2]; n];
    for i in 0..nc {
        let vs = rect.side_vertices(i);
        let (start, end) = (corner_pos[i], corner_pos[(i + 1) % nc]);
        let mut acc = vec![0.0; vs.len()];
        for j in 1..vs.len() {
            acc[j] = acc[j - 1] + norm(sub(mesh.position(vs[j]), mesh.position(vs[j - 1])));
        }
        let total = acc[vs.len() - 1];
        for (j, v) in vs.iter().enumerate() {
            let t = if total > 0.0 {
                acc[j] / total
            } else {
                j as f64 / (vs.len() - 1) as f64
            };
            let li = local[&v.0];
            uv[li] = [
                start[0] + t * (end[0] - start[0]),
                start[1] + t * (end[1] - start[1]),
            ];
        }
    }
    let mut uniform_fallback = false;
    if n > nb {
        let constrained: Vec<usize> = (0..nb).collect();
        let xs: Vec<f64> = (0..nb).map(|i| uv[i][0]).collect();
        let ys: Vec<f64> = (0..nb).map(|i| uv[i][1]).collect();
        let mut solved = false;
        for uniform in [false, true] {
            let edges = weights(mesh, &tris, &global, uniform);
            let l =
                SymmetricMatrix::from_laplacian_edges(n, &edges).map_err(|e| QuadError::Solve {
                    chart,
                    message: e.to_string(),
                })?;
            let solver = DirichletSolver::new(&l, &constrained).map_err(|e| QuadError::Solve {
                chart,
                message: e.to_string(),
            })?;
            let sol = solver
                .solve_many(&[&xs, &ys], None)
                .map_err(|e| QuadError::Solve {
                    chart,
                    message: e.to_string(),
                })?;
            for v in nb..n {
                uv[v] = [sol[0][v], sol[1][v]];
            }
            let flipped = tris
                .iter()
                .filter(|t| !(signed_area(uv[t[0]], uv[t[1]], uv[t[2]]) > 0.0))
                .count();
            if flipped == 0 {
                solved = true;
                uniform_fallback = uniform;
                break;
            }
            if uniform {
                return Err(QuadError::Folded { chart, flipped });
            }
        }
        debug_assert!(solved);
    }
    let areas: Vec<f64> = tris
        .iter()
        .map(|t| signed_area(uv[t[0]], uv[t[1]], uv[t[2]]))
        .collect();
    if let Some(flipped) = Some(areas.iter().filter(|&&a| !(a > 0.0)).count())
        && flipped > 0
    {
        return Err(QuadError::Folded { chart, flipped });
    }
    let mean = areas.iter().sum::<f64>() / areas.len().max(1) as f64;
    let min_area_ratio = areas.iter().cloned().fold(f64::INFINITY, f64::min) / mean;
    // Rasterize the interior lattice.
    let [w, h] = rect.size;
    let (iw, ih) = (w.saturating_sub(1) as usize, h.saturating_sub(1) as usize);
    let mut interior: Vec<[f64; 3]> = vec![[f64::NAN; 3]; iw * ih];
    let mut found = vec![false; iw * ih];
    let pos = |li: usize| mesh.position(global[li]);
    let interp = |t: &[usize; 3], b: [f64; 3]| {
        let (p0, p1, p2) = (pos(t[0]), pos(t[1]), pos(t[2]));
        [
            b[0] * p0[0] + b[1] * p1[0] + b[2] * p2[0],
            b[0] * p0[1] + b[1] * p1[1] + b[2] * p2[1],
            b[0] * p0[2] + b[1] * p1[2] + b[2] * p2[2],
        ]
    };
    if iw > 0 && ih > 0 {
        for (t, &area) in tris.iter().zip(&areas) {
            let (a, b, c) = (uv[t[0]], uv[t[1]], uv[t[2]]);
            let x0 = a[0].min(b[0]).min(c[0]).ceil().max(1.0);
            let x1 = a[0].max(b[0]).max(c[0]).floor().min(iw as f64);
            let y0 = a[1].min(b[1]).min(c[1]).ceil().max(1.0);
            let y1 = a[1].max(b[1]).max(c[1]).floor().min(ih as f64);
            if x0 > x1 || y0 > y1 {
                continue;
            }
            let tol = -1e-12 * area.max(f64::MIN_POSITIVE);
            for y in (y0 as usize)..=(y1 as usize) {
                for x in (x0 as usize)..=(x1 as usize) {
                    let idx = (y - 1) * iw + (x - 1);
                    if found[idx] {
                        continue;
                    }
                    let p = [x as f64, y as f64];
                    let ba = signed_area(p, b, c);
                    let bb = signed_area(a, p, c);
                    let bc = signed_area(a, b, p);
                    if ba >= tol && bb >= tol && bc >= tol {
                        let s = ba.max(0.0) + bb.max(0.0) + bc.max(0.0);
                        let bary = [ba.max(0.0) / s, bb.max(0.0) / s, bc.max(0.0) / s];
                        interior[idx] = interp(t, bary);
                        found[idx] = true;
                    }
                }
            }
        }
        // Points the rasterization missed (only by rounding): the nearest triangle.
        for idx in 0..found.len() {
            if found[idx] {
                continue;
            }
            let p = [(idx % iw + 1) as f64, (idx / iw + 1) as f64];
            let mut best: Option<(f64, usize, [f64; 3])> = None;
            for (ti, t) in tris.iter().enumerate() {
                let (b, d) = nearest_bary(p, uv[t[0]], uv[t[1]], uv[t[2]]);
                if best.is_none_or(|(bd, _, _)| d < bd) {
                    best = Some((d, ti, b));
                }
            }
            match best {
                Some((d, ti, b)) if d < 1e-6 => interior[idx] = interp(&tris[ti], b),
                _ => {
                    return Err(QuadError::Layout(format!(
                        "chart {chart}: grid point ({}, {}) lies outside its map",
                        p[0], p[1]
                    )));
                }
            }
        }
    }
    Ok(ChartMap {
        chart,
        uniform_fallback,
        interior,
        min_area_ratio,
    })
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
    let mut w: HashMap<(usize, usize), f64> = HashMap::with_capacity(tris.len() * 2);
    for t in tris {
        let p = t.map(|i| mesh.position(global[i]));
        for k in 0..3 {
            let (i, j) = (t[(k + 1) % 3], t[(k + 2) % 3]);
            let key = if i < j { (i, j) } else { (j, i) };
            let c = if uniform {
                1.0
            } else {
                0.5 * cot_at(p[(k + 1) % 3], p[(k + 2) % 3], p[k])
            };
            let e = w.entry(key).or_insert(0.0);
            if uniform {
                *e = 1.0;
            } else {
                *e += c;
            }
        }
    }
    let mut out: Vec<(usize, usize, f64)> = w.into_iter().map(|((i, j), c)| (i, j, c)).collect();
    out.sort_unstable_by_key(|e| (e.0, e.1));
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
