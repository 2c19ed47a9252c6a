//! The stages glued together: load and validate, compute the field, simplify, find critical
//! points and the Reeb graph, and write the results. The CLI is a thin shell over this.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::field::laplacian::laplacian;
use crate::field::{
    Anchor, ExtremaRule, Field, FieldError, FieldKind, FieldOptions, SimpleFunction,
    compute_field_prepared, prepare_field_with, prepares_grounded,
};
use crate::io::{IoError, PlyOut, PlyValues};
use crate::mesh::{BuildInfo, InvalidMesh, MeshStats, TriMesh, TriangleSoup, shapes, soup_stats};
use crate::topology::critical::{self, CriticalPoint};
use crate::topology::{ReebError, ReebGraph, SimplifyReport, simplify};

/// Everything that can go wrong in the pipeline.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed.
    #[error("{0}")]
    Io(#[from] IoError),
    /// The input mesh is not a closed connected oriented 2-manifold.
    #[error("{0}")]
    Invalid(#[from] InvalidMesh),
    /// The field could not be computed.
    #[error("{0}")]
    Field(#[from] FieldError),
    /// The Reeb graph could not be computed.
    #[error("{0}")]
    Reeb(#[from] ReebError),
    /// The chartification failed.
    #[error("{0}")]
    Layout(#[from] crate::chart::LayoutError),
    /// Quad meshing failed.
    #[error("{0}")]
    Quad(#[from] crate::quad::QuadError),
    /// Rendering the pictures failed.
    #[error("{0}")]
    Render(#[from] crate::render::RenderError),
    /// An unknown `builtin:` shape.
    #[error("unknown built-in mesh '{0}' (known: {known})", known = shapes::BUILTIN_NAMES.join(", "))]
    UnknownBuiltin(String),
    /// The output directory exists and holds results.
    #[error("output directory {0} already holds results; pass --force to overwrite")]
    OutputExists(String),
    /// A layout folder (`charts.ply` + `layout.json`) cannot be read as a layout.
    #[error("{path}: {problem}")]
    LayoutFile {
        /// The file.
        path: String,
        /// What is wrong.
        problem: String,
    },
    /// Creating the output directory failed.
    #[error("cannot create output directory {path}: {error}")]
    OutputDir {
        /// The directory.
        path: String,
        /// The OS error.
        error: std::io::Error,
    },
}

impl Error {
    /// Whether the error is the input's fault (exit code 2) rather than ours (1).
    pub fn is_input_error(&self) -> bool {
        match self {
            Error::Io(_) | Error::Invalid(_) | Error::UnknownBuiltin(_) => true,
            Error::Field(e) => !matches!(e, FieldError::Solver(_)),
            // A degenerate field (the user's choice of function) is the input's fault.
            Error::Layout(crate::chart::LayoutError::DegenerateField { .. }) => true,
            Error::Reeb(_) | Error::Layout(_) => false,
            Error::Quad(e) => matches!(
                e,
                crate::quad::QuadError::Option(_) | crate::quad::QuadError::TooMany { .. }
            ),
            Error::OutputExists(_) | Error::OutputDir { .. } | Error::LayoutFile { .. } => true,
            Error::Render(e) => !matches!(e, crate::render::RenderError::Png { .. }),
        }
    }
}

/// Reads a soup from a path, or makes a built-in shape for `builtin:NAME`.
pub fn load_soup(spec: &str) -> Result<TriangleSoup, Error> {
    if let Some(name) = spec.strip_prefix("builtin:") {
        return shapes::builtin(name).ok_or_else(|| Error::UnknownBuiltin(name.to_string()));
    }
    Ok(crate::io::read_mesh(Path::new(spec))?)
}

/// A loaded, validated input.
#[derive(Debug, Clone)]
pub struct Input {
    /// The mesh.
    pub mesh: TriMesh,
    /// Construction details (dropped vertices, renumbering).
    pub info: BuildInfo,
    /// Input statistics.
    pub stats: MeshStats,
}

/// Loads and validates an input (optionally keeping only its largest component).
pub fn load(spec: &str, largest_component: bool) -> Result<Input, Error> {
    let mut soup = load_soup(spec)?;
    if largest_component && let Some(s) = TriMesh::largest_component(&soup) {
        soup = s;
    }
    let (stats, analysis) = soup_stats(&soup);
    let (mesh, info) = TriMesh::from_analysis(&soup, &analysis, Default::default())?;
    Ok(Input { mesh, info, stats })
}

/// `cfg` with the vertex numbers it holds read as positions in the input file (what the CLI
/// documents) turned into vertex numbers of the built mesh, which drops vertices no face
/// uses (and, with `--largest-component`, the other components'): vertex anchors of
/// `--max`/`--min`, and a user field with one value per file vertex (one value per mesh
/// vertex is accepted as it is). A dropped or missing file vertex is an error naming it.
pub fn in_mesh_numbering(cfg: &FieldConfig, info: &BuildInfo) -> Result<FieldConfig, Error> {
    let n_mesh = info.vertex_to_file.len();
    let n_file = n_mesh + info.unreferenced_vertices;
    if n_file == n_mesh {
        return Ok(cfg.clone());
    }
    let mut to_mesh = vec![u32::MAX; n_file];
    for (m, &f) in info.vertex_to_file.iter().enumerate() {
        if let Some(slot) = to_mesh.get_mut(f as usize) {
            *slot = m as u32;
        }
    }
    let map = |a: &Anchor| -> Result<Anchor, Error> {
        match *a {
            Anchor::Vertex(v) => match to_mesh.get(v) {
                None => Err(Error::Field(FieldError::NoSuchVertex {
                    vertex: v,
                    count: n_file,
                })),
                Some(&u32::MAX) => Err(Error::Field(FieldError::UnusedVertex { vertex: v })),
                Some(&m) => Ok(Anchor::Vertex(m as usize)),
            },
            p @ Anchor::Point(_) => Ok(p),
        }
    };
    let mut out = cfg.clone();
    out.field.maxima = cfg.field.maxima.iter().map(map).collect::<Result<_, _>>()?;
    out.field.minima = cfg.field.minima.iter().map(map).collect::<Result<_, _>>()?;
    if let FieldKind::Values(v) = &cfg.field.kind
        && v.len() == n_file
    {
        out.field.kind = FieldKind::Values(
            info.vertex_to_file
                .iter()
                .map(|&f| v.get(f as usize).copied().unwrap_or(f64::NAN))
                .collect(),
        );
    }
    Ok(out)
}

/// [`topology`] of a loaded input, with the vertex numbers of `cfg` read as file positions
/// ([`in_mesh_numbering`]).
pub fn topology_of(input: &Input, cfg: &FieldConfig) -> Result<Topology, Error> {
    topology(&input.mesh, &in_mesh_numbering(cfg, &input.info)?)
}

/// Field stage options: the field and its simplification.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FieldConfig {
    /// The field.
    pub field: FieldOptions,
    /// Persistence threshold relative to the range of f; `None` uses the default
    /// ([`default_persistence`]).
    pub persistence: Option<f64>,
}

impl FieldConfig {
    /// The persistence threshold in effect: the one given, else [`default_persistence`].
    pub fn persistence_or_default(&self) -> f64 {
        self.persistence
            .unwrap_or_else(|| default_persistence(&self.field.kind))
    }
}

/// Default persistence threshold: 0 (off) for harmonic fields, which have exactly their
/// chosen extrema (the default Laplacian keeps the maximum principle); 1% for every other
/// field: height, eigen, distance and user fields carry noise, and bi-harmonic fields have no
/// maximum principle — they overshoot their constraints and grow extremum–saddle pairs a
/// ten-millionth of the range apart (a generated genus-1 case, property seed 7478, had five
/// such minima and failed as a degenerate field).
pub fn default_persistence(kind: &FieldKind) -> f64 {
    if *kind == FieldKind::Harmonic {
        0.0
    } else {
        0.01
    }
}

/// Result of the field and topology stages.
#[derive(Clone, Debug)]
pub struct Topology {
    /// The computed field (before simplification).
    pub field: Field,
    /// The simple (simplified, tie-broken) function used by every later stage.
    pub function: SimpleFunction,
    /// What simplification did, if it ran.
    pub simplification: Option<SimplifyReport>,
    /// Critical points in ascending order.
    pub critical_points: Vec<CriticalPoint>,
    /// The Reeb graph.
    pub reeb: ReebGraph,
    /// Seconds spent computing the field (including simplification).
    pub field_seconds: f64,
    /// Seconds spent on critical points and the Reeb graph.
    pub reeb_seconds: f64,
}

/// The field options with [`ExtremaRule::Tips`] resolved: when a harmonic or bi-harmonic
/// field has no extrema given, the maximum goes on the most prominent protrusion tip and
/// minima on the other tips; with fewer than two tips the options are returned unchanged
/// (the field then uses the diameter rule).
pub fn resolve_extrema(mesh: &TriMesh, opts: &FieldOptions) -> FieldOptions {
    let mut o = opts.clone();
    if let ExtremaRule::Tips {
        max_tips,
        prominence,
    } = opts.extrema
        && opts.kind.uses_extrema()
        && opts.needs_default_extrema()
    {
        let tips = crate::topology::tips::protrusion_tips(
            mesh,
            &crate::topology::tips::TipOptions {
                max_tips,
                prominence,
                ..Default::default()
            },
        );
        if std::env::var_os("TOPCHART_DEBUG").is_some() {
            eprintln!("tips: {tips:?}");
        }
        if tips.len() >= 2 {
            o.maxima = vec![Anchor::Vertex(tips[0].vertex.idx())];
            o.minima = tips[1..]
                .iter()
                .map(|t| Anchor::Vertex(t.vertex.idx()))
                .collect();
        }
    }
    o
}

/// Computes field, critical points and Reeb graph.
pub fn topology(mesh: &TriMesh, cfg: &FieldConfig) -> Result<Topology, Error> {
    crate::parallel::on_pool(|| topology_here(mesh, cfg))
}

/// [`topology`] on the calling thread.
fn topology_here(mesh: &TriMesh, cfg: &FieldConfig) -> Result<Topology, Error> {
    let t0 = Instant::now();
    // The tips (sequential graph searches) on one core, the Laplacian and its fill-reducing
    // ordering (which do not depend on where the extrema go) on the other. Where the
    // preparation factors the grounded Laplacian, the tips' core computes the weights first:
    // the preparation begins with the ordering and symbolic analysis, which need only the
    // connectivity, and takes the weights from here at the numeric factorization. (Elsewhere
    // it needs them at once and computes them itself.)
    let overlap = prepares_grounded(&cfg.field, mesh.vertex_count());
    let (weights_out, weights_in) = std::sync::mpsc::sync_channel(1);
    let (opts, prep) = rayon::join(
        // The diameter rule too (no tips, or `--extrema diameter`), so that its graph
        // searches also run beside the preparation.
        move || {
            if overlap {
                // A send fails only when the preparation is gone (it needs no weights).
                let _ = weights_out.send(laplacian(mesh, cfg.field.laplacian));
            }
            drop(weights_out);
            resolve_extrema(mesh, &cfg.field).with_diameter_extrema(mesh)
        },
        move || {
            prepare_field_with(mesh, &cfg.field, || match weights_in.recv() {
                Ok(l) => Ok(l?),
                // Not sent (no overlap, or the other side panicked): computed here.
                Err(_) => Ok(laplacian(mesh, cfg.field.laplacian)?),
            })
        },
    );
    // A failed preparation is redone (and its error reported) after the constraints'.
    let field = compute_field_prepared(mesh, &opts, prep.ok().flatten())?;
    let eps = cfg.persistence_or_default();
    let (function, simplification) = simplified(mesh, &field, eps);
    let field_seconds = t0.elapsed().as_secs_f64();
    topology_of_field(mesh, field, function, simplification, field_seconds)
}

/// The simple function of `field`, simplified at persistence `eps` (relative to its range;
/// nothing for 0) keeping its constrained vertices, and the report of that.
fn simplified(mesh: &TriMesh, field: &Field, eps: f64) -> (SimpleFunction, Option<SimplifyReport>) {
    let function = SimpleFunction::new(&field.values);
    if eps > 0.0 {
        let keep: Vec<_> = field.constraints.iter().map(|c| c.0).collect();
        let (g, report) = simplify::simplify(mesh, &function, eps, &keep);
        (g, Some(report))
    } else {
        (function, None)
    }
}

/// Critical points and Reeb graph of the (simplified) `function` of `field`.
fn topology_of_field(
    mesh: &TriMesh,
    field: Field,
    function: SimpleFunction,
    simplification: Option<SimplifyReport>,
    field_seconds: f64,
) -> Result<Topology, Error> {
    let t1 = Instant::now();
    // Independent: side by side.
    let (critical_points, reeb) = rayon::join(
        || critical::critical_points(mesh, &function),
        || ReebGraph::compute(mesh, &function),
    );
    let reeb = reeb?;
    let reeb_seconds = t1.elapsed().as_secs_f64();
    Ok(Topology {
        field,
        function,
        simplification,
        critical_points,
        reeb,
        field_seconds,
        reeb_seconds,
    })
}

/// Factors of the persistence threshold a layout is retried with, in order, when it fails on
/// a simplified field. Cancelling an extremum–saddle pair fills the extremum's basin up to the
/// saddle (module [`simplify`](mod@crate::topology::simplify)): the plateau then drains
/// through that one vertex, every flow path into it has to pass there, and a second path is
/// blocked (property seeds 7129, 7470 and 7663, and eight.off with `--field height:y`, failed
/// so at 1%; they succeed at 0.5% or 0.25%, with more charts; seed 14054's blocking basin has a
/// persistence between 0.1% and 0.25%, so it succeeds at 0.1%). The last retry does not
/// simplify at all: many small charts rather than no layout.
pub const PERSISTENCE_RETRIES: [f64; 4] = [0.5, 0.25, 0.1, 0.0];

/// A layout of `topo` (simplified at persistence `eps`) with `opts` ([`build_layout`]); when
/// it fails and the field was simplified, the field is simplified again at the smaller
/// thresholds of [`PERSISTENCE_RETRIES`] (the field itself is not recomputed) and laid out
/// again. Returns the topology and threshold the layout was built with; if every attempt
/// fails, the first error.
///
/// [`build_layout`]: crate::chart::build_layout
pub fn layout_retrying(
    mesh: &TriMesh,
    topo: Topology,
    eps: f64,
    opts: &crate::chart::LayoutOptions,
) -> Result<RetriedLayout, Error> {
    let first = match crate::chart::build_layout(mesh, &topo, opts) {
        Ok(layout) => return Ok(RetriedLayout::new(topo, layout, eps, false)),
        Err(e) => e,
    };
    let retried = if eps > 0.0 {
        persistence_retries(mesh, &topo, eps, opts)
    } else {
        None
    };
    if let Some((again, layout, used)) = retried {
        return Ok(RetriedLayout::new(again, layout, used, false));
    }
    // The curves of the layout could not all be embedded in the mesh as it is (e.g. many
    // meeting in a few large triangles): the same function on the mesh split 1-to-4.
    if matches!(
        first,
        crate::chart::LayoutError::Failed(_) | crate::chart::LayoutError::Trace(_)
    ) && mesh.face_count() <= REFINE_RETRY_MAX_FACES
    {
        match refined_layout(mesh, &topo, opts) {
            Ok((fine, layout)) => return Ok(RetriedLayout::new(fine, layout, eps, true)),
            Err(e) => {
                if std::env::var_os("TOPCHART_DEBUG").is_some() {
                    eprintln!("layout on the refined mesh: {e}");
                }
            }
        }
    }
    Err(first.into())
}

/// Inputs of at most this many faces are laid out on their midpoint subdivision (4× the faces)
/// when no layout could be built on them ([`layout_retrying`]).
pub const REFINE_RETRY_MAX_FACES: usize = 1_000_000;

/// What [`layout_retrying`] built.
#[derive(Debug)]
pub struct RetriedLayout {
    /// The topology the layout was built from: on the input, or on its subdivision when
    /// `refined`.
    pub topology: Topology,
    /// The layout.
    pub layout: crate::chart::Layout,
    /// The persistence threshold it was built with.
    pub persistence: f64,
    /// Whether it was built on the input midpoint-subdivided once ([`refined_layout`]).
    pub refined: bool,
}

impl RetriedLayout {
    fn new(
        topology: Topology,
        layout: crate::chart::Layout,
        persistence: f64,
        refined: bool,
    ) -> Self {
        Self {
            topology,
            layout,
            persistence,
            refined,
        }
    }
}

/// The layout of `topo`'s function on `mesh` split 1-to-4 (edge midpoints; the input's
/// vertices keep their indices and positions, so the surface and every critical point are
/// the same): the function is linear along every edge, so a midpoint takes the mean of its
/// edge's ends and the piecewise-linear function — its critical points and Reeb graph — is
/// the one laid out before, with room between the curves where few large triangles held many
/// (property seed 19773: the chords of a 28-corner cap, its contour and flow paths through
/// one input face made a sliver at every rhombus size). Returns the topology on the refined
/// mesh and the layout; an error if the refined mesh or its critical points differ from
/// what this says, or its layout fails too.
pub fn refined_layout(
    mesh: &TriMesh,
    topo: &Topology,
    opts: &crate::chart::LayoutOptions,
) -> Result<(Topology, crate::chart::Layout), Error> {
    let t0 = Instant::now();
    let n = mesh.vertex_count();
    let (pos, tris, parents) = crate::mesh::shapes::midpoint_subdivide_with_parents(
        mesh.positions(),
        &mesh.face_indices(),
    );
    let (fine, _) = TriMesh::from_soup(&TriangleSoup::new(pos, tris))?;
    let refused = |why: &str| {
        Error::Layout(crate::chart::LayoutError::Failed(format!(
            "refined mesh: {why}"
        )))
    };
    if fine.vertex_count() != n + parents.len() || fine.positions()[..n] != *mesh.positions() {
        return Err(refused(
            "its vertices are not the input's followed by the midpoints",
        ));
    }
    let extend = |values: &[f64]| -> Vec<f64> {
        let mut out = values.to_vec();
        out.extend(
            parents
                .iter()
                .map(|&(a, b)| 0.5 * (values[a as usize] + values[b as usize])),
        );
        out
    };
    if topo.field.values.len() != n || topo.function.values.len() != n {
        return Err(refused("the field is not the input's"));
    }
    let field = Field {
        values: extend(&topo.field.values),
        ..topo.field.clone()
    };
    let function = SimpleFunction::new(&extend(&topo.function.values));
    let seconds = topo.field_seconds + t0.elapsed().as_secs_f64();
    let again = topology_of_field(&fine, field, function, topo.simplification.clone(), seconds)?;
    let key = |t: &Topology| -> Vec<(u32, crate::topology::CriticalKind, u32)> {
        t.critical_points
            .iter()
            .map(|c| (c.vertex.0, c.kind, c.multiplicity))
            .collect()
    };
    if key(&again) != key(topo) {
        return Err(refused("its critical points are not the input's"));
    }
    let layout = crate::chart::build_layout(&fine, &again, opts)?;
    Ok((again, layout))
}

/// The layout at the smaller persistence thresholds of [`PERSISTENCE_RETRIES`] (see
/// [`layout_retrying`]), if one succeeds: its topology, layout and threshold.
fn persistence_retries(
    mesh: &TriMesh,
    topo: &Topology,
    eps: f64,
    opts: &crate::chart::LayoutOptions,
) -> Option<(Topology, crate::chart::Layout, f64)> {
    for factor in PERSISTENCE_RETRIES {
        let t0 = Instant::now();
        let (function, simplification) = simplified(mesh, &topo.field, eps * factor);
        let seconds = topo.field_seconds + t0.elapsed().as_secs_f64();
        let Ok(again) =
            topology_of_field(mesh, topo.field.clone(), function, simplification, seconds)
        else {
            continue;
        };
        match crate::chart::build_layout(mesh, &again, opts) {
            Ok(layout) => return Some((again, layout, eps * factor)),
            Err(e) => {
                if std::env::var_os("TOPCHART_DEBUG").is_some() {
                    eprintln!("layout at persistence {}: {e}", eps * factor);
                }
            }
        }
    }
    None
}

/// Every result file the commands write besides pictures.
pub const OUTPUT_FILES: [&str; 6] = [
    "field.ply",
    "reeb.json",
    "charts.ply",
    "layout.json",
    "quads.obj",
    "quads.ply",
];

/// Creates `dir` (and parents); refuses a directory that already holds any of `files`
/// unless `force`, and with `force` removes the other commands' result files from it.
pub fn prepare_output_dir(dir: &Path, files: &[&str], force: bool) -> Result<(), Error> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::OutputDir {
            path: dir.display().to_string(),
            error: std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "it exists and is not a directory",
            ),
        });
    }
    if !force && files.iter().any(|f| dir.join(f).exists()) {
        return Err(Error::OutputExists(dir.display().to_string()));
    }
    if force && dir.is_dir() {
        // A folder holds the results of one run: results of another command left in it
        // (e.g. `quads.obj` and pictures of an earlier `remesh` under a new `chart --force`)
        // would no longer match. Only topchart's own file names are removed.
        let stale = OUTPUT_FILES
            .iter()
            .map(|s| s.to_string())
            .chain(crate::render::file_names(true))
            .filter(|f| !files.contains(&f.as_str()));
        for f in stale {
            let p = dir.join(&f);
            if p.is_file() {
                std::fs::remove_file(&p).map_err(|error| Error::OutputDir {
                    path: p.display().to_string(),
                    error,
                })?;
            }
        }
    }
    std::fs::create_dir_all(dir).map_err(|error| Error::OutputDir {
        path: dir.display().to_string(),
        error,
    })
}

/// `reeb.json`: the critical points and the Reeb graph.
#[derive(Serialize)]
struct ReebJson<'a> {
    format: &'static str,
    version: u32,
    field: String,
    vertices: usize,
    euler_characteristic: i64,
    genus: i64,
    critical_points: &'a [CriticalPoint],
    simplification: &'a Option<SimplifyReport>,
    reeb_graph: ReebGraphJson<'a>,
    timings_s: Timings,
}

