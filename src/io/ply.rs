//! PLY reader (ascii, binary little- and big-endian).
//!
//! Hand-written rather than `ply-rs`/`ply-rs-bw`: those build a generic property map per
//! element (slow for a million vertices), reserve memory from header counts, and report
//! truncation poorly. This reader checks every count against the bytes that remain before
//! reserving anything, skips unneeded elements (fixed-size ones in one step, list-carrying
//! ones element by element), and decodes only `x y z` and the face index list.
//!
//! All PLY numeric types (`char uchar short ushort int uint float double` and the
//! `int8 .. float64` aliases) are accepted for every property, including list counts and
//! items. Values are decoded to `f64`, which represents every PLY type exactly.
//! Faces come from element `face`, list property `vertex_indices` (or `vertex_index`).

use super::error::{FaceProblem, IoError, plural, snippet};
use super::polygon::SoupBuilder;
use super::text::{Lines, TokenStream, is_blank, parse_f32, parse_f64, tokens};
use crate::mesh::TriangleSoup;

/// A PLY scalar type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &[u8]) -> Option<Self> {
        Some(match name {
            b"char" | b"int8" => Self::I8,
            b"uchar" | b"uint8" => Self::U8,
            b"short" | b"int16" => Self::I16,
            b"ushort" | b"uint16" => Self::U16,
            b"int" | b"int32" => Self::I32,
            b"uint" | b"uint32" => Self::U32,
            b"float" | b"float32" => Self::F32,
            b"double" | b"float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    /// Decode from exactly `size()` bytes.
    fn decode(self, b: &[u8], big: bool) -> f64 {
        fn arr<const N: usize>(b: &[u8], big: bool) -> [u8; N] {
            let mut a = [0u8; N];
            for (d, s) in a.iter_mut().zip(b) {
                *d = *s;
            }
            if big {
                a.reverse();
            }
            a
        }
        match self {
            Self::I8 => f64::from(i8::from_le_bytes(arr(b, big))),
            Self::U8 => f64::from(u8::from_le_bytes(arr(b, big))),
            Self::I16 => f64::from(i16::from_le_bytes(arr(b, big))),
            Self::U16 => f64::from(u16::from_le_bytes(arr(b, big))),
            Self::I32 => f64::from(i32::from_le_bytes(arr(b, big))),
            Self::U32 => f64::from(u32::from_le_bytes(arr(b, big))),
            Self::F32 => f64::from(f32::from_le_bytes(arr(b, big))),
            Self::F64 => f64::from_le_bytes(arr(b, big)),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
}

impl Element {
    /// Bytes per element in binary when it has no list property.
    fn fixed_size(&self) -> Option<usize> {
        self.props.iter().try_fold(0usize, |acc, p| match p.kind {
            Kind::Scalar(s) => Some(acc + s.size()),
            Kind::List { .. } => None,
        })
    }

    /// Smallest possible binary size of one element (lists empty).
    fn min_size(&self) -> usize {
        self.props
            .iter()
            .map(|p| match p.kind {
                Kind::Scalar(s) => s.size(),
                Kind::List { count, .. } => count.size(),
            })
            .sum()
    }

    fn scalar(&self, name: &str) -> Option<usize> {
        self.props
            .iter()
            .position(|p| p.name == name && matches!(p.kind, Kind::Scalar(_)))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    Binary { big: bool },
}

struct Header {
    format: Format,
    elements: Vec<Element>,
    body: usize,
    body_line: usize,
}

fn parse_header(bytes: &[u8]) -> Result<Header, IoError> {
    if is_blank(bytes) {
        return Err(IoError::Empty);
    }
    let mut lines = Lines::new(bytes);
    let err = |line: usize, message: String| IoError::PlyHeader { line, message };
    match lines.next() {
        Some((_, l)) if l.trim_ascii_end() == b"ply" => {}
        _ => return Err(err(1, "not a PLY file (first line must be \"ply\")".into())),
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some((line, l)) = lines.next() else {
            return Err(IoError::UnexpectedEof {
                line: Some(lines.line()),
                expected: "end_header".into(),
            });
        };
        let mut t = tokens(l);
        match t.next() {
            None | Some(b"comment" | b"obj_info") => {}
            Some(b"format") => {
                format = Some(match t.next() {
                    Some(b"ascii") => Format::Ascii,
                    Some(b"binary_little_endian") => Format::Binary { big: false },
                    Some(b"binary_big_endian") => Format::Binary { big: true },
                    other => {
                        return Err(err(
                            line,
                            format!("unknown format {:?}", snippet(other.unwrap_or_default())),
                        ));
                    }
                });
            }
            Some(b"element") => {
                let (Some(name), Some(count)) = (t.next(), t.next()) else {
                    return Err(err(line, "expected \"element NAME COUNT\"".into()));
                };
                let count = std::str::from_utf8(count)
                    .ok()
                    .and_then(|c| c.parse::<u64>().ok())
                    .ok_or_else(|| err(line, format!("bad element count {:?}", snippet(count))))?;
                elements.push(Element {
                    name: String::from_utf8_lossy(name).into_owned(),
                    count,
                    props: Vec::new(),
                });
            }
            Some(b"property") => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| err(line, "property before any element".into()))?;
                let ty = |t: Option<&[u8]>| {
                    let t = t.unwrap_or_default();
                    Scalar::parse(t)
                        .ok_or_else(|| err(line, format!("unknown type {:?}", snippet(t))))
                };
                let first = t.next();
                let kind = if first == Some(b"list") {
                    let count = ty(t.next())?;
                    let item = ty(t.next())?;
                    if matches!(count, Scalar::F32 | Scalar::F64) {
                        return Err(err(line, "list count type must be an integer type".into()));
                    }
                    Kind::List { count, item }
                } else {
                    Kind::Scalar(ty(first)?)
                };
                let name = t
                    .next()
                    .ok_or_else(|| err(line, "property has no name".into()))?;
                el.props.push(Property {
                    name: String::from_utf8_lossy(name).into_owned(),
                    kind,
                });
            }
            Some(b"end_header") => {
                let format =
                    format.ok_or_else(|| err(line, "end_header before format line".into()))?;
                return Ok(Header {
                    format,
                    elements,
                    body: bytes.len() - lines.rest().len(),
                    body_line: line + 1,
                });
            }
            Some(other) => {
                return Err(err(line, format!("unknown keyword {:?}", snippet(other))));
            }
        }
    }
}

/// Why a body read stopped.
enum Stop {
    Eof,
    Err(IoError),
}

/// Element data source (ascii tokens or binary bytes).
trait Body {
    fn value(&mut self, ty: Scalar) -> Result<f64, Stop>;
    fn skip_values(&mut self, ty: Scalar, n: u64) -> Result<(), Stop>;
    fn remaining(&self) -> usize;
    /// Bytes an element needs at least, given its binary minimum size.
    fn min_bytes(&self, el: &Element) -> usize;
    /// Skip `count` fixed-size elements at once; `None` when not supported.
    fn skip_fixed(&mut self, _stride: usize, _count: u64) -> Option<Result<(), u64>> {
        None
    }
    /// Binary only: the next `len` bytes (consumed) and the byte order (`true` = big).
    fn take(&mut self, _len: usize) -> Option<(&[u8], bool)> {
        None
    }
}

struct Bin<'a> {
    data: &'a [u8],
    pos: usize,
    big: bool,
}

impl Body for Bin<'_> {
    #[inline]
    fn value(&mut self, ty: Scalar) -> Result<f64, Stop> {
        let n = ty.size();
        let b = self.data.get(self.pos..self.pos + n).ok_or(Stop::Eof)?;
        self.pos += n;
        Ok(ty.decode(b, self.big))
    }

    fn skip_values(&mut self, ty: Scalar, n: u64) -> Result<(), Stop> {
        let len = usize::try_from(n)
            .ok()
            .and_then(|n| n.checked_mul(ty.size()))
            .ok_or(Stop::Eof)?;
        if len > self.remaining() {
            return Err(Stop::Eof);
        }
        self.pos += len;
        Ok(())
    }

    fn remaining(&self) -> usize {
        self.data.len().saturating_sub(self.pos)
    }

    fn min_bytes(&self, el: &Element) -> usize {
        el.min_size()
    }

    fn take(&mut self, len: usize) -> Option<(&[u8], bool)> {
        let b = self.data.get(self.pos..self.pos.checked_add(len)?)?;
        self.pos += len;
        Some((b, self.big))
    }

    fn skip_fixed(&mut self, stride: usize, count: u64) -> Option<Result<(), u64>> {
        let rem = self.remaining();
        let total = usize::try_from(count)
            .ok()
            .and_then(|c| c.checked_mul(stride));
        Some(match total {
            Some(t) if t <= rem => {
                self.pos += t;
                Ok(())
            }
            _ => Err((rem / stride.max(1)) as u64),
        })
    }
}

