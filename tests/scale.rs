//! Site scale: results do not depend on the thread count, the check reports every stage,
//! and the E57 samples read with the point counts their headers state.

mod common;

use assert_cmd::Command;
use plumb::check::{check, CheckOptions};
use plumb::progress::Progress;
use plumb::read::{self, Scan};
use plumb_synth::files::{write_case, CaseFiles, ScanKind};
use plumb_synth::{thesis_case, Pose, ScanOptions};
use std::path::Path;
use std::sync::Mutex;

fn georeferenced_case(dir: &Path, kind: ScanKind, points: usize) -> CaseFiles {
    let scan = ScanOptions {
        clutter: true,
        ground: true,
        seed: 5,
        target_points: points,
        ..ScanOptions::default()
    };
    write_case(dir, &thesis_case(2), &Pose::georeferenced(), kind, &scan).unwrap()
}

fn report_bytes(files: &CaseFiles, out: &Path, threads: &str) -> Vec<u8> {
    Command::cargo_bin("plumb")
        .unwrap()
        .args(["check", "--no-progress", "--threads", threads, "--design"])
        .arg(&files.design)
        .arg("--scan")
        .arg(&files.scan)
        .arg("--zones")
        .arg(&files.zones)
        .arg("--out")
        .arg(out)
        .assert()
        .code(predicates::ord::lt(2));
    std::fs::read(out.join("report.json")).unwrap()
}

#[test]
fn report_is_byte_identical_for_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let files = georeferenced_case(&dir.path().join("case"), ScanKind::Laz, 600_000);
    let one = report_bytes(&files, &dir.path().join("t1"), "1");
    let two = report_bytes(&files, &dir.path().join("t2"), "2");
    let v: serde_json::Value = serde_json::from_slice(&one).unwrap();
    // A real check happened: the points were read and surfaces were matched.
    assert!(v["scan"]["points_read"].as_u64().unwrap() > 500_000);
    assert!(
        v["summary"]["matched"].as_u64().unwrap() > 10,
        "{}",
        v["summary"]
    );
    assert!(
        one == two,
        "report.json differs between --threads 1 and --threads 2"
    );
}

/// Records stage starts, finishes and the units advanced per stage.
#[derive(Default)]
struct Recorder {
    events: Mutex<Vec<(String, String)>>,
    advanced: Mutex<std::collections::BTreeMap<String, u64>>,
}

impl Progress for Recorder {
    fn start(&self, stage: &str, _total: Option<u64>) {
        self.events
            .lock()
            .unwrap()
            .push(("start".into(), stage.into()));
    }
    fn advance(&self, stage: &str, done: u64) {
        *self
            .advanced
            .lock()
            .unwrap()
            .entry(stage.into())
            .or_default() += done;
    }
    fn finish(&self, stage: &str) {
        self.events
            .lock()
            .unwrap()
            .push(("finish".into(), stage.into()));
    }
}

#[test]
fn check_reports_each_stage_once_in_order_and_counts_every_point_read() {
    let dir = tempfile::tempdir().unwrap();
    let files = georeferenced_case(dir.path(), ScanKind::Las, 300_000);
    let mut opts = CheckOptions::new(&files.design, &files.scan);
    opts.zones = Some(files.zones.clone());
    let rec = Recorder::default();
    let outcome = check(&opts, &rec).unwrap();
    let events = rec.events.into_inner().unwrap();
    let stages = [
        "read", "clean", "register", "segment", "locate", "match", "measure",
    ];
    let want: Vec<(String, String)> = stages
        .iter()
        .flat_map(|s| {
            [
                ("start".to_string(), s.to_string()),
                ("finish".into(), s.to_string()),
            ]
        })
        .collect();
    assert_eq!(events, want);
    let read = rec.advanced.into_inner().unwrap()["read"];
    assert_eq!(read, outcome.report.scan.points_read);
    assert!(read > 250_000, "{read}");
}

