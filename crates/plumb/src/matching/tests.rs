//! Matching on sampled rooms, walls, strips and clutter, and direct matches of narrow faces.

use super::*;
use crate::geom::{PlaneFrame, Point2, Point3, UnitVector3, Vector3};
use crate::segment::cloud::tests::rect;
use crate::segment::cloud::{grow_regions, RegionOptions};
use rand::rngs::SmallRng;
use rand::SeedableRng;

const S: f64 = 0.025;
const SIGMA: f64 = 0.003;

/// Axis-aligned rectangle surface (`lo[axis] == hi[axis]`) with outward normal `sign` × axis.
fn rect_surface(id: &str, element: usize, lo: [f64; 3], hi: [f64; 3], sign: f64) -> Surface {
    let axis = (0..3).find(|&i| (hi[i] - lo[i]).abs() < 1e-12).unwrap();
    let mut n = Vector3::zeros();
    n[axis] = sign;
    let c = Point3::from(std::array::from_fn(|i| 0.5 * (lo[i] + hi[i])));
    let frame = PlaneFrame::with_surface_axes(c, UnitVector3::new_normalize(n));
    let (a, b) = match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let corners = [
        (lo[a], lo[b]),
        (hi[a], lo[b]),
        (hi[a], hi[b]),
        (lo[a], hi[b]),
    ]
    .map(|(x, y)| {
        let mut p = c;
        p[a] = x;
        p[b] = y;
        frame.to_2d(&p)
    });
    let mut ring = corners.to_vec();
    let area2: f64 = (0..4)
        .map(|i| ring[i].x * ring[(i + 1) % 4].y - ring[(i + 1) % 4].x * ring[i].y)
        .sum();
    if area2 < 0.0 {
        ring.reverse();
    }
    let ext = |k: usize| {
        let it = ring.iter().map(|q| if k == 0 { q.x } else { q.y });
        [
            it.clone().fold(f64::INFINITY, f64::min),
            it.fold(f64::NEG_INFINITY, f64::max),
        ]
    };
    let extent = [ext(0), ext(1)];
    let area = (extent[0][1] - extent[0][0]) * (extent[1][1] - extent[1][0]);
    Surface {
        id: id.into(),
        element,
        frame,
        rings: vec![ring],
        centroid: c,
        area,
        extent,
        zone: None,
        zone_kind: None,
    }
}

/// The 6 outward faces of a solid box element.
fn box_surfaces(element: usize, lo: [f64; 3], hi: [f64; 3]) -> Vec<Surface> {
    let mut out = Vec::new();
    for axis in 0..3 {
        for (k, (side, sign)) in [(lo[axis], -1.0), (hi[axis], 1.0)].into_iter().enumerate() {
            let (mut a, mut b) = (lo, hi);
            a[axis] = side;
            b[axis] = side;
            out.push(rect_surface(
                &format!("e{element}:{}", 2 * axis + k),
                element,
                a,
                b,
                sign,
            ));
        }
    }
    out
}

/// The room's interior faces (normals into the room): floor and four walls.
fn room_surfaces(element0: usize, lo: [f64; 3], hi: [f64; 3]) -> Vec<Surface> {
    box_surfaces(element0, lo, hi)
        .into_iter()
        .enumerate()
        .filter(|(k, _)| *k != 5)
        .map(|(k, mut s)| {
            s.frame = PlaneFrame::with_surface_axes(s.frame.origin, -s.frame.normal);
            s.element = element0 + k;
            s.id = format!("room:{k}");
            let corners: Vec<Point3<f64>> = s.rings[0]
                .iter()
                .map(|q| box_surfaces(0, lo, hi)[k].frame.to_3d(q))
                .collect();
            let mut ring: Vec<Point2<f64>> = corners.iter().map(|p| s.frame.to_2d(p)).collect();
            let a2: f64 = (0..4)
                .map(|i| ring[i].x * ring[(i + 1) % 4].y - ring[(i + 1) % 4].x * ring[i].y)
                .sum();
            if a2 < 0.0 {
                ring.reverse();
            }
            s.extent = [0, 1].map(|c| {
                let it = ring.iter().map(|q| if c == 0 { q.x } else { q.y });
                [
                    it.clone().fold(f64::INFINITY, f64::min),
                    it.fold(f64::NEG_INFINITY, f64::max),
                ]
            });
            s.rings = vec![ring];
            s
        })
        .collect()
}

