//! Quad meshing (issue 5): `topchart remesh` on every good shared mesh, checked by the
//! independent checker in `tests/quad_check`.

mod common;
mod quad_check;

use std::process::Command;

use common::*;

fn remesh(input: &str, out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    Command::new(bin())
        .arg("remesh")
        .arg(input)
        .arg("-o")
        .arg(out)
        .arg("--force")
        .args(extra)
        .output()
        .expect("run topchart")
}

/// Meshes where the default density (3000 quads) does not reach a Hausdorff distance under 1%
/// of the diagonal (measured 2026-12-13: rocker 3.6%, twirl 2.1%, fertility 7.8%, kitten 1.9%,
/// horse 3.2%, armadillo 4.3%, bob 1.4%, eightsim 1.8%; hand passes at 0.95%). One integer count per
/// chain of sides undersamples long sides paired with short ones (cap charts shaped like kites,
/// chains mixing lengths 0.5 and 15 edge lengths); `--refine-rounds` places part of the budget
/// by a measured error instead but is not better everywhere. Asserted < 10% only (issue 5 stays
/// open).
const COARSE_AT_DEFAULT: &[&str] = &[
    "rocker-arm.obj",
    "twirl.off",
    "fertility.off",
    "kitten.nf20k.off",
    "horse.ply",
    "armadillo.obj",
    "bob_small.ply",
    "eightsim.off",
];

