//! Registration of synthetic as-built scans (a wall built elsewhere, a longer building, a taller
//! storey, a half-turn twin) from random poses; bad input, pyramid ICP, thread-count determinism.

use super::target::tests::rect;
use super::*;
use crate::design::Surface;
use crate::geom::UnitQuaternion;
use proptest::prelude::*;
use rand::{rngs::SmallRng, Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// A closed axis-aligned box's six faces, outward normals (design surfaces).
fn box_faces(id: &str, lo: [f64; 3], hi: [f64; 3], skip_bottom_top: bool) -> Vec<Surface> {
    let [x0, y0, z0] = lo;
    let [x1, y1, z1] = hi;
    let (dx, dy, dz) = (
        Vector3::new(x1 - x0, 0.0, 0.0),
        Vector3::new(0.0, y1 - y0, 0.0),
        Vector3::new(0.0, 0.0, z1 - z0),
    );
    let mut v = vec![
        rect(id, Point3::new(x0, y0, z0), dy, dz, -Vector3::x()),
        rect(id, Point3::new(x1, y0, z0), dy, dz, Vector3::x()),
        rect(id, Point3::new(x0, y0, z0), dx, dz, -Vector3::y()),
        rect(id, Point3::new(x0, y1, z0), dx, dz, Vector3::y()),
    ];
    if !skip_bottom_top {
        v.push(rect(id, Point3::new(x0, y0, z0), dx, dy, -Vector3::z()));
        v.push(rect(id, Point3::new(x0, y0, z1), dx, dy, Vector3::z()));
    }
    v
}

/// The design: a 5.5 x 7 x 3 m room (inner faces, 0.2 m walls with outer faces), its floor
/// and two columns placed off-centre so that no rotation maps the room onto itself.
fn design() -> Vec<Surface> {
    let mut s = vec![
        rect(
            "floor",
            Point3::new(0.0, 0.0, 0.0),
            Vector3::new(5.5, 0.0, 0.0),
            Vector3::new(0.0, 7.0, 0.0),
            Vector3::z(),
        ),
        rect(
            "w_w",
            Point3::new(0.0, 0.0, 0.0),
            Vector3::new(0.0, 7.0, 0.0),
            Vector3::new(0.0, 0.0, 3.0),
            Vector3::x(),
        ),
        rect(
            "w_e",
            Point3::new(5.5, 0.0, 0.0),
            Vector3::new(0.0, 7.0, 0.0),
            Vector3::new(0.0, 0.0, 3.0),
            -Vector3::x(),
        ),
        rect(
            "w_s",
            Point3::new(0.0, 0.0, 0.0),
            Vector3::new(5.5, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 3.0),
            Vector3::y(),
        ),
        rect(
            "w_n",
            Point3::new(0.0, 7.0, 0.0),
            Vector3::new(5.5, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 3.0),
            -Vector3::y(),
        ),
    ];
    s.extend(box_faces("outer", [-0.2, -0.2, 0.0], [5.7, 7.2, 3.0], true));
    s.extend(box_faces("c1", [1.2, 2.0, 0.0], [1.5, 2.3, 3.0], true));
    s.extend(box_faces("c2", [3.9, 5.0, 0.0], [4.2, 5.3, 3.0], true));
    s
}

/// How the as-built differs from the design.
struct Variant {
    /// The east wall's inner face is built this far east.
    east_off: f64,
    /// The north wall (inner and outer face) is built this far north: a longer building.
    north_longer: f64,
    /// A ground ring around the building at this height (not part of the design).
    ground_z: Option<f64>,
}

/// A scan of the as-built in design coordinates: the visible inner faces, floor, columns and
/// the west, south and north outer faces, 3 mm noise, 1 % outliers, a clutter box, and the east wall BUILT
/// 0.25 m off (the alignment must ignore it).
fn as_built_scan(n: usize, seed: u64) -> Vec<Point3<f64>> {
    as_built_variant(
        n,
        seed,
        &Variant {
            east_off: 0.25,
            north_longer: 0.0,
            ground_z: None,
        },
    )
}

fn as_built_variant(n: usize, seed: u64, var: &Variant) -> Vec<Point3<f64>> {
    let mut surfaces = design();
    surfaces
        .retain(|s| !(s.id == "outer" && s.frame.normal.y.abs() < 0.5 && s.frame.normal.x > -0.5));
    for s in surfaces.iter_mut() {
        if s.id == "w_e" {
            s.frame.origin.x += var.east_off;
        }
        if s.id == "w_n" || (s.id == "outer" && s.frame.normal.y > 0.5) {
            s.frame.origin.y += var.north_longer;
        }
    }
    if let Some(z) = var.ground_z {
        let mut g = rect(
            "ground",
            Point3::new(-3.0, -3.0, z),
            Vector3::new(11.5, 0.0, 0.0),
            Vector3::new(0.0, 13.2, 0.0),
            Vector3::z(),
        );
        let hole = [[-0.2, -0.2], [-0.2, 7.2], [5.7, 7.2], [5.7, -0.2]];
        g.rings.push(
            hole.iter()
                .map(|&[x, y]| g.frame.to_2d(&Point3::new(x, y, z)))
                .collect(),
        );
        g.area -= 5.9 * 7.4;
        surfaces.push(g);
    }
    surfaces.extend(box_faces(
        "clutter",
        [2.5, 0.5, 0.0],
        [3.3, 1.1, 0.7],
        false,
    ));
    points_on(&surfaces, n, seed)
}

/// `n` points on the surfaces (by area; 3 mm noise along the normal) and 1 % outliers.
fn points_on(surfaces: &[Surface], n: usize, seed: u64) -> Vec<Point3<f64>> {
    let total: f64 = surfaces.iter().map(|s| s.area).sum();
    let mut rng = SmallRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.003).unwrap();
    let mut pts = Vec::with_capacity(n);
    for s in surfaces {
        let m = (s.area / total * n as f64 * 0.99) as usize;
        let [[u0, u1], [v0, v1]] = s.extent;
        for _ in 0..m {
            let q = crate::geom::Point2::new(rng.random_range(u0..u1), rng.random_range(v0..v1));
            let p = s.frame.to_3d(&q) + s.frame.normal.into_inner() * noise.sample(&mut rng);
            pts.push(p);
        }
    }
    for _ in 0..n / 100 {
        pts.push(Point3::new(
            rng.random_range(-1.0..7.0),
            rng.random_range(-1.0..8.0),
            rng.random_range(0.0..3.5),
        ));
    }
    pts
}

