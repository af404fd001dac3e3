//! Visible surfaces of small synthetic designs (boxes, walls with windows, grids of
//! elements), and the grid searches checked against full scans.

use super::planes::{cluster_faces, cluster_faces_by, facing_pairs, Cluster, NormalGrid};
use super::*;
use crate::design::Element;
use crate::geom::{Point3, UnitVector3, Vector3};
use crate::mesh::{Face, Mesh};

/// A closed axis-aligned box as one group with 6 outward quads.
pub(crate) fn box_mesh(name: &str, min: [f64; 3], max: [f64; 3]) -> Mesh {
    let mut m = Mesh {
        groups: vec![name.to_string()],
        ..Mesh::default()
    };
    add_box(&mut m, min, max);
    m
}

pub(crate) fn add_box(m: &mut Mesh, a: [f64; 3], b: [f64; 3]) {
    let base = m.positions.len() as u32;
    for i in 0..8 {
        let p = [
            if i & 1 == 0 { a[0] } else { b[0] },
            if i & 2 == 0 { a[1] } else { b[1] },
            if i & 4 == 0 { a[2] } else { b[2] },
        ];
        m.positions.push(Point3::from(p));
    }
    for q in [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ] {
        m.faces.push(Face {
            vertices: q.iter().map(|&i| base + i).collect(),
            group: 0,
        });
    }
}

pub(crate) fn design_of(meshes: &[Mesh]) -> Design {
    Design {
        elements: meshes
            .iter()
            .map(|m| Element {
                name: m.groups[0].clone(),
                mesh: m.clone(),
                ifc_guid: None,
                ifc_class: None,
                storey: None,
            })
            .collect(),
    }
}

pub(crate) fn shifted(m: &Mesh, o: [f64; 3]) -> Mesh {
    let mut m = m.clone();
    for p in &mut m.positions {
        *p += Vector3::from(o);
    }
    m
}

fn of<'a>(s: &'a [Surface], d: &Design, name: &str) -> Vec<&'a Surface> {
    s.iter()
        .filter(|x| d.elements[x.element].name == name)
        .collect()
}

fn with_normal<'a>(s: &[&'a Surface], n: [f64; 3]) -> Vec<&'a Surface> {
    s.iter()
        .copied()
        .filter(|x| (x.frame.normal.into_inner() - Vector3::from(n)).norm() < 1e-6)
        .collect()
}

fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    (a[0] - b[0]).abs() < tol && (a[1] - b[1]).abs() < tol
}

#[test]
fn single_box_has_six_exact_surfaces() {
    let d = design_of(&[box_mesh("c1", [0., 0., 0.], [0.3, 0.4, 3.0])]);
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    assert_eq!(s.len(), 6);
    let ids: Vec<&str> = s.iter().map(|x| x.id.as_str()).collect();
    for k in 0..6 {
        assert!(ids.contains(&format!("c1:{k}").as_str()));
    }
    let f = with_normal(&s.iter().collect::<Vec<_>>(), [0., -1., 0.]);
    assert_eq!(f.len(), 1);
    assert!((f[0].frame.u.into_inner() - Vector3::x()).norm() < 1e-12);
    assert!((f[0].frame.v.into_inner() - Vector3::z()).norm() < 1e-12);
    assert!(close(f[0].dims(), [0.3, 3.0], 1e-6), "{:?}", f[0].dims());
    let err = (f[0].dims()[0] - 0.3)
        .abs()
        .max((f[0].dims()[1] - 3.0).abs());
    println!("single box: dims error {err:.2e} m");
    assert!((f[0].area - 0.9).abs() < 1e-6);
    assert!((f[0].centroid - Point3::new(0.15, 0.0, 1.5)).norm() < 1e-6);
    let top = with_normal(&s.iter().collect::<Vec<_>>(), [0., 0., 1.]);
    assert!(close(top[0].dims(), [0.3, 0.4], 1e-6));
    // Outward: every centroid lies on the box side its normal points to.
    let c = Point3::new(0.15, 0.2, 1.5);
    for x in &s {
        assert!((x.centroid - c).dot(&x.frame.normal) > 0.1);
        assert_eq!(x.rings.len(), 1);
        assert_eq!(x.rings[0].len(), 4);
    }
}

