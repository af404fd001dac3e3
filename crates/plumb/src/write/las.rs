//! LAS/LAZ writer (fixtures and exports): LAS 1.2, point format 0 (2 with colour), millimetre scale.

use std::io::BufWriter;
use std::path::Path;

use super::atomic_write_file;
use crate::error::{Error, Result};
use crate::geom::Point3;

/// Writes points as LAS (or LAZ when `compress`), scale 0.001 m, offset the 1000 m floor of the minimum.
pub fn write_las(
    path: &Path,
    positions: &[Point3<f64>],
    colors: Option<&[[u8; 3]]>,
    compress: bool,
) -> Result<()> {
    if let Some(c) = colors {
        if c.len() != positions.len() {
            return Err(Error::Usage(format!(
                "{}: {} colours for {} points",
                path.display(),
                c.len(),
                positions.len()
            )));
        }
    }
    if let Some(p) = positions.iter().find(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(Error::Usage(format!(
            "{}: point {p} is not finite",
            path.display()
        )));
    }
    let header = header(positions, colors.is_some(), compress).map_err(|e| las_err(path, e))?;
    atomic_write_file(path, |file| {
        let mut writer =
            las::Writer::new(BufWriter::new(file), header).map_err(|e| las_err(path, e))?;
        for (i, p) in positions.iter().enumerate() {
            let color = colors
                .and_then(|c| c.get(i))
                .map(|&[r, g, b]| las::Color::new(r as u16 * 257, g as u16 * 257, b as u16 * 257));
            let point = las::Point {
                x: p.x,
                y: p.y,
                z: p.z,
                color,
                ..las::Point::default()
            };
            writer.write_point(point).map_err(|e| las_err(path, e))?;
        }
        writer.close().map_err(|e| las_err(path, e))?;
        let mut inner = writer.into_inner().map_err(|e| las_err(path, e))?;
        std::io::Write::flush(&mut inner).map_err(|e| Error::io(path, e))
    })
}

fn las_err(path: &Path, e: las::Error) -> Error {
    Error::Usage(format!("{}: cannot write LAS: {e}", path.display()))
}

fn header(positions: &[Point3<f64>], color: bool, compress: bool) -> las::Result<las::Header> {
    let mut b = las::Builder::from((1, 2));
    b.point_format = las::point::Format::new(if color { 2 } else { 0 })?;
    b.point_format.is_compressed = compress;
    b.generating_software = "plumb".into();
    let offset = |k: usize| {
        let m = positions.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
        // Offsets on a 1000 m grid keep 5e5 m coordinates well inside i32 at millimetre scale.
        if m.is_finite() {
            (m / 1000.0).floor() * 1000.0
        } else {
            0.0
        }
    };
    let t = |k| las::Transform {
        scale: 0.001,
        offset: offset(k),
    };
    b.transforms = las::Vector {
        x: t(0),
        y: t(1),
        z: t(2),
    };
    b.into_header()
}
