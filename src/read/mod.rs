//! Readers: scans stream out as [`PointChunk`]s; meshes and designs come out whole.

pub mod e57;
pub mod las;
pub mod obj;
pub mod ply;
pub mod xyz;

use std::fs::File;
use std::io::Read;
use std::path::Path;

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

/// Opens a scan by extension (case-insensitive), after checking the file's magic bytes.
pub fn open_scan(path: &Path) -> Result<Scan> {
    match extension(path).as_str() {
        "las" | "laz" => {
            check_magic(path, b"LASF", "LAS/LAZ")?;
            Ok(Scan::Points(Box::new(las::open_las_points(path)?)))
        }
        "e57" => {
            check_magic(path, b"ASTM-E57", "E57")?;
            Ok(Scan::Points(Box::new(self::e57::open_e57_points(path)?)))
        }
        "ply" => {
            check_magic(path, b"ply", "PLY")?;
            if ply::ply_has_faces(path)? {
                Ok(Scan::Mesh(ply::read_ply_mesh(path)?))
            } else {
                Ok(Scan::Points(Box::new(ply::open_ply_points(path)?)))
            }
        }
        "obj" => match obj::read_obj_any(path)? {
            obj::ObjContent::Mesh(m) => Ok(Scan::Mesh(m)),
            obj::ObjContent::Points(c) => Ok(Scan::Points(Box::new(MemoryPoints::new(c)))),
        },
        "xyz" | "txt" | "pts" | "csv" => Ok(Scan::Points(Box::new(xyz::open_xyz(path)?))),
        other => Err(Error::format(
            path,
            format!("extension {other:?} is not a scan format; supported: {SCAN_EXTENSIONS}"),
        )),
    }
}

/// Reads a mesh file (.obj or .ply with faces).
pub fn read_mesh(path: &Path) -> Result<MeshRead> {
    match extension(path).as_str() {
        "obj" => obj::read_obj(path),
        "ply" => {
            check_magic(path, b"ply", "PLY")?;
            ply::read_ply_mesh(path)
        }
        other => Err(Error::format(
            path,
            format!("extension {other:?} is not a mesh format; supported: .obj .ply"),
        )),
    }
}

/// Reads every point of a scan into one chunk (for tests and small files); a mesh scan yields its vertices.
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
pub(crate) fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

/// Fails with a format error unless the file starts with `magic`.
pub(crate) fn check_magic(path: &Path, magic: &[u8], kind: &str) -> Result<()> {
    let mut head = Vec::with_capacity(magic.len());
    File::open(path)
        .map_err(|e| Error::io(path, e))?
        .take(magic.len() as u64)
        .read_to_end(&mut head)
        .map_err(|e| Error::io(path, e))?;
    if head == magic {
        Ok(())
    } else {
        Err(Error::format(
            path,
            format!(
                "not a {kind} file: starts with {:?}, expected {:?}",
                String::from_utf8_lossy(&head),
                String::from_utf8_lossy(magic)
            ),
        ))
    }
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

/// Size of a file in bytes.
pub(crate) fn file_len(path: &Path) -> Result<u64> {
    std::fs::metadata(path)
        .map(|m| m.len())
        .map_err(|e| Error::io(path, e))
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