/// `world = g · design`; returns the scan cloud (local frame) for the pose `g`.
fn scan_at(g: &Isometry3<f64>, n: usize, seed: u64) -> PointCloud {
    cloud_of(g, &as_built_scan(n, seed))
}

fn cloud_of(g: &Isometry3<f64>, pts: &[Point3<f64>]) -> PointCloud {
    let world: Vec<Point3<f64>> = pts.iter().map(|p| g * p).collect();
    let origin = world[0].coords;
    let frame = crate::cloud::LocalFrame { origin };
    PointCloud {
        frame,
        positions: world.iter().map(|p| frame.to_local(p)).collect(),
        normals: Vec::new(),
    }
}

/// (rotation error °, worst displacement over the building's corners, m).
fn errors(r: &Registration, g: &Isometry3<f64>) -> (f64, f64) {
    let truth = g.inverse();
    let rot = (r.transform.rotation * truth.rotation.inverse())
        .angle()
        .to_degrees();
    let mut worst: f64 = 0.0;
    for &x in &[-0.2, 5.7] {
        for &y in &[-0.2, 7.2] {
            for &z in &[0.0, 3.0] {
                let w = g * Point3::new(x, y, z);
                worst = worst.max((r.transform * w - truth * w).norm());
            }
        }
    }
    (rot, worst)
}