struct Ascii<'a> {
    toks: TokenStream<'a>,
}

impl Body for Ascii<'_> {
    fn value(&mut self, ty: Scalar) -> Result<f64, Stop> {
        let (tok, line) = self.toks.next_token().ok_or(Stop::Eof)?;
        // A `float` value is an f32: round the text to f32 as a binary file would store it.
        let v = if ty == Scalar::F32 {
            parse_f32(tok).map(f64::from)
        } else {
            parse_f64(tok)
        };
        v.ok_or_else(|| {
            Stop::Err(IoError::BadNumber {
                line,
                token: snippet(tok),
            })
        })
    }

    fn skip_values(&mut self, ty: Scalar, n: u64) -> Result<(), Stop> {
        for _ in 0..n {
            self.value(ty)?;
        }
        Ok(())
    }

    fn remaining(&self) -> usize {
        self.toks.remaining()
    }

    fn min_bytes(&self, el: &Element) -> usize {
        // Each value is at least one character plus a separator.
        2 * el.props.len()
    }
}

/// What to extract while walking the body.
struct Want<'n> {
    mesh: bool,
    vertex_property: Option<&'n str>,
}

#[derive(Default)]
struct Extracted {
    positions: Vec<[f64; 3]>,
    builder: Option<SoupBuilder>,
    property: Option<Vec<f64>>,
}