#[derive(Serialize)]
struct ReebGraphJson<'a> {
    nodes: &'a [crate::topology::ReebNode],
    arcs: &'a [crate::topology::ReebArc],
    loops: i64,
}

#[derive(Serialize)]
struct Timings {
    field: f64,
    reeb: f64,
}

/// Writes `field.ply` (vertex properties `f` and `arc`, the Reeb arc of each vertex or
/// `-1 - node` for critical vertices) and `reeb.json` into `dir`.
pub fn write_field_outputs(dir: &Path, mesh: &TriMesh, topo: &Topology) -> Result<(), Error> {
    let faces = mesh.face_indices();
    let arc: Vec<i32> = topo
        .reeb
        .vertex_labels()
        .into_iter()
        .map(|x| x.clamp(i32::MIN as i64, i32::MAX as i64) as i32)
        .collect();
    let out = PlyOut::new(mesh.positions(), &faces)
        .vertex_property("f", PlyValues::F64(&topo.function.values))
        .vertex_property("arc", PlyValues::I32(&arc));
    let json = ReebJson {
        format: "topchart-reeb",
        version: 1,
        field: topo.field.name.clone(),
        vertices: mesh.vertex_count(),
        euler_characteristic: mesh.euler_characteristic(),
        genus: (2 - mesh.euler_characteristic()) / 2,
        critical_points: &topo.critical_points,
        simplification: &topo.simplification,
        reeb_graph: ReebGraphJson {
            nodes: &topo.reeb.nodes,
            arcs: &topo.reeb.arcs,
            loops: topo.reeb.loops(),
        },
        timings_s: Timings {
            field: topo.field_seconds,
            reeb: topo.reeb_seconds,
        },
    };
    let text = serde_json::to_string_pretty(&json).unwrap_or_default();
    crate::io::write_ply(&dir.join("field.ply"), &out, Default::default())?;
    crate::io::write_text(&dir.join("reeb.json"), &text)?;
    Ok(())
}

