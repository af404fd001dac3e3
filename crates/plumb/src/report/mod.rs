//! The report: `report.json` (schema `plumb.report/1`) and `surfaces.csv`. Writers only: they
//! never compute a measurement.

pub mod bcf;
pub mod csv;
pub mod deviations;
pub mod explain;
pub mod html;
pub mod json;
pub mod zip;

use crate::design::{Design, Surface, ZoneKind};
use crate::judge::evidence::{CheckVerdict, Evidence, EvidenceRules};
use crate::judge::surface::{SurfaceEvidence, SurfaceJudgement};
use serde::Serialize;

pub use crate::geom::r6;
pub use crate::judge::surface::Status;

/// The contract's schema tag.
pub const SCHEMA: &str = "plumb.report/1";

/// The whole report, field for field as in `REPORT-CONTRACT.md`, plus extensions.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Always [`SCHEMA`].
    pub schema: &'static str,
    /// The design that was checked.
    pub design: DesignInfo,
    /// The scan that was checked.
    pub scan: ScanInfo,
    /// Scan-to-design registration.
    pub registration: RegistrationInfo,
    /// Every design surface, once.
    pub surfaces: Vec<SurfaceReport>,
    /// Counts and the verdict.
    pub summary: Summary,
    /// Extension: the rule set applied.
    pub rules: RulesInfo,
    /// Extension: what cleaning and segmentation did.
    pub processing: ProcessingInfo,
}

/// Design file and counts.
#[derive(Debug, Clone, Serialize)]
pub struct DesignInfo {
    /// Path as given.
    pub path: String,
    /// Number of elements.
    pub elements: usize,
    /// Number of visible surfaces.
    pub surfaces: usize,
    /// Extension, IFC designs: entities that could not be built (listed by `plumb surfaces`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped_entities: Option<usize>,
}

/// Scan file and counts.
#[derive(Debug, Clone, Serialize)]
pub struct ScanInfo {
    /// Path as given.
    pub path: String,
    /// Points read from the file (for a mesh scan: points sampled on it).
    pub points_read: u64,
    /// Points left after downsampling and outlier removal.
    pub points_used: u64,
    /// The station files streamed, in order, when there was more than one.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub files: Vec<ScanFileInfo>,
}

/// One station file of a scan.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ScanFileInfo {
    /// Path.
    pub path: String,
    /// Points read from it (for a mesh: points sampled on it).
    pub points_read: u64,
}

/// Registration result.
#[derive(Debug, Clone, Serialize)]
pub struct RegistrationInfo {
    /// Row-major 4x4, maps scan coordinates to design coordinates.
    pub transform: [[f64; 4]; 4],
    /// RMS point-to-plane residual of the inliers, metres.
    pub rmse_m: f64,
    /// Fraction of scan points with a design correspondence.
    pub fitness: f64,
    /// ICP iterations.
    pub iterations: usize,
}

/// The design side of a surface: what `plumb surfaces --json` prints for each surface.
#[derive(Debug, Clone, Serialize)]
pub struct DesignSide {
    /// `element:index`.
    pub id: String,
    /// Element name.
    pub element: String,
    /// Zone name, or null.
    pub zone: Option<String>,
    /// `exterior`, `interior`, or null.
    pub zone_kind: Option<ZoneKind>,
    /// Outward unit normal.
    pub normal: [f64; 3],
    /// Area centroid, design frame.
    pub centroid: [f64; 3],
    /// Visible area.
    pub area_m2: f64,
    /// The two in-plane measuring directions.
    pub axes: [[f64; 3]; 2],
    /// Design extents along the axes.
    pub design_dims_m: [f64; 2],
    /// IFC GlobalId of the element (IFC designs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ifc_guid: Option<String>,
    /// IFC class of the element (IFC designs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ifc_class: Option<String>,
}

