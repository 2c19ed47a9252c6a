//! Self-test of the independent layout checker (`tests/layout_check`): hand-built output
//! directories, valid and broken in one way each.

mod layout_check;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use layout_check::{LayoutReport, check_layout};
use serde_json::{Value, json};
use topchart::io::{PlyEncoding, PlyOut, PlyProperty, PlyValues, write_ply};

/// A layout output in memory.
#[derive(Clone)]
struct Case {
    pos: Vec<[f64; 3]>,
    tris: Vec<[u32; 3]>,
    chart: Vec<i32>,
    layout: Value,
}

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("layout_checker_selftest")
        .join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

impl Case {
    fn write(&self, name: &str) -> PathBuf {
        let dir = out_dir(name);
        let f: Vec<f64> = self.pos.iter().map(|p| p[2]).collect();
        write_ply(
            &dir.join("charts.ply"),
            &PlyOut {
                positions: &self.pos,
                faces: &self.tris,
                vertex_properties: vec![PlyProperty {
                    name: "f".into(),
                    values: PlyValues::F64(&f),
                }],
                face_properties: vec![PlyProperty {
                    name: "chart".into(),
                    values: PlyValues::I32(&self.chart),
                }],
            },
            PlyEncoding::BinaryLittleEndian,
        )
        .unwrap();
        std::fs::write(
            dir.join("layout.json"),
            serde_json::to_string_pretty(&self.layout).unwrap(),
        )
        .unwrap();
        dir
    }

    fn check(&self, name: &str, input: Option<&Path>) -> Result<LayoutReport, String> {
        check_layout(&self.write(name), input)
    }

    /// Assert the check fails with a message containing every needle.
    fn expect_err(&self, name: &str, input: Option<&Path>, needles: &[&str]) {
        let e = match self.check(name, input) {
            Ok(_) => panic!("{name}: accepted, expected an error containing {needles:?}"),
            Err(e) => e,
        };
        eprintln!("{name}: {e}");
        assert!(!e.contains('\n'), "{name}: multi-line message {e:?}");
        for n in needles {
            assert!(e.contains(n), "{name}: {e:?} does not mention {n:?}");
        }
    }
}

/// layout.json with the given charts `(id, kind, corners)` and saddles `(vertex, multiplicity)`.
fn layout(
    input: (usize, usize),
    charts: &[(usize, &str, Vec<u32>)],
    saddles: &[(u32, u32)],
) -> Value {
    let mut critical = vec![
        json!({"vertex": 0, "kind": "maximum", "multiplicity": 1, "value": 1.0}),
        json!({"vertex": 1, "kind": "minimum", "multiplicity": 1, "value": 0.0}),
    ];
    for &(v, m) in saddles {
        critical.push(json!({"vertex": v, "kind": "saddle", "multiplicity": m, "value": 0.5}));
    }
    json!({
        "format": "topchart-layout",
        "version": 1,
        "input": {"vertices": input.0, "faces": input.1, "euler_characteristic": 2, "genus": 0},
        "parameters": {"field": "harmonic"},
        "critical_points": critical,
        "reeb_graph": {"nodes": [{"vertex": 0}, {"vertex": 1}], "arcs": [{"lower": 1, "upper": 0}]},
        "charts": charts
            .iter()
            .map(|(id, kind, corners)| json!({"id": id, "kind": kind, "corners": corners}))
            .collect::<Vec<_>>(),
        "timings_s": {"field": 0.0, "reeb": 0.0, "chart": 0.0, "t_removal": 0.0, "total": 0.0},
    })
}

/// Cube faces: (normal axis, side is max, u axis, v axis) with u × v the outward normal.
const CUBE_FACES: [(usize, bool, usize, usize); 6] = [
    (0, true, 1, 2),
    (0, false, 2, 1),
    (1, true, 2, 0),
    (1, false, 0, 2),
    (2, true, 0, 1),
    (2, false, 1, 0),
];

