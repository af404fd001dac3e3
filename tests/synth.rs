//! The generated thesis building, its variants, scans and artefact meshes against hand figures.

use plumb::geom::{Point3, Vector3};
use plumb_synth::grid::CellGrid;
use plumb_synth::scan::{SRC_CLUTTER, SRC_OUTLIER};
use plumb_synth::*;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn surfaces_of<'a>(t: &'a Truth, element: &str) -> Vec<&'a TruthSurface> {
    t.surfaces.iter().filter(|s| s.element == element).collect()
}

fn find<'a>(
    t: &'a Truth,
    element: &str,
    normal: [f64; 3],
    pred: impl Fn(&TruthSurface) -> bool,
) -> Vec<&'a TruthSurface> {
    surfaces_of(t, element)
        .into_iter()
        .filter(|s| s.normal == normal && pred(s))
        .collect()
}

#[test]
fn thesis_design_counts_and_outline() {
    let d = thesis_design();
    assert!(d.problems().is_empty(), "{:?}", d.problems());
    let names: Vec<&str> = d.elements.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names.len(), 20);
    for n in ["c1", "c6", "b1", "b6", "w1", "w7", "s1"] {
        assert!(names.contains(&n), "{n}");
    }
    let mesh = design_mesh(&d);
    assert_eq!(mesh.groups.len(), 20);
    let bb = mesh.bbox();
    assert!(
        close(bb.size().x, 5.50, 1e-9)
            && close(bb.size().y, 7.00, 1e-9)
            && close(bb.size().z, 3.20, 1e-9)
    );
    let t = thesis_case(0).truth;
    assert_eq!(t.elements, 20);
    assert_eq!(t.surfaces.len(), 116);
    assert_eq!(t.summary.surfaces, 116);
    assert!(t.summary.compliant && t.summary.out_of_limits == 0);
    let areas = d.room_areas();
    assert!(close(areas[0].1, 5.00 * 2.995, 1e-9), "{areas:?}");
    assert!(close(areas[1].1, 5.00 * 3.355, 1e-9), "{areas:?}");
    assert!(close(areas[0].1, 14.97, 0.01) && close(areas[1].1, 16.77, 0.01));
}

#[test]
fn visible_areas_match_hand_sums() {
    let t = thesis_case(0).truth;
    let one = |el: &str, n: [f64; 3]| {
        let v = find(&t, el, n, |s| s.opening.is_none());
        assert_eq!(v.len(), 1, "{el} {n:?}");
        v[0].clone()
    };
    // South wall outer face: 4.90 × 2.60 minus the door 0.90 × 2.10.
    let w1 = one("w1", [0.0, -1.0, 0.0]);
    assert!(
        close(w1.area, 4.90 * 2.60 - 0.90 * 2.10, 1e-9),
        "{}",
        w1.area
    );
    assert_eq!(w1.design_dims, [4.90, 2.60]);
    assert_eq!(w1.zone.as_deref(), Some("z_ext_1"));
    // North wall inner face: minus the window 1.20 × 1.20.
    let w2 = one("w2", [0.0, -1.0, 0.0]);
    assert!(close(w2.area, 4.90 * 2.60 - 1.44, 1e-9));
    assert_eq!(w2.zone.as_deref(), Some("z_in_2"));
    // Partition faces: minus the door 0.80 × 2.10.
    let w7 = one("w7", [0.0, 1.0, 0.0]);
    assert!(close(w7.area, 4.90 * 2.60 - 0.80 * 2.10, 1e-9));
    // Corner column outer face: full 0.30 × 3.00.
    let c1 = one("c1", [-1.0, 0.0, 0.0]);
    assert!(close(c1.area, 0.90, 1e-9) && c1.zone_kind.as_deref() == Some("exterior"));
    // Slab underside: the whole outline.
    let s1 = one("s1", [0.0, 0.0, -1.0]);
    assert!(close(s1.area, 5.50 * 7.00, 1e-9));
    // Whole boundary of w1 (design mesh): two faces, two ends, top, bottom minus the door
    // threshold, and the three door reveals.
    let d = thesis_design();
    let mesh = design_mesh(&d);
    let g = mesh.groups.iter().position(|n| n == "w1").unwrap() as u32;
    let hand = 2.0 * 10.85
        + 2.0 * 0.20 * 2.60
        + 4.90 * 0.20
        + (4.90 - 0.90) * 0.20
        + 2.0 * 0.20 * 2.10
        + 0.90 * 0.20;
    assert!(
        close(mesh.group_mesh(g).area(), hand, 1e-9),
        "{} vs {hand}",
        mesh.group_mesh(g).area()
    );
}

