//! Ray casters for `plumb simulate`, measured before one is chosen (or written): parry3d-f64's
//! `TriMesh` with its BVH, svenstaro's `bvh` (f64 through nalgebra) and `obvhs` (a CWBVH8 in
//! f32, with the leaves tested here in f64). Embree is not measured: its C library is not
//! installed here.
//!
//! Scenes: the real FZK-Haus and Duplex IFC files, every element's triangulated mesh merged into
//! one triangle soup that keeps the element of each triangle. Rays: 9 terrestrial scanner
//! stations (8 on a ring 6 m outside the bounding box, one at its centre, all 1.5 m above its
//! lowest z), each casting a spherical grid from -60° to +90° elevation at
//! `PLUMB_BENCH_RAY_STEP_DEG` (0.7° by default: about 10^6 rays per scene; 0.2° gives 1.2·10^7).
//! Every hit reports the element, the triangle, the distance and the normal (facing the ray).
//! The rays run on rayon's pool, one task per ray, the way the simulator will run them.
//!
//! The setup prints one table: build time, rays per second over the whole set (both cores),
//! memory (the structure's own size, and the process's resident growth and peak during the
//! build, from /proc/self/status), and two cross-checks: 2,000 random rays against a brute-force
//! Möller–Trumbore over all triangles (hit/miss, distance to 1e-6 m), and the whole ray set
//! against parry's answers. It also checks that each crate gives bit-identical hits when both
//! the build and the casts run on one thread instead of two. Then criterion times each crate's
//! full ray set.
//!
//! `cargo bench --bench raycast` (skips files missing from /work/shared/data).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use bvh::aabb::{Aabb as BAabb, Bounded};
use bvh::bounding_hierarchy::{BHShape, BoundingHierarchy};
use bvh::bvh::Bvh;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Point3, Vector3};
use obvhs::aabb::Aabb as OAabb;
use obvhs::cwbvh::builder::build_cwbvh;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::RayHit;
use obvhs::BvhBuildParams;
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::RayCast;
use parry3d_f64::shape::TriMesh;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

const IFC_DIR: &str = "/work/shared/data/ifc";
const STATION_RING_M: f64 = 6.0;
const STATION_HEIGHT_M: f64 = 1.5;
const CHECK_RAYS: usize = 2000;
const TOL_M: f64 = 1e-6;
/// f32 AABBs of obvhs are widened by this (plus a relative part) so that the f32 ray and boxes
/// never cull a triangle the f64 test would hit.
const F32_PAD_M: f64 = 1e-4;

#[derive(Clone, Copy)]
struct Ray64 {
    o: Point3<f64>,
    d: Vector3<f64>,
}

/// One hit: element, triangle (index into the merged soup), distance, unit normal facing the ray.
#[derive(Clone, Copy, Debug)]
struct Hit {
    elem: u32,
    tri: u32,
    t: f64,
    n: Vector3<f64>,
}

fn same_bits(a: &Option<Hit>, b: &Option<Hit>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            a.elem == b.elem
                && a.tri == b.tri
                && a.t.to_bits() == b.t.to_bits()
                && (0..3).all(|i| a.n[i].to_bits() == b.n[i].to_bits())
        }
        _ => false,
    }
}

struct Scene {
    name: String,
    verts: Vec<Point3<f64>>,
    idx: Vec<[u32; 3]>,
    /// The three corners of each triangle (the soup the leaf tests read).
    tris: Vec<[Point3<f64>; 3]>,
    /// Unit normal of each triangle (zero when degenerate).
    nrm: Vec<Vector3<f64>>,
    elem: Vec<u32>,
    lo: Point3<f64>,
    hi: Point3<f64>,
    elements: usize,
}

