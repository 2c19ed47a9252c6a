//! Fill-reducing orderings for the Cholesky factor of a mesh Laplacian: nested dissection
//! by coordinate planes.
//!
//! A surface mesh has small separators: a plane through the middle of a part cuts it along
//! curves of `O(√n)` vertices. Nested dissection numbers such a separator after the two
//! halves it splits, recursively (George 1973), so the factor's fill and flops are those of
//! the separator tree. Planes come from the vertex positions (recursive coordinate
//! bisection at the median), `O(n log n)` with no graph partitioner. Every axis along which
//! the part's bounding box is at least half its longest side is tried, and the smallest
//! separator kept: a minimum vertex cover of the cut edges (König's theorem on a maximum
//! matching; before, one side of the cut: at 776K vertices the factor had 62.9M nonzeros,
//! now 61.5M).
//! Parts of at most [`LEAF_SIZE`] vertices are numbered in breadth-first order.
//!
//! Measured on horse.ply midpoint-subdivided (quiet machine): at 3.1M vertices the factor
//! has 280M nonzeros against approximate minimum degree's 322M and the harmonic field takes
//! 23.9 s instead of 28.5 s (ordering 3.9 s + symbolic analysis 1.3 s, against 4.7 s for
//! AMD's, one-sided separators); at 776K both factors are as sparse (AMD 61.9M) and the field is 4% faster; at 48K AMD's factor
//! is 30% sparser, so below [`COORDINATE_ORDERING_MIN`] AMD is used.

/// Free unknowns from which [`crate::field::solver::DirichletSolver::with_positions`] uses
/// this ordering.
pub const COORDINATE_ORDERING_MIN: usize = 200_000;

/// Parts at most this large are not dissected further.
pub const LEAF_SIZE: usize = 48;

/// The adjacency of a symmetric pattern in compressed-column form with full storage: the
/// neighbours of `v` are the rows of column `v` other than `v` itself.
#[derive(Debug, Clone, Copy)]
pub struct Adjacency<'a> {
    /// Column pointers (`n + 1` entries).
    pub col_ptr: &'a [usize],
    /// Row indices of every column.
    pub row_idx: &'a [usize],
}

/// A fill-reducing ordering of the symmetric matrix `a` (`perm[k]` is the unknown numbered
/// `k`): [`coordinate_nested_dissection`] when `positions` are given (one per unknown) and
/// there are at least [`COORDINATE_ORDERING_MIN`] unknowns, else approximate minimum degree.
/// It depends on the pattern (and positions) only, so for a mesh Laplacian it can be
/// computed before the Dirichlet constraints are chosen and restricted to the free unknowns
/// afterwards ([`crate::field::solver::DirichletSolver`] does that). `None` when faer's
/// minimum degree fails (out of memory).
pub fn fill_ordering(
    a: &crate::field::solver::SymmetricMatrix,
    positions: Option<&[[f64; 3]]>,
) -> Option<Vec<usize>> {
    let m = a.as_faer();
    let n = a.n();
    if let Some(pos) = positions.filter(|p| p.len() == n && n >= COORDINATE_ORDERING_MIN) {
        let sym = m.symbolic();
        return coordinate_nested_dissection(
            pos,
            Adjacency {
                col_ptr: sym.col_ptr(),
                row_idx: sym.row_idx(),
            },
        );
    }
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::sparse::linalg::amd;
    let mut perm = vec![0usize; n];
    let mut inv = vec![0usize; n];
    let req = amd::order_maybe_unsorted_scratch::<usize>(n, a.nnz());
    let mut buf = MemBuffer::try_new(req).ok()?;
    amd::order_maybe_unsorted(
        &mut perm,
        &mut inv,
        m.symbolic(),
        amd::Control::default(),
        MemStack::new(&mut buf),
    )
    .ok()?;
    Some(perm)
}

