//! Closest-point queries on a triangle set: a bounding-volume hierarchy (axis-aligned boxes,
//! median splits along the longest axis, up to [`LEAF_SIZE`] triangles per leaf) and the exact
//! point-to-triangle distance (Ericson, *Real-Time Collision Detection*, §5.1.5).
//!
//! Used to reproject smoothed quad vertices onto the input surface and to measure Hausdorff
//! distances.

use rayon::prelude::*;

use super::trimesh::{add, dot, scale, sub};

/// Triangles per leaf.
pub const LEAF_SIZE: usize = 4;

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Leaf: first triangle in `order`; inner: left child (right child is `left + 1`).
    start: u32,
    /// Leaf: number of triangles; inner: 0.
    count: u32,
}

/// The closest point of a query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    /// Index of the triangle.
    pub triangle: usize,
    /// The closest point.
    pub point: [f64; 3],
    /// Squared distance to the query.
    pub distance_squared: f64,
}

/// A bounding-volume hierarchy over triangles for closest-point queries.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// Original index of the triangle at every leaf slot (leaves own contiguous ranges).
    order: Vec<u32>,
    /// The triangles in leaf-slot order (`tris[k]` is triangle `order[k]`), so a leaf's
    /// triangles are read contiguously.
    tris: Vec<[[f64; 3]; 3]>,
}

/// A traversal stack that lives on the call stack up to [`INLINE_STACK`] entries (the tree
/// is balanced, so its depth is about `log2(n / LEAF_SIZE)`; deeper only spills to the heap).
struct Stack<T: Copy> {
    inline: [T; INLINE_STACK],
    len: usize,
    spill: Vec<T>,
}

/// Entries of [`Stack`] held inline.
const INLINE_STACK: usize = 64;

impl<T: Copy> Stack<T> {
    fn new(first: T) -> Self {
        Self {
            inline: [first; INLINE_STACK],
            len: 1,
            spill: Vec::new(),
        }
    }

