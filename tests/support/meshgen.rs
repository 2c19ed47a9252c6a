//! Generated closed meshes of a chosen genus for property tests.
//!
//! A mesh is the boundary of a tube of radius `ρ` (varying per segment) around a planar graph
//! whose cycle rank is the requested genus: the edges of a random polyomino of `g` unit cells
//! (a simply connected union of cells has `E - V + 1 = g`), plus a few dangling arms that make
//! protrusion tips (they do not change the genus). Genus 0 is a random tree of arms. The tube
//! is the zero set of `F(p) = min_segments(dist(p, segment) - ρ(t))`, sampled on a grid and
//! triangulated by marching tetrahedra on the Freudenthal (Kuhn) decomposition of every cube,
//! which is a simplicial complex, so the surface is closed and manifold. Grid values near zero
//! are pushed away from it, so every triangle has positive area. The result is validated with
//! `TriMesh::from_soup` and its genus checked; a grid that is too coarse to resolve the
//! topology is refined and retried.
//!
//! Then, all reproducible from the seed: a smooth bend (a small diffeomorphism), a random
//! rotation and anisotropic scaling, vertex jitter, needle triangles (vertices pulled towards a
//! neighbour), and random edge flips. Every geometric move is accepted only when no incident
//! triangle turns over or becomes nearly degenerate, and flips keep the triangulation valid
//! (no duplicate edge, valence >= 3), so the result always validates.
#![allow(dead_code)]

use std::collections::HashMap;

use topchart::mesh::{TriMesh, TriangleSoup};

/// splitmix64.
#[derive(Clone, Debug)]
pub struct GenRng(pub u64);

impl GenRng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
    /// True with probability p.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    /// A uniformly random unit vector.
    pub fn direction(&mut self) -> [f64; 3] {
        loop {
            let v = [
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            ];
            let n = norm(v);
            if n > 0.1 && n <= 1.0 {
                return [v[0] / n, v[1] / n, v[2] / n];
            }
        }
    }
}

/// What to generate.
#[derive(Clone, Debug)]
pub struct GenOptions {
    /// Genus 0..=5 (more works but gets big).
    pub genus: usize,
    /// Grid cells per tube radius (about 1.5 coarse .. 4 fine).
    pub cells_per_radius: f64,
    /// Dangling arms (protrusions).
    pub arms: usize,
    /// Smooth bend amplitude (fraction of the cell size; 0 keeps the graph planar).
    pub bend: f64,
    /// Per-axis scale factors applied after a random rotation (anisotropic scaling).
    pub scale: [f64; 3],
    /// Vertex jitter as a fraction of the local shortest edge.
    pub jitter: f64,
    /// Fraction of vertices pulled towards a neighbour (needle triangles).
    pub needles: f64,
    /// Flip attempts as a fraction of the edge count.
    pub flips: f64,
}

impl GenOptions {
    /// A clean mesh of genus `g` (no perturbation).
    pub fn clean(genus: usize) -> Self {
        Self {
            genus,
            cells_per_radius: 2.5,
            arms: 0,
            bend: 0.0,
            scale: [1.0; 3],
            jitter: 0.0,
            needles: 0.0,
            flips: 0.0,
        }
    }

    /// Random options of genus `g`.
    pub fn random(rng: &mut GenRng, genus: usize) -> Self {
        let aniso = rng.chance(0.5);
        let s = |rng: &mut GenRng| {
            if aniso {
                rng.range(-1.2, 1.2).exp()
            } else {
                1.0
            }
        };
        Self {
            genus,
            cells_per_radius: rng.range(1.0, if genus >= 3 { 1.5 } else { 2.2 }),
            arms: if rng.chance(0.6) { rng.below(4) } else { 0 },
            bend: if rng.chance(0.5) {
                rng.range(0.0, 0.12)
            } else {
                0.0
            },
            scale: [s(rng), s(rng), s(rng)],
            jitter: if rng.chance(0.6) {
                rng.range(0.0, 0.3)
            } else {
                0.0
            },
            needles: if rng.chance(0.4) {
                rng.range(0.0, 0.08)
            } else {
                0.0
            },
            flips: if rng.chance(0.5) {
                rng.range(0.0, 0.3)
            } else {
                0.0
            },
        }
    }
}

