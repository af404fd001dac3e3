//! Planar region growing on a registered point cloud (design coordinates).
//!
//! Normals come from the cloud when it has them, else from a PCA of each point's radius
//! neighbourhood; local curvature (λ_min / Σλ) orders the seeds so that regions start in the
//! flattest places. A point joins a region when its normal is close to the REGION's plane normal
//! and it lies near that plane: testing against the region rather than the neighbour is what keeps
//! crease points from chaining two planes into one.

use crate::cloud::PointCloud;
use crate::geom::{Matrix3, Plane, Point3, UnitVector3, Vector3};
use crate::spatial::{CellGrid, Occupancy, PackedGrid};
use rayon::prelude::*;

/// Parameters of [`grow_regions`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionOptions {
    /// Neighbourhood radius for normals and growing, m: about 3 × the point spacing, so that a
    /// PCA sees enough points (≈ 30) to average 3 mm noise.
    pub radius: f64,
    /// Largest angle between a point's normal and the region's normal, degrees.
    pub max_angle_deg: f64,
    /// Largest distance of a point from the region's plane, m: ≈ 5 σ of a 3 mm scanner noise.
    pub plane_tol: f64,
    /// Regions with fewer points are dropped (outliers and clutter specks).
    pub min_points: usize,
}

impl Default for RegionOptions {
    fn default() -> Self {
        RegionOptions {
            radius: 0.05,
            max_angle_deg: 15.0,
            plane_tol: 0.015,
            min_points: 30,
        }
    }
}

/// One planar region of the cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Index in the returned list (largest region first).
    pub id: usize,
    /// Indices of the region's points in the cloud, ascending.
    pub points: Vec<u32>,
    /// Least-squares plane of the points; the normal follows the cloud's normals when given,
    /// else its largest component is positive (PCA has no sign).
    pub plane: Plane,
    /// Mean of the points.
    pub centroid: Point3<f64>,
    /// RMS distance of the points from `plane`, m.
    pub rms: f64,
    /// Estimated area, m²: occupied cells of an in-plane grid of twice the point spacing.
    pub area: f64,
    /// Which side of `plane` is open space (1: along its normal, -1: against it), when the
    /// scan shows the element's far face a thickness behind the region; `None` otherwise.
    pub facing: Option<f64>,
}

/// Per-point PCA result.
#[derive(Debug, Clone, Copy)]
struct LocalShape {
    normal: Vector3<f64>,
    /// λ_min / Σλ; infinite when the neighbourhood is too small to fit a plane.
    curvature: f32,
    neighbours: u32,
}

/// Eigenvector of the smallest eigenvalue and the curvature λ_min/Σλ of a covariance matrix.
/// nalgebra returns eigenvalues unsorted, hence the explicit minimum.
fn plane_of_covariance(cov: Matrix3<f64>) -> (Vector3<f64>, f64) {
    let eig = cov.symmetric_eigen();
    let mut k = 0;
    for i in 1..3 {
        if eig.eigenvalues[i] < eig.eigenvalues[k] {
            k = i;
        }
    }
    let sum: f64 = eig.eigenvalues.iter().map(|l| l.max(0.0)).sum();
    let curv = if sum > 0.0 {
        eig.eigenvalues[k].max(0.0) / sum
    } else {
        0.0
    };
    (eig.eigenvectors.column(k).into_owned(), curv)
}

/// Fewer neighbours than this cannot give a trustworthy plane.
const MIN_NEIGHBOURS: usize = 6;

fn local_shapes(cloud: &PointCloud, grid: &PackedGrid, radius: f64) -> Vec<LocalShape> {
    cloud
        .positions
        .par_iter()
        .map(|p| {
            let mut s1 = Vector3::zeros();
            let mut s2 = Matrix3::zeros();
            let mut k = 0usize;
            grid.for_each_within(p, radius, |j, _| {
                let d = cloud.positions[j as usize] - p;
                s1 += d;
                s2 += d * d.transpose();
                k += 1;
            });
            if k < MIN_NEIGHBOURS {
                return LocalShape {
                    normal: Vector3::zeros(),
                    curvature: f32::INFINITY,
                    neighbours: k as u32,
                };
            }
            let m = s1 / k as f64;
            let cov = s2 / k as f64 - m * m.transpose();
            let (n, c) = plane_of_covariance(cov);
            LocalShape {
                normal: n,
                curvature: c as f32,
                neighbours: k as u32,
            }
        })
        .collect()
}