fn pose(yaw_deg: f64, tilt_x_deg: f64, tilt_y_deg: f64, t: Vector3<f64>) -> Isometry3<f64> {
    let q = UnitQuaternion::from_euler_angles(
        tilt_x_deg.to_radians(),
        tilt_y_deg.to_radians(),
        yaw_deg.to_radians(),
    );
    Isometry3::from_parts(Translation3::from(t), q)
}

fn check(g: Isometry3<f64>, seed: u64) -> (f64, f64, Registration) {
    let target = sample_surfaces(&design(), 0.03);
    let scan = scan_at(&g, 30_000, seed);
    let r = register(&scan, &target, &RegisterOptions::default()).unwrap();
    let (e_rot, e_t) = errors(&r, &g);
    eprintln!(
        "pose {g:?}: rot {e_rot:.4}° trans {:.2} mm rmse {:.2} mm fitness {:.3} it {} cand {}",
        e_t * 1e3,
        r.rmse_m * 1e3,
        r.fitness,
        r.iterations,
        r.candidates_tried
    );
    (e_rot, e_t, r)
}

#[test]
fn a_building_the_same_turned_half_round_keeps_both_poses() {
    // The second column at the first one's half-turn image: the room maps onto itself
    // turned 180° about its centre, so the points cannot choose and both poses go on.
    let mut surfaces = design();
    surfaces.retain(|s| s.id != "c2");
    surfaces.extend(box_faces("c2", [4.0, 4.7, 0.0], [4.3, 5.0, 3.0], true));
    let target = sample_surfaces(&surfaces, 0.03);
    let g = pose(63.0, 0.4, -0.3, Vector3::new(120.0, -45.0, 3.0));
    let scan = cloud_of(&g, &points_on(&surfaces, 30_000, 5));
    let regs = register_candidates(&scan, &target, &RegisterOptions::default()).unwrap();
    let turns: Vec<f64> = regs.iter().map(|r| errors(r, &g).0).collect();
    assert!(regs.len() >= 2, "{turns:?}");
    assert!(turns.iter().any(|&e| e <= 0.05), "{turns:?}");
    assert!(
        turns.iter().any(|&e| (e - 180.0).abs() <= 0.05),
        "{turns:?}"
    );
}

#[test]
fn recovers_georeferenced_pose_despite_wall_built_elsewhere() {
    let g = pose(137.0, 1.2, -0.8, Vector3::new(5.0e5, 5.0e6, 212.0));
    let (e_rot, e_t, r) = check(g, 11);
    assert!(e_rot <= 0.05, "rotation error {e_rot}°");
    assert!(e_t <= 0.005, "translation error {e_t} m");
    assert!(r.rmse_m < 0.006 && r.fitness > 0.7, "{r:?}");
}

#[test]
fn longer_building_and_ground_ring_do_not_drag_the_alignment() {
    let g = pose(251.0, -1.5, 1.9, Vector3::new(4.3e5, 5.2e6, -31.0));
    let target = sample_surfaces(&design(), 0.03);
    let var = Variant {
        east_off: 0.0,
        north_longer: 0.35,
        ground_z: Some(-0.12),
    };
    let scan = cloud_of(&g, &as_built_variant(40_000, 77, &var));
    let r = register(&scan, &target, &RegisterOptions::default()).unwrap();
    let (e_rot, e_t) = errors(&r, &g);
    eprintln!(
        "longer+ground: rot {e_rot:.4}° trans {:.2} mm rmse {:.2} mm fitness {:.3} it {} cand {}",
        e_t * 1e3,
        r.rmse_m * 1e3,
        r.fitness,
        r.iterations,
        r.candidates_tried
    );
    assert!(e_rot <= 0.05, "rotation error {e_rot}°");
    assert!(e_t <= 0.005, "translation error {e_t} m");
}

