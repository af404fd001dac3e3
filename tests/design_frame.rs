//! `plumb check --scan-in-design-frame`, through the real binary: a scan already on the
//! design's survey control is refined from where it stands, never searched from scratch, so
//! thesis case 4 (an as-built closer to the design's 180° twin than to the design) is
//! registered the right way round.

use assert_cmd::Command;
use plumb::geom::Vector3;
use plumb_synth::files::{write_case, ScanKind};
use plumb_synth::{thesis_case, Pose, ScanOptions};

#[test]
fn a_scan_on_the_design_control_is_refined_where_it_stands() {
    let dir = tempfile::tempdir().unwrap();
    let opts = ScanOptions {
        target_points: 150_000,
        seed: 17,
        ..ScanOptions::default()
    };
    // Survey precision: 2 cm and 0.3° off the design frame.
    let pose = Pose {
        yaw_deg: 0.3,
        tilt_deg: 0.05,
        tilt_axis_deg: 60.0,
        translation: Vector3::new(0.02, -0.015, 0.01),
    };
    let files = write_case(dir.path(), &thesis_case(4), &pose, ScanKind::Ply, &opts).unwrap();
    let out = dir.path().join("out");
    let run = Command::cargo_bin("plumb")
        .unwrap()
        .args([
            "check",
            "--no-progress",
            "--scan-in-design-frame",
            "--design",
        ])
        .arg(&files.design)
        .arg("--scan")
        .arg(&files.scan)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    // Case 4 is out of limits: exit 1, a complete report.
    assert_eq!(
        run.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let m = &report["registration"]["transform"];
    let truth = pose.scan_to_design().to_homogeneous();
    for i in 0..3 {
        for j in 0..4 {
            let got = m[i][j].as_f64().unwrap();
            let tol = if j == 3 { 0.005 } else { 0.001 };
            assert!(
                (got - truth[(i, j)]).abs() < tol,
                "transform[{i}][{j}] {got} vs {}",
                truth[(i, j)]
            );
        }
    }
}
