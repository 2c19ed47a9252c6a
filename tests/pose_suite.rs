//! Issue 9: the same layout for every pose of a shape. For each family (4 poses × 2
//! discretizations of one shape) every layout is built with the default options (harmonic
//! field, extrema at the protrusion tips) and compared with the others by
//! `LayoutGraph::compare`; all pairs must be equivalent. The same families with
//! `--extrema diameter` are measured and printed (not asserted: the diameter's ends are not
//! pose invariant).

mod common;
mod support;

use rayon::prelude::*;
use support::poses::{self, CACTUS_POSES, POSES};
use topchart::chart::compare::LayoutGraph;
use topchart::field::{ExtremaRule, FieldOptions};
use topchart::mesh::{TriMesh, TriangleSoup};
use topchart::pipeline::FieldConfig;

/// One member of a family.
struct Member {
    name: String,
    soup: TriangleSoup,
}

fn layout_graph(m: &Member, extrema: ExtremaRule) -> Result<LayoutGraph, String> {
    if std::env::var_os("TOPCHART_DEBUG").is_some() {
        eprintln!("== {} {:?}", m.name, extrema);
    }
    let mesh = TriMesh::from_soup(&m.soup)
        .map(|r| r.0)
        .map_err(|e| format!("{}: invalid mesh: {e}", m.name))?;
    let cfg = FieldConfig {
        field: FieldOptions {
            extrema,
            ..Default::default()
        },
        persistence: None,
    };
    let topo = topchart::pipeline::topology(&mesh, &cfg).map_err(|e| format!("{}: {e}", m.name))?;
    let layout = topchart::chart::build_layout(&mesh, &topo, &Default::default())
        .map_err(|e| format!("{}: {e}", m.name))?;
    LayoutGraph::from_layout(&layout, &topo.critical_points).map_err(|e| format!("{}: {e}", m.name))
}

/// Pairwise comparison of a family's layouts.
struct Outcome {
    /// Equivalent pairs.
    ok: usize,
    /// All pairs.
    pairs: usize,
    /// Members grouped into classes of equivalent layouts.
    classes: Vec<Vec<usize>>,
    /// Non-equivalent pairs `(i, j, what differs)`.
    differ: Vec<(usize, usize, String)>,
    /// Members whose layout failed.
    errors: Vec<String>,
}

impl Outcome {
    fn report(&self, members: &[Member], rule: &str) {
        if self.classes.len() > 1 {
            println!(
                "  {rule}: classes of equivalent members: {:?}",
                self.classes
            );
        }
        for e in &self.errors {
            println!("  {rule}: layout failed: {e}");
        }
        for (i, j, d) in &self.differ {
            println!(
                "  {rule}: {} vs {}: {d}",
                members[*i].name, members[*j].name
            );
        }
    }
}

fn equivalence(members: &[Member], extrema: ExtremaRule) -> Outcome {
    let graphs: Vec<Result<LayoutGraph, String>> = members
        .par_iter()
        .map(|m| layout_graph(m, extrema))
        .collect();
    let mut out = Outcome {
        ok: 0,
        pairs: 0,
        classes: Vec::new(),
        differ: Vec::new(),
        errors: Vec::new(),
    };
    // Classes of equivalent members (equivalence is transitive).
    let mut class: Vec<usize> = (0..members.len()).collect();
    for i in 0..members.len() {
        if let Err(e) = &graphs[i] {
            out.errors.push(e.clone());
        }
        for j in i + 1..members.len() {
            out.pairs += 1;
            if let (Ok(a), Ok(b)) = (&graphs[i], &graphs[j]) {
                let c = a.compare(b);
                if c.equivalent {
                    out.ok += 1;
                    let (ci, cj) = (class[i], class[j]);
                    for x in class.iter_mut() {
                        if *x == cj {
                            *x = ci;
                        }
                    }
                } else {
                    out.differ.push((i, j, c.differences.join("; ")));
                }
            }
        }
    }
    for i in 0..members.len() {
        match out.classes.iter_mut().find(|g| class[g[0]] == class[i]) {
            Some(g) => g.push(i),
            None => out.classes.push(vec![i]),
        }
    }
    out
}

