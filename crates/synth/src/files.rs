//! Writes generated cases to files: the design OBJ, the zone OBJ, a scan in any supported
//! format and `truth.json`. Used by the demo, the integration tests, the benches and
//! `fixtures/`.

use super::{
    artefact_mesh, design_mesh, sample_scan, thesis_case, zones_mesh, Case, Pose, ScanOptions,
    Truth, TruthSummary,
};
use plumb::error::{Error, Result};
use plumb::geom::Point3;
use std::path::{Path, PathBuf};

/// How the as-built capture is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScanKind {
    /// LAS 1.2 point cloud.
    Las,
    /// LAZ (compressed LAS).
    Laz,
    /// Binary PLY vertices.
    Ply,
    /// ASCII x y z.
    Xyz,
    /// The artefact mesh (slivers, unwelded duplicates) as a group-less OBJ.
    MeshObj,
    /// The artefact mesh as binary PLY with faces.
    MeshPly,
}

impl ScanKind {
    /// File extension for the kind.
    pub fn extension(self) -> &'static str {
        match self {
            ScanKind::Las => "las",
            ScanKind::Laz => "laz",
            ScanKind::Ply => "ply",
            ScanKind::Xyz => "xyz",
            ScanKind::MeshObj => "obj",
            ScanKind::MeshPly => "ply",
        }
    }

    /// True for the mesh kinds.
    pub fn is_mesh(self) -> bool {
        matches!(self, ScanKind::MeshObj | ScanKind::MeshPly)
    }
}

/// The files of one written case.
#[derive(Debug, Clone)]
pub struct CaseFiles {
    /// Design model, one group per element.
    pub design: PathBuf,
    /// Zone model (`z_ext_1`, `z_in_1`, `z_in_2`).
    pub zones: PathBuf,
    /// The scan.
    pub scan: PathBuf,
    /// `truth.json`.
    pub truth_path: PathBuf,
    /// The truth's summary counts.
    pub truth: TruthSummary,
    /// The whole truth (with pose and visible fractions).
    pub full_truth: Truth,
}

/// Writes `case` into `dir` with its as-built captured in `kind` from `pose`.
pub fn write_case(
    dir: &Path,
    case: &Case,
    pose: &Pose,
    kind: ScanKind,
    scan: &ScanOptions,
) -> Result<CaseFiles> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let design = dir.join("design.obj");
    let zones = dir.join("zones.obj");
    plumb::write::write_obj(&design, &design_mesh(&case.design))?;
    plumb::write::write_obj(&zones, &zones_mesh(&case.design))?;
    let scan_path = dir.join(format!(
        "scan{}.{}",
        if kind == ScanKind::MeshPly {
            "_mesh"
        } else {
            ""
        },
        kind.extension()
    ));
    let truth = if kind.is_mesh() {
        let (mesh, _) = artefact_mesh(&case.built, pose, scan.seed);
        match kind {
            ScanKind::MeshObj => plumb::write::write_obj(&scan_path, &mesh)?,
            _ => plumb::write::write_ply_mesh(&scan_path, &mesh, None)?,
        }
        case.truth.clone().with_pose(pose)
    } else {
        let sampled = sample_scan(&case.built, pose, scan);
        write_points(&scan_path, &sampled.positions, kind)?;
        case.truth.clone().with_scan(&sampled)
    };
    let truth_path = dir.join("truth.json");
    let text = serde_json::to_string_pretty(&truth)
        .map_err(|e| Error::Usage(format!("cannot serialise the truth: {e}")))?;
    plumb::write::atomic_write(&truth_path, |w| {
        std::io::Write::write_all(w, text.as_bytes())
    })?;
    Ok(CaseFiles {
        design,
        zones,
        scan: scan_path,
        truth_path,
        truth: truth.summary.clone(),
        full_truth: truth,
    })
}

fn write_points(path: &Path, pts: &[Point3<f64>], kind: ScanKind) -> Result<()> {
    match kind {
        ScanKind::Las => plumb::write::write_las(path, pts, None, false),
        ScanKind::Laz => plumb::write::write_las(path, pts, None, true),
        ScanKind::Ply => plumb::write::write_ply_points(path, pts, &Default::default()),
        _ => plumb::write::atomic_write(path, |w| {
            use std::io::Write;
            for p in pts {
                writeln!(w, "{:.4} {:.4} {:.4}", p.x, p.y, p.z)?;
            }
            Ok(())
        }),
    }
}

/// The demo's case: thesis variant `k`, scanned from a random pose with noise, outliers,
/// clutter and a ground ring, 1.5 M points (about 1.5 cm spacing, what a TLS scan of a room
/// gives after thinning), written as LAZ.
pub fn write_thesis_case(dir: &Path, k: u8, seed: u64) -> Result<CaseFiles> {
    let case = thesis_case(k);
    let opts = ScanOptions {
        clutter: true,
        ground: true,
        seed,
        target_points: 1_500_000,
        ..ScanOptions::default()
    };
    write_case(dir, &case, &Pose::random(), ScanKind::Laz, &opts)
}