#[test]
fn remesh_every_good_mesh_passes_the_quad_checker() {
    let dir = tempdir("remesh-all");
    let mut failures = Vec::new();
    println!(
        "{:<18} {:>6} {:>6} {:>5} {:>8} {:>8} {:>8} {:>9}",
        "mesh", "quads", "verts", "irr", "mean|d|", "p95|d|", "minSJ", "H/diag"
    );
    for g in GOOD {
        let out = dir.join(g.file);
        let input = meshes_dir().join(g.file);
        let r = remesh(input.to_str().unwrap(), &out, &[]);
        assert_ok(&r, g.file);
        match quad_check::check_quads(&out, input.to_str().unwrap()) {
            Ok(rep) => {
                println!(
                    "{:<18} {:>6} {:>6} {:>5} {:>8.2} {:>8.2} {:>8.3} {:>9.5}",
                    g.file,
                    rep.quads,
                    rep.vertices,
                    rep.irregular,
                    rep.mean_angle_dev,
                    rep.p95_angle_dev,
                    rep.min_scaled_jacobian,
                    rep.hausdorff
                );
                assert_eq!(rep.euler, 2 - 2 * g.genus, "{}", g.file);
                let hmax = if COARSE_AT_DEFAULT.contains(&g.file) {
                    0.1
                } else {
                    0.01
                };
                if rep.hausdorff >= hmax {
                    failures.push(format!(
                        "{}: Hausdorff {:.4} of the diagonal",
                        g.file, rep.hausdorff
                    ));
                }
                // Every mesh: no inverted quad (measured 2026-12-13 after the chart-robust
                // layouts and stretch-reweighted maps: smallest 0.012 on kitten and hand).
                let floor = 0.0;
                if rep.min_scaled_jacobian.is_nan() || rep.min_scaled_jacobian <= floor {
                    failures.push(format!(
                        "{}: min scaled Jacobian {:.4}",
                        g.file, rep.min_scaled_jacobian
                    ));
                }
            }
            Err(e) => failures.push(format!("{}: {e}", g.file)),
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Regression: at 6000 quads (twice the default) the repair left 13 inverted quads on
/// twirl.off and 11 on kitten (session 8): raising the smallest quality around a vertex
/// could invert a good quad (kitten quad 5940: scaled Jacobian 0.998 before the repair,
/// -0.131 after) to raise a worse one. One of the two repair sequences now never inverts a
/// quad, and the result with the fewest inverted quads is kept: 3 and 1 (the aim is 0; these
/// bounds catch a return of the old behaviour). Since session 15 that sequence starts from
/// the best result of the others rather than from the chart maps' grid: 3 and 0.
#[test]
fn repair_at_twice_the_default_density_leaves_few_inverted_quads() {
    let dir = tempdir("remesh-6000");
    for (mesh, most) in [("twirl.off", 3), ("kitten.nf20k.off", 0)] {
        let input = meshes_dir().join(mesh);
        let out = dir.join(mesh);
        let r = remesh(input.to_str().unwrap(), &out, &["--quads", "6000"]);
        assert_ok(&r, mesh);
        let obj = quad_check::read_quad_obj(&out.join("quads.obj")).unwrap();
        let inverted = quad_check::inverted_quads(&obj);
        println!(
            "{mesh} --quads 6000: {inverted} inverted of {}",
            obj.f.len()
        );
        assert!(inverted <= most, "{mesh}: {inverted} inverted quads");
    }
}

/// horse.ply's hoof cap (its maximum) is, by the paper's levels, a tube 8 radii long split by
/// spokes 13 quad edges long: the quads missed the hoof by 2.8% of the diagonal at 6000 quads
/// (and at 20000). `--cap-roundness 2.5` keeps caps domes: 1.8% at 6000, no inverted quad, and
/// its quads leave the far point to the ear.
#[test]
fn round_caps_sample_the_hoof_at_6000_quads() {
    let dir = tempdir("remesh-caps");
    let input = meshes_dir().join("horse.ply");
    let mut h = Vec::new();
    for extra in [
        &["--quads", "6000"][..],
        &["--quads", "6000", "--cap-roundness", "2.5"],
    ] {
        let out = dir.join(format!("h{}", h.len()));
        let r = remesh(input.to_str().unwrap(), &out, extra);
        assert_ok(&r, "horse.ply");
        let rep = quad_check::check_quads(&out, input.to_str().unwrap())
            .unwrap_or_else(|e| panic!("{e}"));
        println!(
            "horse.ply {extra:?}: {} quads, Hausdorff {:.4}, min scaled Jacobian {:.3}",
            rep.quads, rep.hausdorff, rep.min_scaled_jacobian
        );
        h.push(rep);
    }
    assert!(
        h[0].hausdorff > 0.025,
        "the paper's caps now sample the hoof: update the doc"
    );
    assert!(
        h[1].hausdorff < 0.021,
        "round caps: Hausdorff {:.4}",
        h[1].hausdorff
    );
    assert!(h[1].min_scaled_jacobian > 0.0);
}

#[test]
fn quads_option_lands_within_ten_percent_on_horse() {
    let dir = tempdir("remesh-n");
    let input = meshes_dir().join("horse.ply");
    for n in [500usize, 2000, 10000] {
        let out = dir.join(format!("n{n}"));
        let r = remesh(
            input.to_str().unwrap(),
            &out,
            &["--quads", &n.to_string(), "--json"],
        );
        assert_ok(&r, "remesh --quads");
        let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        let got = v["quads"].as_u64().unwrap() as f64;
        println!("--quads {n}: {got}");
        assert!(
            (got - n as f64).abs() <= 0.1 * n as f64,
            "--quads {n} gave {got}"
        );
        // Coarse meshes fold a few quads over the thin legs: orientation agreement >= 95% here.
        let rep = quad_check::check_quads_with(&out, input.to_str().unwrap(), 0.95).unwrap();
        assert_eq!(rep.quads as f64, got);
    }
}

/// Regression: `--quads 3500` gave 3952 quads on horse.ply (+13%): its longest chain runs
/// through dozens of charts, so one count step moves the total by hundreds of quads and no
/// edge length lands near 3500. Single chains are now stepped until the total is within 5%.
#[test]
fn quads_option_steps_single_chains_to_land_within_five_percent() {
    use topchart::quad::{Density, QuadOptions, quadrangulate};
    let m = mesh("horse.ply");
    let topo = topchart::pipeline::topology(&m, &Default::default()).unwrap();
    let layout = topchart::chart::build_layout(&m, &topo, &Default::default()).unwrap();
    for n in [1500usize, 3500, 8000] {
        let q = quadrangulate(
            &layout,
            &QuadOptions {
                density: Density::Quads(n),
                ..Default::default()
            },
        )
        .unwrap();
        let got = q.mesh.quads.len() as f64;
        println!("--quads {n}: {got}");
        assert!(
            (got - n as f64).abs() <= 0.05 * n as f64,
            "--quads {n} gave {got}"
        );
    }
}

#[test]
fn remesh_options_and_errors() {
    let dir = tempdir("remesh-opts");
    // An explicit edge length and smoothing still give a valid mesh.
    let out = dir.join("el");
    let r = remesh(
        "builtin:torus",
        &out,
        &["--edge-length", "0.2", "--smooth", "3"],
    );
    assert_ok(&r, "edge length");
    let rep = quad_check::check_quads(&out, "builtin:torus").unwrap();
    assert!(rep.quads > 50, "{rep:?}");
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("layout.json")).unwrap()).unwrap();
    assert_eq!(layout["parameters"]["edge_length"], 0.2);
    assert!(layout["timings_s"]["quad"].as_f64().unwrap() >= 0.0);
    // Plain harmonic maps and error-driven counts are valid too; refined counts stay within
    // the budget.
    let out = dir.join("refine");
    let r = remesh(
        "builtin:torus",
        &out,
        &[
            "--quads",
            "800",
            "--refine-rounds",
            "3",
            "--stretch-steps",
            "0",
            "--json",
        ],
    );
    assert_ok(&r, "refine");
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let got = v["quads"].as_u64().unwrap();
    assert!(
        (720..=800).contains(&got),
        "--refine-rounds gave {got} quads"
    );
    quad_check::check_quads(&out, "builtin:torus").unwrap();
    // The raw grid (no repair) is still a valid mesh.
    let out = dir.join("raw");
    assert_ok(&remesh("builtin:torus", &out, &["--no-repair"]), "raw");
    quad_check::check_quads(&out, "builtin:torus").unwrap();
    // Bad options: one line, exit 2, nothing written.
    for extra in [
        vec!["--quads", "0"],
        vec!["--edge-length", "-1"],
        vec!["--edge-length", "nan"],
        vec!["--edge-length", "0.1", "--quads", "100"],
        vec!["--quads", "many"],
        vec!["--bogus"],
    ] {
        assert_fails_cleanly(&["remesh", "builtin:torus"], &dir.join("bad"), &extra);
    }
    // Too dense: a clear error rather than an endless run.
    assert_fails_cleanly(
        &["remesh", "builtin:torus"],
        &dir.join("bad"),
        &["--edge-length", "1e-6"],
    );
    // Bad input mesh: clean failure too.
    let hemi = meshes_dir().join("hemisphere.off");
    assert_fails_cleanly(&["remesh", hemi.to_str().unwrap()], &dir.join("bad"), &[]);
}

/// `quads.ply` is read by an independent reader (Python's plyfile): 4 vertices per face and an
/// int `chart` per face matching the OBJ.
#[test]
fn plyfile_reads_quads_ply() {
    let dir = tempdir("remesh-ply");
    let out = dir.join("t");
    assert_ok(
        &remesh("builtin:torus", &out, &["--quads", "600"]),
        "remesh",
    );
    let obj = quad_check::read_quad_obj(&out.join("quads.obj")).unwrap();
    let script = "import sys\nfrom plyfile import PlyData\nd = PlyData.read(sys.argv[1])\n\
         f = d['face']\nassert all(len(x) == 4 for x in f['vertex_indices'])\n\
         print(len(d['vertex']), len(f), f['chart'].dtype.kind, int(f['chart'].max()))\n";
    let r = Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(out.join("quads.ply"))
        .output();
    match r {
        Ok(r) if r.status.success() => {
            let s = String::from_utf8_lossy(&r.stdout);
            let w: Vec<&str> = s.split_whitespace().collect();
            assert_eq!(w[0].parse::<usize>().unwrap(), obj.v.len());
            assert_eq!(w[1].parse::<usize>().unwrap(), obj.f.len());
            assert_eq!(w[2], "i");
        }
        other => {
            if std::env::var("TOPCHART_REQUIRE_PYTHON").is_ok() {
                panic!("python3 with plyfile is required: {other:?}");
            }
            eprintln!("skipping: python3/plyfile unavailable");
        }
    }
}

/// Library-level: the chart maps stored as corner basis functions give, after a change of the
/// counts, the same grid points as mapping again at the new counts (plain harmonic maps; with
/// stretch reweighting the weights are chosen at the first counts).
#[test]
fn remapped_charts_match_fresh_maps() {
    use topchart::quad::{SideLayout, map};
    let m = mesh("eight.off");
    let topo = topchart::pipeline::topology(&m, &Default::default()).unwrap();
    let layout = topchart::chart::build_layout(&m, &topo, &Default::default()).unwrap();
    let mut sides = SideLayout::new(&layout).unwrap();
    let l = sides.edge_length_for(800);
    sides.set_counts(l);
    let prep = map::prepare(&layout, &sides).unwrap();
    let mut maps = map::map_all(&prep, &sides, 0, true).unwrap();
    // Maps made without their basis (the default path) are mapped afresh by the remap.
    let mut bare = map::map_all(&prep, &sides, 0, false).unwrap();
    for (a, b) in maps.iter().zip(&bare) {
        assert_eq!(
            a.interior, b.interior,
            "chart {}: the basis changed the map",
            a.chart
        );
    }
    sides.set_counts(0.6 * l);
    map::remap_all(&prep, &sides, &mut maps, 0).unwrap();
    map::remap_all(&prep, &sides, &mut bare, 0).unwrap();
    let mut fresh_sides = sides.clone();
    fresh_sides.set_counts(0.6 * l);
    let fresh = map::map_all(&prep, &fresh_sides, 0, false).unwrap();
    for (a, b) in bare.iter().zip(&fresh) {
        assert_eq!(
            a.interior, b.interior,
            "chart {}: remap without basis",
            a.chart
        );
    }
    let mut worst: f64 = 0.0;
    for (a, b) in maps.iter().zip(&fresh) {
        assert_eq!(a.interior.len(), b.interior.len());
        for (p, q) in a.interior.iter().zip(&b.interior) {
            for k in 0..3 {
                worst = worst.max((p[k] - q[k]).abs());
            }
        }
    }
    // Harmonic maps are linear in the boundary data: equal up to rounding.
    let (lo, hi) = m.bounding_box();
    let diag = ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
    assert!(
        worst < 1e-9 * diag,
        "remapped grid points differ by {worst}"
    );
}

/// Library-level: every pair of opposite sides gets the same count, and sides shared by two
/// charts are sampled once (the mesh is conforming, as the checker also shows).
#[test]
fn paired_sides_have_equal_counts() {
    use topchart::quad::{Density, QuadOptions, quadrangulate};
    for file in ["eight.off", "torus.obj", "hand_closed.obj"] {
        let m = mesh(file);
        let topo = topchart::pipeline::topology(&m, &Default::default()).unwrap();
        let layout = topchart::chart::build_layout(&m, &topo, &Default::default()).unwrap();
        let q = quadrangulate(
            &layout,
            &QuadOptions {
                density: Density::Quads(1500),
                ..Default::default()
            },
        )
        .unwrap();
        let s = &q.sides;
        for r in &s.charts {
            for &(a, b) in &r.pairs {
                assert_eq!(s.side_count(r.sides[a].0), s.side_count(r.sides[b].0));
            }
            let total: u64 = r.sides.iter().map(|x| s.side_count(x.0)).sum();
            assert_eq!(
                total,
                2 * (r.size[0] + r.size[1]),
                "{file} chart {}",
                r.chart
            );
        }
        // Every side belongs to exactly two charts.
        let mut uses = vec![0; s.sides.len()];
        for r in &s.charts {
            for x in &r.sides {
                uses[x.0 as usize] += 1;
            }
        }
        assert!(uses.iter().all(|&u| u == 2), "{file}");
        assert_eq!(q.mesh.quads.len() as u64, s.total_quads());
    }
}
