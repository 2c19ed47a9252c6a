//! The closest surface point to a query near a known face, by descent over face adjacency.
//!
//! Where a query moves only a little from a point whose face is known (a vertex being
//! optimized on the surface), the closest point is found by walking: the closest point of
//! the current face lies inside it (done), on one of its edges (try the face across it) or on
//! a corner (try the faces around it); the walk moves while the distance strictly falls. The
//! result is a local minimum of the distance over the surface reached from the start face —
//! on the sheet the query came from, never a jump to another part of the surface that
//! happens to pass nearby — in a handful of point-triangle tests instead of a tree search.

use super::bvh::{TriangleRegion, closest_point_on_triangle_region};
use super::trimesh::{TriMesh, dot, sub};
use super::{FaceId, VertexId};

/// Faces a descent visits at most (it stops there with the best point so far).
pub const MAX_DESCENT_STEPS: usize = 256;

/// The result of [`closest_by_descent`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Descent {
    /// The face the point lies on.
    pub face: FaceId,
    /// The closest point found.
    pub point: [f64; 3],
    /// Its squared distance to the query.
    pub distance_squared: f64,
}

fn on_face(mesh: &TriMesh, f: FaceId, p: [f64; 3]) -> ([f64; 3], TriangleRegion, f64) {
    let t = mesh.face_vertices(f).map(|v| mesh.position(v));
    let (q, region) = closest_point_on_triangle_region(p, &t);
    let d = sub(q, p);
    (q, region, dot(d, d))
}

/// The closest point to `p` on `mesh` reached by descent from face `start` (see the module
/// documentation). `None` if `start` is not a face of `mesh` or the distance is not finite.
pub fn closest_by_descent(mesh: &TriMesh, p: [f64; 3], start: FaceId) -> Option<Descent> {
    if start.idx() >= mesh.face_count() {
        return None;
    }
    let mut face = start;
    let (mut point, mut region, mut d2) = on_face(mesh, face, p);
    if !d2.is_finite() {
        return None;
    }
    for _ in 0..MAX_DESCENT_STEPS {
        let hs = mesh.face_halfedges(face);
        let mut best: Option<(FaceId, [f64; 3], TriangleRegion, f64)> = None;
        let consider = |g: FaceId, best: &mut Option<(FaceId, [f64; 3], TriangleRegion, f64)>| {
            if g == face {
                return;
            }
            let (q, r, e2) = on_face(mesh, g, p);
            if e2 < best.map_or(d2, |b| b.3) {
                *best = Some((g, q, r, e2));
            }
        };
        match region {
            TriangleRegion::Inside => break,
            TriangleRegion::Edge(k) => {
                let t = mesh.twin(hs[k as usize]);
                if t.is_valid() {
                    consider(mesh.face(t), &mut best);
                }
            }
            TriangleRegion::Corner(k) => {
                let v: VertexId = mesh.from(hs[k as usize]);
                for h in mesh.outgoing(v) {
                    consider(mesh.face(h), &mut best);
                }
            }
        }
        match best {
            Some((g, q, r, e2)) => (face, point, region, d2) = (g, q, r, e2),
            None => break,
        }
    }
    Some(Descent {
        face,
        point,
        distance_squared: d2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::bvh::Bvh;
    use crate::mesh::shapes;
    use crate::mesh::trimesh::norm;

    fn sphere(level: u32) -> TriMesh {
        match TriMesh::from_soup(&shapes::icosphere(level)) {
            Ok((m, _)) => m,
            Err(e) => panic!("the icosphere is a valid mesh: {e}"),
        }
    }

    #[test]
    fn descent_finds_the_tree_search_point_for_small_moves_on_a_sphere() {
        let mesh = sphere(3);
        let bvh = Bvh::new(mesh.positions(), &mesh.face_indices());
        let h = 0.7 * mesh.mean_edge_length();
        let mut worst: f64 = 0.0;
        // Queries outside the (convex) sphere, moved along the surface by up to a few faces
        // from the start face: there the closest point is unique and descent must find it.
        for f in mesh.face_ids().step_by(7) {
            let [a, b, c] = mesh.face_vertices(f).map(|v| mesh.position(v));
            let centre = [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0);
            let n = mesh.face_normal(f);
            for d in [[h, 0.0, 0.0], [0.0, -h, 0.3 * h], [0.2 * h, 0.5 * h, -h]] {
                // The tangential part of `d`, then a little outward.
                let dn = dot(d, n);
                let q = [0, 1, 2].map(|k| centre[k] + 3.0 * (d[k] - dn * n[k]) + 0.1 * h * n[k]);
                let walk = closest_by_descent(&mesh, q, f).expect("a face of the mesh");
                let tree = bvh.closest(q).expect("a non-empty tree");
                worst = worst.max((walk.distance_squared - tree.distance_squared).abs());
            }
        }
        assert!(worst < 1e-20, "descent and tree search differ by {worst}");
    }

    #[test]
    fn descent_ends_at_a_local_minimum_and_the_tree_below_it_finds_the_global_one() {
        // A torus: concave on its inner side, where queries off the surface can have
        // several local minima.
        let mesh = match TriMesh::from_soup(&shapes::torus(1.0, 0.4, 48, 24)) {
            Ok((m, _)) => m,
            Err(e) => panic!("the torus is a valid mesh: {e}"),
        };
        let bvh = Bvh::new(mesh.positions(), &mesh.face_indices());
        let h = mesh.mean_edge_length();
        let dist2 = |f: FaceId, p: [f64; 3]| on_face(&mesh, f, p).2;
        for f in mesh.face_ids().step_by(5) {
            let [a, b, c] = mesh.face_vertices(f).map(|v| mesh.position(v));
            let centre = [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0);
            let n = mesh.face_normal(f);
            let t = sub(b, a);
            for (along, off) in [(1.5, 0.2), (2.5, -0.3), (-1.0, 0.5)] {
                let q = [0, 1, 2].map(|k| centre[k] + along * h * t[k] / norm(t) + off * h * n[k]);
                let d = closest_by_descent(&mesh, q, f).expect("a face of the mesh");
                // A local minimum on the surface: inside its face, or no face touching the
                // edge or corner it lies on is nearer.
                let (_, region, d2) = on_face(&mesh, d.face, q);
                assert_eq!(d2, d.distance_squared);
                let hs = mesh.face_halfedges(d.face);
                match region {
                    TriangleRegion::Inside => {}
                    TriangleRegion::Edge(k) => {
                        let g = mesh.face(mesh.twin(hs[k as usize]));
                        assert!(dist2(g, q) >= d2);
                    }
                    TriangleRegion::Corner(k) => {
                        for e in mesh.outgoing(mesh.from(hs[k as usize])) {
                            assert!(dist2(mesh.face(e), q) >= d2);
                        }
                    }
                }
                let best = bvh
                    .closest_below(q, d.distance_squared)
                    .map_or(d.distance_squared, |c| c.distance_squared);
                let tree = bvh.closest(q).expect("a non-empty tree").distance_squared;
                assert_eq!(best, tree.min(d.distance_squared));
                assert!((best - tree).abs() <= 1e-15 * tree.max(1e-30));
            }
        }
    }

    #[test]
    fn descent_from_a_face_that_is_not_there_is_none() {
        let mesh = sphere(1);
        let f = FaceId(mesh.face_count() as u32);
        assert!(closest_by_descent(&mesh, [0.0; 3], f).is_none());
    }
}
