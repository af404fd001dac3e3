//! Which design surfaces a scan can measure at all, decided from the design and the scan's
//! resolution before any scan point is looked at.
//!
//! A surface that no station can see (the underside the building stands on) or
//! that no scan at this resolution resolves (a sliver of a window profile) is reported as
//! `not_measurable` with its reason. It pulls no registration, takes no scan region from its
//! neighbours, counts in no evidence share and is never out of limits.

use super::Surface;
use crate::geom::faces_down;
use serde::Serialize;

/// Why a design surface cannot be measured by any scan of this resolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Unmeasurable {
    /// Faces down at the design's lowest level: the building stands on it, so a station would
    /// have to stand below the building to see it.
    Underside,
    /// Narrower than the scan resolves: no region of its own can grow on it.
    TooNarrow,
}

/// What decides measurability.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurableOptions {
    /// The scan's working resolution (the voxel), metres.
    pub voxel_m: f64,
    /// A surface narrower than this many voxels (the short side of the rectangle with its area
    /// and perimeter) is too narrow: no voxel lies on it alone, so every point a scan leaves
    /// there averages in its neighbours'. (A 5 cm strip between two observed faces is still
    /// measured well at 2 cm voxels, its ends from the neighbours' planes: the generated
    /// matrix's column edges show it, so one voxel is the bound, not a few.)
    pub min_width_voxels: f64,
    /// A downward face within this of the design's lowest point is its underside, metres
    /// (IFC geometry puts coplanar bottoms within a millimetre or so of each other).
    pub underside_tolerance_m: f64,
}

impl Default for MeasurableOptions {
    fn default() -> Self {
        MeasurableOptions {
            voxel_m: 0.02,
            min_width_voxels: 1.0,
            underside_tolerance_m: 0.01,
        }
    }
}

impl MeasurableOptions {
    /// The defaults at a working resolution of `voxel_m` metres.
    pub fn at_voxel(voxel_m: f64) -> Self {
        MeasurableOptions {
            voxel_m,
            ..Default::default()
        }
    }
}

/// For each surface, why it cannot be measured (`None`: it can).
pub fn classify(surfaces: &[Surface], opts: &MeasurableOptions) -> Vec<Option<Unmeasurable>> {
    let lowest = surfaces
        .iter()
        .flat_map(vertices)
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min);
    let min_width = opts.min_width_voxels * opts.voxel_m;
    surfaces
        .iter()
        .map(|s| {
            let top = vertices(s).map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
            if faces_down(&s.frame.normal) && top <= lowest + opts.underside_tolerance_m {
                return Some(Unmeasurable::Underside);
            }
            (equivalent_width(s) < min_width).then_some(Unmeasurable::TooNarrow)
        })
        .collect()
}

/// True when the surface's element may be registered to: everything a station can see.
/// Narrow surfaces are visible and stay (a window's sliver still lies where the design has it).
pub fn visible(why: Option<Unmeasurable>) -> bool {
    why != Some(Unmeasurable::Underside)
}

fn vertices(s: &Surface) -> impl Iterator<Item = crate::geom::Point3<f64>> + '_ {
    s.rings.iter().flatten().map(|q| s.frame.to_3d(q))
}

