//! The ray caster of `plumb simulate` (`plumb_synth::simulate`, parry3d-f64's TriMesh BVH) on
//! the real FZK-Haus and Duplex IFCs, the path `plumb simulate` runs: scene build, then every
//! automatic station's ray grid (`PLUMB_BENCH_RAY_STEP_DEG`, 0.7° by default: about 10^6 rays
//! per house).
//!
//! The comparison that chose parry3d-f64 over `bvh` 0.13 and `obvhs` 0.4 is this file at commit
//! bdee28c (`git show bdee28c:benches/raycast.rs`); its figures are in the README's
//! "Dependencies". Those crates are not kept as dependencies: `bvh` needs Rust 1.90 (above our
//! 1.85) and `obvhs` is f32 only.
//!
//! `cargo bench --bench raycast` (needs ../shared/data/ifc).

use criterion::{criterion_group, criterion_main, Criterion};
use plumb_synth::simulate::{auto_stations, scene_of, simulate, stations, SimOptions};
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn ifc(name: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/ifc")
        .join(name);
    assert!(
        p.exists(),
        "{} is missing: the bench needs ../shared/data",
        p.display()
    );
    p
}

fn bench(c: &mut Criterion) {
    let step = std::env::var("PLUMB_BENCH_RAY_STEP_DEG")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.7);
    let opts = SimOptions {
        step_deg: step,
        ..Default::default()
    };
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for name in ["AC20-FZK-Haus.ifc", "Duplex_A_20110907.ifc"] {
        let model = plumb::ifc::read_ifc(&ifc(name)).expect("read the IFC");
        let design = &model.design;
        let st = auto_stations(design, &model.spaces, &Default::default());
        let t = Instant::now();
        let scene = scene_of(design, stations::ground_level(design), &opts);
        let build = t.elapsed();
        let t = Instant::now();
        let scan = simulate(&scene, &st, &opts);
        let secs = t.elapsed().as_secs_f64();
        eprintln!(
            "[raycast] {name}: {} triangles, BVH built in {:.1} ms; {} stations, {} rays, {} points \
             in {secs:.2} s ({:.2} M rays/s)",
            scene.len(),
            build.as_secs_f64() * 1e3,
            st.len(),
            scan.rays,
            scan.positions.len(),
            scan.rays as f64 / secs / 1e6
        );
        g.bench_function(name, |b| b.iter(|| simulate(&scene, &st, &opts)));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
