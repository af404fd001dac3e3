//! Vertex clouds streamed in chunks, with a fixed-layout fast path for binary little-endian
//! records.

use super::mesh::mesh_from;
use super::{
    color_byte, open, open_stream, read_vertex, record_error, skip_element, Element, Encoding,
    FixedLayout, Header, PlyPoints, Role, Scalar, Stream, VertexLayout,
};
use crate::cloud::PointChunk;
use crate::error::{Error, Result};
use crate::geom::Vector3;
use crate::read::finite_point;
use crate::read::{PointSource, Scan};
use std::path::Path;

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
pub fn open_ply_scan(path: &Path, reader: crate::read::Stream, len: Option<u64>) -> Result<Scan> {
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
