//! Registration of the scan to the design: coarse alignment, then robust point-to-plane ICP.
//!
//! No initial pose is needed: [`coarse`] levels the scan, proposes yaw candidates from normal
//! azimuths and translations from plane-offset histograms; each candidate gets a short wide ICP.
//! The best few are refined ([`icp()`] with a shrinking robust scale, then a move onto the
//! dominant residual mode per axis and a tight ICP, so that a building that grew aligns on its
//! unchanged faces instead of half-way) and ranked by how many design surfaces the scan then
//! supports, which separates a near-symmetric plan from its 180° twin. Every step is deterministic: parallel
//! work is collected in order and summed sequentially.

pub mod coarse;
pub mod icp;
pub mod pose;
mod settle;
pub mod target;

pub use pose::best_pose;
pub use target::{sample_surfaces, Target};

use crate::clean::normals::estimate_normals;
use crate::cloud::PointCloud;
use crate::geom::{iso_to_rows, Isometry3, Point3, Translation3, Vector3};
use crate::spatial::{Knn, Occupancy};
use crate::{Error, Result};
use icp::{correspond, icp, inlier_stats, Gate, IcpParams};
use serde::{Serialize, Serializer};
use settle::{settle, tight_params};
use std::path::PathBuf;

/// Registration parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct RegisterOptions {
    /// The scan's file, named in errors.
    pub scan_path: PathBuf,
    /// Scan points used per coarse candidate (deterministic stride subsample).
    pub coarse_points: usize,
    /// Scan points used by the fine ICP.
    pub icp_points: usize,
    /// Fine ICP parameters.
    pub fine: IcpParams,
    /// Candidate scoring: a pair is an inlier within this distance, metres ...
    pub score_distance: f64,
    /// ... and with normals within this angle, degrees.
    pub score_angle_deg: f64,
    /// Histogram bin for the translation search, metres.
    pub offset_bin: f64,
    /// Translation hypotheses kept per horizontal axis, strongest first.
    pub offsets_per_axis: usize,
    /// A horizontal peak is a hypothesis down to this share of the strongest: wall planes are
    /// many and similar in strength, and the yaw × offset grid grows with their product.
    pub peak_share: f64,
    /// Vertical translation hypotheses kept, strongest first: enough for every storey of a
    /// three-storey building to pair with the ground once and the floors still to have theirs
    /// (each costs a short ICP per yaw and horizontal pair).
    pub vertical_offsets: usize,
    /// A vertical peak is a hypothesis down to this share of the strongest. Low, because the
    /// ground round a building is one plane of many points: it pairs with a roof or a ceiling
    /// more strongly than all the floors pair with theirs (a storey built 7 cm lower leaves the
    /// right offset the sixth peak, at under a tenth of the strongest), and storeys built alike
    /// correlate a storey off as well as in place; the settled fits' surface support decides.
    pub vertical_peak_share: f64,
    /// Neighbours for normals when the scan has none.
    pub normal_k: usize,
    /// Cell of the occupancy grid that finds each point's open side, m (about twice the
    /// point spacing, so that a sheet behind a point is never missed between its points).
    pub facing_cell: f64,
    /// Search the pose from scratch (yaw × translation hypotheses); when false the scan is
    /// taken to be in design coordinates already and the pose is only refined.
    pub search_pose: bool,
}

impl Default for RegisterOptions {
    fn default() -> Self {
        RegisterOptions {
            scan_path: PathBuf::from("scan"),
            coarse_points: 4000,
            icp_points: 60_000,
            fine: IcpParams {
                scale_start: 0.1,
                ..IcpParams::default()
            },
            score_distance: 0.03,
            score_angle_deg: 20.0,
            offset_bin: 0.01,
            offsets_per_axis: 2,
            peak_share: 0.6,
            vertical_offsets: 6,
            vertical_peak_share: 0.05,
            normal_k: 16,
            facing_cell: 0.04,
            search_pose: true,
        }
    }
}

