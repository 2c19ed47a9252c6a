//! Closed triangle meshes of implicit surfaces: marching tetrahedra on a regular grid, then
//! relaxation on the surface. Used for the built-in demo shapes (`bitorus`, `cactus`).
//!
//! The grid's cubes are split into six tetrahedra around the main diagonal (the Freudenthal
//! split, the same in every cube, so neighbouring cubes share their face triangulations); a
//! level set of a function that is nowhere exactly zero on grid points (zeros are nudged to
//! a tiny positive value) is then a closed 2-manifold made of one triangle or one quad per
//! crossed tetrahedron. Triangles are oriented from the grid's integer coordinates (not from
//! the interpolated points, which may coincide), so orientation is exact. Interpolated
//! points close to a grid point make slivers; a few steps of umbrella relaxation, each
//! followed by Newton projection back onto the surface, even them out without changing the
//! connectivity.

use std::collections::HashMap;

use super::soup::TriangleSoup;

/// A scalar function of space whose negative side is the solid.
pub trait Implicit: Sync {
    /// The value at `p` (negative inside, positive outside; roughly a distance).
    fn value(&self, p: [f64; 3]) -> f64;
}

impl<F: Fn([f64; 3]) -> f64 + Sync> Implicit for F {
    fn value(&self, p: [f64; 3]) -> f64 {
        self(p)
    }
}

/// Grid and relaxation settings of [`polygonize`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polygonize {
    /// Lower corner of the sampled box (the surface must lie strictly inside it).
    pub min: [f64; 3],
    /// Upper corner of the sampled box.
    pub max: [f64; 3],
    /// Grid spacing.
    pub spacing: f64,
    /// Relaxation steps after extraction.
    pub relax: usize,
}

/// The six tetrahedra of a cube (corner `k` has offset bits x = k & 1, y = k & 2, z = k & 4),
/// all sharing the diagonal 0–7.
const TETS: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}

/// Gradient by central differences.
fn gradient(f: &dyn Implicit, p: [f64; 3], h: f64) -> [f64; 3] {
    let mut g = [0.0; 3];
    for k in 0..3 {
        let (mut a, mut b) = (p, p);
        a[k] += h;
        b[k] -= h;
        g[k] = (f.value(a) - f.value(b)) / (2.0 * h);
    }
    g
}

/// Moves `p` onto the zero set by Newton steps along the gradient.
fn project(f: &dyn Implicit, mut p: [f64; 3], h: f64) -> [f64; 3] {
    for _ in 0..4 {
        let v = f.value(p);
        let g = gradient(f, p, h);
        let gg = dot(g, g);
        if !(gg > 1e-24) {
            break;
        }
        let step = v / gg;
        p = [p[0] - step * g[0], p[1] - step * g[1], p[2] - step * g[2]];
        if v.abs() < 1e-12 {
            break;
        }
    }
    p
}

