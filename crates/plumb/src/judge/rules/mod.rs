//! Tolerance rule packs: which limits apply to which side of which surface.
//!
//! A pack gives limits per *side kind* (plan dimension, elevation, clear dimension, opening),
//! optionally overridden per element (name or IFC class pattern), and optionally a flatness
//! table (straightedge limit against measuring-point spacing). Packs round-trip through TOML so
//! that `plumb rules din18202 > r.toml; plumb check --rules r.toml` judges identically.
//!
//! Sources of the built-in numbers:
//! * `greek-nok`: Greek building regulation (NOK) as applied in the 2015 thesis: 10 cm and 2 %.
//! * `din18202`: DIN 18202:2019-07 "Toleranzen im Hochbau – Bauwerke", Table 1 (limit
//!   deviations by nominal size; the 2019 edition kept the 2013 limits, see Ertl, NABau
//!   committee chair, bauprofessor.de 2019; values as reprinted by betonkonkret.de for
//!   DIN 18202:2013-04) and Table 3 (flatness, "Stichmaße als Grenzwerte" at 0.1/1/4/10/15 m
//!   measuring-point spacing, intermediate values interpolated linearly; rows as reprinted by
//!   klb-klimaleichtblock.de (row 5) and the ZDB Estrich handbook extract, rows 1-7).
//! * `usibd-loa`: USIBD Level of Accuracy Specification (Guide C120, v3.x), measured accuracy
//!   at 95 % confidence: LOA10 user defined (> 50 mm), LOA20 50-15 mm, LOA30 15-5 mm,
//!   LOA40 5-1 mm, LOA50 1-0 mm. `usibd-loa` is LOA30, the level usually specified for
//!   as-built documentation; `usibd-loa20`..`usibd-loa50` select another band's upper bound.

use super::evidence::EvidenceRules;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// What a surface side measures; decides which row of a dimensional table applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SideKind {
    /// A horizontal dimension: length, width, axis dimension (DIN 18202 Table 1 row 1).
    Plan,
    /// A vertical dimension: storey or element height (row 2).
    Elevation,
    /// A horizontal dimension of a room face: clear width between elements (row 3).
    ClearPlan,
    /// A vertical dimension of a room face: clear height under slabs and beams (row 4).
    ClearElevation,
    /// An opening's width or height, measured on its reveal (row 5).
    Opening,
}

impl SideKind {
    /// All kinds, in table order.
    pub const ALL: [SideKind; 5] = [
        SideKind::Plan,
        SideKind::Elevation,
        SideKind::ClearPlan,
        SideKind::ClearElevation,
        SideKind::Opening,
    ];
}

/// One dimensional limit: every part that is given applies (a side must satisfy all of them).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limit {
    /// Absolute limit, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub abs_m: Option<f64>,
    /// Relative limit, percent of the design length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rel_pct: Option<f64>,
    /// Limit by nominal size: `[up_to_m, limit_m]` rows, ascending; the first row whose
    /// `up_to_m` is at least the design length applies (`inf` for "above").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<Vec<[f64; 2]>>,
}

impl Limit {
    /// An absolute-and-relative limit.
    pub fn abs_rel(abs_m: f64, rel_pct: f64) -> Limit {
        Limit {
            abs_m: Some(abs_m),
            rel_pct: Some(rel_pct),
            table: None,
        }
    }

    /// A limit by nominal size.
    pub fn table(rows: &[[f64; 2]]) -> Limit {
        Limit {
            table: Some(rows.to_vec()),
            ..Limit::default()
        }
    }

    /// The limits, metres, that apply to a side of this design length.
    pub fn limits(&self, design_m: f64) -> Vec<f64> {
        let d = design_m.abs();
        let mut out = Vec::with_capacity(2);
        if let Some(a) = self.abs_m {
            out.push(a);
        }
        if let Some(r) = self.rel_pct {
            out.push(r / 100.0 * d);
        }
        if let Some(t) = &self.table {
            // Beyond the last row the standard gives no value ("—"): the last one applies.
            if let Some(row) = t.iter().find(|r| d <= r[0]).or(t.last()) {
                out.push(row[1]);
            }
        }
        out
    }

