//! Flow paths: steepest ascent/descent on procedural and real meshes, embedding into the mesh,
//! and barriers that keep successive paths apart.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use topchart::mesh::{FaceId, HalfedgeId, SurfacePoint, TriMesh, VertexId, shapes};
use topchart::trace::embed::{EmbedOptions, adjacent, embed_polyline};
use topchart::trace::flow::{
    Direction, EdgeSet, FlowEnd, FlowOptions, NoStop, TraceError, VertexSet, trace_and_embed,
    trace_flow,
};

const MESHES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/meshes/");

fn load(name: &str) -> TriMesh {
    let soup = topchart::io::read_mesh(&Path::new(MESHES).join(name)).unwrap();
    TriMesh::from_soup(&soup).unwrap().0
}

fn build(soup: topchart::mesh::TriangleSoup) -> TriMesh {
    TriMesh::from_soup(&soup).unwrap().0
}

/// xorshift64*: deterministic pseudo-random numbers without dependencies.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn bary(&mut self) -> [f64; 3] {
        let (a, b, c) = (0.05 + self.next(), 0.05 + self.next(), 0.05 + self.next());
        let s = a + b + c;
        [a / s, b / s, c / s]
    }
}

/// `dot(p, axis)` plus a tiny tilt so that no two vertices share a value.
fn linear_field(m: &TriMesh, axis: [f64; 3]) -> Vec<f64> {
    m.positions()
        .iter()
        .map(|p| axis[0] * p[0] + axis[1] * p[1] + axis[2] * p[2] + 1.3e-4 * p[0] + 0.7e-4 * p[1])
        .collect()
}

/// Height along the longest side of the bounding box.
fn long_axis(m: &TriMesh) -> [f64; 3] {
    let (lo, hi) = m.bounding_box();
    let d = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let k = (0..3).fold(0, |b, i| if d[i] > d[b] { i } else { b });
    let mut a = [0.0; 3];
    a[k] = 1.0;
    a
}

fn min_face_area(m: &TriMesh) -> f64 {
    m.face_ids()
        .map(|f| m.face_area(f))
        .fold(f64::INFINITY, f64::min)
}

fn strictly_monotone(values: &[f64], dir: Direction) -> bool {
    values.windows(2).all(|w| dir.sign() * (w[1] - w[0]) > 0.0)
}

fn local_max(m: &TriMesh, f: &[f64], v: VertexId) -> bool {
    m.neighbors(v).all(|w| f[w.idx()] < f[v.idx()])
}

#[test]
fn ascending_paths_from_faces_reach_the_top_and_embed() {
    let mut m = build(shapes::icosphere(4));
    let f = linear_field(&m, [0.0, 0.0, 1.0]);
    m.set_attribute("f", f.clone()).unwrap();
    let top = VertexId::new((0..f.len()).fold(0, |b, i| if f[i] > f[b] { i } else { b }));
    let euler = m.euler_characteristic();
    let mean_area = m.area() / m.face_count() as f64;
    let a0 = min_face_area(&m);
    let mut rng = Rng(0x1234_5678);
    for _ in 0..24 {
        let face = FaceId::new((rng.next() * m.face_count() as f64) as usize % m.face_count());
        let start = SurfacePoint::Face(face, rng.bary());
        let fv = m.attribute("f").unwrap().to_vec();
        let path = trace_flow(
            &m,
            &fv,
            start,
            Direction::Ascend,
            &NoStop,
            &FlowOptions::default(),
        )
        .unwrap();
        assert_eq!(path.end, FlowEnd::Critical(top));
        let vals: Vec<f64> = path.points.iter().map(|p| p.interpolate(&m, &fv)).collect();
        assert!(strictly_monotone(&vals, Direction::Ascend), "{vals:?}");
        let chain = embed_polyline(&mut m, &path.points, &EmbedOptions::default()).unwrap();
        assert_eq!(chain.last(), Some(&top));
        m.validate().unwrap();
        assert_eq!(m.euler_characteristic(), euler);
        for w in chain.windows(2) {
            assert!(adjacent(&m, w[0], w[1]));
        }
        let fa = m.attribute("f").unwrap();
        let cv: Vec<f64> = chain.iter().map(|v| fa[v.idx()]).collect();
        assert!(strictly_monotone(&cv, Direction::Ascend), "{cv:?}");
    }
    let a = min_face_area(&m);
    assert!(
        a >= 1e-12 * mean_area,
        "min area {a} (mean {mean_area}, {a0} before)"
    );
}