/// Triangulates the zero set of `f` inside the box of `opts`. The result is closed and
/// oriented with normals pointing to the positive side, provided `f` is positive on the
/// box's boundary.
pub fn polygonize(f: &dyn Implicit, opts: &Polygonize) -> TriangleSoup {
    let h = opts.spacing;
    let n: [usize; 3] =
        std::array::from_fn(|k| (((opts.max[k] - opts.min[k]) / h).ceil() as usize).max(1) + 1);
    let grid_point = |i: usize, j: usize, k: usize| {
        [
            opts.min[0] + i as f64 * h,
            opts.min[1] + j as f64 * h,
            opts.min[2] + k as f64 * h,
        ]
    };
    let idx = |i: usize, j: usize, k: usize| (k * n[1] + j) * n[0] + i;
    let mut values = vec![0.0f64; n[0] * n[1] * n[2]];
    {
        use rayon::prelude::*;
        values
            .par_chunks_mut(n[0] * n[1])
            .enumerate()
            .for_each(|(k, slab)| {
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        let v = f.value(grid_point(i, j, k));
                        // No grid value is exactly zero, so the level set never passes
                        // through a grid point.
                        slab[j * n[0] + i] = if v == 0.0 || !v.is_finite() { 1e-12 } else { v };
                    }
                }
            });
    }
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut on_edge: HashMap<(usize, usize), u32> = HashMap::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut vertex = |a: usize, b: usize, pa: [f64; 3], pb: [f64; 3], positions: &mut Vec<_>| {
        let key = (a.min(b), a.max(b));
        *on_edge.entry(key).or_insert_with(|| {
            let (va, vb) = (values[a], values[b]);
            let t = (va / (va - vb)).clamp(0.0, 1.0);
            positions.push([
                pa[0] + t * (pb[0] - pa[0]),
                pa[1] + t * (pb[1] - pa[1]),
                pa[2] + t * (pb[2] - pa[2]),
            ]);
            (positions.len() - 1) as u32
        })
    };
    for k in 0..n[2] - 1 {
        for j in 0..n[1] - 1 {
            for i in 0..n[0] - 1 {
                let corner = |c: usize| (i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                for tet in TETS {
                    let g: [(usize, usize, usize); 4] = tet.map(corner);
                    let id = g.map(|(a, b, c)| idx(a, b, c));
                    let inside: Vec<usize> = (0..4).filter(|&q| values[id[q]] < 0.0).collect();
                    if inside.is_empty() || inside.len() == 4 {
                        continue;
                    }
                    let outside: Vec<usize> = (0..4).filter(|&q| values[id[q]] >= 0.0).collect();
                    // Integer coordinates for exact orientation.
                    let gi = g.map(|(a, b, c)| [a as f64, b as f64, c as f64]);
                    let gp = g.map(|(a, b, c)| grid_point(a, b, c));
                    let mid = |a: usize, b: usize| {
                        [
                            (gi[a][0] + gi[b][0]) / 2.0,
                            (gi[a][1] + gi[b][1]) / 2.0,
                            (gi[a][2] + gi[b][2]) / 2.0,
                        ]
                    };
                    let centroid = |qs: &[usize]| {
                        let mut c = [0.0; 3];
                        for &q in qs {
                            for d in 0..3 {
                                c[d] += gi[q][d] / qs.len() as f64;
                            }
                        }
                        c
                    };
                    let outward = sub(centroid(&outside), centroid(&inside));
                    // The crossing polygon as (inside, outside) edges in cyclic order.
                    let cycle: Vec<(usize, usize)> = match (inside.len(), outside.len()) {
                        (1, 3) => outside.iter().map(|&o| (inside[0], o)).collect(),
                        (3, 1) => inside.iter().map(|&q| (q, outside[0])).collect(),
                        _ => {
                            let (a, b) = (inside[0], inside[1]);
                            let (c, d) = (outside[0], outside[1]);
                            vec![(a, c), (a, d), (b, d), (b, c)]
                        }
                    };
                    let m: Vec<[f64; 3]> = cycle.iter().map(|&(a, b)| mid(a, b)).collect();
                    let nrm = cross(sub(m[1], m[0]), sub(m[2], m[0]));
                    let flip = dot(nrm, outward) < 0.0;
                    let vs: Vec<u32> = cycle
                        .iter()
                        .map(|&(a, b)| vertex(id[a], id[b], gp[a], gp[b], &mut positions))
                        .collect();
                    let mut emit = |t: [u32; 3]| {
                        triangles.push(if flip { [t[0], t[2], t[1]] } else { t });
                    };
                    if vs.len() == 3 {
                        emit([vs[0], vs[1], vs[2]]);
                    } else {
                        // Split the quad along its shorter diagonal.
                        let p = |q: usize| positions[vs[q] as usize];
                        if dist2(p(0), p(2)) <= dist2(p(1), p(3)) {
                            emit([vs[0], vs[1], vs[2]]);
                            emit([vs[0], vs[2], vs[3]]);
                        } else {
                            emit([vs[0], vs[1], vs[3]]);
                            emit([vs[1], vs[2], vs[3]]);
                        }
                    }
                }
            }
        }
    }
    relax(f, &mut positions, &triangles, opts.relax, h);
    TriangleSoup::new(positions, triangles)
}