/// A nested-dissection ordering of the pattern `adj` whose unknown `i` sits at `pos[i]`:
/// `perm[k]` is the unknown numbered `k`, a permutation of `0..n`. `None` when the lengths
/// disagree or a position is not finite.
pub fn coordinate_nested_dissection(pos: &[[f64; 3]], adj: Adjacency<'_>) -> Option<Vec<usize>> {
    let n = adj.col_ptr.len().checked_sub(1)?;
    if pos.len() != n || pos.iter().flatten().any(|x| !x.is_finite()) {
        return None;
    }
    enum Job {
        Part(Vec<usize>),
        Emit(Vec<usize>),
    }
    // part[v]: id of the part v is in (0 once numbered).
    let mut part = vec![1u32; n];
    let mut next_id = 1u32;
    let mut order = Vec::with_capacity(n);
    let mut queue = Vec::new();
    // Scratch for `min_vertex_cover`: local index of a cut vertex (u32::MAX elsewhere).
    let mut slot = vec![u32::MAX; n];
    let mut stack = vec![Job::Part((0..n).collect())];
    while let Some(job) = stack.pop() {
        let mut verts = match job {
            Job::Emit(sep) => {
                for &v in &sep {
                    part[v] = 0;
                }
                order.extend(sep);
                continue;
            }
            Job::Part(v) => v,
        };
        if verts.is_empty() {
            continue;
        }
        let id = part[verts[0]];
        if verts.len() <= LEAF_SIZE {
            // Breadth-first within the leaf (component by component).
            for &s in &verts {
                if part[s] != id {
                    continue;
                }
                part[s] = 0;
                queue.clear();
                queue.push(s);
                let mut head = 0;
                while head < queue.len() {
                    let v = queue[head];
                    head += 1;
                    for &u in &adj.row_idx[adj.col_ptr[v]..adj.col_ptr[v + 1]] {
                        if part[u] == id {
                            part[u] = 0;
                            queue.push(u);
                        }
                    }
                }
                order.extend_from_slice(&queue);
            }
            continue;
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &v in &verts {
            for k in 0..3 {
                lo[k] = lo[k].min(pos[v][k]);
                hi[k] = hi[k].max(pos[v][k]);
            }
        }
        // Every axis whose extent is at least half the longest is tried; the smallest
        // separator wins (either side of the cut edges).
        let longest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0f64, f64::max);
        let mid = verts.len() / 2;
        let mut best: Option<(Vec<usize>, Vec<usize>, Vec<usize>)> = None;
        for axis in 0..3 {
            if !(hi[axis] - lo[axis] >= 0.5 * longest) {
                continue;
            }
            verts.select_nth_unstable_by(mid, |&a, &b| {
                pos[a][axis].total_cmp(&pos[b][axis]).then(a.cmp(&b))
            });
            next_id = next_id.wrapping_add(1).max(1);
            let up_id = next_id;
            next_id = next_id.wrapping_add(1).max(1);
            let low_id = next_id;
            for &v in &verts[mid..] {
                part[v] = up_id;
            }
            for &v in &verts[..mid] {
                part[v] = low_id;
            }
            let touches = |v: usize, other: u32| {
                adj.row_idx[adj.col_ptr[v]..adj.col_ptr[v + 1]]
                    .iter()
                    .any(|&u| part[u] == other)
            };
            let lower_cut: Vec<usize> = verts[..mid]
                .iter()
                .copied()
                .filter(|&v| touches(v, up_id))
                .collect();
            let upper_cut: Vec<usize> = verts[mid..]
                .iter()
                .copied()
                .filter(|&v| touches(v, low_id))
                .collect();
            let sep = min_vertex_cover(adj, &lower_cut, &upper_cut, &part, up_id, &mut slot);
            if best.as_ref().is_some_and(|b| b.2.len() <= sep.len()) {
                for &v in &verts {
                    part[v] = id;
                }
                continue;
            }
            next_id = next_id.wrapping_add(1).max(1);
            let sep_id = next_id;
            for &v in &sep {
                part[v] = sep_id;
            }
            let keep = |v: &usize| part[*v] != sep_id;
            let a: Vec<usize> = verts[..mid].iter().copied().filter(keep).collect();
            let b: Vec<usize> = verts[mid..].iter().copied().filter(keep).collect();
            for &v in &verts {
                part[v] = id;
            }
            best = Some((a, b, sep));
        }
        let Some((below, upper, sep)) = best else {
            // No axis tried (cannot happen with finite positions): number the part as is.
            for &v in &verts {
                part[v] = 0;
            }
            order.extend(verts);
            continue;
        };
        next_id = next_id.wrapping_add(1).max(1);
        for &v in &below {
            part[v] = next_id;
        }
        next_id = next_id.wrapping_add(1).max(1);
        for &v in &upper {
            part[v] = next_id;
        }
        next_id = next_id.wrapping_add(1).max(1);
        for &v in &sep {
            part[v] = next_id;
        }
        stack.push(Job::Emit(sep));
        stack.push(Job::Part(upper));
        stack.push(Job::Part(below));
    }
    Some(order)
}