#[test]
fn corner_walls_hide_end_face_and_shrink_inner_face() {
    // w1 along x, w2 along y butting against w1's +y face.
    let w1 = box_mesh("w1", [0., 0., 0.], [5.0, 0.2, 3.0]);
    let w2 = box_mesh("w2", [0., 0.2, 0.], [0.2, 4.0, 3.0]);
    let d = design_of(&[w1, w2]);
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    let s2 = of(&s, &d, "w2");
    assert_eq!(
        with_normal(&s2, [0., -1., 0.]).len(),
        0,
        "w2's end face is hidden"
    );
    assert_eq!(s2.len(), 5);
    let s1 = of(&s, &d, "w1");
    let inner = with_normal(&s1, [0., 1., 0.]);
    assert_eq!(inner.len(), 1);
    assert!(
        close(inner[0].dims(), [4.8, 3.0], 1e-6),
        "{:?}",
        inner[0].dims()
    );
    // The top of w1 stays whole (nothing above it).
    assert!(close(
        with_normal(&s1, [0., 0., 1.])[0].dims(),
        [5.0, 0.2],
        1e-6
    ));
}

#[test]
fn flush_column_is_separate_and_protrusion_strips_are_5cm() {
    // Wall from x=0.3 to 5, column 0..0.3 flush with the wall's y=0 face.
    let w = box_mesh("w1", [0.3, 0., 0.], [5.0, 0.2, 3.0]);
    let c = box_mesh("c1", [0., 0., 0.], [0.3, 0.3, 3.0]);
    let d = design_of(&[w, c.clone()]);
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    let wf = with_normal(&of(&s, &d, "w1"), [0., -1., 0.]);
    let cf = with_normal(&of(&s, &d, "c1"), [0., -1., 0.]);
    assert_eq!((wf.len(), cf.len()), (1, 1));
    assert!(close(wf[0].dims(), [4.7, 3.0], 1e-6));
    assert!(close(cf[0].dims(), [0.3, 3.0], 1e-6));
    // The column's +x face is hidden where the wall touches it (y 0..0.2), visible 0.2..0.3.
    let cx = with_normal(&of(&s, &d, "c1"), [1., 0., 0.]);
    assert_eq!(cx.len(), 1);
    assert!(close(cx[0].dims(), [0.1, 3.0], 1e-6), "{:?}", cx[0].dims());

    // Column protruding 5 cm in front of the wall (y = -0.05).
    let c = box_mesh("c1", [0., -0.05, 0.], [0.3, 0.3, 3.0]);
    let w = box_mesh("w1", [0.3, 0., 0.], [5.0, 0.2, 3.0]);
    let d = design_of(&[w, c]);
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    let cx = with_normal(&of(&s, &d, "c1"), [1., 0., 0.]);
    assert_eq!(
        cx.len(),
        2,
        "strip in front of the wall and strip behind it"
    );
    let mut widths: Vec<f64> = cx.iter().map(|x| x.dims()[0]).collect();
    widths.sort_by(f64::total_cmp);
    assert!((widths[0] - 0.05).abs() < 1e-6, "{widths:?}");
    assert!((widths[1] - 0.1).abs() < 1e-6, "{widths:?}");
}

#[test]
fn wall_on_slab_hides_footprint_and_bottom() {
    let slab = box_mesh("s1", [0., 0., -0.2], [6.0, 5.0, 0.0]);
    let w = box_mesh("w1", [1., 1., 0.], [4.0, 1.2, 3.0]);
    let d = design_of(&[slab, w]);
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    let top = with_normal(&of(&s, &d, "s1"), [0., 0., 1.]);
    assert_eq!(top.len(), 1);
    assert_eq!(top[0].rings.len(), 2, "footprint is a hole");
    assert!((top[0].area - (30.0 - 0.6)).abs() < 1e-6, "{}", top[0].area);
    assert!(close(top[0].dims(), [6.0, 5.0], 1e-6));
    assert!(with_normal(&of(&s, &d, "w1"), [0., 0., -1.]).is_empty());
    assert_eq!(of(&s, &d, "w1").len(), 5);
}

