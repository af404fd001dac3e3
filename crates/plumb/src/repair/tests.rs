//! Welding and face cleanup, including property tests on messy meshes.

use super::*;
use proptest::prelude::*;

fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
    Point3::new(x, y, z)
}

fn mesh(positions: Vec<Point3<f64>>, faces: &[(&[u32], u32)]) -> Mesh {
    let ngroups = faces.iter().map(|f| f.1 + 1).max().unwrap_or(1);
    Mesh {
        positions,
        faces: faces
            .iter()
            .map(|(v, g)| Face {
                vertices: v.to_vec(),
                group: *g,
            })
            .collect(),
        groups: (0..ngroups).map(|g| format!("g{g}")).collect(),
    }
}

fn unit_square() -> Vec<Point3<f64>> {
    vec![p(0., 0., 0.), p(1., 0., 0.), p(1., 1., 0.), p(0., 1., 0.)]
}

fn run(m: &Mesh) -> (Mesh, RepairStats) {
    repair(m, &RepairOptions::default())
}

#[test]
fn clean_mesh_is_unchanged() {
    let m = mesh(unit_square(), &[(&[0, 1, 2], 0), (&[0, 2, 3], 0)]);
    let (out, s) = run(&m);
    assert_eq!(out, m);
    assert!(s.is_noop(), "{s}");
}

#[test]
fn weld_merges_vertices_within_tolerance_onto_first() {
    // Second triangle refers to copies of 0 and 2 that are 0.4 mm off.
    let mut pos = unit_square();
    pos.push(p(0.0004, 0.0, 0.0));
    pos.push(p(1.0, 1.0, 0.0003));
    let m = mesh(pos, &[(&[0, 1, 2], 0), (&[4, 5, 3], 0)]);
    let (out, s) = run(&m);
    assert_eq!(s.welded, 2);
    assert_eq!(s.vertices_out, 4);
    assert_eq!(out.positions, unit_square());
    assert_eq!(out.faces[1].vertices, vec![0, 2, 3]);
    assert_eq!(s.unused_removed, 0);
    assert_eq!(s.faces_out, 2);
}

#[test]
fn weld_keeps_vertices_just_beyond_tolerance() {
    let mut pos = unit_square();
    pos.push(p(0.0011, 0.0, 0.0));
    let m = mesh(pos, &[(&[0, 1, 2], 0), (&[4, 2, 3], 0)]);
    let (_, s) = run(&m);
    assert_eq!(s.welded, 0);
    assert_eq!(s.vertices_out, 5);
}

#[test]
fn weld_is_not_transitive_chains_keep_leaders_apart() {
    // 0.0, 0.8 mm, 1.6 mm: the middle joins the first; the last is 1.6 mm from the leader.
    let pos = vec![
        p(0., 0., 0.),
        p(0.0008, 0., 0.),
        p(0.0016, 0., 0.),
        p(1., 0., 0.),
        p(0., 1., 0.),
    ];
    let m = mesh(pos, &[(&[0, 3, 4], 0), (&[1, 3, 4], 1), (&[2, 3, 4], 2)]);
    let (out, s) = run(&m);
    assert_eq!(s.welded, 1);
    assert_eq!(out.positions.len(), 4);
    assert_eq!(out.positions[1], p(0.0016, 0., 0.));
}

#[test]
fn unused_vertices_are_removed_and_counted() {
    let mut pos = unit_square();
    pos.insert(1, p(5., 5., 5.));
    let m = mesh(pos, &[(&[0, 2, 3], 0), (&[0, 3, 4], 0)]);
    let (out, s) = run(&m);
    assert_eq!(s.unused_removed, 1);
    assert_eq!(s.vertices_out, 4);
    assert_eq!(out.faces[0].vertices, vec![0, 1, 2]);
    assert!((out.area() - 1.0).abs() < 1e-12);
}

