//! Robust point-to-plane ICP with a shrinking Tukey scale.
//!
//! Each iteration pairs every source point with its nearest target sample, keeps pairs whose
//! normals agree, weights the point-to-plane residual with Tukey's biweight and solves the 6x6
//! Gauss-Newton system of the small-angle linearisation. The Tukey scale starts wide (so a poor
//! start still finds its surfaces) and shrinks towards a few times the residual noise (MAD), so
//! that surfaces built elsewhere (a wall 25 cm off) end up with zero weight.

use super::target::Target;
use crate::geom::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use crate::spatial::Knn;
use nalgebra::{Matrix6, Vector6};
use rayon::prelude::*;

/// Parameters of one ICP run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpParams {
    /// Iteration cap.
    pub max_iterations: usize,
    /// Initial Tukey scale, metres.
    pub scale_start: f64,
    /// Smallest Tukey scale, metres (the MAD-based scale never goes below it).
    pub scale_floor: f64,
    /// Factor applied to the scale each iteration until it reaches its floor.
    pub scale_decay: f64,
    /// Tukey scale in units of the MAD-estimated residual sigma.
    pub scale_sigmas: f64,
    /// Pairs whose normals differ by more than this (|cos|, degrees) are rejected.
    pub max_normal_angle_deg: f64,
    /// Slack added to the scale for the nearest-sample search (target sample spacing, metres).
    pub search_slack: f64,
    /// Convergence: rotation update below this, radians ...
    pub min_rotation: f64,
    /// ... and translation update below this, metres.
    pub min_translation: f64,
}

impl Default for IcpParams {
    fn default() -> Self {
        IcpParams {
            max_iterations: 60,
            scale_start: 0.3,
            scale_floor: 0.01,
            scale_decay: 0.7,
            scale_sigmas: 4.0,
            max_normal_angle_deg: 30.0,
            search_slack: 0.03,
            min_rotation: 1e-6,
            min_translation: 1e-5,
        }
    }
}

/// Result of one ICP run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpResult {
    /// Source → target transform.
    pub transform: Isometry3<f64>,
    /// Iterations run.
    pub iterations: usize,
    /// Final Tukey scale, metres.
    pub scale: f64,
    /// True when the update fell below the convergence thresholds at the final scale.
    pub converged: bool,
}

/// What counts as an inlier pair when scoring an alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gate {
    /// Largest |point-to-plane residual|, metres.
    pub dist: f64,
    /// Extra search radius for the nearest sample (target spacing), metres.
    pub slack: f64,
    /// Largest normal angle (|cos|), degrees.
    pub angle_deg: f64,
}

/// True when a design normal `nq` and a source normal `n` agree within `cos_min`: in sign too
/// when the source's sign is known (`signed`: it points to the open side, as design normals
/// point out of their element).
pub fn normals_agree(nq: &Vector3<f64>, n: &Vector3<f64>, signed: bool, cos_min: f64) -> bool {
    let c = nq.dot(n);
    if signed {
        c >= cos_min
    } else {
        c.abs() >= cos_min
    }
}

/// Whether source point `i`'s normal sign is known (`signed` empty: none is).
fn is_signed(signed: &[bool], i: usize) -> bool {
    signed.get(i).copied().unwrap_or(false)
}

/// Pairs `x` (already transformed) with the nearest target sample within `radius` whose normal
/// agrees with `n` (transformed source normal; see [`normals_agree`]) within `cos_min`;
/// returns (residual, target idx).
pub fn correspond(
    tree: &Knn,
    target: &Target,
    x: &Point3<f64>,
    n: &Vector3<f64>,
    signed: bool,
    radius: f64,
    cos_min: f64,
) -> Option<(f64, usize)> {
    let (j, _) = tree.nearest_within(x, radius)?;
    let (q, nq) = (target.points.get(j)?, target.normals.get(j)?);
    if !normals_agree(nq, n, signed, cos_min) {
        return None;
    }
    Some(((x - q).dot(nq), j))
}

