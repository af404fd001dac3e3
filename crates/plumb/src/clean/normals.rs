//! PCA normals with a planarity measure per point.
//!
//! Sensor positions are unknown, so normals are oriented away from the cloud's centroid. That
//! is only a default: matching and registration compare normals by |cos|, so a wrong sign on
//! an interior face does no harm.

use crate::fit::PlaneFit;
use crate::geom::{Matrix3, Plane, Point3, UnitVector3, Vector3};
use crate::spatial::Knn;
use nalgebra::SymmetricEigen;

/// Normals and surface variation (λ0 / (λ0 + λ1 + λ2) of the k neighbours, 0 on a perfect plane,
/// 1/3 isotropic).
#[derive(Debug, Clone, Default)]
pub struct Normals {
    /// Unit normals, one per point.
    pub normals: Vec<Vector3<f64>>,
    /// Surface variation (curvature) per point.
    pub curvature: Vec<f64>,
}

/// The PCA normal of a neighbourhood: the eigenvector of the smallest covariance eigenvalue,
/// with the surface variation. `None` for fewer than 3 points.
pub fn pca_normal(pts: &[Point3<f64>]) -> Option<(Vector3<f64>, f64)> {
    pca(pts).map(|(n, c, _, _)| (n, c))
}

/// Normal, surface variation and smallest eigenvalue of the scatter matrix (the sum of squared
/// distances from the fitted plane), and the centroid.
fn pca(pts: &[Point3<f64>]) -> Option<(Vector3<f64>, f64, f64, Vector3<f64>)> {
    if pts.len() < 3 {
        return None;
    }
    let c = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / pts.len() as f64;
    // The six distinct entries only: the outer products are most of a small fit's cost.
    let mut e = [0.0f64; 6];
    for p in pts {
        let d = p.coords - c;
        e[0] += d.x * d.x;
        e[1] += d.x * d.y;
        e[2] += d.x * d.z;
        e[3] += d.y * d.y;
        e[4] += d.y * d.z;
        e[5] += d.z * d.z;
    }
    let m = Matrix3::new(e[0], e[1], e[2], e[1], e[3], e[4], e[2], e[4], e[5]);
    let (n, l0, total) = smallest_eigen(&m).or_else(|| eigen_by_iteration(&m))?;
    let curv = if total > 0.0 { l0 / total } else { 0.0 };
    Some((n, curv, l0, c))
}