fn run(surfaces: &[Surface], pts: Vec<Point3<f64>>) -> (PointCloud, Vec<Region>, Matching) {
    let cloud = PointCloud {
        positions: pts,
        ..Default::default()
    };
    let regions = grow_regions(
        &cloud,
        &RegionOptions {
            radius: 3.0 * S,
            ..Default::default()
        },
    );
    let m = match_surfaces(surfaces, &cloud, &regions, &MatchOptions::default());
    (cloud, regions, m)
}

/// Mean of one coordinate over a match's points.
fn mean(cloud: &PointCloud, m: &SurfaceMatch, k: usize) -> f64 {
    m.points
        .iter()
        .map(|&i| cloud.positions[i as usize][k])
        .sum::<f64>()
        / m.points.len() as f64
}

#[test]
fn a_sliver_of_a_neighbours_region_is_no_match_for_a_strip() {
    // The region of the beam face above handed the strip only its top few points: the
    // strip's own points are found as for an unmatched strip, the sliver kept with them.
    let strip = rect_surface("c:0", 0, [1.0, 0.0, 0.0], [1.05, 0.0, 2.5], -1.0);
    let mut rng = SmallRng::seed_from_u64(11);
    let mut pts = Vec::new();
    rect(
        &mut rng,
        [1.0, 0.0, 0.0],
        [1.05, 0.0, 2.5],
        S,
        SIGMA,
        &mut pts,
    );
    let cloud = PointCloud {
        positions: pts,
        ..Default::default()
    };
    let sliver: Vec<u32> = (0..cloud.len() as u32)
        .filter(|&i| cloud.positions[i as usize].z > 2.4)
        .collect();
    assert!(sliver.len() < 20, "{} sliver points", sliver.len());
    let mut per = vec![Some(SurfaceMatch {
        regions: vec![7],
        distance: 0.0,
        region_label: "r7".into(),
        points: sliver,
    })];
    let feet = vec![Footprint::new(&strip)];
    direct_matches(&feet, &cloud, &mut per, &MatchOptions::default());
    let m = per[0].as_ref().unwrap();
    assert_eq!(m.region_label, "r7+direct");
    assert!(
        m.points.len() > cloud.len() / 2,
        "{} of {}",
        m.points.len(),
        cloud.len()
    );
}

/// A column top (design z 3.0) left unmatched and a neighbouring face `other` whose
/// region owns a sampled sheet at `z` over x 0-1 m, run through [`direct_matches`].
fn top_beside(other: &Surface, z: f64, seed: u64) -> (PointCloud, Vec<Option<SurfaceMatch>>) {
    let top = rect_surface("c:0", 0, [0.0, 0.0, 3.0], [0.3, 0.3, 3.0], 1.0);
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut pts = Vec::new();
    rect(&mut rng, [0.0, 0.0, z], [1.0, 0.3, z], S, SIGMA, &mut pts);
    let cloud = PointCloud {
        positions: pts,
        ..Default::default()
    };
    let mut per = vec![
        None,
        Some(SurfaceMatch {
            regions: vec![3],
            distance: 0.0,
            region_label: "r3".into(),
            points: (0..cloud.len() as u32).collect(),
        }),
    ];
    let feet = vec![Footprint::new(&top), Footprint::new(other)];
    direct_matches(&feet, &cloud, &mut per, &MatchOptions::default());
    (cloud, per)
}

