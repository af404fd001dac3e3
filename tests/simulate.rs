//! `plumb simulate` through the real binary: the thesis building built exactly, ray-cast from
//! automatic stations, is checked compliant; bad requests are refused in one line.

mod common;

use assert_cmd::Command;
use std::path::{Path, PathBuf};

/// The thesis design and its zones as OBJ files in `dir`.
fn thesis_design(dir: &Path) -> (PathBuf, PathBuf) {
    let b = plumb_synth::thesis_design();
    let (design, zones) = (dir.join("design.obj"), dir.join("zones.obj"));
    plumb::write::write_obj(&design, &plumb_synth::grid::design_mesh(&b)).unwrap();
    plumb::write::write_obj(&zones, &plumb_synth::grid::zones_mesh(&b)).unwrap();
    (design, zones)
}

fn plumb() -> Command {
    Command::cargo_bin("plumb").unwrap()
}

#[test]
fn a_simulated_scan_of_the_exact_building_is_checked_compliant() {
    let d = tempfile::tempdir().unwrap();
    let (design, zones) = thesis_design(d.path());
    let (scan, truth) = (d.path().join("scan.laz"), d.path().join("truth.json"));
    common::simulate(
        &design,
        Some(&zones),
        &scan,
        &truth,
        &["--step", "0.6", "--seed", "3"],
    );
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    assert_eq!(t["schema"], "plumb.simulate/1");
    // 8 ring stations and one in each of the two rooms.
    assert_eq!(t["stations"].as_array().unwrap().len(), 10);
    let surfaces = t["surfaces"].as_array().unwrap();
    assert_eq!(surfaces.len(), 116);
    let seen = surfaces
        .iter()
        .filter(|s| s["seen_share"].as_f64().unwrap() > 0.5)
        .count();
    assert!(seen > 80, "{seen} of 116 seen over half");

    let report = d.path().join("out");
    let code = plumb()
        .args(["check", "--no-progress"])
        .arg("--design")
        .arg(&design)
        .arg("--zones")
        .arg(&zones)
        .arg("--scan")
        .arg(&scan)
        .arg("--out")
        .arg(&report)
        .output()
        .unwrap();
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("report.json")).unwrap()).unwrap();
    assert_eq!(
        r["summary"]["verdict"], "compliant",
        "{}",
        r["summary"]["reason"]
    );
    assert_eq!(code.status.code(), Some(0));
    assert_eq!(r["summary"]["out_of_limits"], 0);
}

