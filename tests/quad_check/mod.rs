//! Independent checker of a remesh output directory (`quads.obj`, `layout.json`,
//! `charts.ply`) against the input mesh.
//!
//! It shares no quad-meshing code with the crate: `quads.obj` is parsed here, every
//! topological and geometric check is computed here from the raw indices. It uses the
//! `topchart::io` readers for the input and `charts.ply` (cross-checked against plyfile in
//! `io_formats.rs`) and `topchart::mesh::bvh` for closest points (unit-tested against brute
//! force).
//!
//! Invariants ([`check_quads`] returns the first violation as one line):
//! 1. `quads.obj` has only `v x y z` and 4-index `f` lines (1-based, in range).
//! 2. Closed, edge-manifold (every undirected edge in exactly two quads), consistently oriented
//!    (the two quads walk the edge in opposite directions), vertex-manifold (the quads around
//!    every vertex form one cycle), no unused vertex, no quad repeating a vertex, no quad of
//!    zero area.
//! 3. Euler characteristic and component count equal the input's.
//! 4. Oriented like the input: for at least 99% of the quads, the normal agrees (summed over
//!    its four corners, which lie on the input surface) with the input triangles there
//! 5. Irregular vertices are exactly those the layout predicts: at every layout corner, each
//!    chart adds 1 if the corner is a corner of its rectangle (`grid.corner_uv` at a rectangle
//!    corner) and 2 if it lies on a rectangle side; that sum is the corner's valence in the quad
//!    mesh; every other vertex has valence 4.
//!    Reported (not asserted here): angles, scaled Jacobians, Hausdorff distance.
#![allow(dead_code)]

use std::collections::{HashMap, HashSet};
use std::path::Path;

use topchart::mesh::bvh::Bvh;

/// What the checker measured.
#[derive(Debug, Clone)]
pub struct QuadReport {
    pub quads: usize,
    pub vertices: usize,
    pub irregular: usize,
    pub euler: i64,
    pub components: usize,
    pub mean_angle_dev: f64,
    pub p95_angle_dev: f64,
    pub min_scaled_jacobian: f64,
    /// Two-sided Hausdorff distance over the input's bounding-box diagonal.
    pub hausdorff: f64,
    /// Quads whose normal agrees with the nearest input triangle's, fraction.
    pub orientation_agreement: f64,
}

/// The unit Newell normal of quad `p` and the scaled Jacobian of each corner against it
/// (what [`check_quads`] measures).
fn corner_jacobians(p: &[[f64; 3]; 4]) -> ([f64; 3], [f64; 4]) {
    let mut n = [0.0; 3];
    for i in 0..4 {
        let c = cross(p[i], p[(i + 1) % 4]);
        n = [n[0] + c[0], n[1] + c[1], n[2] + c[2]];
    }
    let l = norm(n);
    let n = [n[0] / l, n[1] / l, n[2] / l];
    let sj = [0, 1, 2, 3].map(|i| {
        let e1 = sub(p[(i + 1) % 4], p[i]);
        let e2 = sub(p[(i + 3) % 4], p[i]);
        dot(cross(e1, e2), n) / (norm(e1) * norm(e2))
    });
    (n, sj)
}

/// Quads of `obj` with a corner whose scaled Jacobian against the quad's Newell normal is not
/// positive (the checker's `min_scaled_jacobian`, counted per quad).
#[allow(dead_code)]
pub fn inverted_quads(obj: &Obj) -> usize {
    obj.f
        .iter()
        .filter(|q| {
            let (_, sj) = corner_jacobians(&q.map(|i| obj.v[i]));
            sj.iter().any(|&x| x <= 0.0 || x.is_nan())
        })
        .count()
}

pub struct Obj {
    pub v: Vec<[f64; 3]>,
    pub f: Vec<[usize; 4]>,
}

