//! Simulated terrestrial scans of an as-built building: visible-surface sampling with station
//! occlusion, furniture clutter, ground, noise, outliers and a pose.

use super::building::Building;
use super::grid::{axis_normal, plane_axes};
use super::pose::Pose;
use super::truth::{visible_skin, SkinSurface};
use plumb::geom::{iso_to_rows, Aabb, Point3, Vector3};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Source of a point that is an outlier.
pub const SRC_OUTLIER: u32 = u32::MAX;
/// Source of a point on clutter (furniture).
pub const SRC_CLUTTER: u32 = u32::MAX - 1;
/// Source of a point on the ground ring.
pub const SRC_GROUND: u32 = u32::MAX - 2;

/// How to scan.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanOptions {
    /// Number of visible surface samples (skin, clutter, ground) before extra occlusion and
    /// outliers.
    pub target_points: usize,
    /// Standard deviation of isotropic Gaussian noise per axis, m.
    pub noise_sigma: f64,
    /// Fraction of the final points that are outliers (uniform in the bbox inflated by 1 m).
    pub outlier_fraction: f64,
    /// Scanner stations in the design frame; None: [`default_stations`].
    pub stations: Option<Vec<Point3<f64>>>,
    /// Furniture in the rooms ([`clutter_boxes`]): occludes and is scanned.
    pub clutter: bool,
    /// Fraction of the visible samples removed by larger blockers (contiguous patches).
    pub extra_occlusion: f64,
    /// A ground ring at the slab's bottom level from the outline to `ground_reach_m` out.
    pub ground: bool,
    /// How far out from the outline the ground ring reaches, m (4 m: the apron a check
    /// sees; a site scan reaches the street, 20-30 m).
    pub ground_reach_m: f64,
    /// Random seed; equal seeds give equal scans.
    pub seed: u64,
}

impl Default for ScanOptions {
    fn default() -> Self {
        ScanOptions {
            target_points: 300_000,
            noise_sigma: 0.003,
            outlier_fraction: 0.01,
            stations: None,
            clutter: false,
            extra_occlusion: 0.0,
            ground: false,
            ground_reach_m: 4.0,
            seed: 1,
        }
    }
}

/// Point counts of a scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ScanCounts {
    /// Samples drawn on candidate surfaces.
    pub drawn: usize,
    /// Samples seen from a station.
    pub visible: usize,
    /// Visible samples removed by extra occlusion.
    pub occluded_extra: usize,
    /// Kept samples on the building's skin.
    pub skin: usize,
    /// Kept samples on clutter.
    pub clutter: usize,
    /// Kept samples on the ground.
    pub ground: usize,
    /// Outliers added.
    pub outliers: usize,
    /// Points returned.
    pub total: usize,
}

/// A simulated scan.
#[derive(Debug, Clone)]
pub struct SampledScan {
    /// Points in the scan frame.
    pub positions: Vec<Point3<f64>>,
    /// Per point: index of the built surface (`Truth::built`), or [`SRC_CLUTTER`],
    /// [`SRC_GROUND`], [`SRC_OUTLIER`].
    pub source: Vec<u32>,
    /// Per built surface id: kept samples / drawn samples (0 when none were drawn).
    pub visible_fraction: BTreeMap<String, f64>,
    /// Counts.
    pub counts: ScanCounts,
    /// Scan → design, row-major 4x4.
    pub scan_to_design: [[f64; 4]; 4],
    /// Stations used, design frame.
    pub stations: Vec<Point3<f64>>,
}

/// Default stations: one per room at 1.5 m above its floor near its centre, six outside about 6 m from the
/// building at 1.6 m.
pub fn default_stations(b: &Building) -> Vec<Point3<f64>> {
    let mut out: Vec<Point3<f64>> = b
        .rooms
        .iter()
        .map(|r| {
            let a = r.bounds.aabb();
            let c = a.center();
            Point3::new(c.x - 0.4, c.y + 0.3, a.min.z + 1.5)
        })
        .collect();
    let env = b.outline.aabb();
    let c = env.center();
    let s = env.size();
    for k in 0..6 {
        let t = (15.0 + 60.0 * f64::from(k)).to_radians();
        out.push(Point3::new(
            c.x + (s.x / 2.0 + 6.0) * t.cos(),
            c.y + (s.y / 2.0 + 6.0) * t.sin(),
            1.6,
        ));
    }
    out
}

