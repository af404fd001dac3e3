//! plumb's PLY reader (`plumb::read::open_scan`) against ply-rs-bw 4 on the same files, to
//! decide which one plumb uses (README, "Dependencies").
//!
//! Files (written once into a temp dir): 3 M vertices binary little-endian `double x y z`;
//! 3 M vertices binary little-endian `double x y z, float nx ny nz, uchar red green blue`;
//! 1 M vertices ascii `x y z` with 6 decimals.
//!
//! plumb is timed streaming (chunks of `check::READ_CHUNK` points, dropped, as the check feeds
//! its voxel grid) and reading everything into one `PointChunk` (`read_all_points`), the same
//! result ply-rs-bw gives. ply-rs-bw is timed with a typed vertex struct (its fast path:
//! `PropertyAccess` setters, no maps) and, on one file, with its `DefaultElement` (a map per
//! vertex). A counting allocator reports each reader's peak heap for one read of each file.
//!
//! `cargo bench --bench ply` (`PLUMB_BENCH_PLY_POINTS` changes the binary files' size).

use std::alloc::{GlobalAlloc, Layout, System};
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Point3, Vector3};
use plumb::cloud::PointChunk;
use plumb::read::{open_scan, read_all_points, Scan};
use plumb::write::{write_ply_points, PlyPointProps};
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{DefaultElement, PropertyAccess, PropertyAccessResult};

/// The system allocator, counting live and peak bytes.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call to `System` unchanged; the counters are plain atomics.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = System.alloc(layout);
        if !p.is_null() {
            let now = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout);
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = System.realloc(ptr, layout, new_size);
        if !p.is_null() {
            if new_size >= layout.size() {
                let now = LIVE.fetch_add(new_size - layout.size(), Ordering::Relaxed)
                    + (new_size - layout.size());
                PEAK.fetch_max(now, Ordering::Relaxed);
            } else {
                LIVE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
            }
        }
        p
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Peak heap above the live heap at the start while `f` runs, and its time.
fn peak_of<T>(f: impl FnOnce() -> T) -> (usize, Duration) {
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let t = Instant::now();
    let out = f();
    let dt = t.elapsed();
    drop(out);
    (PEAK.load(Ordering::Relaxed) - base, dt)
}

fn env(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// A vertex as a caller of ply-rs-bw would type it: what plumb keeps of a point.
#[derive(Debug, Default, Clone, Copy)]
struct Vertex {
    p: [f64; 3],
    n: [f32; 3],
    c: [u8; 3],
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex::default()
    }

    fn set_double(&mut self, name: &str, v: f64) -> PropertyAccessResult {
        match name {
            "x" => self.p[0] = v,
            "y" => self.p[1] = v,
            "z" => self.p[2] = v,
            _ => return PropertyAccessResult::Ignored,
        }
        PropertyAccessResult::Set
    }

    fn set_float(&mut self, name: &str, v: f32) -> PropertyAccessResult {
        match name {
            "x" | "y" | "z" => return self.set_double(name, f64::from(v)),
            "nx" => self.n[0] = v,
            "ny" => self.n[1] = v,
            "nz" => self.n[2] = v,
            _ => return PropertyAccessResult::Ignored,
        }
        PropertyAccessResult::Set
    }

    fn set_uchar(&mut self, name: &str, v: u8) -> PropertyAccessResult {
        match name {
            "red" => self.c[0] = v,
            "green" => self.c[1] = v,
            "blue" => self.c[2] = v,
            _ => return PropertyAccessResult::Ignored,
        }
        PropertyAccessResult::Set
    }
}

/// ply-rs-bw with a typed vertex: header, then the vertex element into a `Vec`.
fn ply_rs_typed(path: &Path) -> Vec<Vertex> {
    let mut r = Reader::new(BufReader::new(File::open(path).expect("open")));
    let p = Parser::<Vertex>::new();
    let header = p.read_header(&mut r).expect("header");
    let el = header.elements.get("vertex").expect("vertex element");
    p.read_payload_for_element(&mut r, el, &header)
        .expect("payload")
}

/// ply-rs-bw's quick start: `read_ply` into `DefaultElement` maps.
fn ply_rs_default(path: &Path) -> usize {
    let mut f = BufReader::new(File::open(path).expect("open"));
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut f)
        .expect("read");
    ply.payload.get("vertex").map_or(0, Vec::len)
}