/// One design surface and what the scan says about it.
#[derive(Debug, Clone, Serialize)]
pub struct SurfaceReport {
    /// The design fields.
    #[serde(flatten)]
    pub design: DesignSide,
    /// The verdict.
    pub status: Status,
    /// Matched scan region(s), e.g. `r17` or `r17+r20`.
    pub scan_region: Option<String>,
    /// Matching distance (thesis metric).
    pub match_distance_m: Option<f64>,
    /// Observed fraction of the visible area, 0..1.
    pub coverage: Option<f64>,
    /// Built extents; a side whose end was not observed is null.
    pub built_dims_m: Option<[Option<f64>; 2]>,
    /// Built minus design per side.
    pub delta_m: Option<[Option<f64>; 2]>,
    /// Deviation in % of the design length per side.
    pub delta_pct: Option<[Option<f64>; 2]>,
    /// Signed distance of the built plane from the design plane along `normal`.
    pub offset_m: Option<f64>,
    /// Limits exceeded beyond the uncertainty (0, 1, 2).
    pub foul: Option<u8>,
    /// Extension: expanded uncertainty (k = 2) per side, metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uncertainty_m: Option<[f64; 2]>,
    /// Extension: how each end was found, `[[u_min, u_max], [v_min, v_max]]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ends: Option<[[crate::measure::EndSource; 2]; 2]>,
    /// Extension: the evidence behind each end, `[[u_min, u_max], [v_min, v_max]]`: what
    /// `plumb check --explain` prints.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end_evidence: Option<[[EndReport; 2]; 2]>,
    /// Extension: the element was found built this far from its design position (design
    /// frame, metres) and was measured there; absent when it stands where designed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub element_shift_m: Option<[f64; 3]>,
    /// Extension: what each side measures (plan, elevation, clear_plan, clear_elevation,
    /// opening), which decides the limits of packs with tables.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub side_kinds: Option<[crate::judge::SideKind; 2]>,
    /// Extension: the limits applied to each side, metres (all must hold).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limits_m: Option<[Vec<f64>; 2]>,
    /// Extension: DIN 18202 straightedge flatness on the assigned points.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flatness: Option<crate::judge::flatness::FlatnessReport>,
    /// Extension: why no scan can measure the surface (`foundation`, `underside`,
    /// `too_narrow`), when its status is `not_measurable`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub not_measurable: Option<crate::design::measurable::Unmeasurable>,
    /// Extension: false when `--scope` leaves the surface out of the verdict and the summary
    /// (it is still measured and listed); absent when it is in scope.
    #[serde(skip_serializing_if = "is_true")]
    pub in_scope: bool,
}

/// The evidence for one end of a side (see [`crate::measure::EndEvidence`]), positions along
/// the side's axis in the surface's own frame, metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EndReport {
    /// How the end was located.
    pub source: crate::measure::EndSource,
    /// Design position.
    pub design_m: f64,
    /// The position taken; absent when unobserved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub built_m: Option<f64>,
    /// Its standard uncertainty (k = 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<f64>,
    /// Where the points stop, when they show an edge.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_m: Option<f64>,
    /// The surface whose built plane bounds the end, when one was usable.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounded_by: Option<String>,
    /// Where that plane puts the end.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounding_m: Option<f64>,
    /// End bands the edge was looked for in.
    pub bands: usize,
    /// The surface runs on flush into a coplanar face here: no edge can show the seam.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub flush: bool,
}

/// The end reports of a measurement, naming bounding surfaces by their ids.
pub fn end_reports(m: &crate::measure::Measurement, surfaces: &[Surface]) -> [[EndReport; 2]; 2] {
    m.evidence.map(|axis| {
        axis.map(|e| EndReport {
            source: e.source,
            design_m: r6(e.design_m),
            built_m: e.at_m.map(r6),
            sigma_m: e.sigma_m.map(r6),
            edge_m: e.edge_m.map(r6),
            bounded_by: e
                .bounded_by
                .and_then(|j| surfaces.get(j))
                .map(|t| t.id.clone()),
            bounding_m: e.bounding_m.map(r6),
            bands: e.bands,
            flush: e.flush,
        })
    })
}

fn is_true(b: &bool) -> bool {
    *b
}