impl Scene {
    fn load(path: &Path) -> Scene {
        let t0 = Instant::now();
        let model = plumb::ifc::read_ifc(path).expect("read_ifc");
        let mut verts = Vec::new();
        let mut idx = Vec::new();
        let mut elem = Vec::new();
        for (e, el) in model.design.elements.iter().enumerate() {
            let m = el.mesh.triangulated();
            let base = verts.len() as u32;
            verts.extend(m.positions.iter().copied());
            for f in &m.faces {
                assert_eq!(f.vertices.len(), 3);
                idx.push([
                    base + f.vertices[0],
                    base + f.vertices[1],
                    base + f.vertices[2],
                ]);
                elem.push(e as u32);
            }
        }
        let tris: Vec<[Point3<f64>; 3]> = idx
            .iter()
            .map(|t| {
                [
                    verts[t[0] as usize],
                    verts[t[1] as usize],
                    verts[t[2] as usize],
                ]
            })
            .collect();
        let nrm = tris
            .iter()
            .map(|[a, b, c]| {
                let n = (b - a).cross(&(c - a));
                let l = n.norm();
                if l > 0.0 {
                    n / l
                } else {
                    Vector3::zeros()
                }
            })
            .collect();
        let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for t in &tris {
            for p in t {
                for i in 0..3 {
                    lo[i] = lo[i].min(p[i]);
                    hi[i] = hi[i].max(p[i]);
                }
            }
        }
        eprintln!(
            "{}: {} elements, {} triangles, {} vertices, bbox {:.2?}..{:.2?} (read {:.2} s)",
            path.display(),
            model.design.elements.len(),
            tris.len(),
            verts.len(),
            lo.coords.as_slice(),
            hi.coords.as_slice(),
            t0.elapsed().as_secs_f64()
        );
        Scene {
            name: path.file_stem().unwrap().to_string_lossy().into_owned(),
            verts,
            idx,
            tris,
            nrm,
            elem,
            lo,
            hi,
            elements: model.design.elements.len(),
        }
    }

    fn hit(&self, tri: u32, t: f64, d: &Vector3<f64>) -> Hit {
        let n = self.nrm[tri as usize];
        Hit {
            elem: self.elem[tri as usize],
            tri,
            t,
            n: if n.dot(d) > 0.0 { -n } else { n },
        }
    }

    /// The 9 stations' spherical grids, station by station, elevation-major.
    fn station_rays(&self, step_deg: f64) -> Vec<Ray64> {
        let c = nalgebra::center(&self.lo, &self.hi);
        let z = self.lo.z + STATION_HEIGHT_M;
        let r = 0.5 * ((self.hi.x - self.lo.x).hypot(self.hi.y - self.lo.y)) + STATION_RING_M;
        let mut stations = vec![Point3::new(c.x, c.y, z)];
        for k in 0..8 {
            let a = k as f64 * std::f64::consts::FRAC_PI_4;
            stations.push(Point3::new(c.x + r * a.cos(), c.y + r * a.sin(), z));
        }
        let n_az = (360.0 / step_deg).round() as usize;
        let n_el = (150.0 / step_deg).floor() as usize + 1;
        let mut rays = Vec::with_capacity(stations.len() * n_az * n_el);
        for o in &stations {
            for j in 0..n_el {
                let el = (-60.0 + j as f64 * step_deg).min(90.0).to_radians();
                for i in 0..n_az {
                    let az = (i as f64 * 360.0 / n_az as f64).to_radians();
                    let d = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
                    rays.push(Ray64 { o: *o, d });
                }
            }
        }
        rays
    }

    /// Half of the rays drawn from the station set, half from random points in the box widened
    /// by the ring distance (some inside elements) in uniformly random directions.
    fn check_rays(&self, station: &[Ray64]) -> Vec<Ray64> {
        let mut rng = SmallRng::seed_from_u64(20240611);
        let mut out = Vec::with_capacity(CHECK_RAYS);
        for _ in 0..CHECK_RAYS / 2 {
            out.push(station[rng.random_range(0..station.len())]);
        }
        while out.len() < CHECK_RAYS {
            let o = Point3::new(
                rng.random_range(self.lo.x - STATION_RING_M..self.hi.x + STATION_RING_M),
                rng.random_range(self.lo.y - STATION_RING_M..self.hi.y + STATION_RING_M),
                rng.random_range(self.lo.z..self.hi.z + STATION_RING_M),
            );
            let d = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let l = d.norm();
            if l > 1e-3 && l <= 1.0 {
                out.push(Ray64 { o, d: d / l });
            }
        }
        out
    }
}

