//! `topchart`: command-line front end. Exit codes: 0 success, 2 invalid input or usage,
//! 1 internal error.

use std::path::PathBuf;
use std::process::ExitCode;

#[cfg(target_os = "linux")]
mod huge_alloc;

#[cfg(target_os = "linux")]
#[global_allocator]
static GLOBAL: huge_alloc::HugeAlloc = huge_alloc::HugeAlloc;

/// Standard output that ends the process quietly when the reader has gone (`topchart info
/// x.ply | head -1`) instead of panicking: exit status 141, as a process killed by SIGPIPE.
fn out(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        eprintln!("error: cannot write to standard output: {e}");
        std::process::exit(1);
    }
}

// `println!` / `print!` through [`out`] in this file.
macro_rules! println {
    () => {
        out(format_args!("\n"))
    };
    ($($t:tt)*) => {
        out(format_args!("{}\n", format_args!($($t)*)))
    };
}
macro_rules! print {
    ($($t:tt)*) => {
        out(format_args!($($t)*))
    };
}

use clap::{Args, Parser, Subcommand};

use topchart::field::{Anchor, FieldKind, FieldOptions, LaplacianKind};
use topchart::mesh::soup_stats;
use topchart::pipeline::{self, Error, FieldConfig};
use topchart::topology::critical;

#[derive(Parser)]
#[command(
    name = "topchart",
    version,
    about = "Function-driven T-junction-free quad layouts of closed triangle meshes",
    long_about = "topchart turns a closed, connected, oriented triangle mesh into a layout of \
4- and 8-sided charts driven by a scalar function (TopChart, after the paper \"TopChart: from \
functions to quadrangulations\").\n\nMESH arguments are files (.obj .off .ply .stl) or \
builtin:NAME for a generated shape (builtin:sphere, builtin:torus, builtin:bitorus, \
builtin:cactus, builtin:tetrahedron, builtin:octahedron). Vertex and face numbers in messages are 0-based positions in the file.\n\n\
Exit codes: 0 success, 2 invalid input or usage, 1 internal error (for `compare`: 1 means \
not equivalent).",
    after_help = "Examples:\n  topchart info builtin:torus\n  topchart info horse.ply --json\n  \
topchart field horse.ply -o out/\n  topchart field cactus.off --field height:z -o out/"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print counts, topology, geometry and the validation verdict of a mesh.
    ///
    /// Exits with 0 when the mesh is a valid input (closed, connected, oriented 2-manifold
    /// without degenerate faces), 2 otherwise.
    Info {
        /// Mesh file or builtin:NAME.
        mesh: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Compute the guiding field, its critical points and Reeb graph.
    ///
    /// Writes DIR/field.ply (vertex properties `f` and `arc`: the Reeb arc of each vertex,
    /// or -1-node for critical vertices) and DIR/reeb.json.
    Field {
        #[command(flatten)]
        run: RunArgs,
        #[command(flatten)]
        field: FieldArgs,
    },
    /// Build the layout of 4- and 8-sided charts (coarse Reeb charts, rhombus charts around
    /// saddles, T-junction removal).
    ///
    /// Writes DIR/charts.ply (the refined mesh: vertex property `f`, face property `chart`;
    /// the first vertices are the input's, in order) and DIR/layout.json (critical points,
    /// Reeb graph, charts with their corners, timings).
    Chart {
        #[command(flatten)]
        run: RunArgs,
        #[command(flatten)]
        field: FieldArgs,
        #[command(flatten)]
        layout: LayoutArgs,
    },
    /// The whole pipeline: field, layout and a conforming pure-quad mesh.
    ///
    /// Writes DIR/charts.ply and DIR/layout.json (as `chart`, plus every chart's integer
    /// rectangle), DIR/quads.obj and DIR/quads.ply (face properties `chart` and the chart's
    /// colour `red green blue`); with --render also the pictures (see `render`).
    Remesh {
        #[command(flatten)]
        run: RunArgs,
        #[command(flatten)]
        field: FieldArgs,
        #[command(flatten)]
        layout: LayoutArgs,
        #[command(flatten)]
        quad: QuadArgs,
        #[command(flatten)]
        render: RenderArgs,
    },
    /// Remesh two shapes generated here (a genus-2 bitorus and a cactus with five tips) and
    /// draw their pictures: the quickest way to see what topchart does.
    ///
    /// Writes everything `remesh --render` writes into DIR/bitorus/ and DIR/cactus/.
    Demo(DemoArgs),
    /// Time every stage of the pipeline (median of several runs after a warm-up) against the
    /// paper's Table 1 and one factorization + solve of the Laplacian.
    ///
    /// With no MESH: the good meshes of ../shared/meshes when that folder exists, else the
    /// built-in demo shapes.
    Bench(BenchArgs),
    /// Draw the pictures of an output folder of `chart` or `remesh`.
    ///
    /// Reads DIR/charts.ply, DIR/layout.json and (if present) DIR/quads.ply; writes
    /// DIR/field-VIEW.png (the field as a colour map with iso-lines, maxima, minima and
    /// saddles), DIR/charts-VIEW.png (charts one colour each, boundaries, corners; octagons
    /// hatched) and DIR/quads-VIEW.png (quad edges, irregular vertices), VIEW = front, side
    /// and top.
    Render(RenderCmdArgs),
    /// Say whether two layouts (output folders of `chart` or `remesh`) are structurally
    /// equivalent, and if not, what differs.
    ///
    /// Equivalent means: the chart complexes are isomorphic — a one-to-one map of charts,
    /// sides and nodes keeping adjacency, the cyclic order around every node (or all of them
    /// reversed: a mirror image), chart kinds, and where the maxima, minima and saddles lie.
    /// So both have the same numbers of quads and octagons, the same node valences and
    /// isomorphic chart-adjacency graphs. Exit code (like `diff`): 0 equivalent, 1 not
    /// equivalent, 2 a folder cannot be read.
    Compare(CompareArgs),
}

#[derive(Args, Clone, Debug)]
struct CompareArgs {
    /// First layout folder (holding charts.ply and layout.json).
    a: std::path::PathBuf,
    /// Second layout folder.
    b: std::path::PathBuf,
    /// Print the comparison as JSON.
    #[arg(long)]
    json: bool,
}