    #[inline]
    fn push(&mut self, x: T) {
        if self.len < INLINE_STACK {
            self.inline[self.len] = x;
            self.len += 1;
        } else {
            self.spill.push(x);
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<T> {
        if let Some(x) = self.spill.pop() {
            return Some(x);
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        Some(self.inline[self.len])
    }
}

fn box_of(t: &[[f64; 3]; 3]) -> ([f64; 3], [f64; 3]) {
    let mut lo = t[0];
    let mut hi = t[0];
    for p in &t[1..] {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn box_distance_squared(lo: &[f64; 3], hi: &[f64; 3], p: &[f64; 3]) -> f64 {
    let mut d = 0.0;
    for k in 0..3 {
        let e = (lo[k] - p[k]).max(0.0).max(p[k] - hi[k]);
        d += e * e;
    }
    d
}

/// Subtrees of at least this many triangles are built in parallel.
const PARALLEL_BUILD_MIN: usize = 4096;

/// How many nodes the subtree of `n` triangles has below its root (median splits depend on
/// the count only: `n` splits into `n / 2` and `n − n / 2`), for the few counts that occur.
struct SubtreeSizes {
    /// `(triangles, descendants)`, by triangles.
    table: Vec<(usize, usize)>,
}

impl SubtreeSizes {
    fn new(n: usize) -> Self {
        // The counts of every level (at most two per level), largest first.
        let mut counts = vec![n];
        let mut level = vec![n];
        while !level.is_empty() {
            let mut next: Vec<usize> = Vec::new();
            for &m in &level {
                if m > LEAF_SIZE {
                    for c in [m / 2, m - m / 2] {
                        if !next.contains(&c) {
                            next.push(c);
                        }
                    }
                }
            }
            counts.extend(next.iter().copied());
            level = next;
        }
        counts.sort_unstable();
        counts.dedup();
        // Smallest first, so both halves of every count are known before it.
        let mut table: Vec<(usize, usize)> = Vec::with_capacity(counts.len());
        for &m in &counts {
            let d = if m <= LEAF_SIZE {
                0
            } else {
                let find = |c: usize| {
                    table
                        .binary_search_by_key(&c, |e| e.0)
                        .map_or(0, |i| table[i].1)
                };
                2 + find(m / 2) + find(m - m / 2)
            };
            table.push((m, d));
        }
        Self { table }
    }

    /// Nodes below the root of a subtree of `n` triangles.
    fn descendants(&self, n: usize) -> usize {
        self.table
            .binary_search_by_key(&n, |e| e.0)
            .map_or(0, |i| self.table[i].1)
    }
}

/// What the recursive build of [`Bvh::new`] shares.
struct BuildContext<'a> {
    centroids: &'a [[f64; 3]],
    boxes: &'a [([f64; 3], [f64; 3])],
    sizes: &'a SubtreeSizes,
}

impl BuildContext<'_> {
    /// Builds the subtree of `order` (the triangles of slots `start..start + order.len()`),
    /// returning its root. Its descendants go to `below`, which holds the nodes numbered from
    /// `first` on. The numbering is that of a sequential depth-first build that splits a node
    /// by appending its two children and then finishes the right child's subtree before the
    /// left one's: children `first` and `first + 1`, then the right subtree's descendants,
    /// then the left one's. Disjoint subtrees touch disjoint parts of `order` and `below`, so
    /// large ones are built in parallel with the same result.
    fn build(&self, order: &mut [u32], start: usize, below: &mut [Node], first: usize) -> Node {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &t in order.iter() {
            let (a, b) = self.boxes[t as usize];
            for k in 0..3 {
                lo[k] = lo[k].min(a[k]);
                hi[k] = hi[k].max(b[k]);
            }
        }
        let n = order.len();
        if n <= LEAF_SIZE {
            return Node {
                lo,
                hi,
                start: start as u32,
                count: n as u32,
            };
        }
        let ext = sub(hi, lo);
        let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
            0
        } else if ext[1] >= ext[2] {
            1
        } else {
            2
        };
        let mid = n / 2;
        let centroids = self.centroids;
        order.select_nth_unstable_by(mid, |&a, &b| {
            centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
        });
        let right_below = self.sizes.descendants(n - mid);
        let (children, rest) = below.split_at_mut(2);
        let (below_right, below_left) = rest.split_at_mut(right_below);
        let (order_left, order_right) = order.split_at_mut(mid);
        let left_first = first + 2 + right_below;
        let right_first = first + 2;
        let (l, r) = if n >= PARALLEL_BUILD_MIN {
            rayon::join(
                || self.build(order_left, start, below_left, left_first),
                || self.build(order_right, start + mid, below_right, right_first),
            )
        } else {
            let r = self.build(order_right, start + mid, below_right, right_first);
            (self.build(order_left, start, below_left, left_first), r)
        };
        children[0] = l;
        children[1] = r;
        Node {
            lo,
            hi,
            start: first as u32,
            count: 0,
        }
    }
}

/// The usable triangles of a build (numbered from 0 in this order), their centroids and
/// boxes; the corner positions are copied once, at the end, in leaf order.
struct Prepared<'a> {
    valid: Vec<&'a [u32; 3]>,
    centroids: Vec<[f64; 3]>,
    /// Every triangle's box once (a node's box is the union of its triangles' boxes: the
    /// same min / max as over their vertices).
    boxes: Vec<([f64; 3], [f64; 3])>,
}

impl<'a> Prepared<'a> {
    /// Triangles with an index out of range are skipped.
    fn new(positions: &[[f64; 3]], triangles: &'a [[u32; 3]]) -> Self {
        let valid: Vec<&[u32; 3]> = triangles
            .iter()
            .filter(|t| t.iter().all(|&i| (i as usize) < positions.len()))
            .collect();
        let centroid = |t: &&[u32; 3]| {
            let t = t.map(|i| positions[i as usize]);
            scale(add(add(t[0], t[1]), t[2]), 1.0 / 3.0)
        };
        let bounds = |t: &&[u32; 3]| box_of(&t.map(|i| positions[i as usize]));
        // Large sets side by side (the same values in the same order).
        let (centroids, boxes) = if valid.len() >= PARALLEL_BUILD_MIN {
            rayon::join(
                || valid.par_iter().map(centroid).collect(),
                || valid.par_iter().map(bounds).collect(),
            )
        } else {
            (
                valid.iter().map(centroid).collect(),
                valid.iter().map(bounds).collect(),
            )
        };
        Self {
            valid,
            centroids,
            boxes,
        }
    }
}

impl Bvh {
    /// The hierarchy of `nodes` over the triangles `tris` in leaf-slot order (`order`: the
    /// triangle at every slot).
    fn from_parts(nodes: Vec<Node>, order: Vec<u32>, tris: Vec<[[f64; 3]; 3]>) -> Self {
        Self { nodes, order, tris }
    }

