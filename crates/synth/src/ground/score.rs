//! Scores one report against its case's truth side by side, and sums the scores into the rates
//! the proving ground is judged by.

use super::change::ChangeKind;
use crate::eval::pair_surfaces;
use crate::truth::Truth;
use plumb::judge::{judge_limits, Verdict};
use plumb::report::{Report, Status};
use serde::Serialize;
use std::collections::BTreeMap;

/// A side is clearly within or beyond its tightest limit when it lies at least this far from
/// it, metres: the margin the acceptance figures use (a 1 cm margin is what a check at survey
/// precision must resolve).
pub const CLEAR_MARGIN_M: f64 = 0.01;

/// A surface counts as seen when the stations cover more than this share of it as built.
pub const SEEN_SHARE: f64 = 0.5;

/// What the report says of one side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SideCall {
    /// Within limits beyond the uncertainty.
    Ok,
    /// Out of limits beyond the uncertainty.
    Out,
    /// Measured, within the uncertainty of a limit.
    Undecidable,
    /// Matched but the side has no value (an end unobserved, too little coverage).
    Unmeasured,
    /// The surface was not found.
    NotFound,
}

/// One side of a seen, built surface.
#[derive(Debug, Clone, Serialize)]
pub struct SideScore {
    /// The report's surface id and the side, `element:index[k]` (for `plumb explain`).
    pub id: String,
    /// True |built − design| minus the tightest limit, metres (positive: out of limits).
    pub margin_m: f64,
    /// What the report says.
    pub call: SideCall,
    /// |measured − true built|, metres, when measured.
    pub err_m: Option<f64>,
    /// The stated expanded uncertainty, metres, when measured.
    pub u_m: Option<f64>,
}

/// The score of one case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseScore {
    /// Every side of every seen, built design surface.
    pub sides: Vec<SideScore>,
    /// Built design surfaces whose sides are all within limits.
    pub compliant_surfaces: usize,
    /// Of those, reported out of limits (report ids).
    pub false_out: Vec<String>,
    /// The report's verdict agrees with the truth's (compliant, or out of limits).
    pub verdict_right: bool,
    /// Registration error: rotation, degrees, and the largest bounding-box corner shift, metres.
    pub registration: [f64; 2],
}

/// Scores `report` against `truth`.
pub fn score(report: &Report, truth: &Truth) -> CaseScore {
    let ev = crate::eval::evaluate(report, truth);
    let pair = pair_surfaces(report, truth);
    let mut sides = Vec::new();
    let mut compliant_surfaces = 0;
    let mut false_out = Vec::new();
    for (t, p) in truth.surfaces.iter().zip(&pair) {
        let (Some(tb), Some(r)) = (t.built_dims, p.map(|i| &report.surfaces[i])) else {
            continue;
        };
        if t.foul == 0 {
            compliant_surfaces += 1;
            if r.status == Status::OutOfLimits {
                false_out.push(r.design.id.clone());
            }
        }
        if t.visible_fraction <= SEEN_SHARE || r.status == Status::NotMeasurable {
            continue;
        }
        let Some(limits) = &r.limits_m else { continue };
        for k in 0..2 {
            let tight = limits[k].iter().copied().fold(f64::INFINITY, f64::min);
            let margin = (tb[k] - t.design_dims[k]).abs() - tight;
            let built = r.built_dims_m.and_then(|b| b[k]);
            let u = r.uncertainty_m.map(|u| u[k]);
            let call = match (r.status, built) {
                (Status::NotFound, _) => SideCall::NotFound,
                (_, None) => SideCall::Unmeasured,
                (_, Some(b)) => {
                    match judge_limits(&limits[k], t.design_dims[k], b, u.unwrap_or(0.0)).verdict {
                        Verdict::Ok => SideCall::Ok,
                        Verdict::OutOfLimits => SideCall::Out,
                        Verdict::Undecidable => SideCall::Undecidable,
                    }
                }
            };
            sides.push(SideScore {
                id: format!("{}[{k}]", r.design.id),
                margin_m: margin,
                call,
                err_m: built.map(|b| (b - tb[k]).abs()),
                u_m: built.and(u),
            });
        }
    }
    CaseScore {
        sides,
        compliant_surfaces,
        false_out,
        verdict_right: ev.verdict_agrees(),
        registration: [ev.rotation_err_deg, ev.translation_err_m],
    }
}