/// The unit cube `[0, 1]^3`, every face a `k × k` grid of squares split into two triangles.
/// The 8 cube corners are vertices 0..8; `tri_at[face][a][b]` are the two triangles of square
/// `(a, b)` of a face.
struct Cube {
    k: usize,
    pos: Vec<[f64; 3]>,
    tris: Vec<[u32; 3]>,
    index: HashMap<[usize; 3], u32>,
    tri_at: Vec<Vec<Vec<[usize; 2]>>>,
}

impl Cube {
    fn new(k: usize) -> Self {
        let mut c = Cube {
            k,
            pos: Vec::new(),
            tris: Vec::new(),
            index: HashMap::new(),
            tri_at: Vec::new(),
        };
        for g in 0..8 {
            c.vertex([g & 1, (g >> 1) & 1, (g >> 2) & 1].map(|b| b * k));
        }
        for face in 0..6 {
            let mut at = vec![vec![[0; 2]; k]; k];
            for (a, row) in at.iter_mut().enumerate() {
                for (b, slot) in row.iter_mut().enumerate() {
                    let p00 = c.pt(face, a, b);
                    let p10 = c.pt(face, a + 1, b);
                    let p11 = c.pt(face, a + 1, b + 1);
                    let p01 = c.pt(face, a, b + 1);
                    *slot = [c.tris.len(), c.tris.len() + 1];
                    c.tris.push([p00, p10, p11]);
                    c.tris.push([p00, p11, p01]);
                }
            }
            c.tri_at.push(at);
        }
        c
    }

    fn vertex(&mut self, g: [usize; 3]) -> u32 {
        let k = self.k as f64;
        let n = self.pos.len() as u32;
        *self.index.entry(g).or_insert_with(|| {
            self.pos.push(g.map(|x| x as f64 / k));
            n
        })
    }

    /// Vertex at grid point `(a, b)` of a face.
    fn pt(&mut self, face: usize, a: usize, b: usize) -> u32 {
        let (axis, max, u, v) = CUBE_FACES[face];
        let mut g = [0; 3];
        g[axis] = if max { self.k } else { 0 };
        g[u] = a;
        g[v] = b;
        self.vertex(g)
    }

    /// Corners of the rectangle `[a0, a1] × [b0, b1]` of a face, counter-clockwise from
    /// outside; with `mid`, the midpoints of its sides too (an octagon).
    fn rect_corners(&mut self, face: usize, [a0, a1, b0, b1]: [usize; 4], mid: bool) -> Vec<u32> {
        let (am, bm) = ((a0 + a1) / 2, (b0 + b1) / 2);
        let pts: Vec<(usize, usize)> = if mid {
            vec![
                (a0, b0),
                (am, b0),
                (a1, b0),
                (a1, bm),
                (a1, b1),
                (am, b1),
                (a0, b1),
                (a0, bm),
            ]
        } else {
            vec![(a0, b0), (a1, b0), (a1, b1), (a0, b1)]
        };
        pts.into_iter().map(|(a, b)| self.pt(face, a, b)).collect()
    }

    /// A layout whose charts are rectangles of cube faces `(face, [a0, a1, b0, b1], octagon)`.
    fn case(&mut self, rects: &[(usize, [usize; 4], bool)], saddles: &[(u32, u32)]) -> Case {
        let mut chart = vec![-1; self.tris.len()];
        let mut charts = Vec::new();
        for (id, &(face, r, oct)) in rects.iter().enumerate() {
            for a in r[0]..r[1] {
                for b in r[2]..r[3] {
                    for t in self.tri_at[face][a][b] {
                        chart[t] = id as i32;
                    }
                }
            }
            let kind = if oct { "octagon" } else { "quad" };
            charts.push((id, kind, self.rect_corners(face, r, oct)));
        }
        assert!(
            chart.iter().all(|&c| c >= 0),
            "rectangles must cover the cube"
        );
        Case {
            pos: self.pos.clone(),
            tris: self.tris.clone(),
            chart,
            layout: layout((8, 12), &charts, saddles),
        }
    }

