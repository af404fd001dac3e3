//! PLY reader (ascii, binary little and big endian): vertex clouds streamed in chunks, meshes whole.
//!
//! Hand-written because ply-rs-bw returns whole elements; here a vertex-only file is read N
//! vertices at a time, and header counts are checked against the file size before anything is
//! allocated.

use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

use super::{
    clean_face, finite_point, line_too_long, read_line_bounded, Input, MeshRead, PointSource, Scan,
};
use crate::cloud::PointChunk;
use crate::error::{Error, Result};
use crate::geom::{Point3, Vector3};
use crate::mesh::{Face, Mesh};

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

/// Reads a header from the start of `reader`; leaves it at the first data byte.
fn read_header(path: &Path, reader: &mut dyn BufRead, file_len: Option<u64>) -> Result<Header> {
    let mut buf = Vec::new();
    let mut len = 0u64;
    let mut line_no = 0u64;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        buf.clear();
        let n = reader
            .take(MAX_HEADER - len.min(MAX_HEADER))
            .read_until(b'\n', &mut buf)
            .map_err(|e| Error::io(path, e))?;
        len += n as u64;
        line_no += 1;
        let at = || Some(format!("line {line_no}"));
        if n == 0 || !buf.ends_with(b"\n") && len >= MAX_HEADER {
            let why = if len >= MAX_HEADER {
                "no end_header in the first 1 MiB"
            } else {
                "file ended before end_header"
            };
            return Err(Error::input(path, at(), why));
        }
        let text = String::from_utf8_lossy(&buf);
        let words: Vec<&str> = text.split_whitespace().collect();
        if line_no == 1 {
            if words != ["ply"] {
                return Err(Error::format(
                    path,
                    "not a PLY file (first line is not \"ply\")",
                ));
            }
            continue;
        }
        match words.as_slice() {
            ["format", f, _version] => {
                encoding = Some(match *f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::BinaryLe,
                    "binary_big_endian" => Encoding::BinaryBe,
                    other => {
                        return Err(Error::input(
                            path,
                            at(),
                            format!("unknown PLY format {other:?}"),
                        ))
                    }
                })
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, count] => {
                let count = count.parse().map_err(|_| {
                    Error::input(
                        path,
                        at(),
                        format!("element count {count:?} is not a number"),
                    )
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", rest @ ..] => {
                let prop = parse_property(rest).ok_or_else(|| {
                    Error::input(path, at(), format!("bad property line {:?}", text.trim()))
                })?;
                elements
                    .last_mut()
                    .ok_or_else(|| Error::input(path, at(), "property before any element"))?
                    .props
                    .push(prop);
            }
            ["end_header"] => break,
            _ => {
                return Err(Error::input(
                    path,
                    at(),
                    format!("unexpected header line {:?}", text.trim()),
                ))
            }
        }
    }
    let encoding = encoding.ok_or_else(|| Error::input(path, None, "header has no format line"))?;
    let header = Header {
        encoding,
        elements,
        len,
        lines: line_no,
    };
    if let Some(file_len) = file_len {
        check_counts_fit(path, &header, file_len)?;
    }
    Ok(header)
}

fn parse_property(words: &[&str]) -> Option<Property> {
    match words {
        ["list", count, item, name] => Some(Property {
            name: name.to_string(),
            ty: Scalar::parse(item)?,
            list_count: Some(Scalar::parse(count)?),
        }),
        [ty, name] => Some(Property {
            name: name.to_string(),
            ty: Scalar::parse(ty)?,
            list_count: None,
        }),
        _ => None,
    }
}

/// Rejects headers whose counts the file cannot hold, before anything is allocated from them.
fn check_counts_fit(path: &Path, header: &Header, file_len: u64) -> Result<()> {
    let mut room = file_len.saturating_sub(header.len);
    if header.encoding == Encoding::Ascii {
        // The last ascii value in a file may lack its trailing newline.
        room += 1;
    }
    for el in &header.elements {
        let per = el.min_record_bytes(header.encoding);
        if per == 0 {
            continue;
        }
        let at_most = room / per;
        if el.count > at_most {
            return Err(Error::input(
                path,
                None,
                format!(
                    "header says {} {} but the file has room for at most {at_most}",
                    el.count,
                    el.plural()
                ),
            ));
        }
        room -= el.count * per;
    }
    Ok(())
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
    reader: super::Stream,
    encoding: Encoding,
    offset: u64,
    line: u64,
    line_buf: Vec<u8>,
    cursor: usize,
    /// Values taken from the current ascii line.
    taken: usize,
}

