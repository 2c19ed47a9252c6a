//! Mesh layer on the shared meshes: good meshes validate with MANIFEST counts and genus, bad
//! ones are rejected naming the right defects, edits keep every invariant, and the CLI's
//! `info` reports and exits as documented.

mod common;

use std::process::Command;

use common::*;
use topchart::mesh::{FaceId, HalfedgeId, TriMesh, analyze, soup_stats};

#[test]
fn good_meshes_validate_with_manifest_counts_and_genus() {
    for g in GOOD {
        let s = soup(g.file);
        assert_eq!(s.positions.len(), g.vertices, "{}", g.file);
        assert_eq!(s.triangles.len(), g.faces, "{}", g.file);
        let (m, info) = TriMesh::from_soup(&s).unwrap_or_else(|e| panic!("{}: {e}", g.file));
        m.validate().unwrap_or_else(|e| panic!("{}: {e}", g.file));
        assert_eq!(info.unreferenced_vertices, 0, "{}", g.file);
        assert!(m.is_closed());
        assert_eq!(m.euler_characteristic(), 2 - 2 * g.genus, "{}", g.file);
        let (stats, _) = soup_stats(&s);
        assert!(stats.valid);
        assert_eq!(stats.genus, Some(g.genus), "{}", g.file);
        assert_eq!(stats.components, 1);
        assert!(stats.min_angle_deg > 0.0 && stats.edge_min > 0.0);
    }
}

#[test]
fn bad_meshes_are_rejected_naming_their_defects() {
    for (file, kinds) in BAD {
        let s = match topchart::io::read_mesh(&meshes_dir().join(file)) {
            Ok(s) => s,
            Err(e) => panic!("{file}: reader failed instead of validation: {e}"),
        };
        let an = analyze(&s);
        let found: Vec<&str> = an.defects.iter().map(|d| d.kind()).collect();
        for k in *kinds {
            assert!(found.contains(k), "{file}: expected {k}, found {found:?}");
        }
        let err = TriMesh::from_soup(&s).expect_err(file).to_string();
        assert!(!err.contains('\n'), "{file}: multi-line error {err}");
        // The message names the primary defect in words, with a count and an element.
        let words = [
            "not closed",
            "non-manifold",
            "components",
            "zero-area",
            "repeated vertex",
            "duplicate",
            "polygon",
        ];
        assert!(words.iter().any(|w| err.contains(w)), "{file}: {err}");
        assert!(err.chars().any(|c| c.is_ascii_digit()), "{file}: {err}");
    }
}