/// Picture size (shared by `remesh --render`, `demo` and `render`).
#[derive(Args, Clone, Debug)]
struct SizeArgs {
    /// Width and height of the pictures in pixels (64 to 4096).
    #[arg(long, default_value_t = 800, value_name = "PX")]
    size: u32,
}

fn check_size(size: u32) -> Result<u32, Error> {
    if (64..=4096).contains(&size) {
        Ok(size)
    } else {
        Err(Error::Quad(topchart::quad::QuadError::Option(format!(
            "--size {size} must be between 64 and 4096"
        ))))
    }
}

impl SizeArgs {
    fn size(&self) -> Result<u32, Error> {
        check_size(self.size)
    }
}

#[derive(Args, Clone, Debug)]
struct RenderArgs {
    /// Also draw the pictures (PNG, see `topchart render --help`).
    #[arg(long)]
    render: bool,
    /// Width and height of the pictures in pixels (64 to 4096).
    #[arg(long, default_value_t = 800, value_name = "PX", requires = "render")]
    size: u32,
}

impl RenderArgs {
    fn size(&self) -> Result<u32, Error> {
        check_size(self.size)
    }
}

#[derive(Args, Clone, Debug)]
struct BenchArgs {
    /// Meshes (files or builtin:NAME).
    meshes: Vec<String>,
    /// Timed runs per mesh (after one warm-up run).
    #[arg(long, default_value_t = 3, value_name = "N")]
    runs: usize,
    /// Also time horse.ply (or the first mesh) subdivided 1, 2 and 3 times (~4×, 16×, 64×
    /// vertices, one run each) and print every stage's time, the total and the peak memory
    /// per vertex, flagging those that grow more than 2× from the unsubdivided mesh (the
    /// median of --runs) to the largest.
    #[arg(long)]
    scaling: bool,
    /// Print the rows as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Clone, Debug)]
struct DemoArgs {
    /// Root of the output folders (one per shape).
    #[arg(short, long, value_name = "DIR", default_value = "topchart-demo")]
    output: PathBuf,
    /// Overwrite results already in the output folders.
    #[arg(long)]
    force: bool,
    /// Aim at about N quads per shape (default 3000).
    #[arg(long, value_name = "N")]
    quads: Option<usize>,
    /// Print the summaries as JSON (`{"output": DIR, "shapes": [...]}`).
    #[arg(long)]
    json: bool,
    /// Print nothing but errors (and the JSON with --json).
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    render: SizeArgs,
}

#[derive(Args, Clone, Debug)]
struct RenderCmdArgs {
    /// Output folder of `chart` or `remesh`.
    dir: PathBuf,
    /// Overwrite pictures already in the folder.
    #[arg(long)]
    force: bool,
    /// Print nothing but errors.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    render: SizeArgs,
}

#[derive(Args, Clone, Debug)]
struct QuadArgs {
    /// Target quad edge length in model units (every chain of opposite sides gets
    /// round(mean length / L) intervals, at least 1).
    #[arg(
        long,
        value_name = "L",
        conflicts_with = "quads",
        allow_negative_numbers = true
    )]
    edge_length: Option<f64>,
    /// Aim at about N quads: the edge length is searched, then single chains of opposite sides
    /// are stepped by one until the total is within 5% of N (where the layout allows: every
    /// chain has at least one interval). Default: 3000.
    #[arg(long, value_name = "N")]
    quads: Option<usize>,
    /// Steps of tangential relaxation reprojected onto the input surface (layout corners
    /// stay where they are); at most 1000.
    #[arg(long, default_value_t = 0, value_name = "K",
          value_parser = clap::value_parser!(u32).range(0..=1000))]
    smooth: u32,
    /// Keep the raw grid of the chart maps: do not repair poorly shaped quads (by default,
    /// non-corner vertices of quads with scaled Jacobian below 0.3 are moved on the surface
    /// to raise it).
    #[arg(long)]
    no_repair: bool,
    /// Stretch reweighting steps of every chart map (0: plain harmonic maps, which
    /// compress protrusions).
    #[arg(long, default_value_t = topchart::quad::DEFAULT_STRETCH_ITERATIONS, value_name = "K")]
    stretch_steps: usize,
    /// Rounds of error-driven refinement of the side counts under --quads (0: every chain
    /// gets its rounded mean length over the edge length); at most 64.
    #[arg(long, default_value_t = topchart::quad::DEFAULT_REFINE_ROUNDS as u32, value_name = "K",
          value_parser = clap::value_parser!(u32).range(0..=64))]
    refine_rounds: u32,
}

/// Input and output of the commands that run the pipeline.
#[derive(Args, Clone, Debug)]
struct RunArgs {
    /// Mesh file or builtin:NAME.
    mesh: String,
    /// Output directory (created if missing).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// Overwrite results already in the output directory.
    #[arg(long)]
    force: bool,
    /// Keep only the largest connected component of the input.
    #[arg(long)]
    largest_component: bool,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Print nothing but errors (and the JSON with --json); no progress.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args, Clone, Debug)]
struct LayoutArgs {
    /// Lower contour of each Reeb arc: the level below which A% of the arc's vertices lie.
    #[arg(
        long = "a",
        default_value_t = 15.0,
        value_name = "A",
        allow_negative_numbers = true
    )]
    a: f64,
    /// Upper contour of each Reeb arc: the level below which B% of the arc's vertices lie.
    #[arg(
        long = "b",
        default_value_t = 85.0,
        value_name = "B",
        allow_negative_numbers = true
    )]
    b: f64,
    /// Caps (the charts around an extremum) no longer than R: a cap's area at most R·P²/2π
    /// for its contour of length P (a hemisphere is 1, a tube of radius r and length h closed
    /// by one is 1 + h/r); where --a/--b make a longer cap, its contour moves towards the
    /// extremum. Default inf (--a/--b alone); 2.5 suits shapes with limbs at high densities
    /// (horse.ply at 20000 quads: Hausdorff 2.8% -> 1.3%, but angles 2-3 degrees further from
    /// 90 at every density).
    #[arg(
        long = "cap-roundness",
        default_value_t = topchart::trace::contour::DEFAULT_CAP_ROUNDNESS,
        value_name = "R",
        allow_negative_numbers = true
    )]
    cap_roundness: f64,
    /// Rhombus size around saddles: D times the mean edge length.
    #[arg(
        long = "d",
        default_value_t = 3.0,
        value_name = "D",
        allow_negative_numbers = true
    )]
    d: f64,
    /// Caps left with an odd number of corners (they cannot be split into quads): `pair`
    /// (default: extra flow paths between odd caps; where that fails, or the caps cannot be
    /// split, the layout is refined once by Catmull–Clark subdivision) or `subdivide` (always
    /// refine: every side halved, every chart cut into quads from a centre; no octagons
    /// remain).
    #[arg(long = "odd-caps", default_value = "pair", value_name = "MODE")]
    odd_caps: topchart::chart::OddCaps,
}

