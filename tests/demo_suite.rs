//! A new user's first run (issue 6): `topchart demo`, the pictures, the colours in the PLY
//! files, the JSON summary, `render`, and input errors that say what to do.

mod common;

use std::collections::HashSet;
use std::path::Path;
use std::process::Command;

use common::*;
use topchart::mesh::TriMesh;

/// Decodes a PNG; returns width, height and RGB(A) pixels as colour triples.
fn decode_png(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder
        .read_info()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
    let info = reader
        .next_frame(&mut buf)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let channels = info.color_type.samples();
    assert_eq!(info.bit_depth, png::BitDepth::Eight, "{}", path.display());
    assert!(channels >= 3, "{}: not a colour image", path.display());
    let px = buf[..info.buffer_size()]
        .chunks(channels)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, px)
}

/// Asserts a picture is well-formed and not blank: many distinct colours, and the object
/// (pixels that are not the background, the colour of the corner) covers a reasonable part.
fn check_picture(path: &Path, size: u32) {
    let (w, h, px) = decode_png(path);
    assert_eq!((w, h), (size, size), "{}", path.display());
    let colours: HashSet<[u8; 3]> = px.iter().copied().collect();
    let background = px[0];
    let covered = px.iter().filter(|&&c| c != background).count() as f64 / px.len() as f64;
    println!(
        "{}: {} colours, {:.0}% covered",
        path.display(),
        colours.len(),
        100.0 * covered
    );
    assert!(
        colours.len() >= 500,
        "{}: only {} colours",
        path.display(),
        colours.len()
    );
    assert!(
        (0.08..0.9).contains(&covered),
        "{}: object covers {:.1}%",
        path.display(),
        100.0 * covered
    );
}

/// Every figure of the summary is present and plausible.
fn check_summary(v: &serde_json::Value) {
    for key in [
        "/input/vertices",
        "/input/faces",
        "/input/genus",
        "/input/bbox_diagonal",
        "/input/min_angle_deg",
        "/critical_points/maxima",
        "/critical_points/minima",
        "/critical_points/saddles",
        "/charts",
        "/quad_charts",
        "/octagons",
        "/quads",
        "/vertices",
        "/irregular_vertices",
        "/quality/mean_angle_deviation_deg",
        "/quality/p95_angle_deviation_deg",
        "/quality/min_scaled_jacobian",
        "/hausdorff/forward",
        "/hausdorff/backward",
        "/hausdorff/relative",
        "/timings_s/load",
        "/timings_s/field",
        "/timings_s/reeb",
        "/timings_s/chart",
        "/timings_s/t_removal",
        "/timings_s/quad",
        "/timings_s/quality",
        "/timings_s/write",
        "/timings_s/render",
        "/timings_s/total",
    ] {
        let x = v
            .pointer(key)
            .and_then(|x| x.as_f64())
            .unwrap_or_else(|| panic!("summary lacks {key}: {v}"));
        assert!(x.is_finite(), "{key} = {x}");
    }
    assert!(v["field"]["name"].is_string());
    let genus = v["input"]["genus"].as_i64().unwrap();
    let (mx, mn, sd) = (
        v["critical_points"]["maxima"].as_i64().unwrap(),
        v["critical_points"]["minima"].as_i64().unwrap(),
        v["critical_points"]["saddles"].as_i64().unwrap(),
    );
    // Morse: extrema - saddles = Euler characteristic.
    assert_eq!(mx + mn - sd, 2 - 2 * genus, "{v}");
    assert_eq!(
        v["charts"].as_u64().unwrap(),
        v["quad_charts"].as_u64().unwrap() + v["octagons"].as_u64().unwrap()
    );
    assert_eq!(
        v["octagons"].as_i64().unwrap(),
        sd,
        "one octagon per saddle"
    );
    let rel = v["hausdorff"]["relative"].as_f64().unwrap();
    assert!(rel > 0.0 && rel < 0.1, "Hausdorff / diagonal {rel}");
    assert!(v["quads"].as_u64().unwrap() > 500);
}