fn rows<S: Serializer>(iso: &Isometry3<f64>, s: S) -> std::result::Result<S::Ok, S::Error> {
    iso_to_rows(iso).serialize(s)
}

/// The registration result and its quality figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Registration {
    /// Scan WORLD coordinates → design coordinates.
    #[serde(serialize_with = "rows")]
    pub transform: Isometry3<f64>,
    /// Scan LOCAL coordinates (the cloud's frame) → design coordinates.
    #[serde(skip)]
    pub local_transform: Isometry3<f64>,
    /// RMS point-to-plane residual of the inliers, metres.
    pub rmse_m: f64,
    /// Fraction of scan points with a correspondence within the final inlier distance.
    pub fitness: f64,
    /// The final inlier distance, metres.
    pub inlier_distance_m: f64,
    /// Fine ICP iterations.
    pub iterations: usize,
    /// Coarse candidates (yaw × translation hypotheses) tried.
    pub candidates_tried: usize,
}

/// Deterministic stride subsample of `0..n`, at most `m` indices.
fn stride(n: usize, m: usize) -> Vec<usize> {
    if n <= m {
        return (0..n).collect();
    }
    (0..m).map(|i| i * n / m).collect()
}

/// Registers the cleaned scan (local frame; normals estimated here if missing) onto the
/// sampled design: the best pose.
///
/// ```
/// use plumb::cloud::PointCloud;
/// use plumb::geom::{Isometry3, Point3, Vector3};
/// use plumb::register::{register, sample_surfaces, RegisterOptions};
///
/// // The design: a 6 x 4 x 3 m block, one OBJ group.
/// let dir = tempfile::tempdir()?;
/// let obj = dir.path().join("block.obj");
/// let v = "v 0 0 0\nv 6 0 0\nv 6 4 0\nv 0 4 0\nv 0 0 3\nv 6 0 3\nv 6 4 3\nv 0 4 3\n";
/// let f = "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
/// std::fs::write(&obj, format!("g b1\n{v}{f}"))?;
/// let design = plumb::check::read_design(&obj)?;
/// let surfaces = plumb::design::surfaces::visible_surfaces(&design, &Default::default());
/// let target = sample_surfaces(&surfaces, 0.02);
///
/// // The scan: the block's faces every 5 cm, in a frame turned 1° and moved 8 cm.
/// let to_scan = Isometry3::new(Vector3::new(0.05, -0.06, 0.02), Vector3::z() * 1f64.to_radians());
/// let mut scan = PointCloud::default();
/// let grid = |n: usize| (0..n).map(|i| 0.025 + 0.05 * i as f64);
/// for x in grid(120) {
///     for y in grid(80) {
///         scan.positions.extend([0.0, 3.0].map(|z| to_scan * Point3::new(x, y, z)));
///     }
///     for z in grid(60) {
///         scan.positions.extend([0.0, 4.0].map(|y| to_scan * Point3::new(x, y, z)));
///     }
/// }
/// for y in grid(80) {
///     for z in grid(60) {
///         scan.positions.extend([0.0, 6.0].map(|x| to_scan * Point3::new(x, y, z)));
///     }
/// }
///
/// // Tied to the design's frame already: refine the pose, do not search it.
/// let opts = RegisterOptions { search_pose: false, ..Default::default() };
/// let reg = register(&scan, &target, &opts)?;
/// let corner = Point3::new(6.0, 4.0, 3.0);
/// assert!((reg.transform * (to_scan * corner) - corner).norm() < 0.002);
/// assert!(reg.rmse_m < 0.002 && reg.fitness > 0.95);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn register(
    scan: &PointCloud,
    target: &Target,
    opts: &RegisterOptions,
) -> Result<Registration> {
    let mut all = register_candidates(scan, target, opts)?;
    Ok(all.swap_remove(0))
}

