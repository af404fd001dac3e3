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

pub mod deviation;

use crate::cloud::PointCloud;
use crate::design::Surface;
use crate::geom::{
    median, polygon_distance, robust_sigma, segment_distance, Plane, Point2, Point3, UnitVector3,
    Vector3,
};
pub use crate::geom::{point_in_ring, point_in_surface};
use crate::spatial::CellGrid;
use nalgebra::{Matrix3, SymmetricEigen};

/// Tuning of the measurement; the defaults suit 1–2 cm voxel clouds with a few mm of noise.
#[derive(Debug, Clone, Copy)]
pub struct MeasureOptions {
    /// Point spacing of the cloud (the voxel size), metres.
    pub spacing: f64,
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
}

impl Default for MeasureOptions {
    fn default() -> Self {
        MeasureOptions {
            spacing: 0.02,
            min_coverage: 0.2,
            min_points: 20,
            agree_tol: 0.03,
            search_margin: 0.6,
        }
    }
}

/// How an end of a side was located.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndSource {
    /// From the points: an observed edge.
    Edge,
    /// From the built plane of the bounding design surface.
    BoundingPlane,
    /// Not observed (scan shadow, or a flush seam whose bounding surface was not seen).
    Unobserved,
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
    /// How each end was found: `[[u_min, u_max], [v_min, v_max]]`.
    pub ends: [[EndSource; 2]; 2],
}

/// A plane fitted to points, with its quality.
#[derive(Debug, Clone, Copy)]
pub struct PlaneFit {
    /// The plane, normal oriented towards `orient`.
    pub plane: Plane,
    /// Centroid of the inliers.
    pub centroid: Point3<f64>,
    /// RMS residual of the inliers.
    pub rms: f64,
    /// Number of inliers.
    pub inliers: usize,
}

/// Least-squares plane through points, refitted twice without points beyond 3 robust sigmas.
pub fn fit_plane(points: &[Point3<f64>], orient: &UnitVector3<f64>) -> Option<PlaneFit> {
    let mut keep: Vec<Point3<f64>> = points.to_vec();
    let mut fit = pca_plane(&keep, orient)?;
    for _ in 0..2 {
        let mut r: Vec<f64> = keep
            .iter()
            .map(|p| fit.plane.signed_distance(p).abs())
            .collect();
        let cut = (3.0 * robust_sigma(&mut r)).max(0.002);
        let next: Vec<Point3<f64>> = keep
            .iter()
            .copied()
            .filter(|p| fit.plane.signed_distance(p).abs() <= cut)
            .collect();
        if next.len() < 3 || next.len() == keep.len() {
            break;
        }
        keep = next;
        fit = pca_plane(&keep, orient)?;
    }
    Some(fit)
}

