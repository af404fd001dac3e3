//! Reading real IFC files (STEP parse, geometry, openings, spaces) into a design: FZK-Haus
//! (IFC4, 2.5 MB) and Duplex (IFC2X3, 2.4 MB); the target is under 0.5 s each.
//!
//! `cargo bench --bench ifc_read` (skips files missing from /work/shared/data).

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::PathBuf;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("ifc_read");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for name in ["AC20-FZK-Haus.ifc", "Duplex_A_20110907.ifc"] {
        let p = PathBuf::from("/work/shared/data/ifc").join(name);
        if !p.exists() {
            println!("skipped: {} missing", p.display());
            continue;
        }
        g.bench_function(format!("parse {name}"), |b| {
            b.iter(|| plumb::ifc::step::read_step(&p).map(|f| f.entities.len()))
        });
        g.bench_function(format!("read_ifc {name}"), |b| {
            b.iter(|| plumb::ifc::read_ifc(&p).map(|m| m.design.elements.len()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
