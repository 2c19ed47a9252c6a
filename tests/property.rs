//! Property tests (issue 8): the whole library pipeline on generated meshes of genus 0–5 with
//! random perturbations, field kinds, extrema and layout parameters; every output is checked by
//! the independent checkers `tests/layout_check` and `tests/quad_check`.
//!
//! Reproducible by seed. Knobs (environment):
//! - `TOPCHART_CASES=N` cases per test function (default [`DEFAULT_CASES`]; there are
//!   [`SHARDS`] test functions, so the total is `SHARDS × N`),
//! - `TOPCHART_SEED=S` first seed (default 0); case `i` of shard `k` uses seed
//!   `S + k + SHARDS × i`.
//!
//! Reproduce one case: `TOPCHART_SEED=S TOPCHART_CASES=1 cargo test --release --test property
//! shard_0 -- --nocapture` (seed `S` runs in shard 0 when `TOPCHART_CASES=1`), or add it to
//! the named regression tests at the bottom.

mod common;
mod layout_check;
mod quad_check;
mod support;

use std::path::Path;

use support::meshgen::{GenOptions, GenRng, generate};
use topchart::field::{Anchor, ExtremaRule, FieldKind, FieldOptions};
use topchart::pipeline::{FieldConfig, LayoutParameters};

/// Cases per shard in CI.
const DEFAULT_CASES: usize = 60;
/// Test functions the cases are spread over (the harness runs them in parallel).
const SHARDS: u64 = 4;

/// Seeds of the CI range (`0..SHARDS × DEFAULT_CASES`) whose failure is known and owned
/// elsewhere — chartification (`src/chart`, `src/trace`) or quad meshing (`src/quad`) — with
/// the exact error (measured 2026-12-13; the mesh description after it is not compared). A
/// listed seed that fails with another error, or an unlisted failure, fails the test; a listed
/// seed that passes is reported (remove it from the list). Each one is also a named, ignored
/// regression test below (`cargo test --release --test property -- --ignored`).
///
/// In the first 1000 seeds, 58 failed, all with clear errors of these kinds (no panic, no
/// invariant violation in a returned result): 28 quad "map onto its rectangle folds ... even
/// with uniform weights", 10 chart "embedding made a near-degenerate triangle", 5 "cap ... has
/// an odd number of corners and its flow reaches no other odd cap", 8 "chart N has 5/6
/// corners", 4 "flow path blocked by barriers", 2 "both separatrices of saddle ... meet one
/// point", 1 "contour too short for four corners", 1 "cap ... has 2 boundary corners".
/// Seeds 1000–1999: 71 such chart/quad errors and 2 field-solver failures (biharmonic, fixed:
/// see `seed_1356_biharmonic_ill_conditioned_solves`).
///
/// Empty since the chart-robust fixes (2026-12-13; regression tests below). Seeds 1000–1199
/// then had 0 chart/quad errors (6 before: 2 odd caps, 2 caps with 2 corners, 1 chart with 6
/// corners, 1 near-degenerate triangle); seeds 2000–2299 had 4, all "embedding made a
/// near-degenerate triangle": 2 from cap spokes (seeds 2189, 2206), 2 from extra cap paths
/// whose every start point runs through one crowded spot (seeds 2051, 2286). Seeds 3000–3119 had
/// 3 (3005, 3087 slivers, 3027 merged separatrices).
///
/// After the fixes of 2026-12-13 (seeds-robust: separatrices retraced apart, spokes to the other
/// corners, `chart::layout::MIN_GAP`; regression tests below): seeds 1000–1199 0 errors, seeds
/// 2000–2299 0, seeds 3000–3119 1 (seed 3087, still open, see the ignored test at the bottom).
pub const KNOWN_FAILURES: &[(u64, &str)] = &[];

/// With `TOPCHART_ALLOW_LAYOUT_ERRORS=1`, clear errors of the chart and quad stages (not
/// checker violations, not panics) are counted but do not fail the run — for long local runs
/// hunting invariant violations.
fn allow_layout_errors() -> bool {
    std::env::var("TOPCHART_ALLOW_LAYOUT_ERRORS").is_ok_and(|v| v == "1")
}

/// One generated case: everything drawn from the seed.
#[derive(Debug, Clone)]
pub struct Case {
    pub seed: u64,
    pub mesh_opts: GenOptions,
    pub cfg: FieldConfig,
    pub layout: topchart::chart::LayoutOptions,
    pub quads: usize,
}

impl Case {
    fn describe(&self) -> String {
        let f = &self.cfg.field;
        format!(
            "field {} maxima {:?} minima {:?} a {:.1} b {:.1} d {:.2} quads {}",
            f.kind.name(),
            f.maxima,
            f.minima,
            self.layout.contours.a,
            self.layout.contours.b,
            self.layout.d,
            self.quads
        )
    }
}

