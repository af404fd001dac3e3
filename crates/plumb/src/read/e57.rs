//! E57 reader (ASTM E2807): every scan in the file, each with its pose applied, structured or
//! unstructured, spherical scans converted to Cartesian; points flagged invalid are dropped.
//!
//! The `e57` crate's point iterator borrows its file reader, so the decoding runs on a thread of
//! its own that owns both and hands finished chunks over a bounded channel (buffers come back
//! through a return channel, so memory stays at a few chunks whatever the file size).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use crossbeam::channel::{bounded, Receiver, Sender};

use super::{Input, PointSource};
use crate::cloud::PointChunk;
use crate::error::{Error, Result};
use crate::geom::Point3;

/// Points per chunk handed from the decoding thread.
const BATCH: usize = 1 << 16;

/// What one scan of an E57 file declares.
#[derive(Debug, Clone, PartialEq)]
pub struct E57ScanInfo {
    /// The scan's name, when it has one.
    pub name: Option<String>,
    /// Records the file declares for the scan (valid or not).
    pub records: u64,
    /// Whether the scan is stored as a grid of rows and columns.
    pub structured: bool,
    /// Whether the scan has a pose (rotation and translation into the file's frame).
    pub has_pose: bool,
}

/// Lists the scans of an E57 file from its XML section, without reading any point.
pub fn e57_scans(path: &Path) -> Result<Vec<E57ScanInfo>> {
    let reader = e57::E57Reader::from_file(path).map_err(|e| e57_error(path, None, e))?;
    Ok(reader
        .pointclouds()
        .iter()
        .map(|pc| E57ScanInfo {
            name: pc.name.clone(),
            records: pc.records,
            structured: pc.has_row_column() || pc.index_bounds.is_some(),
            has_pose: pc.transform.is_some(),
        })
        .collect())
}

/// A chunked point stream over all scans of an E57 file, in file frame coordinates.
pub struct E57Points {
    path: PathBuf,
    total: u64,
    chunks: Receiver<Result<PointChunk>>,
    recycle: Sender<PointChunk>,
    pending: PointChunk,
    pos: usize,
    dropped: Arc<AtomicU64>,
    done: bool,
}

impl std::fmt::Debug for E57Points {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("E57Points")
            .field("path", &self.path)
            .field("total", &self.total)
            .finish()
    }
}

fn e57_error(path: &Path, at: Option<String>, e: e57::Error) -> Error {
    Error::input(path, at, format!("E57: {e}"))
}

/// Opens an E57 file and starts decoding its scans on a background thread.
pub fn open_e57_points(path: &Path) -> Result<E57Points> {
    let input = Input::open(path)?;
    input.expect_magic(b"ASTM-E57", "E57")?;
    open_e57_input(input)
}

/// Fewest bits one record of `pc` takes in the file (0 when every field is constant).
fn record_bits(pc: &e57::PointCloud) -> u64 {
    use e57::RecordDataType as T;
    let int_bits = |min: i64, max: i64| {
        let span = (max as i128 - min as i128).max(0) as u128;
        u64::from(128 - span.leading_zeros())
    };
    pc.prototype
        .iter()
        .map(|r| match r.data_type {
            T::Single { .. } => 32,
            T::Double { .. } => 64,
            T::ScaledInteger { min, max, .. } | T::Integer { min, max } => int_bits(min, max),
        })
        .sum()
}