/// `layout.json` (see the output contract in the README).
#[derive(Serialize)]
struct LayoutJson<'a> {
    format: &'static str,
    version: u32,
    input: InputJson,
    parameters: serde_json::Value,
    critical_points: Vec<CriticalJson>,
    reeb_graph: ReebGraphJson<'a>,
    charts: Vec<ChartJson>,
    /// Whether the layout was refined by Catmull–Clark subdivision (odd caps).
    subdivided: bool,
    /// The chartification before that refinement (only when `subdivided`).
    #[serde(skip_serializing_if = "Option::is_none")]
    unrefined: Option<&'a crate::chart::Subdivision>,
    timings_s: serde_json::Value,
}

#[derive(Serialize)]
struct InputJson {
    vertices: usize,
    faces: usize,
    euler_characteristic: i64,
    genus: i64,
}

#[derive(Serialize)]
struct CriticalJson {
    vertex: u32,
    kind: crate::topology::CriticalKind,
    multiplicity: u32,
    value: f64,
}

#[derive(Serialize)]
struct ChartJson {
    id: u32,
    kind: crate::chart::ChartKind,
    corners: Vec<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    grid: Option<GridJson>,
}

/// A chart's integer rectangle (written by `remesh`).
#[derive(Serialize)]
struct GridJson {
    /// Width and height.
    size: [u64; 2],
    /// Integer position of every corner (in the order of `corners`).
    corner_uv: Vec<[u64; 2]>,
}

