//! Region growing on boxes, seams, bridges, steps, folds, holes and L-shapes.

use super::*;
use crate::geom::angle_deg;
use crate::mesh::Face;
use crate::repair::{repair, RepairOptions};

fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
    Point3::new(x, y, z)
}

/// Adds a planar grid face (corner `o`, edges `a`, `b`; normal a × b) split into
/// `n` x `n` quads (or 2 n² triangles), welding against existing vertices exactly.
fn add_grid(
    m: &mut Mesh,
    o: Point3<f64>,
    a: Vector3<f64>,
    b: Vector3<f64>,
    n: usize,
    tris: bool,
    group: u32,
) {
    let mut idx = vec![vec![0u32; n + 1]; n + 1];
    for (i, row) in idx.iter_mut().enumerate() {
        for (j, slot) in row.iter_mut().enumerate() {
            let q = o + a * (i as f64 / n as f64) + b * (j as f64 / n as f64);
            *slot = match m.positions.iter().position(|x| (x - q).norm() < 1e-12) {
                Some(k) => k as u32,
                None => {
                    m.positions.push(q);
                    (m.positions.len() - 1) as u32
                }
            };
        }
    }
    for i in 0..n {
        for j in 0..n {
            let (v00, v10, v11, v01) = (idx[i][j], idx[i + 1][j], idx[i + 1][j + 1], idx[i][j + 1]);
            if tris {
                m.faces.push(Face {
                    vertices: vec![v00, v10, v11],
                    group,
                });
                m.faces.push(Face {
                    vertices: vec![v00, v11, v01],
                    group,
                });
            } else {
                m.faces.push(Face {
                    vertices: vec![v00, v10, v11, v01],
                    group,
                });
            }
        }
    }
}

/// Axis-aligned box with outward faces, each face an n x n grid.
fn add_box(m: &mut Mesh, lo: Point3<f64>, size: Vector3<f64>, n: usize, tris: bool) {
    let (x, y, z) = (
        Vector3::x() * size.x,
        Vector3::y() * size.y,
        Vector3::z() * size.z,
    );
    let hi = lo + size;
    add_grid(m, lo, y, x, n, tris, 0); // bottom, -z
    add_grid(m, lo + z, x, y, n, tris, 0); // top, +z
    add_grid(m, lo, x, z, n, tris, 0); // front, -y
    add_grid(m, hi, -z, -x, n, tris, 0); // back, +y
    add_grid(m, lo, z, y, n, tris, 0); // left, -x
    add_grid(m, hi, -y, -z, n, tris, 0); // right, +x
}

fn new_mesh() -> Mesh {
    Mesh {
        groups: vec!["".into()],
        ..Mesh::default()
    }
}

fn opts() -> SegmentOptions {
    SegmentOptions::default()
}

fn assert_axis_normals(m: &Mesh, regions: &[MeshRegion]) {
    for r in regions {
        let n = r.plane.normal;
        assert!(
            n.x.abs().max(n.y.abs()).max(n.z.abs()) > 1.0 - 1e-12,
            "normal {n:?}"
        );
        for &f in &r.faces {
            let fnrm = m.face_normal(&m.faces[f as usize]).unwrap();
            assert!(fnrm.dot(&n) > 0.999);
        }
    }
}

#[test]
fn box_of_six_quads_gives_six_regions() {
    let mut m = new_mesh();
    add_box(&mut m, p(0., 0., 0.), Vector3::new(2., 3., 4.), 1, false);
    let r = coplanar_regions(&m, &opts());
    assert_eq!(r.len(), 6);
    let areas: Vec<f64> = r.iter().map(|r| r.area).collect();
    for (a, e) in areas.iter().zip([12., 12., 8., 8., 6., 6.]) {
        assert!((a - e).abs() < 1e-9, "{areas:?}");
    }
    assert_axis_normals(&m, &r);
}

#[test]
fn densified_triangulated_box_gives_six_regions() {
    let mut m = new_mesh();
    add_box(&mut m, p(0., 0., 0.), Vector3::new(2., 3., 4.), 5, true);
    assert_eq!(m.faces.len(), 6 * 50);
    let r = coplanar_regions(&m, &opts());
    assert_eq!(r.len(), 6);
    assert!(r.iter().all(|r| r.faces.len() == 50));
    assert!((r.iter().map(|r| r.area).sum::<f64>() - 52.0).abs() < 1e-9);
    assert_axis_normals(&m, &r);
    let top = r.iter().find(|r| r.plane.normal.z > 0.5).unwrap();
    assert!((top.plane.offset - 4.0).abs() < 1e-12);
}