#[test]
fn las_laz_and_ply_stream_the_same_points_in_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let mut counts = Vec::new();
    for kind in [ScanKind::Las, ScanKind::Laz, ScanKind::Ply] {
        let files = georeferenced_case(&dir.path().join(kind.extension()), kind, 200_000);
        let Scan::Points(mut src) = read::open_scan(&files.scan).unwrap() else {
            panic!("{kind:?} opened as a mesh");
        };
        let total = src.total_hint().unwrap();
        let mut chunk = plumb::cloud::PointChunk::default();
        let (mut n, mut biggest, mut first) = (0u64, 0usize, None);
        loop {
            chunk.clear();
            let got = src.read_chunk(50_000, &mut chunk).unwrap();
            if got == 0 {
                break;
            }
            first.get_or_insert(chunk.positions[0]);
            biggest = biggest.max(chunk.len());
            n += got as u64;
        }
        assert_eq!(n, total, "{kind:?}");
        assert!(biggest <= 50_000);
        // Georeferenced: around x = 512 km, y = 5401 km.
        let p = first.unwrap();
        assert!(
            (p.x - 512_345.6).abs() < 100.0 && (p.y - 5_401_234.5).abs() < 100.0,
            "{p}"
        );
        counts.push(n);
    }
    assert!(counts.windows(2).all(|w| w[0] == w[1]), "{counts:?}");
}

#[test]
fn e57_samples_read_with_the_counts_their_headers_state() {
    for (name, records) in [
        ("e57/pumpAVisualReferenceImage.e57", 155_201u64),
        ("e57/bunnyDouble.e57", 30_571),
    ] {
        let path = common::shared_data(name);
        let scans = read::e57::e57_scans(&path).unwrap();
        assert_eq!(
            scans.iter().map(|s| s.records).sum::<u64>(),
            records,
            "{name}"
        );
        let pts = read::read_all_points(&path).unwrap();
        // pye57 counts every record of both files with cartesianInvalidState == 0.
        assert_eq!(pts.len() as u64, records, "{name}");
    }
}

#[test]
fn a_scan_over_the_memory_budget_is_worked_coarser_with_the_same_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let scan = ScanOptions {
        seed: 7,
        target_points: 600_000,
        ..ScanOptions::default()
    };
    let files = write_case(
        dir.path(),
        &thesis_case(0),
        &Pose::georeferenced(),
        ScanKind::Las,
        &scan,
    )
    .unwrap();
    let mut opts = CheckOptions::new(&files.design, &files.scan);
    opts.zones = Some(files.zones.clone());
    let fine = check(&opts, &plumb::progress::Silent).unwrap().report;
    let res = fine.processing.resolution;
    assert!(!res.coarsened(), "{res:?}");
    // A budget for a third of the points the 2 cm grid leaves.
    let limit = res.points / 3;
    opts.memory_budget = limit * plumb::clean::resolution::BYTES_PER_POINT;
    let coarse = check(&opts, &plumb::progress::Silent).unwrap().report;
    let res = coarse.processing.resolution;
    assert!(res.coarsened() && res.points <= limit, "{res:?}");
    eprintln!(
        "2 cm: {} points, {} matched, {:?}; {:.4} m: {} points, {} matched, {:?}",
        fine.processing.resolution.points,
        fine.summary.matched,
        fine.summary.verdict,
        res.voxel_m,
        res.points,
        coarse.summary.matched,
        coarse.summary.verdict
    );
    assert_eq!(coarse.processing.voxel_m, res.voxel_m);
    assert_eq!(
        coarse.scan.points_used,
        res.points - coarse.processing.outliers_removed
    );
    assert_eq!(
        coarse.summary.verdict, fine.summary.verdict,
        "{}",
        coarse.summary.reason
    );
    assert!(
        coarse.summary.matched * 10 >= fine.summary.matched * 9,
        "matched {} at {} m against {} at 2 cm",
        coarse.summary.matched,
        res.voxel_m,
        fine.summary.matched
    );
}