/// Parameters recorded in `layout.json`.
#[derive(Clone, Debug, Serialize)]
pub struct LayoutParameters {
    /// Field name.
    pub field: String,
    /// Laplacian.
    pub laplacian: String,
    /// Contour quantiles and bins.
    pub a: f64,
    /// Upper contour quantile.
    pub b: f64,
    /// Bins.
    pub bins: usize,
    /// Cap roundness bound ([`crate::trace::contour::ContourOptions::cap_roundness`];
    /// `null`: off).
    pub cap_roundness: Option<f64>,
    /// Rhombus size factor.
    pub d: f64,
    /// Persistence threshold used.
    pub persistence: f64,
    /// The threshold asked for, when the layout was built at a smaller one
    /// ([`layout_retrying`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub persistence_requested: Option<f64>,
    /// What the layout did with caps of an odd number of corners (`pair` or `subdivide`).
    pub odd_caps: crate::chart::OddCaps,
    /// Whether the layout was built on the input split 1-to-4 ([`refined_layout`]; only
    /// written when it was).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub refined_input: bool,
}

impl LayoutParameters {
    /// The parameters of a layout built with `opts`, for the field named `field` with the
    /// `laplacian` and the persistence threshold `persistence`.
    pub fn new(
        field: impl Into<String>,
        laplacian: impl Into<String>,
        opts: &crate::chart::LayoutOptions,
        persistence: f64,
    ) -> Self {
        Self {
            field: field.into(),
            laplacian: laplacian.into(),
            a: opts.contours.a,
            b: opts.contours.b,
            bins: opts.contours.bins,
            cap_roundness: Some(opts.contours.cap_roundness).filter(|r| r.is_finite()),
            d: opts.d,
            persistence,
            persistence_requested: None,
            refined_input: false,
            odd_caps: opts.odd_caps,
        }
    }

