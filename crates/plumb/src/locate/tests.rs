//! Locating columns, walls, beams and slabs built off, along or above their design places.

use super::*;
use crate::design::surfaces::tests::box_mesh;
use crate::design::Design;
use crate::geom::faces_up;

/// The surfaces of one box element standing on nothing, and a cloud of it built `at` off.
fn box_built_at(lo: [f64; 3], hi: [f64; 3], at: Vector3<f64>) -> (Vec<Surface>, PointCloud) {
    let design = Design::from_mesh(&box_mesh("e", lo, hi));
    let surfaces = crate::design::surfaces::visible_surfaces(&design, &Default::default());
    let moved = displaced(
        &surfaces,
        &[ElementShift {
            shift: at,
            support_at_design: 0.0,
            support_shifted: 0.0,
        }],
    );
    (surfaces, sampled(&moved))
}

/// A 0.3 m column standing on nothing, sampled as a cloud at `at`.
fn column_cloud(at: Vector3<f64>) -> (Vec<Surface>, PointCloud) {
    box_built_at([0.0, 0.0, 0.0], [0.3, 0.3, 3.0], at)
}

#[test]
fn a_column_built_55cm_off_is_found_there() {
    let at = Vector3::new(0.55, -0.21, 0.0);
    let (surfaces, cloud) = column_cloud(at);
    let shifts = locate_elements(&surfaces, &cloud, 1, &LocateOptions::default());
    assert!(
        (shifts[0].shift - at).norm() < 0.03,
        "found {:?}",
        shifts[0].shift
    );
    assert!(shifts[0].support_shifted > 0.8 && shifts[0].support_at_design < 0.2);
}

/// A column (x 0-0.3) standing in a 20 cm wall along y that it overlaps by 5 cm each side,
/// with the column at `y0`; surfaces of the design and a cloud of the build with the
/// column at `built_y0`.
fn column_in_wall(y0: f64, built_y0: f64) -> (Vec<Surface>, PointCloud) {
    use crate::design::surfaces::tests::{box_mesh, design_of};
    let layout = |y: f64| {
        design_of(&[
            box_mesh("c", [0.0, y, 0.0], [0.3, y + 0.3, 3.0]),
            box_mesh("w", [0.05, -3.0, 0.0], [0.25, 6.0, 3.0]),
        ])
    };
    let opts = Default::default();
    let surfaces = crate::design::surfaces::visible_surfaces(&layout(y0), &opts);
    let built = crate::design::surfaces::visible_surfaces(&layout(built_y0), &opts);
    (surfaces, sampled(&built))
}

/// A noiseless 2 cm sample of built surfaces, with their normals.
fn sampled(built: &[Surface]) -> PointCloud {
    let t = crate::register::sample_surfaces(built, 0.02);
    PointCloud {
        frame: Default::default(),
        normals: t.normals.iter().map(|n| n.into_inner()).collect(),
        positions: t.points,
    }
}

#[test]
fn a_column_built_30cm_along_its_wall_is_found_there() {
    // Its big faces lie on planes the wall keeps either way; only the strips across the
    // move show where it stands.
    let (surfaces, cloud) = column_in_wall(1.0, 1.3);
    let shifts = locate_elements(&surfaces, &cloud, 2, &LocateOptions::default());
    assert!(
        (shifts[0].shift - Vector3::new(0.0, 0.3, 0.0)).norm() < 0.03,
        "found {:?}",
        shifts[0].shift
    );
    assert_eq!(shifts[1].shift, Vector3::zeros(), "the wall stays");
    let (surfaces, cloud) = column_in_wall(1.0, 1.0);
    let shifts = locate_elements(&surfaces, &cloud, 2, &LocateOptions::default());
    assert_eq!(shifts[0].shift, Vector3::zeros());
}

#[test]
fn a_column_built_its_own_width_along_its_wall_is_found_there() {
    // Moved 0.3 m, its width, its design strips on one side lie on its built strips on
    // the other: hits that only say where the built strips are. A scan's 3 mm noise.
    use rand::{rngs::SmallRng, Rng, SeedableRng};
    let mut rng = SmallRng::seed_from_u64(3);
    for (y0, dy) in [(1.0, 0.3), (1.013, 0.3), (0.991, -0.3)] {
        let (surfaces, mut cloud) = column_in_wall(y0, y0 + dy);
        for (p, n) in cloud.positions.iter_mut().zip(&cloud.normals) {
            *p += n * rng.random_range(-0.003..0.003);
        }
        let shifts = locate_elements(&surfaces, &cloud, 2, &LocateOptions::default());
        assert!(
            (shifts[0].shift - Vector3::new(0.0, dy, 0.0)).norm() < 0.03,
            "at {y0} found {:?}",
            shifts[0]
        );
        assert_eq!(shifts[1].shift, Vector3::zeros(), "the wall stays");
    }
}

