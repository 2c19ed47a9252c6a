//! Independent checker of a layout output directory (`charts.ply` + `layout.json`).
//!
//! It uses no layout-building code of the crate: only the `topchart::io` readers,
//! `TriMesh::from_soup` (closed-manifold validation and Euler characteristic) and serde_json.
//! Every chart-level computation (edge adjacency, connectivity, boundary loops, corner order,
//! T-junctions) is done here from the raw triangle indices.
//!
//! Invariants, checked in this order; [`check_layout`] returns the first violation as a
//! one-line message naming the chart id / vertex / face:
//!
//! 0. (schema, reported as invariant 1) `layout.json` parses, `format == "topchart-layout"`,
//!    `version == 1`; `input.{vertices, faces, euler_characteristic, genus}` are integers
//!    (`vertices`, `faces`, `genus` non-negative); `parameters` is an object; every critical
//!    point has an integer `vertex < input.vertices`, `kind` in `maximum|minimum|saddle`, an
//!    integer `multiplicity` (>= 1 for saddles) and a finite `value`; `reeb_graph.nodes` is an array and every
//!    arc's `lower`/`upper` index into it; `timings_s.{field, reeb, chart, t_removal, total}`
//!    are finite and `>= 0`; every chart has an integer `id`, `kind` in `quad|octagon` and
//!    `corners` an array of integers.
//! 1. `charts.ply` reads as a triangle mesh (no polygons) with a vertex property `f` (one
//!    finite value per vertex) and a face property `chart`; chart ids in `layout.json` are
//!    unique; every face's `chart` is an integer in `0..charts.len()`; every chart has a face.
//! 2. `charts.ply` is a closed, oriented, connected 2-manifold without unreferenced vertices
//!    (`TriMesh::from_soup` with default options); its Euler characteristic equals
//!    `input.euler_characteristic`, which equals `2 - 2 * input.genus`;
//!    `input.vertices <= refined vertex count`. With an input mesh (a file, or
//!    `builtin:NAME`): it is valid, `input.vertices`/`input.faces` equal its vertex/triangle
//!    counts, its Euler characteristic equals `input.euler_characteristic`, the first
//!    `input.vertices` vertices of `charts.ply` equal its vertices bitwise, and the total areas
//!    agree within `1e-9` relative.
//! 3. Each chart is a topological disk: its faces are edge-connected; its boundary (the
//!    half-edges of its faces whose opposite face is in another chart) is simple (at most one
//!    outgoing boundary half-edge per vertex); it forms exactly one loop; `V - E + F == 1`
//!    with `E = (3F + B) / 2` (B boundary half-edges).
//! 4. Corners: 4 for `quad`, 8 for `octagon`; valid vertex indices; distinct; on the chart's
//!    boundary loop; listed in the order met walking the boundary loop **in the direction of
//!    the chart's own half-edges**, i.e. counter-clockwise seen from outside with the chart on
//!    the left (any starting corner). The reverse (clockwise) order is rejected with a message
//!    saying so.
//! 5. No T-junctions: (a) every vertex where three or more charts meet, or that any chart
//!    declares a corner, is a corner of every chart incident to it (for disk charts with
//!    simple boundaries these are exactly the charts whose boundary passes through it);
//!    (b) walking each chart's boundary loop, the chart across the boundary edge changes only
//!    at corners of that chart. (b) is implied by (a) — a change of neighbour at `v` means
//!    three charts meet at `v` — and is checked anyway. Together they imply that every side
//!    (boundary path between consecutive corners) of a chart is exactly one side of exactly
//!    one neighbouring chart.
//! 6. Number of octagon charts == sum of `multiplicity` over critical points of kind `saddle`.
//!    When the layout was refined by Catmull–Clark subdivision (`"subdivided": true`; schema:
//!    then `unrefined` is an object with integers `quads`, `octagons` and an array of integers
//!    `cap_sides`; `subdivided`, when present, is a boolean), instead: there is no octagon
//!    chart; `unrefined.octagons` == the saddles (with multiplicity); `cap_sides` has one entry
//!    per critical point of kind maximum or minimum, each at least 3; and the number of charts
//!    == `4 · quads + 8 · octagons + Σ cap_sides` (a quad becomes 4 quads, an octagon 8, a cap
//!    with k sides k).
//! 7. Every triangle of `charts.ply` has area `> 1e-14 * (bounding-box diagonal)^2`.
#![allow(dead_code)]

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use serde_json::Value;
use topchart::io::{read_mesh, read_ply, read_ply_face_property, read_ply_vertex_property};
use topchart::mesh::{TriMesh, TriangleSoup};

/// Relative area tolerance between the input and the refined mesh.
pub const AREA_REL_TOL: f64 = 1e-9;
/// Zero-area threshold, relative to the squared bounding-box diagonal.
pub const ZERO_AREA_REL: f64 = 1e-14;

