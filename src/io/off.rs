//! Object File Format (OFF) reader.
//!
//! Line-based: after the header, each vertex is one line whose first three numbers are
//! `x y z` (further columns such as normals, colours or texture coordinates of the
//! `NOFF`/`COFF`/`STOFF` variants are ignored, which also sidesteps the ambiguity of 3 vs 4
//! colour components), and each face is one line `k i1 .. ik [colour ...]`. `#` starts a
//! comment anywhere; blank lines are skipped. `4OFF` (homogeneous `x y z w`) is divided by
//! `w`; `nOFF` must declare dimension 3 (or 4 with `4nOFF`). The counts may follow the keyword
//! on the header line or be on the next line; the edge count is optional and ignored.

use super::error::{FaceProblem, IoError, snippet};
use super::polygon::SoupBuilder;
use super::text::{Lines, count_at, f64_at, is_blank, strip_comment, tokens};
use crate::mesh::TriangleSoup;

/// Parse an OFF file held in memory.
pub fn read_off(bytes: &[u8]) -> Result<TriangleSoup, IoError> {
    if is_blank(bytes) {
        return Err(IoError::Empty);
    }
    let mut lines = Lines::new(bytes)
        .map(|(n, l)| (n, strip_comment(l)))
        .filter(|(_, l)| !is_blank(l));
    let (header_line, header) = lines.next().ok_or(IoError::Empty)?;
    let mut head = tokens(header);
    let keyword = head.next().unwrap_or_default();
    let flags = keyword
        .strip_suffix(b"OFF")
        .filter(|f| valid_prefix(f))
        .ok_or_else(|| IoError::Syntax {
            line: header_line,
            message: format!("expected an OFF header, found {:?}", snippet(keyword)),
        })?;
    let homogeneous = flags.contains(&b'4');
    // Numbers of the header proper: optional dimension (nOFF) then V F [E]. They may sit on
    // the keyword line or continue on the following lines.
    let wanted = if flags.contains(&b'n') { 3 } else { 2 };
    let mut numbers: Vec<(u64, usize)> = Vec::with_capacity(4);
    for tok in head {
        numbers.push((count_at(tok, header_line)?, header_line));
    }
    while numbers.len() < wanted {
        let (n, l) = lines.next().ok_or(IoError::UnexpectedEof {
            line: None,
            expected: "the OFF vertex and face counts".into(),
        })?;
        for tok in tokens(l) {
            numbers.push((count_at(tok, n)?, n));
        }
    }
    let mut nums = numbers.iter().map(|&(v, _)| v);
    if flags.contains(&b'n') {
        let dim = nums.next().unwrap_or(0);
        let expected = if homogeneous { 4 } else { 3 };
        if dim != 3 {
            return Err(IoError::Unsupported(format!(
                "nOFF dimension {dim} (only 3-dimensional meshes{} are supported)",
                if expected == 4 {
                    " with homogeneous w"
                } else {
                    ""
                }
            )));
        }
    }
    let n_vertices = nums.next().unwrap_or(0);
    let n_faces = nums.next().unwrap_or(0);
    let max_vertices = u64::from(u32::MAX) + 1;
    if n_vertices > max_vertices {
        return Err(IoError::TooLarge {
            what: "vertex".into(),
            count: n_vertices,
            max: max_vertices,
        });
    }
    if n_faces == 0 {
        return Err(IoError::NoFaces);
    }
    // Every vertex line has at least "0 0 0\n" (6 bytes); cap by what the file can hold.
    let cap = usize::try_from(n_vertices)
        .unwrap_or(usize::MAX)
        .min(bytes.len() / 6);
    let mut positions = Vec::with_capacity(cap);
    while (positions.len() as u64) < n_vertices {
        let Some((line, l)) = lines.next() else {
            return Err(IoError::Truncated {
                element: "vertices".into(),
                declared: n_vertices,
                found: positions.len() as u64,
            });
        };
        let mut toks = tokens(l);
        let mut p = [0.0; 4];
        let dims = if homogeneous { 4 } else { 3 };
        for c in p.iter_mut().take(dims) {
            let tok = toks.next().ok_or_else(|| IoError::Syntax {
                line,
                message: format!("vertex {} needs {dims} coordinates", positions.len()),
            })?;
            *c = f64_at(tok, line)?;
        }
        if homogeneous && p[3] != 0.0 {
            p = p.map(|c| c / p[3]);
        }
        positions.push([p[0], p[1], p[2]]);
    }
    // A face line has at least "3 0 0 0\n" (8 bytes).
    let cap = usize::try_from(n_faces)
        .unwrap_or(usize::MAX)
        .min(bytes.len() / 8);
    let mut builder = SoupBuilder::new(positions, cap);
    let mut idx: Vec<u32> = Vec::new();
    while builder.face_count() < n_faces {
        let face = builder.face_count();
        let Some((line, l)) = lines.next() else {
            return Err(IoError::Truncated {
                element: "faces".into(),
                declared: n_faces,
                found: face,
            });
        };
        let mut toks = tokens(l);
        let k = toks
            .next()
            .map(|t| count_at(t, line))
            .transpose()?
            .unwrap_or(0);
        idx.clear();
        for _ in 0..k {
            let Some(tok) = toks.next() else {
                return Err(IoError::Syntax {
                    line,
                    message: format!(
                        "face {face} declares {k} vertices but lists only {}",
                        idx.len()
                    ),
                });
            };
            let i = count_at(tok, line)?;
            let i = u32::try_from(i).map_err(|_| IoError::Face {
                face,
                line: Some(line),
                problem: FaceProblem::InvalidIndex(i64::try_from(i).unwrap_or(i64::MAX)),
            })?;
            idx.push(i);
        }
        builder.add_face(&idx, Some(line))?;
    }
    builder.finish()
}