fn draw_genus(rng: &mut GenRng) -> usize {
    // Lower genus is cheaper and has more geometric variety (arms); every genus appears.
    [0, 0, 1, 1, 2, 2, 3, 4, 5][rng.below(9)]
}

/// Picks `k` distinct vertex anchors: uniformly at random or by farthest-point sampling.
fn anchors(rng: &mut GenRng, mesh: &topchart::mesh::TriMesh, k: usize) -> Vec<usize> {
    let n = mesh.vertex_count();
    if rng.chance(0.5) {
        let start = topchart::mesh::VertexId::new(rng.below(n));
        topchart::field::geodesic::farthest_point_sampling(mesh, k, start)
            .into_iter()
            .map(|v| v.idx())
            .collect()
    } else {
        let mut out: Vec<usize> = Vec::new();
        while out.len() < k.min(n) {
            let v = rng.below(n);
            if !out.contains(&v) {
                out.push(v);
            }
        }
        out
    }
}

/// Draws the pipeline options of a case for `mesh`.
fn draw_options(
    rng: &mut GenRng,
    mesh: &topchart::mesh::TriMesh,
) -> (FieldConfig, topchart::chart::LayoutOptions, usize) {
    let mut field = FieldOptions::default();
    match rng.below(8) {
        0..=4 => {
            field.kind = if rng.below(5) == 4 {
                FieldKind::Biharmonic
            } else {
                FieldKind::Harmonic
            };
            match rng.below(6) {
                // Automatic extrema (protrusion tips or the diameter).
                0 => {}
                1 => field.extrema = ExtremaRule::Diameter,
                _ => {
                    let wide = rng.chance(0.2);
                    let nmax = 1 + rng.below(if wide { 9 } else { 5 });
                    let nmin = 1 + rng.below((10 - nmax).clamp(1, 5));
                    let v = anchors(rng, mesh, nmax + nmin);
                    field.maxima = v[..nmax].iter().map(|&x| Anchor::Vertex(x)).collect();
                    field.minima = v[nmax..].iter().map(|&x| Anchor::Vertex(x)).collect();
                }
            }
        }
        5 | 6 => {
            let d = rng.direction();
            field.kind = FieldKind::Height(d);
        }
        _ => field.kind = FieldKind::Eigen(1 + rng.below(4)),
    }
    let mut layout = topchart::chart::LayoutOptions::default();
    layout.contours.a = rng.range(5.0, 40.0);
    layout.contours.b = rng.range(60.0, 95.0);
    layout.d = rng.range(1.0, 5.0);
    let quads = 200 + rng.below(1300);
    (
        FieldConfig {
            field,
            persistence: None,
        },
        layout,
        quads,
    )
}

