//! Readers: scans stream out as [`PointChunk`]s; meshes and designs come out whole.

pub mod las;
pub mod obj;
pub mod ply;
pub mod xyz;

use crate::cloud::PointChunk;
use crate::error::Result;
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
}
