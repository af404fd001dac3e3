//! Meshes, read whole: vertices and the faces' index lists.

use super::{
    open, open_stream, read_vertex, record_error, skip_element, Element, Header, Property, Scalar,
    Stream, ValueErr, VertexLayout, MAX_RESERVE,
};
use crate::error::{Error, Result};
use crate::geom::Point3;
use crate::mesh::{Face, Mesh};
use crate::read::{clean_face, finite_point, MeshRead};
use std::path::Path;

/// Reads a PLY mesh from `reader`; `len` is the file's length when it has one.
pub fn read_ply_mesh_from(
    path: &Path,
    reader: crate::read::Stream,
    len: Option<u64>,
) -> Result<MeshRead> {
    let (header, stream) = open_stream(path, reader, len)?;
    mesh_from(path, header, stream)
}

/// Reads a PLY mesh: its vertices and the `vertex_indices` (or `vertex_index`) lists of its faces.
pub fn read_ply_mesh(path: &Path) -> Result<MeshRead> {
    let (header, stream) = open(path)?;
    mesh_from(path, header, stream)
}

pub(super) fn mesh_from(path: &Path, header: Header, mut stream: Stream) -> Result<MeshRead> {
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