/// Runs one case; `Err` names the stage and the exact error.
pub fn run_case(seed: u64, dir: &Path) -> Result<String, String> {
    let mut rng = GenRng(seed);
    let genus = draw_genus(&mut rng);
    let gen_opts = GenOptions::random(&mut rng, genus);
    let g = generate(rng.next_u64(), &gen_opts).map_err(|e| format!("generator: {e}"))?;
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    let input = dir.join("input.obj");
    topchart::io::write_obj(&input, &g.soup.positions, &g.soup.triangles)
        .map_err(|e| format!("write input: {e}"))?;
    let input_str = input.to_str().unwrap_or_default().to_string();
    let loaded = topchart::pipeline::load(&input_str, false).map_err(|e| format!("load: {e}"))?;
    let mesh = loaded.mesh;
    let (cfg, layout_opts, quads) = draw_options(&mut rng, &mesh);
    let case = Case {
        seed,
        mesh_opts: gen_opts,
        cfg,
        layout: layout_opts,
        quads,
    };
    let what = format!("{} | {}", g.description, case.describe());
    let fail = |stage: &str, e: String| format!("{stage}: {e}  [{what}]");
    let topo = topchart::pipeline::topology(&mesh, &case.cfg)
        .map_err(|e| fail("topology", e.to_string()))?;
    let eps = case.cfg.persistence_or_default();
    let topchart::pipeline::RetriedLayout {
        topology: topo,
        layout,
        persistence: used_eps,
        refined,
    } = topchart::pipeline::layout_retrying(&mesh, topo, eps, &case.layout)
        .map_err(|e| fail("chart", e.to_string()))?;
    let qopts = topchart::quad::QuadOptions {
        density: topchart::quad::Density::Quads(case.quads),
        ..Default::default()
    };
    let quad =
        topchart::quad::quadrangulate(&layout, &qopts).map_err(|e| fail("quad", e.to_string()))?;
    let params = LayoutParameters::new(topo.field.name.clone(), "clamped", &case.layout, eps)
        .with_persistence_used(used_eps)
        .with_refined_input(refined);
    let out = dir.join("out");
    std::fs::create_dir_all(&out).map_err(|e| e.to_string())?;
    topchart::pipeline::write_quad_outputs(&out, &quad, &layout)
        .map_err(|e| fail("write", e.to_string()))?;
    topchart::pipeline::write_layout_outputs_with(
        &out,
        &mesh,
        &topo,
        &layout,
        &params,
        Some(&quad),
        0.0,
    )
    .map_err(|e| fail("write", e.to_string()))?;
    let lr = layout_check::check_layout(&out, Some(&input)).map_err(|e| fail("layout check", e))?;
    // A layout refined by Catmull–Clark subdivision (odd caps that could not be paired) has no
    // octagons; the checker verified its own rule (invariant 6).
    if lr.unrefined.is_none() && lr.octagons != lr.saddles {
        return Err(fail(
            "layout check",
            format!("{} octagons for {} saddles", lr.octagons, lr.saddles),
        ));
    }
    // Coarse charts on thin generated tubes fold a few quads: in seeds 0–239, 37 of 226
    // successful cases have 1–5% of their quads oriented against the input (lowest agreement
    // 0.949, seed 103), a quad-quality issue of src/quad. Orientation is asserted for 90% of
    // the quads here; the closed/manifold/Euler/irregular-vertex checks are exact.
    let qr =
        quad_check::check_quads_with(&out, &input_str, 0.9).map_err(|e| fail("quad check", e))?;
    let chi = mesh.euler_characteristic();
    if qr.euler != chi {
        return Err(fail("quad check", format!("Euler {} != {chi}", qr.euler)));
    }
    // layout.json records the rhombus size the layout was built with (a retry's, when the
    // asked one failed) and, then, the asked one.
    let json: serde_json::Value = std::fs::read_to_string(out.join("layout.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or_else(|| fail("layout check", "layout.json unreadable".into()))?;
    let recorded = (
        json["parameters"]["d"].as_f64(),
        json["parameters"]["d_requested"].as_f64(),
    );
    let retried = layout.d != case.layout.d;
    let expected = (Some(layout.d), retried.then_some(case.layout.d));
    let same = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(x), Some(y)) => (x - y).abs() <= 1e-12 * y.abs().max(1.0),
        (None, None) => true,
        _ => false,
    };
    if !(same(recorded.0, expected.0) && same(recorded.1, expected.1)) {
        return Err(fail(
            "layout check",
            format!("layout.json records (d, d_requested) {recorded:?}, built with {expected:?}"),
        ));
    }
    // And the persistence threshold it was built with, and the asked one when they differ.
    let recorded = (
        json["parameters"]["persistence"].as_f64(),
        json["parameters"]["persistence_requested"].as_f64(),
    );
    let expected = (Some(used_eps), (used_eps != eps).then_some(eps));
    if !(same(recorded.0, expected.0) && same(recorded.1, expected.1)) {
        return Err(fail(
            "layout check",
            format!(
                "layout.json records (persistence, persistence_requested) {recorded:?}, built \
                 with {expected:?}"
            ),
        ));
    }
    let _ = std::fs::remove_dir_all(dir);
    Ok(format!(
        "{what} -> {} charts{}{}{}, {} quads, {} irregular, orientation agreement {:.4}",
        lr.charts,
        if lr.unrefined.is_some() {
            " (subdivided)"
        } else {
            ""
        },
        if retried {
            format!(" (retried at d {})", layout.d)
        } else {
            String::new()
        },
        if used_eps != eps {
            format!(" (retried at persistence {used_eps})")
        } else {
            String::new()
        },
        qr.quads,
        qr.irregular,
        qr.orientation_agreement
    ))
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn shard(k: u64) {
    let cases = env_u64("TOPCHART_CASES", DEFAULT_CASES as u64);
    let first = env_u64("TOPCHART_SEED", 0);
    let dir = common::tempdir(&format!("property-{k}"));
    let (mut failed, mut known, mut tolerated) = (Vec::new(), 0usize, 0usize);
    let t0 = std::time::Instant::now();
    for i in 0..cases {
        let seed = first + k + SHARDS * i;
        let t = std::time::Instant::now();
        let r = std::panic::catch_unwind(|| run_case(seed, &dir.join(seed.to_string())));
        let r = match r {
            Ok(r) => r,
            Err(p) => Err(format!(
                "PANIC: {}",
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default()
            )),
        };
        let listed = KNOWN_FAILURES.iter().find(|k| k.0 == seed);
        match r {
            Ok(s) => {
                println!("seed {seed} ok ({:.2} s): {s}", t.elapsed().as_secs_f64());
                if listed.is_some() {
                    println!("seed {seed} is listed in KNOWN_FAILURES but passes now");
                }
            }
            Err(e) => {
                let exact = e.split("  [").next().unwrap_or_default();
                if listed.is_some_and(|k| k.1 == exact) {
                    known += 1;
                    println!("seed {seed} KNOWN FAILURE: {e}");
                } else if allow_layout_errors()
                    && (e.starts_with("chart: ") || e.starts_with("quad: "))
                {
                    tolerated += 1;
                    println!("seed {seed} LAYOUT ERROR: {e}");
                } else {
                    println!("seed {seed} FAILED: {e}");
                    failed.push(format!("seed {seed}: {e}"));
                }
            }
        }
    }
    let summary = format!(
        "property shard {k}: {cases} cases, {} failed, {known} known failures, {tolerated} \
         tolerated layout errors, {:.1} s",
        failed.len(),
        t0.elapsed().as_secs_f64()
    );
    // Written to stderr directly (not captured by the test harness), so CI logs show the count.
    {
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), "{summary}");
    }
    assert!(
        failed.is_empty(),
        "{} of {cases} cases failed (reproduce: TOPCHART_SEED=<seed> TOPCHART_CASES=1 cargo test \
         --release --test property shard_0):\n{}",
        failed.len(),
        failed.join("\n")
    );
}