/// Furniture: a table and a cabinet in room 1, a wardrobe against the east wall of room 2.
pub fn clutter_boxes(b: &Building) -> Vec<(String, Aabb)> {
    let bx = |x0: f64, x1: f64, y0: f64, y1: f64, h: f64| Aabb {
        min: Point3::new(x0, y0, 0.0),
        max: Point3::new(x1, y1, h),
    };
    let mut out = Vec::new();
    if let Some(r) = b.rooms.first() {
        let a = r.bounds.aabb();
        let c = a.center();
        out.push((
            "table".into(),
            bx(c.x + 0.3, c.x + 1.5, c.y - 0.7, c.y - 0.1, 0.75),
        ));
        out.push((
            "cabinet".into(),
            bx(
                a.max.x - 0.52,
                a.max.x - 0.02,
                a.min.y + 0.10,
                a.min.y + 0.60,
                1.0,
            ),
        ));
    }
    if let Some(r) = b.rooms.get(1) {
        let a = r.bounds.aabb();
        let c = a.center();
        out.push((
            "wardrobe".into(),
            bx(a.max.x - 0.62, a.max.x - 0.02, c.y - 1.0, c.y + 1.0, 1.8),
        ));
    }
    out
}

/// A rectangle to sample: plane `axis = plane`, outward `sign`, ranges along the in-plane axes.
#[derive(Debug, Clone, Copy)]
struct SRect {
    axis: usize,
    sign: i8,
    plane: f64,
    r: [[f64; 2]; 2],
    source: u32,
}

/// A box that stops rays, with openings that let them pass.
struct Blocker {
    bbox: Aabb,
    holes: Vec<Aabb>,
}

fn box_rects(b: &Aabb, source: u32, out: &mut Vec<SRect>) {
    for axis in 0..3 {
        let (a, c) = plane_axes(axis);
        for sign in [-1i8, 1] {
            if axis == 2 && sign < 0 {
                continue; // furniture stands on the floor
            }
            let plane = if sign > 0 { b.max[axis] } else { b.min[axis] };
            out.push(SRect {
                axis,
                sign,
                plane,
                r: [[b.min[a], b.max[a]], [b.min[c], b.max[c]]],
                source,
            });
        }
    }
}

/// Parameter interval `[t0, t1]` of the segment `p + t·d`, t ∈ [0, 1], inside the box.
fn seg_box(p: &Point3<f64>, d: &Vector3<f64>, b: &Aabb) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for i in 0..3 {
        if d[i].abs() < 1e-15 {
            if p[i] < b.min[i] || p[i] > b.max[i] {
                return None;
            }
            continue;
        }
        let (a, c) = ((b.min[i] - p[i]) / d[i], (b.max[i] - p[i]) / d[i]);
        let (lo, hi) = if a < c { (a, c) } else { (c, a) };
        t0 = t0.max(lo);
        t1 = t1.min(hi);
        if t0 > t1 {
            return None;
        }
    }
    Some((t0, t1))
}

fn blocked(p: &Point3<f64>, s: &Point3<f64>, blockers: &[Blocker]) -> bool {
    let d = s - p;
    let eps = 1e-6 / d.norm().max(1e-9);
    for b in blockers {
        let Some((t0, t1)) = seg_box(p, &d, &b.bbox) else {
            continue;
        };
        if t1 - t0 <= eps {
            continue;
        }
        let mut holes: Vec<(f64, f64)> = b.holes.iter().filter_map(|h| seg_box(p, &d, h)).collect();
        holes.sort_by(|x, y| x.0.total_cmp(&y.0));
        // Walk the covered part of [t0, t1]; any uncovered gap is solid material.
        let mut t = t0;
        for (h0, h1) in holes {
            if h0 - t > eps {
                return true;
            }
            t = t.max(h1);
        }
        if t1 - t > eps {
            return true;
        }
    }
    false
}