/// Point spacing estimated from neighbour counts (k ≈ π r² / s² on a surface), median over points.
fn spacing_from_counts(shapes: &[LocalShape], radius: f64) -> f64 {
    let mut s: Vec<f64> = shapes
        .iter()
        .filter(|s| s.curvature.is_finite())
        .map(|s| radius * (std::f64::consts::PI / f64::from(s.neighbours)).sqrt())
        .collect();
    if s.is_empty() {
        return radius / 3.0;
    }
    let mid = s.len() / 2;
    let (_, m, _) = s.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// Seeds must be about as flat as the cloud's typical surface: crease neighbourhoods mix two
/// planes and would otherwise seed thin sliver regions along every edge. The typical (median)
/// curvature measures the noise at this radius, so the limit adapts to scanner and radius.
fn seed_curvature_limit(shapes: &[LocalShape]) -> f32 {
    let mut c: Vec<f32> = shapes
        .iter()
        .map(|s| s.curvature)
        .filter(|c| c.is_finite())
        .collect();
    if c.is_empty() {
        return f32::INFINITY;
    }
    let mid = c.len() / 2;
    let (_, m, _) = c.select_nth_unstable_by(mid, f32::total_cmp);
    let m = *m;
    (SEED_CURVATURE_FACTOR * m).max(0.005)
}

/// How much more curved than the median a seed may be.
const SEED_CURVATURE_FACTOR: f32 = 2.0;

/// Running first and second moments of a growing region, relative to its seed point so that
/// the covariance does not cancel catastrophically.
struct Moments {
    anchor: Point3<f64>,
    n: usize,
    s1: Vector3<f64>,
    s2: Matrix3<f64>,
}

impl Moments {
    fn new(anchor: Point3<f64>) -> Self {
        Moments {
            anchor,
            n: 0,
            s1: Vector3::zeros(),
            s2: Matrix3::zeros(),
        }
    }
    fn add(&mut self, p: &Point3<f64>) {
        let d = p - self.anchor;
        self.n += 1;
        self.s1 += d;
        self.s2 += d * d.transpose();
    }
    fn plane(&self, near: &Vector3<f64>) -> (Vector3<f64>, Point3<f64>) {
        let k = self.n.max(1) as f64;
        let m = self.s1 / k;
        let (n, _) = plane_of_covariance(self.s2 / k - m * m.transpose());
        let n = if n.dot(near) < 0.0 { -n } else { n };
        (n, self.anchor + m)
    }
}

struct Grower<'a> {
    cloud: &'a PointCloud,
    grid: &'a PackedGrid,
    normals: &'a [Vector3<f64>],
    reliable: &'a [bool],
    cos_max: f64,
    opts: &'a RegionOptions,
}

const UNLABELLED: u32 = u32::MAX;

impl Grower<'_> {
    /// Grows one region from `seed` over unlabelled points, labelling them `id`; returns members.
    fn grow(&self, seed: usize, id: u32, label: &mut [u32]) -> Vec<u32> {
        let pos = &self.cloud.positions;
        let mut normal = self.normals[seed];
        let mut point = pos[seed];
        let mut moments = Moments::new(pos[seed]);
        let mut members = vec![seed as u32];
        label[seed] = id;
        moments.add(&pos[seed]);
        // Refit at every doubling: O(log n) eigen solves, yet the plane follows the region.
        let mut next_refit = 8usize;
        let mut head = 0;
        while head < members.len() {
            let p = pos[members[head] as usize];
            head += 1;
            self.grid.for_each_within(&p, self.opts.radius, |j, _| {
                let j = j as usize;
                if label[j] != UNLABELLED {
                    return;
                }
                if (pos[j] - point).dot(&normal).abs() > self.opts.plane_tol {
                    return;
                }
                // A point whose own neighbourhood is too curved (a crease, a narrow strip) has a
                // blended normal that says nothing; the plane test alone decides for it, and it
                // cannot chain planes because its neighbours are still tested against the region.
                if self.reliable[j] && self.normals[j].dot(&normal).abs() < self.cos_max {
                    return;
                }
                label[j] = id;
                members.push(j as u32);
                moments.add(&pos[j]);
            });
            if members.len() >= next_refit {
                (normal, point) = moments.plane(&normal);
                next_refit = members.len() * 2;
            }
        }
        members
    }
}