/// The face colours of a PLY output: one `red green blue` per face, equal within a chart.
fn check_ply_colours(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    let chart = topchart::io::read_ply_face_property(&bytes, "chart").unwrap();
    let rgb: Vec<Vec<f64>> = ["red", "green", "blue"]
        .iter()
        .map(|c| topchart::io::read_ply_face_property(&bytes, c).unwrap())
        .collect();
    let mut of_chart = std::collections::HashMap::new();
    for i in 0..chart.len() {
        let c = [rgb[0][i], rgb[1][i], rgb[2][i]];
        assert!(c.iter().all(|&x| (0.0..=255.0).contains(&x)));
        let prev = of_chart.entry(chart[i] as i64).or_insert(c);
        assert_eq!(
            *prev,
            c,
            "{}: chart {} has two colours",
            path.display(),
            chart[i]
        );
    }
    let header = String::from_utf8_lossy(&bytes[..bytes.len().min(600)]).to_string();
    assert!(header.contains("property uchar red"), "{header}");
}

#[test]
fn demo_writes_every_file_and_good_pictures() {
    let dir = tempdir("demo");
    let t0 = std::time::Instant::now();
    let r = Command::new(bin())
        .current_dir(&dir)
        .args(["demo", "--json"])
        .output()
        .expect("run topchart");
    assert_ok(&r, "demo");
    println!("demo: {:.2} s", t0.elapsed().as_secs_f64());
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).expect("demo --json parses");
    let shapes = v["shapes"].as_array().expect("shapes");
    assert_eq!(shapes.len(), 2);
    let root = dir.join("topchart-demo");
    for (s, name) in shapes.iter().zip(["bitorus", "cactus"]) {
        check_summary(s);
        let out = root.join(name);
        let files = s["files"].as_array().unwrap();
        assert_eq!(files.len(), 4 + 9, "{files:?}");
        for f in files {
            let p = out.join(f.as_str().unwrap());
            assert!(p.is_file(), "{} missing", p.display());
        }
        for p in topchart::render::file_names(true) {
            check_picture(&out.join(p), 800);
        }
        let layout: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("layout.json")).unwrap())
                .unwrap();
        assert_eq!(layout["format"], "topchart-layout");
        let q = topchart::io::read_mesh(&out.join("quads.obj")).unwrap();
        assert_eq!(
            q.source_face.iter().max().map(|&x| x + 1).unwrap_or(0) as u64,
            s["quads"]
        );
        check_ply_colours(&out.join("charts.ply"));
        check_ply_colours(&out.join("quads.ply"));
    }
    assert_eq!(shapes[0]["input"]["genus"], 2);
    assert_eq!(shapes[1]["input"]["genus"], 0);
    // Running again does not overwrite without --force: one line, exit 2.
    let again = Command::new(bin())
        .current_dir(&dir)
        .args(["demo"])
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
    let e = String::from_utf8_lossy(&again.stderr);
    assert!(e.contains("--force"), "{e}");
    // Human-readable output says where the files and pictures are.
    let text = Command::new(bin())
        .current_dir(&dir)
        .args(["demo", "--force", "-o", "elsewhere"])
        .output()
        .unwrap();
    assert_ok(&text, "demo -o");
    let t = String::from_utf8_lossy(&text.stdout);
    assert!(
        t.contains("elsewhere/bitorus/{quads.obj") && t.contains(".png"),
        "{t}"
    );
    assert!(dir.join("elsewhere/cactus/quads-top.png").is_file());
    // --quiet prints nothing.
    let quiet = Command::new(bin())
        .current_dir(&dir)
        .args(["demo", "--force", "--quiet", "--size", "200"])
        .output()
        .unwrap();
    assert_ok(&quiet, "demo --quiet");
    assert!(quiet.stdout.is_empty() && quiet.stderr.is_empty());
    check_picture(&root.join("cactus/charts-side.png"), 200);
}

#[test]
fn builtin_demo_shapes_are_clean_closed_manifolds() {
    for (name, genus) in [("bitorus", 2), ("cactus", 0)] {
        let soup = topchart::mesh::shapes::builtin(name).expect("builtin");
        let (m, info) = TriMesh::from_soup(&soup).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((2 - m.euler_characteristic()) / 2, genus, "{name}");
        assert_eq!(info.unreferenced_vertices, 0, "{name}");
        let (stats, _) = topchart::mesh::soup_stats(&soup);
        println!(
            "{name}: {} faces, min angle {:.1}",
            stats.faces, stats.min_angle_deg
        );
        assert!((5_000..=20_000).contains(&stats.faces), "{name}");
        assert!(stats.min_angle_deg > 10.0, "{name}");
        assert_eq!(stats.components, 1);
        assert!(topchart::mesh::shapes::BUILTIN_NAMES.contains(&name));
    }
}

