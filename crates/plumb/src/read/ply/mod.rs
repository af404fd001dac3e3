//! PLY reader (ascii, binary little and big endian): vertex clouds streamed in chunks, meshes whole.
//!
//! Hand-written because ply-rs-bw returns whole elements; here a vertex-only file is read N
//! vertices at a time, and header counts are checked against the file size before anything is
//! allocated.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

mod header;
mod mesh;
mod points;
mod stream;

use header::read_header;
pub use mesh::{read_ply_mesh, read_ply_mesh_from};
pub use points::{open_ply_points, open_ply_scan};
use stream::{open, open_stream, record_error};

/// Longest header accepted; real headers are a few hundred bytes.
const MAX_HEADER: u64 = 1 << 20;

/// Longest ascii data line accepted: one record per line, and a face's index list can run to
/// thousands of corners, so the bound is generous; it stops a line-less file from being read
/// into one buffer.
pub const MAX_LINE: usize = 1 << 20;

/// Records reserved ahead from a header count at most: the count is a claim (checked against
/// the length only when the file has one), so memory grows with the records actually read.
const MAX_RESERVE: u64 = 1 << 20;

/// A PLY scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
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
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn decode(self, b: &[u8; 8], big: bool) -> f64 {
        macro_rules! num {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                (if big {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }) as f64
            }};
        }
        match self {
            Scalar::I8 => num!(i8, 1),
            Scalar::U8 => num!(u8, 1),
            Scalar::I16 => num!(i16, 2),
            Scalar::U16 => num!(u16, 2),
            Scalar::I32 => num!(i32, 4),
            Scalar::U32 => num!(u32, 4),
            Scalar::F32 => num!(f32, 4),
            Scalar::F64 => num!(f64, 8),
        }
    }
}

/// A property: a scalar, or a list with a count type and an item type.
#[derive(Debug, Clone)]
struct Property {
    name: String,
    ty: Scalar,
    list_count: Option<Scalar>,
}

/// An element declaration.
#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
}

impl Element {
    /// Fewest bytes one record can take, to bound header counts by the file size.
    fn min_record_bytes(&self, encoding: Encoding) -> u64 {
        match encoding {
            // Every ascii value takes a character and a separator.
            Encoding::Ascii => 2 * self.props.len() as u64,
            _ => self
                .props
                .iter()
                .map(|p| p.list_count.unwrap_or(p.ty).size() as u64)
                .sum(),
        }
    }

    fn plural(&self) -> String {
        match self.name.as_str() {
            "vertex" => "vertices".into(),
            "face" => "faces".into(),
            n => format!("{n} elements"),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    BinaryLe,
    BinaryBe,
}

/// A parsed header and where the data starts.
#[derive(Debug, Clone)]
struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    len: u64,
    lines: u64,
}

/// Why a value could not be read.
enum ValueErr {
    Eof,
    Bad(String),
    /// An ascii record line ran out of values before its properties did.
    Short,
    /// An ascii record line has values left after its properties; `used` were read.
    Extra {
        used: usize,
    },
    /// An ascii line ran past [`MAX_LINE`].
    TooLong,
}

/// The data section, read value by value (ascii: one record per line).
struct Stream {
    reader: crate::read::Stream,
    encoding: Encoding,
    offset: u64,
    line: u64,
    line_buf: Vec<u8>,
    cursor: usize,
    /// Values taken from the current ascii line.
    taken: usize,
}

/// True when the file has a non-empty face element (reads the header only).
pub fn ply_has_faces(path: &Path) -> Result<bool> {
    let (header, _) = open(path)?;
    Ok(header
        .elements
        .iter()
        .any(|e| e.name == "face" && e.count > 0))
}

/// What a vertex property is used for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Coord(usize),
    Normal(usize),
    Color(usize),
    Skip,
}

/// How to turn a vertex record into a point.
#[derive(Debug, Clone)]
struct VertexLayout {
    roles: Vec<Role>,
    has_normals: bool,
    has_colors: bool,
}

impl VertexLayout {
    fn new(path: &Path, el: &Element) -> Result<Self> {
        let roles: Vec<Role> = el
            .props
            .iter()
            .map(|p| match (p.list_count, p.name.as_str()) {
                (Some(_), _) => Role::Skip,
                (None, "x") => Role::Coord(0),
                (None, "y") => Role::Coord(1),
                (None, "z") => Role::Coord(2),
                (None, "nx") => Role::Normal(0),
                (None, "ny") => Role::Normal(1),
                (None, "nz") => Role::Normal(2),
                (None, "red" | "diffuse_red") => Role::Color(0),
                (None, "green" | "diffuse_green") => Role::Color(1),
                (None, "blue" | "diffuse_blue") => Role::Color(2),
                _ => Role::Skip,
            })
            .collect();
        let has_all = |f: fn(usize) -> Role| (0..3).all(|k| roles.contains(&f(k)));
        if !has_all(Role::Coord) {
            return Err(Error::input(
                path,
                None,
                "vertex element lacks an x, y or z property",
            ));
        }
        Ok(VertexLayout {
            has_normals: has_all(Role::Normal),
            has_colors: has_all(Role::Color),
            roles,
        })
    }
}

/// A colour channel as a byte, from whatever type the file used.
fn color_byte(ty: Scalar, v: f64) -> u8 {
    let scaled = match ty {
        Scalar::F32 | Scalar::F64 => v * 255.0,
        Scalar::U16 => v / 257.0,
        _ => v,
    };
    scaled.round().clamp(0.0, 255.0) as u8
}

/// One decoded vertex.
struct Vertex {
    pos: [f64; 3],
    normal: [f32; 3],
    color: [u8; 3],
}

fn read_vertex(
    s: &mut Stream,
    el: &Element,
    layout: &VertexLayout,
) -> std::result::Result<Vertex, ValueErr> {
    let mut v = Vertex {
        pos: [0.0; 3],
        normal: [0.0; 3],
        color: [0; 3],
    };
    for (p, role) in el.props.iter().zip(&layout.roles) {
        match *role {
            Role::Skip => s.skip(p)?,
            Role::Coord(k) => v.pos[k] = s.value(p.ty)?,
            Role::Normal(k) => v.normal[k] = s.value(p.ty)? as f32,
            Role::Color(k) => v.color[k] = color_byte(p.ty, s.value(p.ty)?),
        }
    }
    Ok(v)
}

fn skip_element(path: &Path, s: &mut Stream, el: &Element) -> Result<()> {
    // An element without properties has no data: its records take no bytes and no lines.
    if el.props.is_empty() {
        return Ok(());
    }
    for i in 0..el.count {
        s.record(|s| el.props.iter().try_for_each(|p| s.skip(p)))
            .map_err(|e| record_error(path, s, el, i, e))?;
    }
    Ok(())
}

/// A chunked point stream over the vertex element of a PLY file (faces, if any, are not read).
pub struct PlyPoints {
    path: PathBuf,
    stream: Stream,
    element: Element,
    layout: VertexLayout,
    next: u64,
    fast: Option<FixedLayout>,
}

/// Where each used field sits in a fixed-size little-endian vertex record: binary LE vertex
/// data without list properties is read a block of records at a time and decoded by offset.
#[derive(Debug, Clone)]
struct FixedLayout {
    stride: usize,
    pos: [(usize, Scalar); 3],
    normal: Option<[(usize, Scalar); 3]>,
    color: Option<[(usize, Scalar); 3]>,
    buf: Vec<u8>,
}

#[cfg(test)]
mod tests;
