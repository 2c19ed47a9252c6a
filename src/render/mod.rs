//! Pictures of an output folder, drawn in software (no GPU, no display): the guiding field
//! as a colour map with its critical points, the charts one colour each with their
//! boundaries, and the quad mesh with its edges; each from the front, the side and the top.
//!
//! - [`raster`]: orthographic cameras, a z-buffered triangle and line rasterizer.
//! - [`colour`]: the chart palette (also used for the `red green blue` face properties of
//!   the PLY outputs), the field colour map and a bitmap font for captions.
//!
//! Pictures are drawn from the files alone (`charts.ply`, `layout.json`, `quads.ply`), so
//! `topchart render DIR` and `remesh --render` give the same pictures. They are drawn at
//! twice their size and reduced (anti-aliasing), lit by a key light from the upper left
//! with a little specular highlight, and encoded as 8-bit RGB PNG.

pub mod colour;
pub mod raster;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::io::IoError;
use colour::{chart_colour, glyph, viridis};
use raster::{Camera, Canvas, Rgb};

/// Why rendering failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Reading or writing a file failed.
    #[error("{0}")]
    Io(#[from] IoError),
    /// A file the pictures are drawn from is missing.
    #[error(
        "{0} not found (render reads the charts.ply and layout.json written by chart or remesh)"
    )]
    Missing(String),
    /// A file is not what `chart`/`remesh` write.
    #[error("{path}: {message}")]
    Malformed {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// PNG encoding failed.
    #[error("cannot encode {path}: {message}")]
    Png {
        /// The picture.
        path: String,
        /// The encoder's message.
        message: String,
    },
}

/// A point of view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// From +z (slightly from the upper right), y up.
    Front,
    /// From +x, y up.
    Side,
    /// From +y, looking down.
    Top,
}

/// The three views, in file order.
pub const VIEWS: [View; 3] = [View::Front, View::Side, View::Top];

impl View {
    /// `front`, `side` or `top`.
    pub fn name(self) -> &'static str {
        match self {
            View::Front => "front",
            View::Side => "side",
            View::Top => "top",
        }
    }

    /// Direction towards the viewer and the up direction. Views are tilted a little off
    /// the axes so depth reads.
    fn axes(self) -> ([f64; 3], [f64; 3]) {
        match self {
            View::Front => ([0.3, 0.25, 1.0], [0.0, 1.0, 0.0]),
            View::Side => ([1.0, 0.25, -0.3], [0.0, 1.0, 0.0]),
            View::Top => ([0.3, 1.0, 0.3], [0.0, 0.0, -1.0]),
        }
    }
}

/// What a picture shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Picture {
    /// The field with iso-lines and critical points.
    Field,
    /// The charts and their boundaries.
    Charts,
    /// The quad mesh and its irregular vertices.
    Quads,
}

impl Picture {
    /// `field`, `charts` or `quads`.
    pub fn name(self) -> &'static str {
        match self {
            Picture::Field => "field",
            Picture::Charts => "charts",
            Picture::Quads => "quads",
        }
    }
}

/// The file name of a picture, e.g. `charts-front.png`.
pub fn file_name(picture: Picture, view: View) -> String {
    format!("{}-{}.png", picture.name(), view.name())
}

/// Every picture file `render` writes (quad pictures only when there is a quad mesh).
pub fn file_names(with_quads: bool) -> Vec<String> {
    let mut pictures = vec![Picture::Field, Picture::Charts];
    if with_quads {
        pictures.push(Picture::Quads);
    }
    pictures
        .iter()
        .flat_map(|&p| VIEWS.iter().map(move |&v| file_name(p, v)))
        .collect()
}

/// A critical point to mark.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// A maximum.
    Maximum,
    /// A minimum.
    Minimum,
    /// A saddle.
    Saddle,
}