fn tukey(r: f64, c: f64) -> f64 {
    let u = r / c;
    if u.abs() >= 1.0 {
        0.0
    } else {
        (1.0 - u * u).powi(2)
    }
}

/// Runs robust point-to-plane ICP of `src` (with unit normals, of known sign where `signed`
/// says so; an empty `signed` means none) onto `target` from `init`. Without source normals
/// (`src_normals` shorter than `src`) pairs are not gated by normal agreement.
pub fn icp(
    src: &[Point3<f64>],
    src_normals: &[Vector3<f64>],
    signed: &[bool],
    target: &Target,
    tree: &Knn,
    init: Isometry3<f64>,
    p: &IcpParams,
) -> IcpResult {
    let hints = vec![usize::MAX; src.len()];
    icp_hinted(src, src_normals, signed, target, tree, init, p, hints).0
}

/// [`icp`] with each source point's search seeded by a target index (`usize::MAX`: none);
/// returns the last matches as well, to seed a later run.
#[allow(clippy::too_many_arguments)]
fn icp_hinted(
    src: &[Point3<f64>],
    src_normals: &[Vector3<f64>],
    signed: &[bool],
    target: &Target,
    tree: &Knn,
    init: Isometry3<f64>,
    p: &IcpParams,
    mut hints: Vec<usize>,
) -> (IcpResult, Vec<usize>) {
    let cos_min = p.max_normal_angle_deg.to_radians().cos();
    let mut t = init;
    let mut scale = p.scale_start.max(p.scale_floor);
    let mut converged = false;
    let mut it = 0;
    hints.resize(src.len(), usize::MAX);
    let mut settled = false;
    let src_centroid = centroid(src);
    let pairing = Pairing {
        src,
        src_normals,
        signed,
        target,
        tree,
        cos_min,
    };
    while it < p.max_iterations {
        it += 1;
        // The linearisation is about the centroid so that design coordinates far from the
        // origin do not make the rotation columns of the system huge.
        let c = (t * src_centroid).coords;
        let radius = scale + p.search_slack;
        let mut total = icp_pass(&pairing, t, c, radius, scale, settled, &mut hints);
        if total.res.len() < 6 {
            break;
        }
        let (mut h, g) = total.system();
        // A whisper of damping keeps a degenerate scene (one plane) from exploding.
        let damp = 1e-9 * h.trace().max(1e-12);
        for i in 0..6 {
            h[(i, i)] += damp;
        }
        let Some(delta) = h.cholesky().map(|ch| ch.solve(&(-g))) else {
            break;
        };
        let w = Vector3::new(delta[0], delta[1], delta[2]);
        let tau = Vector3::new(delta[3], delta[4], delta[5]);
        let rot = UnitQuaternion::from_scaled_axis(w);
        let step = Translation3::from(c + tau) * rot * Translation3::from(-c);
        t = step * t;
        t.rotation.renormalize();
        // Next scale: shrink, but not below a few sigmas of the current residual noise.
        let sigma = crate::geom::robust_sigma(&mut total.res);
        let floor = (p.scale_sigmas * sigma).max(p.scale_floor);
        let at_floor = scale <= floor * 1.000_001;
        if at_floor && w.norm() < p.min_rotation && tau.norm() < p.min_translation {
            converged = true;
            break;
        }
        settled = w.norm() < SETTLED_ROTATION && tau.norm() < SETTLED_TRANSLATION;
        scale = (scale * p.scale_decay).max(floor).min(scale);
    }
    let r = IcpResult {
        transform: t,
        iterations: it,
        scale,
        converged,
    };
    (r, hints)
}

/// What one ICP pass pairs: the source points (normals, signs) with the target samples, and
/// the normal agreement required.
struct Pairing<'a> {
    src: &'a [Point3<f64>],
    src_normals: &'a [Vector3<f64>],
    signed: &'a [bool],
    target: &'a Target,
    tree: &'a Knn,
    cos_min: f64,
}

