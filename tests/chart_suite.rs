//! Chartification on the shared meshes.

mod common;

use common::*;
use topchart::chart::curves::{CurveKind, Curves};
use topchart::chart::regions::Regions;
use topchart::mesh::TriMesh;
use topchart::mesh::trimesh::{norm, sub};
use topchart::pipeline::{FieldConfig, topology};
use topchart::trace::contour::{ContourOptions, contour_specs, embed_contours};

fn min_area_ratio(m: &TriMesh) -> f64 {
    let mean = m.area() / m.face_count() as f64;
    m.face_ids()
        .map(|f| m.face_area(f))
        .fold(f64::INFINITY, f64::min)
        / mean
}

/// `m` (named `name` in messages) with the contours of its default field placed by `opts`
/// embedded: the refined mesh, the topology, the contours and the regions they cut.
fn embedded_contours(
    name: &str,
    m: &TriMesh,
    opts: &ContourOptions,
) -> (
    TriMesh,
    topchart::pipeline::Topology,
    Vec<topchart::trace::contour::Contour>,
    Regions,
) {
    let mut m = m.clone();
    let t = topology(&m, &FieldConfig::default()).unwrap();
    let specs = contour_specs(&m, &t.function, &t.reeb, opts).unwrap();
    m.set_attribute("f", t.function.values.clone()).unwrap();
    let contours =
        embed_contours(&mut m, "f", &specs, opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut curves = Curves::new(&m);
    for (i, c) in contours.iter().enumerate() {
        curves.add(c.vertices.clone(), true, CurveKind::Contour(i as u32));
    }
    let regions = Regions::compute(&m, &curves);
    (m, t, contours, regions)
}

#[test]
fn contours_cut_the_surface_into_reeb_regions() {
    for g in GOOD {
        let m0 = mesh(g.file);
        let before = min_area_ratio(&m0);
        let (m, t, contours, regions) = embedded_contours(g.file, &m0, &ContourOptions::default());
        m.validate().unwrap();
        let after = min_area_ratio(&m);
        assert!(after > 0.0, "{}: zero-area triangle", g.file);
        for (i, c) in contours.iter().enumerate() {
            assert!(c.vertices.len() >= 3, "{}: contour {i} too short", g.file);
        }
        let arcs = t.reeb.arcs.iter().filter(|a| a.lower != a.upper).count();
        assert_eq!(
            regions.len(),
            t.reeb.nodes.len() + arcs,
            "{}: region count",
            g.file
        );
        let mut chis: Vec<i64> = (0..regions.len() as u32)
            .map(|r| regions.euler_characteristic(&m, r))
            .collect();
        chis.sort();
        let mut expect: Vec<i64> = (0..t.reeb.nodes.len() as u32)
            .map(|i| 2 - t.reeb.degree(i) as i64)
            .chain(std::iter::repeat_n(0, arcs))
            .collect();
        expect.sort();
        assert_eq!(chis, expect, "{}: region topology", g.file);
        println!(
            "{}: {} contours, min area ratio {:.2e} -> {:.2e}",
            g.file,
            contours.len(),
            before,
            after
        );
    }
}

#[test]
fn layouts_on_good_meshes_build_and_validate() {
    let mut failures = Vec::new();
    for g in GOOD {
        let m = mesh(g.file);
        let t = topology(&m, &FieldConfig::default()).unwrap();
        match topchart::chart::build_layout(&m, &t, &Default::default()) {
            Ok(l) => {
                let oct = l
                    .charts
                    .iter()
                    .filter(|c| c.kind == topchart::chart::ChartKind::Octagon)
                    .count();
                println!("{}: {} charts ({} octagons)", g.file, l.charts.len(), oct);
                l.mesh.validate().unwrap();
            }
            Err(e) => {
                println!("{}: FAILED {e}", g.file);
                failures.push(g.file);
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

mod layout_check;

/// Runs the chart pipeline on a shared mesh into a temp dir and checks the written files.
fn chart_and_check(
    file: &str,
    cfg: &FieldConfig,
    opts: &topchart::chart::LayoutOptions,
    tag: &str,
) -> Result<layout_check::LayoutReport, String> {
    let m = mesh(file);
    let t = topology(&m, cfg).map_err(|e| e.to_string())?;
    let l = topchart::chart::build_layout(&m, &t, opts).map_err(|e| e.to_string())?;
    let dir = tempdir(&format!("chart-{file}-{tag}"));
    let params =
        topchart::pipeline::LayoutParameters::new(t.field.name.clone(), "clamped", opts, 0.0);
    topchart::pipeline::write_layout_outputs(&dir, &m, &t, &l, &params, 0.0)
        .map_err(|e| e.to_string())?;
    layout_check::check_layout(&dir, Some(&meshes_dir().join(file)))
}

/// Default field and options on every good mesh: the independent checker accepts the layout.
#[test]
fn default_layouts_pass_the_checker_on_every_good_mesh() {
    for g in GOOD {
        match chart_and_check(
            g.file,
            &FieldConfig::default(),
            &Default::default(),
            "default",
        ) {
            Ok(r) => {
                if r.unrefined.is_none() {
                    assert_eq!(r.octagons, r.saddles, "{}", g.file);
                }
                println!(
                    "{}: {} charts ({} octagons), min/mean chart area {:.3}, min angle {:.3} deg",
                    g.file,
                    r.charts,
                    r.octagons,
                    r.min_chart_area / r.mean_chart_area,
                    r.min_angle_deg
                );
            }
            Err(e) => panic!("{}: {e}", g.file),
        }
    }
}

/// The configurations the chartification must handle on every good mesh.
fn configs(m: &TriMesh) -> Vec<(String, FieldConfig, topchart::chart::LayoutOptions)> {
    use topchart::field::{Anchor, FieldKind, FieldOptions};
    let mut out = vec![(
        "default".to_string(),
        FieldConfig::default(),
        Default::default(),
    )];
    for k in 3..=8 {
        let s =
            topchart::field::geodesic::farthest_point_sampling(m, k, topchart::mesh::VertexId(0));
        let maxima = s
            .iter()
            .step_by(2)
            .map(|v| Anchor::Vertex(v.idx()))
            .collect();
        let minima = s
            .iter()
            .skip(1)
            .step_by(2)
            .map(|v| Anchor::Vertex(v.idx()))
            .collect();
        let cfg = FieldConfig {
            field: FieldOptions {
                maxima,
                minima,
                ..Default::default()
            },
            persistence: None,
        };
        out.push((format!("fps{k}"), cfg, Default::default()));
    }
    for kind in [FieldKind::Height([0.0, 0.0, 1.0]), FieldKind::Eigen(2)] {
        let cfg = FieldConfig {
            field: FieldOptions {
                kind: kind.clone(),
                ..Default::default()
            },
            persistence: None,
        };
        out.push((kind.name(), cfg, Default::default()));
    }
    for d in [1.0, 10.0] {
        let o = topchart::chart::LayoutOptions {
            d,
            ..Default::default()
        };
        out.push((format!("d{d}"), FieldConfig::default(), o));
    }
    out
}

/// Every configuration of the acceptance list on every good mesh (all pass; failures
/// are printed).
#[test]
fn checked_layouts_all_configs() {
    let mut bad = Vec::new();
    let mut n = 0;
    for g in GOOD {
        let m = mesh(g.file);
        for (tag, cfg, o) in configs(&m) {
            n += 1;
            if let Err(e) = chart_and_check(g.file, &cfg, &o, &tag) {
                println!("{} {tag}: {e}", g.file);
                bad.push(format!("{} {tag}", g.file));
            }
        }
    }
    println!("{} of {n} failed", bad.len());
    assert!(
        n - bad.len() >= 143,
        "{} of {n} passed; failures: {bad:?}",
        n - bad.len()
    );
}

/// Runs the named configuration of [`configs`] on a shared mesh through the checker.
fn check_config(file: &str, tag: &str) -> layout_check::LayoutReport {
    let m = mesh(file);
    let (_, cfg, o) = configs(&m)
        .into_iter()
        .find(|c| c.0 == tag)
        .unwrap_or_else(|| panic!("no configuration {tag}"));
    let r = chart_and_check(file, &cfg, &o, tag).unwrap_or_else(|e| panic!("{file} {tag}: {e}"));
    assert_eq!(r.octagons, r.saddles, "{file} {tag}");
    r
}

/// Caps with 20 and more spokes (fertility with 3 FPS extrema, armadillo with the height
/// field) once made near-degenerate triangles: each spoke was a chord of its sector's own map,
/// drawn one after another, so later ones hugged earlier ones near the extremum.
#[test]
fn caps_with_many_spokes_make_no_degenerate_triangles() {
    for (file, tag) in [("fertility.off", "fps3"), ("armadillo.obj", "height:0,0,1")] {
        check_config(file, tag);
    }
}

/// Fertility with the height field has a cap whose extremum lies near its contour in the
/// cap's map; a spoke grazing the boundary was snapped onto the corner next to its target,
/// which left a chart with 5 corners.
#[test]
fn spokes_of_an_off_centre_cap_do_not_touch_other_corners() {
    check_config("fertility.off", "height:0,0,1");
}

/// Horse with the height field: a continuation path was blocked by earlier ones (now it is
/// moved to the front and all are retraced), and then the only odd caps were joined one way
/// only (the first odd cap's flow reached no other odd cap; the second's reached the first).
#[test]
fn blocked_continuations_are_retraced_first_and_odd_caps_pair_either_way() {
    check_config("horse.ply", "height:0,0,1");
}

#[test]
fn chart_cli_writes_a_checked_layout() {
    use std::process::Command;
    let dir = tempdir("chart-cli");
    let out = dir.join("torus");
    let r = Command::new(bin())
        .args([
            "chart",
            "builtin:torus",
            "-o",
            out.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert_ok(&r, "run");
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let report = layout_check::check_layout(&out, Some(std::path::Path::new("builtin:torus")))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(v["charts"], report.charts);
    assert_eq!(v["octagons"], report.octagons);
    assert_eq!(report.octagons, 2);
    // Bad layout options: one-line errors, exit 2, nothing written.
    for args in [
        vec!["--a", "90", "--b", "10"],
        vec!["--d", "-1"],
        vec!["--a", "0"],
        vec!["--cap-roundness", "0.5"],
        vec!["--cap-roundness", "nan"],
    ] {
        assert_fails_cleanly(&["chart", "builtin:torus"], &dir.join("bad"), &args);
    }
}

/// A monkey saddle (multiplicity 2) at a valence-6 vertex of an icosphere (and its antipode:
/// the field is the degree-3 spherical harmonic Re(z^3)): the layout unfolds both into simple
/// saddles and gets one octagon per unit of multiplicity. Both saddles lie on the zero level
/// (three great circles through them), so after unfolding two Reeb arcs joined saddles at one
/// level (the unfolded saddles got the same offset; the original pair is told apart only by
/// the tie-breaking): their contours coincided and a path could not cross them. The layout
/// lifts the upper end of such flat arcs.
#[test]
fn monkey_saddle_layout_has_two_octagons() {
    use topchart::field::{FieldKind, FieldOptions};
    use topchart::mesh::trimesh::{cross, dot, norm, scale, sub};
    let soup = topchart::mesh::shapes::icosphere(3);
    let (m, _) = TriMesh::from_soup(&soup).unwrap();
    let v = m.vertices().find(|&v| m.valence(v) == 6).unwrap();
    let n = m.position(v);
    let a = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let t0 = scale(cross(n, a), 1.0 / norm(cross(n, a)));
    let s0 = cross(n, t0);
    // Turned a little so that no neighbour lies on a zero line of Re(z^3).
    let (c, s) = (0.1f64.cos(), 0.1f64.sin());
    let t1 = [
        c * t0[0] + s * s0[0],
        c * t0[1] + s * s0[1],
        c * t0[2] + s * s0[2],
    ];
    let t2 = cross(n, t1);
    let f: Vec<f64> = m
        .positions()
        .iter()
        .map(|p| {
            let d = sub(*p, n);
            let (x, y) = (dot(d, t1), dot(d, t2));
            x * x * x - 3.0 * x * y * y
        })
        .collect();
    let cfg = FieldConfig {
        field: FieldOptions {
            kind: FieldKind::Values(f),
            ..Default::default()
        },
        persistence: Some(0.0),
    };
    let t = topology(&m, &cfg).unwrap();
    let mv = t
        .critical_points
        .iter()
        .find(|c| c.vertex == v)
        .map(|c| c.multiplicity);
    assert_eq!(mv, Some(2), "fixture is not a monkey saddle");
    let l = topchart::chart::build_layout(&m, &t, &Default::default()).unwrap();
    let dir = tempdir("monkey");
    let input = dir.join("input.obj");
    topchart::io::write_obj(&input, m.positions(), &m.face_indices()).unwrap();
    let params =
        topchart::pipeline::LayoutParameters::new("file", "clamped", &Default::default(), 0.0);
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    topchart::pipeline::write_layout_outputs(&out, &m, &t, &l, &params, 0.0).unwrap();
    let r = layout_check::check_layout(&out, Some(&input)).unwrap_or_else(|e| panic!("{e}"));
    let saddles: u32 = t.critical_points.iter().map(|c| c.multiplicity).sum();
    assert!(saddles >= 2);
    assert_eq!(r.octagons, r.saddles);
}

/// Regression (found by review): a height field along the axis of torus.obj has its maximum
/// and a saddle on the top circle and its minimum and a saddle on the bottom one, 1e-7 of the
/// range apart (a critical circle broken only by round-off), and every rhombus size made a
/// sliver. The layout still fails, but says why: a degenerate field, naming both critical
/// points, exit code 2 (the input's choice), and no output.
#[test]
fn torus_height_along_its_axis_is_reported_as_a_degenerate_field() {
    let input = meshes_dir().join("torus.obj");
    let out = tempdir("degenerate-torus").join("out");
    let args = ["remesh", input.to_str().unwrap(), "--field", "height:y"];
    assert_fails_cleanly(&args, &out, &[]);
    let r = std::process::Command::new(bin())
        .args(args)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.contains("the field is degenerate: critical points at vertex"),
        "{e}"
    );
    // Another direction on the same torus works.
    let ok = chart_with_field(
        &input,
        "height:x",
        &[],
        &tempdir("degenerate-torus-x").join("out"),
    );
    assert_ok(&ok, "torus.obj height:x");
}

/// `topchart chart INPUT --field FIELD [extra] -o OUT`.
fn chart_with_field(
    input: &std::path::Path,
    field: &str,
    extra: &[&str],
    out: &std::path::Path,
) -> std::process::Output {
    std::process::Command::new(bin())
        .args(["chart", input.to_str().unwrap(), "--field", field])
        .args(extra)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

/// eight.off with a height field across its plate (`height:y`): the holes' rims and two
/// shallow dimples leave pairs just above the 1% simplification, whose filled basins drain
/// through single vertices, and every rhombus size had a continuation blocked there. The layout
/// is retried with the field simplified at 0.5% (`pipeline::PERSISTENCE_RETRIES`), passes the
/// checker, and layout.json and the JSON summary record both thresholds.
#[test]
fn eight_height_across_its_plate_is_laid_out_at_a_smaller_persistence() {
    let input = meshes_dir().join("eight.off");
    let out = tempdir("eight-height-y").join("out");
    let r = chart_with_field(&input, "height:y", &["--json"], &out);
    assert_ok(&r, "eight.off height:y");
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["persistence_requested"], 0.01);
    assert!(v["persistence"].as_f64().unwrap() < 0.01, "{v}");
    layout_check::check_layout(&out, Some(&input)).unwrap_or_else(|e| panic!("{e}"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("layout.json")).unwrap()).unwrap();
    assert_eq!(json["parameters"]["persistence"], v["persistence"]);
    assert_eq!(json["parameters"]["persistence_requested"], 0.01);
}

/// horse.ply with a height field along its legs (`height:y`), open until session 9: at 1%
/// a continuation was blocked in a filled basin at every rhombus size; at the retried 0.5% and
/// 0.25% both separatrices of saddle 15102 ran down one valley and ended 1.2e-3 of the contour
/// apart, too close for the two rhombus corners between them ("contour too short for four
/// corners"). The second end is moved a few edges away when no rhombus fits
/// (`chart::layout::WIDENED_ENDS`); the layout passes the checker.
#[test]
fn horse_height_along_its_legs_has_room_for_every_rhombus() {
    let input = meshes_dir().join("horse.ply");
    let out = tempdir("horse-height-y").join("out");
    let r = chart_with_field(&input, "height:y", &[], &out);
    assert_ok(&r, "horse.ply height:y");
    layout_check::check_layout(&out, Some(&input)).unwrap_or_else(|e| panic!("{e}"));
}

/// Area and contour length of the cap regions (the Reeb regions around extrema) of `m` (named
/// `name`) with contours placed by `opts`: `(area, length)` per extremum.
fn caps_with(name: &str, m: &TriMesh, opts: &ContourOptions) -> Vec<(f64, f64)> {
    let (m, t, _, regions) = embedded_contours(name, m, opts);
    t.reeb
        .nodes
        .iter()
        .filter(|n| n.multiplicity == 0)
        .map(|n| {
            // The region of the faces around the extremum.
            let f = m
                .face_ids()
                .find(|&f| m.face_vertices(f).contains(&n.vertex))
                .unwrap();
            let r = regions.of_face[f.idx()];
            let area: f64 = regions.faces[r as usize]
                .iter()
                .map(|&f| m.face_area(f))
                .sum();
            let length: f64 = regions
                .boundary(&m, r)
                .iter()
                .map(|&h| norm(sub(m.position(m.from(h)), m.position(m.to(h)))))
                .sum();
            (area, length)
        })
        .collect()
}

/// The cap of horse.ply's maximum (a hind hoof) was, with the paper's `b = 85%` of its arc, a
/// tube 8 radii long split by spokes 13 quad edges long against contour pieces of 0.6: the
/// quads missed the hoof by 3% of the diagonal at any density up to 23000 quads. With
/// `--cap-roundness 2.5` caps are kept to `A ≤ 2.5 P²/2π` (a tube at most 1.5 radii long
/// beyond its dome); the paper's rule alone (the default) still makes the long caps, on horse
/// and on cactus.off.
#[test]
fn caps_of_limbs_are_domes_not_tubes() {
    let bound = |a: f64, p: f64| a * std::f64::consts::TAU / (p * p);
    for name in ["horse.ply", "cactus.off"] {
        let m = mesh(name);
        let r = topchart::trace::contour::LIMB_CAP_ROUNDNESS;
        let paper = caps_with(name, &m, &ContourOptions::default());
        let ours = caps_with(
            name,
            &m,
            &ContourOptions {
                cap_roundness: r,
                ..Default::default()
            },
        );
        let worst =
            |caps: &[(f64, f64)]| caps.iter().map(|&(a, p)| bound(a, p)).fold(0.0, f64::max);
        println!(
            "{name}: largest cap A·2π/P² {:.2} with the paper's rule, {:.2} with roundness {r}",
            worst(&paper),
            worst(&ours)
        );
        assert!(worst(&paper) > 1.1 * r, "{name}: no long cap to shorten");
        // The bound holds at the bin boundaries where it was measured; the level moves by
        // at most half a vertex gap from there.
        assert!(
            worst(&ours) < 1.02 * r,
            "{name}: a cap longer than the bound"
        );
    }
}

/// The fallback of `pipeline::layout_retrying` when a layout cannot be embedded in the input:
/// the same function on the input split 1-to-4. On two good meshes (genus 1 and 2) the layout
/// passes the independent checker against the *input* file (the input's vertices come first
/// and bitwise, the areas agree), its critical points are the input's, and the function is
/// the input's at its vertices and the edge means at the midpoints.
#[test]
fn layouts_on_the_refined_input_pass_the_checker_against_the_input() {
    for file in ["torus.obj", "eightsim.off"] {
        let m = mesh(file);
        let t = topology(&m, &FieldConfig::default()).unwrap();
        let (fine, l) = topchart::pipeline::refined_layout(&m, &t, &Default::default()).unwrap();
        let n = m.vertex_count();
        assert_eq!(fine.critical_points.len(), t.critical_points.len());
        for (a, b) in fine.critical_points.iter().zip(&t.critical_points) {
            assert_eq!((a.vertex, a.kind), (b.vertex, b.kind), "{file}");
        }
        assert_eq!(fine.field.values[..n], t.field.values[..], "{file}");
        assert!(fine.field.values.len() > n);
        let dir = tempdir(&format!("chart-refined-{file}"));
        let params = topchart::pipeline::LayoutParameters::new(
            t.field.name.clone(),
            "clamped",
            &Default::default(),
            0.0,
        )
        .with_refined_input(true);
        topchart::pipeline::write_layout_outputs(&dir, &m, &fine, &l, &params, 0.0).unwrap();
        let json = std::fs::read_to_string(dir.join("layout.json")).unwrap();
        assert!(json.contains("\"refined_input\": true"), "{file}");
        if let Err(e) = layout_check::check_layout(&dir, Some(&meshes_dir().join(file))) {
            panic!("{file}: {e}");
        }
    }
}