#[test]
fn a_beam_on_a_taller_storey_is_found_raised() {
    let mesh = box_mesh("b1", [0.0, 0.0, 2.6], [4.0, 0.3, 3.0]);
    let surfaces =
        crate::design::surfaces::visible_surfaces(&Design::from_mesh(&mesh), &Default::default());
    let up = Vector3::new(0.0, 0.0, 0.15);
    let moved = displaced(
        &surfaces,
        &[ElementShift {
            shift: up,
            support_at_design: 0.0,
            support_shifted: 0.0,
        }],
    );
    let shifts = locate_elements(&surfaces, &sampled(&moved), 1, &LocateOptions::default());
    assert!(
        (shifts[0].shift - up).norm() < 0.03,
        "found {:?}",
        shifts[0].shift
    );
}

#[test]
fn a_column_rises_with_the_slab_it_stands_on() {
    // A storey above one built 15 cm taller: its slab stands 15 cm higher, and its
    // column, 15 cm taller as well, reaches 30 cm above its design top.
    use crate::design::surfaces::tests::design_of;
    let layout = |dz: f64, grown: f64| {
        design_of(&[
            box_mesh("s", [0.0, 0.0, 3.0 + dz], [3.0, 3.0, 3.2 + dz]),
            box_mesh("c", [1.0, 1.0, 3.2 + dz], [1.3, 1.3, 6.2 + dz + grown]),
        ])
    };
    let opts = Default::default();
    let surfaces = crate::design::surfaces::visible_surfaces(&layout(0.0, 0.0), &opts);
    let built = crate::design::surfaces::visible_surfaces(&layout(0.15, 0.15), &opts);
    let shifts = locate_elements(&surfaces, &sampled(&built), 2, &LocateOptions::default());
    assert!(
        (shifts[0].shift.z - 0.15).abs() < 0.03,
        "slab {:?}",
        shifts[0]
    );
    assert!(
        (shifts[1].shift.z - 0.15).abs() < 0.03,
        "column {:?}",
        shifts[1]
    );
}

/// Asserts that a free-standing wall along x, `thick` thick, with its near face at
/// y = `y0`, is located `dy` farther along y, where it was built.
fn assert_wall_found(y0: f64, thick: f64, dy: f64) {
    let at = Vector3::new(0.0, dy, 0.0);
    let (surfaces, cloud) = box_built_at([0.0, y0, 0.0], [5.0, y0 + thick, 2.6], at);
    let found = locate_elements(&surfaces, &cloud, 1, &LocateOptions::default())[0].shift;
    assert!((found - at).norm() < 0.03, "found {found:?}");
}

#[test]
fn a_wall_moved_twice_its_thickness_is_found_there() {
    // Slid one thickness, either face lies on the other's built plane: half the wall fits
    // near its design position, all of it where it was built.
    assert_wall_found(0.0, 0.12, 0.24);
}

#[test]
fn a_wall_moved_between_coarse_steps_is_found_there() {
    // On the 12 cm coarse grid 0.24 and 0.32 score alike here, and 0.24, the shorter,
    // suppresses its neighbour; the fine grid is flat 6 cm off a face, so descent alone
    // from 0.24 finds nothing.
    assert_wall_found(3.245, 0.15, 0.30);
}

