//! LAS/LAZ reader (1.0–1.4, all point formats the `las` crate knows), streamed in chunks.
//!
//! Uncompressed LAS is read front to back from one stream (so a FIFO or pipe works): the
//! header, a skip to the point data, then fixed-size records. LAZ is decoded by the `las`
//! crate, which seeks (to its chunk table and back), so it needs a regular file.

use std::fs::File;
use std::io::{BufReader, Cursor, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::{finite_point, not_regular, Input, PointSource, Stream};
use crate::cloud::PointChunk;
use crate::error::{Error, Result};

/// Most points a LAZ file is believed to hold per byte of file. LASzip codes a run of
/// identical points in well under a bit each, so the bound is loose on purpose: it only
/// catches headers whose count no file of that size could hold.
pub const LAZ_MAX_POINTS_PER_BYTE: u64 = 1024;

/// A chunked point stream over a LAS or LAZ file (not `Send`: open it in the reading thread).
pub struct LasPoints {
    path: PathBuf,
    source: Source,
    buf: las::PointData,
    total: u64,
    delivered: u64,
}

/// Where the point records come from.
enum Source {
    /// Uncompressed records, read straight from the stream.
    Raw(Stream),
    /// LAZ, decoded by the `las` crate.
    Laz(Box<las::Reader>),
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
    open_las_input(Input::open(path)?)
}

/// Counts the bytes read through it (the raw header's size depends on its version).
struct Counted<R> {
    inner: R,
    n: u64,
}

impl<R: Read> Read for Counted<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let k = self.inner.read(buf)?;
        self.n += k as u64;
        Ok(k)
    }
}

/// Reads a LAS/LAZ header from an opened input and sets up its point stream.
pub fn open_las_input(input: Input) -> Result<LasPoints> {
    let path = input.path.clone();
    let len = input.len;
    let (head, file) = input.into_parts();
    // Unbuffered for the header's few dozen fields, so that the file can still be rewound
    // for LAZ or handed on, with the unread rest of `head`, for LAS.
    let mut counted = Counted {
        inner: Cursor::new(head).chain(file),
        n: 0,
    };
    let raw = las::raw::Header::read_from(&mut counted).map_err(|e| las_error(&path, e))?;
    let consumed = counted.n;
    let (head, mut file) = counted.inner.into_inner();
    let offset = u64::from(raw.offset_to_point_data);
    // The VLRs start where the header's fields end, as the `las` crate reads them, whatever
    // the header's own size field claims (a corrupt one would point the LAZ checks at
    // anything but the laszip VLR the decoder then uses).
    let vlrs = (counted.n, raw.number_of_variable_length_records);
    let evlr = raw
        .evlr
        .filter(|e| e.number_of_evlrs > 0)
        .map(|e| e.start_of_first_evlr);
    let header = las::Header::from_raw(raw).map_err(|e| las_error(&path, e))?;
    let total = header.number_of_points();
    let buf = las::PointDataBuilder::new().for_header(&header).build();
    if header.point_format().is_compressed {
        let Some(len) = len else {
            return Err(not_regular(&path, "LAZ"));
        };
        if total > len.saturating_mul(LAZ_MAX_POINTS_PER_BYTE) {
            return Err(Error::input(
                &path,
                None,
                format!("header claims {total} points but the file is only {len} bytes"),
            ));
        }
        check_laz_chunk_table(&path, &mut file, offset, len, total)?;
        check_laz_items(
            &path,
            &mut file,
            vlrs,
            offset,
            buf.record_len() as u64,
            total,
            len,
        )?;
        if let Some(at) = evlr {
            check_evlr_length(&path, &mut file, at, len)?;
        }
        file.seek(SeekFrom::Start(0))
            .map_err(|e| Error::io(&path, e))?;
        let reader = open_laz(&path, file)?;
        return Ok(LasPoints {
            path,
            source: Source::Laz(Box::new(reader)),
            buf,
            total,
            delivered: 0,
        });
    }
    let record_len = buf.record_len() as u64;
    if record_len == 0 {
        return Err(Error::input(&path, None, "point records of 0 bytes"));
    }
    if offset < consumed {
        return Err(Error::input(
            &path,
            None,
            format!("offset to point data {offset} lies inside the {consumed}-byte header"),
        ));
    }
    if let Some(len) = len {
        let room = len.saturating_sub(offset) / record_len;
        if room < total {
            return Err(truncated(&path, total, room));
        }
    }
    let mut stream: Stream = Box::new(head.chain(BufReader::with_capacity(1 << 20, file)));
    // The VLRs between header and points say nothing plumb uses.
    let gap = offset - consumed;
    let skipped = std::io::copy(&mut stream.as_mut().take(gap), &mut std::io::sink())
        .map_err(|e| Error::io(&path, e))?;
    if skipped < gap {
        return Err(truncated(&path, total, 0));
    }
    Ok(LasPoints {
        path,
        source: Source::Raw(stream),
        buf,
        total,
        delivered: 0,
    })
}