/// Starts decoding the scans of an opened E57 file (it must be a regular file: E57 is read by
/// seeking); record counts the file is too short to hold are refused first.
pub fn open_e57_input(input: Input) -> Result<E57Points> {
    let path = input.path.clone();
    let len = input.len;
    let file = input.seekable("E57")?;
    let reader = e57::E57Reader::new(std::io::BufReader::new(file))
        .map_err(|e| e57_error(&path, None, e))?;
    let path = path.as_path();
    let clouds = reader.pointclouds();
    let mut total = 0u64;
    for (i, pc) in clouds.iter().enumerate() {
        let bits = record_bits(pc);
        let room = len.unwrap_or(u64::MAX).saturating_mul(8) / bits.max(1);
        // Constant fields take no bits; such a scan still cannot outnumber the file's bits.
        if pc.records > room {
            return Err(Error::input(
                path,
                Some(format!("scan {i}")),
                format!(
                    "claims {} records of {bits} bits but the file is only {} bytes",
                    pc.records,
                    len.unwrap_or(0)
                ),
            ));
        }
        total = total.saturating_add(pc.records);
    }
    // Colours only make sense when every point can carry one.
    let colors = !clouds.is_empty() && clouds.iter().all(|pc| pc.has_color());
    let (tx, chunks) = bounded(2);
    let (recycle, spare) = bounded(4);
    let dropped = Arc::new(AtomicU64::new(0));
    let job = Decoder {
        path: path.to_path_buf(),
        reader,
        clouds,
        colors,
        tx,
        spare,
        dropped: dropped.clone(),
    };
    std::thread::Builder::new()
        .name("e57-decode".into())
        .spawn(move || job.run())
        .map_err(|e| Error::io(path, e))?;
    Ok(E57Points {
        path: path.to_path_buf(),
        total,
        chunks,
        recycle,
        pending: PointChunk::default(),
        pos: 0,
        dropped,
        done: false,
    })
}

impl E57Points {
    /// Points dropped so far because the file flags their coordinates invalid (or direction only).
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Makes sure `pending` has unread points; false at the end of the file.
    fn refill(&mut self) -> Result<bool> {
        while self.pos >= self.pending.len() {
            if self.done {
                return Ok(false);
            }
            match self.chunks.recv() {
                Ok(Ok(next)) => {
                    let old = std::mem::replace(&mut self.pending, next);
                    self.pos = 0;
                    // The decoder may already be gone; the buffer is then simply freed.
                    let _ = self.recycle.try_send(old);
                }
                Ok(Err(e)) => {
                    self.done = true;
                    return Err(e);
                }
                Err(_) => self.done = true,
            }
        }
        Ok(true)
    }
}

impl PointSource for E57Points {
    fn total_hint(&self) -> Option<u64> {
        Some(self.total)
    }

    fn read_chunk(&mut self, max: usize, out: &mut PointChunk) -> Result<usize> {
        let mut given = 0;
        while given < max && self.refill()? {
            let end = self.pending.len().min(self.pos + (max - given));
            let range = self.pos..end;
            out.positions
                .extend_from_slice(&self.pending.positions[range.clone()]);
            if let Some(c) = self.pending.colors.get(range) {
                out.colors.extend_from_slice(c);
            }
            given += end - self.pos;
            self.pos = end;
        }
        Ok(given)
    }
}

/// The decoding side: owns the file and walks every scan in order.
struct Decoder {
    path: PathBuf,
    reader: e57::E57Reader<std::io::BufReader<std::fs::File>>,
    clouds: Vec<e57::PointCloud>,
    colors: bool,
    tx: Sender<Result<PointChunk>>,
    spare: Receiver<PointChunk>,
    dropped: Arc<AtomicU64>,
}

impl Decoder {
    fn run(mut self) {
        let clouds = std::mem::take(&mut self.clouds);
        for (i, pc) in clouds.iter().enumerate() {
            match self.scan(i, pc) {
                Ok(true) => {}
                // The consumer hung up: stop quietly.
                Ok(false) => return,
                Err(e) => {
                    let _ = self.tx.send(Err(e));
                    return;
                }
            }
        }
    }