/// The unit eigenvector of a symmetric positive semi-definite 3×3 matrix's smallest eigenvalue,
/// that eigenvalue and the trace (clamped at zero), in closed form: several times faster than an
/// iterative decomposition, and normals are computed for every point of every scan. `None` when
/// the smallest eigenvalue is not separated from the middle one (a line or a ball of points has
/// no normal direction the closed form can pin down).
fn smallest_eigen(m: &Matrix3<f64>) -> Option<(Vector3<f64>, f64, f64)> {
    let trace = m.trace();
    // Scale to unit size so that the thresholds below are relative.
    let s = m.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if !(s.is_finite() && s > 0.0) {
        return None;
    }
    let a = m / s;
    let q = a.trace() / 3.0;
    let p1 = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let p2 = (a[(0, 0)] - q).powi(2) + (a[(1, 1)] - q).powi(2) + (a[(2, 2)] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p < 1e-12 {
        return None;
    }
    let b = (a - Matrix3::identity() * q) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let l_min = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let l_max = q + 2.0 * p * phi.cos();
    let l_mid = 3.0 * q - l_max - l_min;
    // A near-double smallest eigenvalue leaves the null space of A − λI two-dimensional.
    if l_mid - l_min < 1e-9 * (l_max - l_min).max(1e-300) || l_mid - l_min < 1e-12 {
        return None;
    }
    let mut k = a;
    for i in 0..3 {
        k[(i, i)] -= l_min;
    }
    let (r0, r1, r2) = (
        k.row(0).transpose(),
        k.row(1).transpose(),
        k.row(2).transpose(),
    );
    let c = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
    let best = c.iter().copied().fold(Vector3::zeros(), |b, v| {
        if v.norm_squared() > b.norm_squared() {
            v
        } else {
            b
        }
    });
    let len = best.norm();
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    let n = best / len;
    // The Rayleigh quotient gives the small eigenvalue to full precision (the closed form only
    // to a rounding of the large ones), which a flat mesh's curvature needs.
    let l0 = n.dot(&(m * n)).max(0.0);
    Some((n, l0, trace.max(0.0)))
}

/// The iterative decomposition, for the matrices [`smallest_eigen`] leaves alone.
fn eigen_by_iteration(m: &Matrix3<f64>) -> Option<(Vector3<f64>, f64, f64)> {
    let eig = SymmetricEigen::new(*m);
    // nalgebra does not sort eigenvalues: pick the smallest explicitly.
    let (imin, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |b, (i, &l)| if l < b.1 { (i, l) } else { b },
        );
    let n = eig.eigenvectors.column(imin).into_owned();
    let total: f64 = eig.eigenvalues.iter().map(|l| l.max(0.0)).sum();
    let l0 = eig.eigenvalues[imin].max(0.0);
    let len = n.norm();
    if !len.is_finite() || len == 0.0 {
        return None;
    }
    Some((n / len, l0, total))
}

/// Estimates a normal for every point from its `k` nearest neighbours (itself included).
/// Points without a usable neighbourhood get +Z and curvature 1/3.
pub fn estimate_normals(positions: &[Point3<f64>], k: usize) -> Normals {
    if positions.is_empty() {
        return Normals::default();
    }
    estimate_normals_with(&Knn::new(positions), positions, k)
}

/// [`estimate_normals`] with a tree already built on `positions` (ICP searches the same one).
///
/// A neighbourhood that straddles an edge gives a PCA normal bent towards the other face: on a
/// column's 5 cm strip, two or three points wide at a 2 cm spacing, by 30° or more, so that the
/// strip no longer reads as a face at all. Where the plane fit is clearly worse than the scan's
/// noise, the normal is taken from the plane through the point that most of its neighbours lie
/// on instead (the point's own face), refitted to those neighbours.
pub fn estimate_normals_with(tree: &Knn, positions: &[Point3<f64>], k: usize) -> Normals {
    if positions.is_empty() {
        return Normals::default();
    }
    let k = k.max(3);
    let noise = plane_noise(positions, |p, _| {
        tree.nearest_k(p, k).into_iter().map(|(j, _)| j).collect()
    });
    let centroid = cloud_centroid(positions);
    let (normals, curvature) = tree
        .map_self_knn(positions, k, |i, nb| {
            normal_of(positions, i, nb.iter().map(|&(j, _)| j), noise, &centroid)
        })
        .into_iter()
        .unzip();
    Normals { normals, curvature }
}

/// [`estimate_normals`] of a cloud left by outlier removal, from the neighbour lists its search
/// kept (the same neighbourhoods as a new search of the cleaned cloud, without that search).
pub(crate) fn estimate_normals_kept(
    positions: &[Point3<f64>],
    k: usize,
    kept: &super::outliers::Neighbours,
) -> Normals {
    use rayon::prelude::*;
    if positions.is_empty() {
        return Normals::default();
    }
    let k = k.max(3);
    let noise = plane_noise(positions, |_, i| kept.kept_nearest(positions, i, k));
    let centroid = cloud_centroid(positions);
    let (normals, curvature) = (0..positions.len())
        .into_par_iter()
        .map(|i| {
            let nb = kept.kept_nearest(positions, i, k);
            normal_of(positions, i, nb.into_iter(), noise, &centroid)
        })
        .unzip();
    Normals { normals, curvature }
}

fn cloud_centroid(positions: &[Point3<f64>]) -> Vector3<f64> {
    positions.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / positions.len().max(1) as f64
}

/// The normal and curvature of point `i` from its neighbourhood `nb` (indices, itself
/// included), refitted to the point's own face beside an edge (see [`estimate_normals_with`]).
fn normal_of(
    positions: &[Point3<f64>],
    i: usize,
    nb: impl Iterator<Item = usize>,
    noise: f64,
    centroid: &Vector3<f64>,
) -> (Vector3<f64>, f64) {
    let pts: Vec<Point3<f64>> = nb.filter_map(|j| positions.get(j).copied()).collect();
    let Some((fit, curvature)) = plane_fit(&pts) else {
        return (Vector3::z(), 1.0 / 3.0);
    };
    let fit = match positions.get(i) {
        // The curvature stays the neighbourhood's: the point still sits at an edge.
        Some(p) if fit.rms > (EDGE_RMS * noise).max(MIN_RMS) => {
            sharp_fit(p, &pts, (INLIER * noise).max(MIN_INLIER)).unwrap_or(fit)
        }
        _ => fit,
    };
    orient(&fit, curvature, positions.get(i), centroid)
}

/// A neighbourhood's plane fit counts as straddling an edge beyond this multiple of the noise.
const EDGE_RMS: f64 = 2.0;
/// Inlier band of the point's own face, in multiples of the noise.
const INLIER: f64 = 2.5;
/// Floors for scans without measurable noise (meshes, synthetic clouds), m.
const MIN_RMS: f64 = 1e-4;
const MIN_INLIER: f64 = 5e-4;

/// A least-squares plane through a neighbourhood, by the closed-form eigen-solve (its normal's
/// sign is left to [`orient`]), with its surface variation λ0 / (λ0 + λ1 + λ2). Measurement's
/// fits ([`crate::fit`]) use an iterative solve: one solver for both would change results.
fn plane_fit(pts: &[Point3<f64>]) -> Option<(PlaneFit, f64)> {
    let (normal, curvature, l0, c) = pca(pts)?;
    let centroid = Point3::from(c);
    Some((
        PlaneFit {
            // `pca` divides the normal by its length: unit already.
            plane: Plane::from_point_normal(&centroid, UnitVector3::new_unchecked(normal)),
            centroid,
            rms: (l0 / pts.len() as f64).sqrt(),
            inliers: pts.len(),
        },
        curvature,
    ))
}

/// The scan's noise across a face: the median RMS of the plane fits of a spread-out sample of
/// neighbourhoods (most lie inside a face, so the median is a flat one's).
fn plane_noise(
    positions: &[Point3<f64>],
    nearest: impl Fn(&Point3<f64>, usize) -> Vec<usize>,
) -> f64 {
    let stride = (positions.len() / 4000).max(1);
    let mut rms: Vec<f64> = positions
        .iter()
        .enumerate()
        .step_by(stride)
        .filter_map(|(i, p)| {
            let pts: Vec<Point3<f64>> = nearest(p, i)
                .into_iter()
                .filter_map(|j| positions.get(j).copied())
                .collect();
            plane_fit(&pts).map(|(f, _)| f.rms)
        })
        .collect();
    if rms.is_empty() {
        return 0.0;
    }
    let mid = rms.len() / 2;
    let (_, m, _) = rms.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// Neighbours tried as the two other points of a candidate plane through the point.
const SHARP_PAIRS_FROM: usize = 10;
/// Fewest neighbours the point's own face must hold, besides the point.
const SHARP_MIN_INLIERS: usize = 5;

/// The plane through `p` that most of `pts` lie on (within `tol`), refitted to them: the face a
/// point beside an edge belongs to. `None` when no such plane holds enough of them.
fn sharp_fit(p: &Point3<f64>, pts: &[Point3<f64>], tol: f64) -> Option<PlaneFit> {
    let others: Vec<Vector3<f64>> = pts
        .iter()
        .map(|q| q - p)
        .filter(|d| d.norm_squared() > 0.0)
        .collect();
    let m = others.len().min(SHARP_PAIRS_FROM);
    let mut best: Option<(usize, Vector3<f64>)> = None;
    for a in 0..m {
        for b in a + 1..m {
            let c = others[a].cross(&others[b]);
            let l = c.norm();
            // Nearly collinear triples fix no plane (sin of the angle below 0.3).
            if l.is_nan() || l <= 0.3 * others[a].norm() * others[b].norm() {
                continue;
            }
            let n = c / l;
            let count = others.iter().filter(|d| n.dot(d).abs() <= tol).count();
            if best.is_none_or(|(bc, _)| count > bc) {
                best = Some((count, n));
            }
        }
    }
    let (count, n) = best?;
    if count < SHARP_MIN_INLIERS {
        return None;
    }
    let mut face: Vec<Point3<f64>> = vec![*p];
    face.extend(
        others
            .iter()
            .filter(|d| n.dot(d).abs() <= tol)
            .map(|d| p + d),
    );
    plane_fit(&face).map(|(f, _)| f)
}

/// The fit's normal pointing away from the cloud's centroid at `p`, with `curvature`.
fn orient(
    fit: &PlaneFit,
    curvature: f64,
    p: Option<&Point3<f64>>,
    centroid: &Vector3<f64>,
) -> (Vector3<f64>, f64) {
    let normal = fit.plane.normal.into_inner();
    let p = p.map_or(*centroid, |p| p.coords);
    let n = if normal.dot(&(p - centroid)) < 0.0 {
        -normal
    } else {
        normal
    };
    (n, curvature)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::SmallRng, Rng, SeedableRng};

    #[test]
    fn closed_form_eigen_agrees_with_the_iterative_one() {
        let mut rng = SmallRng::seed_from_u64(11);
        let mut closed = 0;
        for case in 0..2000 {
            // Flat to round neighbourhoods, at metre and millimetre sizes, far from the origin.
            let flat = [1.0, 1e-2, 1e-4, 1e-7][case % 4];
            let size = [1.0, 1e-3][case / 4 % 2];
            let rot = nalgebra::Rotation3::from_euler_angles(
                rng.random_range(0.0..6.3),
                rng.random_range(0.0..6.3),
                rng.random_range(0.0..6.3),
            );
            let pts: Vec<Point3<f64>> = (0..16)
                .map(|_| {
                    let v = Vector3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-0.7..0.7),
                        rng.random_range(-flat..flat),
                    ) * size;
                    Point3::new(1e5, -2e5, 30.0) + rot * v
                })
                .collect();
            let c = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / 16.0;
            let m = pts.iter().fold(Matrix3::zeros(), |a, p| {
                a + (p.coords - c) * (p.coords - c).transpose()
            });
            let Some((n, l0, tr)) = smallest_eigen(&m) else {
                continue;
            };
            let (ni, li, tri) = eigen_by_iteration(&m).unwrap();
            assert!(n.dot(&ni).abs() > 1.0 - 1e-9, "case {case}: {n} vs {ni}");
            assert!(
                (l0 - li).abs() <= 1e-9 * tri + 1e-30,
                "case {case}: {l0} vs {li}"
            );
            assert!((tr - tri).abs() <= 1e-9 * tri);
            closed += 1;
        }
        assert!(closed > 1900, "closed form took only {closed} of 2000");
    }

    #[test]
    fn plane_normals_and_box_edge_curvature() {
        let mut rng = SmallRng::seed_from_u64(5);
        let mut pts = Vec::new();
        // Floor z = 0 over [0,1]², and a wall x = 1 rising from its edge.
        for i in 0..50 {
            for j in 0..50 {
                let (a, b) = (i as f64 * 0.02, j as f64 * 0.02);
                pts.push(Point3::new(a, b, rng.random_range(-0.001..0.001)));
                pts.push(Point3::new(
                    1.0 + rng.random_range(-0.001..0.001),
                    b,
                    a + 0.02,
                ));
            }
        }
        let nr = estimate_normals(&pts, 16);
        let mut edge_curv = Vec::new();
        for (i, p) in pts.iter().enumerate() {
            let n = nr.normals[i];
            assert!((n.norm() - 1.0).abs() < 1e-9);
            if p.z.abs() < 0.01 && p.x < 0.9 {
                assert!(n.z.abs() > 0.99, "floor normal {n:?} at {p:?}");
                assert!(nr.curvature[i] < 0.01);
            }
            if p.x > 0.99 && p.z > 0.1 {
                assert!(n.x.abs() > 0.99, "wall normal {n:?} at {p:?}");
            }
            if p.x > 0.97 && p.z < 0.03 {
                edge_curv.push(nr.curvature[i]);
            }
        }
        // Points at the edge see both planes: clearly non-planar neighbourhoods.
        let mean_edge = edge_curv.iter().sum::<f64>() / edge_curv.len() as f64;
        assert!(mean_edge > 0.02, "edge curvature {mean_edge}");
    }

    #[test]
    fn a_column_strip_two_points_wide_keeps_its_own_normal() {
        // A wall x = 0 with a column standing 5 cm proud of it: the strip y = 0.5 (normal y)
        // joins the wall to the column face x = 0.05. At a 2 cm spacing the strip is three
        // points wide, and every PCA neighbourhood of its middle points reaches both faces.
        let mut rng = SmallRng::seed_from_u64(9);
        let mut pts = Vec::new();
        let mut jitter = || rng.random_range(-0.0015..0.0015);
        for k in 0..60 {
            let z = k as f64 * 0.02;
            for j in 0..26 {
                pts.push(Point3::new(jitter(), j as f64 * 0.02, z));
            }
            for j in 0..16 {
                pts.push(Point3::new(0.05 + jitter(), 0.5 + j as f64 * 0.02, z));
            }
            for i in 1..3 {
                pts.push(Point3::new(i as f64 * 0.02, 0.5 + jitter(), z + 0.01));
            }
        }
        let nr = estimate_normals(&pts, 16);
        let strip: Vec<f64> = pts
            .iter()
            .zip(&nr.normals)
            .filter(|(p, _)| p.x > 0.015 && p.x < 0.035 && p.z > 0.1 && p.z < 1.0)
            .map(|(_, n)| n.y.abs())
            .collect();
        assert!(strip.len() > 40);
        let worst = strip.iter().copied().fold(1.0, f64::min);
        assert!(worst > 0.97, "strip normal |y| as low as {worst}");
        // The faces either side stay as they were.
        for (p, n) in pts.iter().zip(&nr.normals) {
            if p.z > 0.1 && p.z < 1.0 && (p.y < 0.44 || p.y > 0.56) {
                assert!(n.x.abs() > 0.99, "face normal {n:?} at {p:?}");
            }
        }
    }

    #[test]
    fn orientation_points_away_from_centroid() {
        // Two parallel planes z = ±1: normals point outwards (−z below, +z above).
        let mut pts = Vec::new();
        for i in 0..30 {
            for j in 0..30 {
                pts.push(Point3::new(i as f64 * 0.05, j as f64 * 0.05, 1.0));
                pts.push(Point3::new(i as f64 * 0.05, j as f64 * 0.05, -1.0));
            }
        }
        let nr = estimate_normals(&pts, 12);
        for (p, n) in pts.iter().zip(&nr.normals) {
            assert!(n.z * p.z > 0.99);
        }
    }
}