#[test]
fn design_mesh_is_closed_and_outward() {
    // Divergence theorem: the signed volume of each element's boundary is its solid volume.
    let d = thesis_design();
    let mesh = design_mesh(&d);
    for (gi, e) in d.elements.iter().enumerate() {
        let m = mesh.group_mesh(gi as u32);
        let vol: f64 = m
            .faces
            .iter()
            .map(|f| {
                let p = m.face_points(f);
                let c = p.iter().fold(Vector3::zeros(), |a, q| a + q.coords) / p.len() as f64;
                c.dot(&m.face_normal_raw(f)) / 6.0
            })
            .sum();
        let b = e.bounds.aabb().size();
        let mut want = b.x * b.y * b.z;
        for o in d.openings.iter().filter(|o| o.host == gi) {
            let s = o.bounds.aabb().size();
            want -= s.x * s.y * s.z;
        }
        assert!(close(vol, want, 1e-9), "{}: {vol} vs {want}", e.name);
    }
    let z = zones_mesh(&d);
    assert_eq!(z.groups, vec!["z_ext_1", "z_in_1", "z_in_2"]);
    assert_eq!(z.faces.len(), 18);
}

#[test]
fn partition_top_strips_and_reveals() {
    let t = thesis_case(0).truth;
    let top = find(&t, "w7", [0.0, 0.0, 1.0], |_| true);
    assert_eq!(top.len(), 1);
    assert_eq!(top[0].design_dims, [4.90, 0.15]);
    assert_eq!(top[0].zone, None);
    assert_eq!(top[0].zone_kind, None);
    // Column strips of 5 cm beside the walls: 4 per corner column, 4 per mid column.
    let strips = t
        .surfaces
        .iter()
        .filter(|s| {
            s.element.starts_with('c') && s.design_dims[0] == 0.05 && s.design_dims[1] == 2.60
        })
        .count();
    assert_eq!(strips, 24);
    // Beam undersides: two 5 cm strips per beam, one outside and one inside.
    for b in 1..=6 {
        let under = find(&t, &format!("b{b}"), [0.0, 0.0, -1.0], |_| true);
        assert_eq!(under.len(), 2, "b{b}");
        for s in &under {
            assert!(s.design_dims.contains(&0.05), "{:?}", s.design_dims);
        }
        let kinds: Vec<_> = under.iter().map(|s| s.zone_kind.clone()).collect();
        assert!(
            kinds.contains(&Some("exterior".into())) && kinds.contains(&Some("interior".into()))
        );
    }
    for (id, n) in [("d1", 3), ("d2", 3), ("win1", 4), ("win2", 4), ("win3", 4)] {
        let rev: Vec<_> = t
            .surfaces
            .iter()
            .filter(|s| s.opening.as_deref() == Some(id))
            .collect();
        assert_eq!(rev.len(), n, "{id}");
        assert!(rev.iter().all(|s| s.zone.is_none()));
    }
}

