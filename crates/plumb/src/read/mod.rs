//! Readers: scans stream out as [`PointChunk`]s; meshes and designs come out whole.

pub mod e57;
pub mod las;
pub mod obj;
pub mod ply;
pub mod xyz;

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use crate::cloud::PointChunk;
use crate::error::{Error, Result};
use crate::geom::Point3;
use crate::mesh::Mesh;

/// A streaming source of scan points (opened in the thread that reads it; need not be `Send`).
pub trait PointSource {
    /// Number of points the file says it holds, when it says.
    fn total_hint(&self) -> Option<u64>;
    /// Appends up to `max` points to `out`; returns how many were appended, 0 at the end.
    fn read_chunk(&mut self, max: usize, out: &mut PointChunk) -> Result<usize>;
}

/// A mesh as read, with what the reader noticed but did not reject.
#[derive(Debug, Clone, Default)]
pub struct MeshRead {
    /// The mesh.
    pub mesh: Mesh,
    /// Non-fatal findings (e.g. "line 12: face with 2 distinct vertices skipped").
    pub warnings: Vec<String>,
    /// The file declared element groups (OBJ `o`/`g`); a scan mesh has none.
    pub has_groups: bool,
}

/// A scan file opened for reading: a point stream, or a whole scan mesh.
pub enum Scan {
    /// A point cloud, read chunk by chunk.
    Points(Box<dyn PointSource>),
    /// A scan mesh (PLY or OBJ with faces).
    Mesh(MeshRead),
}

/// Extensions [`open_scan`] understands, for error messages.
pub const SCAN_EXTENSIONS: &str = ".las .laz .e57 .ply .obj .xyz .txt .pts .csv";

/// Bytes read ahead of the format readers to check magic numbers (the longest is E57's 8).
const HEAD_BYTES: usize = 16;

/// A byte stream the readers parse front to back.
pub type Stream = Box<dyn BufRead>;

/// An input file opened once: the first bytes already read (for magic numbers), the rest
/// still in the file. FIFOs and pipes work because nothing is opened twice or rewound; only
/// the random-access formats (LAZ, E57) ask for a regular file.
#[derive(Debug)]
pub struct Input {
    /// The file, for error messages.
    pub path: PathBuf,
    head: Vec<u8>,
    file: File,
    /// Length in bytes of a regular file; `None` for a FIFO, pipe or device.
    pub len: Option<u64>,
}

impl Input {
    /// Opens `path` for reading and reads its first bytes.
    ///
    /// On Unix the open does not wait for a FIFO's writer: a FIFO with no writer reads as an
    /// empty file (and so fails at once with the format's "empty" error) instead of blocking
    /// forever; one whose writer is already waiting streams normally.
    pub fn open(path: &Path) -> Result<Input> {
        let file = open_no_wait(path).map_err(|e| Error::io(path, e))?;
        let meta = file.metadata().map_err(|e| Error::io(path, e))?;
        let len = meta.is_file().then_some(meta.len());
        let mut head = Vec::with_capacity(HEAD_BYTES);
        (&file)
            .take(HEAD_BYTES as u64)
            .read_to_end(&mut head)
            .map_err(|e| Error::io(path, e))?;
        Ok(Input {
            path: path.to_path_buf(),
            head,
            file,
            len,
        })
    }

    /// The first bytes of the file (fewer when the file is shorter).
    pub fn head(&self) -> &[u8] {
        &self.head
    }

    /// Fails with a format error unless the file starts with `magic`.
    pub fn expect_magic(&self, magic: &[u8], kind: &str) -> Result<()> {
        let head = &self.head[..self.head.len().min(magic.len())];
        if head == magic {
            return Ok(());
        }
        Err(Error::format(
            &self.path,
            format!(
                "not a {kind} file: starts with {:?}, expected {:?}",
                String::from_utf8_lossy(head),
                String::from_utf8_lossy(magic)
            ),
        ))
    }

    /// The whole file as a buffered stream from its first byte.
    pub fn stream(self) -> Stream {
        let rest = BufReader::with_capacity(1 << 16, self.file);
        Box::new(std::io::Cursor::new(self.head).chain(rest))
    }

    /// The first bytes and the file positioned just after them, for a reader that decides
    /// between streaming and seeking itself.
    pub(crate) fn into_parts(self) -> (Vec<u8>, File) {
        (self.head, self.file)
    }

    /// The file rewound to its start, for a format read by seeking; `kind` names the format
    /// in the error for a FIFO, pipe or device.
    pub fn seekable(self, kind: &str) -> Result<File> {
        if self.len.is_none() {
            return Err(not_regular(&self.path, kind));
        }
        let mut file = self.file;
        file.seek(SeekFrom::Start(0))
            .map_err(|e| Error::io(&self.path, e))?;
        Ok(file)
    }
}

