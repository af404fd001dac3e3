//! `plumb simulate`: a terrestrial laser-scan simulator for any design plumb reads (IFC or
//! OBJ). Stations cast a regular angular grid of rays at the design's triangles; each first
//! return becomes a point, with range noise along the ray and a share of outliers. The truth
//! says, per design surface, how much of it the stations see, so a survey can be planned, and a
//! check judged, against what a scan of that design can show.
//!
//! Every random draw is a hash of the seed and the ray's index, so the scan does not depend on
//! the thread count.

pub mod edits;
pub mod raycast;
pub mod run;
pub mod stations;
pub mod truth;

pub use edits::{apply_edits, AsBuilt, Axis, Edit};
pub use raycast::Scene;
pub use run::{simulate_design, SimRequest, SimTruth, TruthOptions};
pub use stations::{auto_stations, floor_stations, read_stations, Station, StationOptions};
pub use truth::{surface_truth, SurfaceSeen};

use plumb::design::Design;
use plumb::geom::{Point3, Vector3};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

/// Source of a point on the ground plane.
pub const SRC_GROUND: u32 = u32::MAX - 2;
/// Source of an outlier.
pub const SRC_OUTLIER: u32 = u32::MAX;

/// How the stations scan.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SimOptions {
    /// Angular step of the ray grid in azimuth and elevation, degrees. 0.1° puts points 1.7 mm
    /// apart at 1 m and 17 mm at 10 m, a common TLS setting for building work.
    pub step_deg: f64,
    /// Lowest elevation a station sees, degrees (the tripod hides what is below).
    pub min_elevation_deg: f64,
    /// Farthest return, metres.
    pub max_range_m: f64,
    /// Standard deviation of the range noise along each ray, metres.
    pub range_noise_m: f64,
    /// Share of the returns replaced by outliers (a random range along the same ray: mixed
    /// pixels, dust, reflections).
    pub outlier_fraction: f64,
    /// Add a level ground plane at the stations' ground level, 30 m round the design.
    pub ground: bool,
    /// Seed of every random draw.
    pub seed: u64,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            step_deg: 0.2,
            min_elevation_deg: -60.0,
            max_range_m: 60.0,
            range_noise_m: 0.003,
            outlier_fraction: 0.005,
            ground: true,
            seed: 1,
        }
    }
}

/// A simulated scan, design frame.
#[derive(Debug, Clone, Default)]
pub struct SimScan {
    /// The points, noise and outliers included.
    pub positions: Vec<Point3<f64>>,
    /// Where each point came from: the element index, [`SRC_GROUND`] or [`SRC_OUTLIER`].
    pub source: Vec<u32>,
    /// The exact first return of each point (the noise-free hit; for an outlier, the hit it
    /// replaced), for the truth.
    pub exact: Vec<Point3<f64>>,
    /// Rays cast.
    pub rays: u64,
}

/// The triangles a scan can hit: every element's faces, and the ground when asked for.
pub fn scene_of(design: &Design, ground_z: f64, opts: &SimOptions) -> Scene {
    let mut tris = Vec::new();
    let mut owner = Vec::new();
    for (i, e) in design.elements.iter().enumerate() {
        let t = e.mesh.triangulated();
        for f in &t.faces {
            let v = [0, 1, 2].map(|k| f.vertices.get(k).and_then(|&j| t.positions.get(j as usize)));
            if let [Some(a), Some(b), Some(c)] = v {
                tris.push([*a, *b, *c]);
                owner.push(i as u32);
            }
        }
    }
    if opts.ground {
        let bb = stations::design_bbox(design).inflated(30.0);
        let z = ground_z;
        let [a, b, c, d] = [
            Point3::new(bb.min.x, bb.min.y, z),
            Point3::new(bb.max.x, bb.min.y, z),
            Point3::new(bb.max.x, bb.max.y, z),
            Point3::new(bb.min.x, bb.max.y, z),
        ];
        tris.extend([[a, b, c], [a, c, d]]);
        owner.extend([SRC_GROUND, SRC_GROUND]);
    }
    Scene::new(tris, owner)
}

/// The unit direction of ray (`i` azimuth, `j` elevation) on the station grid.
fn direction(i: usize, j: usize, opts: &SimOptions) -> Vector3<f64> {
    let az = (i as f64 * opts.step_deg).to_radians();
    let el = (opts.min_elevation_deg + j as f64 * opts.step_deg).to_radians();
    Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
}

