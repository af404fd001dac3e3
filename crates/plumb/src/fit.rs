//! Plane fitting: the one [`PlaneFit`] type, shared by normal estimation and measurement, and
//! the robust least-squares fits that measurement uses.

use crate::geom::{median, robust_sigma, Plane, Point3, UnitVector3, Vector3};
use nalgebra::{Matrix3, SymmetricEigen};

/// A plane fitted to points, with its quality: what [`fit_plane`] and [`fixed_normal_fit`] return
/// for measurement, and the normal estimation's neighbourhood fits (`clean::normals`).
#[derive(Debug, Clone, Copy)]
pub struct PlaneFit {
    /// The plane, normal oriented towards `orient` ([`fit_plane`]; a neighbourhood fit leaves
    /// the sign to the normal estimation's orientation).
    pub plane: Plane,
    /// Centroid of the inliers.
    pub centroid: Point3<f64>,
    /// RMS residual of the inliers.
    pub rms: f64,
    /// Number of inliers.
    pub inliers: usize,
}

impl PlaneFit {
    /// `plane` through `centroid` as the fit of `inliers`: their RMS residual over `n`.
    fn of<'a>(
        plane: Plane,
        centroid: Point3<f64>,
        points: impl Iterator<Item = &'a Point3<f64>>,
        n: f64,
        inliers: usize,
    ) -> PlaneFit {
        let rms = (points
            .map(|p| plane.signed_distance(p).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        PlaneFit {
            plane,
            centroid,
            rms,
            inliers,
        }
    }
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
    let centroid = Point3::from(c);
    let plane = Plane::from_point_normal(&centroid, normal);
    Some(PlaneFit::of(
        plane,
        centroid,
        keep.iter().copied(),
        n,
        keep.len(),
    ))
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
    Some(PlaneFit::of(
        plane,
        centroid,
        points.iter(),
        n,
        points.len(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