/// Points on `surfaces` (uniform by area, 3 mm noise along the normal).
fn sample_on(surfaces: &[Surface], n: usize, seed: u64) -> Vec<Point3<f64>> {
    let total: f64 = surfaces.iter().map(|s| s.area).sum();
    let mut rng = SmallRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.003).unwrap();
    let mut pts = Vec::with_capacity(n);
    for s in surfaces {
        let [[u0, u1], [v0, v1]] = s.extent;
        for _ in 0..(s.area / total * n as f64) as usize {
            let q = crate::geom::Point2::new(rng.random_range(u0..u1), rng.random_range(v0..v1));
            pts.push(s.frame.to_3d(&q) + s.frame.normal.into_inner() * noise.sample(&mut rng));
        }
    }
    pts
}

#[test]
fn a_taller_ground_storey_leaves_the_scan_on_the_ground_floor() {
    // Two storeys: the slab between them is seen from below (ceiling) and above (upper
    // floor). As built the ground storey is 15 cm taller, so the whole slab stands 15 cm
    // high and its faces outweigh the ground floor. Without normal signs the ceiling pairs
    // with the design's upper floor 5 cm away and the fit settles between storeys.
    let slab = |id: &str, z0: f64| {
        vec![
            rect(
                id,
                Point3::new(-0.2, -0.2, z0),
                Vector3::new(0.0, 7.4, 0.0),
                Vector3::new(5.9, 0.0, 0.0),
                -Vector3::z(),
            ),
            rect(
                id,
                Point3::new(-0.2, -0.2, z0 + 0.2),
                Vector3::new(5.9, 0.0, 0.0),
                Vector3::new(0.0, 7.4, 0.0),
                Vector3::z(),
            ),
        ]
    };
    let mut design_s = design();
    design_s.extend(slab("s2", 3.0));
    design_s.push(rect(
        "s1",
        Point3::new(-0.2, -0.2, -0.2),
        Vector3::new(0.0, 7.4, 0.0),
        Vector3::new(5.9, 0.0, 0.0),
        -Vector3::z(),
    ));
    let mut built: Vec<Surface> = design()
        .into_iter()
        .filter(|s| s.id != "outer" || s.frame.normal.z.abs() > 0.5 || s.frame.normal.x < -0.5)
        .collect();
    built.extend(slab("s2", 3.15));
    let g = pose(30.0, 0.0, 0.0, Vector3::new(412_345.6, 5_012_345.7, 87.0));
    let cloud = cloud_of(&g, &sample_on(&built, 60_000, 5));
    let target = sample_surfaces(&design_s, 0.02);
    // 60 k points leave 6 cm between points: the occupancy cell follows the spacing.
    let opts = RegisterOptions {
        facing_cell: 0.15,
        ..Default::default()
    };
    let r = register(&cloud, &target, &opts).unwrap();
    let (e_rot, e_t) = errors(&r, &g);
    assert!(e_rot < 0.05 && e_t < 0.005, "rot {e_rot}° trans {e_t} m");
}

#[test]
fn a_scan_in_design_coordinates_is_refined_not_searched() {
    // Surveyed on the design's control: off by centimetres and a fraction of a degree.
    let g = pose(0.8, 0.1, -0.1, Vector3::new(0.04, -0.03, 0.01));
    let cloud = scan_at(&g, 60_000, 41);
    let target = sample_surfaces(&design(), 0.03);
    let opts = RegisterOptions {
        search_pose: false,
        ..Default::default()
    };
    let r = register(&cloud, &target, &opts).unwrap();
    let (e_rot, e_t) = errors(&r, &g);
    assert!(e_rot < 0.05 && e_t < 0.005, "rot {e_rot}° trans {e_t} m");
    assert_eq!(r.candidates_tried, 1);
}

