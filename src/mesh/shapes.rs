//! Procedural closed meshes: test fixtures, benchmarks and the embedded default inputs.

use super::soup::TriangleSoup;
use super::trimesh::{TriMesh, norm, scale};
use std::collections::HashMap;

/// Tetrahedron (the smallest closed triangle mesh), counter-clockwise from outside.
pub fn tetrahedron() -> TriangleSoup {
    TriangleSoup::new(
        vec![
            [1.0, 1.0, 1.0],
            [1.0, -1.0, -1.0],
            [-1.0, 1.0, -1.0],
            [-1.0, -1.0, 1.0],
        ],
        vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]],
    )
}

/// Octahedron with unit circumradius.
pub fn octahedron() -> TriangleSoup {
    TriangleSoup::new(
        vec![
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ],
        vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ],
    )
}

/// Unit icosahedron subdivided `level` times with vertices projected to the unit sphere
/// (`10 * 4^level + 2` vertices).
pub fn icosphere(level: u32) -> TriangleSoup {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut pos: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    for p in &mut pos {
        *p = scale(*p, 1.0 / norm(*p));
    }
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let (p2, t2) = midpoint_subdivide(&pos, &tris);
        pos = p2;
        tris = t2;
        for p in &mut pos {
            *p = scale(*p, 1.0 / norm(*p));
        }
    }
    TriangleSoup::new(pos, tris)
}

/// A torus of radii `big` and `small` around the z axis, `nu × nv` vertices.
pub fn torus(big: f64, small: f64, nu: usize, nv: usize) -> TriangleSoup {
    let (nu, nv) = (nu.max(3), nv.max(3));
    let mut pos = Vec::with_capacity(nu * nv);
    for i in 0..nu {
        let u = i as f64 / nu as f64 * std::f64::consts::TAU;
        for j in 0..nv {
            let v = j as f64 / nv as f64 * std::f64::consts::TAU;
            let r = big + small * v.cos();
            pos.push([r * u.cos(), r * u.sin(), small * v.sin()]);
        }
    }
    let id = |i: usize, j: usize| ((i % nu) * nv + (j % nv)) as u32;
    let mut tris = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    TriangleSoup::new(pos, tris)
}

/// One step of midpoint (1-to-4) subdivision of an indexed triangle list. The original
/// vertices keep their indices; edge midpoints follow.
pub fn midpoint_subdivide(pos: &[[f64; 3]], tris: &[[u32; 3]]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let (pos, tris, _) = midpoint_subdivide_with_parents(pos, tris);
    (pos, tris)
}

/// [`midpoint_subdivide`], also returning the edge `(a, b)` (`a < b`) each new vertex is the
/// midpoint of (the `k`-th new vertex, index `pos.len() + k`, is the midpoint of `parents[k]`).
#[allow(clippy::type_complexity)]
pub fn midpoint_subdivide_with_parents(
    pos: &[[f64; 3]],
    tris: &[[u32; 3]],
) -> (Vec<[f64; 3]>, Vec<[u32; 3]>, Vec<(u32, u32)>) {
    let mut pos = pos.to_vec();
    let mut parents: Vec<(u32, u32)> = Vec::with_capacity(tris.len() * 3 / 2);
    let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(tris.len() * 3 / 2);
    let mut out = Vec::with_capacity(tris.len() * 4);
    for &[a, b, c] in tris {
        let mut m = |x: u32, y: u32| -> u32 {
            let key = (x.min(y), x.max(y));
            *mid.entry(key).or_insert_with(|| {
                parents.push(key);
                let (p, q) = (pos[x as usize], pos[y as usize]);
                pos.push([
                    (p[0] + q[0]) / 2.0,
                    (p[1] + q[1]) / 2.0,
                    (p[2] + q[2]) / 2.0,
                ]);
                (pos.len() - 1) as u32
            })
        };
        let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
        out.push([a, ab, ca]);
        out.push([ab, b, bc]);
        out.push([ca, bc, c]);
        out.push([ab, bc, ca]);
    }
    (pos, out, parents)
}

/// Midpoint subdivision of a mesh, `levels` times (each level multiplies faces by 4).
pub fn subdivide_soup(mesh: &TriMesh, levels: u32) -> TriangleSoup {
    let mut pos = mesh.positions().to_vec();
    let mut tris = mesh.face_indices();
    for _ in 0..levels {
        let (p, t) = midpoint_subdivide(&pos, &tris);
        pos = p;
        tris = t;
    }
    TriangleSoup::new(pos, tris)
}

/// A built-in shape by name (`tetrahedron`, `octahedron`, `sphere`, `torus`, `bitorus`,
/// `cactus`), for `builtin:NAME` mesh arguments.
pub fn builtin(name: &str) -> Option<TriangleSoup> {
    Some(match name {
        "tetrahedron" => tetrahedron(),
        "octahedron" => octahedron(),
        "sphere" => icosphere(4),
        "torus" => torus(1.0, 0.4, 64, 24),
        "bitorus" => super::implicit::bitorus(),
        "cactus" => super::implicit::cactus(),
        _ => return None,
    })
}

/// Names accepted by [`builtin`].
pub const BUILTIN_NAMES: &[&str] = &[
    "sphere",
    "torus",
    "bitorus",
    "cactus",
    "tetrahedron",
    "octahedron",
];

/// The shapes `topchart demo` remeshes (genus 2 and genus 0 with five protrusions).
pub const DEMO_NAMES: &[&str] = &["bitorus", "cactus"];
