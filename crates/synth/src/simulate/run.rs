//! `plumb simulate` end to end: read the design, place the stations, scan, and write the scan
//! and its truth (both atomically).

use super::{
    apply_edits, auto_stations, floor_stations, read_stations, scene_of, simulate,
    stations::ground_level, surface_truth, AsBuilt, Edit, SimOptions, SimScan, Station,
    StationOptions, SurfaceSeen,
};
use plumb::check::{prepare_design, PreparedDesign};
use plumb::error::{Error, Result};
use plumb::geom::{iso_to_rows, Isometry3};
use plumb::progress::Progress;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Schema of the truth file.
pub const TRUTH_SCHEMA: &str = "plumb.simulate/1";

/// What to simulate and where to write it.
#[derive(Debug, Clone)]
pub struct SimRequest {
    /// The design (`.ifc` or `.obj`).
    pub design: PathBuf,
    /// Optional zone model (rooms give stations when the design has no IfcSpaces).
    pub zones: Option<PathBuf>,
    /// Planned stations (one per line); `None`: placed automatically.
    pub stations: Option<PathBuf>,
    /// The scan to write: `.las`, `.laz` or `.ply`.
    pub scan: PathBuf,
    /// The truth JSON to write.
    pub truth: PathBuf,
    /// How the stations scan.
    pub options: SimOptions,
    /// How stations are placed automatically.
    pub placement: StationOptions,
    /// Cell of the seen-share grid on each surface, metres.
    pub coverage_cell_m: f64,
    /// Where the scanner's frame stands relative to the design (design → scan): the scan is
    /// written in its own frame, as an unregistered survey is; identity writes it in the design's.
    pub pose: Isometry3<f64>,
    /// How the building is built other than designed; empty: exactly as designed.
    pub edits: Vec<Edit>,
}

/// The truth's record of how the scan was made.
#[derive(Debug, Serialize)]
pub struct TruthOptions {
    /// How the stations scanned.
    #[serde(flatten)]
    pub scan: SimOptions,
    /// The as-built edits, in the order given.
    pub edits: Vec<Edit>,
}

/// The truth file.
#[derive(Debug, Serialize)]
pub struct SimTruth {
    /// [`TRUTH_SCHEMA`].
    pub schema: &'static str,
    /// The design, as given.
    pub design: String,
    /// How the stations scanned, and how the building was built.
    pub options: TruthOptions,
    /// The stations.
    pub stations: Vec<Station>,
    /// Rays cast, and points written (outliers included).
    pub rays: u64,
    /// Points written.
    pub points: usize,
    /// Of those, outliers.
    pub outliers: usize,
    /// Cell of the seen-share grid, metres.
    pub coverage_cell_m: f64,
    /// Row-major 4x4 mapping scan coordinates to design coordinates: what registration must find.
    pub scan_to_design: [[f64; 4]; 4],
    /// Per design surface, in `plumb surfaces` order.
    pub surfaces: Vec<SurfaceSeen>,
}

/// Runs the simulation and writes the scan and the truth; returns the truth.
pub fn simulate_design(req: &SimRequest, progress: &dyn Progress) -> Result<SimTruth> {
    check_request(req)?;
    let prepared = prepare_design(&req.design, req.zones.as_deref())?;
    let built = apply_edits(&prepared.design, &req.edits)?;
    let ground = ground_level(&prepared.design);
    let design_scene = scene_of(&prepared.design, ground, &req.options);
    // The survey is planned on the design, so the stations stand where the design puts them
    // whatever was built.
    let stations = place_stations(req, &prepared, &design_scene)?;
    let scene = if req.edits.is_empty() {
        design_scene
    } else {
        drop(design_scene);
        scene_of(&built.design, ground, &req.options)
    };
    progress.start("scan", Some(stations.len() as u64));
    let mut scan = simulate(&scene, &stations, &req.options);
    progress.finish("scan");
    back_to_design(&built, &mut scan);
    if scan.positions.is_empty() {
        return Err(Error::unusable(
            &req.design,
            "the stations see nothing of the design",
        ));
    }
    let truth = truth_of(req, &prepared, &built, stations, &scan);
    if req.pose != Isometry3::identity() {
        for p in &mut scan.positions {
            *p = req.pose * *p;
        }
    }
    write_scan(&req.scan, &scan)?;
    let text = serde_json::to_string_pretty(&truth)
        .map_err(|e| Error::Usage(format!("{}: {e}", req.truth.display())))?;
    plumb::write::atomic_write(&req.truth, |w| {
        std::io::Write::write_all(w, text.as_bytes())?;
        std::io::Write::write_all(w, b"\n")
    })?;
    Ok(truth)
}

