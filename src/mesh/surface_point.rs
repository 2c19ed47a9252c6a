//! Points on the surface: on a vertex, on an edge, or inside a face (after geometry-central).

use super::ids::{FaceId, HalfedgeId, VertexId};
use super::trimesh::{TriMesh, lerp};

/// A point on the surface of a [`TriMesh`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SurfacePoint {
    /// Exactly at a vertex.
    Vertex(VertexId),
    /// On the edge of a half-edge at `from + t (to - from)`, `0 < t < 1`.
    Edge(HalfedgeId, f64),
    /// Inside a face with barycentric coordinates for its three corners.
    Face(FaceId, [f64; 3]),
}

impl std::fmt::Display for SurfacePoint {
    /// `vertex 4`, `half-edge 12 at 0.300` or `face 7 at (0.200, 0.300, 0.500)`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SurfacePoint::Vertex(v) => write!(f, "{v}"),
            SurfacePoint::Edge(h, t) => write!(f, "{h} at {t:.3}"),
            SurfacePoint::Face(g, b) => {
                write!(f, "{g} at ({:.3}, {:.3}, {:.3})", b[0], b[1], b[2])
            }
        }
    }
}

impl SurfacePoint {
    /// The 3D position of the point.
    pub fn position(&self, mesh: &TriMesh) -> [f64; 3] {
        match *self {
            SurfacePoint::Vertex(v) => mesh.position(v),
            SurfacePoint::Edge(h, t) => {
                lerp(mesh.position(mesh.from(h)), mesh.position(mesh.to(h)), t)
            }
            SurfacePoint::Face(f, b) => {
                let [a, bb, c] = mesh.face_vertices(f).map(|v| mesh.position(v));
                [
                    b[0] * a[0] + b[1] * bb[0] + b[2] * c[0],
                    b[0] * a[1] + b[1] * bb[1] + b[2] * c[1],
                    b[0] * a[2] + b[1] * bb[2] + b[2] * c[2],
                ]
            }
        }
    }

    /// Linear interpolation of a per-vertex scalar at the point.
    pub fn interpolate(&self, mesh: &TriMesh, values: &[f64]) -> f64 {
        match *self {
            SurfacePoint::Vertex(v) => values[v.idx()],
            SurfacePoint::Edge(h, t) => {
                (1.0 - t) * values[mesh.from(h).idx()] + t * values[mesh.to(h).idx()]
            }
            SurfacePoint::Face(f, b) => {
                let [x, y, z] = mesh.face_vertices(f);
                b[0] * values[x.idx()] + b[1] * values[y.idx()] + b[2] * values[z.idx()]
            }
        }
    }

    /// Inserts the point into the mesh (splitting an edge or face when it is not a vertex)
    /// and returns its vertex.
    pub fn insert(&self, mesh: &mut TriMesh) -> Result<VertexId, super::EditError> {
        match *self {
            SurfacePoint::Vertex(v) => Ok(v),
            SurfacePoint::Edge(h, t) => mesh.split_edge(h, t),
            SurfacePoint::Face(f, b) => mesh.split_face(f, b),
        }
    }
}