#[test]
fn a_grown_column_top_is_taken_back_from_the_raised_beam_beside_it() {
    // The column grew 15 cm; the beam beside it was located 15 cm up, and its region ran
    // on over the column's top. Over the column's outline and off the beam's, on the
    // beam's plane, those points are the column top's, though they lie as far from its
    // design plane as from the beam's outline.
    let beam = rect_surface("b:0", 1, [0.3, 0.0, 3.15], [5.0, 0.3, 3.15], 1.0);
    let (cloud, per) = top_beside(&beam, 3.15, 13);
    let m = per[0].as_ref().expect("the column top is matched");
    let over = m
        .points
        .iter()
        .filter(|&&i| cloud.positions[i as usize].x < 0.3)
        .count();
    let under = cloud.positions.iter().filter(|p| p.x < 0.3).count();
    assert_eq!(
        over, under,
        "{over} of the {under} points over the column top"
    );
    assert!(per[1].as_ref().unwrap().points.len() + m.points.len() == cloud.len());
}

#[test]
fn a_face_looking_the_other_way_keeps_its_points_over_a_strip() {
    // A beam underside (facing down) over a column top's outline in plan, 25 cm below
    // the top: its points are not the top's, however they project.
    let under = rect_surface("b:0", 1, [0.2, 0.0, 2.75], [5.0, 0.3, 2.75], -1.0);
    let (cloud, per) = top_beside(&under, 2.75, 17);
    assert_eq!(per[1].as_ref().unwrap().points.len(), cloud.len());
}

#[test]
fn a_strip_that_grew_keeps_its_points_past_its_outline() {
    // A column's 5 cm strip, too thin for a region, built 30 cm taller than designed:
    // its points above the design top are its own, or its top would look observed there.
    let strip = rect_surface("c:0", 0, [1.0, 0.0, 0.0], [1.05, 0.0, 2.5], -1.0);
    let mut rng = SmallRng::seed_from_u64(9);
    let mut pts = Vec::new();
    rect(
        &mut rng,
        [1.0, 0.0, 0.0],
        [1.05, 0.0, 2.8],
        S,
        SIGMA,
        &mut pts,
    );
    let (cloud, _, m) = run(std::slice::from_ref(&strip), pts);
    let got = m.per_surface[0].as_ref().expect("the strip is matched");
    let top = got
        .points
        .iter()
        .map(|&i| cloud.positions[i as usize].z)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(top > 2.75, "{} ends at {top}", got.region_label);
}

#[test]
fn a_parallel_face_beside_a_strip_is_not_the_strip() {
    // A column's 5 cm strip (x 1.00-1.05, facing -y at y = 0) whose own points are
    // missing, and a wall face 7 cm in front of its plane running up to it from the side.
    let strip = rect_surface("c:0", 0, [1.0, 0.0, 0.0], [1.05, 0.0, 2.5], -1.0);
    let mut rng = SmallRng::seed_from_u64(5);
    let mut pts = Vec::new();
    rect(
        &mut rng,
        [0.3, -0.07, 0.0],
        [0.99, -0.07, 2.5],
        S,
        SIGMA,
        &mut pts,
    );
    let (_, _, m) = run(std::slice::from_ref(&strip), pts.clone());
    assert!(
        m.per_surface[0]
            .as_ref()
            .is_none_or(|s| s.regions.is_empty()),
        "{:?}",
        m.per_surface[0].as_ref().map(|s| &s.region_label)
    );
    // The same strip grown to 30 cm in its own plane is still itself.
    let mut grown = Vec::new();
    rect(
        &mut rng,
        [0.75, 0.0, 0.0],
        [1.05, 0.0, 2.5],
        S,
        SIGMA,
        &mut grown,
    );
    let (_, _, m) = run(std::slice::from_ref(&strip), grown);
    assert!(m.per_surface[0]
        .as_ref()
        .is_some_and(|s| !s.regions.is_empty()));
}

