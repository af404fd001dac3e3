//! Scan cleaning: voxel downsampling, statistical outlier removal, normals.
//!
//! [`voxel::VoxelGrid`] is the streaming stage (fed chunk by chunk while the scan is read);
//! capped ([`VoxelGrid::with_max_voxels`]), it coarsens as it fills when the stages after it
//! would not fit the memory budget ([`resolution`]); [`clean`] runs the whole-cloud stages on
//! its output.

pub mod normals;
pub mod outliers;
pub mod resolution;
pub mod voxel;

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

/// Neighbours kept beyond the normals' own, for points beside removed ones.
const NEIGHBOUR_SPARE: usize = 2;

/// Outlier removal, then normals (and drops any stale normals first). Run after voxelisation.
pub fn clean(cloud: PointCloud, opts: &CleanOptions) -> (PointCloud, CleanStats) {
    let points_in = cloud.len();
    let mut cloud = cloud;
    cloud.normals.clear();
    // One neighbour search serves both stages: the normals' neighbourhoods are read from the
    // outlier search's lists (a few more than the normals need, so that a removed point or two
    // nearby still leaves enough).
    let keep_k = opts.normal_k.max(3) + NEIGHBOUR_SPARE;
    let (mut cloud, sor, kept) =
        outliers::remove_outliers_keeping_neighbours(cloud, opts.sor_k, opts.sor_sigma, keep_k);
    cloud.normals = match kept {
        Some(kept) => normals::estimate_normals_kept(&cloud.positions, opts.normal_k, &kept),
        None => normals::estimate_normals(&cloud.positions, opts.normal_k),
    }
    .normals;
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
    fn normals_from_the_outlier_search_equal_a_new_search_of_the_cleaned_cloud() {
        use rand::{rngs::SmallRng, Rng, SeedableRng};
        let mut rng = SmallRng::seed_from_u64(9);
        let mut pts = Vec::new();
        // A box corner (three faces) with noise, where plane fits straddle edges.
        for i in 0..60 {
            for j in 0..60 {
                let (a, b) = (i as f64 * 0.02, j as f64 * 0.02);
                let mut e = || rng.random_range(-0.002..0.002);
                pts.push(Point3::new(a, b, 0.0));
                pts.push(Point3::new(0.0, a, b));
                pts.push(Point3::new(a, 0.0, b));
                let n = pts.len();
                pts[n - 3].z += e();
                pts[n - 2].x += e();
                pts[n - 1].y += e();
            }
        }
        // Isolated points off the faces: removed.
        for _ in 0..60 {
            pts.push(Point3::new(
                rng.random_range(0.2..1.1),
                rng.random_range(0.2..1.1),
                rng.random_range(0.1..0.3),
            ));
        }
        let cloud = PointCloud {
            positions: pts,
            ..Default::default()
        };
        let opts = CleanOptions::default();
        let (c, s) = clean(cloud.clone(), &opts);
        assert!(s.removed_outliers >= 50, "removed {}", s.removed_outliers);
        let (plain, _) =
            outliers::remove_statistical_outliers(cloud.clone(), opts.sor_k, opts.sor_sigma);
        assert_eq!(plain.positions, c.positions);
        let fresh = normals::estimate_normals(&plain.positions, opts.normal_k);
        assert_eq!(fresh.normals, c.normals, "bit for bit");
        // An outlier search wider than the lists the normals want (and than the grid's k).
        let wide = outliers::remove_statistical_outliers(cloud.clone(), 40, 2.0);
        let (fused, o, _) =
            outliers::remove_outliers_keeping_neighbours(cloud.clone(), 40, 2.0, 18);
        assert_eq!((fused.positions, o), (wide.0.positions, wide.1));
        // The lists themselves, and the longer search for more neighbours than they hold.
        let (_, _, kept) =
            outliers::remove_outliers_keeping_neighbours(cloud, opts.sor_k, opts.sor_sigma, 18);
        let kept = kept.unwrap();
        let tree = crate::spatial::Knn::new(&plain.positions);
        for k in [16, 40] {
            for (i, p) in plain.positions.iter().enumerate().step_by(7) {
                let want: Vec<usize> = tree.nearest_k(p, k).into_iter().map(|x| x.0).collect();
                assert_eq!(
                    kept.kept_nearest(&plain.positions, i, k),
                    want,
                    "point {i}, k {k}"
                );
            }
        }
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
