//! Scores a report against the generator's truth: the acceptance figures of the check.

use super::Truth;
use nalgebra::{Matrix4, Point3};
use plumb::report::{Report, Status};
use serde::Serialize;

/// How a report compares with the truth.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    /// Design surfaces in the report and in the truth.
    pub surfaces: [usize; 2],
    /// Truth surfaces with no report surface of the same element, normal and centroid.
    pub unpaired: Vec<String>,
    /// Rotation error of the registration against the truth pose, degrees.
    pub rotation_err_deg: f64,
    /// Largest displacement of the design's bounding-box corners by the registration error, m.
    pub translation_err_m: f64,
    /// Surfaces with more than half their area visible in the scan.
    pub visible: usize,
    /// Of those, matched.
    pub matched_visible: usize,
    /// Visible surfaces left unmatched.
    pub missed_matches: Vec<String>,
    /// Exterior out-of-limits: report, truth (over surfaces that were built).
    pub exterior_out_of_limits: [usize; 2],
    /// Interior out-of-limits: report, truth.
    pub interior_out_of_limits: [usize; 2],
    /// Report says out of limits, truth says within (foul 0).
    pub false_alarms: Vec<String>,
    /// Truth out of limits by at least 1 cm beyond a limit, visible, but not reported out of limits.
    pub misses: Vec<String>,
    /// Truth out of limits and visible, reported undecidable or insufficient coverage.
    pub abstained: Vec<String>,
    /// Mean |built − true built| over measured sides of surfaces with coverage ≥ 0.5, m.
    pub mean_dim_err_m: f64,
    /// Largest such error, m, and where.
    pub max_dim_err: (f64, String),
    /// Sides compared for the figures above.
    pub sides_compared: usize,
    /// Report's and truth's `compliant`.
    pub compliant: [bool; 2],
    /// The report's verdict.
    pub verdict: plumb::judge::CheckVerdict,
}

impl Evaluation {
    /// Recall of matching over visible surfaces.
    pub fn recall(&self) -> f64 {
        if self.visible == 0 {
            1.0
        } else {
            self.matched_visible as f64 / self.visible as f64
        }
    }

    /// The report's verdict is the truth's: compliant when the truth is, proven out of limits
    /// when it is not (inconclusive agrees with neither).
    pub fn verdict_agrees(&self) -> bool {
        use plumb::judge::CheckVerdict::*;
        self.verdict
            == if self.compliant[1] {
                Compliant
            } else {
                OutOfLimits
            }
    }
}

fn mat(rows: &[[f64; 4]; 4]) -> Matrix4<f64> {
    Matrix4::from_fn(|i, j| rows[i][j])
}

/// Pairs report surfaces with truth surfaces (same element, normal within 2.6°, centroid within
/// 1 mm) and computes the acceptance figures.
pub fn evaluate(report: &Report, truth: &Truth) -> Evaluation {
    let pair = pair_surfaces(report, truth);
    let unpaired = truth
        .surfaces
        .iter()
        .zip(&pair)
        .filter(|(_, p)| p.is_none())
        .map(|(t, _)| t.id.clone())
        .collect();
    let (rot, tr) = registration_error(report, truth);
    let mut ev = Evaluation {
        surfaces: [report.surfaces.len(), truth.surfaces.len()],
        unpaired,
        rotation_err_deg: rot,
        translation_err_m: tr,
        visible: 0,
        matched_visible: 0,
        missed_matches: vec![],
        exterior_out_of_limits: [report.summary.exterior_out_of_limits, 0],
        interior_out_of_limits: [report.summary.interior_out_of_limits, 0],
        false_alarms: vec![],
        misses: vec![],
        abstained: vec![],
        mean_dim_err_m: 0.0,
        max_dim_err: (0.0, String::new()),
        sides_compared: 0,
        compliant: [report.summary.compliant, truth.summary.compliant],
        verdict: report.summary.verdict,
    };
    score_surfaces(&mut ev, report, truth, &pair);
    ev
}

/// For each truth surface, the report surface paired with it (each report surface used once).
pub fn pair_surfaces(report: &Report, truth: &Truth) -> Vec<Option<usize>> {
    let mut pair: Vec<Option<usize>> = vec![None; truth.surfaces.len()];
    let mut used = vec![false; report.surfaces.len()];
    for (ti, t) in truth.surfaces.iter().enumerate() {
        let best = report
            .surfaces
            .iter()
            .enumerate()
            .filter(|(i, r)| !used[*i] && r.design.element == t.element)
            .filter(|(_, r)| {
                (0..3)
                    .map(|k| r.design.normal[k] * t.normal[k])
                    .sum::<f64>()
                    > 0.999
            })
            .map(|(i, r)| {
                (
                    i,
                    (0..3)
                        .map(|k| (r.design.centroid[k] - t.centroid[k]).powi(2))
                        .sum::<f64>()
                        .sqrt(),
                )
            })
            .filter(|(_, d)| *d < 1e-3)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, _)) = best {
            used[i] = true;
            pair[ti] = Some(i);
        }
    }
    pair
}

