//! Diagnostics (not a test): where the quad mesh of a mesh has its worst elements.
//!
//! `cargo run --release --example quad_diag MESH [--quads N] [--diameter] [--prominence P --tips K]
//! [--d D] [--stretch S] [--chains] [--times]` prints, for the quads with the smallest scaled
//! Jacobian after repair, their chart, chart kind and size, position in the chart's grid,
//! vertex kinds, the scaled Jacobian before and after repair, the spread of the surface
//! normals at their corners and the chart map's smallest area ratio; and the input vertices
//! farthest from the quads, with their chart's sides (length over the edge length / count).
//! `--prominence P --tips K`: protrusion tips as extrema with these options; `--d D`: the
//! rhombus size; `--chains`: for every side of a far vertex's chart, how many sides its chain
//! has and the longest of them (over the edge length) — one count serves them all.

use topchart::mesh::bvh::Bvh;
use topchart::mesh::trimesh::{cross, dot, norm, scale, sub};
use topchart::pipeline::{self, FieldConfig};
use topchart::quad::smooth::{quad_min_scaled_jacobian, scaled_jacobian_against};
use topchart::quad::{Density, QuadOptions, quadrangulate};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: quad_diag MESH [--quads N] [options: see the source]");
        return;
    };
    // The value after option `name`, if given and parsable.
    fn value<T: std::str::FromStr>(args: &[String], name: &str) -> Option<T> {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|s| s.parse().ok())
    }
    let n = value(&args, "--quads").unwrap_or(topchart::quad::DEFAULT_QUADS);
    let input = pipeline::load(path, false).expect("load");
    let mut cfg = FieldConfig::default();
    if args.iter().any(|a| a == "--diameter") {
        cfg.field.extrema = topchart::field::fields::ExtremaRule::Diameter;
    }
    if let (Some(prominence), Some(max_tips)) =
        (value(&args, "--prominence"), value(&args, "--tips"))
    {
        cfg.field.extrema = topchart::field::fields::ExtremaRule::Tips {
            max_tips,
            prominence,
        };
    }
    let topo = pipeline::topology(&input.mesh, &cfg).expect("topology");
    let mut lopts = topchart::chart::LayoutOptions::default();
    if let Some(d) = value(&args, "--d") {
        lopts.d = d;
    }
    let layout = topchart::chart::build_layout(&input.mesh, &topo, &lopts).expect("layout");
    let stretch = value(&args, "--stretch").unwrap_or(topchart::quad::DEFAULT_STRETCH_ITERATIONS);
    let opts = QuadOptions {
        density: Density::Quads(n),
        stretch_iterations: stretch,
        ..Default::default()
    };
    let raw = quadrangulate(
        &layout,
        &QuadOptions {
            untangle: false,
            ..opts
        },
    )
    .expect("raw");
    let q = quadrangulate(&layout, &opts).expect("quads");
    if args.iter().any(|a| a == "--times") {
        for _ in 0..2 {
            println!("{:?}", stage_times(&layout, stretch));
        }
    }
    let mesh = &input.mesh;
    let tris = mesh.face_indices();
    let bvh = Bvh::new(mesh.positions(), &tris);
    let nrm: Vec<[f64; 3]> = mesh.face_ids().map(|f| mesh.face_normal(f)).collect();
    // quad index -> (chart index, x, y)
    let mut loc = Vec::new();
    for (ci, r) in q.sides.charts.iter().enumerate() {
        for y in 0..r.size[1] {
            for x in 0..r.size[0] {
                loc.push((ci, x, y));
            }
        }
    }
    let surf_sj = |pos: &[[f64; 3]], qd: &[u32; 4]| {
        let p = qd.map(|i| pos[i as usize]);
        let mut m = f64::INFINITY;
        for i in 0..4 {
            let c = bvh.closest(p[i]).expect("closest");
            let nn = nrm[c.triangle];
            let e1 = sub(p[(i + 1) % 4], p[i]);
            let e2 = sub(p[(i + 3) % 4], p[i]);
            m = m.min(dot(cross(e1, e2), nn) / (norm(e1) * norm(e2)));
        }
        m
    };
    let mut order: Vec<(f64, usize)> = q
        .mesh
        .quads
        .iter()
        .enumerate()
        .map(|(i, qd)| {
            (
                quad_min_scaled_jacobian(&qd.map(|k| q.mesh.positions[k as usize])),
                i,
            )
        })
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let nonpos = order.iter().filter(|o| o.0 <= 0.0).count();
    let raw_nonpos = raw
        .mesh
        .quads
        .iter()
        .filter(|qd| quad_min_scaled_jacobian(&qd.map(|k| raw.mesh.positions[k as usize])) <= 0.0)
        .count();
    let flipped = |m: &topchart::quad::QuadMesh| {
        m.quads
            .iter()
            .filter(|qd| {
                let p = qd.map(|k| m.positions[k as usize]);
                let mut nn = [0.0; 3];
                let mut sn = [0.0; 3];
                for i in 0..4 {
                    nn = topchart::mesh::trimesh::add(nn, cross(p[i], p[(i + 1) % 4]));
                    sn = topchart::mesh::trimesh::add(
                        sn,
                        nrm[bvh.closest(p[i]).expect("c").triangle],
                    );
                }
                dot(nn, sn) <= 0.0
            })
            .count()
    };
    println!(
        "flipped vs surface: raw {} repaired {}",
        flipped(&raw.mesh),
        flipped(&q.mesh)
    );
    let hd = |m: &topchart::quad::QuadMesh| {
        let qt = pipeline::quad_triangles(&m.quads);
        pipeline::hausdorff((&m.positions, &qt), (mesh.positions(), &tris)).relative
    };
    println!(
        "{path}: {} quads, {} charts, edge length {:.4}; SJ<=0: raw {raw_nonpos}, repaired {nonpos}; repaired {} vertices; H/diag raw {:.5} repaired {:.5}; quad time {:.3}s",
        q.mesh.quads.len(),
        q.sides.charts.len(),
        q.edge_length,
        q.repaired,
        hd(&raw.mesh),
        hd(&q.mesh),
        q.seconds
    );
    {
        // Where the Hausdorff distance is attained (input -> quads).
        let qt = pipeline::quad_triangles(&q.mesh.quads);
        let qb = Bvh::new(&q.mesh.positions, &qt);
        let mut far: Vec<(f64, usize)> = (0..mesh.vertex_count())
            .map(|v| {
                let p = mesh.position(topchart::mesh::VertexId(v as u32));
                (
                    qb.closest(p)
                        .map(|c| c.distance_squared.sqrt())
                        .unwrap_or(0.0),
                    v,
                )
            })
            .collect();
        far.sort_by(|a, b| b.0.total_cmp(&a.0));
        let (lo, hi) = mesh.bounding_box();
        let diag = norm(sub(hi, lo));
        let mut seen = std::collections::BTreeSet::new();
        for &(d, v) in far.iter() {
            let p = mesh.position(topchart::mesh::VertexId(v as u32));
            let Some(c) = qb.closest(p) else { continue };
            let qi = c.triangle / 2;
            let (ci, x, y) = loc[qi];
            if !seen.insert(ci) {
                continue;
            }
            let r = &q.sides.charts[ci];
            let lens: Vec<String> = r
                .sides
                .iter()
                .map(|&(g, _)| {
                    let sd = &q.sides.sides[g as usize];
                    format!("{:.1}/{}", sd.length / q.edge_length, q.sides.side_count(g))
                })
                .collect();
            let area: f64 = layout.charts[r.chart as usize]
                .faces
                .iter()
                .map(|&f| {
                    let [a, b, c] = layout
                        .mesh
                        .face_vertices(f)
                        .map(|x| layout.mesh.position(x));
                    0.5 * norm(cross(sub(b, a), sub(c, a)))
                })
                .sum();
            println!(
                "  far: input v{v} {:.4} of diag -> chart {} {:?} {}x{} quad ({x},{y}); area/L^2 {:.1}; sides len/L / count [{}]",
                d / diag,
                r.chart,
                r.kind,
                r.size[0],
                r.size[1],
                area / q.edge_length.powi(2),
                lens.join(" ")
            );
            if args.iter().any(|a| a == "--chains") {
                for &(g, _) in &r.sides {
                    let ch = &q.sides.chains[q.sides.sides[g as usize].chain as usize];
                    let mut l: Vec<f64> = ch
                        .sides
                        .iter()
                        .map(|&s| q.sides.sides[s as usize].length / q.edge_length)
                        .collect();
                    l.sort_by(|a, b| b.total_cmp(a));
                    let txt: Vec<String> = l.iter().take(24).map(|x| format!("{x:.1}")).collect();
                    println!(
                        "    chain of side {g}: {} sides, count {}: {}",
                        l.len(),
                        ch.count,
                        txt.join(" ")
                    );
                }
            }
            if seen.len() == 1 {
                let prep = topchart::quad::map::prepare(&layout, &q.sides).expect("prep");
                let maps =
                    topchart::quad::map::map_all(&prep, &q.sides, stretch, false).expect("maps");
                let pts = maps[ci].half_lattice(&prep.mesh, r).0;
                let stride = 2 * r.size[0] as usize + 1;
                let (x, y) = (x as usize, y as usize);
                let at = |i: usize, j: usize| pts[j * stride + i];
                let g = |a: [f64; 3], b: [f64; 3], m: [f64; 3]| {
                    norm(sub(topchart::mesh::trimesh::lerp(a, b, 0.5), m)) / diag
                };
                println!(
                    "    indicator at that quad: bottom {:.4} top {:.4} left {:.4} right {:.4} centre {:.4}; raw corners vs lattice {:.2e}",
                    g(at(2 * x, 2 * y), at(2 * x + 2, 2 * y), at(2 * x + 1, 2 * y)),
                    g(
                        at(2 * x, 2 * y + 2),
                        at(2 * x + 2, 2 * y + 2),
                        at(2 * x + 1, 2 * y + 2)
                    ),
                    g(at(2 * x, 2 * y), at(2 * x, 2 * y + 2), at(2 * x, 2 * y + 1)),
                    g(
                        at(2 * x + 2, 2 * y),
                        at(2 * x + 2, 2 * y + 2),
                        at(2 * x + 2, 2 * y + 1)
                    ),
                    g(
                        topchart::mesh::trimesh::lerp(
                            at(2 * x, 2 * y),
                            at(2 * x + 2, 2 * y + 2),
                            0.5
                        ),
                        topchart::mesh::trimesh::lerp(
                            at(2 * x + 2, 2 * y),
                            at(2 * x, 2 * y + 2),
                            0.5
                        ),
                        at(2 * x + 1, 2 * y + 1)
                    ),
                    {
                        let qd = raw.mesh.quads[qi];
                        let c = [
                            at(2 * x, 2 * y),
                            at(2 * x + 2, 2 * y),
                            at(2 * x + 2, 2 * y + 2),
                            at(2 * x, 2 * y + 2),
                        ];
                        (0..4)
                            .map(|k| norm(sub(raw.mesh.positions[qd[k] as usize], c[k])))
                            .fold(0.0, f64::max)
                            / diag
                    }
                );
                let vp = mesh.position(topchart::mesh::VertexId(v as u32));
                let dpts = pts
                    .iter()
                    .map(|&pp| norm(sub(pp, vp)))
                    .fold(f64::INFINITY, f64::min);
                println!(
                    "    far vertex to nearest half-lattice point of the chart: {:.4}",
                    dpts / diag
                );
            }
            if seen.len() >= 5 {
                break;
            }
        }
    }
    let maps_min: Vec<f64> = {
        let prep = topchart::quad::map::prepare(&layout, &q.sides).expect("prep");
        let maps = topchart::quad::map::map_all(&prep, &q.sides, stretch, false).expect("maps");
        maps.iter().map(|m| m.min_area_ratio).collect()
    };
    for &(sj, qi) in order.iter().take(12) {
        let qd = q.mesh.quads[qi];
        let (ci, x, y) = loc[qi];
        let r = &q.sides.charts[ci];
        let p = qd.map(|k| q.mesh.positions[k as usize]);
        let ns: Vec<[f64; 3]> = p
            .iter()
            .map(|&x| nrm[bvh.closest(x).expect("c").triangle])
            .collect();
        let mut spread: f64 = 1.0;
        for a in 0..4 {
            for b in a + 1..4 {
                spread = spread.min(dot(ns[a], ns[b]));
            }
        }
        let mut sum = [0.0; 3];
        for v in &ns {
            sum = topchart::mesh::trimesh::add(sum, *v);
        }
        let sum = scale(sum, 1.0 / norm(sum));
        let rp = raw.mesh.quads[qi].map(|k| raw.mesh.positions[k as usize]);
        let kinds: String = qd
            .iter()
            .map(|&k| match q.mesh.kind[k as usize] {
                topchart::quad::extract::VertexKind::Node => 'N',
                topchart::quad::extract::VertexKind::Side => 'S',
                topchart::quad::extract::VertexKind::Interior => 'I',
            })
            .collect();
        let edges: Vec<String> = (0..4)
            .map(|i| format!("{:.3}", norm(sub(p[(i + 1) % 4], p[i])) / q.edge_length))
            .collect();
        println!(
            "quad {qi} chart {} {:?} {}x{} at ({x},{y}) [{kinds}] SJ {sj:.3} (raw {:.3}; vs surface {:.3}, vs summed normal {:.3}) normal spread cos {spread:.3} edges/L [{}] map min area {:.2e}",
            r.chart,
            r.kind,
            r.size[0],
            r.size[1],
            quad_min_scaled_jacobian(&rp),
            surf_sj(&q.mesh.positions, &qd),
            scaled_jacobian_against(&p, sum),
            edges.join(" "),
            maps_min[ci]
        );
    }
}

