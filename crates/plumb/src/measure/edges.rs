//! Observed edges: where a surface's points stop along a side, read from the points alone (kept
//! apart from the design-side and bounding-plane logic of the ends).

use super::MeasureOptions;
use crate::geom::Point2;

/// The end position from the points, with its standard uncertainty, when the end is observed:
/// the band extremes agree near the farthest one in enough end bands. Occlusion only shortens a
/// band, so the farthest agreeing bands are the edge and the others are shadows.
pub(super) fn observed_edge(
    pts: &[Point2<f64>],
    axis: usize,
    is_max: bool,
    bands: &[(f64, f64)],
    opts: &MeasureOptions,
) -> Option<(f64, f64)> {
    if bands.is_empty() {
        return None;
    }
    let other = 1 - axis;
    let sign = if is_max { 1.0 } else { -1.0 };
    let h = opts.spacing;
    let sparse = h > opts.sparse_ratio * opts.voxel;
    let mut extremes: Vec<f64> = Vec::with_capacity(bands.len());
    let mut xs: Vec<f64> = Vec::new();
    for &(lo, hi) in bands {
        xs.clear();
        xs.extend(
            pts.iter()
                .filter(|p| p[other] >= lo && p[other] < hi)
                .map(|p| sign * p[axis]),
        );
        if xs.len() < 2 {
            continue;
        }
        xs.sort_unstable_by(|a, b| b.total_cmp(a));
        // One stray point may not stretch a side: the farthest point counts when another
        // lies within one and a half cells of it (the next row), else the second-farthest does. (Always taking the
        // second-farthest drops the last row of cells, which on a scan sparser than the voxel
        // grid often holds a single point in the band: up to a cell short.)
        let row = if xs[0] - xs[1] <= 1.5 * h {
            &xs[..]
        } else {
            &xs[1..]
        };
        extremes.push(row[0] + last_row_gap(row, h, sparse));
    }
    let needed = (bands.len() as f64 * 0.25).ceil().max(1.0) as usize;
    // The farthest extreme that another lies within a cell of (when a quarter of the bands is
    // two or more): a band whose last point is a stray 3 cm out would otherwise anchor the
    // agreement window there and keep only the highest of the true extremes.
    let company = needed.min(2);
    let far = extremes
        .iter()
        .copied()
        .filter(|x| extremes.iter().filter(|y| (x - *y).abs() <= h).count() >= company)
        .fold(f64::NEG_INFINITY, f64::max);
    if !far.is_finite() {
        return None;
    }
    let tol = opts.agree_tol.min(0.02).max(1.5 * h);
    let agree: Vec<f64> = extremes
        .iter()
        .copied()
        .filter(|x| far - x <= tol && *x <= far)
        .collect();
    if agree.len() < needed {
        return None;
    }
    let mean = agree.iter().sum::<f64>() / agree.len() as f64;
    let sd = (agree.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / agree.len() as f64).sqrt();
    let pos = sign * mean;
    // The shortfall's spread is carried, not corrected: centroids up to half a cell inside;
    // raw samples anywhere within a spacing, and in step along the edge (one scan line ends
    // there for every band), so that averaging the bands does not shrink it.
    let gap_sd = if sparse { h / 12f64.sqrt() } else { h / 8.0 };
    let sigma = (gap_sd.powi(2) + sd * sd / agree.len() as f64).sqrt();
    Some((pos, sigma))
}

/// Expected distance from the last row of points to the edge. Each of the last row's k voxel
/// centroids lies up to half a cell inside the edge (the centre of the covered part), the
/// farthest of them h / 2(k+1) on average. A raw sample lies anywhere within a spacing of the
/// edge, half a spacing on average, however many share its scan line.
fn last_row_gap(row: &[f64], h: f64, sparse: bool) -> f64 {
    if sparse {
        return h / 2.0;
    }
    let k = row.iter().take_while(|&&x| row[0] - x <= h).count();
    h / (2.0 * (k as f64 + 1.0))
}

/// How far past an end the edge tests read, in point spacings: what lies there says whether
/// the points stopped ([`stops_at`], and `EndContext::runs_on` for the whole cloud).
pub(super) const EDGE_WINDOW_SPACINGS: f64 = 4.0;

/// True when the points stop at `at` (outward along `axis`) and resume only farther out: in a
/// quarter of the end bands or more some lie within four cells inside it, and in most of those
/// none lies between one and a half and four cells past it.
pub(super) fn stops_at(
    pts: &[Point2<f64>],
    axis: usize,
    is_max: bool,
    bands: &[(f64, f64)],
    at: f64,
    h: f64,
) -> bool {
    let other = 1 - axis;
    let sign = if is_max { 1.0 } else { -1.0 };
    let (mut near, mut stopped) = (0usize, 0usize);
    for &(lo, hi) in bands {
        let ds = || {
            pts.iter()
                .filter(move |p| p[other] >= lo && p[other] < hi)
                .map(move |p| sign * (p[axis] - at))
        };
        if ds().any(|d| (-EDGE_WINDOW_SPACINGS * h..=0.5 * h).contains(&d)) {
            near += 1;
            if !ds().any(|d| d > 1.5 * h && d <= EDGE_WINDOW_SPACINGS * h) {
                stopped += 1;
            }
        }
    }
    near as f64 >= 0.25 * bands.len() as f64 && stopped as f64 > 0.5 * near as f64
}
