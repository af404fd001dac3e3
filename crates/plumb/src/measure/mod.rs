//! Measurement: built dimensions, deviations, plane offset and coverage of each matched surface.
//!
//! Side lengths are measured in the surface's own fitted plane, so that a small registration
//! error cannot create a deviation, and they never depend on translation. Each end of a side is
//! located one of two ways:
//! - by the scan points themselves, when the end is an observed edge (the points stop along a
//!   straight line across the surface);
//! - by the built plane of the design surface that bounds it (the slab under a wall, the column
//!   beside it), when that surface was observed. This is the only way to find an end where the
//!   surface continues flush into another element's coplanar face (the seam is invisible to a
//!   scanner), and it recovers ends that lie in a scan shadow.
//!
//! An end found neither way leaves its side unmeasured: occlusion is not a short side.

mod bounds;
mod coverage;
pub mod deviation;
mod edges;
mod end_model;
mod ends;
#[cfg(test)]
mod tests;

use crate::cloud::PointCloud;
use crate::design::Surface;
pub use crate::fit::{fit_plane, fixed_normal_fit, PlaneFit};
pub use crate::geom::{point_in_ring, point_in_surface};
use crate::geom::{Plane, Point2, Point3, UnitVector3};
use bounds::{on_sibling_plane, supports_its_design, well_seen, Bounds};
use coverage::{coverage, near_patches};
pub use end_model::{ring_extreme_in_band, EndModel};
use ends::{Affine1, CloudGrid, EndContext, Ends};

/// Tuning of the measurement; the defaults suit 1–2 cm voxel clouds with a few mm of noise.
#[derive(Debug, Clone, Copy)]
pub struct MeasureOptions {
    /// Point spacing of the cloud, metres: the voxel size as given; each surface raises it to
    /// its own points' spacing where the scan is sparser than the voxel grid (far from the
    /// stations, at grazing angles), since every end model scales with the real sampling.
    pub spacing: f64,
    /// The working resolution (the voxel size), metres.
    pub voxel: f64,
    /// A surface's points are raw scan samples, not voxel centroids, when their spacing
    /// exceeds the voxel by this ratio (a voxelised dense scan spaces its centroids about one
    /// voxel apart; 1.25 leaves room for the centroids' jitter). Raw samples end half a
    /// spacing short of an edge on average; centroids much less.
    pub sparse_ratio: f64,
    /// Below this observed fraction of its area a surface is `insufficient_coverage`.
    pub min_coverage: f64,
    /// Fewest points a surface needs for a plane fit.
    pub min_points: usize,
    /// An observed edge and a bounding plane agreeing within this are the same end, metres.
    pub agree_tol: f64,
    /// How far beyond its design polygon matching looked for a surface's points, metres: an
    /// edge found there is where the search stopped, not where the face ends (the ground
    /// around a slab's underside, a facade running on past its design).
    pub search_margin: f64,
    /// An edge is observed only where the points stop: where the cloud shows the built plane
    /// running on just past it at this share of the density just inside (points given to
    /// another surface at a seam the scan cannot see), the edge is not one. A quarter: a
    /// face seen more obliquely beyond the seam is sampled thinner, and real empty space or a
    /// step holds at most a few stray points.
    pub continuation_share: f64,
}

impl Default for MeasureOptions {
    fn default() -> Self {
        MeasureOptions {
            spacing: 0.02,
            voxel: 0.02,
            sparse_ratio: 1.25,
            min_coverage: 0.2,
            min_points: 20,
            agree_tol: 0.03,
            search_margin: 0.6,
            continuation_share: 0.25,
        }
    }
}

/// How an end of a side was located.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndSource {
    /// From the points: an observed edge.
    Edge,
    /// From the built plane of the bounding design surface.
    BoundingPlane,
    /// Not observed (scan shadow, or a flush seam whose bounding surface was not seen).
    #[default]
    Unobserved,
}

/// The evidence for one end of one side, as `plumb check --explain` prints it. Positions are
/// along the side's axis in the surface's built frame (the design frame moved onto the built
/// plane), so that they compare with `design_m` directly.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EndEvidence {
    /// How the end was located in the end.
    pub source: EndSource,
    /// Design position of the end, metres.
    pub design_m: f64,
    /// The position taken, metres; `None` when unobserved.
    pub at_m: Option<f64>,
    /// Its standard uncertainty (k = 1), metres.
    pub sigma_m: Option<f64>,
    /// Where the points stop (the observed edge), when they show one.
    pub edge_m: Option<f64>,
    /// The bounding surface whose built plane was usable here (index into the surfaces).
    pub bounded_by: Option<usize>,
    /// Where that plane puts the end, metres.
    pub bounding_m: Option<f64>,
    /// End bands the edge was looked for in.
    pub bands: usize,
    /// The surface continues flush into a coplanar face here (the seam cannot be seen).
    pub flush: bool,
}

