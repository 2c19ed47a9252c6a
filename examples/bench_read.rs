//! Reader benchmark: `cargo run --release --example bench_read`.
//!
//! Times (median of several runs) reading `../shared/meshes/horse.ply` and a generated
//! 1M-vertex / 2M-triangle torus written as binary PLY (and, for reference, as OBJ) to a
//! temporary directory. Targets: horse < 50 ms, 1M-vertex binary PLY < 1.5 s (release).

use std::path::Path;
use std::time::{Duration, Instant};

use topchart::io::{PlyEncoding, PlyOut, read_mesh, write_obj, write_ply};

fn median_time(runs: usize, mut f: impl FnMut() -> usize) -> (Duration, usize) {
    let mut times = Vec::with_capacity(runs);
    let mut n = 0;
    for _ in 0..runs {
        let t = Instant::now();
        n = f();
        times.push(t.elapsed());
    }
    times.sort();
    (times[runs / 2], n)
}

/// An `nu × nv` torus grid: `nu·nv` vertices, `2·nu·nv` triangles.
fn torus(nu: u32, nv: u32) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let (big_r, r) = (2.0, 0.7);
    let mut pos = Vec::with_capacity((nu * nv) as usize);
    for i in 0..nu {
        let u = f64::from(i) / f64::from(nu) * std::f64::consts::TAU;
        for j in 0..nv {
            let v = f64::from(j) / f64::from(nv) * std::f64::consts::TAU;
            pos.push([
                (big_r + r * v.cos()) * u.cos(),
                (big_r + r * v.cos()) * u.sin(),
                r * v.sin(),
            ]);
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut tris = Vec::with_capacity(2 * pos.len());
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    (pos, tris)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let horse = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes/horse.ply");
    let (t, n) = median_time(15, || read_mesh(&horse).map_or(0, |s| s.triangles.len()));
    println!(
        "horse.ply ({n} triangles): median {:.2} ms (target < 50 ms)",
        t.as_secs_f64() * 1e3
    );

    let dir = std::env::temp_dir().join(format!("topchart-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let (pos, tris) = torus(1000, 1000);
    let ply = dir.join("torus_1m.ply");
    let t = Instant::now();
    write_ply(
        &ply,
        &PlyOut::new(&pos, &tris),
        PlyEncoding::BinaryLittleEndian,
    )?;
    println!(
        "write 1M-vertex binary PLY: {:.0} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
    let (t, n) = median_time(5, || read_mesh(&ply).map_or(0, |s| s.positions.len()));
    println!(
        "torus_1m.ply ({n} vertices, {} triangles): median {:.0} ms (target < 1500 ms)",
        tris.len(),
        t.as_secs_f64() * 1e3
    );
    let obj = dir.join("torus_1m.obj");
    write_obj(&obj, &pos, &tris)?;
    let (t, n) = median_time(3, || read_mesh(&obj).map_or(0, |s| s.positions.len()));
    println!(
        "torus_1m.obj ({n} vertices, text): median {:.0} ms",
        t.as_secs_f64() * 1e3
    );
    let ascii = dir.join("torus_1m_ascii.ply");
    write_ply(&ascii, &PlyOut::new(&pos, &tris), PlyEncoding::Ascii)?;
    let (t, n) = median_time(3, || read_mesh(&ascii).map_or(0, |s| s.positions.len()));
    println!(
        "torus_1m_ascii.ply ({n} vertices, text): median {:.0} ms",
        t.as_secs_f64() * 1e3
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