/// Times of the quad stages (seconds).
#[allow(dead_code)]
pub fn stage_times(layout: &topchart::chart::Layout, stretch: usize) -> Vec<(&'static str, f64)> {
    use std::time::Instant;
    let mut out = Vec::new();
    let t = Instant::now();
    let mut sides = topchart::quad::SideLayout::new(layout).expect("sides");
    let l = sides.edge_length_for(topchart::quad::DEFAULT_QUADS as u64);
    sides.set_counts(l);
    out.push(("sides+counts", t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let prep = topchart::quad::map::prepare(layout, &sides).expect("prep");
    out.push(("prepare", t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let maps = topchart::quad::map::map_all(&prep, &sides, stretch, false).expect("maps");
    out.push(("map_all", t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let mut m = topchart::quad::extract::extract(layout, &sides, &maps).expect("extract");
    out.push(("extract", t.elapsed().as_secs_f64()));
    for (name, metric) in [
        (
            "untangle_reference",
            topchart::quad::smooth::RepairMetric::Reference,
        ),
        (
            "untangle_own",
            topchart::quad::smooth::RepairMetric::OwnNormal,
        ),
    ] {
        let mut c = m.clone();
        let t = Instant::now();
        topchart::quad::smooth::untangle_with(
            &mut c,
            &prep.mesh,
            &prep.faces,
            metric,
            topchart::quad::smooth::Acceptance::RaiseSmallest,
        );
        out.push((name, t.elapsed().as_secs_f64()));
    }
    let t = Instant::now();
    topchart::quad::smooth::untangle(&mut m, &prep.mesh, &prep.faces);
    out.push(("untangle", t.elapsed().as_secs_f64()));
    out
}