/// A closed wall 0..4 x 0..0.3 x 0..3 with a window hole x 1..2.2, z 0.9..2.1, as quads with
/// T-junctions (front and back faces split into 4 quads each).
pub(crate) fn wall_with_window(name: &str, o: [f64; 3]) -> Mesh {
    let (l, t, h) = (4.0, 0.3, 3.0);
    let (x0, x1, z0, z1) = (1.0, 2.2, 0.9, 2.1);
    let mut m = Mesh {
        groups: vec![name.to_string()],
        ..Mesh::default()
    };
    let mut quad = |pts: [[f64; 3]; 4]| {
        let b = m.positions.len() as u32;
        for p in pts {
            m.positions
                .push(Point3::new(p[0] + o[0], p[1] + o[1], p[2] + o[2]));
        }
        m.faces.push(Face {
            vertices: vec![b, b + 1, b + 2, b + 3],
            group: 0,
        });
    };
    // Front (y=0, normal -y): CCW seen from -y means x right, z up => (x,z) order a,b,c,d.
    for y in [0.0, t] {
        let rects = [
            [0.0, 0.0, x0, h],
            [x1, 0.0, l, h],
            [x0, 0.0, x1, z0],
            [x0, z1, x1, h],
        ];
        for [a, b, c, d] in rects {
            if y == 0.0 {
                quad([[a, y, b], [c, y, b], [c, y, d], [a, y, d]]);
            } else {
                quad([[a, y, b], [a, y, d], [c, y, d], [c, y, b]]);
            }
        }
    }
    quad([[0., 0., 0.], [0., t, 0.], [l, t, 0.], [l, 0., 0.]]); // bottom -z
    quad([[0., 0., h], [l, 0., h], [l, t, h], [0., t, h]]); // top +z
    quad([[0., 0., 0.], [0., 0., h], [0., t, h], [0., t, 0.]]); // -x end
    quad([[l, 0., 0.], [l, t, 0.], [l, t, h], [l, 0., h]]); // +x end
                                                            // Reveals, normals pointing into the hole.
    quad([[x0, 0., z0], [x1, 0., z0], [x1, t, z0], [x0, t, z0]]); // sill top, normal +z
    quad([[x0, 0., z1], [x0, t, z1], [x1, t, z1], [x1, 0., z1]]); // head, normal -z
    quad([[x0, 0., z0], [x0, t, z0], [x0, t, z1], [x0, 0., z1]]); // jamb at x0, normal +x
    quad([[x1, 0., z0], [x1, 0., z1], [x1, t, z1], [x1, t, z0]]); // jamb at x1, normal -x
    m
}

fn check_face_orientation(m: &Mesh) {
    // Every face normal must point away from the solid: sanity for the hand-built mesh.
    let sum = m
        .faces
        .iter()
        .fold(Vector3::zeros(), |a, f| a + m.face_normal_raw(f));
    assert!(sum.norm() < 1e-6, "closed: {sum:?}");
}

#[test]
fn wall_with_window_has_hole_and_four_reveals() {
    let m = wall_with_window("w1", [0.; 3]);
    check_face_orientation(&m);
    let d = design_of(&[m]);
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    let all: Vec<&Surface> = s.iter().collect();
    assert_eq!(s.len(), 10);
    for n in [[0., -1., 0.], [0., 1., 0.]] {
        let f = with_normal(&all, n);
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].rings.len(), 2);
        assert!(close(f[0].dims(), [4.0, 3.0], 1e-6));
        assert!((f[0].area - (12.0 - 1.2 * 1.2)).abs() < 1e-6);
    }
    let sill = with_normal(&all, [0., 0., 1.]);
    assert_eq!(sill.len(), 2, "wall top and sill");
    let mut dims: Vec<[f64; 2]> = sill.iter().map(|x| x.dims()).collect();
    dims.sort_by(|a, b| a[0].total_cmp(&b[0]));
    assert!(
        close(dims[0], [1.2, 0.3], 1e-6) && close(dims[1], [4.0, 0.3], 1e-6),
        "{dims:?}"
    );
    let jamb = with_normal(&all, [1., 0., 0.]);
    assert_eq!(jamb.len(), 2);
    let j: Vec<&&Surface> = jamb.iter().filter(|x| x.dims()[1] < 2.0).collect();
    // Normal +x: u = z × x = +y, so dims are [depth, height].
    assert!(close(j[0].dims(), [0.3, 1.2], 1e-6), "{:?}", j[0].dims());
}