/// Short side of the rectangle with the surface's area and perimeter (holes included): the
/// width of a strip in any orientation, the side of a square (and for shapes more compact than
/// a square, the side of the square of equal perimeter).
pub fn equivalent_width(s: &Surface) -> f64 {
    let perimeter: f64 = s
        .rings
        .iter()
        .map(|r| {
            (0..r.len())
                .map(|i| (r[(i + 1) % r.len()] - r[i]).norm())
                .sum::<f64>()
        })
        .sum();
    let (a, half) = (s.area.max(0.0), perimeter / 2.0);
    if half <= 0.0 {
        return 0.0;
    }
    // a + b = P/2 and a·b = A; more compact than a square (a disc), the square's side.
    let disc = half * half - 4.0 * a;
    if disc <= 0.0 {
        return half / 2.0;
    }
    (half - disc.sqrt()) / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{PlaneFrame, Point2, Point3, UnitVector3, Vector3};

    fn rect(
        id: &str,
        element: usize,
        origin: Point3<f64>,
        n: Vector3<f64>,
        w: f64,
        h: f64,
    ) -> Surface {
        let normal = UnitVector3::new_normalize(n);
        let u = UnitVector3::new_normalize(if n.z.abs() > 0.9 {
            Vector3::x()
        } else {
            Vector3::z().cross(&n)
        });
        let v = UnitVector3::new_normalize(normal.cross(&u));
        let frame = PlaneFrame {
            origin,
            u,
            v,
            normal,
        };
        let ring = vec![
            Point2::new(0.0, 0.0),
            Point2::new(w, 0.0),
            Point2::new(w, h),
            Point2::new(0.0, h),
        ];
        Surface {
            id: id.into(),
            element,
            centroid: frame.to_3d(&Point2::new(w / 2.0, h / 2.0)),
            rings: vec![ring],
            area: w * h,
            extent: [[0.0, w], [0.0, h]],
            frame,
            zone: None,
            zone_kind: None,
        }
    }

    #[test]
    fn equivalent_width_is_a_strips_width_in_any_orientation() {
        let s = rect("a", 0, Point3::origin(), Vector3::y(), 2.0, 0.05);
        assert!((equivalent_width(&s) - 0.05).abs() < 1e-12);
        let t = rect("b", 0, Point3::origin(), Vector3::y(), 0.05, 2.0);
        assert!((equivalent_width(&t) - 0.05).abs() < 1e-12);
        let sq = rect("c", 0, Point3::origin(), Vector3::y(), 1.0, 1.0);
        assert!((equivalent_width(&sq) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn undersides_and_slivers_are_not_measurable_and_the_rest_is() {
        let surfaces = vec![
            // The wall's face, from the footing's top to 3 m.
            rect(
                "wall:0",
                0,
                Point3::new(0.0, 0.0, 0.0),
                -Vector3::y(),
                5.0,
                3.0,
            ),
            // A slab's underside 3 m up: it faces down, but the wall below is lower.
            rect(
                "wall:1",
                0,
                Point3::new(0.0, 0.0, 3.0),
                -Vector3::z(),
                5.0,
                0.3,
            ),
            // A 1.5 cm sliver of the wall.
            rect(
                "wall:2",
                0,
                Point3::new(1.0, 0.0, 1.0),
                Vector3::x(),
                0.015,
                1.2,
            ),
            // The footing's side and its bottom, 2 m down: the lowest point of the design.
            rect(
                "footing:0",
                1,
                Point3::new(0.0, 0.0, -2.0),
                -Vector3::y(),
                5.0,
                2.0,
            ),
            rect(
                "footing:1",
                1,
                Point3::new(0.0, 0.0, -2.0),
                -Vector3::z(),
                5.0,
                0.6,
            ),
        ];
        // The footing's class says nothing: IfcOpenHouse's footing top is its floor.
        let got = classify(&surfaces, &MeasurableOptions::default());
        assert_eq!(
            got,
            vec![
                None,
                None,
                Some(Unmeasurable::TooNarrow),
                None,
                Some(Unmeasurable::Underside),
            ]
        );
        assert!(visible(got[2]) && !visible(got[4]));
    }

    #[test]
    fn a_coarser_scan_resolves_less() {
        let s = vec![rect("wall:0", 0, Point3::origin(), Vector3::x(), 0.03, 2.0)];
        assert_eq!(classify(&s, &MeasurableOptions::at_voxel(0.02))[0], None);
        assert_eq!(
            classify(&s, &MeasurableOptions::at_voxel(0.05))[0],
            Some(Unmeasurable::TooNarrow)
        );
    }
}