/// Registers like [`register`], but returns every pose the scan supports about as well as the
/// best (best first; at least one). A building that grew asymmetrically, or lost the door and
/// window that made it asymmetric, can fit its design turned 180° with as many surfaces as
/// the right way: only segmenting and matching under each pose tells them apart.
pub fn register_candidates(
    scan: &PointCloud,
    target: &Target,
    opts: &RegisterOptions,
) -> Result<Vec<Registration>> {
    check_inputs(scan, target, opts)?;
    let normals = if scan.normals.len() == scan.len() {
        scan.normals.clone()
    } else {
        estimate_normals(&scan.positions, opts.normal_k).normals
    };
    // A thin slab's ceiling below and floor above are parallel and a thickness apart: without
    // the sign of the normal the ceiling pairs with the design's floor above it. Where the
    // scan shows which side of a point is open, its normal points there (as design normals do).
    let occ = Occupancy::of_points(&scan.positions, &normals, opts.facing_cell);
    let pick = |idx: &[usize]| pick_samples(scan, &normals, &occ, idx);
    let fine = pick(&stride(scan.len(), opts.icp_points.max(10)));
    let coarse = pick(&stride(scan.len(), opts.coarse_points.max(10)));
    let tree = Knn::new(&target.points);

    let (candidates, tried) = if opts.search_pose {
        coarse_search(&fine, &coarse, target, &tree, opts)
    } else {
        // Local coordinates plus the frame origin are world coordinates, here design ones.
        (
            vec![Isometry3::from(Translation3::from(scan.frame.origin))],
            1,
        )
    };
    // Near-symmetric plans leave several coarse candidates close; a fine fit of each (on a
    // smaller subsample) separates them by how many points land within a centimetre.
    let mid = pick(&stride(scan.len(), opts.icp_points.clamp(10, 20_000)));
    let starts = settled_starts(&mid, target, &tree, &candidates, opts);
    let mut out = Vec::new();
    for start in starts {
        let fine = icp(
            &fine.p,
            &fine.n,
            &fine.signed,
            target,
            &tree,
            start,
            &tight_params(&opts.fine),
        );
        let dist = fine.scale.max(opts.fine.scale_floor);
        let (fitness, rmse) = inlier_stats(
            &scan.positions,
            &normals,
            &[],
            target,
            &tree,
            &fine.transform,
            &Gate {
                dist,
                slack: opts.fine.search_slack,
                angle_deg: opts.fine.max_normal_angle_deg,
            },
        );
        // A scan of something else fits nowhere: its best pose is kept, with fitness 0, so
        // that the check reports it inconclusive (evidence, not a bad input).
        if fitness == 0.0 && !out.is_empty() {
            continue;
        }
        let local = fine.transform;
        if out
            .iter()
            .any(|r: &Registration| same_pose(&r.local_transform, &local))
        {
            continue;
        }
        let world = local * Translation3::from(-scan.frame.origin);
        out.push(Registration {
            transform: world,
            local_transform: local,
            rmse_m: rmse,
            fitness,
            inlier_distance_m: dist,
            iterations: fine.iterations,
            candidates_tried: tried,
        });
    }
    Ok(out)
}

/// The inputs registration cannot work with: fewer than 10 scan points or design samples
/// (or design samples without normals), or non-finite scan coordinates.
fn check_inputs(scan: &PointCloud, target: &Target, opts: &RegisterOptions) -> Result<()> {
    let bad = |what: String| Error::unusable(&opts.scan_path, what);
    if scan.len() < 10 {
        return Err(bad(format!(
            "registration needs at least 10 scan points, got {}",
            scan.len()
        )));
    }
    if target.len() < 10 || target.normals.len() != target.len() {
        return Err(bad(format!(
            "registration needs at least 10 design samples, got {}",
            target.len()
        )));
    }
    if !scan
        .positions
        .iter()
        .all(|p| p.coords.iter().all(|c| c.is_finite()))
    {
        return Err(bad("scan has non-finite coordinates".into()));
    }
    Ok(())
}