#[test]
fn wall_from_four_boxes_cancels_internal_faces() {
    let mut m = Mesh {
        groups: vec!["w1".into()],
        ..Mesh::default()
    };
    add_box(&mut m, [0., 0., 0.], [1.0, 0.3, 3.0]);
    add_box(&mut m, [2.2, 0., 0.], [4.0, 0.3, 3.0]);
    add_box(&mut m, [1.0, 0., 0.], [2.2, 0.3, 0.9]);
    add_box(&mut m, [1.0, 0., 2.1], [2.2, 0.3, 3.0]);
    let d = design_of(&[m]);
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    let all: Vec<&Surface> = s.iter().collect();
    assert_eq!(
        s.len(),
        10,
        "{:?}",
        s.iter()
            .map(|x| (x.frame.normal, x.dims()))
            .collect::<Vec<_>>()
    );
    let jamb: Vec<[f64; 2]> = with_normal(&all, [1., 0., 0.])
        .iter()
        .map(|x| x.dims())
        .filter(|d| d[1] < 2.0)
        .collect();
    assert_eq!(jamb.len(), 1);
    assert!(close(jamb[0], [0.3, 1.2], 1e-6));
}

#[test]
fn beam_on_column_gives_two_top_surfaces() {
    // Column 0..0.3 square up to z=3; beam from x=0.3 to 5 at the same top, z 2.5..3.
    let c = box_mesh("c1", [0., 0., 0.], [0.3, 0.3, 3.0]);
    let b = box_mesh("b1", [0.3, 0., 2.5], [5.0, 0.3, 3.0]);
    let d = design_of(&[c, b]);
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    let tops: Vec<&Surface> = s.iter().filter(|x| x.frame.normal.z > 0.99).collect();
    assert_eq!(tops.len(), 2);
    let ct = tops.iter().find(|x| x.element == 0).map(|x| x.dims());
    let bt = tops.iter().find(|x| x.element == 1).map(|x| x.dims());
    assert!(close(ct.unwrap_or_default(), [0.3, 0.3], 1e-6));
    assert!(close(bt.unwrap_or_default(), [4.7, 0.3], 1e-6));
    // The column's +x face loses the beam's end (z 2.5..3).
    let cx = with_normal(&of(&s, &d, "c1"), [1., 0., 0.]);
    assert_eq!(cx.len(), 1);
    assert!(close(cx[0].dims(), [0.3, 2.5], 1e-6), "{:?}", cx[0].dims());
}

#[test]
fn column_through_slab_hides_its_section() {
    let slab = box_mesh("s1", [0., 0., 0.], [4.0, 4.0, 0.2]);
    let c = box_mesh("c1", [1., 1., -1.], [1.4, 1.3, 3.0]);
    let d = design_of(&[slab, c]);
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    for n in [[0., 0., 1.], [0., 0., -1.]] {
        let f = with_normal(&of(&s, &d, "s1"), n);
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].rings.len(), 2);
        assert!((f[0].area - (16.0 - 0.12)).abs() < 1e-6);
        let hole = &f[0].rings[1];
        let xs: Vec<f64> = hole.iter().map(|p| p.x).collect();
        let w = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - xs.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!((w - 0.4).abs() < 1e-6);
    }
    // The column's sides are split by the slab: 4 sides x 2 parts + top + bottom.
    let cs = of(&s, &d, "c1");
    assert_eq!(cs.len(), 10);
    let side: Vec<[f64; 2]> = with_normal(&cs, [1., 0., 0.])
        .iter()
        .map(|x| x.dims())
        .collect();
    assert!(
        side.iter().any(|d| close(*d, [0.3, 1.0], 1e-6))
            && side.iter().any(|d| close(*d, [0.3, 2.8], 1e-6)),
        "{side:?}"
    );
}

