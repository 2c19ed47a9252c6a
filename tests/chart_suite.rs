//! Chartification on the shared meshes.

mod common;

use common::*;
use topchart::chart::curves::{CurveKind, Curves};
use topchart::chart::regions::Regions;
use topchart::mesh::TriMesh;
use topchart::pipeline::{FieldConfig, topology};
use topchart::trace::contour::{ContourOptions, contour_specs, embed_contours};

fn min_area_ratio(m: &TriMesh) -> f64 {
    let mean = m.area() / m.face_count() as f64;
    m.face_ids()
        .map(|f| m.face_area(f))
        .fold(f64::INFINITY, f64::min)
        / mean
}

#[test]
fn contours_cut_the_surface_into_reeb_regions() {
    for g in GOOD {
        let mut m = mesh(g.file);
        let t = topology(&m, &FieldConfig::default()).unwrap();
        let opts = ContourOptions::default();
        let specs = contour_specs(&m, &t.function, &t.reeb, &opts).unwrap();
        let before = min_area_ratio(&m);
        m.set_attribute("f", t.function.values.clone()).unwrap();
        let contours = embed_contours(&mut m, "f", &specs, &opts)
            .unwrap_or_else(|e| panic!("{}: {e}", g.file));
        m.validate().unwrap();
        let after = min_area_ratio(&m);
        assert!(after > 0.0, "{}: zero-area triangle", g.file);
        let mut curves = Curves::new(&m);
        for (i, c) in contours.iter().enumerate() {
            assert!(c.vertices.len() >= 3, "{}: contour {i} too short", g.file);
            curves.add(c.vertices.clone(), true, CurveKind::Contour(i as u32));
        }
        let regions = Regions::compute(&m, &curves);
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
#[ignore = "chartification in progress (issue 4): run with --ignored"]
fn layouts_on_good_meshes_probe() {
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
