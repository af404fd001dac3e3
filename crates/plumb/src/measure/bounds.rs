//! Which fitted planes may bound their neighbours' ends: those resting on their own design
//! polygon, and whether each is seen over a fair share of it.

use super::coverage::PATCH_REACH;
use super::MeasureOptions;
use crate::cloud::PointCloud;
use crate::design::Surface;
use crate::fit::PlaneFit;
use crate::geom::polygon_distance;

/// The planes that may bound neighbouring surfaces, and which of them are seen over a fair
/// share of their own polygon.
pub(super) struct Bounds<'a> {
    pub(super) fits: &'a [Option<PlaneFit>],
    pub(super) well_seen: &'a [bool],
}

/// Whether a surface's fitted plane rests on points over at least [`WELL_SEEN`] of its polygon
/// (a floor seen across the room, not a few points of a hidden face).
pub(super) fn well_seen(
    s: &Surface,
    fit: Option<&PlaneFit>,
    cloud: &PointCloud,
    idx: &[u32],
    opts: &MeasureOptions,
) -> bool {
    let Some(fit) = fit else {
        return false;
    };
    let tol = (4.0 * fit.rms).max(0.01);
    // Over or at the polygon: a 5 cm ledge's voxels straddle its edges.
    let over = idx
        .iter()
        .filter_map(|&k| cloud.positions.get(k as usize))
        .filter(|p| fit.plane.signed_distance(p).abs() <= tol)
        .filter(|p| polygon_distance(&s.rings, &s.frame.to_2d(p)) <= PATCH_REACH)
        .count();
    over as f64 * opts.spacing * opts.spacing >= WELL_SEEN * s.area
}

/// Share of its area a surface's points must cover for its plane to bound ends anywhere
/// along it (about a point per 2 x 5 spacings; a hidden wall face matched to a few points
/// covers 2 %).
const WELL_SEEN: f64 = 0.1;

/// Whether a fitted plane is the surface it was matched to, and so may bound its neighbours:
/// most of its points lie over the design polygon. Under heavy occlusion a hidden sill or jamb
/// gets matched to whatever parallel face is near (a clutter top 10 cm above the sill, a box
/// side 25 cm off the jamb); its own measurement then says insufficient coverage, but as a
/// bounding plane it would move a neighbour's end by the same 10-25 cm. (A plane found where
/// the design puts it is kept either way: the ground level with a slab's underside bounds the
/// slab edge although no point lies on the underside.)
pub(super) fn supports_its_design(
    s: &Surface,
    fit: &PlaneFit,
    cloud: &PointCloud,
    idx: &[u32],
) -> bool {
    let tol = (4.0 * fit.rms).max(0.01);
    let (mut near, mut all) = (0usize, 0usize);
    for p in idx.iter().filter_map(|&k| cloud.positions.get(k as usize)) {
        if fit.plane.signed_distance(p).abs() > tol {
            continue;
        }
        all += 1;
        near += (polygon_distance(&s.rings, &s.frame.to_2d(p)) <= PATCH_REACH) as usize;
    }
    all > 0 && 2 * near >= all
}

/// Whether a fitted plane lies on another face of the same element (parallel, its plane within
/// `tol` of the fit's centroid) rather than on its own: the two sides of a 5 cm sofa arm or a
/// window sash, seen from stations on both sides, share one footprint, and a fit that took the
/// far side's points rests on its own polygon all the same. Such a plane says where the sibling
/// is, not where this face ends its neighbours.
pub(super) fn on_sibling_plane(
    j: usize,
    surfaces: &[Surface],
    siblings: &[usize],
    fit: &PlaneFit,
    tol: f64,
) -> bool {
    let s = &surfaces[j];
    siblings.iter().any(|&k| {
        let t = &surfaces[k];
        k != j
            && t.frame.normal.dot(&s.frame.normal).abs() > 0.9
            && t.frame.plane().signed_distance(&fit.centroid).abs() <= tol
    })
}
