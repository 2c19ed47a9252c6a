//! Unit tests of the mesh layer on tiny hand-built meshes.

use super::shapes::{icosphere, octahedron, tetrahedron, torus};
use super::*;

fn build(soup: &TriangleSoup) -> TriMesh {
    match TriMesh::from_soup(soup) {
        Ok((m, _)) => m,
        Err(e) => panic!("unexpected defect: {e}"),
    }
}

fn primary(soup: &TriangleSoup) -> Defect {
    match TriMesh::from_soup(soup) {
        Ok(_) => panic!("expected a defect"),
        Err(e) => e.primary,
    }
}

/// A deterministic pseudo-random sequence (splitmix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn closed_shapes_build_and_validate() {
    for (soup, chi) in [
        (tetrahedron(), 2),
        (octahedron(), 2),
        (icosphere(2), 2),
        (torus(1.0, 0.3, 12, 8), 0),
    ] {
        let m = build(&soup);
        m.validate().unwrap();
        assert!(m.is_closed());
        assert_eq!(m.euler_characteristic(), chi);
        assert_eq!(m.input_vertex_count(), m.vertex_count());
    }
}

#[test]
fn one_ring_is_cyclic_and_counter_clockwise() {
    let m = build(&octahedron());
    // Vertex 4 is the top (+z): neighbours 0, 2, 1, 3 counter-clockwise seen from above.
    let ring: Vec<u32> = m.neighbors(VertexId(4)).map(|v| v.0).collect();
    assert_eq!(ring.len(), 4);
    let start = ring.iter().position(|&v| v == 0).unwrap();
    let rotated: Vec<u32> = (0..4).map(|i| ring[(start + i) % 4]).collect();
    assert_eq!(rotated, vec![0, 2, 1, 3]);
    for v in m.vertices() {
        assert_eq!(m.valence(v), 4);
        for h in m.outgoing(v) {
            assert_eq!(m.from(h), v);
            let t = m.twin(h);
            assert_eq!(m.twin(t), h);
            assert_eq!(m.from(t), m.to(h));
            assert_eq!(m.find_halfedge(v, m.to(h)), Some(h));
            assert_ne!(m.opposite_vertex(h), v);
            assert_eq!(m.rotate_cw(m.rotate_ccw(h)), h);
        }
    }
    assert_eq!(m.edges().count(), 12);
    assert_eq!(m.edge_count(), 12);
}

#[test]
fn edge_split_keeps_invariants_attributes_and_origin() {
    let mut m = build(&octahedron());
    let f: Vec<f64> = m.positions().iter().map(|p| p[2]).collect();
    m.set_attribute("f", f).unwrap();
    let area = m.area();
    let h = m.find_halfedge(VertexId(0), VertexId(4)).unwrap();
    let (f0, f1) = (m.face(h), m.face(m.twin(h)));
    let v = m.split_edge(h, 0.25).unwrap();
    m.validate().unwrap();
    assert_eq!(v.idx(), 6);
    assert_eq!(m.face_count(), 10);
    assert_eq!(m.euler_characteristic(), 2);
    assert!((m.attribute("f").unwrap()[6] - 0.25).abs() < 1e-15);
    let p = m.position(v);
    assert!((p[0] - 0.75).abs() < 1e-15 && (p[2] - 0.25).abs() < 1e-15);
    assert!((m.area() - area).abs() < 1e-12);
    assert_eq!(m.from(h), VertexId(0));
    assert_eq!(m.to(h), v);
    assert_eq!(m.face_origin(FaceId(8)), f0);
    assert_eq!(m.face_origin(FaceId(9)), f1);
    assert_eq!(m.valence(v), 4);
    assert!(m.split_edge(h, 0.0).is_err());
    assert!(m.split_edge(h, f64::NAN).is_err());
    assert!(m.split_edge(HalfedgeId(999), 0.5).is_err());
}

#[test]
fn face_split_keeps_invariants() {
    let mut m = build(&tetrahedron());
    m.set_attribute("x", m.positions().iter().map(|p| p[0]).collect())
        .unwrap();
    let area = m.area();
    let v = m.split_face(FaceId(1), [0.2, 0.3, 0.5]).unwrap();
    m.validate().unwrap();
    assert_eq!(m.valence(v), 3);
    assert_eq!(m.face_count(), 6);
    assert!((m.attribute("x").unwrap()[v.idx()] - m.position(v)[0]).abs() < 1e-15);
    assert!((m.area() - area).abs() < 1e-12);
    for f in [FaceId(1), FaceId(4), FaceId(5)] {
        assert_eq!(m.face_origin(f), FaceId(1));
    }
    assert!(m.split_face(FaceId(0), [0.0, 0.5, 0.5]).is_err());
    assert!(m.split_face(FaceId(0), [0.5, 0.5, 0.5]).is_err());
    assert!(m.split_face(FaceId(77), [0.2, 0.3, 0.5]).is_err());
}

