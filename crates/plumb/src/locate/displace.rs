//! Surfaces moved with their elements, and the level faces (ledges) that follow a moved
//! element standing on their edge.

use super::ElementShift;
use crate::design::Surface;
use crate::geom::{is_level, polygon_distance, Point3, Vector3};

/// The surfaces moved with their elements (frames and centroids translated; polygons, which
/// live in the frame, unchanged); a slab's level face that a moved element stands on, with
/// nothing bounding it on the far side, follows that element (a ledge outside a moved wall).
pub fn displaced(surfaces: &[Surface], shifts: &[ElementShift]) -> Vec<Surface> {
    surfaces
        .iter()
        .zip(surface_moves(surfaces, shifts))
        .map(|(s, m)| {
            let mut d = s.clone();
            d.frame.origin += m;
            d.centroid += m;
            d
        })
        .collect()
}

/// Each surface's translation: its element's, except that a level face of an element that
/// stayed in plan (a slab that grew) follows an element standing on one of its edges, across
/// that edge, when nothing else bounds it on the far side. The slab's ledge outside an end
/// wall that moved with its bay lies outside the moved wall, not under the floor the wall
/// left; a floor, bounded by walls on both sides, grows instead.
fn surface_moves(surfaces: &[Surface], shifts: &[ElementShift]) -> Vec<Vector3<f64>> {
    const ON: f64 = 0.01;
    let shift_of = |e: usize| shifts.get(e).map_or_else(Vector3::zeros, |s| s.shift);
    let in_plan = |e: usize| shift_of(e).xy().norm() > 0.0;
    // Nothing moved in plan (the usual check): every face is where its element is.
    if !shifts.iter().any(|s| s.shift.xy().norm() > 0.0) {
        return surfaces.iter().map(|s| shift_of(s.element)).collect();
    }
    let upright: Vec<&Surface> = surfaces
        .iter()
        .filter(|f| f.frame.normal.z.abs() < 0.2)
        .collect();
    surfaces
        .iter()
        .map(|s| {
            let own = shift_of(s.element);
            if in_plan(s.element) || !is_level(&s.frame.normal) {
                return own;
            }
            let Some(ring) = s.rings.first() else {
                return own;
            };
            let edges: Vec<(Point3<f64>, Point3<f64>)> = (0..ring.len())
                .map(|k| {
                    (
                        s.frame.to_3d(&ring[k]),
                        s.frame.to_3d(&ring[(k + 1) % ring.len()]),
                    )
                })
                .collect();
            let stands_on = |f: &Surface| {
                f.element != s.element
                    && edges.iter().any(|(p0, p1)| {
                        f.frame.height(p0).abs() <= ON
                            && f.frame.height(p1).abs() <= ON
                            && polygon_distance(&f.rings, &f.frame.to_2d(&nalgebra::center(p0, p1)))
                                <= ON
                    })
            };
            // Only faces that a moved element stands on can follow one.
            if !upright.iter().any(|f| in_plan(f.element) && stands_on(f)) {
                return own;
            }
            // Upright faces of other elements standing on an edge of this face.
            let touching: Vec<&Surface> =
                upright.iter().copied().filter(|f| stands_on(f)).collect();
            let mut m = own;
            let mut done: Vec<Vector3<f64>> = Vec::new();
            for f in &touching {
                let axis = f.frame.normal.into_inner();
                if done.iter().any(|d| d.dot(&axis).abs() > 0.9) {
                    continue;
                }
                done.push(axis);
                let group: Vec<&&Surface> = touching
                    .iter()
                    .filter(|g| g.frame.normal.dot(&axis).abs() > 0.9)
                    .collect();
                // Faces on two planes across this direction bound the face on both sides.
                let at = |g: &Surface| g.frame.origin.coords.dot(&axis);
                if group.iter().any(|g| (at(g) - at(f)).abs() > 2.0 * ON) {
                    continue;
                }
                let along: Vec<f64> = group
                    .iter()
                    .map(|g| shift_of(g.element).dot(&axis))
                    .collect();
                if along.iter().all(|a| (a - along[0]).abs() <= 2.0 * ON) {
                    m += axis * along[0];
                }
            }
            m
        })
        .collect()
}
