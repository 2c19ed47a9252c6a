//! Pose families for the layout-equivalence tests (issue 9): near-isometric deformations of a
//! shape and different discretizations of it.
//!
//! - [`creature`]: a generated four-legged animal with a neck and a tail (capsules blended
//!   by smooth minimum), posed by hip, knee, neck and tail angles; every pose is polygonized
//!   afresh by marching tetrahedra, so two grid spacings give two unrelated triangulations.
//! - [`bend`]: Barr's bend of a real mesh along its long axis, restricted to a bending region
//!   (the part before it stays, the part after it turns rigidly): an elongated shape bending
//!   at a "waist"; isometric on the bending axis, stretching at most `|s| κ` off it.
//! - [`decimate`]: the same surface re-triangulated at a lower resolution (shortest-edge
//!   collapses to the edge midpoint, keeping the triangulation a closed manifold and never
//!   flipping a face).

use std::collections::HashMap;

use topchart::mesh::TriangleSoup;
use topchart::mesh::implicit::{Polygonize, capsule, polygonize, smooth_min};

/// A creature pose: angles in radians.
#[derive(Clone, Copy, Debug)]
pub struct Pose {
    /// Hip swing of each leg (front left, front right, back left, back right), forwards.
    pub hips: [f64; 4],
    /// Knee bend of each leg.
    pub knees: [f64; 4],
    /// Neck raise.
    pub neck: f64,
    /// Tail raise.
    pub tail: f64,
}

/// Four poses, from standing to walking with the head down and the tail up.
pub const POSES: [Pose; 4] = [
    Pose {
        hips: [0.0; 4],
        knees: [0.0; 4],
        neck: 0.6,
        tail: -0.3,
    },
    Pose {
        hips: [0.35, -0.3, -0.3, 0.35],
        knees: [0.5, 0.0, 0.0, 0.5],
        neck: 0.3,
        tail: 0.0,
    },
    Pose {
        hips: [-0.3, 0.35, 0.35, -0.3],
        knees: [0.0, 0.6, 0.6, 0.0],
        neck: 0.9,
        tail: 0.4,
    },
    Pose {
        hips: [0.2, 0.2, -0.25, -0.25],
        knees: [0.7, 0.7, 0.3, 0.3],
        neck: 0.0,
        tail: 0.7,
    },
];

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Unit direction in the x–z plane at angle `a` from straight down (`-z`), towards `+x`.
fn down(a: f64, len: f64) -> [f64; 3] {
    [len * a.sin(), 0.0, -len * a.cos()]
}

/// The creature (x forward, z up) in `pose`, polygonized with grid spacing `spacing`
/// (0.07 gives about 9 000 triangles).
pub fn creature(pose: &Pose, spacing: f64) -> TriangleSoup {
    let pose = *pose;
    let f = move |p: [f64; 3]| {
        let body = capsule(p, [-0.75, 0.0, 0.0], [0.75, 0.0, 0.0], 0.36);
        let mut d = body;
        // Not symmetric: hips staggered and legs of different lengths, so that no two
        // saddles of the field are nearly tied (see `LayoutGraph::compare`).
        let hips = [
            [0.62, 0.2, -0.1],
            [0.42, -0.2, -0.1],
            [-0.45, 0.2, -0.1],
            [-0.68, -0.2, -0.1],
        ];
        let thigh = [0.62, 0.52, 0.45, 0.56];
        let shin = [0.55, 0.45, 0.38, 0.5];
        for (k, hip) in hips.iter().enumerate() {
            let knee = add(*hip, down(pose.hips[k], thigh[k]));
            let foot = add(knee, down(pose.hips[k] - pose.knees[k], shin[k]));
            let leg = smooth_min(
                capsule(p, *hip, knee, 0.13),
                capsule(p, knee, foot, 0.11),
                0.05,
            );
            d = smooth_min(d, leg, 0.08);
        }
        let neck_base = [0.7, 0.0, 0.1];
        let head = add(
            neck_base,
            [0.6 * pose.neck.cos(), 0.0, 0.6 * pose.neck.sin()],
        );
        let neck = capsule(p, neck_base, head, 0.16);
        let skull = capsule(p, head, add(head, [0.3, 0.0, -0.05]), 0.17);
        let tail_base = [-0.8, 0.0, 0.05];
        let tail_tip = add(
            tail_base,
            [-0.6 * pose.tail.cos(), 0.0, 0.6 * pose.tail.sin()],
        );
        let tail = capsule(p, tail_base, tail_tip, 0.08);
        smooth_min(
            smooth_min(smooth_min(d, neck, 0.1), skull, 0.06),
            tail,
            0.06,
        )
    };
    polygonize(
        &f,
        &Polygonize {
            min: [-1.8, -0.7, -1.5],
            max: [1.9, 0.7, 1.2],
            spacing,
            relax: 8,
        },
    )
}

