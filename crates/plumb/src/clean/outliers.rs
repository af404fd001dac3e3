//! Statistical outlier removal: drop points whose mean neighbour distance is unusually large.

use crate::cloud::PointCloud;
use crate::geom::Point3;
use crate::spatial::Knn;
use std::sync::atomic::{AtomicU32, Ordering};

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
    let (out, outcome, _) = remove_outliers_keeping_neighbours(cloud, k, n_sigma, 0);
    (out, outcome)
}

/// The neighbour lists one search over the whole cloud found, kept for the stages after
/// outlier removal (normals), which would otherwise search the cleaned cloud all over again.
pub(crate) struct Neighbours {
    /// The tree over the cloud before removal (original indices).
    pub tree: Knn,
    /// Entries per point in `ids`.
    pub per_point: usize,
    /// Each original point's nearest `per_point` points (itself first), original indices
    /// (`u32::MAX` past the end of a short list).
    pub ids: Vec<AtomicU32>,
    /// Index after removal of each original point (`u32::MAX`: removed).
    pub new_of: Vec<u32>,
    /// Original index of each kept point.
    pub old_of: Vec<u32>,
}

impl Neighbours {
    /// The `k` nearest kept points of kept point `i` (indices after removal, itself first),
    /// exactly as a search of the cleaned cloud would order them by `(distance², index)`:
    /// removal keeps the order of indices, so they are the first `k` kept entries of a long
    /// enough list of the whole cloud.
    pub fn kept_nearest(&self, positions: &[Point3<f64>], i: usize, k: usize) -> Vec<usize> {
        let Some(&old) = self.old_of.get(i) else {
            return Vec::new();
        };
        let base = old as usize * self.per_point;
        let list = self
            .ids
            .get(base..base + self.per_point)
            .unwrap_or_default();
        let mut out = self.first_kept(
            list.iter()
                .map(|a| a.load(Ordering::Relaxed))
                .take_while(|&j| j != u32::MAX)
                .map(|j| j as usize),
            k,
        );
        let whole = self.tree.len();
        let mut want = self.per_point * 2;
        // Too many removed nearby: a longer list from the same tree, until k kept are in it
        // (or the tree is exhausted).
        while out.len() < k && want / 2 < whole {
            let Some(p) = positions.get(i) else { break };
            out = self.first_kept(self.tree.nearest_k(p, want).into_iter().map(|x| x.0), k);
            want *= 2;
        }
        out
    }

    /// The first `k` of `original` (indices before removal) that were kept, as indices after.
    fn first_kept(&self, original: impl Iterator<Item = usize>, k: usize) -> Vec<usize> {
        original
            .filter_map(|j| self.new_of.get(j).copied())
            .filter(|&j| j != u32::MAX)
            .map(|j| j as usize)
            .take(k)
            .collect()
    }
}

/// [`remove_statistical_outliers`], keeping every point's `keep_k` nearest neighbours of the
/// search for the next stage (none for `keep_k` 0).
pub(crate) fn remove_outliers_keeping_neighbours(
    cloud: PointCloud,
    k: usize,
    n_sigma: f64,
    keep_k: usize,
) -> (PointCloud, SorOutcome, Option<Neighbours>) {
    let n = cloud.len();
    if n <= k.max(1) {
        return (cloud, SorOutcome::default(), None);
    }
    let tree = Knn::new(&cloud.positions);
    // k + 1 because the query point is its own nearest neighbour; the first k + 1 of a longer
    // list are exactly the k + 1 nearest.
    // Above the grid's k the tree answers instead: slower, but every list stays exact.
    let per_point = keep_k.max(k + 1);
    let ids: Vec<AtomicU32> = if keep_k > 0 {
        (0..n * per_point)
            .map(|_| AtomicU32::new(u32::MAX))
            .collect()
    } else {
        Vec::new()
    };
    let search_k = if keep_k > 0 { per_point } else { k + 1 };
    let mean_d: Vec<f64> = tree.map_self_knn(&cloud.positions, search_k, |i, nb| {
        if let Some(slots) = ids.get(i * per_point..(i + 1) * per_point) {
            for (slot, &(j, _)) in slots.iter().zip(nb) {
                slot.store(j as u32, Ordering::Relaxed);
            }
        }
        mean_skip_first(&nb[..nb.len().min(k + 1)])
    });
    // Sequential sums: the threshold is the same for any thread count.
    let mean = mean_d.iter().sum::<f64>() / n as f64;
    let var = mean_d.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n as f64;
    let threshold = (mean + n_sigma * var.sqrt()).max(2.0 * mean);
    let mut keep: Vec<bool> = mean_d.iter().map(|&d| d <= threshold).collect();
    let kept = keep.iter().filter(|&&k| k).count();
    let mut warning = None;
    if kept * 10 < n {
        warning = Some(format!(
            "outlier removal would keep only {kept} of {n} points; kept all (threshold {threshold:.4} m)"
        ));
        keep.iter_mut().for_each(|k| *k = true);
    }
    let has_normals = cloud.normals.len() == n;
    let mut out = PointCloud {
        frame: cloud.frame,
        positions: Vec::with_capacity(kept),
        normals: Vec::new(),
    };
    let mut new_of = vec![u32::MAX; n];
    let mut old_of = Vec::with_capacity(kept);
    for (i, p) in cloud.positions.iter().enumerate() {
        if keep[i] {
            new_of[i] = out.positions.len() as u32;
            old_of.push(i as u32);
            out.positions.push(*p);
            if has_normals {
                out.normals.push(cloud.normals[i]);
            }
        }
    }
    let removed = n - out.len();
    let neighbours = (keep_k > 0).then_some(Neighbours {
        tree,
        per_point,
        ids,
        new_of,
        old_of,
    });
    (
        out,
        SorOutcome {
            removed,
            threshold_m: threshold,
            warning,
        },
        neighbours,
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
