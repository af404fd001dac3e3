//! The project's k-d tree (`plumb::spatial::Knn`) against kiddo 6.3 on the neighbour queries the
//! check runs, on the same data, to decide which one plumb uses (README, "Dependencies").
//!
//! - SOR k-NN: every point of a voxelised 1 M-point building scan with its `k` nearest (itself
//!   included). `clean()` asks for `k = max(sor_k + 1, normal_k + 2) = 18` (the normals reuse
//!   the outlier search's lists); `k = 16` is timed as well.
//! - ICP nearest: one nearest design sample within 10 cm for each of 200 k scan points slightly
//!   off the design, against the registration target (1.5 cm grid) of the design surfaces.
//!
//! Both libraries run per point on rayon's pool, the way the stages call them. Before timing,
//! the setup checks that kiddo, with the tie-break below, returns exactly what `Knn` returns
//! (same indices, same order) on the bench data and on an exact grid full of equal distances.
//!
//! `cargo bench --bench knn` (`PLUMB_BENCH_SOR_POINTS`, `PLUMB_BENCH_ICP_QUERIES` change sizes).

use std::num::NonZeroUsize;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use plumb::clean::VoxelGrid;
use plumb::cloud::{PointChunk, PointCloud};
use plumb::spatial::Knn;
use plumb_synth::{design_mesh, sample_scan, thesis_case, Pose, ScanOptions};
use rayon::prelude::*;

type Kiddo = ImmutableKdTree<f64, 3>;

/// What `clean()` asks `map_self_knn` for (sor_k 16 + itself, normal_k 16 + 2 spare).
const K_CHECK: usize = 18;
/// The SOR neighbourhood alone (sor_k 16, itself included), as the brief names it.
const K_SOR: usize = 16;
/// Extra neighbours asked of kiddo so that ties at the k-th distance can be broken by index.
const EXTRA: usize = 4;
/// ICP search radius: mid-schedule (scale 7 cm + slack 3 cm).
const ICP_RADIUS: f64 = 0.10;
/// Chunk of source points per task, as in `register::icp`.
const ICP_CHUNK: usize = 4096;