    /// These parameters with the persistence threshold `used` (when it differs from the
    /// asked one, that is kept as `persistence_requested`).
    pub fn with_persistence_used(mut self, used: f64) -> Self {
        if used != self.persistence {
            self.persistence_requested = Some(self.persistence);
            self.persistence = used;
        }
        self
    }

    /// Records whether the layout was built on the input split 1-to-4 ([`RetriedLayout`]).
    pub fn with_refined_input(mut self, refined: bool) -> Self {
        self.refined_input = refined;
        self
    }
}

/// Writes `charts.ply` (refined mesh with vertex `f`, face `chart`) and `layout.json`.
pub fn write_layout_outputs(
    dir: &Path,
    input: &TriMesh,
    topo: &Topology,
    layout: &crate::chart::Layout,
    params: &LayoutParameters,
    total_seconds: f64,
) -> Result<(), Error> {
    write_layout_outputs_with(dir, input, topo, layout, params, None, total_seconds)
}

/// Everything `remesh` writes: [`write_quad_outputs`] and [`write_layout_outputs_with`] (with
/// `quad`), side by side (the refined mesh's `charts.ply` is most of the bytes; the quads'
/// files and `layout.json` are written meanwhile). The first error, if any.
pub fn write_remesh_outputs(
    dir: &Path,
    input: &TriMesh,
    topo: &Topology,
    layout: &crate::chart::Layout,
    params: &LayoutParameters,
    quad: &crate::quad::Quadrangulation,
    total_seconds: f64,
) -> Result<(), Error> {
    let (quads, charts) = rayon::join(
        || write_quad_outputs(dir, quad, layout),
        || write_layout_outputs_with(dir, input, topo, layout, params, Some(quad), total_seconds),
    );
    quads.and(charts)
}