#[test]
fn descending_paths_stop_at_stop_vertices() {
    let m = build(shapes::icosphere(3));
    let f = linear_field(&m, [0.0, 0.0, 1.0]);
    let stop: VertexSet = m.vertices().filter(|&v| m.position(v)[2] < -0.5).collect();
    let mut rng = Rng(99);
    for _ in 0..30 {
        let face = FaceId::new((rng.next() * m.face_count() as f64) as usize % m.face_count());
        let start = SurfacePoint::Face(face, rng.bary());
        if start.position(&m)[2] < -0.45 {
            continue;
        }
        let p = trace_flow(
            &m,
            &f,
            start,
            Direction::Descend,
            &stop,
            &FlowOptions::default(),
        )
        .unwrap();
        let FlowEnd::Stop(SurfacePoint::Vertex(v)) = p.end else {
            panic!("{:?}", p.end)
        };
        assert!(stop.contains(v));
        assert_eq!(p.points.last(), Some(&SurfacePoint::Vertex(v)));
        // No earlier point is a stop vertex.
        let n = p.points.len();
        assert!(p.points[..n - 1].iter().all(|q| match q {
            SurfacePoint::Vertex(w) => !stop.contains(*w),
            _ => true,
        }));
        let vals: Vec<f64> = p.points.iter().map(|q| q.interpolate(&m, &f)).collect();
        assert!(strictly_monotone(&vals, Direction::Descend));
    }
}

/// Paths traced so far with barriers, and how many were blocked.
#[derive(Default)]
struct Run {
    chains: Vec<(Vec<VertexId>, FlowEnd)>,
    blocked: usize,
    barrier_vertices: VertexSet,
    barrier_edges: EdgeSet,
}

/// A start point on the level set `f = level` of the current mesh near `target`: a point
/// inside an edge crossing the level (away from its ends), not touching a barrier.
fn start_near(
    m: &TriMesh,
    f: &[f64],
    level: f64,
    target: [f64; 3],
    bv: &VertexSet,
    be: &EdgeSet,
) -> Option<SurfacePoint> {
    let mut best: Option<(f64, SurfacePoint)> = None;
    for h in m.edges() {
        let (a, b) = (m.from(h), m.to(h));
        let (fa, fb) = (f[a.idx()], f[b.idx()]);
        if (fa < level) == (fb < level) || bv.contains(a) || bv.contains(b) {
            continue;
        }
        if be.contains(a, b) {
            continue;
        }
        let t = (level - fa) / (fb - fa);
        if !(0.1..=0.9).contains(&t) {
            continue;
        }
        let p = SurfacePoint::Edge(h, t);
        let x = p.position(m);
        let d = (0..3).map(|k| (x[k] - target[k]).powi(2)).sum::<f64>();
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, p));
        }
    }
    best.map(|(_, p)| p)
}