/// A pose of the articulated cactus: for each of its three arms, the azimuth of the upper
/// arm around the trunk and the forearm's angle from vertical (radians).
#[derive(Clone, Copy, Debug)]
pub struct CactusPose {
    /// Azimuth of each arm.
    pub azimuth: [f64; 3],
    /// Forearm angle from straight up, towards the outside.
    pub forearm: [f64; 3],
}

/// Four cactus poses: arms up, spread out, swung around the trunk, drooping sideways.
pub const CACTUS_POSES: [CactusPose; 4] = [
    CactusPose {
        azimuth: [0.0, 3.0, 1.5],
        forearm: [0.0, 0.0, 0.0],
    },
    CactusPose {
        azimuth: [0.3, 2.8, 1.9],
        forearm: [0.6, 0.5, 0.4],
    },
    CactusPose {
        azimuth: [-0.4, 3.5, 1.2],
        forearm: [-0.3, 0.8, -0.5],
    },
    CactusPose {
        azimuth: [0.6, 2.6, 2.2],
        forearm: [1.1, 1.0, 0.9],
    },
];

/// An articulated cactus (y up, like `builtin:cactus`): a trunk and three arms at clearly
/// different heights and lengths (so the saddles of its fields are well apart), each an
/// upper arm out from the trunk and a forearm turned by the pose; polygonized with grid
/// spacing `spacing` (0.08 gives about 10 000 triangles).
pub fn cactus(pose: &CactusPose, spacing: f64) -> TriangleSoup {
    let pose = *pose;
    let f = move |p: [f64; 3]| {
        // The trunk reaches further down than up: its foot is clearly the most prominent
        // tip, so the maximum of the default field does not hop between its two ends.
        let trunk = capsule(p, [0.0, -2.0, 0.0], [0.0, 1.35, 0.0], 0.36);
        let mut d = trunk;
        let arms = [
            (-0.1, 0.85, 0.95, 0.22),
            (0.45, 0.75, 0.6, 0.2),
            (-0.65, 0.7, 0.4, 0.18),
        ];
        for (k, &(height, reach, fore, r)) in arms.iter().enumerate() {
            let (az, fa) = (pose.azimuth[k], pose.forearm[k]);
            let out = [az.cos(), 0.0, az.sin()];
            let base = [0.0, height, 0.0];
            let elbow = [reach * out[0], height, reach * out[2]];
            let tip = [
                elbow[0] + fore * fa.sin() * out[0],
                height + fore * fa.cos(),
                elbow[2] + fore * fa.sin() * out[2],
            ];
            let arm = smooth_min(capsule(p, base, elbow, r), capsule(p, elbow, tip, r), 0.1);
            d = smooth_min(d, arm, 0.15);
        }
        d
    };
    polygonize(
        &f,
        &Polygonize {
            min: [-2.2, -2.5, -2.2],
            max: [2.2, 2.0, 2.2],
            spacing,
            relax: 8,
        },
    )
}

/// Barr's bend: the coordinate `along` (0, 1, 2 for x, y, z) is the bending axis, the mesh
/// bends towards `towards` by `angle` radians in total, spread over the bending region
/// `[lo, hi]` (fractions of the extent along the axis); the third axis is the bending
/// axis' normal. Before the region nothing moves, after it the rest turns rigidly.
pub fn bend(
    positions: &[[f64; 3]],
    along: usize,
    towards: usize,
    angle: f64,
    lo: f64,
    hi: f64,
) -> Vec<[f64; 3]> {
    if angle == 0.0 {
        return positions.to_vec();
    }
    let (mut min_t, mut max_t) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut min_s, mut max_s) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in positions {
        min_t = min_t.min(p[along]);
        max_t = max_t.max(p[along]);
        min_s = min_s.min(p[towards]);
        max_s = max_s.max(p[towards]);
    }
    let (t0, t1) = (min_t + lo * (max_t - min_t), min_t + hi * (max_t - min_t));
    let k = angle / (t1 - t0);
    let r = 1.0 / k;
    let s0 = 0.5 * (min_s + max_s);
    positions
        .iter()
        .map(|p| {
            let (t, s) = (p[along], p[towards] - s0);
            let tc = t.clamp(t0, t1);
            let th = k * (tc - t0);
            let mut q = *p;
            // Barr (1984): rotate about the line s = r, t = t0.
            q[along] = t0 - th.sin() * (s - r) + th.cos() * (t - tc);
            q[towards] = s0 + th.cos() * (s - r) + r + th.sin() * (t - tc);
            q
        })
        .collect()
}