/// Counts and the verdict, over the surfaces in scope (all of them without `--scope`).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Design surfaces.
    pub surfaces: usize,
    /// Surfaces matched to the scan.
    pub matched: usize,
    /// Surfaces out of limits.
    pub out_of_limits: usize,
    /// Of those, on the exterior zone.
    pub exterior_out_of_limits: usize,
    /// Of those, on interior zones.
    pub interior_out_of_limits: usize,
    /// `compliant`, `out_of_limits` or `inconclusive` (exit 0, 1, 3).
    pub verdict: CheckVerdict,
    /// True only when the verdict is `compliant`.
    pub compliant: bool,
    /// Why the verdict is what it is, in one line.
    pub reason: String,
    /// Surfaces that could not be decided.
    pub undecidable: usize,
    /// Surfaces not found in the scan.
    pub not_found: usize,
    /// Surfaces matched but too little observed.
    pub insufficient_coverage: usize,
    /// Extension: surfaces no scan can measure (see the surfaces' `not_measurable`); they
    /// count in no evidence share.
    pub not_measurable: usize,
    /// Scan regions that matched no design surface (clutter).
    pub unmatched_regions: usize,
    /// Extension: the figures the verdict was decided on.
    pub evidence: EvidenceInfo,
}

/// The figures behind `summary.verdict`.
#[derive(Debug, Clone, Serialize)]
pub struct EvidenceInfo {
    /// Share of the registered scan's points on matched design surfaces, 0..1.
    pub scan_on_design: f64,
    /// Design surface area in scope, m².
    pub area_m2: f64,
    /// Of it, found in the scan (matched to a scan region), m².
    pub found_area_m2: f64,
    /// Of it, proven within limits, m².
    pub proven_ok_area_m2: f64,
    /// `proven_ok_area_m2 / area_m2`.
    pub proven_ok_share: f64,
    /// The rules' thresholds that applied.
    pub rules: EvidenceRules,
    /// The `--scope` names (zones, elements, GlobalIds or IFC classes); absent for the whole design.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scope: Option<Vec<String>>,
}

impl Summary {
    /// Counts the statuses of the surfaces in scope and decides the verdict from them, the
    /// share of the scan on the design and the evidence rules.
    pub fn from_surfaces(
        surfaces: &[SurfaceReport],
        unmatched_regions: usize,
        scan_on_design: f64,
        rules: &EvidenceRules,
        scope: Option<Vec<String>>,
    ) -> Summary {
        let judged: Vec<&SurfaceReport> = surfaces.iter().filter(|s| s.in_scope).collect();
        let count = |st: Status| judged.iter().filter(|s| s.status == st).count();
        let out = |k: ZoneKind| {
            judged
                .iter()
                .filter(|s| s.status == Status::OutOfLimits && s.design.zone_kind == Some(k))
                .count()
        };
        // Folded from +0 (an empty f64 sum is -0, which would print as "-0 %").
        let area = |keep: &dyn Fn(&SurfaceReport) -> bool| {
            judged
                .iter()
                .filter(|s| keep(s))
                .fold(0.0, |a, s| a + s.design.area_m2)
        };
        // What no scan can measure is no evidence either way.
        let area_m2 = area(&|s| s.status != Status::NotMeasurable);
        let found_m2 = area(&|s| s.scan_region.is_some());
        let proven_ok_m2 = area(&|s| s.status == Status::Ok);
        let out_of_limits = count(Status::OutOfLimits);
        let evidence = Evidence {
            scan_on_design,
            area_m2,
            found_m2,
            proven_ok_m2,
            out_of_limits,
        };
        let (verdict, reason) = crate::judge::evidence::decide(&evidence, rules);
        Summary {
            surfaces: judged.len(),
            matched: judged.iter().filter(|s| s.scan_region.is_some()).count(),
            out_of_limits,
            exterior_out_of_limits: out(ZoneKind::Exterior),
            interior_out_of_limits: out(ZoneKind::Interior),
            verdict,
            compliant: verdict == CheckVerdict::Compliant,
            reason,
            undecidable: count(Status::Undecidable),
            not_found: count(Status::NotFound),
            insufficient_coverage: count(Status::InsufficientCoverage),
            not_measurable: count(Status::NotMeasurable),
            unmatched_regions,
            evidence: EvidenceInfo {
                scan_on_design: r6(scan_on_design),
                area_m2: r6(area_m2),
                found_area_m2: r6(found_m2),
                proven_ok_area_m2: r6(proven_ok_m2),
                proven_ok_share: r6(evidence.proven_ok_share()),
                rules: *rules,
                scope,
            },
        }
    }
}