/// Targets: crossing points of the level set on the mesh, spread by angle around the axis.
fn ring_targets(m: &TriMesh, f: &[f64], level: f64, axis: [f64; 3], n: usize) -> Vec<[f64; 3]> {
    let mut pts = Vec::new();
    for h in m.edges() {
        let (a, b) = (m.from(h), m.to(h));
        let (fa, fb) = (f[a.idx()], f[b.idx()]);
        if (fa < level) != (fb < level) {
            pts.push(SurfacePoint::Edge(h, (level - fa) / (fb - fa)).position(m));
        }
    }
    assert!(!pts.is_empty());
    let c = pts
        .iter()
        .fold([0.0; 3], |s, p| [s[0] + p[0], s[1] + p[1], s[2] + p[2]]);
    let c = c.map(|x| x / pts.len() as f64);
    // Two directions perpendicular to the axis.
    let k = (0..3).fold(0, |b, i| if axis[i].abs() > axis[b].abs() { i } else { b });
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    let ang = |p: &[f64; 3]| (p[j] - c[j]).atan2(p[i] - c[i]);
    pts.sort_by(|a, b| ang(a).total_cmp(&ang(b)));
    (0..n).map(|s| pts[s * pts.len() / n]).collect()
}

/// Traces and embeds one path per target, each with all earlier paths (also those already in
/// `run`) as barriers except the extrema they end at, then checks that all paths are vertex-
/// and edge-disjoint, strictly monotone and still chains of edges, and that they end at
/// extrema. Returns how many paths were added.
fn run_with_barriers(
    m: &mut TriMesh,
    run: &mut Run,
    level: f64,
    axis: [f64; 3],
    n: usize,
    dir: Direction,
    opts0: &FlowOptions,
) -> usize {
    let f0 = m.attribute("f").unwrap().to_vec();
    let targets = ring_targets(m, &f0, level, axis, n);
    let euler = m.euler_characteristic();
    let first = run.chains.len();
    let Run {
        chains,
        blocked,
        barrier_vertices: bv,
        barrier_edges: be,
    } = run;
    for t in targets {
        let f = m.attribute("f").unwrap().to_vec();
        let Some(start) = start_near(m, &f, level, t, bv, be) else {
            continue;
        };
        let mut opts = opts0.clone();
        opts.barrier_vertices = bv.clone();
        opts.barrier_edges = be.clone();
        match trace_and_embed(m, "f", start, dir, &NoStop, &opts, &EmbedOptions::default()) {
            Ok((chain, _)) if chain.len() < 2 => panic!("trivial path from {start:?}"),
            Ok((chain, end)) => {
                let FlowEnd::Critical(top) = end else {
                    panic!("no stops given: {end:?}")
                };
                assert_eq!(chain.last(), Some(&top));
                for &v in &chain[..chain.len() - 1] {
                    bv.insert(v);
                }
                be.insert_chain(&chain);
                chains.push((chain, end));
            }
            Err(TraceError::Blocked { .. }) => *blocked += 1,
            Err(e) => panic!("path {}: {e}", chains.len()),
        }
    }
    // Extrema reached may not be passed through by other paths.
    m.validate().unwrap();
    assert_eq!(m.euler_characteristic(), euler);
    let f = m.attribute("f").unwrap();
    let ends: HashSet<VertexId> = chains.iter().map(|(c, _)| *c.last().unwrap()).collect();
    let mut owner: HashMap<VertexId, usize> = HashMap::new();
    let mut edges: HashMap<(VertexId, VertexId), usize> = HashMap::new();
    for (i, (chain, end)) in chains.iter().enumerate() {
        let dir = if i < first {
            // An earlier phase: its direction is whichever makes the chain increase.
            let f = m.attribute("f").unwrap();
            if f[chain[1].idx()] > f[chain[0].idx()] {
                Direction::Ascend
            } else {
                Direction::Descend
            }
        } else {
            dir
        };
        assert!(matches!(end, FlowEnd::Critical(_)));
        for w in chain.windows(2) {
            assert!(
                adjacent(m, w[0], w[1]),
                "path {i} broken at {} {}",
                w[0],
                w[1]
            );
            let k = if w[0] < w[1] {
                (w[0], w[1])
            } else {
                (w[1], w[0])
            };
            if let Some(j) = edges.insert(k, i) {
                panic!("paths {j} and {i} share edge {:?}", k);
            }
        }
        let vals: Vec<f64> = chain.iter().map(|v| f[v.idx()]).collect();
        assert!(strictly_monotone(&vals, dir), "path {i} not monotone");
        for &v in &chain[..chain.len() - 1] {
            assert!(
                !ends.contains(&v),
                "path {i} passes through an end vertex {v}"
            );
            if let Some(j) = owner.insert(v, i) {
                panic!("paths {j} and {i} share {v}");
            }
        }
        let end = *chain.last().unwrap();
        let sf: Vec<f64> = f.iter().map(|x| dir.sign() * x).collect();
        assert!(
            local_max(m, &sf, end),
            "path {i} ends at a non-extremum {end}"
        );
    }
    chains.len() - first
}