/// Segments the cloud into planar regions by region growing (see the module docs).
///
/// Deterministic: seeds are taken flattest first (ties by index) and regions are returned by
/// size, largest first (ties by smallest point index).
pub fn grow_regions(cloud: &PointCloud, opts: &RegionOptions) -> Vec<Region> {
    let n = cloud.positions.len();
    if n == 0 || opts.radius <= 0.0 || !opts.radius.is_finite() {
        return Vec::new();
    }
    let grid = PackedGrid::new(&cloud.positions, opts.radius);
    let shapes = local_shapes(cloud, &grid, opts.radius);
    let spacing = spacing_from_counts(&shapes, opts.radius);
    let given = cloud.normals.len() == n;
    let normals: Vec<Vector3<f64>> = if given {
        cloud
            .normals
            .iter()
            .map(|v| v.try_normalize(1e-12).unwrap_or_else(Vector3::zeros))
            .collect()
    } else {
        shapes.iter().map(|s| s.normal).collect()
    };

    let seed_max = seed_curvature_limit(&shapes);
    let mut seeds: Vec<u32> = (0..n as u32)
        .filter(|&i| {
            shapes[i as usize].curvature <= seed_max && normals[i as usize] != Vector3::zeros()
        })
        .collect();
    seeds.par_sort_unstable_by(|&a, &b| {
        shapes[a as usize]
            .curvature
            .total_cmp(&shapes[b as usize].curvature)
            .then(a.cmp(&b))
    });

    let reliable: Vec<bool> = shapes
        .iter()
        .zip(&normals)
        .map(|(s, n)| s.curvature <= seed_max && *n != Vector3::zeros())
        .collect();
    let grower = Grower {
        cloud,
        grid: &grid,
        normals: &normals,
        reliable: &reliable,
        cos_max: opts.max_angle_deg.to_radians().cos(),
        opts,
    };
    let mut label = vec![UNLABELLED; n];
    // Points of a rejected (too small) region may still join a later region, but never seed
    // again: that keeps clutter from being re-grown from each of its points (O(n) overall).
    let mut spent = vec![false; n];
    let mut groups: Vec<Vec<u32>> = Vec::new();
    for &s in &seeds {
        let s = s as usize;
        if label[s] != UNLABELLED || spent[s] {
            continue;
        }
        let members = grower.grow(s, groups.len() as u32, &mut label);
        if members.len() < opts.min_points {
            for &m in &members {
                label[m as usize] = UNLABELLED;
                spent[m as usize] = true;
            }
        } else {
            groups.push(members);
        }
    }

    let mut regions: Vec<Region> = groups
        .into_par_iter()
        .filter_map(|mut pts| {
            pts.sort_unstable();
            // A region narrower than the neighbourhood is the blended-normal band along a
            // crease, not a surface: no plane that narrow can be told apart from an edge.
            (in_plane_width(&cloud.positions, &pts) >= MIN_WIDTH_RADII * opts.radius)
                .then(|| finish_region(cloud, pts, given, spacing))
        })
        .collect();
    regions.sort_by(|a, b| {
        b.points
            .len()
            .cmp(&a.points.len())
            .then(a.points[0].cmp(&b.points[0]))
    });
    for (i, r) in regions.iter_mut().enumerate() {
        r.id = i;
    }
    set_facing(cloud, &mut regions, spacing);
    regions
}

/// Each region's open side (`facing`), probed on an occupancy grid of the cloud: the faces of
/// a thin slab or wall are parallel planes a thickness apart, and only their normals' signs
/// tell the ceiling below a slab from the floor above it.
fn set_facing(cloud: &PointCloud, regions: &mut [Region], spacing: f64) {
    let occ = Occupancy::new(cloud, (2.0 * spacing).max(0.03));
    regions.par_iter_mut().for_each(|r| {
        let step = (r.points.len() / FACING_PROBES).max(1);
        let probes: Vec<Point3<f64>> = r
            .points
            .iter()
            .step_by(step)
            .map(|&i| r.plane.project(&cloud.positions[i as usize]))
            .collect();
        r.facing = occ.open_side(&probes, &r.plane.normal, FACING_REACH);
    });
}