/// The measurement of one matched design surface.
#[derive(Debug, Clone)]
pub struct Measurement {
    /// Fitted plane of the built surface (normal oriented like the design's).
    pub plane: Plane,
    /// Points used.
    pub points: usize,
    /// RMS distance of the points from the fitted plane, metres.
    pub rms: f64,
    /// Signed distance of the built plane from the design plane along the design normal.
    pub offset: f64,
    /// Observed fraction of the design surface's visible area.
    pub coverage: f64,
    /// Built length per side, `None` when an end was not observed.
    pub built: [Option<f64>; 2],
    /// Expanded uncertainty (k = 2) of each side's built length, metres.
    pub uncertainty: [f64; 2],
    /// The evidence behind each end: `[[u_min, u_max], [v_min, v_max]]`.
    pub evidence: [[EndEvidence; 2]; 2],
}

impl Measurement {
    /// How each end was found, laid out like `evidence`.
    pub fn ends(&self) -> [[EndSource; 2]; 2] {
        self.evidence.map(|axis| axis.map(|e| e.source))
    }
}

/// Per-surface plane fits (first pass: bounding planes need every surface's built plane).
pub fn fit_planes(
    surfaces: &[Surface],
    cloud: &PointCloud,
    assigned: &[Vec<u32>],
    opts: &MeasureOptions,
) -> Vec<Option<PlaneFit>> {
    surfaces
        .iter()
        .zip(assigned)
        .map(|(s, idx)| {
            if idx.len() < opts.min_points {
                return None;
            }
            let pts: Vec<Point3<f64>> = idx
                .iter()
                .filter_map(|&i| cloud.positions.get(i as usize).copied())
                .collect();
            match fit_plane(&pts, &s.frame.normal) {
                Some(fit) if fit.plane.normal.dot(&s.frame.normal) > 20f64.to_radians().cos() => {
                    Some(fit)
                }
                // A narrow strip's points (a few spacings wide, crease points included) do
                // not fix a tilt: keep the design direction and find the offset robustly.
                _ => fixed_normal_fit(&pts, s.frame.normal),
            }
        })
        .collect()
}

/// Measures every surface that has assigned points; `None` for the others.
pub fn measure_all(
    surfaces: &[Surface],
    cloud: &PointCloud,
    assigned: &[Vec<u32>],
    opts: &MeasureOptions,
) -> Vec<Option<Measurement>> {
    measure_located(surfaces, surfaces, cloud, assigned, opts)
}

/// [`measure_all`] for surfaces moved with their elements (`located`), keeping the design's
/// seams and bounding neighbours (see [`EndModel::located`]).
pub fn measure_located(
    design: &[Surface],
    surfaces: &[Surface],
    cloud: &PointCloud,
    assigned: &[Vec<u32>],
    opts: &MeasureOptions,
) -> Vec<Option<Measurement>> {
    let model = EndModel::located(design, surfaces);
    let fits = fit_planes(surfaces, cloud, assigned, opts);
    let mut by_element: std::collections::HashMap<usize, Vec<usize>> = Default::default();
    for (j, s) in surfaces.iter().enumerate() {
        by_element.entry(s.element).or_default().push(j);
    }
    let bounds: Vec<Option<PlaneFit>> = (0..surfaces.len())
        .map(|j| {
            let siblings = by_element.get(&surfaces[j].element).map_or(&[][..], |v| v);
            fits[j].filter(|f| {
                centroid_offset(&surfaces[j], f).abs() <= opts.agree_tol
                    || (supports_its_design(&surfaces[j], f, cloud, &assigned[j])
                        && !on_sibling_plane(j, surfaces, siblings, f, opts.agree_tol))
            })
        })
        .collect();
    let well_seen: Vec<bool> = (0..surfaces.len())
        .map(|j| well_seen(&surfaces[j], bounds[j].as_ref(), cloud, &assigned[j], opts))
        .collect();
    let bounds = Bounds {
        fits: &bounds,
        well_seen: &well_seen,
    };
    let grid = CloudGrid::new(cloud);
    let shared = Shared {
        surfaces,
        cloud,
        assigned,
        fits: &fits,
        bounds: &bounds,
        model: &model,
        grid: &grid,
    };
    (0..surfaces.len())
        .map(|i| measure_one(i, &shared, opts))
        .collect()
}

/// What every surface's measurement reads: the design, the cloud and the first pass's fits.
struct Shared<'a> {
    surfaces: &'a [Surface],
    cloud: &'a PointCloud,
    assigned: &'a [Vec<u32>],
    fits: &'a [Option<PlaneFit>],
    bounds: &'a Bounds<'a>,
    model: &'a EndModel,
    grid: &'a CloudGrid,
}

