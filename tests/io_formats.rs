//! Integration tests of the `io` layer: shared meshes, round trips, handcrafted variants,
//! truncated / hostile input and an independent reader (python `plyfile`).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use topchart::io::{
    IoError, MeshFormat, PlyEncoding, PlyOut, PlyValues, read_mesh, read_mesh_bytes, read_obj,
    read_off, read_ply, read_ply_vertex_property, read_scalar_column, read_scalar_file, read_stl,
    write_obj, write_ply,
};
use topchart::mesh::PolygonProblem;
use topchart::mesh::TriangleSoup;

fn meshes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes")
}

/// A fresh empty temporary directory for one test.
fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("topchart-io-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// (file, V, F, face kinds) rows of the first MANIFEST.md table.
fn manifest() -> Vec<(String, usize, usize, String)> {
    let text = std::fs::read_to_string(meshes_dir().join("MANIFEST.md")).unwrap();
    let mut rows = Vec::new();
    for line in text.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // | file | format | V | F | faces | ...
        if cells.len() > 6
            && let (Ok(v), Ok(f)) = (cells[3].parse(), cells[4].parse())
        {
            rows.push((cells[1].to_owned(), v, f, cells[5].to_owned()));
        }
    }
    rows
}

fn assert_sequential_faces(s: &TriangleSoup) {
    assert_eq!(s.triangles.len(), s.source_face.len());
    assert!(
        s.source_face
            .iter()
            .enumerate()
            .all(|(i, &f)| f as usize == i)
    );
}

#[test]
fn shared_meshes_match_manifest() {
    let rows = manifest();
    assert_eq!(rows.len(), 20, "MANIFEST rows");
    for (file, v, f, kinds) in rows {
        let path = meshes_dir().join(&file);
        let result = read_mesh(&path);
        if kinds == "tri" {
            let s = result.unwrap_or_else(|e| panic!("{file}: {e}"));
            assert_eq!(s.positions.len(), v, "{file} vertices");
            assert_eq!(s.triangles.len(), f, "{file} triangles");
            assert_sequential_faces(&s);
        } else {
            // Polygon file (office_chair.obj): it either reads, with every file face
            // accounted for, or fails with a polygon error that names a face.
            match result {
                Ok(s) => {
                    assert_eq!(s.positions.len(), v, "{file} vertices");
                    assert_eq!(s.source_face.last().map(|&x| x as usize + 1), Some(f));
                    assert!(
                        s.source_face
                            .windows(2)
                            .all(|w| w[1] == w[0] || w[1] == w[0] + 1)
                    );
                }
                Err(e) => {
                    let msg = e.to_string();
                    assert!(
                        matches!(e.innermost(), IoError::Face { .. }) && msg.contains("face "),
                        "{file}: {msg}"
                    );
                    eprintln!("{file}: {msg}");
                }
            }
        }
    }
}

#[test]
fn office_chair_polygons() {
    let r = read_mesh(&meshes_dir().join("office_chair.obj"));
    match r {
        Ok(s) => {
            // 24 triangles + 3355 quads + 11 15-gons + one 18-gon, fanned.
            assert_eq!(s.triangles.len(), 24 + 3355 * 2 + 11 * 13 + 16);
        }
        Err(e) => assert!(e.to_string().contains("polygon"), "{e}"),
    }
}

fn sample_mesh() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    // Awkward floats: thirds, tiny, huge, negative zero, subnormal.
    let positions = vec![
        [0.0, 0.0, 0.0],
        [1.0 / 3.0, -0.0, 1e-300],
        [0.1 + 0.2, 1e300, -2.5],
        [f64::MIN_POSITIVE / 4.0, 123_456_789.123_456_8, -1.0 / 7.0],
        [std::f64::consts::PI, std::f64::consts::E, 1.0],
    ];
    let triangles = vec![[0, 1, 2], [0, 2, 3], [1, 3, 4], [4, 2, 0]];
    (positions, triangles)
}

