//! Statistical outlier removal: drop points whose mean neighbour distance is unusually large.

use super::knn::Knn;
use crate::cloud::PointCloud;

/// What statistical outlier removal did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SorOutcome {
    /// Points removed.
    pub removed: usize,
    /// The mean-distance threshold used, metres.
    pub threshold_m: f64,
    /// Set when the filter refused to act (it would have kept under 10 % of the points).
    pub warning: Option<String>,
}

/// Removes points whose mean distance to their `k` nearest neighbours exceeds the global mean
/// plus `n_sigma` standard deviations, and twice the global mean. Refuses to keep fewer than
/// 10 % of the points.
///
/// The second condition matters on clean data: a mesh scan has no outliers, the spread of the
/// mean distances is tiny, and mean + 2σ would cut the points of every 5 cm strip and edge
/// (their neighbours lie on one side), exactly the faces that bound their neighbours.
pub fn remove_statistical_outliers(
    cloud: PointCloud,
    k: usize,
    n_sigma: f64,
) -> (PointCloud, SorOutcome) {
    let n = cloud.len();
    if n <= k.max(1) {
        return (cloud, SorOutcome::default());
    }
    let tree = Knn::new(&cloud.positions);
    // k + 1 because the query point is its own nearest neighbour.
    let mean_d: Vec<f64> = tree.map_self_knn(&cloud.positions, k + 1, |_, nb| mean_skip_first(nb));
    // Sequential sums: the threshold is the same for any thread count.
    let mean = mean_d.iter().sum::<f64>() / n as f64;
    let var = mean_d.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n as f64;
    let threshold = (mean + n_sigma * var.sqrt()).max(2.0 * mean);
    let keep: Vec<bool> = mean_d.iter().map(|&d| d <= threshold).collect();
    let kept = keep.iter().filter(|&&k| k).count();
    if kept * 10 < n {
        let warning = Some(format!(
            "outlier removal would keep only {kept} of {n} points; kept all (threshold {threshold:.4} m)"
        ));
        return (
            cloud,
            SorOutcome {
                removed: 0,
                threshold_m: threshold,
                warning,
            },
        );
    }
    let has_normals = cloud.normals.len() == n;
    let mut out = PointCloud {
        frame: cloud.frame,
        positions: Vec::with_capacity(kept),
        normals: Vec::new(),
    };
    for (i, p) in cloud.positions.iter().enumerate() {
        if keep[i] {
            out.positions.push(*p);
            if has_normals {
                out.normals.push(cloud.normals[i]);
            }
        }
    }
    (
        out,
        SorOutcome {
            removed: n - kept,
            threshold_m: threshold,
            warning: None,
        },
    )
}

/// Mean distance of a neighbour list without its first entry (the query point itself).
pub(crate) fn mean_skip_first(nb: &[(usize, f64)]) -> f64 {
    let s: f64 = nb.iter().skip(1).map(|x| x.1).sum();
    s / (nb.len().saturating_sub(1).max(1)) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point3;
    use rand::{rngs::SmallRng, Rng, SeedableRng};

    #[test]
    fn removes_injected_outliers_and_keeps_the_plane() {
        let mut rng = SmallRng::seed_from_u64(3);
        let mut pts = Vec::new();
        for i in 0..100 {
            for j in 0..100 {
                pts.push(Point3::new(
                    i as f64 * 0.02,
                    j as f64 * 0.02,
                    rng.random_range(-0.002..0.002),
                ));
            }
        }
        let plane = pts.len();
        for _ in 0..100 {
            pts.push(Point3::new(
                rng.random_range(0.0..2.0),
                rng.random_range(0.0..2.0),
                rng.random_range(0.3..1.5),
            ));
        }
        let (out, o) = remove_statistical_outliers(
            PointCloud {
                positions: pts,
                ..Default::default()
            },
            16,
            2.0,
        );
        assert!(o.warning.is_none());
        let kept_outliers = out.positions.iter().filter(|p| p.z > 0.1).count();
        let kept_plane = out.positions.iter().filter(|p| p.z.abs() < 0.01).count();
        assert!(kept_outliers <= 2, "kept {kept_outliers} outliers");
        assert!(
            kept_plane as f64 >= 0.99 * plane as f64,
            "kept {kept_plane} of {plane}"
        );
        assert_eq!(o.removed, plane + 100 - out.len());
    }

    #[test]
    fn tiny_cloud_is_left_alone() {
        let c = PointCloud {
            positions: vec![Point3::origin(); 5],
            ..Default::default()
        };
        let (out, o) = remove_statistical_outliers(c, 16, 2.0);
        assert_eq!(out.len(), 5);
        assert_eq!(o.removed, 0);
    }
}
