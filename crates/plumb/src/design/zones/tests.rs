//! Zone models, mesh zones and derived zones on small synthetic buildings.

use super::meshes::TriMesh;
use super::*;
use crate::design::surfaces::tests::{box_mesh, design_of, shifted, wall_with_window};
use crate::design::surfaces::{visible_surfaces, SurfaceOptions};

/// Two rooms on a slab, roofless: south wall with a window (w1) and w2, north w3, west w4,
/// east w5, partition w6 at x = 4 of height `hp`.
fn two_rooms(hp: f64) -> Vec<Mesh> {
    vec![
        box_mesh("s1", [0., 0., -0.2], [8., 5., 0.]),
        wall_with_window("w1", [0., 0., 0.]),
        box_mesh("w2", [4., 0., 0.], [8., 0.3, 3.]),
        box_mesh("w3", [0., 4.7, 0.], [8., 5., 3.]),
        box_mesh("w4", [0., 0.3, 0.], [0.3, 4.7, 3.]),
        box_mesh("w5", [7.7, 0.3, 0.], [8., 4.7, 3.]),
        box_mesh("w6", [3.95, 0.3, 0.], [4.05, 4.7, hp]),
    ]
}

fn zone_model() -> Mesh {
    let mut m = box_mesh("z_ext_1", [0., 0., -0.2], [8., 5., 3.]);
    for (g, (name, a, b)) in [
        ("z_in_a", [0.3, 0.3, 0.], [3.95, 4.7, 3.]),
        ("z_in_b", [4.05, 0.3, 0.], [7.7, 4.7, 3.]),
    ]
    .into_iter()
    .enumerate()
    {
        let r = box_mesh(name, a, b);
        let base = m.positions.len() as u32;
        m.positions.extend(r.positions);
        m.groups.push(name.into());
        for f in r.faces {
            m.faces.push(crate::mesh::Face {
                vertices: f.vertices.iter().map(|v| v + base).collect(),
                group: g as u32 + 1,
            });
        }
    }
    m.groups.push("notes".into());
    m
}

fn find<'a>(
    s: &'a [Surface],
    d: &Design,
    name: &str,
    n: [f64; 3],
    pick: impl Fn(&Surface) -> bool,
) -> &'a Surface {
    let hits: Vec<&Surface> = s
        .iter()
        .filter(|x| {
            d.elements[x.element].name == name
                && (x.frame.normal.into_inner() - Vector3::from(n)).norm() < 1e-6
                && pick(x)
        })
        .collect();
    assert_eq!(hits.len(), 1, "{name} {n:?}");
    hits[0]
}

/// Checks the labels of the surfaces that the two-room building must get right.
fn check(s: &[Surface], d: &Design, room_a: &str, room_b: &str, low_partition: bool, ox: f64) {
    let z = |x: &Surface| (x.zone.clone(), x.zone_kind);
    let ext = (Some("z_ext_1".to_string()), Some(ZoneKind::Exterior));
    let a = (Some(room_a.to_string()), Some(ZoneKind::Interior));
    let b = (Some(room_b.to_string()), Some(ZoneKind::Interior));
    assert_eq!(z(find(s, d, "w1", [0., -1., 0.], |_| true)), ext);
    assert_eq!(z(find(s, d, "w3", [0., 1., 0.], |_| true)), ext);
    assert_eq!(z(find(s, d, "w5", [1., 0., 0.], |_| true)), ext);
    assert_eq!(z(find(s, d, "w1", [0., 1., 0.], |_| true)), a);
    assert_eq!(z(find(s, d, "w2", [0., 1., 0.], |_| true)), b);
    assert_eq!(z(find(s, d, "w4", [1., 0., 0.], |_| true)), a);
    assert_eq!(z(find(s, d, "w6", [-1., 0., 0.], |_| true)), a);
    assert_eq!(z(find(s, d, "w6", [1., 0., 0.], |_| true)), b);
    assert_eq!(
        z(find(s, d, "s1", [0., 0., 1.], |x| x.centroid.x - ox < 4.0)),
        a
    );
    assert_eq!(
        z(find(s, d, "s1", [0., 0., 1.], |x| x.centroid.x - ox > 4.0)),
        b
    );
    assert_eq!(
        z(find(s, d, "w1", [1., 0., 0.], |x| x.dims()[1] < 2.0)),
        (None, None),
        "jamb reveal"
    );
    assert_eq!(
        z(find(s, d, "w1", [0., 0., 1.], |x| x.dims()[0] < 2.0)),
        (None, None),
        "sill reveal"
    );
    if low_partition {
        assert_eq!(
            z(find(s, d, "w6", [0., 0., 1.], |_| true)),
            (None, None),
            "partition top"
        );
    }
}