#[test]
fn unwelded_seam_splits_a_wall_until_repaired() {
    // A 2 x 1 wall; its right half uses copies of the seam vertices 0.3 mm off.
    let mut m = new_mesh();
    add_grid(
        &mut m,
        p(0., 0., 0.),
        Vector3::x(),
        Vector3::z(),
        4,
        true,
        0,
    );
    let mut right = new_mesh();
    add_grid(
        &mut right,
        p(1.0003, 0., 0.),
        Vector3::x(),
        Vector3::z(),
        4,
        true,
        0,
    );
    let off = m.positions.len() as u32;
    m.positions.extend(right.positions);
    m.faces.extend(right.faces.into_iter().map(|f| Face {
        vertices: f.vertices.iter().map(|v| v + off).collect(),
        group: 0,
    }));
    assert_eq!(coplanar_regions(&m, &opts()).len(), 2);
    let (fixed, stats) = repair(&m, &RepairOptions::default());
    assert_eq!(stats.welded, 5);
    let r = coplanar_regions(&fixed, &opts());
    assert_eq!(r.len(), 1);
    assert!((r[0].area - 2.0).abs() < 1e-3);
}

/// Grouping the thesis way: union of faces that share a vertex with normals within 15
/// degrees of each other; a face without a normal (zero area) matches anything.
fn naive_groups(m: &Mesh) -> usize {
    let n = m.faces.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], i: usize) -> usize {
        let mut i = i;
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let normals: Vec<_> = m.faces.iter().map(|f| m.face_normal(f)).collect();
    let adj = VertexFaces::new(m);
    for (i, f) in m.faces.iter().enumerate() {
        for &v in &f.vertices {
            for &j in adj.of(v) {
                let ok = match (normals[i], normals[j as usize]) {
                    (Some(a), Some(b)) => angle_deg(&a, &b) <= 15.0,
                    _ => true,
                };
                if ok {
                    let (a, b) = (find(&mut parent, i), find(&mut parent, j as usize));
                    parent[a] = b;
                }
            }
        }
    }
    (0..n).filter(|&i| find(&mut parent, i) == i).count()
}

fn two_boxes_with_bridge(apex: Point3<f64>) -> Mesh {
    let mut m = new_mesh();
    add_box(&mut m, p(0., 0., 0.), Vector3::new(1., 1., 1.), 2, true);
    add_box(&mut m, p(2., 0., 0.), Vector3::new(1., 1., 1.), 2, true);
    let a = m
        .positions
        .iter()
        .position(|q| *q == p(1., 0., 1.))
        .unwrap() as u32;
    let b = m
        .positions
        .iter()
        .position(|q| *q == p(2., 0., 1.))
        .unwrap() as u32;
    m.positions.push(apex);
    m.faces.push(Face {
        vertices: vec![a, (m.positions.len() - 1) as u32, b],
        group: 0,
    });
    m
}

#[test]
fn zero_area_bridge_merges_naive_grouping_until_repaired() {
    let m = two_boxes_with_bridge(p(1.5, 0., 1.));
    // Naively the normal-less sliver glues the six box faces meeting at its two corners
    // (both tops, both fronts, the facing sides) into one group: 12 surfaces read as 7.
    assert_eq!(naive_groups(&m), 7);
    let (fixed, stats) = repair(&m, &RepairOptions::default());
    assert_eq!(stats.dropped_zero_area, 1);
    assert_eq!(naive_groups(&fixed), 12);
    assert_eq!(coplanar_regions(&fixed, &opts()).len(), 12);
}

#[test]
fn sliver_touching_only_corners_does_not_bridge_coplanar_tops() {
    // A real (5e-5 m²) but 0.1 mm thin triangle facing up, coplanar with both tops, touching
    // each box only at a corner: adjacency needs shared boundary, so it bridges nothing, and
    // repair drops it as a sliver.
    let m = two_boxes_with_bridge(p(1.5, -1e-4, 1.));
    let before = coplanar_regions(&m, &opts());
    assert_eq!(before.len(), 12);
    assert!(
        before.iter().all(|r| r.area < 1.0 + 1e-3),
        "tops must not merge"
    );
    let (fixed, stats) = repair(&m, &RepairOptions::default());
    assert_eq!(stats.dropped_sliver, 1);
    let after = coplanar_regions(&fixed, &opts());
    assert_eq!(after.len(), 12);
    assert!(after.iter().all(|r| (r.area - 1.0).abs() < 1e-9));
}