    /// One chart per cube face.
    fn faces_case(&mut self) -> Case {
        let k = self.k;
        let rects: Vec<_> = (0..6).map(|f| (f, [0, k, 0, k], false)).collect();
        self.case(&rects, &[])
    }
}

/// The coarse cube (8 vertices, 12 triangles) written as the input mesh.
fn cube_input() -> PathBuf {
    let c = Cube::new(1);
    let path = out_dir("input").join("cube.ply");
    write_ply(
        &path,
        &PlyOut {
            positions: &c.pos,
            faces: &c.tris,
            vertex_properties: vec![],
            face_properties: vec![],
        },
        PlyEncoding::Ascii,
    )
    .unwrap();
    path
}

#[test]
fn valid_cube_quads() {
    let input = cube_input();
    let r = Cube::new(3)
        .faces_case()
        .check("cube_quads", Some(&input))
        .unwrap();
    assert_eq!((r.charts, r.quads, r.octagons, r.saddles), (6, 6, 0, 0));
    assert_eq!((r.refined_vertices, r.refined_faces), (56, 108));
    assert_eq!((r.input_vertices, r.input_faces), (8, 12));
    assert_eq!((r.euler_characteristic, r.genus), (2, 0));
    assert!((r.total_area - 6.0).abs() < 1e-12);
    assert!((r.min_chart_area - 1.0).abs() < 1e-12);
    assert!((r.mean_chart_area - 1.0).abs() < 1e-12);
    assert!((r.min_angle_deg - 45.0).abs() < 1e-9);
    assert!((r.min_triangle_area - 1.0 / 18.0).abs() < 1e-12);
    assert_eq!(r.corner_valence.len(), 8);
    assert_eq!(r.max_corner_valence, 3);
    assert_eq!(r.valence_histogram(), BTreeMap::from([(3, 8)]));
    assert_eq!(r.min_side_edges, 3);
    for c in &r.per_chart {
        assert_eq!((c.faces, c.boundary_edges), (18, 12));
        assert_eq!(c.side_edges, vec![3; 4]);
        assert_eq!(c.side_neighbours.len(), 4);
        assert!(c.side_neighbours.iter().all(|&n| n != c.id));
    }
}

/// Octagons top and bottom (corners at the cube corners and edge midpoints), each side face
/// split into two quads; one saddle of multiplicity 2.
fn octagon_case(c: &mut Cube, top_octagon: bool) -> Case {
    let k = c.k;
    let h = k / 2;
    let mut rects = Vec::new();
    for (f, &(_, _, u, _)) in CUBE_FACES.iter().enumerate().take(4) {
        // The split coordinate is the one of u, v that is not z.
        if u == 2 {
            rects.push((f, [0, k, 0, h], false));
            rects.push((f, [0, k, h, k], false));
        } else {
            rects.push((f, [0, h, 0, k], false));
            rects.push((f, [h, k, 0, k], false));
        }
    }
    rects.push((4, [0, k, 0, k], top_octagon));
    rects.push((5, [0, k, 0, k], true));
    c.case(&rects, &[(2, 2)])
}

#[test]
fn valid_cube_octagons() {
    let input = cube_input();
    let mut c = Cube::new(4);
    let r = octagon_case(&mut c, true)
        .check("cube_octagons", Some(&input))
        .unwrap();
    assert_eq!((r.charts, r.quads, r.octagons, r.saddles), (10, 8, 2, 2));
    assert_eq!(r.corner_valence.len(), 16);
    assert_eq!(r.valence_histogram(), BTreeMap::from([(3, 16)]));
    assert_eq!(r.min_side_edges, 2);
    assert!((r.min_chart_area - 0.5).abs() < 1e-12);
    assert!((r.mean_chart_area - 0.6).abs() < 1e-12);
    let top = &r.per_chart[8];
    assert_eq!(top.side_edges, vec![2; 8]);
}