/// The quad mesh of a scene.
#[derive(Clone, Debug, Default)]
pub struct QuadScene {
    /// Vertex positions.
    pub positions: Vec<[f64; 3]>,
    /// Polygons (quads).
    pub faces: Vec<Vec<u32>>,
    /// Chart of every face.
    pub chart: Vec<u32>,
}

/// Everything the pictures show, as read from an output folder.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// The refined triangle mesh's vertices.
    pub positions: Vec<[f64; 3]>,
    /// Its triangles.
    pub triangles: Vec<[u32; 3]>,
    /// The field at every vertex.
    pub f: Vec<f64>,
    /// The field's name (for the caption).
    pub field_name: String,
    /// Chart of every triangle.
    pub chart: Vec<u32>,
    /// Whether chart `i` is an octagon.
    pub octagon: Vec<bool>,
    /// Chart corners (vertices of the refined mesh).
    pub corners: Vec<u32>,
    /// Critical points (vertex, kind).
    pub critical: Vec<(u32, Mark)>,
    /// The quad mesh, when there is one.
    pub quads: Option<QuadScene>,
}

fn malformed(path: &Path, message: impl Into<String>) -> RenderError {
    RenderError::Malformed {
        path: path.display().to_string(),
        message: message.into(),
    }
}

fn read_existing(path: &Path) -> Result<Vec<u8>, RenderError> {
    if !path.exists() {
        return Err(RenderError::Missing(path.display().to_string()));
    }
    Ok(crate::io::read_file(path)?)
}

impl Scene {
    /// Reads `charts.ply`, `layout.json` and (when present) `quads.ply` from `dir`.
    pub fn from_dir(dir: &Path) -> Result<Scene, RenderError> {
        let charts_path = dir.join("charts.ply");
        let bytes = read_existing(&charts_path)?;
        let in_file = |e: IoError| RenderError::Io(e.in_file(&charts_path));
        let soup = crate::io::read_ply(&bytes).map_err(in_file)?;
        let f = crate::io::read_ply_vertex_property(&bytes, "f").map_err(in_file)?;
        let face_chart = crate::io::read_ply_face_property(&bytes, "chart").map_err(in_file)?;
        let n = soup.positions.len();
        if f.len() != n {
            return Err(malformed(
                &charts_path,
                "vertex property f has the wrong length",
            ));
        }
        if soup.triangles.iter().flatten().any(|&v| v as usize >= n) {
            return Err(malformed(&charts_path, "a face refers to a missing vertex"));
        }
        let chart: Vec<u32> = (0..soup.triangles.len())
            .map(|t| {
                let c = face_chart.get(soup.file_face(t)).copied().unwrap_or(0.0);
                if c >= 0.0 && c.is_finite() {
                    c as u32
                } else {
                    0
                }
            })
            .collect();

        let layout_path = dir.join("layout.json");
        let text = read_existing(&layout_path)?;
        let json: serde_json::Value = serde_json::from_slice(&text)
            .map_err(|e| malformed(&layout_path, format!("not JSON: {e}")))?;
        // Sized by the layout's chart ids (capped below); chart ids of the PLY beyond them are
        // no octagons (a hostile `chart` value must not size an allocation).
        let mut octagon: Vec<bool> = Vec::new();
        let mut corners = Vec::new();
        for c in json["charts"].as_array().into_iter().flatten() {
            let id = c["id"].as_u64().unwrap_or(u64::MAX) as usize;
            if id < 1 << 30 {
                if id >= octagon.len() {
                    octagon.resize(id + 1, false);
                }
                octagon[id] = c["kind"].as_str() == Some("octagon");
            }
            for v in c["corners"].as_array().into_iter().flatten() {
                if let Some(v) = v.as_u64().filter(|&v| (v as usize) < n) {
                    corners.push(v as u32);
                }
            }
        }
        corners.sort_unstable();
        corners.dedup();
        let mut critical = Vec::new();
        for c in json["critical_points"].as_array().into_iter().flatten() {
            let Some(v) = c["vertex"].as_u64().filter(|&v| (v as usize) < n) else {
                continue;
            };
            let mark = match c["kind"].as_str() {
                Some("maximum") => Mark::Maximum,
                Some("minimum") => Mark::Minimum,
                Some("saddle") => Mark::Saddle,
                _ => continue,
            };
            critical.push((v as u32, mark));
        }
        let field_name = json["parameters"]["field"]
            .as_str()
            .unwrap_or("field")
            .to_string();

        let quads_path = dir.join("quads.ply");
        let quads = if quads_path.exists() {
            Some(read_quads(&quads_path)?)
        } else {
            None
        };
        Ok(Scene {
            positions: soup.positions,
            triangles: soup.triangles,
            f,
            field_name,
            chart,
            octagon,
            corners,
            critical,
            quads,
        })
    }