/// The planned stations, or else stations placed on the design.
fn place_stations(
    req: &SimRequest,
    prepared: &PreparedDesign,
    scene: &super::Scene,
) -> Result<Vec<Station>> {
    let stations = match &req.stations {
        Some(p) => read_stations(p)?,
        None => {
            let mut st = auto_stations(&prepared.design, &prepared.zones, &req.placement);
            // A design without rooms (no IfcSpace, no zone model) is still scanned inside, as
            // a surveyor would: from every covered floor.
            if !st.iter().any(|s| !s.name.starts_with("ring-")) {
                st.extend(floor_stations(&prepared.surfaces, scene, &req.placement));
            }
            st
        }
    };
    if stations.is_empty() {
        return Err(Error::unusable(&req.design, "no station could be placed"));
    }
    Ok(stations)
}

/// Takes every element return back through its element's edit, so the truth can judge it
/// against the design surface it was built from; the positions written stay as built. Outliers
/// and ground returns, which belong to no element, are left as they are.
fn back_to_design(built: &AsBuilt, scan: &mut SimScan) {
    for (x, src) in scan.exact.iter_mut().zip(&mut scan.source) {
        if let Some(&e) = built.design_index.get(*src as usize) {
            *src = e as u32;
            *x = built.to_design(e, x);
        }
    }
}

fn check_request(req: &SimRequest) -> Result<()> {
    let o = &req.options;
    if !(o.step_deg > 0.0 && o.step_deg <= 10.0) {
        return Err(Error::Usage(format!(
            "--step must be in (0, 10] degrees, got {}",
            o.step_deg
        )));
    }
    if !(o.range_noise_m >= 0.0 && o.range_noise_m < 1.0) {
        return Err(Error::Usage(format!(
            "--noise must be in [0, 1) m, got {}",
            o.range_noise_m
        )));
    }
    if !(0.0..=0.5).contains(&o.outlier_fraction) {
        return Err(Error::Usage(format!(
            "--outliers must be in [0, 0.5], got {}",
            o.outlier_fraction
        )));
    }
    if req.coverage_cell_m.is_nan() || req.coverage_cell_m <= 0.0 {
        return Err(Error::Usage("the coverage cell must be positive".into()));
    }
    scan_kind(&req.scan).map(|_| ())
}

/// `true` for LAZ, `false` for LAS; `None` for PLY.
fn scan_kind(path: &Path) -> Result<Option<bool>> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "las" => Ok(Some(false)),
        "laz" => Ok(Some(true)),
        "ply" => Ok(None),
        _ => Err(Error::Usage(format!(
            "--scan {}: the simulated scan is written as .las, .laz or .ply",
            path.display()
        ))),
    }
}

fn write_scan(path: &Path, scan: &SimScan) -> Result<()> {
    match scan_kind(path)? {
        Some(compress) => plumb::write::write_las(path, &scan.positions, None, compress),
        None => plumb::write::write_ply_points(path, &scan.positions, &Default::default()),
    }
}

fn truth_of(
    req: &SimRequest,
    prepared: &PreparedDesign,
    built: &AsBuilt,
    stations: Vec<Station>,
    scan: &SimScan,
) -> SimTruth {
    let mut surfaces = surface_truth(
        scan,
        &prepared.surfaces,
        prepared.design.elements.len(),
        req.coverage_cell_m,
    );
    built.annotate(&mut surfaces, &prepared.surfaces);
    SimTruth {
        schema: TRUTH_SCHEMA,
        design: req.design.display().to_string(),
        options: TruthOptions {
            scan: req.options,
            edits: req.edits.clone(),
        },
        stations,
        rays: scan.rays,
        points: scan.positions.len(),
        outliers: scan
            .source
            .iter()
            .filter(|&&s| s == super::SRC_OUTLIER)
            .count(),
        coverage_cell_m: req.coverage_cell_m,
        scan_to_design: iso_to_rows(&req.pose.inverse()),
        surfaces,
    }
}