/// Octahedron split into 4 lunes (two triangles each, corners ±z and two equator vertices).
fn octahedron_case() -> Case {
    let o = topchart::mesh::shapes::octahedron();
    let chart = vec![0, 1, 2, 3, 0, 1, 2, 3];
    let charts = [
        (0, "quad", vec![2, 4, 0, 5]),
        (1, "quad", vec![1, 4, 2, 5]),
        (2, "quad", vec![3, 4, 1, 5]),
        (3, "quad", vec![0, 4, 3, 5]),
    ];
    Case {
        pos: o.positions,
        tris: o.triangles,
        chart,
        layout: layout((6, 8), &charts, &[]),
    }
}

#[test]
fn valid_octahedron_lunes() {
    let input = Path::new("builtin:octahedron");
    let r = octahedron_case().check("octa", Some(input)).unwrap();
    assert_eq!((r.charts, r.quads, r.octagons), (4, 4, 0));
    assert_eq!(r.valence_histogram(), BTreeMap::from([(2, 4), (4, 2)]));
    assert_eq!(r.max_corner_valence, 4);
    assert!((r.min_angle_deg - 60.0).abs() < 1e-9);
}

#[test]
fn octahedron_violations() {
    // Every triangle its own "quad": 3 corners each.
    let mut c = octahedron_case();
    c.chart = (0..8).collect();
    let tris = c.tris.clone();
    let charts: Vec<_> = (0..8).map(|i| (i, "quad", tris[i].to_vec())).collect();
    c.layout = layout((6, 8), &charts, &[]);
    c.expect_err(
        "octa_triangles",
        None,
        &["invariant 4", "chart 0", "3 corners", "expected 4"],
    );
    // Two opposite triangles in one chart.
    let mut c = octahedron_case();
    c.chart = vec![0, 1, 2, 3, 2, 1, 0, 3];
    c.expect_err(
        "octa_split",
        None,
        &["invariant 3", "chart 0 is not edge-connected"],
    );
    // Input mismatch: the layout claims another input.
    octahedron_case().expect_err(
        "octa_wrong_input",
        Some(Path::new("builtin:tetrahedron")),
        &["invariant 2", "input mesh has 4 vertices"],
    );
}

#[test]
fn corner_violations() {
    let mut cube = Cube::new(3);
    let base = cube.faces_case();
    let corners = |c: &Case, i: usize| -> Vec<u32> {
        serde_json::from_value(c.layout["charts"][i]["corners"].clone()).unwrap()
    };

    let mut c = base.clone();
    c.layout["charts"][2]["kind"] = json!("octagon");
    c.expect_err(
        "kind_count",
        None,
        &[
            "invariant 4",
            "chart 2",
            "octagon",
            "4 corners",
            "expected 8",
        ],
    );

    let mut c = base.clone();
    let mut k = corners(&c, 1);
    k.swap(1, 2);
    c.layout["charts"][1]["corners"] = json!(k);
    c.expect_err(
        "out_of_order",
        None,
        &["invariant 4", "chart 1", "out of boundary order"],
    );

    let mut c = base.clone();
    let mut k = corners(&c, 3);
    k.reverse();
    c.layout["charts"][3]["corners"] = json!(k);
    c.expect_err("clockwise", None, &["invariant 4", "chart 3", "clockwise"]);

    // Any starting corner is fine.
    let mut c = base.clone();
    let mut k = corners(&c, 3);
    k.rotate_left(1);
    c.layout["charts"][3]["corners"] = json!(k);
    c.check("rotated", None).unwrap();

    let mut c = base.clone();
    let mut k = corners(&c, 0);
    k[2] = k[0];
    c.layout["charts"][0]["corners"] = json!(k);
    c.expect_err(
        "duplicate_corner",
        None,
        &["invariant 4", "chart 0", "corners 0 and 2"],
    );

    let mut c = base.clone();
    let mut k = corners(&c, 0);
    k[1] = cube.pt(0, 1, 1);
    c.layout["charts"][0]["corners"] = json!(k);
    c.expect_err(
        "interior_corner",
        None,
        &["invariant 4", "chart 0", "not on the chart's boundary"],
    );

    let mut c = base.clone();
    let mut k = corners(&c, 0);
    k[3] = 1_000_000;
    c.layout["charts"][0]["corners"] = json!(k);
    c.expect_err(
        "bad_corner_index",
        None,
        &["invariant 4", "chart 0", "vertex 1000000"],
    );

    // T-junction: chart 0 moves its first corner along its side (still 4 corners in order),
    // so the cube corner it drops is a corner of the two other charts but not of chart 0.
    let mut c = base.clone();
    let mut k = corners(&c, 0);
    let dropped = k[0];
    k[0] = cube.pt(0, 1, 0);
    c.layout["charts"][0]["corners"] = json!(k);
    c.expect_err(
        "t_junction",
        None,
        &[
            "invariant 5",
            &format!("T-junction at vertex {dropped}:"),
            "not a corner of chart 0",
        ],
    );
}