fn truncated(el: &Element, found: u64) -> IoError {
    IoError::Truncated {
        element: plural(&el.name),
        declared: el.count,
        found,
    }
}

fn cap(el: &Element, body: &impl Body) -> usize {
    let per = body.min_bytes(el).max(1);
    usize::try_from(el.count)
        .unwrap_or(usize::MAX)
        .min(body.remaining() / per)
}

/// Decode a list count or index: a non-negative integral value.
#[inline]
fn as_index(v: f64) -> Option<u64> {
    // Integral values up to 2^53 only (beyond that f64 cannot tell them apart anyway).
    let u = v as u64; // saturating; NaN -> 0
    ((0.0..=9_007_199_254_740_992.0).contains(&v) && u as f64 == v).then_some(u)
}

fn walk<B: Body>(body: &mut B, header: &Header, want: &Want<'_>) -> Result<Extracted, IoError> {
    let mut out = Extracted::default();
    let mut seen_vertex = false;
    for el in &header.elements {
        let stop = |s: Stop, found: u64| match s {
            Stop::Eof => truncated(el, found),
            Stop::Err(e) => e,
        };
        let is_vertex = el.name == "vertex" && !seen_vertex;
        let is_face = el.name == "face" && want.mesh && out.builder.is_none() && seen_vertex;
        if is_vertex {
            seen_vertex = true;
            let max = u64::from(u32::MAX) + 1;
            if el.count > max {
                return Err(IoError::TooLarge {
                    what: "vertex".into(),
                    count: el.count,
                    max,
                });
            }
            let xyz = if want.mesh {
                let find = |n: &str| {
                    el.scalar(n).ok_or_else(|| IoError::NoSuchProperty {
                        element: "vertex".into(),
                        name: n.into(),
                    })
                };
                Some([find("x")?, find("y")?, find("z")?])
            } else {
                None
            };
            let extra = want
                .vertex_property
                .map(|n| {
                    el.scalar(n).ok_or_else(|| IoError::NoSuchProperty {
                        element: "vertex".into(),
                        name: n.into(),
                    })
                })
                .transpose()?;
            let binary = matches!(header.format, Format::Binary { .. });
            let fixed = el.fixed_size().filter(|_| binary);
            if let Some(stride) = fixed {
                let have = body.remaining() / stride.max(1);
                if (have as u64) < el.count {
                    return Err(truncated(el, have as u64));
                }
            }
            let n = cap(el, body);
            let mut positions = Vec::with_capacity(if xyz.is_some() { n } else { 0 });
            let mut prop = Vec::with_capacity(if extra.is_some() { n } else { 0 });
            // Binary fixed-size records: decode straight from the record bytes.
            let block = fixed.and_then(|stride| {
                let len = stride.checked_mul(usize::try_from(el.count).ok()?)?;
                body.take(len).map(|(b, big)| (b, big, stride))
            });
            if let Some((block, big, stride)) = block {
                // (offset, type) of every scalar property.
                let mut fields = Vec::with_capacity(el.props.len());
                let mut off = 0;
                for pr in &el.props {
                    if let Kind::Scalar(ty) = pr.kind {
                        fields.push((off, ty));
                        off += ty.size();
                    }
                }
                let get = |rec: &[u8], j: usize| {
                    fields.get(j).map_or(0.0, |&(o, ty): &(usize, Scalar)| {
                        rec.get(o..o + ty.size()).map_or(0.0, |b| ty.decode(b, big))
                    })
                };
                for rec in block.chunks_exact(stride.max(1)) {
                    if let Some([x, y, z]) = xyz {
                        positions.push([get(rec, x), get(rec, y), get(rec, z)]);
                    }
                    if let Some(j) = extra {
                        prop.push(get(rec, j));
                    }
                }
            }
            let generic_count = if block.is_some() { 0 } else { el.count };
            for i in 0..generic_count {
                let mut p = [0.0; 3];
                for (j, pr) in el.props.iter().enumerate() {
                    match pr.kind {
                        Kind::Scalar(ty) => {
                            let v = body.value(ty).map_err(|s| stop(s, i))?;
                            if let Some(xyz) = xyz {
                                for (c, &k) in p.iter_mut().zip(&xyz) {
                                    if k == j {
                                        *c = v;
                                    }
                                }
                            }
                            if extra == Some(j) {
                                prop.push(v);
                            }
                        }
                        Kind::List { count, item } => {
                            let k = body.value(count).map_err(|s| stop(s, i))?;
                            let k = list_len(k, el, i)?;
                            body.skip_values(item, k).map_err(|s| stop(s, i))?;
                        }
                    }
                }
                if xyz.is_some() {
                    positions.push(p);
                }
            }
            out.positions = positions;
            if extra.is_some() {
                out.property = Some(prop);
                if !want.mesh {
                    // Everything requested is known.
                    return Ok(out);
                }
            }
        } else if is_face {
            let list = el
                .props
                .iter()
                .position(|p| {
                    matches!(p.kind, Kind::List { .. })
                        && (p.name == "vertex_indices" || p.name == "vertex_index")
                })
                .ok_or_else(|| IoError::NoSuchProperty {
                    element: "face".into(),
                    name: "vertex_indices".into(),
                })?;
            let mut builder = SoupBuilder::new(std::mem::take(&mut out.positions), cap(el, body));
            let mut idx: Vec<u32> = Vec::new();
            for i in 0..el.count {
                for (j, pr) in el.props.iter().enumerate() {
                    match pr.kind {
                        Kind::Scalar(ty) => {
                            body.value(ty).map_err(|s| stop(s, i))?;
                        }
                        Kind::List { count, item } => {
                            let k = body.value(count).map_err(|s| stop(s, i))?;
                            let k = list_len(k, el, i)?;
                            if j == list {
                                idx.clear();
                                let index = |v: f64| match as_index(v)
                                    .and_then(|v| u32::try_from(v).ok())
                                {
                                    Some(x) => Ok(x),
                                    None => Err(IoError::Face {
                                        face: i,
                                        line: None,
                                        problem: FaceProblem::InvalidIndex(v as i64),
                                    }),
                                };
                                let len = usize::try_from(k)
                                    .ok()
                                    .and_then(|k| k.checked_mul(item.size()));
                                if let Some((bytes, big)) = len.and_then(|l| body.take(l)) {
                                    for c in bytes.chunks_exact(item.size()) {
                                        idx.push(index(item.decode(c, big))?);
                                    }
                                } else {
                                    for _ in 0..k {
                                        let v = body.value(item).map_err(|s| stop(s, i))?;
                                        idx.push(index(v)?);
                                    }
                                }
                            } else {
                                body.skip_values(item, k).map_err(|s| stop(s, i))?;
                            }
                        }
                    }
                }
                builder.add_face(&idx, None)?;
            }
            out.builder = Some(builder);
        } else if el.props.is_empty() {
            // Nothing to read, whatever the count.
        } else if let Some(r) = el.fixed_size().and_then(|s| body.skip_fixed(s, el.count)) {
            r.map_err(|found| truncated(el, found))?;
        } else {
            for i in 0..el.count {
                for pr in &el.props {
                    match pr.kind {
                        Kind::Scalar(ty) => {
                            body.value(ty).map_err(|s| stop(s, i))?;
                        }
                        Kind::List { count, item } => {
                            let k = body.value(count).map_err(|s| stop(s, i))?;
                            let k = list_len(k, el, i)?;
                            body.skip_values(item, k).map_err(|s| stop(s, i))?;
                        }
                    }
                }
            }
        }
    }
    if !seen_vertex {
        return Err(IoError::NoSuchProperty {
            element: "vertex".into(),
            name: if want.mesh {
                "x".into()
            } else {
                want.vertex_property.unwrap_or_default().into()
            },
        });
    }
    Ok(out)
}

