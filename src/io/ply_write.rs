//! PLY writer: positions (`double x y z`), faces (`list uchar int vertex_indices`) and named
//! per-vertex / per-face scalar properties.

use std::io::Write;
use std::path::Path;

use super::atomic::write_atomic;
use super::error::IoError;
use super::obj::validate_faces;

/// PLY body encoding for [`write_ply`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlyEncoding {
    /// `binary_little_endian 1.0` (compact and exact; the default).
    #[default]
    BinaryLittleEndian,
    /// `ascii 1.0` (floats in shortest round-trip form, so still exact).
    Ascii,
}

/// Values of one output property, one per element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlyValues<'a> {
    /// Written as `double`.
    F64(&'a [f64]),
    /// Written as `float`.
    F32(&'a [f32]),
    /// Written as `int`.
    I32(&'a [i32]),
    /// Written as `uchar`.
    U8(&'a [u8]),
}

impl PlyValues<'_> {
    fn len(&self) -> usize {
        match self {
            PlyValues::F64(v) => v.len(),
            PlyValues::F32(v) => v.len(),
            PlyValues::I32(v) => v.len(),
            PlyValues::U8(v) => v.len(),
        }
    }

    fn type_name(&self) -> &'static str {
        match self {
            PlyValues::F64(_) => "double",
            PlyValues::F32(_) => "float",
            PlyValues::I32(_) => "int",
            PlyValues::U8(_) => "uchar",
        }
    }

    fn write<W: Write + ?Sized>(
        &self,
        w: &mut W,
        i: usize,
        enc: PlyEncoding,
    ) -> std::io::Result<()> {
        let ascii = enc == PlyEncoding::Ascii;
        match *self {
            PlyValues::F64(v) => {
                let x = v.get(i).copied().unwrap_or(0.0);
                if ascii {
                    write!(w, " {x}")
                } else {
                    w.write_all(&x.to_le_bytes())
                }
            }
            PlyValues::F32(v) => {
                let x = v.get(i).copied().unwrap_or(0.0);
                if ascii {
                    write!(w, " {x}")
                } else {
                    w.write_all(&x.to_le_bytes())
                }
            }
            PlyValues::I32(v) => {
                let x = v.get(i).copied().unwrap_or(0);
                if ascii {
                    write!(w, " {x}")
                } else {
                    w.write_all(&x.to_le_bytes())
                }
            }
            PlyValues::U8(v) => {
                let x = v.get(i).copied().unwrap_or(0);
                if ascii {
                    write!(w, " {x}")
                } else {
                    w.write_all(&[x])
                }
            }
        }
    }
}

/// A named per-element property for [`PlyOut`].
#[derive(Clone, Debug, PartialEq)]
pub struct PlyProperty<'a> {
    /// Property name (non-empty, no whitespace).
    pub name: String,
    /// One value per element.
    pub values: PlyValues<'a>,
}

/// Everything [`write_ply`] writes: a polygon mesh plus named properties.
///
/// `F` is the face type: `[u32; 3]` triangles (default), `[u32; 4]` quads or `Vec<u32>`
/// polygons (3 to 255 vertices each, as the face list count is a `uchar`).
#[derive(Clone, Debug)]
pub struct PlyOut<'a, F = [u32; 3]> {
    /// Vertex positions, written as `double x y z`.
    pub positions: &'a [[f64; 3]],
    /// Faces as 0-based vertex indices.
    pub faces: &'a [F],
    /// Per-vertex properties (written after `x y z`).
    pub vertex_properties: Vec<PlyProperty<'a>>,
    /// Per-face properties (written after `vertex_indices`).
    pub face_properties: Vec<PlyProperty<'a>>,
}

impl<'a, F: AsRef<[u32]>> PlyOut<'a, F> {
    /// Positions and faces without properties.
    pub fn new(positions: &'a [[f64; 3]], faces: &'a [F]) -> Self {
        Self {
            positions,
            faces,
            vertex_properties: Vec::new(),
            face_properties: Vec::new(),
        }
    }

    /// Add a per-vertex property (builder style).
    pub fn vertex_property(mut self, name: impl Into<String>, values: PlyValues<'a>) -> Self {
        self.vertex_properties.push(PlyProperty {
            name: name.into(),
            values,
        });
        self
    }

    /// Add a per-face property (builder style).
    pub fn face_property(mut self, name: impl Into<String>, values: PlyValues<'a>) -> Self {
        self.face_properties.push(PlyProperty {
            name: name.into(),
            values,
        });
        self
    }

    fn validate(&self) -> Result<(), IoError> {
        let max_vertices = i32::MAX as usize + 1;
        if self.positions.len() > max_vertices {
            return Err(IoError::TooLarge {
                what: "output vertex".into(),
                count: self.positions.len() as u64,
                max: max_vertices as u64,
            });
        }
        validate_faces(self.positions.len(), self.faces, 255)?;
        let groups = [
            (
                "vertex",
                &self.vertex_properties,
                self.positions.len(),
                &["x", "y", "z"][..],
            ),
            (
                "face",
                &self.face_properties,
                self.faces.len(),
                &["vertex_indices"][..],
            ),
        ];
        for (element, props, expected, reserved) in groups {
            for (k, p) in props.iter().enumerate() {
                let name_ok = !p.name.is_empty() && p.name.bytes().all(|b| b.is_ascii_graphic());
                if !name_ok {
                    return Err(IoError::InvalidOutput(format!(
                        "{element} property name {:?} must be non-empty printable ASCII without spaces",
                        p.name
                    )));
                }
                if reserved.contains(&p.name.as_str())
                    || props.iter().take(k).any(|q| q.name == p.name)
                {
                    return Err(IoError::InvalidOutput(format!(
                        "duplicate {element} property name {:?}",
                        p.name
                    )));
                }
                if p.values.len() != expected {
                    return Err(IoError::PropertyLength {
                        element,
                        property: p.name.clone(),
                        expected,
                        found: p.values.len(),
                    });
                }
            }
        }
        Ok(())
    }
}

