//! Fields, critical points and Reeb graphs on every good shared mesh: the Euler formula,
//! Reeb loops = genus, saddle degrees, no spurious extrema for harmonic fields with the
//! default Laplacian, and convergence of the harmonic solve on spheres.

mod common;

use common::*;
use topchart::field::geodesic::farthest_point_sampling;
use topchart::field::{Anchor, FieldKind, FieldOptions, LaplacianKind};
use topchart::mesh::{TriMesh, VertexId, shapes};
use topchart::pipeline::{FieldConfig, Topology, topology};
use topchart::topology::CriticalKind;
use topchart::topology::critical::count;

fn check(name: &str, mesh: &TriMesh, t: &Topology) {
    let chi = mesh.euler_characteristic();
    let genus = (2 - chi) / 2;
    let (nmin, nmax, nsad) = count(&t.critical_points);
    assert_eq!(
        nmax as i64 + nmin as i64 - nsad as i64,
        chi,
        "{name}: {nmax} max + {nmin} min - {nsad} saddles != chi {chi}"
    );
    assert_eq!(t.reeb.loops(), genus, "{name}: Reeb loops");
    assert_eq!(t.reeb.nodes.len(), t.critical_points.len(), "{name}");
    for (i, n) in t.reeb.nodes.iter().enumerate() {
        let d = t.reeb.degree(i as u32);
        match n.kind {
            CriticalKind::Saddle => {
                assert_eq!(d, 2 + n.multiplicity as usize, "{name}: saddle {i} degree")
            }
            _ => assert_eq!(d, 1, "{name}: extremum {i} degree"),
        }
    }
    // Every arc goes up; every regular vertex lies strictly between its arc's ends.
    for a in &t.reeb.arcs {
        let (lo, hi) = (
            &t.reeb.nodes[a.lower as usize],
            &t.reeb.nodes[a.upper as usize],
        );
        assert!(lo.value <= hi.value, "{name}: arc goes down");
    }
    let per_arc = t.reeb.arc_vertices(&t.function);
    for (a, vs) in per_arc.iter().enumerate() {
        let arc = t.reeb.arcs[a];
        let lo = t.reeb.nodes[arc.lower as usize].vertex;
        let hi = t.reeb.nodes[arc.upper as usize].vertex;
        for v in vs {
            assert!(
                t.function.below(lo, *v) && t.function.below(*v, hi),
                "{name}: arc {a}"
            );
        }
    }
}

fn run(mesh: &TriMesh, kind: FieldKind, maxima: Vec<Anchor>, minima: Vec<Anchor>) -> Topology {
    let cfg = FieldConfig {
        field: FieldOptions {
            kind,
            maxima,
            minima,
            ..Default::default()
        },
        persistence: None,
    };
    topology(mesh, &cfg).expect("topology")
}

#[test]
fn harmonic_default_has_exactly_the_constrained_extrema() {
    let mut report = Vec::new();
    for g in GOOD {
        let m = mesh(g.file);
        let t = run(&m, FieldKind::Harmonic, vec![], vec![]);
        check(g.file, &m, &t);
        let (nmin, nmax, _) = count(&t.critical_points);
        // Default extrema are the protrusion tips (one maximum, the rest minima): exactly the
        // constrained vertices are extrema, nothing spurious.
        let cmax = t.field.constraints.iter().filter(|c| c.1 == 1.0).count();
        let cmin = t.field.constraints.iter().filter(|c| c.1 == 0.0).count();
        assert_eq!(cmax, 1, "{}", g.file);
        assert!(cmin >= 1, "{}", g.file);
        assert_eq!((nmin, nmax), (cmin, cmax), "{}: spurious extrema", g.file);
        // Plain cotangent, for comparison (reported, not asserted).
        let cfg = FieldConfig {
            field: FieldOptions {
                laplacian: LaplacianKind::Cotangent,
                ..Default::default()
            },
            persistence: Some(0.0),
        };
        let c = topology(&m, &cfg).expect("cotan");
        let (cmin, cmax, _) = count(&c.critical_points);
        report.push(format!(
            "{}: clamped {} extrema, cotan {} extrema",
            g.file,
            nmin + nmax,
            cmin + cmax
        ));
    }
    println!("{}", report.join("\n"));
}

#[test]
fn harmonic_with_sampled_extrema() {
    for g in GOOD {
        let m = mesh(g.file);
        for k in 2..=6 {
            let s = farthest_point_sampling(&m, k, VertexId(0));
            let maxima = s
                .iter()
                .step_by(2)
                .map(|v| Anchor::Vertex(v.idx()))
                .collect::<Vec<_>>();
            let minima = s
                .iter()
                .skip(1)
                .step_by(2)
                .map(|v| Anchor::Vertex(v.idx()))
                .collect::<Vec<_>>();
            let (nmx, nmn) = (maxima.len(), minima.len());
            let t = run(&m, FieldKind::Harmonic, maxima, minima);
            check(&format!("{} k={k}", g.file), &m, &t);
            let (nmin, nmax, _) = count(&t.critical_points);
            assert_eq!(
                (nmin, nmax),
                (nmn, nmx),
                "{} k={k}: spurious extrema",
                g.file
            );
        }
    }
}

