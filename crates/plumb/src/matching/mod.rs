//! Design surface ↔ scan region matching.
//!
//! The base is the thesis metric: a region is a candidate for a design surface when their planes
//! are parallel, and their distance is the larger of two mean truncated nearest-point distances
//! (surface samples → region points, region points → surface polygon). plumb adds what the
//! thesis lacked:
//! * candidates are limited to plane offsets of `max_offset` and to points inside the surface's
//!   footprint (polygon grown by `footprint_margin`), so built-elsewhere surfaces still match;
//! * assignment is global and greedy by cost, and a surface only accepts regions coplanar with
//!   the ones it already has: a nearer parallel face that has its own region cannot steal;
//! * two antiparallel surfaces with overlapping footprints (the two faces of a wall, facing
//!   walls across a gap) must keep their order along the normal in the scan, and one region
//!   can never be both; with reliably oriented point normals the sign must also agree;
//! * many-to-many: coplanar regions of one surface are merged (occlusion splits walls); a region
//!   assigned to several flush surfaces has its points split by the surfaces' footprints.

mod assign;
mod candidates;
mod direct;
mod distance;
mod estimates;
mod footprint;

use crate::cloud::PointCloud;
use crate::design::Surface;
use crate::segment::cloud::Region;
use assign::{assign, split_points};
use candidates::candidates;
use direct::direct_matches;
use distance::thesis_distance;
use footprint::Footprint;

/// Parameters of [`match_surfaces`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchOptions {
    /// Largest angle between a region's plane and a surface, degrees: the thesis' 5°, far above
    /// the plane-fit error of a region and below any real change of direction between faces.
    pub max_angle_deg: f64,
    /// Truncation of nearest-point distances, m (thesis: 2 m): keeps one unobserved corner from
    /// dominating the mean.
    pub d_max: f64,
    /// Largest plane offset between region and surface, m: surfaces built up to 0.5 m from their
    /// design position must still match, plus margin for the plane fit.
    pub max_offset: f64,
    /// Growth of a surface's polygon when deciding which points it may own, m: a surface built
    /// 0.5 m off in its own plane must still own its points.
    pub footprint_margin: f64,
    /// Regions of one surface must lie on one plane within this, m: occlusion splits a wall into
    /// coplanar pieces (mm apart), whereas a parallel face of another element is ≥ 5 cm away.
    pub coplanar_tol: f64,
    /// Fewest points a region must give a surface for the pair to count.
    pub min_points: usize,
    /// A region off a surface's plane must have a quarter of its footprint points within this
    /// in-plane distance of the polygon, m.
    pub overlap_reach: f64,
    /// Trust the signs of the cloud's normals (e.g. oriented towards the scanner). PCA normals
    /// have no sign, so this is off by default; even when on, a region whose normals disagree
    /// among themselves is treated as unoriented.
    pub oriented_normals: bool,
}

impl Default for MatchOptions {
    fn default() -> Self {
        MatchOptions {
            max_angle_deg: 5.0,
            d_max: 2.0,
            max_offset: 0.6,
            footprint_margin: 0.6,
            coplanar_tol: 0.03,
            min_points: 10,
            overlap_reach: 0.05,
            oriented_normals: false,
        }
    }
}

/// The scan evidence found for one design surface.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMatch {
    /// Ids of the regions that contributed points, ascending.
    pub regions: Vec<usize>,
    /// Cloud points assigned to this surface, ascending.
    pub points: Vec<u32>,
    /// The thesis distance, m, over all assigned points (merged regions).
    pub distance: f64,
    /// Report label of the regions, e.g. `r17` or `r17+r20`.
    pub region_label: String,
}

/// Result of [`match_surfaces`].
#[derive(Debug, Clone, PartialEq)]
pub struct Matching {
    /// One entry per design surface, in the order given; `None` when no region matched.
    pub per_surface: Vec<Option<SurfaceMatch>>,
    /// Ids of regions that matched no surface (clutter, ground, unmodelled elements), ascending.
    pub unmatched_regions: Vec<usize>,
}