/// [`write_layout_outputs`], adding every chart's integer rectangle (`grid`) and the quad
/// meshing time when `quad` is given.
pub fn write_layout_outputs_with(
    dir: &Path,
    input: &TriMesh,
    topo: &Topology,
    layout: &crate::chart::Layout,
    params: &LayoutParameters,
    quad: Option<&crate::quad::Quadrangulation>,
    total_seconds: f64,
) -> Result<(), Error> {
    let m = &layout.mesh;
    let faces = m.face_indices();
    let chart: Vec<i32> = layout.chart_of_face.iter().map(|&c| c as i32).collect();
    let f = m.attribute(crate::chart::layout::F).unwrap_or(&[]).to_vec();
    let octagon = octagon_flags(layout);
    let [red, green, blue] = chart_colours(&layout.chart_of_face, &octagon);
    let out = PlyOut::new(m.positions(), &faces)
        .vertex_property("f", PlyValues::F64(&f))
        .face_property("chart", PlyValues::I32(&chart))
        .face_property("red", PlyValues::U8(&red))
        .face_property("green", PlyValues::U8(&green))
        .face_property("blue", PlyValues::U8(&blue));
    let chi = input.euler_characteristic();
    let json = LayoutJson {
        format: "topchart-layout",
        version: 1,
        input: InputJson {
            vertices: input.vertex_count(),
            faces: input.face_count(),
            euler_characteristic: chi,
            genus: (2 - chi) / 2,
        },
        parameters: {
            let mut p = serde_json::to_value(params).unwrap_or_default();
            // The layout may have been built at another rhombus size than asked
            // (`chart::layout::D_RETRIES`): "d" is the size used, "d_requested" the one asked.
            if layout.d > 0.0 && layout.d != params.d {
                p["d_requested"] = serde_json::json!(params.d);
                p["d"] = serde_json::json!(layout.d);
            }
            if let Some(q) = quad {
                p["edge_length"] = serde_json::json!(q.edge_length);
                p["smooth"] = serde_json::json!(q.smooth);
            }
            p
        },
        critical_points: topo
            .critical_points
            .iter()
            .map(|c| CriticalJson {
                vertex: c.vertex.0,
                kind: c.kind,
                multiplicity: c.multiplicity,
                value: c.value,
            })
            .collect(),
        reeb_graph: ReebGraphJson {
            nodes: &topo.reeb.nodes,
            arcs: &topo.reeb.arcs,
            loops: topo.reeb.loops(),
        },
        charts: layout
            .charts
            .iter()
            .enumerate()
            .map(|(i, c)| ChartJson {
                id: c.id,
                kind: c.kind,
                corners: c.corners.iter().map(|v| v.0).collect(),
                grid: quad.and_then(|q| q.sides.charts.get(i)).map(|r| {
                    // The rectangle's corners follow the chart's own corner order.
                    let uv: std::collections::HashMap<u32, [u64; 2]> = r
                        .corners
                        .iter()
                        .zip(&r.corner_uv)
                        .map(|(v, p)| (v.0, *p))
                        .collect();
                    GridJson {
                        size: r.size,
                        corner_uv: c
                            .corners
                            .iter()
                            .map(|v| uv.get(&v.0).copied().unwrap_or([0, 0]))
                            .collect(),
                    }
                }),
            })
            .collect(),
        subdivided: layout.subdivision.is_some(),
        unrefined: layout.subdivision.as_ref(),
        timings_s: {
            let mut t = serde_json::json!({
                "field": topo.field_seconds,
                "reeb": topo.reeb_seconds,
                "chart": layout.chart_seconds,
                "t_removal": layout.t_removal_seconds,
                "total": total_seconds,
            });
            if let Some(q) = quad {
                t["quad"] = serde_json::json!(q.seconds);
            }
            t
        },
    };
    let text = serde_json::to_string_pretty(&json).unwrap_or_default();
    crate::io::write_ply(&dir.join("charts.ply"), &out, Default::default())?;
    crate::io::write_text(&dir.join("layout.json"), &text)?;
    Ok(())
}

