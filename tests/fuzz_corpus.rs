//! The short fuzzing pass CI runs: every reader over every committed fuzz corpus file
//! (`fixtures/fuzz/corpus/<target>/`) and over a few hundred deterministic mutations of them
//! (byte flips, truncations, insertions, repeats, big counts). Each run must end in `Ok` or `Err`, never a panic, and
//! the whole pass must stay within a few seconds. The long runs are `cargo fuzz` (see
//! `fixtures/fuzz/README.md`); this keeps what they found from coming back.

use std::io::Cursor;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use plumb::cloud::PointChunk;
use plumb::read::{self, PointSource, Scan};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

/// Mutations tried per target, spread over its corpus files in turn.
const MUTATIONS: usize = 48;

fn drain(mut src: Box<dyn PointSource>) {
    let mut out = PointChunk::default();
    while let Ok(n) = src.read_chunk(4096, &mut out) {
        if n == 0 {
            break;
        }
        out.clear();
    }
}

fn drain_scan(scan: plumb::Result<Scan>) {
    if let Ok(Scan::Points(src)) = scan {
        drain(src);
    }
}

/// Runs the reader a fuzz target runs, on `data` (`scratch` holds files for seeking readers).
fn read_as(target: &str, data: &[u8], scratch: &Path) {
    let stream = || -> read::Stream { Box::new(Cursor::new(data.to_vec())) };
    match target {
        "las" | "e57" => {
            // The LAS corpus holds LAZ too: both are tried through the same extension sniffing.
            for ext in if target == "las" {
                &["las", "laz"][..]
            } else {
                &["e57"][..]
            } {
                let p = scratch.join(format!("in.{ext}"));
                std::fs::write(&p, data).unwrap();
                drain_scan(read::open_scan(&p));
            }
        }
        "ply_ascii" | "ply_binary" => {
            let path = Path::new("fuzz.ply");
            drain_scan(read::ply::open_ply_scan(
                path,
                stream(),
                Some(data.len() as u64),
            ));
            drain_scan(read::ply::open_ply_scan(path, stream(), None));
        }
        "xyz" => drain(Box::new(read::xyz::XyzPoints::from_stream(
            Path::new("fuzz.xyz"),
            stream(),
        ))),
        "obj" => {
            let _ = read::obj::read_obj_from(Path::new("fuzz.obj"), stream());
        }
        "ifc" => {
            let path = Path::new("fuzz.ifc");
            if let Ok(f) = plumb::ifc::step::parse_step(data, path) {
                let _ = plumb::ifc::model_from_step(&f, path);
            }
        }
        other => panic!("corpus folder {other} has no reader here"),
    }
}

/// A deterministic mutation of `data`.
fn mutate(data: &[u8], rng: &mut SmallRng) -> Vec<u8> {
    let mut d = data.to_vec();
    if d.is_empty() {
        return vec![rng.random()];
    }
    for _ in 0..rng.random_range(1..4) {
        let len = d.len().max(1);
        let at = rng.random_range(0..len);
        match rng.random_range(0..6) {
            0 => {
                if let Some(b) = d.get_mut(at) {
                    *b ^= 1 << rng.random_range(0..8);
                }
            }
            1 => d.truncate(at),
            2 => d.insert(at.min(d.len()), rng.random()),
            3 => {
                // Interesting bytes for these formats: separators, digits, list and string marks.
                let b = *b"\n ;(),'#-9e.\0\xff"
                    .get(rng.random_range(0..15))
                    .unwrap_or(&b'0');
                if let Some(x) = d.get_mut(at) {
                    *x = b;
                }
            }
            4 => {
                let end = (at + rng.random_range(1..64)).min(d.len());
                let piece = d[at.min(end)..end].to_vec();
                d.splice(at.min(d.len())..at.min(d.len()), piece);
            }
            _ => {
                // A header count or length field overwritten with a big value.
                let end = (at + 4).min(d.len());
                for x in &mut d[at.min(end)..end] {
                    *x = 0xff;
                }
            }
        }
    }
    d
}

fn corpus_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fuzz/corpus")
}

#[test]
fn every_reader_survives_the_corpus_and_its_mutations() {
    let root = corpus_root();
    let scratch = tempfile::tempdir().unwrap();
    let start = Instant::now();
    let mut runs = 0usize;
    let mut targets: Vec<PathBuf> = std::fs::read_dir(&root)
        .unwrap_or_else(|e| panic!("{}: {e}", root.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    targets.sort();
    assert!(targets.len() >= 7, "a corpus per fuzz target: {targets:?}");
    for dir in targets {
        let target = dir.file_name().unwrap().to_string_lossy().into_owned();
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{}: empty corpus", dir.display());
        let corpus: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
        let mut rng = SmallRng::seed_from_u64(0x5eed);
        // Every file as it is (m = 0), then the mutations, file after file.
        let inputs = (0..corpus.len())
            .map(|k| (k, 0, corpus[k].clone()))
            .chain((0..MUTATIONS).map(|m| {
                let k = m % corpus.len();
                (k, m + 1, mutate(&corpus[k], &mut rng))
            }))
            .collect::<Vec<_>>();
        for (k, m, input) in inputs {
            assert!(
                corpus[k].len() < 1 << 20,
                "{}: over 1 MiB",
                files[k].display()
            );
            let r = catch_unwind(AssertUnwindSafe(|| {
                read_as(&target, &input, scratch.path())
            }));
            if r.is_err() {
                let keep = std::env::temp_dir().join(format!("plumb-fuzz-panic-{target}-{k}-{m}"));
                let _ = std::fs::write(&keep, &input);
                panic!(
                    "{target}: {} mutation {m} panicked; input kept at {}",
                    files[k].display(),
                    keep.display()
                );
            }
            runs += 1;
        }
    }
    let took = start.elapsed();
    println!("{runs} reader runs in {took:?}");
    assert!(
        took < Duration::from_secs(30),
        "the corpus pass took {took:?}"
    );
}