impl Stream {
    fn value(&mut self, ty: Scalar) -> std::result::Result<f64, ValueErr> {
        if self.encoding == Encoding::Ascii {
            return self.ascii_value();
        }
        let mut b = [0u8; 8];
        let n = ty.size();
        self.reader
            .read_exact(&mut b[..n])
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::UnexpectedEof => ValueErr::Eof,
                _ => ValueErr::Bad(e.to_string()),
            })?;
        self.offset += n as u64;
        Ok(ty.decode(&b, self.encoding == Encoding::BinaryBe))
    }

    /// The next value of the current ascii line.
    fn ascii_value(&mut self) -> std::result::Result<f64, ValueErr> {
        let bytes = &self.line_buf;
        let mut i = self.cursor;
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if i >= bytes.len() {
            return Err(ValueErr::Short);
        }
        let start = i;
        while i < bytes.len() && !bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        self.cursor = i;
        self.taken += 1;
        let tok = String::from_utf8_lossy(&bytes[start..i]);
        tok.parse()
            .map_err(|_| ValueErr::Bad(format!("{tok:?} is not a number")))
    }

    /// Starts a record: in ascii, reads its line (blank lines hold no values and are passed over).
    fn begin_record(&mut self) -> std::result::Result<(), ValueErr> {
        if self.encoding != Encoding::Ascii {
            return Ok(());
        }
        loop {
            let n = read_line_bounded(self.reader.as_mut(), &mut self.line_buf, MAX_LINE)
                .map_err(|e| ValueErr::Bad(e.to_string()))?;
            let Some(n) = n else {
                self.line += 1;
                return Err(ValueErr::TooLong);
            };
            if n == 0 {
                return Err(ValueErr::Eof);
            }
            self.offset += n as u64;
            self.line += 1;
            self.cursor = 0;
            self.taken = 0;
            if !self.line_buf.iter().all(u8::is_ascii_whitespace) {
                return Ok(());
            }
        }
    }

    /// Ends a record: in ascii, its line must hold no further value.
    fn end_record(&mut self) -> std::result::Result<(), ValueErr> {
        if self.encoding != Encoding::Ascii {
            return Ok(());
        }
        let rest = self.line_buf.get(self.cursor..).unwrap_or_default();
        if rest.iter().all(u8::is_ascii_whitespace) {
            Ok(())
        } else {
            Err(ValueErr::Extra { used: self.taken })
        }
    }

    /// Values on the current ascii line.
    fn line_values(&self) -> usize {
        self.line_buf
            .split(u8::is_ascii_whitespace)
            .filter(|t| !t.is_empty())
            .count()
    }

    /// Where the stream is, for error messages.
    fn position(&self) -> String {
        match self.encoding {
            Encoding::Ascii => format!("line {}", self.line),
            _ => format!("byte {}", self.offset),
        }
    }

    /// Reads a list length as a non-negative integer.
    fn list_len(&mut self, ty: Scalar) -> std::result::Result<usize, ValueErr> {
        let n = self.value(ty)?;
        if n >= 0.0 && n.fract() == 0.0 && n <= u32::MAX as f64 {
            Ok(n as usize)
        } else {
            Err(ValueErr::Bad(format!("list length {n} is not a count")))
        }
    }

    /// Reads one property and drops it.
    fn skip(&mut self, p: &Property) -> std::result::Result<(), ValueErr> {
        let n = match p.list_count {
            Some(ct) => self.list_len(ct)?,
            None => 1,
        };
        for _ in 0..n {
            self.value(p.ty)?;
        }
        Ok(())
    }

    /// Reads one whole record with `f` between its start and its end.
    fn record<T>(
        &mut self,
        f: impl FnOnce(&mut Self) -> std::result::Result<T, ValueErr>,
    ) -> std::result::Result<T, ValueErr> {
        self.begin_record()?;
        let v = f(self)?;
        self.end_record()?;
        Ok(v)
    }
}

/// Opens a PLY file and reads its header.
fn open(path: &Path) -> Result<(Header, Stream)> {
    let input = Input::open(path)?;
    let len = input.len;
    open_stream(path, input.stream(), len)
}

/// Reads the header from `reader`; `len` is the file's length when it has one.
fn open_stream(
    path: &Path,
    mut reader: super::Stream,
    len: Option<u64>,
) -> Result<(Header, Stream)> {
    let header = read_header(path, reader.as_mut(), len)?;
    let stream = Stream {
        reader,
        encoding: header.encoding,
        offset: header.len,
        line: header.lines,
        line_buf: Vec::new(),
        cursor: 0,
        taken: 0,
    };
    Ok((header, stream))
}

