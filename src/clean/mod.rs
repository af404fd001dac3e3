//! Scan cleaning: voxel downsampling, statistical outlier removal, normals.
//!
//! [`voxel::VoxelGrid`] is the streaming stage (fed chunk by chunk while the scan is read);
//! [`clean`] runs the whole-cloud stages on its output.

mod grid;
pub mod knn;
pub mod normals;
pub mod outliers;
pub mod voxel;

pub use knn::Knn;
pub use voxel::VoxelGrid;

use crate::cloud::PointCloud;
use serde::Serialize;

/// Cleaning parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CleanOptions {
    /// Voxel edge, metres (used by the caller's [`VoxelGrid`]).
    pub voxel: f64,
    /// Neighbours for statistical outlier removal.
    pub sor_k: usize,
    /// Standard deviations above the mean neighbour distance that mark an outlier.
    pub sor_sigma: f64,
    /// Neighbours for normal estimation.
    pub normal_k: usize,
}

impl Default for CleanOptions {
    fn default() -> Self {
        CleanOptions {
            voxel: 0.02,
            sor_k: 16,
            sor_sigma: 2.0,
            normal_k: 16,
        }
    }
}

/// What cleaning removed, by cause.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CleanStats {
    /// Points entering [`clean`].
    pub points_in: usize,
    /// Points removed as statistical outliers.
    pub removed_outliers: usize,
    /// Points left.
    pub points_out: usize,
    /// Outlier threshold on mean neighbour distance, metres.
    pub sor_threshold_m: f64,
    /// Warnings (e.g. outlier removal refused to act).
    pub warnings: Vec<String>,
}

/// Outlier removal, then normals (and drops any stale normals first). Run after voxelisation.
pub fn clean(cloud: PointCloud, opts: &CleanOptions) -> (PointCloud, CleanStats) {
    let points_in = cloud.len();
    let mut cloud = cloud;
    cloud.normals.clear();
    let (mut cloud, sor) = outliers::remove_statistical_outliers(cloud, opts.sor_k, opts.sor_sigma);
    cloud.normals = normals::estimate_normals(&cloud.positions, opts.normal_k).normals;
    let stats = CleanStats {
        points_in,
        removed_outliers: sor.removed,
        points_out: cloud.len(),
        sor_threshold_m: sor.threshold_m,
        warnings: sor.warning.into_iter().collect(),
    };
    (cloud, stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::PointChunk;
    use crate::geom::Point3;

    #[test]
    fn voxel_then_clean_pipeline() {
        let mut chunk = PointChunk::default();
        for i in 0..200 {
            for j in 0..200 {
                chunk.positions.push(Point3::new(
                    6.0e5 + i as f64 * 0.01,
                    4.1e6 + j as f64 * 0.01,
                    50.0,
                ));
            }
        }
        chunk
            .positions
            .push(Point3::new(6.0e5 + 1.0, 4.1e6 + 1.0, 52.0));
        let mut g = VoxelGrid::new(0.02);
        g.add_chunk(&chunk);
        let (c, s) = clean(g.finish(), &CleanOptions::default());
        assert_eq!(s.points_in, 100 * 100 + 1);
        assert_eq!(s.removed_outliers, 1);
        assert_eq!(c.normals.len(), c.len());
        assert!(c.normals.iter().all(|n| n.z.abs() > 0.999));
    }

    #[test]
    fn clean_is_identical_for_any_thread_count() {
        let mut g = VoxelGrid::new(0.02);
        let mut chunk = PointChunk::default();
        for i in 0..20_000 {
            let t = i as f64;
            chunk.positions.push(Point3::new(
                (t * 0.013).sin() * 2.0,
                (t * 0.007).cos() * 3.0,
                (t * 0.0003).sin(),
            ));
        }
        g.add_chunk(&chunk);
        let cloud = g.finish();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| clean(cloud.clone(), &CleanOptions::default()))
        };
        let ((a, sa), (b, sb)) = (run(1), run(3));
        assert_eq!(sa, sb);
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.normals, b.normals);
    }
}
