//! Turning file faces into soup triangles: triangles pass through unchanged; polygons are
//! fan-triangulated only when they are planar and convex.
//!
//! Rule (shared by OBJ, OFF and PLY):
//! * planar: every vertex lies within `1e-6 × d` of the best-fit plane (centroid and Newell
//!   normal), where `d` is the polygon's bounding-box diagonal (a diameter estimate);
//! * convex: walking the boundary, every turn is to the left within an angular tolerance of
//!   `1e-6` rad (so exactly or nearly collinear vertices are allowed, reflex corners and spikes
//!   are not) and the turns add up to one full turn (rejecting star polygons);
//! * zero-length edges (a repeated position) are skipped by the convexity test; the resulting
//!   degenerate triangle is left for mesh validation to report;
//! * polygons with non-finite coordinates are fanned unchecked (validation names the vertex).
//!
//! The fan apex is chosen to avoid zero-area triangles when collinear vertices are present.

use super::error::{FaceProblem, IoError};
use crate::mesh::trimesh::{cross, dot, norm, sub};
use crate::mesh::{PolygonProblem, TriangleSoup};

/// Angular / relative tolerance of the planarity and convexity tests.
const TOL: f64 = 1e-6;
/// Polygons larger than this are fanned from vertex 0 without searching a better apex
/// (the search is quadratic).
const APEX_SEARCH_MAX: usize = 64;

/// Accumulates triangles face by face.
pub(crate) struct SoupBuilder {
    soup: TriangleSoup,
    faces: u64,
    scratch: Vec<[f64; 3]>,
}

impl SoupBuilder {
    /// A builder over `positions` with room for `triangles` triangles.
    pub(crate) fn new(positions: Vec<[f64; 3]>, triangles: usize) -> Self {
        Self {
            soup: TriangleSoup {
                positions,
                triangles: Vec::with_capacity(triangles),
                source_face: Vec::with_capacity(triangles),
                polygon_issues: Vec::new(),
            },
            faces: 0,
            scratch: Vec::new(),
        }
    }

    /// Number of faces added so far (the index the next face gets).
    pub(crate) fn face_count(&self) -> u64 {
        self.faces
    }

    /// Add the next file face (vertex indices as in the file, 0-based).
    pub(crate) fn add_face(&mut self, idx: &[u32], line: Option<usize>) -> Result<(), IoError> {
        let face = self.faces;
        let face_id = u32::try_from(face).map_err(|_| IoError::TooLarge {
            what: "face".into(),
            count: face + 1,
            max: u64::from(u32::MAX) + 1,
        })?;
        self.faces += 1;
        let err = |problem| IoError::Face {
            face,
            line,
            problem,
        };
        match *idx {
            [a, b, c] => {
                self.soup.triangles.push([a, b, c]);
                self.soup.source_face.push(face_id);
                Ok(())
            }
            _ if idx.len() < 3 => Err(err(FaceProblem::TooFewVertices(idx.len()))),
            _ => {
                self.scratch.clear();
                for &i in idx {
                    let p = self.soup.positions.get(i as usize).ok_or_else(|| {
                        err(FaceProblem::IndexOutOfRange {
                            index: u64::from(i),
                            vertices: self.soup.positions.len(),
                        })
                    })?;
                    self.scratch.push(*p);
                }
                // A polygon that cannot be fanned faithfully is fanned from its first vertex
                // anyway and recorded, so validation reports it with every other defect.
                let apex = match convex_fan_apex(&self.scratch) {
                    Ok(a) => a,
                    Err(p) => {
                        let problem = match p {
                            FaceProblem::NonPlanar => PolygonProblem::NonPlanar,
                            FaceProblem::NonConvex => PolygonProblem::NonConvex,
                            FaceProblem::Degenerate => PolygonProblem::Degenerate,
                            other => return Err(err(other)),
                        };
                        self.soup.polygon_issues.push((face_id, problem));
                        0
                    }
                };
                let (tail, head) = idx.split_at(apex);
                let mut ring = head.iter().chain(tail).copied();
                if let Some(a) = ring.next() {
                    let mut prev = ring.next();
                    for c in ring {
                        if let Some(b) = prev {
                            self.soup.triangles.push([a, b, c]);
                            self.soup.source_face.push(face_id);
                        }
                        prev = Some(c);
                    }
                }
                Ok(())
            }
        }
    }

    /// The finished soup; [`IoError::NoFaces`] when no face was added.
    pub(crate) fn finish(self) -> Result<TriangleSoup, IoError> {
        if self.soup.triangles.is_empty() {
            Err(IoError::NoFaces)
        } else {
            check_triangle_count(self.soup.triangles.len())?;
            Ok(self.soup)
        }
    }
}

/// Largest number of triangles a mesh may have: its half-edges are numbered with `u32`.
pub(crate) const MAX_TRIANGLES: u64 = (u32::MAX / 3) as u64;

/// [`IoError::TooLarge`] for more than [`MAX_TRIANGLES`] triangles.
pub(crate) fn check_triangle_count(n: usize) -> Result<(), IoError> {
    if n as u64 > MAX_TRIANGLES {
        return Err(IoError::TooLarge {
            what: "triangle".into(),
            count: n as u64,
            max: MAX_TRIANGLES,
        });
    }
    Ok(())
}