/// The two chart kinds of the contract.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChartKind {
    /// 4 corners.
    Quad,
    /// 8 corners (rhombus chart around a saddle).
    Octagon,
}

impl ChartKind {
    /// Number of corners a chart of this kind has.
    pub fn corner_count(self) -> usize {
        match self {
            ChartKind::Quad => 4,
            ChartKind::Octagon => 8,
        }
    }

    fn name(self) -> &'static str {
        match self {
            ChartKind::Quad => "quad",
            ChartKind::Octagon => "octagon",
        }
    }
}

/// What the checker learnt about one chart.
#[derive(Clone, Debug)]
pub struct ChartReport {
    /// Chart id.
    pub id: usize,
    /// Its kind.
    pub kind: ChartKind,
    /// Number of triangles.
    pub faces: usize,
    /// Surface area.
    pub area: f64,
    /// Number of boundary edges.
    pub boundary_edges: usize,
    /// Corners as listed in layout.json.
    pub corners: Vec<u32>,
    /// For each side (corner `i` to corner `i + 1`, cyclically): number of mesh edges.
    pub side_edges: Vec<usize>,
    /// For each side: the chart across it.
    pub side_neighbours: Vec<usize>,
}

/// The chartification a Catmull–Clark refinement started from (`unrefined` in layout.json).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unrefined {
    /// Quad charts.
    pub quads: usize,
    /// Octagon charts.
    pub octagons: usize,
    /// Sides of every cap.
    pub cap_sides: Vec<usize>,
}

/// Summary of a valid layout.
#[derive(Clone, Debug)]
pub struct LayoutReport {
    /// With `"subdivided": true`: the layout before the refinement.
    pub unrefined: Option<Unrefined>,
    /// Number of charts.
    pub charts: usize,
    /// Number of quad charts.
    pub quads: usize,
    /// Number of octagon charts.
    pub octagons: usize,
    /// Saddles counted with multiplicity.
    pub saddles: usize,
    /// Critical points (entries) of kind maximum / minimum.
    pub maxima: usize,
    /// See `maxima`.
    pub minima: usize,
    /// `input.vertices` of layout.json.
    pub input_vertices: usize,
    /// `input.faces` of layout.json.
    pub input_faces: usize,
    /// Vertices of charts.ply.
    pub refined_vertices: usize,
    /// Triangles of charts.ply.
    pub refined_faces: usize,
    /// Euler characteristic of charts.ply.
    pub euler_characteristic: i64,
    /// `input.genus`.
    pub genus: i64,
    /// Total surface area of charts.ply.
    pub total_area: f64,
    /// Smallest chart area.
    pub min_chart_area: f64,
    /// Mean chart area.
    pub mean_chart_area: f64,
    /// Largest chart area.
    pub max_chart_area: f64,
    /// Smallest triangle angle of charts.ply, in degrees.
    pub min_angle_deg: f64,
    /// Smallest triangle area of charts.ply.
    pub min_triangle_area: f64,
    /// Bounding-box diagonal of charts.ply.
    pub bbox_diagonal: f64,
    /// For every layout vertex (a corner of some chart): the number of charts meeting there.
    pub corner_valence: BTreeMap<u32, usize>,
    /// Largest value of `corner_valence`.
    pub max_corner_valence: usize,
    /// Fewest mesh edges on any chart side.
    pub min_side_edges: usize,
    /// Per chart, indexed by id.
    pub per_chart: Vec<ChartReport>,
}

impl LayoutReport {
    /// Number of layout vertices per valence (charts meeting at a corner).
    pub fn valence_histogram(&self) -> BTreeMap<usize, usize> {
        let mut h = BTreeMap::new();
        for &k in self.corner_valence.values() {
            *h.entry(k).or_insert(0) += 1;
        }
        h
    }

    /// Number of layout vertices whose valence is not 4 (irregular layout vertices).
    pub fn irregular_corners(&self) -> usize {
        self.corner_valence.values().filter(|&&k| k != 4).count()
    }
}

/// Number of charts meeting at every layout vertex of a valid layout (shortcut for
/// `check_layout(dir, None)?.corner_valence`).
pub fn corner_valences(dir: &Path) -> Result<BTreeMap<u32, usize>, String> {
    check_layout(dir, None).map(|r| r.corner_valence)
}

struct Critical {
    vertex: u64,
    kind: String,
    multiplicity: u64,
}

struct ChartSpec {
    id: u64,
    kind: ChartKind,
    corners: Vec<u64>,
}

struct Layout {
    input_vertices: u64,
    input_faces: u64,
    chi: i64,
    genus: i64,
    critical: Vec<Critical>,
    charts: Vec<ChartSpec>,
    unrefined: Option<Unrefined>,
}

