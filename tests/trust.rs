//! Trust in the command line: fail fast on a bad `--out` or `--threads`, clean up what killed
//! runs left, say each error once, refuse a design in millimetres, warn about IFC entities
//! left out. One test per defect of the trust issue (each failed before its fix).

mod common;

use assert_cmd::Command;
use plumb_synth::files::{write_case, CaseFiles, ScanKind};
use plumb_synth::{thesis_case, Pose, ScanOptions};
use std::path::Path;

fn plumb() -> Command {
    Command::cargo_bin("plumb").expect("plumb binary")
}

fn small_case(dir: &Path) -> CaseFiles {
    let opts = ScanOptions {
        seed: 5,
        target_points: 60_000,
        ..ScanOptions::default()
    };
    write_case(dir, &thesis_case(1), &Pose::yaw(0.0), ScanKind::Las, &opts).expect("case")
}

/// Runs `plumb check ARGS`; returns the exit code and stderr.
fn run(args: &[&std::ffi::OsStr]) -> (i32, String) {
    let o = plumb()
        .arg("check")
        .arg("--no-progress")
        .args(args)
        .output()
        .expect("run plumb");
    (
        o.status.code().expect("exit code"),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn args<'a>(design: &'a Path, scan: &'a Path, out: &'a Path) -> Vec<&'a std::ffi::OsStr> {
    vec![
        "--design".as_ref(),
        design.as_os_str(),
        "--scan".as_ref(),
        scan.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]
}

// Defect 9: `--out` was checked only after the whole computation.
#[test]
fn a_bad_out_is_refused_before_any_stage() {
    let dir = tempfile::tempdir().unwrap();
    let files = small_case(dir.path());
    let file = dir.path().join("not-a-dir");
    std::fs::write(&file, b"x").unwrap();
    // A broken scan as well: the --out error must come first, so nothing was read.
    let bad_scan = dir.path().join("broken.las");
    std::fs::write(&bad_scan, b"LASF broken").unwrap();
    let (code, err) = run(&args(&files.design, &bad_scan, &file));
    assert_eq!(code, 2);
    assert!(
        err.contains("--out") && err.contains("not-a-dir"),
        "the error names --out: {err}"
    );
    assert_eq!(std::fs::read(&file).unwrap(), b"x", "input untouched");
}

// Defect 8: staging folders of killed runs piled up in --out.
#[test]
fn staging_folders_of_killed_runs_are_removed_and_live_ones_kept() {
    let dir = tempfile::tempdir().unwrap();
    let files = small_case(dir.path());
    let out = dir.path().join("out");
    // A process id above Linux's pid_max cannot be running.
    let dead = out.join(".plumb-out.4194999.AbCdEf");
    // This test process is alive: its folder belongs to a run still writing.
    let live = out.join(format!(".plumb-out.{}.XyZ", std::process::id()));
    let foreign = out.join(".not-plumb.123");
    for d in [&dead, &live, &foreign] {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("report.json"), b"{}").unwrap();
    }
    let (code, err) = run(&args(&files.design, &files.scan, &out));
    assert!(code == 0 || code == 1 || code == 3, "{code}: {err}");
    assert!(!dead.exists(), "a killed run's staging folder is removed");
    assert!(live.exists(), "a live run's staging folder is kept");
    assert!(foreign.exists(), "only plumb's own prefix is touched");
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".plumb-out.") && !live.ends_with(n))
        .collect();
    assert!(left.is_empty(), "this run left {left:?}");
}

// Defect 10: `--threads 100000` gave EAGAIN without naming the flag.
#[test]
fn an_impossible_thread_count_names_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let files = small_case(dir.path());
    let out = dir.path().join("out");
    let mut a = args(&files.design, &files.scan, &out);
    a.extend(["--threads", "100000"].map(std::ffi::OsStr::new));
    let (code, err) = run(&a);
    assert_eq!(code, 2);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--threads"), "{err}");
}

// Defect 10: OS errors were printed twice ("File exists (os error 17): File exists ...").
#[test]
fn an_os_error_is_printed_once() {
    let dir = tempfile::tempdir().unwrap();
    let files = small_case(dir.path());
    let file = dir.path().join("plain");
    std::fs::write(&file, b"x").unwrap();
    let out = file.join("sub");
    let (code, err) = run(&args(&files.design, &files.scan, &out));
    assert_eq!(code, 2);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert_eq!(err.matches("os error").count(), 1, "{err}");
    let missing = dir.path().join("missing.las");
    let (code, err) = run(&args(&files.design, &missing, &dir.path().join("o2")));
    assert_eq!(code, 2);
    assert_eq!(err.matches("os error").count(), 1, "{err}");
    assert!(err.contains("missing.las"), "{err}");
}

// Defect 2: a design in millimetres sized the registration target by 10^6 and exhausted memory.
#[test]
fn a_design_in_millimetres_is_refused_with_the_unit() {
    let dir = tempfile::tempdir().unwrap();
    let files = small_case(dir.path());
    let text = std::fs::read_to_string(&files.design).unwrap();
    let mm: String = text
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(rest) => {
                let c: Vec<String> = rest
                    .split_whitespace()
                    .map(|x| format!("{}", x.parse::<f64>().unwrap() * 1000.0))
                    .collect();
                format!("v {}\n", c.join(" "))
            }
            None => format!("{l}\n"),
        })
        .collect();
    let design = dir.path().join("design-mm.obj");
    std::fs::write(&design, mm).unwrap();
    let (code, err) = run(&args(&design, &files.scan, &dir.path().join("out")));
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("design-mm.obj") && err.contains("millimetres"),
        "{err}"
    );
}

// Defect 10: an IFC element with a broken reference was dropped from `check` silently.
#[test]
fn ifc_entities_left_out_are_named_on_stderr() {
    let ifc = common::shared_data("ifc/revit-columns-beams.ifc");
    let m = plumb::ifc::read_ifc(&ifc).unwrap();
    let scan = common::design_as_scan_mesh(&m.design, |_| plumb::geom::Vector3::zeros());
    let dir = tempfile::tempdir().unwrap();
    let scan_path = dir.path().join("scan.ply");
    plumb::write::ply::write_ply_mesh(&scan_path, &scan, None).unwrap();
    let mut a = args(&ifc, &scan_path, dir.path());
    a.extend(["--voxel", "0.1"].map(std::ffi::OsStr::new));
    let (code, err) = run(&a);
    assert!(code != 2, "{err}");
    assert!(
        err.contains("warning") && err.contains("#14315"),
        "the skipped window style is named: {err}"
    );
}