/// The rules applied.
#[derive(Debug, Clone, Serialize)]
pub struct RulesInfo {
    /// Pack name (a rules file's `name`).
    pub name: String,
    /// Absolute limit, metres, when every side has the same one (else null: see `limits_m`).
    pub abs_m: Option<f64>,
    /// Relative limit, percent, when every side has the same one.
    pub rel_pct: Option<f64>,
    /// Where the pack's numbers come from.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// True when the pack judges flatness.
    pub flatness: bool,
}

impl RulesInfo {
    /// The summary of a rule pack.
    pub fn of(rules: &crate::judge::Rules) -> RulesInfo {
        let (abs_m, rel_pct) = rules.uniform_abs_rel();
        RulesInfo {
            name: rules.name.clone(),
            abs_m,
            rel_pct,
            source: rules.source.clone(),
            flatness: rules.flatness.is_some(),
        }
    }
}

/// What the stages did, for the record.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ProcessingInfo {
    /// Voxel size the stages after the voxel grid worked at, metres (the working resolution).
    pub voxel_m: f64,
    /// Points removed as statistical outliers.
    pub outliers_removed: u64,
    /// Planar regions found in the scan.
    pub regions: usize,
    /// Mesh repair summary for a mesh scan.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scan_mesh_repair: Option<String>,
    /// The voxel asked for, the memory budget, and what the budget made of them.
    pub resolution: crate::clean::resolution::WorkingResolution,
}

/// What the report files are drawn from.
#[derive(Debug, Clone, Copy)]
pub struct ReportInputs<'a> {
    /// The report.
    pub report: &'a Report,
    /// The registered, cleaned scan (design frame).
    pub positions: &'a [crate::geom::Point3<f64>],
    /// The design surfaces, in report order.
    pub surfaces: &'a [Surface],
    /// Signed distance of each of `positions` to the design, metres (NaN: no surface near).
    pub deviations: &'a [f32],
    /// Creation time of the BCF topics (seconds since the epoch; the scan file's mtime keeps
    /// the archive reproducible).
    pub created_unix_s: u64,
}

/// The files [`write_all`] writes.
pub const FILES: [&str; 6] = [
    "report.json",
    "surfaces.csv",
    "report.html",
    "deviations.ply",
    "design_foul.ply",
    "issues.bcfzip",
];

/// Writes every report file into `dir`; returns their names ([`FILES`]).
pub fn write_all(
    dir: &std::path::Path,
    inp: &ReportInputs<'_>,
) -> crate::error::Result<[&'static str; 6]> {
    let r = inp.report;
    json::write_report(&dir.join(FILES[0]), r)?;
    csv::write_surfaces_csv(&dir.join(FILES[1]), r)?;
    let d = inp.deviations;
    html::write_html(&dir.join(FILES[2]), r, inp.surfaces, d)?;
    deviations::write_deviations(&dir.join(FILES[3]), inp.positions, d)?;
    deviations::write_design_foul(&dir.join(FILES[4]), r, inp.surfaces)?;
    bcf::write_bcf(&dir.join(FILES[5]), r, &bcf::rfc3339(inp.created_unix_s))?;
    Ok(FILES)
}

fn v3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [r6(v.x), r6(v.y), r6(v.z)]
}

/// The design fields of a surface.
pub fn design_side(design: &Design, s: &Surface) -> DesignSide {
    let el = design.elements.get(s.element);
    DesignSide {
        id: s.id.clone(),
        element: el.map(|e| e.name.clone()).unwrap_or_default(),
        zone: s.zone.clone(),
        zone_kind: s.zone_kind,
        normal: v3(&s.frame.normal),
        centroid: v3(&s.centroid.coords),
        area_m2: r6(s.area),
        axes: [v3(&s.frame.u), v3(&s.frame.v)],
        design_dims_m: s.dims().map(r6),
        ifc_guid: el.and_then(|e| e.ifc_guid.clone()),
        ifc_class: el.and_then(|e| e.ifc_class.clone()),
    }
}