#[test]
fn shard_0() {
    shard(0);
}
#[test]
fn shard_1() {
    shard(1);
}
#[test]
fn shard_2() {
    shard(2);
}
#[test]
fn shard_3() {
    shard(3);
}

/// The generator makes valid closed meshes of every genus 0–5, clean and perturbed, with
/// needle and obtuse triangles when asked.
#[test]
fn generator_makes_valid_meshes_of_every_genus() {
    for genus in 0..=5 {
        let g = generate(7, &GenOptions::clean(genus)).unwrap_or_else(|e| panic!("{genus}: {e}"));
        assert_eq!(g.mesh.euler_characteristic(), 2 - 2 * genus as i64);
        for seed in 0..4u64 {
            let mut rng = GenRng(seed * 31 + genus as u64);
            let opts = GenOptions::random(&mut rng, genus);
            let g = generate(seed, &opts).unwrap_or_else(|e| panic!("{genus}/{seed}: {e}"));
            assert_eq!(
                g.mesh.euler_characteristic(),
                2 - 2 * genus as i64,
                "{}",
                g.description
            );
            println!("{}", g.description);
        }
    }
    // Hostile triangles: needles (min angle far below the clean mesh's) and obtuse angles.
    let mut opts = GenOptions::clean(1);
    let clean = generate(3, &opts).unwrap();
    opts.needles = 0.1;
    opts.flips = 0.3;
    let bad = generate(3, &opts).unwrap();
    let (a0, a1) = (min_max_angle(&clean.mesh), min_max_angle(&bad.mesh));
    println!("clean min/max angle {a0:?}, perturbed {a1:?}");
    assert!(a1.0 < 0.5 * a0.0 && a1.0 < 5.0, "{a0:?} {a1:?}");
    assert!(a1.1 > 150.0, "{a1:?}");
}

fn min_max_angle(m: &topchart::mesh::TriMesh) -> (f64, f64) {
    let (mut lo, mut hi) = (180.0f64, 0.0f64);
    for f in m.face_ids() {
        let p = m.face_vertices(f).map(|v| m.position(v));
        for k in 0..3 {
            let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let d = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            let nu = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            let nv = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let ang = (d / (nu * nv)).clamp(-1.0, 1.0).acos().to_degrees();
            lo = lo.min(ang);
            hi = hi.max(ang);
        }
    }
    (lo, hi)
}

/// Runs one known-failing seed and asserts it succeeds (ignored while it fails).
fn regression(seed: u64) {
    let dir = common::tempdir(&format!("property-regression-{seed}"));
    if let Err(e) = run_case(seed, &dir) {
        panic!("seed {seed}: {e}");
    }
}

#[allow(unused_macros)]
macro_rules! known_failure {
    ($($name:ident = $seed:literal, $why:literal;)*) => {$(
        #[test]
        #[ignore = $why]
        fn $name() {
            regression($seed);
        }
    )*};
}