/// All points of a scan file, in file order.
fn read_all(path: &Path) -> Vec<plumb::geom::Point3<f64>> {
    let Scan::Points(mut src) = read::open_scan(path).unwrap() else {
        panic!("{} opened as a mesh", path.display());
    };
    let mut chunk = plumb::cloud::PointChunk::default();
    let mut all = Vec::new();
    while src.read_chunk(100_000, &mut chunk).unwrap() > 0 {
        all.append(&mut chunk.positions);
        chunk.clear();
    }
    all
}

fn check_json(files: &CaseFiles, scans: &[&Path], out: &Path, threads: &str) -> serde_json::Value {
    let mut cmd = Command::cargo_bin("plumb").unwrap();
    cmd.args(["check", "--no-progress", "--threads", threads, "--design"])
        .arg(&files.design)
        .arg("--zones")
        .arg(&files.zones)
        .arg("--out")
        .arg(out)
        .arg("--scan");
    cmd.args(scans).assert().code(predicates::ord::lt(2));
    serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap()
}

#[test]
fn stations_in_separate_files_check_as_the_one_scan_they_make() {
    let dir = tempfile::tempdir().unwrap();
    let files = georeferenced_case(&dir.path().join("case"), ScanKind::Las, 400_000);
    let all = read_all(&files.scan);
    // The reference is rewritten by the same writer as the stations, so that every point
    // is quantised alike.
    let (one, stations) = (dir.path().join("all.las"), dir.path().join("stations"));
    std::fs::create_dir(&stations).unwrap();
    let half = all.len() / 2;
    plumb::write::las::write_las(&one, &all, None, false).unwrap();
    plumb::write::las::write_las(&stations.join("a.las"), &all[..half], None, false).unwrap();
    plumb::write::las::write_las(&stations.join("b.laz"), &all[half..], None, true).unwrap();
    std::fs::write(stations.join("notes.txt.bak"), "not a scan").unwrap();

    let whole = check_json(&files, &[&one], &dir.path().join("o1"), "2");
    let folder = check_json(&files, &[&stations], &dir.path().join("o2"), "2");
    let listed = files_listed(&folder);
    assert_eq!(
        listed,
        vec![
            ("a.las".to_string(), half as u64),
            ("b.laz".into(), (all.len() - half) as u64)
        ]
    );
    assert_eq!(folder["scan"]["points_read"], whole["scan"]["points_read"]);
    assert!(whole["scan"].get("files").is_none());
    assert!(whole["summary"]["matched"].as_u64().unwrap() > 10);
    // The same points in the same order: the same grid, so the same check.
    assert_eq!(folder["surfaces"], whole["surfaces"]);
    assert_eq!(folder["summary"], whole["summary"]);

    let (a, b) = (stations.join("a.las"), stations.join("b.laz"));
    let t1 = check_json(&files, &[&a, &b], &dir.path().join("t1"), "1");
    check_json(&files, &[&a, &b], &dir.path().join("t2"), "2");
    assert_eq!(
        std::fs::read(dir.path().join("t1/report.json")).unwrap(),
        std::fs::read(dir.path().join("t2/report.json")).unwrap(),
        "report.json differs between --threads 1 and --threads 2 with two station files"
    );
    assert_eq!(t1["surfaces"], whole["surfaces"]);
}

/// The `scan.files` of a report: file names and points read.
fn files_listed(report: &serde_json::Value) -> Vec<(String, u64)> {
    report["scan"]["files"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|f| {
                    let p = Path::new(f["path"].as_str().unwrap());
                    let name = p.file_name().unwrap().to_string_lossy().into_owned();
                    (name, f["points_read"].as_u64().unwrap())
                })
                .collect()
        })
        .unwrap_or_default()
}