fn field<'a>(v: &'a Value, key: &str, ctx: &str) -> Result<&'a Value, String> {
    v.get(key)
        .ok_or_else(|| format!("invariant 1: layout.json: {ctx} has no \"{key}\""))
}

fn uint(v: &Value, ctx: &str) -> Result<u64, String> {
    v.as_u64().ok_or_else(|| {
        format!("invariant 1: layout.json: {ctx} is not a non-negative integer (got {v})")
    })
}

fn int(v: &Value, ctx: &str) -> Result<i64, String> {
    v.as_i64()
        .ok_or_else(|| format!("invariant 1: layout.json: {ctx} is not an integer (got {v})"))
}

fn num(v: &Value, ctx: &str) -> Result<f64, String> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("invariant 1: layout.json: {ctx} is not a finite number (got {v})"))
}

fn array<'a>(v: &'a Value, ctx: &str) -> Result<&'a Vec<Value>, String> {
    v.as_array()
        .ok_or_else(|| format!("invariant 1: layout.json: {ctx} is not an array"))
}

fn parse_layout(text: &str) -> Result<Layout, String> {
    let root: Value = serde_json::from_str(text)
        .map_err(|e| format!("invariant 1: layout.json does not parse: {e}"))?;
    let format = field(&root, "format", "the root")?;
    if format.as_str() != Some("topchart-layout") {
        return Err(format!(
            "invariant 1: layout.json: format is {format}, expected \"topchart-layout\""
        ));
    }
    let version = uint(field(&root, "version", "the root")?, "version")?;
    if version != 1 {
        return Err(format!(
            "invariant 1: layout.json: version is {version}, expected 1"
        ));
    }
    let input = field(&root, "input", "the root")?;
    let input_vertices = uint(field(input, "vertices", "input")?, "input.vertices")?;
    let input_faces = uint(field(input, "faces", "input")?, "input.faces")?;
    let chi = int(
        field(input, "euler_characteristic", "input")?,
        "input.euler_characteristic",
    )?;
    let genus = int(field(input, "genus", "input")?, "input.genus")?;
    if genus < 0 {
        return Err(format!(
            "invariant 1: layout.json: input.genus is negative ({genus})"
        ));
    }
    if !field(&root, "parameters", "the root")?.is_object() {
        return Err("invariant 1: layout.json: parameters is not an object".into());
    }
    let mut critical = Vec::new();
    for (i, c) in array(
        field(&root, "critical_points", "the root")?,
        "critical_points",
    )?
    .iter()
    .enumerate()
    {
        let ctx = format!("critical_points[{i}]");
        let vertex = uint(field(c, "vertex", &ctx)?, &format!("{ctx}.vertex"))?;
        if vertex >= input_vertices {
            return Err(format!(
                "invariant 1: layout.json: {ctx}.vertex = {vertex} is not an input vertex (input.vertices = {input_vertices})"
            ));
        }
        let kind = field(c, "kind", &ctx)?
            .as_str()
            .filter(|k| matches!(*k, "maximum" | "minimum" | "saddle"))
            .ok_or_else(|| {
                format!(
                    "invariant 1: layout.json: {ctx}.kind is not \"maximum\", \"minimum\" or \"saddle\""
                )
            })?
            .to_string();
        let multiplicity = uint(
            field(c, "multiplicity", &ctx)?,
            &format!("{ctx}.multiplicity"),
        )?;
        // Saddles have multiplicity >= 1; extrema carry 0.
        if kind == "saddle" && multiplicity == 0 {
            return Err(format!(
                "invariant 1: layout.json: {ctx} is a saddle of multiplicity 0"
            ));
        }
        num(field(c, "value", &ctx)?, &format!("{ctx}.value"))?;
        critical.push(Critical {
            vertex,
            kind,
            multiplicity,
        });
    }
    let reeb = field(&root, "reeb_graph", "the root")?;
    let nodes = array(field(reeb, "nodes", "reeb_graph")?, "reeb_graph.nodes")?.len() as u64;
    for (i, a) in array(field(reeb, "arcs", "reeb_graph")?, "reeb_graph.arcs")?
        .iter()
        .enumerate()
    {
        for end in ["lower", "upper"] {
            let ctx = format!("reeb_graph.arcs[{i}]");
            let n = uint(field(a, end, &ctx)?, &format!("{ctx}.{end}"))?;
            if n >= nodes {
                return Err(format!(
                    "invariant 1: layout.json: {ctx}.{end} = {n} is not a node (there are {nodes})"
                ));
            }
        }
    }
    let timings = field(&root, "timings_s", "the root")?;
    for key in ["field", "reeb", "chart", "t_removal", "total"] {
        let t = num(
            field(timings, key, "timings_s")?,
            &format!("timings_s.{key}"),
        )?;
        if t < 0.0 {
            return Err(format!(
                "invariant 1: layout.json: timings_s.{key} is negative ({t})"
            ));
        }
    }
    let mut charts = Vec::new();
    for (i, c) in array(field(&root, "charts", "the root")?, "charts")?
        .iter()
        .enumerate()
    {
        let ctx = format!("charts[{i}]");
        let id = uint(field(c, "id", &ctx)?, &format!("{ctx}.id"))?;
        let kind = match field(c, "kind", &ctx)?.as_str() {
            Some("quad") => ChartKind::Quad,
            Some("octagon") => ChartKind::Octagon,
            _ => {
                return Err(format!(
                    "invariant 1: layout.json: chart {id} ({ctx}): kind is not \"quad\" or \"octagon\""
                ));
            }
        };
        let corners = array(field(c, "corners", &ctx)?, &format!("{ctx}.corners"))?
            .iter()
            .enumerate()
            .map(|(j, v)| uint(v, &format!("chart {id} ({ctx}).corners[{j}]")))
            .collect::<Result<Vec<u64>, String>>()?;
        charts.push(ChartSpec { id, kind, corners });
    }
    let subdivided = match root.get("subdivided") {
        None => false,
        Some(v) => v.as_bool().ok_or_else(|| {
            format!("invariant 1: layout.json: subdivided is not a boolean (got {v})")
        })?,
    };
    let unrefined = if subdivided {
        let u = field(&root, "unrefined", "the root (subdivided: true)")?;
        let count = |key: &str| -> Result<usize, String> {
            Ok(uint(field(u, key, "unrefined")?, &format!("unrefined.{key}"))? as usize)
        };
        let cap_sides = array(field(u, "cap_sides", "unrefined")?, "unrefined.cap_sides")?
            .iter()
            .enumerate()
            .map(|(j, v)| uint(v, &format!("unrefined.cap_sides[{j}]")).map(|k| k as usize))
            .collect::<Result<Vec<usize>, String>>()?;
        Some(Unrefined {
            quads: count("quads")?,
            octagons: count("octagons")?,
            cap_sides,
        })
    } else {
        None
    };
    Ok(Layout {
        input_vertices,
        input_faces,
        chi,
        genus,
        critical,
        charts,
        unrefined,
    })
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

fn tri_area(p: &[[f64; 3]], t: [u32; 3]) -> f64 {
    let [a, b, c] = t.map(|v| p[v as usize]);
    0.5 * norm(cross(sub(b, a), sub(c, a)))
}

fn total_area(p: &[[f64; 3]], tris: &[[u32; 3]]) -> f64 {
    tris.iter().map(|&t| tri_area(p, t)).sum()
}

fn read_bytes(path: &Path) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("invariant 1: cannot read {}: {e}", path.display()))
}

