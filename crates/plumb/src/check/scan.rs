//! The scan branch of the check: stream the scan file chunk by chunk into the voxel grid
//! (meshes are repaired and sampled first), reading and voxelising on two threads.

use crate::clean::voxel::VoxelGrid;
use crate::cloud::{PointChunk, PointCloud};
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::progress::Progress;
use crate::read::{self, Scan};
use crossbeam::channel::{bounded, Receiver, Sender};
use std::path::{Path, PathBuf};

/// The scan, streamed through the voxel grid: a downsampled cloud in a local frame.
#[derive(Debug, Clone)]
pub struct VoxelisedScan {
    /// Voxel centroids.
    pub cloud: PointCloud,
    /// The voxel edge they are of, metres: the one asked for, or a coarser one when the grid
    /// reached its voxel cap.
    pub voxel: f64,
    /// Points read (or sampled on a mesh scan).
    pub points_read: u64,
    /// Repair summary when the scan was a mesh.
    pub mesh_repair: Option<String>,
    /// Each file streamed, with the points read from it, in order.
    pub files: Vec<(PathBuf, u64)>,
}

/// Points per chunk handed from the reader to the voxel grid: several 50 000-point LAZ chunks,
/// so that they decode in parallel, yet only a few MB per chunk in flight.
pub const READ_CHUNK: usize = 1 << 18;

/// Chunk buffers in circulation between the reader and the voxel grid (bounds memory).
const CHUNKS_IN_FLIGHT: usize = 3;

/// Streams a scan file chunk by chunk into a voxel grid; meshes are repaired and sampled.
///
/// With more than one rayon thread the reader decodes on this thread while another voxelises
/// (chunks go over a bounded channel and their buffers come back over a return channel);
/// with one thread both run here, one chunk after the other. The grid sees the chunks in file
/// order either way, so the result does not depend on the thread count. The grid holds at most
/// `max_voxels` voxels ([`VoxelGrid::with_max_voxels`]).
pub fn voxelise_scan(
    path: &Path,
    voxel: f64,
    max_voxels: usize,
    progress: &dyn Progress,
) -> Result<VoxelisedScan> {
    voxelise_scans(&[path.to_path_buf()], voxel, max_voxels, progress)
}

/// Streams station files one after the other into one voxel grid, as [`voxelise_scan`] does
/// one: the stations of a survey already registered to each other (one frame). The grid sees
/// the files in the order given.
pub fn voxelise_scans(
    paths: &[PathBuf],
    voxel: f64,
    max_voxels: usize,
    progress: &dyn Progress,
) -> Result<VoxelisedScan> {
    let mut grid = VoxelGrid::new(voxel).with_max_voxels(max_voxels);
    let single = paths.len() == 1;
    if !single {
        progress.start("read", total_hint(paths));
    }
    let (mut files, mut repairs) = (Vec::new(), Vec::new());
    for (i, path) in paths.iter().enumerate() {
        if !single {
            progress.note(&format!(
                "station {}/{}: {}",
                i + 1,
                paths.len(),
                path.display()
            ));
        }
        let (n, repair) = stream_file(path, voxel, single, &mut grid, progress)?;
        if n == 0 {
            return Err(Error::unusable(path, "the scan has no points"));
        }
        if let Some(r) = repair {
            repairs.push(if single {
                r
            } else {
                format!("{}: {r}", path.display())
            });
        }
        files.push((path.clone(), n));
    }
    progress.finish("read");
    Ok(VoxelisedScan {
        voxel: grid.cell(),
        cloud: grid.finish(),
        points_read: files.iter().map(|f| f.1).sum(),
        mesh_repair: (!repairs.is_empty()).then(|| repairs.join("; ")),
        files,
    })
}

/// Points the point-cloud files among `paths` say they hold, when every one says (headers
/// only: meshes and text formats are not read twice).
fn total_hint(paths: &[PathBuf]) -> Option<u64> {
    paths.iter().try_fold(0u64, |sum, p| {
        let n = match read::extension(p).as_str() {
            "las" | "laz" => match read::open_scan(p).ok()? {
                Scan::Points(src) => src.total_hint()?,
                Scan::Mesh(_) => return None,
            },
            "e57" => read::e57::e57_scans(p)
                .ok()?
                .iter()
                .map(|s| s.records)
                .sum(),
            _ => return None,
        };
        Some(sum + n)
    })
}

