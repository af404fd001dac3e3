//! The verdict on one design surface: its side limits, its sides and flatness judged against
//! them, and the status the contract reports (`ok`, `out_of_limits`, `undecidable`,
//! `not_found`, `insufficient_coverage`, and the extension `not_measurable`).

use super::flatness::FlatnessReport;
use super::{combine, judge_limits, Rules, SideJudgement, SideKind, Verdict};
use crate::design::measurable::Unmeasurable;
use crate::design::{Design, Surface};
use crate::geom::Vector3;
use crate::matching::SurfaceMatch;
use crate::measure::Measurement;
use serde::Serialize;

/// Per-surface status, as in the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Within limits beyond the measurement uncertainty.
    Ok,
    /// Out of limits beyond the measurement uncertainty.
    OutOfLimits,
    /// Within the uncertainty of a limit (ISO 14253-1): not proven either way.
    Undecidable,
    /// No scan region matched.
    NotFound,
    /// Matched, but too little was observed to measure it.
    InsufficientCoverage,
    /// No scan can measure it (a foundation, the underside the building stands on, a sliver
    /// narrower than the scan resolves): reported with its reason, never judged.
    NotMeasurable,
}

/// What the earlier stages found for one surface: the evidence it is judged on.
#[derive(Debug, Clone, Copy)]
pub struct SurfaceEvidence<'a> {
    /// The matched scan region, if any.
    pub matched: Option<&'a SurfaceMatch>,
    /// The measurement, if the surface was measured.
    pub measured: Option<&'a Measurement>,
    /// What each side measures (plan, elevation, ...), which picks its limits.
    pub kinds: [SideKind; 2],
    /// Where its element was located, relative to the design, metres.
    pub shift: Vector3<f64>,
    /// Why no scan can measure it, decided from the design and the resolution.
    pub unmeasurable: Option<Unmeasurable>,
}

/// The judgement of one surface.
#[derive(Debug, Clone)]
pub struct SurfaceJudgement {
    /// The limits applied to each side, metres (all must hold).
    pub limits: [Vec<f64>; 2],
    /// Flatness, judged against the rules' row for the surface (`None` when not measured).
    pub flatness: Option<FlatnessReport>,
    /// Limits exceeded beyond the uncertainty (0, 1, 2), when the surface was judged.
    pub foul: Option<u8>,
    /// The status.
    pub status: Status,
}