#[test]
fn chart_id_violations() {
    let base = Cube::new(3).faces_case();

    let mut c = base.clone();
    let charts = c.layout["charts"].as_array_mut().unwrap();
    charts.push(json!({"id": 6, "kind": "quad", "corners": [0, 1, 2, 3]}));
    c.expect_err(
        "empty_chart",
        None,
        &["invariant 1", "chart 6 has no faces"],
    );

    let mut c = base.clone();
    c.layout["charts"][5]["id"] = json!(0);
    c.expect_err(
        "duplicate_id",
        None,
        &["invariant 1", "duplicate chart id 0"],
    );

    let mut c = base.clone();
    c.chart[10] = 6;
    c.expect_err(
        "face_out_of_range",
        None,
        &["invariant 1", "face 10", "chart 6"],
    );

    let mut c = base.clone();
    c.layout["charts"][4]["kind"] = json!("hexagon");
    c.expect_err("bad_kind", None, &["invariant 1", "chart 4", "kind"]);

    let mut c = base.clone();
    c.layout["format"] = json!("other");
    c.expect_err("bad_format", None, &["invariant 1", "format"]);
}

#[test]
fn disk_violations() {
    let mut cube = Cube::new(3);
    // +z and -z in one chart: two pieces.
    let mut c = cube.faces_case();
    for ch in &mut c.chart {
        if *ch == 5 {
            *ch = 4;
        }
    }
    c.layout["charts"].as_array_mut().unwrap().pop();
    c.expect_err(
        "two_pieces",
        None,
        &["invariant 3", "chart 4 is not edge-connected"],
    );

    // The four side faces in one chart: an annulus.
    let mut c = cube.faces_case();
    let map = [0, 0, 0, 0, 1, 2];
    for ch in &mut c.chart {
        *ch = map[*ch as usize];
    }
    let old = c.layout["charts"].as_array().unwrap().clone();
    c.layout["charts"] = json!([old[0], old[4], old[5]]);
    c.layout["charts"][1]["id"] = json!(1);
    c.layout["charts"][2]["id"] = json!(2);
    c.expect_err(
        "annulus",
        None,
        &["invariant 3", "chart 0 is not a disk", "2 boundary loops"],
    );

    // A chart of k = 4 squares touching itself at grid vertex (2, 2) of the top face.
    let mut cube = Cube::new(4);
    let mut c = cube.faces_case();
    let pinched = [(1, 1), (1, 0), (2, 0), (3, 0), (3, 1), (3, 2), (2, 2)];
    for a in 0..4 {
        for b in 0..4 {
            let id = if pinched.contains(&(a, b)) {
                4
            } else if (a, b) == (2, 1) {
                7
            } else {
                6
            };
            for t in cube.tri_at[4][a][b] {
                c.chart[t] = id;
            }
        }
    }
    let charts = c.layout["charts"].as_array_mut().unwrap();
    charts.push(json!({"id": 6, "kind": "quad", "corners": [0, 1, 2, 3]}));
    charts.push(json!({"id": 7, "kind": "quad", "corners": [0, 1, 2, 3]}));
    let v = cube.pt(4, 2, 2);
    c.expect_err(
        "pinched",
        None,
        &[
            "invariant 3",
            "chart 4 is not a disk",
            &format!("vertex {v} more than once"),
        ],
    );
}