    fn validate(&self, what: &str) -> std::result::Result<(), String> {
        let bad = |x: f64| !(x.is_finite() && x >= 0.0);
        if self.abs_m.is_some_and(bad) || self.rel_pct.is_some_and(bad) {
            return Err(format!("{what}: limits must be finite and not negative"));
        }
        if let Some(t) = &self.table {
            if t.is_empty() {
                return Err(format!("{what}: table has no rows"));
            }
            if t.iter().any(|r| r[0].is_nan() || r[0] < 0.0 || bad(r[1])) {
                return Err(format!(
                    "{what}: table rows must be [up_to_m >= 0, limit_m >= 0]"
                ));
            }
            if t.windows(2).any(|w| w[1][0] <= w[0][0]) {
                return Err(format!("{what}: table up_to_m must increase"));
            }
        }
        if self.abs_m.is_none() && self.rel_pct.is_none() && self.table.is_none() {
            return Err(format!("{what}: give abs_m, rel_pct or table"));
        }
        Ok(())
    }
}

/// Limits per side kind; a kind without its own limit falls back (clear plan → plan, clear
/// elevation → elevation, opening → plan, elevation → plan).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KindLimits {
    /// Plan dimensions; the fallback of every other kind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan: Option<Limit>,
    /// Elevations and heights.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elevation: Option<Limit>,
    /// Clear dimensions in plan (room faces).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clear_plan: Option<Limit>,
    /// Clear heights (room faces).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clear_elevation: Option<Limit>,
    /// Openings (reveal sides along the opening).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opening: Option<Limit>,
}

impl KindLimits {
    /// The same limit for every kind.
    pub fn uniform(l: Limit) -> KindLimits {
        KindLimits {
            plan: Some(l),
            ..KindLimits::default()
        }
    }

    /// The limit given for exactly this kind.
    pub fn own(&self, kind: SideKind) -> Option<&Limit> {
        match kind {
            SideKind::Plan => self.plan.as_ref(),
            SideKind::Elevation => self.elevation.as_ref(),
            SideKind::ClearPlan => self.clear_plan.as_ref(),
            SideKind::ClearElevation => self.clear_elevation.as_ref(),
            SideKind::Opening => self.opening.as_ref(),
        }
    }

    /// The limit for a kind, with the fallbacks.
    pub fn get(&self, kind: SideKind) -> Option<&Limit> {
        self.own(kind).or_else(|| match kind {
            SideKind::ClearElevation => self.elevation.as_ref().or(self.plan.as_ref()),
            SideKind::Plan => None,
            _ => self.plan.as_ref(),
        })
    }

    fn is_empty(&self) -> bool {
        SideKind::ALL.iter().all(|&k| self.get(k).is_none())
    }

    fn validate(&self, what: &str) -> std::result::Result<(), String> {
        for (name, l) in [
            ("plan", &self.plan),
            ("elevation", &self.elevation),
            ("clear_plan", &self.clear_plan),
            ("clear_elevation", &self.clear_elevation),
            ("opening", &self.opening),
        ] {
            if let Some(l) = l {
                l.validate(&format!("{what}.{name}"))?;
            }
        }
        Ok(())
    }
}

/// Limits for the elements whose name or IFC class matches `match` (`*` matches any run of
/// characters, case-insensitive), e.g. `match = "c*"` or `match = "IfcColumn"`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementRule {
    /// Name or IFC class pattern.
    #[serde(rename = "match")]
    pub pattern: String,
    /// Limits for these elements (kinds not given fall back to the pack's).
    #[serde(flatten)]
    pub limits: KindLimits,
    /// Flatness row for these elements (a key of `flatness.rows`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flatness_row: Option<String>,
}

/// Flatness limits: named rows of `[spacing_m, limit_m]`, linearly interpolated between
/// spacings, and which row applies to walls, floors and ceilings.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlatnessRules {
    /// Row for vertical surfaces.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall: Option<String>,
    /// Row for upward-facing surfaces.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor: Option<String>,
    /// Row for downward-facing surfaces (slab soffits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ceiling: Option<String>,
    /// The rows by name.
    pub rows: BTreeMap<String, Vec<[f64; 2]>>,
}

/// Linear interpolation in a `[x, y]` table, clamped at both ends.
pub fn interpolate(rows: &[[f64; 2]], x: f64) -> Option<f64> {
    let first = rows.first()?;
    if x <= first[0] {
        return Some(first[1]);
    }
    for w in rows.windows(2) {
        let ([x0, y0], [x1, y1]) = (w[0], w[1]);
        if x <= x1 {
            let t = if x1 > x0 { (x - x0) / (x1 - x0) } else { 1.0 };
            return Some(y0 + t * (y1 - y0));
        }
    }
    rows.last().map(|r| r[1])
}