/// An error while reading record `index` of element `el`.
///
/// Ascii errors are at their line (`line N`, the record named in the message); binary ones at
/// the record and byte.
fn record_error(path: &Path, s: &Stream, el: &Element, index: u64, e: ValueErr) -> Error {
    if let ValueErr::TooLong = e {
        return line_too_long(path, s.line, MAX_LINE);
    }
    let (at, record) = match s.encoding {
        Encoding::Ascii => (s.position(), format!("{} {index}: ", el.name)),
        _ => (
            format!("{} {index}, {}", el.name, s.position()),
            String::new(),
        ),
    };
    let props = el.props.len();
    let what = match e {
        ValueErr::Eof => format!(
            "truncated: file ended in {} {index} of {}",
            el.name, el.count
        ),
        ValueErr::Bad(what) => format!("{record}{what}"),
        ValueErr::Short => format!(
            "{} {index} has {} values, fewer than its {props} properties need",
            el.name,
            s.line_values()
        ),
        ValueErr::Extra { used } => format!(
            "{} {index} has {} values, but its {props} properties take {used} (one record per line)",
            el.name,
            s.line_values()
        ),
        ValueErr::TooLong => format!("longer than {MAX_LINE} bytes"),
    };
    Error::input(path, Some(at), what)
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

impl FixedLayout {
    fn new(encoding: Encoding, el: &Element, layout: &VertexLayout) -> Option<Self> {
        if encoding != Encoding::BinaryLe || el.props.iter().any(|p| p.list_count.is_some()) {
            return None;
        }
        let mut off = 0;
        let mut pos = [(0, Scalar::F32); 3];
        let mut normal = [(0, Scalar::F32); 3];
        let mut color = [(0, Scalar::U8); 3];
        for (p, role) in el.props.iter().zip(&layout.roles) {
            match *role {
                Role::Coord(k) => pos[k] = (off, p.ty),
                Role::Normal(k) => normal[k] = (off, p.ty),
                Role::Color(k) => color[k] = (off, p.ty),
                Role::Skip => {}
            }
            off += p.ty.size();
        }
        Some(FixedLayout {
            stride: off,
            pos,
            normal: layout.has_normals.then_some(normal),
            color: layout.has_colors.then_some(color),
            buf: Vec::new(),
        })
    }
}

/// A little-endian field of a record (0 if the record is too short, which the layout rules out).
#[inline]
fn le_field(rec: &[u8], (off, ty): (usize, Scalar)) -> f64 {
    let mut b = [0u8; 8];
    if let Some(src) = rec.get(off..off + ty.size()) {
        b[..src.len()].copy_from_slice(src);
    }
    ty.decode(&b, false)
}

impl std::fmt::Debug for PlyPoints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlyPoints")
            .field("path", &self.path)
            .field("vertices", &self.element.count)
            .field("next", &self.next)
            .finish()
    }
}

/// Opens a PLY file for streaming its vertices as points.
pub fn open_ply_points(path: &Path) -> Result<PlyPoints> {
    let (header, stream) = open(path)?;
    points_from(path, header, stream)
}

/// Reads a PLY scan from `reader` (`len`: the file's length, when it has one): a mesh when it
/// has faces, else a point stream over its vertices. The header is read once.
pub fn open_ply_scan(path: &Path, reader: super::Stream, len: Option<u64>) -> Result<Scan> {
    let (header, stream) = open_stream(path, reader, len)?;
    if header
        .elements
        .iter()
        .any(|e| e.name == "face" && e.count > 0)
    {
        Ok(Scan::Mesh(mesh_from(path, header, stream)?))
    } else {
        Ok(Scan::Points(Box::new(points_from(path, header, stream)?)))
    }
}

/// Reads a PLY mesh from `reader`; `len` is the file's length when it has one.
pub fn read_ply_mesh_from(
    path: &Path,
    reader: super::Stream,
    len: Option<u64>,
) -> Result<MeshRead> {
    let (header, stream) = open_stream(path, reader, len)?;
    mesh_from(path, header, stream)
}

fn points_from(path: &Path, header: Header, mut stream: Stream) -> Result<PlyPoints> {
    let vi = header
        .elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| Error::input(path, None, "no vertex element"))?;
    for el in &header.elements[..vi] {
        skip_element(path, &mut stream, el)?;
    }
    let element = header.elements[vi].clone();
    if element.count == 0 {
        return Err(Error::input(path, None, "no vertices"));
    }
    let layout = VertexLayout::new(path, &element)?;
    let fast = FixedLayout::new(header.encoding, &element, &layout);
    Ok(PlyPoints {
        path: path.to_path_buf(),
        stream,
        element,
        layout,
        next: 0,
        fast,
    })
}