fn env(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn arr(p: &Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// Squared distance summed in the order `Knn` sums it.
fn d2(a: &[f64; 3], q: &[f64; 3]) -> f64 {
    (a[0] - q[0]).powi(2) + (a[1] - q[1]).powi(2) + (a[2] - q[2]).powi(2)
}

fn mean_dist(nb: &[(usize, f64)]) -> f64 {
    nb.iter().map(|x| x.1).sum::<f64>() / nb.len().max(1) as f64
}

fn kiddo_tree(pts: &[[f64; 3]]) -> Kiddo {
    Kiddo::new_from_slice_parallel(pts).expect("kiddo build")
}

fn nz(n: usize) -> NonZeroUsize {
    NonZeroUsize::new(n.max(1)).expect("non-zero")
}

/// kiddo's `k` nearest in `Knn`'s order: `(distance², index)`, the distances recomputed as `Knn`
/// computes them. kiddo's order among equal distances is unspecified, and so is which of
/// several points tied at the k-th distance it keeps. So it is asked for `k + EXTRA`: when the
/// last of those is strictly farther than the k-th, every point tied with the k-th is among
/// them, and sorting by `(d², index)` gives the exact answer. Otherwise (a run of more than
/// `EXTRA` ties, seen only on exact grids) a radius query at the k-th distance fetches all of
/// them.
fn kiddo_knn_exact(tree: &Kiddo, pts: &[[f64; 3]], q: &[f64; 3], k: usize) -> Vec<(usize, f64)> {
    let res = tree
        .query(q)
        .nearest_n::<SquaredEuclidean<f64>>(nz(k + EXTRA))
        .execute();
    let mut c: Vec<(f64, u32)> = res
        .iter()
        .map(|r| (d2(&pts[r.item as usize], q), r.item))
        .collect();
    c.sort_unstable_by(|a, b| a.partial_cmp(b).expect("finite"));
    if c.len() > k && c[k - 1].0 >= c[c.len() - 1].0 {
        let dk = c[k - 1].0;
        c = tree
            .query(q)
            .within::<SquaredEuclidean<f64>>(dk)
            .execute()
            .iter()
            .map(|r| (d2(&pts[r.item as usize], q), r.item))
            .filter(|x| x.0 <= dk)
            .collect();
        c.sort_unstable_by(|a, b| a.partial_cmp(b).expect("finite"));
    }
    c.truncate(k);
    c.into_iter()
        .map(|(d2, i)| (i as usize, d2.sqrt()))
        .collect()
}

/// kiddo's nearest within `r` in `Knn`'s order: the nearest two tell whether the first is tied;
/// a tie is settled by a radius query at that distance (lowest index wins).
fn kiddo_nearest_exact(tree: &Kiddo, pts: &[[f64; 3]], q: &[f64; 3], r: f64) -> Option<usize> {
    let res = tree
        .query(q)
        .nearest_n::<SquaredEuclidean<f64>>(nz(2))
        .within(r * r)
        .execute();
    let mut c: Vec<(f64, u32)> = res
        .iter()
        .map(|x| (d2(&pts[x.item as usize], q), x.item))
        .collect();
    c.sort_unstable_by(|a, b| a.partial_cmp(b).expect("finite"));
    if c.len() == 2 && c[0].0 == c[1].0 {
        let d = c[0].0;
        return tree
            .query(q)
            .within::<SquaredEuclidean<f64>>(d)
            .execute()
            .iter()
            .filter(|x| d2(&pts[x.item as usize], q) <= d)
            .map(|x| x.item as usize)
            .min();
    }
    c.first().filter(|x| x.0 <= r * r).map(|x| x.1 as usize)
}

/// kiddo as it comes: the nearest, kept if within `r` (nearest_one takes no radius).
fn kiddo_nearest_one(tree: &Kiddo, q: &[f64; 3], r: f64) -> Option<usize> {
    let n = tree
        .query(q)
        .nearest_one::<SquaredEuclidean<f64>>()
        .execute();
    (n.distance <= r * r).then_some(n.item as usize)
}

/// kiddo as it comes, pruned by the radius: `nearest_n(1).within(r²)`.
fn kiddo_nearest_within(tree: &Kiddo, q: &[f64; 3], r: f64) -> Option<usize> {
    tree.query(q)
        .nearest_n::<SquaredEuclidean<f64>>(nz(1))
        .within(r * r)
        .execute()
        .first()
        .map(|x| x.item as usize)
}

fn voxelise(pts: &[Point3<f64>], voxel: f64) -> PointCloud {
    let mut g = VoxelGrid::new(voxel);
    for c in pts.chunks(1 << 16) {
        g.add_chunk(&PointChunk {
            positions: c.to_vec(),
            ..PointChunk::default()
        });
    }
    g.finish()
}

/// The voxelised thesis building scan (case 2: as-built deviations, clutter, ground, 3 mm
/// noise, 1 % outliers) in the design frame, at about `want` points after a 1.5 cm voxel grid.
fn building_cloud() -> &'static [Point3<f64>] {
    static CLOUD: std::sync::OnceLock<Vec<Point3<f64>>> = std::sync::OnceLock::new();
    CLOUD.get_or_init(|| make_building_cloud(env("PLUMB_BENCH_SOR_POINTS", 1_000_000)))
}

fn make_building_cloud(want: usize) -> Vec<Point3<f64>> {
    let case = thesis_case(2);
    let opts = ScanOptions {
        clutter: true,
        ground: true,
        seed: 7,
        target_points: want * 3 / 2,
        ..ScanOptions::default()
    };
    let scan = sample_scan(&case.built, &Pose::identity(), &opts);
    let v = voxelise(&scan.positions, 0.015);
    // Back from the voxel grid's local frame to the design frame.
    v.positions.iter().map(|p| p + v.frame.origin).collect()
}

/// The registration target the check builds, the design's visible surfaces sampled on a grid,
/// at 1.5 cm (the check's 2 cm gives 0.6 M samples on this building; real houses reach 6-13 M).
fn design_target() -> plumb::register::Target {
    let case = thesis_case(2);
    let design = plumb::design::Design::from_mesh(&design_mesh(&case.design));
    let surfaces = plumb::design::surfaces::visible_surfaces(&design, &Default::default());
    plumb::register::sample_surfaces(&surfaces, 0.015)
}

/// An exact 3-D grid of 1 cm steps: most neighbours sit at equal distances.
fn tie_grid(n: usize) -> Vec<Point3<f64>> {
    let side = (n as f64).cbrt().ceil() as usize;
    let mut v = Vec::with_capacity(side * side * side);
    // Points in a scrambled order, so that index order is not tree order.
    for i in 0..side * side * side {
        let j = (i * 7919) % (side * side * side);
        let (x, y, z) = (j % side, (j / side) % side, j / (side * side));
        v.push(Point3::new(
            x as f64 * 0.01,
            y as f64 * 0.01,
            z as f64 * 0.01,
        ));
    }
    v.truncate(n);
    v
}

/// Checks kiddo (tie-broken) against `Knn` on every point of `pts`; returns how many points
/// plain kiddo (its own order, no tie-break) answered differently.
fn verify_knn(name: &str, pts: &[Point3<f64>], k: usize) -> usize {
    let own = Knn::new(pts);
    let flat: Vec<[f64; 3]> = pts.iter().map(arr).collect();
    let kd = kiddo_tree(&flat);
    let own_lists: Vec<Vec<usize>> =
        own.map_self_knn(pts, k, |_, nb| nb.iter().map(|x| x.0).collect());
    let stats: Vec<(bool, bool, bool)> = flat
        .par_iter()
        .enumerate()
        .map(|(i, q)| {
            let exact: Vec<usize> = kiddo_knn_exact(&kd, &flat, q, k)
                .iter()
                .map(|x| x.0)
                .collect();
            let plain: Vec<usize> = kd
                .query(q)
                .nearest_n::<SquaredEuclidean<f64>>(nz(k))
                .execute()
                .iter()
                .map(|x| x.item as usize)
                .collect();
            let per_point: Vec<usize> = own.nearest_k(&pts[i], k).iter().map(|x| x.0).collect();
            (
                exact == own_lists[i],
                per_point == own_lists[i],
                plain == own_lists[i],
            )
        })
        .collect();
    let exact_bad = stats.iter().filter(|s| !s.0).count();
    let own_bad = stats.iter().filter(|s| !s.1).count();
    let plain_bad = stats.iter().filter(|s| !s.2).count();
    eprintln!(
        "[knn verify] {name}: {} points, k {k}: kiddo+tie-break differs on {exact_bad}, \
         Knn::nearest_k on {own_bad}, plain kiddo on {plain_bad} ({:.2} %)",
        pts.len(),
        100.0 * plain_bad as f64 / pts.len().max(1) as f64
    );
    assert_eq!(exact_bad, 0, "kiddo with tie-break must match Knn");
    assert_eq!(own_bad, 0, "map_self_knn must match nearest_k");
    plain_bad
}

fn verify_nearest(name: &str, target: &[Point3<f64>], queries: &[Point3<f64>], r: f64) {
    let own = Knn::new(target);
    let flat: Vec<[f64; 3]> = target.iter().map(arr).collect();
    let kd = kiddo_tree(&flat);
    let stats: Vec<(bool, bool)> = queries
        .par_iter()
        .map(|q| {
            let o = own.nearest_within(q, r).map(|m| m.0);
            let e = kiddo_nearest_exact(&kd, &flat, &arr(q), r);
            let p = kiddo_nearest_one(&kd, &arr(q), r);
            (e == o, p == o)
        })
        .collect();
    let exact_bad = stats.iter().filter(|s| !s.0).count();
    let plain_bad = stats.iter().filter(|s| !s.1).count();
    eprintln!(
        "[knn verify] {name}: {} queries, r {r}: kiddo+tie-break differs on {exact_bad}, \
         plain kiddo nearest_one on {plain_bad}",
        queries.len()
    );
    assert_eq!(exact_bad, 0, "kiddo with tie-break must match Knn");
}

fn sor(c: &mut Criterion) {
    let cloud = building_cloud();
    let n = cloud.len();
    eprintln!("[knn] SOR cloud: {n} points (voxel 1.5 cm)");
    verify_knn("building scan", cloud, K_CHECK);
    verify_knn("exact 1 cm grid", &tie_grid(200_000), K_CHECK);
    let flat: Vec<[f64; 3]> = cloud.iter().map(arr).collect();

    let mut g = c.benchmark_group(format!("build_{n}"));
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.bench_function("own_Knn_new", |b| b.iter(|| Knn::new(cloud)));
    g.bench_function("kiddo_new_from_slice_parallel", |b| {
        b.iter(|| kiddo_tree(&flat))
    });
    g.finish();

    let own = Knn::new(cloud);
    let kd = kiddo_tree(&flat);
    for k in [K_CHECK, K_SOR] {
        let mut g = c.benchmark_group(format!("sor_knn_k{k}_{n}"));
        g.sample_size(10).measurement_time(Duration::from_secs(8));
        g.bench_function("own_map_self_knn", |b| {
            b.iter(|| own.map_self_knn(cloud, k, |_, nb| mean_dist(nb)))
        });
        g.bench_function("own_nearest_k", |b| {
            b.iter(|| {
                cloud
                    .par_iter()
                    .map(|p| mean_dist(&own.nearest_k(p, k)))
                    .collect::<Vec<f64>>()
            })
        });
        g.bench_function("kiddo_nearest_n", |b| {
            b.iter(|| {
                flat.par_iter()
                    .map(|q| {
                        let r = kd
                            .query(q)
                            .nearest_n::<SquaredEuclidean<f64>>(nz(k))
                            .execute();
                        r.iter().map(|x| x.distance.sqrt()).sum::<f64>() / r.len() as f64
                    })
                    .collect::<Vec<f64>>()
            })
        });
        g.bench_function("kiddo_nearest_n_tiebreak", |b| {
            b.iter(|| {
                flat.par_iter()
                    .map(|q| mean_dist(&kiddo_knn_exact(&kd, &flat, q, k)))
                    .collect::<Vec<f64>>()
            })
        });
        g.finish();
    }
}

fn icp(c: &mut Criterion) {
    let target = design_target();
    let tpts = &target.points;
    let scan = building_cloud();
    let want = env("PLUMB_BENCH_ICP_QUERIES", 200_000);
    let step = (scan.len() / want).max(1);
    // The scan 2 cm and 0.3° off the design, as ICP sees it a few iterations in; the hints are
    // the matches one iteration earlier (1 mm and 0.01° further off), as ICP passes them.
    // The rotation is about the scan's centroid, as ICP linearises it.
    let centre = scan.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / scan.len() as f64;
    let pose = |f: f64| {
        Translation3::from(centre + Vector3::new(0.02 * f, -0.015 * f, 0.01 * f))
            * UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, (0.3 * f).to_radians()))
            * Translation3::from(-centre)
    };
    let src: Vec<Point3<f64>> = scan.iter().step_by(step).map(|p| pose(1.0) * p).collect();
    let prev: Vec<Point3<f64>> = scan.iter().step_by(step).map(|p| pose(1.05) * p).collect();
    eprintln!(
        "[knn] ICP target: {} samples (1.5 cm), {} queries, radius {ICP_RADIUS} m",
        tpts.len(),
        src.len()
    );
    verify_nearest("building scan vs design target", tpts, &src, ICP_RADIUS);
    let grid = tie_grid(200_000);
    let on_grid: Vec<Point3<f64>> = grid
        .iter()
        .step_by(7)
        .map(|p| p + Vector3::new(0.005, 0.005, 0.0))
        .collect();
    verify_nearest("exact grid, queries on bisectors", &grid, &on_grid, 0.02);

    let own = Knn::new(tpts);
    let flat: Vec<[f64; 3]> = tpts.iter().map(arr).collect();
    let kd = kiddo_tree(&flat);
    let hints: Vec<usize> = prev
        .par_iter()
        .map(|p| {
            own.nearest_within(p, ICP_RADIUS)
                .map_or(usize::MAX, |m| m.0)
        })
        .collect();
    let srcf: Vec<[f64; 3]> = src.iter().map(arr).collect();
    let matched = src
        .par_iter()
        .filter(|p| own.nearest_within(p, ICP_RADIUS).is_some())
        .count();
    eprintln!(
        "[knn] ICP: {matched} of {} queries have a sample within {ICP_RADIUS} m",
        src.len()
    );

    let mut g = c.benchmark_group(format!("icp_nearest_{}q_{}t", src.len(), tpts.len()));
    g.sample_size(10).measurement_time(Duration::from_secs(4));
    g.bench_function("own_nearest_within", |b| {
        b.iter(|| {
            src.par_chunks(ICP_CHUNK)
                .map(|ch| {
                    ch.iter()
                        .filter_map(|x| own.nearest_within(x, ICP_RADIUS))
                        .count()
                })
                .sum::<usize>()
        })
    });
    g.bench_function("own_nearest_within_hint", |b| {
        b.iter(|| {
            src.par_chunks(ICP_CHUNK)
                .zip(hints.par_chunks(ICP_CHUNK))
                .map(|(ch, hs)| {
                    ch.iter()
                        .zip(hs)
                        .filter_map(|(x, &h)| own.nearest_within_hint(x, ICP_RADIUS, h))
                        .count()
                })
                .sum::<usize>()
        })
    });
    g.bench_function("kiddo_nearest_one", |b| {
        b.iter(|| {
            srcf.par_chunks(ICP_CHUNK)
                .map(|ch| {
                    ch.iter()
                        .filter_map(|q| kiddo_nearest_one(&kd, q, ICP_RADIUS))
                        .count()
                })
                .sum::<usize>()
        })
    });
    g.bench_function("kiddo_nearest_n1_within", |b| {
        b.iter(|| {
            srcf.par_chunks(ICP_CHUNK)
                .map(|ch| {
                    ch.iter()
                        .filter_map(|q| kiddo_nearest_within(&kd, q, ICP_RADIUS))
                        .count()
                })
                .sum::<usize>()
        })
    });
    g.bench_function("kiddo_nearest_tiebreak", |b| {
        b.iter(|| {
            srcf.par_chunks(ICP_CHUNK)
                .map(|ch| {
                    ch.iter()
                        .filter_map(|q| kiddo_nearest_exact(&kd, &flat, q, ICP_RADIUS))
                        .count()
                })
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, sor, icp);
criterion_main!(benches);
