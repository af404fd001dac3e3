//! LAS/LAZ reader (1.0–1.4, all point formats the `las` crate knows), streamed in chunks.

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::{file_len, finite_point, PointSource};
use crate::cloud::PointChunk;
use crate::error::{Error, Result};

/// A chunked point stream over a LAS or LAZ file (not `Send`: open it in the reading thread).
pub struct LasPoints {
    path: PathBuf,
    reader: las::Reader,
    buf: las::PointData,
    total: u64,
    delivered: u64,
}

impl std::fmt::Debug for LasPoints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LasPoints")
            .field("path", &self.path)
            .field("total", &self.total)
            .field("delivered", &self.delivered)
            .finish()
    }
}

/// Opens a LAS/LAZ file; uncompressed files too short for their header's point count fail here.
pub fn open_las_points(path: &Path) -> Result<LasPoints> {
    check_uncompressed_length(path)?;
    let reader = open_reader(path)?;
    let total = reader.header().number_of_points();
    let buf = las::PointDataBuilder::new()
        .for_header(reader.header())
        .build();
    Ok(LasPoints {
        path: path.to_path_buf(),
        reader,
        buf,
        total,
        delivered: 0,
    })
}

/// A reader that decodes LAZ chunks in parallel on the rayon pool (the LAS bytes themselves are
/// read on the calling thread); a LAZ file the parallel decoder refuses (e.g. no chunk table)
/// is read sequentially.
fn open_reader(path: &Path) -> Result<las::Reader> {
    let open = |par: las::LazParallelism| {
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let opts = las::ReaderOptions::default().with_laz_parallelism(par);
        las::Reader::with_options(BufReader::with_capacity(1 << 20, file), opts)
            .map_err(|e| las_error(path, e))
    };
    open(las::LazParallelism::Yes).or_else(|_| open(las::LazParallelism::No))
}

/// Header bounds of a LAS/LAZ file, `[min, max]` in world coordinates.
pub fn las_header_bounds(path: &Path) -> Result<[[f64; 3]; 2]> {
    let reader = las::Reader::from_path(path).map_err(|e| las_error(path, e))?;
    let b = reader.header().bounds();
    Ok([[b.min.x, b.min.y, b.min.z], [b.max.x, b.max.y, b.max.z]])
}

fn las_error(path: &Path, e: las::Error) -> Error {
    Error::input(path, None, e.to_string())
}

fn truncated(path: &Path, total: u64, got: u64) -> Error {
    Error::input(
        path,
        None,
        format!("truncated: header says {total} points, file ended after {got}"),
    )
}

/// For uncompressed LAS, compares the point count with the bytes after the point-data offset.
fn check_uncompressed_length(path: &Path) -> Result<()> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let raw = las::raw::Header::read_from(BufReader::new(file)).map_err(|e| las_error(path, e))?;
    let total = raw
        .large_file
        .map(|l| l.number_of_point_records)
        .filter(|&n| n > 0)
        .unwrap_or(raw.number_of_point_records as u64);
    let len = file_len(path)?;
    // Bits 6 and 7 of the format byte mark LAZ compression.
    if raw.point_data_record_format & 0xC0 != 0 {
        return check_laz_chunk_table(path, raw.offset_to_point_data as u64, len, total);
    }
    if raw.point_data_record_length == 0 {
        return Ok(());
    }
    let room =
        len.saturating_sub(raw.offset_to_point_data as u64) / raw.point_data_record_length as u64;
    if room < total {
        return Err(truncated(path, total, room));
    }
    Ok(())
}

