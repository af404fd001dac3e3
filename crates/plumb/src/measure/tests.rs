//! Tests of the measurement: end models, observed edges, bounding planes and coverage on
//! generated scenes.

use super::ends::CREASE_GAP_SPACINGS;
use super::*;
use crate::geom::Vector3;

fn ring(pts: &[[f64; 2]]) -> Vec<Point2<f64>> {
    pts.iter().map(|&[x, y]| Point2::new(x, y)).collect()
}

#[test]
fn band_extremes_of_an_l_shape() {
    let l = vec![ring(&[
        [0., 0.],
        [2., 0.],
        [2., 1.],
        [1., 1.],
        [1., 2.],
        [0., 2.],
    ])];
    assert_eq!(ring_extreme_in_band(&l, 0, 0.0, 0.5, true), Some(2.0));
    assert_eq!(ring_extreme_in_band(&l, 0, 1.5, 2.0, true), Some(1.0));
    assert_eq!(ring_extreme_in_band(&l, 1, 1.5, 2.0, true), Some(1.0));
    assert_eq!(ring_extreme_in_band(&l, 0, 0.0, 2.0, false), Some(0.0));
    assert_eq!(ring_extreme_in_band(&l, 0, 3.0, 4.0, true), None);
}

#[test]
fn point_in_surface_respects_holes() {
    let rings = vec![
        ring(&[[0., 0.], [4., 0.], [4., 3.], [0., 3.]]),
        ring(&[[1., 1.], [1., 2.], [2., 2.], [2., 1.]]),
    ];
    assert!(point_in_surface(&rings, &Point2::new(0.5, 0.5)));
    assert!(!point_in_surface(&rings, &Point2::new(1.5, 1.5)));
    assert!(!point_in_surface(&rings, &Point2::new(5.0, 1.5)));
}

