//! Judging: tolerance rules and the ISO 14253-1 decision rule. Pure functions, table-tested.
//!
//! A side conforms when its deviation is within every limit of the rule; plumb only *proves*
//! conformance or non-conformance when the deviation is farther from the limit than the side's
//! expanded measurement uncertainty. In between the honest answer is "undecidable": a 5 cm
//! column protrusion has a 2 % limit of 1 mm, which no laser scan resolves.

pub mod evidence;
pub mod flatness;
pub mod rules;
pub mod sides;
pub mod surface;

pub use evidence::{CheckVerdict, EvidenceRules, Scope};
pub use rules::{Limit, Rules, SideKind};
use serde::Serialize;
pub use surface::{judge_surface, Status, SurfaceEvidence, SurfaceJudgement};

/// A dimensional tolerance: a side is within limits when |Δ| ≤ `abs_m` AND |Δ| ≤ `rel`·design.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tolerance {
    /// Absolute limit, metres.
    pub abs_m: f64,
    /// Relative limit as a fraction of the design length (0.02 = 2 %).
    pub rel: f64,
}

impl Tolerance {
    /// The `greek-nok` preset (Greek building regulation, as used by the 2015 thesis): 10 cm and 2 %.
    pub const GREEK_NOK: Tolerance = Tolerance {
        abs_m: 0.10,
        rel: 0.02,
    };

    /// The two limits for a side of this design length, in metres.
    pub fn limits(&self, design_m: f64) -> [f64; 2] {
        [self.abs_m, self.rel * design_m.abs()]
    }
}

/// The verdict on one side (or one surface).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Conformance proven: within every limit by more than the uncertainty.
    Ok,
    /// Neither conformance nor non-conformance proven.
    Undecidable,
    /// Non-conformance proven: beyond a limit by more than the uncertainty.
    OutOfLimits,
}

/// Judgement of one measured side.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SideJudgement {
    /// The decision.
    pub verdict: Verdict,
    /// Limits exceeded beyond the uncertainty (0, 1, 2): the contract's `foul`.
    pub foul: u8,
    /// Limits exceeded by the point estimate alone, ignoring uncertainty.
    pub foul_raw: u8,
}

/// Judges a side of design length `design_m` measured `built_m` with expanded uncertainty `u_m`.
pub fn judge_side(tol: &Tolerance, design_m: f64, built_m: f64, u_m: f64) -> SideJudgement {
    judge_limits(&tol.limits(design_m), design_m, built_m, u_m)
}

/// Judges a side against a set of limits (metres), all of which must hold; ISO 14253-1: a
/// limit counts as exceeded only beyond the expanded uncertainty `u_m`, conformance is proven
/// only within the tightest limit by more than `u_m`.
pub fn judge_limits(limits: &[f64], design_m: f64, built_m: f64, u_m: f64) -> SideJudgement {
    judge_deviation(limits, (built_m - design_m).abs(), u_m)
}

/// Judges a non-negative deviation (a length error or a flatness Stichmaß) against limits.
pub fn judge_deviation(limits: &[f64], dev: f64, u_m: f64) -> SideJudgement {
    let u = u_m.max(0.0);
    let foul_raw = limits.iter().filter(|&&l| dev > l).count() as u8;
    let foul = limits.iter().filter(|&&l| dev - u > l).count() as u8;
    let tightest = limits.iter().copied().fold(f64::INFINITY, f64::min);
    let verdict = if foul > 0 {
        Verdict::OutOfLimits
    } else if dev + u <= tightest {
        Verdict::Ok
    } else {
        Verdict::Undecidable
    };
    SideJudgement {
        verdict,
        foul,
        foul_raw,
    }
}

/// Combines side judgements into the surface's: the worst verdict, the largest foul.
pub fn combine(sides: &[SideJudgement]) -> SideJudgement {
    sides.iter().fold(
        SideJudgement {
            verdict: Verdict::Ok,
            foul: 0,
            foul_raw: 0,
        },
        |a, s| SideJudgement {
            verdict: a.verdict.max(s.verdict),
            foul: a.foul.max(s.foul),
            foul_raw: a.foul_raw.max(s.foul_raw),
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn j(design: f64, built: f64, u: f64) -> (Verdict, u8, u8) {
        let s = judge_side(&Tolerance::GREEK_NOK, design, built, u);
        (s.verdict, s.foul, s.foul_raw)
    }

    #[test]
    fn greek_nok_table() {
        use Verdict::*;
        // (design, built, U) -> (verdict, foul, raw foul); 2 % of 7 m is 14 cm, of 3 m is 6 cm.
        let table = [
            ((7.0, 7.05, 0.005), (Ok, 0, 0)),
            ((7.0, 7.12, 0.005), (OutOfLimits, 1, 1)), // over 10 cm, under 2 %
            ((7.0, 7.20, 0.005), (OutOfLimits, 2, 2)),
            ((3.0, 3.08, 0.005), (OutOfLimits, 1, 1)), // under 10 cm, over 2 % (6 cm)
            ((3.0, 2.85, 0.005), (OutOfLimits, 2, 2)), // shorter counts the same
            ((3.0, 3.058, 0.005), (Undecidable, 0, 0)), // 5.8 cm: within, but not by more than U
            ((3.0, 3.062, 0.005), (Undecidable, 0, 1)), // 6.2 cm: beyond, but not by more than U
            ((0.05, 0.052, 0.004), (Undecidable, 0, 1)), // 5 cm strip: 1 mm limit, below any scan noise
            ((0.05, 0.05, 0.0), (Ok, 0, 0)),
            ((10.0, 10.1, 0.0), (Ok, 0, 0)), // exactly at the limit is within
        ];
        for ((d, b, u), want) in table {
            assert_eq!(j(d, b, u), want, "design {d} built {b} U {u}");
        }
    }

    #[test]
    fn surface_takes_the_worst_side() {
        let t = Tolerance::GREEK_NOK;
        let s = combine(&[
            judge_side(&t, 5.0, 5.01, 0.004),
            judge_side(&t, 3.0, 3.2, 0.004),
        ]);
        assert_eq!((s.verdict, s.foul), (Verdict::OutOfLimits, 2));
        let s = combine(&[
            judge_side(&t, 5.0, 5.01, 0.004),
            judge_side(&t, 3.0, 3.059, 0.004),
        ]);
        assert_eq!(s.verdict, Verdict::Undecidable);
    }

    #[test]
    fn presets_resolve() {
        let g = Rules::preset("greek-nok").unwrap();
        assert_eq!(
            g.side_limits("w1", None, SideKind::Plan, 7.0),
            Tolerance::GREEK_NOK.limits(7.0).to_vec()
        );
        assert!(Rules::preset("nope").is_none());
    }

    #[test]
    fn one_limit_tables_foul_at_most_once() {
        use Verdict::*;
        // DIN 18202 plan 3-6 m: 16 mm.
        let l = [0.016];
        let j = |b: f64, u: f64| {
            let s = judge_limits(&l, 5.0, b, u);
            (s.verdict, s.foul)
        };
        assert_eq!(j(5.010, 0.004), (Ok, 0));
        assert_eq!(j(5.014, 0.004), (Undecidable, 0));
        assert_eq!(j(4.970, 0.004), (OutOfLimits, 1));
        assert_eq!(judge_limits(&[], 5.0, 9.0, 0.0).verdict, Ok);
    }
}