    fn is_octagon(&self, chart: u32) -> bool {
        self.octagon.get(chart as usize).copied().unwrap_or(false)
    }
}

/// Reads a polygon PLY back into polygons: the readers fan-triangulate, so every file face
/// is rebuilt from the edges its triangles do not share.
fn read_quads(path: &Path) -> Result<QuadScene, RenderError> {
    let bytes = crate::io::read_file(path)?;
    let in_file = |e: IoError| RenderError::Io(e.in_file(path));
    let soup = crate::io::read_ply(&bytes).map_err(in_file)?;
    let chart_values = crate::io::read_ply_face_property(&bytes, "chart").unwrap_or_default();
    let n = soup.positions.len();
    if soup.triangles.iter().flatten().any(|&v| v as usize >= n) {
        return Err(malformed(path, "a face refers to a missing vertex"));
    }
    let mut by_face: Vec<Vec<[u32; 3]>> = Vec::new();
    for (t, tri) in soup.triangles.iter().enumerate() {
        let f = soup.file_face(t);
        if f >= by_face.len() {
            by_face.resize(f + 1, Vec::new());
        }
        by_face[f].push(*tri);
    }
    let mut faces = Vec::with_capacity(by_face.len());
    let mut chart = Vec::with_capacity(by_face.len());
    for (fi, tris) in by_face.iter().enumerate() {
        if tris.is_empty() {
            continue;
        }
        // Directed boundary edges of the fan: those whose reverse is not in the fan.
        let mut next: HashMap<u32, u32> = HashMap::new();
        let directed: Vec<(u32, u32)> = tris
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .collect();
        let set: std::collections::HashSet<(u32, u32)> = directed.iter().copied().collect();
        for &(a, b) in &directed {
            if !set.contains(&(b, a)) {
                next.insert(a, b);
            }
        }
        let Some(&start) = next.keys().min() else {
            continue;
        };
        let mut poly = vec![start];
        let mut v = start;
        while let Some(&w) = next.get(&v) {
            if w == start || poly.len() > next.len() {
                break;
            }
            poly.push(w);
            v = w;
        }
        faces.push(poly);
        let c = chart_values.get(fi).copied().unwrap_or(0.0);
        chart.push(if c >= 0.0 && c.is_finite() {
            c as u32
        } else {
            0
        });
    }
    Ok(QuadScene {
        positions: soup.positions,
        faces,
        chart,
    })
}

const SUPERSAMPLE: usize = 2;
const BACKGROUND: Rgb = [1.0, 1.0, 1.0];
const INK: Rgb = [0.13, 0.13, 0.16];

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Area-weighted vertex normals of polygons (Newell normals of every face).
fn vertex_normals<'a>(
    positions: &[[f64; 3]],
    faces: impl Iterator<Item = &'a [u32]>,
) -> Vec<[f64; 3]> {
    let mut n = vec![[0.0; 3]; positions.len()];
    for f in faces {
        let mut fn_ = [0.0; 3];
        for i in 0..f.len() {
            let c = cross(
                positions[f[i] as usize],
                positions[f[(i + 1) % f.len()] as usize],
            );
            for k in 0..3 {
                fn_[k] += c[k];
            }
        }
        for &v in f {
            for k in 0..3 {
                n[v as usize][k] += fn_[k];
            }
        }
    }
    for v in &mut n {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if l > 0.0 {
            *v = [v[0] / l, v[1] / l, v[2] / l];
        }
    }
    n
}