#[test]
fn random_split_sequence_keeps_invariants() {
    let mut m = build(&icosphere(1));
    let area = m.area();
    let mut rng = Rng(7);
    for step in 0..1500 {
        if rng.next().is_multiple_of(2) {
            let h = HalfedgeId((rng.next() % m.halfedge_count() as u64) as u32);
            m.split_edge(h, 0.05 + 0.9 * rng.unit()).unwrap();
        } else {
            let f = FaceId((rng.next() % m.face_count() as u64) as u32);
            let (a, b) = (0.05 + 0.9 * rng.unit(), 0.05 + 0.9 * rng.unit());
            let (a, b) = (a.min(b), a.max(b));
            let bary = [a, b - a, 1.0 - b];
            if bary.iter().all(|&w| w > 1e-3) {
                m.split_face(f, bary).unwrap();
            }
        }
        // After every edit, as the issue asks.
        m.validate().unwrap_or_else(|e| panic!("step {step}: {e}"));
    }
    m.validate().unwrap();
    assert_eq!(m.euler_characteristic(), 2);
    assert!((m.area() - area).abs() < 1e-9 * area);
    assert!(m.face_origins().iter().all(|f| f.idx() < 80));
}

#[test]
fn boundary_edges_split() {
    // A square split into two triangles: an open disk.
    let soup = TriangleSoup::new(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    );
    let (mut m, _) = TriMesh::from_soup_with(
        &soup,
        BuildOptions {
            allow_boundary: true,
            ..Default::default()
        },
    )
    .unwrap();
    m.validate().unwrap();
    assert!(!m.is_closed());
    assert_eq!(m.euler_characteristic(), 1);
    let h = m.find_halfedge(VertexId(0), VertexId(1)).unwrap();
    assert!(m.is_boundary_halfedge(h));
    let v = m.split_edge(h, 0.5).unwrap();
    m.validate().unwrap();
    assert!(m.is_boundary_vertex(v));
    let d = m.find_halfedge(VertexId(0), VertexId(2)).unwrap();
    m.split_edge(d, 0.5).unwrap();
    m.validate().unwrap();
    assert_eq!(m.euler_characteristic(), 1);
    for f in 0..m.face_count() {
        m.split_face(FaceId(f as u32), [0.3, 0.3, 0.4]).unwrap();
    }
    m.validate().unwrap();
    assert_eq!(m.valence(VertexId(1)), 3);
}

#[test]
fn defects_are_named() {
    let oct = octahedron();
    // Open: drop a face.
    let mut open = oct.clone();
    open.triangles.pop();
    open.source_face.pop();
    assert!(matches!(
        primary(&open),
        Defect::Open {
            loops: 1,
            edges: 3,
            ..
        }
    ));
    // Inconsistent orientation: flip a face.
    let mut flip = oct.clone();
    flip.triangles[0].swap(0, 1);
    assert!(matches!(
        primary(&flip),
        Defect::InconsistentOrientation { count: 3, .. }
    ));
    // Duplicate face.
    let mut dup = oct.clone();
    dup.triangles.push(oct.triangles[2]);
    dup.source_face.push(8);
    assert_eq!(
        primary(&dup),
        Defect::DuplicateFace {
            count: 1,
            face: 8,
            original: 2
        }
    );
    // Repeated vertex and zero area.
    let mut rep = oct.clone();
    rep.triangles.push([0, 0, 1]);
    rep.source_face.push(8);
    assert_eq!(primary(&rep), Defect::RepeatedVertex { count: 1, face: 8 });
    let mut zero = oct.clone();
    zero.positions.push([2.0, 0.0, 0.0]);
    zero.positions.push([3.0, 0.0, 0.0]);
    zero.triangles.push([0, 6, 7]);
    zero.source_face.push(8);
    assert_eq!(primary(&zero), Defect::ZeroArea { count: 1, face: 8 });
    // Non-manifold edge: a fin on edge 0-2.
    let mut fin = oct.clone();
    fin.positions.push([1.0, 1.0, 1.0]);
    fin.triangles.push([0, 2, 6]);
    fin.source_face.push(8);
    assert!(matches!(
        primary(&fin),
        Defect::NonManifoldEdge {
            edge: (0, 2),
            faces: 3,
            ..
        }
    ));
    // Pinched vertex: two tetrahedra sharing vertex 0.
    let tet = tetrahedron();
    let mut pinch = tet.clone();
    for p in &tet.positions[1..] {
        pinch.positions.push([p[0] + 2.0, p[1], p[2]]);
    }
    let map = |v: u32| if v == 0 { 0 } else { v + 3 };
    for t in &tet.triangles {
        pinch.triangles.push(t.map(map));
        pinch.source_face.push(pinch.source_face.len() as u32);
    }
    assert_eq!(
        primary(&pinch),
        Defect::NonManifoldVertex {
            count: 1,
            vertex: 0
        }
    );
    // Two components.
    let mut two = tet.clone();
    for p in &tet.positions {
        two.positions.push([p[0] + 5.0, p[1], p[2]]);
    }
    for t in &tet.triangles {
        two.triangles.push(t.map(|v| v + 4));
        two.source_face.push(two.source_face.len() as u32);
    }
    assert!(matches!(primary(&two), Defect::Components { count: 2, .. }));
    let largest = TriMesh::largest_component(&two).unwrap();
    assert_eq!(TriMesh::from_soup(&largest).unwrap().0.vertex_count(), 4);
    // Out of range, NaN, empty.
    let mut oor = tet.clone();
    oor.triangles[3][1] = 9;
    assert!(matches!(
        primary(&oor),
        Defect::IndexOutOfRange {
            face: 3,
            index: 9,
            ..
        }
    ));
    let mut nan = tet.clone();
    nan.positions[2][1] = f64::NAN;
    assert_eq!(
        primary(&nan),
        Defect::NonFinite {
            count: 1,
            vertex: 2
        }
    );
    assert_eq!(primary(&TriangleSoup::default()), Defect::Empty);
}