fn measure_one(i: usize, sh: &Shared<'_>, opts: &MeasureOptions) -> Option<Measurement> {
    let Shared {
        surfaces,
        cloud,
        assigned,
        fits,
        bounds,
        model,
        grid,
    } = *sh;
    let s = &surfaces[i];
    let idx: &[u32] = assigned.get(i).map_or(&[], |v| v.as_slice());
    let fit = fits[i]?;
    let n = s.frame.normal;
    // The built frame: the design frame moved onto the built plane, axes projected into it, so
    // that built coordinates compare with the design's and translation cancels in lengths.
    let nb = fit.plane.normal;
    let denom = nb.dot(&n);
    let t = (fit.plane.offset - nb.dot(&s.frame.origin.coords)) / denom;
    let origin = s.frame.origin + n.into_inner() * t;
    let u =
        UnitVector3::new_normalize(s.frame.u.into_inner() - nb.into_inner() * s.frame.u.dot(&nb));
    let v = UnitVector3::new_normalize(nb.cross(&u) * nb.cross(&u).dot(&s.frame.v).signum());
    let frame = crate::geom::PlaneFrame {
        origin,
        u,
        v,
        normal: nb,
    };
    // Edge points: on the fitted plane, and not crease points whose normals lean towards the
    // neighbouring face (they sit on this plane's extension, e.g. the wall face below a window
    // jamb, and would stretch the jamb past the sill).
    let have_normals = cloud.normals.len() == cloud.len();
    let pts2: Vec<Point2<f64>> = idx
        .iter()
        .filter(|&&k| {
            !have_normals
                || cloud
                    .normals
                    .get(k as usize)
                    .is_some_and(|n| n.dot(&nb).abs() >= 45f64.to_radians().cos())
        })
        .filter_map(|&k| cloud.positions.get(k as usize))
        .filter(|p| fit.plane.signed_distance(p).abs() <= (4.0 * fit.rms).max(0.01))
        .map(|p| frame.to_2d(p))
        .collect();
    let local = MeasureOptions {
        spacing: opts.spacing.max(point_spacing(&pts2)),
        ..*opts
    };
    let opts = &local;
    let pts2 = near_patches(s, pts2, opts.spacing);
    let offset = centroid_offset(s, &fit);
    let ctx = EndContext {
        s,
        frame: &frame,
        surfaces,
        bounds,
        cloud,
        assigned,
        opts,
        sigma_pt: fit.rms.max(0.5e-3),
        grid,
        plane_tol: (4.0 * fit.rms).max(0.01),
    };
    // Pass 1 finds the ends with the design's bands; pass 2 again with the bands mapped onto
    // the built surface, since a face that grew or moved puts its end bands elsewhere (a wall
    // 15 cm taller has no points in the design's top band and points above it).
    let identity = [Affine1::IDENTITY; 2];
    let first = ctx.ends(&model.ends[i], &pts2, &identity);
    let map = [0, 1].map(|a| first.affine(a, &model.ends[i][a]));
    let second = ctx.ends(&model.ends[i], &pts2, &map);
    let map = [0, 1].map(|a| second.affine(a, &model.ends[i][a]));
    let design_pts: Vec<Point2<f64>> = pts2
        .iter()
        .map(|p| Point2::new(map[0].inverse(p.x), map[1].inverse(p.y)))
        .collect();
    let coverage = coverage(s, &design_pts, opts.spacing);
    let Ends {
        built,
        unc,
        evidence,
    } = second;
    Some(Measurement {
        plane: fit.plane,
        points: fit.inliers,
        rms: fit.rms,
        offset,
        coverage,
        built,
        uncertainty: unc,
        evidence,
    })
}

/// Points asked for [`point_spacing`], evenly strided: enough for a stable median.
const SPACING_SAMPLE: usize = 2000;

/// Median distance from a surface's points to their nearest neighbour, metres (0 for fewer
/// than two points).
fn point_spacing(pts: &[Point2<f64>]) -> f64 {
    if pts.len() < 2 {
        return 0.0;
    }
    let p3: Vec<Point3<f64>> = pts.iter().map(|p| Point3::new(p.x, p.y, 0.0)).collect();
    let tree = crate::spatial::Knn::new(&p3);
    let step = (p3.len() / SPACING_SAMPLE).max(1);
    let mut d: Vec<f64> = (p3.iter().step_by(step))
        .filter_map(|p| tree.nearest_k(p, 2).get(1).map(|x| x.1))
        .collect();
    d.sort_unstable_by(f64::total_cmp);
    d.get(d.len() / 2).copied().unwrap_or(0.0)
}

/// Signed offset of the built plane from the design plane, at the design centroid.
fn centroid_offset(s: &Surface, fit: &PlaneFit) -> f64 {
    let n = s.frame.normal;
    let nb = fit.plane.normal;
    (fit.plane.offset - nb.dot(&s.centroid.coords)) / nb.dot(&n)
}