#[test]
fn five_cm_step_gives_three_regions() {
    let mut m = new_mesh();
    add_grid(
        &mut m,
        p(0., 0., 0.),
        Vector3::x(),
        Vector3::y(),
        3,
        true,
        0,
    );
    add_grid(
        &mut m,
        p(1., 0., 0.),
        Vector3::z() * 0.05,
        Vector3::y(),
        3,
        true,
        0,
    );
    add_grid(
        &mut m,
        p(1., 0., 0.05),
        Vector3::x(),
        Vector3::y(),
        3,
        true,
        0,
    );
    let r = coplanar_regions(&m, &opts());
    assert_eq!(r.len(), 3);
    let mut offsets: Vec<f64> = r
        .iter()
        .filter(|r| r.plane.normal.z > 0.99)
        .map(|r| r.plane.offset)
        .collect();
    offsets.sort_by(f64::total_cmp);
    assert_eq!(offsets.len(), 2);
    assert!((offsets[0] - 0.0).abs() < 1e-12 && (offsets[1] - 0.05).abs() < 1e-12);
}

#[test]
fn gentle_fold_beyond_plane_tolerance_does_not_join() {
    // Second face rises 5 cm over 1 m (2.9 degrees): within the angle, beyond the plane.
    let pos = vec![
        p(0., 0., 0.),
        p(1., 0., 0.),
        p(1., 1., 0.),
        p(0., 1., 0.),
        p(-1., 0., 0.05),
        p(-1., 1., 0.05),
    ];
    let m = Mesh {
        positions: pos,
        faces: vec![
            Face {
                vertices: vec![0, 1, 2, 3],
                group: 0,
            },
            Face {
                vertices: vec![4, 0, 3, 5],
                group: 0,
            },
        ],
        groups: vec!["".into()],
    };
    assert_eq!(coplanar_regions(&m, &opts()).len(), 2);
    let loose = SegmentOptions {
        plane_tol: 0.06,
        ..opts()
    };
    assert_eq!(coplanar_regions(&m, &loose).len(), 1);
}

#[test]
fn regions_do_not_drift_around_a_cylinder() {
    // 30 facets of 12 degrees each: neighbour-to-neighbour all are within 15 degrees.
    let mut m = new_mesh();
    let k = 30;
    for i in 0..k {
        let t = std::f64::consts::TAU * i as f64 / k as f64;
        m.positions.push(p(t.cos(), t.sin(), 0.));
        m.positions.push(p(t.cos(), t.sin(), 1.));
    }
    for i in 0..k as u32 {
        let j = (i + 1) % k as u32;
        m.faces.push(Face {
            vertices: vec![2 * i, 2 * j, 2 * j + 1, 2 * i + 1],
            group: 0,
        });
    }
    assert_eq!(naive_groups(&m), 1);
    let loose = SegmentOptions {
        plane_tol: 10.0,
        ..opts()
    };
    let r = coplanar_regions(&m, &loose);
    assert!(r.len() >= 10, "{} regions", r.len());
    for reg in &r {
        for &f in &reg.faces {
            let n = m.face_normal(&m.faces[f as usize]).unwrap();
            assert!(angle_deg(&n, &reg.plane.normal) <= 15.0 + 1e-9);
        }
    }
    assert_eq!(r.iter().map(|r| r.faces.len()).sum::<usize>(), k);
}

#[test]
fn groups_are_kept_apart_only_when_asked() {
    let mut m = new_mesh();
    m.groups.push("col".into());
    add_grid(
        &mut m,
        p(0., 0., 0.),
        Vector3::x(),
        Vector3::z(),
        2,
        true,
        0,
    );
    add_grid(
        &mut m,
        p(1., 0., 0.),
        Vector3::x() * 0.5,
        Vector3::z(),
        2,
        true,
        1,
    );
    assert_eq!(coplanar_regions(&m, &opts()).len(), 1);
    let r = coplanar_regions_by_group(&m, &opts());
    assert_eq!(r.len(), 2);
    assert!((r[0].area - 1.0).abs() < 1e-12 && (r[1].area - 0.5).abs() < 1e-12);
}

#[test]
fn small_regions_are_dropped_and_counted() {
    let mut m = new_mesh();
    add_grid(
        &mut m,
        p(0., 0., 0.),
        Vector3::x(),
        Vector3::y(),
        1,
        false,
        0,
    );
    add_grid(
        &mut m,
        p(5., 0., 0.),
        Vector3::x() * 0.01,
        Vector3::y() * 0.01,
        1,
        false,
        0,
    );
    let (r, s) = segment_mesh(&m, &opts(), false);
    assert_eq!(r.len(), 1);
    assert_eq!((s.regions_grown, s.regions_dropped_small), (2, 1));
    assert!((s.area_dropped_small - 1e-4).abs() < 1e-12);
}

