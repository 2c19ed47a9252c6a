//! Error-driven side counts: where the rounded mean length leaves quads far from the surface,
//! their chains get more intervals.
//!
//! One count per chain of paired sides is the only freedom a T-junction-free layout leaves.
//! The mean length over the target edge length is a fair start, but it ignores how a chart's
//! map distributes its grid (harmonic maps compress protrusions; a chain mixing long and
//! short sides gives the long ones few intervals) and how curved the surface is. So the counts
//! are refined against a measured error: for every grid edge, the distance between the
//! midpoint of its straight segment and the surface point the chart map puts at the
//! half-integer lattice point between its ends. An edge along the rectangle's x axis in
//! column `x` is refined by the chain owning that column (the chain of the bottom side over
//! it); one along y in row `y` by the chain owning that row; a quad's centre (the bilinear
//! patch's centre against the map's point there) counts for both. Edges whose ends' surface
//! normals turn by more than 60° (a quad over a fold or a thin part, which may invert) add
//! a penalty proportional to their length. Chains are refined greedily,
//! the chain with the largest error first (its error predicted to fall as `1/count²`), up to
//! the quad budget, in a few rounds with the error measured again in between.

use rayon::prelude::*;

use crate::mesh::TriMesh;
use crate::mesh::trimesh::{lerp, norm, sub};

use super::map::ChartMap;
use super::sides::SideLayout;

/// Surface normals at the ends of a grid edge (or diagonal) turning by more than this angle
/// (cosine) mean the quad spans a fold or a thin part: such a quad may invert, so its chain
/// gets a penalty proportional to the edge's length.
pub const BEND_COS: f64 = 0.5;

/// Penalty factor of the normals `a`, `b` at the ends of an edge: 0 while they turn by less
/// than 60°, rising to 1.5 for opposite normals.
fn bend_penalty(a: [f64; 3], b: [f64; 3]) -> f64 {
    let c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    if c.is_finite() {
        (BEND_COS - c).max(0.0)
    } else {
        0.0
    }
}

/// The chain owning every column and every row of a chart's rectangle.
fn owners(sides: &SideLayout, ci: usize) -> (Vec<u32>, Vec<u32>) {
    let r = &sides.charts[ci];
    let [w, h] = r.size;
    let mut cols = vec![u32::MAX; w as usize];
    let mut rows = vec![u32::MAX; h as usize];
    for (i, &d) in r.dirs.iter().enumerate() {
        let g = r.sides[i].0;
        let chain = sides.sides[g as usize].chain;
        let k = sides.side_count(g) as usize;
        let [x0, y0] = r.corner_uv[i];
        match d {
            0 => {
                for c in cols.iter_mut().skip(x0 as usize).take(k) {
                    *c = chain;
                }
            }
            1 => {
                for c in rows.iter_mut().skip(y0 as usize).take(k) {
                    *c = chain;
                }
            }
            _ => {}
        }
    }
    (cols, rows)
}