/// IfcOpenHouse stands on a 2 m footing under the ground: its 63 m² underside once took the
/// scan's ground plane and the pose landed 89° and 10 m off. What no station can see pulls no
/// pose, and the underside is reported `not_measurable`, not `not_found`.
#[test]
fn a_buried_footing_does_not_pull_the_pose() {
    let d = tempfile::tempdir().unwrap();
    let ifc = common::shared_data("ifc/IfcOpenHouse.ifc");
    let (scan, truth, out) = (
        d.path().join("scan.laz"),
        d.path().join("truth.json"),
        d.path().join("out"),
    );
    let args = ["--step", "0.6", "--seed", "5", "--yaw", "121"];
    let offset = ["--offset", "452000.5,5410000.25,80"];
    common::simulate(
        &ifc,
        None,
        &scan,
        &truth,
        &[&args[..], &offset[..]].concat(),
    );
    let check = plumb()
        .args(["check", "--no-progress"])
        .arg("--design")
        .arg(&ifc)
        .arg("--scan")
        .arg(&scan)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_ne!(
        check.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let r = common::json(&out.join("report.json"));
    let t = common::json(&truth);
    let surfaces = r["surfaces"].as_array().unwrap();
    let footing = surfaces
        .iter()
        .find(|s| s["element"] == "Footing" && s["normal"][2].as_f64().unwrap() < -0.9)
        .expect("the footing's underside");
    assert_eq!(footing["status"], "not_measurable");
    assert_eq!(footing["not_measurable"], "underside");
    let c = nalgebra::Point3::from(
        (surfaces.iter())
            .map(|s| nalgebra::Vector3::from_fn(|k, _| s["centroid"][k].as_f64().unwrap()))
            .sum::<nalgebra::Vector3<f64>>()
            / surfaces.len() as f64,
    );
    let (deg, m) = common::pose_error(
        &common::rows(&r["registration"]["transform"]),
        &common::rows(&t["scan_to_design"]),
        &c,
    );
    assert!(
        deg <= 0.05 && m <= 0.005,
        "registration off by {deg:.3}° and {:.1} mm",
        m * 1e3
    );
}

/// The thesis building built 3 % long in x: a side along x is built 1.03 times its design
/// length, one along y as designed, and the returns still land on the surfaces they were built
/// from.
#[test]
fn a_scaled_building_has_its_built_dims_in_the_truth() {
    let d = tempfile::tempdir().unwrap();
    let (design, zones) = thesis_design(d.path());
    let (scan, truth) = (d.path().join("scan.laz"), d.path().join("truth.json"));
    let args = ["--step", "0.6", "--seed", "3", "--scale", "x=1.03"];
    common::simulate(&design, Some(&zones), &scan, &truth, &args);
    let t = common::json(&truth);
    assert_eq!(t["options"]["edits"][0]["edit"], "scale");
    assert_eq!(t["options"]["edits"][0]["axis"], "x");
    assert_eq!(t["options"]["step_deg"], 0.6);
    let prepared = plumb::check::prepare_design(&design, Some(&zones)).unwrap();
    let surfaces = t["surfaces"].as_array().unwrap();
    assert_eq!(surfaces.len(), prepared.surfaces.len());
    // The first wide vertical surface whose `u` runs along `axis` (and `v` up).
    let along = |axis: usize| {
        let i = (prepared.surfaces.iter())
            .position(|s| {
                s.frame.u[axis].abs() > 0.999 && s.frame.v.z.abs() > 0.999 && s.dims()[0] > 2.0
            })
            .expect("a wall face along the axis");
        assert_eq!(surfaces[i]["id"], prepared.surfaces[i].id.as_str());
        let dims = |k: &str| [0, 1].map(|j| surfaces[i][k][j].as_f64().unwrap());
        (dims("design_dims_m"), dims("built_dims_m"))
    };
    let (design_x, built_x) = along(0);
    assert!(
        (built_x[0] - 1.03 * design_x[0]).abs() < 1e-9,
        "{built_x:?} {design_x:?}"
    );
    assert!((built_x[1] - design_x[1]).abs() < 1e-12);
    let (design_y, built_y) = along(1);
    assert_eq!(built_y, design_y);
    assert!(surfaces
        .iter()
        .all(|s| s["built"] == true && s.get("moved_m").is_none()));
    let seen = surfaces
        .iter()
        .filter(|s| s["seen_share"].as_f64().unwrap() > 0.5)
        .count();
    assert!(
        seen > 80,
        "{seen} of 116 seen over half: the returns map back to the design"
    );
}

#[test]
fn bad_simulate_requests_are_one_line_errors() {
    let d = tempfile::tempdir().unwrap();
    let (design, _) = thesis_design(d.path());
    let stations = d.path().join("stations.txt");
    std::fs::write(&stations, "# planned\nA 1 2\n").unwrap();
    for (extra, scan, needle) in [
        (vec![], "scan.xyz", ".las, .laz or .ply"),
        (vec!["--step", "0"], "scan.las", "--step"),
        (
            vec!["--stations", stations.to_str().unwrap()],
            "scan.las",
            "line 2",
        ),
        (vec!["--delete", "nope"], "scan.las", "--delete nope"),
        (
            vec!["--move", "nope=0,0,1"],
            "scan.las",
            "--move nope=0,0,1",
        ),
        (vec!["--scale", "w=1.1"], "scan.las", "--scale w=1.1"),
    ] {
        let out = plumb()
            .args(["simulate", "--no-progress"])
            .args(&extra)
            .arg("--design")
            .arg(&design)
            .arg("--scan")
            .arg(d.path().join(scan))
            .arg("--truth")
            .arg(d.path().join("t.json"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{needle}: {err}");
        assert!(!d.path().join(scan).exists() && !d.path().join("t.json").exists());
    }
}