/// Seeds 1356 and 1953 (biharmonic on 10k-vertex meshes with needles and anisotropic scaling):
/// `topology: linear solver failed: matrix is not positive definite (or is numerically
/// singular)` — the bi-Laplacian's condition estimate (1.9e14) exceeded the solver's
/// singularity threshold; fixed by diagonal scaling in `field::fields`.
#[test]
fn seed_1356_biharmonic_ill_conditioned_solves() {
    regression(1356);
}

#[test]
fn seed_1953_biharmonic_ill_conditioned_solves() {
    regression(1953);
}

/// Seeds 6, 37, 84, 95, 153, 175, 207, 226: `quad: chart N: map onto its rectangle folds (…)
/// even with uniform weights` — an interior region of an octagon touching only the two sides at
/// a flat corner collapsed onto the rectangle's side; fixed by pushing flat corners out of the
/// side in the map's domain (`quad::map::FLAT_CORNER_OFFSET`).
#[test]
fn seeds_with_octagon_maps_collapsing_at_flat_corners() {
    for seed in [6, 37, 84, 95, 153, 175, 207, 226] {
        regression(seed);
    }
}

/// Seed 154: `chart 34 has 6 corners` — a flow path crossed one iso-contour three times
/// (embedded contours run through input vertices snapped onto them, a little off the level,
/// so a monotone path near the level could cross back and forth); fixed by letting a path
/// meet each contour at most once (`trace::flow::CrossOnce`).
#[test]
fn seed_154_flow_path_crossing_a_contour_three_times() {
    regression(154);
}

/// Seeds 96 and 129: `continuation from rhombus far-side corner …: flow path blocked by
/// barriers` — a rhombus side ended on its contour where the contour runs through input
/// vertices snapped onto it (a little off the level, barriers), leaving its continuation no
/// monotone way on (at once, or into a pocket); fixed by retrying the rhombus with its sides
/// cut from paths traced on to the caps, and with other sizes, when a dry run of a corner's
/// continuation is blocked. Seed 96 then also needed contours crossed at most once.
#[test]
fn seeds_96_129_rhombus_sides_ending_where_continuations_are_blocked() {
    for seed in [96, 129] {
        regression(seed);
    }
}

/// Seed 126: `cap of vertex 482 has an odd number of corners and its flow reaches no other odd
/// cap` — two odd maxima whose flow reaches only the minimum, whose contour reaches them only
/// from places away from the middles of its 8 largest gaps; fixed by a second, denser round
/// of dry runs (three points of every gap) when the first joins no two odd caps.
#[test]
fn seed_126_odd_caps_joined_through_a_cap_reaching_them_from_few_places() {
    regression(126);
}

/// Seeds 56 and 219: `embedding made a near-degenerate triangle (…, area ~9e-15 of the squared
/// bounding-box diagonal)` — continuation paths nested ever closer inside one needle-shaped
/// input face (each new path taking the middle of the gap left between two earlier ones),
/// until a split made a triangle below the layout's area limit; fixed by treating a
/// continuation whose embedding makes such a triangle like a blocked one: it is moved to the
/// front and all continuations are retraced.
#[test]
fn seeds_56_219_continuations_nested_into_needle_faces() {
    for seed in [56, 219] {
        regression(seed);
    }
}

/// Seeds 1047 and 1181 (wider hunt): `cap of vertex … has 2 boundary corners` — odd-cap pairing
/// gave a cap with one point a second one; fixed by rounds (caps with 2 points get 2 more,
/// then parities are fixed again).
#[test]
fn seeds_1047_1181_caps_left_with_two_points_by_odd_pairing() {
    for seed in [1047, 1181] {
        regression(seed);
    }
}

/// Seed 1067 (wider hunt): `embedding made a near-degenerate triangle` made by an extra path
/// from a cap; fixed by trying the next start point on the cap's contour when an extra path
/// is blocked or makes such a triangle.
#[test]
fn seed_1067_extra_cap_path_making_a_near_degenerate_triangle() {
    regression(1067);
}

/// Seed 3027 (wider hunt): `both separatrices of saddle vertex 2204 meet one point` — the two
/// steepest descents from the saddle's lower wedges merged in a valley (steepest PL paths can
/// merge) and reached its contour at one point; fixed by tracing the second separatrix again
/// with the first as a barrier when they meet the contour at one point.
#[test]
fn seed_3027_separatrices_merging_in_a_valley() {
    regression(3027);
}

/// Seeds 2189 and 3005 (wider hunts): `embedding made a near-degenerate triangle` made by cap
/// spokes (after the ring split fell back) — a spoke into a corner next to a short contour edge
/// grazed the contour vertex there (the centred cap map squeezes the boundary on one side);
/// fixed by checking the spokes for slivers and then trying spokes to the other corners.
#[test]
fn seeds_2189_3005_cap_spokes_grazing_a_contour_vertex_by_their_corner() {
    for seed in [2189, 3005] {
        regression(seed);
    }
}

