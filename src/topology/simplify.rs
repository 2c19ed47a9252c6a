//! Topological simplification: cancel extremum–saddle pairs of low persistence.
//!
//! 1. Persistence of minima by a union-find sweep of sublevel sets (elder rule): when two
//!    components meet at a vertex, the one with the higher minimum dies there, with
//!    persistence `f(vertex) − f(its minimum)`. Maxima likewise on superlevel sets.
//! 2. Extrema with persistence below `ε · (max f − min f)` are removed by the constrained
//!    region growing of Tierny & Pascucci ("Generalized topological simplification of scalar
//!    fields on surfaces", 2012), as TTK does: flood from the kept minima in ascending order
//!    and make values increase along the flooding order (every other vertex then has a lower
//!    neighbour, so it is not a minimum); then the same from the kept maxima descending;
//!    repeat until only the kept extrema remain. Values are changed only where a plateau is
//!    filled, and saddles paired with removed extrema disappear with them.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::field::SimpleFunction;
use crate::mesh::{TriMesh, VertexId};

use super::critical::{CriticalKind, classify};

/// What simplification did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct SimplifyReport {
    /// `(minima, maxima, saddles)` before.
    pub before: (usize, usize, usize),
    /// `(minima, maxima, saddles)` after.
    pub after: (usize, usize, usize),
    /// Flooding rounds used.
    pub rounds: usize,
    /// The threshold, relative to the range of the function.
    pub threshold: f64,
}

/// Persistence of every minimum (`f64::INFINITY` for the global one), by vertex.
pub fn minima_persistence(mesh: &TriMesh, f: &SimpleFunction) -> Vec<(VertexId, f64)> {
    let n = f.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    // The oldest (lowest) minimum of each root.
    let oldest: Vec<u32> = (0..n as u32).collect();
    let mut out = Vec::new();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            let q = p[p[x as usize] as usize];
            p[x as usize] = q;
            x = q;
        }
        x
    }
    for &v in &f.order {
        let rv = f.rank[v.idx()];
        let mut roots: Vec<u32> = Vec::new();
        for u in mesh.neighbors(v) {
            if f.rank[u.idx()] < rv {
                let r = find(&mut parent, u.0);
                if !roots.contains(&r) {
                    roots.push(r);
                }
            }
        }
        if roots.is_empty() {
            continue; // a minimum is born
        }
        // The survivor is the root whose minimum is lowest.
        roots.sort_unstable_by_key(|&r| f.rank[oldest[r as usize] as usize]);
        let keep = roots[0];
        for &r in &roots[1..] {
            let m = oldest[r as usize];
            out.push((VertexId(m), f.values[v.idx()] - f.values[m as usize]));
            parent[r as usize] = keep;
        }
        parent[v.idx()] = keep;
    }
    if let Some(&g) = f.order.first() {
        out.push((g, f64::INFINITY));
    }
    out
}

/// The function negated (maxima become minima), as a simple function with reversed order.
fn negate(f: &SimpleFunction) -> SimpleFunction {
    let vals: Vec<f64> = f.values.iter().map(|x| -x).collect();
    let order: Vec<u32> = f.order.iter().rev().map(|v| v.0).collect();
    SimpleFunction::from_order(&vals, order)
}

/// Floods from `seeds` in ascending order of `f`, returning the flooding order.
fn flood(mesh: &TriMesh, f: &SimpleFunction, seeds: &[VertexId]) -> Vec<u32> {
    let n = f.len();
    let mut done = vec![false; n];
    let mut queued = vec![false; n];
    let mut heap = BinaryHeap::new();
    for &s in seeds {
        if !queued[s.idx()] {
            queued[s.idx()] = true;
            heap.push(Reverse((f.rank[s.idx()], s.0)));
        }
    }
    let mut order = Vec::with_capacity(n);
    while let Some(Reverse((_, v))) = heap.pop() {
        if done[v as usize] {
            continue;
        }
        done[v as usize] = true;
        order.push(v);
        for u in mesh.neighbors(VertexId(v)) {
            if !queued[u.idx()] {
                queued[u.idx()] = true;
                heap.push(Reverse((f.rank[u.idx()], u.0)));
            }
        }
    }
    order
}

fn count(mesh: &TriMesh, f: &SimpleFunction) -> (usize, usize, usize) {
    let mut c = (0, 0, 0);
    for v in mesh.vertices() {
        match classify(mesh, f, v) {
            (CriticalKind::Minimum, _) => c.0 += 1,
            (CriticalKind::Maximum, _) => c.1 += 1,
            (CriticalKind::Saddle, m) => c.2 += m as usize,
            _ => {}
        }
    }
    c
}

/// Removes extrema of persistence below `threshold · range` (see the module docs). Extrema in
/// `keep` are kept whatever their persistence. Returns the new simple function and a report.
pub fn simplify(
    mesh: &TriMesh,
    f: &SimpleFunction,
    threshold: f64,
    keep: &[VertexId],
) -> (SimpleFunction, SimplifyReport) {
    let before = count(mesh, f);
    let (lo, hi) = match (f.order.first(), f.order.last()) {
        (Some(a), Some(b)) => (f.values[a.idx()], f.values[b.idx()]),
        _ => return (f.clone(), SimplifyReport::default()),
    };
    let eps = threshold * (hi - lo);
    let kept_min: Vec<VertexId> = minima_persistence(mesh, f)
        .into_iter()
        .filter(|&(v, p)| p >= eps || keep.contains(&v))
        .map(|(v, _)| v)
        .collect();
    let neg = negate(f);
    let kept_max: Vec<VertexId> = minima_persistence(mesh, &neg)
        .into_iter()
        .filter(|&(v, p)| p >= eps || keep.contains(&v))
        .map(|(v, _)| v)
        .collect();
    let mut g = f.clone();
    let mut rounds = 0;
    for _ in 0..32 {
        let (nmin, nmax, _) = count(mesh, &g);
        if nmin == kept_min.len() && nmax == kept_max.len() {
            break;
        }
        rounds += 1;
        // Minima: flood up from the kept minima.
        let order = flood(mesh, &g, &kept_min);
        g = SimpleFunction::from_order(&g.values, order);
        // Maxima: flood down from the kept maxima (on the negated function).
        let ng = negate(&g);
        let order = flood(mesh, &ng, &kept_max);
        let ng = SimpleFunction::from_order(&ng.values, order);
        g = negate(&ng);
    }
    let after = count(mesh, &g);
    (
        g,
        SimplifyReport {
            before,
            after,
            rounds,
            threshold,
        },
    )
}
