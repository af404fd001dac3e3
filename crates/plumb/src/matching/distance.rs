//! The thesis distance of a surface and its points: truncated mean nearest-point distances
//! both ways (polygon samples → points, points → polygon).

use super::footprint::Footprint;
use crate::cloud::PointCloud;
use crate::geom::Point2;
use crate::spatial::CellGrid;

/// 2D grid of points in a surface's frame for truncated nearest-point queries.
struct PlaneGrid {
    grid: CellGrid<2, Vec<[f64; 3]>>,
}

impl PlaneGrid {
    fn new(pts: Vec<[f64; 3]>, cell: f64) -> Self {
        let mut min = [f64::INFINITY; 2];
        for p in &pts {
            for k in 0..2 {
                min[k] = min[k].min(p[k]);
            }
        }
        let mut grid = CellGrid::with_origin(cell, min);
        for p in pts {
            grid.push([p[0], p[1]], p);
        }
        PlaneGrid { grid }
    }

    /// Distance from (u, v, 0) to the nearest point, or `d_max` when none is nearer.
    fn nearest(&self, q: Point2<f64>, d_max: f64) -> f64 {
        let cell = self.grid.cell();
        let ci = self.grid.key([q.x, q.y]);
        let mut best = d_max * d_max;
        let rings = (d_max / cell).ceil() as i64 + 1;
        for k in 0..=rings {
            // Cells of ring k are at least (k - 1) cells away.
            let lower = ((k - 1).max(0) as f64) * cell;
            if lower * lower >= best {
                break;
            }
            for (c, pts) in self.grid.around(ci, k) {
                if (c[0] - ci[0]).abs() != k && (c[1] - ci[1]).abs() != k {
                    continue;
                }
                for p in pts {
                    let d2 = (p[0] - q.x).powi(2) + (p[1] - q.y).powi(2) + p[2] * p[2];
                    best = best.min(d2);
                }
            }
        }
        best.sqrt()
    }
}

/// Regular samples of the surface polygon, at most about 2000.
fn polygon_samples(f: &Footprint) -> Vec<Point2<f64>> {
    let step = (f.s.area.max(0.0) / 2000.0).sqrt().max(0.02);
    let mut out = Vec::new();
    let mut v = f.bbox[1][0] + step / 2.0;
    while v < f.bbox[1][1] {
        let mut u = f.bbox[0][0] + step / 2.0;
        while u < f.bbox[0][1] {
            let q = Point2::new(u, v);
            if f.distance_2d(&q) == 0.0 {
                out.push(q);
            }
            u += step;
        }
        v += step;
    }
    out
}

/// max(mean truncated distance samples → points, mean truncated distance points → polygon).
pub(super) fn thesis_distance(
    f: &Footprint,
    cloud: &PointCloud,
    points: &[u32],
    d_max: f64,
) -> f64 {
    let local: Vec<[f64; 3]> = points
        .iter()
        .filter_map(|&i| cloud.positions.get(i as usize))
        .map(|p| {
            let q = f.s.frame.to_2d(p);
            [q.x, q.y, f.s.frame.height(p)]
        })
        .collect();
    if local.is_empty() {
        return d_max;
    }
    let to_poly = local
        .iter()
        .map(|p| {
            (f.distance_2d(&Point2::new(p[0], p[1])).powi(2) + p[2] * p[2])
                .sqrt()
                .min(d_max)
        })
        .sum::<f64>()
        / local.len() as f64;
    let samples = polygon_samples(f);
    let grid = PlaneGrid::new(local, 0.1);
    let to_points = if samples.is_empty() {
        0.0
    } else {
        samples.iter().map(|q| grid.nearest(*q, d_max)).sum::<f64>() / samples.len() as f64
    };
    to_poly.max(to_points)
}