/// One pass of [`icp_hinted`] at pose `t` (linearised about `c`): pairs every source point
/// within `radius`, updating its hint, and sums the Tukey-weighted Gauss-Newton system.
fn icp_pass(
    pairing: &Pairing,
    t: Isometry3<f64>,
    c: Vector3<f64>,
    radius: f64,
    scale: f64,
    settled: bool,
    hints: &mut [usize],
) -> Partial {
    let Pairing {
        src,
        src_normals,
        signed,
        target,
        tree,
        cos_min,
    } = *pairing;
    // One pass per fixed-size chunk, summed in chunk order: parallel, yet the same sums
    // (to the bit) for any number of threads.
    let parts: Vec<Partial> = src
        .par_chunks(ICP_CHUNK)
        .zip(hints.par_chunks_mut(ICP_CHUNK))
        .enumerate()
        .map(|(ci, (chunk, hs))| {
            let mut part = Partial::default();
            for (o, (s, hint)) in chunk.iter().zip(hs.iter_mut()).enumerate() {
                let i = ci * ICP_CHUNK + o;
                let x = t * s;
                // After a sub-0.1 mm step the nearest sample changes for a handful of
                // points at most, and on the same plane, which leaves point-to-plane
                // residuals as they were: the last match is kept without a search. Each
                // point's nearest sample rarely moves far between iterations otherwise:
                // the last one found (even if rejected for its normal) seeds the search.
                let kept = settled
                    .then(|| target.points.get(*hint))
                    .flatten()
                    .filter(|q| (x - *q).norm_squared() <= radius * radius)
                    .map(|_| *hint);
                let Some(j) =
                    kept.or_else(|| tree.nearest_within_hint(&x, radius, *hint).map(|m| m.0))
                else {
                    continue;
                };
                *hint = j;
                let (Some(q), Some(nq)) = (target.points.get(j), target.normals.get(j)) else {
                    continue;
                };
                let n = src_normals.get(i).map(|n| t.rotation * n);
                if n.is_some_and(|n| !normals_agree(nq, &n, is_signed(signed, i), cos_min)) {
                    continue;
                }
                let r = (x - q).dot(nq);
                let w = tukey(r, scale);
                if w <= 0.0 {
                    continue;
                }
                let a = (x.coords - c).cross(nq);
                part.add(&[a.x, a.y, a.z, nq.x, nq.y, nq.z], r, w);
            }
            part
        })
        .collect();
    let mut total = Partial::default();
    for part in parts {
        total.merge(part);
    }
    total
}

/// Source points per chunk of an ICP pass (the unit of its deterministic parallel sums).
const ICP_CHUNK: usize = 4096;

/// One chunk's share of the Gauss-Newton system: the upper triangle of JᵀWJ, JᵀWr and the
/// residuals of its weighted pairs.
#[derive(Default)]
struct Partial {
    h: [f64; 21],
    g: [f64; 6],
    res: Vec<f64>,
}

impl Partial {
    #[inline]
    fn add(&mut self, j: &[f64; 6], r: f64, w: f64) {
        let mut k = 0;
        for a in 0..6 {
            let wa = w * j[a];
            for jb in &j[a..] {
                self.h[k] += wa * jb;
                k += 1;
            }
            self.g[a] += wa * r;
        }
        self.res.push(r);
    }

    fn merge(&mut self, other: Partial) {
        self.h.iter_mut().zip(other.h).for_each(|(a, b)| *a += b);
        self.g.iter_mut().zip(other.g).for_each(|(a, b)| *a += b);
        self.res.extend(other.res);
    }

    fn system(&self) -> (Matrix6<f64>, Vector6<f64>) {
        let mut h = Matrix6::<f64>::zeros();
        let mut k = 0;
        for a in 0..6 {
            for b in a..6 {
                h[(a, b)] = self.h[k];
                h[(b, a)] = self.h[k];
                k += 1;
            }
        }
        (h, Vector6::from_column_slice(&self.g))
    }
}

/// The centroid of `pts` (the origin for none), summed in chunk order like [`Partial`].
fn centroid(pts: &[Point3<f64>]) -> Point3<f64> {
    let sums: Vec<Vector3<f64>> = pts
        .par_chunks(ICP_CHUNK)
        .map(|c| c.iter().fold(Vector3::zeros(), |a, p| a + p.coords))
        .collect();
    let sum = sums.into_iter().fold(Vector3::zeros(), |a, v| a + v);
    Point3::from(sum / pts.len().max(1) as f64)
}

