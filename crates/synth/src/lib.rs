//! Deterministic generated buildings, as-built variants and scans, with their truth.
//!
//! A building is a set of axis-aligned boxes (columns, beams, walls, a slab) derived from
//! [`BuildingParams`]; openings are boxes cut from their host wall. As-built variants change the
//! parameters, never a mesh.
//!
//! **Truth** is what a perfect checker must report: the visible design surfaces with their
//! dimensions, zones and as-built counterparts, the deltas and fouls, and the number of planar
//! regions of the as-built skin. It is computed independently of the rest of plumb (no
//! polygon booleans, no segmentation, no repair): every box breakpoint along each axis makes a
//! grid of cells (coordinates in integer micrometres, so exact), each cell is labelled with the
//! element occupying it (openings and rooms are empty), and a cell face between element E and
//! an empty cell is visible skin of E. Visible faces grouped by (element, plane, orientation)
//! and split into 4-connected components are the surfaces. Design and built surfaces
//! correspond by opening id for reveals and otherwise by the largest overlap after mapping the
//! built grid back onto the design grid through the element boxes (which keep their order in
//! every variant), so that a face keeps its identity when the building grows.

pub mod building;
pub mod eval;
pub mod files;
pub mod grid;
pub mod ground;
pub mod mesh_artefacts;
pub mod params;
pub mod pose;
pub mod scan;
pub mod simulate;
pub mod truth;

pub use building::{Building, ElementBox, ElementKind, IBox, OpeningBox, RoomBox};
pub use grid::{design_mesh, zones_mesh};
pub use mesh_artefacts::{artefact_mesh, ArtefactStats};
pub use params::{BuildingParams, OpeningParams};
pub use pose::Pose;
pub use scan::{
    clutter_boxes, default_stations, sample_scan, SampledScan, ScanCounts, ScanOptions,
};
pub use truth::{visible_skin, BuiltSurface, SkinSurface, Truth, TruthSummary, TruthSurface};

/// A design, its as-built counterpart and the truth between them.
#[derive(Debug, Clone)]
pub struct Case {
    /// Case name (`thesis_1`..`thesis_4`).
    pub name: String,
    /// The as-designed building.
    pub design: Building,
    /// The as-built building.
    pub built: Building,
    /// The truth.
    pub truth: Truth,
}

/// The thesis building as designed.
pub fn thesis_design() -> Building {
    Building::new(&BuildingParams::thesis())
}

/// Thesis case `k` (see [`BuildingParams::thesis_variant`]; k = 0 is built exactly as designed).
pub fn thesis_case(k: u8) -> Case {
    plan_case("thesis", &BuildingParams::thesis(), k)
}

/// Case `k` of any plan: the plan as designed, built as its [`BuildingParams::variant`] `k`.
pub fn plan_case(plan: &str, params: &BuildingParams, k: u8) -> Case {
    let design = Building::new(params);
    let built = Building::new(&params.variant(k));
    let name = format!("{plan}_{}", k.min(4));
    let truth = Truth::new(&name, &design, &built);
    Case {
        name,
        design,
        built,
        truth,
    }
}