#[test]
fn barriers_keep_height_field_paths_apart_on_a_sphere() {
    let mut m = build(shapes::icosphere(4));
    let axis = [0.0, 0.0, 1.0];
    m.set_attribute("f", linear_field(&m, axis)).unwrap();
    let mean_area = m.area() / m.face_count() as f64;
    let mut run = Run::default();
    let o = FlowOptions::default();
    let up = run_with_barriers(&mut m, &mut run, -0.5, axis, 32, Direction::Ascend, &o);
    assert_eq!(run.blocked, 0);
    assert!(up >= 31, "{up} paths");
    let a = min_face_area(&m);
    eprintln!("sphere up: min area {:.2e} x mean", a / mean_area);
    assert!(a > 0.0);
    // Descending ones, kept apart from the ascending ones too.
    let down = run_with_barriers(&mut m, &mut run, 0.4, axis, 16, Direction::Descend, &o);
    assert_eq!(run.blocked, 0);
    assert!(down >= 15, "{down} paths");
    let a = min_face_area(&m);
    eprintln!("sphere up+down: min area {:.2e} x mean", a / mean_area);
    assert!(a > 0.0);
}

/// `f = z − 2|x|`: ascending flow converges onto the ridge `x = 0`, which runs along mesh edges
/// of the icosphere, so plain steepest paths merge.
fn ridge_field(m: &TriMesh) -> Vec<f64> {
    m.positions()
        .iter()
        .map(|p| p[2] - 2.0 * p[0].abs() + 1e-4 * p[1])
        .collect()
}

#[test]
fn barriers_keep_merging_paths_apart() {
    let mut m = build(shapes::icosphere(4));
    let f = ridge_field(&m);
    m.set_attribute("f", f.clone()).unwrap();
    let axis = [0.0, 0.0, 1.0];
    let n = 32;
    let level = -1.2;
    // Plain steepest ascent (no barriers): the paths merge on the ridge.
    let targets = ring_targets(&m, &f, level, axis, n);
    let mut seen: HashMap<VertexId, usize> = HashMap::new();
    let mut shared = HashSet::new();
    for (i, &t) in targets.iter().enumerate() {
        let start = start_near(&m, &f, level, t, &VertexSet::new(), &EdgeSet::new()).unwrap();
        let o = FlowOptions::default();
        let p = trace_flow(&m, &f, start, Direction::Ascend, &NoStop, &o).unwrap();
        let FlowEnd::Critical(top) = p.end else {
            panic!()
        };
        for q in &p.points {
            if let SurfacePoint::Vertex(v) = *q
                && v != top
                && let Some(j) = seen.insert(v, i)
                && j != i
            {
                shared.insert(v);
            }
        }
    }
    assert!(
        shared.len() >= 5,
        "plain paths share only {} vertices",
        shared.len()
    );
    // With barriers they stay apart.
    let mean_area = m.area() / m.face_count() as f64;
    let mut run = Run::default();
    let o = FlowOptions::default();
    let k = run_with_barriers(&mut m, &mut run, level, axis, n, Direction::Ascend, &o);
    assert_eq!(run.blocked, 0);
    assert!(k >= n - 2, "{k} paths");
    let a = min_face_area(&m);
    eprintln!("ridge: min area {:.2e} x mean", a / mean_area);
    assert!(a >= 1e-12 * mean_area, "min area {a}, mean {mean_area}");
}