/// Largest measured error of every chain (0 where nothing was measured).
pub fn chain_errors(mesh: &TriMesh, sides: &SideLayout, maps: &[ChartMap]) -> Vec<f64> {
    let per_chart: Vec<Vec<(u32, f64)>> = maps
        .par_iter()
        .enumerate()
        .map(|(ci, m)| {
            let r = &sides.charts[ci];
            let (cols, rows) = owners(sides, ci);
            let (pts, nrm) = m.half_lattice(mesh, r);
            let [w, h] = r.size;
            let (w, h) = (w as usize, h as usize);
            let stride = 2 * w + 1;
            let at = |i: usize, j: usize| pts[j * stride + i];
            let nat = |i: usize, j: usize| nrm[j * stride + i];
            // Edge from lattice point a to b through m (half-lattice indices).
            let edge = |a: (usize, usize), b: (usize, usize), m: (usize, usize)| {
                let (pa, pb) = (at(a.0, a.1), at(b.0, b.1));
                let d = norm(sub(lerp(pa, pb, 0.5), at(m.0, m.1)));
                let bend = bend_penalty(nat(a.0, a.1), nat(b.0, b.1)) * norm(sub(pb, pa));
                let e = d + bend;
                if e.is_finite() { e } else { 0.0 }
            };
            let mut out: Vec<(u32, f64)> = Vec::new();
            let mut col_err = vec![0.0f64; w];
            let mut row_err = vec![0.0f64; h];
            for y in 0..=h {
                for x in 0..w {
                    let e = edge((2 * x, 2 * y), (2 * x + 2, 2 * y), (2 * x + 1, 2 * y));
                    col_err[x] = col_err[x].max(e);
                }
            }
            for x in 0..=w {
                for y in 0..h {
                    let e = edge((2 * x, 2 * y), (2 * x, 2 * y + 2), (2 * x, 2 * y + 1));
                    row_err[y] = row_err[y].max(e);
                }
            }
            // Quad centres (the bilinear patch's centre against the surface) count for both
            // directions.
            for y in 0..h {
                for x in 0..w {
                    let a = lerp(at(2 * x, 2 * y), at(2 * x + 2, 2 * y + 2), 0.5);
                    let b = lerp(at(2 * x + 2, 2 * y), at(2 * x, 2 * y + 2), 0.5);
                    let d = norm(sub(lerp(a, b, 0.5), at(2 * x + 1, 2 * y + 1)));
                    let diag = norm(sub(at(2 * x + 2, 2 * y + 2), at(2 * x, 2 * y)))
                        .max(norm(sub(at(2 * x + 2, 2 * y), at(2 * x, 2 * y + 2))));
                    let bend = bend_penalty(nat(2 * x, 2 * y), nat(2 * x + 2, 2 * y + 2))
                        .max(bend_penalty(nat(2 * x + 2, 2 * y), nat(2 * x, 2 * y + 2)));
                    let e = d + bend * diag;
                    let e = if e.is_finite() { e } else { 0.0 };
                    col_err[x] = col_err[x].max(e);
                    row_err[y] = row_err[y].max(e);
                }
            }
            for (c, e) in cols.iter().zip(&col_err).chain(rows.iter().zip(&row_err)) {
                if *c != u32::MAX {
                    out.push((*c, *e));
                }
            }
            out
        })
        .collect();
    let mut err = vec![0.0f64; sides.chains.len()];
    for v in per_chart {
        for (c, e) in v {
            if let Some(x) = err.get_mut(c as usize) {
                *x = x.max(e);
            }
        }
    }
    err
}

/// Raises chain counts greedily (largest predicted error first) while the total stays at
/// most `target` quads. Returns whether a count changed.
pub fn refine(sides: &mut SideLayout, errors: &[f64], target: u64) -> bool {
    let uses = sides.chain_uses();
    let mut size: Vec<[u64; 2]> = sides.charts.iter().map(|r| r.size).collect();
    let mut counts: Vec<u64> = sides.chains.iter().map(|c| c.count).collect();
    let mut total: u64 = size.iter().map(|s| s[0] * s[1]).sum();
    let mut pred: Vec<f64> = errors.to_vec();
    let mut changed = false;
    // A linear scan per step is fine: a few thousand chains at most, a few hundred steps.
    while let Some((c, &e)) = pred.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) {
        if !(e > 0.0) || total >= target {
            break;
        }
        let cost: u64 = uses[c].iter().map(|&(r, a)| size[r][1 - a]).sum();
        if total + cost > target {
            // Too expensive for what is left of the budget: the others may still fit.
            pred[c] = 0.0;
            continue;
        }
        for &(r, a) in &uses[c] {
            size[r][a] += 1;
        }
        total = size.iter().map(|s| s[0] * s[1]).sum();
        let k = counts[c] as f64;
        pred[c] = e * (k / (k + 1.0)).powi(2);
        counts[c] += 1;
        changed = true;
    }
    if changed {
        sides.set_chain_counts(&counts);
    }
    changed
}