#[test]
fn room_and_thick_wall_faces_match_their_own_side() {
    let mut rng = SmallRng::seed_from_u64(21);
    let (lo, hi) = ([0.0, 0.0, 0.0], [3.0, 3.0, 2.5]);
    let mut surfaces = room_surfaces(0, lo, hi);
    // A free-standing 20 cm wall across the room, x in [1.4, 1.6], y in [0.5, 2.5].
    let w = box_surfaces(10, [1.4, 0.5, 0.0], [1.6, 2.5, 2.5]);
    surfaces.push(w[0].clone()); // x = 1.4, normal -x
    surfaces.push(w[1].clone()); // x = 1.6, normal +x
    let mut pts = Vec::new();
    // Room shell scanned as designed, minus the ceiling.
    rect(
        &mut rng,
        [0.0, 0.0, 0.0],
        [3.0, 3.0, 0.0],
        S,
        SIGMA,
        &mut pts,
    );
    for (a, b) in [
        ([0.0, 0.0, 0.0], [3.0, 0.0, 2.5]),
        ([0.0, 3.0, 0.0], [3.0, 3.0, 2.5]),
        ([0.0, 0.0, 0.0], [0.0, 3.0, 2.5]),
        ([3.0, 0.0, 0.0], [3.0, 3.0, 2.5]),
    ] {
        rect(&mut rng, a, b, S, SIGMA, &mut pts);
    }
    // The wall built 8 cm towards +x: each face is nearer its own design plane than the other's.
    rect(
        &mut rng,
        [1.48, 0.5, 0.0],
        [1.48, 2.5, 2.5],
        S,
        SIGMA,
        &mut pts,
    );
    rect(
        &mut rng,
        [1.68, 0.5, 0.0],
        [1.68, 2.5, 2.5],
        S,
        SIGMA,
        &mut pts,
    );
    let (cloud, _, m) = run(&surfaces, pts);
    let n = surfaces.len();
    let minus = m.per_surface[n - 2].as_ref().expect("wall -x face matched");
    let plus = m.per_surface[n - 1].as_ref().expect("wall +x face matched");
    assert!(
        (mean(&cloud, minus, 0) - 1.48).abs() < 0.01,
        "{}",
        mean(&cloud, minus, 0)
    );
    assert!(
        (mean(&cloud, plus, 0) - 1.68).abs() < 0.01,
        "{}",
        mean(&cloud, plus, 0)
    );
    assert!(
        (minus.distance - 0.08).abs() < 0.02 && (plus.distance - 0.08).abs() < 0.02,
        "{} {}",
        minus.distance,
        plus.distance
    );
    for (k, s) in m.per_surface[..5].iter().enumerate() {
        let s = s
            .as_ref()
            .unwrap_or_else(|| panic!("room surface {k} unmatched"));
        assert!(s.distance < 0.05, "room {k}: {}", s.distance);
    }
}

#[test]
fn displaced_surface_matches_despite_nearer_facing_face() {
    let mut rng = SmallRng::seed_from_u64(22);
    // A: wall face at x = 4 facing -x; B: another element's face at x = 3.3 facing +x.
    let a = rect_surface("a:0", 0, [4.0, 0.0, 0.0], [4.0, 3.0, 2.5], -1.0);
    let b = rect_surface("b:0", 1, [3.3, 0.0, 0.0], [3.3, 3.0, 2.5], 1.0);
    let mut pts = Vec::new();
    // A built 0.4 m into the gap: 0.3 m from B's plane, 0.4 m from its own.
    rect(
        &mut rng,
        [3.6, 0.0, 0.0],
        [3.6, 3.0, 2.5],
        S,
        SIGMA,
        &mut pts,
    );
    rect(
        &mut rng,
        [3.3, 0.0, 0.0],
        [3.3, 3.0, 2.5],
        S,
        SIGMA,
        &mut pts,
    );
    let (cloud, regions, m) = run(&[a, b], pts);
    assert_eq!(regions.len(), 2);
    let ma = m.per_surface[0].as_ref().expect("A matched");
    let mb = m.per_surface[1].as_ref().expect("B matched");
    assert!((mean(&cloud, ma, 0) - 3.6).abs() < 0.005);
    assert!((mean(&cloud, mb, 0) - 3.3).abs() < 0.005);
    assert!((ma.distance - 0.4).abs() < 0.02, "{}", ma.distance);
    assert!(m.unmatched_regions.is_empty());
}