/// Umbrella relaxation (each vertex moves halfway to the mean of its neighbours), each step
/// followed by projection onto the zero set.
fn relax(
    f: &dyn Implicit,
    positions: &mut [[f64; 3]],
    triangles: &[[u32; 3]],
    steps: usize,
    h: f64,
) {
    use rayon::prelude::*;
    let n = positions.len();
    let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in triangles {
        for q in 0..3 {
            let (a, b) = (t[q] as usize, t[(q + 1) % 3]);
            if !nbrs[a].contains(&b) {
                nbrs[a].push(b);
            }
            let (a, b) = (b as usize, t[q]);
            if !nbrs[a].contains(&b) {
                nbrs[a].push(b);
            }
        }
    }
    let eps = h * 1e-3;
    for _ in 0..steps {
        let next: Vec<[f64; 3]> = (0..n)
            .into_par_iter()
            .map(|v| {
                let p = positions[v];
                if nbrs[v].is_empty() {
                    return p;
                }
                let mut c = [0.0; 3];
                for &w in &nbrs[v] {
                    for d in 0..3 {
                        c[d] += positions[w as usize][d];
                    }
                }
                let k = nbrs[v].len() as f64;
                let q = [
                    0.5 * p[0] + 0.5 * c[0] / k,
                    0.5 * p[1] + 0.5 * c[1] / k,
                    0.5 * p[2] + 0.5 * c[2] / k,
                ];
                project(f, q, eps)
            })
            .collect();
        positions.copy_from_slice(&next);
    }
}

/// Polynomial smooth minimum (blend width `k`).
pub fn smooth_min(a: f64, b: f64, k: f64) -> f64 {
    let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
    b + (a - b) * h - k * h * (1.0 - h)
}

/// Signed distance to a capsule (segment `a`–`b`, radius `r`).
pub fn capsule(p: [f64; 3], a: [f64; 3], b: [f64; 3], r: f64) -> f64 {
    let ab = sub(b, a);
    let t = (dot(sub(p, a), ab) / dot(ab, ab)).clamp(0.0, 1.0);
    let q = [a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]];
    dist2(p, q).sqrt() - r
}

/// Signed distance to a torus around the axis through `(cx, cy, 0)` parallel to z.
pub fn torus_z(p: [f64; 3], cx: f64, cy: f64, big: f64, small: f64) -> f64 {
    let ring = ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt() - big;
    (ring * ring + p[2] * p[2]).sqrt() - small
}

/// A genus-2 "bitorus": two tori side by side along x (in the x–y plane), blended where
/// they meet. About 10 000 triangles.
pub fn bitorus() -> TriangleSoup {
    let f = |p: [f64; 3]| {
        smooth_min(
            torus_z(p, -1.0, 0.0, 1.0, 0.38),
            torus_z(p, 1.0, 0.0, 1.0, 0.38),
            0.25,
        )
    };
    polygonize(
        &f,
        &Polygonize {
            min: [-2.6, -1.6, -0.6],
            max: [2.6, 1.6, 0.6],
            spacing: 0.13,
            relax: 8,
        },
    )
}

/// A cactus (y up): a ribbed trunk with three arms bending upwards, blended smoothly; genus
/// 0 with five protrusions. About 12 000 triangles.
pub fn cactus() -> TriangleSoup {
    let f = |p: [f64; 3]| {
        // Eight shallow ribs along the trunk.
        let theta = p[2].atan2(p[0]);
        let rib = 1.0 + 0.05 * (8.0 * theta).cos();
        let trunk = capsule(p, [0.0, -1.3, 0.0], [0.0, 1.35, 0.0], 0.36 * rib);
        let arm = |p: [f64; 3], base: [f64; 3], elbow: [f64; 3], tip: [f64; 3], r: f64| {
            smooth_min(capsule(p, base, elbow, r), capsule(p, elbow, tip, r), 0.1)
        };
        let a1 = arm(
            p,
            [0.0, -0.1, 0.0],
            [0.85, -0.1, 0.0],
            [0.85, 0.85, 0.0],
            0.22,
        );
        let a2 = arm(
            p,
            [0.0, 0.35, 0.0],
            [-0.8, 0.35, 0.0],
            [-0.8, 1.05, 0.0],
            0.2,
        );
        let a3 = arm(
            p,
            [0.0, -0.55, 0.0],
            [0.0, -0.55, 0.75],
            [0.0, 0.15, 0.75],
            0.18,
        );
        smooth_min(smooth_min(smooth_min(trunk, a1, 0.15), a2, 0.15), a3, 0.15)
    };
    polygonize(
        &f,
        &Polygonize {
            min: [-1.2, -1.8, -0.6],
            max: [1.25, 1.85, 1.1],
            spacing: 0.1,
            relax: 8,
        },
    )
}