#[test]
fn global_violations() {
    let input = cube_input();
    let mut cube = Cube::new(4);
    // A saddle without octagon.
    let mut c = cube.faces_case();
    c.layout["critical_points"]
        .as_array_mut()
        .unwrap()
        .push(json!({"vertex": 5, "kind": "saddle", "multiplicity": 1, "value": 0.5}));
    c.expect_err(
        "saddle_count",
        None,
        &["invariant 6", "0 octagon charts but 1 saddles"],
    );
    // Octagon layout with multiplicity 1 instead of 2.
    let mut c = octagon_case(&mut cube, true);
    c.layout["critical_points"][2]["multiplicity"] = json!(1);
    c.expect_err(
        "saddle_multiplicity",
        None,
        &["invariant 6", "2 octagon charts but 1 saddles"],
    );
    // The top chart as a quad: the edge midpoints are T-junctions on it.
    let c = octagon_case(&mut cube, false);
    let top = 8;
    c.expect_err(
        "octagon_as_quad",
        None,
        &[
            "invariant 5",
            "T-junction at vertex",
            &format!("chart {top}"),
        ],
    );
    // Euler characteristic.
    let mut c = cube.faces_case();
    c.layout["input"]["euler_characteristic"] = json!(0);
    c.layout["input"]["genus"] = json!(1);
    c.expect_err(
        "euler",
        None,
        &["invariant 2", "Euler characteristic of charts.ply is 2"],
    );
    // Open mesh.
    let mut c = cube.faces_case();
    c.tris.pop();
    c.chart.pop();
    c.expect_err("open", None, &["invariant 2", "charts.ply"]);
    // An input vertex moved.
    let mut c = cube.faces_case();
    c.pos[3][0] = f64::from_bits(c.pos[3][0].to_bits() + 1);
    c.expect_err(
        "moved_input_vertex",
        Some(&input),
        &["invariant 2", "vertex 3"],
    );
    // A refined vertex pushed out of the surface: the area changes.
    let mut c = cube.faces_case();
    let v = cube.pt(4, 2, 2) as usize;
    c.pos[v][2] += 0.01;
    c.expect_err("area", Some(&input), &["invariant 2", "total area"]);
    c.check("area_no_input", None).unwrap();
}

#[test]
fn zero_area_triangle() {
    let mut cube = Cube::new(3);
    let mut c = cube.faces_case();
    // Replace triangle 0 by a tiny inner triangle and six around it.
    let [a, b, d] = c.tris[0];
    let p = |v: u32| c.pos[v as usize];
    let g: [f64; 3] = std::array::from_fn(|i| (p(a)[i] + p(b)[i] + p(d)[i]) / 3.0);
    let eps = 1e-8;
    let toward = |x: u32, y: u32| -> [f64; 3] {
        std::array::from_fn(|i| g[i] + eps * ((p(x)[i] + p(y)[i]) / 2.0 - g[i]))
    };
    let q = [toward(a, b), toward(b, d), toward(d, a)];
    let n = c.pos.len() as u32;
    c.pos.extend(q);
    let (q1, q2, q3) = (n, n + 1, n + 2);
    let normal = |t: [u32; 3], pos: &[[f64; 3]]| {
        let [x, y, z] = t.map(|v| pos[v as usize]);
        let u: [f64; 3] = std::array::from_fn(|i| y[i] - x[i]);
        let w: [f64; 3] = std::array::from_fn(|i| z[i] - x[i]);
        [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ]
    };
    let n0 = normal([a, b, d], &c.pos);
    let new = [
        [q1, q2, q3],
        [a, b, q1],
        [b, q2, q1],
        [b, d, q2],
        [d, q3, q2],
        [d, a, q3],
        [a, q1, q3],
    ];
    let ch = c.chart[0];
    c.tris[0] = new[0];
    for &t in &new[1..] {
        c.tris.push(t);
        c.chart.push(ch);
    }
    for t in std::iter::once(0).chain(c.tris.len() - 6..c.tris.len()) {
        let nt = normal(c.tris[t], &c.pos);
        assert!(nt.iter().zip(&n0).map(|(x, y)| x * y).sum::<f64>() > 0.0);
    }
    c.expect_err(
        "zero_area",
        None,
        &["invariant 7", "face 0", &format!("chart {ch}"), "zero area"],
    );
}

