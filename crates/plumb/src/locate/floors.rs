//! Heights of elements that their faces cannot tell (vertical faces only): the floor the scan
//! shows under the element's foot, with the underside of the slab it stands on.

use super::{ElementShift, LocateOptions};
use crate::cloud::PointCloud;
use crate::design::Surface;
use crate::geom::{faces_down, faces_up, Point3};
use crate::spatial::CellGrid;

const TOUCH: f64 = 0.02;
const CELL: f64 = 0.25;
const BIN: f64 = 0.01;

/// Elements whose faces do not pin their height (a column or wall has vertical faces only;
/// its top is hidden or unseen) stand on the floor under their foot: on a storey above one
/// built taller they stand as raised as that floor. Located in place instead, a column that is
/// also taller reaches above its design outline by both amounts, and its top is handed to the
/// raised beams beside it. The floor's height is read off the scan's up-facing points around
/// the foot, where the design has another element's up-facing face.
pub(super) fn with_floors_under(
    per: &[Vec<&Surface>],
    cloud: &PointCloud,
    mut shifts: Vec<ElementShift>,
    opts: &LocateOptions,
) -> Vec<ElementShift> {
    if cloud.normals.len() != cloud.len() || opts.max_vertical <= 0.0 {
        return shifts;
    }
    let mut floor: CellGrid<2, Vec<Point3<f64>>> = CellGrid::new(CELL);
    for (p, n) in cloud.positions.iter().zip(&cloud.normals) {
        if faces_up(n) {
            floor.push([p.x, p.y], *p);
        }
    }
    for (e, ss) in per.iter().enumerate() {
        let area: f64 = ss.iter().map(|s| s.area).sum();
        let up: f64 = ss.iter().map(|s| s.area * s.frame.normal.z.powi(2)).sum();
        if !(area > 0.0 && up < 0.05 * area) || shifts.get(e).is_none_or(|sh| sh.shift.z != 0.0) {
            continue;
        }
        let Some(dz) = floor_rise(per, e, ss, &floor, opts) else {
            continue;
        };
        // Within a couple of bins of the design floor: standing where designed.
        if dz.abs() > 2.0 * BIN {
            shifts[e].shift.z = dz;
        }
    }
    shifts
}

/// How far the floor under element `e`'s foot stands above the foot's design height, from the
/// up-facing points in `floor`; `None` when no other element's face supports the foot or too
/// few points show a floor.
fn floor_rise(
    per: &[Vec<&Surface>],
    e: usize,
    ss: &[&Surface],
    floor: &CellGrid<2, Vec<Point3<f64>>>,
    opts: &LocateOptions,
) -> Option<f64> {
    let (z0, foot) = foot_of(ss);
    let supports = supports_under(per, e, z0, &foot);
    if supports.is_empty() {
        return None;
    }
    let hist = floor_histogram(floor, &foot, &supports, z0, opts);
    let nb = hist.len();
    let score = |b: usize| {
        hist[b.saturating_sub(1)..(b + 2).min(nb)]
            .iter()
            .sum::<usize>()
    };
    if (0..nb).map(score).max().unwrap_or(0) < 20 {
        return None;
    }
    // A floor that is a slab's top comes with the slab's underside one thickness lower
    // (the ceiling of the storey below, whose normals need not point down): the pair
    // is scored together, so neither that ceiling nor a low box top passes for the floor.
    let thickness = slab_thickness(per, &supports, z0);
    let below = thickness.map(|t| (t / BIN).round() as usize);
    let pair = |b: usize| score(b) + below.and_then(|k| b.checked_sub(k)).map_or(0, score);
    // The best pair, the nearest the design floor among ties.
    let best = (0..nb).max_by_key(|&b| (pair(b), std::cmp::Reverse(b.abs_diff(nb / 2))))?;
    Some((best as f64 + 0.5) * BIN - opts.max_vertical)
}