#[test]
fn repeated_index_faces_are_dropped() {
    let m = mesh(
        unit_square(),
        &[
            (&[0, 1, 2], 0),
            (&[0, 0, 2], 0),
            (&[1, 2, 2, 1], 0),
            (&[0, 2, 3, 0], 0),
        ],
    );
    let (out, s) = run(&m);
    assert_eq!(s.dropped_repeated_index, 2);
    assert_eq!(out.faces.len(), 2);
    // The closing repeat of the last face is removed, not the face.
    assert_eq!(out.faces[1].vertices, vec![0, 2, 3]);
}

#[test]
fn welding_can_collapse_a_face_to_repeated_index() {
    let mut pos = unit_square();
    pos.push(p(1.0, 0.0005, 0.0));
    let m = mesh(pos, &[(&[0, 1, 2], 0), (&[1, 4, 2], 0)]);
    let (_, s) = run(&m);
    assert_eq!(s.welded, 1);
    assert_eq!(s.dropped_repeated_index, 1);
    assert_eq!(s.faces_out, 1);
}

#[test]
fn zero_area_faces_are_dropped() {
    let mut pos = unit_square();
    pos.push(p(2., 0., 0.));
    // 0, 1, 4 are exactly collinear; far apart so no weld.
    let m = mesh(pos, &[(&[0, 1, 2], 0), (&[0, 1, 4], 0)]);
    let (out, s) = run(&m);
    assert_eq!(s.dropped_zero_area, 1);
    assert_eq!(s.dropped_sliver, 0);
    assert_eq!(out.faces.len(), 1);
    // Vertex 3 was never used; vertex 4 only by the dropped face.
    assert_eq!(s.unused_removed, 2);
}

#[test]
fn nearly_collinear_face_is_a_sliver() {
    let pos = vec![
        p(0., 0., 0.),
        p(1., 0., 0.),
        p(2., 0.0001, 0.),
        p(0., 1., 0.),
    ];
    let m = mesh(pos, &[(&[0, 1, 2], 0), (&[0, 1, 3], 0)]);
    let a = m.face_area(&m.faces[0]);
    assert!(a > 1e-8, "area {a} must pass the zero-area test");
    let (_, s) = run(&m);
    assert_eq!(s.dropped_sliver, 1);
    assert_eq!(s.dropped_zero_area, 0);
}

#[test]
fn needle_is_a_sliver() {
    // One 5 mm edge against 1 m edges: thickness 5 mm (over 1 mm) but angle 0.29 degrees.
    let pos = vec![p(0., 0., 0.), p(1., 0., 0.), p(1., 0.005, 0.)];
    let m = mesh(pos, &[(&[0, 1, 2], 0)]);
    assert!(thickness(&m.face_points(&m.faces[0]), m.face_area(&m.faces[0])) > 1e-3);
    let (out, s) = run(&m);
    assert_eq!(s.dropped_sliver, 1);
    assert!(out.faces.is_empty());
    assert_eq!(s.unused_removed, 3);
}

#[test]
fn cap_is_a_sliver() {
    // Apex 3 mm above the middle of a 1 m edge: an angle near 180, two of 0.34 degrees.
    let pos = vec![p(0., 0., 0.), p(1., 0., 0.), p(0.5, 0.003, 0.)];
    let m = mesh(pos, &[(&[0, 1, 2], 0)]);
    let (_, s) = run(&m);
    assert_eq!(s.dropped_sliver, 1);
    // The same cap 10 cm high is a legitimate (if flat) triangle.
    let pos = vec![p(0., 0., 0.), p(1., 0., 0.), p(0.5, 0.1, 0.)];
    let (_, s) = run(&mesh(pos, &[(&[0, 1, 2], 0)]));
    assert_eq!(s.dropped_sliver, 0);
}

#[test]
fn thin_design_wall_strip_is_kept() {
    // 7 m x 0.05 m strip split into two triangles: min angle 0.41 degrees, thickness 5 cm.
    let pos = vec![
        p(0., 0., 0.),
        p(7., 0., 0.),
        p(7., 0., 0.05),
        p(0., 0., 0.05),
    ];
    let m = mesh(pos, &[(&[0, 1, 2], 0), (&[0, 2, 3], 0), (&[0, 1, 2, 3], 1)]);
    let t = &m.face_points(&m.faces[0]);
    assert!(min_angle_deg(t) < 0.5);
    let (out, s) = run(&m);
    assert!(s.is_noop(), "{s}");
    assert_eq!(out, m);
}