#[test]
fn georeferenced_design_keeps_dims() {
    let o = [5.0e5, 5.0e6, 0.0];
    let parts = [
        box_mesh("w1", [0., 0., 0.], [5.0, 0.2, 3.0]),
        box_mesh("w2", [0., 0.2, 0.], [0.2, 4.0, 3.0]),
        box_mesh("s1", [-1., -1., -0.2], [6.0, 5.0, 0.0]),
        wall_with_window("w3", [0., 4.0, 0.]),
    ];
    let local = design_of(&parts);
    let geo_ref = design_of(&parts.iter().map(|m| shifted(m, o)).collect::<Vec<_>>());
    let a = visible_surfaces(&local, &SurfaceOptions::default());
    let b = visible_surfaces(&geo_ref, &SurfaceOptions::default());
    assert_eq!(a.len(), b.len());
    let mut worst: f64 = 0.0;
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.id, y.id);
        worst = worst
            .max((x.dims()[0] - y.dims()[0]).abs())
            .max((x.dims()[1] - y.dims()[1]).abs());
        assert!((x.area - y.area).abs() < 1e-6);
        assert!((x.centroid + Vector3::from(o) - y.centroid).norm() < 1e-6);
    }
    assert!(worst < 1e-6, "worst dims difference {worst}");
}

#[test]
fn open_mesh_falls_back_to_contact_faces() {
    let slab = box_mesh("s1", [0., 0., -0.2], [6.0, 5.0, 0.0]);
    let mut w = box_mesh("w1", [1., 1., 0.], [4.0, 1.2, 3.0]);
    // Remove the wall's top face: the mesh is open now.
    w.faces.retain(|f| f.vertices != vec![4, 5, 7, 6]);
    let solid = solid_of(&w, &Vector3::zeros());
    assert!(!solid.closed);
    let d = design_of(&[slab, w]);
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    let top = with_normal(&of(&s, &d, "s1"), [0., 0., 1.]);
    assert!((top[0].area - (30.0 - 0.6)).abs() < 1e-6);
}

/// 4 storeys x (1 slab + 49 walls in a 6 x 6 room grid) = 200 elements.
pub(crate) fn grid_building() -> Vec<Mesh> {
    let mut out = Vec::new();
    for st in 0..4 {
        let z0 = st as f64 * 3.2;
        out.push(box_mesh(
            &format!("s{st}"),
            [0., 0., z0 - 0.2],
            [30.2, 30.2, z0],
        ));
        for a in 0..7 {
            let y = a as f64 * 5.0;
            out.push(box_mesh(
                &format!("wx{st}_{a}"),
                [0., y, z0],
                [30.2, y + 0.2, z0 + 3.0],
            ));
        }
        for a in 0..7 {
            for b in 0..6 {
                let (x, y) = (a as f64 * 5.0, b as f64 * 5.0);
                out.push(box_mesh(
                    &format!("wy{st}_{a}_{b}"),
                    [x, y + 0.2, z0],
                    [x + 0.2, y + 5.0, z0 + 3.0],
                ));
            }
        }
    }
    out
}

#[test]
fn two_hundred_elements_are_fast() {
    let d = design_of(&grid_building());
    assert_eq!(d.elements.len(), 200);
    let t = std::time::Instant::now();
    let s = visible_surfaces(&d, &SurfaceOptions::default());
    let dt = t.elapsed().as_secs_f64();
    println!("200 elements: {} surfaces in {dt:.3} s", s.len());
    // Every y-wall segment keeps its two long faces; each room floor is one slab-top part.
    let floors = s
        .iter()
        .filter(|x| x.frame.normal.z > 0.99 && d.elements[x.element].name.starts_with('s'))
        .count();
    assert_eq!(floors, 4 * 36);
    assert!(dt < 10.0, "{dt} s (debug build)");
}

