//! Single stages of plumb, run alone on files, for `benches/peers.sh` to time against peers.
//!
//! ```text
//! cargo run --release --example peer -- gen DIR POINTS      # DIR/las/scan.las, DIR/laz/scan.laz (+ design)
//! cargo run --release --example peer -- gen-site DIR POINTS [REACH]  # the same, ground REACH m out
//! cargo run --release --example peer -- gen-sor FILE.ply POINTS
//! cargo run --release --example peer -- gen-icp DIR POINTS  # DIR/icp_src.ply, icp_tgt.ply, icp_truth.txt
//! cargo run --release --example peer -- decode FILE         # read + count, nothing else
//! cargo run --release --example peer -- voxel FILE [CELL]   # read + voxel grid
//! cargo run --release --example peer -- sor FILE [K SIGMA]  # statistical outlier removal alone
//! cargo run --release --example peer -- icp SRC TGT [TRUTH] # check's registration (pose search + ICP)
//! ```
//!
//! Each prints one line `RESULT key=value ...`; times cover the stage after its input is in memory
//! (`decode` and `voxel` time the whole read).

use plumb::clean::normals::estimate_normals_with;
use plumb::clean::outliers::remove_statistical_outliers;
use plumb::clean::voxel::VoxelGrid;
use plumb::cloud::{PointChunk, PointCloud};
use plumb::geom::{Isometry3, Point3, UnitVector3, Vector3};
use plumb::read::{open_scan, read_all_points, Scan};
use plumb::register::target::Target;
use plumb::register::{register_candidates, RegisterOptions};
use plumb::spatial::Knn;
use plumb_synth::files::{write_case, ScanKind};
use plumb_synth::{sample_scan, thesis_case, Pose, ScanOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

// The same allocator as the plumb binary, so that the stage timings compare like with like.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| -> Res<&str> {
        args.get(i).map(String::as_str).ok_or_else(|| {
            format!("missing argument {i}; see the header of examples/peer.rs").into()
        })
    };
    let num = |i: usize, default: f64| -> Res<f64> {
        args.get(i).map_or(Ok(default), |s| Ok(s.parse::<f64>()?))
    };
    match arg(0)? {
        "gen" => gen(Path::new(arg(1)?), num(2, 40e6)? as usize),
        "gen-site" => gen_site(Path::new(arg(1)?), num(2, 40e6)? as usize, num(3, 20.0)?),
        "gen-sor" => gen_sor(Path::new(arg(1)?), num(2, 5e6)? as usize),
        "gen-icp" => gen_icp(Path::new(arg(1)?), num(2, 2e6)? as usize),
        "decode" => decode(Path::new(arg(1)?)),
        "voxel" => voxel(Path::new(arg(1)?), num(2, 0.02)?),
        "sor" => sor(Path::new(arg(1)?), num(2, 16.0)? as usize, num(3, 2.0)?),
        "icp" => run_icp(
            Path::new(arg(1)?),
            Path::new(arg(2)?),
            args.get(3).map(PathBuf::from),
        ),
        other => Err(format!("unknown stage {other:?}").into()),
    }
}

fn scan_options(points: usize, seed: u64) -> ScanOptions {
    ScanOptions {
        clutter: true,
        ground: true,
        seed,
        target_points: points,
        ..ScanOptions::default()
    }
}

/// The thesis building, case 2, georeferenced, as LAS and as LAZ of the same points.
fn gen(dir: &Path, points: usize) -> Res<()> {
    let case = thesis_case(2);
    let opts = scan_options(points, 7);
    for (kind, sub) in [(ScanKind::Las, "las"), (ScanKind::Laz, "laz")] {
        let files = write_case(&dir.join(sub), &case, &Pose::georeferenced(), kind, &opts)?;
        println!("RESULT wrote={}", files.scan.display());
    }
    Ok(())
}