/// plumb as the check reads a scan: chunk by chunk, each chunk dropped before the next.
fn plumb_stream(path: &Path) -> u64 {
    let Scan::Points(mut src) = open_scan(path).expect("open") else {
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

fn plumb_all(path: &Path) -> PointChunk {
    read_all_points(path).expect("read")
}

/// Positions, unit normals and colours of the bench's points.
type Columns = (Vec<Point3<f64>>, Vec<Vector3<f32>>, Vec<[u8; 3]>);

/// Points on a 20 m x 12 m x 3 m room's faces, with unit normals and colours.
fn points(n: usize) -> Columns {
    let mut p = Vec::with_capacity(n);
    let mut nv = Vec::with_capacity(n);
    let mut c = Vec::with_capacity(n);
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..n {
        let (u, v) = (rnd(), rnd());
        let (pt, nrm): (Point3<f64>, Vector3<f32>) = match i % 3 {
            0 => (Point3::new(20.0 * u, 12.0 * v, 0.0), Vector3::z()),
            1 => (Point3::new(20.0 * u, 0.0, 3.0 * v), Vector3::y()),
            _ => (Point3::new(0.0, 12.0 * u, 3.0 * v), Vector3::x()),
        };
        p.push(pt + Vector3::new(1000.0, 2000.0, 50.0));
        nv.push(nrm);
        c.push([(i % 251) as u8, (i % 241) as u8, (i % 239) as u8]);
    }
    (p, nv, c)
}

fn write_ascii(path: &Path, pts: &[Point3<f64>]) {
    let mut w = BufWriter::new(File::create(path).expect("create"));
    write!(
        w,
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty double x\nproperty double y\n\
         property double z\nend_header\n",
        pts.len()
    )
    .expect("header");
    for p in pts {
        writeln!(w, "{:.6} {:.6} {:.6}", p.x, p.y, p.z).expect("write");
    }
    w.flush().expect("flush");
}

fn mib(b: usize) -> f64 {
    b as f64 / (1024.0 * 1024.0)
}

fn ply(c: &mut Criterion) {
    let n = env("PLUMB_BENCH_PLY_POINTS", 3_000_000);
    let n_ascii = n / 3;
    let dir = tempfile::tempdir().expect("temp dir");
    let xyz = dir.path().join("xyz_double.ply");
    let full = dir.path().join("xyz_normals_rgb.ply");
    let ascii = dir.path().join("xyz_ascii.ply");
    {
        let (p, nv, col) = points(n);
        write_ply_points(&xyz, &p, &PlyPointProps::default()).expect("xyz");
        let props = PlyPointProps {
            normals: Some(&nv),
            colors: Some(&col),
            ..PlyPointProps::default()
        };
        write_ply_points(&full, &p, &props).expect("full");
        write_ascii(&ascii, &p[..n_ascii]);
        // Same vertices from both readers.
        let a = plumb_all(&full);
        let b = ply_rs_typed(&full);
        assert_eq!(a.len(), b.len());
        assert!(a
            .positions
            .iter()
            .zip(&b)
            .all(|(a, b)| [a.x, a.y, a.z] == b.p));
        assert!(a
            .normals
            .iter()
            .zip(&b)
            .all(|(a, b)| [a.x, a.y, a.z] == b.n));
        assert!(a.colors.iter().zip(&b).all(|(a, b)| *a == b.c));
        let a = plumb_all(&ascii);
        let b = ply_rs_typed(&ascii);
        assert_eq!(a.len(), b.len());
        assert!(a
            .positions
            .iter()
            .zip(&b)
            .all(|(a, b)| [a.x, a.y, a.z] == b.p));
    }
    let files = [
        ("bin_xyz_double", &xyz, n),
        ("bin_xyz_normals_rgb", &full, n),
        ("ascii_xyz", &ascii, n_ascii),
    ];
    for (name, path, count) in files {
        let size = std::fs::metadata(path).expect("size").len() as usize;
        let (ps, ts) = peak_of(|| plumb_stream(path));
        let (pa, ta) = peak_of(|| plumb_all(path));
        let (pr, tr) = peak_of(|| ply_rs_typed(path));
        eprintln!(
            "[ply memory] {name}: {count} vertices, file {:.0} MiB; peak heap: plumb stream \
             {:.1} MiB ({ts:.2?}), plumb read_all_points {:.0} MiB ({ta:.2?}), ply-rs-bw typed \
             {:.0} MiB ({tr:.2?})",
            mib(size),
            mib(ps),
            mib(pa),
            mib(pr)
        );
        if name == "bin_xyz_double" {
            let (pd, td) = peak_of(|| ply_rs_default(path));
            eprintln!(
                "[ply memory] {name}: ply-rs-bw DefaultElement {:.0} MiB ({td:.2?})",
                mib(pd)
            );
        }
    }
    for (name, path, count) in files {
        let mut g = c.benchmark_group(format!("ply_{name}_{count}"));
        g.sample_size(10).measurement_time(Duration::from_secs(5));
        g.bench_function("plumb_stream", |b| b.iter(|| plumb_stream(path)));
        g.bench_function("plumb_read_all_points", |b| b.iter(|| plumb_all(path)));
        g.bench_function("ply_rs_bw_typed", |b| b.iter(|| ply_rs_typed(path)));
        if name == "bin_xyz_double" {
            g.bench_function("ply_rs_bw_default_element", |b| {
                b.iter(|| ply_rs_default(path))
            });
        }
        g.finish();
    }
}

criterion_group!(benches, ply);
criterion_main!(benches);
