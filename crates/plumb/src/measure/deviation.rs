//! Per-point deviation from the design: the signed distance that `deviations.ply` and the
//! HTML heat maps draw. A measurement like the side lengths, so it lives here and the report
//! only writes it.

use crate::design::Surface;
use crate::geom::{boundary_distance, point_in_surface, Point3};
use crate::spatial::Knn;
use rayon::prelude::*;

/// Spacing of the design samples used to find a point's nearest surface, metres: fine enough
/// that the nearest sample lies on the nearest surface wherever surfaces are 5 cm apart or more.
const SAMPLE_M: f64 = 0.05;

/// Signed distance of `p` to surface `s`: the height above its plane when `p` projects into
/// the polygon, else the distance to the polygon's boundary, signed by the side of the plane.
pub fn signed_distance(s: &Surface, p: &Point3<f64>) -> f64 {
    let h = s.frame.height(p);
    let q = s.frame.to_2d(p);
    if point_in_surface(&s.rings, &q) {
        return h;
    }
    let e = boundary_distance(&s.rings, &q);
    let d = (h * h + e * e).sqrt();
    if h < 0.0 {
        -d
    } else {
        d
    }
}

/// Per point, the signed distance to the design: to its assigned surface when it has one,
/// else to the surface of the nearest design sample (NaN when the design has no samples).
pub fn point_distances(
    positions: &[Point3<f64>],
    surfaces: &[Surface],
    assigned: &[Vec<u32>],
) -> Vec<f32> {
    let mut owner: Vec<Option<u32>> = vec![None; positions.len()];
    for (si, pts) in assigned.iter().enumerate() {
        for &i in pts {
            if let Some(o) = owner.get_mut(i as usize) {
                o.get_or_insert(si as u32);
            }
        }
    }
    let target = crate::register::sample_surfaces(surfaces, SAMPLE_M);
    let knn = Knn::new(&target.points);
    positions
        .par_iter()
        .zip(owner.par_iter())
        .map(|(p, o)| {
            let si = o.or_else(|| {
                let (k, _) = knn.nearest(p);
                target.surface.get(k).copied()
            });
            si.and_then(|si| surfaces.get(si as usize))
                .map_or(f32::NAN, |s| signed_distance(s, p) as f32)
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geom::{PlaneFrame, Point2, UnitVector3, Vector3};

    /// A 4 x 3 m wall facing -y with a 1 x 1 m hole; shared with the heat-map writers' tests.
    pub(crate) fn square_with_hole() -> Surface {
        let frame = PlaneFrame::with_surface_axes(
            Point3::origin(),
            UnitVector3::new_normalize(Vector3::new(0.0, -1.0, 0.0)),
        );
        let p = |x, y| Point2::new(x, y);
        Surface {
            id: "w1:0".into(),
            element: 0,
            frame,
            rings: vec![
                vec![p(0., 0.), p(4., 0.), p(4., 3.), p(0., 3.)],
                vec![p(1., 1.), p(1., 2.), p(2., 2.), p(2., 1.)],
            ],
            centroid: frame.to_3d(&p(2.0, 1.5)),
            area: 11.0,
            extent: [[0., 4.], [0., 3.]],
            zone: None,
            zone_kind: None,
        }
    }

    #[test]
    fn signed_distances_inside_and_beside() {
        let s = square_with_hole();
        let n = s.frame.normal.into_inner();
        let on = s.frame.to_3d(&Point2::new(3.0, 2.5));
        assert!((signed_distance(&s, &(on + n * 0.02)) - 0.02).abs() < 1e-12);
        assert!((signed_distance(&s, &(on - n * 0.03)) + 0.03).abs() < 1e-12);
        // In the hole, 0.5 m from its edge and 0.04 m in front.
        let hole = s.frame.to_3d(&Point2::new(1.5, 1.5)) + n * 0.04;
        let d = signed_distance(&s, &hole);
        assert!(
            (d - (0.5f64.powi(2) + 0.04f64.powi(2)).sqrt()).abs() < 1e-12,
            "{d}"
        );
        let all = point_distances(&[on + n * 0.01, hole], &[s], &[vec![]]);
        assert!((all[0] - 0.01).abs() < 1e-6 && (all[1] as f64 - d).abs() < 1e-6);
    }

    #[test]
    fn assigned_points_measure_to_their_own_surface() {
        let s = square_with_hole();
        let pts = vec![Point3::new(1.0, 0.02, 1.0), Point3::new(3.0, -0.01, 2.0)];
        let d = point_distances(&pts, std::slice::from_ref(&s), &[vec![0, 1]]);
        // The wall faces -y: a point at y = +0.02 is 2 cm behind it.
        assert!(
            (d[0] + 0.02).abs() < 1e-6 && (d[1] - 0.01).abs() < 1e-6,
            "{d:?}"
        );
        assert!(point_distances(&pts, &[], &[]).iter().all(|x| x.is_nan()));
    }
}