/// The rates of a set of cases.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Rates {
    /// Cases.
    pub cases: usize,
    /// Cases whose check failed with an error.
    pub errors: usize,
    /// Cases whose verdict agrees with the truth.
    pub verdicts_right: usize,
    /// Built surfaces within limits, and of those reported out of limits.
    pub compliant_surfaces: [usize; 2],
    /// Clear-margin out-of-limits sides: all, reported out, abstained (undecidable, unmeasured,
    /// not found), called ok.
    pub clear_out: [usize; 4],
    /// Clear-margin sides (either way): all, and of those undecidable or unmeasured.
    pub clear: [usize; 2],
    /// Clear-margin within-limits sides called out.
    pub clear_in_called_out: usize,
    /// Sum of |measured − built| over measured sides, and their count.
    pub err: (f64, usize),
    /// Measured sides whose error exceeds the stated uncertainty.
    pub err_over_u: usize,
    /// Largest rotation error, degrees, and corner shift, metres.
    pub worst_registration: [f64; 2],
}

impl Rates {
    /// Adds a case.
    pub fn add(&mut self, s: &CaseScore) {
        self.cases += 1;
        self.verdicts_right += usize::from(s.verdict_right);
        self.compliant_surfaces[0] += s.compliant_surfaces;
        self.compliant_surfaces[1] += s.false_out.len();
        for side in &s.sides {
            let clear_out = side.margin_m >= CLEAR_MARGIN_M;
            let clear_in = side.margin_m <= -CLEAR_MARGIN_M;
            if clear_out {
                self.clear_out[0] += 1;
                match side.call {
                    SideCall::Out => self.clear_out[1] += 1,
                    SideCall::Ok => self.clear_out[3] += 1,
                    _ => self.clear_out[2] += 1,
                }
            }
            if clear_in && side.call == SideCall::Out {
                self.clear_in_called_out += 1;
            }
            if clear_out || clear_in {
                self.clear[0] += 1;
                if matches!(side.call, SideCall::Undecidable | SideCall::Unmeasured) {
                    self.clear[1] += 1;
                }
            }
            if let Some(e) = side.err_m {
                self.err.0 += e;
                self.err.1 += 1;
                if side.u_m.is_some_and(|u| e > u) {
                    self.err_over_u += 1;
                }
            }
        }
        for k in 0..2 {
            if s.registration[k].is_finite() {
                self.worst_registration[k] = self.worst_registration[k].max(s.registration[k]);
            }
        }
    }

    /// False out-of-limits surfaces per 1,000 compliant surfaces.
    pub fn false_per_1000(&self) -> f64 {
        ratio(self.compliant_surfaces[1], self.compliant_surfaces[0]) * 1000.0
    }

    /// Recall of clear-margin out-of-limits sides (NaN when there are none).
    pub fn recall(&self) -> f64 {
        ratio(self.clear_out[1], self.clear_out[0])
    }

    /// Share of clear-margin sides left undecidable or unmeasured.
    pub fn undecidable_share(&self) -> f64 {
        ratio(self.clear[1], self.clear[0])
    }

    /// Mean built-length error, metres.
    pub fn mae_m(&self) -> f64 {
        ratio_f(self.err.0, self.err.1)
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    ratio_f(a as f64, b)
}

fn ratio_f(a: f64, b: usize) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a / b as f64
    }
}

/// Rates per change kind and over all cases.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Table {
    /// Per change kind.
    pub per_kind: BTreeMap<ChangeKind, Rates>,
    /// Over all cases.
    pub all: Rates,
}

impl Table {
    /// Adds a case of `kind`; `None` for a check that failed.
    pub fn add(&mut self, kind: ChangeKind, s: Option<&CaseScore>) {
        let r = self.per_kind.entry(kind).or_default();
        match s {
            Some(s) => {
                r.add(s);
                self.all.add(s);
            }
            None => {
                r.cases += 1;
                r.errors += 1;
                self.all.cases += 1;
                self.all.errors += 1;
            }
        }
    }

    /// The table as text, one row per change kind and one for all.
    pub fn render(&self) -> String {
        let mut out = format!(
            "{:<16} {:>5} {:>8} {:>9} {:>14} {:>9} {:>9} {:>8} {:>8}\n",
            "change",
            "cases",
            "verdict",
            "false/1k",
            "clear-out",
            "recall",
            "undec",
            "MAE mm",
            "err>U"
        );
        let row = |name: &str, r: &Rates| {
            format!(
                "{:<16} {:>5} {:>8} {:>9.2} {:>14} {:>9.3} {:>9.3} {:>8.2} {:>8}\n",
                name,
                r.cases,
                format!("{}/{}", r.verdicts_right, r.cases - r.errors),
                r.false_per_1000(),
                format!("{}/{}", r.clear_out[1], r.clear_out[0]),
                r.recall(),
                r.undecidable_share(),
                r.mae_m() * 1e3,
                format!("{}/{}", r.err_over_u, r.err.1),
            )
        };
        for (k, r) in &self.per_kind {
            out += &row(k.name(), r);
        }
        out += &row("all", &self.all);
        out
    }
}
