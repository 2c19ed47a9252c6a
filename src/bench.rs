//! Benchmarks (`topchart bench`): per-stage wall times of the whole pipeline, compared with
//! the paper's Table 1 and with the cost floor of any harmonic-field method — one sparse
//! Cholesky factorization and solve of the mesh's Laplacian.
//!
//! Times are medians over several runs after one warm-up run. Peak memory is the process's
//! peak resident set (Linux `VmHWM`, reset before each mesh where the kernel allows it).

use std::time::Instant;

use serde::Serialize;

use crate::field::laplacian::{LaplacianKind, laplacian};
use crate::field::solver::DirichletSolver;
use crate::mesh::TriMesh;
use crate::pipeline::{self, Error, FieldConfig};
use crate::quad::{QuadOptions, quadrangulate};

/// The paper's Table 1 `t_tot` (field through T-junction removal, quad meshing excluded) in
/// seconds, with the model's vertex count there, for the models we also have.
pub const PAPER_TABLE_1: &[(&str, usize, f64)] = &[
    ("cactus", 5_000, 0.29),
    ("rocker-arm", 10_000, 0.52),
    ("kitten", 19_000, 0.89),
    ("horse", 46_000, 2.22),
    ("sphere", 8_000, 0.5),
    ("twirl", 5_000, 0.31),
    ("hand", 180_000, 5.97),
];

/// Median per-stage times of one mesh.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    /// The mesh.
    pub mesh: String,
    /// Its vertices.
    pub vertices: usize,
    /// Quads made.
    pub quads: usize,
    /// Field (including tip detection and simplification), seconds.
    pub field: f64,
    /// Critical points and Reeb graph.
    pub reeb: f64,
    /// Coarse charts and rhombi.
    pub chart: f64,
    /// T-junction removal and cap splits.
    pub t_removal: f64,
    /// Quad meshing.
    pub quad: f64,
    /// Writing quads.obj, quads.ply, charts.ply and layout.json.
    pub io: f64,
    /// Field through T-junction removal (the paper's `t_tot`).
    pub layout_total: f64,
    /// Everything, including quad meshing and I/O.
    pub total: f64,
    /// One factorization + solve of the Laplacian (both extrema constrained).
    pub floor: f64,
    /// The paper's `t_tot` for this model, when it has one at a comparable size.
    pub paper: Option<f64>,
    /// Peak resident memory in bytes (whole process), when known.
    pub peak_bytes: Option<u64>,
}

