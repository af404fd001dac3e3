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
        let mut inner = write_points(BufWriter::new(file), header, positions, colors)
            .map_err(|e| las_err(path, e))?;
        std::io::Write::flush(&mut inner).map_err(|e| Error::io(path, e))
    })
}

/// Writes every point through a LAS writer on `sink` and closes it, returning the sink.
fn write_points<W: 'static + std::io::Seek + std::io::Write + Send + Sync>(
    sink: W,
    header: las::Header,
    positions: &[Point3<f64>],
    colors: Option<&[[u8; 3]]>,
) -> las::Result<W> {
    let mut writer = las::Writer::new(sink, header)?;
    let written = positions
        .iter()
        .enumerate()
        .try_for_each(|(i, p)| {
            let color = colors
                .and_then(|c| c.get(i))
                .map(|&[r, g, b]| las::Color::new(r as u16 * 257, g as u16 * 257, b as u16 * 257));
            writer.write_point(las::Point {
                x: p.x,
                y: p.y,
                z: p.z,
                color,
                ..las::Point::default()
            })
        })
        .and_then(|()| writer.close());
    match written {
        Ok(()) => writer.into_inner(),
        Err(e) => {
            // las-rs closes an unclosed writer again when it is dropped, and panics when that
            // fails too (a full disk): the sink is given up instead, so a failed write stays
            // an error. The caller removes the partial file.
            std::mem::forget(writer);
            Err(e)
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{Cursor, Seek, SeekFrom, Write};

    /// A sink that takes `room` bytes, then fails like a full disk.
    struct Full {
        buf: Cursor<Vec<u8>>,
        room: usize,
    }

    impl Write for Full {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            if self.buf.get_ref().len() + b.len() > self.room {
                return Err(std::io::Error::new(std::io::ErrorKind::StorageFull, "full"));
            }
            self.buf.write(b)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Seek for Full {
        fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
            self.buf.seek(to)
        }
    }

    #[test]
    fn a_full_disk_is_an_error_not_a_panic() {
        let pts: Vec<Point3<f64>> = (0..5000).map(|i| Point3::new(i as f64, 1.0, 2.0)).collect();
        for compress in [false, true] {
            let header = header(&pts, false, compress).unwrap();
            // Past the header: in the points (LAS), in the compressed chunk at close (LAZ).
            let sink = Full {
                buf: Cursor::new(Vec::new()),
                room: if compress { 500 } else { 4096 },
            };
            let r = write_points(sink, header, &pts, None);
            assert!(
                r.is_err(),
                "compress {compress}: {:?}",
                r.map(|s| s.buf.get_ref().len())
            );
        }
        let header = header(&pts, false, false).unwrap();
        let sink = Full {
            buf: Cursor::new(Vec::new()),
            room: usize::MAX,
        };
        assert!(write_points(sink, header, &pts, None).is_ok());
    }
}