/// The same building as [`gen`] in a denser site: the ground scanned `reach` metres out
/// (a street, not an apron), so that the voxels are three times the bench's; LAS only.
fn gen_site(dir: &Path, points: usize, reach: f64) -> Res<()> {
    let case = thesis_case(2);
    let opts = ScanOptions {
        ground_reach_m: reach,
        ..scan_options(points, 7)
    };
    let files = write_case(
        &dir.join("las"),
        &case,
        &Pose::georeferenced(),
        ScanKind::Las,
        &opts,
    )?;
    println!("RESULT wrote={}", files.scan.display());
    Ok(())
}

/// A raw (not downsampled) scan in the design frame, as binary PLY: the SOR input.
fn gen_sor(path: &Path, points: usize) -> Res<()> {
    let case = thesis_case(2);
    let scan = sample_scan(&case.built, &Pose::identity(), &scan_options(points, 9));
    plumb::write::write_ply_points(path, &scan.positions, &Default::default())?;
    println!(
        "RESULT wrote={} points={}",
        path.display(),
        scan.positions.len()
    );
    Ok(())
}

/// The known misalignment of the ICP source: 2° yaw and a tilt, 0.25 m off.
fn icp_perturbation() -> Isometry3<f64> {
    Isometry3::new(
        Vector3::new(0.25, -0.18, 0.06),
        Vector3::new(0.004, -0.003, 2f64.to_radians()),
    )
}