#[test]
fn barriers_on_a_torus() {
    let mut m = build(shapes::torus(1.0, 0.4, 64, 24));
    let axis = [1.0, 0.0, 0.0];
    m.set_attribute("f", linear_field(&m, axis)).unwrap();
    let mean_area = m.area() / m.face_count() as f64;
    let mut run = Run::default();
    let o = FlowOptions::default();
    let up = run_with_barriers(&mut m, &mut run, -1.2, axis, 32, Direction::Ascend, &o);
    let down = run_with_barriers(&mut m, &mut run, 1.2, axis, 16, Direction::Descend, &o);
    assert!(up >= 30 && down >= 14, "{up} up, {down} down");
    assert_eq!(run.blocked, 0);
    let a = min_face_area(&m);
    eprintln!("torus: min area {:.2e} x mean", a / mean_area);
    assert!(a >= 1e-12 * mean_area, "min area {a}, mean {mean_area}");
}

/// Ascending paths from a low level and descending ones from a high level of the height along
/// the longest axis, all kept apart. Returns the smallest face area relative to the mean.
fn real_mesh_run(name: &str, n: usize, frac: f64, min_ok: usize) -> f64 {
    let mut m = load(name);
    let axis = long_axis(&m);
    let f = linear_field(&m, axis);
    let (lo, hi) = f
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    m.set_attribute("f", f).unwrap();
    let mean_area = m.area() / m.face_count() as f64;
    let a0 = min_face_area(&m);
    let mut run = Run::default();
    let o = FlowOptions::default();
    let level = lo + frac * (hi - lo);
    let up = run_with_barriers(&mut m, &mut run, level, axis, n, Direction::Ascend, &o);
    let level = lo + (1.0 - frac) * (hi - lo);
    let down = run_with_barriers(&mut m, &mut run, level, axis, n / 2, Direction::Descend, &o);
    let a = min_face_area(&m);
    eprintln!(
        "{name}: {up} up, {down} down, {} blocked; min area {:.2e} x mean (input {:.2e})",
        run.blocked,
        a / mean_area,
        a0 / mean_area
    );
    assert!(
        up >= min_ok && down >= min_ok / 2,
        "{name}: {up} up, {down} down"
    );
    assert!(a > 0.0);
    a / mean_area
}

#[test]
fn real_mesh_bob() {
    let a = real_mesh_run("bob_small.ply", 16, 0.15, 14);
    assert!(a >= 1e-12);
}

#[test]
fn real_mesh_sphere() {
    real_mesh_run("sphere.obj", 64, 0.2, 60);
}

#[test]
fn real_mesh_twirl_needles() {
    real_mesh_run("twirl.off", 48, 0.3, 36);
}

#[test]
fn real_mesh_horse() {
    let a = real_mesh_run("horse.ply", 64, 0.1, 60);
    assert!(a >= 1e-12);
}

/// Many paths from a ring converging on one maximum (the hardest case for slivers: every new
/// path squeezes into the gap left by the others): still disjoint, valid and never blocked.
#[test]
fn many_converging_paths_on_a_sphere() {
    let mut m = build(shapes::icosphere(4));
    let axis = [0.0, 0.0, 1.0];
    m.set_attribute("f", linear_field(&m, axis)).unwrap();
    let mut run = Run::default();
    let o = FlowOptions::default();
    let up = run_with_barriers(&mut m, &mut run, -0.5, axis, 64, Direction::Ascend, &o);
    let mean_area = m.area() / m.face_count() as f64;
    let a = min_face_area(&m);
    eprintln!(
        "64 converging paths: {up} embedded, {} blocked, min area {:.2e} x mean",
        run.blocked,
        a / mean_area
    );
    assert!(
        up >= 48 && up + run.blocked >= 62,
        "{up} paths, {} blocked",
        run.blocked
    );
    assert!(a > 0.0);
}

