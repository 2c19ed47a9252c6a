//! `topchart bench` runs and reports every stage (no timing is asserted).

mod common;

use common::*;

#[test]
fn bench_reports_every_stage() {
    let r = std::process::Command::new(bin())
        .args(["bench", "builtin:torus", "--runs", "1", "--json"])
        .output()
        .unwrap();
    assert_ok(&r, "bench");
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let row = &v[0];
    for k in [
        "field",
        "reeb",
        "chart",
        "t_removal",
        "quad",
        "io",
        "layout_total",
        "total",
        "floor",
    ] {
        let x = row[k].as_f64().unwrap_or(-1.0);
        assert!(x >= 0.0 && x.is_finite(), "{k}: {row}");
    }
    assert!(row["quads"].as_u64().unwrap() > 0);
    assert!(row["layout_total"].as_f64() <= row["total"].as_f64());
    // Bad option: one line, exit 2.
    let r = std::process::Command::new(bin())
        .args(["bench", "builtin:torus", "--runs", "0"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
}
