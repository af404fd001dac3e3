//! Coarse alignment without any initial guess: level the scan, find yaw candidates from normal
//! azimuth histograms, and a translation per candidate from plane-offset histograms.

use super::target::Target;
use crate::geom::{faces_up, Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};
use nalgebra::SymmetricEigen;

/// Normals with |z| below this count as walls (near-horizontal normals).
const WALL_NZ: f64 = 0.25;
/// Normals with |z| above this count as floors and ceilings.
const FLOOR_NZ: f64 = 0.95;
/// Azimuth bins over 180° (axial: normal signs are unreliable on scans).
const AZ_BINS: usize = 360;

/// The rotation that takes the scan's up direction to +Z. Up is the direction most
/// perpendicular to the wall normals (smallest eigenvector of Σ n nᵀ) when the walls face at
/// least two directions, else the mean of the near-vertical normals, else the scan's own Z.
pub fn level_rotation(normals: &[Vector3<f64>]) -> UnitQuaternion<f64> {
    let up = wall_up(normals)
        .or_else(|| floor_up(normals))
        .unwrap_or_else(Vector3::z);
    UnitQuaternion::rotation_between(&up, &Vector3::z()).unwrap_or_else(UnitQuaternion::identity)
}

fn wall_up(normals: &[Vector3<f64>]) -> Option<Vector3<f64>> {
    let mut m = Matrix3::zeros();
    let mut k = 0usize;
    for n in normals.iter().filter(|n| n.z.abs() < WALL_NZ) {
        m += n * n.transpose();
        k += 1;
    }
    if k < 10 {
        return None;
    }
    let e = SymmetricEigen::new(m);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
    // One wall direction only: the two smallest eigenvalues are both ~0 and up is ambiguous.
    if e.eigenvalues[idx[1]] < 0.05 * k as f64 {
        return None;
    }
    let u = e.eigenvectors.column(idx[0]).into_owned();
    let u = if u.z < 0.0 { -u } else { u };
    faces_up(&u).then_some(u.normalize())
}

fn floor_up(normals: &[Vector3<f64>]) -> Option<Vector3<f64>> {
    let s = normals
        .iter()
        .filter(|n| n.z.abs() > FLOOR_NZ)
        .fold(
            Vector3::zeros(),
            |a, n| if n.z < 0.0 { a - n } else { a + n },
        );
    (s.norm() > 0.0).then(|| s.normalize())
}

/// Axial azimuth histogram (0..180°) of near-horizontal normals, circularly smoothed.
fn azimuth_histogram<'a>(normals: impl Iterator<Item = &'a Vector3<f64>>) -> Vec<f64> {
    let mut h = vec![0.0; AZ_BINS];
    let w = std::f64::consts::PI / AZ_BINS as f64;
    for n in normals.filter(|n| n.z.abs() < WALL_NZ) {
        let a = n.y.atan2(n.x).rem_euclid(std::f64::consts::PI);
        let b = ((a / w) as usize).min(AZ_BINS - 1);
        h[b] += 1.0;
    }
    smooth_circular(&h, 2.0)
}

