//! Admissible (region, surface) pairs: parallel planes, offset within reach, enough points
//! over the footprint, and a sign that agrees when the region's normals are oriented.

use super::footprint::Footprint;
use super::MatchOptions;
use crate::cloud::PointCloud;
use crate::segment::cloud::Region;

/// One admissible (region, surface) pairing.
#[derive(Debug, Clone, Copy)]
pub(super) struct Candidate {
    pub(super) region: usize,
    pub(super) surface: usize,
    /// Mean height of the region's in-footprint points above the surface plane.
    pub(super) offset: f64,
    /// Mean truncated 3D distance of those points to the polygon: the greedy order.
    pub(super) cost: f64,
}

/// The region's normal sign when its point normals agree on one (≥ 90 %), else `None`.
fn oriented_sign(cloud: &PointCloud, r: &Region) -> Option<f64> {
    if cloud.normals.len() != cloud.positions.len() || r.points.is_empty() {
        return None;
    }
    let n = r.plane.normal.into_inner();
    let pos = r
        .points
        .iter()
        .filter(|&&i| {
            cloud
                .normals
                .get(i as usize)
                .is_some_and(|m| m.dot(&n) > 0.0)
        })
        .count();
    let f = pos as f64 / r.points.len() as f64;
    if f >= 0.9 {
        Some(1.0)
    } else if f <= 0.1 {
        Some(-1.0)
    } else {
        None
    }
}

pub(super) fn candidates(
    feet: &[Footprint],
    cloud: &PointCloud,
    regions: &[Region],
    opts: &MatchOptions,
) -> Vec<Candidate> {
    let cos_max = opts.max_angle_deg.to_radians().cos();
    let mut out = Vec::new();
    for (ri, r) in regions.iter().enumerate() {
        let rn = r.plane.normal.into_inner();
        let sign = if opts.oriented_normals {
            oriented_sign(cloud, r).or(r.facing)
        } else {
            r.facing
        };
        for (si, f) in feet.iter().enumerate() {
            let sn = f.s.frame.normal.into_inner();
            let c = rn.dot(&sn);
            if c.abs() < cos_max
                || f.s.frame.height(&r.centroid).abs() > opts.max_offset + opts.footprint_margin
            {
                continue;
            }
            // An oriented region faces where the scanner was, i.e. out of the built element.
            if sign.is_some_and(|sg| sg * c < 0.0) {
                continue;
            }
            let (mut k, mut over, mut sum_h, mut sum_d) = (0usize, 0usize, 0.0, 0.0);
            for &i in &r.points {
                let Some(p) = cloud.positions.get(i as usize) else {
                    continue;
                };
                if let Some((d2, h)) = f.locate(p, opts.footprint_margin) {
                    k += 1;
                    over += (d2 <= opts.overlap_reach) as usize;
                    sum_h += h;
                    sum_d += (d2 * d2 + h * h).sqrt().min(opts.d_max);
                }
            }
            if k < opts.min_points {
                continue;
            }
            let offset = sum_h / k as f64;
            // Off the design plane and beside the polygon rather than over it: a neighbouring
            // parallel face (the partition face running up to a moved column's 5 cm strip, a
            // few centimetres in front of it), not this surface built elsewhere. A surface
            // built off its plane still lies over its polygon; one that grew in its plane
            // stays on it.
            let beside = 4 * over < k;
            if offset.abs() <= opts.max_offset && !(beside && offset.abs() > opts.coplanar_tol) {
                out.push(Candidate {
                    region: ri,
                    surface: si,
                    offset,
                    cost: sum_d / k as f64,
                });
            }
        }
    }
    out
}