struct Sample {
    p: Point3<f64>,
    n: Vector3<f64>,
    source: u32,
}

fn draw(rects: &[SRect], cdf: &[f64], rng: &mut SmallRng) -> Sample {
    let total = cdf.last().copied().unwrap_or(0.0);
    let x = rng.random::<f64>() * total;
    let i = cdf
        .partition_point(|&c| c <= x)
        .min(rects.len().saturating_sub(1));
    let r = rects[i];
    let (a, b) = plane_axes(r.axis);
    let mut p = Point3::origin();
    p[r.axis] = r.plane;
    p[a] = r.r[0][0] + rng.random::<f64>() * (r.r[0][1] - r.r[0][0]);
    p[b] = r.r[1][0] + rng.random::<f64>() * (r.r[1][1] - r.r[1][0]);
    Sample {
        p,
        n: axis_normal(r.axis, r.sign),
        source: r.source,
    }
}

fn visible(s: &Sample, stations: &[Point3<f64>], blockers: &[Blocker]) -> bool {
    let q = s.p + s.n * 1e-4;
    stations
        .iter()
        .any(|st| (st - s.p).dot(&s.n) > 0.0 && !blocked(&q, st, blockers))
}

/// Scans the as-built building from its stations and returns the points in the scan frame.
pub fn sample_scan(built: &Building, pose: &Pose, opts: &ScanOptions) -> SampledScan {
    let (_, skin) = visible_skin(built);
    let clutter = if opts.clutter {
        clutter_boxes(built)
    } else {
        Vec::new()
    };
    let stations = opts
        .stations
        .clone()
        .unwrap_or_else(|| default_stations(built));
    let ground = opts.ground.then_some(opts.ground_reach_m);
    let rects = scanned_rects(built, &skin, &clutter, ground);
    let cdf = area_cdf(&rects);
    let blockers = blockers(built, &clutter);

    let mut rng = SmallRng::seed_from_u64(opts.seed);
    let mut counts = ScanCounts::default();
    let sight = Sight {
        rects: &rects,
        cdf: &cdf,
        stations: &stations,
        blockers: &blockers,
    };
    let (kept, drawn_per) = draw_visible(
        &sight,
        skin.len(),
        opts.target_points,
        &mut rng,
        &mut counts,
    );
    counts.visible = kept.len();

    let alive = extra_occlusion(&kept, opts.extra_occlusion, &mut rng);
    let (mut positions, mut source, kept_per) = surviving(&kept, &alive, skin.len(), &mut counts);
    counts.occluded_extra = counts.visible - positions.len();

    add_noise(&mut positions, opts.noise_sigma, &mut rng);
    let f = opts.outlier_fraction.clamp(0.0, 0.9);
    counts.outliers = ((positions.len() as f64) * f / (1.0 - f)).round() as usize;
    add_outliers(
        built,
        counts.outliers,
        &mut positions,
        &mut source,
        &mut rng,
    );
    counts.total = positions.len();

    let iso = pose.design_to_scan();
    for p in &mut positions {
        *p = iso * *p;
    }
    let visible_fraction = skin
        .iter()
        .zip(drawn_per.iter().zip(&kept_per))
        .map(|(s, (&d, &k))| (s.id.clone(), if d == 0 { 0.0 } else { k as f64 / d as f64 }))
        .collect();
    SampledScan {
        positions,
        source,
        visible_fraction,
        counts,
        scan_to_design: iso_to_rows(&pose.scan_to_design()),
        stations,
    }
}