/// Judges one surface: a side counts only when measured, flatness is one more limit, and a
/// surface observed over less than `min_coverage` of its area is not judged at all.
pub fn judge_surface(
    design: &Design,
    s: &Surface,
    ev: &SurfaceEvidence<'_>,
    flatness: Option<FlatnessReport>,
    rules: &Rules,
    min_coverage: f64,
) -> SurfaceJudgement {
    let design_dims = s.dims();
    let el = design.elements.get(s.element);
    let (name, class) = (
        el.map(|e| e.name.as_str()).unwrap_or_default(),
        el.and_then(|e| e.ifc_class.as_deref()),
    );
    let limits = [0, 1].map(|k| rules.side_limits(name, class, ev.kinds[k], design_dims[k]));
    let unjudged = |status, flatness| SurfaceJudgement {
        limits: limits.clone(),
        flatness,
        foul: None,
        status,
    };
    if ev.unmeasurable.is_some() {
        return unjudged(Status::NotMeasurable, None);
    }
    let (Some(_), Some(meas)) = (ev.matched, ev.measured) else {
        let status = match ev.matched {
            Some(_) => Status::InsufficientCoverage,
            None => Status::NotFound,
        };
        return unjudged(status, None);
    };
    let mut flatness = flatness;
    if let (Some(f), Some((row_name, row))) = (
        flatness.as_mut(),
        rules.flatness_row(name, class, s.frame.normal.z),
    ) {
        f.judge(row_name, row);
    }
    if meas.coverage < min_coverage || meas.built.iter().all(Option::is_none) {
        return unjudged(Status::InsufficientCoverage, flatness);
    }
    let mut sides: Vec<SideJudgement> = (0..2)
        .map(|k| match meas.built[k] {
            Some(b) => judge_limits(&limits[k], design_dims[k], b, meas.uncertainty[k]),
            None => SideJudgement {
                verdict: Verdict::Undecidable,
                foul: 0,
                foul_raw: 0,
            },
        })
        .collect();
    // A flatness limit is one more limit of the surface (packs without one never judge it).
    if let Some(v) = flatness.as_ref().and_then(|f| f.verdict) {
        let foul = u8::from(v == Verdict::OutOfLimits);
        sides.push(SideJudgement {
            verdict: v,
            foul,
            foul_raw: foul,
        });
    }
    let j = combine(&sides);
    SurfaceJudgement {
        limits,
        flatness,
        foul: Some(j.foul),
        status: match j.verdict {
            Verdict::Ok => Status::Ok,
            Verdict::Undecidable => Status::Undecidable,
            Verdict::OutOfLimits => Status::OutOfLimits,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::Element;
    use crate::geom::{Plane, PlaneFrame, Point2, Point3, UnitVector3};
    use crate::measure::EndSource;

    /// A 5.5 x 3.0 m wall facing -y, element `w1` of a one-element design.
    fn wall() -> (Design, Surface) {
        let frame = PlaneFrame::with_surface_axes(
            Point3::new(2.75, 0.0, 1.5),
            UnitVector3::new_normalize(Vector3::new(0.0, -1.0, 0.0)),
        );
        let (w, h) = (5.5, 3.0);
        let ring = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .map(|(a, b)| Point2::new(a * w / 2.0, b * h / 2.0))
            .to_vec();
        let s = Surface {
            id: "w1:0".into(),
            element: 0,
            frame,
            rings: vec![ring],
            centroid: frame.origin,
            area: w * h,
            extent: [[-w / 2.0, w / 2.0], [-h / 2.0, h / 2.0]],
            zone: None,
            zone_kind: None,
        };
        let design = Design {
            elements: vec![Element {
                name: "w1".into(),
                mesh: Default::default(),
                ifc_guid: None,
                ifc_class: None,
                storey: None,
            }],
        };
        (design, s)
    }

    fn measured(s: &Surface, built: [Option<f64>; 2], coverage: f64) -> Measurement {
        Measurement {
            plane: Plane::from_point_normal(&s.frame.origin, s.frame.normal),
            points: 1000,
            rms: 0.002,
            offset: 0.0,
            coverage,
            built,
            uncertainty: [0.005, 0.005],
            evidence: [[crate::measure::EndEvidence {
                source: EndSource::Edge,
                ..Default::default()
            }; 2]; 2],
        }
    }

    fn judged(built: Option<[Option<f64>; 2]>, matched: bool, coverage: f64) -> SurfaceJudgement {
        let (design, s) = wall();
        let m = SurfaceMatch {
            regions: vec![3],
            points: vec![0, 1, 2],
            distance: 0.01,
            region_label: "r3".into(),
        };
        let meas = built.map(|b| measured(&s, b, coverage));
        let ev = SurfaceEvidence {
            matched: matched.then_some(&m),
            measured: meas.as_ref(),
            kinds: [SideKind::Plan, SideKind::Elevation],
            shift: Vector3::zeros(),
            unmeasurable: None,
        };
        judge_surface(&design, &s, &ev, None, &Rules::greek_nok(), 0.2)
    }

    #[test]
    fn absence_of_evidence_is_never_judged() {
        let j = judged(None, false, 1.0);
        assert_eq!((j.status, j.foul), (Status::NotFound, None));
        // The limits are stated even for a surface that was not found.
        assert_eq!(j.limits[0].len(), 2);
        let j = judged(None, true, 1.0);
        assert_eq!((j.status, j.foul), (Status::InsufficientCoverage, None));
        let j = judged(Some([Some(5.5), Some(3.0)]), true, 0.1);
        assert_eq!((j.status, j.foul), (Status::InsufficientCoverage, None));
        let j = judged(Some([None, None]), true, 1.0);
        assert_eq!(j.status, Status::InsufficientCoverage);
    }

    #[test]
    fn sides_decide_the_status_and_the_largest_foul_counts() {
        // 12 cm long on 5.5 m: beyond 10 cm and beyond 2 % (11 cm), by more than 5 mm.
        let j = judged(Some([Some(5.62), Some(3.0)]), true, 0.9);
        assert_eq!((j.status, j.foul), (Status::OutOfLimits, Some(2)));
        // 10.8 cm: beyond 10 cm only.
        let j = judged(Some([Some(5.608), Some(3.0)]), true, 0.9);
        assert_eq!((j.status, j.foul), (Status::OutOfLimits, Some(1)));
        let j = judged(Some([Some(5.51), Some(3.01)]), true, 0.9);
        assert_eq!((j.status, j.foul), (Status::Ok, Some(0)));
        // An unmeasured side leaves an otherwise good surface undecided, never ok.
        let j = judged(Some([Some(5.51), None]), true, 0.9);
        assert_eq!((j.status, j.foul), (Status::Undecidable, Some(0)));
        // Within the uncertainty of the 10 cm limit: not proven either way.
        let j = judged(Some([Some(5.598), Some(3.0)]), true, 0.9);
        assert_eq!((j.status, j.foul), (Status::Undecidable, Some(0)));
    }
}