/// Invariant 6 for a layout refined by Catmull–Clark subdivision (`"subdivided": true`): no
/// octagons, the unrefined octagons are the saddles, one cap per extremum with at least 3
/// sides, and `4 · quads + 8 · octagons + Σ cap_sides` charts.
#[test]
fn subdivided_layouts() {
    let input = cube_input();
    let mut cube = Cube::new(3);
    // The cube's 6 quads as the refinement of two caps with 3 sides each.
    let mut c = cube.faces_case();
    c.layout["subdivided"] = json!(true);
    c.layout["unrefined"] = json!({"quads": 0, "octagons": 0, "cap_sides": [3, 3]});
    let r = c.check("subdivided_valid", Some(&input)).unwrap();
    assert_eq!(
        r.unrefined,
        Some(layout_check::Unrefined {
            quads: 0,
            octagons: 0,
            cap_sides: vec![3, 3]
        })
    );
    assert_eq!((r.charts, r.octagons), (6, 0));
    // `"subdivided": false` is the usual rule.
    let mut c = cube.faces_case();
    c.layout["subdivided"] = json!(false);
    assert_eq!(c.check("subdivided_false", None).unwrap().unrefined, None);
    // Wrong chart count.
    let mut c = cube.faces_case();
    c.layout["subdivided"] = json!(true);
    c.layout["unrefined"] = json!({"quads": 1, "octagons": 0, "cap_sides": [3, 3]});
    c.expect_err(
        "subdivided_count",
        None,
        &[
            "invariant 6",
            "6 charts after the subdivision",
            "expected 10",
        ],
    );
    // A cap with 2 sides.
    c.layout["unrefined"] = json!({"quads": 0, "octagons": 0, "cap_sides": [2, 4]});
    c.expect_err(
        "subdivided_cap2",
        None,
        &["invariant 6", "cap 0 had 2 sides"],
    );
    // One cap for two extrema.
    c.layout["unrefined"] = json!({"quads": 0, "octagons": 0, "cap_sides": [6]});
    c.expect_err(
        "subdivided_caps",
        None,
        &["invariant 6", "1 caps before the subdivision but 2 extrema"],
    );
    // A saddle, but no octagon before the subdivision.
    let mut s = c.clone();
    s.layout["unrefined"] = json!({"quads": 0, "octagons": 0, "cap_sides": [3, 3]});
    s.layout["critical_points"]
        .as_array_mut()
        .unwrap()
        .push(json!({"vertex": 5, "kind": "saddle", "multiplicity": 1, "value": 0.5}));
    s.expect_err(
        "subdivided_saddles",
        None,
        &[
            "invariant 6",
            "0 octagon charts before the subdivision but 1 saddles",
        ],
    );
    // Octagons left in a subdivided layout.
    let mut o = octagon_case(&mut cube, true);
    o.layout["subdivided"] = json!(true);
    o.layout["unrefined"] = json!({"quads": 0, "octagons": 2, "cap_sides": [3, 3]});
    o.expect_err(
        "subdivided_octagons",
        None,
        &["invariant 6", "subdivided but has 2 octagon charts"],
    );
    // Schema: `unrefined` missing, `subdivided` not a boolean.
    let mut c = cube.faces_case();
    c.layout["subdivided"] = json!(true);
    c.expect_err(
        "subdivided_no_record",
        None,
        &["invariant 1", "\"unrefined\""],
    );
    c.layout["subdivided"] = json!("yes");
    c.expect_err(
        "subdivided_not_bool",
        None,
        &["invariant 1", "subdivided is not a boolean"],
    );
}