    /// Builds the hierarchy over triangles given by vertex positions and index triples.
    /// Triangles with an index out of range are skipped.
    pub fn new(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Self {
        let Prepared {
            valid,
            centroids,
            boxes,
        } = Prepared::new(positions, triangles);
        let corners = |t: &[u32; 3]| t.map(|i| positions[i as usize]);
        let count = valid.len();
        let mut order: Vec<u32> = (0..count as u32).collect();
        let empty = Node {
            lo: [0.0; 3],
            hi: [0.0; 3],
            start: 0,
            count: 0,
        };
        let sizes = SubtreeSizes::new(count);
        let mut nodes = vec![empty; 1 + sizes.descendants(count)];
        let (root, rest) = nodes.split_at_mut(1);
        let ctx = BuildContext {
            centroids: &centroids,
            boxes: &boxes,
            sizes: &sizes,
        };
        root[0] = ctx.build(&mut order, 0, rest, 1);
        // Store the triangles in leaf order (the same triangles, read contiguously).
        let tris = if count >= PARALLEL_BUILD_MIN {
            order
                .par_iter()
                .map(|&t| corners(valid[t as usize]))
                .collect()
        } else {
            order.iter().map(|&t| corners(valid[t as usize])).collect()
        };
        Self::from_parts(nodes, order, tris)
    }

    /// The original sequential build (the reference [`Bvh::new`] must equal).
    #[cfg(test)]
    fn new_sequential(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Self {
        let Prepared {
            valid,
            centroids,
            boxes,
        } = Prepared::new(positions, triangles);
        let corners = |t: &[u32; 3]| t.map(|i| positions[i as usize]);
        let count = valid.len();
        let mut order: Vec<u32> = (0..count as u32).collect();
        // Leaves hold 2 to 4 triangles (median splits of more than 4), so there are at most
        // about `count / 2` leaves and `count` nodes.
        let mut nodes = Vec::with_capacity(count + 1);
        nodes.push(Node {
            lo: [0.0; 3],
            hi: [0.0; 3],
            start: 0,
            count: 0,
        });
        // Iterative build: (node index, start, end).
        let mut stack = vec![(0usize, 0usize, count)];
        while let Some((ni, s, e)) = stack.pop() {
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for &t in &order[s..e] {
                let (a, b) = boxes[t as usize];
                for k in 0..3 {
                    lo[k] = lo[k].min(a[k]);
                    hi[k] = hi[k].max(b[k]);
                }
            }
            nodes[ni].lo = lo;
            nodes[ni].hi = hi;
            if e - s <= LEAF_SIZE {
                nodes[ni].start = s as u32;
                nodes[ni].count = (e - s) as u32;
                continue;
            }
            let ext = sub(hi, lo);
            let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
                0
            } else if ext[1] >= ext[2] {
                1
            } else {
                2
            };
            let mid = s + (e - s) / 2;
            order[s..e].select_nth_unstable_by(mid - s, |&a, &b| {
                centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
            });
            let left = nodes.len();
            for _ in 0..2 {
                nodes.push(Node {
                    lo: [0.0; 3],
                    hi: [0.0; 3],
                    start: 0,
                    count: 0,
                });
            }
            nodes[ni].start = left as u32;
            nodes[ni].count = 0;
            stack.push((left, s, mid));
            stack.push((left + 1, mid, e));
        }
        let tris = order.iter().map(|&t| corners(valid[t as usize])).collect();
        Self::from_parts(nodes, order, tris)
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// The closest point on the triangles to `p` (`None` when there are no triangles). Same
    /// traversal and arithmetic as ever: the result, ties included, does not depend on how
    /// the tree is stored.
    pub fn closest(&self, p: [f64; 3]) -> Option<Closest> {
        if self.tris.is_empty() {
            return None;
        }
        // No triangle closer than infinity (NaN distances): triangle 0's first point, as
        // ever.
        self.closest_below(p, f64::INFINITY).or_else(|| {
            let first = self.order.iter().position(|&t| t == 0).unwrap_or(0);
            Some(Closest {
                triangle: 0,
                point: self.tris[first][0],
                distance_squared: f64::INFINITY,
            })
        })
    }

    /// The closest point on the triangles to `p` among those strictly closer than
    /// `bound_squared` (a squared distance), if any: e.g. to check a closest point found
    /// locally ([`crate::mesh::descend`]) against the whole set. The tighter the bound, the
    /// fewer boxes are opened.
    pub fn closest_below(&self, p: [f64; 3], bound_squared: f64) -> Option<Closest> {
        self.search_below::<false>(p, bound_squared)
    }

    /// [`Bvh::closest_below`], except that of triangles at exactly the same (smallest)
    /// distance the one of lowest index is returned, whatever the traversal: the answer
    /// [`Bvh::closest_below_in`] gives from a [`NearSet`] that covers the query.
    pub fn closest_below_lowest(&self, p: [f64; 3], bound_squared: f64) -> Option<Closest> {
        self.search_below::<true>(p, bound_squared)
    }

    /// The tree search strictly below `bound_squared` (see [`Bvh::search`]) as a [`Closest`].
    fn search_below<const LOWEST: bool>(&self, p: [f64; 3], bound_squared: f64) -> Option<Closest> {
        if self.tris.is_empty() {
            return None;
        }
        let (slot, point, d2) = self.search::<LOWEST>(p, usize::MAX, [0.0; 3], bound_squared);
        let &t = self.order.get(slot)?;
        Some(Closest {
            triangle: t as usize,
            point,
            distance_squared: d2,
        })
    }
}

/// The triangles of a [`Bvh`] near a point, gathered once ([`Bvh::near_into`]) for many
/// closest-point checks of queries close to that point ([`Bvh::closest_below_in`]).
#[derive(Clone, Debug, Default)]
pub struct NearSet {
    /// Centre of the ball the set covers.
    centre: [f64; 3],
    /// Radius of that ball.
    radius: f64,
    /// Leaf slot and bounding box of every triangle whose box meets the ball.
    tris: Vec<(u32, [f64; 3], [f64; 3])>,
}

/// Relative margin of [`NearSet::covers`].
pub const NEAR_MARGIN: f64 = 1e-9;

impl NearSet {
    /// Whether every triangle closer than `sqrt(d2)` to `p` is in the set: that ball around
    /// `p` lies inside the set's ball (with a relative margin of [`NEAR_MARGIN`] for the
    /// rounding of the distances).
    pub fn covers(&self, p: [f64; 3], d2: f64) -> bool {
        let c = sub(p, self.centre);
        (dot(c, c).sqrt() + d2.sqrt()) * (1.0 + NEAR_MARGIN) <= self.radius
    }

    /// Number of triangles in the set.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Whether the set holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }
}

impl Bvh {
    /// Gathers into `set` (its storage reused) every triangle whose bounding box comes within
    /// `radius` of `centre`: where [`NearSet::covers`] a query and bound,
    /// [`Bvh::closest_below_in`] answers as [`Bvh::closest_below_lowest`] without the tree.
    /// Unless more than `most` triangles meet the ball: then `false`, and the set covers no
    /// query (checking that many triangles one by one would cost more than the tree).
    pub fn near_into(&self, centre: [f64; 3], radius: f64, most: usize, set: &mut NearSet) -> bool {
        set.centre = centre;
        set.radius = radius;
        set.tris.clear();
        let r2 = radius * radius;
        if self.tris.is_empty() || !(r2 >= 0.0) {
            return true;
        }
        let mut stack: Stack<u32> = Stack::new(0);
        while let Some(ni) = stack.pop() {
            let n = self.nodes[ni as usize];
            if box_distance_squared(&n.lo, &n.hi, &centre) > r2 {
                continue;
            }
            if n.count > 0 {
                let start = n.start as usize;
                for k in start..start + n.count as usize {
                    let (lo, hi) = box_of(&self.tris[k]);
                    if box_distance_squared(&lo, &hi, &centre) <= r2 {
                        if set.tris.len() == most {
                            set.tris.clear();
                            set.radius = -1.0;
                            return false;
                        }
                        set.tris.push((k as u32, lo, hi));
                    }
                }
            } else {
                stack.push(n.start + 1);
                stack.push(n.start);
            }
        }
        true
    }

    /// [`Bvh::closest_below_lowest`] over the triangles of `set` only: the same answer
    /// whenever `set.covers(p, bound_squared)`.
    pub fn closest_below_in(
        &self,
        set: &NearSet,
        p: [f64; 3],
        bound_squared: f64,
    ) -> Option<Closest> {
        // (index, point) of the best so far.
        let mut best: Option<(u32, [f64; 3])> = None;
        let mut best_d2 = bound_squared;
        for &(slot, lo, hi) in &set.tris {
            let b = box_distance_squared(&lo, &hi, &p);
            if b > best_d2 || (b == best_d2 && best.is_none()) {
                continue;
            }
            let q = closest_point_on_triangle(p, &self.tris[slot as usize]);
            let d = sub(q, p);
            let d2 = dot(d, d);
            let t = self.order[slot as usize];
            if d2 < best_d2 || (d2 == best_d2 && best.is_some_and(|(b, _)| t < b)) {
                best = Some((t, q));
                best_d2 = d2;
            }
        }
        let (t, point) = best?;
        Some(Closest {
            triangle: t as usize,
            point,
            distance_squared: best_d2,
        })
    }
}

impl Bvh {
    /// Whether some triangle lies within squared distance `r2` of `p` (stops at the first
    /// one found: much cheaper than [`Bvh::closest`] when the answer is yes).
    pub fn any_within(&self, p: [f64; 3], r2: f64) -> bool {
        if self.tris.is_empty() || !(r2 > 0.0) {
            return false;
        }
        let mut stack: Stack<u32> = Stack::new(0);
        while let Some(ni) = stack.pop() {
            let n = self.nodes[ni as usize];
            if box_distance_squared(&n.lo, &n.hi, &p) >= r2 {
                continue;
            }
            if n.count > 0 {
                let start = n.start as usize;
                for t in &self.tris[start..start + n.count as usize] {
                    let q = closest_point_on_triangle(p, t);
                    let d = sub(q, p);
                    if dot(d, d) < r2 {
                        return true;
                    }
                }
            } else {
                stack.push(n.start + 1);
                stack.push(n.start);
            }
        }
        false
    }

    /// The tree search from a best-so-far (leaf slot, point, squared distance; slot
    /// `usize::MAX` for none): the best of it and every triangle strictly closer. With
    /// `LOWEST`, of triangles as close as the best found the one of lowest index wins (the
    /// search then also opens boxes exactly as far as the best).
    fn search<const LOWEST: bool>(
        &self,
        p: [f64; 3],
        mut best_slot: usize,
        mut best_point: [f64; 3],
        mut best_d2: f64,
    ) -> (usize, [f64; 3], f64) {
        let mut stack: Stack<(u32, f64)> = Stack::new((0, 0.0));
        while let Some((ni, dmin)) = stack.pop() {
            if dmin > best_d2 || (dmin == best_d2 && !(LOWEST && best_slot != usize::MAX)) {
                continue;
            }
            let n = self.nodes[ni as usize];
            if n.count > 0 {
                let start = n.start as usize;
                let leaf = &self.tris[start..start + n.count as usize];
                for (k, t) in leaf.iter().enumerate() {
                    let q = closest_point_on_triangle(p, t);
                    let d = sub(q, p);
                    let d2 = dot(d, d);
                    if d2 < best_d2
                        || (LOWEST
                            && d2 == best_d2
                            && best_slot != usize::MAX
                            && self.order[start + k] < self.order[best_slot])
                    {
                        best_slot = start + k;
                        best_point = q;
                        best_d2 = d2;
                    }
                }
            } else {
                let (l, r) = (n.start, n.start + 1);
                let dl = box_distance_squared(
                    &self.nodes[l as usize].lo,
                    &self.nodes[l as usize].hi,
                    &p,
                );
                let dr = box_distance_squared(
                    &self.nodes[r as usize].lo,
                    &self.nodes[r as usize].hi,
                    &p,
                );
                // Visit the nearer child first (pushed last).
                if dl < dr {
                    stack.push((r, dr));
                    stack.push((l, dl));
                } else {
                    stack.push((l, dl));
                    stack.push((r, dr));
                }
            }
        }
        (best_slot, best_point, best_d2)
    }
}

/// The point of triangle `t` closest to `p` (exact, handles degenerate triangles).
#[inline]
pub fn closest_point_on_triangle(p: [f64; 3], t: &[[f64; 3]; 3]) -> [f64; 3] {
    closest_point_on_triangle_region(p, t).0
}

/// Where on a triangle its closest point to a query lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TriangleRegion {
    /// Inside the triangle (or anywhere on a degenerate one).
    Inside,
    /// On corner `k` (0, 1, 2 in the triangle's order).
    Corner(u8),
    /// On the edge from corner `k` to corner `k + 1` (mod 3), between its ends.
    Edge(u8),
}

/// [`closest_point_on_triangle`], and which part of the triangle (corner, edge, inside) the
/// point lies on — the same point, by the same arithmetic.
#[inline]
pub fn closest_point_on_triangle_region(
    p: [f64; 3],
    t: &[[f64; 3]; 3],
) -> ([f64; 3], TriangleRegion) {
    use TriangleRegion::{Corner, Edge, Inside};
    let [a, b, c] = *t;
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Corner(0));
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Corner(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let den = d1 - d3;
        let v = if den > 0.0 { d1 / den } else { 0.0 };
        return (add(a, scale(ab, v)), Edge(0));
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Corner(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let den = d2 - d6;
        let w = if den > 0.0 { d2 / den } else { 0.0 };
        return (add(a, scale(ac, w)), Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let den = (d4 - d3) + (d5 - d6);
        let w = if den > 0.0 { (d4 - d3) / den } else { 0.0 };
        return (add(b, scale(sub(c, b), w)), Edge(1));
    }
    let den = va + vb + vc;
    if !(den > 0.0) {
        // Degenerate triangle: the best of its three edges.
        let mut best = a;
        let mut bd = f64::INFINITY;
        for (u, v) in [(a, b), (b, c), (c, a)] {
            let e = sub(v, u);
            let ee = dot(e, e);
            let s = if ee > 0.0 {
                (dot(sub(p, u), e) / ee).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = add(u, scale(e, s));
            let d = sub(q, p);
            if dot(d, d) < bd {
                bd = dot(d, d);
                best = q;
            }
        }
        return (best, Inside);
    }
    let v = vb / den;
    let w = vc / den;
    (add(a, add(scale(ab, v), scale(ac, w))), Inside)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(p: [f64; 3], tris: &[[[f64; 3]; 3]]) -> f64 {
        brute_lowest(p, tris, f64::INFINITY).map_or(f64::INFINITY, |b| b.1)
    }

    /// A level-3 icosphere, its tree and its triangles' corners.
    fn icosphere_tree() -> (crate::mesh::TriangleSoup, Bvh, Vec<[[f64; 3]; 3]>) {
        let s = crate::mesh::shapes::icosphere(3);
        let bvh = Bvh::new(&s.positions, &s.triangles);
        let all = s
            .triangles
            .iter()
            .map(|t| t.map(|i| s.positions[i as usize]))
            .collect();
        (s, bvh, all)
    }

    #[test]
    fn regions_name_the_part_of_the_triangle_the_point_is_on() {
        use TriangleRegion::{Corner, Edge, Inside};
        let t = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let region = |p| closest_point_on_triangle_region(p, &t).1;
        assert_eq!(region([0.2, 0.2, 5.0]), Inside);
        assert_eq!(region([-1.0, -1.0, 0.0]), Corner(0));
        assert_eq!(region([2.0, -0.1, 0.0]), Corner(1));
        assert_eq!(region([-0.1, 2.0, 0.3]), Corner(2));
        assert_eq!(region([0.5, -3.0, 1.0]), Edge(0));
        assert_eq!(region([1.0, 1.0, 0.0]), Edge(1));
        assert_eq!(region([-2.0, 0.5, 0.0]), Edge(2));
        for p in [
            [0.2, 0.2, 5.0],
            [1.0, 1.0, 0.0],
            [-2.0, 0.5, 0.0],
            [2.0, -0.1, 0.0],
        ] {
            assert_eq!(
                closest_point_on_triangle_region(p, &t).0,
                closest_point_on_triangle(p, &t)
            );
        }
    }

    #[test]
    fn closest_point_regions() {
        let t = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let q = closest_point_on_triangle([0.2, 0.2, 5.0], &t);
        assert!((q[0] - 0.2).abs() < 1e-12 && (q[1] - 0.2).abs() < 1e-12 && q[2] == 0.0);
        assert_eq!(closest_point_on_triangle([-1.0, -1.0, 0.0], &t), t[0]);
        assert_eq!(closest_point_on_triangle([2.0, -0.1, 0.0], &t), t[1]);
        let q = closest_point_on_triangle([1.0, 1.0, 0.0], &t);
        assert!((q[0] - 0.5).abs() < 1e-12 && (q[1] - 0.5).abs() < 1e-12);
        let q = closest_point_on_triangle([0.5, -3.0, 1.0], &t);
        assert!((q[0] - 0.5).abs() < 1e-12 && q[1].abs() < 1e-12 && q[2] == 0.0);
        // Degenerate (collinear) triangle.
        let d = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let q = closest_point_on_triangle([1.5, 1.0, 0.0], &d);
        assert!((q[0] - 1.5).abs() < 1e-12 && q[1].abs() < 1e-12);
    }

    #[test]
    fn parallel_build_is_the_sequential_one() {
        let big = crate::mesh::shapes::icosphere(5);
        let cases = [0, 1, 3]
            .map(crate::mesh::shapes::icosphere)
            .into_iter()
            .map(|s| (s.positions, s.triangles))
            .chain([20480, 20479, 13333, 4097, 5].map(|k| {
                let mut t = big.triangles.clone();
                t.truncate(k);
                // An index out of range: skipped by both.
                t.push([0, 1, u32::MAX]);
                (big.positions.clone(), t)
            }));
        for (positions, triangles) in cases {
            let a = Bvh::new(&positions, &triangles);
            let b = Bvh::new_sequential(&positions, &triangles);
            assert_eq!(a.order, b.order);
            assert_eq!(a.tris, b.tris);
            assert_eq!(a.nodes.len(), b.nodes.len());
            for (x, y) in a.nodes.iter().zip(&b.nodes) {
                assert_eq!(
                    (x.lo, x.hi, x.start, x.count),
                    (y.lo, y.hi, y.start, y.count)
                );
            }
        }
        assert!(Bvh::new(&[], &[]).nodes.len() == 1);
    }

    #[test]
    fn bvh_matches_brute_force() {
        let (_, bvh, all) = icosphere_tree();
        let mut unit = crate::mesh::tests::uniform(12345);
        let mut rnd = || unit() * 4.0 - 2.0;
        for _ in 0..300 {
            let p = [rnd(), rnd(), rnd()];
            let c = bvh.closest(p).unwrap();
            assert!((c.distance_squared - brute(p, &all)).abs() < 1e-12);
        }
        assert!(Bvh::new(&[], &[]).closest([0.0; 3]).is_none());
        // Below a bound: the closest point when it is strictly under the bound, else none.
        for _ in 0..300 {
            let p = [rnd(), rnd(), rnd()];
            let c = bvh.closest(p).unwrap();
            let below = bvh
                .closest_below(p, c.distance_squared * 1.01 + 1e-15)
                .unwrap();
            assert_eq!(below.distance_squared, c.distance_squared);
            assert_eq!(below.triangle, c.triangle);
            assert!(bvh.closest_below(p, c.distance_squared).is_none());
            let anywhere = bvh.closest_below(p, f64::INFINITY).unwrap();
            assert_eq!(anywhere.distance_squared, c.distance_squared);
        }
        assert!(Bvh::new(&[], &[]).closest_below([0.0; 3], 1.0).is_none());
        for _ in 0..300 {
            let p = [rnd(), rnd(), rnd()];
            let d = brute(p, &all);
            assert!(bvh.any_within(p, d * 1.0001 + 1e-12));
            assert!(!bvh.any_within(p, d * 0.9999));
        }
    }

    /// Brute force: the lowest-index triangle among those strictly below `bound` at the
    /// smallest distance.
    fn brute_lowest(p: [f64; 3], tris: &[[[f64; 3]; 3]], bound: f64) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for (i, t) in tris.iter().enumerate() {
            let d = sub(closest_point_on_triangle(p, t), p);
            let d2 = dot(d, d);
            if d2 < best.map_or(bound, |b| b.1) {
                best = Some((i, d2));
            }
        }
        best
    }

    #[test]
    fn near_sets_answer_as_the_tree_with_the_lowest_index_on_ties() {
        let (s, bvh, all) = icosphere_tree();
        let tris = &s.triangles;
        let mut unit = crate::mesh::tests::uniform(24680);
        let mut covered = 0;
        for k in 0..400 {
            // A centre near the sphere, queries around it, bounds from tight to loose.
            let c = [unit() * 2.4 - 1.2, unit() * 2.4 - 1.2, unit() * 2.4 - 1.2];
            let mut set = NearSet::default();
            assert!(bvh.near_into(c, 0.1 + 0.4 * unit(), usize::MAX, &mut set));
            for _ in 0..8 {
                let p = [0, 1, 2].map(|i| c[i] + 0.3 * (unit() - 0.5));
                let exact = bvh.closest(p).unwrap().distance_squared;
                let bound = if k % 3 == 0 {
                    f64::INFINITY
                } else {
                    exact * (1.0 + 3.0 * unit()) + 1e-12
                };
                let lowest = bvh.closest_below_lowest(p, bound);
                // The lowest-index rule changes which triangle, never the distance.
                let tree = bvh.closest_below(p, bound);
                assert_eq!(
                    lowest.map(|c| c.distance_squared),
                    tree.map(|c| c.distance_squared)
                );
                assert_eq!(
                    lowest.map(|c| (c.triangle, c.distance_squared)),
                    brute_lowest(p, &all, bound)
                );
                if set.covers(p, bound) {
                    covered += 1;
                    assert_eq!(bvh.closest_below_in(&set, p, bound), lowest, "query {k}");
                }
            }
        }
        assert!(covered > 200, "only {covered} queries covered");
        // Ties: straight out from a vertex, every face around it is equally near (its closest
        // point is the vertex itself); the lowest index wins, in the tree and in a set.
        let v = 7usize;
        let out = [0, 1, 2].map(|i| s.positions[v][i] * 1.05);
        let around: Vec<usize> = (0..tris.len())
            .filter(|&t| tris[t].contains(&(v as u32)))
            .collect();
        assert!(around.len() >= 5);
        let lowest = bvh.closest_below_lowest(out, f64::INFINITY).unwrap();
        assert_eq!(lowest.triangle, around[0]);
        assert_eq!(lowest.point, s.positions[v]);
        let mut set = NearSet::default();
        assert!(bvh.near_into(s.positions[v], 0.5, usize::MAX, &mut set));
        assert!(set.covers(out, lowest.distance_squared * 1.01));
        assert_eq!(
            bvh.closest_below_in(&set, out, lowest.distance_squared * 1.01)
                .unwrap()
                .triangle,
            around[0]
        );
        // Nothing strictly below the smallest distance, and an empty set finds nothing.
        assert!(
            bvh.closest_below_lowest(out, lowest.distance_squared)
                .is_none()
        );
        assert!(
            bvh.closest_below_in(&set, out, lowest.distance_squared)
                .is_none()
        );
        // A set of more triangles than allowed is refused and then covers nothing.
        let mut capped = NearSet::default();
        assert!(bvh.near_into(s.positions[v], 0.5, set.len(), &mut capped));
        assert_eq!(capped.len(), set.len());
        assert!(!bvh.near_into(s.positions[v], 0.5, set.len() - 1, &mut capped));
        assert!(capped.is_empty() && !capped.covers(s.positions[v], 0.0));
        let empty = Bvh::new(&[], &[]);
        assert!(empty.near_into([0.0; 3], 1.0, 0, &mut capped) && capped.is_empty());
        assert!(empty.closest_below_lowest([0.0; 3], 1.0).is_none());
    }
}