#[test]
fn case1_only_x_spans_change_within_limits() {
    let c = thesis_case(1);
    let t = &c.truth;
    assert!(t.summary.compliant);
    assert_eq!(t.summary.missing, 0);
    let mut changed = 0;
    for s in &t.surfaces {
        let delta = s.delta.unwrap();
        let spans_x = s.opening.is_none() && s.bbox_min[0] < 2.75 && s.bbox_max[0] > 2.75;
        for k in 0..2 {
            let along_x = s.axes[k][0].abs() > 0.5;
            let want = if spans_x && along_x { 0.06 } else { 0.0 };
            assert!(close(delta[k], want, 1e-9), "{} side {k}: {delta:?}", s.id);
        }
        changed += usize::from(spans_x);
        assert_eq!(s.foul, 0);
    }
    assert_eq!(changed, 22);
    let w1 = t.surface("w1:3").unwrap();
    assert!(
        close(w1.built_dims.unwrap()[0], 4.96, 1e-9)
            && close(w1.delta_pct.unwrap()[0], 1.2245, 1e-3)
    );
}

#[test]
fn case2_adds_y_to_room_two() {
    let t = thesis_case(2).truth;
    assert!(t.summary.compliant);
    let w4 = find(&t, "w4", [-1.0, 0.0, 0.0], |s| s.opening.is_none())[0];
    assert!(close(w4.delta.unwrap()[0], 0.04, 1e-9));
    let w3 = find(&t, "w3", [-1.0, 0.0, 0.0], |_| true)[0];
    assert!(close(w3.delta.unwrap()[0], 0.0, 1e-12));
    assert!(close(t.built_room_areas[1].1, 5.06 * 3.395, 1e-9));
}

#[test]
fn case3_heights_out_of_limits() {
    let t = thesis_case(3).truth;
    assert!(!t.summary.compliant);
    let c1 = find(&t, "c1", [-1.0, 0.0, 0.0], |_| true)[0];
    assert!(close(c1.delta.unwrap()[1], 0.15, 1e-9) && c1.foul == 2);
    let w3 = find(&t, "w3", [1.0, 0.0, 0.0], |_| true)[0];
    assert!(close(w3.delta.unwrap()[1], 0.15, 1e-9) && w3.foul == 2);
    assert!(t.summary.exterior_out_of_limits > 0 && t.summary.interior_out_of_limits > 0);
    // Reveals, beams and column tops keep their sizes.
    assert!(t
        .surfaces
        .iter()
        .filter(|s| s.opening.is_some())
        .all(|s| s.foul == 0));
    assert!(t
        .surfaces
        .iter()
        .filter(|s| s.element.starts_with('b'))
        .all(|s| s.foul == 0));
}

#[test]
fn case4_missing_reveals_and_excess() {
    let c = thesis_case(4);
    let t = &c.truth;
    let d1: Vec<_> = t
        .surfaces
        .iter()
        .filter(|s| s.opening.as_deref() == Some("d1"))
        .collect();
    assert_eq!(d1.len(), 3);
    assert!(d1.iter().all(|s| s.built_dims.is_none() && s.foul == 0));
    assert_eq!(t.summary.missing, 3);
    assert!(
        !t.summary.compliant
            && t.summary.exterior_out_of_limits > 0
            && t.summary.interior_out_of_limits > 0
    );
    // The moved window keeps its reveals and their sizes.
    let win1: Vec<_> = t
        .surfaces
        .iter()
        .filter(|s| s.opening.as_deref() == Some("win1"))
        .collect();
    assert_eq!(win1.len(), 4);
    assert!(win1.iter().all(|s| s.delta == Some([0.0, 0.0])));
    let built_win1 = t
        .built
        .iter()
        .find(|b| b.opening.as_deref() == Some("win1") && b.normal == [1.0, 0.0, 0.0])
        .unwrap();
    assert!(close(built_win1.centroid[0], 2.10 + 0.60, 1e-9));
    let w1 = find(t, "w1", [0.0, -1.0, 0.0], |s| s.opening.is_none())[0];
    assert!(close(w1.delta.unwrap()[0], 0.55, 1e-9) && w1.foul == 2);
    assert!(close(w1.built_area.unwrap(), 5.45 * 2.60, 1e-9));
    assert!(c.built.problems().is_empty());
}

