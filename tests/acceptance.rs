//! Acceptance of `plumb check` on the generated thesis cases: registration, matching,
//! out-of-limits counts and dimensions against the generator's truth. The CI subset runs a few
//! cases; `cargo test --release --test acceptance -- --ignored --nocapture` runs the matrix.

use plumb::check::{check, CheckOptions};
use plumb::progress::Silent;
use plumb_synth::eval::{evaluate, Evaluation};
use plumb_synth::files::{write_case, ScanKind};
use plumb_synth::{thesis_case, Pose, ScanOptions};

fn run(k: u8, pose: &Pose, kind: ScanKind, scan: &ScanOptions, zones: bool) -> Evaluation {
    let dir = tempfile::tempdir().unwrap();
    let case = thesis_case(k);
    let files = write_case(dir.path(), &case, pose, kind, scan).unwrap();
    let mut opts = CheckOptions::new(&files.design, &files.scan);
    if zones {
        opts.zones = Some(files.zones.clone());
    }
    let outcome = check(&opts, &Silent).unwrap();
    evaluate(&outcome.report, &files.full_truth)
}

fn line(name: &str, e: &Evaluation) -> String {
    format!(
        "{name:<28} rot {:.4}° tr {:.1} mm | recall {}/{} | ext {}/{} int {}/{} | false {} miss {} abst {} | dim err mean {:.1} max {:.1} mm ({}) | compliant {:?} {:?}",
        e.rotation_err_deg,
        e.translation_err_m * 1e3,
        e.matched_visible,
        e.visible,
        e.exterior_out_of_limits[0],
        e.exterior_out_of_limits[1],
        e.interior_out_of_limits[0],
        e.interior_out_of_limits[1],
        e.false_alarms.len(),
        e.misses.len(),
        e.abstained.len(),
        e.mean_dim_err_m * 1e3,
        e.max_dim_err.0 * 1e3,
        e.max_dim_err.1,
        e.compliant,
        e.verdict
    )
}

fn scan_opts(seed: u64) -> ScanOptions {
    ScanOptions {
        clutter: true,
        ground: true,
        seed,
        target_points: 1_500_000,
        ..ScanOptions::default()
    }
}

/// The acceptance thresholds of the check issue, asserted for one run.
fn assert_accepted(name: &str, e: &Evaluation, size_unchanged: bool) {
    println!("{}", line(name, e));
    if size_unchanged {
        assert!(
            e.rotation_err_deg <= 0.05,
            "{name}: rotation error {}°",
            e.rotation_err_deg
        );
        assert!(
            e.translation_err_m <= 0.005,
            "{name}: translation error {} m",
            e.translation_err_m
        );
    }
    assert!(
        e.recall() >= 0.95,
        "{name}: matched {}/{} visible; missed {:?}",
        e.matched_visible,
        e.visible,
        e.missed_matches
    );
    assert!(
        e.false_alarms.is_empty(),
        "{name}: false alarms {:?}",
        e.false_alarms
    );
    assert!(e.misses.is_empty(), "{name}: misses {:?}", e.misses);
    assert!(
        e.mean_dim_err_m <= 0.010,
        "{name}: mean |built - true| {} m",
        e.mean_dim_err_m
    );
    assert_eq!(
        e.exterior_out_of_limits[0], e.exterior_out_of_limits[1],
        "{name}: exterior out of limits"
    );
    assert_eq!(
        e.interior_out_of_limits[0], e.interior_out_of_limits[1],
        "{name}: interior out of limits"
    );
    assert!(
        e.verdict_agrees(),
        "{name}: verdict {:?}, truth compliant {}",
        e.verdict,
        e.compliant[1]
    );
}

#[test]
fn as_designed_building_from_a_random_pose_is_compliant() {
    let e = run(0, &Pose::random(), ScanKind::Laz, &scan_opts(3), true);
    assert_accepted("case0 random laz", &e, true);
}

#[test]
fn grown_building_within_limits_from_a_georeferenced_pose() {
    let e = run(
        2,
        &Pose::georeferenced(),
        ScanKind::Las,
        &scan_opts(5),
        false,
    );
    assert_accepted("case2 georef las (derived zones)", &e, false);
}

#[test]
fn height_out_of_limits_on_an_artefact_mesh_scan() {
    let e = run(3, &Pose::yaw(90.0), ScanKind::MeshObj, &scan_opts(9), true);
    assert_accepted("case3 yaw90 mesh", &e, false);
}

fn report_line(name: &str, e: &Evaluation) {
    println!("{}", line(name, e));
    if !e.false_alarms.is_empty() || !e.misses.is_empty() {
        println!("    false {:?}\n    miss {:?}", e.false_alarms, e.misses);
    }
}

#[test]
#[ignore = "full matrix: minutes; run in release"]
fn matrix() {
    let kinds = [ScanKind::Laz, ScanKind::MeshObj];
    for k in 0..=4u8 {
        for (pname, pose) in Pose::standard() {
            for kind in kinds {
                let e = run(k, &pose, kind, &scan_opts(k as u64 * 31 + 7), true);
                report_line(&format!("case{k} {pname} {kind:?}"), &e);
            }
            // 20 % more of the scan hidden by blockers, on top of clutter.
            let occluded = ScanOptions {
                extra_occlusion: 0.2,
                ..scan_opts(k as u64 * 31 + 8)
            };
            let e = run(k, &pose, ScanKind::Laz, &occluded, true);
            report_line(&format!("case{k} {pname} Laz+20%occ"), &e);
        }
    }
}
