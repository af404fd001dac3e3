//! Repair and coplanar segmentation on the real RGB-D reconstruction mesh from the shared data.

use plumb::geom::Point3;
use plumb::mesh::{Face, Mesh};
use plumb::repair::{repair, RepairOptions};
use plumb::segment::mesh::signed_area_2d;
use plumb::segment::{region_surfaces, region_surfaces_with, segment_mesh, SegmentOptions};

mod common;
use common::shared_data;

/// Test-only reader for the one layout this file has: binary little-endian, vertex
/// x y z (float) [more float/uchar properties], face `list uchar int vertex_indices`.
fn read_simple_binary_ply(bytes: &[u8]) -> Mesh {
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("header end")
        + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    assert!(header.contains("format binary_little_endian 1.0"));
    let (mut nv, mut nf, mut stride, mut in_vertex) = (0usize, 0usize, 0usize, false);
    for line in header.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["element", "vertex", n] => (nv, in_vertex) = (n.parse().unwrap(), true),
            ["element", "face", n] => (nf, in_vertex) = (n.parse().unwrap(), false),
            ["property", "float", _] if in_vertex => stride += 4,
            ["property", "uchar", _] if in_vertex => stride += 1,
            ["property", "list", "uchar", "int", "vertex_indices"] => {}
            ["property", ..] => panic!("unexpected property: {line}"),
            _ => {}
        }
    }
    let f32_at = |o: usize| f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as f64;
    let positions = (0..nv)
        .map(|i| {
            let o = end + i * stride;
            Point3::new(f32_at(o), f32_at(o + 4), f32_at(o + 8))
        })
        .collect();
    let mut o = end + nv * stride;
    let mut faces = Vec::with_capacity(nf);
    for _ in 0..nf {
        let n = bytes[o] as usize;
        o += 1;
        let vertices = (0..n)
            .map(|k| i32::from_le_bytes(bytes[o + 4 * k..o + 4 * k + 4].try_into().unwrap()) as u32)
            .collect();
        o += 4 * n;
        faces.push(Face { vertices, group: 0 });
    }
    assert_eq!(o, bytes.len(), "trailing bytes");
    Mesh {
        positions,
        faces,
        groups: vec![String::new()],
    }
}

#[test]
fn rgbd_fragment_mesh_repair_drops_zero_area_faces_and_is_idempotent() {
    let path = shared_data("meshes/rgbd-fragment-mesh.ply");
    let mesh = read_simple_binary_ply(&std::fs::read(path).unwrap());
    assert_eq!(mesh.positions.len(), 64_365);
    assert_eq!(mesh.faces.len(), 127_229);
    let opts = RepairOptions::default();
    // The README's "6 zero-area faces" are zero to f32 precision; many more of these
    // mm-sized marching-cubes triangles are below the default min_area of 1e-8 m².
    let below = |t: f64| mesh.faces.iter().filter(|f| mesh.face_area(f) < t).count();
    assert_eq!(below(1e-12), 6, "the data README says 6 zero-area faces");
    let small = below(opts.min_area);
    eprintln!("faces below min_area: {small}");

    let (fixed, stats) = repair(&mesh, &opts);
    eprintln!("repair: {stats}");
    assert!(
        stats.dropped_repeated_index + stats.dropped_zero_area >= 6,
        "{stats}"
    );
    assert_eq!(stats.faces_in, stats.faces_out + stats.dropped_faces());
    assert_eq!(
        stats.vertices_in,
        stats.vertices_out + stats.welded + stats.unused_removed
    );
    assert!(fixed
        .faces
        .iter()
        .all(|f| fixed.face_area(f) >= opts.min_area));
    let dropped_area = mesh.area() - fixed.area();
    eprintln!(
        "area in {:.4} m2, out {:.4} m2 (dropped {:.2e} m2)",
        mesh.area(),
        fixed.area(),
        dropped_area
    );

    let (again, stats2) = repair(&fixed, &opts);
    assert!(stats2.is_noop(), "second repair: {stats2}");
    assert_eq!(again, fixed);

    let seg = SegmentOptions::default();
    let (before, sb) = segment_mesh(&mesh, &seg, false);
    let (after, sa) = segment_mesh(&fixed, &seg, false);
    eprintln!(
        "regions before repair: {} (+{} small), after: {} (+{} small); largest {:.3} m2",
        before.len(),
        sb.regions_dropped_small,
        after.len(),
        sa.regions_dropped_small,
        after.first().map_or(0.0, |r| r.area)
    );
    assert!(!after.is_empty());
    let covered: f64 = after.iter().map(|r| r.area).sum::<f64>() + sa.area_dropped_small;
    assert!((covered - fixed.area()).abs() < 1e-6 * fixed.area());

    // The fragment is one nearly planar surface: its largest region holds almost all the area.
    assert!(
        after[0].area > 0.9 * fixed.area(),
        "largest region {:.3} m2",
        after[0].area
    );

    let all = region_surfaces(&fixed, &after);
    let clean = region_surfaces_with(&fixed, &after, seg.min_region_area);
    let (s, c) = (&all[0], &clean[0]);
    let outer = signed_area_2d(&s.rings[0]);
    let net: f64 = s.rings.iter().map(|r| signed_area_2d(r)).sum();
    eprintln!(
        "r0: {} rings ({} with holes >= {} m2), outer {:.3} m2, net {:.3} m2, dims {:?}",
        s.rings.len(),
        c.rings.len(),
        seg.min_region_area,
        outer,
        net,
        s.dims()
    );
    assert!(outer > 0.0 && s.rings[1..].iter().all(|r| signed_area_2d(r) < 0.0));
    // Ring area is the region projected on its plane: a little below the (noisy) face area.
    assert!(
        net < s.area && net > 0.95 * s.area,
        "net {net}, area {}",
        s.area
    );
    assert!(c.rings.len() < s.rings.len() / 10);
}
