//! Triangle soup: what readers produce before any validation.

/// An indexed triangle soup exactly as read from a file, before validation.
///
/// Indices refer to `positions` and are *not* checked here: [`crate::mesh::TriMesh::from_soup`]
/// validates them and reports defects with these (file) indices.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleSoup {
    /// Vertex positions in file order.
    pub positions: Vec<[f64; 3]>,
    /// Triangles as vertex indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// For each triangle, the index of the file face it came from (polygons are
    /// fan-triangulated by the readers, so several triangles may share one file face).
    pub source_face: Vec<u32>,
    /// File polygons that could not be triangulated faithfully (they were fanned anyway so
    /// that validation can report every other defect too): `(file face, problem)`.
    pub polygon_issues: Vec<(u32, PolygonProblem)>,
}

/// Why a file polygon cannot be fan-triangulated faithfully.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolygonProblem {
    /// Its vertices do not lie in one plane.
    NonPlanar,
    /// It has a reflex corner (or winds more than once).
    NonConvex,
    /// It has (numerically) zero area.
    Degenerate,
}

impl PolygonProblem {
    /// `"non-planar"`, `"non-convex"` or `"degenerate"`.
    pub fn as_str(self) -> &'static str {
        match self {
            PolygonProblem::NonPlanar => "non-planar",
            PolygonProblem::NonConvex => "non-convex",
            PolygonProblem::Degenerate => "degenerate",
        }
    }
}

impl TriangleSoup {
    /// A soup whose triangles are exactly the file's faces (`source_face[i] == i`).
    pub fn new(positions: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> Self {
        let source_face = (0..triangles.len() as u32).collect();
        Self {
            positions,
            triangles,
            source_face,
            polygon_issues: Vec::new(),
        }
    }

    /// The file face index of triangle `t` (falls back to `t` when `source_face` is short).
    pub fn file_face(&self, t: usize) -> usize {
        self.source_face.get(t).map_or(t, |&f| f as usize)
    }
}
