//! Exit 0 needs evidence: a scan of another object, of another building's room, or one too
//! sparse to prove anything is `inconclusive` (exit 3), never compliant; `--scope` judges the
//! part of the design a scan covers.

mod common;

use assert_cmd::Command;
use plumb_synth::files::{write_case, CaseFiles, ScanKind};
use plumb_synth::{thesis_case, Pose, ScanOptions};
use std::path::Path;

fn plumb() -> Command {
    Command::cargo_bin("plumb").expect("plumb binary")
}

/// Runs `plumb check` and returns the exit code and the parsed report.
fn check(design: &Path, scan: &Path, out: &Path, extra: &[&str]) -> (i32, serde_json::Value) {
    let o = plumb()
        .arg("check")
        .arg("--design")
        .arg(design)
        .arg("--scan")
        .arg(scan)
        .arg("--out")
        .arg(out)
        .arg("--no-progress")
        .args(extra)
        .output()
        .expect("run plumb");
    let code = o.status.code().expect("exit code");
    let report = std::fs::read(out.join("report.json"))
        .map(|b| serde_json::from_slice(&b).expect("report JSON"))
        .unwrap_or(serde_json::Value::Null);
    if code == 3 {
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains("verdict: INCONCLUSIVE: "),
            "the one line that says why: {stdout}"
        );
    }
    (code, report)
}

fn case(dir: &Path, k: u8, points: usize) -> CaseFiles {
    let opts = ScanOptions {
        clutter: true,
        ground: true,
        seed: 11,
        target_points: points,
        ..ScanOptions::default()
    };
    write_case(dir, &thesis_case(k), &Pose::yaw(30.0), ScanKind::Laz, &opts).expect("case")
}

fn assert_inconclusive(code: i32, report: &serde_json::Value, what: &str) {
    let s = &report["summary"];
    assert_eq!(code, 3, "{what}: exit code; summary {s}");
    assert_eq!(s["verdict"], "inconclusive", "{what}");
    assert_eq!(s["compliant"], false, "{what}");
    assert!(
        s["reason"].as_str().is_some_and(|r| !r.is_empty()),
        "{what}"
    );
}

#[test]
fn a_scan_of_another_object_is_inconclusive() {
    let dir = tempfile::tempdir().unwrap();
    let files = case(dir.path(), 1, 50_000);
    let bunny = common::shared_data("e57/bunnyDouble.e57");
    let (code, report) = check(&files.design, &bunny, &dir.path().join("out"), &[]);
    assert_inconclusive(code, &report, "bunny");
    let reason = report["summary"]["reason"].as_str().unwrap_or_default();
    assert!(
        reason.starts_with("registration not trustworthy"),
        "{reason}"
    );
}

#[test]
fn a_scan_that_fits_nowhere_on_the_design_is_inconclusive_not_an_error() {
    // A small airborne LiDAR sample: no pose puts a single point on the building's surfaces.
    let dir = tempfile::tempdir().unwrap();
    let files = case(dir.path(), 1, 50_000);
    let las = common::shared_data("las/simple.laz");
    let (code, report) = check(&files.design, &las, &dir.path().join("out"), &[]);
    assert_inconclusive(code, &report, "simple.laz");
    assert_eq!(report["summary"]["evidence"]["scan_on_design"], 0.0);
}

#[test]
fn a_room_of_another_building_is_inconclusive() {
    let dir = tempfile::tempdir().unwrap();
    let files = case(dir.path(), 1, 50_000);
    let rooms = common::shared_data("scans/ipad-rooms");
    for name in ["pix4d_database_560_db.ply", "user_808-30.ply"] {
        let out = dir.path().join(name);
        let (code, report) = check(&files.design, &rooms.join(name), &out, &[]);
        assert_inconclusive(code, &report, name);
    }
}

#[test]
fn a_one_percent_scan_of_a_faulty_building_is_inconclusive_and_the_full_scan_is_not() {
    let dir = tempfile::tempdir().unwrap();
    // Case 3 (columns and walls too tall) proves surfaces out of limits from 300 k points; a
    // hundredth of the acceptance matrix's 1.5 M proves too little to say anything.
    let sparse = case(&dir.path().join("sparse"), 3, 15_000);
    let (code, report) = check(
        &sparse.design,
        &sparse.scan,
        &dir.path().join("sparse-out"),
        &[],
    );
    assert_inconclusive(code, &report, "1 % scan");
    let full = case(&dir.path().join("full"), 3, 300_000);
    let (code, report) = check(&full.design, &full.scan, &dir.path().join("full-out"), &[]);
    assert_eq!(code, 1, "full scan: {}", report["summary"]);
    assert_eq!(report["summary"]["verdict"], "out_of_limits");
}

#[test]
fn scope_judges_only_the_named_part_and_rejects_a_stray_name() {
    let dir = tempfile::tempdir().unwrap();
    let files = case(dir.path(), 1, 300_000);
    let out = dir.path().join("out");
    let (code, report) = check(
        &files.design,
        &files.scan,
        &out,
        &["--zones", files.zones.to_str().unwrap(), "--scope", "w*,c1"],
    );
    let surfaces = report["surfaces"].as_array().expect("surfaces");
    let in_scope = surfaces
        .iter()
        .filter(|s| s.get("in_scope").is_none())
        .count();
    assert!(in_scope > 0 && in_scope < surfaces.len());
    for s in surfaces {
        let e = s["element"].as_str().unwrap_or_default();
        let judged = e.starts_with('w') || e == "c1";
        assert_eq!(s.get("in_scope").is_none(), judged, "{e}");
    }
    let summary = &report["summary"];
    assert_eq!(summary["surfaces"], in_scope);
    assert_eq!(
        summary["evidence"]["scope"],
        serde_json::json!(["w*", "c1"])
    );
    assert_eq!(code, 0, "{summary}");

    let (code, _) = check(
        &files.design,
        &files.scan,
        &dir.path().join("typo"),
        &["--scope", "z_in_9"],
    );
    assert_eq!(code, 2, "a scope that names nothing is a usage error");
    assert!(!dir.path().join("typo").join("report.json").exists());
}