#[test]
fn clutter_box_is_unmatched() {
    let mut rng = SmallRng::seed_from_u64(23);
    let floor = rect_surface("s:0", 0, [0.0, 0.0, 0.0], [3.0, 3.0, 0.0], 1.0);
    let wall = rect_surface("w:0", 1, [0.0, 3.0, 0.0], [3.0, 3.0, 2.5], -1.0);
    let mut pts = Vec::new();
    rect(
        &mut rng,
        [0.0, 0.0, 0.0],
        [3.0, 3.0, 0.0],
        S,
        SIGMA,
        &mut pts,
    );
    rect(
        &mut rng,
        [0.0, 3.0, 0.0],
        [3.0, 3.0, 2.5],
        S,
        SIGMA,
        &mut pts,
    );
    // A cupboard 0.3 m in front of the wall, 0.5 m tall: its back face is 0.3 m from the
    // wall plane and its top 0.5 m above the floor, both within max_offset.
    let before = pts.len();
    // Sides and top only: the underside stands on the floor, unseen.
    let (a, b) = ([1.0, 2.2, 0.0], [2.0, 2.7, 0.5]);
    for (p, q) in [
        ([a[0], a[1], a[2]], [b[0], a[1], b[2]]),
        ([a[0], b[1], a[2]], [b[0], b[1], b[2]]),
        ([a[0], a[1], a[2]], [a[0], b[1], b[2]]),
        ([b[0], a[1], a[2]], [b[0], b[1], b[2]]),
        ([a[0], a[1], b[2]], [b[0], b[1], b[2]]),
    ] {
        rect(&mut rng, p, q, S, SIGMA, &mut pts);
    }
    let clutter: std::collections::HashSet<u32> = (before as u32..pts.len() as u32).collect();
    let surfaces = [floor, wall];
    let (cloud, regions, m) = run(&surfaces, pts);
    assert!(regions.len() >= 6, "{} regions", regions.len());
    let matched: Vec<&SurfaceMatch> = m
        .per_surface
        .iter()
        .map(|s| s.as_ref().expect("matched"))
        .collect();
    for (s, d) in matched.iter().zip(&surfaces) {
        // Only the cupboard's crease band touching the floor (within plane_tol) may join.
        let stolen: Vec<f64> = s
            .points
            .iter()
            .filter(|i| clutter.contains(i))
            .map(|&i| d.frame.height(&cloud.positions[i as usize]).abs())
            .collect();
        assert!(
            stolen.iter().all(|h| *h < 0.02),
            "clutter in {}: {stolen:?}",
            s.region_label
        );
        assert!(stolen.len() < 200, "{} crease points", stolen.len());
        assert!(s.distance < 0.3, "{}", s.distance);
    }
    let clutter_regions = regions
        .iter()
        .filter(|r| r.points.iter().all(|i| clutter.contains(i)))
        .count();
    assert!(clutter_regions >= 4);
    assert_eq!(m.unmatched_regions.len(), regions.len() - 2);
}