#[test]
fn specific_messages() {
    let e = TriMesh::from_soup(&soup("hemisphere.off"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("input is not closed: 1 boundary loop (120 edges, first boundary edge"),
        "{e}"
    );
    let e = TriMesh::from_soup(&soup("cow.obj"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("input has non-manifold (pinched) vertices: 1 vertex (first vertex"),
        "{e}"
    );
    let e = TriMesh::from_soup(&soup("two_spheres.obj"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("input has 2 connected components"), "{e}");
    let e = TriMesh::from_soup(&soup("teapot.obj"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("10 boundary loops"), "{e}");
    let e = TriMesh::from_soup(&soup("degtri_four.off"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("input has zero-area faces: 1 face"), "{e}");
}

#[test]
fn largest_component_of_two_spheres_is_a_sphere() {
    let s = TriMesh::largest_component(&soup("two_spheres.obj")).expect("component");
    let (m, info) = TriMesh::from_soup(&s).expect("valid");
    assert_eq!(m.euler_characteristic(), 2);
    assert_eq!(m.face_count(), 1056);
    assert_eq!(info.unreferenced_vertices, 1060 - m.vertex_count());
}

#[test]
fn long_random_split_sequence_on_a_real_mesh() {
    for file in ["bob_small.ply", "eightsim.off"] {
        let mut m = mesh(file);
        let chi = m.euler_characteristic();
        let area = m.area();
        let n0 = m.vertex_count();
        let p0: Vec<[f64; 3]> = m.positions().to_vec();
        m.set_attribute("x", p0.iter().map(|p| p[0]).collect())
            .unwrap();
        let mut rng = Rng(2024);
        for step in 0..3000 {
            if rng.next_u64().is_multiple_of(2) {
                let h = HalfedgeId(rng.below(m.halfedge_count()) as u32);
                m.split_edge(h, 0.02 + 0.96 * rng.unit()).unwrap();
            } else {
                let f = FaceId(rng.below(m.face_count()) as u32);
                let (a, b) = (rng.unit(), rng.unit());
                let (a, b) = (a.min(b), a.max(b));
                let w = [a, b - a, 1.0 - b];
                if w.iter().all(|&x| x > 0.01) {
                    m.split_face(f, w).unwrap();
                }
            }
            // After every edit.
            m.validate()
                .unwrap_or_else(|e| panic!("{file} step {step}: {e}"));
        }
        m.validate().unwrap();
        assert_eq!(m.euler_characteristic(), chi);
        assert!((m.area() - area).abs() < 1e-9 * area);
        // Input vertices unchanged and first; the attribute is interpolated linearly.
        assert_eq!(&m.positions()[..n0], &p0[..]);
        let x = m.attribute("x").unwrap();
        for v in m.vertices() {
            assert!((x[v.idx()] - m.position(v)[0]).abs() < 1e-9);
        }
        // Every refined face lies in its input face's plane.
        let orig = mesh(file);
        for f in m.face_ids() {
            let o = m.face_origin(f);
            assert!(o.idx() < orig.face_count());
            let n = orig.face_normal(o);
            let p = orig.position(orig.face_vertices(o)[0]);
            for v in m.face_vertices(f) {
                let q = m.position(v);
                let d = (q[0] - p[0]) * n[0] + (q[1] - p[1]) * n[1] + (q[2] - p[2]) * n[2];
                assert!(d.abs() < 1e-9, "{file}: face {f} leaves its input face");
            }
        }
    }
}

#[test]
fn info_cli_reports_and_exits() {
    let ok = Command::new(bin())
        .args(["info", "builtin:torus"])
        .output()
        .unwrap();
    assert_eq!(ok.status.code(), Some(0));
    let text = String::from_utf8_lossy(&ok.stdout);
    assert!(text.contains("genus          1"), "{text}");
    assert!(text.contains("valid input"));

    let p = meshes_dir().join("horse.ply");
    let js = Command::new(bin())
        .args(["info", p.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert_eq!(js.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&js.stdout).expect("json");
    assert_eq!(v["vertices"], 48485);
    assert_eq!(v["faces"], 96966);
    assert_eq!(v["genus"], 0);
    assert_eq!(v["valid"], true);

    let p = meshes_dir().join("cow.obj");
    let bad = Command::new(bin())
        .args(["info", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stdout).contains("pinched"));

    let missing = Command::new(bin())
        .args(["info", "/nonexistent/x.obj"])
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    let err = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    let unknown = Command::new(bin())
        .args(["info", "--bogus", "x"])
        .output()
        .unwrap();
    assert_eq!(unknown.status.code(), Some(2));
    let err = String::from_utf8_lossy(&unknown.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("--bogus"), "{err}");

    // A missing argument is named (regression: the one-line message dropped it).
    let missing_arg = Command::new(bin())
        .args(["compare", "somewhere"])
        .output()
        .unwrap();
    assert_eq!(missing_arg.status.code(), Some(2));
    let err = String::from_utf8_lossy(&missing_arg.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("<B>"), "{err}");
}

#[test]
fn field_cli_on_bad_input_writes_nothing() {
    let dir = tempdir("bad-field");
    let out = dir.join("out");
    for (file, _) in BAD {
        let p = meshes_dir().join(file);
        let r = Command::new(bin())
            .args(["field", p.to_str().unwrap(), "-o", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(r.status.code(), Some(2), "{file}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{file}: {err}");
        assert!(err.starts_with("error: "), "{err}");
        assert!(!out.exists(), "{file}: output directory created");
    }
}

/// Regression: output into a pipe whose reader has gone (`topchart compare A B | head -1`)
/// made `println!` panic ("failed printing to stdout: Broken pipe"). Now the process ends
/// quietly with status 141, as one killed by SIGPIPE.
#[test]
fn closed_stdout_ends_quietly_without_a_panic() {
    use std::process::{Command, Stdio};
    let mut child = Command::new(common::bin())
        .args(["info", "builtin:torus"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    // Close the read end before the process writes.
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        out.status.success() || out.status.code() == Some(141),
        "{:?}: {stderr}",
        out.status
    );
}

/// Regression (found by review): vertex numbers given on the command line are positions in
/// the file, as the help says, also when the file has vertices no face uses (the mesh drops
/// them and renumbers the rest). `--max 0` named mesh vertex 0 (file vertex 1) silently, and a
/// `file:` field with one value per file vertex was rejected.
#[test]
fn vertex_numbers_on_the_command_line_are_file_positions() {
    let dir = tempdir("file-numbering");
    let soup = topchart::mesh::shapes::builtin("torus").unwrap();
    // File vertex 0 is used by no face; file vertex k + 1 is the torus's vertex k.
    let mut text = String::from("v 9 9 9\n");
    for p in &soup.positions {
        text.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    for t in &soup.triangles {
        text.push_str(&format!("f {} {} {}\n", t[0] + 2, t[1] + 2, t[2] + 2));
    }
    let input = dir.join("extra.obj");
    std::fs::write(&input, text).unwrap();
    let input = input.to_str().unwrap();
    let out = dir.join("unused");
    assert_fails_cleanly(&["field", input, "--max", "0", "--min", "5"], &out, &[]);
    let r = std::process::Command::new(bin())
        .args(["field", input, "--max", "0", "--min", "5", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("vertex 0 is used by no face"), "{e}");
    // File vertices 1 and 6 are mesh vertices 0 and 5: the maximum and minimum land there.
    let out = dir.join("ok");
    let r = std::process::Command::new(bin())
        .args(["field", input, "--max", "1", "--min", "6", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert_ok(&r, "field --max 1 --min 6");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("reeb.json")).unwrap()).unwrap();
    let at = |kind: &str| -> Vec<u64> {
        v["critical_points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["kind"] == kind)
            .map(|c| c["vertex"].as_u64().unwrap())
            .collect()
    };
    assert_eq!(at("maximum"), vec![0]);
    assert_eq!(at("minimum"), vec![5]);
    // A field file with one value per file vertex (the unused one included) is accepted.
    let values: String = (0..=soup.positions.len())
        .map(|i| {
            let z = if i == 0 {
                0.0
            } else {
                soup.positions[i - 1][2]
            };
            format!("{z}\n")
        })
        .collect();
    let vf = dir.join("values.txt");
    std::fs::write(&vf, values).unwrap();
    let r = std::process::Command::new(bin())
        .args(["field", input, "--field"])
        .arg(format!("file:{}", vf.display()))
        .arg("-o")
        .arg(dir.join("file-field"))
        .output()
        .unwrap();
    assert_ok(&r, "file field with one value per file vertex");
}

/// Regression (found by review): `--largest-component` rebuilt the soup without its polygon
/// problems, so a non-planar polygon in the kept component was fanned silently.
#[test]
fn largest_component_keeps_the_polygon_check() {
    let dir = tempdir("largest-polygons");
    // A unit cube of quads with one corner pushed out (its three quads are non-planar), and a
    // small tetrahedron far away (a second, smaller component).
    let text = "v 0 0 -0.4\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                v 5 5 5\nv 5.1 5 5\nv 5 5.1 5\nv 5 5 5.1\n\
                f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n\
                f 9 11 10\nf 9 10 12\nf 10 11 12\nf 11 9 12\n";
    let input = dir.join("cubes.obj");
    std::fs::write(&input, text).unwrap();
    let input = input.to_str().unwrap();
    for extra in [&[][..], &["--largest-component"][..]] {
        let out = dir.join(format!("out{}", extra.len()));
        assert_fails_cleanly(&["field", input], &out, extra);
        let r = std::process::Command::new(bin())
            .args(["field", input, "-o"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(e.contains("non-planar"), "{extra:?}: {e}");
    }
}

/// Regressions (found by review): user errors that came out as internal errors (exit 1), as
/// clap messages not naming the option, as runs that never end, or with a misleading message.
#[test]
fn option_errors_name_the_problem() {
    let dir = tempdir("option-errors");
    let bob = meshes_dir().join("bob_small.ply");
    let bob = bob.to_str().unwrap();
    let stderr = |args: &[&str], out: &std::path::Path| -> String {
        assert_fails_cleanly(args, out, &[]);
        let r = std::process::Command::new(bin())
            .args(args)
            .arg("-o")
            .arg(out)
            .output()
            .unwrap();
        String::from_utf8_lossy(&r.stderr).into_owned()
    };
    // eigen:K with K at least the vertex count (250).
    let e = stderr(&["field", bob, "--field", "eigen:250"], &dir.join("eigen"));
    assert!(
        e.contains("eigen:250 needs K below the number of vertices (250)"),
        "{e}"
    );
    // A file field whose range overflows f64.
    let vf = dir.join("big.txt");
    let values: String = (0..250)
        .map(|i| format!("{}\n", if i % 2 == 0 { 1e308 } else { -1e308 }))
        .collect();
    std::fs::write(&vf, values).unwrap();
    let spec = format!("file:{}", vf.display());
    let e = stderr(&["field", bob, "--field", &spec], &dir.join("big"));
    assert!(e.contains("too wide to subtract"), "{e}");
    // A negative number after a space reaches the option's own check.
    let e = stderr(&["chart", bob, "--d", "-1"], &dir.join("negative"));
    assert!(e.contains("--d -1 must be positive"), "{e}");
    // Unbounded work is refused up front.
    let e = stderr(
        &["remesh", bob, "--smooth", "1000000000"],
        &dir.join("smooth"),
    );
    assert!(e.contains("--smooth"), "{e}");
    let e = stderr(
        &["remesh", bob, "--refine-rounds", "100000000"],
        &dir.join("rounds"),
    );
    assert!(e.contains("--refine-rounds"), "{e}");
    // An output path that is a file.
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let r = std::process::Command::new(bin())
        .args(["chart", bob, "-o"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("exists and is not a directory"), "{e}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

/// Regression (found by review): `chart --force` into a folder of an earlier `remesh
/// --render` left that run's `quads.*` and pictures beside the new layout (and `render` then
/// drew the old quads over it). With --force, other commands' result files are removed.
#[test]
fn force_leaves_no_results_of_an_earlier_run() {
    let dir = tempdir("force-stale").join("out");
    let bob = meshes_dir().join("bob_small.ply");
    let run = |args: &[&str]| {
        let r = std::process::Command::new(bin())
            .args(args)
            .arg("-o")
            .arg(&dir)
            .output()
            .unwrap();
        assert_ok(&r, &format!("{args:?}"));
    };
    run(&[
        "remesh",
        bob.to_str().unwrap(),
        "--render",
        "--size",
        "64",
        "--quiet",
    ]);
    assert!(dir.join("quads.obj").exists() && dir.join("quads-front.png").exists());
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    run(&["chart", bob.to_str().unwrap(), "--force", "--quiet"]);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["charts.ply", "layout.json", "notes.txt"]);
}
