//! The `pipeline` fuzz target's decoding and run, shared by `fuzz/fuzz_targets/pipeline.rs`
//! and the regression tests replaying its inputs (`tests/fuzz_regressions.rs`).
//!
//! Runs the whole library pipeline (validation, field, topology, layout, quad meshing) on
//! tiny meshes. Errors are fine; a panic, hang or huge allocation is a bug.
//!
//! Input: byte 0 picks the mode. Even: a raw soup (4–16 vertices on a small integer grid,
//! triangles from the following bytes) — mostly invalid, which exercises validation. Odd: a
//! small closed base shape (tetrahedron, octahedron, icosphere, thin torus) changed by a
//! sequence of 4-byte operations — move a vertex, flip an edge, split a face — which keeps it
//! closed but makes needles, folds and near-coincident vertices. The last bytes choose the
//! field, extrema, a, b, d and the quad count.
#![allow(dead_code)]

use topchart::field::{Anchor, FieldKind, FieldOptions};
use topchart::mesh::{TriMesh, TriangleSoup, shapes};
use topchart::pipeline::FieldConfig;

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }
    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

fn raw_soup(b: &mut Bytes) -> TriangleSoup {
    let n = 4 + (b.u8() % 13) as usize;
    let positions = (0..n)
        .map(|_| [0; 3].map(|_: i32| (b.u8() as i8) as f64 / 16.0))
        .collect();
    let nt = (b.u8() % 33) as usize;
    let triangles = (0..nt)
        .map(|_| [0; 3].map(|_: i32| (b.u8() % (n as u8 + 2)) as u32))
        .collect();
    TriangleSoup::new(positions, triangles)
}

fn structured_soup(b: &mut Bytes) -> TriangleSoup {
    let mut s = match b.u8() % 5 {
        0 => shapes::tetrahedron(),
        1 => shapes::octahedron(),
        2 => shapes::icosphere(1),
        3 => shapes::icosphere(2),
        _ => shapes::torus(
            1.0,
            0.05 + (b.u8() % 8) as f64 * 0.1,
            3 + (b.u8() % 10) as usize,
            3 + (b.u8() % 10) as usize,
        ),
    };
    let ops = b.u8() % 32;
    for _ in 0..ops {
        if b.is_empty() {
            break;
        }
        let (op, x, y, z) = (b.u8(), b.u8(), b.u8(), b.u8());
        let nv = s.positions.len();
        let nt = s.triangles.len();
        match op % 3 {
            0 => {
                let v = op as usize * 7 % nv;
                let p = &mut s.positions[v];
                p[0] += (x as i8) as f64 / 128.0;
                p[1] += (y as i8) as f64 / 128.0;
                p[2] += (z as i8) as f64 / 128.0;
            }
            1 => {
                // Flip edge k of face f with its twin (if any): (a,b,c),(b,a,d) -> (a,d,c),(d,b,c).
                let f = (x as usize * 256 + y as usize) % nt;
                let k = z as usize % 3;
                let t = s.triangles[f];
                let (a, bb, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                if let Some(g) = (0..nt).find(|&g| {
                    let u = s.triangles[g];
                    (0..3).any(|j| u[j] == bb && u[(j + 1) % 3] == a)
                }) {
                    let u = s.triangles[g];
                    let j = (0..3)
                        .find(|&j| u[j] == bb && u[(j + 1) % 3] == a)
                        .unwrap_or(0);
                    let d = u[(j + 2) % 3];
                    s.triangles[f] = [a, d, c];
                    s.triangles[g] = [d, bb, c];
                }
            }
            _ => {
                // Split face f at barycentric weights (x, y, z) (+1 so none is zero).
                let f = op as usize * 13 % nt;
                let t = s.triangles[f];
                let w = [x as f64 + 1.0, y as f64 + 1.0, z as f64 + 1.0];
                let sum = w[0] + w[1] + w[2];
                let p = (0..3).fold([0.0; 3], |acc, i| {
                    let q = s.positions[t[i] as usize];
                    [
                        acc[0] + q[0] * w[i] / sum,
                        acc[1] + q[1] * w[i] / sum,
                        acc[2] + q[2] * w[i] / sum,
                    ]
                });
                s.positions.push(p);
                let m = (s.positions.len() - 1) as u32;
                s.triangles[f] = [t[0], t[1], m];
                s.triangles.push([t[1], t[2], m]);
                s.triangles.push([t[2], t[0], m]);
            }
        }
    }
    TriangleSoup::new(s.positions, s.triangles)
}

/// Runs one input; returns how far it got (0 invalid mesh, 1 field/topology failed, 2 layout
/// failed, 3 quad meshing ran).
pub fn run(data: &[u8]) -> u32 {
    let mut b = Bytes(data);
    let mode = b.u8();
    let soup = if mode % 2 == 0 {
        raw_soup(&mut b)
    } else {
        structured_soup(&mut b)
    };
    let _ = topchart::mesh::soup_stats(&soup);
    let Ok((mesh, _)) = TriMesh::from_soup(&soup) else {
        return 0;
    };
    let n = mesh.vertex_count();
    let mut field = FieldOptions::default();
    let k = b.u8();
    match k % 5 {
        0 | 1 => {
            let nmax = 1 + (b.u8() % 3) as usize;
            let nmin = 1 + (b.u8() % 3) as usize;
            field.maxima = (0..nmax)
                .map(|_| Anchor::Vertex(b.u8() as usize % (n + 1)))
                .collect();
            field.minima = (0..nmin)
                .map(|_| Anchor::Vertex(b.u8() as usize % (n + 1)))
                .collect();
        }
        2 => {}
        3 => {
            field.kind = FieldKind::Height([
                (b.u8() as i8) as f64,
                (b.u8() as i8) as f64,
                (b.u8() as i8) as f64,
            ])
        }
        _ => field.kind = FieldKind::Eigen((b.u8() % 4) as usize),
    }
    if k & 0x80 != 0 {
        field.kind = FieldKind::Biharmonic;
    }
    let cfg = FieldConfig {
        field,
        persistence: if k & 0x40 != 0 { Some(0.0) } else { None },
    };
    let Ok(topo) = topchart::pipeline::topology(&mesh, &cfg) else {
        return 1;
    };
    let mut lopts = topchart::chart::LayoutOptions::default();
    lopts.contours.a = 1.0 + (b.u8() % 49) as f64;
    lopts.contours.b = 51.0 + (b.u8() % 48) as f64;
    lopts.d = 0.5 + (b.u8() % 16) as f64 * 0.5;
    let Ok(layout) = topchart::chart::build_layout(&mesh, &topo, &lopts) else {
        return 2;
    };
    let qopts = topchart::quad::QuadOptions {
        density: topchart::quad::Density::Quads(20 + b.u8() as usize * 4),
        ..Default::default()
    };
    let _ = topchart::quad::quadrangulate(&layout, &qopts);
    3
}
