//! Hostile input (issue 8): every case gives a clear one-line error with exit code 2 or a
//! correct result — never a panic, a hang or a runaway allocation. The CLI runs under
//! `timeout` and a virtual-memory limit (`ulimit -v`), so a hang or a huge allocation fails the
//! test instead of the machine.

mod common;
mod layout_check;
mod quad_check;

use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use common::*;

/// Virtual memory limit of the CLI under test, KiB (rayon's thread stacks count here too).
const MEMORY_LIMIT_KB: u64 = 4 << 20;
/// Seconds before a run counts as a hang.
const TIMEOUT_S: u64 = 120;

/// Runs `topchart ARGS` under the memory limit and the timeout.
fn run(args: &[&str]) -> Output {
    let t0 = Instant::now();
    let out = Command::new("timeout")
        .arg(TIMEOUT_S.to_string())
        .arg("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEMORY_LIMIT_KB}; exec \"$0\" \"$@\""))
        .arg(bin())
        .args(args)
        .output()
        .expect("run topchart");
    assert_ne!(out.status.code(), Some(124), "{args:?}: hang (timeout)");
    println!("{args:?}: {:.2} s", t0.elapsed().as_secs_f64());
    out
}

/// Asserts exit code 2, one line on stderr starting with `error: `, containing `needle`;
/// returns the line.
fn clear_error(out: &Output, needle: &str, what: &str) -> String {
    let e = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{what}: stderr {e}");
    assert_eq!(e.trim().lines().count(), 1, "{what}: {e}");
    assert!(e.starts_with("error: "), "{what}: {e}");
    assert!(e.len() < 400, "{what}: error line of {} bytes", e.len());
    assert!(e.contains(needle), "{what}: expected '{needle}' in: {e}");
    e.trim().to_string()
}

/// `info FILE` exits 2 naming `needle` (a parse error on stderr, or the verdict of a mesh
/// that parses on stdout) and `remesh FILE` fails with a clear error naming `needle`; nothing
/// is written.
fn rejected(file: &Path, needle: &str) {
    let f = file.to_str().unwrap();
    let info = run(&["info", f]);
    let (so, se) = (
        String::from_utf8_lossy(&info.stdout),
        String::from_utf8_lossy(&info.stderr),
    );
    assert_eq!(info.status.code(), Some(2), "info {f}: {so}{se}");
    assert!(se.trim().lines().count() <= 1, "info {f}: {se}");
    assert!(
        so.contains(needle) || se.contains(needle),
        "info {f}: no '{needle}' in {so}{se}"
    );
    let out = file.with_extension("out");
    let r = run(&["remesh", f, "-o", out.to_str().unwrap()]);
    println!("{}", clear_error(&r, needle, f));
    assert!(!out.exists(), "{f}: output written");
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

const TET_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";

#[test]
fn headers_claiming_1e12_elements() {
    let dir = tempdir("hostile-counts");
    let t0 = Instant::now();
    let off = write(
        &dir,
        "big.off",
        b"OFF\n1000000000000 1000000000000 0\n0 0 0\n",
    );
    rejected(&off, "big.off");
    let off = write(
        &dir,
        "bigface.off",
        b"OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1000000000000 0 1 2\n",
    );
    rejected(&off, "bigface.off");
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        let ply = format!(
            "ply\nformat {format} 1.0\nelement vertex 1000000000000\nproperty float x\n\
             property float y\nproperty float z\nelement face 1000000000000\n\
             property list uchar int vertex_indices\nend_header\n0 0 0\n"
        );
        let p = write(&dir, &format!("big-{format}.ply"), ply.as_bytes());
        rejected(&p, "big-");
    }
    let mut stl = vec![0u8; 80];
    stl.extend(u32::MAX.to_le_bytes());
    stl.extend([0u8; 200]);
    let p = write(&dir, "big.stl", &stl);
    rejected(&p, "4294967295 triangles");
    assert!(t0.elapsed() < Duration::from_secs(30), "{:?}", t0.elapsed());
}