/// A plane with a given normal through the robust centre of the points (median offset, then
/// the mean of the points within three robust sigmas of it).
pub fn fixed_normal_fit(points: &[Point3<f64>], normal: UnitVector3<f64>) -> Option<PlaneFit> {
    if points.len() < 3 {
        return None;
    }
    let mut h: Vec<f64> = points.iter().map(|p| normal.dot(&p.coords)).collect();
    let med = median(&mut h);
    let mut dev: Vec<f64> = h.iter().map(|x| x - med).collect();
    let cut = (3.0 * robust_sigma(&mut dev)).max(0.002);
    let keep: Vec<&Point3<f64>> = points
        .iter()
        .filter(|p| (normal.dot(&p.coords) - med).abs() <= cut)
        .collect();
    let n = keep.len().max(1) as f64;
    let c = keep.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let plane = Plane::from_point_normal(&Point3::from(c), normal);
    let rms = (keep
        .iter()
        .map(|p| plane.signed_distance(p).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    Some(PlaneFit {
        plane,
        centroid: Point3::from(c),
        rms,
        inliers: keep.len(),
    })
}

fn pca_plane(points: &[Point3<f64>], orient: &UnitVector3<f64>) -> Option<PlaneFit> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov / n);
    // SymmetricEigen does not sort: pick the smallest eigenvalue explicitly.
    let (i, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let mut normal: Vector3<f64> = eig.eigenvectors.column(i).into_owned();
    if normal.dot(orient) < 0.0 {
        normal = -normal;
    }
    let normal = UnitVector3::try_new(normal, 1e-12)?;
    let centroid = Point3::from(c);
    let plane = Plane::from_point_normal(&centroid, normal);
    let rms = (points
        .iter()
        .map(|p| plane.signed_distance(p).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    Some(PlaneFit {
        plane,
        centroid,
        rms,
        inliers: points.len(),
    })
}

/// What the design says about one end of one side of a surface.
#[derive(Debug, Clone, Default)]
struct EndInfo {
    /// Design coordinate of the end along the side's axis.
    design: f64,
    /// Bands (along the other axis) whose design extreme is this end: (lo, hi).
    bands: Vec<(f64, f64)>,
    /// The surface continues flush into a coplanar surface of another element here.
    flush: bool,
    /// Surfaces whose planes bound this end.
    bounding: Vec<usize>,
}

/// Precomputed design-side geometry of every end of every surface.
#[derive(Debug, Clone)]
pub struct EndModel {
    ends: Vec<[[EndInfo; 2]; 2]>,
}

const PLANE_TOL: f64 = 0.003;

/// How near an end line a bounding surface's points must be seen, metres.
const BOUND_REACH: f64 = 0.3;
/// How many of them.
const BOUND_POINTS: usize = 8;

impl EndModel {
    /// Works out, for each surface side end, its end bands, flush seams and bounding surfaces.
    pub fn new(surfaces: &[Surface]) -> Self {
        let ends = surfaces
            .iter()
            .enumerate()
            .map(|(i, s)| end_infos(i, s, surfaces))
            .collect();
        EndModel { ends }
    }

    /// The end model of surfaces moved with their elements (`located`), with the seams and
    /// bounding neighbours of the design (`design`, same surfaces unmoved).
    ///
    /// Which face bounds which is topology, and a building keeps it when an element is built
    /// elsewhere: a column built 55 cm along its facade still stands under the slab edge that
    /// grew to reach it, and still ends on the wall faces either side. Worked out on the moved
    /// surfaces instead, the column's face would lose its seam with the slab edge (whose design
    /// polygon stops short of the moved column) and measure the slab edge as its own height.
    /// A seam found either way is kept: a seam only ever withholds an end that the points
    /// cannot show.
    pub fn located(design: &[Surface], located: &[Surface]) -> Self {
        let moved = EndModel::new(located);
        if design.len() != located.len() {
            return moved;
        }
        let mut model = EndModel::new(design);
        for (d, m) in model.ends.iter_mut().zip(moved.ends) {
            for (da, ma) in d.iter_mut().zip(m) {
                for (de, me) in da.iter_mut().zip(ma) {
                    de.flush |= me.flush;
                }
            }
        }
        model
    }
}

#[allow(clippy::needless_range_loop)] // `axis` indexes several per-axis arrays at once.
fn end_infos(i: usize, s: &Surface, all: &[Surface]) -> [[EndInfo; 2]; 2] {
    let mut out: [[EndInfo; 2]; 2] = Default::default();
    for axis in 0..2 {
        let other = 1 - axis;
        let [lo, hi] = s.extent[other];
        let nb = (((hi - lo) / 0.25).round() as usize).clamp(3, 12);
        let bands: Vec<(f64, f64)> = (0..nb)
            .map(|k| {
                let a = lo + (hi - lo) * k as f64 / nb as f64;
                let b = lo + (hi - lo) * (k + 1) as f64 / nb as f64;
                (a, b)
            })
            .collect();
        for (e, end) in out[axis].iter_mut().enumerate() {
            let design = s.extent[axis][e];
            let is_max = e == 1;
            end.design = design;
            end.bands = bands
                .iter()
                .copied()
                .filter(|&(a, b)| {
                    ring_extreme_in_band(&s.rings[..1.min(s.rings.len())], axis, a, b, is_max)
                        .is_some_and(|x| (x - design).abs() < 0.01)
                })
                .collect();
            let p0 = s.frame.to_3d(&axis_point(axis, design, lo));
            let p1 = s.frame.to_3d(&axis_point(axis, design, hi));
            let dir = if axis == 0 { s.frame.u } else { s.frame.v };
            let across_line = |t: &Surface| {
                let tp = t.frame.plane();
                t.frame.normal.dot(&dir).abs() > 10f64.to_radians().cos()
                    && tp.signed_distance(&p0).abs() < PLANE_TOL
                    && tp.signed_distance(&p1).abs() < PLANE_TOL
            };
            let mut seam_elements = Vec::new();
            for (j, t) in all.iter().enumerate() {
                if j == i {
                    continue;
                }
                let tn = t.frame.normal;
                let tp = t.frame.plane();
                let near = segment_near_surface(&p0, &p1, t, 0.05);
                if !near {
                    continue;
                }
                if tn.dot(&s.frame.normal) > 0.999 && (tp.signed_distance(&p0)).abs() < PLANE_TOL {
                    // Coplanar, same side: a seam if t's polygon reaches the end line.
                    if flush_at(s, t, axis, design) {
                        end.flush = true;
                        seam_elements.push(t.element);
                    }
                } else if across_line(t) {
                    end.bounding.push(j);
                }
            }
            // A flush seam (a column under a slab edge, the facade running on) is met at most
            // by a strip nobody sees; it lies in the plane of the faces of the element across
            // it (the slab's underside, the floor above), wherever those are seen.
            if end.flush {
                for j in 0..all.len() {
                    if j != i
                        && seam_elements.contains(&all[j].element)
                        && across_line(&all[j])
                        && !end.bounding.contains(&j)
                    {
                        end.bounding.push(j);
                    }
                }
            }
            // A bounding face is often a strip nobody sees (the 5 cm of slab top outside a
            // recessed wall); its element's coplanar faces (the floor beyond the wall) lie in
            // the same plane built as designed, and are seen.
            let direct = end.bounding.clone();
            for &k in &direct {
                let b = &all[k];
                for (j, t) in all.iter().enumerate() {
                    if j != i
                        && t.element == b.element
                        && t.frame.normal.dot(&b.frame.normal) > 0.999
                        && b.frame.plane().signed_distance(&t.centroid).abs() < PLANE_TOL
                        && !end.bounding.contains(&j)
                    {
                        end.bounding.push(j);
                    }
                }
            }
        }
    }
    out
}

fn axis_point(axis: usize, along: f64, across: f64) -> Point2<f64> {
    if axis == 0 {
        Point2::new(along, across)
    } else {
        Point2::new(across, along)
    }
}

/// True when surface `t` comes within `d` of the 3D segment p0-p1 (checked on t's polygon edges).
fn segment_near_surface(p0: &Point3<f64>, p1: &Point3<f64>, t: &Surface, d: f64) -> bool {
    let q0 = t.frame.to_2d(p0);
    let q1 = t.frame.to_2d(p1);
    let h0 = t.frame.height(p0);
    let h1 = t.frame.height(p1);
    if h0.abs() > d && h1.abs() > d && h0.signum() == h1.signum() {
        return false;
    }
    // Distance in t's plane between the projected segment and t's polygon (inside counts as 0).
    let Some(outer) = t.rings.first() else {
        return false;
    };
    if point_in_ring(outer, &q0) || point_in_ring(outer, &q1) {
        return true;
    }
    (0..outer.len()).any(|k| seg_seg_dist(&q0, &q1, &outer[k], &outer[(k + 1) % outer.len()]) <= d)
}

/// True when coplanar surface `t` touches `s`'s end line `axis = design` from beyond it.
fn flush_at(s: &Surface, t: &Surface, axis: usize, design: f64) -> bool {
    let Some(outer) = t.rings.first() else {
        return false;
    };
    let pts: Vec<Point2<f64>> = outer
        .iter()
        .map(|q| s.frame.to_2d(&t.frame.to_3d(q)))
        .collect();
    let other = 1 - axis;
    let [lo, hi] = s.extent[other];
    let (mn, mx) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[axis]), b.max(p[axis]))
        });
    let (omn, omx) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[other]), b.max(p[other]))
        });
    let touches = (mn - design).abs() < PLANE_TOL || (mx - design).abs() < PLANE_TOL;
    touches && omx > lo + 0.01 && omn < hi - 0.01
}

/// The extreme coordinate along `axis` of the rings' parts inside the band `lo..hi` of the other axis.
pub fn ring_extreme_in_band(
    rings: &[Vec<Point2<f64>>],
    axis: usize,
    lo: f64,
    hi: f64,
    max: bool,
) -> Option<f64> {
    let other = 1 - axis;
    let mut best: Option<f64> = None;
    let mut take = |x: f64| {
        best = Some(match best {
            None => x,
            Some(b) if max => b.max(x),
            Some(b) => b.min(x),
        })
    };
    for ring in rings {
        for k in 0..ring.len() {
            let a = ring[k];
            let b = ring[(k + 1) % ring.len()];
            let (ta, tb) = (a[other], b[other]);
            // Clip the edge to the band in the other coordinate.
            let (t0, t1) = if (tb - ta).abs() < 1e-15 {
                if ta < lo || ta > hi {
                    continue;
                }
                (0.0, 1.0)
            } else {
                let s0 = (lo - ta) / (tb - ta);
                let s1 = (hi - ta) / (tb - ta);
                let (s0, s1) = (s0.min(s1).max(0.0), s0.max(s1).min(1.0));
                if s0 > s1 {
                    continue;
                }
                (s0, s1)
            };
            take(a[axis] + (b[axis] - a[axis]) * t0);
            take(a[axis] + (b[axis] - a[axis]) * t1);
        }
    }
    best
}

