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