pub fn read_quad_obj(path: &Path) -> Result<Obj, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (mut v, mut f) = (Vec::new(), Vec::new());
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it.map(|x| x.parse().unwrap_or(f64::NAN)).collect();
                if c.len() != 3 || !c.iter().all(|x| x.is_finite()) {
                    return Err(format!("line {}: bad vertex", ln + 1));
                }
                v.push([c[0], c[1], c[2]]);
            }
            Some("f") => {
                let idx: Vec<usize> = it
                    .map(|x| x.split('/').next().unwrap_or("").parse().unwrap_or(0))
                    .collect();
                if idx.len() != 4 {
                    return Err(format!("line {}: face with {} vertices", ln + 1, idx.len()));
                }
                f.push([idx[0], idx[1], idx[2], idx[3]]);
            }
            Some(t) if t.starts_with('#') => {}
            None => {}
            Some(t) => return Err(format!("line {}: unexpected '{t}'", ln + 1)),
        }
    }
    for (i, q) in f.iter_mut().enumerate() {
        for x in q.iter_mut() {
            if *x == 0 || *x > v.len() {
                return Err(format!("face {i}: index {x} out of range"));
            }
            *x -= 1;
        }
    }
    Ok(Obj { v, f })
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn lerp(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    [
        a[0] + t * (b[0] - a[0]),
        a[1] + t * (b[1] - a[1]),
        a[2] + t * (b[2] - a[2]),
    ]
}

fn components(n: usize, edges: impl Iterator<Item = (usize, usize)>) -> usize {
    let mut p: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for (a, b) in edges {
        let (ra, rb) = (find(&mut p, a), find(&mut p, b));
        if ra != rb {
            p[ra] = rb;
        }
    }
    (0..n).filter(|&x| find(&mut p, x) == x).count()
}

/// Checks `dir` against the input mesh `input` (a path or `builtin:NAME`).
pub fn check_quads(dir: &Path, input: &str) -> Result<QuadReport, String> {
    check_quads_with(dir, input, 0.99)
}