    /// Streams one scan; Ok(false) when the consumer is gone.
    fn scan(&mut self, index: usize, pc: &e57::PointCloud) -> Result<bool> {
        let path = self.path.clone();
        let mut iter = self
            .reader
            .pointcloud_simple(pc)
            .map_err(|e| e57_error(&path, Some(format!("scan {index}")), e))?;
        iter.apply_pose(true);
        iter.spherical_to_cartesian(true);
        let mut chunk = fresh_chunk(&self.spare);
        let mut dropped = 0u64;
        for (k, p) in iter.by_ref().enumerate() {
            let p = p.map_err(|e| e57_error(&path, Some(format!("scan {index}, point {k}")), e))?;
            let e57::CartesianCoordinate::Valid { x, y, z } = p.cartesian else {
                dropped += 1;
                continue;
            };
            if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                dropped += 1;
                continue;
            }
            chunk.positions.push(Point3::new(x, y, z));
            if self.colors {
                chunk.colors.push(p.color.map_or([0; 3], |c| {
                    [c.red, c.green, c.blue].map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8)
                }));
            }
            if chunk.len() >= BATCH {
                let next = fresh_chunk(&self.spare);
                if self
                    .tx
                    .send(Ok(std::mem::replace(&mut chunk, next)))
                    .is_err()
                {
                    return Ok(false);
                }
            }
        }
        self.dropped.fetch_add(dropped, Ordering::Relaxed);
        if !chunk.is_empty() && self.tx.send(Ok(chunk)).is_err() {
            return Ok(false);
        }
        Ok(true)
    }
}