/// One file into `grid`: its points read (or sampled on a mesh) and a mesh's repair summary.
/// `start` starts the progress stage with the file's own point count.
fn stream_file(
    path: &Path,
    voxel: f64,
    start: bool,
    grid: &mut VoxelGrid,
    progress: &dyn Progress,
) -> Result<(u64, Option<String>)> {
    match read::open_scan(path)? {
        Scan::Points(mut src) => {
            if start {
                progress.start("read", src.total_hint());
            }
            let n = if rayon::current_num_threads() > 1 {
                stream_pipelined(src.as_mut(), grid, progress)?
            } else {
                stream_inline(src.as_mut(), grid, progress)?
            };
            Ok((n, None))
        }
        Scan::Mesh(m) => {
            let (mesh, stats) = crate::repair::repair(&m.mesh, &Default::default());
            if start {
                progress.start("read", None);
            }
            let mut chunk = PointChunk::default();
            let mut n = 0u64;
            for_mesh_samples(&mesh, voxel / 2.0, READ_CHUNK, &mut chunk, |c| {
                n += c.len() as u64;
                grid.add_chunk(c);
                progress.advance("read", c.len() as u64);
            });
            Ok((n, Some(stats.to_string())))
        }
    }
}

/// Reads and voxelises on the calling thread.
fn stream_inline(
    src: &mut dyn read::PointSource,
    grid: &mut VoxelGrid,
    progress: &dyn Progress,
) -> Result<u64> {
    let mut chunk = PointChunk::default();
    let mut total = 0u64;
    loop {
        chunk.clear();
        let n = src.read_chunk(READ_CHUNK, &mut chunk)?;
        if n == 0 {
            return Ok(total);
        }
        total += n as u64;
        grid.add_chunk(&chunk);
        progress.advance("read", n as u64);
    }
}

/// Reads on the calling thread while a scoped thread voxelises; buffers are recycled.
fn stream_pipelined(
    src: &mut dyn read::PointSource,
    grid: &mut VoxelGrid,
    progress: &dyn Progress,
) -> Result<u64> {
    let (full_tx, full_rx) = bounded::<PointChunk>(CHUNKS_IN_FLIGHT);
    let (empty_tx, empty_rx) = bounded::<PointChunk>(CHUNKS_IN_FLIGHT);
    std::thread::scope(|s| {
        s.spawn(move || {
            for chunk in full_rx {
                grid.add_chunk(&chunk);
                progress.advance("read", chunk.len() as u64);
                // The reader may have stopped; the buffer is then dropped.
                let _ = empty_tx.try_send(chunk);
            }
        });
        // `full_tx` moves into the reader and is dropped when it returns, which ends the voxel
        // loop before the scope joins it.
        read_chunks(src, full_tx, empty_rx)
    })
}

/// The reading half of [`stream_pipelined`]: fills recycled buffers and sends them on.
fn read_chunks(
    src: &mut dyn read::PointSource,
    full: Sender<PointChunk>,
    empty: Receiver<PointChunk>,
) -> Result<u64> {
    let mut total = 0u64;
    loop {
        let mut chunk = empty.try_recv().unwrap_or_default();
        chunk.clear();
        let n = src.read_chunk(READ_CHUNK, &mut chunk)?;
        if n == 0 {
            return Ok(total);
        }
        total += n as u64;
        if full.send(chunk).is_err() {
            return Err(Error::Usage("the voxel thread stopped early".into()));
        }
    }
}

/// Samples a mesh's triangles on a regular barycentric lattice at `spacing`, chunk by chunk:
/// deterministic, and dense enough that every voxel on the surface is hit.
fn for_mesh_samples(
    mesh: &Mesh,
    spacing: f64,
    chunk_len: usize,
    chunk: &mut PointChunk,
    mut emit: impl FnMut(&PointChunk),
) {
    chunk.clear();
    let tri = mesh.triangulated();
    for f in &tri.faces {
        let [a, b, c] = [0, 1, 2].map(|k| tri.positions[f.vertices[k] as usize]);
        let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
        let n = ((longest / spacing).ceil() as usize).clamp(1, 4096);
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                chunk.positions.push(a + (b - a) * s + (c - a) * t);
                if chunk.positions.len() >= chunk_len {
                    emit(chunk);
                    chunk.clear();
                }
            }
        }
    }
    if !chunk.is_empty() {
        emit(chunk);
        chunk.clear();
    }
}
