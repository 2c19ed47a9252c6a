//! The closest surface point to a query near a known face, by descent over face adjacency.
//!
//! Where a query moves only a little from a point whose face is known (a vertex being
//! optimized on the surface), the closest point is found by walking: the closest point of
//! the current face lies inside it (done), on one of its edges (try the face across it) or on
//! a corner (try the faces around it); the walk moves while the distance strictly falls. The
//! result is a local minimum of the distance over the surface reached from the start face —
//! on the sheet the query came from, never a jump to another part of the surface that
//! happens to pass nearby — in a handful of point-triangle tests instead of a tree search.
//!
//! [`straightest_walk`] moves a surface point along the surface instead: a straight line in
//! its face, continued across edges by unfolding (a discrete straightest geodesic, Polthier
//! and Schmies 1998), so the end is a point on the surface at the walked distance.

use super::bvh::{TriangleRegion, closest_point_on_triangle_region};
use super::trimesh::{TriMesh, add, cross, dot, norm, scale, sub};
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

/// Faces a [`straightest_walk`] crosses at most (it stops there).
pub const MAX_WALK_FACES: usize = 256;

/// The result of [`straightest_walk`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Walked {
    /// The face the end lies on.
    pub face: FaceId,
    /// The end point.
    pub point: [f64; 3],
    /// The length walked: `|displacement|`, less where the walk stopped early (at an open
    /// boundary, a degenerate face or after [`MAX_WALK_FACES`]).
    pub length: f64,
}