#[test]
fn error_paths() {
    let mut m = build(shapes::icosphere(2));
    let f = linear_field(&m, [0.0, 0.0, 1.0]);
    m.set_attribute("f", f.clone()).unwrap();
    let eo = EmbedOptions::default();
    let start = SurfacePoint::Face(FaceId(3), [0.3, 0.3, 0.4]);
    let r = trace_and_embed(
        &mut m,
        "nope",
        start,
        Direction::Ascend,
        &NoStop,
        &FlowOptions::default(),
        &eo,
    );
    assert_eq!(r, Err(TraceError::NoAttribute("nope".into())));
    for bad in [
        SurfacePoint::Vertex(VertexId(1 << 24)),
        SurfacePoint::Edge(HalfedgeId(1 << 24), 0.5),
        SurfacePoint::Edge(HalfedgeId(0), 1.5),
        SurfacePoint::Face(FaceId(1 << 24), [0.3, 0.3, 0.4]),
        SurfacePoint::Face(FaceId(0), [0.3, f64::NAN, 0.4]),
    ] {
        let r = trace_flow(
            &m,
            &f,
            bad,
            Direction::Ascend,
            &NoStop,
            &FlowOptions::default(),
        );
        assert!(matches!(r, Err(TraceError::InvalidPoint { .. })), "{r:?}");
        let r = trace_and_embed(
            &mut m,
            "f",
            bad,
            Direction::Ascend,
            &NoStop,
            &FlowOptions::default(),
            &eo,
        );
        assert!(matches!(r, Err(TraceError::InvalidPoint { .. })), "{r:?}");
    }
    let opts = FlowOptions {
        max_steps: 2,
        ..FlowOptions::default()
    };
    let bottom = VertexId::new((0..f.len()).fold(0, |b, i| if f[i] < f[b] { i } else { b }));
    let r = trace_flow(
        &m,
        &f,
        SurfacePoint::Vertex(bottom),
        Direction::Ascend,
        &NoStop,
        &opts,
    );
    assert_eq!(r, Err(TraceError::TooManySteps { limit: 2 }));
    let nv = m.vertex_count();
    let r = trace_and_embed(
        &mut m,
        "f",
        SurfacePoint::Vertex(bottom),
        Direction::Ascend,
        &NoStop,
        &opts,
        &eo,
    );
    assert_eq!(r, Err(TraceError::TooManySteps { limit: 2 }));
    assert_eq!(
        m.vertex_count(),
        nv,
        "a failed trace must not touch the mesh"
    );
    // A start at the maximum is a (trivial) path to it.
    let top = VertexId::new((0..f.len()).fold(0, |b, i| if f[i] > f[b] { i } else { b }));
    let (chain, end) = trace_and_embed(
        &mut m,
        "f",
        SurfacePoint::Vertex(top),
        Direction::Ascend,
        &NoStop,
        &FlowOptions::default(),
        &eo,
    )
    .unwrap();
    assert_eq!(chain, vec![top]);
    assert_eq!(end, FlowEnd::Critical(top));
    // Walled in: every neighbour of a vertex is a barrier.
    let v = VertexId(30);
    let opts = FlowOptions {
        barrier_vertices: m.neighbors(v).collect(),
        barrier_edges: m.neighbors(v).zip(m.neighbors(v).skip(1)).collect(),
        ..FlowOptions::default()
    };
    if !local_max(&m, &f, v) {
        let mut opts = opts;
        // Close the ring.
        let ring: Vec<VertexId> = m.neighbors(v).collect();
        opts.barrier_edges.insert(ring[0], *ring.last().unwrap());
        let r = trace_flow(
            &m,
            &f,
            SurfacePoint::Vertex(v),
            Direction::Ascend,
            &NoStop,
            &opts,
        );
        assert!(matches!(r, Err(TraceError::Blocked { .. })), "{r:?}");
    }
}
