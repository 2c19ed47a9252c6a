//! Atomic output (issue 8): every output file is written to a temporary next to it and
//! renamed, so a failure (even the process being killed mid-write) never leaves a half-written
//! output file; an existing output directory with results is not clobbered without `--force`.
//!
//! Writes are made to fail with a file-size limit (`ulimit -f`): with SIGXFSZ ignored the write
//! returns EFBIG and the error path runs; without, the process is killed mid-write.

mod common;
mod quad_check;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

use common::*;

const RESULTS: [&str; 4] = ["charts.ply", "layout.json", "quads.obj", "quads.ply"];

/// `remesh builtin:torus -o OUT EXTRA` (400 quads unless EXTRA says otherwise).
fn remesh(out: &Path, extra: &[&str]) -> Output {
    let quads: &[&str] = if extra.contains(&"--quads") {
        &[]
    } else {
        &["--quads", "400"]
    };
    Command::new(bin())
        .args(["remesh", "builtin:torus"])
        .args(quads)
        .arg("-o")
        .arg(out)
        .args(extra)
        .output()
        .expect("run topchart")
}

/// `remesh` with a file-size limit of `blocks` × 512 bytes; `ignore` ignores SIGXFSZ.
fn remesh_limited(out: &Path, blocks: u64, ignore: bool, extra: &[&str]) -> Output {
    let trap = if ignore { "trap '' XFSZ; " } else { "" };
    Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f {blocks}; {trap}b=\"$0\"; o=\"$1\"; shift; \
             exec \"$b\" remesh builtin:torus --quads 400 -o \"$o\" \"$@\""
        ))
        .arg(bin())
        .arg(out)
        .args(extra)
        .output()
        .expect("run topchart")
}

/// Every file in `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.map(|e| {
                let e = e.unwrap();
                (
                    e.file_name().to_string_lossy().into_owned(),
                    std::fs::read(e.path()).unwrap_or_default(),
                )
            })
            .collect()
        })
        .unwrap_or_default()
}

/// Whether `bytes` is a complete result file `name` like the one in `reference` (same counts).
fn complete(name: &str, bytes: &[u8], reference: &[u8]) -> bool {
    match name {
        "layout.json" => serde_json::from_slice::<serde_json::Value>(bytes).is_ok(),
        "quads.obj" => {
            let dir = std::env::temp_dir().join(format!("atomic-obj-{}", std::process::id()));
            let _ = std::fs::create_dir_all(&dir);
            let (a, b) = (dir.join("a.obj"), dir.join("b.obj"));
            std::fs::write(&a, bytes).unwrap();
            std::fs::write(&b, reference).unwrap();
            let same = match (quad_check::read_quad_obj(&a), quad_check::read_quad_obj(&b)) {
                (Ok(x), Ok(y)) => x.v.len() == y.v.len() && x.f.len() == y.f.len(),
                _ => false,
            };
            // The scratch folder is the test's own: leave nothing behind in the temp dir.
            let _ = std::fs::remove_dir_all(&dir);
            same
        }
        _ => match (
            topchart::io::read_ply(bytes),
            topchart::io::read_ply(reference),
        ) {
            (Ok(x), Ok(y)) => {
                x.positions.len() == y.positions.len() && x.triangles.len() == y.triangles.len()
            }
            _ => false,
        },
    }
}

/// File-size limits (512-byte blocks) just below the size of each result file, so that each
/// write in turn is the first to fail.
fn limits(results: &BTreeMap<String, Vec<u8>>) -> Vec<u64> {
    let mut l: Vec<u64> = RESULTS
        .iter()
        .map(|n| (results[*n].len() as u64 - 1) / 512)
        .filter(|&b| b > 0)
        .collect();
    l.sort();
    l.dedup();
    l
}