#[test]
fn every_delta_is_clear_of_the_limits() {
    for k in 1..=4 {
        let t = thesis_case(k).truth;
        for s in &t.surfaces {
            let Some(d) = s.delta else { continue };
            for i in 0..2 {
                let a = d[i].abs();
                if a < 1e-12 {
                    continue;
                }
                assert!((a - 0.10).abs() >= 0.01, "case {k} {} {d:?}", s.id);
                assert!(
                    (a - 0.02 * s.design_dims[i]).abs() >= 0.01,
                    "case {k} {} {d:?}",
                    s.id
                );
            }
        }
    }
}

#[test]
fn truth_roundtrips_through_json() {
    let t = thesis_case(4).truth.with_pose(&Pose::georeferenced());
    let s = serde_json::to_string(&t).unwrap();
    let back: Truth = serde_json::from_str(&s).unwrap();
    // serde_json may parse the last bit of a float differently: compare with a tolerance.
    assert_eq!(back.summary, t.summary);
    assert_eq!(back.surfaces.len(), t.surfaces.len());
    for (a, b) in back.surfaces.iter().zip(&t.surfaces) {
        assert_eq!(
            (&a.id, &a.built_id, &a.zone, a.foul),
            (&b.id, &b.built_id, &b.zone, b.foul)
        );
        assert!(close(a.design_dims[0], b.design_dims[0], 1e-12) && close(a.area, b.area, 1e-12));
    }
    let (m, n) = (back.scan_to_design.unwrap(), t.scan_to_design.unwrap());
    assert!((0..4).all(|i| (0..4).all(|j| close(m[i][j], n[i][j], 1e-6))));
}

#[test]
fn mesh_regions_merge_flush_faces() {
    let d = thesis_design();
    let t = thesis_case(0).truth;
    assert_eq!(t.mesh_regions, t.design_mesh_regions);
    assert!(t.mesh_regions < t.surfaces.len());
    // On the plane x = 0 the outer faces of c1, c5, c4 and the slab's west side are one region.
    let g = CellGrid::new(&d);
    let x0 = g
        .merged_regions()
        .into_iter()
        .filter(|p| p.axis == 0 && p.sign < 0 && p.plane_idx == 0)
        .count();
    assert_eq!(x0, 1);
    // Beam outer face b1 (y = 0) is flush with c1 and c2: merged with them and the slab side.
    let y0 = g
        .merged_regions()
        .into_iter()
        .filter(|p| p.axis == 1 && p.sign < 0 && p.plane_idx == 0)
        .count();
    assert_eq!(y0, 1);
    assert_eq!(thesis_case(4).truth.mesh_regions, t.mesh_regions - 2);
}

