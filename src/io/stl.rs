//! STL reader (ascii and binary) with exact vertex welding.
//!
//! Binary is recognised by its size (`84 + 50·n` bytes for the count `n` stored at byte 80),
//! even when the 80-byte header starts with `solid` — unless the whole file is ASCII text
//! containing `facet`, which a real binary file practically never is. Otherwise a file
//! starting with `solid` is ascii; anything else is a binary file of the wrong length.
//!
//! STL stores three corner positions per facet; corners with bitwise-equal coordinates
//! (with `-0.0` treated as `0.0`) become one vertex, numbered in order of first appearance.
//! Facet normals are parsed (ascii) but not used.

use std::collections::HashMap;

use super::error::{IoError, snippet};
use super::polygon::SoupBuilder;
use super::text::{TokenStream, f64_at, is_blank};
use crate::mesh::TriangleSoup;

/// Parse an STL file (ascii or binary) held in memory.
pub fn read_stl(bytes: &[u8]) -> Result<TriangleSoup, IoError> {
    if is_blank(bytes) {
        return Err(IoError::Empty);
    }
    let starts_solid = bytes
        .trim_ascii_start()
        .get(..5)
        .is_some_and(|s| s.eq_ignore_ascii_case(b"solid"));
    let count = bytes
        .get(80..84)
        .and_then(|c| <[u8; 4]>::try_from(c).ok())
        .map(u32::from_le_bytes);
    let size_matches = count.is_some_and(|n| 84 + 50 * u64::from(n) == bytes.len() as u64);
    let text = starts_solid && is_text(bytes);
    if size_matches && !(text && bytes.windows(5).any(|w| w.eq_ignore_ascii_case(b"facet"))) {
        read_binary(bytes)
    } else if text || (starts_solid && count.is_none()) {
        read_ascii(bytes)
    } else if let Some(n) = count {
        Err(IoError::BinaryLength {
            declared: u64::from(n),
            expected: 84 + 50 * u64::from(n),
            actual: bytes.len() as u64,
        })
    } else {
        Err(IoError::UnexpectedEof {
            line: None,
            expected: "an 84-byte binary STL header (or an ascii file starting with \"solid\")"
                .into(),
        })
    }
}

/// No control characters other than whitespace (binary STL data nearly always has zeros).
fn is_text(bytes: &[u8]) -> bool {
    bytes
        .iter()
        .all(|&b| b >= b' ' && b != 0x7f || b.is_ascii_whitespace() || b == 0x0b)
}

/// Exact welding of corner positions.
struct Welder {
    map: HashMap<[u64; 3], u32>,
    positions: Vec<[f64; 3]>,
}

impl Welder {
    fn with_capacity(n: usize) -> Self {
        Self {
            map: HashMap::with_capacity(n),
            positions: Vec::with_capacity(n),
        }
    }

    fn add(&mut self, p: [f64; 3]) -> Result<u32, IoError> {
        // `x + 0.0` maps -0.0 to +0.0 and leaves every other value unchanged.
        let key = p.map(|x| (x + 0.0).to_bits());
        let next = self.positions.len();
        if let Some(&i) = self.map.get(&key) {
            return Ok(i);
        }
        let i = u32::try_from(next).map_err(|_| IoError::TooLarge {
            what: "vertex".into(),
            count: next as u64 + 1,
            max: u64::from(u32::MAX) + 1,
        })?;
        self.map.insert(key, i);
        self.positions.push(p);
        Ok(i)
    }

    fn finish(self, tris: Vec<[u32; 3]>) -> Result<TriangleSoup, IoError> {
        let mut b = SoupBuilder::new(self.positions, tris.len());
        for t in &tris {
            b.add_face(t, None)?;
        }
        b.finish()
    }
}

fn read_binary(bytes: &[u8]) -> Result<TriangleSoup, IoError> {
    let records = bytes.get(84..).unwrap_or_default().chunks_exact(50);
    let n = records.len();
    // Welded vertices are typically half the triangle count.
    let mut w = Welder::with_capacity(n / 2 + 3);
    let mut tris = Vec::with_capacity(n);
    for r in records {
        let mut t = [0u32; 3];
        for (k, c) in t.iter_mut().enumerate() {
            let mut p = [0.0; 3];
            for (j, x) in p.iter_mut().enumerate() {
                let o = 12 + 12 * k + 4 * j;
                let v = r
                    .get(o..o + 4)
                    .and_then(|s| <[u8; 4]>::try_from(s).ok())
                    .map_or(0.0, f32::from_le_bytes);
                *x = f64::from(v);
            }
            *c = w.add(p)?;
        }
        tris.push(t);
    }
    w.finish(tris)
}

