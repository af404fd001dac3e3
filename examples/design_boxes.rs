//! Design preparation at scale: N box elements in one OBJ, timed through `prepare_design`.
//!
//! ```text
//! cargo run --release --example design_boxes -- 10000 30000 100000   # time each size once
//! cargo run --release --example design_boxes -- write 10000 FILE.obj  # only write the OBJ
//! ```
//!
//! The boxes are 1 m cubes in rows along x that touch end to end, rows 0.5 m apart along y
//! (disjoint), and layers stacked along z that touch: every box has hidden contact faces, and
//! the layout grows as a cube, so every stage sees a realistic mix of neighbours. Each size
//! prints one line `RESULT boxes=N surfaces=S seconds=T` (the OBJ write is not timed).

use std::io::Write;
use std::path::Path;
use std::time::Instant;

// The same allocator as the plumb binary, so that the times compare like with like.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Writes `n` box groups `b0`, `b1`, ... to an OBJ file.
fn write_boxes(n: usize, path: &Path) -> Res<()> {
    let side = (n as f64).cbrt().ceil().max(1.0) as usize;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut v = 0usize;
    for k in 0..n {
        let (i, j, l) = (k % side, (k / side) % side, k / (side * side));
        let lo = [i as f64, j as f64 * 1.5, l as f64];
        writeln!(out, "g b{k}")?;
        for c in 0..8 {
            let x = lo[0] + (c & 1) as f64;
            let y = lo[1] + ((c >> 1) & 1) as f64;
            let z = lo[2] + ((c >> 2) & 1) as f64;
            writeln!(out, "v {x} {y} {z}")?;
        }
        // Outward quads of the cube (corner bit 0 = x, 1 = y, 2 = z).
        for q in [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ] {
            let [a, b, c, d] = q.map(|i| v + i + 1);
            writeln!(out, "f {a} {b} {c} {d}")?;
        }
        v += 8;
    }
    out.flush()?;
    Ok(())
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("write") {
        let n: usize = args.get(1).ok_or("write needs N")?.parse()?;
        let path = args.get(2).ok_or("write needs FILE")?;
        return write_boxes(n, Path::new(path));
    }
    let sizes: Vec<usize> = if args.is_empty() {
        vec![10_000, 30_000, 100_000]
    } else {
        args.iter().map(|a| a.parse()).collect::<Result<_, _>>()?
    };
    let dir = tempfile::tempdir()?;
    for n in sizes {
        let path = dir.path().join(format!("boxes{n}.obj"));
        write_boxes(n, &path)?;
        let t = Instant::now();
        let prepared = plumb::check::prepare_design(&path, None)?;
        let dt = t.elapsed().as_secs_f64();
        println!(
            "RESULT boxes={n} surfaces={} seconds={dt:.3}",
            prepared.surfaces.len()
        );
    }
    Ok(())
}