#[test]
fn a_ledge_follows_the_wall_that_moved_and_a_floor_does_not() {
    use crate::design::surfaces::tests::{box_mesh, design_of};
    let design = design_of(&[
        box_mesh("s", [0.0, 0.0, -0.2], [5.0, 3.0, 0.0]),
        box_mesh("ww", [0.05, 0.0, 0.0], [0.25, 3.0, 2.6]),
        box_mesh("we", [4.75, 0.0, 0.0], [4.95, 3.0, 2.6]),
    ]);
    let surfaces = crate::design::surfaces::visible_surfaces(&design, &Default::default());
    let stay = ElementShift {
        shift: Vector3::zeros(),
        support_at_design: 0.5,
        support_shifted: 0.5,
    };
    let moved = ElementShift {
        shift: Vector3::new(0.5, 0.0, 0.0),
        ..stay
    };
    let located = displaced(&surfaces, &[stay, stay, moved]);
    let mut seen = [0; 3];
    for (s, l) in surfaces.iter().zip(&located) {
        if s.element != 0 || !faces_up(&s.frame.normal) {
            continue;
        }
        let dx = l.frame.origin.x - s.frame.origin.x;
        let [[x0, x1], _] = [0, 1].map(|k| {
            let v: Vec<f64> = s.rings[0].iter().map(|q| s.frame.to_3d(q)[k]).collect();
            [
                v.iter().copied().fold(f64::MAX, f64::min),
                v.iter().copied().fold(f64::MIN, f64::max),
            ]
        });
        if x0 > 4.9 {
            assert!((dx - 0.5).abs() < 1e-9, "east ledge {x0}-{x1} moved {dx}");
            seen[0] += 1;
        } else if x1 < 0.1 {
            assert_eq!(dx, 0.0, "west ledge");
            seen[1] += 1;
        } else {
            assert_eq!(dx, 0.0, "floor {x0}-{x1}");
            seen[2] += 1;
        }
    }
    assert_eq!(seen, [1, 1, 1], "ledges and floor as separate faces");
}

#[test]
fn a_column_where_designed_stays() {
    let (surfaces, cloud) = column_cloud(Vector3::new(0.03, 0.0, 0.0));
    let shifts = locate_elements(&surfaces, &cloud, 1, &LocateOptions::default());
    assert_eq!(shifts[0].shift, Vector3::zeros());
}

#[test]
fn a_beam_on_a_wider_wall_stands_on_no_floor_the_slab_over_it_raises() {
    use crate::design::surfaces::tests::{box_mesh, design_of};
    // A 30 cm wall, a 20 cm beam on it (the wall's top shows 5 cm each side), a slab on the
    // beam. Built as designed.
    let design = design_of(&[
        box_mesh("w", [0.0, 0.0, 0.0], [4.0, 0.3, 2.6]),
        box_mesh("b", [0.0, 0.05, 2.6], [4.0, 0.25, 2.95]),
        box_mesh("s", [-1.0, -1.0, 2.95], [5.0, 1.3, 3.15]),
    ]);
    let surfaces = crate::design::surfaces::visible_surfaces(&design, &Default::default());
    let mut cloud = sampled(&surfaces);
    // As a scan from the floor sees it: the wall's top strips (above the scanner) are not
    // seen, and normals carry no sign, so the slab's underside faces up like a floor.
    let keep: Vec<bool> = (cloud.positions.iter().zip(&cloud.normals))
        .map(|(p, n)| !(faces_up(n) && (p.z - 2.6).abs() < 0.01))
        .collect();
    let mut k = keep.iter();
    cloud.positions.retain(|_| *k.next().unwrap_or(&true));
    let mut k = keep.iter();
    cloud.normals.retain(|_| *k.next().unwrap_or(&true));
    for n in &mut cloud.normals {
        if n.z < 0.0 {
            *n = -*n;
        }
    }
    let b = design.elements.iter().position(|e| e.name == "b").unwrap();
    let shifts = locate_elements(&surfaces, &cloud, 3, &LocateOptions::default());
    assert_eq!(shifts[b].shift, Vector3::zeros(), "{:?}", shifts[b].shift);
}

#[test]
fn a_slab_built_lower_is_found_at_its_level() {
    // The fine grid is flat more than a cell off a face: a slab between two coarse steps
    // (8 cm apart) must be found by searching the level, not by descending from one. (At
    // 3.38 m and 13.2 cm lower, the nearest coarse step that hits lies 5 cm off: ground seed 3.)
    for dz in [-0.132, -0.14, -0.18, 0.15] {
        let at = Vector3::new(0.0, 0.0, dz);
        let (surfaces, cloud) = box_built_at([0.0, 0.0, 3.38], [6.0, 5.0, 3.66], at);
        let shifts = locate_elements(&surfaces, &cloud, 1, &LocateOptions::default());
        let s = &shifts[0];
        assert!((s.shift - at).norm() < 0.02, "built {dz}: {s:?}");
    }
}
