//! The working resolution: the voxel size the check works at, chosen so that its working set
//! fits a memory budget whatever the scan's density and extent.
//!
//! The stages after the voxel grid (outlier removal, normals, registration, segmentation,
//! locate, matching, measurement, the heat map) each hold a few arrays per point, so their
//! joint peak grows with the points the grid leaves. The streaming grid is therefore capped at
//! the points those stages can hold ([`crate::clean::VoxelGrid::with_max_voxels`]): a site
//! denser or larger than the budget allows streams in at a coarser voxel, coarsening as it
//! fills, and the report says which.

use serde::Serialize;

/// Peak memory of the whole check per point the grid leaves, bytes: peak RSS over points used,
/// measured on the road pair's mesh scan (880 MB over 3.1 M points at 4 cm after the grid, the
/// design of 7,505 surfaces included; 1.21 GB over 4.0 M before the cap), rounded up. The
/// grid itself, while it fills, needs at most about 200 bytes a voxel (40-byte slots in tables
/// at most half full, and the moments a table grows or the grid coarsens).
pub const BYTES_PER_POINT: u64 = 320;

/// The resolution chosen, as the report records it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct WorkingResolution {
    /// The voxel asked for (`--voxel`), metres.
    pub requested_voxel_m: f64,
    /// The memory budget (`--memory`), MiB.
    pub memory_budget_mib: u64,
    /// Most points the budget allows the grid to leave.
    pub max_points: u64,
    /// The voxel the check worked at, metres: the one asked for, or a coarser one when the
    /// scan at that voxel would not fit the budget.
    pub voxel_m: f64,
    /// Points the grid left at that voxel.
    pub points: u64,
}

impl WorkingResolution {
    /// What a grid capped for `budget_bytes` made of `requested_voxel`: `points` at `voxel`.
    pub fn new(requested_voxel: f64, budget_bytes: u64, voxel: f64, points: u64) -> Self {
        WorkingResolution {
            requested_voxel_m: requested_voxel,
            memory_budget_mib: budget_bytes >> 20,
            max_points: max_points(budget_bytes),
            voxel_m: voxel,
            points,
        }
    }

    /// True when the budget made the working voxel coarser than the one asked for.
    pub fn coarsened(&self) -> bool {
        self.voxel_m > self.requested_voxel_m
    }
}

/// Most points the check may work with within `budget_bytes`.
pub fn max_points(budget_bytes: u64) -> u64 {
    (budget_bytes / BYTES_PER_POINT).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_is_spent_per_point() {
        assert_eq!(max_points(1 << 30), (1 << 30) / BYTES_PER_POINT);
        assert_eq!(max_points(0), 1);
        let r = WorkingResolution::new(0.02, 1 << 30, 0.031, 3_000_000);
        assert!(r.coarsened() && r.memory_budget_mib == 1024);
        assert!(!WorkingResolution::new(0.02, 1 << 30, 0.02, 10).coarsened());
    }
}