/// Check that the polygon `p` (at least 4 points) is planar and convex and return the fan apex.
pub(crate) fn convex_fan_apex(p: &[[f64; 3]]) -> Result<usize, FaceProblem> {
    let n = p.len();
    if p.iter().flatten().any(|c| !c.is_finite()) || n < 4 {
        return Ok(0);
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut c = [0.0; 3];
    for q in p {
        for k in 0..3 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
            c[k] += q[k];
        }
    }
    let c = c.map(|s| s / n as f64);
    let d = norm(sub(hi, lo));
    if d == 0.0 || !d.is_finite() {
        return Err(FaceProblem::Degenerate);
    }
    // Newell normal about the centroid; its length is twice the (projected) area.
    let mut nrm = [0.0; 3];
    for (i, &q) in p.iter().enumerate() {
        let r = p.get(i + 1).copied().unwrap_or(p[0]);
        let x = cross(sub(q, c), sub(r, c));
        nrm = [nrm[0] + x[0], nrm[1] + x[1], nrm[2] + x[2]];
    }
    let len = norm(nrm);
    if len <= 1e-12 * d * d {
        return Err(FaceProblem::Degenerate);
    }
    let nh = nrm.map(|v| v / len);
    if p.iter().any(|&q| dot(sub(q, c), nh).abs() > TOL * d) {
        return Err(FaceProblem::NonPlanar);
    }
    // Non-zero edges in order.
    let edges: Vec<[f64; 3]> = (0..n)
        .map(|i| sub(p.get(i + 1).copied().unwrap_or(p[0]), p[i]))
        .filter(|e| norm(*e) > 0.0)
        .collect();
    if edges.len() < 3 {
        return Err(FaceProblem::Degenerate);
    }
    let mut total = 0.0;
    for (i, &a) in edges.iter().enumerate() {
        let b = edges.get(i + 1).copied().unwrap_or(edges[0]);
        let theta = dot(cross(a, b), nh).atan2(dot(a, b));
        if !(-TOL..=std::f64::consts::PI - TOL).contains(&theta) {
            return Err(FaceProblem::NonConvex);
        }
        total += theta;
    }
    if (total - std::f64::consts::TAU).abs() > 1e-3 {
        return Err(FaceProblem::NonConvex);
    }
    // Fan apex: the first vertex whose fan has the fewest (near) zero-area triangles.
    let degenerate_fans = |a: usize| {
        let pa = p[a];
        (1..n - 1)
            .filter(|&k| {
                let u = sub(p[(a + k) % n], pa);
                let v = sub(p[(a + k + 1) % n], pa);
                dot(cross(u, v), nh) <= TOL * norm(u) * norm(v)
            })
            .count()
    };
    let mut best = (degenerate_fans(0), 0);
    if best.0 > 0 && n <= APEX_SEARCH_MAX {
        for a in 1..n {
            let k = degenerate_fans(a);
            if k < best.0 {
                best = (k, a);
            }
        }
    }
    Ok(best.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// More triangles than `u32` half-edge ids can number is a clear error (found by review:
    /// the ids wrapped silently past about 1.43e9 triangles).
    #[test]
    fn triangle_count_beyond_u32_half_edges_is_too_large() {
        assert!(check_triangle_count(MAX_TRIANGLES as usize).is_ok());
        let e = check_triangle_count(MAX_TRIANGLES as usize + 1).unwrap_err();
        assert!(matches!(e, IoError::TooLarge { .. }), "{e}");
        assert!(e.to_string().contains("triangle count"), "{e}");
    }

    #[test]
    fn square_is_convex() {
        let sq = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
        assert_eq!(convex_fan_apex(&sq), Ok(0));
        let mut rev = sq;
        rev.reverse();
        assert_eq!(convex_fan_apex(&rev), Ok(0));
    }

    #[test]
    fn reflex_and_nonplanar_rejected() {
        let dart = [[0., 0., 0.], [2., 0., 0.], [0.5, 0.5, 0.], [0., 2., 0.]];
        assert_eq!(convex_fan_apex(&dart), Err(FaceProblem::NonConvex));
        let bent = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.1], [0., 1., 0.]];
        assert_eq!(convex_fan_apex(&bent), Err(FaceProblem::NonPlanar));
        let bowtie = [[0., 0., 0.], [1., 1., 0.], [1., 0., 0.], [0., 1., 0.]];
        assert!(convex_fan_apex(&bowtie).is_err());
        let star: Vec<[f64; 3]> = (0..5)
            .map(|i| {
                let a = f64::from(i * 2) * std::f64::consts::TAU / 5.0;
                [a.cos(), a.sin(), 0.0]
            })
            .collect();
        assert_eq!(convex_fan_apex(&star), Err(FaceProblem::NonConvex));
        let line = [[0., 0., 0.], [1., 0., 0.], [2., 0., 0.], [3., 0., 0.]];
        assert_eq!(convex_fan_apex(&line), Err(FaceProblem::Degenerate));
    }

    #[test]
    fn collinear_vertex_gets_a_good_apex() {
        // Triangle with a midpoint on its first side: fanning from vertex 0 would give a
        // zero-area triangle (0, 1, 2); the midpoint itself is a good apex.
        let p = [[0., 0., 0.], [1., 0., 0.], [2., 0., 0.], [0., 2., 0.]];
        assert_eq!(convex_fan_apex(&p), Ok(1));
    }

    #[test]
    fn builder_fans_and_names_faces() {
        let pos = vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
        let mut b = SoupBuilder::new(pos, 0);
        b.add_face(&[0, 1, 2], None).unwrap();
        b.add_face(&[0, 1, 2, 3], None).unwrap();
        let e = b.add_face(&[0, 1], Some(7)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "face 2 (line 7) has only 2 vertices (a face needs at least 3)"
        );
        let e = b.add_face(&[0, 1, 2, 9], None).unwrap_err();
        assert!(e.to_string().contains("face 3 references vertex 9"));
        let s = b.finish().unwrap();
        assert_eq!(s.triangles, vec![[0, 1, 2], [0, 1, 2], [0, 2, 3]]);
        assert_eq!(s.source_face, vec![0, 1, 1]);
    }
}