/// Points of a region probed for its open side.
const FACING_PROBES: usize = 128;
/// Thickest element whose far face counts as the sheet behind a region, m.
const FACING_REACH: f64 = 0.6;

/// Final least-squares plane, orientation, RMS and area of a region's points (sorted, non-empty).
fn finish_region(cloud: &PointCloud, pts: Vec<u32>, oriented: bool, spacing: f64) -> Region {
    let pos = &cloud.positions;
    let first = pts.first().map_or(0, |&i| i as usize);
    let mut m = Moments::new(pos[first]);
    for &i in &pts {
        m.add(&pos[i as usize]);
    }
    let (n, centroid) = m.plane(&Vector3::zeros());
    let n = orient(
        n,
        oriented.then(|| {
            pts.iter()
                .map(|&i| cloud.normals[i as usize])
                .sum::<Vector3<f64>>()
        }),
    );
    let normal = UnitVector3::new_normalize(n);
    let plane = Plane::from_point_normal(&centroid, normal);
    let ss: f64 = pts
        .iter()
        .map(|&i| plane.signed_distance(&pos[i as usize]).powi(2))
        .sum();
    let rms = (ss / pts.len() as f64).sqrt();
    let area = grid_area(pos, &pts, &plane, &centroid, 2.0 * spacing);
    Region {
        id: 0,
        points: pts,
        plane,
        centroid,
        rms,
        area,
        facing: None,
    }
}

/// Narrowest accepted region, in neighbourhood radii: crease bands measured 1.0–1.1 r wide.
const MIN_WIDTH_RADII: f64 = 1.5;

/// Width of a point set across its narrowest in-plane direction (√12 σ, exact for a band).
fn in_plane_width(pos: &[Point3<f64>], pts: &[u32]) -> f64 {
    let Some(&first) = pts.first() else {
        return 0.0;
    };
    let mut m = Moments::new(pos[first as usize]);
    for &i in pts {
        m.add(&pos[i as usize]);
    }
    let k = m.n as f64;
    let mean = m.s1 / k;
    let mut l: Vec<f64> = (m.s2 / k - mean * mean.transpose())
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .collect();
    l.sort_by(f64::total_cmp);
    (12.0 * l[1].max(0.0)).sqrt()
}

/// Sign for a PCA normal: along the summed point normals when the cloud has them, else with its
/// largest component positive (an arbitrary but reproducible choice).
fn orient(n: Vector3<f64>, summed: Option<Vector3<f64>>) -> Vector3<f64> {
    let flip = match summed {
        Some(s) if s.norm() > 0.0 => n.dot(&s) < 0.0,
        _ => n[n.iamax()] < 0.0,
    };
    if flip {
        -n
    } else {
        n
    }
}

