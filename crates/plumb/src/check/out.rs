//! The check's files: inputs proven readable and `--out` proven writable before any stage runs,
//! and every report written into a staging folder, then moved into place together.

use super::{CheckOptions, CheckOutcome};
use crate::error::{Error, Result};
use crate::report;
use std::path::{Path, PathBuf};

/// Prefix of the staging folders inside `--out`; the writing process's id follows it, so that a
/// later run can tell a folder left by a killed run from one that a live run is filling.
const STAGING_PREFIX: &str = ".plumb-out.";

/// How old a staging folder without a readable process id must be before it counts as left
/// behind, seconds: no run spends a day writing its reports.
const STALE_STAGING_S: u64 = 24 * 3600;

fn staging_dir(out: &Path) -> Result<tempfile::TempDir> {
    tempfile::Builder::new()
        .prefix(&format!("{STAGING_PREFIX}{}.", std::process::id()))
        .tempdir_in(out)
        .map_err(|e| Error::io(out, e))
}

/// Makes `--out` ready before any stage runs, so that a typo costs nothing: creates it, proves
/// it writable (a staging folder is made and removed), and removes the staging folders that
/// killed runs left behind (plumb's own prefix only, and never a live run's).
pub fn prepare_out(out: &Path) -> Result<()> {
    if out.exists() && !out.is_dir() {
        return Err(Error::Usage(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    drop(staging_dir(out)?);
    let Ok(entries) = std::fs::read_dir(out) else {
        return Ok(());
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(STAGING_PREFIX)) else {
            continue;
        };
        if entry.file_type().is_ok_and(|t| t.is_dir()) && staging_is_stale(rest, &entry) {
            // Best effort: a folder that cannot be removed now is tried again next run.
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
    Ok(())
}

/// Whether the staging folder whose name continues with `rest` was left by a run that ended.
fn staging_is_stale(rest: &str, entry: &std::fs::DirEntry) -> bool {
    let pid = rest.split('.').next().and_then(|p| p.parse::<u32>().ok());
    let proc_fs = Path::new("/proc/self").exists();
    match pid {
        Some(pid) if pid == std::process::id() => false,
        Some(pid) if proc_fs => !Path::new(&format!("/proc/{pid}")).exists(),
        _ => entry
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age.as_secs() > STALE_STAGING_S),
    }
}

/// Fails, naming the file, when an input cannot be read; runs before any stage so that a
/// missing file is reported at once (metadata only: a FIFO is not opened here).
pub fn check_inputs(opts: &CheckOptions) -> Result<()> {
    let inputs = [Some(&opts.design), opts.zones.as_ref()];
    for p in inputs.into_iter().flatten() {
        let m = std::fs::metadata(p).map_err(|e| Error::io(p, e))?;
        if m.is_dir() {
            return Err(Error::input(p, None, "is a directory, not a file"));
        }
    }
    scan_files(opts).map(|_| ())
}

/// The scan files to stream, in order: `scan` and then `more_scans`, each folder replaced by
/// the scan files in it (by extension, sorted by name; not its subfolders).
pub fn scan_files(opts: &CheckOptions) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for p in std::iter::once(&opts.scan).chain(&opts.more_scans) {
        let m = std::fs::metadata(p).map_err(|e| Error::io(p, e))?;
        if !m.is_dir() {
            files.push(p.clone());
            continue;
        }
        let mut inside: Vec<PathBuf> = std::fs::read_dir(p)
            .map_err(|e| Error::io(p, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|f| f.is_file() && crate::read::is_scan_extension(f))
            .collect();
        if inside.is_empty() {
            return Err(Error::input(
                p,
                None,
                format!(
                    "is a folder with no scan files ({})",
                    crate::read::SCAN_EXTENSIONS
                ),
            ));
        }
        inside.sort();
        files.extend(inside);
    }
    Ok(files)
}

/// Writes every report file into `out` (created if missing): `report.json`, `surfaces.csv`,
/// `report.html`, `deviations.ply`, `design_foul.ply`, `issues.bcfzip`. They are all written
/// into a staging folder inside `out` first and moved into place only when every one of them
/// is complete, so an error leaves no half-written or mismatched set behind.
pub fn write_outputs(out: &Path, outcome: &CheckOutcome) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let stage = staging_dir(out)?;
    let created = std::fs::metadata(&outcome.report.scan.path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_secs());
    let names = report::write_all(
        stage.path(),
        &report::ReportInputs {
            report: &outcome.report,
            positions: &outcome.registered.positions,
            surfaces: &outcome.surfaces,
            deviations: &outcome.deviations,
            created_unix_s: created,
        },
    )?;
    for name in names {
        let from = stage.path().join(name);
        // Temporary files are private (0600); reports are for sharing.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&from, std::fs::Permissions::from_mode(0o644))
                .map_err(|e| Error::io(&from, e))?;
        }
        let to = out.join(name);
        std::fs::rename(&from, &to).map_err(|e| Error::io(&to, e))?;
    }
    Ok(())
}