/// Every rectangle a sample may fall on: the skin, the clutter boxes' faces and, with
/// `ground`, an apron of ground that far around the building.
fn scanned_rects(
    built: &Building,
    skin: &[SkinSurface],
    clutter: &[(String, Aabb)],
    ground: Option<f64>,
) -> Vec<SRect> {
    let mut rects = Vec::new();
    for (i, s) in skin.iter().enumerate() {
        rects.extend(s.rects.iter().map(|&r| SRect {
            axis: s.axis,
            sign: s.sign,
            plane: s.plane,
            r,
            source: i as u32,
        }));
    }
    for (_, b) in clutter {
        box_rects(b, SRC_CLUTTER, &mut rects);
    }
    let env = built.outline.aabb();
    if let Some(g) = ground {
        let (x0, x1, y0, y1, z) = (env.min.x, env.max.x, env.min.y, env.max.y, env.min.z);
        for r in [
            [[x0 - g, x1 + g], [y0 - g, y0]],
            [[x0 - g, x1 + g], [y1, y1 + g]],
            [[x0 - g, x0], [y0, y1]],
            [[x1, x1 + g], [y0, y1]],
        ] {
            rects.push(SRect {
                axis: 2,
                sign: 1,
                plane: z,
                r,
                source: SRC_GROUND,
            });
        }
    }
    rects
}

/// The running sum of the rectangles' areas, so a draw picks a rectangle by area.
fn area_cdf(rects: &[SRect]) -> Vec<f64> {
    let mut cdf = Vec::with_capacity(rects.len());
    let mut acc = 0.0;
    for r in rects {
        acc += (r.r[0][1] - r.r[0][0]) * (r.r[1][1] - r.r[1][0]);
        cdf.push(acc);
    }
    cdf
}

/// What stops a line of sight: every element (minus its openings) and the clutter boxes.
fn blockers(built: &Building, clutter: &[(String, Aabb)]) -> Vec<Blocker> {
    let mut blockers: Vec<Blocker> = built
        .elements
        .iter()
        .enumerate()
        .map(|(i, e)| Blocker {
            bbox: e.bounds.aabb(),
            holes: built
                .openings
                .iter()
                .filter(|o| o.host == i)
                .map(|o| o.bounds.aabb())
                .collect(),
        })
        .collect();
    blockers.extend(clutter.iter().map(|(_, b)| Blocker {
        bbox: *b,
        holes: Vec::new(),
    }));
    blockers
}

/// The scene a sample is drawn from and seen in.
struct Sight<'a> {
    rects: &'a [SRect],
    cdf: &'a [f64],
    stations: &'a [Point3<f64>],
    blockers: &'a [Blocker],
}

/// Draws samples in blocks until `target` are visible from a station (or the draw budget is
/// spent); also returns how many were drawn on each of the `skins` skin surfaces.
fn draw_visible(
    sight: &Sight,
    skins: usize,
    target: usize,
    rng: &mut SmallRng,
    counts: &mut ScanCounts,
) -> (Vec<Sample>, Vec<usize>) {
    let mut drawn_per = vec![0usize; skins];
    let mut kept: Vec<Sample> = Vec::with_capacity(target);
    const BLOCK: usize = 32_768;
    let max_draw = target.saturating_mul(50).max(BLOCK);
    while !sight.rects.is_empty() && kept.len() < target && counts.drawn < max_draw {
        let block: Vec<Sample> = (0..BLOCK)
            .map(|_| draw(sight.rects, sight.cdf, rng))
            .collect();
        let vis: Vec<bool> = block
            .par_iter()
            .map(|s| visible(s, sight.stations, sight.blockers))
            .collect();
        for (s, v) in block.into_iter().zip(vis) {
            if kept.len() >= target {
                break;
            }
            counts.drawn += 1;
            if let Some(d) = drawn_per.get_mut(s.source as usize) {
                *d += 1;
            }
            if v {
                kept.push(s);
            }
        }
    }
    (kept, drawn_per)
}

/// The positions and sources of the samples still `alive`, counted by source; also returns
/// how many were kept on each of the `skins` skin surfaces.
fn surviving(
    kept: &[Sample],
    alive: &[bool],
    skins: usize,
    counts: &mut ScanCounts,
) -> (Vec<Point3<f64>>, Vec<u32>, Vec<usize>) {
    let mut kept_per = vec![0usize; skins];
    let mut positions = Vec::with_capacity(kept.len() + kept.len() / 50);
    let mut source = Vec::with_capacity(positions.capacity());
    for (s, _) in kept.iter().zip(alive).filter(|(_, &a)| a) {
        match s.source {
            SRC_CLUTTER => counts.clutter += 1,
            SRC_GROUND => counts.ground += 1,
            i => {
                counts.skin += 1;
                if let Some(k) = kept_per.get_mut(i as usize) {
                    *k += 1;
                }
            }
        }
        positions.push(s.p);
        source.push(s.source);
    }
    (positions, source, kept_per)
}

