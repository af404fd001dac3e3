//! Judging: tolerance rules and the ISO 14253-1 decision rule. Pure functions, table-tested.
//!
//! A side conforms when its deviation is within every limit of the rule; plumb only *proves*
//! conformance or non-conformance when the deviation is farther from the limit than the side's
//! expanded measurement uncertainty. In between the honest answer is "undecidable": a 5 cm
//! column protrusion has a 2 % limit of 1 mm, which no laser scan resolves.

use serde::Serialize;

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

/// A named rule set (tolerance presets).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rules {
    /// Preset or file name.
    pub name: String,
    /// Tolerance applied to every side.
    pub tolerance: Tolerance,
}

impl Rules {
    /// Looks up a preset by name.
    pub fn preset(name: &str) -> Option<Rules> {
        match name {
            "greek-nok" => Some(Rules {
                name: name.to_string(),
                tolerance: Tolerance::GREEK_NOK,
            }),
            _ => None,
        }
    }

    /// Names of the built-in presets.
    pub fn preset_names() -> &'static [&'static str] {
        &["greek-nok"]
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
    let dev = (built_m - design_m).abs();
    let u = u_m.max(0.0);
    let limits = tol.limits(design_m);
    let foul_raw = limits.iter().filter(|&&l| dev > l).count() as u8;
    let foul = limits.iter().filter(|&&l| dev - u > l).count() as u8;
    let tightest = limits[0].min(limits[1]);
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
        assert_eq!(
            Rules::preset("greek-nok").map(|r| r.tolerance),
            Some(Tolerance::GREEK_NOK)
        );
        assert!(Rules::preset("nope").is_none());
    }
}