/// What a family must show with the default (auto) extrema.
#[derive(Clone, Copy, PartialEq)]
enum Expect {
    /// Every pair equivalent.
    AllEquivalent,
    /// Pairs may differ, but only where `compare` finds nearly tied saddles (whose merge
    /// order is decided by tiny differences of the field): every failure is explained.
    ExplainedByNearTies,
}

fn check_family(family: &str, members: Vec<Member>, expect: Expect) {
    assert_eq!(members.len(), 8, "4 poses × 2 discretizations");
    // TOPCHART_POSE_DUMP=DIR writes every member as DIR/<family>-<i>.obj (for `topchart
    // chart` / `render` / `compare` by hand).
    if let Some(dir) = std::env::var_os("TOPCHART_POSE_DUMP") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).expect("dump folder");
        for (i, m) in members.iter().enumerate() {
            let path = dir.join(format!("{family}-{i}.obj"));
            topchart::io::write_obj(&path, &m.soup.positions, &m.soup.triangles)
                .expect("write obj");
        }
    }
    for m in &members {
        let mesh = TriMesh::from_soup(&m.soup).map(|r| r.0);
        assert!(
            mesh.is_ok(),
            "{}: generated mesh invalid: {:?}",
            m.name,
            mesh.err()
        );
    }
    let diameter = equivalence(&members, ExtremaRule::Diameter);
    let auto = equivalence(&members, FieldOptions::default().extrema);
    println!(
        "{family}: --extrema diameter {}/{} pairs equivalent; auto {}/{}",
        diameter.ok, diameter.pairs, auto.ok, auto.pairs
    );
    diameter.report(&members, "diameter");
    auto.report(&members, "auto");
    assert!(auto.errors.is_empty(), "{family}: {:?}", auto.errors);
    let bad: Vec<&(usize, usize, String)> = match expect {
        Expect::AllEquivalent => auto.differ.iter().collect(),
        Expect::ExplainedByNearTies => auto
            .differ
            .iter()
            .filter(|(_, _, d)| !d.contains("nearly equal values"))
            .collect(),
    };
    assert!(
        bad.is_empty(),
        "{family}: with auto extrema {} of {} pairs equivalent (classes {:?}); unexpected:\n{}",
        auto.ok,
        auto.pairs,
        auto.classes,
        bad.iter()
            .map(|(i, j, d)| format!("{} vs {}: {d}", members[*i].name, members[*j].name))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

/// A real mesh bent by four angles, at its own resolution and decimated to 60%.
fn bent_family(file: &str, along: usize, towards: usize, lo: f64, hi: f64) -> Vec<Member> {
    let soup = topchart::io::read_mesh(&common::meshes_dir().join(file)).expect("shared mesh");
    let coarse = poses::decimate(&soup, 0.6);
    let mut out = Vec::new();
    for (i, angle) in [0.0f64, 20.0, 40.0, 60.0].iter().enumerate() {
        for (tag, s) in [("original", &soup), ("decimated", &coarse)] {
            let positions = poses::bend(&s.positions, along, towards, angle.to_radians(), lo, hi);
            out.push(Member {
                name: format!(
                    "{file} pose {i} ({angle}°) {tag} ({} vertices)",
                    positions.len()
                ),
                soup: TriangleSoup {
                    positions,
                    ..s.clone()
                },
            });
        }
    }
    out
}

#[test]
fn bent_cactus_gives_equivalent_layouts() {
    // cactus.off stands along z; it bends sideways (towards y) between 30% and 70% of its
    // height.
    check_family(
        "cactus.off",
        bent_family("cactus.off", 2, 1, 0.3, 0.7),
        Expect::AllEquivalent,
    );
}

#[test]
fn bent_horse_gives_equivalent_layouts() {
    // horse.ply is long along y; its body bends sideways (towards x), legs stay vertical.
    // All 28 pairs are equivalent (21 while the half of a cap's ring points that gets the
    // chords from the extremum was counted from the contour's first vertex, which the
    // decimated members number differently: regression
    // `cap_chords_follow_the_corners_labels_not_the_contours_first_vertex`).
    check_family(
        "horse.ply",
        bent_family("horse.ply", 1, 0, 0.25, 0.75),
        Expect::AllEquivalent,
    );
}

#[test]
fn bent_eight_gives_equivalent_layouts() {
    // eight.off (genus 2) is longest along z; it bends towards x between 30% and 70% of it.
    // Auto extrema: the maximum and the minimum on the tips of its two lobes, four saddles
    // at the handles. (The sweep of every shared mesh, `pose_equivalence_rates_on_every_good_
    // mesh`, measured 12 of 28 pairs equivalent for this bend in session 4.)
    check_family(
        "eight.off",
        bent_family("eight.off", 2, 0, 0.3, 0.7),
        Expect::AllEquivalent,
    );
}

#[test]
fn bent_sphere_gives_equivalent_layouts() {
    // No protrusions: the diameter rule, one maximum and one minimum.
    check_family(
        "sphere.obj",
        bent_family("sphere.obj", 1, 0, 0.3, 0.7),
        Expect::AllEquivalent,
    );
}

#[test]
fn bent_hand_differs_only_where_saddles_nearly_tie() {
    // hand_closed.obj points along y; the fingers bend towards z. Two saddles between the
    // fingers lie within 0.1% of each other (0.216), so which pair of fingers joins first
    // follows the pose.
    check_family(
        "hand_closed.obj",
        bent_family("hand_closed.obj", 1, 2, 0.45, 0.8),
        Expect::ExplainedByNearTies,
    );
}

#[test]
fn creature_differs_only_where_saddles_nearly_tie() {
    // Four legs at similar heights: their saddles nearly tie in every pose.
    let members = POSES
        .iter()
        .enumerate()
        .flat_map(|(i, pose)| {
            [0.07, 0.055].into_iter().map(move |h| Member {
                name: format!("creature pose {i} spacing {h}"),
                soup: poses::creature(pose, h),
            })
        })
        .collect();
    check_family("creature", members, Expect::ExplainedByNearTies);
}

/// The articulated cactus: measured only (run with `--ignored --nocapture`). Its layouts
/// change with the pose and even with the grid spacing at one pose although the Reeb graph
/// and critical points stay the same: the cyclic order in which continuation paths reach a
/// cap differs (see the closing notes of issue 9).
#[test]
#[ignore]
fn articulated_cactus_equivalence_rate() {
    let members: Vec<Member> = CACTUS_POSES
        .iter()
        .enumerate()
        .flat_map(|(i, pose)| {
            [0.08, 0.06].into_iter().map(move |h| Member {
                name: format!("articulated cactus pose {i} spacing {h}"),
                soup: poses::cactus(pose, h),
            })
        })
        .collect();
    let d = equivalence(&members, ExtremaRule::Diameter);
    let a = equivalence(&members, FieldOptions::default().extrema);
    println!(
        "articulated cactus: diameter {}/{}, auto {}/{}",
        d.ok, d.pairs, a.ok, a.pairs
    );
    a.report(&members, "auto");
}

#[test]
fn decimation_keeps_a_valid_closed_mesh_of_the_same_topology() {
    let soup =
        topchart::io::read_mesh(&common::meshes_dir().join("cactus.off")).expect("shared mesh");
    let coarse = poses::decimate(&soup, 0.6);
    let a = TriMesh::from_soup(&soup).map(|r| r.0).expect("valid");
    let b = TriMesh::from_soup(&coarse)
        .map(|r| r.0)
        .expect("decimated mesh valid");
    assert_eq!(a.euler_characteristic(), b.euler_characteristic());
    let ratio = b.vertex_count() as f64 / a.vertex_count() as f64;
    assert!(
        (0.55..0.7).contains(&ratio),
        "kept {ratio:.2} of the vertices"
    );
}

/// Every good shared mesh bent along its longest axis (towards its second longest), at its
/// own resolution and decimated: the equivalence rates with both extrema rules, printed for
/// the closing report. Slow (about two minutes); run with `--ignored --nocapture`.
#[test]
#[ignore]
fn pose_equivalence_rates_on_every_good_mesh() {
    for g in common::GOOD {
        let soup =
            topchart::io::read_mesh(&common::meshes_dir().join(g.file)).expect("shared mesh");
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &soup.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let mut axes = [0usize, 1, 2];
        axes.sort_by(|&a, &b| (hi[b] - lo[b]).total_cmp(&(hi[a] - lo[a])));
        let members = bent_family(g.file, axes[0], axes[1], 0.3, 0.7);
        let d = equivalence(&members, ExtremaRule::Diameter);
        let a = equivalence(&members, FieldOptions::default().extrema);
        println!(
            "{:18} diameter {:2}/{} auto {:2}/{}  auto classes {:?}",
            g.file, d.ok, d.pairs, a.ok, a.pairs, a.classes
        );
    }
}

#[test]
fn compare_cli_says_equivalent_not_equivalent_or_unreadable() {
    use std::process::Command;
    let dir = common::tempdir("compare-cli");
    let soup = common::soup("cactus.off");
    let bent = TriangleSoup {
        positions: poses::bend(&soup.positions, 2, 1, 0.5, 0.3, 0.7),
        ..soup.clone()
    };
    let bent_path = dir.join("bent.obj");
    topchart::io::write_obj(&bent_path, &bent.positions, &bent.triangles).expect("write");
    let layout = |mesh: &std::path::Path, out: &str| {
        let r = Command::new(common::bin())
            .args(["chart", "--quiet", "-o"])
            .arg(dir.join(out))
            .arg(mesh)
            .output()
            .expect("run");
        common::assert_ok(&r, out);
    };
    layout(&common::meshes_dir().join("cactus.off"), "a");
    layout(&bent_path, "b");
    layout(&common::meshes_dir().join("hand_closed.obj"), "c");
    let compare = |x: &str, y: &str, json: bool| {
        let mut c = Command::new(common::bin());
        c.arg("compare").arg(dir.join(x)).arg(dir.join(y));
        if json {
            c.arg("--json");
        }
        c.output().expect("run")
    };
    let same = compare("a", "b", false);
    assert_eq!(
        same.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&same.stdout)
    );
    let text = String::from_utf8_lossy(&same.stdout);
    assert!(
        text.lines()
            .last()
            .is_some_and(|l| l.starts_with("equivalent")),
        "{text}"
    );
    let differ = compare("a", "c", true);
    assert_eq!(differ.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&differ.stdout).expect("json");
    assert_eq!(v["equivalent"], false);
    assert!(v["differences"].as_array().is_some_and(|d| !d.is_empty()));
    assert_eq!(v["a"]["octagons"], 2);
    assert_eq!(v["b"]["octagons"], 4);
    // An unreadable folder: one line naming the file, exit 2.
    let missing = compare("a", "nowhere", false);
    assert_eq!(missing.status.code(), Some(2));
    let err = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("nowhere") && err.contains("layout.json"),
        "{err}"
    );
    // A corrupt layout: a corner that is no vertex of charts.ply.
    let text = std::fs::read_to_string(dir.join("a/layout.json")).expect("read");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("json");
    v["charts"][0]["corners"][0] = serde_json::json!(99_999_999u64);
    std::fs::create_dir_all(dir.join("d")).expect("dir");
    std::fs::copy(dir.join("a/charts.ply"), dir.join("d/charts.ply")).expect("copy");
    std::fs::write(dir.join("d/layout.json"), v.to_string()).expect("write");
    let bad = compare("a", "d", false);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("corner vertex 99999999"), "{err}");
}

#[test]
fn a_layout_is_equivalent_to_itself_read_back_from_its_files() {
    // The in-memory graph and the one read from charts.ply + layout.json agree.
    let mesh = common::mesh("eight.off");
    let topo = topchart::pipeline::topology(&mesh, &Default::default()).expect("topology");
    let layout = topchart::chart::build_layout(&mesh, &topo, &Default::default()).expect("layout");
    let g = LayoutGraph::from_layout(&layout, &topo.critical_points).expect("graph");
    let dir = common::tempdir("compare-files");
    topchart::pipeline::write_layout_outputs(
        &dir,
        &mesh,
        &topo,
        &layout,
        &topchart::pipeline::LayoutParameters::new("harmonic", "clamped", &Default::default(), 0.0),
        0.0,
    )
    .expect("write");
    let h = topchart::pipeline::read_layout_graph(&dir).expect("read back");
    let c = g.compare(&h);
    assert!(c.equivalent && !c.mirrored, "{:?}", c.differences);
    assert_eq!(c.a, c.b);
    // Genus 2 with one maximum and one minimum: 4 saddles, one octagon each.
    assert_eq!(
        (c.a.octagons, c.a.saddles, c.a.maxima, c.a.minima),
        (4, 4, 1, 1)
    );
}
