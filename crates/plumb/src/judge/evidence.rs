//! The check's verdict: compliance needs evidence, not only the absence of failures.
//!
//! A surface that was not found, too little covered or undecidable proves nothing either way,
//! so a scan of another object, or one too sparse to resolve the building, must not pass. The
//! verdict therefore weighs two figures besides the surfaces' own judgements:
//! * how much of the registered scan lies on the design (a scan of the bunny, registered to a
//!   building as well as it goes, puts almost nothing on it), which decides whether the
//!   registration is trusted at all;
//! * how much of the design area in scope was proven within limits.
//!
//! The thresholds are the `[evidence]` table of the rules, so an inspector sees and signs them.

use serde::{Deserialize, Serialize};

/// What a verdict needs besides the surfaces' judgements: the `[evidence]` table of a rules file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvidenceRules {
    /// Share (0..1) of the registered scan's points that must lie on matched design surfaces
    /// for the registration to be trusted. A terrestrial scan of the building puts over half of
    /// its points on the design with a ground ring, furniture and outliers around it (the
    /// generated cases: 54-58 %), and a site with more surroundings still well over a tenth; a
    /// scan of another object puts almost none there (the Stanford bunny: 0 %, an iPad scan of
    /// another building's room: 4-23 %, which the found-area share then refuses).
    pub min_scan_on_design: f64,
    /// Share (0..1) of the design surface area in scope that the scan must find (surfaces
    /// matched to scan regions) for the registration to be trusted. A scan that found less
    /// than half of what it was registered to may sit on a coincidence of a few planes (a room
    /// of another building fits inside this one); scope the check to what was scanned instead.
    pub min_found_area: f64,
    /// Share (0..1) of the design surface area in scope that must be proven within limits for a
    /// `compliant` verdict. Half: a check that proved less than half of what it was asked to
    /// check has not shown that the building conforms, whatever the rest would say.
    pub min_proven_ok_area: f64,
}

impl Default for EvidenceRules {
    fn default() -> Self {
        EvidenceRules {
            min_scan_on_design: 0.10,
            min_found_area: 0.5,
            min_proven_ok_area: 0.5,
        }
    }
}

impl EvidenceRules {
    /// Checks the shares are fractions.
    pub fn validate(&self) -> std::result::Result<(), String> {
        for (name, v) in [
            ("evidence.min_scan_on_design", self.min_scan_on_design),
            ("evidence.min_found_area", self.min_found_area),
            ("evidence.min_proven_ok_area", self.min_proven_ok_area),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{name} must be a fraction in 0..1, got {v}"));
            }
        }
        Ok(())
    }
}

/// The check's overall verdict (`summary.verdict`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckVerdict {
    /// Registration trusted, no surface proven out of limits, enough area proven within (exit 0).
    Compliant,
    /// Registration trusted and at least one surface proven out of limits (exit 1).
    OutOfLimits,
    /// Neither proven (exit 3); `reason` says which evidence was missing.
    Inconclusive,
}

/// The figures a verdict is decided on.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Evidence {
    /// Share of the registered scan's points that lie on matched design surfaces.
    pub scan_on_design: f64,
    /// Design surface area in scope, m².
    pub area_m2: f64,
    /// Of it, found in the scan (matched), m².
    pub found_m2: f64,
    /// Of it, proven within limits, m².
    pub proven_ok_m2: f64,
    /// Surfaces in scope proven out of limits.
    pub out_of_limits: usize,
}

impl Evidence {
    /// Share of the area in scope proven within limits (0 when there is no area).
    pub fn proven_ok_share(&self) -> f64 {
        self.share(self.proven_ok_m2)
    }

    /// Share of the area in scope found in the scan (0 when there is no area).
    pub fn found_share(&self) -> f64 {
        self.share(self.found_m2)
    }