fn list_len(v: f64, el: &Element, i: u64) -> Result<u64, IoError> {
    as_index(v).ok_or_else(|| IoError::Data {
        element: el.name.clone(),
        index: i,
        message: format!("invalid list length {v}"),
    })
}

fn run(bytes: &[u8], want: &Want<'_>) -> Result<Extracted, IoError> {
    let header = parse_header(bytes)?;
    let data = bytes.get(header.body..).unwrap_or_default();
    match header.format {
        Format::Ascii => walk(
            &mut Ascii {
                toks: TokenStream::new(data, header.body_line),
            },
            &header,
            want,
        ),
        Format::Binary { big } => walk(&mut Bin { data, pos: 0, big }, &header, want),
    }
}

/// Parse a PLY file held in memory into a triangle soup.
pub fn read_ply(bytes: &[u8]) -> Result<TriangleSoup, IoError> {
    let out = run(
        bytes,
        &Want {
            mesh: true,
            vertex_property: None,
        },
    )?;
    out.builder.ok_or(IoError::NoFaces)?.finish()
}

/// Read the scalar vertex property `name` (any numeric type, converted to `f64`) from a PLY
/// file held in memory, one value per vertex. Faces are not required.
pub fn read_ply_vertex_property(bytes: &[u8], name: &str) -> Result<Vec<f64>, IoError> {
    let out = run(
        bytes,
        &Want {
            mesh: false,
            vertex_property: Some(name),
        },
    )?;
    out.property.ok_or_else(|| IoError::NoSuchProperty {
        element: "vertex".into(),
        name: name.into(),
    })
}