/// A surface report with the design fields only and status `not_found`.
pub fn design_surface_report(design: &Design, s: &Surface) -> SurfaceReport {
    SurfaceReport {
        design: design_side(design, s),
        status: Status::NotFound,
        scan_region: None,
        match_distance_m: None,
        coverage: None,
        built_dims_m: None,
        delta_m: None,
        delta_pct: None,
        offset_m: None,
        foul: None,
        uncertainty_m: None,
        ends: None,
        end_evidence: None,
        element_shift_m: None,
        side_kinds: None,
        limits_m: None,
        flatness: None,
        not_measurable: None,
        in_scope: true,
    }
}

/// The report of one judged surface: the design fields, what the stages found, and the
/// judgement, rounded to the report's precision ([`r6`]).
pub fn surface_report(
    design: &Design,
    s: &Surface,
    ev: &SurfaceEvidence<'_>,
    j: SurfaceJudgement,
) -> SurfaceReport {
    let mut r = design_surface_report(design, s);
    r.side_kinds = Some(ev.kinds);
    r.limits_m = Some(j.limits.map(|l| l.into_iter().map(r6).collect()));
    r.status = j.status;
    r.foul = j.foul;
    r.flatness = j.flatness;
    r.not_measurable = ev.unmeasurable;
    let Some(m) = ev.matched else {
        return r;
    };
    r.scan_region = Some(m.region_label.clone());
    r.match_distance_m = Some(r6(m.distance));
    let Some(meas) = ev.measured else {
        return r;
    };
    let design_dims = s.dims();
    r.coverage = Some(r6(meas.coverage));
    // Measured from where the element was located; reported from where it was designed.
    r.offset_m = Some(r6(meas.offset + s.frame.normal.dot(&ev.shift)));
    if ev.shift != crate::geom::Vector3::zeros() {
        r.element_shift_m = Some([0, 1, 2].map(|k| r6(ev.shift[k])));
    }
    r.built_dims_m = Some(meas.built.map(|b| b.map(r6)));
    r.delta_m = Some([0, 1].map(|k| meas.built[k].map(|b| r6(b - design_dims[k]))));
    r.delta_pct = Some([0, 1].map(|k| {
        meas.built[k]
            .filter(|_| design_dims[k] > 0.0)
            .map(|b| r6((b - design_dims[k]) / design_dims[k] * 100.0))
    }));
    r.uncertainty_m = Some(meas.uncertainty.map(r6));
    r.ends = Some(meas.ends());
    r
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geom::{PlaneFrame, Point2, Point3, UnitVector3, Vector3};

    /// A box building 5.5 x 4 x 3 m: south and north walls (w1), east wall (w2), slab top (s1),
    /// two column faces (c1). Shared by the report writers' tests.
    pub(crate) fn sample_surfaces() -> Vec<Surface> {
        let mk =
            |id: &str, element: usize, o: [f64; 3], n: [f64; 3], w: f64, h: f64, zone: bool| {
                let frame = PlaneFrame::with_surface_axes(
                    Point3::from(o),
                    UnitVector3::new_normalize(Vector3::from(n)),
                );
                let ring = vec![
                    Point2::new(-w / 2.0, -h / 2.0),
                    Point2::new(w / 2.0, -h / 2.0),
                    Point2::new(w / 2.0, h / 2.0),
                    Point2::new(-w / 2.0, h / 2.0),
                ];
                Surface {
                    id: id.into(),
                    element,
                    frame,
                    rings: vec![ring],
                    centroid: Point3::from(o),
                    area: w * h,
                    extent: [[-w / 2.0, w / 2.0], [-h / 2.0, h / 2.0]],
                    zone: zone.then(|| "z_ext_1".to_string()),
                    zone_kind: zone.then_some(ZoneKind::Exterior),
                }
            };
        vec![
            mk(
                "w1:0",
                0,
                [2.75, 0.0, 1.5],
                [0.0, -1.0, 0.0],
                5.5,
                3.0,
                true,
            ),
            mk("w1:1", 0, [2.75, 4.0, 1.5], [0.0, 1.0, 0.0], 5.5, 3.0, true),
            mk("w2:0", 1, [5.5, 2.0, 1.5], [1.0, 0.0, 0.0], 4.0, 3.0, true),
            mk("s1:0", 2, [2.75, 2.0, 3.0], [0.0, 0.0, 1.0], 5.5, 4.0, true),
            mk("c1:0", 3, [1.0, 1.0, 1.5], [1.0, 0.0, 0.0], 0.3, 3.0, false),
            mk(
                "c1:1",
                3,
                [0.85, 0.85, 1.5],
                [0.0, -1.0, 0.0],
                0.3,
                3.0,
                false,
            ),
        ]
    }

    /// A report over [`sample_surfaces`]: w1:0 out of limits (foul 2), w1:1 ok, w2:0
    /// undecidable, s1:0 ok, c1:0 not found, c1:1 insufficient coverage.
    pub(crate) fn sample_report() -> Report {
        let surfaces = sample_surfaces();
        let mut design = Design::default();
        for name in ["w1", "w2", "s1", "c1"] {
            design.elements.push(crate::design::Element {
                name: name.into(),
                mesh: Default::default(),
                ifc_guid: (name == "w1").then(|| "2O2Fr$t4X7Zf8NOew3FLOH".to_string()),
                ifc_class: (name == "w1").then(|| "IfcWall".to_string()),
                storey: None,
            });
        }
        let statuses = [
            (Status::OutOfLimits, Some(2), [5.62, 3.0]),
            (Status::Ok, Some(0), [5.51, 3.0]),
            (Status::Undecidable, Some(0), [4.079, 3.0]),
            (Status::Ok, Some(0), [5.5, 4.0]),
            (Status::NotFound, None, [0.0, 0.0]),
            (Status::InsufficientCoverage, None, [0.0, 0.0]),
        ];
        let reports: Vec<SurfaceReport> = surfaces
            .iter()
            .zip(statuses)
            .map(|(s, (st, foul, built))| {
                let mut r = design_surface_report(&design, s);
                r.status = st;
                r.foul = foul;
                r.limits_m = Some([vec![0.1, 0.02 * s.dims()[0]], vec![0.1, 0.02 * s.dims()[1]]]);
                r.side_kinds = Some([
                    crate::judge::SideKind::Plan,
                    crate::judge::SideKind::Elevation,
                ]);
                if foul.is_some() {
                    let d = s.dims();
                    r.scan_region = Some("r1".into());
                    r.coverage = Some(0.9);
                    r.built_dims_m = Some(built.map(Some));
                    r.delta_m = Some([0, 1].map(|k| Some(r6(built[k] - d[k]))));
                    r.delta_pct = Some([0, 1].map(|k| Some(r6((built[k] - d[k]) / d[k] * 100.0))));
                    r.offset_m = Some(0.003);
                    r.uncertainty_m = Some([0.004, 0.004]);
                }
                r
            })
            .collect();
        Report {
            schema: SCHEMA,
            design: DesignInfo {
                path: "/data/house.obj".into(),
                elements: 4,
                surfaces: reports.len(),
                skipped_entities: None,
            },
            scan: ScanInfo {
                path: "/data/house.laz".into(),
                points_read: 1000,
                points_used: 900,
                files: Vec::new(),
            },
            registration: RegistrationInfo {
                transform: [
                    [1.0, 0.0, 0.0, 0.0],
                    [0.0, 1.0, 0.0, 0.0],
                    [0.0, 0.0, 1.0, 0.0],
                    [0.0, 0.0, 0.0, 1.0],
                ],
                rmse_m: 0.004,
                fitness: 0.97,
                iterations: 12,
            },
            summary: Summary::from_surfaces(
                &reports,
                0,
                1.0,
                &crate::judge::EvidenceRules::default(),
                None,
            ),
            surfaces: reports,
            rules: RulesInfo::of(&crate::judge::Rules::greek_nok()),
            processing: ProcessingInfo::default(),
        }
    }

    #[test]
    fn greek_rules_info_keeps_the_contract_numbers() {
        let r = sample_report();
        let v = serde_json::to_value(&r.rules).unwrap();
        assert_eq!(v["name"], "greek-nok");
        assert_eq!(v["abs_m"], 0.1);
        assert_eq!(v["rel_pct"], 2.0);
        assert_eq!(r.summary.out_of_limits, 1);
    }
}
