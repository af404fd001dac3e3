//! Estimates direct matching works from: each element's displacement from the faces regions
//! matched, and the cloud's typical point spacing.

use super::footprint::Footprint;
use super::SurfaceMatch;
use crate::cloud::PointCloud;
use crate::geom::Vector3;
use crate::spatial::CellGrid;
use nalgebra::Matrix3;
use std::collections::HashMap;

/// Each element's displacement from its design position, from the surfaces regions matched:
/// least squares over `n_s · d = median height of s's points above its design plane`, weighted
/// by point count; directions no matched face constrains stay at zero (a small ridge term).
pub(super) fn element_displacements(
    feet: &[Footprint],
    cloud: &PointCloud,
    per_surface: &[Option<SurfaceMatch>],
) -> HashMap<usize, (Vector3<f64>, Matrix3<f64>)> {
    let mut systems: HashMap<usize, (Matrix3<f64>, Vector3<f64>)> = HashMap::new();
    for (f, m) in feet.iter().zip(per_surface) {
        let Some(m) = m else { continue };
        let mut h: Vec<f64> = m
            .points
            .iter()
            .filter_map(|&i| cloud.positions.get(i as usize))
            .map(|p| f.s.frame.height(p))
            .collect();
        if h.is_empty() {
            continue;
        }
        h.sort_by(f64::total_cmp);
        let med = h[h.len() / 2];
        let w = (h.len() as f64).min(1000.0);
        let n = f.s.frame.normal.into_inner();
        let e = systems
            .entry(f.s.element)
            .or_insert((Matrix3::zeros(), Vector3::zeros()));
        e.0 += n * n.transpose() * w;
        e.1 += n * (med * w);
    }
    systems
        .into_iter()
        .filter_map(|(el, (a, b))| {
            let tr = a.trace().max(1e-9);
            let d = (a + Matrix3::identity() * (1e-3 * tr)).try_inverse()? * b;
            // The normal matrix scaled to unit trace: nᵀ·m·n says how well direction n is pinned.
            Some((el, (d, a / tr)))
        })
        .collect()
}

/// Typical point spacing: the cloud's voxel size, estimated from a sample of nearest-neighbour
/// distances (the median, so outliers do not count).
pub(super) fn mean_spacing(cloud: &PointCloud) -> f64 {
    const CELL: f64 = 0.1;
    let mut grid: CellGrid<3, Vec<u32>> = CellGrid::new(CELL);
    for (i, p) in cloud.positions.iter().enumerate() {
        grid.push(p.coords.into(), i as u32);
    }
    let step = (cloud.len() / 2000).max(1);
    let mut d: Vec<f64> = (0..cloud.len())
        .step_by(step)
        .filter_map(|i| {
            let p = &cloud.positions[i];
            let mut best = f64::INFINITY;
            for (_, ids) in grid.around(grid.key(p.coords.into()), 1) {
                for &j in ids {
                    if j as usize != i {
                        best = best.min((cloud.positions[j as usize] - p).norm());
                    }
                }
            }
            best.is_finite().then_some(best)
        })
        .collect();
    if d.is_empty() {
        return 0.02;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2].max(1e-3)
}
