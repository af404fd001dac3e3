//! The report: `report.json` (schema `plumb.report/1`) and `surfaces.csv`. Writers only: they
//! never compute a measurement.

pub mod csv;
pub mod json;

use crate::design::{Design, Surface, ZoneKind};
use serde::Serialize;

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
}

/// Counts and the verdict.
#[derive(Debug, Clone, Default, Serialize)]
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
    /// True when no surface is out of limits.
    pub compliant: bool,
    /// Surfaces that could not be decided.
    pub undecidable: usize,
    /// Surfaces not found in the scan.
    pub not_found: usize,
    /// Surfaces matched but too little observed.
    pub insufficient_coverage: usize,
    /// Scan regions that matched no design surface (clutter).
    pub unmatched_regions: usize,
}

impl Summary {
    /// Counts the surfaces' statuses.
    pub fn from_surfaces(surfaces: &[SurfaceReport], unmatched_regions: usize) -> Summary {
        let count = |st: Status| surfaces.iter().filter(|s| s.status == st).count();
        let out = |k: ZoneKind| {
            surfaces
                .iter()
                .filter(|s| s.status == Status::OutOfLimits && s.design.zone_kind == Some(k))
                .count()
        };
        let out_of_limits = count(Status::OutOfLimits);
        Summary {
            surfaces: surfaces.len(),
            matched: surfaces.iter().filter(|s| s.scan_region.is_some()).count(),
            out_of_limits,
            exterior_out_of_limits: out(ZoneKind::Exterior),
            interior_out_of_limits: out(ZoneKind::Interior),
            compliant: out_of_limits == 0,
            undecidable: count(Status::Undecidable),
            not_found: count(Status::NotFound),
            insufficient_coverage: count(Status::InsufficientCoverage),
            unmatched_regions,
        }
    }
}

/// The rules applied.
#[derive(Debug, Clone, Serialize)]
pub struct RulesInfo {
    /// Preset or file name.
    pub name: String,
    /// Absolute limit, metres.
    pub abs_m: f64,
    /// Relative limit, percent.
    pub rel_pct: f64,
}

/// What the stages did, for the record.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ProcessingInfo {
    /// Voxel size used, metres.
    pub voxel_m: f64,
    /// Points removed as statistical outliers.
    pub outliers_removed: u64,
    /// Planar regions found in the scan.
    pub regions: usize,
    /// Mesh repair summary for a mesh scan.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scan_mesh_repair: Option<String>,
}

/// Rounds to 0.1 µm (or 1e-6 relative for unitless values): keeps the JSON readable and free of
/// last-bit noise without losing any meaningful digit.
pub fn r6(x: f64) -> f64 {
    if x.is_finite() {
        (x * 1e7).round() / 1e7
    } else {
        x
    }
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
    }
}