/// A 1 GiB line: a sparse file whose first line is a comment of 2^30 NUL bytes, followed by a
/// valid tetrahedron. Reading costs the file's size and nothing more; the mesh is found.
#[test]
fn one_gigabyte_line() {
    let dir = tempdir("hostile-line");
    let path = dir.join("long.obj");
    {
        let mut f = std::fs::File::create(&path).unwrap();
        f.write_all(b"# ").unwrap();
        f.seek(SeekFrom::Start(1 << 30)).unwrap();
        f.write_all(b"\n").unwrap();
        f.write_all(TET_OBJ.as_bytes()).unwrap();
    }
    let r = run(&["info", path.to_str().unwrap(), "--json"]);
    assert_ok(&r, "1 GiB comment line");
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["faces"], 4, "{v}");
    // A 1 GiB number: a clear error, not an allocation per digit.
    {
        let mut f = std::fs::File::create(&path).unwrap();
        f.write_all(b"v 0 0 1").unwrap();
        f.set_len(1 << 30).unwrap(); // NUL bytes after the digit: not a number
        f.seek(SeekFrom::End(0)).unwrap();
        f.write_all(b"\n").unwrap();
    }
    let e = clear_error(
        &run(&["info", path.to_str().unwrap()]),
        "line 1",
        "1 GiB number",
    );
    println!("{e}");
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn binary_ply_with_wrong_lengths() {
    let dir = tempdir("hostile-ply");
    let header = |nv: usize, nf: usize, list: &str| {
        format!(
            "ply\nformat binary_little_endian 1.0\nelement vertex {nv}\nproperty float x\n\
             property float y\nproperty float z\nelement face {nf}\n\
             property list {list} vertex_indices\nend_header\n"
        )
        .into_bytes()
    };
    let tet_v: [[f32; 3]; 4] = [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let tet_f: [[i32; 3]; 4] = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]];
    let body = |faces: &[[i32; 3]], count: u8| {
        let mut b = Vec::new();
        for v in tet_v {
            for c in v {
                b.extend(c.to_le_bytes());
            }
        }
        for f in faces {
            b.push(count);
            for i in f {
                b.extend(i.to_le_bytes());
            }
        }
        b
    };
    // The good file is accepted (the fixture is right).
    let mut good = header(4, 4, "uchar int");
    good.extend(body(&tet_f, 3));
    let p = write(&dir, "good.ply", &good);
    assert_ok(&run(&["info", p.to_str().unwrap()]), "good ply");
    // Truncated: one byte short.
    let p = write(&dir, "short.ply", &good[..good.len() - 1]);
    rejected(&p, "short.ply");
    // More vertices declared than present.
    let mut b = header(5, 4, "uchar int");
    b.extend(body(&tet_f, 3));
    rejected(&write(&dir, "nv.ply", &b), "nv.ply");
    // A list count larger than the data (4 instead of 3).
    let mut b = header(4, 4, "uchar int");
    b.extend(body(&tet_f, 4));
    rejected(&write(&dir, "list.ply", &b), "list.ply");
    // A list count of 255.
    let mut b = header(4, 4, "uchar int");
    b.extend(body(&tet_f, 255));
    rejected(&write(&dir, "list255.ply", &b), "list255.ply");
    // Trailing garbage after the declared data.
    let mut b = good.clone();
    b.extend([0xAB; 7]);
    let r = run(&["info", write(&dir, "trail.ply", &b).to_str().unwrap()]);
    // Either accepted (data is complete) or a clear error; never a panic.
    if r.status.code() != Some(0) {
        clear_error(&r, "trail.ply", "trailing bytes");
    }
    // Wrong property size: declared double but floats written.
    let mut b = header(4, 4, "uchar int");
    let text = String::from_utf8(b.clone())
        .unwrap()
        .replace("float", "double");
    b = text.into_bytes();
    b.extend(body(&tet_f, 3));
    rejected(&write(&dir, "double.ply", &b), "double.ply");
}

#[test]
fn nan_and_inf_coordinates() {
    let dir = tempdir("hostile-nan");
    for (name, v) in [("nan.obj", "nan"), ("inf.obj", "inf"), ("ninf.obj", "-inf")] {
        let text = TET_OBJ.replacen("v 0 0 1", &format!("v 0 {v} 1"), 1);
        rejected(
            &write(&dir, name, text.as_bytes()),
            "NaN, infinite or too large (above 1e150) coordinates",
        );
    }
    // A number too large for f64 becomes inf: rejected too.
    let text = TET_OBJ.replacen("v 0 0 1", "v 0 1e999 1", 1);
    rejected(
        &write(&dir, "huge.obj", text.as_bytes()),
        "(first vertex 3)",
    );
}

/// Regression (found by review): coordinates near 1e200 passed validation (the zero-area test
/// squared them to infinity, and NaN compared as "not degenerate") and failed later as internal
/// errors; coordinates near 1e-200 were rejected as zero-area faces (their squares underflow).
/// Now the first are rejected with the vertex named, the second validate like any scale.
#[test]
fn coordinates_too_large_rejected_and_tiny_ones_accepted() {
    let dir = tempdir("hostile-magnitude");
    let soup = topchart::mesh::shapes::builtin("torus").unwrap();
    let scaled = |s: f64| -> Vec<[f64; 3]> {
        soup.positions
            .iter()
            .map(|q| [q[0] * s, q[1] * s, q[2] * s])
            .collect()
    };
    let huge = dir.join("huge.obj");
    topchart::io::write_obj(&huge, &scaled(1e200), &soup.triangles).unwrap();
    rejected(&huge, "too large (above 1e150) coordinates");
    let tiny = dir.join("tiny.obj");
    topchart::io::write_obj(&tiny, &scaled(1e-200), &soup.triangles).unwrap();
    let r = run(&["info", tiny.to_str().unwrap()]);
    assert_ok(&r, "info tiny.obj");
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(!out.contains("zero-area"), "{out}");
}