#[derive(Args, Clone, Debug)]
struct FieldArgs {
    /// Guiding function: harmonic, biharmonic, height[:x|y|z|X,Y,Z], eigen:K, distance,
    /// or file:PATH (one value per vertex: a text column, or a PLY vertex property).
    #[arg(long, default_value = "harmonic", value_name = "KIND")]
    field: String,
    /// A maximum (value 1) of harmonic/biharmonic fields: a vertex index or a point x,y,z
    /// (snapped to the nearest vertex). Repeatable. Default: with no --max/--min, one
    /// maximum and one minimum at the two ends of the shape's longest extent.
    #[arg(long = "max", value_name = "VERTEX|X,Y,Z")]
    maxima: Vec<Anchor>,
    /// A minimum (value 0); see --max. Repeatable.
    #[arg(long = "min", value_name = "VERTEX|X,Y,Z")]
    minima: Vec<Anchor>,
    /// Laplacian: clamped (cotangent weights kept positive so harmonic fields have no
    /// spurious extrema; default), cotan (plain cotangent), or uniform.
    #[arg(long, default_value = "clamped", value_name = "KIND")]
    laplacian: LaplacianKind,
    /// Cancel extremum-saddle pairs with persistence below EPS times the range of f.
    /// Default: 0 (off) for harmonic fields; 0.01 for all others (biharmonic, height, eigen,
    /// distance, file).
    #[arg(long, value_name = "EPS", allow_negative_numbers = true)]
    persistence: Option<f64>,
    /// Extrema of harmonic/biharmonic fields when no --max/--min is given: `auto` (maximum
    /// on the most prominent protrusion tip, minima on the other tips; falls back to
    /// `diameter` with fewer than two tips) or `diameter` (the two ends of the longest
    /// extent).
    #[arg(long, default_value = "auto", value_name = "RULE")]
    extrema: String,
    /// With --extrema auto: at most K tips.
    #[arg(long, default_value_t = 8, value_name = "K")]
    tips: usize,
    /// With --extrema auto: a tip's persistence in the average geodesic distance must be at
    /// least P times its range.
    #[arg(
        long,
        default_value_t = 0.1,
        value_name = "P",
        allow_negative_numbers = true
    )]
    prominence: f64,
    /// PLY vertex property read by --field file:PATH.ply.
    #[arg(long, default_value = "f", value_name = "NAME")]
    property: String,
}

impl FieldArgs {
    /// The defaults, as if no field option were given.
    fn default_args() -> Self {
        #[derive(Parser)]
        struct Defaults {
            #[command(flatten)]
            field: FieldArgs,
        }
        Defaults::parse_from(["topchart"]).field
    }

    fn laplacian_name(&self) -> String {
        match self.laplacian {
            LaplacianKind::Clamped => "clamped",
            LaplacianKind::Cotangent => "cotan",
            LaplacianKind::Uniform => "uniform",
        }
        .to_string()
    }
}

fn parse_kind(s: &str, property: &str) -> Result<FieldKind, Error> {
    let bad = |m: String| Error::Field(topchart::field::FieldError::Spec(m));
    Ok(match s {
        "harmonic" => FieldKind::Harmonic,
        "biharmonic" => FieldKind::Biharmonic,
        "distance" => FieldKind::Distance,
        "height" => FieldKind::Height([0.0, 0.0, 1.0]),
        _ => {
            if let Some(d) = s.strip_prefix("height:") {
                FieldKind::Height(match d {
                    "x" => [1.0, 0.0, 0.0],
                    "y" => [0.0, 1.0, 0.0],
                    "z" => [0.0, 0.0, 1.0],
                    _ => match d.parse::<Anchor>() {
                        Ok(Anchor::Point(p)) => p,
                        _ => {
                            return Err(bad(format!(
                                "height direction '{d}' is not x, y, z or X,Y,Z"
                            )));
                        }
                    },
                })
            } else if let Some(k) = s.strip_prefix("eigen:") {
                FieldKind::Eigen(
                    k.parse()
                        .map_err(|_| bad(format!("eigen index '{k}' is not a whole number")))?,
                )
            } else if let Some(p) = s.strip_prefix("file:") {
                FieldKind::Values(topchart::io::read_scalar_file(p.as_ref(), property)?)
            } else {
                return Err(bad(format!(
                    "unknown field '{s}' (expected harmonic, biharmonic, height[:DIR], eigen:K, \
                     distance or file:PATH)"
                )));
            }
        }
    })
}

fn field_config(a: &FieldArgs) -> Result<FieldConfig, Error> {
    if let Some(p) = a.persistence
        && !(p.is_finite() && (0.0..1.0).contains(&p))
    {
        return Err(Error::Field(topchart::field::FieldError::Spec(format!(
            "--persistence {p} must be in [0, 1)"
        ))));
    }
    let extrema = match a.extrema.as_str() {
        "auto" => {
            if a.tips < 2 {
                return Err(Error::Field(topchart::field::FieldError::Spec(format!(
                    "--tips {} must be at least 2",
                    a.tips
                ))));
            }
            if !(a.prominence > 0.0 && a.prominence < 1.0) {
                return Err(Error::Field(topchart::field::FieldError::Spec(format!(
                    "--prominence {} must be in (0, 1)",
                    a.prominence
                ))));
            }
            topchart::field::ExtremaRule::Tips {
                max_tips: a.tips,
                prominence: a.prominence,
            }
        }
        "diameter" => topchart::field::ExtremaRule::Diameter,
        other => {
            return Err(Error::Field(topchart::field::FieldError::Spec(format!(
                "unknown --extrema '{other}' (expected auto or diameter)"
            ))));
        }
    };
    Ok(FieldConfig {
        field: FieldOptions {
            extrema,
            kind: parse_kind(&a.field, &a.property)?,
            laplacian: a.laplacian,
            maxima: a.maxima.clone(),
            minima: a.minima.clone(),
            values: vec![],
        },
        persistence: a.persistence,
    })
}

