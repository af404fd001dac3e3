//! The `surfaces`, `repair` and `demo` subcommands over the library, so that `main` only
//! parses arguments and prints.

use plumb::check::{self, CheckOptions, CheckOutcome};
use plumb::design::{surfaces, zones, Design};
use plumb::error::{Error, Result};
use plumb::progress::Progress;
use plumb::read;
use plumb::repair::{self, RepairOptions};
use plumb::report;
use plumb::segment::mesh as mesh_segment;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Serialize)]
struct SurfacesJson {
    elements: Vec<surfaces::ElementSummary>,
    surfaces: Vec<report::DesignSide>,
    /// IFC designs: how many entities could not be built, and which.
    #[serde(skip_serializing_if = "Option::is_none")]
    skipped_entities: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    skipped: Option<Vec<String>>,
}

/// The text `plumb surfaces` prints: the design's visible surfaces (a design with groups) or a
/// group-less mesh's coplanar regions after repair; JSON or a table.
pub fn surfaces_listing(
    design_path: &Path,
    zones_path: Option<&Path>,
    json: bool,
) -> Result<String> {
    let is_ifc = design_path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("ifc"));
    let mut skipped = None;
    let (design, surfaces) = if is_ifc {
        let prepared = check::prepare_design(design_path, zones_path)?;
        skipped = Some(prepared.skipped);
        (prepared.design, prepared.surfaces)
    } else {
        groups_or_regions(design_path, zones_path)?
    };
    listing_text(&design, &surfaces, skipped, json)
}

/// A mesh design's elements and surfaces: visible surfaces when it has groups, else the
/// repaired mesh's coplanar regions as one element.
fn groups_or_regions(
    design_path: &Path,
    zones_path: Option<&Path>,
) -> Result<(Design, Vec<plumb::design::Surface>)> {
    let read = read::read_mesh(design_path)?;
    if read.mesh.faces.is_empty() {
        return Err(Error::input(design_path, None, "the mesh has no faces"));
    }
    Ok(if read.has_groups {
        let prepared = check::prepare_design(design_path, zones_path)?;
        (prepared.design, prepared.surfaces)
    } else {
        let (mesh, _) = repair::repair(&read.mesh, &RepairOptions::default());
        let regions = mesh_segment::coplanar_regions(&mesh, &Default::default());
        let mut design = Design::from_mesh(&mesh);
        if design.elements.is_empty() {
            return Err(Error::input(design_path, None, "the mesh has no faces"));
        }
        design.elements.truncate(1);
        let mut surfaces = mesh_segment::region_surfaces(&mesh, &regions);
        if let Some(z) = zones_path {
            let zm = read::read_mesh(z)?;
            let zl = zones::zones_from_mesh(&zm.mesh, z)?;
            zones::assign_zones(&design, &mut surfaces, Some(&zl.zones));
        }
        (design, surfaces)
    })
}

fn listing_text(
    design: &Design,
    surfaces: &[plumb::design::Surface],
    skipped: Option<Vec<String>>,
    json: bool,
) -> Result<String> {
    let sides: Vec<report::DesignSide> = surfaces
        .iter()
        .map(|s| report::design_side(design, s))
        .collect();
    if json {
        let doc = SurfacesJson {
            elements: surfaces::element_summary(design),
            surfaces: sides,
            skipped_entities: skipped.as_ref().map(Vec::len),
            skipped,
        };
        let mut text = serde_json::to_string_pretty(&doc)
            .map_err(|e| Error::Usage(format!("cannot serialise: {e}")))?;
        text.push('\n');
        return Ok(text);
    }
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} elements, {} surfaces",
        design.elements.len(),
        sides.len()
    );
    if let Some(sk) = &skipped {
        let _ = writeln!(out, "{} skipped entities", sk.len());
        for s in sk {
            let _ = writeln!(out, "  skipped {s}");
        }
    }
    let _ = writeln!(
        out,
        "{:<12} {:<10} {:<9} {:>9} {:>9} {:>9}  normal",
        "id", "element", "zone", "area_m2", "dim_u_m", "dim_v_m"
    );
    for s in &sides {
        let zone = s.zone.as_deref().unwrap_or("-");
        let [nx, ny, nz] = s.normal;
        let _ = writeln!(
            out,
            "{:<12} {:<10} {:<9} {:>9.4} {:>9.4} {:>9.4}  [{nx:.3}, {ny:.3}, {nz:.3}]",
            s.id, s.element, zone, s.area_m2, s.design_dims_m[0], s.design_dims_m[1]
        );
    }
    Ok(out)
}