/// Write a PLY file atomically (temporary file in the same directory, then rename).
///
/// Property lengths, names and faces are validated before anything is created.
pub fn write_ply<F: AsRef<[u32]>>(
    path: &Path,
    out: &PlyOut<'_, F>,
    encoding: PlyEncoding,
) -> Result<(), IoError> {
    out.validate()?;
    write_atomic(path, |w| write_unchecked(w, out, encoding))
}

/// Write PLY data to any writer (same format as [`write_ply`], not atomic).
pub fn write_ply_to<W: Write, F: AsRef<[u32]>>(
    mut w: W,
    out: &PlyOut<'_, F>,
    encoding: PlyEncoding,
) -> Result<(), IoError> {
    out.validate()?;
    write_unchecked(&mut w, out, encoding).map_err(|error| IoError::Os {
        path: "<writer>".into(),
        error,
    })
}

fn write_unchecked<W: Write + ?Sized, F: AsRef<[u32]>>(
    w: &mut W,
    out: &PlyOut<'_, F>,
    enc: PlyEncoding,
) -> std::io::Result<()> {
    let format = match enc {
        PlyEncoding::BinaryLittleEndian => "binary_little_endian",
        PlyEncoding::Ascii => "ascii",
    };
    writeln!(w, "ply\nformat {format} 1.0\ncomment written by topchart")?;
    writeln!(w, "element vertex {}", out.positions.len())?;
    writeln!(w, "property double x\nproperty double y\nproperty double z")?;
    for p in &out.vertex_properties {
        writeln!(w, "property {} {}", p.values.type_name(), p.name)?;
    }
    writeln!(w, "element face {}", out.faces.len())?;
    writeln!(w, "property list uchar int vertex_indices")?;
    for p in &out.face_properties {
        writeln!(w, "property {} {}", p.values.type_name(), p.name)?;
    }
    writeln!(w, "end_header")?;
    let ascii = enc == PlyEncoding::Ascii;
    for (i, p) in out.positions.iter().enumerate() {
        if ascii {
            write!(w, "{} {} {}", p[0], p[1], p[2])?;
        } else {
            for c in p {
                w.write_all(&c.to_le_bytes())?;
            }
        }
        for prop in &out.vertex_properties {
            prop.values.write(w, i, enc)?;
        }
        if ascii {
            w.write_all(b"\n")?;
        }
    }
    for (i, f) in out.faces.iter().enumerate() {
        let f = f.as_ref();
        // Validated: 3..=255 vertices, indices < positions.len() <= 2^31.
        let n = u8::try_from(f.len()).unwrap_or(u8::MAX);
        if ascii {
            write!(w, "{n}")?;
            for &v in f {
                write!(w, " {v}")?;
            }
        } else {
            w.write_all(&[n])?;
            for &v in f {
                w.write_all(&i32::try_from(v).unwrap_or(i32::MAX).to_le_bytes())?;
            }
        }
        for prop in &out.face_properties {
            prop.values.write(w, i, enc)?;
        }
        if ascii {
            w.write_all(b"\n")?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{read_ply, read_ply_vertex_property};

    #[test]
    fn round_trip_in_memory() {
        let pos = [
            [0.1, 0.2, 0.3],
            [1.0 / 3.0, -0.0, 1e300],
            [0.0, 1.0, f64::MIN_POSITIVE],
        ];
        let faces = [[0u32, 1, 2]];
        let f = [1.5, -2.25, 1.0 / 7.0];
        for enc in [PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii] {
            let out = PlyOut::new(&pos, &faces)
                .vertex_property("f", PlyValues::F64(&f))
                .face_property("chart", PlyValues::I32(&[7]))
                .face_property("red", PlyValues::U8(&[255]));
            let mut buf = Vec::new();
            write_ply_to(&mut buf, &out, enc).unwrap();
            let s = read_ply(&buf).unwrap();
            assert_eq!(s.positions, pos);
            assert_eq!(s.triangles, faces);
            assert_eq!(read_ply_vertex_property(&buf, "f").unwrap(), f);
        }
    }

    #[test]
    fn validation() {
        let pos = [[0.0; 3]; 3];
        let faces = [[0u32, 1, 2]];
        let bad_len = PlyOut::new(&pos, &faces).vertex_property("f", PlyValues::F64(&[1.0]));
        let e = write_ply_to(Vec::new(), &bad_len, PlyEncoding::Ascii).unwrap_err();
        assert_eq!(
            e.to_string(),
            "vertex property \"f\" has 1 values but there are 3 vertices"
        );
        let dup = PlyOut::new(&pos, &faces).vertex_property("x", PlyValues::U8(&[1, 2, 3]));
        assert!(write_ply_to(Vec::new(), &dup, PlyEncoding::Ascii).is_err());
        let sp = PlyOut::new(&pos, &faces).face_property("a b", PlyValues::U8(&[1]));
        assert!(write_ply_to(Vec::new(), &sp, PlyEncoding::Ascii).is_err());
        let big = [vec![0u32; 256]];
        assert!(write_ply_to(Vec::new(), &PlyOut::new(&pos, &big), PlyEncoding::Ascii).is_err());
    }
}
