//! Benchmark (not a test): the whole `remesh` pipeline per stage, median of several runs.
//!
//! `cargo run --release --example bench_remesh [MESH...]` (default: ../shared/meshes/horse.ply).

use std::time::Instant;

use topchart::pipeline::{self, FieldConfig};
use topchart::quad::{QuadOptions, quadrangulate};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let meshes = if args.is_empty() {
        vec![format!(
            "{}/../shared/meshes/horse.ply",
            env!("CARGO_MANIFEST_DIR")
        )]
    } else {
        args
    };
    for path in meshes {
        let runs = 5;
        let mut t = vec![Vec::new(); 7];
        let mut quads = 0;
        for _ in 0..=runs {
            let t0 = Instant::now();
            let input = match pipeline::load(&path, false) {
                Ok(i) => i,
                Err(e) => {
                    eprintln!("{path}: {e}");
                    break;
                }
            };
            let load = t0.elapsed().as_secs_f64();
            let topo = pipeline::topology(&input.mesh, &FieldConfig::default()).expect("topology");
            let layout = topchart::chart::build_layout(&input.mesh, &topo, &Default::default())
                .expect("layout");
            let tq = Instant::now();
            let q = quadrangulate(&layout, &QuadOptions::default()).expect("quads");
            let quad = tq.elapsed().as_secs_f64();
            let dir = std::env::temp_dir().join(format!("bench-remesh-{}", std::process::id()));
            let _ = std::fs::create_dir_all(&dir);
            let tw = Instant::now();
            pipeline::write_quad_outputs(&dir, &q, &layout).expect("write");
            let write = tw.elapsed().as_secs_f64();
            let _ = std::fs::remove_dir_all(&dir);
            let total = t0.elapsed().as_secs_f64();
            quads = q.mesh.quads.len();
            for (k, x) in [
                load,
                topo.field_seconds + topo.reeb_seconds,
                layout.chart_seconds,
                layout.t_removal_seconds,
                quad,
                write,
                total,
            ]
            .into_iter()
            .enumerate()
            {
                t[k].push(x);
            }
        }
        if t[0].len() < 2 {
            continue;
        }
        // Drop the warm-up run.
        let t: Vec<f64> = t.into_iter().map(|v| median(v[1..].to_vec())).collect();
        println!(
            "{path}: {quads} quads | load {:.3} | field+reeb {:.3} | charts {:.3} | t-junctions {:.3} | quads {:.3} | write {:.3} | total {:.3} s (median of {runs})",
            t[0], t[1], t[2], t[3], t[4], t[5], t[6]
        );
    }
}