/// A rule pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rules {
    /// Pack name (reported as `rules.name`).
    pub name: String,
    /// Where the numbers come from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Limits per side kind for every element without a matching rule.
    pub limits: KindLimits,
    /// Per-element overrides, first match wins.
    #[serde(default, rename = "rule", skip_serializing_if = "Vec::is_empty")]
    pub rules: Vec<ElementRule>,
    /// Flatness limits, when the pack has them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flatness: Option<FlatnessRules>,
    /// What a verdict needs besides the surfaces' judgements (defaults when a file omits it).
    #[serde(default)]
    pub evidence: EvidenceRules,
}

/// DIN 18202:2019 Table 1 column heads: nominal size up to (m); `inf` is "über 30".
const DIN_SIZES: [f64; 6] = [1.0, 3.0, 6.0, 15.0, 30.0, f64::INFINITY];

/// DIN 18202:2019 Table 1 limit deviations in mm, rows 1-6 (None = "—", no value given).
pub const DIN18202_TABLE1_MM: [(&str, [Option<f64>; 6]); 6] = [
    (
        "plan",
        [
            Some(10.),
            Some(12.),
            Some(16.),
            Some(20.),
            Some(24.),
            Some(30.),
        ],
    ),
    (
        "elevation",
        [
            Some(10.),
            Some(16.),
            Some(16.),
            Some(20.),
            Some(30.),
            Some(30.),
        ],
    ),
    (
        "clear_plan",
        [Some(12.), Some(16.), Some(20.), Some(24.), Some(30.), None],
    ),
    (
        "clear_elevation",
        [Some(16.), Some(20.), Some(20.), Some(30.), None, None],
    ),
    (
        "opening",
        [Some(10.), Some(12.), Some(16.), None, None, None],
    ),
    (
        "opening_finished",
        [Some(8.), Some(10.), Some(12.), None, None, None],
    ),
];

/// DIN 18202:2019 Table 3 measuring-point spacings, m.
pub const DIN18202_SPACINGS_M: [f64; 5] = [0.1, 1.0, 4.0, 10.0, 15.0];

/// DIN 18202:2019 Table 3 flatness limits (Stichmaße) in mm, rows 1-7.
pub const DIN18202_TABLE3_MM: [(&str, [f64; 5]); 7] = [
    ("1_unfinished_slab_tops", [10., 15., 20., 25., 30.]),
    ("2_unfinished_slab_tops_increased", [5., 8., 12., 15., 20.]),
    ("3_finished_floors", [2., 4., 10., 12., 15.]),
    ("4_finished_floors_increased", [1., 3., 9., 12., 15.]),
    ("5_unfinished_walls_soffits", [5., 10., 15., 25., 30.]),
    ("6_finished_walls_soffits", [3., 5., 10., 20., 25.]),
    ("7_finished_walls_soffits_increased", [2., 3., 8., 15., 20.]),
];

/// USIBD LOA bands at 95 % confidence: (level, lower mm, upper mm); LOA10's upper bound is
/// user defined, its lower bound 50 mm.
pub const USIBD_LOA_MM: [(u8, f64, f64); 5] = [
    (10, 50.0, f64::INFINITY),
    (20, 15.0, 50.0),
    (30, 5.0, 15.0),
    (40, 1.0, 5.0),
    (50, 0.0, 1.0),
];

fn din_row(name: &str) -> Option<Limit> {
    let (_, row) = DIN18202_TABLE1_MM.iter().find(|(n, _)| *n == name)?;
    let rows: Vec<[f64; 2]> = DIN_SIZES
        .iter()
        .zip(row)
        .filter_map(|(&s, v)| v.map(|mm| [s, mm / 1000.0]))
        .collect();
    Some(Limit::table(&rows))
}

fn din18202() -> Rules {
    let rows = DIN18202_TABLE3_MM
        .iter()
        .map(|(n, mm)| {
            let row: Vec<[f64; 2]> = DIN18202_SPACINGS_M
                .iter()
                .zip(mm)
                .map(|(&s, &m)| [s, m / 1000.0])
                .collect();
            (n.to_string(), row)
        })
        .collect();
    Rules {
        name: "din18202".into(),
        source: Some(
            "DIN 18202:2019-07 Table 1 (limit deviations by nominal size) and Table 3 rows 5 and 1 \
             (flatness of unfinished walls/soffits and slab tops)"
                .into(),
        ),
        limits: KindLimits {
            plan: din_row("plan"),
            elevation: din_row("elevation"),
            clear_plan: din_row("clear_plan"),
            clear_elevation: din_row("clear_elevation"),
            opening: din_row("opening"),
        },
        rules: Vec::new(),
        flatness: Some(FlatnessRules {
            wall: Some("5_unfinished_walls_soffits".into()),
            floor: Some("1_unfinished_slab_tops".into()),
            ceiling: Some("5_unfinished_walls_soffits".into()),
            rows,
        }),
        evidence: EvidenceRules::default(),
    }
}