/// Lighting: ambient, a key light from the upper left and a small highlight.
struct Light {
    key: [f64; 3],
    half: [f64; 3],
    toward: [f64; 3],
}

impl Light {
    fn new(cam: &Camera) -> Self {
        let key = cam.world_direction([-0.45, 0.6, 0.75]);
        let half = cam.world_direction([-0.22, 0.3, 1.0]);
        Light {
            key,
            half,
            toward: cam.toward,
        }
    }

    fn shade(&self, base: Rgb, n: [f64; 3]) -> Rgb {
        let d = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let l = d(n, n).sqrt();
        let mut n = if l > 0.0 {
            n.map(|x| x / l)
        } else {
            self.toward
        };
        if d(n, self.toward) < 0.0 {
            n = n.map(|x| -x);
        }
        let diffuse = d(n, self.key).max(0.0) as f32;
        let spec = (d(n, self.half).max(0.0) as f32).powi(40) * 0.22;
        let k = 0.42 + 0.62 * diffuse;
        base.map(|c| (c * k + spec).min(1.0))
    }
}

fn interpolate(n: &[[f64; 3]], t: [u32; 3], w: [f32; 3]) -> [f64; 3] {
    std::array::from_fn(|k| {
        w[0] as f64 * n[t[0] as usize][k]
            + w[1] as f64 * n[t[1] as usize][k]
            + w[2] as f64 * n[t[2] as usize][k]
    })
}

/// Every value's rank in `[0, 1]` (ties share the lowest rank). Colouring by rank spreads
/// the colour map evenly over the surface, whatever the distribution of the values (a
/// harmonic field with several minima is close to 0 almost everywhere).
fn ranks(f: &[f64]) -> Vec<f32> {
    let mut order: Vec<usize> = (0..f.len()).collect();
    order.sort_unstable_by(|&a, &b| f[a].total_cmp(&f[b]));
    let mut r = vec![0.0f32; f.len()];
    let d = (f.len().max(2) - 1) as f32;
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && f[order[j + 1]] == f[order[i]] {
            j += 1;
        }
        for &k in &order[i..=j] {
            r[k] = i as f32 / d;
        }
        i = j + 1;
    }
    r
}

/// Draws `text` with its top-left corner at `(x, y)`, glyph pixels `px` wide.
fn text(canvas: &mut Canvas, x: usize, y: usize, px: usize, s: &str, colour: Rgb) {
    for (i, ch) in s.chars().enumerate() {
        let rows = glyph(ch);
        for (r, bits) in rows.iter().enumerate() {
            for c in 0..5 {
                if bits & (16 >> c) == 0 {
                    continue;
                }
                for dy in 0..px {
                    for dx in 0..px {
                        let xx = x + (i * 6 + c) * px + dx;
                        let yy = y + r * px + dy;
                        if xx < canvas.size && yy < canvas.size {
                            canvas.colour[yy * canvas.size + xx] = colour;
                        }
                    }
                }
            }
        }
    }
}

/// Width in canvas pixels of `s` drawn by [`text`].
fn text_width(s: &str, px: usize) -> usize {
    (s.chars().count() * 6).saturating_sub(1) * px
}

const MAX_COLOUR: Rgb = [0.9, 0.12, 0.1];
const MIN_COLOUR: Rgb = [0.15, 0.45, 0.95];
const SADDLE_COLOUR: Rgb = [1.0, 1.0, 1.0];
const VALENCE3: Rgb = [0.15, 0.45, 0.95];
const VALENCE5: Rgb = [0.9, 0.12, 0.1];
const VALENCE_OTHER: Rgb = [0.6, 0.15, 0.75];