#[test]
fn duplicates_in_a_group_are_dropped_whatever_start_or_orientation() {
    let m = mesh(
        unit_square(),
        &[
            (&[0, 1, 2, 3], 0),
            (&[2, 3, 0, 1], 0),
            (&[3, 2, 1, 0], 0),
            (&[1, 0, 3, 2], 0),
            (&[0, 1, 2], 0),
        ],
    );
    let (out, s) = run(&m);
    assert_eq!(s.dropped_duplicate, 3);
    assert_eq!(out.faces.len(), 2);
    assert_eq!(out.faces[0].vertices, vec![0, 1, 2, 3]);
}

#[test]
fn a_different_polygon_on_the_same_vertices_is_not_a_duplicate() {
    let m = mesh(unit_square(), &[(&[0, 1, 2, 3], 0), (&[0, 2, 1, 3], 0)]);
    let (_, s) = run(&m);
    assert_eq!(s.dropped_duplicate, 0);
}

#[test]
fn duplicates_across_groups_are_kept() {
    let m = mesh(unit_square(), &[(&[0, 1, 2, 3], 0), (&[3, 2, 1, 0], 1)]);
    let (out, s) = run(&m);
    assert_eq!(s.dropped_duplicate, 0);
    assert_eq!(out.faces.len(), 2);
    assert_eq!(out.faces[1].group, 1);
}

#[test]
fn causes_are_counted_in_order() {
    // A face that is both collapsed by welding and zero-area counts once, as repeated index.
    let mut pos = unit_square();
    pos.push(p(0.0002, 0., 0.));
    let m = mesh(pos, &[(&[0, 1, 2], 0), (&[0, 4, 1], 0), (&[0, 1, 2], 0)]);
    let (_, s) = run(&m);
    assert_eq!(
        (
            s.dropped_repeated_index,
            s.dropped_zero_area,
            s.dropped_duplicate
        ),
        (1, 0, 1)
    );
    assert_eq!(s.faces_in, s.faces_out + s.dropped_faces());
    assert_eq!(s.vertices_in, s.vertices_out + s.welded + s.unused_removed);
}

#[test]
fn display_names_every_cause() {
    let s = RepairStats {
        dropped_sliver: 3,
        dropped_zero_area: 6,
        ..Default::default()
    };
    let t = s.to_string();
    assert!(
        t.contains("zero area 6") && t.contains("sliver 3") && t.contains("duplicate 0"),
        "{t}"
    );
    let json = serde_json::to_value(s).unwrap();
    assert_eq!(json["dropped_zero_area"], 6);
}

#[test]
fn out_of_range_indices_do_not_panic() {
    let m = mesh(unit_square(), &[(&[0, 1, 9], 0), (&[0, 1, 2], 0)]);
    let (out, s) = run(&m);
    assert_eq!(s.dropped_repeated_index, 1);
    assert_eq!(out.faces.len(), 1);
}

#[test]
fn georeferenced_coordinates_weld_like_local_ones() {
    let o = Vector3::new(100_512.25, 196_233.75, 31.5);
    let mut pos: Vec<_> = unit_square().into_iter().map(|q| q + o).collect();
    pos.push(p(0.0004, 0.0, 0.0) + o);
    let m = mesh(pos, &[(&[0, 1, 2], 0), (&[4, 2, 3], 0)]);
    let (out, s) = run(&m);
    assert_eq!(s.welded, 1);
    assert!((out.area() - 1.0).abs() < 1e-6);
}