/// A random solid of small triangles on a few planes (and their opposites), with normals
/// and offsets jittered around the coplanar tolerances so that every grouping case occurs.
fn jittered_faces(seed: u64, n: usize) -> Mesh {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let bases = [
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(0.0, 0.0, -1.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(-0.6, 0.8, 0.0),
        Vector3::new(0.6, -0.8, 0.0),
    ];
    let mut m = Mesh {
        groups: vec!["j".into()],
        ..Mesh::default()
    };
    for _ in 0..n {
        let b = bases[(rnd() * bases.len() as f64) as usize % bases.len()];
        // Up to about 0.8° off the base normal, up to 0.8 mm off one of three offsets.
        let jitter = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.028;
        let nrm = (b + jitter).normalize();
        let off = [0.0, 0.2, 3.0][(rnd() * 3.0) as usize % 3] * b.z.signum().max(0.0)
            + (rnd() - 0.5) * 0.0016;
        let [u, v] =
            crate::geom::surface_axes(&UnitVector3::new_normalize(nrm)).map(|a| a.into_inner());
        let c = nrm * off + u * (rnd() * 4.0 - 2.0) + v * (rnd() * 4.0 - 2.0);
        let s = 0.05 + rnd() * 0.5;
        let mut tri = [c, c + u * s, c + v * s];
        if u.cross(&v).dot(&nrm) < 0.0 {
            tri.swap(1, 2);
        }
        let base = m.positions.len() as u32;
        m.positions.extend(tri.iter().map(|p| Point3::from(*p)));
        m.faces.push(Face {
            vertices: vec![base, base + 1, base + 2],
            group: 0,
        });
    }
    m
}

#[test]
fn grid_searches_equal_full_scans() {
    for angle in [0.0, 0.5, 2.0, 90.0, 180.0] {
        let opts = SurfaceOptions {
            coplanar_angle_deg: angle,
            ..SurfaceOptions::default()
        };
        let cos_tol = angle.to_radians().cos();
        for seed in 0..40 {
            let solid = solid_of(&jittered_faces(seed, 80), &Vector3::zeros());
            let fast = cluster_faces_by(&solid, &opts, NormalGrid::new(cos_tol));
            let slow = cluster_faces_by(&solid, &opts, None);
            let key = |c: &[Cluster]| {
                c.iter()
                    .map(|c| {
                        (
                            c.faces.clone(),
                            c.normal.map(f64::to_bits),
                            c.offset.to_bits(),
                        )
                    })
                    .collect::<Vec<_>>()
            };
            assert_eq!(key(&fast), key(&slow), "angle {angle} seed {seed}");
            let regions = plane_regions(&solid, &opts);
            let fast = facing_pairs(&regions, &opts, NormalGrid::new(cos_tol));
            let slow = facing_pairs(&regions, &opts, None);
            assert_eq!(fast, slow, "angle {angle} seed {seed}");
        }
    }
}

#[test]
fn jittered_faces_exercise_both_outcomes() {
    // The test above is only meaningful when faces both join and miss clusters.
    let opts = SurfaceOptions::default();
    let solid = solid_of(&jittered_faces(3, 200), &Vector3::zeros());
    let clusters = cluster_faces(&solid, &opts);
    assert!(clusters.iter().any(|c| c.faces.len() > 1));
    assert!(clusters.len() > 15, "{}", clusters.len());
    let regions = plane_regions(&solid, &opts);
    assert!(!facing_pairs(&regions, &opts, None).is_empty());
}

#[test]
fn summary_lists_elements() {
    let d = design_of(&[box_mesh("c1", [0., 0., 0.], [1.0, 2.0, 3.0])]);
    let s = element_summary(&d);
    assert_eq!(s[0].name, "c1");
    assert_eq!(s[0].bbox_max, [1.0, 2.0, 3.0]);
    assert!((s[0].raw_area_m2 - 22.0).abs() < 1e-12);
    let j = serde_json::to_string(&s[0]).unwrap_or_default();
    assert!(
        j.contains("\"raw_area_m2\":22.0") && !j.contains("ifc_guid"),
        "{j}"
    );
}