/// A 64-bit mix of the seed and a ray's index (SplitMix64's finaliser).
fn mix(seed: u64, k: u64) -> u64 {
    let mut z = seed ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Scans `scene` from every station.
pub fn simulate(scene: &Scene, stations: &[Station], opts: &SimOptions) -> SimScan {
    let n_az = (360.0 / opts.step_deg).round().max(1.0) as usize;
    let n_el = ((90.0 - opts.min_elevation_deg) / opts.step_deg)
        .floor()
        .max(0.0) as usize
        + 1;
    let noise = Normal::new(0.0, opts.range_noise_m.max(0.0)).ok();
    let mut out = SimScan::default();
    for (si, st) in stations.iter().enumerate() {
        let o = st.position;
        let hits: Vec<(Point3<f64>, Point3<f64>, u32)> = (0..n_az * n_el)
            .into_par_iter()
            .filter_map(|k| {
                let d = direction(k / n_el, k % n_el, opts);
                let hit = scene.cast(&o, &d, opts.max_range_m)?;
                let exact = o + d * hit.dist;
                let mut rng =
                    SmallRng::seed_from_u64(mix(opts.seed, ((si as u64) << 40) | k as u64));
                if rng.random::<f64>() < opts.outlier_fraction {
                    let r = rng.random_range(0.3..opts.max_range_m.max(0.31));
                    return Some((o + d * r, exact, SRC_OUTLIER));
                }
                let e = noise.map_or(0.0, |n| n.sample(&mut rng));
                Some((o + d * (hit.dist + e), exact, hit.owner))
            })
            .collect();
        out.rays += (n_az * n_el) as u64;
        for (p, x, s) in hits {
            out.positions.push(p);
            out.exact.push(x);
            out.source.push(s);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use plumb::design::surfaces::visible_surfaces;

    /// The thesis building as designed.
    fn thesis() -> Design {
        Design::from_mesh(&crate::grid::design_mesh(&crate::thesis_design()))
    }

    fn opts() -> SimOptions {
        SimOptions {
            step_deg: 1.0,
            ..Default::default()
        }
    }

    #[test]
    fn the_scan_does_not_depend_on_the_thread_count() {
        let design = thesis();
        let st = auto_stations(&design, &[], &StationOptions::default());
        let scene = scene_of(&design, stations::ground_level(&design), &opts());
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| simulate(&scene, &st, &opts()))
        };
        let (a, b) = (run(1), run(2));
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.source, b.source);
        assert!(a.positions.len() > 10_000, "{}", a.positions.len());
        // Noise is along the ray and outliers are about the share asked for.
        let outliers = a.source.iter().filter(|&&s| s == SRC_OUTLIER).count();
        let share = outliers as f64 / a.positions.len() as f64;
        assert!((0.002..0.01).contains(&share), "{share}");
    }

    #[test]
    fn ring_stations_stand_outside_on_the_ground_and_see_the_facades() {
        let design = thesis();
        let so = StationOptions::default();
        let st = auto_stations(&design, &[], &so);
        assert_eq!(st.len(), 8);
        let bb = stations::design_bbox(&design);
        let ground = stations::ground_level(&design);
        for s in &st {
            let p = s.position;
            let outside = p.x < bb.min.x - 4.9
                || p.x > bb.max.x + 4.9
                || p.y < bb.min.y - 4.9
                || p.y > bb.max.y + 4.9;
            assert!(outside, "{p}");
            assert!((p.z - ground - so.height_m).abs() < 1e-9);
        }
        let scene = scene_of(&design, ground, &opts());
        let scan = simulate(&scene, &st, &opts());
        let surfaces = visible_surfaces(&design, &Default::default());
        let seen = surface_truth(&scan, &surfaces, design.elements.len(), 0.05);
        // The outer face of every exterior wall is seen from outside; the slab's top is not
        // (the stations stand 1.5 m above the ground, below the roof).
        let top = surfaces
            .iter()
            .position(|s| s.frame.normal.z > 0.99 && s.centroid.z > 2.5);
        if let Some(i) = top {
            assert_eq!(seen[i].points, 0, "{}", seen[i].id);
        }
        let best = seen.iter().map(|s| s.seen_share).fold(0.0, f64::max);
        assert!(best > 0.9, "{best}");
    }

    #[test]
    fn planned_stations_are_read_with_their_names_and_bad_lines_named() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("st.txt");
        std::fs::write(&p, "# survey plan\n1 2 1.5\nroom-a, 3, 4, 1.6 # inside\n\n").unwrap();
        let st = read_stations(&p).unwrap();
        assert_eq!(st.len(), 2);
        assert_eq!(st[0].name, "station-1");
        assert_eq!(st[1].name, "room-a");
        assert_eq!(st[1].position, Point3::new(3.0, 4.0, 1.6));
        std::fs::write(&p, "1 2 nan\n").unwrap();
        let e = read_stations(&p).unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("nan"), "{e}");
        std::fs::write(&p, "# nothing\n").unwrap();
        assert!(read_stations(&p).is_err());
    }
}