/// Random triangles on three planes, with near-duplicate vertices, collapsed, collinear
/// and repeated faces injected.
fn messy_mesh() -> impl Strategy<Value = Mesh> {
    let pt = (0usize..3, 0.0..2.0f64, 0.0..2.0f64);
    let jitter = (-0.0004..0.0004f64, -0.0004..0.0004f64, -0.0004..0.0004f64);
    (
        prop::collection::vec(pt, 4..40),
        prop::collection::vec(jitter, 0..20),
        prop::collection::vec((0usize..1000, 0usize..1000, 0usize..1000, 0u32..2), 1..60),
        prop::collection::vec((0usize..6, 0usize..1000, 0usize..1000), 0..20),
    )
        .prop_map(|(base, jit, tris, inject)| {
            let mut positions: Vec<Point3<f64>> = base
                .iter()
                .map(|&(plane, a, b)| match plane {
                    0 => p(a, b, 0.0),
                    1 => p(0.0, a, b),
                    _ => p(a, 1.5, b),
                })
                .collect();
            let nb = positions.len();
            for (k, &(dx, dy, dz)) in jit.iter().enumerate() {
                positions.push(positions[k % nb] + Vector3::new(dx, dy, dz));
            }
            let n = positions.len();
            let mut faces: Vec<Face> = tris
                .iter()
                .map(|&(a, b, c, g)| Face {
                    vertices: vec![(a % n) as u32, (b % n) as u32, (c % n) as u32],
                    group: g,
                })
                .collect();
            for &(kind, i, j) in &inject {
                let f = faces[i % faces.len()].clone();
                let v = &f.vertices;
                let g = f.group;
                let inj = match kind {
                    0 => vec![v[1], v[2], v[0]],
                    1 => vec![v[2], v[1], v[0]],
                    2 => vec![v[0], v[0], v[1]],
                    3 => {
                        let (a, b) = (positions[v[0] as usize], positions[v[1] as usize]);
                        positions.push(nalgebra::center(&a, &b));
                        vec![v[0], v[1], (positions.len() - 1) as u32]
                    }
                    4 => vec![v[0], v[1], v[2], ((j % n) as u32)],
                    _ => {
                        positions
                            .push(positions[v[j % 3] as usize] + Vector3::new(0.0, 0.0003, 0.0));
                        vec![(positions.len() - 1) as u32, v[1], v[2]]
                    }
                };
                faces.push(Face {
                    vertices: inj,
                    group: g,
                });
            }
            Mesh {
                positions,
                faces,
                groups: vec!["a".into(), "b".into()],
            }
        })
}

#[test]
fn messy_meshes_exercise_every_cause() {
    // Guards the property test against a generator that never injects anything.
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let mut total = RepairStats::default();
    for _ in 0..64 {
        let m = messy_mesh().new_tree(&mut runner).unwrap().current();
        let (_, s) = repair(&m, &RepairOptions::default());
        total.welded += s.welded;
        total.dropped_repeated_index += s.dropped_repeated_index;
        total.dropped_zero_area += s.dropped_zero_area;
        total.dropped_duplicate += s.dropped_duplicate;
    }
    assert!(
        total.welded > 0 && total.dropped_repeated_index > 0,
        "{total}"
    );
    assert!(
        total.dropped_zero_area > 0 && total.dropped_duplicate > 0,
        "{total}"
    );
}

proptest! {
    #[test]
    fn repair_is_idempotent_and_welds_apart(m in messy_mesh()) {
        let opts = RepairOptions::default();
        let (once, s1) = repair(&m, &opts);
        let (twice, s2) = repair(&once, &opts);
        prop_assert!(s2.is_noop(), "second pass changed: {}", s2);
        prop_assert_eq!(&twice, &once);
        prop_assert_eq!(s1.faces_in, s1.faces_out + s1.dropped_faces());
        prop_assert_eq!(s1.vertices_in, s1.vertices_out + s1.welded + s1.unused_removed);
        // Leaders are pairwise farther apart than the tolerance (brute force).
        for (i, a) in once.positions.iter().enumerate() {
            for b in &once.positions[i + 1..] {
                prop_assert!((a - b).norm() > opts.weld_tol);
            }
        }
        // Deterministic: the same input gives the same output.
        let (again, s3) = repair(&m, &opts);
        prop_assert_eq!(&again, &once);
        prop_assert_eq!(s3, s1);
        for f in &once.faces {
            prop_assert!(once.face_area(f) >= opts.min_area);
        }
    }
}
