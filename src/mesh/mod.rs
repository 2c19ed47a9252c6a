//! The mesh layer: a validated half-edge triangle mesh with typed ids and local edits.
//!
//! - [`ids`]: `VertexId`, `FaceId`, `HalfedgeId`.
//! - [`soup`]: what readers produce ([`TriangleSoup`]).
//! - [`build`]: validation ([`analyze`], [`Defect`]) and construction ([`TriMesh::from_soup`]).
//! - [`trimesh`]: the mesh, O(1) adjacency and small vector helpers.
//! - [`edit`]: edge and face splits keeping attributes and face provenance.
//! - [`undo`]: marks and rollback of edits, without copying the mesh.
//! - [`validate`]: the invariant checker used by tests after edits.
//! - [`stats`]: the numbers `topchart info` prints.
//! - [`surface_point`]: points on vertices, edges or faces.
//! - [`bvh`]: closest points on a triangle set.
//! - [`descend`]: the closest point near a known face, by walking over faces.
//! - [`shapes`], [`implicit`]: generated shapes (marching tetrahedra for implicit ones).

pub mod build;
pub mod bvh;
pub mod descend;
pub mod edit;
pub mod ids;
pub mod implicit;
pub mod shapes;
pub mod soup;
pub mod stats;
pub mod surface_point;
pub mod trimesh;
pub mod undo;
pub(crate) mod union_find;
pub mod validate;

pub use build::{BuildInfo, BuildOptions, Defect, InvalidMesh, SoupAnalysis, analyze};
pub use edit::EditError;
pub use ids::{FaceId, HalfedgeId, VertexId};
pub use soup::{PolygonProblem, TriangleSoup};
pub use stats::{MeshStats, soup_stats};
pub use surface_point::SurfacePoint;
pub use trimesh::TriMesh;
pub use undo::{EditMark, UndoError};
pub use validate::InvariantError;

#[cfg(test)]
pub(crate) mod tests;