/// The error for a random-access format given a FIFO, pipe or device.
pub(crate) fn not_regular(path: &Path, kind: &str) -> Error {
    Error::input(
        path,
        None,
        format!("not a regular file (a FIFO, pipe or device); {kind} is read by seeking, so it needs a regular file"),
    )
}

#[cfg(unix)]
fn open_no_wait(path: &Path) -> std::io::Result<File> {
    use rustix::fs::{fcntl_getfl, fcntl_setfl, OFlags};
    use std::os::unix::fs::OpenOptionsExt;
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(OFlags::NONBLOCK.bits() as i32)
        .open(path)?;
    // Non-blocking only for the open: reads must wait for a writer's data, not fail with EAGAIN.
    let flags = fcntl_getfl(&file)?;
    fcntl_setfl(&file, flags - OFlags::NONBLOCK)?;
    Ok(file)
}

#[cfg(not(unix))]
fn open_no_wait(path: &Path) -> std::io::Result<File> {
    File::open(path)
}

/// Reads one line, its `\n` included, into `buf` (cleared first); `Ok(None)` when the line
/// runs past `max` bytes before its newline, `Ok(Some(0))` at the end of the stream.
pub(crate) fn read_line_bounded(
    r: &mut dyn BufRead,
    buf: &mut Vec<u8>,
    max: usize,
) -> std::io::Result<Option<usize>> {
    buf.clear();
    let n = r.take(max as u64 + 1).read_until(b'\n', buf)?;
    if n > max && !buf.ends_with(b"\n") {
        return Ok(None);
    }
    Ok(Some(n))
}

/// The error for a line longer than a reader's bound.
pub(crate) fn line_too_long(path: &Path, line: u64, max: usize) -> Error {
    Error::input(
        path,
        Some(format!("line {line}")),
        format!("longer than {max} bytes (a binary file, or text without line breaks?)"),
    )
}

/// Opens a scan by extension (case-insensitive), after checking the file's magic bytes.
///
/// ```
/// use plumb::cloud::PointChunk;
/// use plumb::read::{open_scan, Scan};
///
/// let dir = tempfile::tempdir()?;
/// let path = dir.path().join("three.xyz");
/// std::fs::write(&path, "0 0 0\n1 0 0\n0 1 0.5\n")?;
/// let Scan::Points(mut points) = open_scan(&path)? else { panic!("an XYZ file is points") };
/// let mut chunk = PointChunk::default();
/// assert_eq!(points.read_chunk(1024, &mut chunk)?, 3);
/// assert_eq!(chunk.positions[2].z, 0.5);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn open_scan(path: &Path) -> Result<Scan> {
    let ext = extension(path);
    if !is_scan_extension(path) {
        return Err(Error::format(
            path,
            format!("extension {ext:?} is not a scan format; supported: {SCAN_EXTENSIONS}"),
        ));
    }
    let input = Input::open(path)?;
    match ext.as_str() {
        "las" | "laz" => {
            if ext == "laz" && input.len.is_none() {
                return Err(not_regular(path, "LAZ"));
            }
            input.expect_magic(b"LASF", "LAS/LAZ")?;
            Ok(Scan::Points(Box::new(las::open_las_input(input)?)))
        }
        "e57" => {
            if input.len.is_none() {
                return Err(not_regular(path, "E57"));
            }
            input.expect_magic(b"ASTM-E57", "E57")?;
            Ok(Scan::Points(Box::new(self::e57::open_e57_input(input)?)))
        }
        "ply" => {
            input.expect_magic(b"ply", "PLY")?;
            let len = input.len;
            ply::open_ply_scan(path, input.stream(), len)
        }
        "obj" => match obj::read_obj_from(path, input.stream())? {
            obj::ObjContent::Mesh(m) => Ok(Scan::Mesh(m)),
            obj::ObjContent::Points(c) => Ok(Scan::Points(Box::new(MemoryPoints::new(c)))),
        },
        _ => Ok(Scan::Points(Box::new(xyz::XyzPoints::from_stream(
            path,
            input.stream(),
        )))),
    }
}

/// Reads a mesh file (.obj or .ply with faces).
///
/// ```
/// let dir = tempfile::tempdir()?;
/// let path = dir.path().join("tri.obj");
/// std::fs::write(&path, "g w1\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")?;
/// let read = plumb::read::read_mesh(&path)?;
/// assert_eq!((read.mesh.positions.len(), read.mesh.faces.len()), (3, 1));
/// assert_eq!(read.mesh.groups, ["w1"]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read_mesh(path: &Path) -> Result<MeshRead> {
    match extension(path).as_str() {
        "obj" => obj::read_obj(path),
        "ply" => {
            let input = Input::open(path)?;
            input.expect_magic(b"ply", "PLY")?;
            let len = input.len;
            ply::read_ply_mesh_from(path, input.stream(), len)
        }
        other => Err(Error::format(
            path,
            format!("extension {other:?} is not a mesh format; supported: .obj .ply"),
        )),
    }
}