/// [`check_quads`] with another minimum fraction of quads oriented like the input.
pub fn check_quads_with(dir: &Path, input: &str, min_agreement: f64) -> Result<QuadReport, String> {
    let obj = read_quad_obj(&dir.join("quads.obj"))?;
    let (v, f) = (&obj.v, &obj.f);
    // 2. Topology.
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    let mut used = vec![false; v.len()];
    for (qi, q) in f.iter().enumerate() {
        let s: HashSet<usize> = q.iter().cloned().collect();
        if s.len() != 4 {
            return Err(format!("quad {qi} repeats a vertex"));
        }
        let p = q.map(|i| v[i]);
        let area = norm(cross(sub(p[2], p[0]), sub(p[3], p[1])));
        if area.is_nan() || area <= 0.0 {
            return Err(format!("quad {qi} has zero area"));
        }
        for i in 0..4 {
            used[q[i]] = true;
            if directed.insert((q[i], q[(i + 1) % 4]), qi).is_some() {
                return Err(format!(
                    "edge {}→{} walked the same way by two quads (misoriented or non-manifold)",
                    q[i],
                    q[(i + 1) % 4]
                ));
            }
        }
    }
    for &(a, b) in directed.keys() {
        if !directed.contains_key(&(b, a)) {
            return Err(format!("edge {a}–{b} has one quad (open)"));
        }
    }
    if let Some(u) = used.iter().position(|&u| !u) {
        return Err(format!("vertex {u} is used by no quad"));
    }
    let mut next_around: HashMap<usize, HashMap<usize, usize>> = HashMap::new();
    let mut valence = vec![0usize; v.len()];
    for q in f {
        for i in 0..4 {
            valence[q[i]] += 1;
            next_around
                .entry(q[i])
                .or_default()
                .insert(q[(i + 1) % 4], q[(i + 3) % 4]);
        }
    }
    for (&x, m) in &next_around {
        let start = *m.keys().next().unwrap();
        let (mut y, mut steps) = (start, 0);
        loop {
            y = m[&y];
            steps += 1;
            if y == start || steps > m.len() {
                break;
            }
        }
        if steps != m.len() || m.len() != valence[x] {
            return Err(format!(
                "vertex {x} is not manifold (its quads form several fans)"
            ));
        }
    }
    let edges = directed.len() / 2;
    let euler = v.len() as i64 - edges as i64 + f.len() as i64;
    let comps = components(v.len(), directed.keys().cloned());
    // 3. Against the input.
    let soup = topchart::pipeline::load_soup(input).map_err(|e| e.to_string())?;
    let (mesh, _) = topchart::mesh::TriMesh::from_soup_with(
        &soup,
        topchart::mesh::BuildOptions {
            allow_boundary: false,
            allow_components: true,
        },
    )
    .map_err(|e| e.to_string())?;
    let in_comps = components(
        mesh.vertex_count(),
        mesh.faces()
            .iter()
            .flat_map(|t| [(t[0].idx(), t[1].idx()), (t[1].idx(), t[2].idx())]),
    );
    if euler != mesh.euler_characteristic() {
        return Err(format!(
            "Euler characteristic {euler}, input has {}",
            mesh.euler_characteristic()
        ));
    }
    if comps != in_comps {
        return Err(format!("{comps} components, input has {in_comps}"));
    }
    // Geometry: angles and scaled Jacobians.
    let mut devs = Vec::new();
    let mut min_sj = f64::INFINITY;
    let mut qnormals = Vec::with_capacity(f.len());
    for q in f {
        let p = q.map(|i| v[i]);
        let (n, sj) = corner_jacobians(&p);
        qnormals.push(n);
        for i in 0..4 {
            let e1 = sub(p[(i + 1) % 4], p[i]);
            let e2 = sub(p[(i + 3) % 4], p[i]);
            let c = (dot(e1, e2) / (norm(e1) * norm(e2))).clamp(-1.0, 1.0);
            devs.push((c.acos().to_degrees() - 90.0).abs());
            min_sj = min_sj.min(sj[i]);
        }
    }
    devs.sort_by(|a, b| a.total_cmp(b));
    let mean_dev = devs.iter().sum::<f64>() / devs.len() as f64;
    let p95 = devs[((devs.len() - 1) as f64 * 0.95).round() as usize];
    // 4. Orientation and Hausdorff distance.
    let in_tris = mesh.face_indices();
    let in_bvh = Bvh::new(mesh.positions(), &in_tris);
    let in_normals: Vec<[f64; 3]> = mesh.face_ids().map(|t| mesh.face_normal(t)).collect();
    let mut agree = 0;
    let mut d_q2in: f64 = 0.0;
    for (qi, q) in f.iter().enumerate() {
        let p = q.map(|i| v[i]);
        // The quad's corners lie on the input surface: compare with the triangles there.
        let vote: f64 = p
            .iter()
            .map(|&x| {
                dot(
                    qnormals[qi],
                    in_normals[in_bvh.closest(x).unwrap().triangle],
                )
            })
            .sum();
        if vote > 0.0 {
            agree += 1;
        }
        // Samples of the bilinear patch.
        for a in 0..=4 {
            for b in 0..=4 {
                let (s, t) = (a as f64 / 4.0, b as f64 / 4.0);
                let x = lerp(lerp(p[0], p[1], s), lerp(p[3], p[2], s), t);
                d_q2in = d_q2in.max(in_bvh.closest(x).unwrap().distance_squared);
            }
        }
    }
    let agreement = agree as f64 / f.len() as f64;
    if agreement < min_agreement {
        return Err(format!(
            "only {:.1}% of the quads are oriented like the input",
            100.0 * agreement
        ));
    }
    // Input samples against the quads (both triangulations of every quad).
    let qtris: Vec<[u32; 3]> = f
        .iter()
        .flat_map(|q| {
            let q = q.map(|i| i as u32);
            [
                [q[0], q[1], q[2]],
                [q[0], q[2], q[3]],
                [q[0], q[1], q[3]],
                [q[1], q[2], q[3]],
            ]
        })
        .collect();
    let q_bvh = Bvh::new(v, &qtris);
    let mut d_in2q: f64 = 0.0;
    for t in mesh.face_ids() {
        let [a, b, c] = mesh.face_vertices(t).map(|x| mesh.position(x));
        for (wa, wb) in [
            (1.0, 0.0),
            (0.0, 1.0),
            (0.0, 0.0),
            (1.0 / 3.0, 1.0 / 3.0),
            (0.5, 0.5),
            (0.5, 0.0),
            (0.0, 0.5),
        ] {
            let wc = 1.0 - wa - wb;
            let x = [
                wa * a[0] + wb * b[0] + wc * c[0],
                wa * a[1] + wb * b[1] + wc * c[1],
                wa * a[2] + wb * b[2] + wc * c[2],
            ];
            d_in2q = d_in2q.max(q_bvh.closest(x).unwrap().distance_squared);
        }
    }
    let (lo, hi) = mesh.bounding_box();
    let diag = norm(sub(hi, lo));
    let hausdorff = d_q2in.max(d_in2q).sqrt() / diag;
    // 5. Irregular vertices predicted by the layout.
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("layout.json")).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    let charts_soup =
        topchart::io::read_mesh(&dir.join("charts.ply")).map_err(|e| e.to_string())?;
    let mut predicted: HashMap<usize, usize> = HashMap::new();
    for c in layout["charts"].as_array().ok_or("no charts")? {
        let grid = &c["grid"];
        let w = grid["size"][0].as_u64().ok_or("chart without grid")?;
        let h = grid["size"][1].as_u64().ok_or("chart without grid")?;
        let corners = c["corners"].as_array().ok_or("no corners")?;
        let uv = grid["corner_uv"].as_array().ok_or("no corner_uv")?;
        if uv.len() != corners.len() {
            return Err(format!("chart {}: corner_uv has the wrong length", c["id"]));
        }
        for (k, p) in corners.iter().zip(uv) {
            let (x, y) = (
                p[0].as_u64().unwrap_or(u64::MAX),
                p[1].as_u64().unwrap_or(u64::MAX),
            );
            let at_corner = (x == 0 || x == w) && (y == 0 || y == h);
            let on_side = x == 0 || x == w || y == 0 || y == h;
            if !on_side {
                return Err(format!("chart {}: corner inside its rectangle", c["id"]));
            }
            *predicted
                .entry(k.as_u64().unwrap_or(0) as usize)
                .or_insert(0) += if at_corner { 1 } else { 2 };
        }
    }
    let key = |p: [f64; 3]| p.map(|x| x.to_bits());
    let by_pos: HashMap<[u64; 3], usize> =
        v.iter().enumerate().map(|(i, &p)| (key(p), i)).collect();
    let mut node_vertices = HashSet::new();
    for (&k, &val) in &predicted {
        let p = *charts_soup
            .positions
            .get(k)
            .ok_or_else(|| format!("corner {k} not in charts.ply"))?;
        let qi = *by_pos
            .get(&key(p))
            .ok_or_else(|| format!("layout corner {k} is not a vertex of the quad mesh"))?;
        if valence[qi] != val {
            return Err(format!(
                "layout corner {k}: valence {} in the quad mesh, the layout predicts {val}",
                valence[qi]
            ));
        }
        node_vertices.insert(qi);
    }
    for (i, &val) in valence.iter().enumerate() {
        if !node_vertices.contains(&i) && val != 4 {
            return Err(format!(
                "vertex {i} has valence {val} but is no layout corner"
            ));
        }
    }
    let irregular = valence.iter().filter(|&&x| x != 4).count();
    Ok(QuadReport {
        quads: f.len(),
        vertices: v.len(),
        irregular,
        euler,
        components: comps,
        mean_angle_dev: mean_dev,
        p95_angle_dev: p95,
        min_scaled_jacobian: min_sj,
        hausdorff,
        orientation_agreement: agreement,
    })
}