use crate::design::Surface;
use crate::geom::PlaneFrame;
use rand::{rngs::SmallRng, Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// A rectangular design surface spanning `u0..u1` x `v0..v1` of the frame at `origin`.
fn rect(id: &str, origin: Point3<f64>, normal: Vector3<f64>, u: [f64; 2], v: [f64; 2]) -> Surface {
    let frame = PlaneFrame::with_surface_axes(origin, UnitVector3::new_normalize(normal));
    let rings = vec![ring(&[
        [u[0], v[0]],
        [u[1], v[0]],
        [u[1], v[1]],
        [u[0], v[1]],
    ])];
    let c = frame.to_3d(&Point2::new(0.5 * (u[0] + u[1]), 0.5 * (v[0] + v[1])));
    Surface {
        id: id.into(),
        element: 0,
        frame,
        rings,
        centroid: c,
        area: (u[1] - u[0]) * (v[1] - v[0]),
        extent: [u, v],
        zone: None,
        zone_kind: None,
    }
}

/// Voxel-like samples of a built rectangle (2 cm grid, 3 mm noise), minus a shadow.
fn sample(
    s: &Surface,
    u: [f64; 2],
    v: [f64; 2],
    shadow: impl Fn(f64, f64) -> bool,
    rng: &mut SmallRng,
    out: &mut Vec<Point3<f64>>,
) -> Vec<u32> {
    let noise = Normal::new(0.0, 0.002).unwrap();
    let mut idx = Vec::new();
    let step = 0.02;
    let mut a = u[0] + rng.random::<f64>() * step;
    while a < u[1] {
        let mut b = v[0] + rng.random::<f64>() * step;
        while b < v[1] {
            if !shadow(a, b) {
                let p = s.frame.to_3d(&Point2::new(a, b));
                let d = Vector3::new(noise.sample(rng), noise.sample(rng), noise.sample(rng));
                idx.push(out.len() as u32);
                out.push(p + d);
            }
            b += step;
        }
        a += step;
    }
    idx
}

/// The measurement of the first surface (the wall of [`scene`]).
fn wall_of(s: &[Surface], cloud: &PointCloud, a: &[Vec<u32>]) -> Measurement {
    let m = measure_all(s, cloud, a, &MeasureOptions::default());
    m[0].clone().expect("the wall is measured")
}

/// A south wall face (normal -y) from x=0.3 to 4.3, z 0..2.6, bounded by the slab top and
/// two column strips; the as-built wall is 6 cm longer at its east end.
fn scene(shadow_west: bool, strips: bool) -> (Vec<Surface>, PointCloud, Vec<Vec<u32>>) {
    let wall = rect(
        "w1:0",
        Point3::new(0.0, 0.05, 0.0),
        -Vector3::y(),
        [0.3, 4.3],
        [0.0, 2.6],
    );
    let slab = rect(
        "s1:0",
        Point3::new(0.0, 0.0, 0.0),
        Vector3::z(),
        [0.0, 5.0],
        [0.05, 3.0],
    );
    let west = rect(
        "c1:1",
        Point3::new(0.3, 0.0, 0.0),
        Vector3::x(),
        [0.0, 0.05],
        [0.0, 3.0],
    );
    let east = rect(
        "c2:1",
        Point3::new(4.3, 0.0, 0.0),
        -Vector3::x(),
        [-0.05, 0.0],
        [0.0, 3.0],
    );
    let mut rng = SmallRng::seed_from_u64(7);
    let mut pts = Vec::new();
    let shadow = move |a: f64, _b: f64| shadow_west && a < 0.8;
    let w = sample(&wall, [0.3, 4.36], [0.0, 2.6], shadow, &mut rng, &mut pts);
    let sl = sample(
        &slab,
        [0.0, 5.0],
        [0.05, 3.0],
        |_, _| false,
        &mut rng,
        &mut pts,
    );
    let mut assigned = vec![w, sl];
    let mut surfaces = vec![wall, slab];
    if strips {
        let e_built = rect(
            "c2:1",
            Point3::new(4.36, 0.0, 0.0),
            -Vector3::x(),
            [-0.05, 0.0],
            [0.0, 3.0],
        );
        let a = sample(
            &west,
            [0.0, 0.05],
            [0.0, 3.0],
            |_, _| false,
            &mut rng,
            &mut pts,
        );
        let b = sample(
            &e_built,
            [-0.05, 0.0],
            [0.0, 3.0],
            |_, _| false,
            &mut rng,
            &mut pts,
        );
        surfaces.extend([west, east]);
        assigned.extend([a, b]);
    }
    (
        surfaces,
        PointCloud {
            positions: pts,
            ..Default::default()
        },
        assigned,
    )
}

#[test]
fn a_moved_column_keeps_its_seam_with_the_slab_edge_above() {
    // A column face under a coplanar slab edge; the column built 55 cm along the facade
    // (the slab edge grew to reach it, its design polygon did not).
    let o = Point3::new(0.0, 0.0, 0.0);
    let n = Vector3::new(0.0, -1.0, 0.0);
    let column = rect("c:0", o, n, [0.0, 0.3], [0.0, 3.0]);
    let mut edge = rect("s:0", o, n, [-2.0, 0.3], [3.0, 3.2]);
    edge.element = 1;
    let design = vec![column, edge];
    let mut located = design.clone();
    located[0].frame.origin += Vector3::new(0.55, 0.0, 0.0);
    located[0].centroid += Vector3::new(0.55, 0.0, 0.0);
    assert!(EndModel::new(&design).ends[0][1][1].flush);
    assert!(!EndModel::new(&located).ends[0][1][1].flush);
    assert!(EndModel::located(&design, &located).ends[0][1][1].flush);
}

#[test]
fn a_flush_seam_is_bounded_by_the_faces_across_it() {
    // A column face under a flush slab edge: nothing meets the seam, but the slab's
    // underside (seen inside, far from the facade) lies in the seam's plane.
    let o = Point3::new(0.0, 0.0, 0.0);
    let n = Vector3::new(0.0, -1.0, 0.0);
    let column = rect("c:0", o, n, [0.0, 0.3], [0.0, 3.0]);
    let mut edge = rect("s:0", o, n, [-2.0, 0.3], [3.0, 3.2]);
    edge.element = 1;
    let mut under = rect(
        "s:1",
        Point3::new(0.0, 0.0, 3.0),
        -Vector3::z(),
        [5.0, 6.0],
        [5.0, 6.0],
    );
    under.element = 1;
    let top = &EndModel::new(&[column, edge, under]).ends[0][1][1];
    assert!(top.flush);
    assert_eq!(top.bounding, vec![2]);
}

#[test]
fn an_unseen_bounding_strip_brings_its_coplanar_faces() {
    // A recessed wall standing on a slab: the slab top meeting its foot is a 5 cm strip,
    // the floor beyond is another face of the same slab in the same plane.
    let wall = rect(
        "w:0",
        Point3::new(0.05, 0.0, 3.2),
        -Vector3::x(),
        [0.0, 4.0],
        [0.0, 2.6],
    );
    let mut strip = rect(
        "s:3",
        Point3::new(0.0, 0.0, 3.2),
        Vector3::z(),
        [-5.0, 5.0],
        [-5.0, 5.0],
    );
    strip.element = 2;
    let mut floor = rect(
        "s:5",
        Point3::new(0.0, 0.0, 3.2),
        Vector3::z(),
        [20.0, 21.0],
        [20.0, 21.0],
    );
    floor.element = 2;
    let mut other = floor.clone();
    other.element = 3;
    let foot = &EndModel::new(&[wall, strip, floor, other]).ends[0][1][0];
    assert!(!foot.flush);
    assert_eq!(foot.bounding, vec![1, 2]);
}

#[test]
fn wall_length_and_height_from_edges_and_planes() {
    let (s, cloud, a) = scene(false, true);
    let w = wall_of(&s, &cloud, &a);
    let [l, h] = w.built;
    assert!(
        (l.unwrap() - 4.06).abs() < 0.005,
        "length {l:?} ends {:?}",
        w.ends()
    );
    assert!(
        (h.unwrap() - 2.6).abs() < 0.006,
        "height {h:?} ends {:?}",
        w.ends()
    );
    assert_eq!(
        w.ends()[1][0],
        EndSource::BoundingPlane,
        "the slab top bounds the wall's foot"
    );
    assert!(w.uncertainty[0] < 0.012, "{:?}", w.uncertainty);
    assert!(w.coverage > 0.95, "{}", w.coverage);
    assert!(w.offset.abs() < 0.002);
}

#[test]
fn a_bounding_plane_seen_only_far_from_the_end_does_not_place_it() {
    // The slab is seen only in a strip 2.75 m from the wall, and 4 cm lower there: it says
    // nothing about where the wall's foot is, which the wall's own points show.
    let (s, mut cloud, mut a) = scene(false, true);
    a[1].retain(|&k| cloud.positions[k as usize].y > 2.8);
    for &k in &a[1] {
        cloud.positions[k as usize].z -= 0.04;
    }
    let w = wall_of(&s, &cloud, &a);
    assert_eq!(w.ends()[1][0], EndSource::Edge, "{:?}", w.ends());
    assert!((w.built[1].unwrap() - 2.6).abs() < 0.006, "{:?}", w.built);
}

#[test]
fn a_free_edge_seen_sparsely_is_not_short() {
    // Far from every station the last row of cells holds a point here and there: one per
    // end band. The wall still ends at 2.6 m, not a row lower.
    let (s, cloud, mut a) = scene(false, false);
    let mut top: std::collections::HashMap<i64, u32> = Default::default();
    for &k in a[0]
        .iter()
        .filter(|&&k| cloud.positions[k as usize].z > 2.58)
    {
        let p = &cloud.positions[k as usize];
        let e = top.entry((p.x / 0.3).floor() as i64).or_insert(k);
        if p.z > cloud.positions[*e as usize].z {
            *e = k;
        }
    }
    let kept: Vec<u32> = top.into_values().collect();
    a[0].retain(|&k| cloud.positions[k as usize].z <= 2.58 || kept.contains(&k));
    let w = wall_of(&s, &cloud, &a);
    assert_eq!(w.ends()[1][1], EndSource::Edge, "{:?}", w.ends());
    assert!((w.built[1].unwrap() - 2.6).abs() < 0.006, "{:?}", w.built);
}

#[test]
fn points_past_a_moved_column_are_not_the_strips() {
    // A 10 cm floor strip along y ends on a column face designed at y = 3.47 and built
    // 0.30 m farther on. Past the column's body its window holds the next bay's coplanar
    // strip (y 3.33-3.47): the strip still ends on the column. (Its free end grew to 6.75.)
    let strip = rect(
        "s1:0",
        Point3::origin(),
        Vector3::z(),
        [0.0, 0.1],
        [3.47, 6.70],
    );
    let mut face = rect(
        "c5:2",
        Point3::new(0.0, 3.47, 0.0),
        Vector3::y(),
        [-0.3, 0.3],
        [0.0, 2.6],
    );
    face.element = 1;
    let mut built = face.clone();
    built.frame.origin.y += 0.30;
    built.centroid.y += 0.30;
    let mut rng = SmallRng::seed_from_u64(11);
    let mut pts = Vec::new();
    let mut a = sample(
        &strip,
        [0.0, 0.1],
        [3.77, 6.75],
        |_, _| false,
        &mut rng,
        &mut pts,
    );
    a.extend(sample(
        &strip,
        [0.0, 0.1],
        [3.33, 3.47],
        |_, _| false,
        &mut rng,
        &mut pts,
    ));
    let c = sample(
        &built,
        [-0.3, 0.3],
        [0.0, 2.6],
        |_, _| false,
        &mut rng,
        &mut pts,
    );
    let cloud = PointCloud {
        positions: pts,
        ..Default::default()
    };
    let m = measure_located(
        &[strip.clone(), face],
        &[strip, built],
        &cloud,
        &[a, c],
        &MeasureOptions::default(),
    );
    let w = m[0].as_ref().unwrap();
    assert_eq!(w.ends()[1][0], EndSource::BoundingPlane, "{:?}", w.ends());
    assert!((w.built[1].unwrap() - 2.98).abs() < 0.006, "{:?}", w.built);
}

#[test]
fn a_stray_above_one_band_does_not_lift_a_wall_top() {
    // One point 2.8 cm above the top of one end band, a row and a half out: the other
    // bands still place the top.
    let (s, mut cloud, mut a) = scene(false, false);
    a[0].push(cloud.positions.len() as u32);
    cloud.positions.push(Point3::new(1.7, 0.05, 2.628));
    let w = wall_of(&s, &cloud, &a);
    assert_eq!(w.ends()[1][1], EndSource::Edge, "{:?}", w.ends());
    assert!((w.built[1].unwrap() - 2.6).abs() < 0.004, "{:?}", w.built);
}

#[test]
fn shadowed_end_is_found_by_its_bounding_plane() {
    let (s, cloud, a) = scene(true, true);
    let w = wall_of(&s, &cloud, &a);
    assert_eq!(w.ends()[0][0], EndSource::BoundingPlane);
    assert!((w.built[0].unwrap() - 4.06).abs() < 0.005, "{:?}", w.built);
}

#[test]
fn shadowed_end_without_a_bounding_surface_is_not_a_short_side() {
    // The west 0.5 m are in shadow (a cupboard, or no station saw them) and no surface
    // bounds that end: the side is unmeasured, never 3.56 m.
    let (s, cloud, a) = scene(true, false);
    let w = wall_of(&s, &cloud, &a);
    assert_eq!(w.ends()[0][0], EndSource::Unobserved);
    assert_eq!(
        w.built[0], None,
        "an occluded end must not shorten the side"
    );
    assert!(w.built[1].is_some());
}

#[test]
fn a_free_edge_beyond_the_design_is_observed() {
    // The east end runs 6 cm past the design and nothing bounds it: the points prove it.
    let (s, cloud, a) = scene(false, false);
    let w = wall_of(&s, &cloud, &a);
    assert_eq!(w.ends()[0][1], EndSource::Edge);
    assert_eq!(w.ends()[0][0], EndSource::Edge);
    // The samples start up to one 2 cm step inside the west end.
    assert!((w.built[0].unwrap() - 4.06).abs() < 0.02, "{:?}", w.built);
}

#[test]
fn an_edge_at_a_crease_carries_the_crease_gap() {
    // The same wall, its east end designed against a column strip whose face was never
    // seen: the end comes from the wall's own points, which stop short of a crease by up
    // to the blended band, so the length is uncertain by more than the point noise.
    let (mut s, cloud, mut a) = scene(false, false);
    let (free, _, _) = scene(false, true);
    s.extend(free[2..].iter().cloned());
    a.extend([Vec::new(), Vec::new()]);
    let opts = MeasureOptions::default();
    let m = measure_all(&s, &cloud, &a, &opts);
    let w = m[0].as_ref().unwrap();
    assert_eq!(w.ends()[0], [EndSource::Edge, EndSource::Edge]);
    let gap = CREASE_GAP_SPACINGS * opts.spacing / 3f64.sqrt();
    assert!(
        w.uncertainty[0] >= 2.0 * gap * 2f64.sqrt() * 0.99,
        "{:?}",
        w.uncertainty
    );
    // The free ends of the same wall without the strips carry no such part.
    let (s, cloud, a) = scene(false, false);
    let m = measure_all(&s, &cloud, &a, &opts);
    assert!(
        m[0].as_ref().unwrap().uncertainty[0] < 2.0 * gap,
        "{:?}",
        m[0].as_ref().unwrap().uncertainty
    );
}

#[test]
fn an_edge_at_the_search_window_is_not_an_edge() {
    // Ground around a slab's underside: coplanar points all round, none under the slab.
    let slab = rect(
        "s1:0",
        Point3::new(0.0, 0.0, -0.2),
        -Vector3::z(),
        [-5.0, 0.0],
        [0.0, 7.0],
    );
    let mut rng = SmallRng::seed_from_u64(5);
    let mut pts = Vec::new();
    let ring = sample(
        &slab,
        [-5.6, 0.6],
        [-0.6, 7.6],
        |a, b| a > -5.0 && a < 0.0 && b > 0.0 && b < 7.0,
        &mut rng,
        &mut pts,
    );
    let cloud = PointCloud {
        positions: pts,
        ..Default::default()
    };
    let m = measure_all(&[slab], &cloud, &[ring], &MeasureOptions::default());
    let w = m[0].as_ref().unwrap();
    assert_eq!(w.built, [None, None], "{:?} {:?}", w.built, w.ends());
}

#[test]
fn a_face_drawn_inside_a_coplanar_face_has_no_observable_ends() {
    // A rafter's 8 cm underside drawn inside the soffit it is set into (AC20-FZK-Haus): the
    // points on either side of its edges are the soffit's, so no edge of them is the rafter's.
    let o = Point3::new(0.0, 0.0, 3.0);
    let n = -Vector3::z();
    let rafter = rect("r:0", o, n, [0.0, 0.08], [0.0, 5.0]);
    let mut soffit = rect("d:0", o, n, [-2.0, 3.0], [-0.5, 5.5]);
    soffit.element = 1;
    let ends = &EndModel::new(&[rafter.clone(), soffit]).ends[0];
    assert!(ends[0][0].flush && ends[0][1].flush, "{ends:?}");
    assert!(ends[1][0].flush && ends[1][1].flush, "{ends:?}");
    // A coplanar face that stops 30 cm short of an end leaves that end observable.
    let mut beside = rect("d:1", o, n, [0.38, 3.0], [0.0, 5.0]);
    beside.element = 1;
    let ends = &EndModel::new(&[rafter, beside]).ends[0];
    assert!(!ends[0][1].flush && !ends[1][0].flush, "{ends:?}");
}

#[test]
fn a_fit_on_its_siblings_plane_is_the_sibling() {
    // The two sides of a 5 cm sofa arm share one footprint; a fit of the near side that took
    // the far side's points lies on the far side's design plane.
    let near = rect(
        "a:0",
        Point3::origin(),
        -Vector3::x(),
        [0.0, 0.6],
        [0.0, 0.6],
    );
    let far = rect(
        "a:1",
        Point3::new(0.05, 0.0, 0.0),
        Vector3::x(),
        [0.0, 0.6],
        [0.0, 0.6],
    );
    let surfaces = [near, far];
    let fit_at = |x: f64| PlaneFit {
        plane: Plane::from_point_normal(&Point3::new(x, 0.3, 0.3), -Vector3::x_axis()),
        centroid: Point3::new(x, 0.3, 0.3),
        rms: 0.002,
        inliers: 500,
    };
    let sib = [0, 1];
    assert!(super::bounds::on_sibling_plane(
        0,
        &surfaces,
        &sib,
        &fit_at(0.049),
        0.03
    ));
    assert!(!super::bounds::on_sibling_plane(
        0,
        &surfaces,
        &sib,
        &fit_at(0.004),
        0.03
    ));
    // Another element's face there is no sibling.
    assert!(!super::bounds::on_sibling_plane(
        0,
        &surfaces,
        &[0],
        &fit_at(0.049),
        0.03
    ));
}

#[test]
fn a_polygon_meeting_its_end_at_a_vertex_has_a_corner_end() {
    // A gable: the base is an edge, the apex a vertex; the two sloping sides reach the u ends
    // at the base corners only.
    let mut gable = rect(
        "g:0",
        Point3::origin(),
        -Vector3::y(),
        [0.0, 4.0],
        [0.0, 2.0],
    );
    gable.rings = vec![ring(&[[0.0, 0.0], [4.0, 0.0], [2.0, 2.0]])];
    let ends = &EndModel::new(&[gable]).ends[0];
    assert!(!ends[1][0].corner, "the base is an edge");
    assert!(ends[1][1].corner, "the apex is a vertex");
    assert!(ends[0][0].corner && ends[0][1].corner);
    let wall = rect(
        "w:0",
        Point3::origin(),
        -Vector3::y(),
        [0.0, 4.0],
        [0.0, 2.0],
    );
    let ends = &EndModel::new(&[wall]).ends[0];
    assert!(ends.iter().flatten().all(|e| !e.corner));
}

/// A beam face (normal -y, x 0.3..4.3, design z 2.6..3.0) over a wall face set back
/// `setback` metres; both built 15 cm higher (a taller storey). The points are shared out at
/// the design seam z = 2.6, as matching does: above it to the beam, below it to the wall.
fn beam_over_wall(setback: f64) -> (Vec<Surface>, PointCloud, Vec<Vec<u32>>) {
    let beam = rect(
        "b1:0",
        Point3::new(0.0, 0.045, 0.0),
        -Vector3::y(),
        [0.3, 4.3],
        [2.6, 3.0],
    );
    let mut wall = rect(
        "w1:0",
        Point3::new(0.0, 0.045 + setback, 0.0),
        -Vector3::y(),
        [0.3, 4.3],
        [0.0, 2.6],
    );
    wall.element = 1;
    let mut rng = SmallRng::seed_from_u64(11);
    let mut pts = Vec::new();
    let b = sample(
        &beam,
        [0.3, 4.3],
        [2.75, 3.15],
        |_, _| false,
        &mut rng,
        &mut pts,
    );
    let w = sample(
        &wall,
        [0.3, 4.3],
        [0.0, 2.75],
        |_, _| false,
        &mut rng,
        &mut pts,
    );
    let (mut to_beam, mut to_wall): (Vec<u32>, Vec<u32>) = w
        .into_iter()
        .partition(|&i| setback < 0.01 && pts[i as usize].z >= 2.6);
    to_beam.extend(b);
    to_wall.sort_unstable();
    let cloud = PointCloud {
        positions: pts,
        ..Default::default()
    };
    (vec![beam, wall], cloud, vec![to_beam, to_wall])
}

#[test]
fn points_shared_out_at_an_unseen_seam_are_no_edge() {
    // The wall below is 5 mm behind the beam face: one plane to a scanner with mm noise. The
    // beam's points stop at the design seam only because matching gave the rest to the wall;
    // the plane runs on, so the beam's lower end is not observed, and its depth is not the
    // 0.55 m from the seam to its built top.
    let (s, cloud, a) = beam_over_wall(0.005);
    let m = measure_all(&s, &cloud, &a, &MeasureOptions::default());
    let b = m[0].as_ref().expect("the beam face is measured");
    assert_eq!(b.evidence[1][0].edge_m, None, "{:?}", b.evidence[1][0]);
    assert_eq!(b.built[1], None, "{:?}", b.built);
    // Set back 5 cm, the wall is another plane: the beam's points stop where it ends (short
    // of its design end, so that end itself stays open: it may be a shadow).
    let (s, cloud, a) = beam_over_wall(0.05);
    let m = measure_all(&s, &cloud, &a, &MeasureOptions::default());
    let b = m[0].as_ref().expect("the beam face is measured");
    let bottom = b.evidence[1][0].edge_m.expect("an observed edge");
    assert!((bottom - 2.75).abs() < 0.02, "{bottom}");
}