/// A reader that decodes LAZ chunks in parallel on the rayon pool (the LAS bytes themselves are
/// read on the calling thread); a LAZ file the parallel decoder refuses (e.g. no chunk table)
/// is read sequentially, from the same file rewound.
fn open_laz(path: &Path, file: File) -> Result<las::Reader> {
    let open = |file: File, par: las::LazParallelism| {
        let opts = las::ReaderOptions::default().with_laz_parallelism(par);
        laz_guarded(|| las::Reader::with_options(BufReader::with_capacity(1 << 20, file), opts))
            .ok_or_else(|| laz_gave_up(path, "header"))?
            .map_err(|e| las_error(path, e))
    };
    let again = file.try_clone().map_err(|e| Error::io(path, e))?;
    open(file, las::LazParallelism::Yes).or_else(|_| {
        let mut f = again;
        f.seek(SeekFrom::Start(0)).map_err(|e| Error::io(path, e))?;
        open(f, las::LazParallelism::No)
    })
}

/// Header bounds of a LAS/LAZ file, `[min, max]` in world coordinates.
pub fn las_header_bounds(path: &Path) -> Result<[[f64; 3]; 2]> {
    let mut r = Input::open(path)?.stream();
    let raw = las::raw::Header::read_from(&mut r).map_err(|e| las_error(path, e))?;
    Ok([
        [raw.min_x, raw.min_y, raw.min_z],
        [raw.max_x, raw.max_y, raw.max_z],
    ])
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

/// LAZ data starts with the offset of its chunk table, written last: a cut file points past its
/// end. The table starts with its chunk count, which the LAZ decoder allocates for before
/// reading a chunk: a count the file cannot hold (every chunk takes at least a byte) is refused.
fn check_laz_chunk_table(
    path: &Path,
    file: &mut File,
    data_start: u64,
    len: u64,
    total: u64,
) -> Result<()> {
    let mut read_u64_at = |at: u64| -> std::io::Result<[u8; 8]> {
        let mut b = [0u8; 8];
        file.seek(SeekFrom::Start(at))?;
        file.read_exact(&mut b)?;
        Ok(b)
    };
    let Ok(b) = read_u64_at(data_start) else {
        return Err(truncated(path, total, 0));
    };
    let mut table = i64::from_le_bytes(b);
    // An offset not past the data start (-1 by convention) means the writer could not seek
    // back; the table offset is then in the last 8 bytes, as the LAZ decoder reads it.
    if table <= data_start as i64 {
        table = match len.checked_sub(8).map(&mut read_u64_at) {
            Some(Ok(b)) => i64::from_le_bytes(b),
            _ => -1,
        };
    }
    if table < 0 || table as u64 >= len {
        return Err(Error::input(
            path,
            None,
            format!("truncated: header says {total} points, but the LAZ chunk table is at byte {table} of a {len}-byte file"),
        ));
    }
    let Ok(head) = read_u64_at(table as u64) else {
        return Err(Error::input(
            path,
            None,
            format!("truncated: the LAZ chunk table at byte {table} runs past the end of the {len}-byte file"),
        ));
    };
    let chunks = u32::from_le_bytes([head[4], head[5], head[6], head[7]]);
    if u64::from(chunks) > len {
        return Err(Error::input(
            path,
            None,
            format!("the LAZ chunk table claims {chunks} chunks but the file is only {len} bytes"),
        ));
    }
    Ok(())
}

/// The laszip VLR (user "laszip encoded", record 22204) among the `count` VLRs after the header.
fn laszip_vlr(path: &Path, file: &mut File, (start, count): (u64, u32)) -> Result<Option<Vec<u8>>> {
    file.seek(SeekFrom::Start(start))
        .map_err(|e| Error::io(path, e))?;
    let mut r = BufReader::new(file);
    for _ in 0..count {
        // A VLR cut by the end of the file is left for the decoder to report.
        let Ok(v) = las::raw::Vlr::read_from(&mut r, false) else {
            return Ok(None);
        };
        let user = v.user_id.split(|&c| c == 0).next().unwrap_or_default();
        if user == b"laszip encoded" && v.record_id == 22204 {
            return Ok(Some(v.data));
        }
    }
    Ok(None)
}

/// Checks what the LAZ decoder asserts or allocates for: its items must make up the header's
/// point record (else it panics), and its chunk table must not claim more bytes than the file
/// holds, nor (variable-size chunks) more points than the header (it reserves by both).
fn check_laz_items(
    path: &Path,
    file: &mut File,
    vlrs: (u64, u32),
    data_start: u64,
    record_len: u64,
    total: u64,
    len: u64,
) -> Result<()> {
    let Some(data) = laszip_vlr(path, file, vlrs)? else {
        return Ok(());
    };
    let bad = |what: String| Error::input(path, None, what);
    let vlr = laz_guarded(|| laz::LazVlr::read_from(data.as_slice()))
        .ok_or_else(|| laz_gave_up(path, "laszip VLR"))?
        .map_err(|e| bad(format!("unreadable laszip VLR: {e}")))?;
    let per_point: u64 = vlr.items().iter().map(|i| u64::from(i.size())).sum();
    if per_point != record_len {
        return Err(bad(format!(
            "the laszip VLR's items take {per_point} bytes a point, but the header's point records are {record_len} bytes"
        )));
    }
    file.seek(SeekFrom::Start(data_start))
        .map_err(|e| Error::io(path, e))?;
    let table = laz_guarded(|| laz::laszip::ChunkTable::read_from(&mut *file, &vlr))
        .ok_or_else(|| laz_gave_up(path, "chunk table"))?
        .map_err(|e| bad(format!("unreadable LAZ chunk table: {e}")))?;
    let points = table
        .as_ref()
        .iter()
        .fold(0u64, |n, c| n.saturating_add(c.point_count));
    if vlr.uses_variable_size_chunks() && points > total {
        return Err(bad(format!(
            "the LAZ chunk table holds {points} points, but the header says {total}"
        )));
    }
    // The parallel decoder reads a run of chunks into one buffer of their claimed sizes.
    let bytes = table
        .as_ref()
        .iter()
        .fold(0u64, |n, c| n.saturating_add(c.byte_count));
    if bytes > len {
        return Err(bad(format!(
            "the LAZ chunk table claims {bytes} bytes of chunks, but the file is only {len} bytes"
        )));
    }
    // With fixed-size chunks the decoder sizes its carry-over buffer by the VLR's chunk size.
    if !vlr.uses_variable_size_chunks() {
        let chunk = u64::from(vlr.chunk_size());
        let need = chunk.saturating_mul(record_len);
        if chunk > total.max(1) && need > LAZ_MAX_CHUNK_BYTES {
            return Err(bad(format!(
                "the laszip VLR's chunks of {chunk} points ({need} bytes decoded) exceed the header's {total} points"
            )));
        }
    }
    check_laz_layers(path, file, &vlr, &table, data_start)
}

/// Largest decoded chunk (bytes) accepted beyond the header's own point count. LASzip writes
/// 50,000-point chunks (under 4 MB at any record length); this leaves room for writers that
/// choose bigger ones while refusing a chunk size only a corrupt VLR claims.
const LAZ_MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Layers a LAZ 1.4 (layered) item splits into, each with its own byte count in the chunk head.
fn laz_layers(item: &laz::LazItem) -> Option<u64> {
    use laz::LazItemType as T;
    match item.item_type() {
        T::Point14 => Some(9),
        T::RGB14 | T::WavePacket14 => Some(1),
        T::RGBNIR14 => Some(2),
        T::Byte14(n) => Some(u64::from(n)),
        _ => None,
    }
}

/// A layered (LAZ 1.4) chunk starts with its first point raw, a point count and one byte count
/// per layer; the decoder allocates each layer's buffer at its claimed size before reading it.
/// Claims that the chunk's own bytes cannot hold are refused here, before any allocation.
fn check_laz_layers(
    path: &Path,
    file: &mut File,
    vlr: &laz::LazVlr,
    table: &laz::laszip::ChunkTable,
    data_start: u64,
) -> Result<()> {
    let items = vlr.items();
    if !matches!(items.first().map(|i| i.version()), Some(3 | 4)) {
        return Ok(());
    }
    let Some(layers) = items.iter().map(laz_layers).sum::<Option<u64>>() else {
        return Ok(()); // not a layered item set: the decoder refuses it before allocating
    };
    let first_point: u64 = items.iter().map(|i| u64::from(i.size())).sum();
    let head_len = first_point + 4 + 4 * layers;
    let mut head = vec![0u8; head_len as usize];
    // Chunk data follows the 8-byte offset to the chunk table.
    let mut at = data_start + 8;
    for (i, chunk) in table.as_ref().iter().enumerate() {
        if chunk.point_count > 0 && chunk.byte_count < head_len {
            return Err(Error::input(
                path,
                None,
                format!(
                    "LAZ chunk {i} holds {} bytes, fewer than its {head_len}-byte head",
                    chunk.byte_count
                ),
            ));
        }
        if chunk.point_count > 0 {
            file.seek(SeekFrom::Start(at))
                .map_err(|e| Error::io(path, e))?;
            // A chunk cut by the end of the file is left for the decoder to report.
            if file.read_exact(&mut head).is_err() {
                return Ok(());
            }
            let claimed: u64 = head[(first_point + 4) as usize..]
                .chunks_exact(4)
                .map(|w| u64::from(u32::from_le_bytes([w[0], w[1], w[2], w[3]])))
                .sum();
            if claimed > chunk.byte_count - head_len {
                return Err(Error::input(
                    path,
                    None,
                    format!(
                        "LAZ chunk {i} claims {claimed} bytes of layers, but holds only {} bytes",
                        chunk.byte_count
                    ),
                ));
            }
        }
        at = at.saturating_add(chunk.byte_count);
    }
    Ok(())
}

/// Runs a call into the LAZ crate on bytes from the file; `None` when it panicked. Its
/// arithmetic decoder asserts on (and can divide by zero over) bytes no encoder writes, and its
/// table sums overflow in debug builds: a corrupt file must end in an error naming it, not in a
/// crash. Whatever the call was building is dropped.
fn laz_guarded<T>(call: impl FnOnce() -> T) -> Option<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(call)).ok()
}