#[test]
fn coarse_to_fine_icp_lands_where_plain_icp_does() {
    // Two scans of the same as-built, one as the target (with PCA normals), one moved by
    // a small pose: the pyramid's levels must not cost precision.
    let tgt_pts = as_built_scan(40_000, 31);
    let normals = estimate_normals(&tgt_pts, 16).normals;
    let target = Target {
        normals: normals
            .iter()
            .map(|n| crate::geom::UnitVector3::new_normalize(*n))
            .collect(),
        surface: vec![0; tgt_pts.len()],
        points: tgt_pts,
    };
    let tree = Knn::new(&target.points);
    let g = pose(1.5, 0.3, -0.2, Vector3::new(0.05, -0.04, 0.02));
    let src: Vec<Point3<f64>> = as_built_scan(40_000, 32).iter().map(|p| g * p).collect();
    let params = IcpParams::default();
    let plain = icp(
        &src,
        &[],
        &[],
        &target,
        &tree,
        Isometry3::identity(),
        &params,
    );
    let pyramid = icp::icp_multires(
        &src,
        &[],
        &[],
        &target,
        &tree,
        Isometry3::identity(),
        &params,
        5_000,
    );
    let truth = g.inverse();
    for r in [&plain, &pyramid] {
        let rot = (r.transform.rotation * truth.rotation.inverse())
            .angle()
            .to_degrees();
        let tr = (r.transform.translation.vector - truth.translation.vector).norm();
        assert!(rot < 0.01 && tr < 0.001, "rot {rot}° trans {tr} m");
    }
    let d = plain.transform.inverse() * pyramid.transform;
    assert!(d.translation.vector.norm() < 2e-4 && d.rotation.angle() < 2e-5);
}

#[test]
fn bad_input_is_an_error() {
    let target = sample_surfaces(&design(), 0.1);
    let empty = PointCloud::default();
    assert!(register(&empty, &target, &RegisterOptions::default()).is_err());
    let few = PointCloud {
        positions: vec![Point3::origin(); 9],
        ..Default::default()
    };
    assert!(register(&few, &target, &RegisterOptions::default()).is_err());
    let nan = PointCloud {
        positions: vec![Point3::new(f64::NAN, 0.0, 0.0); 20],
        ..Default::default()
    };
    assert!(register(&nan, &target, &RegisterOptions::default()).is_err());
    let fine = scan_at(&Isometry3::identity(), 2000, 1);
    assert!(register(&fine, &Target::default(), &RegisterOptions::default()).is_err());
}

#[test]
fn result_is_identical_for_any_thread_count() {
    let g = pose(33.0, 0.5, 0.3, Vector3::new(12.0, -40.0, 3.0));
    let target = sample_surfaces(&design(), 0.05);
    let scan = scan_at(&g, 8000, 5);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| register(&scan, &target, &RegisterOptions::default()).unwrap())
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.transform, b.transform);
    assert_eq!(a.rmse_m.to_bits(), b.rmse_m.to_bits());
    assert_eq!(a.fitness.to_bits(), b.fitness.to_bits());
    let json = serde_json::to_value(a).unwrap();
    assert_eq!(json["transform"].as_array().map(|r| r.len()), Some(4));
    assert!(json["rmse_m"].as_f64().unwrap() > 0.0);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, ..ProptestConfig::default() })]
    #[test]
    fn recovers_random_poses(yaw in 0.0f64..360.0, tx in -2.0f64..2.0, ty in -2.0f64..2.0,
                             x in -1e3f64..1e3, y in -1e3f64..1e3, z in -50.0f64..50.0, seed in 0u64..1000) {
        let g = pose(yaw, tx, ty, Vector3::new(x, y, z));
        let (e_rot, e_t, _) = check(g, seed);
        prop_assert!(e_rot <= 0.05, "rotation error {}°", e_rot);
        prop_assert!(e_t <= 0.005, "translation error {} m", e_t);
    }
}