fn temporaries(dir: &Path) -> Vec<String> {
    snapshot(dir)
        .into_keys()
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

#[test]
fn success_leaves_exactly_the_results() {
    let dir = tempdir("atomic-ok");
    let out = dir.join("out");
    assert_ok(&remesh(&out, &[]), "remesh");
    let names: Vec<String> = snapshot(&out).into_keys().collect();
    assert_eq!(names, RESULTS.map(String::from).to_vec());
    quad_check::check_quads(&out, "builtin:torus").unwrap();
}

#[test]
fn existing_results_are_not_clobbered_without_force() {
    let dir = tempdir("atomic-force");
    let out = dir.join("out");
    assert_ok(&remesh(&out, &[]), "first run");
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    let before = snapshot(&out);
    // Without --force: exit 2, one line naming --force, nothing changed.
    let r = remesh(&out, &["--quads", "900"]);
    assert_eq!(r.status.code(), Some(2));
    let e = String::from_utf8_lossy(&r.stderr);
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(e.contains("already holds results; pass --force"), "{e}");
    assert_eq!(snapshot(&out), before);
    // Any one result file is enough to refuse; the other commands refuse too.
    let only = dir.join("only");
    std::fs::create_dir_all(&only).unwrap();
    std::fs::write(only.join("layout.json"), b"{}").unwrap();
    assert_eq!(remesh(&only, &[]).status.code(), Some(2));
    for (cmd, file) in [("chart", "charts.ply"), ("field", "reeb.json")] {
        let d = dir.join(cmd);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(file), b"old").unwrap();
        let r = Command::new(bin())
            .args([cmd, "builtin:torus", "-o"])
            .arg(&d)
            .output()
            .unwrap();
        assert_eq!(r.status.code(), Some(2), "{cmd}");
        assert_eq!(std::fs::read(d.join(file)).unwrap(), b"old", "{cmd}");
    }
    assert_eq!(snapshot(&only)["layout.json"], b"{}");
    // A directory with unrelated files only is used without --force; they are kept.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("readme"), b"keep").unwrap();
    assert_ok(&remesh(&other, &[]), "unrelated files");
    assert_eq!(std::fs::read(other.join("readme")).unwrap(), b"keep");
    // With --force: replaced, unrelated files kept.
    let r = remesh(&out, &["--quads", "900", "--force"]);
    assert_ok(&r, "--force");
    let after = snapshot(&out);
    assert_eq!(after["notes.txt"], b"mine");
    assert_ne!(after["quads.obj"], before["quads.obj"]);
    assert!(temporaries(&out).is_empty());
}

/// A write that fails (EFBIG) is reported as one line, removes its temporary, and leaves no
/// partial result file: into a fresh directory nothing appears; over old results, each file is
/// either the complete old one or the complete new one.
#[test]
fn failed_writes_leave_no_partial_file() {
    let dir = tempdir("atomic-efbig");
    // Fresh directory, limit 512 bytes: quads.obj (the first file written) cannot be written.
    let out = dir.join("fresh");
    let r = remesh_limited(&out, 1, true, &[]);
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(matches!(r.status.code(), Some(1 | 2)), "{:?} {e}", r.status);
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(e.contains("quads.obj"), "{e}");
    assert_eq!(snapshot(&out).len(), 0, "{:?}", snapshot(&out).keys());
    // Over complete old results with --force, at several limits: every result file is the old
    // one or a complete new one (the new set parses), and no temporary remains.
    let old = dir.join("old");
    assert_ok(&remesh(&old, &["--quads", "100"]), "old results");
    let before = snapshot(&old);
    let full = dir.join("full");
    assert_ok(&remesh(&full, &[]), "new results");
    let new = snapshot(&full);
    for blocks in limits(&new) {
        let d = dir.join(format!("over{blocks}"));
        std::fs::create_dir_all(&d).unwrap();
        for (name, bytes) in &before {
            std::fs::write(d.join(name), bytes).unwrap();
        }
        let r = remesh_limited(&d, blocks, true, &["--force"]);
        let now = snapshot(&d);
        assert!(
            temporaries(&d).is_empty(),
            "limit {blocks}: {:?}",
            now.keys()
        );
        for name in RESULTS {
            let b = &now[name];
            assert!(
                *b == before[name] || complete(name, b, &new[name]),
                "limit {blocks}: {name} is neither the old nor the new file ({} bytes)",
                b.len()
            );
        }
        println!(
            "limit {} KiB: exit {:?}, replaced {:?}",
            blocks / 2,
            r.status.code(),
            RESULTS
                .iter()
                .filter(|n| now[**n] != before[**n])
                .collect::<Vec<_>>()
        );
    }
}

/// Killed by SIGXFSZ in the middle of a write: the result files are absent or complete (a
/// temporary may remain — a killed process cannot clean up — but never under a result name).
#[test]
fn killed_mid_write_leaves_no_partial_result() {
    let dir = tempdir("atomic-kill");
    let full = dir.join("full");
    assert_ok(&remesh(&full, &[]), "new results");
    let new = snapshot(&full);
    for blocks in limits(&new) {
        let d = dir.join(format!("k{blocks}"));
        let r = remesh_limited(&d, blocks, false, &[]);
        assert_ne!(r.status.code(), Some(0), "limit {blocks} succeeded");
        let now = snapshot(&d);
        for name in RESULTS {
            if let Some(b) = now.get(name) {
                assert!(
                    complete(name, b, &new[name]),
                    "limit {blocks}: partial {name}"
                );
            }
        }
        println!(
            "limit {} KiB: {:?}, files {:?}",
            blocks / 2,
            r.status,
            now.keys().collect::<Vec<_>>()
        );
    }
}