#[test]
fn all_coincident_vertices() {
    let dir = tempdir("hostile-coincident");
    let text = "v 1 1 1\nv 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";
    rejected(
        &write(&dir, "same.obj", text.as_bytes()),
        "zero-area faces: 4 faces",
    );
}

#[test]
fn a_single_triangle() {
    let dir = tempdir("hostile-one");
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    rejected(&write(&dir, "one.obj", text.as_bytes()), "not closed");
}

/// The smallest closed mesh: 4 vertices. The pipeline gives a valid result (checked by both
/// checkers) or a clear error.
#[test]
fn a_tetrahedron() {
    let dir = tempdir("hostile-tet");
    let input = write(&dir, "tet.obj", TET_OBJ.as_bytes());
    for (i, mesh) in [input.to_str().unwrap(), "builtin:tetrahedron"]
        .into_iter()
        .enumerate()
    {
        assert_ok(&run(&["info", mesh]), "info tet");
        let out = dir.join(format!("out{i}"));
        let r = run(&[
            "remesh",
            mesh,
            "-o",
            out.to_str().unwrap(),
            "--quads",
            "100",
        ]);
        match r.status.code() {
            Some(0) => {
                let lr = layout_check::check_layout(&out, Some(Path::new(mesh)))
                    .unwrap_or_else(|e| panic!("{mesh}: {e}"));
                // Quads folding over the tetrahedron's sharp edges disagree in orientation with
                // the triangle next to some corner (97.9% agree): 90% asserted here.
                let qr = quad_check::check_quads_with(&out, mesh, 0.9)
                    .unwrap_or_else(|e| panic!("{mesh}: {e}"));
                assert_eq!(qr.euler, 2);
                println!(
                    "{mesh}: {} charts, {} quads, orientation agreement {:.3}, min scaled \
                     Jacobian {:.3}",
                    lr.charts, qr.quads, qr.orientation_agreement, qr.min_scaled_jacobian
                );
            }
            _ => {
                let e = String::from_utf8_lossy(&r.stderr);
                assert_eq!(e.trim().lines().count(), 1, "{e}");
                assert!(matches!(r.status.code(), Some(1 | 2)), "{e}");
                panic!("{mesh}: remesh failed: {e}");
            }
        }
    }
}

/// The same torus at 1e-12 and 1e12 scale: valid results (every check is relative).
#[test]
fn extreme_coordinates() {
    let dir = tempdir("hostile-scale");
    let soup = topchart::mesh::shapes::builtin("torus").unwrap();
    for s in [1e-12, 1e12] {
        let p: Vec<[f64; 3]> = soup
            .positions
            .iter()
            .map(|q| [q[0] * s, q[1] * s + 3.0 * s, q[2] * s])
            .collect();
        let input = dir.join(format!("torus{s:e}.obj"));
        topchart::io::write_obj(&input, &p, &soup.triangles).unwrap();
        let out = dir.join(format!("out{s:e}"));
        let r = run(&[
            "remesh",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quads",
            "500",
        ]);
        assert_ok(&r, &format!("scale {s:e}"));
        layout_check::check_layout(&out, Some(&input)).unwrap_or_else(|e| panic!("{s:e}: {e}"));
        // Every structural invariant is checked in full. Quality is looser than in quad_suite:
        // the torus is symmetric, so its default (diameter) extrema are ties that rounding
        // breaks differently at each scale — the two scales get different, equally valid
        // layouts, and at 1e12 the 500-quad mesh has a few quads folded over (98.8% oriented
        // like the input, Hausdorff 0.10; issue 5). Orientation >= 90% as in the property tests.
        let q = quad_check::check_quads_with(&out, input.to_str().unwrap(), 0.9)
            .unwrap_or_else(|e| panic!("{s:e}: {e}"));
        assert_eq!(q.euler, 0);
        assert!(q.hausdorff < 0.15, "{s:e}: {q:?}");
        // Chart and quad counts, for the log.
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("layout.json")).unwrap())
                .unwrap();
        println!(
            "scale {s:e}: {} charts, {} quads",
            v["charts"].as_array().unwrap().len(),
            q.quads
        );
    }
}

