//! Benchmarks of the hot stages on a generated 1.5 M-point scan of the thesis building (case 2,
//! random pose, clutter and ground): voxel grid, cleaning (SOR + normals), registration,
//! segmentation, matching + measurement, the whole check from the LAZ file, and reading the scan
//! alone from LAS, LAZ and binary PLY (the decode floor the check is measured against).
//!
//! `cargo bench --bench stages` (set `PLUMB_BENCH_POINTS` to change the scan size).

use criterion::{criterion_group, criterion_main, Criterion};
use plumb::check::{check, prepare_design, CheckOptions};
use plumb::clean::{clean, voxel::VoxelGrid, CleanOptions};
use plumb::cloud::{PointChunk, PointCloud};
use plumb::progress::Silent;
use plumb_synth::files::{write_case, ScanKind};
use plumb_synth::{sample_scan, thesis_case, Pose, ScanOptions};
use std::time::Duration;

fn points() -> usize {
    std::env::var("PLUMB_BENCH_POINTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_500_000)
}

fn voxelise(pts: &[nalgebra::Point3<f64>]) -> PointCloud {
    let mut g = VoxelGrid::new(0.02);
    for c in pts.chunks(1 << 16) {
        g.add_chunk(&PointChunk {
            positions: c.to_vec(),
            ..PointChunk::default()
        });
    }
    g.finish()
}

/// Reads every point of a scan file chunk by chunk, as the check does; returns the count.
fn read_points(path: &std::path::Path) -> u64 {
    let plumb::read::Scan::Points(mut src) = plumb::read::open_scan(path).expect("open") else {
        return 0;
    };
    let mut chunk = PointChunk::default();
    let mut n = 0;
    loop {
        chunk.clear();
        let got = src
            .read_chunk(plumb::check::READ_CHUNK, &mut chunk)
            .expect("read");
        if got == 0 {
            return n;
        }
        n += got as u64;
    }
}

fn stages(c: &mut Criterion) {
    let case = thesis_case(2);
    let opts = ScanOptions {
        clutter: true,
        ground: true,
        seed: 7,
        target_points: points(),
        ..ScanOptions::default()
    };
    let scan = sample_scan(&case.built, &Pose::random(), &opts);
    let dir = tempfile::tempdir().expect("temp dir");
    let files =
        write_case(dir.path(), &case, &Pose::random(), ScanKind::Laz, &opts).expect("fixture");
    let design = prepare_design(&files.design, Some(&files.zones)).expect("design");
    let voxels = voxelise(&scan.positions);
    let (cleaned, _) = clean(voxels.clone(), &CleanOptions::default());
    let target = plumb::register::sample_surfaces(&design.surfaces, 0.02);
    let reg =
        plumb::register::register(&cleaned, &target, &Default::default()).expect("registration");
    let registered = PointCloud {
        frame: Default::default(),
        positions: cleaned
            .positions
            .iter()
            .map(|p| reg.local_transform * p)
            .collect(),
        normals: cleaned
            .normals
            .iter()
            .map(|n| reg.local_transform.rotation * n)
            .collect(),
    };
    let ropts = plumb::segment::cloud::RegionOptions {
        radius: 0.05,
        ..Default::default()
    };
    let regions = plumb::segment::cloud::grow_regions(&registered, &ropts);

    let mut g = c.benchmark_group(format!("thesis_case2_{}pts", scan.positions.len()));
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let raw = dir.path().join("raw");
    std::fs::create_dir_all(&raw).expect("dir");
    let las = raw.join("scan.las");
    let laz = raw.join("scan.laz");
    let ply = raw.join("scan.ply");
    plumb::write::write_las(&las, &scan.positions, None, false).expect("las");
    plumb::write::write_las(&laz, &scan.positions, None, true).expect("laz");
    plumb::write::write_ply_points(&ply, &scan.positions, &Default::default()).expect("ply");
    for (name, path) in [("read_las", &las), ("read_laz", &laz), ("read_ply", &ply)] {
        g.bench_function(name, |b| b.iter(|| read_points(path)));
    }
    g.bench_function("voxel_2cm", |b| b.iter(|| voxelise(&scan.positions)));
    g.bench_function("clean_sor_normals", |b| {
        b.iter(|| clean(voxels.clone(), &CleanOptions::default()))
    });
    g.bench_function("register", |b| {
        b.iter(|| plumb::register::register(&cleaned, &target, &Default::default()))
    });
    g.bench_function("segment", |b| {
        b.iter(|| plumb::segment::cloud::grow_regions(&registered, &ropts))
    });
    g.bench_function("match_measure", |b| {
        b.iter(|| {
            let m = plumb::matching::match_surfaces(
                &design.surfaces,
                &registered,
                &regions,
                &Default::default(),
            );
            let assigned: Vec<Vec<u32>> = m
                .per_surface
                .iter()
                .map(|s| s.as_ref().map(|s| s.points.clone()).unwrap_or_default())
                .collect();
            plumb::measure::measure_all(
                &design.surfaces,
                &registered,
                &assigned,
                &Default::default(),
            )
        })
    });
    g.bench_function("check_laz", |b| {
        let mut o = CheckOptions::new(&files.design, &files.scan);
        o.zones = Some(files.zones.clone());
        b.iter(|| check(&o, &Silent).expect("check"))
    });
    g.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