#[test]
fn unreferenced_vertices_are_dropped_in_order() {
    let mut soup = tetrahedron();
    soup.positions.insert(0, [9.0, 9.0, 9.0]);
    for t in &mut soup.triangles {
        *t = t.map(|v| v + 1);
    }
    let (m, info) = TriMesh::from_soup(&soup).unwrap();
    m.validate().unwrap();
    assert_eq!(info.unreferenced_vertices, 1);
    assert_eq!(info.vertex_to_file, vec![1, 2, 3, 4]);
    assert_eq!(m.position(VertexId(0)), [1.0, 1.0, 1.0]);
}

#[test]
fn messages_name_counts_and_elements() {
    let mut open = octahedron();
    open.triangles.pop();
    let e = TriMesh::from_soup(&open).unwrap_err().to_string();
    assert!(e.starts_with("input is not closed: 1 boundary loop"), "{e}");
    assert!(e.contains("first boundary edge"), "{e}");
    assert!(!e.contains('\n'));
}

/// The faces of `m` whose corners all lie above height `z`, with their vertices renumbered in
/// order of first use: `(positions, triangles)` of a sub-mesh (a disk for a sphere's cap).
/// A reproducible stream of numbers uniform in `[0, 1)` from `seed` (xorshift64), for tests
/// that sample points or shapes.
pub(crate) fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed;
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
}

pub(crate) fn faces_above(m: &TriMesh, z: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut new_id = vec![u32::MAX; m.vertex_count()];
    let mut pos = Vec::new();
    let tris = m
        .face_ids()
        .filter(|&f| m.face_vertices(f).iter().all(|&v| m.position(v)[2] > z))
        .map(|f| {
            m.face_vertices(f).map(|v| {
                if new_id[v.idx()] == u32::MAX {
                    new_id[v.idx()] = pos.len() as u32;
                    pos.push(m.position(v));
                }
                new_id[v.idx()]
            })
        })
        .collect();
    (pos, tris)
}

#[test]
fn from_region_builds_disks_and_refuses_pinches() {
    let (m, _) = TriMesh::from_soup(&super::shapes::icosphere(2)).unwrap();
    // The upper cap: a disk.
    let (pos, tris) = faces_above(&m, -0.2);
    let fast = TriMesh::from_region(pos.clone(), tris.clone()).expect("a disk");
    fast.validate().unwrap();
    let (slow, _) = TriMesh::from_soup_with(
        &TriangleSoup::new(pos.clone(), tris.clone()),
        super::BuildOptions {
            allow_boundary: true,
            allow_components: false,
        },
    )
    .unwrap();
    assert_eq!(fast.euler_characteristic(), 1);
    assert_eq!(fast.edge_count(), slow.edge_count());
    for v in fast.vertices() {
        assert_eq!(fast.is_boundary_vertex(v), slow.is_boundary_vertex(v));
        assert_eq!(fast.valence(v), slow.valence(v));
    }
    // Two triangles sharing one vertex only: a pinch.
    let pinch = vec![[0, 1, 2], [0, 3, 4]];
    let p5 = vec![
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
    ];
    assert!(TriMesh::from_region(p5.clone(), pinch).is_none());
    // An edge walked twice the same way.
    assert!(TriMesh::from_region(p5, vec![[0, 1, 2], [0, 1, 3]]).is_none());
}

/// The mean edge length read face by face is the mean over `edges()` in their order, bit for
/// bit, on a closed mesh and on a disk.
#[test]
fn mean_edge_length_is_the_mean_over_edges() {
    let (m, _) = TriMesh::from_soup(&icosphere(2)).expect("icosphere");
    let (pos, tris) = faces_above(&m, 0.5);
    for mesh in [m, TriMesh::from_region(pos, tris).expect("a disk")] {
        let (mut sum, mut n) = (0.0, 0usize);
        for h in mesh.edges() {
            sum += mesh.edge_length(h);
            n += 1;
        }
        assert_eq!(
            mesh.mean_edge_length().to_bits(),
            (sum / n as f64).to_bits()
        );
    }
}
