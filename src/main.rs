//! `topchart`: command-line front end. Exit codes: 0 success, 2 invalid input or usage,
//! 1 internal error.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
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
builtin:NAME for a generated shape (builtin:sphere, builtin:torus, builtin:tetrahedron, \
builtin:octahedron). Vertex and face numbers in messages are 0-based positions in the file.\n\n\
Exit codes: 0 success, 2 invalid input or usage, 1 internal error.",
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
        /// Mesh file or builtin:NAME.
        mesh: String,
        #[command(flatten)]
        field: FieldArgs,
        /// Output directory (created if missing).
        #[arg(short, long, value_name = "DIR")]
        output: PathBuf,
        /// Overwrite results already in the output directory.
        #[arg(long)]
        force: bool,
        /// Keep only the largest connected component of the input.
        #[arg(long)]
        largest_component: bool,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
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
    /// Default: 0.01 for height, eigen, distance and file fields; 0 (off) for harmonic and
    /// biharmonic.
    #[arg(long, value_name = "EPS")]
    persistence: Option<f64>,
    /// PLY vertex property read by --field file:PATH.ply.
    #[arg(long, default_value = "f", value_name = "NAME")]
    property: String,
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
    Ok(FieldConfig {
        field: FieldOptions {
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

fn field(
    mesh: &str,
    args: &FieldArgs,
    out: &std::path::Path,
    force: bool,
    largest: bool,
    json: bool,
) -> Result<ExitCode, Error> {
    let cfg = field_config(args)?;
    let input = pipeline::load(mesh, largest)?;
    let topo = pipeline::topology(&input.mesh, &cfg)?;
    pipeline::prepare_output_dir(out, &["field.ply", "reeb.json"], force)?;
    pipeline::write_field_outputs(out, &input.mesh, &topo)?;
    let (nmin, nmax, nsad) = critical::count(&topo.critical_points);
    if json {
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
    } else {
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Info { mesh, json } => info(mesh, *json),
        Command::Field {
            mesh,
            field: f,
            output,
            force,
            largest_component,
            json,
        } => field(mesh, f, output, *force, *largest_component, *json),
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