/// A recycled buffer when one came back, else a new one.
fn fresh_chunk(spare: &Receiver<PointChunk>) -> PointChunk {
    let mut c = spare.try_recv().unwrap_or_default();
    c.clear();
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A real sample from shared/data (beside the repository as CI lays it out, or /work/shared).
    fn shared_data(rel: &str) -> Option<PathBuf> {
        let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
        [
            manifest.join("../../../shared/data"),
            PathBuf::from("/work/shared/data"),
        ]
        .into_iter()
        .map(|r| r.join(rel))
        .find(|p| p.exists())
    }

    fn read_all(p: &Path, max: usize) -> (PointChunk, u64) {
        let mut src = open_e57_points(p).unwrap();
        let mut out = PointChunk::default();
        while src.read_chunk(max, &mut out).unwrap() > 0 {}
        (out, src.dropped())
    }

    #[test]
    fn pump_scan_reads_every_valid_point_with_its_pose() {
        let Some(p) = shared_data("e57/pumpAVisualReferenceImage.e57") else {
            eprintln!("skipped: shared data missing");
            return;
        };
        let scans = e57_scans(&p).unwrap();
        assert_eq!(scans.len(), 1);
        assert_eq!(scans[0].records, 155_201);
        assert!(scans[0].structured);
        let (out, dropped) = read_all(&p, 10_000);
        // pye57 counts 155,201 records with cartesianInvalidState == 0: the flag field exists
        // but flags none, so every record comes out.
        assert_eq!(out.len(), 155_201);
        assert_eq!(dropped, 0);
        assert_eq!(out.colors.len(), out.len());
        assert!(out.positions.iter().all(|q| q.coords.norm() < 1000.0));
    }

    #[test]
    fn bunny_reads_all_points_and_chunking_does_not_matter() {
        let Some(p) = shared_data("e57/bunnyDouble.e57") else {
            eprintln!("skipped: shared data missing");
            return;
        };
        let total: u64 = e57_scans(&p).unwrap().iter().map(|s| s.records).sum();
        assert_eq!(total, 30_571);
        let (a, da) = read_all(&p, 777);
        let (b, db) = read_all(&p, 1 << 20);
        assert_eq!(a.len() as u64 + da, 30_571);
        assert_eq!(a.positions, b.positions);
        assert_eq!(da, db);
    }

    /// Two scans: a posed Cartesian grid with invalid and direction-only points, and an
    /// unposed spherical scan.
    fn write_two_scans(p: &Path) {
        use e57::{Quaternion, Record, RecordValue as V, Transform, Translation};
        let mut w = e57::E57Writer::from_file(p, "file-guid").unwrap();
        let proto = vec![
            Record::CARTESIAN_X_F64,
            Record::CARTESIAN_Y_F64,
            Record::CARTESIAN_Z_F64,
            Record::CARTESIAN_INVALID_STATE,
        ];
        let mut pc = w.add_pointcloud("scan-a", proto).unwrap();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        pc.set_transform(Some(Transform {
            rotation: Quaternion {
                w: h,
                x: 0.0,
                y: 0.0,
                z: h,
            },
            translation: Translation {
                x: 500_000.0,
                y: 4_000_000.0,
                z: 10.0,
            },
        }));
        for i in 0..100 {
            let state = match i % 10 {
                3 => 1,
                7 => 2,
                _ => 0,
            };
            pc.add_point(vec![
                V::Double(i as f64),
                V::Double(0.0),
                V::Double(1.0),
                V::Integer(state),
            ])
            .unwrap();
        }
        pc.finalize().unwrap();
        let proto = vec![
            Record::SPHERICAL_RANGE_F64,
            Record::SPHERICAL_AZIMUTH_F64,
            Record::SPHERICAL_ELEVATION_F64,
        ];
        let mut pc = w.add_pointcloud("scan-b", proto).unwrap();
        for i in 0..50 {
            pc.add_point(vec![
                V::Double(2.0),
                V::Double(i as f64 * 0.1),
                V::Double(0.0),
            ])
            .unwrap();
        }
        pc.finalize().unwrap();
        w.finalize().unwrap();
    }

    #[test]
    fn every_scan_is_read_posed_and_invalid_points_are_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("two.e57");
        write_two_scans(&p);
        let scans = e57_scans(&p).unwrap();
        assert_eq!(
            scans.iter().map(|s| s.records).collect::<Vec<_>>(),
            vec![100, 50]
        );
        assert!(scans[0].has_pose && !scans[1].has_pose);
        let mut src = open_e57_points(&p).unwrap();
        assert_eq!(src.total_hint(), Some(150));
        let mut out = PointChunk::default();
        while src.read_chunk(13, &mut out).unwrap() > 0 {}
        assert_eq!(src.dropped(), 20);
        assert_eq!(out.len(), 130);
        // Scan A point i = 1 sits at (1, 0, 1) locally; a quarter turn about z moves it to (0, 1, 1).
        let a1 = out.positions[1];
        assert!(
            (a1 - Point3::new(500_000.0, 4_000_001.0, 11.0)).norm() < 1e-6,
            "{a1}"
        );
        // Scan B: range 2 on the horizon, azimuth 0.1 per point.
        let b5 = out.positions[80 + 5];
        let want = Point3::new(2.0 * 0.5f64.cos(), 2.0 * 0.5f64.sin(), 0.0);
        assert!((b5 - want).norm() < 1e-9, "{b5}");
    }

    /// CRC-32C (Castagnoli), as E57 pages carry it.
    fn crc32c(data: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in data {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 == 1 {
                    (crc >> 1) ^ 0x82F6_3B78
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    #[test]
    fn a_record_count_the_file_cannot_hold_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("claim.e57");
        let mut w = e57::E57Writer::from_file(&p, "g").unwrap();
        let proto = vec![
            e57::Record::CARTESIAN_X_F64,
            e57::Record::CARTESIAN_Y_F64,
            e57::Record::CARTESIAN_Z_F64,
        ];
        let mut pc = w.add_pointcloud("s", proto).unwrap();
        for i in 0..10_000 {
            let v = e57::RecordValue::Double(i as f64);
            pc.add_point(vec![v.clone(), v.clone(), v]).unwrap();
        }
        pc.finalize().unwrap();
        w.finalize().unwrap();
        // Same-length edit of the XML record count, then the page's CRC (big-endian) redone.
        let mut b = std::fs::read(&p).unwrap();
        let needle = b"recordCount=\"10000\"";
        let at = b.windows(needle.len()).position(|w| w == needle).unwrap() + 13;
        b[at..at + 5].copy_from_slice(b"99999");
        let page = at / 1024 * 1024;
        let crc = crc32c(&b[page..page + 1020]);
        b[page + 1020..page + 1024].copy_from_slice(&crc.to_be_bytes());
        std::fs::write(&p, &b).unwrap();
        let e = open_e57_points(&p).unwrap_err().to_string();
        let want = format!(
            "claim.e57: scan 0: claims 99999 records of 192 bits but the file is only {} bytes",
            b.len()
        );
        assert!(e.contains(&want), "{e}");
    }

    #[test]
    fn a_missing_or_bad_file_names_itself() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.e57");
        std::fs::write(&p, b"ASTM-E57 but not really").unwrap();
        let e = open_e57_points(&p).unwrap_err().to_string();
        assert!(e.contains("bad.e57") && e.contains("E57"), "{e}");
    }
}
