//! Greedy global assignment of candidate regions to surfaces, and the split of a region's
//! points among the flush surfaces it was given to.

use super::candidates::Candidate;
use super::footprint::Footprint;
use super::MatchOptions;
use crate::cloud::PointCloud;
use crate::segment::cloud::Region;

/// True when two surfaces face opposite ways and their grown footprints overlap in plan.
fn antiparallel_overlap(a: &Footprint, b: &Footprint, cos_max: f64, margin: f64) -> bool {
    if a.s.frame.normal.dot(&b.s.frame.normal) > -cos_max {
        return false;
    }
    let mut bb = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
    for q in b.s.rings.iter().flatten() {
        let q = a.s.frame.to_2d(&b.s.frame.to_3d(q));
        bb[0] = [bb[0][0].min(q.x), bb[0][1].max(q.x)];
        bb[1] = [bb[1][0].min(q.y), bb[1][1].max(q.y)];
    }
    (0..2)
        .all(|k| bb[k][0] <= a.bbox[k][1] + 2.0 * margin && a.bbox[k][0] <= bb[k][1] + 2.0 * margin)
}

/// Overlap in plan, m, below which two opposite faces only meet at an edge.
const EDGE_CONTACT: f64 = 0.01;

/// Greedy global assignment by cost; returns, per surface, its regions.
pub(super) fn assign(
    cands: &[Candidate],
    feet: &[Footprint],
    regions: &[Region],
    opts: &MatchOptions,
) -> Vec<Vec<usize>> {
    let cos_max = opts.max_angle_deg.to_radians().cos();
    let mut per_surface: Vec<Vec<Candidate>> = vec![Vec::new(); feet.len()];
    for c in cands {
        let mine = &per_surface[c.surface];
        if mine
            .first()
            .is_some_and(|a| (a.offset - c.offset).abs() > opts.coplanar_tol)
        {
            continue;
        }
        let fs = &feet[c.surface];
        let conflict = per_surface.iter().enumerate().any(|(t, theirs)| {
            t != c.surface
                && !theirs.is_empty()
                && antiparallel_overlap(fs, &feet[t], cos_max, opts.footprint_margin)
                && theirs.iter().any(|o| {
                    // One region on both faces of a thin element only where they lie over
                    // each other: faces that merely meet at an edge in plan (a partition's top
                    // beside the soffit of a beam raised to its height) share a coplanar
                    // region, which the points' footprints split.
                    if o.region == c.region {
                        return antiparallel_overlap(fs, &feet[t], cos_max, -EDGE_CONTACT);
                    }
                    // Order along this surface's normal must be the design's order.
                    let h = fs.s.frame.height(&feet[t].s.centroid);
                    let g = fs.s.frame.height(&regions[o.region].centroid)
                        - fs.s.frame.height(&regions[c.region].centroid);
                    g * h.signum() <= 0.0
                })
        });
        if !conflict {
            per_surface[c.surface].push(*c);
        }
    }
    per_surface
        .into_iter()
        .map(|v| v.into_iter().map(|c| c.region).collect())
        .collect()
}

/// Gives each point of each assigned region to the nearest (3D, to the polygon) of the surfaces
/// it was assigned to whose footprint holds it. Returns, per surface, (region, points).
pub(super) fn split_points(
    assigned: &[Vec<usize>],
    feet: &[Footprint],
    cloud: &PointCloud,
    regions: &[Region],
    opts: &MatchOptions,
) -> Vec<Vec<(usize, Vec<u32>)>> {
    let mut owners: Vec<Vec<usize>> = vec![Vec::new(); regions.len()];
    for (s, rs) in assigned.iter().enumerate() {
        for &r in rs {
            owners[r].push(s);
        }
    }
    let mut out: Vec<Vec<(usize, Vec<u32>)>> = vec![Vec::new(); feet.len()];
    for (r, surfs) in owners.iter().enumerate() {
        if surfs.is_empty() {
            continue;
        }
        let mut parts: Vec<Vec<u32>> = vec![Vec::new(); surfs.len()];
        for &i in &regions[r].points {
            let Some(p) = cloud.positions.get(i as usize) else {
                continue;
            };
            let best = surfs
                .iter()
                .enumerate()
                .filter_map(|(k, &s)| {
                    feet[s]
                        .locate(p, opts.footprint_margin)
                        .map(|(d, h)| (k, d * d + h * h))
                })
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((k, _)) = best {
                parts[k].push(i);
            }
        }
        for (k, pts) in parts.into_iter().enumerate() {
            out[surfs[k]].push((r, pts));
        }
    }
    out
}
