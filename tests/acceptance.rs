//! Acceptance of `plumb check` on the generated thesis cases: registration, matching,
//! out-of-limits counts and dimensions against the generator's truth. The CI subset runs a few
//! cases; `cargo test --release --test acceptance -- --ignored --nocapture` runs the matrix.

use plumb::check::{check, CheckOptions};
use plumb::progress::Silent;
use plumb::synth::eval::{evaluate, Evaluation};
use plumb::synth::files::{write_case, ScanKind};
use plumb::synth::{thesis_case, Pose, ScanOptions};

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
        "{name:<28} rot {:.4}° tr {:.1} mm | recall {}/{} | ext {}/{} int {}/{} | false {} miss {} abst {} | dim err mean {:.1} max {:.1} mm ({}) | compliant {:?}",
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
        e.compliant
    )
}

fn scan_opts(seed: u64) -> ScanOptions {
    ScanOptions { clutter: true, ground: true, seed, target_points: 300_000, ..ScanOptions::default() }
}

#[test]
#[ignore = "full matrix: minutes; run in release"]
fn matrix() {
    let kinds = [ScanKind::Laz, ScanKind::MeshObj];
    for k in 0..=4u8 {
        for (pname, pose) in Pose::standard() {
            for kind in kinds {
                let e = run(k, &pose, kind, &scan_opts(k as u64 * 31 + 7), true);
                println!("{}", line(&format!("case{k} {pname} {:?}", kind), &e));
                if !e.false_alarms.is_empty() || !e.misses.is_empty() {
                    println!("    false {:?}\n    miss {:?}", e.false_alarms, e.misses);
                }
            }
        }
    }
}