    fn share(&self, part_m2: f64) -> f64 {
        if self.area_m2 > 0.0 {
            (part_m2 / self.area_m2).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// Decides the verdict and the one line that says why.
pub fn decide(e: &Evidence, rules: &EvidenceRules) -> (CheckVerdict, String) {
    let pct = |x: f64| format!("{:.0} %", 100.0 * x);
    if e.scan_on_design < rules.min_scan_on_design {
        return (
            CheckVerdict::Inconclusive,
            format!(
                "registration not trustworthy: {} of the scan lies on the design (the rules need {})",
                pct(e.scan_on_design),
                pct(rules.min_scan_on_design)
            ),
        );
    }
    let found = e.found_share();
    if found < rules.min_found_area {
        return (
            CheckVerdict::Inconclusive,
            format!(
                "registration not trustworthy: the scan found {} of the surface area in scope (the rules need {}; --scope narrows the check to what was scanned)",
                pct(found),
                pct(rules.min_found_area)
            ),
        );
    }
    if e.out_of_limits > 0 {
        let s = if e.out_of_limits == 1 { "" } else { "s" };
        return (
            CheckVerdict::OutOfLimits,
            format!("{} surface{s} proven out of limits", e.out_of_limits),
        );
    }
    let share = e.proven_ok_share();
    if share < rules.min_proven_ok_area {
        return (
            CheckVerdict::Inconclusive,
            format!(
                "{} of the surface area in scope proven within limits (the rules need {})",
                pct(share),
                pct(rules.min_proven_ok_area)
            ),
        );
    }
    (
        CheckVerdict::Compliant,
        format!(
            "no surface out of limits; {} of the surface area in scope proven within limits",
            pct(share)
        ),
    )
}

/// The part of the design a check is judged on (`--scope`): surfaces whose zone, zone kind
/// (`exterior`, `interior`), element name, GlobalId or IFC class matches one of the patterns
/// (case-insensitive, `*` wildcards). Empty: the whole design.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scope {
    /// The patterns as given.
    pub patterns: Vec<String>,
}

impl Scope {
    /// True when no pattern narrows the check.
    pub fn is_whole(&self) -> bool {
        self.patterns.is_empty()
    }

    /// The patterns that match none of these names (`names` yields each surface's names).
    pub fn unmatched<'a, I, N>(&'a self, surfaces: I) -> Vec<&'a str>
    where
        I: IntoIterator<Item = N>,
        N: IntoIterator<Item = &'a str>,
    {
        let mut hit = vec![false; self.patterns.len()];
        for names in surfaces {
            for n in names {
                for (h, p) in hit.iter_mut().zip(&self.patterns) {
                    *h = *h || super::rules::glob_match(p, n);
                }
            }
        }
        self.patterns
            .iter()
            .zip(hit)
            .filter(|(_, h)| !h)
            .map(|(p, _)| p.as_str())
            .collect()
    }

    /// Whether a surface with these names is judged.
    pub fn contains<'a>(&self, names: impl IntoIterator<Item = &'a str>) -> bool {
        if self.is_whole() {
            return true;
        }
        names
            .into_iter()
            .any(|n| self.patterns.iter().any(|p| super::rules::glob_match(p, n)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(on: f64, ok: f64, out: usize) -> Evidence {
        Evidence {
            scan_on_design: on,
            area_m2: 100.0,
            found_m2: 90.0,
            proven_ok_m2: ok,
            out_of_limits: out,
        }
    }

    #[test]
    fn verdict_table() {
        use CheckVerdict::*;
        let r = EvidenceRules::default();
        let table = [
            (ev(0.6, 70.0, 0), Compliant),
            (ev(0.6, 70.0, 3), OutOfLimits),
            // Out of limits proves nothing on a registration that is not trusted.
            (ev(0.02, 70.0, 3), Inconclusive),
            (ev(0.02, 70.0, 0), Inconclusive),
            // Absence of evidence is not compliance.
            (ev(0.6, 10.0, 0), Inconclusive),
            (ev(0.6, 0.0, 0), Inconclusive),
            // One surface out of limits is proven even when little else is.
            (ev(0.6, 0.0, 1), OutOfLimits),
            (ev(0.6, 50.0, 0), Compliant),
            // A scan that found a few planes of the design proves nothing about it, either way.
            (
                Evidence {
                    found_m2: 7.0,
                    ..ev(0.6, 5.0, 1)
                },
                Inconclusive,
            ),
        ];
        for (e, want) in table {
            assert_eq!(decide(&e, &r).0, want, "{e:?}");
        }
    }

    #[test]
    fn reasons_name_the_missing_evidence() {
        let r = EvidenceRules::default();
        let (_, why) = decide(&ev(0.03, 70.0, 0), &r);
        assert_eq!(
            why,
            "registration not trustworthy: 3 % of the scan lies on the design (the rules need 10 %)"
        );
        let (_, why) = decide(&ev(0.6, 42.0, 0), &r);
        assert_eq!(
            why,
            "42 % of the surface area in scope proven within limits (the rules need 50 %)"
        );
    }

    #[test]
    fn no_area_is_no_evidence() {
        let e = Evidence {
            scan_on_design: 1.0,
            ..Default::default()
        };
        assert_eq!(
            decide(&e, &EvidenceRules::default()).0,
            CheckVerdict::Inconclusive
        );
    }

    #[test]
    fn scope_matches_any_name_and_reports_strays() {
        let sc = Scope {
            patterns: vec!["z_in_1".into(), "W*".into(), "nothing".into()],
        };
        assert!(sc.contains(["c1", "z_in_1"]));
        assert!(sc.contains(["w3", "z_ext_1"]));
        assert!(!sc.contains(["c1", "z_ext_1"]));
        assert!(Scope::default().contains(["anything"]));
        let surfaces = vec![vec!["c1", "z_in_1"], vec!["w3"]];
        assert_eq!(sc.unmatched(surfaces), vec!["nothing"]);
    }

    #[test]
    fn shares_must_be_fractions() {
        let bad = EvidenceRules {
            min_scan_on_design: 1.5,
            ..Default::default()
        };
        assert!(bad.validate().is_err());
        assert!(EvidenceRules::default().validate().is_ok());
    }
}