#[test]
fn zones_from_mesh_reads_groups_and_warns() {
    let r = zones_from_mesh(&zone_model(), Path::new("z.obj")).unwrap();
    assert_eq!(r.zones.len(), 3);
    assert_eq!(r.zones[0].kind, ZoneKind::Exterior);
    assert_eq!(r.zones[2].kind, ZoneKind::Interior);
    assert!(
        r.warnings.is_empty(),
        "empty group 'notes' has no faces: {:?}",
        r.warnings
    );
    let bad = box_mesh("room", [0.; 3], [1.; 3]);
    assert!(zones_from_mesh(&bad, Path::new("z.obj")).is_err());
}

#[test]
fn mesh_zones_label_two_rooms() {
    for hp in [3.0, 2.0] {
        let d = design_of(&two_rooms(hp));
        let mut s = visible_surfaces(&d, &SurfaceOptions::default());
        let zr = zones_from_mesh(&zone_model(), Path::new("z.obj")).unwrap();
        let derived = assign_zones(&d, &mut s, Some(&zr.zones));
        assert!(derived.is_empty());
        check(&s, &d, "z_in_a", "z_in_b", hp < 3.0, 0.0);
    }
}

#[test]
fn derived_zones_find_two_rooms_even_with_low_partition_and_no_roof() {
    for hp in [3.0, 2.0] {
        let d = design_of(&two_rooms(hp));
        let mut s = visible_surfaces(&d, &SurfaceOptions::default());
        let zones = assign_zones(&d, &mut s, None);
        let rooms: Vec<&Zone> = zones
            .iter()
            .filter(|z| z.kind == ZoneKind::Interior)
            .collect();
        assert_eq!(rooms.len(), 2, "partition height {hp}");
        // Scan order is x-fastest, so the room at small x is found first.
        check(&s, &d, "z_in_1", "z_in_2", hp < 3.0, 0.0);
    }
}

#[test]
fn derived_zones_survive_georeferencing() {
    let d = design_of(
        &two_rooms(2.0)
            .iter()
            .map(|m| shifted(m, [5.0e5, 5.0e6, 0.0]))
            .collect::<Vec<_>>(),
    );
    let mut s = visible_surfaces(&d, &SurfaceOptions::default());
    let zones = assign_zones(&d, &mut s, None);
    assert_eq!(zones.len(), 3);
    check(&s, &d, "z_in_1", "z_in_2", true, 5.0e5);
}

#[test]
fn derived_zones_of_a_200_element_building() {
    let d = design_of(&crate::design::surfaces::tests::grid_building());
    let mut s = visible_surfaces(&d, &SurfaceOptions::default());
    let t = std::time::Instant::now();
    let zones = assign_zones(&d, &mut s, None);
    let dt = t.elapsed().as_secs_f64();
    let rooms = zones
        .iter()
        .filter(|z| z.kind == ZoneKind::Interior)
        .count();
    let unzoned = s.iter().filter(|x| x.zone.is_none()).count();
    println!(
        "200 elements: {rooms} rooms, {unzoned} of {} surfaces unzoned, {dt:.3} s",
        s.len()
    );
    assert_eq!(rooms, 4 * 36);
    // Every room-floor part faces a room, each a different one.
    let mut floor_rooms: Vec<&str> = s
        .iter()
        .filter(|x| x.frame.normal.z > 0.99 && d.elements[x.element].name.starts_with('s'))
        .filter_map(|x| x.zone.as_deref())
        .collect();
    floor_rooms.sort_unstable();
    floor_rooms.dedup();
    assert_eq!(floor_rooms.len(), 4 * 36);
}

#[test]
fn point_in_mesh_and_distance() {
    let m = TriMesh::new(&box_mesh("b", [0.; 3], [1.; 3]), &Vector3::zeros());
    assert!(m.contains(&Point3::new(0.5, 0.5, 0.5)));
    assert!(m.contains(&Point3::new(0.5, 0.5, 0.999)));
    assert!(!m.contains(&Point3::new(0.5, 0.5, 1.001)));
    assert!((m.distance(&Point3::new(0.5, 0.5, 1.25)) - 0.25).abs() < 1e-12);
    assert!((m.distance(&Point3::new(2.0, 2.0, 0.5)) - 2f64.sqrt()).abs() < 1e-12);
}

#[test]
fn majority_is_deterministic() {
    assert_eq!(majority(&[Some(1), Some(2), Some(2)]), Some(2));
    assert_eq!(majority(&[Some(1), Some(2)]), Some(1));
    assert_eq!(majority(&[None, Some(2)]), None);
    assert_eq!(majority(&[]), None);
}
