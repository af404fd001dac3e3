//! Dev tool: runs one generated case through the check and prints the evaluation.
//! `cargo run --release --example eval -- CASE POSE KIND [zones|nozones] [clean]`
use plumb::check::{check, CheckOptions};
use plumb::synth::eval::evaluate;
use plumb::synth::files::{write_case, ScanKind};
use plumb::synth::{thesis_case, Pose, ScanOptions};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let k: u8 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    let pose = Pose::standard()
        .into_iter()
        .find(|(n, _)| Some(*n) == a.get(2).map(|s| s.as_str()))
        .map(|p| p.1)
        .unwrap_or_else(Pose::random);
    let kind = match a.get(3).map(|s| s.as_str()) {
        Some("las") => ScanKind::Las,
        Some("ply") => ScanKind::Ply,
        Some("mesh") => ScanKind::MeshObj,
        Some("meshply") => ScanKind::MeshPly,
        _ => ScanKind::Laz,
    };
    let zones = a.get(4).map(|s| s != "nozones").unwrap_or(true);
    let clean = a.get(5).is_some_and(|s| s == "clean");
    let dir = std::path::PathBuf::from(format!("/tmp/eval_{k}"));
    let scan = if clean {
        ScanOptions::default()
    } else {
        ScanOptions {
            clutter: true,
            ground: true,
            seed: std::env::var("SEED")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(7),
            target_points: std::env::var("PTS")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(1_200_000),
            ..ScanOptions::default()
        }
    };
    let files = write_case(&dir, &thesis_case(k), &pose, kind, &scan).unwrap();
    let mut opts = CheckOptions::new(&files.design, &files.scan);
    if zones {
        opts.zones = Some(files.zones.clone());
    }
    let t = std::time::Instant::now();
    let out = check(&opts, &plumb::progress::Silent).unwrap();
    plumb::check::write_outputs(&dir.join("report"), &out.report).unwrap();
    let e = evaluate(&out.report, &files.full_truth);
    println!("{:?}\ntime {:.2}s", out.timings, t.elapsed().as_secs_f64());
    println!("{}", serde_json::to_string_pretty(&e).unwrap());
    println!(
        "reg rmse {:.2} mm fitness {:.3}",
        out.report.registration.rmse_m * 1e3,
        out.report.registration.fitness
    );
}
