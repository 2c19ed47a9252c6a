//! Prints the protrusion tips of a mesh (vertex, position, prominence).
//!
//! `cargo run --release --example tips MESH [PROMINENCE]`
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: tips MESH [PROMINENCE]");
        return;
    };
    let input = match topchart::pipeline::load(path, false) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("{e}");
            return;
        }
    };
    let mut opts = topchart::topology::tips::TipOptions::default();
    if let Some(p) = args.get(1).and_then(|s| s.parse().ok()) {
        opts.prominence = p;
        opts.max_tips = 20;
    }
    let t0 = std::time::Instant::now();
    let tips = topchart::topology::tips::protrusion_tips(&input.mesh, &opts);
    eprintln!("{:.3} s", t0.elapsed().as_secs_f64());
    for t in tips {
        let p = input.mesh.position(t.vertex);
        println!(
            "{} {:.4} {:.4} {:.4} prominence {:.3}",
            t.vertex.0, p[0], p[1], p[2], t.prominence
        );
    }
}