fn usibd(level: u8) -> Option<Rules> {
    let &(_, _, upper) = USIBD_LOA_MM
        .iter()
        .find(|(l, _, u)| *l == level && u.is_finite())?;
    Some(Rules {
        name: if level == 30 {
            "usibd-loa".into()
        } else {
            format!("usibd-loa{level}")
        },
        source: Some(format!(
            "USIBD Level of Accuracy Specification: LOA{level} upper bound {upper} mm at 95 % \
             confidence, every side"
        )),
        limits: KindLimits::uniform(Limit {
            abs_m: Some(upper / 1000.0),
            ..Limit::default()
        }),
        rules: Vec::new(),
        flatness: None,
        evidence: EvidenceRules::default(),
    })
}

impl Rules {
    /// The default pack: 10 cm AND 2 % on every side, no flatness limit.
    pub fn greek_nok() -> Rules {
        Rules {
            name: "greek-nok".into(),
            source: Some(
                "Greek building regulation (NOK) as applied in the 2015 thesis: |delta| <= 10 cm \
                 and <= 2 % of the design length"
                    .into(),
            ),
            limits: KindLimits::uniform(Limit::abs_rel(0.10, 2.0)),
            rules: Vec::new(),
            flatness: None,
            evidence: EvidenceRules::default(),
        }
    }

    /// Looks up a built-in pack by name.
    pub fn preset(name: &str) -> Option<Rules> {
        match name {
            "greek-nok" => Some(Rules::greek_nok()),
            "din18202" => Some(din18202()),
            "usibd-loa" => usibd(30),
            _ => name
                .strip_prefix("usibd-loa")
                .and_then(|l| l.parse::<u8>().ok())
                .and_then(usibd),
        }
    }

