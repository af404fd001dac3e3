//! What the stations see of each design surface: the points on it and the share of its area
//! they cover, so that a survey can be planned before anyone goes to site and a check judged
//! against what the scan could show.

use super::{SimScan, SRC_GROUND, SRC_OUTLIER};
use plumb::design::Surface;
use plumb::geom::point_in_surface;
use plumb::geom::{Point2, Point3};
use rayon::prelude::*;
use std::collections::HashSet;

/// A return counts as on a surface within this distance of its plane, metres: the exact hit lies
/// on a triangle, so only rounding separates it from the surface's plane.
const ON_PLANE_M: f64 = 1e-4;

/// What the stations see of one design surface.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SurfaceSeen {
    /// The design surface's id (`element:index`).
    pub id: String,
    /// Design side lengths, metres.
    pub design_dims_m: [f64; 2],
    /// Returns on the surface (outliers not counted).
    pub points: usize,
    /// Share of the surface's cells (of `cell_m`) that hold a return, 0..1.
    pub seen_share: f64,
    /// Whether the surface's element is built (not deleted).
    pub built: bool,
    /// Side lengths as built, metres (null when not built).
    pub built_dims_m: Option<[f64; 2]>,
    /// The move its element is built with, metres; omitted when not moved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub moved_m: Option<[f64; 3]>,
}

/// The surface of `surfaces` (all of one element, by index) that the exact return `p` lies on.
fn surface_at(p: &Point3<f64>, of_element: &[usize], surfaces: &[Surface]) -> Option<usize> {
    of_element.iter().copied().find(|&i| {
        let s = &surfaces[i];
        s.frame.height(p).abs() <= ON_PLANE_M && point_in_surface(&s.rings, &s.frame.to_2d(p))
    })
}

/// Per design surface: its returns and the share of its `cell_m` cells they cover. The exact
/// returns are in the design frame; the surfaces are taken as built exactly as designed (see
/// [`super::edits::AsBuilt::annotate`] for a scan of edits).
pub fn surface_truth(
    scan: &SimScan,
    surfaces: &[Surface],
    elements: usize,
    cell_m: f64,
) -> Vec<SurfaceSeen> {
    let mut by_element = vec![Vec::new(); elements];
    for (i, s) in surfaces.iter().enumerate() {
        if let Some(v) = by_element.get_mut(s.element) {
            v.push(i);
        }
    }
    let cell = |q: Point2<f64>| ((q.x / cell_m).floor() as i64, (q.y / cell_m).floor() as i64);
    let on: Vec<Option<(usize, (i64, i64))>> = (scan.exact.par_iter().zip(&scan.source))
        .map(|(p, &src)| {
            if src == SRC_OUTLIER || src == SRC_GROUND {
                return None;
            }
            let i = surface_at(p, by_element.get(src as usize)?, surfaces)?;
            Some((i, cell(surfaces[i].frame.to_2d(p))))
        })
        .collect();
    let mut cells = vec![HashSet::new(); surfaces.len()];
    let mut points = vec![0usize; surfaces.len()];
    for (i, c) in on.into_iter().flatten() {
        cells[i].insert(c);
        points[i] += 1;
    }
    surfaces
        .iter()
        .zip(cells.iter().zip(points))
        .map(|(s, (seen, points))| SurfaceSeen {
            id: s.id.clone(),
            design_dims_m: s.dims(),
            points,
            seen_share: seen_share(s, seen, cell_m),
            built: true,
            built_dims_m: Some(s.dims()),
            moved_m: None,
        })
        .collect()
}

/// Seen cells over the cells whose centre lies inside the surface (a surface smaller than one
/// cell counts as one cell).
fn seen_share(s: &Surface, seen: &HashSet<(i64, i64)>, cell_m: f64) -> f64 {
    let [[u0, u1], [v0, v1]] = s.extent;
    let (i0, i1) = ((u0 / cell_m).floor() as i64, (u1 / cell_m).floor() as i64);
    let (j0, j1) = ((v0 / cell_m).floor() as i64, (v1 / cell_m).floor() as i64);
    let mut inside = 0usize;
    let mut hit = 0usize;
    for i in i0..=i1 {
        for j in j0..=j1 {
            let c = Point2::new((i as f64 + 0.5) * cell_m, (j as f64 + 0.5) * cell_m);
            if point_in_surface(&s.rings, &c) {
                inside += 1;
                hit += usize::from(seen.contains(&(i, j)));
            }
        }
    }
    if inside == 0 {
        return if seen.is_empty() { 0.0 } else { 1.0 };
    }
    hit as f64 / inside as f64
}