#[test]
fn remesh_json_and_render_command() {
    let dir = tempdir("render-cmd");
    let out = dir.join("torus");
    let r = Command::new(bin())
        .args(["remesh", "builtin:torus", "-o"])
        .arg(&out)
        .args(["--json", "--quads", "800"])
        .output()
        .unwrap();
    assert_ok(&r, "remesh --json");
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).expect("remesh --json parses");
    check_summary(&v);
    assert_eq!(v["pictures"].as_array().map(Vec::len), Some(0));
    assert!(!out.join("field-front.png").exists());
    // render DIR draws the pictures of an existing folder.
    let r = Command::new(bin())
        .arg("render")
        .arg(&out)
        .args(["--size", "300"])
        .output()
        .unwrap();
    assert_ok(&r, "render");
    for p in topchart::render::file_names(true) {
        check_picture(&out.join(p), 300);
    }
    // Again without --force: refused; with --force: fine.
    let r = Command::new(bin())
        .arg("render")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    let r = Command::new(bin())
        .arg("render")
        .arg(&out)
        .args(["--force", "--quiet"])
        .output()
        .unwrap();
    assert_ok(&r, "render --force");
    assert!(r.stdout.is_empty());
    // A folder without results: one line naming the missing file, exit 2.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let r = Command::new(bin())
        .arg("render")
        .arg(&empty)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    let e = String::from_utf8_lossy(&r.stderr);
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(e.contains("charts.ply"), "{e}");
    // remesh --render writes them directly; a chart-only folder renders without quads.
    let r = Command::new(bin())
        .args([
            "remesh",
            "builtin:torus",
            "--render",
            "--size",
            "128",
            "--quiet",
            "-o",
        ])
        .arg(dir.join("r"))
        .output()
        .unwrap();
    assert_ok(&r, "remesh --render");
    assert!(r.stdout.is_empty());
    check_picture(&dir.join("r/quads-front.png"), 128);
    let r = Command::new(bin())
        .args(["chart", "builtin:torus", "--quiet", "-o"])
        .arg(dir.join("c"))
        .output()
        .unwrap();
    assert_ok(&r, "chart");
    let r = Command::new(bin())
        .arg("render")
        .arg(dir.join("c"))
        .output()
        .unwrap();
    assert_ok(&r, "render chart folder");
    assert!(dir.join("c/charts-top.png").is_file());
    assert!(!dir.join("c/quads-top.png").exists());
    // Bad sizes are usage errors.
    assert_fails_cleanly(&["demo", "--size", "10"], &dir.join("bad"), &[]);
}

#[test]
fn input_defects_say_what_to_do_and_largest_component_works() {
    let dir = tempdir("defects");
    for (file, _) in BAD {
        let r = Command::new(bin())
            .args(["remesh"])
            .arg(meshes_dir().join(file))
            .arg("-o")
            .arg(dir.join("x"))
            .output()
            .unwrap();
        assert_eq!(r.status.code(), Some(2), "{file}");
        let e = String::from_utf8_lossy(&r.stderr);
        assert_eq!(e.trim().lines().count(), 1, "{file}: {e}");
        assert!(e.contains("hint:"), "{file}: {e}");
        if *file == "two_spheres.obj" {
            assert!(e.contains("--largest-component"), "{e}");
        }
    }
    // Every defect kind has a hint that names an action.
    let out = dir.join("largest");
    let r = Command::new(bin())
        .args(["remesh"])
        .arg(meshes_dir().join("two_spheres.obj"))
        .args(["--largest-component", "--json", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert_ok(&r, "--largest-component");
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["input"]["genus"], 0);
    let half = 1060 / 2;
    let n = v["input"]["vertices"].as_u64().unwrap() as usize;
    assert!(n <= half + 10 && n + 10 >= half, "{n} vertices kept");
}