/// Steps below these (radians, metres) keep the last matches for the next iteration.
const SETTLED_ROTATION: f64 = 1e-5;
const SETTLED_TRANSLATION: f64 = 1e-4;

/// [`icp`] coarse to fine: iterates on about `coarse_points` source points (every n-th) until
/// it converges, then on four times as many, and so on down to all points, each level starting
/// from the last one's pose and scale. The wide early iterations only need to find the
/// surfaces, which a fraction of the points does as well; the last ones, which set the
/// precision, see every point.
#[allow(clippy::too_many_arguments)]
pub fn icp_multires(
    src: &[Point3<f64>],
    src_normals: &[Vector3<f64>],
    signed: &[bool],
    target: &Target,
    tree: &Knn,
    init: Isometry3<f64>,
    p: &IcpParams,
    coarse_points: usize,
) -> IcpResult {
    let mut stride = (src.len() / coarse_points.max(MULTIRES_MIN_POINTS)).max(1);
    let mut params = *p;
    let mut pose = init;
    let mut iterations = 0;
    // Each point's search starts from the match of the nearest coarser point in scan order,
    // which scanners and voxel grids keep spatially coherent.
    let mut matched: Vec<usize> = Vec::new();
    let mut prev_stride = stride;
    loop {
        let seed = |k: usize| {
            matched
                .get(k * stride / prev_stride)
                .copied()
                .unwrap_or(usize::MAX)
        };
        // The last level is every point (a stride of 1 copies them: cheap beside the search).
        let sub: Vec<Point3<f64>> = src.iter().step_by(stride).copied().collect();
        let sub_n: Vec<Vector3<f64>> = if src_normals.len() == src.len() {
            src_normals.iter().step_by(stride).copied().collect()
        } else {
            Vec::new()
        };
        let sub_s: Vec<bool> = signed.iter().step_by(stride).copied().collect();
        let hints = (0..sub.len()).map(seed).collect();
        let (r, m) = icp_hinted(&sub, &sub_n, &sub_s, target, tree, pose, &params, hints);
        matched = m;
        iterations += r.iterations;
        if stride <= 1 {
            return IcpResult { iterations, ..r };
        }
        pose = r.transform;
        params.scale_start = r.scale;
        prev_stride = stride;
        stride = (stride / 4).max(1);
    }
}

/// Fewest points [`icp_multires`] iterates on at its coarsest level.
const MULTIRES_MIN_POINTS: usize = 5_000;

/// Inlier figures of `t` over `src`: (fraction of points with a pair passing `gate`, rmse of
/// those pairs' point-to-plane residuals).
pub fn inlier_stats(
    src: &[Point3<f64>],
    src_normals: &[Vector3<f64>],
    signed: &[bool],
    target: &Target,
    tree: &Knn,
    t: &Isometry3<f64>,
    gate: &Gate,
) -> (f64, f64) {
    if src.is_empty() {
        return (0.0, f64::INFINITY);
    }
    let (dist, slack) = (gate.dist, gate.slack);
    let cos_min = gate.angle_deg.to_radians().cos();
    let res: Vec<Option<f64>> = src
        .par_iter()
        .zip(src_normals.par_iter())
        .enumerate()
        .map(|(i, (s, n))| {
            let (r, _) = correspond(
                tree,
                target,
                &(t * s),
                &(t.rotation * n),
                is_signed(signed, i),
                dist + slack,
                cos_min,
            )?;
            (r.abs() <= dist).then_some(r)
        })
        .collect();
    let (mut k, mut ss) = (0usize, 0.0);
    for r in res.iter().flatten() {
        k += 1;
        ss += r * r;
    }
    let rmse = if k > 0 {
        (ss / k as f64).sqrt()
    } else {
        f64::INFINITY
    };
    (k as f64 / src.len() as f64, rmse)
}
