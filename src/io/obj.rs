//! Wavefront OBJ reader and writer.
//!
//! Hand-written rather than `tobj`: we only need `v` and `f` statements, and a streaming
//! byte-slice parser gives line numbers in every error, resolves relative (negative) indices
//! exactly as the file defines them, applies our own planar-convex polygon rule with the file
//! face index, never allocates from anything but the input size, and keeps the dependency tree
//! small. `tobj` would triangulate polygons silently and lose the line/face correspondence.
//!
//! Accepted: `v x y z [w ...]` (extra columns such as vertex colours are ignored), `f` with
//! `i`, `i/t`, `i//n`, `i/t/n` corners and negative indices; `#` comments (also trailing);
//! every other statement (`vt`, `vn`, `o`, `g`, `s`, `usemtl`, `mtllib`, `l`, ...) is ignored.

use std::io::Write;
use std::path::Path;

use super::atomic::write_atomic;
use super::error::{FaceProblem, IoError, snippet};
use super::polygon::SoupBuilder;
use super::text::{Lines, f64_at, is_blank, parse_i64, strip_comment, tokens};
use crate::mesh::TriangleSoup;

/// Parse an OBJ file held in memory.
///
/// Vertex indices of triangles are not range-checked here (mesh validation does that);
/// polygons are triangulated per the module rule and must reference existing vertices.
pub fn read_obj(bytes: &[u8]) -> Result<TriangleSoup, IoError> {
    if is_blank(bytes) {
        return Err(IoError::Empty);
    }
    let mut positions: Vec<[f64; 3]> = Vec::new();
    // All faces flat (vertices may legally follow the faces that use them, so polygons are
    // triangulated once every position is known).
    let mut corners: Vec<u32> = Vec::new();
    let mut faces: Vec<(usize, usize)> = Vec::new(); // (end offset in `corners`, line)
    for (line_no, raw) in Lines::new(bytes) {
        let mut toks = tokens(strip_comment(raw));
        match toks.next() {
            Some(b"v") => {
                let mut p = [0.0; 3];
                for c in &mut p {
                    let tok = toks.next().ok_or_else(|| IoError::Syntax {
                        line: line_no,
                        message: "vertex needs 3 coordinates".into(),
                    })?;
                    *c = f64_at(tok, line_no)?;
                }
                positions.push(p);
            }
            Some(b"f") => {
                let face = faces.len() as u64;
                for tok in toks {
                    corners.push(corner_index(tok, positions.len(), face, line_no)?);
                }
                faces.push((corners.len(), line_no));
            }
            _ => {}
        }
    }
    if faces.is_empty() {
        return Err(IoError::NoFaces);
    }
    let mut builder = SoupBuilder::new(positions, faces.len());
    let mut start = 0;
    for &(end, line) in &faces {
        let idx = corners.get(start..end).unwrap_or_default();
        builder.add_face(idx, Some(line))?;
        start = end;
    }
    builder.finish()
}

/// Resolve one `f` corner (`i`, `i/t`, `i//n`, `i/t/n`) to a 0-based vertex index.
fn corner_index(tok: &[u8], defined: usize, face: u64, line: usize) -> Result<u32, IoError> {
    let mut parts = tok.split(|&b| b == b'/');
    let vert = parts.next().unwrap_or_default();
    let bad = || IoError::BadNumber {
        line,
        token: snippet(tok),
    };
    let i = parse_i64(vert).ok_or_else(bad)?;
    let mut n_parts = 1;
    for p in parts {
        n_parts += 1;
        if n_parts > 3 || (!p.is_empty() && parse_i64(p).is_none()) {
            return Err(bad());
        }
    }
    let resolved = if i > 0 {
        i - 1
    } else if i < 0 {
        i64::try_from(defined).unwrap_or(i64::MAX).saturating_add(i)
    } else {
        -1
    };
    u32::try_from(resolved).map_err(|_| IoError::Face {
        face,
        line: Some(line),
        problem: FaceProblem::InvalidIndex(i),
    })
}

