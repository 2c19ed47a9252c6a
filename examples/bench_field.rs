//! Benchmark (not a test): harmonic field + Reeb graph per stage, on horse.ply and on a
//! ~1M-vertex subdivision of it. Run: `cargo run --release --example bench_field [MESH...]`.

use std::time::Instant;

use topchart::field::geodesic::diameter_endpoints;
use topchart::field::laplacian::{LaplacianKind, laplacian};
use topchart::field::solver::DirichletSolver;
use topchart::field::{FieldOptions, SimpleFunction, compute_field};
use topchart::mesh::{TriMesh, shapes};
use topchart::topology::{ReebGraph, critical};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn bench(name: &str, mesh: &TriMesh, runs: usize) {
    let mut t = vec![Vec::new(); 7];
    for _ in 0..runs {
        let t0 = Instant::now();
        let (a, b) = diameter_endpoints(mesh);
        t[0].push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        let l = laplacian(mesh, LaplacianKind::Clamped).expect("laplacian");
        t[1].push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        let s = DirichletSolver::new(&l, &[a.idx(), b.idx()]).expect("factor");
        t[2].push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        let _x = s.solve(&[0.0, 1.0], None).expect("solve");
        t[3].push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        let field = compute_field(mesh, &FieldOptions::default()).expect("field");
        t[4].push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        let f = SimpleFunction::new(&field.values);
        let _cp = critical::critical_points(mesh, &f);
        let _r = ReebGraph::compute(mesh, &f).expect("reeb");
        t[5].push(t0.elapsed().as_secs_f64());
    }
    let m: Vec<f64> = t
        .into_iter()
        .filter(|x| !x.is_empty())
        .map(median)
        .collect();
    println!(
        "{name:>12} {:>9} V | diameter {:.3} | laplacian {:.3} | factor {:.3} | solve {:.3} | \
         field total {:.3} | simple+critical+reeb {:.3} | field+reeb {:.3} s",
        mesh.vertex_count(),
        m[0],
        m[1],
        m[2],
        m[3],
        m[4],
        m[5],
        m[4] + m[5]
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let paths = if args.is_empty() {
        vec![format!(
            "{}/../shared/meshes/horse.ply",
            env!("CARGO_MANIFEST_DIR")
        )]
    } else {
        args
    };
    for p in paths {
        let soup = match topchart::io::read_mesh(p.as_ref()) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("skipping {p}: {e}");
                continue;
            }
        };
        let (mesh, _) = TriMesh::from_soup(&soup).expect("valid mesh");
        let name = std::path::Path::new(&p)
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        bench(&name, &mesh, 5);
        let big = shapes::subdivide_soup(&mesh, 2);
        let (big, _) = TriMesh::from_soup(&big).expect("valid subdivision");
        bench(&format!("{name} x16"), &big, 1);
    }
}