/// Area as occupied cells of an in-plane grid: robust to holes (occlusion) and point density.
fn grid_area(pos: &[Point3<f64>], pts: &[u32], plane: &Plane, c: &Point3<f64>, cell: f64) -> f64 {
    let [u, v] = crate::geom::surface_axes(&plane.normal);
    let mut occ: CellGrid<2, ()> = CellGrid::new(cell);
    for &i in pts {
        let d = pos[i as usize] - c;
        let k = occ.key([d.dot(&u), d.dot(&v)]);
        occ.entry(k).or_insert(());
    }
    occ.len() as f64 * cell * cell
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    /// Random points on an axis-aligned rectangle `lo..hi` (one coordinate fixed), spacing `s`,
    /// Gaussian noise `sigma` along every axis.
    pub(crate) fn rect(
        rng: &mut SmallRng,
        lo: [f64; 3],
        hi: [f64; 3],
        s: f64,
        sigma: f64,
        out: &mut Vec<Point3<f64>>,
    ) {
        let ext: Vec<f64> = (0..3).map(|i| hi[i] - lo[i]).collect();
        let area: f64 = {
            let mut e: Vec<f64> = ext.iter().copied().filter(|e| *e > 1e-9).collect();
            e.resize(2, 0.0);
            e[0] * e[1]
        };
        let count = (area / (s * s)).round() as usize;
        let noise = Normal::new(0.0, sigma.max(1e-12)).unwrap();
        for _ in 0..count {
            let p: [f64; 3] =
                std::array::from_fn(|i| lo[i] + rng.random::<f64>() * ext[i] + noise.sample(rng));
            out.push(Point3::from(p));
        }
    }

    pub(crate) fn box_faces(
        rng: &mut SmallRng,
        lo: [f64; 3],
        hi: [f64; 3],
        s: f64,
        sigma: f64,
        out: &mut Vec<Point3<f64>>,
    ) {
        for axis in 0..3 {
            for side in [lo[axis], hi[axis]] {
                let mut a = lo;
                let mut b = hi;
                a[axis] = side;
                b[axis] = side;
                rect(rng, a, b, s, sigma, out);
            }
        }
    }

    fn outliers(
        rng: &mut SmallRng,
        n: usize,
        lo: [f64; 3],
        hi: [f64; 3],
        out: &mut Vec<Point3<f64>>,
    ) {
        for _ in 0..n {
            out.push(Point3::from(std::array::from_fn(|i| {
                rng.random_range(lo[i]..hi[i])
            })));
        }
    }

    fn cloud(positions: Vec<Point3<f64>>) -> PointCloud {
        PointCloud {
            positions,
            ..Default::default()
        }
    }

    #[test]
    fn noisy_box_gives_six_faces() {
        let mut rng = SmallRng::seed_from_u64(7);
        let mut pts = Vec::new();
        let (lo, hi) = ([0.0, 0.0, 0.0], [2.0, 1.5, 1.0]);
        box_faces(&mut rng, lo, hi, 0.015, 0.003, &mut pts);
        let n_surface = pts.len();
        outliers(
            &mut rng,
            n_surface / 100,
            [-0.5, -0.5, -0.5],
            [2.5, 2.0, 1.5],
            &mut pts,
        );
        let regions = grow_regions(&cloud(pts), &RegionOptions::default());
        assert_eq!(
            regions.len(),
            6,
            "regions: {:?}",
            regions.iter().map(|r| r.points.len()).collect::<Vec<_>>()
        );
        let mut seen = [[false; 2]; 3];
        for r in &regions {
            let n = r.plane.normal;
            let axis = n.iamax();
            assert!(n[axis].abs() > (0.3f64).to_radians().cos(), "normal {n:?}");
            // Offsets: face at lo (0) or hi along the axis; normal sign positive by convention.
            let off = r.plane.offset * n[axis].signum();
            let side = if (off - lo[axis]).abs() < (off - hi[axis]).abs() {
                0
            } else {
                1
            };
            let want = [lo[axis], hi[axis]][side];
            assert!((off - want).abs() < 0.002, "offset {off} vs {want}");
            assert!(r.rms < 0.0045, "rms {}", r.rms);
            seen[axis][side] = true;
            let mut e: Vec<f64> = (0..3)
                .filter(|&i| i != axis)
                .map(|i| hi[i] - lo[i])
                .collect();
            e.push(1.0);
            let area = e[0] * e[1];
            assert!(
                (r.area - area).abs() / area < 0.1,
                "area {} vs {area}",
                r.area
            );
            // Nearly every point of the face is kept: the crease strips are at most 2 radii.
            assert!(
                r.points.len() as f64 > 0.8 * area / (0.015 * 0.015),
                "{} points",
                r.points.len()
            );
        }
        assert!(seen.iter().flatten().all(|&s| s));
        for w in regions.windows(2) {
            assert!(w[0].points.len() >= w[1].points.len());
        }
    }

    #[test]
    fn step_between_parallel_planes_gives_three_regions() {
        let mut rng = SmallRng::seed_from_u64(11);
        let mut pts = Vec::new();
        // The strip is only 5 cm: resolving it needs a radius (3 × spacing) well below 5 cm.
        let s = 0.005;
        rect(
            &mut rng,
            [0.0, 0.4, 0.0],
            [1.0, 1.0, 0.0],
            s,
            0.003,
            &mut pts,
        );
        rect(
            &mut rng,
            [0.0, 1.0, 0.05],
            [1.0, 1.6, 0.05],
            s,
            0.003,
            &mut pts,
        );
        rect(
            &mut rng,
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.05],
            s,
            0.003,
            &mut pts,
        );
        let opts = RegionOptions {
            radius: 3.0 * s,
            ..Default::default()
        };
        let regions = grow_regions(&cloud(pts), &opts);
        assert_eq!(
            regions.len(),
            3,
            "sizes {:?}",
            regions.iter().map(|r| r.points.len()).collect::<Vec<_>>()
        );
        let z: Vec<f64> = regions[..2]
            .iter()
            .map(|r| r.plane.offset * r.plane.normal.z.signum())
            .collect();
        assert!(regions[..2].iter().all(|r| r.plane.normal.z.abs() > 0.999));
        assert!(
            (z[0] - z[1]).abs() > 0.045 && (z[0] - z[1]).abs() < 0.055,
            "{z:?}"
        );
        assert!(
            regions[2].plane.normal.y.abs() > 0.99,
            "strip normal {:?}",
            regions[2].plane.normal
        );
    }

    #[test]
    fn outliers_alone_form_no_region() {
        let mut rng = SmallRng::seed_from_u64(3);
        let mut pts = Vec::new();
        outliers(&mut rng, 5000, [0.0; 3], [3.0; 3], &mut pts);
        assert!(grow_regions(&cloud(pts), &RegionOptions::default()).is_empty());
    }

    #[test]
    fn given_normals_orient_the_plane() {
        let mut rng = SmallRng::seed_from_u64(5);
        let mut pts = Vec::new();
        rect(
            &mut rng,
            [0.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
            0.015,
            0.002,
            &mut pts,
        );
        let normals = vec![Vector3::new(0.0, 0.0, -1.0); pts.len()];
        let c = PointCloud {
            positions: pts,
            normals,
            ..Default::default()
        };
        let r = grow_regions(&c, &RegionOptions::default());
        assert_eq!(r.len(), 1);
        assert!(r[0].plane.normal.z < -0.999);
        assert!((r[0].plane.offset + 1.0).abs() < 0.002);
    }

    #[test]
    fn the_faces_of_a_slab_face_away_from_each_other() {
        // A 20 cm slab seen from below and above, and the floor of the storey below, 3 m
        // down: the slab's faces know their open side, the lone floor does not.
        let mut rng = SmallRng::seed_from_u64(9);
        let mut pts = Vec::new();
        for z in [0.0, 3.0, 3.2] {
            rect(
                &mut rng,
                [0.0, 0.0, z],
                [2.0, 2.0, z],
                0.015,
                0.002,
                &mut pts,
            );
        }
        let normals = vec![Vector3::z(); pts.len()];
        let c = PointCloud {
            positions: pts,
            normals,
            ..Default::default()
        };
        let regions = grow_regions(&c, &RegionOptions::default());
        assert_eq!(regions.len(), 3);
        for r in &regions {
            let z = r.centroid.z;
            let up = r.facing.map(|f| f * r.plane.normal.z);
            let want = if z > 3.1 {
                Some(1.0)
            } else if z > 2.9 {
                Some(-1.0)
            } else {
                None
            };
            assert_eq!(up.map(f64::signum), want, "region at z {z}");
        }
    }

    /// Timing on 1 M points (run with `--ignored --nocapture`).
    #[test]
    #[ignore]
    fn million_points_timing() {
        let mut rng = SmallRng::seed_from_u64(1);
        let mut pts = Vec::new();
        box_faces(
            &mut rng,
            [0.0; 3],
            [12.0, 8.0, 3.0],
            0.0177,
            0.003,
            &mut pts,
        );
        let n = pts.len();
        let t = std::time::Instant::now();
        let r = grow_regions(&cloud(pts), &RegionOptions::default());
        eprintln!("{n} points -> {} regions in {:.2?}", r.len(), t.elapsed());
        assert_eq!(r.len(), 6);
    }
}
