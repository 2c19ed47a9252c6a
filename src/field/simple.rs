//! Making a function *simple*: no two vertices share a value.
//!
//! Ties are broken by symbolic perturbation on the vertex index: `f(u) < f(v)` is read as
//! `(f(u), u) < (f(v), v)`, i.e. `f + ε·index` for an infinitesimal `ε`. The perturbation is
//! then made concrete: values are visited in that order and any value not strictly greater
//! than its predecessor is raised to the next representable `f64` above it. The result keeps
//! the order of the symbolic perturbation exactly, with real values every later stage
//! (contour interpolation) can use, and never adds random noise.
//!
//! A raised value is set to `prev + max(ulp, STEP · range)`, not just the next `f64`: long
//! plateaus (a flat region of a height field, a basin filled by simplification) then keep a
//! tiny but usable slope, so gradient paths can still cross them.

use crate::mesh::VertexId;

/// Slope given to plateaus, relative to the range of the function.
pub const STEP: f64 = 1e-9;

/// A simple function: strictly ordered values with their rank.
#[derive(Clone, Debug, PartialEq)]
pub struct SimpleFunction {
    /// Values, pairwise distinct, ordered as `(original value, index)`.
    pub values: Vec<f64>,
    /// `rank[v]`: position of `v` in ascending order.
    pub rank: Vec<u32>,
    /// Vertices in ascending order.
    pub order: Vec<VertexId>,
    /// How many values had to be nudged to break ties.
    pub ties_broken: usize,
}

impl SimpleFunction {
    /// Makes `values` simple (see the module documentation). Non-finite values must have
    /// been rejected before.
    pub fn new(values: &[f64]) -> Self {
        // Ascending by `f64::total_cmp`, then by index: the key of `total_cmp`'s order (the
        // bits, with every bit of negatives and the sign bit of positives flipped) beside the
        // index, sorted as plain pairs (no indirect loads while sorting).
        let key = |x: f64| {
            let b = x.to_bits();
            if b >> 63 == 1 { !b } else { b | (1 << 63) }
        };
        let mut pairs: Vec<(u64, u32)> = values
            .iter()
            .enumerate()
            .map(|(i, &x)| (key(x), i as u32))
            .collect();
        pairs.sort_unstable();
        let order: Vec<u32> = pairs.into_iter().map(|p| p.1).collect();
        Self::from_order(values, order)
    }

    /// Makes `values` simple following a given ascending `order` of vertices (a permutation),
    /// raising values where they do not increase along it.
    pub fn from_order(values: &[f64], order: Vec<u32>) -> Self {
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let step = if hi > lo { STEP * (hi - lo) } else { 0.0 };
        let mut out = values.to_vec();
        let mut rank = vec![0u32; values.len()];
        let mut ties = 0;
        let mut prev = f64::NEG_INFINITY;
        for (r, &v) in order.iter().enumerate() {
            rank[v as usize] = r as u32;
            let x = &mut out[v as usize];
            if !(*x > prev) {
                *x = (prev + step).max(prev.next_up());
                ties += 1;
            }
            prev = *x;
        }
        Self {
            values: out,
            rank,
            order: order.into_iter().map(VertexId).collect(),
            ties_broken: ties,
        }
    }

    /// Whether `a` is below `b`.
    #[inline]
    pub fn below(&self, a: VertexId, b: VertexId) -> bool {
        self.rank[a.idx()] < self.rank[b.idx()]
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sorted keys give `f64::total_cmp`'s order, ties by index: signed zeros, both
    /// infinities, subnormals and repeats included.
    #[test]
    fn key_sort_is_the_total_order_by_index() {
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE / 4.0,
            -f64::MIN_POSITIVE / 4.0,
            1.0,
            -1.0,
            3.5e300,
            -3.5e-300,
        ];
        values.extend((0..200).map(|i| ((i * 37 % 101) as f64 - 50.0) * 0.25));
        let mut expected: Vec<u32> = (0..values.len() as u32).collect();
        expected.sort_by(|&a, &b| {
            values[a as usize]
                .total_cmp(&values[b as usize])
                .then(a.cmp(&b))
        });
        let f = SimpleFunction::new(&values);
        assert_eq!(
            f.order,
            expected.into_iter().map(VertexId).collect::<Vec<_>>()
        );
    }

    #[test]
    fn ties_break_by_index_and_values_become_distinct() {
        let f = SimpleFunction::new(&[1.0, 0.0, 1.0, 1.0, -2.0]);
        assert_eq!(
            f.order,
            vec![
                VertexId(4),
                VertexId(1),
                VertexId(0),
                VertexId(2),
                VertexId(3)
            ]
        );
        assert!(f.values[0] < f.values[2] && f.values[2] < f.values[3]);
        assert_eq!(f.values[0], 1.0);
        assert_eq!(f.ties_broken, 2);
        for w in f.order.windows(2) {
            assert!(f.values[w[0].idx()] < f.values[w[1].idx()]);
        }
    }
}