/// Reads a layout folder written by `chart` or `remesh` (`charts.ply` and `layout.json`) as a
/// chart complex, for [`LayoutGraph::compare`](crate::chart::compare::LayoutGraph::compare).
pub fn read_layout_graph(dir: &Path) -> Result<crate::chart::compare::LayoutGraph, Error> {
    use crate::chart::compare::{ChartSpec, LayoutGraph};
    use crate::topology::CriticalKind;
    let json_path = dir.join("layout.json");
    let ply_path = dir.join("charts.ply");
    let bad = |path: &Path, problem: String| Error::LayoutFile {
        path: path.display().to_string(),
        problem,
    };
    let text = crate::io::read_file(&json_path)?;
    let v: serde_json::Value = serde_json::from_slice(&text)
        .map_err(|e| bad(&json_path, format!("not valid JSON: {e}")))?;
    if v["format"] != "topchart-layout" {
        return Err(bad(
            &json_path,
            "not a topchart layout (\"format\" is not \"topchart-layout\")".into(),
        ));
    }
    let charts_json = v["charts"]
        .as_array()
        .ok_or_else(|| bad(&json_path, "no \"charts\" array".into()))?;
    let n = charts_json.len();
    let mut charts: Vec<Option<ChartSpec>> = vec![None; n];
    for (i, c) in charts_json.iter().enumerate() {
        let id = c["id"]
            .as_u64()
            .filter(|&id| (id as usize) < n)
            .ok_or_else(|| {
                bad(
                    &json_path,
                    format!("chart {i}: id missing or not in 0..{n}"),
                )
            })? as usize;
        let kind = match c["kind"].as_str() {
            Some("quad") => crate::chart::ChartKind::Quad,
            Some("octagon") => crate::chart::ChartKind::Octagon,
            _ => {
                return Err(bad(
                    &json_path,
                    format!("chart {id}: kind is not quad or octagon"),
                ));
            }
        };
        let corners = c["corners"]
            .as_array()
            .and_then(|a| {
                a.iter()
                    .map(|x| x.as_u64().and_then(|x| u32::try_from(x).ok()))
                    .collect::<Option<Vec<u32>>>()
            })
            .ok_or_else(|| {
                bad(
                    &json_path,
                    format!("chart {id}: corners are not vertex indices"),
                )
            })?;
        if charts[id].replace(ChartSpec { kind, corners }).is_some() {
            return Err(bad(&json_path, format!("chart id {id} appears twice")));
        }
    }
    let charts: Vec<ChartSpec> = charts.into_iter().flatten().collect();
    let mut critical = Vec::new();
    for (i, c) in v["critical_points"]
        .as_array()
        .into_iter()
        .flatten()
        .enumerate()
    {
        let vertex = c["vertex"].as_u64().and_then(|x| u32::try_from(x).ok());
        let kind = match c["kind"].as_str() {
            Some("maximum") => Some(CriticalKind::Maximum),
            Some("minimum") => Some(CriticalKind::Minimum),
            Some("saddle") => Some(CriticalKind::Saddle),
            _ => None,
        };
        let multiplicity = c["multiplicity"].as_u64().unwrap_or(1) as u32;
        let value = c["value"].as_f64().unwrap_or(f64::NAN);
        match (vertex, kind) {
            (Some(vertex), Some(kind)) => critical.push(CriticalPoint {
                vertex: crate::mesh::VertexId(vertex),
                kind,
                multiplicity,
                value,
            }),
            _ => {
                return Err(bad(
                    &json_path,
                    format!("critical point {i}: needs a vertex and a kind"),
                ));
            }
        }
    }
    let bytes = crate::io::read_file(&ply_path)?;
    let soup = crate::io::read_ply(&bytes).map_err(|e| bad(&ply_path, e.to_string()))?;
    let chart_of_face: Vec<u32> = crate::io::read_ply_face_property(&bytes, "chart")
        .map_err(|e| bad(&ply_path, e.to_string()))?
        .iter()
        .enumerate()
        .map(|(f, &c)| {
            if c >= 0.0 && c < n as f64 && c.fract() == 0.0 {
                Ok(c as u32)
            } else {
                Err(bad(
                    &ply_path,
                    format!("face {f}: chart {c} is not a chart id in 0..{n}"),
                ))
            }
        })
        .collect::<Result<_, _>>()?;
    if let Some(v) = charts
        .iter()
        .flat_map(|c| c.corners.iter().copied())
        .find(|&v| v as usize >= soup.positions.len())
    {
        return Err(bad(
            &json_path,
            format!(
                "corner vertex {v} is not a vertex of charts.ply ({} vertices)",
                soup.positions.len()
            ),
        ));
    }
    LayoutGraph::new(&soup.triangles, &chart_of_face, &charts, &critical)
        .map_err(|e| bad(dir, e.to_string()))
}

/// Whether each chart (by id) is an octagon.
pub fn octagon_flags(layout: &crate::chart::Layout) -> Vec<bool> {
    let n = layout
        .charts
        .iter()
        .map(|c| c.id as usize + 1)
        .max()
        .unwrap_or(0);
    let mut o = vec![false; n];
    for c in &layout.charts {
        o[c.id as usize] = c.kind == crate::chart::ChartKind::Octagon;
    }
    o
}