/// The scan points `idx` with their normals, each turned to the point's open side where the
/// occupancy grid shows one (then marked signed).
fn pick_samples(
    scan: &PointCloud,
    normals: &[Vector3<f64>],
    occ: &Occupancy,
    idx: &[usize],
) -> Samples {
    let mut out = Samples::default();
    for &i in idx {
        let (p, n) = (scan.positions[i], normals[i]);
        let side = occ.open_side(std::slice::from_ref(&p), &n, FACING_REACH);
        out.p.push(p);
        out.n.push(n * side.unwrap_or(1.0));
        out.signed.push(side.is_some());
    }
    out
}

/// The first three coarse candidates, each settled (see [`settle`]) on `mid` and ranked by
/// surface support, then inlier fraction; the distinct poses tied with the best, best first
/// (the identity when there are none).
fn settled_starts(
    mid: &Samples,
    target: &Target,
    tree: &Knn,
    candidates: &[Isometry3<f64>],
    opts: &RegisterOptions,
) -> Vec<Isometry3<f64>> {
    let tight_gate = Gate {
        dist: 0.01,
        slack: opts.fine.search_slack,
        angle_deg: opts.score_angle_deg,
    };
    // Ranked by how many design surfaces the scan supports, then by inlier fraction: a nearly
    // symmetric building turned 180° can put as many points on the design as the right pose
    // (its big walls coincide either way), but only the right pose puts its small faces —
    // reveals, strips — where the design has them.
    let mut ranked: Vec<((usize, f64), Isometry3<f64>)> = Vec::new();
    for init in candidates.iter().take(3) {
        let t = settle(mid, target, tree, *init, opts);
        let (fit, _) = inlier_stats(&mid.p, &mid.n, &mid.signed, target, tree, &t, &tight_gate);
        let support = surface_support(mid, target, tree, &t, &tight_gate);
        ranked.push(((support, fit), t));
    }
    // Stable: among equal keys the better coarse candidate stays first.
    ranked.sort_by(|a, b| b.0 .0.cmp(&a.0 .0).then(b.0 .1.total_cmp(&a.0 .1)));
    let top = ranked.first().map_or(0, |r| r.0 .0);
    let mut starts: Vec<Isometry3<f64>> = Vec::new();
    for (key, t) in &ranked {
        let first = starts.is_empty();
        if !first && key.0 * TIED_SUPPORT_DEN < top * TIED_SUPPORT_NUM {
            continue;
        }
        if starts.iter().any(|o| same_pose(o, t)) {
            continue;
        }
        starts.push(*t);
    }
    if starts.is_empty() {
        starts.push(Isometry3::identity());
    }
    starts
}

/// A refined candidate is tied with the best when it supports at least this share of the
/// best's surfaces (numerator / denominator). A wrong turn of a building whose asymmetric
/// features were built as designed supports three quarters of them or fewer.
const TIED_SUPPORT_NUM: usize = 9;
const TIED_SUPPORT_DEN: usize = 10;

/// Two poses within 1° and 5 cm are one.
fn same_pose(a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
    a.rotation.angle_to(&b.rotation) < 1f64.to_radians()
        && (a.translation.vector - b.translation.vector).norm() < 0.05
}

/// Scan points used by one registration step, with normals and whether each normal's sign is
/// known (then it points to the open side).
#[derive(Default)]
struct Samples {
    p: Vec<Point3<f64>>,
    n: Vec<Vector3<f64>>,
    signed: Vec<bool>,
}

/// Thickest element whose far face tells a point's open side, m.
const FACING_REACH: f64 = 0.6;

