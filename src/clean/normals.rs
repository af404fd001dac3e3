//! PCA normals with a planarity measure per point.
//!
//! Sensor positions are unknown, so normals are oriented away from the cloud's centroid. That
//! is only a default: matching and registration compare normals by |cos|, so a wrong sign on
//! an interior face does no harm.

use super::knn::Knn;
use crate::geom::{Matrix3, Point3, Vector3};
use nalgebra::SymmetricEigen;

/// Normals and surface variation (λ0 / (λ0 + λ1 + λ2), 0 on a perfect plane, 1/3 isotropic).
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
    if pts.len() < 3 {
        return None;
    }
    let c = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / pts.len() as f64;
    let mut m = Matrix3::zeros();
    for p in pts {
        let d = p.coords - c;
        m += d * d.transpose();
    }
    let eig = SymmetricEigen::new(m);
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
    let curv = if total > 0.0 {
        eig.eigenvalues[imin].max(0.0) / total
    } else {
        0.0
    };
    let len = n.norm();
    if !len.is_finite() || len == 0.0 {
        return None;
    }
    Some((n / len, curv))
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
pub fn estimate_normals_with(tree: &Knn, positions: &[Point3<f64>], k: usize) -> Normals {
    if positions.is_empty() {
        return Normals::default();
    }
    let centroid =
        positions.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / positions.len() as f64;
    let (normals, curvature) = tree
        .map_self_knn(positions, k.max(3), |i, nb| {
            oriented_normal(positions, i, nb, &centroid)
        })
        .into_iter()
        .unzip();
    Normals { normals, curvature }
}

/// The PCA normal of point `i` from its neighbour list, pointing away from `centroid`; +Z and
/// curvature 1/3 without a usable neighbourhood.
pub(crate) fn oriented_normal(
    positions: &[Point3<f64>],
    i: usize,
    nb: &[(usize, f64)],
    centroid: &Vector3<f64>,
) -> (Vector3<f64>, f64) {
    let pts: Vec<Point3<f64>> = nb
        .iter()
        .filter_map(|&(j, _)| positions.get(j).copied())
        .collect();
    let p = positions.get(i).map_or(*centroid, |p| p.coords);
    match pca_normal(&pts) {
        Some((n, c)) => {
            let n = if n.dot(&(p - centroid)) < 0.0 { -n } else { n };
            (n, c)
        }
        None => (Vector3::z(), 1.0 / 3.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::SmallRng, Rng, SeedableRng};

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