#[test]
fn biharmonic_height_and_eigen_fields() {
    for g in GOOD {
        let m = mesh(g.file);
        for kind in [
            FieldKind::Biharmonic,
            FieldKind::Height([0.0, 0.0, 1.0]),
            FieldKind::Height([0.3, -1.0, 0.2]),
            FieldKind::Distance,
            FieldKind::Eigen(1),
            FieldKind::Eigen(2),
            FieldKind::Eigen(3),
        ] {
            let name = format!("{} {}", g.file, kind.name());
            let t = run(&m, kind, vec![], vec![]);
            check(&name, &m, &t);
            if let Some(r) = &t.simplification {
                let (a, b, c) = r.after;
                assert_eq!(
                    a as i64 + b as i64 - c as i64,
                    m.euler_characteristic(),
                    "{name}"
                );
                assert!(a + b <= r.before.0 + r.before.1, "{name}");
            }
        }
    }
}

/// On the unit sphere, `f(θ) = ln tan(θ/2)` is harmonic. Fix it on two polar caps and solve:
/// the error in the band must shrink as the sphere is refined.
#[test]
fn harmonic_converges_to_the_analytic_solution_on_spheres() {
    let mut errors = Vec::new();
    for level in [2, 3, 4, 5] {
        let (m, _) = TriMesh::from_soup(&shapes::icosphere(level)).unwrap();
        let theta = |p: [f64; 3]| p[2].clamp(-1.0, 1.0).acos();
        // Finite inside the caps too (cap interiors do not couple to the free band).
        let exact = |p: [f64; 3]| {
            (theta(p).clamp(1e-3, std::f64::consts::PI - 1e-3) / 2.0)
                .tan()
                .ln()
        };
        let cap = 0.5; // radians
        let mut values = Vec::new();
        for v in m.vertices() {
            let t = theta(m.position(v));
            if t < cap || t > std::f64::consts::PI - cap {
                values.push((Anchor::Vertex(v.idx()), exact(m.position(v))));
            }
        }
        for kind in [LaplacianKind::Cotangent, LaplacianKind::Clamped] {
            let opts = FieldOptions {
                kind: FieldKind::Harmonic,
                laplacian: kind,
                values: values.clone(),
                ..Default::default()
            };
            let f = topchart::field::compute_field(&m, &opts).unwrap();
            let err = m
                .vertices()
                .filter(|v| {
                    let t = theta(m.position(*v));
                    t >= cap && t <= std::f64::consts::PI - cap
                })
                .map(|v| (f.values[v.idx()] - exact(m.position(v))).abs())
                .fold(0.0, f64::max);
            if kind == LaplacianKind::Clamped {
                errors.push(err);
            }
        }
    }
    println!("max errors by level: {errors:?}");
    for w in errors.windows(2) {
        assert!(w[1] < 0.6 * w[0], "error does not shrink: {errors:?}");
    }
    assert!(errors[errors.len() - 1] < 2e-3, "{errors:?}");
}

#[test]
fn bad_field_options_are_errors_not_panics() {
    let m = mesh("bob_small.ply");
    let bad = [
        FieldOptions {
            maxima: vec![Anchor::Vertex(99999)],
            ..Default::default()
        },
        FieldOptions {
            maxima: vec![Anchor::Vertex(3)],
            minima: vec![Anchor::Vertex(3)],
            ..Default::default()
        },
        FieldOptions {
            maxima: vec![Anchor::Vertex(3)],
            ..Default::default()
        },
        FieldOptions {
            kind: FieldKind::Eigen(0),
            ..Default::default()
        },
        FieldOptions {
            kind: FieldKind::Height([0.0; 3]),
            ..Default::default()
        },
        FieldOptions {
            kind: FieldKind::Values(vec![1.0; 250]),
            ..Default::default()
        },
        FieldOptions {
            kind: FieldKind::Values(vec![1.0; 3]),
            ..Default::default()
        },
        FieldOptions {
            kind: FieldKind::Values({
                let mut v = vec![0.5; 250];
                v[7] = f64::NAN;
                v
            }),
            ..Default::default()
        },
    ];
    for o in bad {
        assert!(topchart::field::compute_field(&m, &o).is_err(), "{o:?}");
    }
    // A point anchor snaps to the nearest vertex.
    let p = m.position(VertexId(17));
    let o = FieldOptions {
        maxima: vec![Anchor::Point(p)],
        minima: vec![Anchor::Vertex(100)],
        ..Default::default()
    };
    let f = topchart::field::compute_field(&m, &o).unwrap();
    assert_eq!(f.maxima, vec![VertexId(17)]);
}