/// LAZ data starts with the offset of its chunk table, written last: a cut file points past its end.
fn check_laz_chunk_table(path: &Path, data_start: u64, len: u64, total: u64) -> Result<()> {
    let mut file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut b = [0u8; 8];
    let read = file
        .seek(SeekFrom::Start(data_start))
        .and_then(|_| file.read_exact(&mut b));
    if read.is_err() {
        return Err(truncated(path, total, 0));
    }
    let table = i64::from_le_bytes(b);
    // -1 means the writer could not seek back; the table is then found from the end of the file.
    if table != -1 && (table < 0 || table as u64 >= len) {
        return Err(Error::input(
            path,
            None,
            format!("truncated: header says {total} points, but the LAZ chunk table is at byte {table} of a {len}-byte file"),
        ));
    }
    Ok(())
}

impl PointSource for LasPoints {
    fn total_hint(&self) -> Option<u64> {
        Some(self.total)
    }

    fn read_chunk(&mut self, max: usize, out: &mut PointChunk) -> Result<usize> {
        let want = (self.total - self.delivered).min(max as u64);
        if want == 0 {
            return Ok(0);
        }
        let got = match self.reader.fill_points(want, &mut self.buf) {
            Ok(n) => n,
            Err(las::Error::Io(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                return Err(truncated(&self.path, self.total, self.delivered))
            }
            Err(e) => {
                let what = format!(
                    "corrupt or truncated point data (header says {} points): {e}",
                    self.total
                );
                return Err(Error::input(
                    &self.path,
                    Some(format!("point {}", self.delivered)),
                    what,
                ));
            }
        };
        if got < want {
            return Err(truncated(&self.path, self.total, self.delivered + got));
        }
        self.append(out)?;
        self.delivered += got;
        Ok(got as usize)
    }
}

impl LasPoints {
    fn append(&self, out: &mut PointChunk) -> Result<()> {
        let start = out.positions.len();
        out.positions.reserve(self.buf.len());
        for (k, ((x, y), z)) in self.buf.x().zip(self.buf.y()).zip(self.buf.z()).enumerate() {
            let at = || format!("point {}", self.delivered + k as u64);
            out.positions.push(finite_point(&self.path, x, y, z, at)?);
        }
        if let Some(rgb) = self.buf.rgb() {
            // Other sources in the same chunk may have had no colour; colours only count when aligned.
            if out.colors.len() == start {
                out.colors
                    .extend(rgb.map(|(r, g, b)| [(r >> 8) as u8, (g >> 8) as u8, (b >> 8) as u8]));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point3;

    fn sample(n: usize) -> Vec<Point3<f64>> {
        (0..n)
            .map(|i| {
                Point3::new(
                    500_000.0 + i as f64 * 0.013,
                    4_000_000.5 - i as f64 * 0.007,
                    12.0 + (i % 7) as f64 * 0.001,
                )
            })
            .collect()
    }

    #[test]
    fn las_and_laz_round_trip_to_the_millimetre() {
        let dir = tempfile::tempdir().unwrap();
        let pts = sample(1234);
        let colors: Vec<[u8; 3]> = (0..pts.len())
            .map(|i| [i as u8, (i * 3) as u8, 200])
            .collect();
        for (name, compress) in [("a.las", false), ("a.laz", true)] {
            let p = dir.path().join(name);
            crate::write::write_las(&p, &pts, Some(&colors), compress).unwrap();
            let mut src = open_las_points(&p).unwrap();
            assert_eq!(src.total_hint(), Some(1234));
            let mut out = PointChunk::default();
            while src.read_chunk(100, &mut out).unwrap() > 0 {}
            assert_eq!(out.len(), 1234);
            for (a, b) in out.positions.iter().zip(&pts) {
                assert!((a - b).abs().max() <= 0.0005 + 1e-9, "{a} vs {b}");
            }
            assert_eq!(out.colors, colors);
        }
    }

    #[test]
    fn truncated_las_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.las");
        crate::write::write_las(&p, &sample(1000), None, false).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let e = open_las_points(&p).unwrap_err().to_string();
        assert!(
            e.contains("t.las")
                && e.contains("truncated: header says 1000 points, file ended after"),
            "{e}"
        );
    }
}