/// A minimum vertex cover of the cut edges between `lower` and `upper` (the vertices of each
/// half with a neighbour in the other; the upper half's vertices have `part == up_id`):
/// König's theorem on a maximum matching (augmenting paths), so the separator is never
/// larger than either side of the cut and often much smaller. `slot` is `u32::MAX` on entry
/// and exit.
fn min_vertex_cover(
    adj: Adjacency<'_>,
    lower: &[usize],
    upper: &[usize],
    part: &[u32],
    up_id: u32,
    slot: &mut [u32],
) -> Vec<usize> {
    const NONE: u32 = u32::MAX;
    for (j, &w) in upper.iter().enumerate() {
        slot[w] = j as u32;
    }
    // Cut edges from every lower vertex, as upper local indices.
    let mut start = Vec::with_capacity(lower.len() + 1);
    let mut to: Vec<u32> = Vec::new();
    start.push(0);
    for &v in lower {
        for &u in &adj.row_idx[adj.col_ptr[v]..adj.col_ptr[v + 1]] {
            if part[u] == up_id && slot[u] != NONE {
                to.push(slot[u]);
            }
        }
        start.push(to.len());
    }
    for &w in upper {
        slot[w] = NONE;
    }
    let (nl, nu) = (lower.len(), upper.len());
    let mut match_l = vec![NONE; nl];
    let mut match_u = vec![NONE; nu];
    // Greedy start, then one augmenting-path search per unmatched lower vertex.
    for l in 0..nl {
        if let Some(&u) = to[start[l]..start[l + 1]]
            .iter()
            .find(|&&u| match_u[u as usize] == NONE)
        {
            match_l[l] = u;
            match_u[u as usize] = l as u32;
        }
    }
    let mut seen = vec![0u32; nu];
    let mut from = vec![NONE; nu];
    let mut stamp = 0u32;
    let mut dfs: Vec<(u32, usize)> = Vec::new();
    for l0 in 0..nl {
        if match_l[l0] != NONE {
            continue;
        }
        stamp += 1;
        dfs.clear();
        dfs.push((l0 as u32, start[l0]));
        let mut found = None;
        while let Some(top) = dfs.last_mut() {
            let l = top.0 as usize;
            if top.1 == start[l + 1] {
                dfs.pop();
                continue;
            }
            let u = to[top.1] as usize;
            top.1 += 1;
            if seen[u] == stamp {
                continue;
            }
            seen[u] = stamp;
            from[u] = l as u32;
            match match_u[u] {
                NONE => {
                    found = Some(u);
                    break;
                }
                m => dfs.push((m, start[m as usize])),
            }
        }
        // Flip the path's edges.
        let mut cur = found;
        while let Some(u) = cur {
            let l = from[u] as usize;
            let prev = match_l[l];
            match_l[l] = u as u32;
            match_u[u] = l as u32;
            cur = (l != l0).then_some(prev as usize);
        }
    }
    // König: Z = what alternating paths reach from unmatched lower vertices; the cover is
    // the lower vertices outside Z and the upper ones inside.
    let mut in_z_l = vec![false; nl];
    let mut in_z_u = vec![false; nu];
    let mut queue: Vec<usize> = (0..nl).filter(|&l| match_l[l] == NONE).collect();
    for &l in &queue {
        in_z_l[l] = true;
    }
    while let Some(l) = queue.pop() {
        for &u in &to[start[l]..start[l + 1]] {
            let u = u as usize;
            if !in_z_u[u] {
                in_z_u[u] = true;
                let m = match_u[u];
                if m != NONE && !in_z_l[m as usize] {
                    in_z_l[m as usize] = true;
                    queue.push(m as usize);
                }
            }
        }
    }
    let mut cover: Vec<usize> = (0..nl).filter(|&l| !in_z_l[l]).map(|l| lower[l]).collect();
    cover.extend((0..nu).filter(|&u| in_z_u[u]).map(|u| upper[u]));
    cover
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::solver::{Cholesky, SymmetricMatrix};

    /// A wavy `nx × ny` grid in space (a surface patch) and its 5-point Laplacian plus a
    /// small shift (positive definite).
    fn patch(nx: usize, ny: usize) -> (Vec<[f64; 3]>, SymmetricMatrix) {
        let id = |x: usize, y: usize| y * nx + x;
        let pos = (0..ny)
            .flat_map(|y| {
                (0..nx).map(move |x| {
                    let (u, v) = (x as f64, y as f64);
                    [u, v, 3.0 * (0.2 * u).sin() * (0.15 * v).cos()]
                })
            })
            .collect();
        let mut e = Vec::new();
        for y in 0..ny {
            for x in 0..nx {
                if x + 1 < nx {
                    e.push((id(x, y), id(x + 1, y), 1.0));
                }
                if y + 1 < ny {
                    e.push((id(x, y), id(x, y + 1), 1.0));
                }
            }
        }
        let l = SymmetricMatrix::from_laplacian_edges(nx * ny, &e).expect("laplacian");
        let l = l.add_diagonal(&vec![1e-3; nx * ny]).expect("shift");
        (pos, l)
    }

    #[test]
    fn ordering_is_a_permutation_ending_with_a_separator_and_solves_alike() {
        let (nx, ny) = (90, 70);
        let n = nx * ny;
        let (pos, l) = patch(nx, ny);
        let (c, r, _) = l.parts();
        let adj = Adjacency {
            col_ptr: c,
            row_idx: r,
        };
        let p = coordinate_nested_dissection(&pos, adj).expect("ordering");
        let mut seen = vec![false; n];
        assert_eq!(p.len(), n);
        assert!(p.iter().all(|&i| !std::mem::replace(&mut seen[i], true)));
        // The last column numbered (the top separator, one grid line across the long side)
        // disconnects the grid.
        let top: std::collections::HashSet<usize> = p[n - ny..].iter().copied().collect();
        let first = (0..n).find(|v| !top.contains(v)).unwrap_or(0);
        let mut mark = vec![false; n];
        let mut stack = vec![first];
        mark[first] = true;
        let mut count = 0;
        while let Some(v) = stack.pop() {
            count += 1;
            for &u in &r[c[v]..c[v + 1]] {
                if !mark[u] && !top.contains(&u) {
                    mark[u] = true;
                    stack.push(u);
                }
            }
        }
        assert!(count < n - ny, "the last {ny} vertices do not separate");
        // Same solution as with minimum degree.
        let b: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
        let x = Cholesky::factor_ordered(l.clone(), &p)
            .expect("factor")
            .solve(&b)
            .expect("solve");
        let y = Cholesky::factor(&l)
            .expect("factor")
            .solve(&b)
            .expect("solve");
        let d = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let m = y.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(d <= 1e-9 * m, "differs by {d} (max {m})");
    }

    #[test]
    fn bad_positions_and_tiny_patterns() {
        let (pos, l) = patch(4, 3);
        let (c, r, _) = l.parts();
        let adj = Adjacency {
            col_ptr: c,
            row_idx: r,
        };
        assert_eq!(coordinate_nested_dissection(&pos[..5], adj), None);
        let mut nan = pos.clone();
        nan[2][1] = f64::NAN;
        assert_eq!(coordinate_nested_dissection(&nan, adj), None);
        let mut p = coordinate_nested_dissection(&pos, adj).expect("ordering");
        p.sort_unstable();
        assert_eq!(p, (0..12).collect::<Vec<_>>());
    }
}