/// The error for a LAZ structure the decoder could not read without panicking.
fn laz_gave_up(path: &Path, what: &str) -> Error {
    Error::input(
        path,
        None,
        format!("corrupt LAZ {what}: the decoder gave up"),
    )
}

/// The `las` crate reads the first EVLR whole into a buffer of the length the EVLR claims
/// (a u64): a claim past the end of the file is refused before it allocates.
fn check_evlr_length(path: &Path, file: &mut File, at: u64, len: u64) -> Result<()> {
    // An EVLR header: reserved (2), user id (16), record id (2), then the u64 data length.
    let mut b = [0u8; 8];
    let read = file
        .seek(SeekFrom::Start(at.saturating_add(20)))
        .and_then(|_| file.read_exact(&mut b));
    let claim = u64::from_le_bytes(b);
    if read.is_err() || at.saturating_add(60).saturating_add(claim) > len {
        return Err(Error::input(
            path,
            None,
            format!("the EVLR at byte {at} claims {claim} bytes but the file is only {len} bytes"),
        ));
    }
    Ok(())
}

/// Reads until `buf` is full or the stream ends; returns the bytes read.
fn read_full(r: &mut dyn Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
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
        let got = match &mut self.source {
            Source::Raw(stream) => {
                let record_len = self.buf.record_len().max(1);
                let bytes = self.buf.resize_for(want as usize);
                let n = read_full(stream.as_mut(), bytes).map_err(|e| Error::io(&self.path, e))?;
                let whole = (n / record_len) as u64;
                if whole < want {
                    return Err(truncated(&self.path, self.total, self.delivered + whole));
                }
                whole
            }
            Source::Laz(reader) => match laz_guarded(|| reader.fill_points(want, &mut self.buf)) {
                None => {
                    return Err(Error::input(
                        &self.path,
                        Some(format!("point {}", self.delivered)),
                        format!(
                            "corrupt LAZ point data (header says {} points): the decoder gave up",
                            self.total
                        ),
                    ))
                }
                Some(Ok(n)) => n,
                Some(Err(las::Error::Io(e))) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                    return Err(truncated(&self.path, self.total, self.delivered))
                }
                Some(Err(e)) => {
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
            },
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