#[test]
fn zero_area_faces_are_never_seeds() {
    let m = Mesh {
        positions: vec![p(0., 0., 0.), p(1., 0., 0.), p(2., 0., 0.)],
        faces: vec![
            Face {
                vertices: vec![0, 1, 2],
                group: 0,
            },
            Face {
                vertices: vec![0, 1, 7],
                group: 0,
            },
        ],
        groups: vec!["".into()],
    };
    let (r, s) = segment_mesh(&m, &opts(), false);
    assert!(r.is_empty());
    assert_eq!(s.faces_without_normal, 2);
}

fn l_shape_wall() -> Mesh {
    // L in the y = 0 wall, facing -y: u = x, v = z.
    let pts = [[0., 0.], [2., 0.], [2., 1.], [1., 1.], [1., 2.], [0., 2.]];
    Mesh {
        positions: pts.iter().map(|&[x, z]| p(x, 0., z)).collect(),
        faces: vec![Face {
            vertices: (0..6).collect(),
            group: 0,
        }],
        groups: vec!["".into()],
    }
}

#[test]
fn l_shaped_face_gives_one_region_with_six_corners() {
    for m in [l_shape_wall(), l_shape_wall().triangulated()] {
        let r = coplanar_regions(&m, &opts());
        assert_eq!(r.len(), 1);
        let s = &region_surfaces(&m, &r)[0];
        assert_eq!(s.id, "r0");
        assert_eq!(s.rings.len(), 1);
        assert_eq!(s.rings[0].len(), 6);
        assert!((signed_area_2d(&s.rings[0]) - 3.0).abs() < 1e-12);
        assert!((s.area - 3.0).abs() < 1e-12);
        assert!((s.frame.normal.y + 1.0).abs() < 1e-12);
        assert!((s.frame.u.x - 1.0).abs() < 1e-12 && (s.frame.v.z - 1.0).abs() < 1e-12);
        let c = 2.5 / 3.0;
        assert!(
            (s.centroid - p(c, 0., c)).norm() < 1e-12,
            "{:?}",
            s.centroid
        );
        for axis in s.extent {
            assert!(
                (axis[0] + c).abs() < 1e-12 && (axis[1] - (2.0 - c)).abs() < 1e-12,
                "{:?}",
                s.extent
            );
        }
        assert_eq!(s.dims(), [2.0, 2.0]);
    }
}

#[test]
fn face_with_rectangular_hole_gives_outer_and_hole_rings() {
    // 4 x 3 floor of unit quads without the cell [1,2] x [1,2].
    let mut m = new_mesh();
    for i in 0..4 {
        for j in 0..3 {
            if (i, j) != (1, 1) {
                add_grid(
                    &mut m,
                    p(i as f64, j as f64, 0.),
                    Vector3::x(),
                    Vector3::y(),
                    1,
                    false,
                    0,
                );
            }
        }
    }
    let r = coplanar_regions(&m, &opts());
    assert_eq!(r.len(), 1);
    let s = &region_surfaces(&m, &r)[0];
    assert!((s.area - 11.0).abs() < 1e-12);
    assert_eq!(s.rings.len(), 2);
    assert_eq!(s.rings[0].len(), 4);
    assert_eq!(s.rings[1].len(), 4);
    assert!((signed_area_2d(&s.rings[0]) - 12.0).abs() < 1e-12);
    assert!((signed_area_2d(&s.rings[1]) + 1.0).abs() < 1e-12);
    let ring_area: f64 = s.rings.iter().map(|r| signed_area_2d(r)).sum();
    assert!((ring_area - s.area).abs() < 1e-12);
    assert_eq!(s.dims(), [4.0, 3.0]);
    assert_eq!(region_surfaces_with(&m, &r, 0.5)[0].rings.len(), 2);
    let filtered = &region_surfaces_with(&m, &r, 1.5)[0];
    assert_eq!(filtered.rings.len(), 1);
    assert!((filtered.area - 11.0).abs() < 1e-12);
}

#[test]
fn segmentation_is_deterministic() {
    let mut m = new_mesh();
    add_box(&mut m, p(0., 0., 0.), Vector3::new(1., 1., 1.), 4, true);
    add_box(
        &mut m,
        p(0.3, 0.3, 1.),
        Vector3::new(0.4, 0.4, 0.4),
        3,
        true,
    );
    let a = coplanar_regions(&m, &opts());
    let b = coplanar_regions(&m, &opts());
    assert_eq!(a, b);
    assert_eq!(a.len(), 12);
}