/// Tries every yaw × translation hypothesis with a short wide ICP on a small subsample and
/// returns the best by (inlier fraction, then lower rmse), with the number tried.
fn coarse_search(
    hist: &Samples,
    cs: &Samples,
    target: &Target,
    tree: &Knn,
    opts: &RegisterOptions,
) -> (Vec<Isometry3<f64>>, usize) {
    let level = coarse::level_rotation(&hist.n);
    let lev_n: Vec<Vector3<f64>> = hist.n.iter().map(|n| level * n).collect();
    let wide = IcpParams {
        max_iterations: 15,
        scale_start: 0.4,
        scale_floor: 0.03,
        scale_decay: 0.75,
        search_slack: 0.05,
        ..IcpParams::default()
    };
    let gate = Gate {
        dist: opts.score_distance,
        slack: 0.03,
        angle_deg: opts.score_angle_deg,
    };
    let mut scored: Vec<(f64, f64, Isometry3<f64>)> = Vec::new();
    let mut tried = 0;
    for theta in coarse::yaw_candidates(&lev_n, target) {
        let rot = coarse::yaw(theta) * level;
        let rp: Vec<Point3<f64>> = hist.p.iter().map(|p| rot * p).collect();
        let rn: Vec<Vector3<f64>> = hist.n.iter().map(|n| rot * n).collect();
        let k = opts.offsets_per_axis.max(1);
        // Plane-offset candidates along one axis; no peak means no shift along it.
        let offsets = |axis: Vector3<f64>, keep: usize, share: f64| {
            let v = coarse::axis_offsets(&rp, &rn, target, &axis, opts.offset_bin, keep, share);
            if v.is_empty() {
                vec![0.0]
            } else {
                v
            }
        };
        let (dx, dy, dz) = (
            offsets(Vector3::x(), k, opts.peak_share),
            offsets(Vector3::y(), k, opts.peak_share),
            offsets(
                Vector3::z(),
                opts.vertical_offsets.max(1),
                opts.vertical_peak_share,
            ),
        );
        let combos: Vec<(f64, f64, f64)> = dx
            .iter()
            .flat_map(|&x| dy.iter().map(move |&y| (x, y)))
            .flat_map(|(x, y)| dz.iter().map(move |&z| (x, y, z)))
            .collect();
        for (x, y, z) in combos {
            let init = Isometry3::from_parts(Translation3::new(x, y, z), rot);
            let r = icp(&cs.p, &cs.n, &cs.signed, target, tree, init, &wide);
            let (fit, rmse) =
                inlier_stats(&cs.p, &cs.n, &cs.signed, target, tree, &r.transform, &gate);
            tried += 1;
            scored.push((fit, rmse, r.transform));
        }
    }
    // Best first (inlier fraction, then rmse); candidates that converged to the same pose
    // (within 1° and 5 cm) count once.
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.total_cmp(&b.1)));
    let mut out: Vec<Isometry3<f64>> = Vec::new();
    for (_, _, t) in scored {
        if !out.iter().any(|o| same_pose(o, &t)) {
            out.push(t);
        }
    }
    (out, tried)
}

/// Number of design surfaces that at least three scan points land on within `gate`.
fn surface_support(
    s: &Samples,
    target: &Target,
    tree: &Knn,
    t: &Isometry3<f64>,
    gate: &Gate,
) -> usize {
    let cos_min = gate.angle_deg.to_radians().cos();
    let mut hits: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    for ((p, sn), &signed) in s.p.iter().zip(&s.n).zip(&s.signed) {
        let x = t * p;
        if let Some((r, j)) = correspond(
            tree,
            target,
            &x,
            &(t.rotation * sn),
            signed,
            gate.dist + gate.slack,
            cos_min,
        ) {
            if r.abs() <= gate.dist {
                if let Some(&sid) = target.surface.get(j) {
                    *hits.entry(sid).or_default() += 1;
                }
            }
        }
    }
    hits.values().filter(|&&c| c >= 3).count()
}

#[cfg(test)]
mod tests;