fn seg_seg_dist(a0: &Point2<f64>, a1: &Point2<f64>, b0: &Point2<f64>, b1: &Point2<f64>) -> f64 {
    let cross = |o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>| (a - o).perp(&(b - o));
    let d1 = cross(b0, b1, a0);
    let d2 = cross(b0, b1, a1);
    let d3 = cross(a0, a1, b0);
    let d4 = cross(a0, a1, b1);
    if ((d1 > 0.0) != (d2 > 0.0)) && ((d3 > 0.0) != (d4 > 0.0)) {
        return 0.0;
    }
    segment_distance(a0, b0, b1)
        .min(segment_distance(a1, b0, b1))
        .min(segment_distance(b0, a0, a1))
        .min(segment_distance(b1, a0, a1))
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
    let bounds: Vec<Option<PlaneFit>> = (0..surfaces.len())
        .map(|j| {
            fits[j].filter(|f| {
                centroid_offset(&surfaces[j], f).abs() <= opts.agree_tol
                    || supports_its_design(&surfaces[j], f, cloud, &assigned[j])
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
    (0..surfaces.len())
        .map(|i| measure_one(i, surfaces, cloud, assigned, &fits, &bounds, &model, opts))
        .collect()
}

/// The planes that may bound neighbouring surfaces, and which of them are seen over a fair
/// share of their own polygon.
struct Bounds<'a> {
    fits: &'a [Option<PlaneFit>],
    well_seen: &'a [bool],
}

/// How far short of a crease its faces' points may stop, in point spacings: segmentation
/// leaves out the blended-normal band along it, measured 1.0–1.1 neighbourhood radii wide
/// (radius 2.5 spacings) and straddling the crease, so each face loses up to about 1.4.
const CREASE_GAP_SPACINGS: f64 = 1.5;

/// Whether a surface's fitted plane rests on points over at least [`WELL_SEEN`] of its polygon
/// (a floor seen across the room, not a few points of a hidden face).
fn well_seen(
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
fn supports_its_design(s: &Surface, fit: &PlaneFit, cloud: &PointCloud, idx: &[u32]) -> bool {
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

#[allow(clippy::too_many_arguments)]
fn measure_one(
    i: usize,
    surfaces: &[Surface],
    cloud: &PointCloud,
    assigned: &[Vec<u32>],
    fits: &[Option<PlaneFit>],
    bounds: &Bounds<'_>,
    model: &EndModel,
    opts: &MeasureOptions,
) -> Option<Measurement> {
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
        built, unc, ends, ..
    } = second;
    Some(Measurement {
        plane: fit.plane,
        points: fit.inliers,
        rms: fit.rms,
        offset,
        coverage,
        built,
        uncertainty: unc,
        ends,
    })
}

/// How far from its design polygon a patch of a surface's points may start, metres: a strip
/// built a few centimetres off still touches it; the same element's other strip on the far
/// side of a wall (0.2 m away, coplanar) does not.
const PATCH_REACH: f64 = 0.1;

/// The points in patches (connected on a grid of a few spacings) that reach the design
/// polygon. Matching may hand a surface coplanar points of another face of the same plane —
/// a column's second strip beyond the wall, the next beam's underside beyond a column — and
/// those would stretch its sides to the far patch. Occlusion splits a face into patches too,
/// but each of those still overlaps the design polygon. With no patch near, all are kept.
fn near_patches(s: &Surface, pts: Vec<Point2<f64>>, spacing: f64) -> Vec<Point2<f64>> {
    let cell = (2.5 * spacing).max(0.03);
    let mut cells: CellGrid<2, usize> = CellGrid::new(cell);
    for p in &pts {
        let n = cells.len();
        cells.entry(cells.key([p.x, p.y])).or_insert(n);
    }
    // Union-find over occupied cells, 8-connected.
    let mut parent: Vec<usize> = (0..cells.len()).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for (&[x, y], &i) in cells.iter() {
        for (dx, dy) in [(1, 0), (0, 1), (1, 1), (1, -1)] {
            if let Some(&j) = cells.get(&[x + dx, y + dy]) {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
    }
    let mut near = vec![false; cells.len()];
    for (&[x, y], &i) in cells.iter() {
        let root = find(&mut parent, i);
        if near[root] {
            continue;
        }
        let c = Point2::new((x as f64 + 0.5) * cell, (y as f64 + 0.5) * cell);
        if polygon_distance(&s.rings, &c) <= PATCH_REACH + cell {
            near[root] = true;
        }
    }
    if !near.iter().any(|&b| b) {
        return pts;
    }
    pts.into_iter()
        .filter(|p| {
            cells
                .get(&cells.key([p.x, p.y]))
                .is_some_and(|&i| near[find(&mut parent, i)])
        })
        .collect()
}

/// A 1D affine map `x -> a + b·x` from design to built coordinates along one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Affine1 {
    a: f64,
    b: f64,
}

impl Affine1 {
    const IDENTITY: Affine1 = Affine1 { a: 0.0, b: 1.0 };

    fn apply(&self, x: f64) -> f64 {
        self.a + self.b * x
    }

    fn inverse(&self, y: f64) -> f64 {
        (y - self.a) / self.b
    }
}

/// The ends of both sides of one surface as found.
#[derive(Debug, Clone, Copy)]
struct Ends {
    pos: [[Option<f64>; 2]; 2],
    built: [Option<f64>; 2],
    unc: [f64; 2],
    ends: [[EndSource; 2]; 2],
}

impl Ends {
    /// The design→built map along `axis`: both ends found gives the full map, one end a shift.
    fn affine(&self, axis: usize, info: &[EndInfo; 2]) -> Affine1 {
        let [d0, d1] = [info[0].design, info[1].design];
        match self.pos[axis] {
            [Some(b0), Some(b1)] if (d1 - d0).abs() > 1e-9 => {
                let b = (b1 - b0) / (d1 - d0);
                if b > 0.2 {
                    Affine1 { a: b0 - b * d0, b }
                } else {
                    Affine1::IDENTITY
                }
            }
            [Some(b0), None] => Affine1 { a: b0 - d0, b: 1.0 },
            [None, Some(b1)] => Affine1 { a: b1 - d1, b: 1.0 },
            _ => Affine1::IDENTITY,
        }
    }
}

/// What finding the ends of one surface needs.
struct EndContext<'a> {
    s: &'a Surface,
    frame: &'a crate::geom::PlaneFrame,
    surfaces: &'a [Surface],
    bounds: &'a Bounds<'a>,
    cloud: &'a PointCloud,
    assigned: &'a [Vec<u32>],
    opts: &'a MeasureOptions,
    sigma_pt: f64,
}

impl EndContext<'_> {
    /// Whether bounding surface `j`'s built plane can place the end `line`: it is seen over a
    /// fair share of its polygon, or a few of its points lie on it within [`BOUND_REACH`] of
    /// the line. A plane fitted to a few points elsewhere says nothing about this end: under
    /// occlusion a wall's hidden inner face may be matched to a few points near its design
    /// plane far from the window it bounds, while the wall was built 6 cm off.
    fn seen_near(&self, j: usize, line: &[Point3<f64>; 2]) -> bool {
        if self.bounds.well_seen.get(j).copied().unwrap_or(false) {
            return true;
        }
        let (Some(Some(fit)), Some(idx)) = (self.bounds.fits.get(j), self.assigned.get(j)) else {
            return false;
        };
        let tol = (4.0 * fit.rms).max(0.01);
        idx.iter()
            .filter_map(|&k| self.cloud.positions.get(k as usize))
            .filter(|p| fit.plane.signed_distance(p).abs() <= tol)
            .filter(|p| segment_distance(p, &line[0], &line[1]) <= BOUND_REACH)
            .take(BOUND_POINTS)
            .count()
            >= BOUND_POINTS
    }

    /// Finds every end, with the end bands of each side mapped by the other axis' map.
    #[allow(clippy::needless_range_loop)] // `axis` indexes several per-axis arrays at once.
    fn ends(&self, infos: &[[EndInfo; 2]; 2], pts2: &[Point2<f64>], map: &[Affine1; 2]) -> Ends {
        let (s, opts) = (self.s, self.opts);
        let mut out = Ends {
            pos: [[None; 2]; 2],
            built: [None; 2],
            unc: [0.0; 2],
            ends: [[EndSource::Unobserved; 2]; 2],
        };
        for axis in 0..2 {
            let other = 1 - axis;
            let mut sig = [0.0; 2];
            for e in 0..2 {
                let info = &infos[axis][e];
                let across = [
                    map[other].apply(s.extent[other][0]),
                    map[other].apply(s.extent[other][1]),
                ];
                // Keep clear of the perpendicular ends, where the neighbouring faces' points are.
                let inset = (1.5 * opts.spacing).min(0.2 * (across[1] - across[0]).abs());
                let bands: Vec<(f64, f64)> = info
                    .bands
                    .iter()
                    .map(|&(lo, hi)| {
                        (
                            map[other].apply(lo).max(across[0] + inset),
                            map[other].apply(hi).min(across[1] - inset),
                        )
                    })
                    .filter(|(lo, hi)| hi > lo)
                    .collect();
                let sign = if e == 1 { 1.0 } else { -1.0 };
                let window = info.design + sign * (opts.search_margin - 2.0 * opts.spacing);
                let edge = observed_edge(pts2, axis, e == 1, &bands, opts)
                    .filter(|x| sign * (x.0 - window) < 0.0);
                let [lo, hi] = s.extent[other];
                let line = [lo, hi].map(|x| s.frame.to_3d(&axis_point(axis, info.design, x)));
                let seen_near = |j: usize| self.seen_near(j, &line);
                let bound = bounding_position(
                    s,
                    self.frame,
                    axis,
                    info,
                    self.surfaces,
                    self.bounds.fits,
                    &seen_near,
                );
                // An edge found where the design has a crease stops short of the crease
                // itself by anything up to the blended band: that one-sided gap is part of
                // the end's uncertainty (a rectangular distribution over it).
                let crease_gap = CREASE_GAP_SPACINGS * opts.spacing / 3f64.sqrt();
                // Positive: the observed edge lies beyond (outward of) the other position.
                let beyond = |x: f64, of: f64| sign * (x - of);
                let pick = match (edge, bound, info.flush) {
                    (_, Some(b), true) => Some((b, EndSource::BoundingPlane)),
                    (_, None, true) => None,
                    // Points running past the bounding plane: the design's neighbour is not
                    // where this face ends any more (a moved partition); the points are the
                    // evidence.
                    // Unless the points stop at it and resume farther out: those lie beyond
                    // the body of a neighbour that stands there (a strip's window reaching
                    // through a column moved onto it picks up the next bay's strip).
                    (Some(x), Some(b), false)
                        if beyond(x.0, b.0) > opts.agree_tol
                            && !stops_at(pts2, axis, e == 1, &bands, b.0, opts.spacing) =>
                    {
                        Some(((x.0, x.1.hypot(crease_gap)), EndSource::Edge))
                    }
                    // Short of it or agreeing: the face runs to its neighbour, the rest is shadow.
                    (_, Some(b), false) => Some((b, EndSource::BoundingPlane)),
                    // Points stopping short of a free end prove nothing: the rest may lie in a
                    // scan shadow — behind furniture, or seen by no station, where no occluder
                    // was scanned at all. Only an edge at or beyond the design end is observed.
                    // An end the design closes with a perpendicular face is a crease, and
                    // crease points are left out above: the points stop up to a spacing or
                    // two short of it. Without that face's plane only points reaching the
                    // design end show where it is.
                    (Some(x), None, false) if !info.bounding.is_empty() => {
                        let short = -beyond(x.0, info.design) > 0.5 * opts.spacing;
                        (!short).then_some(((x.0, x.1.hypot(crease_gap)), EndSource::Edge))
                    }
                    (Some(x), None, false) => {
                        let short = -beyond(x.0, info.design) > opts.agree_tol;
                        (!short).then_some((x, EndSource::Edge))
                    }
                    (None, None, false) => None,
                };
                if let Some(((p, sg), src)) = pick {
                    out.pos[axis][e] = Some(p);
                    // Plus a systematic part: every end sits on voxel centroids, which near a
                    // crease blend the two faces; a sixth of the spacing per end (3 mm at 2 cm)
                    // is what the generated cases show beside the statistical part.
                    let systematic = opts.spacing / 6.0;
                    sig[e] = sg.max(self.sigma_pt / 4.0).hypot(systematic);
                    out.ends[axis][e] = src;
                }
            }
            if let [Some(p0), Some(p1)] = out.pos[axis] {
                out.built[axis] = Some(p1 - p0);
                out.unc[axis] = 2.0 * (sig[0] * sig[0] + sig[1] * sig[1]).sqrt();
            }
        }
        out
    }
}

/// Signed offset of the built plane from the design plane, at the design centroid.
fn centroid_offset(s: &Surface, fit: &PlaneFit) -> f64 {
    let n = s.frame.normal;
    let nb = fit.plane.normal;
    (fit.plane.offset - nb.dot(&s.centroid.coords)) / nb.dot(&n)
}

/// Observed fraction of the design polygon: cells of a grid over it that hold a point.
fn coverage(s: &Surface, pts: &[Point2<f64>], spacing: f64) -> f64 {
    let cell = (2.5 * spacing).max(0.02);
    let [[u0, u1], [v0, v1]] = s.extent;
    let nu = (((u1 - u0) / cell).ceil() as usize).max(1);
    let nv = (((v1 - v0) / cell).ceil() as usize).max(1);
    if nu.saturating_mul(nv) > 50_000_000 {
        return 0.0;
    }
    let cu = (u1 - u0) / nu as f64;
    let cv = (v1 - v0) / nv as f64;
    let mut hit = vec![false; nu * nv];
    for p in pts {
        let iu = ((p.x - u0) / cu).floor();
        let iv = ((p.y - v0) / cv).floor();
        if iu >= 0.0 && iv >= 0.0 && (iu as usize) < nu && (iv as usize) < nv {
            hit[iv as usize * nu + iu as usize] = true;
        }
    }
    let (mut inside, mut seen) = (0usize, 0usize);
    for iv in 0..nv {
        for iu in 0..nu {
            let c = Point2::new(u0 + (iu as f64 + 0.5) * cu, v0 + (iv as f64 + 0.5) * cv);
            if point_in_surface(&s.rings, &c) {
                inside += 1;
                seen += hit[iv * nu + iu] as usize;
            }
        }
    }
    if inside == 0 {
        // A strip narrower than a cell: judge by whether points lie along it at all.
        return if pts.is_empty() { 0.0 } else { 1.0 };
    }
    seen as f64 / inside as f64
}

/// The end position from the points, with its standard uncertainty, when the end is observed:
/// the band extremes agree near the farthest one in enough end bands. Occlusion only shortens a
/// band, so the farthest agreeing bands are the edge and the others are shadows.
fn observed_edge(
    pts: &[Point2<f64>],
    axis: usize,
    is_max: bool,
    bands: &[(f64, f64)],
    opts: &MeasureOptions,
) -> Option<(f64, f64)> {
    if bands.is_empty() {
        return None;
    }
    let other = 1 - axis;
    let sign = if is_max { 1.0 } else { -1.0 };
    let h = opts.spacing;
    let mut extremes: Vec<f64> = Vec::with_capacity(bands.len());
    let mut xs: Vec<f64> = Vec::new();
    for &(lo, hi) in bands {
        xs.clear();
        xs.extend(
            pts.iter()
                .filter(|p| p[other] >= lo && p[other] < hi)
                .map(|p| sign * p[axis]),
        );
        if xs.len() < 2 {
            continue;
        }
        xs.sort_unstable_by(|a, b| b.total_cmp(a));
        // One stray point may not stretch a side: the farthest point counts when another
        // lies within one and a half cells of it (the next row), else the second-farthest does. (Always taking the
        // second-farthest drops the last row of cells, which on a scan sparser than the voxel
        // grid often holds a single point in the band: up to a cell short.)
        let row = if xs[0] - xs[1] <= 1.5 * h {
            &xs[..]
        } else {
            &xs[1..]
        };
        // Each of the last row's k voxel centroids lies up to half a cell inside the edge
        // (the centre of the covered part); the farthest of them h / 2(k+1) on average.
        let k = row.iter().take_while(|&&x| row[0] - x <= h).count();
        extremes.push(row[0] + h / (2.0 * (k as f64 + 1.0)));
    }
    let needed = (bands.len() as f64 * 0.25).ceil().max(1.0) as usize;
    // The farthest extreme that another lies within a cell of (when a quarter of the bands is
    // two or more): a band whose last point is a stray 3 cm out would otherwise anchor the
    // agreement window there and keep only the highest of the true extremes.
    let company = needed.min(2);
    let far = extremes
        .iter()
        .copied()
        .filter(|x| extremes.iter().filter(|y| (x - *y).abs() <= h).count() >= company)
        .fold(f64::NEG_INFINITY, f64::max);
    if !far.is_finite() {
        return None;
    }
    let tol = opts.agree_tol.min(0.02).max(1.5 * h);
    let agree: Vec<f64> = extremes
        .iter()
        .copied()
        .filter(|x| far - x <= tol && *x <= far)
        .collect();
    if agree.len() < needed {
        return None;
    }
    let mean = agree.iter().sum::<f64>() / agree.len() as f64;
    let sd = (agree.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / agree.len() as f64).sqrt();
    let pos = sign * mean;
    // The shortfall's spread (centroids up to half a cell inside) is carried, not corrected.
    let sigma = ((h / 8.0).powi(2) + sd * sd / agree.len() as f64).sqrt();
    Some((pos, sigma))
}

/// True when the points stop at `at` (outward along `axis`) and resume only farther out: in a
/// quarter of the end bands or more some lie within four cells inside it, and in most of those
/// none lies between one and a half and four cells past it.
fn stops_at(
    pts: &[Point2<f64>],
    axis: usize,
    is_max: bool,
    bands: &[(f64, f64)],
    at: f64,
    h: f64,
) -> bool {
    let other = 1 - axis;
    let sign = if is_max { 1.0 } else { -1.0 };
    let (mut near, mut stopped) = (0usize, 0usize);
    for &(lo, hi) in bands {
        let ds = || {
            pts.iter()
                .filter(move |p| p[other] >= lo && p[other] < hi)
                .map(move |p| sign * (p[axis] - at))
        };
        if ds().any(|d| (-4.0 * h..=0.5 * h).contains(&d)) {
            near += 1;
            if !ds().any(|d| d > 1.5 * h && d <= 4.0 * h) {
                stopped += 1;
            }
        }
    }
    near as f64 >= 0.25 * bands.len() as f64 && stopped as f64 > 0.5 * near as f64
}

/// The end position from the built plane of an observed bounding surface, at mid-side.
fn bounding_position(
    s: &Surface,
    frame: &crate::geom::PlaneFrame,
    axis: usize,
    info: &EndInfo,
    surfaces: &[Surface],
    fits: &[Option<PlaneFit>],
    seen_near: &dyn Fn(usize) -> bool,
) -> Option<(f64, f64)> {
    let other = 1 - axis;
    let mid = 0.5 * (s.extent[other][0] + s.extent[other][1]);
    let dir = if axis == 0 { frame.u } else { frame.v };
    let odir = if axis == 0 { frame.v } else { frame.u };
    let best = info
        .bounding
        .iter()
        .filter_map(|&j| fits[j].map(|f| (j, f)))
        .filter(|&(j, _)| seen_near(j))
        .max_by_key(|(_, f)| f.inliers)?;
    let (j, f) = best;
    let t = &surfaces[j];
    // The bounding face's built position, with its design direction: a slab edge 0.2 m tall or
    // a 5 cm strip pins its offset well but not its tilt, and a tilt extrapolated to the middle
    // of a 3 m wall would move the end by centimetres.
    let plane = Plane::from_point_normal(&f.centroid, t.frame.normal);
    let base = frame.origin + odir.into_inner() * mid;
    let den = plane.normal.dot(&dir);
    if den.abs() < 0.5 {
        return None;
    }
    let x = (plane.offset - plane.normal.dot(&base.coords)) / den;
    let sigma = (f.rms / (f.inliers as f64).sqrt()).max(0.5e-3);
    Some((x, sigma))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(pts: &[[f64; 2]]) -> Vec<Point2<f64>> {
        pts.iter().map(|&[x, y]| Point2::new(x, y)).collect()
    }

    #[test]
    fn band_extremes_of_an_l_shape() {
        let l = vec![ring(&[
            [0., 0.],
            [2., 0.],
            [2., 1.],
            [1., 1.],
            [1., 2.],
            [0., 2.],
        ])];
        assert_eq!(ring_extreme_in_band(&l, 0, 0.0, 0.5, true), Some(2.0));
        assert_eq!(ring_extreme_in_band(&l, 0, 1.5, 2.0, true), Some(1.0));
        assert_eq!(ring_extreme_in_band(&l, 1, 1.5, 2.0, true), Some(1.0));
        assert_eq!(ring_extreme_in_band(&l, 0, 0.0, 2.0, false), Some(0.0));
        assert_eq!(ring_extreme_in_band(&l, 0, 3.0, 4.0, true), None);
    }

    #[test]
    fn plane_fit_ignores_a_stray_cluster() {
        let mut pts: Vec<Point3<f64>> = (0..400)
            .map(|k| Point3::new((k % 20) as f64 * 0.05, (k / 20) as f64 * 0.05, 1.0))
            .collect();
        pts.extend((0..8).map(|k| Point3::new(k as f64 * 0.01, 0.0, 1.3)));
        let f = fit_plane(&pts, &Vector3::z_axis()).unwrap();
        assert!((f.plane.offset - 1.0).abs() < 1e-9, "{}", f.plane.offset);
        assert!(f.plane.normal.z > 0.999999);
    }

    #[test]
    fn point_in_surface_respects_holes() {
        let rings = vec![
            ring(&[[0., 0.], [4., 0.], [4., 3.], [0., 3.]]),
            ring(&[[1., 1.], [1., 2.], [2., 2.], [2., 1.]]),
        ];
        assert!(point_in_surface(&rings, &Point2::new(0.5, 0.5)));
        assert!(!point_in_surface(&rings, &Point2::new(1.5, 1.5)));
        assert!(!point_in_surface(&rings, &Point2::new(5.0, 1.5)));
    }

    use crate::design::Surface;
    use crate::geom::PlaneFrame;
    use rand::{rngs::SmallRng, Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    /// A rectangular design surface spanning `u0..u1` x `v0..v1` of the frame at `origin`.
    fn rect(
        id: &str,
        origin: Point3<f64>,
        normal: Vector3<f64>,
        u: [f64; 2],
        v: [f64; 2],
    ) -> Surface {
        let frame = PlaneFrame::with_surface_axes(origin, UnitVector3::new_normalize(normal));
        let rings = vec![ring(&[
            [u[0], v[0]],
            [u[1], v[0]],
            [u[1], v[1]],
            [u[0], v[1]],
        ])];
        let c = frame.to_3d(&Point2::new(0.5 * (u[0] + u[1]), 0.5 * (v[0] + v[1])));
        Surface {
            id: id.into(),
            element: 0,
            frame,
            rings,
            centroid: c,
            area: (u[1] - u[0]) * (v[1] - v[0]),
            extent: [u, v],
            zone: None,
            zone_kind: None,
        }
    }

    /// Voxel-like samples of a built rectangle (2 cm grid, 3 mm noise), minus a shadow.
    fn sample(
        s: &Surface,
        u: [f64; 2],
        v: [f64; 2],
        shadow: impl Fn(f64, f64) -> bool,
        rng: &mut SmallRng,
        out: &mut Vec<Point3<f64>>,
    ) -> Vec<u32> {
        let noise = Normal::new(0.0, 0.002).unwrap();
        let mut idx = Vec::new();
        let step = 0.02;
        let mut a = u[0] + rng.random::<f64>() * step;
        while a < u[1] {
            let mut b = v[0] + rng.random::<f64>() * step;
            while b < v[1] {
                if !shadow(a, b) {
                    let p = s.frame.to_3d(&Point2::new(a, b));
                    let d = Vector3::new(noise.sample(rng), noise.sample(rng), noise.sample(rng));
                    idx.push(out.len() as u32);
                    out.push(p + d);
                }
                b += step;
            }
            a += step;
        }
        idx
    }

    /// The measurement of the first surface (the wall of [`scene`]).
    fn wall_of(s: &[Surface], cloud: &PointCloud, a: &[Vec<u32>]) -> Measurement {
        let m = measure_all(s, cloud, a, &MeasureOptions::default());
        m[0].clone().expect("the wall is measured")
    }

    /// A south wall face (normal -y) from x=0.3 to 4.3, z 0..2.6, bounded by the slab top and
    /// two column strips; the as-built wall is 6 cm longer at its east end.
    fn scene(shadow_west: bool, strips: bool) -> (Vec<Surface>, PointCloud, Vec<Vec<u32>>) {
        let wall = rect(
            "w1:0",
            Point3::new(0.0, 0.05, 0.0),
            -Vector3::y(),
            [0.3, 4.3],
            [0.0, 2.6],
        );
        let slab = rect(
            "s1:0",
            Point3::new(0.0, 0.0, 0.0),
            Vector3::z(),
            [0.0, 5.0],
            [0.05, 3.0],
        );
        let west = rect(
            "c1:1",
            Point3::new(0.3, 0.0, 0.0),
            Vector3::x(),
            [0.0, 0.05],
            [0.0, 3.0],
        );
        let east = rect(
            "c2:1",
            Point3::new(4.3, 0.0, 0.0),
            -Vector3::x(),
            [-0.05, 0.0],
            [0.0, 3.0],
        );
        let mut rng = SmallRng::seed_from_u64(7);
        let mut pts = Vec::new();
        let shadow = move |a: f64, _b: f64| shadow_west && a < 0.8;
        let w = sample(&wall, [0.3, 4.36], [0.0, 2.6], shadow, &mut rng, &mut pts);
        let sl = sample(
            &slab,
            [0.0, 5.0],
            [0.05, 3.0],
            |_, _| false,
            &mut rng,
            &mut pts,
        );
        let mut assigned = vec![w, sl];
        let mut surfaces = vec![wall, slab];
        if strips {
            let e_built = rect(
                "c2:1",
                Point3::new(4.36, 0.0, 0.0),
                -Vector3::x(),
                [-0.05, 0.0],
                [0.0, 3.0],
            );
            let a = sample(
                &west,
                [0.0, 0.05],
                [0.0, 3.0],
                |_, _| false,
                &mut rng,
                &mut pts,
            );
            let b = sample(
                &e_built,
                [-0.05, 0.0],
                [0.0, 3.0],
                |_, _| false,
                &mut rng,
                &mut pts,
            );
            surfaces.extend([west, east]);
            assigned.extend([a, b]);
        }
        (
            surfaces,
            PointCloud {
                positions: pts,
                ..Default::default()
            },
            assigned,
        )
    }

    #[test]
    fn a_moved_column_keeps_its_seam_with_the_slab_edge_above() {
        // A column face under a coplanar slab edge; the column built 55 cm along the facade
        // (the slab edge grew to reach it, its design polygon did not).
        let o = Point3::new(0.0, 0.0, 0.0);
        let n = Vector3::new(0.0, -1.0, 0.0);
        let column = rect("c:0", o, n, [0.0, 0.3], [0.0, 3.0]);
        let mut edge = rect("s:0", o, n, [-2.0, 0.3], [3.0, 3.2]);
        edge.element = 1;
        let design = vec![column, edge];
        let mut located = design.clone();
        located[0].frame.origin += Vector3::new(0.55, 0.0, 0.0);
        located[0].centroid += Vector3::new(0.55, 0.0, 0.0);
        assert!(EndModel::new(&design).ends[0][1][1].flush);
        assert!(!EndModel::new(&located).ends[0][1][1].flush);
        assert!(EndModel::located(&design, &located).ends[0][1][1].flush);
    }

    #[test]
    fn a_flush_seam_is_bounded_by_the_faces_across_it() {
        // A column face under a flush slab edge: nothing meets the seam, but the slab's
        // underside (seen inside, far from the facade) lies in the seam's plane.
        let o = Point3::new(0.0, 0.0, 0.0);
        let n = Vector3::new(0.0, -1.0, 0.0);
        let column = rect("c:0", o, n, [0.0, 0.3], [0.0, 3.0]);
        let mut edge = rect("s:0", o, n, [-2.0, 0.3], [3.0, 3.2]);
        edge.element = 1;
        let mut under = rect(
            "s:1",
            Point3::new(0.0, 0.0, 3.0),
            -Vector3::z(),
            [5.0, 6.0],
            [5.0, 6.0],
        );
        under.element = 1;
        let top = &EndModel::new(&[column, edge, under]).ends[0][1][1];
        assert!(top.flush);
        assert_eq!(top.bounding, vec![2]);
    }

    #[test]
    fn an_unseen_bounding_strip_brings_its_coplanar_faces() {
        // A recessed wall standing on a slab: the slab top meeting its foot is a 5 cm strip,
        // the floor beyond is another face of the same slab in the same plane.
        let wall = rect(
            "w:0",
            Point3::new(0.05, 0.0, 3.2),
            -Vector3::x(),
            [0.0, 4.0],
            [0.0, 2.6],
        );
        let mut strip = rect(
            "s:3",
            Point3::new(0.0, 0.0, 3.2),
            Vector3::z(),
            [-5.0, 5.0],
            [-5.0, 5.0],
        );
        strip.element = 2;
        let mut floor = rect(
            "s:5",
            Point3::new(0.0, 0.0, 3.2),
            Vector3::z(),
            [20.0, 21.0],
            [20.0, 21.0],
        );
        floor.element = 2;
        let mut other = floor.clone();
        other.element = 3;
        let foot = &EndModel::new(&[wall, strip, floor, other]).ends[0][1][0];
        assert!(!foot.flush);
        assert_eq!(foot.bounding, vec![1, 2]);
    }

    #[test]
    fn wall_length_and_height_from_edges_and_planes() {
        let (s, cloud, a) = scene(false, true);
        let w = wall_of(&s, &cloud, &a);
        let [l, h] = w.built;
        assert!(
            (l.unwrap() - 4.06).abs() < 0.005,
            "length {l:?} ends {:?}",
            w.ends
        );
        assert!(
            (h.unwrap() - 2.6).abs() < 0.006,
            "height {h:?} ends {:?}",
            w.ends
        );
        assert_eq!(
            w.ends[1][0],
            EndSource::BoundingPlane,
            "the slab top bounds the wall's foot"
        );
        assert!(w.uncertainty[0] < 0.012, "{:?}", w.uncertainty);
        assert!(w.coverage > 0.95, "{}", w.coverage);
        assert!(w.offset.abs() < 0.002);
    }

    #[test]
    fn a_bounding_plane_seen_only_far_from_the_end_does_not_place_it() {
        // The slab is seen only in a strip 2.75 m from the wall, and 4 cm lower there: it says
        // nothing about where the wall's foot is, which the wall's own points show.
        let (s, mut cloud, mut a) = scene(false, true);
        a[1].retain(|&k| cloud.positions[k as usize].y > 2.8);
        for &k in &a[1] {
            cloud.positions[k as usize].z -= 0.04;
        }
        let w = wall_of(&s, &cloud, &a);
        assert_eq!(w.ends[1][0], EndSource::Edge, "{:?}", w.ends);
        assert!((w.built[1].unwrap() - 2.6).abs() < 0.006, "{:?}", w.built);
    }

    #[test]
    fn a_free_edge_seen_sparsely_is_not_short() {
        // Far from every station the last row of cells holds a point here and there: one per
        // end band. The wall still ends at 2.6 m, not a row lower.
        let (s, cloud, mut a) = scene(false, false);
        let mut top: std::collections::HashMap<i64, u32> = Default::default();
        for &k in a[0]
            .iter()
            .filter(|&&k| cloud.positions[k as usize].z > 2.58)
        {
            let p = &cloud.positions[k as usize];
            let e = top.entry((p.x / 0.3).floor() as i64).or_insert(k);
            if p.z > cloud.positions[*e as usize].z {
                *e = k;
            }
        }
        let kept: Vec<u32> = top.into_values().collect();
        a[0].retain(|&k| cloud.positions[k as usize].z <= 2.58 || kept.contains(&k));
        let w = wall_of(&s, &cloud, &a);
        assert_eq!(w.ends[1][1], EndSource::Edge, "{:?}", w.ends);
        assert!((w.built[1].unwrap() - 2.6).abs() < 0.006, "{:?}", w.built);
    }

    #[test]
    fn points_past_a_moved_column_are_not_the_strips() {
        // A 10 cm floor strip along y ends on a column face designed at y = 3.47 and built
        // 0.30 m farther on. Past the column's body its window holds the next bay's coplanar
        // strip (y 3.33-3.47): the strip still ends on the column. (Its free end grew to 6.75.)
        let strip = rect(
            "s1:0",
            Point3::origin(),
            Vector3::z(),
            [0.0, 0.1],
            [3.47, 6.70],
        );
        let mut face = rect(
            "c5:2",
            Point3::new(0.0, 3.47, 0.0),
            Vector3::y(),
            [-0.3, 0.3],
            [0.0, 2.6],
        );
        face.element = 1;
        let mut built = face.clone();
        built.frame.origin.y += 0.30;
        built.centroid.y += 0.30;
        let mut rng = SmallRng::seed_from_u64(11);
        let mut pts = Vec::new();
        let mut a = sample(
            &strip,
            [0.0, 0.1],
            [3.77, 6.75],
            |_, _| false,
            &mut rng,
            &mut pts,
        );
        a.extend(sample(
            &strip,
            [0.0, 0.1],
            [3.33, 3.47],
            |_, _| false,
            &mut rng,
            &mut pts,
        ));
        let c = sample(
            &built,
            [-0.3, 0.3],
            [0.0, 2.6],
            |_, _| false,
            &mut rng,
            &mut pts,
        );
        let cloud = PointCloud {
            positions: pts,
            ..Default::default()
        };
        let m = measure_located(
            &[strip.clone(), face],
            &[strip, built],
            &cloud,
            &[a, c],
            &MeasureOptions::default(),
        );
        let w = m[0].as_ref().unwrap();
        assert_eq!(w.ends[1][0], EndSource::BoundingPlane, "{:?}", w.ends);
        assert!((w.built[1].unwrap() - 2.98).abs() < 0.006, "{:?}", w.built);
    }

    #[test]
    fn a_stray_above_one_band_does_not_lift_a_wall_top() {
        // One point 2.8 cm above the top of one end band, a row and a half out: the other
        // bands still place the top.
        let (s, mut cloud, mut a) = scene(false, false);
        a[0].push(cloud.positions.len() as u32);
        cloud.positions.push(Point3::new(1.7, 0.05, 2.628));
        let w = wall_of(&s, &cloud, &a);
        assert_eq!(w.ends[1][1], EndSource::Edge, "{:?}", w.ends);
        assert!((w.built[1].unwrap() - 2.6).abs() < 0.004, "{:?}", w.built);
    }

    #[test]
    fn shadowed_end_is_found_by_its_bounding_plane() {
        let (s, cloud, a) = scene(true, true);
        let w = wall_of(&s, &cloud, &a);
        assert_eq!(w.ends[0][0], EndSource::BoundingPlane);
        assert!((w.built[0].unwrap() - 4.06).abs() < 0.005, "{:?}", w.built);
    }

    #[test]
    fn shadowed_end_without_a_bounding_surface_is_not_a_short_side() {
        // The west 0.5 m are in shadow (a cupboard, or no station saw them) and no surface
        // bounds that end: the side is unmeasured, never 3.56 m.
        let (s, cloud, a) = scene(true, false);
        let w = wall_of(&s, &cloud, &a);
        assert_eq!(w.ends[0][0], EndSource::Unobserved);
        assert_eq!(
            w.built[0], None,
            "an occluded end must not shorten the side"
        );
        assert!(w.built[1].is_some());
    }

    #[test]
    fn a_free_edge_beyond_the_design_is_observed() {
        // The east end runs 6 cm past the design and nothing bounds it: the points prove it.
        let (s, cloud, a) = scene(false, false);
        let w = wall_of(&s, &cloud, &a);
        assert_eq!(w.ends[0][1], EndSource::Edge);
        assert_eq!(w.ends[0][0], EndSource::Edge);
        // The samples start up to one 2 cm step inside the west end.
        assert!((w.built[0].unwrap() - 4.06).abs() < 0.02, "{:?}", w.built);
    }

    #[test]
    fn an_edge_at_a_crease_carries_the_crease_gap() {
        // The same wall, its east end designed against a column strip whose face was never
        // seen: the end comes from the wall's own points, which stop short of a crease by up
        // to the blended band, so the length is uncertain by more than the point noise.
        let (mut s, cloud, mut a) = scene(false, false);
        let (free, _, _) = scene(false, true);
        s.extend(free[2..].iter().cloned());
        a.extend([Vec::new(), Vec::new()]);
        let opts = MeasureOptions::default();
        let m = measure_all(&s, &cloud, &a, &opts);
        let w = m[0].as_ref().unwrap();
        assert_eq!(w.ends[0], [EndSource::Edge, EndSource::Edge]);
        let gap = CREASE_GAP_SPACINGS * opts.spacing / 3f64.sqrt();
        assert!(
            w.uncertainty[0] >= 2.0 * gap * 2f64.sqrt() * 0.99,
            "{:?}",
            w.uncertainty
        );
        // The free ends of the same wall without the strips carry no such part.
        let (s, cloud, a) = scene(false, false);
        let m = measure_all(&s, &cloud, &a, &opts);
        assert!(
            m[0].as_ref().unwrap().uncertainty[0] < 2.0 * gap,
            "{:?}",
            m[0].as_ref().unwrap().uncertainty
        );
    }

    #[test]
    fn an_edge_at_the_search_window_is_not_an_edge() {
        // Ground around a slab's underside: coplanar points all round, none under the slab.
        let slab = rect(
            "s1:0",
            Point3::new(0.0, 0.0, -0.2),
            -Vector3::z(),
            [-5.0, 0.0],
            [0.0, 7.0],
        );
        let mut rng = SmallRng::seed_from_u64(5);
        let mut pts = Vec::new();
        let ring = sample(
            &slab,
            [-5.6, 0.6],
            [-0.6, 7.6],
            |a, b| a > -5.0 && a < 0.0 && b > 0.0 && b < 7.0,
            &mut rng,
            &mut pts,
        );
        let cloud = PointCloud {
            positions: pts,
            ..Default::default()
        };
        let m = measure_all(&[slab], &cloud, &[ring], &MeasureOptions::default());
        let w = m[0].as_ref().unwrap();
        assert_eq!(w.built, [None, None], "{:?} {:?}", w.built, w.ends);
    }
}