/// Read the scalar face property `name` (any numeric type, converted to `f64`) from a PLY
/// file held in memory, one value per file face (element `face`, in file order; polygons
/// count once, see [`TriangleSoup::source_face`] for the triangles they become).
/// Vertex positions are not required.
pub fn read_ply_face_property(bytes: &[u8], name: &str) -> Result<Vec<f64>, IoError> {
    fn face_values<B: Body>(
        body: &mut B,
        header: &Header,
        name: &str,
    ) -> Result<Vec<f64>, IoError> {
        for el in &header.elements {
            let stop = |s: Stop, found: u64| match s {
                Stop::Eof => truncated(el, found),
                Stop::Err(e) => e,
            };
            let wanted = if el.name == "face" {
                Some(el.scalar(name).ok_or_else(|| IoError::NoSuchProperty {
                    element: "face".into(),
                    name: name.into(),
                })?)
            } else {
                None
            };
            if wanted.is_none() {
                if el.props.is_empty() {
                    continue;
                }
                if let Some(r) = el.fixed_size().and_then(|s| body.skip_fixed(s, el.count)) {
                    r.map_err(|found| truncated(el, found))?;
                    continue;
                }
            }
            let mut values = Vec::with_capacity(if wanted.is_some() { cap(el, body) } else { 0 });
            for i in 0..el.count {
                for (j, pr) in el.props.iter().enumerate() {
                    match pr.kind {
                        Kind::Scalar(ty) => {
                            let v = body.value(ty).map_err(|s| stop(s, i))?;
                            if wanted == Some(j) {
                                values.push(v);
                            }
                        }
                        Kind::List { count, item } => {
                            let k = body.value(count).map_err(|s| stop(s, i))?;
                            let k = list_len(k, el, i)?;
                            body.skip_values(item, k).map_err(|s| stop(s, i))?;
                        }
                    }
                }
            }
            if wanted.is_some() {
                return Ok(values);
            }
        }
        Err(IoError::NoSuchProperty {
            element: "face".into(),
            name: name.into(),
        })
    }
    let header = parse_header(bytes)?;
    let data = bytes.get(header.body..).unwrap_or_default();
    match header.format {
        Format::Ascii => face_values(
            &mut Ascii {
                toks: TokenStream::new(data, header.body_line),
            },
            &header,
            name,
        ),
        Format::Binary { big } => face_values(&mut Bin { data, pos: 0, big }, &header, name),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn be_file() -> Vec<u8> {
        let mut b = b"ply\r\nformat binary_big_endian 1.0\r\ncomment hi\r\nelement extra 2\r\nproperty list uchar ushort junk\r\nelement vertex 3\r\nproperty uchar flag\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\nproperty list int int nbrs\r\nproperty double f\r\nelement face 1\r\nproperty uchar colour\r\nproperty list uint8 uint16 vertex_index\r\nelement tail 2\r\nproperty short s\r\nend_header\r\n".to_vec();
        // extra: [2: 7, 8], [0]
        b.extend([2, 0, 7, 0, 8, 0]);
        for (i, p) in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]]
            .iter()
            .enumerate()
        {
            b.push(9);
            for c in p {
                b.extend(c.to_be_bytes());
            }
            b.extend(1i32.to_be_bytes());
            b.extend(5i32.to_be_bytes());
            b.extend((i as f64 * 0.5).to_be_bytes());
        }
        b.extend([200, 3, 0, 0, 0, 1, 0, 2]);
        b.extend([0, 1, 0, 2]);
        b
    }

    #[test]
    fn big_endian_with_extras() {
        let b = be_file();
        let s = read_ply(&b).unwrap();
        assert_eq!(s.positions, vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]]);
        assert_eq!(s.triangles, vec![[0, 1, 2]]);
        assert_eq!(
            read_ply_vertex_property(&b, "f").unwrap(),
            vec![0.0, 0.5, 1.0]
        );
        assert!(read_ply_vertex_property(&b, "nope").is_err());
        for cut in 0..b.len() {
            assert!(read_ply(&b[..cut]).is_err(), "cut at {cut}");
        }
    }

    #[test]
    fn ascii_quad() {
        let b = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
        let s = read_ply(b).unwrap();
        assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let bad = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty double y\nproperty double z\nend_header\n0 zz 0\n";
        let e = read_ply_vertex_property(bad, "x").unwrap_err();
        assert_eq!(e.to_string(), "line 8: cannot parse number \"zz\"");
    }

    #[test]
    fn hostile_counts() {
        let b = b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\0\0\0\0";
        assert!(read_ply(b).is_err());
        let b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1000000000000\nproperty list uint int vertex_indices\nend_header\n";
        let mut v = b.to_vec();
        v.extend([0u8; 36]);
        v.extend(u32::MAX.to_le_bytes());
        let e = read_ply(&v).unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
        let b = b"ply\nformat ascii 1.0\nelement junk 1000000000000\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n";
        assert!(matches!(read_ply(b), Err(IoError::NoFaces)));
    }
    #[test]
    fn face_property() {
        // Binary big-endian: the face element carries a scalar before and after its list.
        let b = be_file();
        assert_eq!(read_ply_face_property(&b, "colour").unwrap(), vec![200.0]);
        let e = read_ply_face_property(&b, "nope").unwrap_err();
        assert!(matches!(e, IoError::NoSuchProperty { .. }), "{e}");
        for cut in 0..b.len() - 4 {
            assert!(
                read_ply_face_property(&b[..cut], "colour").is_err(),
                "cut at {cut}"
            );
        }
        // Ascii, polygon faces count once each.
        let a = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\nelement face 2\nproperty list uchar int vertex_indices\nproperty int chart\nproperty float w\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3 7 0.5\n3 0 2 3 -2 1.5\n";
        assert_eq!(read_ply_face_property(a, "chart").unwrap(), vec![7.0, -2.0]);
        assert_eq!(read_ply_face_property(a, "w").unwrap(), vec![0.5, 1.5]);
        assert!(read_ply_face_property(a, "vertex_indices").is_err());
        // Round trip through the writer (binary little endian).
        let pos = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let tris = [[0u32, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
        let ids = [3, -1, i32::MAX, 0];
        let mut bytes = Vec::new();
        crate::io::write_ply_to(
            &mut bytes,
            &crate::io::PlyOut {
                positions: &pos,
                faces: &tris,
                vertex_properties: vec![],
                face_properties: vec![crate::io::PlyProperty {
                    name: "chart".into(),
                    values: crate::io::PlyValues::I32(&ids),
                }],
            },
            crate::io::PlyEncoding::BinaryLittleEndian,
        )
        .unwrap();
        let got = read_ply_face_property(&bytes, "chart").unwrap();
        assert_eq!(got, ids.map(f64::from).to_vec());
        // No face element at all.
        let v = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nend_header\n1\n";
        assert!(matches!(
            read_ply_face_property(v, "chart"),
            Err(IoError::NoSuchProperty { .. })
        ));
    }
}