/// Two-sided Möller–Trumbore in f64: the distance along the unit direction, `t >= 0`.
#[inline(always)]
fn moller_trumbore(r: &Ray64, tri: &[Point3<f64>; 3]) -> Option<f64> {
    let [a, b, c] = tri;
    let e1 = b - a;
    let e2 = c - a;
    let p = r.d.cross(&e2);
    let det = e1.dot(&p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = r.o - a;
    let u = s.dot(&p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(&e1);
    let v = r.d.dot(&q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(&q) * inv;
    (t >= 0.0).then_some(t)
}

fn brute_force(s: &Scene, r: &Ray64) -> Option<Hit> {
    let mut best: Option<(f64, u32)> = None;
    for (i, tri) in s.tris.iter().enumerate() {
        if let Some(t) = moller_trumbore(r, tri) {
            if best.is_none_or(|(bt, _)| t < bt) {
                best = Some((t, i as u32));
            }
        }
    }
    best.map(|(t, i)| s.hit(i, t, &r.d))
}

// ---- the casters ---------------------------------------------------------------------------

trait Caster: Sync {
    fn cast(&self, s: &Scene, r: &Ray64) -> Option<Hit>;
    /// Bytes of the built structure, as the crate reports it or as its buffers add up.
    fn bytes(&self) -> usize;
}

struct Parry(TriMesh);

impl Parry {
    fn build(s: &Scene) -> Parry {
        let v = s.verts.iter().map(|p| PVec::new(p.x, p.y, p.z)).collect();
        Parry(TriMesh::new(v, s.idx.clone()).expect("parry TriMesh"))
    }
}

impl Caster for Parry {
    fn cast(&self, s: &Scene, r: &Ray64) -> Option<Hit> {
        let ray = parry3d_f64::query::Ray::new(
            PVec::new(r.o.x, r.o.y, r.o.z),
            PVec::new(r.d.x, r.d.y, r.d.z),
        );
        let h = self
            .0
            .cast_local_ray_and_get_normal(&ray, f64::MAX, false)?;
        let tri = h.subshape;
        Some(Hit {
            elem: s.elem[tri as usize],
            tri,
            t: h.time_of_impact,
            n: Vector3::new(h.normal.x, h.normal.y, h.normal.z),
        })
    }
    fn bytes(&self) -> usize {
        self.0.total_memory_size()
    }
}

#[derive(Clone, Copy)]
struct BTri {
    aabb: BAabb<f64, 3>,
    tri: u32,
    node: usize,
}

impl Bounded<f64, 3> for BTri {
    fn aabb(&self) -> BAabb<f64, 3> {
        self.aabb
    }
}

impl BHShape<f64, 3> for BTri {
    fn set_bh_node_index(&mut self, i: usize) {
        self.node = i;
    }
    fn bh_node_index(&self) -> usize {
        self.node
    }
}

struct SvenBvh {
    bvh: Bvh<f64, 3>,
    shapes: Vec<BTri>,
}

impl SvenBvh {
    fn build(s: &Scene) -> SvenBvh {
        let mut shapes: Vec<BTri> = s
            .tris
            .iter()
            .enumerate()
            .map(|(i, [a, b, c])| BTri {
                aabb: BAabb::with_bounds(a.inf(b).inf(c), a.sup(b).sup(c)),
                tri: i as u32,
                node: 0,
            })
            .collect();
        let bvh = Bvh::build_par(&mut shapes);
        SvenBvh { bvh, shapes }
    }
}

impl Caster for SvenBvh {
    /// bvh's ray queries return candidate shapes, not hits: the nearest-first iterator (leaves
    /// in order of their boxes' entry distance) with the f64 Möller–Trumbore above, stopping at
    /// the first box entered beyond the best hit.
    fn cast(&self, s: &Scene, r: &Ray64) -> Option<Hit> {
        let ray = bvh::ray::Ray::new(r.o, r.d);
        let mut best: Option<(f64, u32)> = None;
        for sh in self.bvh.nearest_traverse_iterator(&ray, &self.shapes) {
            if let Some((bt, _)) = best {
                if let Some((entry, _)) = ray.intersection_slice_for_aabb(&sh.aabb) {
                    if entry > bt + 1e-9 * (1.0 + bt) {
                        break;
                    }
                }
            }
            if let Some(t) = moller_trumbore(r, &s.tris[sh.tri as usize]) {
                if best.is_none_or(|(bt, _)| t < bt) {
                    best = Some((t, sh.tri));
                }
            }
        }
        best.map(|(t, i)| s.hit(i, t, &r.d))
    }
    fn bytes(&self) -> usize {
        self.bvh.nodes.len() * std::mem::size_of::<bvh::bvh::BvhNode<f64, 3>>()
            + self.shapes.len() * std::mem::size_of::<BTri>()
    }
}

struct Obvhs(CwBvh);

fn pad32(x: f64, down: bool) -> f32 {
    let pad = F32_PAD_M + 1e-6 * x.abs();
    (if down { x - pad } else { x + pad }) as f32
}

impl Obvhs {
    fn build(s: &Scene) -> Obvhs {
        let aabbs: Vec<OAabb> = s
            .tris
            .iter()
            .map(|[a, b, c]| {
                let lo = a.inf(b).inf(c);
                let hi = a.sup(b).sup(c);
                OAabb {
                    min: glam::Vec3A::new(pad32(lo.x, true), pad32(lo.y, true), pad32(lo.z, true)),
                    max: glam::Vec3A::new(
                        pad32(hi.x, false),
                        pad32(hi.y, false),
                        pad32(hi.z, false),
                    ),
                }
            })
            .collect();
        let mut core = Duration::ZERO;
        Obvhs(build_cwbvh(
            &aabbs,
            BvhBuildParams::medium_build(),
            &mut core,
        ))
    }
}

impl Caster for Obvhs {
    /// obvhs is f32 throughout: the f32 ray walks the (padded) f32 boxes, and each leaf
    /// triangle is tested in f64; the f32 distance handed back for pruning is rounded up.
    fn cast(&self, s: &Scene, r: &Ray64) -> Option<Hit> {
        let ray = obvhs::ray::Ray::new(
            glam::Vec3A::new(r.o.x as f32, r.o.y as f32, r.o.z as f32),
            glam::Vec3A::new(r.d.x as f32, r.d.y as f32, r.d.z as f32),
            0.0,
            f32::INFINITY,
        );
        let mut best: Option<(f64, u32)> = None;
        let mut rh = RayHit::none();
        self.0.ray_traverse(ray, &mut rh, |_, id| {
            let tri = self.0.primitive_indices[id];
            match moller_trumbore(r, &s.tris[tri as usize]) {
                Some(t) if best.is_none_or(|(bt, _)| t < bt) => {
                    best = Some((t, tri));
                    (t + F32_PAD_M + 1e-6 * t) as f32
                }
                _ => f32::INFINITY,
            }
        });
        best.map(|(t, i)| s.hit(i, t, &r.d))
    }
    fn bytes(&self) -> usize {
        self.0.nodes.len() * std::mem::size_of::<obvhs::cwbvh::node::CwBvhNode>()
            + self.0.primitive_indices.len() * 4
    }
}

// ---- measuring -----------------------------------------------------------------------------

/// (VmRSS, VmHWM) in KiB.
fn rss() -> (u64, u64) {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |k: &str| {
        s.lines()
            .find(|l| l.starts_with(k))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// Resets VmHWM to the current RSS (Linux >= 4.0), so a build's own peak can be read.
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn cast_all(c: &dyn Caster, s: &Scene, rays: &[Ray64]) -> Vec<Option<Hit>> {
    rays.par_iter().map(|r| c.cast(s, r)).collect()
}

struct Row {
    scene: String,
    tris: usize,
    rays: usize,
    name: &'static str,
    build_s: f64,
    rays_per_s: f64,
    bytes: usize,
    rss_grow_kib: i64,
    rss_peak_kib: i64,
    bf_hitmiss: usize,
    bf_dist: usize,
    bf_elem: usize,
    vs_parry_hitmiss: usize,
    vs_parry_dist: usize,
    vs_parry_elem: usize,
    vs_parry_normal: usize,
    hits: usize,
    thread_independent: bool,
}

/// (hit/miss, distance beyond TOL_M, different element among the distance-agreeing hits,
/// normal different (dot < 0.9999) among those).
fn compare(a: &[Option<Hit>], b: &[Option<Hit>]) -> (usize, usize, usize, usize) {
    let (mut hm, mut di, mut el, mut no) = (0, 0, 0, 0);
    for (x, y) in a.iter().zip(b) {
        match (x, y) {
            (None, None) => {}
            (Some(x), Some(y)) => {
                if (x.t - y.t).abs() > TOL_M {
                    di += 1;
                } else {
                    if x.elem != y.elem {
                        el += 1;
                    }
                    if x.n.dot(&y.n) < 0.9999 {
                        no += 1;
                    }
                }
            }
            _ => hm += 1,
        }
    }
    (hm, di, el, no)
}

type Built = (Box<dyn Caster>, f64, usize, i64, i64);

fn build_measured(build: &dyn Fn() -> Box<dyn Caster>) -> Built {
    reset_peak();
    let (r0, _) = rss();
    let t0 = Instant::now();
    let c = build();
    let dt = t0.elapsed().as_secs_f64();
    let (r1, h1) = rss();
    let bytes = c.bytes();
    (c, dt, bytes, r1 as i64 - r0 as i64, h1 as i64 - r0 as i64)
}

type BuildFn = fn(&Scene) -> Box<dyn Caster>;

const CASTERS: [(&str, BuildFn); 3] = [
    ("parry3d-f64", |s| Box::new(Parry::build(s))),
    ("bvh", |s| Box::new(SvenBvh::build(s))),
    ("obvhs", |s| Box::new(Obvhs::build(s))),
];

struct Prepared {
    scene: Scene,
    rays: Vec<Ray64>,
    casters: Vec<(&'static str, Box<dyn Caster>)>,
}

fn prepare(path: &Path, step: f64, rows: &mut Vec<Row>) -> Prepared {
    let scene = Scene::load(path);
    let rays = scene.station_rays(step);
    let check = scene.check_rays(&rays);
    let t0 = Instant::now();
    let truth: Vec<Option<Hit>> = check.par_iter().map(|r| brute_force(&scene, r)).collect();
    eprintln!(
        "  brute force on {} rays: {:.2} s, {} hits",
        check.len(),
        t0.elapsed().as_secs_f64(),
        truth.iter().flatten().count()
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut casters = Vec::new();
    let mut parry_all: Option<Vec<Option<Hit>>> = None;
    for (name, build) in CASTERS {
        let (c, build_s, bytes, grow, peak) = build_measured(&|| build(&scene));
        let bf = compare(&cast_all(c.as_ref(), &scene, &check), &truth);
        // One warm run, then the timed one.
        let _ = cast_all(c.as_ref(), &scene, &rays);
        let t0 = Instant::now();
        let all = cast_all(c.as_ref(), &scene, &rays);
        let dt = t0.elapsed().as_secs_f64();
        // Build and cast again on a single thread: the hits must be bit-identical.
        let single = one.install(|| {
            let c1 = build(&scene);
            cast_all(c1.as_ref(), &scene, &rays)
        });
        let thread_independent = all.iter().zip(&single).all(|(a, b)| same_bits(a, b));
        let vs = parry_all
            .as_ref()
            .map_or((0, 0, 0, 0), |p| compare(&all, p));
        eprintln!(
            "  {name}: build {build_s:.3} s, {:.0} rays/s",
            rays.len() as f64 / dt
        );
        rows.push(Row {
            scene: scene.name.clone(),
            tris: scene.tris.len(),
            rays: rays.len(),
            name,
            build_s,
            rays_per_s: rays.len() as f64 / dt,
            bytes,
            rss_grow_kib: grow,
            rss_peak_kib: peak,
            bf_hitmiss: bf.0,
            bf_dist: bf.1,
            bf_elem: bf.2,
            vs_parry_hitmiss: vs.0,
            vs_parry_dist: vs.1,
            vs_parry_elem: vs.2,
            vs_parry_normal: vs.3,
            hits: all.iter().flatten().count(),
            thread_independent,
        });
        if parry_all.is_none() {
            parry_all = Some(all);
        }
        casters.push((name, c));
    }
    eprintln!("  ({} elements)", scene.elements);
    Prepared {
        scene,
        rays,
        casters,
    }
}

fn print_table(rows: &[Row], step: f64) {
    let mib = |b: f64| b / (1024.0 * 1024.0);
    eprintln!();
    eprintln!(
        "raycast: {step}° grid, 9 stations, {} rayon threads; cross-check {CHECK_RAYS} random rays vs brute force (tol {TOL_M} m)",
        rayon::current_num_threads()
    );
    eprintln!(
        "{:<22} {:>7} {:>8} {:<12} {:>8} {:>10} {:>8} {:>8} {:>8} {:>11} {:>8} {:>16} {:>7}",
        "scene",
        "tris",
        "rays",
        "crate",
        "build s",
        "Mrays/s",
        "struct",
        "ΔRSS",
        "peak",
        "bf miss/d/e",
        "hits",
        "vs parry m/d/e/n",
        "1t==2t"
    );
    eprintln!(
        "{:<22} {:>7} {:>8} {:<12} {:>8} {:>10} {:>8} {:>8} {:>8} {:>11} {:>8} {:>16} {:>7}",
        "", "", "", "", "", "", "MiB", "MiB", "MiB", "", "", "", ""
    );
    for r in rows {
        eprintln!(
            "{:<22} {:>7} {:>8} {:<12} {:>8.3} {:>10.3} {:>8.2} {:>8.1} {:>8.1} {:>11} {:>8} {:>16} {:>7}",
            r.scene,
            r.tris,
            r.rays,
            r.name,
            r.build_s,
            r.rays_per_s / 1e6,
            mib(r.bytes as f64),
            r.rss_grow_kib as f64 / 1024.0,
            r.rss_peak_kib as f64 / 1024.0,
            format!("{}/{}/{}", r.bf_hitmiss, r.bf_dist, r.bf_elem),
            r.hits,
            format!(
                "{}/{}/{}/{}",
                r.vs_parry_hitmiss, r.vs_parry_dist, r.vs_parry_elem, r.vs_parry_normal
            ),
            if r.thread_independent { "yes" } else { "NO" }
        );
    }
    eprintln!(
        "bf miss/d/e: disagreements with brute force on hit/miss, on distance (> {TOL_M} m), on element (distance agreeing).\n\
         vs parry m/d/e/n: the same over the whole ray set against parry, plus normals (dot < 0.9999).\n\
         struct: the built structure (parry: TriMesh::total_memory_size, vertices+indices+BVH; bvh/obvhs:\n\
         nodes+leaf records, the f64 triangle soup of {} B/triangle they read comes on top).\n\
         ΔRSS / peak: VmRSS growth kept after the build / VmHWM above the pre-build RSS during it.",
        std::mem::size_of::<[Point3<f64>; 3]>() + std::mem::size_of::<Vector3<f64>>()
    );
    eprintln!();
}

fn bench(c: &mut Criterion) {
    let step: f64 = std::env::var("PLUMB_BENCH_RAY_STEP_DEG")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.7);
    let mut rows = Vec::new();
    let mut prepared = Vec::new();
    for name in ["AC20-FZK-Haus.ifc", "Duplex_A_20110907.ifc"] {
        let p = PathBuf::from(IFC_DIR).join(name);
        if !p.exists() {
            println!("skipped: {} missing", p.display());
            continue;
        }
        prepared.push(prepare(&p, step, &mut rows));
    }
    print_table(&rows, step);
    for p in &prepared {
        let mut g = c.benchmark_group(format!("raycast {}", p.scene.name));
        g.sample_size(10)
            .warm_up_time(Duration::from_secs(2))
            .measurement_time(Duration::from_secs(8));
        for (name, caster) in &p.casters {
            g.bench_function(format!("{name} {} rays", p.rays.len()), |b| {
                b.iter(|| cast_all(caster.as_ref(), &p.scene, &p.rays).len())
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