#[test]
fn flush_plane_is_split_by_footprint() {
    let mut rng = SmallRng::seed_from_u64(24);
    let wall = rect_surface("w:0", 0, [0.0, 0.0, 0.0], [2.0, 0.0, 2.5], -1.0);
    let col = rect_surface("c:0", 1, [2.0, 0.0, 0.0], [2.4, 0.0, 2.5], -1.0);
    let mut pts = Vec::new();
    rect(
        &mut rng,
        [0.0, 0.0, 0.0],
        [2.4, 0.0, 2.5],
        S,
        SIGMA,
        &mut pts,
    );
    let (cloud, regions, m) = run(&[wall, col], pts);
    assert_eq!(regions.len(), 1);
    let w = m.per_surface[0].as_ref().expect("wall");
    let c = m.per_surface[1].as_ref().expect("column");
    assert_eq!(w.region_label, "r0");
    assert_eq!(c.region_label, "r0");
    assert!(w
        .points
        .iter()
        .all(|&i| cloud.positions[i as usize].x <= 2.0 + 0.01));
    assert!(c
        .points
        .iter()
        .all(|&i| cloud.positions[i as usize].x >= 2.0 - 0.01));
    assert_eq!(w.points.len() + c.points.len(), regions[0].points.len());
    let frac = c.points.len() as f64 / regions[0].points.len() as f64;
    assert!((frac - 0.4 / 2.4).abs() < 0.02, "{frac}");
    assert!(
        w.distance < 0.03 && c.distance < 0.03,
        "{} {}",
        w.distance,
        c.distance
    );
}

#[test]
fn a_partition_top_and_a_soffit_beside_it_share_their_coplanar_region() {
    // Walls 15 cm taller lift the beam: its soffit strip comes to the height of the
    // partition top it meets at an edge, and the two read as one region with no sign.
    let mut rng = SmallRng::seed_from_u64(31);
    let top = rect_surface("w:0", 0, [0.3, 0.0, 2.75], [3.0, 0.15, 2.75], 1.0);
    let soffit = rect_surface("b:0", 1, [0.0, -1.0, 2.75], [0.3, 1.0, 2.75], -1.0);
    let mut pts = Vec::new();
    rect(
        &mut rng,
        [0.3, 0.0, 2.75],
        [3.0, 0.15, 2.75],
        S,
        SIGMA,
        &mut pts,
    );
    rect(
        &mut rng,
        [0.0, -1.0, 2.75],
        [0.3, 1.0, 2.75],
        S,
        SIGMA,
        &mut pts,
    );
    let (cloud, regions, m) = run(&[top, soffit], pts);
    assert_eq!(regions.len(), 1);
    let t = m.per_surface[0].as_ref().expect("partition top");
    let b = m.per_surface[1].as_ref().expect("soffit");
    assert_eq!(
        (t.region_label.as_str(), b.region_label.as_str()),
        ("r0", "r0")
    );
    assert!(t
        .points
        .iter()
        .all(|&i| cloud.positions[i as usize].x >= 0.29));
    assert!(b
        .points
        .iter()
        .all(|&i| cloud.positions[i as usize].x <= 0.31));
}

#[test]
fn occluded_wall_merges_its_regions_and_empty_surface_is_none() {
    let mut rng = SmallRng::seed_from_u64(25);
    let wall = rect_surface("w:0", 0, [0.0, 0.0, 0.0], [4.0, 0.0, 2.5], -1.0);
    let far = rect_surface("w:1", 1, [0.0, 8.0, 0.0], [4.0, 8.0, 2.5], -1.0);
    let mut pts = Vec::new();
    // A 0.6 m strip of the wall hidden behind something.
    rect(
        &mut rng,
        [0.0, 0.0, 0.0],
        [1.7, 0.0, 2.5],
        S,
        SIGMA,
        &mut pts,
    );
    rect(
        &mut rng,
        [2.3, 0.0, 0.0],
        [4.0, 0.0, 2.5],
        S,
        SIGMA,
        &mut pts,
    );
    let (_, regions, m) = run(&[wall, far], pts);
    assert_eq!(regions.len(), 2);
    let w = m.per_surface[0].as_ref().expect("wall");
    assert_eq!(w.regions, vec![0, 1]);
    assert_eq!(w.region_label, "r0+r1");
    assert_eq!(
        w.points.len(),
        regions[0].points.len() + regions[1].points.len()
    );
    // Samples in the hidden strip are up to 0.3 m from any point: mean ≈ 0.15 × 0.6 / 4.
    assert!(w.distance > 0.01 && w.distance < 0.05, "{}", w.distance);
    assert!(m.per_surface[1].is_none());
    assert!(m.unmatched_regions.is_empty());
}