/// Re-triangulates a closed manifold soup with about `fraction` of its vertices by
/// collapsing short edges to their midpoints (in rounds, each vertex touched once per
/// round). An edge collapses only when the link condition holds (the two ends share exactly
/// the two opposite vertices), neither end has valence 3, and no surrounding face turns by
/// more than 60° or gets an angle under 5°.
pub fn decimate(soup: &TriangleSoup, fraction: f64) -> TriangleSoup {
    let mut pos = soup.positions.clone();
    let mut tris: Vec<[u32; 3]> = soup.triangles.clone();
    let mut alive = vec![true; tris.len()];
    let target = (pos.len() as f64 * fraction) as usize;
    let mut vertices = pos.len();
    for _round in 0..20 {
        if vertices <= target {
            break;
        }
        let mut faces_of: Vec<Vec<u32>> = vec![Vec::new(); pos.len()];
        for (f, t) in tris.iter().enumerate() {
            if alive[f] {
                for &v in t {
                    faces_of[v as usize].push(f as u32);
                }
            }
        }
        let mut edges: Vec<(f64, u32, u32)> = Vec::new();
        for (f, t) in tris.iter().enumerate() {
            if !alive[f] {
                continue;
            }
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a < b {
                    edges.push((dist2(pos[a as usize], pos[b as usize]), a, b));
                }
            }
        }
        edges.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut touched = vec![false; pos.len()];
        let mut collapsed = 0;
        for &(_, a, b) in &edges {
            if vertices <= target {
                break;
            }
            let (au, bu) = (a as usize, b as usize);
            if touched[au] || touched[bu] {
                continue;
            }
            let ring = |v: usize, faces_of: &Vec<Vec<u32>>, tris: &Vec<[u32; 3]>| {
                let mut r: Vec<u32> = faces_of[v]
                    .iter()
                    .flat_map(|&f| tris[f as usize])
                    .filter(|&w| w as usize != v)
                    .collect();
                r.sort_unstable();
                r.dedup();
                r
            };
            let (ra, rb) = (ring(au, &faces_of, &tris), ring(bu, &faces_of, &tris));
            if ra.len() <= 3 || rb.len() <= 3 {
                continue;
            }
            let common = ra.iter().filter(|w| rb.binary_search(w).is_ok()).count();
            if common != 2 {
                continue;
            }
            let m = mid(pos[au], pos[bu]);
            // Faces that survive, with a or b moved to m.
            let mut ok = true;
            for &f in faces_of[au].iter().chain(&faces_of[bu]) {
                let t = tris[f as usize];
                if t.contains(&a) && t.contains(&b) {
                    continue;
                }
                let old = t.map(|v| pos[v as usize]);
                let new = t.map(|v| if v == a || v == b { m } else { pos[v as usize] });
                let (n0, n1) = (normal(old), normal(new));
                let l0 = norm(n0);
                let l1 = norm(n1);
                if !(l0 > 0.0 && l1 > 0.0) || dot(n0, n1) < 0.5 * l0 * l1 || min_angle(new) < 5.0 {
                    ok = false;
                    break;
                }
            }
            if !ok {
                continue;
            }
            pos[au] = m;
            for &f in &faces_of[bu] {
                let f = f as usize;
                if tris[f].contains(&a) {
                    alive[f] = false;
                } else {
                    for v in tris[f].iter_mut() {
                        if *v == b {
                            *v = a;
                        }
                    }
                }
            }
            // Faces of b now belong to a: mark the whole neighbourhood as touched.
            for w in ra.iter().chain(&rb) {
                touched[*w as usize] = true;
            }
            touched[au] = true;
            touched[bu] = true;
            vertices -= 1;
            collapsed += 1;
        }
        if collapsed == 0 {
            break;
        }
    }
    // Compact.
    let mut used: HashMap<u32, u32> = HashMap::new();
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for (f, t) in tris.iter().enumerate() {
        if !alive[f] {
            continue;
        }
        triangles.push(t.map(|v| {
            *used.entry(v).or_insert_with(|| {
                positions.push(pos[v as usize]);
                (positions.len() - 1) as u32
            })
        }));
    }
    let n = triangles.len() as u32;
    TriangleSoup {
        positions,
        triangles,
        source_face: (0..n).collect(),
        polygon_issues: Vec::new(),
    }
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

fn mid(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        0.5 * (a[0] + b[0]),
        0.5 * (a[1] + b[1]),
        0.5 * (a[2] + b[2]),
    ]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn normal(t: [[f64; 3]; 3]) -> [f64; 3] {
    let (u, v) = (sub(t[1], t[0]), sub(t[2], t[0]));
    [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ]
}

fn min_angle(t: [[f64; 3]; 3]) -> f64 {
    (0..3)
        .map(|k| {
            let (u, v) = (sub(t[(k + 1) % 3], t[k]), sub(t[(k + 2) % 3], t[k]));
            let c = dot(u, v) / (norm(u) * norm(v));
            c.clamp(-1.0, 1.0).acos().to_degrees()
        })
        .fold(180.0, f64::min)
}