#[test]
fn poses_round_trip() {
    let p = Point3::new(5.5, 7.0, 3.0);
    for (name, pose) in Pose::standard() {
        let m = pose.scan_to_design() * pose.design_to_scan();
        assert!(
            (m.to_homogeneous() - nalgebra::Matrix4::identity()).norm() < 1e-9,
            "{name}"
        );
        let back = pose.scan_to_design() * (pose.design_to_scan() * p);
        assert!((back - p).norm() < 1e-6, "{name}: {}", (back - p).norm());
    }
    let g = Pose::georeferenced();
    let s = g.design_to_scan() * p;
    assert!(s.x > 5e5 && s.y > 5e6);
    let r =
        Pose::yaw(90.0).design_to_scan() * Point3::new(1.0, 0.0, 0.0) - Pose::yaw(90.0).translation;
    assert!((r.coords - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
}

fn small(seed: u64) -> ScanOptions {
    ScanOptions {
        target_points: 60_000,
        seed,
        ..ScanOptions::default()
    }
}

#[test]
fn scans_are_deterministic() {
    let b = thesis_case(1).built;
    let a = sample_scan(&b, &Pose::random(), &small(7));
    let c = sample_scan(&b, &Pose::random(), &small(7));
    let e = sample_scan(&b, &Pose::random(), &small(8));
    assert_eq!(a.positions, c.positions);
    assert_eq!(a.source, c.source);
    assert_ne!(a.positions, e.positions);
}

#[test]
fn scan_noise_outliers_and_blind_spots() {
    let case = thesis_case(2);
    let pose = Pose::georeferenced();
    let scan = sample_scan(&case.built, &pose, &ScanOptions::default());
    assert_eq!(
        scan.counts.skin + scan.counts.clutter + scan.counts.ground,
        300_000
    );
    let frac = scan.counts.outliers as f64 / scan.positions.len() as f64;
    assert!(close(frac, 0.01, 0.0005), "{frac}");
    let measured = scan.source.iter().filter(|&&s| s == SRC_OUTLIER).count();
    assert_eq!(measured, scan.counts.outliers);
    // Noise across the room-1 face of the south wall (plane y = 0.25 in the design frame).
    let (_, skin) = visible_skin(&case.built);
    let wi = skin
        .iter()
        .position(|s| s.element == "w1" && s.sign > 0 && s.axis == 1)
        .unwrap() as u32;
    let to_design = pose.scan_to_design();
    let ys: Vec<f64> = scan
        .positions
        .iter()
        .zip(&scan.source)
        .filter(|(_, &s)| s == wi)
        .map(|(p, _)| (to_design * p).y - 0.25)
        .collect();
    assert!(ys.len() > 1000);
    let mean = ys.iter().sum::<f64>() / ys.len() as f64;
    let sd = (ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / ys.len() as f64).sqrt();
    assert!(
        close(sd, 0.003, 0.0003) && mean.abs() < 0.0005,
        "sd {sd} mean {mean}"
    );
    // Nothing sees the slab underside or the column tops.
    let under = skin
        .iter()
        .find(|s| s.element == "s1" && s.axis == 2 && s.sign < 0)
        .unwrap();
    assert_eq!(scan.visible_fraction[&under.id], 0.0);
    let ui = skin.iter().position(|s| s.id == under.id).unwrap() as u32;
    assert!(!scan.source.contains(&ui));
    // The outer faces are seen from outside stations.
    let outer = skin
        .iter()
        .find(|s| s.element == "w1" && s.axis == 1 && s.sign < 0)
        .unwrap();
    assert!(
        scan.visible_fraction[&outer.id] > 0.95,
        "{}",
        scan.visible_fraction[&outer.id]
    );
    let t = case.truth.clone().with_scan(&scan);
    assert!(
        t.surfaces.iter().any(|s| s.visible_fraction == 0.0)
            && t.surfaces.iter().any(|s| s.visible_fraction > 0.9)
    );
}

#[test]
fn clutter_occludes_the_wardrobe_wall() {
    let b = thesis_case(0).built;
    let (_, skin) = visible_skin(&b);
    let wall = skin
        .iter()
        .find(|s| s.element == "w6" && s.axis == 0 && s.sign < 0)
        .unwrap();
    let plain = sample_scan(&b, &Pose::identity(), &small(3));
    let cl = sample_scan(
        &b,
        &Pose::identity(),
        &ScanOptions {
            clutter: true,
            ..small(3)
        },
    );
    let (v0, v1) = (
        plain.visible_fraction[&wall.id],
        cl.visible_fraction[&wall.id],
    );
    assert!(v1 < 0.75 * v0 && v1 < 1.0, "{v0} -> {v1}");
    assert!(cl.counts.clutter > 0 && cl.source.contains(&SRC_CLUTTER));
    let occ = sample_scan(
        &b,
        &Pose::identity(),
        &ScanOptions {
            extra_occlusion: 0.2,
            ground: true,
            ..small(3)
        },
    );
    let removed = occ.counts.occluded_extra as f64 / occ.counts.visible as f64;
    assert!(close(removed, 0.2, 0.03), "{removed}");
    assert!(occ.counts.ground > 0);
}

#[test]
fn artefact_mesh_has_every_artefact_and_the_skin_area() {
    let case = thesis_case(3);
    let pose = Pose::random();
    let (mesh, st) = artefact_mesh(&case.built, &pose, 5);
    assert_eq!(mesh.groups.len(), 1);
    assert!(st.split_lines > 0 && st.duplicate_vertices > 0, "{st:?}");
    assert!(st.slivers_coplanar > 0 && st.slivers_crease > 0, "{st:?}");
    assert!(st.duplicate_faces > 0 && st.near_duplicate_faces > 0 && st.duplicate_area > 0.0);
    assert_eq!(
        mesh.faces.len(),
        st.skin_triangles
            + st.slivers_coplanar
            + st.slivers_crease
            + st.duplicate_faces
            + st.near_duplicate_faces
    );
    let area = mesh.area() - st.duplicate_area;
    assert!(
        close(area, case.truth.built_area(), 1e-6),
        "{area} vs {}",
        case.truth.built_area()
    );
    // Slivers have no area; every triangle is half of a cell of at most 0.35 m a side.
    for f in
        &mesh.faces[st.skin_triangles..st.skin_triangles + st.slivers_coplanar + st.slivers_crease]
    {
        assert!(mesh.face_area(f) < 1e-9);
    }
    for f in &mesh.faces[..st.skin_triangles] {
        let p = mesh.face_points(f);
        assert!((0..3).all(|i| (p[i] - p[(i + 1) % 3]).norm() < 0.35 * 2f64.sqrt() + 1e-9));
    }
}

/// Weld (1 mm), drop zero-area and repeated faces, then join triangles that share an edge and a
/// normal: the count must be the truth's `mesh_regions`. A reference repair + segmentation
/// written here only, so that the truth does not rely on plumb's own.
fn reference_regions(mesh: &plumb::mesh::Mesh) -> usize {
    use std::collections::{HashMap, HashSet};
    let mut weld: HashMap<[i64; 3], u32> = HashMap::new();
    let ids: Vec<u32> = mesh
        .positions
        .iter()
        .map(|p| {
            let k = [p.x, p.y, p.z].map(|c| (c * 1000.0).round() as i64);
            let n = weld.len() as u32;
            *weld.entry(k).or_insert(n)
        })
        .collect();
    let mut seen = HashSet::new();
    let mut tris = Vec::new();
    for f in &mesh.faces {
        let v: Vec<u32> = f.vertices.iter().map(|&i| ids[i as usize]).collect();
        let n = mesh.face_normal_raw(f);
        if n.norm() < 1e-9 || v[0] == v[1] || v[1] == v[2] || v[0] == v[2] {
            continue;
        }
        let mut key = v.clone();
        key.sort_unstable();
        if seen.insert(key) {
            tris.push((v, n.normalize()));
        }
    }
    let mut parent: Vec<usize> = (0..tris.len()).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut edges: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for (t, (v, _)) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (v[k], v[(k + 1) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push(t);
        }
    }
    for list in edges.values() {
        for &a in list {
            for &b in list {
                if tris[a].1.dot(&tris[b].1) > 0.999 {
                    let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                    parent[ra] = rb;
                }
            }
        }
    }
    (0..tris.len())
        .filter(|&i| root(&mut parent, i) == i)
        .count()
}

#[test]
fn artefact_mesh_segments_into_mesh_regions() {
    for k in [0u8, 3, 4] {
        let case = thesis_case(k);
        let (mesh, _) = artefact_mesh(&case.built, &Pose::identity(), 11);
        assert_eq!(
            reference_regions(&mesh),
            case.truth.mesh_regions,
            "case {k}"
        );
    }
}
