//! Protrusion tips: where a shape sticks out (fingertips, hooves, a head, a tail), found
//! intrinsically so that every pose of a shape gives the same tips.
//!
//! The *average geodesic distance* (AGD) of a vertex — its mean edge-graph distance to `k`
//! farthest-point samples — is largest at the ends of protrusions and changes little under
//! near-isometric deformation. Tips are the maxima of the AGD whose topological persistence
//! (the elder rule on superlevel sets, see [`super::simplify::minima_persistence`]) is at least
//! `prominence` times the AGD range, so bumps and noise do not count. The most persistent
//! (the global maximum of the AGD) comes first.

use crate::field::SimpleFunction;
use crate::field::geodesic::{EdgeGraph, diameter_sweeps};
use crate::mesh::{TriMesh, VertexId};

use super::simplify::minima_persistence;

/// Options of tip detection. Defaults: at most 8 tips, prominence 0.1, 10 samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipOptions {
    /// At most this many tips (the most persistent).
    pub max_tips: usize,
    /// Minimum persistence, relative to the range of the average geodesic distance.
    pub prominence: f64,
    /// Farthest-point samples averaged over.
    pub samples: usize,
}

impl Default for TipOptions {
    fn default() -> Self {
        Self {
            max_tips: 8,
            prominence: 0.1,
            samples: 10,
        }
    }
}

/// One tip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tip {
    /// Its vertex.
    pub vertex: VertexId,
    /// Persistence relative to the AGD range (`f64::INFINITY` for the global maximum).
    pub prominence: f64,
}

/// The average geodesic distance to `samples` farthest-point samples, normalized to `[0, 1]`.
pub fn average_geodesic_distance(mesh: &TriMesh, samples: usize) -> Vec<f64> {
    let n = mesh.vertex_count();
    let mut sum = vec![0.0; n];
    if n == 0 {
        return sum;
    }
    let graph = EdgeGraph::new(mesh);
    // The diameter's sweeps already hold the distances from the first sample (`a`) and, most
    // often, from the second (`b`, the farthest from `a`).
    let sweeps = diameter_sweeps(mesh, &graph);
    let mut known = vec![(sweeps.a, sweeps.from_a)];
    if let Some(d) = sweeps.from_b {
        known.push((sweeps.b, d));
    }
    let mut nearest = vec![f64::INFINITY; n];
    let mut s = sweeps.a;
    for _ in 0..samples.max(1) {
        let d = match known.iter().position(|k| k.0 == s) {
            Some(i) => known.swap_remove(i).1,
            None => graph.distances(&[s]),
        };
        for i in 0..n {
            sum[i] += d[i];
            nearest[i] = nearest[i].min(d[i]);
        }
        let mut best = 0;
        for i in 0..n {
            if nearest[i] > nearest[best] {
                best = i;
            }
        }
        if !(nearest[best] > 0.0) {
            break;
        }
        s = VertexId::new(best);
    }
    let (lo, hi) = sum
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
            (l.min(x), h.max(x))
        });
    let range = if hi > lo { hi - lo } else { 1.0 };
    sum.iter().map(|&x| (x - lo) / range).collect()
}

/// The protrusion tips of `mesh`, most persistent first.
pub fn protrusion_tips(mesh: &TriMesh, opts: &TipOptions) -> Vec<Tip> {
    let agd = average_geodesic_distance(mesh, opts.samples);
    let neg: Vec<f64> = agd.iter().map(|&x| -x).collect();
    let f = SimpleFunction::new(&neg);
    let mut tips: Vec<Tip> = minima_persistence(mesh, &f)
        .into_iter()
        .filter(|&(_, p)| p >= opts.prominence)
        .map(|(vertex, prominence)| Tip { vertex, prominence })
        .collect();
    tips.sort_by(|a, b| {
        b.prominence
            .total_cmp(&a.prominence)
            .then(a.vertex.0.cmp(&b.vertex.0))
    });
    tips.truncate(opts.max_tips);
    tips
}