impl PointSource for PlyPoints {
    fn total_hint(&self) -> Option<u64> {
        Some(self.element.count)
    }

    fn read_chunk(&mut self, max: usize, out: &mut PointChunk) -> Result<usize> {
        let n = (self.element.count - self.next).min(max as u64);
        if self.fast.is_some() {
            return self.read_block(n as usize, out);
        }
        for _ in 0..n {
            let index = self.next;
            let (el, layout) = (&self.element, &self.layout);
            let v = self
                .stream
                .record(|s| read_vertex(s, el, layout))
                .map_err(|e| record_error(&self.path, &self.stream, &self.element, index, e))?;
            let [x, y, z] = v.pos;
            out.positions.push(finite_point(&self.path, x, y, z, || {
                format!("vertex {index}")
            })?);
            if self.layout.has_normals {
                out.normals.push(Vector3::from(v.normal));
            }
            if self.layout.has_colors {
                out.colors.push(v.color);
            }
            self.next += 1;
        }
        Ok(n as usize)
    }
}

impl PlyPoints {
    /// The fixed-layout path: one read for `n` records, then decoding by offset.
    fn read_block(&mut self, n: usize, out: &mut PointChunk) -> Result<usize> {
        let Some(fast) = self.fast.as_mut() else {
            return Ok(0);
        };
        fast.buf.resize(n * fast.stride, 0);
        if let Err(e) = self.stream.reader.read_exact(&mut fast.buf) {
            let at = Some(format!("vertex {}, {}", self.next, self.stream.position()));
            let what = match e.kind() {
                std::io::ErrorKind::UnexpectedEof => format!(
                    "truncated: file ended within vertices {}..{} of {}",
                    self.next,
                    self.next + n as u64,
                    self.element.count
                ),
                _ => e.to_string(),
            };
            return Err(Error::input(&self.path, at, what));
        }
        self.stream.offset += fast.buf.len() as u64;
        out.positions.reserve(n);
        for (i, rec) in fast.buf.chunks_exact(fast.stride.max(1)).enumerate() {
            let [x, y, z] = fast.pos.map(|f| le_field(rec, f));
            let index = self.next + i as u64;
            out.positions.push(finite_point(&self.path, x, y, z, || {
                format!("vertex {index}")
            })?);
            if let Some(nf) = fast.normal {
                out.normals
                    .push(Vector3::from(nf.map(|f| le_field(rec, f) as f32)));
            }
            if let Some(cf) = fast.color {
                out.colors
                    .push(cf.map(|f| color_byte(f.1, le_field(rec, f))));
            }
        }
        self.next += n as u64;
        Ok(n)
    }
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

/// Reads a PLY mesh: its vertices and the `vertex_indices` (or `vertex_index`) lists of its faces.
pub fn read_ply_mesh(path: &Path) -> Result<MeshRead> {
    let (header, stream) = open(path)?;
    mesh_from(path, header, stream)
}

fn mesh_from(path: &Path, header: Header, mut stream: Stream) -> Result<MeshRead> {
    let nverts = header
        .elements
        .iter()
        .find(|e| e.name == "vertex")
        .map_or(0, |e| e.count);
    if nverts == 0 {
        return Err(Error::input(path, None, "no vertices"));
    }
    if nverts > u32::MAX as u64 {
        return Err(Error::unusable(
            path,
            format!("{nverts} vertices is more than a mesh can index"),
        ));
    }
    let mut out = MeshRead {
        mesh: Mesh {
            groups: vec![String::new()],
            ..Mesh::default()
        },
        warnings: Vec::new(),
        has_groups: false,
    };
    for el in &header.elements {
        match el.name.as_str() {
            "vertex" => read_vertices(path, &mut stream, el, &mut out.mesh.positions)?,
            "face" => read_faces(path, &mut stream, el, nverts, &mut out)?,
            _ => skip_element(path, &mut stream, el)?,
        }
    }
    if out.mesh.faces.is_empty() {
        return Err(Error::unusable(
            path,
            format!("no faces ({nverts} vertices only; it can be read as a point cloud)"),
        ));
    }
    Ok(out)
}

fn read_vertices(
    path: &Path,
    s: &mut Stream,
    el: &Element,
    positions: &mut Vec<Point3<f64>>,
) -> Result<()> {
    let layout = VertexLayout::new(path, el)?;
    positions.reserve(el.count.min(MAX_RESERVE) as usize);
    for i in 0..el.count {
        let v = s
            .record(|s| read_vertex(s, el, &layout))
            .map_err(|e| record_error(path, s, el, i, e))?;
        positions.push(finite_point(path, v.pos[0], v.pos[1], v.pos[2], || {
            format!("vertex {i}")
        })?);
    }
    Ok(())
}

fn read_faces(
    path: &Path,
    s: &mut Stream,
    el: &Element,
    nverts: u64,
    out: &mut MeshRead,
) -> Result<()> {
    let key = el
        .props
        .iter()
        .position(|p| {
            p.list_count.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index")
        })
        .ok_or_else(|| Error::input(path, None, "face element has no vertex_indices list"))?;
    for i in 0..el.count {
        let mut vertices = Vec::new();
        s.record(|s| {
            el.props.iter().enumerate().try_for_each(|(k, p)| {
                if k == key {
                    read_indices(s, p, nverts, &mut vertices)
                } else {
                    s.skip(p)
                }
            })
        })
        .map_err(|e| record_error(path, s, el, i, e))?;
        let distinct = clean_face(&mut vertices);
        if distinct < 3 {
            out.warnings.push(format!(
                "face {i}: face with {distinct} distinct vertices skipped"
            ));
        } else {
            out.mesh.faces.push(Face { vertices, group: 0 });
        }
    }
    Ok(())
}

fn read_indices(
    s: &mut Stream,
    p: &Property,
    nverts: u64,
    into: &mut Vec<u32>,
) -> std::result::Result<(), ValueErr> {
    let n = s.list_len(p.list_count.unwrap_or(Scalar::U8))?;
    for _ in 0..n {
        let v = s.value(p.ty)?;
        if !(v >= 0.0 && v.fract() == 0.0 && v < nverts as f64) {
            return Err(ValueErr::Bad(format!(
                "vertex index {v} out of range ({nverts} vertices)"
            )));
        }
        into.push(v as u32);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A binary little-endian vertex file with a skipped field, f64 coords, f32 normals, u8 colours.
    fn write_le(path: &Path, n: usize) {
        let mut b = format!(
            "ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float intensity\n\
             property double x\nproperty double y\nproperty double z\nproperty float nx\n\
             property float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\n\
             property uchar blue\nend_header\n"
        )
        .into_bytes();
        for i in 0..n {
            let t = i as f64;
            b.extend_from_slice(&(t as f32 * 0.5).to_le_bytes());
            for c in [
                512_000.0 + t * 0.01,
                5_400_000.0 - t * 0.02,
                100.0 + t * 0.003,
            ] {
                b.extend_from_slice(&c.to_le_bytes());
            }
            for c in [0.0f32, 0.6, 0.8] {
                b.extend_from_slice(&c.to_le_bytes());
            }
            b.extend_from_slice(&[i as u8, 7, 255]);
        }
        std::fs::write(path, b).unwrap();
    }

    fn read(path: &Path, fast: bool, max: usize) -> PointChunk {
        let mut src = open_ply_points(path).unwrap();
        assert!(src.fast.is_some());
        if !fast {
            src.fast = None;
        }
        let mut out = PointChunk::default();
        while src.read_chunk(max, &mut out).unwrap() > 0 {}
        out
    }

    #[test]
    fn fixed_layout_path_equals_the_general_path() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("le.ply");
        write_le(&p, 1000);
        let a = read(&p, true, 333);
        let b = read(&p, false, 1000);
        assert_eq!(a.len(), 1000);
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.normals, b.normals);
        assert_eq!(a.colors, b.colors);
        assert_eq!(a.positions[10], Point3::new(512_000.1, 5_399_999.8, 100.03));
        assert_eq!(a.colors[300], [44, 7, 255]);
        assert_eq!(a.normals[0], Vector3::new(0.0, 0.6, 0.8));
    }

    #[test]
    fn fixed_layout_path_reports_a_truncated_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cut.ply");
        // Larger than the 64 KiB read buffer, so the cut is not already buffered.
        write_le(&p, 5000);
        let mut src = open_ply_points(&p).unwrap();
        // Cut the file after opening: the header check has passed, the block read must fail.
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 50]).unwrap();
        let mut out = PointChunk::default();
        let e = src.read_chunk(10_000, &mut out).unwrap_err().to_string();
        assert!(e.contains("cut.ply") && e.contains("truncated"), "{e}");
    }
}