/// Per-face `red`, `green`, `blue` of faces with the given charts (the palette of the
/// pictures: [`crate::render::colour::chart_colour`]).
fn chart_colours(chart_of_face: &[u32], octagon: &[bool]) -> [Vec<u8>; 3] {
    let mut rgb = [
        Vec::with_capacity(chart_of_face.len()),
        Vec::with_capacity(chart_of_face.len()),
        Vec::with_capacity(chart_of_face.len()),
    ];
    // One colour per chart of `octagon` (one flag per chart), looked up per face.
    let colour = |c: u32| {
        crate::render::colour::chart_colour_u8(c, octagon.get(c as usize).copied().unwrap_or(false))
    };
    let table: Vec<[u8; 3]> = (0..octagon.len() as u32).map(colour).collect();
    for &c in chart_of_face {
        let col = table.get(c as usize).copied().unwrap_or_else(|| colour(c));
        for k in 0..3 {
            rgb[k].push(col[k]);
        }
    }
    rgb
}

/// Writes `quads.obj` (1-based, the input's orientation) and `quads.ply` (int face property
/// `chart`, uchar `red green blue`: the chart's colour; `layout` tells octagons apart).
pub fn write_quad_outputs(
    dir: &Path,
    q: &crate::quad::Quadrangulation,
    layout: &crate::chart::Layout,
) -> Result<(), Error> {
    let m = &q.mesh;
    let chart: Vec<i32> = m.chart.iter().map(|&c| c as i32).collect();
    let [red, green, blue] = chart_colours(&m.chart, &octagon_flags(layout));
    let out = PlyOut::new(&m.positions, &m.quads)
        .face_property("chart", PlyValues::I32(&chart))
        .face_property("red", PlyValues::U8(&red))
        .face_property("green", PlyValues::U8(&green))
        .face_property("blue", PlyValues::U8(&blue));
    crate::io::write_obj(&dir.join("quads.obj"), &m.positions, &m.quads)?;
    crate::io::write_ply(&dir.join("quads.ply"), &out, Default::default())?;
    Ok(())
}

/// Two-sided distance between two triangle sets.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Hausdorff {
    /// Largest distance from a sample of the first set to the second.
    pub forward: f64,
    /// Largest distance from a sample of the second set to the first.
    pub backward: f64,
    /// The larger of the two.
    pub distance: f64,
    /// Bounding-box diagonal of the second set (the reference).
    pub diagonal: f64,
    /// `distance / diagonal`.
    pub relative: f64,
}

/// Largest distance from the samples of `from` (its vertices, once each, and its triangles'
/// centroids) to the triangles of `to`. A sample matters only if nothing lies within the
/// running maximum, which a cheap early-out query tells.
fn one_way(from: (&[[f64; 3]], &[[u32; 3]]), to: &crate::mesh::bvh::Bvh) -> f64 {
    use rayon::prelude::*;
    let (pos, tris) = from;
    let mut used = vec![false; pos.len()];
    for t in tris {
        for &i in t {
            if let Some(u) = used.get_mut(i as usize) {
                *u = true;
            }
        }
    }
    let centroid = |t: &[u32; 3]| -> Option<[f64; 3]> {
        let p = [
            *pos.get(t[0] as usize)?,
            *pos.get(t[1] as usize)?,
            *pos.get(t[2] as usize)?,
        ];
        Some(std::array::from_fn(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0))
    };
    let samples: Vec<[f64; 3]> = pos
        .iter()
        .zip(&used)
        .filter(|(_, u)| **u)
        .map(|(p, _)| *p)
        .chain(tris.iter().filter_map(centroid))
        .collect();
    samples
        .par_chunks(2048)
        .map(|chunk| {
            let mut m2: f64 = 0.0;
            for &p in chunk {
                if to.any_within(p, m2) {
                    continue;
                }
                if let Some(c) = to.closest(p) {
                    m2 = m2.max(c.distance_squared);
                }
            }
            m2
        })
        .reduce(|| 0.0, f64::max)
        .sqrt()
}

/// Two-sided (sampled) Hausdorff distance between the triangles `a` and the reference `b`:
/// the vertices and triangle centroids of one set against exact
/// closest points on the other ([`crate::mesh::bvh::Bvh`]), both ways.
pub fn hausdorff(a: (&[[f64; 3]], &[[u32; 3]]), b: (&[[f64; 3]], &[[u32; 3]])) -> Hausdorff {
    // The two hierarchies are independent: built side by side.
    let (bvh_a, bvh_b) = rayon::join(
        || crate::mesh::bvh::Bvh::new(a.0, a.1),
        || crate::mesh::bvh::Bvh::new(b.0, b.1),
    );
    hausdorff_prebuilt(a, &bvh_a, b, &bvh_b)
}

/// [`hausdorff`] with the hierarchies already built (`bvh_a` of `a`, `bvh_b` of `b`), e.g.
/// the reference's while other stages ran.
pub fn hausdorff_prebuilt(
    a: (&[[f64; 3]], &[[u32; 3]]),
    bvh_a: &crate::mesh::bvh::Bvh,
    b: (&[[f64; 3]], &[[u32; 3]]),
    bvh_b: &crate::mesh::bvh::Bvh,
) -> Hausdorff {
    let forward = one_way(a, bvh_b);
    let backward = one_way(b, bvh_a);
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in b.0 {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let diagonal = if lo[0].is_finite() {
        ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
    } else {
        0.0
    };
    let distance = forward.max(backward);
    Hausdorff {
        forward,
        backward,
        distance,
        diagonal,
        relative: if diagonal > 0.0 {
            distance / diagonal
        } else {
            0.0
        },
    }
}

/// Quads split into two triangles each (along the 0–2 diagonal).
pub fn quad_triangles(quads: &[[u32; 4]]) -> Vec<[u32; 3]> {
    quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect()
}