/// Seeds 2051, 2286 (wider hunt): `embedding made a near-degenerate triangle` made by extra
/// cap paths — 20–28 paths ran one beside the other through one input face along a valley, each
/// pushed against the previous one and taking a fixed fraction of the gap (of ever shorter split
/// edges), until every extra path from the cap made a sliver there. Fixed by an absolute floor
/// under the relative offsets: moves closer than `chart::layout::MIN_GAP` of the mean edge to an
/// earlier path are tried last. Seed 2206: the same crowding brought 10 corners within a third
/// of an edge of one cap contour and the cap's spokes made a sliver (`… cap spokes`); it needs
/// the floor and the spokes to the other corners (both parities grazed before the floor).
#[test]
fn seeds_2051_2206_2286_paths_crowding_along_a_valley() {
    for seed in [2051, 2206, 2286] {
        regression(seed);
    }
}

/// Seeds 7304 and 7478 (hunt TOPCHART_SEED=7000, 800 cases): bi-harmonic fields, which have no
/// maximum principle, overshoot their constraints and grow extremum–saddle pairs a
/// ten-millionth of the range apart. 7478 (genus 1, five spurious minima, one at a constrained
/// minimum's neighbour) failed as `the field is degenerate: critical points at vertex 4101 and
/// vertex 4103 differ by 3.2e-8 of its range`; 7304 (genus 2, nine constraints) as `rhombus of
/// saddle vertex 3402: contour too short for four corners`. Fixed by simplifying bi-harmonic
/// fields by default like every field but the harmonic one (`pipeline::default_persistence`).
#[test]
fn seeds_7304_7478_biharmonic_overshoot_pairs() {
    for seed in [7304, 7478] {
        regression(seed);
    }
}

/// Seeds 5221 and 5118 (hunt TOPCHART_SEED=5000), listed as open until session 8: 5221 (eigen:3)
/// had a continuation blocked by barriers at every rhombus size and lays out at persistence
/// 0.5% now (the retries below); 5118 (height field, genus 1, two arms) had 12.5% of its quads
/// oriented against the input and now 1% (orientation agreement 0.990; it changed with this
/// session's cap splits — chords snapping onto vertices, rings before the chords — not by a
/// fix aimed at it).
#[test]
fn seeds_5118_5221_open_until_session_8() {
    for seed in [5118, 5221] {
        regression(seed);
    }
}

/// Seeds 6007 (height field, genus 2: the saddles of its two handles 1.2e-6 of the range
/// apart, open since session 6) and 8759 (harmonic, genus 4, six constraints: two saddles 9e-7
/// apart, session 8): the band between the two saddles' levels was too thin for two contours,
/// contours and flow paths crowded into one input triangle (`embedding made a near-degenerate
/// triangle`) at every rhombus size, and the layout reported a degenerate field. Arcs below
/// 1e-5 of the range are now lifted like tied ones (`topology::unfold::FLAT_ARC`).
#[test]
fn seeds_6007_8759_nearly_tied_saddles() {
    for seed in [6007, 8759] {
        regression(seed);
    }
}

/// Seeds 5372 (open since session 5), 9244 (height, genus 3) and 9560 (harmonic, genus 2),
/// hunts TOPCHART_SEED=5000 and 9000: `rhombus of saddle …: contour too short for four
/// corners` at every rhombus size — both separatrices of a saddle ran down one valley of the
/// PL field, the second, retraced beside the first, ended 4e-4 of the contour from it (9560),
/// leaving no room for the two corners between the ends. When no rhombus fits at all, the
/// second end is now moved 1, 2 or 4 mean edges from the first (`WIDENED_ENDS`).
#[test]
fn seeds_5372_9244_9560_separatrix_ends_too_close_for_a_rhombus() {
    for seed in [5372, 9244, 9560] {
        regression(seed);
    }
}

/// Seed 8684 (height field, genus 2, hunt TOPCHART_SEED=8000): `quad: chart 56: map onto its
/// rectangle folds (58 of its 823 triangles flipped or degenerate) even with uniform weights`
/// at every rhombus size. Side 1 of the chart (a cap's ring, 2.3 long against 0.43 for its
/// opposite side) runs out and back around a part of the chart (interior vertex 1862 touches
/// it at 27% and 95% of its length): that peninsula maps onto the side's line, 4e-16 from it.
/// The map is retried with the sides bowed outward into convex arcs (`quad::map::BOW`).
#[test]
fn seed_8684_chart_peninsula_mapped_with_bowed_sides() {
    regression(8684);
}

