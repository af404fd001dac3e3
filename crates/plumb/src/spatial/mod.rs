//! Spatial indexes, one home for every stage: no stage keeps a grid or tree of its own.
//!
//! - [`CellGrid`]: the sparse cell grid (2D or 3D) that stages bucket points, normals or
//!   heights in;
//! - [`PackedGrid`]: points sorted by cell for fixed-radius queries (region growing);
//! - [`Knn`]: the k-d tree for k-nearest and nearest-within queries (cleaning, normals, ICP),
//!   with a cell-block shortcut for whole-cloud k-NN;
//! - `Occupancy` (crate-internal): which cells hold a scanned sheet of which direction (open-side tests);
//! - [`BoxTree`]: a bounding-volume hierarchy over element and face boxes (design preparation).
//!
//! Every answer is exact and deterministic: each index is tested against brute force.

mod boxtree;
mod cells;
mod kdtree;
mod knn_block;
mod occupancy;
mod packed;

pub use boxtree::{max_dot, min_dot, BoxTree};
pub use cells::CellGrid;
pub use kdtree::Knn;
pub(crate) use occupancy::{quantise, Occupancy};
pub use packed::PackedGrid;