impl BenchRow {
    /// The paper's time over ours (field through T-junction removal).
    pub fn speedup(&self) -> Option<f64> {
        self.paper.map(|p| p / self.layout_total)
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Peak resident set size of this process (Linux), in bytes.
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resets the peak resident set (Linux ≥ 4.0); silently does nothing elsewhere.
pub fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// The paper's time for a model of that name, if the sizes are within a factor 2.
pub fn paper_time(name: &str, vertices: usize) -> Option<f64> {
    let stem = name.rsplit('/').next().unwrap_or(name).to_lowercase();
    PAPER_TABLE_1
        .iter()
        .find(|(m, n, _)| stem.starts_with(m) && vertices * 2 >= *n && vertices <= 2 * *n)
        .map(|x| x.2)
}

/// Times one factorization + solve of `mesh`'s Laplacian with two constrained vertices.
pub fn floor_seconds(mesh: &TriMesh) -> Result<f64, Error> {
    let t0 = Instant::now();
    let l = laplacian(mesh, LaplacianKind::Clamped)
        .map_err(|e| Error::Field(crate::field::FieldError::Solver(e)))?;
    let n = mesh.vertex_count();
    // The same solver (and fill-reducing ordering) as the harmonic field's.
    let solver =
        DirichletSolver::with_positions(&l, &[0, n.saturating_sub(1)], Some(mesh.positions()))
            .map_err(|e| Error::Field(crate::field::FieldError::Solver(e)))?;
    let _ = solver
        .solve(&[0.0, 1.0], None)
        .map_err(|e| Error::Field(crate::field::FieldError::Solver(e)))?;
    Ok(t0.elapsed().as_secs_f64())
}

/// Runs the whole pipeline on `mesh` (named `name`) `runs` times after a warm-up and returns
/// the medians. Outputs go to a temporary directory that is removed.
pub fn bench_mesh(mesh: &TriMesh, name: &str, runs: usize) -> Result<BenchRow, Error> {
    reset_peak_rss();
    let runs = runs.max(1);
    let mut t: Vec<Vec<f64>> = vec![Vec::new(); 9];
    let mut quads = 0;
    let dir = std::env::temp_dir().join(format!("topchart-bench-{}", std::process::id()));
    for run in 0..=runs {
        let t0 = Instant::now();
        let topo = pipeline::topology(mesh, &FieldConfig::default())?;
        let layout = crate::chart::build_layout(mesh, &topo, &Default::default())?;
        let t_layout = t0.elapsed().as_secs_f64();
        let q = quadrangulate(&layout, &QuadOptions::default())?;
        let t_io = Instant::now();
        pipeline::prepare_output_dir(
            &dir,
            &["charts.ply", "layout.json", "quads.obj", "quads.ply"],
            true,
        )?;
        let params = pipeline::LayoutParameters::new(
            topo.field.name.clone(),
            "clamped",
            &Default::default(),
            0.0,
        );
        pipeline::write_remesh_outputs(&dir, mesh, &topo, &layout, &params, &q, 0.0)?;
        let io = t_io.elapsed().as_secs_f64();
        let total = t0.elapsed().as_secs_f64();
        quads = q.mesh.quads.len();
        if run == 0 {
            continue; // warm-up
        }
        for (k, x) in [
            topo.field_seconds,
            topo.reeb_seconds,
            layout.chart_seconds,
            layout.t_removal_seconds,
            q.seconds,
            io,
            t_layout,
            total,
        ]
        .into_iter()
        .enumerate()
        {
            t[k].push(x);
        }
        t[8].push(floor_seconds(mesh)?);
    }
    let _ = std::fs::remove_dir_all(&dir);
    let m: Vec<f64> = t.into_iter().map(median).collect();
    Ok(BenchRow {
        mesh: name.to_string(),
        vertices: mesh.vertex_count(),
        quads,
        field: m[0],
        reeb: m[1],
        chart: m[2],
        t_removal: m[3],
        quad: m[4],
        io: m[5],
        layout_total: m[6],
        total: m[7],
        floor: m[8],
        paper: paper_time(name, mesh.vertex_count()),
        peak_bytes: peak_rss(),
    })
}

/// The table `topchart bench` prints (Markdown).
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = String::from(
        "| mesh | V | quads | field | Reeb | charts | T-junctions | quads | I/O | t_tot | total | floor | total/floor | paper t_tot | paper/ours | peak MB |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} | {} | {} | {} |\n",
            r.mesh,
            r.vertices,
            r.quads,
            r.field,
            r.reeb,
            r.chart,
            r.t_removal,
            r.quad,
            r.io,
            r.layout_total,
            r.total,
            r.floor,
            r.total / r.floor.max(1e-9),
            r.paper.map_or("-".into(), |p| format!("{p:.2}")),
            r.speedup().map_or("-".into(), |x| format!("{x:.1}×")),
            r.peak_bytes.map_or("-".into(), |b| format!("{:.0}", b as f64 / 1e6)),
        ));
    }
    s
}

/// A stage whose time per vertex grows more than this many times from the first row of a
/// scaling series to its last is flagged by [`scaling_table`].
pub const SCALING_FLAG: f64 = 2.0;