/// A generated mesh with a short description.
pub struct Generated {
    pub soup: TriangleSoup,
    pub mesh: TriMesh,
    pub description: String,
}

type Seg = ([f64; 2], [f64; 2], f64, f64);

/// The graph: segments `(a, b, ρa, ρb)` in the plane z = 0.
fn graph(rng: &mut GenRng, genus: usize, arms: usize) -> Vec<Seg> {
    let mut segs: Vec<Seg> = Vec::new();
    let radius = |rng: &mut GenRng| rng.range(0.2, 0.28);
    // Polyomino of `genus` cells grown from (0, 0).
    let mut cells: Vec<(i32, i32)> = Vec::new();
    if genus > 0 {
        cells.push((0, 0));
        while cells.len() < genus {
            let (x, y) = cells[rng.below(cells.len())];
            let (dx, dy) = [(1, 0), (-1, 0), (0, 1), (0, -1)][rng.below(4)];
            let c = (x + dx, y + dy);
            if cells.contains(&c) {
                continue;
            }
            // Keep the polyomino simply connected: a new cell must not close a ring around an
            // empty cell. With at most 5 cells a hole needs 8, so any growth is fine here; the
            // genus check below catches the rest.
            cells.push(c);
        }
    }
    let mut edges: Vec<((i32, i32), (i32, i32))> = Vec::new();
    for &(x, y) in &cells {
        for e in [
            ((x, y), (x + 1, y)),
            ((x, y + 1), (x + 1, y + 1)),
            ((x, y), (x, y + 1)),
            ((x + 1, y), (x + 1, y + 1)),
        ] {
            if !edges.contains(&e) {
                edges.push(e);
            }
        }
    }
    let mut node_r: HashMap<(i32, i32), f64> = HashMap::new();
    for &(a, b) in &edges {
        for n in [a, b] {
            node_r.entry(n).or_insert_with(|| radius(rng));
        }
        let p = |n: (i32, i32)| [n.0 as f64, n.1 as f64];
        segs.push((p(a), p(b), node_r[&a], node_r[&b]));
    }
    // Arms: from a random graph node (or the origin), pointing away from the graph.
    let n_arms = if genus == 0 { 1 + arms.max(1) } else { arms };
    let nodes: Vec<(i32, i32)> = {
        let mut v: Vec<_> = node_r.keys().copied().collect();
        v.sort();
        v
    };
    let mut centre = [0.0, 0.0];
    for n in &nodes {
        centre[0] += n.0 as f64 / nodes.len() as f64;
        centre[1] += n.1 as f64 / nodes.len() as f64;
    }
    let mut angles: Vec<f64> = Vec::new();
    for _ in 0..n_arms {
        // Directions at least 50 degrees apart so arms do not merge.
        let mut ang = 0.0;
        for _ in 0..50 {
            ang = rng.range(0.0, std::f64::consts::TAU);
            if angles.iter().all(|&a: &f64| {
                let d = (a - ang).rem_euclid(std::f64::consts::TAU);
                d.min(std::f64::consts::TAU - d) > 0.9
            }) {
                break;
            }
        }
        angles.push(ang);
        let dir = [ang.cos(), ang.sin()];
        let (start, r0) = if nodes.is_empty() {
            ([0.0, 0.0], radius(rng) + 0.05)
        } else {
            // The node farthest along `dir` starts the arm.
            let n = *nodes
                .iter()
                .max_by(|a, b| {
                    let da = (a.0 as f64 - centre[0]) * dir[0] + (a.1 as f64 - centre[1]) * dir[1];
                    let db = (b.0 as f64 - centre[0]) * dir[0] + (b.1 as f64 - centre[1]) * dir[1];
                    da.total_cmp(&db)
                })
                .unwrap_or(&(0, 0));
            (
                [n.0 as f64, n.1 as f64],
                node_r.get(&n).copied().unwrap_or(0.25),
            )
        };
        let len = rng.range(0.7, 1.6);
        let end = [start[0] + len * dir[0], start[1] + len * dir[1]];
        segs.push((start, end, r0, rng.range(0.12, 0.3)));
    }
    segs
}