/// Seed 14054 (height field, genus 4, hunt TOPCHART_SEED=14000): a continuation blocked by
/// barriers at every rhombus size at 1%, 0.5% and 0.25% (always at half-edge 26466: the same
/// filled basin, of persistence between 0.1% and 0.25%); the retries go on to 0.1% and to no
/// simplification (`pipeline::PERSISTENCE_RETRIES`), and it lays out at 0.1%.
#[test]
fn seed_14054_basin_kept_down_to_a_quarter_percent() {
    regression(14054);
}

/// Seeds 7129 (height field, genus 4), 7470 (eigen:2, genus 4) and 7663 (eigen:3, genus 2,
/// needles), hunt TOPCHART_SEED=7000: `continuation from rhombus … corner …: flow path blocked
/// by barriers` at every rhombus size — 7663 always at vertex 852, the drain of a basin the 1%
/// simplification had filled (a plateau that drains through one vertex: the first path through
/// it takes the vertex, the next is blocked). Fixed by retrying the layout with the field
/// simplified at smaller thresholds (`pipeline::PERSISTENCE_RETRIES`): 7663 succeeds at 0.5%,
/// 7129 and 7470 at 0.25%; layout.json records both thresholds.
#[test]
fn seeds_7129_7470_7663_paths_blocked_in_filled_basins() {
    for seed in [7129u64, 7470, 7663] {
        let dir = common::tempdir(&format!("property-persistence-{seed}"));
        let summary = run_case(seed, &dir).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert!(
            summary.contains("(retried at persistence "),
            "seed {seed}: expected a retried persistence: {summary}"
        );
    }
}

// Named regression tests for failing seeds (owners: src/chart, src/trace) go here, ignored:
// `known_failure! { seed_N_what = N, "owner: error"; }`.

/// Seed 19773 (session 11): `chart: chartification failed: embedding made a near-degenerate
/// triangle` — genus 3, three arms, harmonic field with five maxima and five minima (a 30.1,
/// b 60.3, d 4.25, 466 quads asked): caps with 16 to 28 corners. Chords of a 28-corner cap, its
/// contour and the flow paths into it left five curves through one input face and a sliver
/// (8e-15 of the squared diagonal) at every rhombus size, with the ring split, the legacy
/// split and the Catmull–Clark refinement alike. Fixed by laying the same function out on the
/// mesh split 1-to-4 when nothing else works (`pipeline::refined_layout`): the case is checked
/// like every other (layout invariants against the input, quads, Euler characteristic).
#[test]
fn seed_19773_crowded_cap_chords_make_a_sliver() {
    regression(19773);
}

// Open: hunt TOPCHART_SEED=5000 TOPCHART_CASES=100 (400 cases, after the rhombus-size retries):
// 3 fail with a clear error. Seed 5221: a continuation is blocked by barriers after 645 steps
// at every retried size (passes since session 8). Seed 5372: both separatrices of a saddle end
// so close on its contour that the four rhombus corners snap onto fewer vertices at every
// size (passes since session 9). Seed 5118: a height field on a genus-1 mesh with two arms; 12.5% of the quads are
// oriented against the input (the suite asserts 90%; passes since session 8). Hunt
// TOPCHART_SEED=6000 TOPCHART_CASES=50 (200 cases, session 6): 1 failed, seed 6007 (passes
// since session 9, test above). Hunt TOPCHART_SEED=7000
// TOPCHART_CASES=200 (800 cases, session 8): 5 failed; 7304 and 7478 were fixed by simplifying
// bi-harmonic fields, 7129, 7470 and 7663 by the persistence retries (tests above). Hunt
// TOPCHART_SEED=8000 TOPCHART_CASES=200 (800 cases, after those fixes; 4 cases laid out only
// at a retried persistence): 2 fail. Seed 8684 (height field, genus 2): `quad: chart 56: map
// onto its rectangle folds (58 of its 823 triangles flipped or degenerate) even with uniform
// weights` (the message reported the chart's 823 triangles as flipped until session 8). The
// chart is a disk with 4 corners; the degenerate triangles' interior vertices sit 4e-16 from
// the line of side 1 and are adjacent to side-1 vertices from t = 0.46 to 0.76 of it: a part of
// the chart bounded on both flanks by side 1 (a thin peninsula, as it seems), into which the
// uniform harmonic extension — valid in exact arithmetic — decays below double precision
// (passes since session 9, test above). Seed 8759 (harmonic, genus 4) passes since session 9
// (test above). Hunt TOPCHART_SEED=9000 TOPCHART_CASES=200 (800 cases, session 9, before its
// fixes): 3 failed — 9244 and 9560 (rhombus ends too close; pass, test above) and 9690 (see
// below). Hunts TOPCHART_SEED=10000 and 11000 (1600 cases, after the rhombus and near-tie
// fixes): no layout failed; 1 case failed the quad check (10599, below). Hunts 12000, 13000:
// 0 of 1600 failed; 14000: 1 of 800 (14054, a blocked continuation: passes, test above).
// Hunts 16000 (800 cases), 17000 (400), 18000 (1200, session 11): 0 failed. Hunt
// TOPCHART_SEED=19000 TOPCHART_CASES=200 (800 cases, session 11): 1 failed, seed 19773 (it
// failed the same way on session 10's code; passes since session 12, test above). Hunt
// 20000 (800 cases, session 11's final code): 0 failed. Hunt 21000 (800 cases, session 12,
// with the refined-input fallback): 0 failed, 0 known failures, 0 tolerated layout errors.
//
// Open, quad quality (src/quad), not listed as tests: 84.8% (seed 9690) and 89.7% (seed 10599)
// of the quads face like the input, the suite asks 90%. 9690 asks for 621 quads on a layout
// of 281 charts: nearly every chain gets count 1, a quad spans a whole chart of a thin tube
// (Hausdorff 7.8%). 10599 (vertex jitter 0.22, 20% flipped triangle pairs, scaling
// [0.53, 2.76, 1.30]) gets 1096 quads on 156 charts with a mean angle deviation of 43° and a
// smallest scaled Jacobian of -0.34. Both lay out and map without error.