/// Two independent scans of the same building, 2 cm voxels, the source moved by a known pose.
fn gen_icp(dir: &Path, points: usize) -> Res<()> {
    std::fs::create_dir_all(dir)?;
    let case = thesis_case(2);
    let moved = icp_perturbation();
    for (name, seed, iso) in [
        ("icp_tgt.ply", 11, Isometry3::identity()),
        ("icp_src.ply", 12, moved),
    ] {
        let scan = sample_scan(&case.built, &Pose::identity(), &scan_options(points, seed));
        let cloud = voxelise_points(&scan.positions, 0.02);
        let pts: Vec<Point3<f64>> = cloud
            .positions
            .iter()
            .map(|p| iso * cloud.frame.to_world(p))
            .collect();
        plumb::write::write_ply_points(&dir.join(name), &pts, &Default::default())?;
        println!("RESULT wrote={} points={}", name, pts.len());
    }
    // The answer ICP should find: source → target.
    let truth = moved.inverse().to_homogeneous();
    let rows: Vec<String> = (0..4)
        .map(|r| {
            (0..4)
                .map(|c| format!("{:.12}", truth[(r, c)]))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    std::fs::write(dir.join("icp_truth.txt"), rows.join("\n") + "\n")?;
    Ok(())
}

fn voxelise_points(pts: &[Point3<f64>], cell: f64) -> PointCloud {
    let mut g = VoxelGrid::new(cell);
    for p in pts {
        g.add_point(p);
    }
    g.finish()
}

fn decode(path: &Path) -> Res<()> {
    let t = Instant::now();
    let mut n = 0u64;
    let mut chunk = PointChunk::default();
    match open_scan(path)? {
        Scan::Points(mut src) => loop {
            chunk.clear();
            let got = src.read_chunk(plumb::check::READ_CHUNK, &mut chunk)?;
            if got == 0 {
                break;
            }
            n += got as u64;
        },
        Scan::Mesh(m) => n = m.mesh.positions.len() as u64,
    }
    println!(
        "RESULT stage=decode points={n} secs={:.3}",
        t.elapsed().as_secs_f64()
    );
    Ok(())
}

fn voxel(path: &Path, cell: f64) -> Res<()> {
    let t = Instant::now();
    let v = plumb::check::voxelise_scan(path, cell, usize::MAX, &plumb::progress::Silent)?;
    println!(
        "RESULT stage=voxel points={} voxels={} secs={:.3}",
        v.points_read,
        v.cloud.len(),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}

/// All points of a file in a local frame (the first point is the origin).
fn local_cloud(path: &Path) -> Res<PointCloud> {
    let chunk = read_all_points(path)?;
    let origin = chunk
        .positions
        .first()
        .map(|p| p.coords)
        .unwrap_or_default();
    Ok(PointCloud {
        frame: plumb::cloud::LocalFrame { origin },
        positions: chunk.positions.iter().map(|p| p - origin).collect(),
        normals: Vec::new(),
    })
}

fn sor(path: &Path, k: usize, sigma: f64) -> Res<()> {
    let cloud = local_cloud(path)?;
    let n = cloud.len();
    let t = Instant::now();
    let (kept, out) = remove_statistical_outliers(cloud, k, sigma);
    println!(
        "RESULT stage=sor points={n} kept={} removed={} threshold_m={:.5} secs={:.3}",
        kept.len(),
        out.removed,
        out.threshold_m,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}

fn run_icp(src_path: &Path, tgt_path: &Path, truth: Option<PathBuf>) -> Res<()> {
    let src = read_all_points(src_path)?.positions;
    let tgt = read_all_points(tgt_path)?.positions;
    let t = Instant::now();
    // Point-to-plane needs the target's normals only (as Open3D computes them).
    let tree = Knn::new(&tgt);
    let tgt_normals = estimate_normals_with(&tree, &tgt, 16).normals;
    let target = Target {
        normals: tgt_normals
            .iter()
            .map(|n| UnitVector3::new_normalize(*n))
            .collect(),
        surface: vec![0; tgt.len()],
        points: tgt,
    };
    let prep = t.elapsed().as_secs_f64();
    // The path `plumb check` runs: the source's normals and open sides, its subsamples, the
    // pose search (no initial pose is used: the 2° and 25 cm perturbation is found, not
    // refined), the settling of the candidates and the fine point-to-plane ICP, with the
    // check's own options at 2 cm voxels. (Its refinement alone, `--scan-in-design-frame`,
    // expects a pose within centimetres and does not reach this one.)
    let scan = PointCloud {
        positions: src,
        ..Default::default()
    };
    let opts = RegisterOptions {
        scan_path: src_path.to_path_buf(),
        facing_cell: 0.04,
        ..Default::default()
    };
    let r = register_candidates(&scan, &target, &opts)?
        .into_iter()
        .next()
        .ok_or("registration found no pose")?;
    let src = scan.positions;
    let secs = t.elapsed().as_secs_f64();
    let m = r.transform.to_homogeneous();
    let flat: Vec<String> = m.transpose().iter().map(|v| format!("{v:.9}")).collect();
    let err = truth
        .map(|p| transform_error(&p, &r.transform))
        .transpose()?;
    let err = err.map_or(String::new(), |(rot, tr)| {
        format!(" rot_err_deg={rot:.5} trans_err_m={tr:.5}")
    });
    println!(
        "RESULT stage=icp points={} iterations={} secs={secs:.3} normals_tree_secs={prep:.3}{err} transform={}",
        src.len(),
        r.iterations,
        flat.join(",")
    );
    Ok(())
}

/// Rotation angle (degrees) and translation (metres) between `got` and the 4x4 in `truth`.
fn transform_error(truth: &Path, got: &Isometry3<f64>) -> Res<(f64, f64)> {
    let text = std::fs::read_to_string(truth)?;
    let v: Vec<f64> = text
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    if v.len() != 16 {
        return Err(format!("{}: expected 16 numbers", truth.display()).into());
    }
    let m = nalgebra::Matrix4::from_row_slice(&v);
    let d = m * got.inverse().to_homogeneous();
    let cos = ((d[(0, 0)] + d[(1, 1)] + d[(2, 2)] - 1.0) / 2.0).clamp(-1.0, 1.0);
    let tr = Vector3::new(d[(0, 3)], d[(1, 3)], d[(2, 3)]).norm();
    Ok((cos.acos().to_degrees(), tr))
}