#[test]
fn constant_or_nan_user_field() {
    let dir = tempdir("hostile-field");
    let n = topchart::mesh::shapes::builtin("torus")
        .unwrap()
        .positions
        .len();
    let constant = write(&dir, "const.txt", "0.5\n".repeat(n).as_bytes());
    let mut nan = "1\n".repeat(n - 1);
    nan.push_str("nan\n");
    let nan = write(&dir, "nan.txt", nan.as_bytes());
    let short = write(&dir, "short.txt", "1\n2\n".as_bytes());
    for (file, needle) in [
        (&constant, "constant"),
        (&nan, "not finite"),
        (&short, "values but the mesh has"),
    ] {
        for cmd in ["field", "remesh"] {
            let out = dir.join("out");
            let spec = format!("file:{}", file.display());
            let r = run(&[
                cmd,
                "builtin:torus",
                "--field",
                &spec,
                "-o",
                out.to_str().unwrap(),
            ]);
            println!("{}", clear_error(&r, needle, &spec));
            assert!(!out.exists());
        }
    }
}

#[test]
fn max_equal_to_min() {
    let dir = tempdir("hostile-maxmin");
    let out = dir.join("out");
    for args in [
        vec!["--max", "0", "--min", "0"],
        vec!["--max", "1,0,0", "--min", "1,0,0"],
        vec!["--max", "5", "--max", "5", "--min", "7"],
    ] {
        let mut a = vec!["remesh", "builtin:torus", "-o", out.to_str().unwrap()];
        a.extend(&args);
        let r = run(&a);
        println!("{}", clear_error(&r, "vertex", &format!("{args:?}")));
        assert!(!out.exists());
    }
}

#[test]
fn out_of_range_vertex_ids() {
    let dir = tempdir("hostile-ids");
    // In the mesh file: OBJ (positive and negative), OFF, ASCII PLY.
    let obj = TET_OBJ.replacen("f 1 3 2", "f 1 3 99", 1);
    rejected(
        &write(&dir, "pos.obj", obj.as_bytes()),
        "uses vertex 98, but there are 4",
    );
    let obj = TET_OBJ.replacen("f 1 3 2", "f 1 3 -99", 1);
    rejected(
        &write(&dir, "neg.obj", obj.as_bytes()),
        "invalid vertex index -99",
    );
    let obj = TET_OBJ.replacen("f 1 3 2", "f 1 3 0", 1);
    rejected(
        &write(&dir, "zero.obj", obj.as_bytes()),
        "invalid vertex index 0",
    );
    let off =
        "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 2 0 4000000000\n";
    rejected(
        &write(&dir, "ids.off", off.as_bytes()),
        "uses vertex 4000000000",
    );
    let ply = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
               property float z\nelement face 4\nproperty list uchar int vertex_indices\n\
               end_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 2 0 -1\n";
    rejected(
        &write(&dir, "ids.ply", ply.as_bytes()),
        "invalid vertex index -1",
    );
    // In the options.
    let out = dir.join("out");
    for args in [
        vec!["--max", "100000"],
        vec!["--min", "18446744073709551615"],
    ] {
        let mut a = vec!["remesh", "builtin:torus", "-o", out.to_str().unwrap()];
        a.extend(&args);
        println!("{}", clear_error(&run(&a), "vertex", &format!("{args:?}")));
        assert!(!out.exists());
    }
}

/// "Deeply nested" has no meaning in these flat formats; the nearest things are huge headers
/// and huge polygons: a PLY header with 200k properties and 100k elements, an OBJ polygon of a
/// million corners, an OFF face listing a million vertices. Clear errors, in bounded time.
#[test]
fn huge_headers_and_polygons() {
    let dir = tempdir("hostile-deep");
    let t0 = Instant::now();
    let mut ply = String::from("ply\nformat ascii 1.0\nelement vertex 1\n");
    for i in 0..200_000 {
        ply.push_str(&format!("property float p{i}\n"));
    }
    for i in 0..100_000 {
        ply.push_str(&format!("element e{i} 0\nproperty float q\n"));
    }
    ply.push_str("end_header\n");
    rejected(&write(&dir, "deep.ply", ply.as_bytes()), "deep.ply");
    let mut obj = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nf");
    for i in 0..1_000_000 {
        obj.push_str([" 1", " 2", " 3"][i % 3]);
    }
    obj.push('\n');
    rejected(&write(&dir, "poly.obj", obj.as_bytes()), "poly");
    let mut off = String::from("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1000000");
    for i in 0..1_000_000 {
        off.push_str([" 0", " 1", " 2"][i % 3]);
    }
    off.push('\n');
    rejected(&write(&dir, "poly.off", off.as_bytes()), "poly");
    assert!(t0.elapsed() < Duration::from_secs(60), "{:?}", t0.elapsed());
}