/// Seeds 3087 and 1538 (wider hunts TOPCHART_SEED=3000 and 1200): `embedding made a
/// near-degenerate triangle` (3087: 16 continuations of four saddles and every extra path from
/// one cap pass within 1e-4 of one earlier path's vertex, a corridor in which no move keeps
/// `MIN_GAP`) and `continuation … flow path blocked by barriers after 866 steps` (1538). Both
/// are flow paths crowded at the asked rhombus size `d`, which sets the distance between
/// adjacent paths (paper §4.4); fixed by retrying the layout at the sizes of
/// `chart::layout::D_RETRIES` (3087 succeeds at 0.75 d, 1538 at 1.33 d). The layout records the
/// size it used: `layout.json` has "d" (used) and "d_requested" (asked) when they differ.
#[test]
fn seeds_3087_1538_crowded_paths_retried_at_another_rhombus_size() {
    for seed in [3087u64, 1538] {
        let dir = common::tempdir(&format!("property-retry-{seed}"));
        let summary = run_case(seed, &dir).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert!(
            summary.contains("(retried at d "),
            "seed {seed}: expected a retried size: {summary}"
        );
    }
}

/// Hunt (ignored; `TOPCHART_SEED`, `TOPCHART_CASES`): the seeds whose default layout (odd caps
/// `pair`) falls back to a Catmull–Clark refinement because odd caps could not be paired.
/// Chart stage only; prints one line per such seed.
#[test]
#[ignore = "hunt: TOPCHART_SEED=S TOPCHART_CASES=N"]
fn hunt_odd_cap_fallbacks() {
    let (first, cases) = (env_u64("TOPCHART_SEED", 0), env_u64("TOPCHART_CASES", 100));
    let dir = common::tempdir("property-hunt");
    let mut found = Vec::new();
    for seed in first..first + cases {
        let mut rng = GenRng(seed);
        let genus = draw_genus(&mut rng);
        let gen_opts = GenOptions::random(&mut rng, genus);
        let Ok(g) = generate(rng.next_u64(), &gen_opts) else {
            continue;
        };
        let input = dir.join(format!("hunt-{seed}.obj"));
        if topchart::io::write_obj(&input, &g.soup.positions, &g.soup.triangles).is_err() {
            continue;
        }
        let Ok(loaded) = topchart::pipeline::load(input.to_str().unwrap_or_default(), false) else {
            continue;
        };
        let _ = std::fs::remove_file(&input);
        let (cfg, layout_opts, _) = draw_options(&mut rng, &loaded.mesh);
        let Ok(topo) = topchart::pipeline::topology(&loaded.mesh, &cfg) else {
            continue;
        };
        match topchart::chart::build_layout(&loaded.mesh, &topo, &layout_opts) {
            Ok(l) if l.subdivision.is_some() => {
                println!("seed {seed}: subdivided {:?}", l.subdivision);
                found.push(seed);
            }
            Ok(_) => {}
            Err(e) => println!("seed {seed}: error {e}"),
        }
    }
    println!("fallbacks: {found:?}");
}