/// Matches design surfaces to scan regions (see the module docs). `regions[i].id` must be `i`'s
/// id as returned by [`crate::segment::cloud::grow_regions`].
///
/// ```
/// use plumb::cloud::PointCloud;
/// use plumb::design::surfaces::visible_surfaces;
/// use plumb::geom::{Point3, Vector3};
/// use plumb::matching::{match_surfaces, MatchOptions};
/// use plumb::segment::cloud::{grow_regions, RegionOptions};
///
/// // The design: one wall, 4 m long, 0.2 m thick, 3 m high, its south face on y = 0.
/// let dir = tempfile::tempdir()?;
/// let obj = dir.path().join("wall.obj");
/// let v = "v 0 0 0\nv 4 0 0\nv 4 0.2 0\nv 0 0.2 0\nv 0 0 3\nv 4 0 3\nv 4 0.2 3\nv 0 0.2 3\n";
/// let f = "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
/// std::fs::write(&obj, format!("g w1\n{v}{f}"))?;
/// let design = plumb::check::read_design(&obj)?;
/// let surfaces = visible_surfaces(&design, &Default::default());
///
/// // The scan: the south face only, every 2 cm, 3 mm in front of the design plane.
/// let mut cloud = PointCloud::default();
/// for i in 0..200 {
///     for k in 0..150 {
///         let p = Point3::new(0.01 + 0.02 * i as f64, -0.003, 0.01 + 0.02 * k as f64);
///         cloud.positions.push(p);
///         cloud.normals.push(Vector3::new(0.0, -1.0, 0.0));
///     }
/// }
/// let opts = RegionOptions { radius: 0.05, ..Default::default() };
/// let regions = grow_regions(&cloud, &opts);
/// let matching = match_surfaces(&surfaces, &cloud, &regions, &MatchOptions::default());
///
/// for (s, m) in surfaces.iter().zip(&matching.per_surface) {
///     // The scanned face is found; the faces the scan never saw are not.
///     let south = s.frame.normal.y < -0.99;
///     assert_eq!(m.is_some(), south, "{}", s.id);
///     if let Some(m) = m {
///         // The thesis distance (mean nearest-point distance, both ways): millimetres.
///         assert!(m.distance < 0.01, "{}", m.distance);
///     }
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn match_surfaces(
    surfaces: &[Surface],
    cloud: &PointCloud,
    regions: &[Region],
    opts: &MatchOptions,
) -> Matching {
    let feet: Vec<Footprint> = surfaces.iter().map(Footprint::new).collect();
    let mut cands = candidates(&feet, cloud, regions, opts);
    cands.sort_by(|a, b| {
        a.cost
            .total_cmp(&b.cost)
            .then(a.region.cmp(&b.region))
            .then(a.surface.cmp(&b.surface))
    });
    let assigned = assign(&cands, &feet, regions, opts);
    let owned = split_points(&assigned, &feet, cloud, regions, opts);

    let mut used = vec![false; regions.len()];
    let per_surface: Vec<Option<SurfaceMatch>> = owned
        .into_iter()
        .enumerate()
        .map(|(s, parts)| {
            let parts: Vec<(usize, Vec<u32>)> = parts
                .into_iter()
                .filter(|(_, p)| p.len() >= opts.min_points)
                .collect();
            if parts.is_empty() {
                return None;
            }
            let mut ids: Vec<usize> = parts.iter().map(|(r, _)| regions[*r].id).collect();
            ids.sort_unstable();
            for (r, _) in &parts {
                used[*r] = true;
            }
            let mut points: Vec<u32> = parts.into_iter().flat_map(|(_, p)| p).collect();
            points.sort_unstable();
            let distance = thesis_distance(&feet[s], cloud, &points, opts.d_max);
            let region_label = ids
                .iter()
                .map(|i| format!("r{i}"))
                .collect::<Vec<_>>()
                .join("+");
            Some(SurfaceMatch {
                regions: ids,
                points,
                distance,
                region_label,
            })
        })
        .collect();
    let mut per_surface = per_surface;
    direct_matches(&feet, cloud, &mut per_surface, opts);
    let mut unmatched_regions: Vec<usize> = regions
        .iter()
        .zip(&used)
        .filter(|(_, u)| !**u)
        .map(|(r, _)| r.id)
        .collect();
    unmatched_regions.sort_unstable();
    Matching {
        per_surface,
        unmatched_regions,
    }
}

#[cfg(test)]
mod tests;