/// OFF keyword prefixes: `[ST][C][N][4][n]` in this order, each optional.
fn valid_prefix(mut f: &[u8]) -> bool {
    for opt in [&b"ST"[..], b"C", b"N", b"4", b"n"] {
        if let Some(rest) = f.strip_prefix(opt) {
            f = rest;
        }
    }
    f.is_empty()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_and_comments() {
        let s = read_off(b"# c\nOFF\n# counts\n4 2 0\n0 0 0\n1 0 0 # x\n\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3 255 0 0\n")
            .unwrap();
        assert_eq!(s.positions.len(), 4);
        assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let s = read_off(
            b"COFF 3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n",
        )
        .unwrap();
        assert_eq!(s.positions[1], [1.0, 0.0, 0.0]);
        let s = read_off(b"NOFF\n3 1\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n").unwrap();
        assert_eq!(s.triangles.len(), 1);
        let s = read_off(b"4OFF\n3 1 0\n0 0 0 2\n2 0 0 2\n0 2 0 2\n3 0 1 2\n").unwrap();
        assert_eq!(s.positions[1], [1.0, 0.0, 0.0]);
        let s = read_off(b"OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n").unwrap();
        assert_eq!(s.source_face, vec![0, 0]);
    }

    #[test]
    fn errors() {
        let e = read_off(b"OFF\n3498 7000 0\n0 0 0\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "truncated file: header declares 3498 vertices but only 1 were found"
        );
        let e = read_off(b"OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").unwrap_err();
        assert!(e.to_string().contains("header declares 2 faces but only 1"));
        let e = read_off(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n").unwrap_err();
        assert!(e.to_string().starts_with("line 6: face 0 declares 3"));
        assert!(matches!(read_off(b"OFF\n3 0 0\n"), Err(IoError::NoFaces)));
        assert!(read_off(b"PLY\n").is_err());
        assert!(read_off(b"OFF\n1000000000000 1 0\n").is_err());
        let e = read_off(b"OFF\n3 1 0\n0 0 0\n1 0 y\n0 1 0\n3 0 1 2\n").unwrap_err();
        assert_eq!(e.to_string(), "line 4: cannot parse number \"y\"");
    }
}