#[test]
fn field_cli_writes_field_ply_and_reeb_json() {
    use std::process::Command;
    let dir = tempdir("field-cli");
    let torus = meshes_dir().join("torus.obj");
    let out = dir.join("torus");
    let run_field = || {
        Command::new(bin())
            .args([
                "field",
                torus.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap()
    };
    let r = run_field();
    assert_ok(&r, "run");
    let reeb: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("reeb.json")).unwrap()).unwrap();
    assert_eq!(reeb["format"], "topchart-reeb");
    assert_eq!(reeb["genus"], 1);
    assert_eq!(reeb["reeb_graph"]["loops"], 1);
    let nodes = reeb["reeb_graph"]["nodes"].as_array().unwrap().len();
    assert_eq!(reeb["critical_points"].as_array().unwrap().len(), nodes);
    let bytes = std::fs::read(out.join("field.ply")).unwrap();
    let f = topchart::io::read_ply_vertex_property(&bytes, "f").unwrap();
    let arc = topchart::io::read_ply_vertex_property(&bytes, "arc").unwrap();
    assert_eq!(f.len(), 2304);
    assert_eq!(arc.len(), 2304);
    assert!(f.iter().all(|x| (0.0..=1.0).contains(x)));
    // Refuses to overwrite without --force, and writes nothing new.
    let again = run_field();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));

    // A user field read back from the file written above (PLY property) and from a text
    // column gives the same critical structure.
    let col = dir.join("f.txt");
    let text: String = f.iter().map(|x| format!("{x}\n")).collect();
    std::fs::write(&col, text).unwrap();
    for spec in [
        format!("file:{}", out.join("field.ply").display()),
        format!("file:{}", col.display()),
    ] {
        let o = dir.join(format!("user-{}", spec.len()));
        let r = Command::new(bin())
            .args([
                "field",
                torus.to_str().unwrap(),
                "--field",
                &spec,
                "--persistence",
                "0",
                "-o",
            ])
            .arg(&o)
            .args(["--json"])
            .output()
            .unwrap();
        assert_ok(&r, &spec);
        let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        assert_eq!(v["reeb_loops"], 1, "{spec}");
        assert_eq!(v["maxima"], 1, "{spec}");
        assert_eq!(v["minima"], 1, "{spec}");
    }
    // Bad field options are one-line errors with exit code 2.
    for args in [
        vec!["--field", "eigen:zero"],
        vec!["--field", "bogus"],
        vec!["--max", "999999"],
        vec!["--max", "5", "--min", "5"],
        vec!["--persistence", "2"],
    ] {
        assert_fails_cleanly(&["field", torus.to_str().unwrap()], &dir.join("bad"), &args);
    }
}

/// The tip detector (default `--extrema auto`) finds the protrusions: the five fingertips and
/// the wrist of hand_closed.obj, the four hooves and the nose of horse.ply. Reference points
/// were checked by eye on a plot of the meshes (horse.ply has no protruding tail; its ears
/// only show up below the default prominence, at 0.02).
#[test]
fn tips_are_the_fingertips_and_the_hooves() {
    use topchart::topology::tips::{TipOptions, protrusion_tips};
    let cases: &[(&str, &[[f64; 3]])] = &[
        (
            "hand_closed.obj",
            &[
                [-0.019, 0.011, 0.022], // wrist
                [0.048, 0.937, 0.038],  // middle finger
                [-0.128, 0.896, 0.050], // index
                [0.181, 0.845, 0.057],  // ring
                [0.311, 0.669, 0.104],  // little finger
                [-0.402, 0.544, 0.143], // thumb
            ],
        ),
        (
            "horse.ply",
            &[
                [-0.0033, -0.0845, -0.0758], // hind hooves
                [0.0324, -0.0635, -0.0748],
                [-0.0048, 0.0429, -0.0764], // front hooves
                [0.0305, 0.0180, -0.0754],
                [-0.0401, 0.0903, 0.0387], // nose
            ],
        ),
    ];
    for &(file, refs) in cases {
        let m = mesh(file);
        let (lo, hi) = m.bounding_box();
        let diag = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
        let tips = protrusion_tips(&m, &TipOptions::default());
        assert_eq!(tips.len(), refs.len(), "{file}: {tips:?}");
        for r in refs {
            let near = tips.iter().any(|t| {
                let p = m.position(t.vertex);
                (0..3).map(|k| (p[k] - r[k]).powi(2)).sum::<f64>().sqrt() < 0.05 * diag
            });
            assert!(near, "{file}: no tip near {r:?}");
        }
    }
}