/// A legend entry: a disc and a label; returns the x after it.
fn legend_disc(
    canvas: &mut Canvas,
    x: usize,
    y: usize,
    px: usize,
    fill: Rgb,
    outline: Rgb,
    label: &str,
) -> usize {
    let r = 3.2 * px as f32;
    canvas.disc(
        [x as f32 + r, y as f32 + 3.5 * px as f32, f32::INFINITY],
        r,
        px as f32,
        fill,
        outline,
        0.0,
    );
    let tx = x + (2.0 * r) as usize + 4 * px;
    text(canvas, tx, y, px, label, INK);
    tx + text_width(label, px) + 10 * px
}

/// Draws one picture; returns its size and 8-bit RGB pixels.
pub fn render(scene: &Scene, picture: Picture, view: View, size: usize) -> (usize, Vec<u8>) {
    let big = size.max(16) * SUPERSAMPLE;
    let s = big as f32 / 800.0; // stroke scale: widths below are in pixels of an 800 px picture
    let (toward, up) = view.axes();
    let cam = Camera::fit(toward, up, &scene.positions, big, 0.09);
    let light = Light::new(&cam);
    let mut canvas = Canvas::new(big, BACKGROUND);
    let bias = (cam.depth_extent * 0.006) as f32;
    // Glyph pixels: 2 px at 800 px, never under 1.5 px (captions stay readable when small).
    let px = (2.0 * s).round().max(3.0) as usize;
    let marker = |canvas: &mut Canvas, p: [f64; 3], fill: Rgb, outline: Rgb, r: f32| {
        canvas.disc(cam.project(p), r * s, 1.6 * s, fill, outline, bias * 3.0);
    };
    match picture {
        Picture::Field | Picture::Charts => {
            let normals = vertex_normals(&scene.positions, scene.triangles.iter().map(|t| &t[..]));
            let screen: Vec<[f32; 3]> = scene.positions.iter().map(|&p| cam.project(p)).collect();
            let rank = ranks(&scene.f);
            let hatch = (9.0 * s).max(2.0) as usize;
            for (ti, &t) in scene.triangles.iter().enumerate() {
                let [a, b, c] = t.map(|v| screen[v as usize]);
                let chart = scene.chart.get(ti).copied().unwrap_or(0);
                let oct = scene.is_octagon(chart);
                let base = chart_colour(chart, oct);
                canvas.triangle(a, b, c, |x, y, w| {
                    let n = interpolate(&normals, t, w);
                    match picture {
                        Picture::Field => {
                            let u = w[0] * rank[t[0] as usize]
                                + w[1] * rank[t[1] as usize]
                                + w[2] * rank[t[2] as usize];
                            light.shade(viridis(u), n)
                        }
                        _ => {
                            let mut col = base;
                            if oct && ((x + y) / hatch).is_multiple_of(2) {
                                col = col.map(|v| v * 0.78);
                            }
                            light.shade(col, n)
                        }
                    }
                });
            }
            if picture == Picture::Field {
                // Iso-lines at 20 quantiles.
                let levels = 20;
                for t in &scene.triangles {
                    let v = t.map(|i| rank[i as usize] as f64 * levels as f64);
                    for k in 1..levels {
                        let l = k as f64;
                        let mut pts = Vec::with_capacity(2);
                        for e in 0..3 {
                            let (i, j) = (e, (e + 1) % 3);
                            if (v[i] < l) != (v[j] < l) {
                                let u = ((l - v[i]) / (v[j] - v[i])) as f32;
                                let (p, q) = (screen[t[i] as usize], screen[t[j] as usize]);
                                pts.push(std::array::from_fn::<f32, 3, _>(|d| {
                                    p[d] + u * (q[d] - p[d])
                                }));
                            }
                        }
                        if pts.len() == 2 {
                            canvas.line(pts[0], pts[1], 1.3 * s, INK, 0.45, bias);
                        }
                    }
                }
                for &(v, m) in &scene.critical {
                    let p = scene.positions[v as usize];
                    let (fill, outline) = match m {
                        Mark::Maximum => (MAX_COLOUR, [1.0; 3]),
                        Mark::Minimum => (MIN_COLOUR, [1.0; 3]),
                        Mark::Saddle => (SADDLE_COLOUR, INK),
                    };
                    marker(&mut canvas, p, fill, outline, 7.0);
                }
                let title = format!("field: {} (colour = rank of the value)", scene.field_name);
                text(
                    &mut canvas,
                    (14.0 * s) as usize,
                    (14.0 * s) as usize,
                    px,
                    &title,
                    INK,
                );
                let y = big - (28.0 * s) as usize;
                let mut x = (14.0 * s) as usize;
                x = legend_disc(&mut canvas, x, y, px, MAX_COLOUR, [1.0; 3], "maximum");
                x = legend_disc(&mut canvas, x, y, px, MIN_COLOUR, [1.0; 3], "minimum");
                x = legend_disc(&mut canvas, x, y, px, SADDLE_COLOUR, INK, "saddle");
                // Colour bar.
                text(&mut canvas, x, y, px, "low", INK);
                let x = x + text_width("low", px) + 4 * px;
                let w = (110.0 * s) as usize;
                let h = 7 * px;
                for dx in 0..w {
                    let c = viridis(dx as f32 / w as f32);
                    for dy in 0..h {
                        let (xx, yy) = (x + dx, y + dy);
                        if xx < big && yy < big {
                            canvas.colour[yy * big + xx] = c;
                        }
                    }
                }
                text(&mut canvas, x + w + 4 * px, y, px, "high", INK);
            } else {
                // Chart boundaries: edges between triangles of different charts.
                let mut seen: HashMap<(u32, u32), u32> =
                    HashMap::with_capacity(scene.triangles.len() * 2);
                for (ti, t) in scene.triangles.iter().enumerate() {
                    let c = scene.chart.get(ti).copied().unwrap_or(0);
                    for e in 0..3 {
                        let (a, b) = (t[e], t[(e + 1) % 3]);
                        let key = (a.min(b), a.max(b));
                        match seen.get(&key) {
                            Some(&other) if other != c => {
                                canvas.line(
                                    screen[a as usize],
                                    screen[b as usize],
                                    2.6 * s,
                                    INK,
                                    1.0,
                                    bias,
                                );
                            }
                            Some(_) => {}
                            None => {
                                seen.insert(key, c);
                            }
                        }
                    }
                }
                for &v in &scene.corners {
                    marker(&mut canvas, scene.positions[v as usize], INK, INK, 2.8);
                }
                let octagons = scene.octagon.iter().filter(|&&o| o).count();
                let quads = scene.octagon.len() - octagons;
                let title = format!(
                    "{} charts: {quads} quads, {octagons} octagons",
                    scene.octagon.len()
                );
                text(
                    &mut canvas,
                    (14.0 * s) as usize,
                    (14.0 * s) as usize,
                    px,
                    &title,
                    INK,
                );
                let y = big - (28.0 * s) as usize;
                let x = (14.0 * s) as usize;
                let x = legend_disc(
                    &mut canvas,
                    x,
                    y,
                    px,
                    chart_colour(1, false),
                    INK,
                    "quad chart",
                );
                legend_disc(
                    &mut canvas,
                    x,
                    y,
                    px,
                    chart_colour(0, true),
                    INK,
                    "octagon (at a saddle, hatched)",
                );
            }
        }
        Picture::Quads => {
            let Some(q) = &scene.quads else {
                let (n, bytes) = canvas.downsample(SUPERSAMPLE);
                return (n, bytes);
            };
            let cam = Camera::fit(toward, up, &scene.positions, big, 0.09);
            let normals = vertex_normals(&q.positions, q.faces.iter().map(|f| &f[..]));
            let screen: Vec<[f32; 3]> = q.positions.iter().map(|&p| cam.project(p)).collect();
            for (fi, f) in q.faces.iter().enumerate() {
                let chart = q.chart.get(fi).copied().unwrap_or(0);
                let base = chart_colour(chart, scene.is_octagon(chart)).map(|c| 0.45 * c + 0.55);
                for k in 1..f.len().saturating_sub(1) {
                    let t = [f[0], f[k], f[k + 1]];
                    let [a, b, c] = t.map(|v| screen[v as usize]);
                    canvas.triangle(a, b, c, |_, _, w| {
                        light.shade(base, interpolate(&normals, t, w))
                    });
                }
            }
            let mut valence = vec![0u32; q.positions.len()];
            let mut drawn = std::collections::HashSet::with_capacity(q.faces.len() * 2);
            for f in &q.faces {
                for i in 0..f.len() {
                    let (a, b) = (f[i], f[(i + 1) % f.len()]);
                    valence[a as usize] += 1;
                    if drawn.insert((a.min(b), a.max(b))) {
                        canvas.line(
                            screen[a as usize],
                            screen[b as usize],
                            1.4 * s,
                            INK,
                            0.85,
                            bias,
                        );
                    }
                }
            }
            let mut irregular = 0;
            for (v, &k) in valence.iter().enumerate() {
                if k == 0 || k == 4 {
                    continue;
                }
                irregular += 1;
                let fill = match k {
                    3 => VALENCE3,
                    5 => VALENCE5,
                    _ => VALENCE_OTHER,
                };
                marker(&mut canvas, q.positions[v], fill, [1.0; 3], 4.5);
            }
            let title = format!("{} quads, {irregular} irregular vertices", q.faces.len());
            text(
                &mut canvas,
                (14.0 * s) as usize,
                (14.0 * s) as usize,
                px,
                &title,
                INK,
            );
            let y = big - (28.0 * s) as usize;
            let x = (14.0 * s) as usize;
            let x = legend_disc(&mut canvas, x, y, px, VALENCE3, [1.0; 3], "valence 3");
            let x = legend_disc(&mut canvas, x, y, px, VALENCE5, [1.0; 3], "valence 5");
            legend_disc(&mut canvas, x, y, px, VALENCE_OTHER, [1.0; 3], "other");
        }
    }
    let label = view.name();
    text(
        &mut canvas,
        big.saturating_sub(text_width(label, px) + (14.0 * s) as usize),
        (14.0 * s) as usize,
        px,
        label,
        [0.45, 0.45, 0.5],
    );
    canvas.downsample(SUPERSAMPLE)
}