/// Walks from `start` (a point on face `face`) along the surface in the direction of
/// `displacement` (projected onto the face's plane) for its length: straight within a face,
/// and across an edge with the same angle to it on the other side (the straightest
/// geodesic). `None` if `face` is not a face of `mesh` or is degenerate, or the direction has
/// no component in its plane.
pub fn straightest_walk(
    mesh: &TriMesh,
    face: FaceId,
    start: [f64; 3],
    displacement: [f64; 3],
) -> Option<Walked> {
    if face.idx() >= mesh.face_count() {
        return None;
    }
    let total = norm(displacement);
    let mut f = face;
    let mut n = mesh.face_normal(f);
    if n == [0.0; 3] || !total.is_finite() {
        return None;
    }
    // Unit direction in the face's plane.
    let tangential = sub(displacement, scale(n, dot(displacement, n)));
    let tl = norm(tangential);
    if !(tl > 0.0) {
        return None;
    }
    let mut u = scale(tangential, 1.0 / tl);
    let mut p = start;
    let mut left = total;
    // The edge (index in the face) the walk entered through: never its exit.
    let mut entered: Option<usize> = None;
    for _ in 0..MAX_WALK_FACES {
        let vs = mesh.face_vertices(f).map(|v| mesh.position(v));
        // The nearest edge line ahead: every edge's inward normal `m`, the point's distance
        // `dot(p - e0, m)` and the rate `-dot(u, m)` at which the walk approaches it.
        let mut exit: Option<(usize, f64)> = None;
        for k in 0..3 {
            if entered == Some(k) {
                continue;
            }
            let (e0, e1) = (vs[k], vs[(k + 1) % 3]);
            let m = cross(n, sub(e1, e0));
            let ml = norm(m);
            if !(ml > 0.0) {
                continue;
            }
            let m = scale(m, 1.0 / ml);
            let rate = -dot(u, m);
            if rate > 0.0 {
                let t = (dot(sub(p, e0), m) / rate).max(0.0);
                if exit.is_none_or(|(_, best)| t < best) {
                    exit = Some((k, t));
                }
            }
        }
        let Some((k, t)) = exit.filter(|&(_, t)| t < left) else {
            return Some(Walked {
                face: f,
                point: add(p, scale(u, left)),
                length: total,
            });
        };
        // Across edge `k`: the point on it, the face beyond, the direction unfolded.
        let (e0, e1) = (vs[k], vs[(k + 1) % 3]);
        let e = sub(e1, e0);
        let el2 = dot(e, e);
        let s = (dot(sub(add(p, scale(u, t)), e0), e) / el2).clamp(0.0, 1.0);
        let on_edge = add(e0, scale(e, s));
        let twin = mesh.twin(mesh.face_halfedges(f)[k]);
        let g = if twin.is_valid() { mesh.face(twin) } else { f };
        let ng = mesh.face_normal(g);
        if g == f || ng == [0.0; 3] {
            return Some(Walked {
                face: f,
                point: on_edge,
                length: total - left + t,
            });
        }
        let ehat = scale(e, 1.0 / el2.sqrt());
        let along = dot(u, ehat);
        let across = (1.0 - along * along).max(0.0).sqrt();
        // In `g` the edge runs the other way; its inward normal there is `ng × (e0 - e1)`.
        let mg = cross(ng, scale(e, -1.0));
        let mg = scale(mg, 1.0 / norm(mg).max(f64::MIN_POSITIVE));
        u = add(scale(ehat, along), scale(mg, across));
        p = on_edge;
        left -= t;
        n = ng;
        f = g;
        entered = Some((twin.0 % 3) as usize);
    }
    Some(Walked {
        face: f,
        point: p,
        length: total - left,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::bvh::Bvh;
    use crate::mesh::shapes;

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
    fn descent_from_a_face_that_is_not_there_is_none() {
        let mesh = sphere(1);
        let f = FaceId(mesh.face_count() as u32);
        assert!(closest_by_descent(&mesh, [0.0; 3], f).is_none());
    }

    fn open_mesh(positions: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> TriMesh {
        let soup = crate::mesh::TriangleSoup {
            source_face: (0..triangles.len() as u32).collect(),
            positions,
            triangles,
            ..Default::default()
        };
        let opts = crate::mesh::BuildOptions {
            allow_boundary: true,
            ..Default::default()
        };
        match TriMesh::from_soup_with(&soup, opts) {
            Ok((m, _)) => m,
            Err(e) => panic!("a valid open mesh: {e}"),
        }
    }

    #[test]
    fn straightest_walk_on_a_flat_strip_goes_straight_across_faces() {
        // A strip of 2 × 8 triangles in the plane z = 0 (unit squares split by diagonals).
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for i in 0..=8 {
            positions.push([i as f64, 0.0, 0.0]);
            positions.push([i as f64, 1.0, 0.0]);
        }
        for i in 0..8u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1);
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
        let mesh = open_mesh(positions, triangles);
        let w = straightest_walk(&mesh, FaceId(0), [0.6, 0.3, 0.0], [5.0, 0.4, 0.0])
            .expect("a walk on the strip");
        assert!(norm(sub(w.point, [5.6, 0.7, 0.0])) < 1e-12, "{:?}", w.point);
        assert!((w.length - norm([5.0, 0.4, 0.0])).abs() < 1e-12);
        // Out through the open side: the walk stops on the boundary.
        let w = straightest_walk(&mesh, FaceId(0), [0.6, 0.3, 0.0], [0.0, 2.0, 0.0])
            .expect("a walk on the strip");
        assert!(norm(sub(w.point, [0.6, 1.0, 0.0])) < 1e-12, "{:?}", w.point);
        assert!((w.length - 0.7).abs() < 1e-12);
    }

    #[test]
    fn straightest_walk_over_a_fold_keeps_its_angle_to_the_edge() {
        // A floor (z = 0, x in [0, 1]) folded up into a wall (x = 1) along the y axis.
        let mesh = open_mesh(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
            ],
            vec![[0, 1, 2], [0, 2, 3], [2, 1, 4], [2, 4, 5]],
        );
        // 0.4 along x to the fold (y rises 0.15), then 0.4 up the wall as if unfolded.
        let w = straightest_walk(&mesh, FaceId(0), [0.6, 0.3, 0.0], [0.8, 0.3, 0.0])
            .expect("a walk over the fold");
        assert!(norm(sub(w.point, [1.0, 0.6, 0.4])) < 1e-12, "{:?}", w.point);
        assert!(w.face == FaceId(2) || w.face == FaceId(3), "{:?}", w.face);
    }
}