fn read_ascii(bytes: &[u8]) -> Result<TriangleSoup, IoError> {
    let mut ts = TokenStream::new(bytes, 1);
    let mut w = Welder::with_capacity((bytes.len() / 200).min(1 << 20));
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let eof = |ts: &TokenStream<'_>, what: &str| IoError::UnexpectedEof {
        line: Some(ts.line()),
        expected: what.into(),
    };
    // `solid NAME...`: the name is the rest of the line.
    ts.next_token();
    ts.skip_line();
    loop {
        let Some((tok, line)) = ts.next_token() else {
            return Err(eof(&ts, "\"endsolid\""));
        };
        if tok.eq_ignore_ascii_case(b"facet") {
            let facet = tris.len();
            expect_word(&mut ts, b"normal")?;
            for _ in 0..3 {
                let (t, l) = ts
                    .next_token()
                    .ok_or_else(|| eof(&ts, "a normal component"))?;
                f64_at(t, l)?;
            }
            expect_word(&mut ts, b"outer")?;
            expect_word(&mut ts, b"loop")?;
            let mut corners = [0u32; 3];
            let mut k = 0usize;
            loop {
                let (t, l) = ts
                    .next_token()
                    .ok_or_else(|| eof(&ts, "\"vertex\" or \"endloop\""))?;
                if t.eq_ignore_ascii_case(b"endloop") {
                    break;
                }
                if !t.eq_ignore_ascii_case(b"vertex") {
                    return Err(IoError::Syntax {
                        line: l,
                        message: format!(
                            "expected \"vertex\" or \"endloop\", found {:?}",
                            snippet(t)
                        ),
                    });
                }
                let mut p = [0.0; 3];
                for x in &mut p {
                    let (t, l) = ts.next_token().ok_or_else(|| eof(&ts, "a coordinate"))?;
                    *x = f64_at(t, l)?;
                }
                let i = w.add(p)?;
                if let Some(c) = corners.get_mut(k) {
                    *c = i;
                }
                k += 1;
            }
            if k != 3 {
                return Err(IoError::Syntax {
                    line,
                    message: format!("facet {facet} has {k} vertices; STL facets are triangles"),
                });
            }
            expect_word(&mut ts, b"endfacet")?;
            tris.push(corners);
        } else if tok.eq_ignore_ascii_case(b"endsolid") {
            ts.skip_line();
            match ts.next_token() {
                None => break,
                Some((t, _)) if t.eq_ignore_ascii_case(b"solid") => ts.skip_line(),
                Some((t, l)) => {
                    return Err(IoError::Syntax {
                        line: l,
                        message: format!(
                            "expected \"solid\" or end of file, found {:?}",
                            snippet(t)
                        ),
                    });
                }
            }
        } else {
            return Err(IoError::Syntax {
                line,
                message: format!(
                    "expected \"facet\" or \"endsolid\", found {:?}",
                    snippet(tok)
                ),
            });
        }
    }
    w.finish(tris)
}

fn expect_word(ts: &mut TokenStream<'_>, word: &[u8]) -> Result<(), IoError> {
    let what = String::from_utf8_lossy(word).into_owned();
    match ts.next_token() {
        Some((t, _)) if t.eq_ignore_ascii_case(word) => Ok(()),
        Some((t, l)) => Err(IoError::Syntax {
            line: l,
            message: format!("expected {what:?}, found {:?}", snippet(t)),
        }),
        None => Err(IoError::UnexpectedEof {
            line: Some(ts.line()),
            expected: format!("{what:?}"),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII: &[u8] = b"solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\n facet normal 0 0 -1\n  outer loop\n   vertex -0.0 0 0\n   vertex 0 1 0\n   vertex 0 0 1\n  endloop\n endfacet\nendsolid t\n";

    #[test]
    fn ascii_welds() {
        let s = read_stl(ASCII).unwrap();
        assert_eq!(s.positions.len(), 4);
        assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        // Every cut before the final `endsolid` keyword is complete must fail.
        for cut in 0..ASCII.len() - 3 {
            assert!(read_stl(&ASCII[..cut]).is_err(), "cut at {cut}");
        }
    }

    #[test]
    fn binary_with_solid_header() {
        let mut b = b"solid but binary".to_vec();
        b.resize(80, b' ');
        b.extend(2u32.to_le_bytes());
        for t in [
            [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]],
            [[0., 0., 0.], [0., 1., 0.], [0., 0., 1.]],
        ] {
            b.extend([0u8; 12]);
            for p in t {
                for c in p {
                    b.extend(c.to_le_bytes());
                }
            }
            b.extend([0u8; 2]);
        }
        let s = read_stl(&b).unwrap();
        assert_eq!(s.positions.len(), 4);
        assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let e = read_stl(&b[..b.len() - 1]).unwrap_err();
        assert!(
            e.to_string().contains("binary STL declares 2 triangles"),
            "{e}"
        );
    }
}