fn info(mesh: &str, json: bool) -> Result<ExitCode, Error> {
    let soup = pipeline::load_soup(mesh)?;
    let (s, _) = soup_stats(&soup);
    if json {
        println!("{}", serde_json::to_string_pretty(&s).unwrap_or_default());
    } else {
        println!("mesh           {mesh}");
        println!(
            "vertices       {}{}",
            s.vertices,
            if s.unreferenced_vertices > 0 {
                format!(" ({} unreferenced dropped)", s.unreferenced_vertices)
            } else {
                String::new()
            }
        );
        println!("faces          {}", s.faces);
        println!("edges          {}", s.edges);
        println!("euler char.    {}", s.euler_characteristic);
        match s.genus {
            Some(g) => println!("genus          {g}"),
            None => println!("genus          - (not a valid closed surface)"),
        }
        println!("components     {}", s.components);
        println!("boundary loops {}", s.boundary_loops);
        println!(
            "bounding box   [{:.6}, {:.6}, {:.6}] .. [{:.6}, {:.6}, {:.6}] (diagonal {:.6})",
            s.bbox_min[0],
            s.bbox_min[1],
            s.bbox_min[2],
            s.bbox_max[0],
            s.bbox_max[1],
            s.bbox_max[2],
            s.bbox_diagonal
        );
        println!(
            "edge length    min {:.6}  mean {:.6}  max {:.6}",
            s.edge_min, s.edge_mean, s.edge_max
        );
        println!("min angle      {:.3} deg", s.min_angle_deg);
        if s.valid {
            println!("verdict        valid input");
        } else {
            println!("verdict        INVALID input");
            for d in &s.defects {
                println!("  - {d}");
            }
        }
    }
    Ok(if s.valid {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

fn field(run: &RunArgs, args: &FieldArgs) -> Result<ExitCode, Error> {
    let (mesh, out) = (run.mesh.as_str(), run.output.as_path());
    let cfg = field_config(args)?;
    let input = pipeline::load(mesh, run.largest_component)?;
    let topo = pipeline::topology_of(&input, &cfg)?;
    pipeline::prepare_output_dir(out, &["field.ply", "reeb.json"], run.force)?;
    pipeline::write_field_outputs(out, &input.mesh, &topo)?;
    let (nmin, nmax, nsad) = critical::count(&topo.critical_points);
    if run.json {
        let v = serde_json::json!({
            "vertices": input.mesh.vertex_count(),
            "genus": (2 - input.mesh.euler_characteristic()) / 2,
            "field": topo.field.name,
            "minima": nmin, "maxima": nmax, "saddles": nsad,
            "reeb_nodes": topo.reeb.nodes.len(), "reeb_arcs": topo.reeb.arcs.len(),
            "reeb_loops": topo.reeb.loops(),
            "simplification": topo.simplification,
            "timings_s": {"field": topo.field_seconds, "reeb": topo.reeb_seconds},
            "output": out.display().to_string(),
        });
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else if !run.quiet {
        println!(
            "{}: {} vertices, genus {}",
            mesh,
            input.mesh.vertex_count(),
            (2 - input.mesh.euler_characteristic()) / 2
        );
        println!(
            "field {}: {nmax} maxima, {nmin} minima, {nsad} saddles (with multiplicity)",
            topo.field.name
        );
        if let Some(r) = &topo.simplification {
            println!(
                "simplification at {}: extrema {} -> {}, saddles {} -> {}",
                r.threshold,
                r.before.0 + r.before.1,
                r.after.0 + r.after.1,
                r.before.2,
                r.after.2
            );
        }
        println!(
            "Reeb graph: {} nodes, {} arcs, {} loops",
            topo.reeb.nodes.len(),
            topo.reeb.arcs.len(),
            topo.reeb.loops()
        );
        println!(
            "time: field {:.3} s, Reeb graph {:.3} s",
            topo.field_seconds, topo.reeb_seconds
        );
        println!(
            "wrote {} and {}",
            out.join("field.ply").display(),
            out.join("reeb.json").display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn layout_options(a: &LayoutArgs) -> Result<topchart::chart::LayoutOptions, Error> {
    let bad = |m: String| Error::Field(topchart::field::FieldError::Spec(m));
    if !(a.a > 0.0 && a.a < a.b && a.b < 100.0) {
        return Err(bad(format!(
            "--a {} and --b {} must satisfy 0 < a < b < 100",
            a.a, a.b
        )));
    }
    if !(a.d > 0.0 && a.d.is_finite()) {
        return Err(bad(format!("--d {} must be positive", a.d)));
    }
    if a.cap_roundness.is_nan() || a.cap_roundness < 1.0 {
        return Err(bad(format!(
            "--cap-roundness {} must be at least 1 (a hemisphere), or inf",
            a.cap_roundness
        )));
    }
    let mut o = topchart::chart::LayoutOptions::default();
    o.contours.a = a.a;
    o.contours.b = a.b;
    o.contours.cap_roundness = a.cap_roundness;
    o.d = a.d;
    o.odd_caps = a.odd_caps;
    Ok(o)
}

fn chart(run: &RunArgs, fargs: &FieldArgs, largs: &LayoutArgs) -> Result<ExitCode, Error> {
    let (mesh, out) = (run.mesh.as_str(), run.output.as_path());
    let t0 = std::time::Instant::now();
    let cfg = field_config(fargs)?;
    let lopts = layout_options(largs)?;
    let input = pipeline::load(mesh, run.largest_component)?;
    let topo = pipeline::topology_of(&input, &cfg)?;
    let eps = cfg.persistence_or_default();
    let pipeline::RetriedLayout {
        topology: topo,
        layout,
        persistence: used,
        refined,
    } = pipeline::layout_retrying(&input.mesh, topo, eps, &lopts)?;
    pipeline::prepare_output_dir(out, &["charts.ply", "layout.json"], run.force)?;
    let params = pipeline::LayoutParameters::new(
        topo.field.name.clone(),
        fargs.laplacian_name(),
        &lopts,
        eps,
    )
    .with_persistence_used(used)
    .with_refined_input(refined);
    if used != eps && !run.json {
        println!("note: no valid layout at --persistence {eps}; built with persistence {used}");
    }
    if refined && !run.json {
        println!("{REFINED_NOTE}");
    }
    let total = t0.elapsed().as_secs_f64();
    pipeline::write_layout_outputs(out, &input.mesh, &topo, &layout, &params, total)?;
    let quads = layout
        .charts
        .iter()
        .filter(|c| c.kind == topchart::chart::ChartKind::Quad)
        .count();
    let octagons = layout.charts.len() - quads;
    if run.json {
        let v = serde_json::json!({
            "charts": layout.charts.len(), "quads": quads, "octagons": octagons,
            "subdivided": layout.subdivision.is_some(),
            "d": layout.d,
            "persistence": used,
            "persistence_requested": eps,
            "refined_input": refined,
            "refined_vertices": layout.mesh.vertex_count(),
            "timings_s": {"field": topo.field_seconds, "reeb": topo.reeb_seconds,
                "chart": layout.chart_seconds, "t_removal": layout.t_removal_seconds,
                "total": total},
            "output": out.display().to_string(),
        });
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else if !run.quiet {
        println!(
            "{mesh}: {} charts ({quads} quads, {octagons} octagons{}) on {} refined vertices",
            layout.charts.len(),
            if layout.subdivision.is_some() {
                "; refined by Catmull-Clark subdivision"
            } else {
                ""
            },
            layout.mesh.vertex_count()
        );
        if layout.d != lopts.d {
            println!(
                "note: no valid layout at --d {}; built with d = {:.3}",
                lopts.d, layout.d
            );
        }
        println!(
            "time: field {:.3} s, Reeb {:.3} s, charts {:.3} s, T-junction removal {:.3} s, total {:.3} s",
            topo.field_seconds,
            topo.reeb_seconds,
            layout.chart_seconds,
            layout.t_removal_seconds,
            total
        );
        println!(
            "wrote {} and {}",
            out.join("charts.ply").display(),
            out.join("layout.json").display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn quad_options(a: &QuadArgs) -> Result<topchart::quad::QuadOptions, Error> {
    use topchart::quad::{Density, QuadError, QuadOptions};
    let density = match (a.edge_length, a.quads) {
        (Some(l), _) => {
            if !(l > 0.0 && l.is_finite()) {
                return Err(Error::Quad(QuadError::Option(format!(
                    "--edge-length {l} must be a positive number"
                ))));
            }
            Density::EdgeLength(l)
        }
        (None, Some(0)) => {
            return Err(Error::Quad(QuadError::Option(
                "--quads 0 must be at least 1".into(),
            )));
        }
        (None, Some(n)) => Density::Quads(n),
        (None, None) => Density::default(),
    };
    Ok(QuadOptions {
        density,
        smooth: a.smooth as usize,
        untangle: !a.no_repair,
        stretch_iterations: a.stretch_steps,
        refine_rounds: a.refine_rounds as usize,
    })
}

/// Stage-by-stage progress on stderr: a spinner with the current stage, shown only when
/// stderr is a terminal, the input is large and `--quiet` is not given.
struct Progress(Option<indicatif::ProgressBar>);

/// Inputs with at least this many faces get progress output.
const LARGE_FACES: usize = 20_000;

impl Progress {
    fn new(show: bool) -> Self {
        use std::io::IsTerminal;
        if !(show && std::io::stderr().is_terminal()) {
            return Progress(None);
        }
        let bar = indicatif::ProgressBar::new_spinner();
        if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} {elapsed:>3} {msg}") {
            bar.set_style(style);
        }
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        Progress(Some(bar))
    }

    fn stage(&self, what: &str) {
        if let Some(b) = &self.0 {
            b.set_message(what.to_string());
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

/// Everything one remesh run needs.
struct RemeshJob<'a> {
    mesh: &'a str,
    out: &'a std::path::Path,
    force: bool,
    largest_component: bool,
    cfg: FieldConfig,
    laplacian: String,
    lopts: topchart::chart::LayoutOptions,
    qopts: topchart::quad::QuadOptions,
    /// Picture size, when pictures are wanted.
    render: Option<u32>,
    /// Whether progress may be shown.
    progress: bool,
}

/// The remesh pipeline (shared by `remesh` and `demo`): runs every stage, writes the files
/// (and pictures) and returns the summary (what `--json` prints).
fn run_remesh(job: &RemeshJob) -> Result<serde_json::Value, Error> {
    let t0 = std::time::Instant::now();
    let input = pipeline::load(job.mesh, job.largest_component)?;
    // The rest on the pool as a whole, so the side-by-side steps between the stages fork from
    // a worker too (see `topchart::parallel`).
    topchart::parallel::on_pool(|| run_remesh_here(job, input, t0))
}

fn run_remesh_here(
    job: &RemeshJob,
    input: pipeline::Input,
    t0: std::time::Instant,
) -> Result<serde_json::Value, Error> {
    use topchart::chart::ChartKind;
    let load_s = t0.elapsed().as_secs_f64();
    let progress = Progress::new(job.progress && input.mesh.face_count() >= LARGE_FACES);
    progress.stage("field, critical points and Reeb graph");
    let topo = pipeline::topology_of(&input, &job.cfg)?;
    progress.stage("charts (contours, rhombi, flow paths, T-junction removal)");
    // The input's closest-point hierarchy (for the Hausdorff distance at the end) depends on
    // the input only: built on the other core while the (mostly sequential) chart stages run
    // (the field stage already keeps both cores busy).
    let input_tris = input.mesh.face_indices();
    let eps = job.cfg.persistence_or_default();
    let (laid_out, input_bvh) = rayon::join(
        || pipeline::layout_retrying(&input.mesh, topo, eps, &job.lopts),
        || topchart::mesh::bvh::Bvh::new(input.mesh.positions(), &input_tris),
    );
    let pipeline::RetriedLayout {
        topology: topo,
        layout,
        persistence: used_persistence,
        refined,
    } = laid_out?;
    progress.stage("quad mesh");
    let quad = topchart::quad::quadrangulate(&layout, &job.qopts)?;
    progress.stage("quality, Hausdorff distance and files");
    let mut files: Vec<String> = ["quads.obj", "quads.ply", "charts.ply", "layout.json"]
        .map(String::from)
        .to_vec();
    let pictures = if job.render.is_some() {
        topchart::render::file_names(true)
    } else {
        vec![]
    };
    let params = pipeline::LayoutParameters::new(
        topo.field.name.clone(),
        job.laplacian.clone(),
        &job.lopts,
        eps,
    )
    .with_persistence_used(used_persistence)
    .with_refined_input(refined);
    // The quality measures and the files are independent: side by side.
    let ((quality, hd, quality_s), written) = rayon::join(
        || {
            let t_q = std::time::Instant::now();
            let quality = topchart::quad::quad_quality(&quad.mesh);
            let quad_tris = pipeline::quad_triangles(&quad.mesh.quads);
            let quad_bvh = topchart::mesh::bvh::Bvh::new(&quad.mesh.positions, &quad_tris);
            let hd = pipeline::hausdorff_prebuilt(
                (&quad.mesh.positions, &quad_tris),
                &quad_bvh,
                (input.mesh.positions(), &input_tris),
                &input_bvh,
            );
            (quality, hd, t_q.elapsed().as_secs_f64())
        },
        || -> Result<f64, Error> {
            let mut expected: Vec<&str> = files.iter().map(String::as_str).collect();
            expected.extend(pictures.iter().map(String::as_str));
            pipeline::prepare_output_dir(job.out, &expected, job.force)?;
            let t_write = std::time::Instant::now();
            pipeline::write_remesh_outputs(
                job.out,
                &input.mesh,
                &topo,
                &layout,
                &params,
                &quad,
                t0.elapsed().as_secs_f64(),
            )?;
            Ok(t_write.elapsed().as_secs_f64())
        },
    );
    let write_s = written?;
    let mut render_s = 0.0;
    if let Some(size) = job.render {
        progress.stage("pictures");
        let t_r = std::time::Instant::now();
        topchart::render::render_dir(job.out, size as usize)?;
        render_s = t_r.elapsed().as_secs_f64();
    }
    progress.finish();
    files.extend(pictures.iter().cloned());
    let total = t0.elapsed().as_secs_f64();
    let octagons = layout
        .charts
        .iter()
        .filter(|c| c.kind == ChartKind::Octagon)
        .count();
    let (nmin, nmax, nsad) = critical::count(&topo.critical_points);
    let st = &input.stats;
    Ok(serde_json::json!({
        "mesh": job.mesh,
        "output": job.out.display().to_string(),
        "input": {
            "vertices": input.mesh.vertex_count(),
            "faces": input.mesh.face_count(),
            "edges": st.edges,
            "euler_characteristic": input.mesh.euler_characteristic(),
            "genus": (2 - input.mesh.euler_characteristic()) / 2,
            "unreferenced_vertices_dropped": st.unreferenced_vertices,
            "bbox_diagonal": st.bbox_diagonal,
            "edge_length_mean": st.edge_mean,
            "min_angle_deg": st.min_angle_deg,
        },
        "field": {
            "name": topo.field.name,
            "laplacian": job.laplacian,
            "persistence": params.persistence,
            "simplification": topo.simplification,
        },
        "critical_points": {"maxima": nmax, "minima": nmin, "saddles": nsad},
        "reeb_graph": {
            "nodes": topo.reeb.nodes.len(),
            "arcs": topo.reeb.arcs.len(),
            "loops": topo.reeb.loops(),
        },
        "charts": layout.charts.len(),
        "quad_charts": layout.charts.len() - octagons,
        "octagons": octagons,
        "subdivided": layout.subdivision.is_some(),
        "d": layout.d,
        "d_requested": job.lopts.d,
        "persistence": used_persistence,
        "persistence_requested": eps,
        "refined_input": refined,
        "quads": quad.mesh.quads.len(),
        "vertices": quad.mesh.positions.len(),
        "edge_length": quad.edge_length,
        "irregular_vertices": quality.irregular_vertices,
        "quality": quality,
        "hausdorff": hd,
        "timings_s": {
            "load": load_s,
            "field": topo.field_seconds,
            "reeb": topo.reeb_seconds,
            "chart": layout.chart_seconds,
            "t_removal": layout.t_removal_seconds,
            "quad": quad.seconds,
            "quality": quality_s,
            "write": write_s,
            "render": render_s,
            "total": total,
        },
        "files": files,
        "pictures": pictures,
    }))
}

/// Printed when the layout was built on the input split 1-to-4
/// ([`pipeline::refined_layout`]).
const REFINED_NOTE: &str = "note: no valid layout on the mesh as given; built on it split 1-to-4 \
     (the same surface and function; charts.ply has the extra vertices)";

/// The human-readable summary of a remesh run.
fn print_remesh_summary(v: &serde_json::Value) {
    let f = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
    let t = &v["timings_s"];
    println!(
        "{}: {} vertices, {} faces, genus {}; field {}: {} maxima, {} minima, {} saddles",
        v["mesh"].as_str().unwrap_or(""),
        v["input"]["vertices"],
        v["input"]["faces"],
        v["input"]["genus"],
        v["field"]["name"].as_str().unwrap_or(""),
        v["critical_points"]["maxima"],
        v["critical_points"]["minima"],
        v["critical_points"]["saddles"],
    );
    println!(
        "{} charts ({} quads, {} octagons{}) -> {} quads, {} vertices ({} irregular), edge length {:.4}",
        v["charts"],
        v["quad_charts"],
        v["octagons"],
        if v["subdivided"] == true {
            "; refined by Catmull-Clark subdivision"
        } else {
            ""
        },
        v["quads"],
        v["vertices"],
        v["irregular_vertices"],
        f(&v["edge_length"])
    );
    if v["persistence"] != v["persistence_requested"] {
        println!(
            "note: no valid layout at --persistence {}; built with persistence {}",
            v["persistence_requested"], v["persistence"]
        );
    }
    if v["d"] != v["d_requested"] {
        println!(
            "note: no valid layout at --d {}; built with d = {:.3}",
            v["d_requested"],
            f(&v["d"])
        );
    }
    if v["refined_input"].as_bool() == Some(true) {
        println!("{REFINED_NOTE}");
    }
    println!(
        "quality: |angle - 90| mean {:.1} deg, 95% {:.1} deg; min scaled Jacobian {:.3}; \
         Hausdorff distance {:.2}% of the diagonal",
        f(&v["quality"]["mean_angle_deviation_deg"]),
        f(&v["quality"]["p95_angle_deviation_deg"]),
        f(&v["quality"]["min_scaled_jacobian"]),
        100.0 * f(&v["hausdorff"]["relative"])
    );
    println!(
        "time: load {:.3} s, field {:.3} s, Reeb {:.3} s, charts {:.3} s, T-junctions {:.3} s, \
         quads {:.3} s, quality {:.3} s, write {:.3} s{}, total {:.3} s",
        f(&t["load"]),
        f(&t["field"]),
        f(&t["reeb"]),
        f(&t["chart"]),
        f(&t["t_removal"]),
        f(&t["quad"]),
        f(&t["quality"]),
        f(&t["write"]),
        if f(&t["render"]) > 0.0 {
            format!(", pictures {:.3} s", f(&t["render"]))
        } else {
            String::new()
        },
        f(&t["total"])
    );
}

/// `DIR/{a, b, c}` for a list of files in one directory.
fn file_list(dir: &str, files: &[serde_json::Value]) -> String {
    let names: Vec<&str> = files.iter().filter_map(|x| x.as_str()).collect();
    format!("{}/{{{}}}", dir.trim_end_matches('/'), names.join(", "))
}

fn remesh(
    run: &RunArgs,
    fargs: &FieldArgs,
    largs: &LayoutArgs,
    qargs: &QuadArgs,
    rargs: &RenderArgs,
) -> Result<ExitCode, Error> {
    let job = RemeshJob {
        mesh: &run.mesh,
        out: &run.output,
        force: run.force,
        largest_component: run.largest_component,
        cfg: field_config(fargs)?,
        laplacian: fargs.laplacian_name(),
        lopts: layout_options(largs)?,
        qopts: quad_options(qargs)?,
        render: rargs.render.then_some(rargs.size()?),
        progress: !run.quiet,
    };
    let v = run_remesh(&job)?;
    if run.json {
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else if !run.quiet {
        print_remesh_summary(&v);
        let files: Vec<serde_json::Value> = v["files"]
            .as_array()
            .map(|a| a.iter().take(4).cloned().collect())
            .unwrap_or_default();
        let out = run.output.display().to_string();
        println!("wrote {}", file_list(&out, &files));
        if rargs.render {
            println!(
                "pictures {}/{{field,charts,quads}}-{{front,side,top}}.png",
                out.trim_end_matches('/')
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn demo(args: &DemoArgs) -> Result<ExitCode, Error> {
    let size = args.render.size()?;
    // Option errors before the banner.
    let qopts = quad_options(&QuadArgs {
        edge_length: None,
        quads: args.quads,
        smooth: 0,
        no_repair: false,
        stretch_steps: topchart::quad::DEFAULT_STRETCH_ITERATIONS,
        refine_rounds: topchart::quad::DEFAULT_REFINE_ROUNDS as u32,
    })?;
    let mut summaries = Vec::new();
    if !args.quiet && !args.json {
        println!(
            "topchart demo: remeshing {} shapes generated here (no input files needed)",
            topchart::mesh::shapes::DEMO_NAMES.len()
        );
    }
    for name in topchart::mesh::shapes::DEMO_NAMES {
        let spec = format!("builtin:{name}");
        let out = args.output.join(name);
        let job = RemeshJob {
            mesh: &spec,
            out: &out,
            force: args.force,
            largest_component: false,
            cfg: field_config(&FieldArgs::default_args())?,
            laplacian: "clamped".into(),
            lopts: topchart::chart::LayoutOptions::default(),
            qopts,
            render: Some(size),
            progress: !args.quiet,
        };
        let v = run_remesh(&job)?;
        if !args.quiet && !args.json {
            let dir = out.display().to_string();
            let f = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
            println!(
                "\n{name} (genus {}, {} triangles): {} charts ({} quads, {} octagons) -> {} quads, \
                 {} irregular vertices; Hausdorff {:.2}% of the diagonal; {:.2} s",
                v["input"]["genus"],
                v["input"]["faces"],
                v["charts"],
                v["quad_charts"],
                v["octagons"],
                v["quads"],
                v["irregular_vertices"],
                100.0 * f(&v["hausdorff"]["relative"]),
                f(&v["timings_s"]["total"])
            );
            let files: Vec<serde_json::Value> = v["files"]
                .as_array()
                .map(|a| a.iter().take(4).cloned().collect())
                .unwrap_or_default();
            println!("  files     {}", file_list(&dir, &files));
            println!(
                "  pictures  {}/{{field,charts,quads}}-{{front,side,top}}.png",
                dir.trim_end_matches('/')
            );
        }
        summaries.push(v);
    }
    if args.json {
        let v = serde_json::json!({
            "output": args.output.display().to_string(),
            "shapes": summaries,
        });
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else if !args.quiet {
        println!(
            "\nOpen the PNGs in any image viewer, quads.obj or charts.ply in MeshLab or Blender \
             (faces carry their chart's colour).\nYour own mesh: topchart remesh MESH -o DIR --render"
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn render(args: &RenderCmdArgs) -> Result<ExitCode, Error> {
    let size = args.render.size()?;
    let has_quads = args.dir.join("quads.ply").exists();
    let names = topchart::render::file_names(has_quads);
    let expected: Vec<&str> = names.iter().map(String::as_str).collect();
    if !args.dir.join("charts.ply").exists() {
        return Err(Error::Render(topchart::render::RenderError::Missing(
            args.dir.join("charts.ply").display().to_string(),
        )));
    }
    if !args.force && expected.iter().any(|f| args.dir.join(f).exists()) {
        return Err(Error::OutputExists(args.dir.display().to_string()));
    }
    let written = topchart::render::render_dir(&args.dir, size as usize)?;
    if !args.quiet {
        let names: Vec<serde_json::Value> = written
            .iter()
            .filter_map(|p| {
                p.file_name()
                    .map(|n| n.to_string_lossy().to_string().into())
            })
            .collect();
        println!(
            "wrote {}",
            file_list(&args.dir.display().to_string(), &names)
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn compare(args: &CompareArgs) -> Result<ExitCode, Error> {
    let a = pipeline::read_layout_graph(&args.a)?;
    let b = pipeline::read_layout_graph(&args.b)?;
    let c = a.compare(&b);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&c).unwrap_or_default());
    } else {
        let describe = |s: &topchart::chart::compare::LayoutSummary| {
            let valences: Vec<String> =
                s.valences.iter().map(|(v, n)| format!("{n}×{v}")).collect();
            format!(
                "{} quads, {} octagons, {} nodes (valence {}), {} maxima, {} minima, {} saddles",
                s.quads,
                s.octagons,
                s.nodes,
                valences.join(" "),
                s.maxima,
                s.minima,
                s.saddles
            )
        };
        println!("A: {}", describe(&c.a));
        println!("B: {}", describe(&c.b));
        if c.equivalent {
            println!(
                "equivalent{}",
                if c.mirrored { " (mirror images)" } else { "" }
            );
        } else {
            println!("not equivalent:");
            for d in &c.differences {
                println!("  - {d}");
            }
        }
    }
    Ok(if c.equivalent {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn bench(a: &BenchArgs) -> Result<ExitCode, Error> {
    if a.runs == 0 {
        return Err(Error::Field(topchart::field::FieldError::Spec(
            "--runs must be at least 1".into(),
        )));
    }
    let shared = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes");
    let mut meshes = a.meshes.clone();
    if meshes.is_empty() {
        meshes = [
            "cactus.off",
            "rocker-arm.obj",
            "twirl.off",
            "sphere.obj",
            "torus.obj",
            "eight.off",
            "fertility.off",
            "kitten.nf20k.off",
            "hand_closed.obj",
            "horse.ply",
            "armadillo.obj",
        ]
        .iter()
        .map(|m| shared.join(m))
        .filter(|p| p.exists())
        .map(|p| p.display().to_string())
        .collect();
        if meshes.is_empty() {
            meshes = vec!["builtin:bitorus".into(), "builtin:cactus".into()];
        }
    }
    let mut rows = Vec::new();
    for m in &meshes {
        let input = pipeline::load(m, false)?;
        let name = m.rsplit('/').next().unwrap_or(m).to_string();
        let row = topchart::bench::bench_mesh(&input.mesh, &name, a.runs)?;
        if !a.json {
            eprintln!("{name}: total {:.3} s", row.total);
        }
        rows.push(row);
    }
    // The scaling series: the base mesh's row, then its subdivisions.
    let mut series: Vec<topchart::bench::BenchRow> = Vec::new();
    if a.scaling {
        let file_name = |m: &str| std::path::Path::new(m).file_name().map(|f| f.to_owned());
        // (`meshes` is never empty: without arguments it holds the default meshes.)
        let base_index = meshes
            .iter()
            .position(|m| file_name(m).is_some_and(|f| f == "horse.ply"))
            .unwrap_or(0);
        let base = meshes
            .get(base_index)
            .cloned()
            .unwrap_or_else(|| "builtin:cactus".into());
        series.extend(rows.get(base_index).cloned());
        let input = pipeline::load(&base, false)?;
        let name = file_name(&base).map_or(base.clone(), |f| f.to_string_lossy().into_owned());
        for level in 1..=3u32 {
            let soup = topchart::mesh::shapes::subdivide_soup(&input.mesh, level);
            let (mesh, _) = topchart::mesh::TriMesh::from_soup(&soup)?;
            let row = topchart::bench::bench_mesh(&mesh, &format!("{name} ×4^{level}"), 1)?;
            series.push(row.clone());
            if !a.json {
                eprintln!(
                    "{} ({} V): total {:.3} s",
                    row.mesh, row.vertices, row.total
                );
            }
            rows.push(row);
        }
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&rows).unwrap_or_default()
        );
    } else {
        println!(
            "machine: {} threads; medians of {} runs after a warm-up; seconds\n",
            std::thread::available_parallelism().map_or(0, |n| n.get()),
            a.runs
        );
        print!("{}", topchart::bench::table(&rows));
        let scaling = topchart::bench::scaling_table(&series);
        if !scaling.is_empty() {
            print!(
                "\nscaling, per vertex (stages flagged whose time per vertex grows over {}×):\n\n{scaling}",
                topchart::bench::SCALING_FLAG
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Parses the command line; usage errors become one line on stderr (exit code 2).
fn parse_cli() -> Result<Cli, ExitCode> {
    use clap::error::ErrorKind;
    match Cli::try_parse() {
        Ok(c) => Ok(c),
        Err(e) => match e.kind() {
            ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                let _ = e.print();
                Err(
                    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                        ExitCode::from(2)
                    } else {
                        ExitCode::SUCCESS
                    },
                )
            }
            _ => {
                // One line: clap's first paragraph (for a missing argument it names the
                // argument on the following lines), without usage and tips.
                let text = e.to_string();
                let first: Vec<&str> = text
                    .lines()
                    .map(str::trim)
                    .take_while(|l| !l.is_empty())
                    .collect();
                let first = if first.is_empty() {
                    "error: invalid arguments".to_string()
                } else {
                    first.join(" ")
                };
                eprintln!("{first} (see topchart --help)");
                Err(ExitCode::from(2))
            }
        },
    }
}

fn main() -> ExitCode {
    let cli = match parse_cli() {
        Ok(c) => c,
        Err(code) => return code,
    };
    let result = match &cli.command {
        Command::Info { mesh, json } => info(mesh, *json),
        Command::Field { run, field: f } => field(run, f),
        Command::Chart {
            run,
            field: f,
            layout,
        } => chart(run, f, layout),
        Command::Remesh {
            run,
            field: f,
            layout,
            quad,
            render: r,
        } => remesh(run, f, layout, quad, r),
        Command::Demo(args) => demo(args),
        Command::Bench(args) => bench(args),
        Command::Render(args) => render(args),
        Command::Compare(args) => compare(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            let hint = match &e {
                Error::Invalid(inv) => format!(" — hint: {}", inv.primary.hint()),
                _ => String::new(),
            };
            eprintln!("error: {e}{hint}");
            if e.is_input_error() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
