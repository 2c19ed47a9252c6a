//! The error type of the `io` layer.

use std::path::PathBuf;

/// What is wrong with one file face (see [`IoError::Face`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FaceProblem {
    /// The face lists fewer than three vertices.
    #[error("has only {0} vertices (a face needs at least 3)")]
    TooFewVertices(usize),
    /// A polygon (more than three vertices) whose vertices are not coplanar.
    #[error("is a non-planar polygon")]
    NonPlanar,
    /// A planar polygon with a reflex corner, a spike or more than one winding.
    #[error("is a non-convex polygon")]
    NonConvex,
    /// A polygon with (numerically) zero area, so no plane or convexity can be decided.
    #[error("is a degenerate polygon (zero area)")]
    Degenerate,
    /// A vertex index that cannot be resolved (OBJ index 0, a relative index before the first
    /// vertex, a negative PLY index, or an index outside the `u32` range).
    #[error("has invalid vertex index {0}")]
    InvalidIndex(i64),
    /// A polygon referencing a vertex that does not exist (polygons need positions to be
    /// triangulated; plain triangles are checked later by mesh validation).
    #[error("references vertex {index} but the file has only {vertices} vertices")]
    IndexOutOfRange {
        /// The 0-based vertex index found in the face.
        index: u64,
        /// Number of vertices in the file.
        vertices: usize,
    },
}

/// Errors of the mesh readers and writers. `Display` is always a single line.
///
/// Face numbers are 0-based file face indices (the same numbering as
/// [`crate::mesh::TriangleSoup::source_face`]); line numbers are 1-based.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The operating system failed to read, write or rename a file.
    #[error("{}: {error}", path.display())]
    Os {
        /// The file involved.
        path: PathBuf,
        /// The underlying error (its text is part of this error's message).
        error: std::io::Error,
    },
    /// The file extension is not one of `.obj`, `.off`, `.ply`, `.stl`.
    #[error(
        "{}: unknown mesh file extension {extension:?} (expected .obj, .off, .ply or .stl)",
        path.display()
    )]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// The extension found (empty when there is none).
        extension: String,
    },
    /// An error inside a named file (the inner error's text is part of this message).
    #[error("{}: {error}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        error: Box<IoError>,
    },
    /// The file is empty or contains only whitespace.
    #[error("empty file")]
    Empty,
    /// The file parsed but contains no faces.
    #[error("file has no faces")]
    NoFaces,
    /// A malformed statement in a text file.
    #[error("line {line}: {message}")]
    Syntax {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A token that should be a number but is not.
    #[error("line {line}: cannot parse number {token:?}")]
    BadNumber {
        /// 1-based line number.
        line: usize,
        /// The offending token (shortened when long).
        token: String,
    },
    /// Fewer elements than the header declares.
    #[error("truncated file: header declares {declared} {element} but only {found} were found")]
    Truncated {
        /// Plural element name, e.g. `vertices`.
        element: String,
        /// Count declared by the header.
        declared: u64,
        /// Complete elements actually present.
        found: u64,
    },
    /// The data ends in the middle of a structure.
    #[error("truncated file: unexpected end of file{}, expected {expected}", at_line(*.line))]
    UnexpectedEof {
        /// Line where the data ended, for text formats.
        line: Option<usize>,
        /// What was expected.
        expected: String,
    },
    /// A face that cannot be turned into triangles.
    #[error("face {face}{} {problem}", at_line(*.line))]
    Face {
        /// 0-based file face index.
        face: u64,
        /// 1-based line number, for text formats.
        line: Option<usize>,
        /// What is wrong with it.
        problem: FaceProblem,
    },
    /// A malformed value in binary or token-stream data (PLY bodies, binary STL).
    #[error("{element} {index}: {message}")]
    Data {
        /// Element name (`vertex`, `face`, ...).
        element: String,
        /// 0-based element index.
        index: u64,
        /// What is wrong.
        message: String,
    },
    /// A malformed PLY header.
    #[error("PLY header line {line}: {message}")]
    PlyHeader {
        /// 1-based header line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A count that cannot be represented with `u32` vertex/face indices.
    #[error("{what} count {count} exceeds the supported maximum {max}")]
    TooLarge {
        /// What is counted (`vertex`, `face`, ...).
        what: String,
        /// The count found.
        count: u64,
        /// The largest supported count.
        max: u64,
    },
    /// A binary STL whose size does not match its triangle count.
    #[error(
        "binary STL declares {declared} triangles ({expected} bytes) but the file has {actual} bytes"
    )]
    BinaryLength {
        /// Triangle count from the header.
        declared: u64,
        /// File size implied by the count.
        expected: u64,
        /// Actual file size.
        actual: u64,
    },
    /// A valid file using a feature this reader does not support.
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// A PLY property requested by name does not exist (or is a list).
    #[error("PLY element {element:?} has no scalar property {name:?}")]
    NoSuchProperty {
        /// Element searched.
        element: String,
        /// Property name requested.
        name: String,
    },
    /// A per-element output property whose length differs from the element count.
    #[error(
        "{element} property {property:?} has {found} values but there are {expected} {}",
        plural(element)
    )]
    PropertyLength {
        /// `vertex` or `face`.
        element: &'static str,
        /// Property name.
        property: String,
        /// Number of elements.
        expected: usize,
        /// Number of values given.
        found: usize,
    },
    /// Data handed to a writer that cannot be written (bad face, bad property name, ...).
    #[error("invalid output: {0}")]
    InvalidOutput(String),
}

fn at_line(line: Option<usize>) -> String {
    line.map_or_else(String::new, |l| format!(" (line {l})"))
}

impl IoError {
    /// Attach a file path to a parse error (errors that already carry a path are kept).
    pub fn in_file(self, path: impl Into<PathBuf>) -> Self {
        match self {
            e @ (IoError::Os { .. } | IoError::UnknownFormat { .. } | IoError::InFile { .. }) => e,
            e => IoError::InFile {
                path: path.into(),
                error: Box::new(e),
            },
        }
    }

    /// The error without any [`IoError::InFile`] wrapper.
    pub fn innermost(&self) -> &IoError {
        match self {
            IoError::InFile { error, .. } => error.innermost(),
            e => e,
        }
    }
}

/// Plural name of an element for messages (`vertex` → `vertices`).
pub(crate) fn plural(element: &str) -> String {
    match element {
        "vertex" => "vertices".to_owned(),
        "face" => "faces".to_owned(),
        "facet" => "facets".to_owned(),
        e => format!("{e} elements"),
    }
}

/// A short printable rendering of a token for error messages.
pub(crate) fn snippet(token: &[u8]) -> String {
    const MAX: usize = 40;
    let shown = token.get(..MAX).unwrap_or(token);
    let mut s = String::from_utf8_lossy(shown).into_owned();
    if token.len() > MAX {
        s.push_str("...");
    }
    s
}
