//! Which kind of dimension each surface side is, from the geometry alone: a vertical axis
//! measures a height, a horizontal one a plan dimension; on a room face (interior zone) the
//! same sides are clear dimensions; on the reveal of an opening the side along the opening is
//! the opening's width or height.

use super::rules::SideKind;
use crate::design::{Surface, ZoneKind};
use crate::geom::Point2;

/// |cos| below which two directions count as perpendicular (about 84°).
const PERPENDICULAR: f64 = 0.1;
/// A reveal lies within this distance of its host face's plane (deepest wall or slab).
const MAX_REVEAL_DEPTH_M: f64 = 1.0;
/// A side whose direction has |z| above this (within about 45° of vertical) measures a height;
/// below it, a plan dimension. Box faces have axes exactly vertical or horizontal; the 45°
/// split gives a sloped roof's rise-direction side to whichever it is closer to. This is a
/// test on a side's direction, not on a face's normal ("level" is [`crate::geom::LEVEL_COS`]).
const VERTICAL_AXIS_Z: f64 = 0.7;
/// How far a reveal's centroid may lie outside its hole's bounding box and still line it,
/// metres: frames and sills put the reveal face a few centimetres beyond the hole's outline.
const REVEAL_MARGIN_M: f64 = 0.05;

/// The kind of each of the two sides (`u`, `v`) of every surface.
pub fn side_kinds(surfaces: &[Surface]) -> Vec<[SideKind; 2]> {
    surfaces
        .iter()
        .map(|s| {
            let host = reveal_host(s, surfaces);
            [s.frame.u, s.frame.v].map(|axis| {
                if let Some(h) = host {
                    // Along the host face: the opening's width (or height); across it the
                    // reveal's depth, an ordinary dimension of the element.
                    if axis.dot(&h.frame.normal).abs() < PERPENDICULAR {
                        return SideKind::Opening;
                    }
                }
                let vertical = axis.z.abs() > VERTICAL_AXIS_Z;
                let room = s.zone_kind == Some(ZoneKind::Interior);
                match (vertical, room) {
                    (true, false) => SideKind::Elevation,
                    (true, true) => SideKind::ClearElevation,
                    (false, false) => SideKind::Plan,
                    (false, true) => SideKind::ClearPlan,
                }
            })
        })
        .collect()
}

/// The face of the same element whose hole this surface lines, if it is a reveal: a surface
/// perpendicular to that face, close behind it, whose centroid projects into the hole.
fn reveal_host<'a>(s: &Surface, surfaces: &'a [Surface]) -> Option<&'a Surface> {
    surfaces.iter().find(|t| {
        t.element == s.element
            && t.rings.len() > 1
            && s.frame.normal.dot(&t.frame.normal).abs() < PERPENDICULAR
            && t.frame.height(&s.centroid).abs() < MAX_REVEAL_DEPTH_M
            && {
                let c = t.frame.to_2d(&s.centroid);
                t.rings
                    .iter()
                    .skip(1)
                    .any(|hole| in_box(hole, c, REVEAL_MARGIN_M))
            }
    })
}

fn in_box(ring: &[Point2<f64>], c: Point2<f64>, margin: f64) -> bool {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in ring {
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    c.x >= lo[0] - margin && c.x <= hi[0] + margin && c.y >= lo[1] - margin && c.y <= hi[1] + margin
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{PlaneFrame, Point3, UnitVector3, Vector3};

    fn surface(
        element: usize,
        origin: [f64; 3],
        n: [f64; 3],
        rings: Vec<Vec<[f64; 2]>>,
    ) -> Surface {
        let frame = PlaneFrame::with_surface_axes(
            Point3::from(origin),
            UnitVector3::new_normalize(Vector3::from(n)),
        );
        let rings: Vec<Vec<Point2<f64>>> = rings
            .into_iter()
            .map(|r| r.into_iter().map(|[x, y]| Point2::new(x, y)).collect())
            .collect();
        let c = {
            let r = &rings[0];
            let (sx, sy) = r.iter().fold((0.0, 0.0), |a, p| (a.0 + p.x, a.1 + p.y));
            frame.to_3d(&Point2::new(sx / r.len() as f64, sy / r.len() as f64))
        };
        Surface {
            id: format!("e{element}"),
            element,
            frame,
            rings,
            centroid: c,
            area: 1.0,
            extent: [[0.0, 1.0], [0.0, 1.0]],
            zone: None,
            zone_kind: None,
        }
    }

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
        vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    }

    #[test]
    fn kinds_from_axes_zones_and_reveals() {
        // A 5 x 3 m wall facing -y with a 1 x 1.2 m window hole; its bottom reveal (facing up,
        // 0.25 m deep) and side reveal (facing +x); a slab top; an interior wall face.
        let wall = surface(
            0,
            [0.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            vec![rect(0.0, 0.0, 5.0, 3.0), rect(2.0, 1.0, 3.0, 2.2)],
        );
        // The wall frame's u runs along +x or -x depending on the normal; place the reveals
        // at the hole's position in 3D.
        let hole_mid = wall.frame.to_3d(&Point2::new(2.5, 1.6));
        let sill = surface(
            0,
            [hole_mid.x, 0.125, 1.0],
            [0.0, 0.0, 1.0],
            vec![rect(-0.5, -0.125, 0.5, 0.125)],
        );
        let jamb = surface(
            0,
            [hole_mid.x + 0.5, 0.125, 1.6],
            [1.0, 0.0, 0.0],
            vec![rect(-0.125, -0.6, 0.125, 0.6)],
        );
        let slab = surface(
            1,
            [0.0, 0.0, 3.0],
            [0.0, 0.0, 1.0],
            vec![rect(0.0, 0.0, 5.0, 4.0)],
        );
        let mut room = surface(
            2,
            [0.0, 4.0, 0.0],
            [0.0, -1.0, 0.0],
            vec![rect(0.0, 0.0, 4.0, 3.0)],
        );
        room.zone_kind = Some(ZoneKind::Interior);
        let all = [wall, sill, jamb, slab, room];
        let k = side_kinds(&all);
        assert_eq!(k[0], [SideKind::Plan, SideKind::Elevation]);
        // Sill: x axis runs along the wall (opening width), y across it (reveal depth).
        assert_eq!(k[1], [SideKind::Opening, SideKind::Plan]);
        // Jamb: horizontal axis across the wall (depth), vertical along it (opening height).
        assert_eq!(k[2], [SideKind::Plan, SideKind::Opening]);
        assert_eq!(k[3], [SideKind::Plan, SideKind::Plan]);
        assert_eq!(k[4], [SideKind::ClearPlan, SideKind::ClearElevation]);
    }
}
