//! The registration target: design surfaces sampled on a regular grid, with their normals.

use crate::design::Surface;
use crate::geom::{Point2, Point3, UnitVector3};

/// Design surfaces as points (design coordinates), their normals and the surface each came from.
#[derive(Debug, Clone, Default)]
pub struct Target {
    /// Sample positions, design coordinates.
    pub points: Vec<Point3<f64>>,
    /// Surface normal at each sample.
    pub normals: Vec<UnitVector3<f64>>,
    /// Index into the surface slice for each sample.
    pub surface: Vec<u32>,
}

impl Target {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// Most target samples, whatever the design's area: 16 M samples (about 1 GB with the k-d
/// tree) is a 6 400 m² skin at 2 cm, above every real house in `shared/data/ifc` (Duplex, the
/// largest, needs 12.8 M), so their registration is unchanged; a larger design is sampled
/// coarser, which keeps memory bounded by a constant instead of by the design's area.
pub const MAX_TARGET_SAMPLES: f64 = 1.6e7;

/// The spacing, widened when the surfaces' extent boxes would hold more than
/// [`MAX_TARGET_SAMPLES`] cells at it (the boxes bound the samples from above).
fn budget_spacing(surfaces: &[Surface], s: f64) -> f64 {
    let box_area: f64 = surfaces
        .iter()
        .map(|f| {
            let [[u0, u1], [v0, v1]] = f.extent;
            ((u1 - u0 + s) * (v1 - v0 + s)).max(0.0)
        })
        .filter(|a| a.is_finite())
        .sum();
    if box_area / (s * s) > MAX_TARGET_SAMPLES {
        (box_area / MAX_TARGET_SAMPLES).sqrt()
    } else {
        s
    }
}

/// Samples every surface on a `spacing` grid in its (u, v) frame (cell centres inside the outer
/// ring and outside the holes). A surface too small for any cell centre gets its centroid, so
/// that no surface vanishes from the target.
pub fn sample_surfaces(surfaces: &[Surface], spacing: f64) -> Target {
    let s = if spacing.is_finite() && spacing > 0.0 {
        spacing
    } else {
        0.02
    };
    let s = budget_spacing(surfaces, s);
    let mut t = Target::default();
    for (si, surf) in surfaces.iter().enumerate() {
        let [[u0, u1], [v0, v1]] = surf.extent;
        if !(u1 - u0).is_finite() || !(v1 - v0).is_finite() {
            continue;
        }
        // Cap the grid so that a corrupt extent cannot allocate without bound (1e8 samples).
        let nu = (((u1 - u0) / s).ceil().max(1.0) as usize).min(100_000);
        let nv = (((v1 - v0) / s).ceil().max(1.0) as usize).min(100_000);
        let before = t.points.len();
        for j in 0..nv {
            let v = v0 + (j as f64 + 0.5) * s;
            if v > v1 {
                break;
            }
            for i in 0..nu {
                let u = u0 + (i as f64 + 0.5) * s;
                if u > u1 {
                    break;
                }
                let q = Point2::new(u, v);
                if crate::geom::point_in_surface(&surf.rings, &q) {
                    t.points.push(surf.frame.to_3d(&q));
                    t.normals.push(surf.frame.normal);
                    t.surface.push(si as u32);
                }
            }
        }
        if t.points.len() == before && surf.centroid.coords.iter().all(|c| c.is_finite()) {
            t.points.push(surf.centroid);
            t.normals.push(surf.frame.normal);
            t.surface.push(si as u32);
        }
    }
    t
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geom::{PlaneFrame, Vector3};

    /// A rectangular design surface: corner `o`, edges `a` (u) and `b` (v), outward normal `n`
    /// (used by the registration tests as well).
    pub(crate) fn rect(
        id: &str,
        o: Point3<f64>,
        a: Vector3<f64>,
        b: Vector3<f64>,
        n: Vector3<f64>,
    ) -> Surface {
        let frame = PlaneFrame::with_surface_axes(o, UnitVector3::new_normalize(n));
        let corners = [o, o + a, o + a + b, o + b].map(|p| frame.to_2d(&p));
        let mut ring = corners.to_vec();
        let signed: f64 = (0..4)
            .map(|i| ring[i].x * ring[(i + 1) % 4].y - ring[(i + 1) % 4].x * ring[i].y)
            .sum();
        if signed < 0.0 {
            ring.reverse();
        }
        let ext = |k: usize| {
            let it = ring.iter().map(|p| p[k]);
            [
                it.clone().fold(f64::INFINITY, f64::min),
                it.fold(f64::NEG_INFINITY, f64::max),
            ]
        };
        Surface {
            id: id.to_string(),
            element: 0,
            frame,
            extent: [ext(0), ext(1)],
            rings: vec![ring],
            centroid: o + (a + b) * 0.5,
            area: a.cross(&b).norm(),
            zone: None,
            zone_kind: None,
        }
    }

    #[test]
    fn samples_rectangle_with_hole() {
        let mut s = rect(
            "w:0",
            Point3::new(0.0, 0.0, 0.0),
            Vector3::new(2.0, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 1.0),
            -Vector3::y(),
        );
        // A 1 x 0.5 m window (clockwise) in the middle.
        s.rings.push(vec![
            Point2::new(0.5, 0.25),
            Point2::new(0.5, 0.75),
            Point2::new(1.5, 0.75),
            Point2::new(1.5, 0.25),
        ]);
        let t = sample_surfaces(&[s], 0.05);
        // 40 x 20 cells minus 20 x 10 in the hole.
        assert_eq!(t.len(), 800 - 200);
        assert!(t.points.iter().all(|p| p.y.abs() < 1e-12
            && p.x > 0.0
            && p.x < 2.0
            && p.z > 0.0
            && p.z < 1.0));
        assert!(t
            .points
            .iter()
            .all(|p| !(p.x > 0.5 && p.x < 1.5 && p.z > 0.25 && p.z < 0.75)));
        assert!(t.normals.iter().all(|n| (n.y + 1.0).abs() < 1e-12));
    }

    #[test]
    fn a_huge_design_is_sampled_within_the_budget() {
        // 3 km x 2 km of terrain at 2 cm would be 1.5e10 samples.
        let big = rect(
            "t:0",
            Point3::new(0.0, 0.0, 0.0),
            Vector3::new(3000.0, 0.0, 0.0),
            Vector3::new(0.0, 2000.0, 0.0),
            Vector3::z(),
        );
        let s = budget_spacing(std::slice::from_ref(&big), 0.02);
        let cells = (3000.0 / s + 1.0) * (2000.0 / s + 1.0);
        assert!(
            cells <= MAX_TARGET_SAMPLES * 1.001 && cells > 0.9 * MAX_TARGET_SAMPLES,
            "{cells}"
        );
        // A building-sized design keeps the spacing asked for.
        let house = rect(
            "w:0",
            Point3::new(0.0, 0.0, 0.0),
            Vector3::new(40.0, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 10.0),
            -Vector3::y(),
        );
        assert_eq!(budget_spacing(&[house], 0.02), 0.02);
    }

    #[test]
    fn tiny_surface_keeps_its_centroid() {
        let s = rect(
            "c:0",
            Point3::new(1.0, 1.0, 0.0),
            Vector3::new(0.01, 0.0, 0.0),
            Vector3::new(0.0, 0.01, 0.0),
            Vector3::z(),
        );
        let t = sample_surfaces(&[s], 0.05);
        assert_eq!(t.len(), 1);
        assert!((t.points[0] - Point3::new(1.005, 1.005, 0.0)).norm() < 1e-12);
    }
}