/// Encodes 8-bit RGB pixels as PNG.
pub fn encode_png(size: usize, rgb: &[u8]) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, size as u32, size as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Balanced);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(rgb).map_err(|e| e.to_string())?;
        w.finish().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Renders every picture of the output folder `dir` into it (`field-front.png`, …;
/// quad pictures only when `quads.ply` is there), `size × size` pixels; returns the files.
pub fn render_dir(dir: &Path, size: usize) -> Result<Vec<PathBuf>, RenderError> {
    use rayon::prelude::*;
    let scene = Scene::from_dir(dir)?;
    let mut jobs = Vec::new();
    for p in [Picture::Field, Picture::Charts, Picture::Quads] {
        if p == Picture::Quads && scene.quads.is_none() {
            continue;
        }
        for v in VIEWS {
            jobs.push((p, v));
        }
    }
    let encoded: Vec<(PathBuf, Result<Vec<u8>, String>)> = jobs
        .par_iter()
        .map(|&(p, v)| {
            let (n, rgb) = render(&scene, p, v, size);
            (dir.join(file_name(p, v)), encode_png(n, &rgb))
        })
        .collect();
    let mut written = Vec::with_capacity(encoded.len());
    for (path, png) in encoded {
        let bytes = png.map_err(|message| RenderError::Png {
            path: path.display().to_string(),
            message,
        })?;
        crate::io::write_bytes(&path, &bytes)?;
        written.push(path);
    }
    Ok(written)
}