/// Read the input mesh: a mesh file, or `builtin:NAME` (a shape of `topchart::mesh::shapes`).
fn read_input(input: &Path) -> Result<TriangleSoup, String> {
    let s = input.to_string_lossy();
    if let Some(name) = s.strip_prefix("builtin:") {
        return topchart::mesh::shapes::builtin(name)
            .ok_or_else(|| format!("invariant 2: unknown builtin input mesh {name:?}"));
    }
    read_mesh(input).map_err(|e| format!("invariant 2: cannot read input mesh: {e}"))
}

/// Check the layout output directory `dir` (files `charts.ply`, `layout.json`) against the
/// contract; `input` is the input mesh (file or `builtin:NAME`) for the input-preservation
/// checks. Returns the first violated invariant as a one-line message.
pub fn check_layout(dir: &Path, input: Option<&Path>) -> Result<LayoutReport, String> {
    // ---- Invariant 1: files read, chart ids.
    let layout_text = String::from_utf8(read_bytes(&dir.join("layout.json"))?)
        .map_err(|_| "invariant 1: layout.json is not UTF-8".to_string())?;
    let layout = parse_layout(&layout_text)?;
    let ply = read_bytes(&dir.join("charts.ply"))?;
    let soup = read_ply(&ply).map_err(|e| format!("invariant 1: charts.ply: {e}"))?;
    let nv = soup.positions.len();
    let nf = soup.triangles.len();
    let f = read_ply_vertex_property(&ply, "f")
        .map_err(|e| format!("invariant 1: charts.ply: vertex property f: {e}"))?;
    if f.len() != nv {
        return Err(format!(
            "invariant 1: charts.ply: {} values of f for {nv} vertices",
            f.len()
        ));
    }
    if let Some(v) = f.iter().position(|x| !x.is_finite()) {
        return Err(format!(
            "invariant 1: charts.ply: f of vertex {v} is not finite ({})",
            f[v]
        ));
    }
    let face_chart = read_ply_face_property(&ply, "chart")
        .map_err(|e| format!("invariant 1: charts.ply: face property chart: {e}"))?;
    if let Some(t) = (0..nf).find(|&t| soup.file_face(t) != t) {
        return Err(format!(
            "invariant 1: charts.ply: face {} is not a triangle",
            soup.file_face(t)
        ));
    }
    if face_chart.len() != nf {
        return Err(format!(
            "invariant 1: charts.ply: {} faces but {} triangles (face {} is not a triangle)",
            face_chart.len(),
            nf,
            nf.min(face_chart.len())
        ));
    }
    let nc = layout.charts.len();
    // Position in layout.charts of each id.
    let mut spec_of: Vec<usize> = vec![usize::MAX; nc];
    {
        let mut seen: HashMap<u64, usize> = HashMap::new();
        for (i, c) in layout.charts.iter().enumerate() {
            if let Some(j) = seen.insert(c.id, i) {
                return Err(format!(
                    "invariant 1: duplicate chart id {} (charts[{j}] and charts[{i}])",
                    c.id
                ));
            }
        }
    }
    let mut chart_of = Vec::with_capacity(nf);
    for (t, &c) in face_chart.iter().enumerate() {
        if !(c >= 0.0 && c.fract() == 0.0 && c < nc as f64) {
            return Err(format!(
                "invariant 1: face {t} has chart {c}, not an id in 0..{nc}"
            ));
        }
        chart_of.push(c as u32);
    }
    let mut faces_of: Vec<Vec<u32>> = vec![Vec::new(); nc];
    for (t, &c) in chart_of.iter().enumerate() {
        faces_of[c as usize].push(t as u32);
    }
    for (i, c) in layout.charts.iter().enumerate() {
        let id = c.id as usize;
        if c.id >= nc as u64 || faces_of[id].is_empty() {
            return Err(format!("invariant 1: chart {} has no faces", c.id));
        }
        spec_of[id] = i;
    }

    // ---- Invariant 2: closed oriented manifold, Euler characteristic, input preservation.
    let (mesh, info) =
        TriMesh::from_soup(&soup).map_err(|e| format!("invariant 2: charts.ply: {e}"))?;
    if info.unreferenced_vertices > 0 {
        let mut used = vec![false; nv];
        for &v in &info.vertex_to_file {
            if let Some(u) = used.get_mut(v as usize) {
                *u = true;
            }
        }
        let v = used.iter().position(|&u| !u).unwrap_or(0);
        return Err(format!(
            "invariant 2: charts.ply: vertex {v} is referenced by no face ({} such vertices)",
            info.unreferenced_vertices
        ));
    }
    let chi = mesh.euler_characteristic();
    if chi != layout.chi {
        return Err(format!(
            "invariant 2: Euler characteristic of charts.ply is {chi}, input.euler_characteristic is {}",
            layout.chi
        ));
    }
    if layout.chi != 2 - 2 * layout.genus {
        return Err(format!(
            "invariant 2: input.euler_characteristic {} != 2 - 2 * genus ({})",
            layout.chi, layout.genus
        ));
    }
    let n_in = layout.input_vertices as usize;
    if n_in > nv {
        return Err(format!(
            "invariant 2: input.vertices = {n_in} but charts.ply has only {nv} vertices"
        ));
    }
    let area = total_area(&soup.positions, &soup.triangles);
    if let Some(input) = input {
        let in_soup = read_input(input)?;
        let (in_mesh, _) = TriMesh::from_soup(&in_soup)
            .map_err(|e| format!("invariant 2: input mesh is invalid: {e}"))?;
        if in_mesh.vertex_count() != n_in || in_mesh.face_count() != layout.input_faces as usize {
            return Err(format!(
                "invariant 2: input mesh has {} vertices and {} faces, layout.json says {n_in} and {}",
                in_mesh.vertex_count(),
                in_mesh.face_count(),
                layout.input_faces
            ));
        }
        if in_mesh.euler_characteristic() != layout.chi {
            return Err(format!(
                "invariant 2: input mesh has Euler characteristic {}, layout.json says {}",
                in_mesh.euler_characteristic(),
                layout.chi
            ));
        }
        for (v, (a, b)) in in_mesh.positions().iter().zip(&soup.positions).enumerate() {
            if a.map(f64::to_bits) != b.map(f64::to_bits) {
                return Err(format!(
                    "invariant 2: charts.ply vertex {v} is {b:?}, input vertex {v} is {a:?}"
                ));
            }
        }
        let in_area = total_area(in_mesh.positions(), &in_mesh.face_indices());
        let rel = (area - in_area).abs() / in_area.abs().max(f64::MIN_POSITIVE);
        if rel.is_nan() || rel > AREA_REL_TOL {
            return Err(format!(
                "invariant 2: total area of charts.ply {area} differs from the input's {in_area} by {rel:e} relative (> {AREA_REL_TOL:e})"
            ));
        }
    }

    // Directed edge -> face (the mesh is a closed oriented manifold, so each exists once).
    let mut edge_face: HashMap<(u32, u32), u32> = HashMap::with_capacity(3 * nf);
    for (t, tri) in soup.triangles.iter().enumerate() {
        for k in 0..3 {
            edge_face.insert((tri[k], tri[(k + 1) % 3]), t as u32);
        }
    }
    let across = |a: u32, b: u32| -> Result<u32, String> {
        edge_face.get(&(b, a)).copied().ok_or_else(|| {
            format!("invariant 2: charts.ply: edge {a}-{b} has no opposite half-edge")
        })
    };

    // ---- Invariant 3: charts are disks.
    struct Boundary {
        /// Loop vertices; edge i goes from verts[i] to verts[(i + 1) % len].
        verts: Vec<u32>,
        /// Chart across edge i.
        nbr: Vec<u32>,
    }
    let mut boundaries: Vec<Boundary> = Vec::with_capacity(nc);
    let mut chart_area = vec![0.0; nc];
    let mut stamp = vec![u32::MAX; nv];
    let mut visited = vec![false; nf];
    for c in 0..nc {
        let faces = &faces_of[c];
        let id = c as u32;
        // Edge-connectivity by breadth-first search.
        let mut queue = vec![faces[0]];
        visited[faces[0] as usize] = true;
        let mut reached = 1;
        while let Some(t) = queue.pop() {
            let tri = soup.triangles[t as usize];
            for k in 0..3 {
                let u = across(tri[k], tri[(k + 1) % 3])?;
                if chart_of[u as usize] == id && !visited[u as usize] {
                    visited[u as usize] = true;
                    reached += 1;
                    queue.push(u);
                }
            }
        }
        if reached != faces.len() {
            let other = faces
                .iter()
                .find(|&&t| !visited[t as usize])
                .copied()
                .unwrap_or(0);
            return Err(format!(
                "invariant 3: chart {c} is not edge-connected: face {} and face {other} are in different pieces ({reached} of its {} faces reachable from the first)",
                faces[0],
                faces.len()
            ));
        }
        // Boundary half-edges, vertex and face counts.
        let mut out: HashMap<u32, (u32, u32)> = HashMap::new();
        let mut v_count = 0i64;
        for &t in faces {
            let tri = soup.triangles[t as usize];
            chart_area[c] += tri_area(&soup.positions, tri);
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if stamp[a as usize] != id {
                    stamp[a as usize] = id;
                    v_count += 1;
                }
                let u = across(a, b)?;
                let nb = chart_of[u as usize];
                if nb != id && out.insert(a, (b, nb)).is_some() {
                    return Err(format!(
                        "invariant 3: chart {c} is not a disk: its boundary passes through vertex {a} more than once"
                    ));
                }
            }
        }
        if out.is_empty() {
            return Err(format!(
                "invariant 3: chart {c} is not a disk: it has no boundary (it covers the whole surface)"
            ));
        }
        // Trace loops from the smallest boundary vertex (deterministic).
        let b_count = out.len();
        let mut starts: Vec<u32> = out.keys().copied().collect();
        starts.sort_unstable();
        let mut on_loop: HashMap<u32, usize> = HashMap::with_capacity(b_count);
        let mut loops = 0;
        let mut first = Boundary {
            verts: Vec::new(),
            nbr: Vec::new(),
        };
        for &s in &starts {
            if on_loop.contains_key(&s) {
                continue;
            }
            loops += 1;
            let mut v = s;
            loop {
                on_loop.insert(v, loops);
                let Some(&(w, nb)) = out.get(&v) else {
                    return Err(format!(
                        "invariant 3: chart {c}: boundary stops at vertex {v}"
                    ));
                };
                if loops == 1 {
                    first.verts.push(v);
                    first.nbr.push(nb);
                }
                v = w;
                if v == s {
                    break;
                }
                if on_loop.contains_key(&v) {
                    return Err(format!(
                        "invariant 3: chart {c}: boundary is not a simple loop at vertex {v}"
                    ));
                }
            }
        }
        if loops != 1 {
            let other = starts
                .iter()
                .find(|v| on_loop.get(v) != Some(&1))
                .copied()
                .unwrap_or(0);
            return Err(format!(
                "invariant 3: chart {c} is not a disk: it has {loops} boundary loops (vertex {} and vertex {other} are on different loops)",
                first.verts[0]
            ));
        }
        let f_count = faces.len() as i64;
        let e2 = 3 * f_count + b_count as i64;
        let euler = v_count - e2 / 2 + f_count;
        if e2 % 2 != 0 || euler != 1 {
            return Err(format!(
                "invariant 3: chart {c} is not a disk: V - E + F = {v_count} - {} + {f_count} = {euler}, expected 1",
                e2 / 2
            ));
        }
        boundaries.push(first);
    }

    // ---- Invariant 4: corners.
    let mut corner_pos: Vec<Vec<usize>> = Vec::with_capacity(nc);
    for c in 0..nc {
        let spec = &layout.charts[spec_of[c]];
        let want = spec.kind.corner_count();
        if spec.corners.len() != want {
            return Err(format!(
                "invariant 4: chart {c} ({}) has {} corners, expected {want}",
                spec.kind.name(),
                spec.corners.len()
            ));
        }
        let b = &boundaries[c];
        let pos_of: HashMap<u32, usize> =
            b.verts.iter().enumerate().map(|(i, &v)| (v, i)).collect();
        let mut pos = Vec::with_capacity(want);
        for (j, &v) in spec.corners.iter().enumerate() {
            if v >= nv as u64 {
                return Err(format!(
                    "invariant 4: chart {c}: corner {j} is vertex {v}, not a vertex of charts.ply ({nv} vertices)"
                ));
            }
            if let Some(k) = spec.corners[..j].iter().position(|&u| u == v) {
                return Err(format!(
                    "invariant 4: chart {c}: corners {k} and {j} are both vertex {v}"
                ));
            }
            let p = *pos_of.get(&(v as u32)).ok_or_else(|| {
                format!(
                    "invariant 4: chart {c}: corner {j} (vertex {v}) is not on the chart's boundary"
                )
            })?;
            pos.push(p);
        }
        let len = b.verts.len();
        let rel: Vec<usize> = pos.iter().map(|&p| (p + len - pos[0]) % len).collect();
        if let Some(j) = (1..want).find(|&j| rel[j] <= rel[j - 1]) {
            // rel[0] == 0 and the corners are distinct: the reverse order is rel decreasing.
            let reversed = (2..want).all(|j| rel[j] < rel[j - 1]);
            if reversed {
                return Err(format!(
                    "invariant 4: chart {c}: corners are listed clockwise; they must follow the boundary counter-clockwise seen from outside (the direction of the chart's own half-edges)"
                ));
            }
            return Err(format!(
                "invariant 4: chart {c}: corners out of boundary order: corner {j} (vertex {}) is met before corner {} (vertex {}) walking the boundary counter-clockwise (direction of the chart's half-edges) from corner 0",
                spec.corners[j],
                j - 1,
                spec.corners[j - 1]
            ));
        }
        corner_pos.push(pos);
    }

    // ---- Invariant 5: no T-junctions.
    // Charts whose boundary passes through each boundary vertex.
    let mut charts_at: HashMap<u32, Vec<u32>> = HashMap::new();
    for (c, b) in boundaries.iter().enumerate() {
        for &v in &b.verts {
            charts_at.entry(v).or_default().push(c as u32);
        }
    }
    let is_corner = |c: usize, v: u32| {
        layout.charts[spec_of[c]]
            .corners
            .iter()
            .any(|&u| u == u64::from(v))
    };
    let mut declared: BTreeMap<u32, usize> = BTreeMap::new();
    for (c, &i) in spec_of.iter().enumerate() {
        for &v in &layout.charts[i].corners {
            declared.entry(v as u32).or_insert(c);
        }
    }
    let mut junctions: Vec<u32> = charts_at
        .iter()
        .filter(|(v, cs)| cs.len() >= 3 || declared.contains_key(v))
        .map(|(&v, _)| v)
        .collect();
    junctions.sort_unstable();
    for &v in &junctions {
        let cs = &charts_at[&v];
        for &c in cs {
            if !is_corner(c as usize, v) {
                let list: Vec<String> = cs.iter().map(u32::to_string).collect();
                let why = match declared.get(&v) {
                    Some(d) => format!("declared a corner by chart {d}"),
                    None => format!("{} charts meet there", cs.len()),
                };
                return Err(format!(
                    "invariant 5: T-junction at vertex {v}: charts {} meet there ({why}) but it is not a corner of chart {c}",
                    list.join(", ")
                ));
            }
        }
    }
    for (c, b) in boundaries.iter().enumerate() {
        let len = b.verts.len();
        for i in 0..len {
            let prev = b.nbr[(i + len - 1) % len];
            if prev != b.nbr[i] && !is_corner(c, b.verts[i]) {
                return Err(format!(
                    "invariant 5: T-junction on chart {c}: the neighbouring chart changes from {prev} to {} at boundary vertex {}, which is not a corner of chart {c}",
                    b.nbr[i], b.verts[i]
                ));
            }
        }
    }

    // ---- Invariant 6: octagons vs saddles.
    let octagons = layout
        .charts
        .iter()
        .filter(|c| c.kind == ChartKind::Octagon)
        .count();
    let saddles: u64 = layout
        .critical
        .iter()
        .filter(|c| c.kind == "saddle")
        .map(|c| c.multiplicity)
        .sum();
    match &layout.unrefined {
        None => {
            if octagons as u64 != saddles {
                return Err(format!(
                    "invariant 6: {octagons} octagon charts but {saddles} saddles (with multiplicity)"
                ));
            }
        }
        Some(u) => {
            if octagons != 0 {
                return Err(format!(
                    "invariant 6: the layout is subdivided but has {octagons} octagon charts"
                ));
            }
            if u.octagons as u64 != saddles {
                return Err(format!(
                    "invariant 6: {} octagon charts before the subdivision but {saddles} saddles (with multiplicity)",
                    u.octagons
                ));
            }
            let extrema = layout
                .critical
                .iter()
                .filter(|c| c.kind == "maximum" || c.kind == "minimum")
                .count();
            if u.cap_sides.len() != extrema {
                return Err(format!(
                    "invariant 6: {} caps before the subdivision but {extrema} extrema",
                    u.cap_sides.len()
                ));
            }
            if let Some((i, &k)) = u.cap_sides.iter().enumerate().find(|(_, k)| **k < 3) {
                return Err(format!(
                    "invariant 6: cap {i} had {k} sides before the subdivision (needs at least 3)"
                ));
            }
            let want = 4 * u.quads + 8 * u.octagons + u.cap_sides.iter().sum::<usize>();
            if nc != want {
                return Err(format!(
                    "invariant 6: {nc} charts after the subdivision of {} quads, {} octagons and caps with {:?} sides (expected {want})",
                    u.quads, u.octagons, u.cap_sides
                ));
            }
        }
    }

    // ---- Invariant 7: no zero-area triangle; triangle quality.
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &soup.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let diag = norm(sub(hi, lo));
    let threshold = ZERO_AREA_REL * diag * diag;
    let mut min_area = f64::INFINITY;
    let mut min_angle = f64::INFINITY;
    for (t, &tri) in soup.triangles.iter().enumerate() {
        let a = tri_area(&soup.positions, tri);
        if a.is_nan() || a <= threshold {
            return Err(format!(
                "invariant 7: face {t} (chart {}) has zero area: {a:e} <= {ZERO_AREA_REL:e} * diagonal^2 = {threshold:e}",
                chart_of[t]
            ));
        }
        min_area = min_area.min(a);
        let p = tri.map(|v| soup.positions[v as usize]);
        for k in 0..3 {
            let u = sub(p[(k + 1) % 3], p[k]);
            let w = sub(p[(k + 2) % 3], p[k]);
            min_angle = min_angle.min(norm(cross(u, w)).atan2(dot(u, w)).to_degrees());
        }
    }

    // ---- Report.
    let mut corner_valence = BTreeMap::new();
    for &v in declared.keys() {
        corner_valence.insert(v, charts_at.get(&v).map_or(0, Vec::len));
    }
    let mut per_chart = Vec::with_capacity(nc);
    for c in 0..nc {
        let spec = &layout.charts[spec_of[c]];
        let b = &boundaries[c];
        let len = b.verts.len();
        let pos = &corner_pos[c];
        let k = pos.len();
        let side_edges = (0..k)
            .map(|j| {
                let d = (pos[(j + 1) % k] + len - pos[j]) % len;
                if d == 0 { len } else { d }
            })
            .collect();
        let side_neighbours = pos.iter().map(|&p| b.nbr[p] as usize).collect();
        per_chart.push(ChartReport {
            id: c,
            kind: spec.kind,
            faces: faces_of[c].len(),
            area: chart_area[c],
            boundary_edges: len,
            corners: spec.corners.iter().map(|&v| v as u32).collect(),
            side_edges,
            side_neighbours,
        });
    }
    let count_kind = |k: &str| layout.critical.iter().filter(|c| c.kind == k).count();
    Ok(LayoutReport {
        unrefined: layout.unrefined.clone(),
        charts: nc,
        quads: nc - octagons,
        octagons,
        saddles: saddles as usize,
        maxima: count_kind("maximum"),
        minima: count_kind("minimum"),
        input_vertices: n_in,
        input_faces: layout.input_faces as usize,
        refined_vertices: nv,
        refined_faces: nf,
        euler_characteristic: chi,
        genus: layout.genus,
        total_area: area,
        min_chart_area: chart_area.iter().copied().fold(f64::INFINITY, f64::min),
        mean_chart_area: chart_area.iter().sum::<f64>() / nc.max(1) as f64,
        max_chart_area: chart_area.iter().copied().fold(0.0, f64::max),
        min_angle_deg: min_angle,
        min_triangle_area: min_area,
        bbox_diagonal: diag,
        max_corner_valence: corner_valence.values().copied().max().unwrap_or(0),
        corner_valence,
        min_side_edges: per_chart
            .iter()
            .flat_map(|c| c.side_edges.iter().copied())
            .min()
            .unwrap_or(0),
        per_chart,
    })
}
