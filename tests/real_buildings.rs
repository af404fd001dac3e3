//! Issue 17's acceptance on the real IFC houses in `../shared/data/ifc`: each one simulated
//! built exactly (`plumb simulate`, automatic stations, 0.4° grid, a random yaw and a
//! georeferenced offset) and checked. Heavy (minutes in release), so `--ignored`:
//!
//!     cargo test --release --test real_buildings -- --ignored --nocapture
//!
//! One line of figures per house, then the acceptance: compliant (exit 0), no surface out of
//! limits, registration within 0.05° and 5 mm.

mod common;

use assert_cmd::Command;
use common::{json, pose_error, rows};
use nalgebra::Point3;
use serde_json::Value;

const HOUSES: [(&str, f64); 4] = [
    ("ifc/AC20-FZK-Haus.ifc", 37.0),
    ("ifc/IfcOpenHouse.ifc", 121.0),
    ("ifc/Duplex_A_20110907.ifc", 203.0),
    ("ifc/revit-columns-beams.ifc", 299.0),
];

#[test]
#[ignore = "minutes in release: the real-building acceptance of issue 17"]
fn real_houses_simulated_built_exactly_are_compliant() {
    let dir = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for (rel, yaw) in HOUSES {
        let ifc = common::shared_data(rel);
        let name = ifc.file_stem().unwrap().to_string_lossy().into_owned();
        let (scan, truth, out) = (
            dir.path().join(format!("{name}.laz")),
            dir.path().join(format!("{name}.json")),
            dir.path().join(&name),
        );
        let yaw = yaw.to_string();
        let args = ["--step", "0.4", "--seed", "17", "--yaw", &yaw];
        let offset = ["--offset", "452000.5,5410000.25,80"];
        common::simulate(
            &ifc,
            None,
            &scan,
            &truth,
            &[&args[..], &offset[..]].concat(),
        );
        let t0 = std::time::Instant::now();
        let check = Command::cargo_bin("plumb")
            .unwrap()
            .args(["check", "--no-progress"])
            .arg("--design")
            .arg(&ifc)
            .arg("--scan")
            .arg(&scan)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let secs = t0.elapsed().as_secs_f64();
        let Ok(text) = std::fs::read(out.join("report.json")) else {
            failures.push(format!(
                "{name}: no report: {}",
                String::from_utf8_lossy(&check.stderr)
            ));
            continue;
        };
        let r: Value = serde_json::from_slice(&text).unwrap();
        let t = json(&truth);
        let s = &r["summary"];
        let centroids: Vec<Point3<f64>> = (r["surfaces"].as_array().unwrap().iter())
            .map(|x| {
                Point3::new(
                    x["centroid"][0].as_f64().unwrap(),
                    x["centroid"][1].as_f64().unwrap(),
                    x["centroid"][2].as_f64().unwrap(),
                )
            })
            .collect();
        let c = Point3::from(
            centroids
                .iter()
                .map(|p| p.coords)
                .sum::<nalgebra::Vector3<f64>>()
                / centroids.len() as f64,
        );
        let (deg, m) = pose_error(
            &rows(&r["registration"]["transform"]),
            &rows(&t["scan_to_design"]),
            &c,
        );
        let ok = (r["surfaces"].as_array().unwrap().iter())
            .filter(|x| x["status"] == "ok")
            .count();
        let seen = (t["surfaces"].as_array().unwrap().iter())
            .filter(|x| x["seen_share"].as_f64().unwrap() > 0.5)
            .count();
        println!(
            "{name}: {} pts, {} surfaces ({seen} seen > half), matched {}, ok {}, out {}, undecidable {}, \
             not found {}, insufficient {}, not measurable {}; registration {deg:.3}° {:.1} mm; {} (exit {:?}) in {secs:.1} s",
            t["points"], s["surfaces"], s["matched"], ok, s["out_of_limits"], s["undecidable"],
            s["not_found"], s["insufficient_coverage"], s["not_measurable"], m * 1e3, s["verdict"], check.status.code()
        );
        if s["verdict"] != "compliant" || check.status.code() != Some(0) {
            failures.push(format!("{name}: {} ({})", s["verdict"], s["reason"]));
        }
        if deg > 0.05 || m > 0.005 {
            failures.push(format!(
                "{name}: registration off by {deg:.3}° and {:.1} mm",
                m * 1e3
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
