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
pub mod target;

pub use pose::best_pose;
pub use target::{sample_surfaces, Target};

use crate::clean::normals::estimate_normals;
use crate::cloud::PointCloud;
use crate::geom::{faces_up, iso_to_rows, Isometry3, Point3, Translation3, Vector3};
use crate::spatial::{CellGrid, Knn, Occupancy};
use crate::{Error, Result};
use icp::{correspond, icp, inlier_stats, Gate, IcpParams};
use serde::{Serialize, Serializer};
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
    /// Translation hypotheses kept per horizontal axis.
    pub offsets_per_axis: usize,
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
    let normals = if scan.normals.len() == scan.len() {
        scan.normals.clone()
    } else {
        estimate_normals(&scan.positions, opts.normal_k).normals
    };
    // A thin slab's ceiling below and floor above are parallel and a thickness apart: without
    // the sign of the normal the ceiling pairs with the design's floor above it. Where the
    // scan shows which side of a point is open, its normal points there (as design normals do).
    let occ = Occupancy::of_points(&scan.positions, &normals, opts.facing_cell);
    let pick = |idx: &[usize]| -> Samples {
        let mut out = Samples::default();
        for &i in idx {
            let (p, n) = (scan.positions[i], normals[i]);
            let side = occ.open_side(std::slice::from_ref(&p), &n, FACING_REACH);
            out.p.push(p);
            out.n.push(n * side.unwrap_or(1.0));
            out.signed.push(side.is_some());
        }
        out
    };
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
        let t = settle(&mid, target, &tree, *init, opts);
        let (fit, _) = inlier_stats(&mid.p, &mid.n, &mid.signed, target, &tree, &t, &tight_gate);
        let support = surface_support(&mid, target, &tree, &t, &tight_gate);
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
        let offsets = |axis: Vector3<f64>, keep: usize| {
            let v = coarse::axis_offsets(&rp, &rn, target, &axis, opts.offset_bin, keep);
            if v.is_empty() {
                vec![0.0]
            } else {
                v
            }
        };
        let (dx, dy, dz) = (
            offsets(Vector3::x(), k),
            offsets(Vector3::y(), k),
            offsets(Vector3::z(), 1),
        );
        for &x in &dx {
            for &y in &dy {
                let init = Isometry3::from_parts(Translation3::new(x, y, dz[0]), rot);
                let r = icp(&cs.p, &cs.n, &cs.signed, target, tree, init, &wide);
                let (fit, rmse) =
                    inlier_stats(&cs.p, &cs.n, &cs.signed, target, tree, &r.transform, &gate);
                tried += 1;
                scored.push((fit, rmse, r.transform));
            }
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

/// Centre of the fullest three-bin window of a residual histogram over ±`range` (ties to the
/// middle), or 0 when it lies within two bins of zero: no move.
fn histogram_mode(hist: &[usize], range: f64) -> f64 {
    let nb = hist.len();
    let win = |b: usize| {
        hist[b.saturating_sub(1)..(b + 2).min(nb)]
            .iter()
            .sum::<usize>()
    };
    let Some(peak) = (0..nb).max_by_key(|&b| (win(b), usize::MAX - b.abs_diff(nb / 2))) else {
        return 0.0;
    };
    let d = -range + (peak as f64 + 0.5) * SETTLE_BIN;
    if d.abs() > 2.0 * SETTLE_BIN {
        d
    } else {
        0.0
    }
}

/// Bin of the residual histograms of [`settle`], m.
const SETTLE_BIN: f64 = 0.005;

/// Fewest ground-floor samples that fix the vertical mode on their own.
const GROUND_SAMPLES: usize = 50;

/// The ground floor's upward design faces as a plan grid of their heights: the upward faces
/// within 30 cm of the level below which 5 % of all upward-facing design samples lie (so a
/// stray footing face cannot set it).
struct Ground {
    z: CellGrid<2, f64>,
}

impl Ground {
    fn of(target: &Target) -> Option<Ground> {
        const CELL: f64 = 0.1;
        let up: Vec<&Point3<f64>> = target
            .points
            .iter()
            .zip(&target.normals)
            .filter(|(_, n)| faces_up(n))
            .map(|(p, _)| p)
            .collect();
        let mut z: Vec<f64> = up.iter().map(|p| p.z).collect();
        if z.is_empty() {
            return None;
        }
        let k = z.len() / 20;
        let (_, low, _) = z.select_nth_unstable_by(k, f64::total_cmp);
        let top = *low + 0.3;
        let mut grid = CellGrid::new(CELL);
        for p in up.into_iter().filter(|p| p.z <= top) {
            let c = grid.entry(grid.key([p.x, p.y])).or_insert(p.z);
            *c = c.min(p.z);
        }
        Some(Ground { z: grid })
    }

    /// Design height of the ground floor under `p`, if any.
    fn level(&self, p: &Point3<f64>) -> Option<f64> {
        self.z.get(&self.z.key([p.x, p.y])).copied()
    }
}

/// ICP settings for the last, tight stage: the scale starts at a few centimetres and only
/// shrinks, so faces built elsewhere keep zero weight.
fn tight_params(fine: &IcpParams) -> IcpParams {
    IcpParams {
        scale_start: 0.03,
        scale_decay: 0.8,
        ..*fine
    }
}

/// Fine ICP from `init`, then a move to the dominant mode of the residuals along each design
/// axis, then a tight ICP.
///
/// A building that grew (a wall 6 cm further out, walls 15 cm taller) leaves the robust scale
/// wide enough to hold both the unchanged and the moved faces, and ICP settles half-way between
/// them, a few centimetres off everything. Per axis, the displacements of the points whose
/// normals face that axis then form two peaks; moving onto the larger one and refitting with a
/// tight scale aligns the scan on the faces that did not move.
fn settle(
    s: &Samples,
    target: &Target,
    tree: &Knn,
    init: Isometry3<f64>,
    opts: &RegisterOptions,
) -> Isometry3<f64> {
    const RANGE: f64 = 0.15;
    const BIN: f64 = SETTLE_BIN;
    let t = icp(&s.p, &s.n, &s.signed, target, tree, init, &opts.fine).transform;
    let cos_min = opts.fine.max_normal_angle_deg.to_radians().cos();
    // The ground floor may sit a whole storey's growth below the floors that won the fine fit.
    const GROUND_RANGE: f64 = 0.4;
    // Vertically a building is set out from its ground floor: when storeys grew, the floors
    // above rose with them and may outweigh it, so the vertical mode is read off the ground
    // floor under each point when enough of it was seen: against the floor, not the nearest
    // design face (a floor 15 cm low is nearer the slab's underside than its top), and never
    // from a face known to look down.
    let ground = Ground::of(target).map(|g| {
        let mut hist = vec![0usize; (2.0 * GROUND_RANGE / BIN) as usize];
        for ((p, sn), &signed) in s.p.iter().zip(&s.n).zip(&s.signed) {
            let (x, nz) = (t * p, (t.rotation * sn).z);
            if nz.abs() < 0.95 || (signed && nz < 0.0) {
                continue;
            }
            if let Some(d) = g
                .level(&x)
                .map(|z| x.z - z)
                .filter(|d| d.abs() < GROUND_RANGE)
            {
                let b = (((d + GROUND_RANGE) / BIN) as usize).min(hist.len() - 1);
                hist[b] += 1;
            }
        }
        hist
    });
    let mut shift = Vector3::zeros();
    for axis in [Vector3::x(), Vector3::y(), Vector3::z()] {
        if axis.z > 0.5 {
            if let Some(h) = ground
                .as_ref()
                .filter(|h| h.iter().sum::<usize>() >= GROUND_SAMPLES)
            {
                shift -= axis * histogram_mode(h, GROUND_RANGE);
                continue;
            }
        }
        let mut hist = vec![0usize; (2.0 * RANGE / BIN) as usize];
        for ((p, sn), &signed) in s.p.iter().zip(&s.n).zip(&s.signed) {
            let x = t * p;
            let Some((r, j)) =
                correspond(tree, target, &x, &(t.rotation * sn), signed, RANGE, cos_min)
            else {
                continue;
            };
            let Some(nq) = target.normals.get(j) else {
                continue;
            };
            let c = nq.dot(&axis);
            if c.abs() < 0.95 || r.abs() >= RANGE {
                continue;
            }
            let d = r * c.signum();
            let b = (((d + RANGE) / BIN) as usize).min(hist.len() - 1);
            hist[b] += 1;
        }
        shift -= axis * histogram_mode(&hist, RANGE);
    }
    let moved = Translation3::from(shift) * t;
    icp(
        &s.p,
        &s.n,
        &s.signed,
        target,
        tree,
        moved,
        &tight_params(&opts.fine),
    )
    .transform
}

#[cfg(test)]
mod tests {
    use super::target::tests::rect;
    use super::*;
    use crate::design::Surface;
    use crate::geom::UnitQuaternion;
    use proptest::prelude::*;
    use rand::{rngs::SmallRng, Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    /// A closed axis-aligned box's six faces, outward normals (design surfaces).
    fn box_faces(id: &str, lo: [f64; 3], hi: [f64; 3], skip_bottom_top: bool) -> Vec<Surface> {
        let [x0, y0, z0] = lo;
        let [x1, y1, z1] = hi;
        let (dx, dy, dz) = (
            Vector3::new(x1 - x0, 0.0, 0.0),
            Vector3::new(0.0, y1 - y0, 0.0),
            Vector3::new(0.0, 0.0, z1 - z0),
        );
        let mut v = vec![
            rect(id, Point3::new(x0, y0, z0), dy, dz, -Vector3::x()),
            rect(id, Point3::new(x1, y0, z0), dy, dz, Vector3::x()),
            rect(id, Point3::new(x0, y0, z0), dx, dz, -Vector3::y()),
            rect(id, Point3::new(x0, y1, z0), dx, dz, Vector3::y()),
        ];
        if !skip_bottom_top {
            v.push(rect(id, Point3::new(x0, y0, z0), dx, dy, -Vector3::z()));
            v.push(rect(id, Point3::new(x0, y0, z1), dx, dy, Vector3::z()));
        }
        v
    }

    /// The design: a 5.5 x 7 x 3 m room (inner faces, 0.2 m walls with outer faces), its floor
    /// and two columns placed off-centre so that no rotation maps the room onto itself.
    fn design() -> Vec<Surface> {
        let mut s = vec![
            rect(
                "floor",
                Point3::new(0.0, 0.0, 0.0),
                Vector3::new(5.5, 0.0, 0.0),
                Vector3::new(0.0, 7.0, 0.0),
                Vector3::z(),
            ),
            rect(
                "w_w",
                Point3::new(0.0, 0.0, 0.0),
                Vector3::new(0.0, 7.0, 0.0),
                Vector3::new(0.0, 0.0, 3.0),
                Vector3::x(),
            ),
            rect(
                "w_e",
                Point3::new(5.5, 0.0, 0.0),
                Vector3::new(0.0, 7.0, 0.0),
                Vector3::new(0.0, 0.0, 3.0),
                -Vector3::x(),
            ),
            rect(
                "w_s",
                Point3::new(0.0, 0.0, 0.0),
                Vector3::new(5.5, 0.0, 0.0),
                Vector3::new(0.0, 0.0, 3.0),
                Vector3::y(),
            ),
            rect(
                "w_n",
                Point3::new(0.0, 7.0, 0.0),
                Vector3::new(5.5, 0.0, 0.0),
                Vector3::new(0.0, 0.0, 3.0),
                -Vector3::y(),
            ),
        ];
        s.extend(box_faces("outer", [-0.2, -0.2, 0.0], [5.7, 7.2, 3.0], true));
        s.extend(box_faces("c1", [1.2, 2.0, 0.0], [1.5, 2.3, 3.0], true));
        s.extend(box_faces("c2", [3.9, 5.0, 0.0], [4.2, 5.3, 3.0], true));
        s
    }

    /// How the as-built differs from the design.
    struct Variant {
        /// The east wall's inner face is built this far east.
        east_off: f64,
        /// The north wall (inner and outer face) is built this far north: a longer building.
        north_longer: f64,
        /// A ground ring around the building at this height (not part of the design).
        ground_z: Option<f64>,
    }

    /// A scan of the as-built in design coordinates: the visible inner faces, floor, columns and
    /// the west, south and north outer faces, 3 mm noise, 1 % outliers, a clutter box, and the east wall BUILT
    /// 0.25 m off (the alignment must ignore it).
    fn as_built_scan(n: usize, seed: u64) -> Vec<Point3<f64>> {
        as_built_variant(
            n,
            seed,
            &Variant {
                east_off: 0.25,
                north_longer: 0.0,
                ground_z: None,
            },
        )
    }

    fn as_built_variant(n: usize, seed: u64, var: &Variant) -> Vec<Point3<f64>> {
        let mut surfaces = design();
        surfaces.retain(|s| {
            !(s.id == "outer" && s.frame.normal.y.abs() < 0.5 && s.frame.normal.x > -0.5)
        });
        for s in surfaces.iter_mut() {
            if s.id == "w_e" {
                s.frame.origin.x += var.east_off;
            }
            if s.id == "w_n" || (s.id == "outer" && s.frame.normal.y > 0.5) {
                s.frame.origin.y += var.north_longer;
            }
        }
        if let Some(z) = var.ground_z {
            let mut g = rect(
                "ground",
                Point3::new(-3.0, -3.0, z),
                Vector3::new(11.5, 0.0, 0.0),
                Vector3::new(0.0, 13.2, 0.0),
                Vector3::z(),
            );
            let hole = [[-0.2, -0.2], [-0.2, 7.2], [5.7, 7.2], [5.7, -0.2]];
            g.rings.push(
                hole.iter()
                    .map(|&[x, y]| g.frame.to_2d(&Point3::new(x, y, z)))
                    .collect(),
            );
            g.area -= 5.9 * 7.4;
            surfaces.push(g);
        }
        surfaces.extend(box_faces(
            "clutter",
            [2.5, 0.5, 0.0],
            [3.3, 1.1, 0.7],
            false,
        ));
        points_on(&surfaces, n, seed)
    }

    /// `n` points on the surfaces (by area; 3 mm noise along the normal) and 1 % outliers.
    fn points_on(surfaces: &[Surface], n: usize, seed: u64) -> Vec<Point3<f64>> {
        let total: f64 = surfaces.iter().map(|s| s.area).sum();
        let mut rng = SmallRng::seed_from_u64(seed);
        let noise = Normal::new(0.0, 0.003).unwrap();
        let mut pts = Vec::with_capacity(n);
        for s in surfaces {
            let m = (s.area / total * n as f64 * 0.99) as usize;
            let [[u0, u1], [v0, v1]] = s.extent;
            for _ in 0..m {
                let q =
                    crate::geom::Point2::new(rng.random_range(u0..u1), rng.random_range(v0..v1));
                let p = s.frame.to_3d(&q) + s.frame.normal.into_inner() * noise.sample(&mut rng);
                pts.push(p);
            }
        }
        for _ in 0..n / 100 {
            pts.push(Point3::new(
                rng.random_range(-1.0..7.0),
                rng.random_range(-1.0..8.0),
                rng.random_range(0.0..3.5),
            ));
        }
        pts
    }

    /// `world = g · design`; returns the scan cloud (local frame) for the pose `g`.
    fn scan_at(g: &Isometry3<f64>, n: usize, seed: u64) -> PointCloud {
        cloud_of(g, &as_built_scan(n, seed))
    }

    fn cloud_of(g: &Isometry3<f64>, pts: &[Point3<f64>]) -> PointCloud {
        let world: Vec<Point3<f64>> = pts.iter().map(|p| g * p).collect();
        let origin = world[0].coords;
        let frame = crate::cloud::LocalFrame { origin };
        PointCloud {
            frame,
            positions: world.iter().map(|p| frame.to_local(p)).collect(),
            normals: Vec::new(),
        }
    }

    /// (rotation error °, worst displacement over the building's corners, m).
    fn errors(r: &Registration, g: &Isometry3<f64>) -> (f64, f64) {
        let truth = g.inverse();
        let rot = (r.transform.rotation * truth.rotation.inverse())
            .angle()
            .to_degrees();
        let mut worst: f64 = 0.0;
        for &x in &[-0.2, 5.7] {
            for &y in &[-0.2, 7.2] {
                for &z in &[0.0, 3.0] {
                    let w = g * Point3::new(x, y, z);
                    worst = worst.max((r.transform * w - truth * w).norm());
                }
            }
        }
        (rot, worst)
    }

    fn pose(yaw_deg: f64, tilt_x_deg: f64, tilt_y_deg: f64, t: Vector3<f64>) -> Isometry3<f64> {
        let q = UnitQuaternion::from_euler_angles(
            tilt_x_deg.to_radians(),
            tilt_y_deg.to_radians(),
            yaw_deg.to_radians(),
        );
        Isometry3::from_parts(Translation3::from(t), q)
    }

    fn check(g: Isometry3<f64>, seed: u64) -> (f64, f64, Registration) {
        let target = sample_surfaces(&design(), 0.03);
        let scan = scan_at(&g, 30_000, seed);
        let r = register(&scan, &target, &RegisterOptions::default()).unwrap();
        let (e_rot, e_t) = errors(&r, &g);
        eprintln!(
            "pose {g:?}: rot {e_rot:.4}° trans {:.2} mm rmse {:.2} mm fitness {:.3} it {} cand {}",
            e_t * 1e3,
            r.rmse_m * 1e3,
            r.fitness,
            r.iterations,
            r.candidates_tried
        );
        (e_rot, e_t, r)
    }

    #[test]
    fn a_building_the_same_turned_half_round_keeps_both_poses() {
        // The second column at the first one's half-turn image: the room maps onto itself
        // turned 180° about its centre, so the points cannot choose and both poses go on.
        let mut surfaces = design();
        surfaces.retain(|s| s.id != "c2");
        surfaces.extend(box_faces("c2", [4.0, 4.7, 0.0], [4.3, 5.0, 3.0], true));
        let target = sample_surfaces(&surfaces, 0.03);
        let g = pose(63.0, 0.4, -0.3, Vector3::new(120.0, -45.0, 3.0));
        let scan = cloud_of(&g, &points_on(&surfaces, 30_000, 5));
        let regs = register_candidates(&scan, &target, &RegisterOptions::default()).unwrap();
        let turns: Vec<f64> = regs.iter().map(|r| errors(r, &g).0).collect();
        assert!(regs.len() >= 2, "{turns:?}");
        assert!(turns.iter().any(|&e| e <= 0.05), "{turns:?}");
        assert!(
            turns.iter().any(|&e| (e - 180.0).abs() <= 0.05),
            "{turns:?}"
        );
    }

    #[test]
    fn recovers_georeferenced_pose_despite_wall_built_elsewhere() {
        let g = pose(137.0, 1.2, -0.8, Vector3::new(5.0e5, 5.0e6, 212.0));
        let (e_rot, e_t, r) = check(g, 11);
        assert!(e_rot <= 0.05, "rotation error {e_rot}°");
        assert!(e_t <= 0.005, "translation error {e_t} m");
        assert!(r.rmse_m < 0.006 && r.fitness > 0.7, "{r:?}");
    }

    #[test]
    fn longer_building_and_ground_ring_do_not_drag_the_alignment() {
        let g = pose(251.0, -1.5, 1.9, Vector3::new(4.3e5, 5.2e6, -31.0));
        let target = sample_surfaces(&design(), 0.03);
        let var = Variant {
            east_off: 0.0,
            north_longer: 0.35,
            ground_z: Some(-0.12),
        };
        let scan = cloud_of(&g, &as_built_variant(40_000, 77, &var));
        let r = register(&scan, &target, &RegisterOptions::default()).unwrap();
        let (e_rot, e_t) = errors(&r, &g);
        eprintln!("longer+ground: rot {e_rot:.4}° trans {:.2} mm rmse {:.2} mm fitness {:.3} it {} cand {}", e_t * 1e3, r.rmse_m * 1e3, r.fitness, r.iterations, r.candidates_tried);
        assert!(e_rot <= 0.05, "rotation error {e_rot}°");
        assert!(e_t <= 0.005, "translation error {e_t} m");
    }

    /// Points on `surfaces` (uniform by area, 3 mm noise along the normal).
    fn sample_on(surfaces: &[Surface], n: usize, seed: u64) -> Vec<Point3<f64>> {
        let total: f64 = surfaces.iter().map(|s| s.area).sum();
        let mut rng = SmallRng::seed_from_u64(seed);
        let noise = Normal::new(0.0, 0.003).unwrap();
        let mut pts = Vec::with_capacity(n);
        for s in surfaces {
            let [[u0, u1], [v0, v1]] = s.extent;
            for _ in 0..(s.area / total * n as f64) as usize {
                let q =
                    crate::geom::Point2::new(rng.random_range(u0..u1), rng.random_range(v0..v1));
                pts.push(s.frame.to_3d(&q) + s.frame.normal.into_inner() * noise.sample(&mut rng));
            }
        }
        pts
    }

    #[test]
    fn a_taller_ground_storey_leaves_the_scan_on_the_ground_floor() {
        // Two storeys: the slab between them is seen from below (ceiling) and above (upper
        // floor). As built the ground storey is 15 cm taller, so the whole slab stands 15 cm
        // high and its faces outweigh the ground floor. Without normal signs the ceiling pairs
        // with the design's upper floor 5 cm away and the fit settles between storeys.
        let slab = |id: &str, z0: f64| {
            vec![
                rect(
                    id,
                    Point3::new(-0.2, -0.2, z0),
                    Vector3::new(0.0, 7.4, 0.0),
                    Vector3::new(5.9, 0.0, 0.0),
                    -Vector3::z(),
                ),
                rect(
                    id,
                    Point3::new(-0.2, -0.2, z0 + 0.2),
                    Vector3::new(5.9, 0.0, 0.0),
                    Vector3::new(0.0, 7.4, 0.0),
                    Vector3::z(),
                ),
            ]
        };
        let mut design_s = design();
        design_s.extend(slab("s2", 3.0));
        design_s.push(rect(
            "s1",
            Point3::new(-0.2, -0.2, -0.2),
            Vector3::new(0.0, 7.4, 0.0),
            Vector3::new(5.9, 0.0, 0.0),
            -Vector3::z(),
        ));
        let mut built: Vec<Surface> = design()
            .into_iter()
            .filter(|s| s.id != "outer" || s.frame.normal.z.abs() > 0.5 || s.frame.normal.x < -0.5)
            .collect();
        built.extend(slab("s2", 3.15));
        let g = pose(30.0, 0.0, 0.0, Vector3::new(412_345.6, 5_012_345.7, 87.0));
        let cloud = cloud_of(&g, &sample_on(&built, 60_000, 5));
        let target = sample_surfaces(&design_s, 0.02);
        // 60 k points leave 6 cm between points: the occupancy cell follows the spacing.
        let opts = RegisterOptions {
            facing_cell: 0.15,
            ..Default::default()
        };
        let r = register(&cloud, &target, &opts).unwrap();
        let (e_rot, e_t) = errors(&r, &g);
        assert!(e_rot < 0.05 && e_t < 0.005, "rot {e_rot}° trans {e_t} m");
    }

    #[test]
    fn a_scan_in_design_coordinates_is_refined_not_searched() {
        // Surveyed on the design's control: off by centimetres and a fraction of a degree.
        let g = pose(0.8, 0.1, -0.1, Vector3::new(0.04, -0.03, 0.01));
        let cloud = scan_at(&g, 60_000, 41);
        let target = sample_surfaces(&design(), 0.03);
        let opts = RegisterOptions {
            search_pose: false,
            ..Default::default()
        };
        let r = register(&cloud, &target, &opts).unwrap();
        let (e_rot, e_t) = errors(&r, &g);
        assert!(e_rot < 0.05 && e_t < 0.005, "rot {e_rot}° trans {e_t} m");
        assert_eq!(r.candidates_tried, 1);
    }

    #[test]
    fn coarse_to_fine_icp_lands_where_plain_icp_does() {
        // Two scans of the same as-built, one as the target (with PCA normals), one moved by
        // a small pose: the pyramid's levels must not cost precision.
        let tgt_pts = as_built_scan(40_000, 31);
        let normals = estimate_normals(&tgt_pts, 16).normals;
        let target = Target {
            normals: normals
                .iter()
                .map(|n| crate::geom::UnitVector3::new_normalize(*n))
                .collect(),
            surface: vec![0; tgt_pts.len()],
            points: tgt_pts,
        };
        let tree = Knn::new(&target.points);
        let g = pose(1.5, 0.3, -0.2, Vector3::new(0.05, -0.04, 0.02));
        let src: Vec<Point3<f64>> = as_built_scan(40_000, 32).iter().map(|p| g * p).collect();
        let params = IcpParams::default();
        let plain = icp(
            &src,
            &[],
            &[],
            &target,
            &tree,
            Isometry3::identity(),
            &params,
        );
        let pyramid = icp::icp_multires(
            &src,
            &[],
            &[],
            &target,
            &tree,
            Isometry3::identity(),
            &params,
            5_000,
        );
        let truth = g.inverse();
        for r in [&plain, &pyramid] {
            let rot = (r.transform.rotation * truth.rotation.inverse())
                .angle()
                .to_degrees();
            let tr = (r.transform.translation.vector - truth.translation.vector).norm();
            assert!(rot < 0.01 && tr < 0.001, "rot {rot}° trans {tr} m");
        }
        let d = plain.transform.inverse() * pyramid.transform;
        assert!(d.translation.vector.norm() < 2e-4 && d.rotation.angle() < 2e-5);
    }

    #[test]
    fn bad_input_is_an_error() {
        let target = sample_surfaces(&design(), 0.1);
        let empty = PointCloud::default();
        assert!(register(&empty, &target, &RegisterOptions::default()).is_err());
        let few = PointCloud {
            positions: vec![Point3::origin(); 9],
            ..Default::default()
        };
        assert!(register(&few, &target, &RegisterOptions::default()).is_err());
        let nan = PointCloud {
            positions: vec![Point3::new(f64::NAN, 0.0, 0.0); 20],
            ..Default::default()
        };
        assert!(register(&nan, &target, &RegisterOptions::default()).is_err());
        let fine = scan_at(&Isometry3::identity(), 2000, 1);
        assert!(register(&fine, &Target::default(), &RegisterOptions::default()).is_err());
    }

    #[test]
    fn result_is_identical_for_any_thread_count() {
        let g = pose(33.0, 0.5, 0.3, Vector3::new(12.0, -40.0, 3.0));
        let target = sample_surfaces(&design(), 0.05);
        let scan = scan_at(&g, 8000, 5);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| register(&scan, &target, &RegisterOptions::default()).unwrap())
        };
        let (a, b) = (run(1), run(3));
        assert_eq!(a.transform, b.transform);
        assert_eq!(a.rmse_m.to_bits(), b.rmse_m.to_bits());
        assert_eq!(a.fitness.to_bits(), b.fitness.to_bits());
        let json = serde_json::to_value(a).unwrap();
        assert_eq!(json["transform"].as_array().map(|r| r.len()), Some(4));
        assert!(json["rmse_m"].as_f64().unwrap() > 0.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 4, ..ProptestConfig::default() })]
        #[test]
        fn recovers_random_poses(yaw in 0.0f64..360.0, tx in -2.0f64..2.0, ty in -2.0f64..2.0,
                                 x in -1e3f64..1e3, y in -1e3f64..1e3, z in -50.0f64..50.0, seed in 0u64..1000) {
            let g = pose(yaw, tx, ty, Vector3::new(x, y, z));
            let (e_rot, e_t, _) = check(g, seed);
            prop_assert!(e_rot <= 0.05, "rotation error {}°", e_rot);
            prop_assert!(e_t <= 0.005, "translation error {} m", e_t);
        }
    }
}