/// The registration's rotation error (degrees) and the largest displacement of the design's
/// bounding-box corners (m) against the truth pose; NaN when the truth has no pose.
fn registration_error(report: &Report, truth: &Truth) -> (f64, f64) {
    let (mut rot, mut tr) = (f64::NAN, f64::NAN);
    if let Some(tt) = &truth.scan_to_design {
        let e = mat(&report.registration.transform)
            * mat(tt).try_inverse().unwrap_or_else(Matrix4::identity);
        let r = e.fixed_view::<3, 3>(0, 0);
        // atan2 of the skew and symmetric parts: acos of the trace loses small angles to the
        // report's rounding of the matrix entries.
        let skew = nalgebra::Vector3::new(
            r[(2, 1)] - r[(1, 2)],
            r[(0, 2)] - r[(2, 0)],
            r[(1, 0)] - r[(0, 1)],
        ) * 0.5;
        rot = skew.norm().atan2((r.trace() - 1.0) / 2.0).to_degrees();
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for t in &truth.surfaces {
            for k in 0..3 {
                lo[k] = lo[k].min(t.bbox_min[k]);
                hi[k] = hi[k].max(t.bbox_max[k]);
            }
        }
        tr = 0.0;
        for c in 0..8 {
            let p = Point3::new(
                if c & 1 == 0 { lo[0] } else { hi[0] },
                if c & 2 == 0 { lo[1] } else { hi[1] },
                if c & 4 == 0 { lo[2] } else { hi[2] },
            );
            let q = e.transform_point(&p);
            tr = f64::max(tr, (q - p).norm());
        }
    }
    (rot, tr)
}

/// The per-surface figures: out-of-limits counts of the truth, visibility and matching,
/// false alarms, misses, abstentions, and the built-dimension errors.
fn score_surfaces(ev: &mut Evaluation, report: &Report, truth: &Truth, pair: &[Option<usize>]) {
    let mut err_sum = 0.0;
    for (t, p) in truth.surfaces.iter().zip(pair) {
        let built = t.built_dims.is_some();
        if built && t.foul > 0 {
            match t.zone_kind.as_deref() {
                Some("exterior") => ev.exterior_out_of_limits[1] += 1,
                Some("interior") => ev.interior_out_of_limits[1] += 1,
                _ => {}
            }
        }
        let Some(r) = p.map(|i| &report.surfaces[i]) else {
            continue;
        };
        let visible = built && t.visible_fraction > 0.5;
        if visible {
            ev.visible += 1;
            if r.scan_region.is_some() {
                ev.matched_visible += 1;
            } else {
                ev.missed_matches.push(t.id.clone());
            }
        }
        let out = r.status == Status::OutOfLimits;
        if out && t.foul == 0 {
            ev.false_alarms.push(t.id.clone());
        }
        if visible && t.foul > 0 && !out {
            let clear = t
                .delta
                .is_some_and(|d| (0..2).any(|k| beyond_limit(t.design_dims[k], d[k]) >= 0.01));
            if matches!(r.status, Status::Undecidable | Status::InsufficientCoverage) {
                ev.abstained.push(t.id.clone());
            }
            if clear {
                ev.misses.push(t.id.clone());
            }
        }
        if let (Some(tb), Some(rb), Some(cov)) = (t.built_dims, r.built_dims_m, r.coverage) {
            if cov >= 0.5 {
                for k in 0..2 {
                    if let Some(b) = rb[k] {
                        let e = (b - tb[k]).abs();
                        err_sum += e;
                        ev.sides_compared += 1;
                        if e > ev.max_dim_err.0 {
                            ev.max_dim_err = (e, format!("{}[{k}]", t.id));
                        }
                    }
                }
            }
        }
    }
    if ev.sides_compared > 0 {
        ev.mean_dim_err_m = err_sum / ev.sides_compared as f64;
    }
}

/// How far a deviation lies beyond the nearer of the two greek-nok limits (negative: within).
fn beyond_limit(design: f64, delta: f64) -> f64 {
    // Exceeding either limit is out: the margin counts from the smaller one.
    delta.abs() - 0.10f64.min(0.02 * design)
}