/// `F(p) = min(dist(p, seg) - ρ(t))`.
fn implicit(segs: &[Seg], p: [f64; 3]) -> f64 {
    let mut best = f64::INFINITY;
    for &(a, b, ra, rb) in segs {
        let ab = [b[0] - a[0], b[1] - a[1]];
        let ap = [p[0] - a[0], p[1] - a[1]];
        let l2 = ab[0] * ab[0] + ab[1] * ab[1];
        let t = if l2 > 0.0 {
            ((ap[0] * ab[0] + ap[1] * ab[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = [ap[0] - t * ab[0], ap[1] - t * ab[1], p[2]];
        let v = norm(d) - (ra + t * (rb - ra));
        best = best.min(v);
    }
    best
}

/// Marching tetrahedra of `F` on a grid of spacing `h` over the graph's bounding box.
fn marching_tets(segs: &[Seg], h: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut rmax: f64 = 0.0;
    for &(a, b, ra, rb) in segs {
        for p in [a, b] {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        rmax = rmax.max(ra).max(rb);
    }
    let pad = rmax + 2.0 * h;
    // Offset the grid by an irrational fraction of h so grid planes avoid the symmetric graph.
    let origin = [
        lo[0] - pad + 0.1234 * h,
        lo[1] - pad + 0.3717 * h,
        -pad + 0.2718 * h,
    ];
    let n = [
        ((hi[0] - lo[0] + 2.0 * pad) / h).ceil() as usize + 1,
        ((hi[1] - lo[1] + 2.0 * pad) / h).ceil() as usize + 1,
        ((2.0 * pad) / h).ceil() as usize + 1,
    ];
    let idx = |i: usize, j: usize, k: usize| (k * n[1] + j) * n[0] + i;
    let pos = |i: usize, j: usize, k: usize| {
        [
            origin[0] + i as f64 * h,
            origin[1] + j as f64 * h,
            origin[2] + k as f64 * h,
        ]
    };
    let mut val = vec![0.0; n[0] * n[1] * n[2]];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let mut v = implicit(segs, pos(i, j, k));
                // Keep grid values away from zero: every edge point then lies strictly inside
                // its grid edge and every triangle has positive area.
                let eps = 0.02 * h;
                if v.abs() < eps {
                    v = if v < 0.0 { -eps } else { eps };
                }
                val[idx(i, j, k)] = v;
            }
        }
    }
    let mut verts: Vec<[f64; 3]> = Vec::new();
    let mut vmap: HashMap<(usize, usize), u32> = HashMap::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let corner = |c: usize| [(c & 1), (c >> 1) & 1, (c >> 2) & 1];
    // Freudenthal: the 6 tets [0, e_a, e_a + e_b, 7] over the axis permutations.
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    for k in 0..n[2] - 1 {
        for j in 0..n[1] - 1 {
            for i in 0..n[0] - 1 {
                for p in &perms {
                    let c0 = 0usize;
                    let c1 = 1 << p[0];
                    let c2 = c1 | (1 << p[1]);
                    let tet = [c0, c1, c2, 7];
                    let g: Vec<(usize, [f64; 3], f64)> = tet
                        .iter()
                        .map(|&c| {
                            let o = corner(c);
                            let (a, b, cc) = (i + o[0], j + o[1], k + o[2]);
                            (idx(a, b, cc), pos(a, b, cc), val[idx(a, b, cc)])
                        })
                        .collect();
                    let inside: Vec<usize> = (0..4).filter(|&t| g[t].2 < 0.0).collect();
                    let outside: Vec<usize> = (0..4).filter(|&t| g[t].2 >= 0.0).collect();
                    if inside.is_empty() || outside.is_empty() {
                        continue;
                    }
                    let mut ep = |a: usize, b: usize| -> u32 {
                        let (ga, gb) = (&g[a], &g[b]);
                        let key = (ga.0.min(gb.0), ga.0.max(gb.0));
                        *vmap.entry(key).or_insert_with(|| {
                            let t = ga.2 / (ga.2 - gb.2);
                            verts.push([
                                ga.1[0] + t * (gb.1[0] - ga.1[0]),
                                ga.1[1] + t * (gb.1[1] - ga.1[1]),
                                ga.1[2] + t * (gb.1[2] - ga.1[2]),
                            ]);
                            (verts.len() - 1) as u32
                        })
                    };
                    let mut out_dir = [0.0; 3];
                    for &o in &outside {
                        for (acc, x) in out_dir.iter_mut().zip(g[o].1) {
                            *acc += x / outside.len() as f64;
                        }
                    }
                    for &o in &inside {
                        for (acc, x) in out_dir.iter_mut().zip(g[o].1) {
                            *acc -= x / inside.len() as f64;
                        }
                    }
                    let mut emit = |t: [u32; 3], verts: &Vec<[f64; 3]>| {
                        let nrm = cross(
                            sub(verts[t[1] as usize], verts[t[0] as usize]),
                            sub(verts[t[2] as usize], verts[t[0] as usize]),
                        );
                        if dot(nrm, out_dir) >= 0.0 {
                            tris.push(t);
                        } else {
                            tris.push([t[0], t[2], t[1]]);
                        }
                    };
                    match inside.len() {
                        1 | 3 => {
                            let (apex, others) = if inside.len() == 1 {
                                (inside[0], outside.clone())
                            } else {
                                (outside[0], inside.clone())
                            };
                            let t = [
                                ep(apex, others[0]),
                                ep(apex, others[1]),
                                ep(apex, others[2]),
                            ];
                            emit(t, &verts);
                        }
                        _ => {
                            let (a, b) = (inside[0], inside[1]);
                            let (c, d) = (outside[0], outside[1]);
                            // The cycle ac, ad, bd, bc; split along the shorter diagonal.
                            let q = [ep(a, c), ep(a, d), ep(b, d), ep(b, c)];
                            let d02 = norm(sub(verts[q[0] as usize], verts[q[2] as usize]));
                            let d13 = norm(sub(verts[q[1] as usize], verts[q[3] as usize]));
                            if d02 <= d13 {
                                emit([q[0], q[1], q[2]], &verts);
                                emit([q[0], q[2], q[3]], &verts);
                            } else {
                                emit([q[1], q[2], q[3]], &verts);
                                emit([q[1], q[3], q[0]], &verts);
                            }
                        }
                    }
                }
            }
        }
    }
    (verts, tris)
}

/// Generates a mesh of genus `opts.genus` from `seed`; `Err` only when even fine grids fail.
pub fn generate(seed: u64, opts: &GenOptions) -> Result<Generated, String> {
    let mut rng = GenRng(seed ^ 0x5EED_0000_0000_0000);
    let segs = graph(&mut rng, opts.genus, opts.arms);
    let rmin = segs
        .iter()
        .map(|s| s.2.min(s.3))
        .fold(f64::INFINITY, f64::min);
    let mut cpr = opts.cells_per_radius;
    for attempt in 0..6 {
        let h = rmin / cpr;
        let (mut pos, mut tris) = marching_tets(&segs, h);
        deform(&mut rng, &mut pos, opts);
        let mut local = LocalMesh::new(pos, tris.clone());
        local.perturb(&mut rng, opts);
        (pos, tris) = (local.pos, local.tris);
        let soup = TriangleSoup::new(pos, tris);
        match TriMesh::from_soup(&soup) {
            Ok((mesh, _)) => {
                let genus = (2 - mesh.euler_characteristic()) / 2;
                if genus == opts.genus as i64 {
                    let description = format!(
                        "genus {} arms {} cells/radius {:.2} ({} retries) bend {:.2} scale \
                         [{:.2},{:.2},{:.2}] jitter {:.2} needles {:.3} flips {:.2}: {} vertices",
                        opts.genus,
                        opts.arms,
                        cpr,
                        attempt,
                        opts.bend,
                        opts.scale[0],
                        opts.scale[1],
                        opts.scale[2],
                        opts.jitter,
                        opts.needles,
                        opts.flips,
                        mesh.vertex_count()
                    );
                    return Ok(Generated {
                        soup,
                        mesh,
                        description,
                    });
                }
            }
            Err(e) if attempt == 5 => return Err(e.to_string()),
            Err(_) => {}
        }
        cpr *= 1.3;
    }
    Err(format!("genus {} not reached", opts.genus))
}

/// Smooth bend, random rotation, anisotropic scale.
fn deform(rng: &mut GenRng, pos: &mut [[f64; 3]], opts: &GenOptions) {
    let (k1, k2) = (rng.range(0.5, 1.5), rng.range(0.5, 1.5));
    let (p1, p2) = (rng.range(0.0, 6.3), rng.range(0.0, 6.3));
    // A random rotation from two random directions (Gram-Schmidt).
    let a = rng.direction();
    let mut b = rng.direction();
    let ab = dot(a, b);
    b = [b[0] - ab * a[0], b[1] - ab * a[1], b[2] - ab * a[2]];
    let nb = norm(b).max(1e-9);
    b = [b[0] / nb, b[1] / nb, b[2] / nb];
    let c = cross(a, b);
    for p in pos.iter_mut() {
        // Bend: z += A sin(k1 x + p1) cos(k2 y + p2); |∇| <= A (k1 + k2) < 0.4, a diffeomorphism.
        let z = p[2] + opts.bend * (k1 * p[0] + p1).sin() * (k2 * p[1] + p2).cos();
        let q = [p[0], p[1], z];
        let r = [dot(q, a), dot(q, b), dot(q, c)];
        *p = [
            r[0] * opts.scale[0],
            r[1] * opts.scale[1],
            r[2] * opts.scale[2],
        ];
    }
}

/// A soup with vertex-face incidences and directed edges, for local moves.
struct LocalMesh {
    pos: Vec<[f64; 3]>,
    tris: Vec<[u32; 3]>,
    vf: Vec<Vec<usize>>,
    edges: HashMap<(u32, u32), usize>,
}

impl LocalMesh {
    fn new(pos: Vec<[f64; 3]>, tris: Vec<[u32; 3]>) -> Self {
        let mut vf = vec![Vec::new(); pos.len()];
        let mut edges = HashMap::new();
        for (f, t) in tris.iter().enumerate() {
            for k in 0..3 {
                vf[t[k] as usize].push(f);
                edges.insert((t[k], t[(k + 1) % 3]), f);
            }
        }
        Self {
            pos,
            tris,
            vf,
            edges,
        }
    }

    fn normal(&self, t: [u32; 3]) -> [f64; 3] {
        let p = t.map(|v| self.pos[v as usize]);
        cross(sub(p[1], p[0]), sub(p[2], p[0]))
    }

    /// Triangle quality: twice the area over the longest edge squared (0 degenerate).
    fn quality(&self, t: [u32; 3]) -> f64 {
        let p = t.map(|v| self.pos[v as usize]);
        let m = (0..3)
            .map(|k| norm(sub(p[(k + 1) % 3], p[k])))
            .fold(0.0, f64::max);
        norm(self.normal(t)) / (m * m).max(f64::MIN_POSITIVE)
    }

    /// Moves `v` to `p` unless an incident triangle would turn by more than ~70 degrees or
    /// get a quality below `min_q`.
    fn try_move(&mut self, v: usize, p: [f64; 3], min_q: f64) -> bool {
        let before: Vec<[f64; 3]> = self.vf[v]
            .iter()
            .map(|&f| self.normal(self.tris[f]))
            .collect();
        let old = self.pos[v];
        self.pos[v] = p;
        let ok = self.vf[v].iter().zip(&before).all(|(&f, n0)| {
            let n1 = self.normal(self.tris[f]);
            dot(*n0, n1) > 0.35 * norm(*n0) * norm(n1) && self.quality(self.tris[f]) > min_q
        });
        if !ok {
            self.pos[v] = old;
        }
        ok
    }

    fn perturb(&mut self, rng: &mut GenRng, opts: &GenOptions) {
        let nv = self.pos.len();
        if opts.jitter > 0.0 {
            for v in 0..nv {
                let e = self.shortest_edge(v);
                let d = rng.direction();
                let s = opts.jitter * e * rng.unit();
                let p = self.pos[v];
                self.try_move(v, [p[0] + s * d[0], p[1] + s * d[1], p[2] + s * d[2]], 1e-3);
            }
        }
        let needles = (opts.needles * nv as f64) as usize;
        for _ in 0..needles {
            let v = rng.below(nv);
            let Some(&f) = self.vf[v].first() else {
                continue;
            };
            let t = self.tris[f];
            let w = t[(t.iter().position(|&x| x as usize == v).unwrap_or(0) + 1) % 3] as usize;
            let s = rng.range(0.6, 0.93);
            let (a, b) = (self.pos[v], self.pos[w]);
            let p = [
                a[0] + s * (b[0] - a[0]),
                a[1] + s * (b[1] - a[1]),
                a[2] + s * (b[2] - a[2]),
            ];
            self.try_move(v, p, 1e-4);
        }
        let flips = (opts.flips * self.edges.len() as f64 / 2.0) as usize;
        for _ in 0..flips {
            let f = rng.below(self.tris.len());
            let k = rng.below(3);
            self.try_flip(f, k);
        }
    }

    fn shortest_edge(&self, v: usize) -> f64 {
        let mut m = f64::INFINITY;
        for &f in &self.vf[v] {
            for &w in &self.tris[f] {
                if w as usize != v {
                    m = m.min(norm(sub(self.pos[w as usize], self.pos[v])));
                }
            }
        }
        m
    }

    /// Flips edge `k` of face `f1 = (a, b, c)` with its twin `f2 = (b, a, d)` into
    /// `(a, d, c)` and `(d, b, c)` when that keeps a valid, unfolded triangulation.
    fn try_flip(&mut self, f1: usize, k: usize) -> bool {
        let t1 = self.tris[f1];
        let (a, b, c) = (t1[k], t1[(k + 1) % 3], t1[(k + 2) % 3]);
        let Some(&f2) = self.edges.get(&(b, a)) else {
            return false;
        };
        let t2 = self.tris[f2];
        let Some(j) = (0..3).find(|&j| t2[j] == b && t2[(j + 1) % 3] == a) else {
            return false;
        };
        let d = t2[(j + 2) % 3];
        if c == d || self.edges.contains_key(&(c, d)) || self.edges.contains_key(&(d, c)) {
            return false;
        }
        if self.vf[a as usize].len() <= 3 || self.vf[b as usize].len() <= 3 {
            return false;
        }
        let (n1, n2) = (self.normal([a, d, c]), self.normal([d, b, c]));
        let (o1, o2) = (self.normal(t1), self.normal(t2));
        let o = [o1[0] + o2[0], o1[1] + o2[1], o1[2] + o2[2]];
        let cosang = |x: [f64; 3], y: [f64; 3]| dot(x, y) / (norm(x) * norm(y)).max(1e-300);
        if cosang(n1, n2) < 0.5
            || cosang(n1, o) < 0.5
            || cosang(n2, o) < 0.5
            || self.quality([a, d, c]) < 1e-3
            || self.quality([d, b, c]) < 1e-3
        {
            return false;
        }
        for (x, y) in [(a, b), (b, c), (c, a)] {
            self.edges.remove(&(x, y));
        }
        for (x, y) in [(b, a), (a, d), (d, b)] {
            self.edges.remove(&(x, y));
        }
        self.tris[f1] = [a, d, c];
        self.tris[f2] = [d, b, c];
        for (f, t) in [(f1, self.tris[f1]), (f2, self.tris[f2])] {
            for m in 0..3 {
                self.edges.insert((t[m], t[(m + 1) % 3]), f);
            }
        }
        // Incidences: a loses f2, b loses f1, c gains f2, d gains f1.
        self.vf[a as usize].retain(|&f| f != f2);
        self.vf[b as usize].retain(|&f| f != f1);
        self.vf[c as usize].push(f2);
        self.vf[d as usize].push(f1);
        true
    }
}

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
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