/// Gaussian range noise of `sigma` on every coordinate (none when `sigma` is 0).
fn add_noise(positions: &mut [Point3<f64>], sigma: f64, rng: &mut SmallRng) {
    if sigma > 0.0 {
        if let Ok(nd) = Normal::new(0.0, sigma) {
            for p in positions {
                *p += Vector3::new(nd.sample(rng), nd.sample(rng), nd.sample(rng));
            }
        }
    }
}

/// `n` outliers uniform in the building's box grown by 1 m.
fn add_outliers(
    built: &Building,
    n: usize,
    positions: &mut Vec<Point3<f64>>,
    source: &mut Vec<u32>,
    rng: &mut SmallRng,
) {
    let ob = built
        .elements
        .iter()
        .fold(Aabb::empty(), |a, e| a.union(&e.bounds.aabb()))
        .inflated(1.0);
    for _ in 0..n {
        let p = Point3::from(
            ob.min.coords
                + ob.size()
                    .component_mul(&Vector3::new(rng.random(), rng.random(), rng.random())),
        );
        positions.push(p);
        source.push(SRC_OUTLIER);
    }
}

/// Which samples survive larger blockers: cube-shaped patches (0.5..1.0 m half-size) around
/// random visible samples are removed until `fraction` of the samples are gone.
fn extra_occlusion(samples: &[Sample], fraction: f64, rng: &mut SmallRng) -> Vec<bool> {
    let mut alive = vec![true; samples.len()];
    let goal = (fraction.clamp(0.0, 0.95) * samples.len() as f64) as usize;
    let mut removed = 0usize;
    let mut tries = 0;
    while removed < goal && tries < 10_000 {
        tries += 1;
        let c = samples[rng.random_range(0..samples.len())].p;
        let h = rng.random_range(0.5..1.0);
        for (s, a) in samples.iter().zip(alive.iter_mut()) {
            if *a && (0..3).all(|i| (s.p[i] - c[i]).abs() <= h) {
                *a = false;
                removed += 1;
            }
        }
    }
    alive
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Aabb {
        Aabb {
            min: Point3::new(0.0, 0.0, 0.0),
            max: Point3::new(1.0, 1.0, 1.0),
        }
    }

    #[test]
    fn segments_are_blocked_by_solids_not_by_holes() {
        let solid = [Blocker {
            bbox: unit_box(),
            holes: Vec::new(),
        }];
        let (a, b) = (Point3::new(-1.0, 0.5, 0.5), Point3::new(2.0, 0.5, 0.5));
        assert!(blocked(&a, &b, &solid));
        assert!(!blocked(&a, &Point3::new(-0.5, 3.0, 0.5), &solid));
        // A hole through the whole box lets the ray pass; a blind hole does not.
        let through = [Blocker {
            bbox: unit_box(),
            holes: vec![Aabb {
                min: Point3::new(0.0, 0.4, 0.4),
                max: Point3::new(1.0, 0.6, 0.6),
            }],
        }];
        assert!(!blocked(&a, &b, &through));
        let blind = [Blocker {
            bbox: unit_box(),
            holes: vec![Aabb {
                min: Point3::new(0.0, 0.4, 0.4),
                max: Point3::new(0.5, 0.6, 0.6),
            }],
        }];
        assert!(blocked(&a, &b, &blind));
    }

    #[test]
    fn default_stations_are_inside_rooms_and_outside_the_building() {
        let b = super::super::thesis_design();
        let st = default_stations(&b);
        assert_eq!(st.len(), 8);
        for (r, s) in b.rooms.iter().zip(&st) {
            assert!(r.bounds.aabb().contains(s));
        }
        let out = b.outline.aabb();
        assert!(st[2..]
            .iter()
            .all(|s| !out.contains(s) && (s.z - 1.6).abs() < 1e-12));
        for (_, c) in clutter_boxes(&b) {
            assert!(st.iter().all(|s| !c.contains(s)));
        }
    }
}