#[test]
fn round_trips_obj_and_ply() {
    let dir = temp_dir("roundtrip");
    let (pos, tris) = sample_mesh();
    let horse = read_mesh(&meshes_dir().join("horse.ply")).unwrap();
    for (name, pos, tris) in [
        ("sample", pos.as_slice(), tris.as_slice()),
        (
            "horse",
            horse.positions.as_slice(),
            horse.triangles.as_slice(),
        ),
    ] {
        let obj = dir.join(format!("{name}.obj"));
        write_obj(&obj, pos, tris).unwrap();
        let s = read_mesh(&obj).unwrap();
        assert_eq!(s.positions, pos, "{name} obj positions");
        assert_eq!(s.triangles, tris, "{name} obj triangles");
        for enc in [PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii] {
            let ply = dir.join(format!("{name}-{enc:?}.PLY"));
            write_ply(&ply, &PlyOut::new(pos, tris), enc).unwrap();
            let s = read_mesh(&ply).unwrap();
            assert_eq!(s.positions, pos, "{name} {enc:?} positions");
            assert_eq!(s.triangles, tris, "{name} {enc:?} triangles");
            assert_sequential_faces(&s);
        }
    }
    // Only the final files exist: no temporaries left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 6, "{names:?}");
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn quads_and_polygons_written_and_fanned() {
    let dir = temp_dir("quads");
    // A 2x1 grid of unit squares plus a pentagon on top.
    let pos = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
        [2.0, 1.0, 0.0],
        [1.0, 2.0, 0.0],
    ];
    let quads = [[0u32, 1, 4, 3], [1, 2, 5, 4]];
    let polys = vec![vec![0u32, 1, 4, 3], vec![1, 2, 5, 4], vec![3, 4, 5, 6]];
    let obj = dir.join("quads.obj");
    write_obj(&obj, &pos, &quads).unwrap();
    let s = read_mesh(&obj).unwrap();
    assert_eq!(
        s.triangles,
        vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]]
    );
    assert_eq!(s.source_face, vec![0, 0, 1, 1]);
    let text = std::fs::read_to_string(&obj).unwrap();
    assert!(text.contains("\nf 1 2 5 4\n"), "{text}");
    let ply = dir.join("polys.ply");
    write_ply(&ply, &PlyOut::new(&pos, &polys), PlyEncoding::default()).unwrap();
    let s = read_mesh(&ply).unwrap();
    // Face 2 (3,4,5,6) has 4 collinear with 3 and 5: the fan avoids a zero-area triangle.
    assert_eq!(s.triangles.len(), 6);
    assert_eq!(s.source_face, vec![0, 0, 1, 1, 2, 2]);
    for t in &s.triangles[4..] {
        let [a, b, c] = t.map(|i| pos[i as usize]);
        let cross_z = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        assert!(cross_z > 0.0, "{t:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ply_properties_and_validation() {
    let dir = temp_dir("props");
    let (pos, tris) = sample_mesh();
    let f: Vec<f64> = (0..pos.len()).map(|i| i as f64 / 3.0).collect();
    let g: Vec<f32> = (0..pos.len()).map(|i| i as f32 * 0.1).collect();
    let chart = [3, -1, 7, 0];
    let red = [255u8, 0, 1, 2];
    for enc in [PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii] {
        let path = dir.join("p.ply");
        let out = PlyOut::new(&pos, &tris)
            .vertex_property("f", PlyValues::F64(&f))
            .vertex_property("g", PlyValues::F32(&g))
            .face_property("chart", PlyValues::I32(&chart))
            .face_property("red", PlyValues::U8(&red));
        write_ply(&path, &out, enc).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(read_ply_vertex_property(&bytes, "f").unwrap(), f);
        let g2 = read_ply_vertex_property(&bytes, "g").unwrap();
        assert!(g2.iter().zip(&g).all(|(a, &b)| *a == f64::from(b)));
        assert_eq!(read_scalar_file(&path, "f").unwrap(), f);
        let s = read_ply(&bytes).unwrap();
        assert_eq!(
            (s.positions.as_slice(), s.triangles.as_slice()),
            (&pos[..], &tris[..])
        );
    }
    // Length mismatch: an error, and nothing is created.
    let path = dir.join("bad.ply");
    let out = PlyOut::new(&pos, &tris).face_property("chart", PlyValues::I32(&[1, 2]));
    let e = write_ply(&path, &out, PlyEncoding::Ascii).unwrap_err();
    assert_eq!(
        e.to_string(),
        "face property \"chart\" has 2 values but there are 4 faces"
    );
    assert!(!path.exists());
    // Out-of-range face index.
    let e = write_obj(&dir.join("bad.obj"), &pos, &[[0u32, 1, 99]]).unwrap_err();
    assert!(e.to_string().contains("vertex 99"), "{e}");
    // Unwritable directory: error, no file.
    let e = write_obj(&dir.join("no/such/dir/x.obj"), &pos, &tris).unwrap_err();
    assert!(matches!(e, IoError::Os { .. }), "{e}");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(left.len(), 1, "only p.ply remains");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn obj_variants() {
    let s = read_obj(
        b"# comment\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0 1.0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvn 0 0 1\ng grp\nusemtl m\ns 1\nf 1/1/1 2/2/1 3/1/1\nf -4//1 -2//1 -1//1\nf 1/2 3/1 4/1\nl 1 2\n",
    )
    .unwrap();
    assert_eq!(s.positions.len(), 4);
    assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
    // Quads (and a convex pentagon) are fan-triangulated.
    let s = read_obj(
        b"v 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0\r\nv -1 0.5 0\r\nf 1 2 3 4\r\nf 4 5 1 2 3\r\n",
    )
    .unwrap();
    assert_eq!(
        s.triangles,
        vec![[0, 1, 2], [0, 2, 3], [3, 4, 0], [3, 0, 1], [3, 1, 2]]
    );
    assert_eq!(s.source_face, vec![0, 0, 1, 1, 1]);
    // A non-convex (dart) quad is recorded, so validation rejects it naming the face.
    let s = read_obj(b"v 0 0 0\nv 2 0 0\nv 0.5 0.5 0\nv 0 2 0\nf 1 2 3\nf 1 2 3 4\n").unwrap();
    assert_eq!(s.polygon_issues, vec![(1, PolygonProblem::NonConvex)]);
    let e = topchart::mesh::TriMesh::from_soup(&s)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("input has polygons that cannot be fan-triangulated: 1 polygon (first face 1 is non-convex)"), "{e}");
    // A non-planar quad too.
    let s = read_obj(b"v 0 0 0\nv 1 0 0\nv 1 1 0.2\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    assert_eq!(s.polygon_issues, vec![(0, PolygonProblem::NonPlanar)]);
    // A nearly planar quad (1e-9 relative) is accepted.
    read_obj(b"v 0 0 0\nv 1 0 0\nv 1 1 1e-9\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    // Too few vertices, bad numbers, bad indices.
    let e = read_obj(b"v 0 0 0\nv 1 0 0\nf 1 2\n").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("face 0 (line 3) has only 2 vertices"),
        "{e}"
    );
    let e = read_obj(b"v 0 0 0\nv 1 0 0\nv 1 1 O.5\n").unwrap_err();
    assert_eq!(e.to_string(), "line 3: cannot parse number \"O.5\"");
    let e = read_obj(b"v 0 0 0\nf 1 2 -3\n").unwrap_err();
    assert_eq!(e.to_string(), "face 0 (line 2) has invalid vertex index -3");
    // NaN / inf coordinates are kept for validation to report.
    let s = read_obj(b"v nan 0 0\nv inf 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\n").unwrap();
    assert!(s.positions[0][0].is_nan() && s.positions[1][0].is_infinite());
    assert_eq!(s.triangles.len(), 2);
    assert!(matches!(read_obj(b""), Err(IoError::Empty)));
    assert!(matches!(
        read_obj(b"# nothing\nv 0 0 0\n"),
        Err(IoError::NoFaces)
    ));
}

#[test]
fn off_variants() {
    let s = read_off(
        b"# leading comment\nOFF # keyword\n\n# counts next\n4 2 5\n0 0 0\n1 0 0 # trailing\n1 1 0\n\n0 1 0\n3 0 1 2\n# between faces\n3 0 2 3 0.5 0.5 0.5 1\n",
    )
    .unwrap();
    assert_eq!(s.positions.len(), 4);
    assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    let s = read_off(b"COFF\n4 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n0 1 0 1 1 1 1\n4 0 1 2 3\n").unwrap();
    assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(s.source_face, vec![0, 0]);
    let s = read_off(b"NOFF 3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n").unwrap();
    assert_eq!(s.positions[2], [0.0, 1.0, 0.0]);
    let s = read_off(b"OFF\n5 1 0\n0 0 0\n2 0 0\n0.5 0.5 0\n0 2 0\n0 0 0\n4 0 1 2 3\n").unwrap();
    assert_eq!(s.polygon_issues, vec![(0, PolygonProblem::NonConvex)]);
    let e = read_off(b"OFF\n3498 7000 0\n0 0 0\n1 0 0\n").unwrap_err();
    assert_eq!(
        e.to_string(),
        "truncated file: header declares 3498 vertices but only 2 were found"
    );
    let e = read_off(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 zero\n3 0 1 2\n").unwrap_err();
    assert_eq!(e.to_string(), "line 5: cannot parse number \"zero\"");
    assert!(matches!(read_off(b"\n\n"), Err(IoError::Empty)));
    assert!(matches!(read_off(b"OFF\n0 0 0\n"), Err(IoError::NoFaces)));
}

/// A big-endian PLY with float and uchar coordinates types, extra vertex properties, a list
/// in the vertex element, extra elements before, between and after, and a uchar index list.
fn big_endian_ply() -> Vec<u8> {
    let mut b = b"ply\nformat binary_big_endian 1.0\ncomment extra elements everywhere\nobj_info x\nelement camera 1\nproperty float view_x\nproperty list uint8 int32 tags\nelement vertex 4\nproperty float32 x\nproperty uchar flags\nproperty float y\nproperty double z\nproperty list ushort float junk\nproperty ushort quality\nelement material 2\nproperty uchar r\nproperty short s\nelement face 2\nproperty list uchar uchar vertex_indices\nproperty int chart\nproperty list uint uint more\nelement tail 1\nproperty list char char t\nend_header\n".to_vec();
    b.extend(1.5f32.to_be_bytes());
    b.extend([2, 0, 0, 0, 1, 0, 0, 0, 2]);
    let pts = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    for (i, p) in pts.iter().enumerate() {
        b.extend(p[0].to_be_bytes());
        b.push(0xAB);
        b.extend(p[1].to_be_bytes());
        b.extend(f64::from(p[2]).to_be_bytes());
        b.extend((i as u16).to_be_bytes());
        for _ in 0..i {
            b.extend(9.0f32.to_be_bytes());
        }
        b.extend(77u16.to_be_bytes());
    }
    b.extend([1, 0, 2, 2, 0, 3]);
    b.extend([3, 0, 1, 2]);
    b.extend(5i32.to_be_bytes());
    b.extend(1u32.to_be_bytes());
    b.extend(42u32.to_be_bytes());
    b.extend([3, 0, 2, 3]);
    b.extend((-5i32).to_be_bytes());
    b.extend(0u32.to_be_bytes());
    b.extend([2, 1, 2]);
    b
}

#[test]
fn ply_big_endian_extra_properties_and_elements() {
    let b = big_endian_ply();
    let s = read_ply(&b).unwrap();
    assert_eq!(
        s.positions,
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0]
        ]
    );
    assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(
        read_ply_vertex_property(&b, "quality").unwrap(),
        vec![77.0; 4]
    );
    assert_eq!(
        read_ply_vertex_property(&b, "flags").unwrap(),
        vec![171.0; 4]
    );
    let e = read_ply_vertex_property(&b, "junk").unwrap_err();
    assert!(e.to_string().contains("no scalar property \"junk\""), "{e}");
    for cut in 0..b.len() {
        assert!(read_ply(&b[..cut]).is_err(), "cut at {cut}");
    }
}

#[test]
fn ply_ascii_and_header_errors() {
    let good = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty int x\nproperty short y\nproperty float z\nproperty double f\nelement face 1\nproperty list int uint vertex_index\nend_header\n0 0 0 0.25\n1 0 0 -1e3\n1 1 0 nan\n0 1 0 inf\n4 0 1 2 3\n";
    let s = read_ply(good).unwrap();
    assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    let f = read_ply_vertex_property(good, "f").unwrap();
    assert_eq!(f[..2], [0.25, -1000.0]);
    assert!(f[2].is_nan() && f[3].is_infinite());
    let cases: &[(&[u8], &str)] = &[
        (b"plx\n", "not a PLY file"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\n", "expected end_header"),
        (b"ply\nformat ascii 1.0\nproperty float x\nend_header\n", "property before any element"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n", "unknown type"),
        (b"ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown format"),
        (b"ply\nformat ascii 1.0\nelement vertex -3\nend_header\n", "bad element count"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float y\nproperty float z\nend_header\n0 0\n", "no scalar property \"x\""),
        (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", "face 0 has invalid vertex index -1"),
        (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "header declares 2 faces but only 1 were found"),
        (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n", "file has no faces"),
    ];
    for (bytes, want) in cases {
        let e = read_ply(bytes).unwrap_err().to_string();
        assert!(e.contains(want), "{e:?} should contain {want:?}");
    }
}

fn stl_ascii() -> &'static [u8] {
    b"solid cube part\n  facet normal 0 0 -1\n    outer loop\n      vertex 0 0 0\n      vertex 0 1 0\n      vertex 1 0 0\n    endloop\n  endfacet\n  facet normal 0 0 -1\n    outer loop\n      vertex 1 0 0\n      vertex 0 1 0\n      vertex 1 1 -0.0\n    endloop\n  endfacet\n  FACET NORMAL 0 0 1\n    OUTER LOOP\n      VERTEX -0 0 0\n      VERTEX 1 0 0\n      VERTEX 0 0 1e0\n    ENDLOOP\n  ENDFACET\nendsolid cube part\n"
}

fn stl_binary(header: &[u8], tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = header.to_vec();
    b.resize(80, 0);
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0u8; 12]);
        for p in t {
            for c in p {
                b.extend(c.to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

#[test]
fn stl_ascii_and_binary_weld() {
    let s = read_stl(stl_ascii()).unwrap();
    assert_eq!(
        s.positions,
        vec![
            [0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, -0.0],
            [0.0, 0.0, 1.0]
        ]
    );
    assert_eq!(s.triangles, vec![[0, 1, 2], [2, 1, 3], [0, 2, 4]]);
    assert_sequential_faces(&s);
    let tris = [
        [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, -0.0]],
        [[-0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    ];
    // The header starts with "solid" yet the size says binary.
    for header in [&b"solid exported by a careless tool"[..], b"binary"] {
        let b = stl_binary(header, &tris);
        let t = read_stl(&b).unwrap();
        assert_eq!(t.positions, s.positions);
        assert_eq!(t.triangles, s.triangles);
        let e = read_stl(&b[..b.len() - 7]).unwrap_err();
        assert!(
            e.to_string().contains("binary STL declares 3 triangles"),
            "{e}"
        );
    }
    // Near-equal coordinates are not welded.
    let b = stl_binary(
        b"x",
        &[
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            [[1e-30, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        ],
    );
    assert_eq!(read_stl(&b).unwrap().positions.len(), 4);
    assert!(matches!(
        read_stl(&stl_binary(b"x", &[])),
        Err(IoError::NoFaces)
    ));
    let e = read_stl(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n").unwrap_err();
    assert!(e.to_string().contains("facet 0 has 2 vertices"), "{e}");
    let e = read_stl(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0,5\n")
        .unwrap_err();
    assert_eq!(e.to_string(), "line 5: cannot parse number \"0,5\"");
    // Cut anywhere before "endsolid": an error.
    let a = stl_ascii();
    let end = a.len() - "endsolid cube part\n".len() + "endsolid".len();
    for cut in 0..end {
        assert!(read_stl(&a[..cut]).is_err(), "cut at {cut}");
    }
}

#[test]
fn scalar_column() {
    let v = read_scalar_column(b"# values\n1\n-2.5e-3\n\n  3 # third\nnan\n").unwrap();
    assert_eq!(v[..3], [1.0, -0.0025, 3.0]);
    assert!(v[3].is_nan());
    let e = read_scalar_column(b"1\n2\n3x\n").unwrap_err();
    assert_eq!(e.to_string(), "line 3: cannot parse number \"3x\"");
    let dir = temp_dir("scalar");
    let p = dir.join("f.txt");
    std::fs::write(&p, "0.5\n1.5\n").unwrap();
    assert_eq!(read_scalar_file(&p, "f").unwrap(), vec![0.5, 1.5]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn read_mesh_dispatch() {
    let dir = temp_dir("dispatch");
    let cases: [(&str, &[u8]); 5] = [
        ("a.OBJ", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        ("b.Off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
        ("c.stl", stl_ascii()),
        ("d.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
        ("e.ply", &big_endian_ply()),
    ];
    for (name, bytes) in cases {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        let s = read_mesh(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!s.triangles.is_empty());
    }
    let p = dir.join("x.gltf");
    std::fs::write(&p, b"{}").unwrap();
    let e = read_mesh(&p).unwrap_err().to_string();
    assert!(e.contains("unknown mesh file extension \"gltf\""), "{e}");
    let e = read_mesh(&dir.join("missing.obj")).unwrap_err();
    assert!(matches!(e, IoError::Os { .. }));
    // Parse errors name the file.
    let p = dir.join("bad.off");
    std::fs::write(&p, b"OFF\n9 9 0\n").unwrap();
    let e = read_mesh(&p).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: truncated file", p.display())),
        "{e}"
    );
    assert!(!e.contains('\n'));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Prefixes of every shared file: never a panic; an error wherever truncation is detectable.
#[test]
fn truncated_shared_files() {
    for (file, _, _, _) in manifest() {
        let bytes = std::fs::read(meshes_dir().join(&file)).unwrap();
        let format = MeshFormat::from_path(Path::new(&file)).unwrap();
        let full = read_mesh_bytes(&bytes, format);
        let n = bytes.len();
        let mut cuts: Vec<usize> = (0..16).map(|k| n * k / 16).collect();
        cuts.extend([1, 2, 3, 10, 50, 100, 200, 300].iter().filter(|&&c| c < n));
        for cut in cuts {
            let r = read_mesh_bytes(&bytes[..cut], format);
            match format {
                // Counted formats: any real truncation is detected.
                MeshFormat::Off | MeshFormat::Ply | MeshFormat::Stl => {
                    assert!(r.is_err(), "{file} cut at {cut}/{n} parsed");
                }
                // OBJ has no counts: a prefix cut at a line end is a smaller valid mesh.
                MeshFormat::Obj => {
                    if let (Ok(part), Ok(whole)) = (&r, &full) {
                        assert!(part.triangles.len() <= whole.triangles.len());
                    }
                }
            }
        }
    }
    // Small binary PLY: every prefix fails.
    let bytes = std::fs::read(meshes_dir().join("bob_small.ply")).unwrap();
    for cut in 0..bytes.len() {
        assert!(read_ply(&bytes[..cut]).is_err(), "bob_small cut at {cut}");
    }
    // Small OFF: every prefix that stops before the last face's final index fails.
    let bytes = std::fs::read(meshes_dir().join("degtri_four.off")).unwrap();
    let last = bytes.trim_ascii_end().len() - 1;
    for cut in 0..last {
        assert!(read_off(&bytes[..cut]).is_err(), "degtri_four cut at {cut}");
    }
}

/// Simple deterministic corruption: flip bytes of small files; any result but a panic is fine.
#[test]
fn corrupted_files_never_panic() {
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let mut inputs: Vec<(MeshFormat, Vec<u8>)> = vec![
        (
            MeshFormat::Ply,
            std::fs::read(meshes_dir().join("bob_small.ply")).unwrap(),
        ),
        (
            MeshFormat::Off,
            std::fs::read(meshes_dir().join("eightsim.off")).unwrap(),
        ),
        (MeshFormat::Ply, big_endian_ply()),
        (MeshFormat::Stl, stl_ascii().to_vec()),
        (
            MeshFormat::Obj,
            b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1 2/2 3/3 4/4\nf -1 -2 -3\n".to_vec(),
        ),
    ];
    let (p, t) = sample_mesh();
    let mut buf = Vec::new();
    topchart::io::write_ply_to(&mut buf, &PlyOut::new(&p, &t), PlyEncoding::Ascii).unwrap();
    inputs.push((MeshFormat::Ply, buf));
    for (format, original) in &inputs {
        for _ in 0..400 {
            let mut b = original.clone();
            for _ in 0..1 + next() % 4 {
                let i = (next() as usize) % b.len();
                b[i] = match next() % 4 {
                    0 => b[i] ^ (1 << (next() % 8)),
                    1 => b' ',
                    2 => b'9',
                    _ => 0xFF,
                };
            }
            let _ = read_mesh_bytes(&b, *format);
            let _ = read_ply_vertex_property(&b, "x");
        }
    }
}

#[test]
fn hostile_headers_fail_fast() {
    let start = Instant::now();
    let tiny_ply = |format: &str, count: &str| {
        format!(
            "ply\nformat {format} 1.0\nelement vertex {count}\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n"
        )
        .into_bytes()
    };
    for format in ["binary_little_endian", "binary_big_endian", "ascii"] {
        for count in ["1000000000000", "4294967295", "18446744073709551615"] {
            let e = read_ply(&tiny_ply(format, count)).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains("truncated") || msg.contains("exceeds"),
                "{msg}"
            );
            assert!(read_ply_vertex_property(&tiny_ply(format, count), "x").is_err());
        }
    }
    // Faces with huge list counts and huge face counts.
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nelement face 1000000000000\nproperty list uint uint vertex_indices\nend_header\n".to_vec();
    b.extend(u32::MAX.to_le_bytes());
    b.extend([0u8; 64]);
    assert!(read_ply(&b).is_err());
    // An extra element of 10^12 list-carrying rows.
    let b = b"ply\nformat binary_little_endian 1.0\nelement junk 1000000000000\nproperty list uchar double v\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n\x05";
    assert!(read_ply(b).is_err());
    assert!(read_off(b"OFF\n1000000000000 1000000000000 0\n0 0 0\n").is_err());
    assert!(read_off(b"OFF\n3 1000000000000 0\n0 0 0\n0 0 0\n0 0 0\n3 0 1 2\n").is_err());
    assert!(read_off(b"OFF\n3 1 0\n0 0 0\n0 0 0\n0 0 0\n1000000000000 0 1 2\n").is_err());
    let mut stl = vec![0u8; 80];
    stl.extend(u32::MAX.to_le_bytes());
    stl.extend([0u8; 100]);
    let e = read_stl(&stl).unwrap_err();
    assert!(
        e.to_string()
            .contains("binary STL declares 4294967295 triangles"),
        "{e}"
    );
    assert!(
        start.elapsed() < Duration::from_secs(2),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn long_lines_are_handled() {
    // 64 MB lines: a comment, a number with 64M digits, a face with a huge index.
    let n = 64 << 20;
    let mut comment = b"# ".to_vec();
    comment.resize(n, b'x');
    comment.extend(b"\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_eq!(read_obj(&comment).unwrap().triangles.len(), 1);
    let mut num = b"v 0 0 ".to_vec();
    num.resize(n, b'7');
    num.extend(b"\nf 1 1 1\n");
    let s = read_obj(&num).unwrap();
    assert!(s.positions[0][2].is_infinite());
    let mut junk = b"v 0 0 ".to_vec();
    junk.resize(n, b'z');
    let e = read_obj(&junk).unwrap_err().to_string();
    assert!(
        e.len() < 200 && e.starts_with("line 1: cannot parse number"),
        "{e}"
    );
    let mut face = b"v 0 0 0\nf 1 1 ".to_vec();
    face.resize(n, b'9');
    let e = read_obj(&face).unwrap_err().to_string();
    assert!(e.len() < 200, "{e}");
}

/// Cross-check the PLY writer with an independent reader (python `plyfile`).
#[test]
fn plyfile_reads_our_output() {
    let required = std::env::var("TOPCHART_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
    let has_plyfile = std::process::Command::new("python3")
        .args(["-c", "import plyfile"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_plyfile {
        assert!(
            !required,
            "TOPCHART_REQUIRE_PYTHON=1 but `python3 -c \"import plyfile\"` fails (pip install plyfile)"
        );
        eprintln!("SKIPPED plyfile_reads_our_output: python3 with plyfile not available");
        return;
    }
    let dir = temp_dir("plyfile");
    let (pos, tris) = sample_mesh();
    let f: Vec<f64> = vec![0.125, -1.0 / 3.0, 1e-17, 42.0, -7.5];
    let chart = [0, 5, -2, 123456];
    let red = [255u8, 0, 17, 3];
    let green = [1u8, 2, 3, 4];
    let blue = [9u8, 8, 7, 6];
    let script = r#"
import sys
from plyfile import PlyData
d = PlyData.read(sys.argv[1])
v = d['vertex']; f = d['face']
print(len(v.data), len(f.data))
print(' '.join(repr(float(x)) for x in v['f']))
print(' '.join(repr(float(x)) for x in v['y']))
print(' '.join(str(int(x)) for x in f['chart']))
print(' '.join('%d,%d,%d' % (r, g, b) for r, g, b in zip(f['red'], f['green'], f['blue'])))
print(' '.join('-'.join(str(int(i)) for i in t) for t in f['vertex_indices']))
"#;
    let script_path = dir.join("check.py");
    std::fs::write(&script_path, script).unwrap();
    for enc in [PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii] {
        let path = dir.join(format!("out-{enc:?}.ply"));
        let out = PlyOut::new(&pos, &tris)
            .vertex_property("f", PlyValues::F64(&f))
            .face_property("chart", PlyValues::I32(&chart))
            .face_property("red", PlyValues::U8(&red))
            .face_property("green", PlyValues::U8(&green))
            .face_property("blue", PlyValues::U8(&blue));
        write_ply(&path, &out, enc).unwrap();
        let o = std::process::Command::new("python3")
            .arg(&script_path)
            .arg(&path)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8(o.stdout).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "5 4");
        let parse = |l: &str| -> Vec<f64> { l.split(' ').map(|x| x.parse().unwrap()).collect() };
        assert_eq!(parse(lines[1]), f, "{enc:?} f");
        let y: Vec<f64> = pos.iter().map(|p| p[1]).collect();
        assert_eq!(parse(lines[2]), y, "{enc:?} y");
        assert_eq!(lines[3], "0 5 -2 123456");
        assert_eq!(lines[4], "255,1,9 0,2,8 17,3,7 3,4,6");
        assert_eq!(lines[5], "0-1-2 0-2-3 1-3-4 4-2-0");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
