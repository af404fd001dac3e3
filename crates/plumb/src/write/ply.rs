//! Binary little-endian PLY writers: meshes (optional face colours) and point clouds with
//! normals, colours and float scalar fields (CloudCompare shows `scalar_*` as scalar fields).

use std::io::Write;
use std::path::Path;

use super::atomic_write;
use crate::error::{Error, Result};
use crate::geom::{Point3, Vector3};
use crate::mesh::Mesh;

/// Optional per-point properties for [`write_ply_points`]; each slice has one entry per point.
#[derive(Debug, Clone, Default)]
pub struct PlyPointProps<'a> {
    /// RGB colours.
    pub colors: Option<&'a [[u8; 3]]>,
    /// Normals.
    pub normals: Option<&'a [Vector3<f32>]>,
    /// Named float scalar fields, e.g. `("scalar_distance", &d)`.
    pub scalars: Vec<(&'a str, &'a [f32])>,
}

fn check_len(path: &Path, what: &str, got: usize, want: usize) -> Result<()> {
    if got == want {
        Ok(())
    } else {
        Err(Error::Usage(format!(
            "{}: {what} has {got} entries for {want} items",
            path.display()
        )))
    }
}

/// A property name PLY can carry (one word, no control characters).
fn prop_name(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "scalar".into()
    } else {
        s
    }
}

/// Writes a mesh as binary PLY: double x y z, face index lists, optional face colours.
pub fn write_ply_mesh(path: &Path, mesh: &Mesh, face_colors: Option<&[[u8; 3]]>) -> Result<()> {
    if let Some(c) = face_colors {
        check_len(path, "face colours", c.len(), mesh.faces.len())?;
    }
    let n = mesh.positions.len();
    if let Some(f) = mesh
        .faces
        .iter()
        .find(|f| f.vertices.iter().any(|&v| v as usize >= n))
    {
        return Err(Error::Usage(format!(
            "{}: face refers to a vertex beyond {n}: {:?}",
            path.display(),
            f.vertices
        )));
    }
    // A uchar count is what most tools expect; wider faces need a wider count.
    let wide = mesh.faces.iter().any(|f| f.vertices.len() > 255);
    atomic_write(path, |w| {
        write_vertex_header(w, n)?;
        writeln!(w, "element face {}", mesh.faces.len())?;
        writeln!(
            w,
            "property list {} int vertex_indices",
            if wide { "uint" } else { "uchar" }
        )?;
        if face_colors.is_some() {
            write!(
                w,
                "property uchar red\nproperty uchar green\nproperty uchar blue\n"
            )?;
        }
        writeln!(w, "end_header")?;
        for p in &mesh.positions {
            for c in [p.x, p.y, p.z] {
                w.write_all(&c.to_le_bytes())?;
            }
        }
        for (i, f) in mesh.faces.iter().enumerate() {
            if wide {
                w.write_all(&(f.vertices.len() as u32).to_le_bytes())?;
            } else {
                w.write_all(&[f.vertices.len() as u8])?;
            }
            for &v in &f.vertices {
                w.write_all(&(v as i32).to_le_bytes())?;
            }
            if let Some(c) = face_colors.and_then(|c| c.get(i)) {
                w.write_all(c)?;
            }
        }
        Ok(())
    })
}

/// Writes points as binary PLY: double x y z, then normals, colours and scalar fields if given.
pub fn write_ply_points(
    path: &Path,
    positions: &[Point3<f64>],
    props: &PlyPointProps<'_>,
) -> Result<()> {
    let n = positions.len();
    if let Some(c) = props.colors {
        check_len(path, "colours", c.len(), n)?;
    }
    if let Some(v) = props.normals {
        check_len(path, "normals", v.len(), n)?;
    }
    for (name, s) in &props.scalars {
        check_len(path, name, s.len(), n)?;
    }
    atomic_write(path, |w| {
        write_vertex_header(w, n)?;
        if props.normals.is_some() {
            write!(
                w,
                "property float nx\nproperty float ny\nproperty float nz\n"
            )?;
        }
        if props.colors.is_some() {
            write!(
                w,
                "property uchar red\nproperty uchar green\nproperty uchar blue\n"
            )?;
        }
        for (name, _) in &props.scalars {
            writeln!(w, "property float {}", prop_name(name))?;
        }
        writeln!(w, "end_header")?;
        for (i, p) in positions.iter().enumerate() {
            for c in [p.x, p.y, p.z] {
                w.write_all(&c.to_le_bytes())?;
            }
            if let Some(v) = props.normals.and_then(|v| v.get(i)) {
                for c in [v.x, v.y, v.z] {
                    w.write_all(&c.to_le_bytes())?;
                }
            }
            if let Some(c) = props.colors.and_then(|c| c.get(i)) {
                w.write_all(c)?;
            }
            for (_, s) in &props.scalars {
                w.write_all(&s.get(i).copied().unwrap_or(f32::NAN).to_le_bytes())?;
            }
        }
        Ok(())
    })
}

/// The PLY magic, format and the double x y z vertex element shared by both writers.
fn write_vertex_header(w: &mut impl std::io::Write, n: usize) -> std::io::Result<()> {
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment written by plumb\nelement vertex {n}\n"
    )?;
    write!(
        w,
        "property double x\nproperty double y\nproperty double z\n"
    )
}