/// The element's lowest design height and its polygon corners within `TOUCH` of it.
fn foot_of(ss: &[&Surface]) -> (f64, Vec<Point3<f64>>) {
    let pts: Vec<Point3<f64>> = ss
        .iter()
        .flat_map(|s| s.rings.iter().flatten().map(|q| s.frame.to_3d(q)))
        .collect();
    let z0 = pts.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let foot: Vec<Point3<f64>> = pts.into_iter().filter(|p| p.z <= z0 + TOUCH).collect();
    (z0, foot)
}

/// Up-facing faces of other elements at the foot's height that a foot corner lies on, and
/// that are a floor to it: larger than the foot's plan box. A wall's top strip beside a beam
/// is no floor the beam stands on, and the horizontal points over it (the slab's underside a
/// beam's depth higher) are no floor raised.
fn supports_under<'a>(
    per: &[Vec<&'a Surface>],
    e: usize,
    z0: f64,
    foot: &[Point3<f64>],
) -> Vec<&'a Surface> {
    let span = |k: usize| {
        let v = foot.iter().map(|p| p[k]);
        v.clone().fold(f64::NEG_INFINITY, f64::max) - v.fold(f64::INFINITY, f64::min)
    };
    let footprint = span(0) * span(1);
    per.iter()
        .enumerate()
        .filter(|(o, _)| *o != e)
        .flat_map(|(_, os)| os.iter().copied())
        .filter(|s| {
            faces_up(&s.frame.normal)
                && s.area > footprint
                && (s.frame.origin.z - z0).abs() <= TOUCH
                && foot
                    .iter()
                    .any(|p| crate::geom::polygon_distance(&s.rings, &s.frame.to_2d(p)) <= TOUCH)
        })
        .collect()
}

/// Histogram by height (bins of `BIN` over ±`max_vertical` about `z0`) of the up-facing
/// points near the foot that lie over a support.
fn floor_histogram(
    floor: &CellGrid<2, Vec<Point3<f64>>>,
    foot: &[Point3<f64>],
    supports: &[&Surface],
    z0: f64,
    opts: &LocateOptions,
) -> Vec<usize> {
    // Only points over the floor it stands on: the ground outside a corner column is
    // no floor of its.
    let over_support = |x: f64, y: f64| {
        supports.iter().any(|s| {
            let q = s.frame.to_2d(&Point3::new(x, y, s.frame.origin.z));
            crate::geom::polygon_distance(&s.rings, &q) <= TOUCH
        })
    };
    // Up-facing points within a cell or two of the foot, within the vertical reach.
    let (mut lo, mut hi) = ([i64::MAX; 2], [i64::MIN; 2]);
    for p in foot {
        let k = floor.key([p.x, p.y]);
        for a in 0..2 {
            lo[a] = lo[a].min(k[a] - 1);
            hi[a] = hi[a].max(k[a] + 1);
        }
    }
    let nb = (2.0 * opts.max_vertical / BIN).ceil() as usize + 1;
    let mut hist = vec![0usize; nb];
    for (_, pts) in floor.block(lo, hi) {
        for p in pts {
            let h = p.z - z0 + opts.max_vertical;
            if (0.0..2.0 * opts.max_vertical).contains(&h) && over_support(p.x, p.y) {
                hist[((h / BIN) as usize).min(nb - 1)] += 1;
            }
        }
    }
    hist
}

/// The thinnest slab among the supports' elements: the distance from `z0` down to its
/// nearest down-facing face below the foot.
fn slab_thickness(per: &[Vec<&Surface>], supports: &[&Surface], z0: f64) -> Option<f64> {
    supports
        .iter()
        .filter_map(|s| {
            per.get(s.element)?
                .iter()
                .filter(|d| faces_down(&d.frame.normal) && d.frame.origin.z < z0 - TOUCH)
                .map(|d| z0 - d.frame.origin.z)
                .min_by(f64::total_cmp)
        })
        .min_by(f64::total_cmp)
}