/// Reads every point of a scan into one chunk (for tests and small files); a mesh scan yields its vertices.
///
/// ```
/// let dir = tempfile::tempdir()?;
/// let path = dir.path().join("bad.xyz");
/// std::fs::write(&path, "0 0 0\n1 nan 0\n")?;
/// // A NaN coordinate is an input error that names the file and the line.
/// let err = plumb::read::read_all_points(&path).unwrap_err();
/// assert!(err.to_string().contains("bad.xyz"), "{err}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read_all_points(path: &Path) -> Result<PointChunk> {
    match open_scan(path)? {
        Scan::Mesh(m) => Ok(PointChunk {
            positions: m.mesh.positions,
            ..PointChunk::default()
        }),
        Scan::Points(mut src) => {
            let mut out = PointChunk::default();
            while src.read_chunk(1 << 16, &mut out)? > 0 {}
            Ok(out)
        }
    }
}

/// A [`PointSource`] over points already in memory (OBJ vertex clouds).
#[derive(Debug, Clone, Default)]
pub struct MemoryPoints {
    chunk: PointChunk,
    next: usize,
}

impl MemoryPoints {
    /// Wraps a chunk; it is handed out in pieces of the requested size.
    pub fn new(chunk: PointChunk) -> Self {
        MemoryPoints { chunk, next: 0 }
    }
}

impl PointSource for MemoryPoints {
    fn total_hint(&self) -> Option<u64> {
        Some(self.chunk.len() as u64)
    }

    fn read_chunk(&mut self, max: usize, out: &mut PointChunk) -> Result<usize> {
        let start = self.next.min(self.chunk.len());
        let end = start.saturating_add(max).min(self.chunk.len());
        out.positions
            .extend_from_slice(&self.chunk.positions[start..end]);
        if let Some(n) = self.chunk.normals.get(start..end) {
            out.normals.extend_from_slice(n);
        }
        if let Some(c) = self.chunk.colors.get(start..end) {
            out.colors.extend_from_slice(c);
        }
        self.next = end;
        Ok(end - start)
    }
}

/// Lower-case extension of a path, "" when it has none.
/// True when `path` has one of the [`SCAN_EXTENSIONS`] (any case).
pub fn is_scan_extension(path: &Path) -> bool {
    matches!(
        extension(path).as_str(),
        "las" | "laz" | "e57" | "ply" | "obj" | "xyz" | "txt" | "pts" | "csv"
    )
}

pub(crate) fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

/// A point built from three coordinates, rejected unless all are finite.
pub(crate) fn finite_point(
    path: &Path,
    x: f64,
    y: f64,
    z: f64,
    at: impl FnOnce() -> String,
) -> Result<Point3<f64>> {
    if x.is_finite() && y.is_finite() && z.is_finite() {
        Ok(Point3::new(x, y, z))
    } else {
        Err(Error::input(
            path,
            Some(at()),
            format!("coordinate is not a finite number ({x}, {y}, {z})"),
        ))
    }
}

/// Removes consecutive repeats (cyclically) from a face and counts its distinct corners.
pub(crate) fn clean_face(vertices: &mut Vec<u32>) -> usize {
    vertices.dedup();
    while vertices.len() > 1 && vertices.first() == vertices.last() {
        vertices.pop();
    }
    let mut sorted = vertices.clone();
    sorted.sort_unstable();
    sorted.dedup();
    sorted.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clean_face_drops_repeats_and_counts_distinct() {
        let mut f = vec![1, 2, 2, 3, 1];
        assert_eq!(clean_face(&mut f), 3);
        assert_eq!(f, vec![1, 2, 3]);
        let mut g = vec![4, 4, 5, 4];
        assert_eq!(clean_face(&mut g), 2);
    }

    #[test]
    fn memory_points_hand_out_in_pieces() {
        let chunk = PointChunk {
            positions: (0..10).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect(),
            ..Default::default()
        };
        let mut src = MemoryPoints::new(chunk);
        let mut out = PointChunk::default();
        let sizes: Vec<usize> = std::iter::from_fn(|| Some(src.read_chunk(4, &mut out).unwrap()))
            .take(4)
            .collect();
        assert_eq!(sizes, vec![4, 4, 2, 0]);
        assert_eq!(out.positions[9].x, 9.0);
    }

    #[test]
    fn unknown_extension_names_supported_ones() {
        let e = open_scan(Path::new("/nonexistent/scan.e58"))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains(".laz") && e.contains("e58"), "{e}");
    }
}
