//! Mesh file input and output.
//!
//! Readers turn OBJ, OFF, PLY (ascii / binary little / big endian) and STL (ascii / binary)
//! into a [`TriangleSoup`] without validating it: indices of plain triangles are not
//! range-checked and NaN/inf coordinates are kept, so that mesh validation can report
//! defects with file vertex and face numbers. `source_face` maps every triangle to its file
//! face (0-based, the numbering used in every error message).
//!
//! Polygons (more than three vertices, in OBJ, OFF and PLY) are fan-triangulated only when
//! * planar: every vertex within `1e-6 × d` of the best-fit plane (centroid + Newell normal),
//!   `d` being the polygon's bounding-box diagonal, and
//! * convex: every boundary turn is a left turn up to `1e-6` rad (collinear vertices are
//!   allowed, reflex corners and spikes are not) and the turns add up to one full turn;
//!
//! otherwise the polygon is fanned from its first vertex anyway and recorded in
//! [`TriangleSoup::polygon_issues`] (non-planar, non-convex or degenerate), so that mesh
//! validation rejects it naming the face together with every other defect of the file. The fan apex is chosen to avoid
//! zero-area triangles next to collinear vertices. Polygons with non-finite coordinates are
//! fanned unchecked, for validation to report the vertex.
//!
//! Readers never panic and never reserve memory from an unchecked header count: every count
//! is compared with what the remaining bytes can hold before anything is allocated.
//!
//! Writers ([`write_obj`], [`write_ply`]) are atomic: they write a temporary file in the
//! target directory and rename it, removing it on error, so no partial output ever exists.

mod atomic;
mod error;
mod obj;
mod off;
mod ply;
mod ply_write;
mod polygon;
mod scalar;
mod stl;
mod text;

use std::path::Path;

pub use error::{FaceProblem, IoError};
pub use obj::{read_obj, write_obj, write_obj_to};
pub use off::read_off;
pub use ply::{read_ply, read_ply_face_property, read_ply_vertex_property};
pub use ply_write::{PlyEncoding, PlyOut, PlyProperty, PlyValues, write_ply, write_ply_to};
pub use scalar::read_scalar_column;
pub use stl::read_stl;

use crate::mesh::TriangleSoup;

/// A mesh file format known to [`read_mesh`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MeshFormat {
    /// Wavefront OBJ (`.obj`).
    Obj,
    /// Object File Format (`.off`).
    Off,
    /// Polygon File Format (`.ply`).
    Ply,
    /// Stereolithography (`.stl`).
    Stl,
}

impl MeshFormat {
    /// The format named by a path's extension (case-insensitive), if known.
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "obj" => Self::Obj,
            "off" => Self::Off,
            "ply" => Self::Ply,
            "stl" => Self::Stl,
            _ => return None,
        })
    }
}

/// Parse mesh bytes in the given format.
pub fn read_mesh_bytes(bytes: &[u8], format: MeshFormat) -> Result<TriangleSoup, IoError> {
    match format {
        MeshFormat::Obj => read_obj(bytes),
        MeshFormat::Off => read_off(bytes),
        MeshFormat::Ply => read_ply(bytes),
        MeshFormat::Stl => read_stl(bytes),
    }
}

/// Read a mesh file, choosing the format from its extension (`.obj .off .ply .stl`,
/// case-insensitive). Parse errors are wrapped in [`IoError::InFile`] naming the path.
pub fn read_mesh(path: &Path) -> Result<TriangleSoup, IoError> {
    let format = MeshFormat::from_path(path).ok_or_else(|| IoError::UnknownFormat {
        path: path.to_path_buf(),
        extension: path
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_default(),
    })?;
    let bytes = read_file(path)?;
    read_mesh_bytes(&bytes, format).map_err(|e| e.in_file(path))
}

/// Read a scalar field file: a PLY file's vertex property `ply_property` when the path ends
/// in `.ply`, otherwise a text column of numbers ([`read_scalar_column`]).
pub fn read_scalar_file(path: &Path, ply_property: &str) -> Result<Vec<f64>, IoError> {
    let bytes = read_file(path)?;
    let is_ply = MeshFormat::from_path(path) == Some(MeshFormat::Ply);
    let values = if is_ply {
        read_ply_vertex_property(&bytes, ply_property)
    } else {
        read_scalar_column(&bytes)
    };
    values.map_err(|e| e.in_file(path))
}

/// Write a text file (e.g. JSON) atomically, like the mesh writers.
pub fn write_text(path: &Path, text: &str) -> Result<(), IoError> {
    atomic::write_atomic(path, |w| std::io::Write::write_all(w, text.as_bytes()))
}

/// Write a binary file (e.g. a PNG) atomically, like the mesh writers.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    atomic::write_atomic(path, |w| std::io::Write::write_all(w, bytes))
}

/// Read a whole file, naming it in the error.
pub fn read_file(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|error| IoError::Os {
        path: path.to_path_buf(),
        error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dispatch() {
        assert_eq!(
            MeshFormat::from_path(Path::new("a/B.PlY")),
            Some(MeshFormat::Ply)
        );
        assert_eq!(MeshFormat::from_path(Path::new("a.gltf")), None);
        let e = read_mesh(Path::new("mesh.gltf")).unwrap_err();
        assert!(
            e.to_string()
                .contains("unknown mesh file extension \"gltf\"")
        );
        let e = read_mesh(Path::new("/nonexistent/x.obj")).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/x.obj: "));
    }
}
