//! Diagnostics (not a test): where the quad mesh of a mesh is farthest from the input.
//!
//! `cargo run --release --example hausdorff_where MESH [--quads N]` prints the input points
//! farthest from the quad mesh (and the quad points farthest from the input) with the chart
//! of the nearest quad, its kind and its grid size.

use topchart::mesh::bvh::Bvh;
use topchart::pipeline::{self, FieldConfig};
use topchart::quad::{Density, QuadOptions, quadrangulate};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: hausdorff_where MESH [--quads N]");
        return;
    };
    let n = args
        .iter()
        .position(|a| a == "--quads")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(topchart::quad::DEFAULT_QUADS);
    let input = pipeline::load(path, false).expect("load");
    let topo = pipeline::topology(&input.mesh, &FieldConfig::default()).expect("topology");
    let layout =
        topchart::chart::build_layout(&input.mesh, &topo, &Default::default()).expect("layout");
    let refine = args
        .iter()
        .position(|a| a == "--refine-rounds")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(topchart::quad::DEFAULT_REFINE_ROUNDS);
    let opts = QuadOptions {
        density: Density::Quads(n),
        refine_rounds: refine,
        ..Default::default()
    };
    let q = quadrangulate(&layout, &opts).expect("quads");
    let mesh = &input.mesh;
    let tris = mesh.face_indices();
    let qtris = pipeline::quad_triangles(&q.mesh.quads);
    let bvh_in = Bvh::new(mesh.positions(), &tris);
    let bvh_q = Bvh::new(&q.mesh.positions, &qtris);
    let h = pipeline::hausdorff((&q.mesh.positions, &qtris), (mesh.positions(), &tris));
    println!(
        "{path}: {} quads, min SJ {:.3}, edge length {:.4}, Hausdorff {:.4} of diagonal (forward {:.4}, backward {:.4})",
        q.mesh.quads.len(),
        topchart::quad::quality::quad_quality(&q.mesh).min_scaled_jacobian,
        q.edge_length / h.diagonal,
        h.relative,
        h.forward / h.diagonal,
        h.backward / h.diagonal
    );
    let describe = |quad: usize| {
        let c = q.mesh.chart[quad] as usize;
        let r = &q.sides.charts[c];
        format!(
            "chart {c} ({:?}, {}x{})",
            layout.charts[c].kind, r.size[0], r.size[1]
        )
    };
    let mut back: Vec<(f64, usize)> = mesh
        .positions()
        .iter()
        .enumerate()
        .filter_map(|(i, &p)| bvh_q.closest(p).map(|c| (c.distance_squared.sqrt(), i)))
        .collect();
    back.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("input vertices farthest from the quads:");
    for &(d, i) in back.iter().take(8) {
        let p = mesh.positions()[i];
        let c = bvh_q.closest(p).map(|c| c.triangle / 2).unwrap_or(0);
        println!(
            "  v{i} {:.4} at {:?}: nearest {}",
            d / h.diagonal,
            p,
            describe(c)
        );
    }
    // The chart nearest the worst input point: its area, boundary length and grid.
    if let Some(&(_, i)) = back.first() {
        let p = mesh.positions()[i];
        let c = bvh_q
            .closest(p)
            .map(|c| q.mesh.chart[c.triangle / 2] as usize)
            .unwrap_or(0);
        let ch = &layout.charts[c];
        let lm = &layout.mesh;
        let area: f64 = ch.faces.iter().map(|&f| lm.face_area(f)).sum();
        let mut perim = 0.0;
        for k in 0..ch.boundary.len() {
            let a = lm.position(ch.boundary[k]);
            let b = lm.position(ch.boundary[(k + 1) % ch.boundary.len()]);
            perim += ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        }
        let r = &q.sides.charts[c];
        let l = q.edge_length;
        println!(
            "chart {c}: {} faces, area {:.1} L^2 (grid {}), boundary {:.1} L (grid {}), corners {:?}",
            ch.faces.len(),
            area / (l * l),
            r.size[0] * r.size[1],
            perim / l,
            2 * (r.size[0] + r.size[1]),
            ch.corners.iter().map(|v| v.idx()).collect::<Vec<_>>()
        );
    }
    let mut fwd: Vec<(f64, usize)> = q
        .mesh
        .positions
        .iter()
        .enumerate()
        .filter_map(|(i, &p)| bvh_in.closest(p).map(|c| (c.distance_squared.sqrt(), i)))
        .collect();
    fwd.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("quad vertices farthest from the input:");
    for &(d, i) in fwd.iter().take(5) {
        println!(
            "  q{i} {:.4} at {:?} ({:?})",
            d / h.diagonal,
            q.mesh.positions[i],
            q.mesh.kind[i]
        );
    }
}