    /// Names of the built-in packs.
    pub fn preset_names() -> &'static [&'static str] {
        &[
            "greek-nok",
            "din18202",
            "usibd-loa",
            "usibd-loa20",
            "usibd-loa30",
            "usibd-loa40",
            "usibd-loa50",
        ]
    }

    /// A pack by name, or else a TOML rules file at that path.
    pub fn resolve(name_or_path: &str) -> Result<Rules> {
        if let Some(r) = Rules::preset(name_or_path) {
            return Ok(r);
        }
        let p = Path::new(name_or_path);
        if p.exists() {
            return Rules::from_toml_file(p);
        }
        Err(Error::Usage(format!(
            "unknown rules '{name_or_path}': neither a pack ({}) nor a file",
            Rules::preset_names().join(", ")
        )))
    }

    /// Reads a TOML rules file.
    pub fn from_toml_file(path: &Path) -> Result<Rules> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Rules::from_toml(&text).map_err(|(at, what)| Error::input(path, at, what))
    }

    /// Parses TOML; on error returns the position (`line N`) and the problem.
    pub fn from_toml(text: &str) -> std::result::Result<Rules, (Option<String>, String)> {
        let rules: Rules = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| {
                let line = text.get(..s.start).map_or(0, |t| t.matches('\n').count()) + 1;
                format!("line {line}")
            });
            (at, e.message().to_string())
        })?;
        rules.validate().map_err(|w| (None, w))?;
        Ok(rules)
    }

    /// The pack as TOML (what `plumb rules NAME` prints); parses back to an equal pack.
    pub fn to_toml(&self) -> String {
        let body = toml::to_string(self).unwrap_or_default();
        format!(
            "# plumb rules pack '{}'. Limits in metres; rel_pct in percent of the design length;\n\
             # table rows are [up_to_m, limit_m] (limits by nominal size) or, under flatness,\n\
             # [spacing_m, limit_m] (linearly interpolated).\n{body}",
            self.name
        )
    }

    fn validate(&self) -> std::result::Result<(), String> {
        if self.name.trim().is_empty() {
            return Err("rules need a name".into());
        }
        self.limits.validate("limits")?;
        self.evidence.validate()?;
        if self.limits.get(SideKind::Plan).is_none() {
            return Err("limits.plan is required (the fallback of every side kind)".into());
        }
        for (i, r) in self.rules.iter().enumerate() {
            r.limits.validate(&format!("rule {}", i + 1))?;
            if r.limits.is_empty() && r.flatness_row.is_none() {
                return Err(format!("rule {} ('{}') sets nothing", i + 1, r.pattern));
            }
        }
        if let Some(f) = &self.flatness {
            for (n, row) in &f.rows {
                if row.is_empty() || row.windows(2).any(|w| w[1][0] <= w[0][0]) {
                    return Err(format!("flatness row '{n}' needs increasing spacings"));
                }
                if row
                    .iter()
                    .any(|r| !(r[0] >= 0.0 && r[1] >= 0.0 && r[1].is_finite()))
                {
                    return Err(format!(
                        "flatness row '{n}' has a negative or infinite value"
                    ));
                }
            }
            let named = [&f.wall, &f.floor, &f.ceiling]
                .into_iter()
                .flatten()
                .chain(self.rules.iter().filter_map(|r| r.flatness_row.as_ref()));
            for n in named {
                if !f.rows.contains_key(n) {
                    return Err(format!("flatness row '{n}' is not in flatness.rows"));
                }
            }
        } else if let Some(r) = self.rules.iter().find(|r| r.flatness_row.is_some()) {
            return Err(format!(
                "rule '{}' names a flatness row but the pack has no [flatness]",
                r.pattern
            ));
        }
        Ok(())
    }

    fn rule_for(&self, element: &str, class: Option<&str>) -> Option<&ElementRule> {
        self.rules.iter().find(|r| {
            glob_match(&r.pattern, element) || class.is_some_and(|c| glob_match(&r.pattern, c))
        })
    }

    /// The limits (metres) for a side of this kind and design length on this element.
    pub fn side_limits(
        &self,
        element: &str,
        class: Option<&str>,
        kind: SideKind,
        design_m: f64,
    ) -> Vec<f64> {
        // The most specific limit wins: the rule's own for this kind, the pack's own for this
        // kind, then the rule's fallbacks, then the pack's.
        let rule = self.rule_for(element, class).map(|r| &r.limits);
        rule.and_then(|r| r.own(kind))
            .or_else(|| self.limits.own(kind))
            .or_else(|| rule.and_then(|r| r.get(kind)))
            .or_else(|| self.limits.get(kind))
            .map(|l| l.limits(design_m))
            .unwrap_or_default()
    }

    /// The flatness row `[spacing_m, limit_m]` for a surface with this vertical normal component.
    pub fn flatness_row(
        &self,
        element: &str,
        class: Option<&str>,
        normal_z: f64,
    ) -> Option<(&str, &[[f64; 2]])> {
        let f = self.flatness.as_ref()?;
        let name = self
            .rule_for(element, class)
            .and_then(|r| r.flatness_row.as_ref())
            .or(if normal_z > 0.7 {
                f.floor.as_ref()
            } else if normal_z < -0.7 {
                f.ceiling.as_ref()
            } else {
                f.wall.as_ref()
            })?;
        f.rows
            .get_key_value(name)
            .map(|(k, v)| (k.as_str(), v.as_slice()))
    }

    /// The single absolute and relative limits, when every side has the same simple limit
    /// (for the report's `rules.abs_m`/`rel_pct`).
    pub fn uniform_abs_rel(&self) -> (Option<f64>, Option<f64>) {
        let simple = self.rules.is_empty()
            && SideKind::ALL
                .iter()
                .all(|&k| self.limits.get(k) == self.limits.plan.as_ref());
        match (&self.limits.plan, simple) {
            (Some(l), true) if l.table.is_none() => (l.abs_m, l.rel_pct),
            _ => (None, None),
        }
    }
}

/// Case-insensitive glob with `*` only.
pub(crate) fn glob_match(pattern: &str, text: &str) -> bool {
    let p: Vec<char> = pattern.to_lowercase().chars().collect();
    let t: Vec<char> = text.to_lowercase().chars().collect();
    let (mut pi, mut ti, mut star, mut mark) = (0usize, 0usize, None, 0usize);
    while ti < t.len() {
        if pi < p.len() && p[pi] != '*' && p[pi] == t[ti] {
            pi += 1;
            ti += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some(pi);
            pi += 1;
            mark = ti;
        } else if let Some(s) = star {
            pi = s + 1;
            mark += 1;
            ti = mark;
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}

#[cfg(test)]
mod tests;