/// Write an OBJ file atomically (temporary file in the same directory, then rename).
///
/// `faces` may be triangles (`[u32; 3]`), quads (`[u32; 4]`) or general polygons
/// (`Vec<u32>`); indices are 0-based here and written 1-based. Coordinates are written with
/// Rust's shortest round-trip formatting, so reading the file back gives identical `f64`s.
pub fn write_obj<F: AsRef<[u32]>>(
    path: &Path,
    positions: &[[f64; 3]],
    faces: &[F],
) -> Result<(), IoError> {
    validate_faces(positions.len(), faces, usize::MAX)?;
    write_atomic(path, |w| write_obj_unchecked(w, positions, faces))
}

/// Write OBJ text to any writer (same format as [`write_obj`], not atomic).
pub fn write_obj_to<W: Write, F: AsRef<[u32]>>(
    mut w: W,
    positions: &[[f64; 3]],
    faces: &[F],
) -> Result<(), IoError> {
    validate_faces(positions.len(), faces, usize::MAX)?;
    write_obj_unchecked(&mut w, positions, faces).map_err(|error| IoError::Os {
        path: "<writer>".into(),
        error,
    })
}

fn write_obj_unchecked<W: Write + ?Sized, F: AsRef<[u32]>>(
    w: &mut W,
    positions: &[[f64; 3]],
    faces: &[F],
) -> std::io::Result<()> {
    writeln!(
        w,
        "# topchart: {} vertices, {} faces",
        positions.len(),
        faces.len()
    )?;
    for p in positions {
        writeln!(w, "v {} {} {}", p[0], p[1], p[2])?;
    }
    for f in faces {
        w.write_all(b"f")?;
        for &i in f.as_ref() {
            write!(w, " {}", u64::from(i) + 1)?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// Check output faces: at least 3 and at most `max_len` vertices, indices in range.
pub(crate) fn validate_faces<F: AsRef<[u32]>>(
    vertices: usize,
    faces: &[F],
    max_len: usize,
) -> Result<(), IoError> {
    for (k, f) in faces.iter().enumerate() {
        let f = f.as_ref();
        if f.len() < 3 || f.len() > max_len {
            return Err(IoError::InvalidOutput(format!(
                "face {k} has {} vertices (allowed 3..={max_len})",
                f.len()
            )));
        }
        if let Some(&i) = f.iter().find(|&&i| i as usize >= vertices) {
            return Err(IoError::InvalidOutput(format!(
                "face {k} references vertex {i} but there are only {vertices} vertices"
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_and_negative_indices() {
        let s = read_obj(
            b"v 0 0 0\nv 1 0 0\nv 0 1 0 1\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\nf -3//1 -2//1 -1//1\nf 1/1 2/1 3/1\n",
        )
        .unwrap();
        assert_eq!(s.triangles, vec![[0, 1, 2]; 3]);
        assert_eq!(s.source_face, vec![0, 1, 2]);
    }

    #[test]
    fn errors_carry_lines() {
        let e = read_obj(b"v 0 0 0\nv 1 0 x\n").unwrap_err();
        assert_eq!(e.to_string(), "line 2: cannot parse number \"x\"");
        let e = read_obj(b"v 0 0 0\nf 1 -5 1\n").unwrap_err();
        assert_eq!(e.to_string(), "face 0 (line 2) has invalid vertex index -5");
        let e = read_obj(b"v 0 0 0\nf 0 1 1\n").unwrap_err();
        assert!(e.to_string().contains("invalid vertex index 0"));
        let e = read_obj(b"v 0 0 0\nf 1 1\n").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("face 0 (line 2) has only 2 vertices")
        );
        assert!(matches!(read_obj(b"  \n"), Err(IoError::Empty)));
        assert!(matches!(read_obj(b"v 1 2 3\n"), Err(IoError::NoFaces)));
        assert!(read_obj(b"v 0 0 0\nf 1/x 1 1\n").is_err());
    }

    #[test]
    fn writer_rejects_bad_faces() {
        let mut out = Vec::new();
        let e = write_obj_to(&mut out, &[[0.0; 3]], &[[0u32, 0, 1]]).unwrap_err();
        assert!(e.to_string().contains("references vertex 1"));
        let e = write_obj_to(&mut out, &[[0.0; 3]], &[vec![0u32, 0]]).unwrap_err();
        assert!(e.to_string().contains("face 0 has 2 vertices"));
    }
}