fn smooth_circular(h: &[f64], sigma: f64) -> Vec<f64> {
    let n = h.len() as i64;
    let r = (3.0 * sigma).ceil() as i64;
    let k: Vec<f64> = (-r..=r)
        .map(|d| (-(d * d) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    (0..n)
        .map(|i| {
            (-r..=r)
                .zip(&k)
                .map(|(d, kw)| h[(i + d).rem_euclid(n) as usize] * kw)
                .sum()
        })
        .collect()
}

/// Local maxima of `c` (circular when `wrap`) with sub-bin parabolic refinement, strongest
/// first, keeping those above `rel` of the strongest, at most `max`.
fn peaks(c: &[f64], wrap: bool, rel: f64, max: usize) -> Vec<(f64, f64)> {
    let n = c.len();
    if n < 3 {
        return Vec::new();
    }
    let at = |i: i64| -> f64 {
        if wrap {
            c[i.rem_euclid(n as i64) as usize]
        } else if i < 0 || i >= n as i64 {
            f64::NEG_INFINITY
        } else {
            c[i as usize]
        }
    };
    let mut p: Vec<(f64, f64)> = Vec::new();
    for i in 0..n as i64 {
        let (l, m, r) = (at(i - 1), at(i), at(i + 1));
        // `>=` on one side only: a flat top yields exactly one peak.
        if m > l && m >= r && m > 0.0 {
            let (lf, rf) = (
                if l.is_finite() { l } else { m },
                if r.is_finite() { r } else { m },
            );
            let den = lf - 2.0 * m + rf;
            let off = if den < 0.0 {
                (0.5 * (lf - rf) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            p.push((i as f64 + off, m));
        }
    }
    p.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.total_cmp(&b.0)));
    let top = p.first().map_or(0.0, |x| x.1);
    p.into_iter()
        .filter(|x| x.1 >= rel * top)
        .take(max)
        .collect()
}

/// Yaw angles (radians) that rotate the levelled scan's wall directions onto the design's:
/// each peak of the azimuth cross-correlation gives θ and θ + 180°.
pub fn yaw_candidates(scan_normals: &[Vector3<f64>], target: &Target) -> Vec<f64> {
    let hs = azimuth_histogram(scan_normals.iter());
    let tn: Vec<Vector3<f64>> = target.normals.iter().map(|n| n.into_inner()).collect();
    let ht = azimuth_histogram(tn.iter());
    let corr: Vec<f64> = (0..AZ_BINS)
        .map(|s| (0..AZ_BINS).map(|b| hs[b] * ht[(b + s) % AZ_BINS]).sum())
        .collect();
    let w = std::f64::consts::PI / AZ_BINS as f64;
    let mut out = Vec::new();
    for (s, _) in peaks(&corr, true, 0.3, 4) {
        out.push(s * w);
        out.push(s * w + std::f64::consts::PI);
    }
    if out.is_empty() {
        // No walls at all: fall back to the four quarter turns.
        out = (0..4)
            .map(|k| k as f64 * std::f64::consts::FRAC_PI_2)
            .collect();
    }
    out
}

/// Offsets `d` (target = scan + d) along `axis` from the cross-correlation of the positions of
/// points whose normals are near ±axis; strongest first (at most `max`, above `share` of the
/// best).
pub fn axis_offsets(
    scan: &[Point3<f64>],
    scan_normals: &[Vector3<f64>],
    target: &Target,
    axis: &Vector3<f64>,
    bin: f64,
    max: usize,
    share: f64,
) -> Vec<f64> {
    let pick =
        |p: &Point3<f64>, n: &Vector3<f64>| (n.dot(axis).abs() > 0.9).then(|| p.coords.dot(axis));
    let s: Vec<f64> = scan
        .iter()
        .zip(scan_normals)
        .filter_map(|(p, n)| pick(p, n))
        .collect();
    let t: Vec<f64> = target
        .points
        .iter()
        .zip(&target.normals)
        .filter_map(|(p, n)| pick(p, &n.into_inner()))
        .collect();
    let (Some(hs), Some(ht)) = (histogram(&s, bin), histogram(&t, bin)) else {
        return Vec::new();
    };
    // corr[k] ↔ shift d = (t0 + j·bin) − (s0 + i·bin) with k = j − i + (ns − 1).
    let (ns, nt) = (hs.1.len(), ht.1.len());
    let mut corr = vec![0.0; ns + nt - 1];
    // Each plane is one piece of evidence, whatever its area: with raw counts the ground
    // around a building (most of a terrestrial scan's level points) outvotes every floor and
    // ceiling and lands on the design's largest level face, a storey off. The square root
    // keeps a big plane ahead of a small one without letting it decide alone.
    for (i, a) in hs.1.iter().enumerate().filter(|x| *x.1 > 0.0) {
        for (j, b) in ht.1.iter().enumerate().filter(|x| *x.1 > 0.0) {
            corr[j + ns - 1 - i] += (a * b).sqrt();
        }
    }
    let corr = smooth_linear(&corr, 2.0);
    let mut out: Vec<f64> = Vec::new();
    for (k, _) in peaks(&corr, false, share, 8) {
        let d = ht.0 - hs.0 + (k - (ns as f64 - 1.0)) * bin;
        if out.iter().all(|o| (o - d).abs() > 0.1) {
            out.push(d);
        }
        if out.len() >= max {
            break;
        }
    }
    out
}

/// (start, counts) of a histogram with `bin`-wide bins; None when empty or absurdly wide.
fn histogram(v: &[f64], bin: f64) -> Option<(f64, Vec<f64>)> {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return None;
    }
    let n = ((hi - lo) / bin) as usize + 1;
    // A 20 km extent at 1 cm bins; beyond that the data is not one building.
    if n > 2_000_000 {
        return None;
    }
    let mut h = vec![0.0; n];
    for x in v {
        let i = (((x - lo) / bin) as usize).min(n - 1);
        h[i] += 1.0;
    }
    Some((lo, h))
}

fn smooth_linear(h: &[f64], sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil() as i64;
    let k: Vec<f64> = (-r..=r)
        .map(|d| (-(d * d) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let n = h.len() as i64;
    (0..n)
        .map(|i| {
            (-r..=r)
                .zip(&k)
                .filter(|(d, _)| (0..n).contains(&(i + d)))
                .map(|(d, kw)| h[(i + d) as usize] * kw)
                .sum()
        })
        .collect()
}

/// Yaw rotation about +Z.
pub fn yaw(theta: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_axis_angle(&Vector3::z_axis(), theta))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_a_tilted_room() {
        let tilt = UnitQuaternion::from_euler_angles(0.02, -0.015, 0.3);
        let mut n = Vec::new();
        for k in 0..4 {
            let a = k as f64 * std::f64::consts::FRAC_PI_2;
            for _ in 0..100 {
                n.push(tilt * Vector3::new(a.cos(), a.sin(), 0.0));
            }
        }
        let q = level_rotation(&n);
        let up = q * (tilt * Vector3::z());
        assert!((up - Vector3::z()).norm() < 1e-9);
    }

    #[test]
    fn histogram_offsets_find_a_shift() {
        let ax = Vector3::x();
        let mk = |xs: &[f64]| -> (Vec<Point3<f64>>, Vec<Vector3<f64>>) {
            let p: Vec<Point3<f64>> = xs
                .iter()
                .flat_map(|&x| (0..200).map(move |i| Point3::new(x, i as f64 * 0.01, 0.0)))
                .collect();
            let n = vec![ax; p.len()];
            (p, n)
        };
        let (sp, sn) = mk(&[1.0, 4.0, 6.5]);
        let (tp, tn) = mk(&[1.0 + 123.456, 4.0 + 123.456, 6.5 + 123.456]);
        let target = Target {
            normals: tn
                .iter()
                .map(|n| crate::geom::UnitVector3::new_normalize(*n))
                .collect(),
            surface: vec![0; tp.len()],
            points: tp,
        };
        let d = axis_offsets(&sp, &sn, &target, &ax, 0.01, 2, 0.6);
        assert!((d[0] - 123.456).abs() < 0.006, "{d:?}");
    }
}
