//! Settling a fine fit onto the faces that did not move: per design axis, a move to the
//! dominant residual mode (the ground floor's for the vertical), then a tight ICP.

use super::icp::{correspond, icp, IcpParams};
use super::{RegisterOptions, Samples, Target};
use crate::geom::{faces_up, Isometry3, Point3, Translation3, Vector3};
use crate::spatial::{CellGrid, Knn};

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
pub(super) fn tight_params(fine: &IcpParams) -> IcpParams {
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
pub(super) fn settle(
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