/// Time per vertex (µs) of every stage and peak memory per vertex (bytes) of a scaling series
/// (`rows`: one mesh at growing sizes, smallest first), then every figure's growth from the
/// first row to the last, flagged where it exceeds [`SCALING_FLAG`] (Markdown). Empty for
/// fewer than two rows.
pub fn scaling_table(rows: &[BenchRow]) -> String {
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
        return String::new();
    };
    if rows.len() < 2 {
        return String::new();
    }
    let per_vertex = |r: &BenchRow| -> [Option<f64>; 8] {
        let v = r.vertices.max(1) as f64;
        let us = |t: f64| Some(t * 1e6 / v);
        [
            us(r.field),
            us(r.reeb),
            us(r.chart),
            us(r.t_removal),
            us(r.quad),
            us(r.io),
            us(r.total),
            r.peak_bytes.map(|b| b as f64 / v),
        ]
    };
    let mut s = String::from(
        "| mesh | V | field µs/V | Reeb µs/V | charts µs/V | T-junctions µs/V | quads µs/V | I/O µs/V | total µs/V | peak B/V |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let cell = |x: Option<f64>, digits: usize| x.map_or("-".into(), |x| format!("{x:.digits$}"));
    for r in rows {
        let p = per_vertex(r);
        s.push_str(&format!("| {} | {} |", r.mesh, r.vertices));
        for (k, x) in p.iter().enumerate() {
            s.push_str(&format!(" {} |", cell(*x, if k == 7 { 0 } else { 2 })));
        }
        s.push('\n');
    }
    let (a, b) = (per_vertex(first), per_vertex(last));
    s.push_str(&format!(
        "| growth, {} / {} | |",
        last.vertices, first.vertices
    ));
    for (x, y) in a.iter().zip(&b) {
        let g = match (x, y) {
            (Some(x), Some(y)) if *x > 0.0 => {
                let g = y / x;
                if g > SCALING_FLAG {
                    format!("**{g:.2}× (over {SCALING_FLAG}×)**")
                } else {
                    format!("{g:.2}×")
                }
            }
            _ => "-".into(),
        };
        s.push_str(&format!(" {g} |"));
    }
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(vertices: usize, field: f64, total: f64) -> BenchRow {
        BenchRow {
            mesh: format!("m{vertices}"),
            vertices,
            quads: 3000,
            field,
            reeb: 0.001 * vertices as f64 / 1e4,
            chart: 0.0,
            t_removal: 0.0,
            quad: 0.0,
            io: 0.0,
            layout_total: field,
            total,
            floor: field,
            paper: None,
            peak_bytes: Some(1000 * vertices as u64),
        }
    }

    /// Per-vertex figures and growth, flagged only above the limit.
    #[test]
    fn scaling_table_flags_stages_growing_over_twice_per_vertex() {
        // 10K → 1M vertices: field per vertex ×3 (flagged), total ×1.5, Reeb ×1 (linear).
        let rows = [row(10_000, 0.01, 0.1), row(1_000_000, 3.0, 15.0)];
        let t = scaling_table(&rows);
        let growth = t.lines().last().unwrap_or_default();
        assert!(growth.starts_with("| growth, 1000000 / 10000 |"), "{t}");
        let cells: Vec<&str> = growth.split('|').map(str::trim).collect();
        // cells: "", "growth…", "", field, Reeb, charts, T-junctions, quads, I/O, total, peak, ""
        assert_eq!(cells[3], "**3.00× (over 2×)**", "{t}");
        assert_eq!(cells[4], "1.00×", "{t}");
        assert_eq!(cells[5], "-", "{t}");
        assert_eq!(cells[9], "1.50×", "{t}");
        assert_eq!(cells[10], "1.00×", "{t}");
        // Rows: field 1.00 µs/V at 10K, 3.00 at 1M; peak 1000 B/V.
        assert!(t.contains("| m10000 | 10000 | 1.00 | 0.10 |"), "{t}");
        assert!(t.contains("| m1000000 | 1000000 | 3.00 |"), "{t}");
        assert!(scaling_table(&rows[..1]).is_empty());
    }
}