/// `plumb repair IN OUT`: repairs a mesh file and writes it (format by extension); returns the
/// summary of what changed, by cause.
pub fn repair_file(input: &Path, output: &Path, weld_tol: f64, min_area: f64) -> Result<String> {
    if !(weld_tol >= 0.0 && weld_tol.is_finite() && min_area >= 0.0 && min_area.is_finite()) {
        return Err(Error::Usage(
            "--weld-tol and --min-area must be finite and not negative".into(),
        ));
    }
    if same_file(input, output) {
        return Err(Error::Usage(format!(
            "{}: refusing to overwrite the input; name another output",
            output.display()
        )));
    }
    let read = read::read_mesh(input)?;
    let opts = RepairOptions {
        weld_tol,
        min_area,
        ..RepairOptions::default()
    };
    let (mesh, stats) = repair::repair(&read.mesh, &opts);
    let ext = output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "obj" => plumb::write::obj::write_obj(output, &mesh)?,
        "ply" => plumb::write::ply::write_ply_mesh(output, &mesh, None)?,
        _ => return Err(Error::format(output, "output must be .obj or .ply")),
    }
    let mut text = stats.to_string();
    for w in &read.warnings {
        let _ = write!(text, "\nwarning: {}: {w}", input.display());
    }
    Ok(text)
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// What the demo produced.
#[derive(Debug, Clone)]
pub struct Demo {
    /// The check's outcome.
    pub outcome: CheckOutcome,
    /// One line comparing the verdict with the generator's truth.
    pub truth_line: String,
    /// The generated inputs.
    pub inputs: Vec<PathBuf>,
}

/// Generates a thesis case (design, zones, a noisy LAZ scan with clutter, its truth), checks it
/// and writes the report under `out/report`.
pub fn run_demo(out: &Path, case: u8, progress: &dyn Progress) -> Result<Demo> {
    if !(1..=4).contains(&case) {
        return Err(Error::Usage(format!("--case must be 1..4, got {case}")));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let files = plumb_synth::files::write_thesis_case(out, case, 0xD3E0)?;
    let mut opts = CheckOptions::new(&files.design, &files.scan);
    opts.zones = Some(files.zones.clone());
    let outcome = check::check(&opts, progress)?;
    check::write_outputs(&out.join("report"), &outcome)?;
    let t = &files.truth;
    let s = &outcome.report.summary;
    let same_counts = t.exterior_out_of_limits == s.exterior_out_of_limits
        && t.interior_out_of_limits == s.interior_out_of_limits;
    // The verdict is what must agree; plumb may prove fewer surfaces out of limits than the
    // truth holds and leave the rest undecidable (5 cm strips whose 2 % limit is 1 mm).
    let agrees = s.verdict
        == if t.compliant {
            plumb::judge::CheckVerdict::Compliant
        } else {
            plumb::judge::CheckVerdict::OutOfLimits
        };
    let judgement = match (agrees, same_counts) {
        (true, true) => "plumb agrees".to_string(),
        (true, false) => format!(
            "plumb's verdict agrees (plumb proved {} surfaces out of limits; see undecidable)",
            s.out_of_limits
        ),
        (false, _) => "plumb's verdict DISAGREES".to_string(),
    };
    let truth_line = format!(
        "truth (generator): {} out of limits ({} exterior, {} interior), compliant {} -> {judgement}",
        t.exterior_out_of_limits + t.interior_out_of_limits,
        t.exterior_out_of_limits,
        t.interior_out_of_limits,
        t.compliant,
    );
    Ok(Demo {
        outcome,
        truth_line,
        inputs: vec![files.design, files.zones, files.scan],
    })
}

/// The `--explain` text of each named surface; an id the report does not have is a usage
/// error naming it.
pub fn explain_surfaces(report: &serde_json::Value, ids: &[String]) -> anyhow::Result<String> {
    let mut out = String::new();
    for id in ids {
        match plumb::report::explain::explain(report, id) {
            Some(t) => out.push_str(&t),
            None => anyhow::bail!("--explain: no surface '{id}' in the report"),
        }
    }
    Ok(out)
}

/// `plumb explain`: the `--explain` text of surfaces from a saved report.
pub fn explain_report(report: &Path, ids: &[String]) -> anyhow::Result<String> {
    let text = std::fs::read_to_string(report)
        .map_err(|e| anyhow::anyhow!("{}: {e}", report.display()))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: not a plumb report: {e}", report.display()))?;
    explain_surfaces(&json, ids)
}
