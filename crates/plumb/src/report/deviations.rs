//! The heat-map PLYs: `deviations.ply` (the registered scan with its signed distance to the
//! design as the scalar field `scalar_distance` and a colour ramp) and `design_foul.ply` (the
//! design surfaces triangulated, holes kept, coloured by verdict).

use super::{Report, Status, SurfaceReport};
use crate::spatial::Knn;
use crate::design::Surface;
use crate::error::Result;
use crate::geom::{Point2, Point3};
use crate::mesh::{Face, Mesh};
use crate::register::target::inside_rings;
use rayon::prelude::*;
use std::path::Path;

/// The colour ramp saturates at this distance, metres.
pub const RAMP_M: f64 = 0.05;
/// Spacing of the design samples used to find a point's nearest surface, metres.
const SAMPLE_M: f64 = 0.05;

/// Verdict colours shared by the PLY and the HTML.
pub fn status_rgb(s: &SurfaceReport) -> [u8; 3] {
    match (s.status, s.foul.unwrap_or(0)) {
        (Status::Ok, _) => [46, 158, 68],
        (Status::OutOfLimits, f) if f >= 2 => [214, 40, 40],
        (Status::OutOfLimits, _) => [240, 160, 0],
        (Status::Undecidable, _) => [123, 97, 201],
        (Status::NotFound, _) => [154, 154, 154],
        (Status::InsufficientCoverage, _) => [205, 205, 205],
    }
}

/// Blue (behind the design) - green (on it) - red (in front), saturating at ±[`RAMP_M`].
pub fn ramp(d: f64) -> [u8; 3] {
    let t = (d / RAMP_M).clamp(-1.0, 1.0);
    let stops: [(f64, [f64; 3]); 5] = [
        (-1.0, [0.0, 0.0, 255.0]),
        (-0.5, [0.0, 200.0, 255.0]),
        (0.0, [0.0, 200.0, 0.0]),
        (0.5, [255.0, 220.0, 0.0]),
        (1.0, [255.0, 0.0, 0.0]),
    ];
    let mut out = stops[4].1;
    for w in stops.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let f = if t1 > t0 {
                ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            out = [0, 1, 2].map(|i| c0[i] + f * (c1[i] - c0[i]));
            break;
        }
    }
    out.map(|c| c.round().clamp(0.0, 255.0) as u8)
}

/// Signed distance of `p` to surface `s`: the height above its plane when `p` projects into
/// the polygon, else the distance to the polygon's boundary, signed by the side of the plane.
pub fn signed_distance(s: &Surface, p: &Point3<f64>) -> f64 {
    let h = s.frame.height(p);
    let q = s.frame.to_2d(p);
    if inside_rings(&s.rings, &q) {
        return h;
    }
    let e = crate::judge::flatness::boundary_distance(&s.rings, &q);
    let d = (h * h + e * e).sqrt();
    if h < 0.0 {
        -d
    } else {
        d
    }
}

/// Per point, the signed distance to the design: to its assigned surface when it has one,
/// else to the surface of the nearest design sample.
pub fn point_distances(
    positions: &[Point3<f64>],
    surfaces: &[Surface],
    assigned: &[Vec<u32>],
) -> Vec<f32> {
    let mut owner: Vec<Option<u32>> = vec![None; positions.len()];
    for (si, pts) in assigned.iter().enumerate() {
        for &i in pts {
            if let Some(o) = owner.get_mut(i as usize) {
                o.get_or_insert(si as u32);
            }
        }
    }
    let target = crate::register::sample_surfaces(surfaces, SAMPLE_M);
    let knn = Knn::new(&target.points);
    positions
        .par_iter()
        .zip(owner.par_iter())
        .map(|(p, o)| {
            let si = o.or_else(|| {
                let (k, _) = knn.nearest(p);
                target.surface.get(k).copied()
            });
            si.and_then(|si| surfaces.get(si as usize))
                .map_or(f32::NAN, |s| signed_distance(s, p) as f32)
        })
        .collect()
}

/// Writes `deviations.ply`: x y z (double), red green blue, `scalar_distance` (float, metres),
/// from the distances of [`point_distances`].
pub fn write_deviations(path: &Path, positions: &[Point3<f64>], d: &[f32]) -> Result<()> {
    let colors: Vec<[u8; 3]> = d
        .iter()
        .map(|&x| {
            if x.is_finite() {
                ramp(x as f64)
            } else {
                [128, 128, 128]
            }
        })
        .collect();
    crate::write::write_ply_points(
        path,
        positions,
        &crate::write::PlyPointProps {
            colors: Some(&colors),
            normals: None,
            scalars: vec![("scalar_distance", d)],
        },
    )
}

/// Triangles of a polygon with holes (rings in frame coordinates): a constrained Delaunay
/// triangulation of the ring edges, keeping the triangles inside the polygon.
pub fn triangulate_rings(rings: &[Vec<Point2<f64>>]) -> (Vec<Point2<f64>>, Vec<[u32; 3]>) {
    use spade::{ConstrainedDelaunayTriangulation, Triangulation};
    let mut cdt = ConstrainedDelaunayTriangulation::<spade::Point2<f64>>::new();
    for r in rings {
        let handles: Vec<_> = r
            .iter()
            .filter_map(|p| cdt.insert(spade::Point2::new(p.x, p.y)).ok())
            .collect();
        if handles.len() != r.len() || handles.len() < 3 {
            continue;
        }
        for (i, &a) in handles.iter().enumerate() {
            let b = handles[(i + 1) % handles.len()];
            if a != b {
                // Crossing edges (a broken polygon) are split rather than rejected.
                let _ = cdt.try_add_constraint(a, b);
            }
        }
    }
    let verts: Vec<Point2<f64>> = cdt
        .vertices()
        .map(|v| {
            let p = v.position();
            Point2::new(p.x, p.y)
        })
        .collect();
    let tris = cdt
        .inner_faces()
        .filter_map(|f| {
            let [a, b, c] = f.vertices().map(|v| v.fix().index());
            let [pa, pb, pc] = [a, b, c].map(|i| verts.get(i).copied());
            let (pa, pb, pc) = (pa?, pb?, pc?);
            let centre = Point2::from((pa.coords + pb.coords + pc.coords) / 3.0);
            inside_rings(rings, &centre).then_some([a as u32, b as u32, c as u32])
        })
        .collect();
    (verts, tris)
}

/// The design surfaces as one triangle mesh (one group per surface) and per-face colours.
pub fn foul_mesh(report: &Report, surfaces: &[Surface]) -> (Mesh, Vec<[u8; 3]>) {
    let mut mesh = Mesh::default();
    let mut colors = Vec::new();
    for (g, (s, r)) in surfaces.iter().zip(&report.surfaces).enumerate() {
        let (verts, tris) = triangulate_rings(&s.rings);
        let base = mesh.positions.len() as u32;
        mesh.positions
            .extend(verts.iter().map(|q| s.frame.to_3d(q)));
        mesh.groups.push(s.id.clone());
        let rgb = status_rgb(r);
        // Counter-clockwise in (u, v) faces +u×v; flip where the outward normal is the other way.
        let flip = s.frame.u.cross(&s.frame.v).dot(&s.frame.normal) < 0.0;
        for t in tris {
            let t = if flip { [t[0], t[2], t[1]] } else { t };
            mesh.faces.push(Face {
                vertices: t.iter().map(|&i| base + i).collect(),
                group: g as u32,
            });
            colors.push(rgb);
        }
    }
    (mesh, colors)
}

/// Writes `design_foul.ply`: the design surfaces coloured by verdict (face colours).
pub fn write_design_foul(path: &Path, report: &Report, surfaces: &[Surface]) -> Result<()> {
    let (mesh, colors) = foul_mesh(report, surfaces);
    crate::write::write_ply_mesh(path, &mesh, Some(&colors))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{PlaneFrame, UnitVector3, Vector3};

    fn square_with_hole() -> Surface {
        let frame = PlaneFrame::with_surface_axes(
            Point3::origin(),
            UnitVector3::new_normalize(Vector3::new(0.0, -1.0, 0.0)),
        );
        let p = |x, y| Point2::new(x, y);
        Surface {
            id: "w1:0".into(),
            element: 0,
            frame,
            rings: vec![
                vec![p(0., 0.), p(4., 0.), p(4., 3.), p(0., 3.)],
                vec![p(1., 1.), p(1., 2.), p(2., 2.), p(2., 1.)],
            ],
            centroid: frame.to_3d(&p(2.0, 1.5)),
            area: 11.0,
            extent: [[0., 4.], [0., 3.]],
            zone: None,
            zone_kind: None,
        }
    }

    #[test]
    fn holes_stay_open_and_area_is_kept() {
        let s = square_with_hole();
        let (v, t) = triangulate_rings(&s.rings);
        let area: f64 = t
            .iter()
            .map(|[a, b, c]| {
                let (a, b, c) = (v[*a as usize], v[*b as usize], v[*c as usize]);
                ((b - a).perp(&(c - a)) / 2.0).abs()
            })
            .sum();
        assert!((area - 11.0).abs() < 1e-9, "{area}");
        assert_eq!(v.len(), 8);
    }

    #[test]
    fn faces_point_outward() {
        let s = square_with_hole();
        let mut r = crate::report::tests::sample_report();
        r.surfaces.truncate(1);
        let (m, c) = foul_mesh(&r, std::slice::from_ref(&s));
        assert_eq!(m.faces.len(), c.len());
        for f in &m.faces {
            assert!(m.face_normal(f).unwrap().dot(&s.frame.normal) > 0.99);
        }
        assert_eq!(c[0], [214, 40, 40]);
    }

    #[test]
    fn signed_distances_inside_and_beside() {
        let s = square_with_hole();
        let n = s.frame.normal.into_inner();
        let on = s.frame.to_3d(&Point2::new(3.0, 2.5));
        assert!((signed_distance(&s, &(on + n * 0.02)) - 0.02).abs() < 1e-12);
        assert!((signed_distance(&s, &(on - n * 0.03)) + 0.03).abs() < 1e-12);
        // In the hole, 0.5 m from its edge and 0.04 m in front.
        let hole = s.frame.to_3d(&Point2::new(1.5, 1.5)) + n * 0.04;
        let d = signed_distance(&s, &hole);
        assert!(
            (d - (0.5f64.powi(2) + 0.04f64.powi(2)).sqrt()).abs() < 1e-12,
            "{d}"
        );
        let all = point_distances(&[on + n * 0.01, hole], &[s], &[vec![]]);
        assert!((all[0] - 0.01).abs() < 1e-6 && (all[1] as f64 - d).abs() < 1e-6);
    }

    #[test]
    fn ply_headers_carry_the_scalar_field_and_colours() {
        let dir = tempfile::tempdir().unwrap();
        let s = square_with_hole();
        let pts = vec![Point3::new(1.0, 0.02, 1.0), Point3::new(3.0, -0.01, 2.0)];
        let d = point_distances(&pts, std::slice::from_ref(&s), &[vec![0, 1]]);
        let p = dir.path().join("deviations.ply");
        write_deviations(&p, &pts, &d).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let header = &text[..text.find("end_header").unwrap()];
        assert!(header.contains("element vertex 2\n"), "{header}");
        assert!(header.contains("property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float scalar_distance\n"), "{header}");
        // 3 doubles + 3 bytes + 1 float per point after the header.
        let body = bytes.len() - (text.find("end_header\n").unwrap() + 11);
        assert_eq!(body, 2 * (24 + 3 + 4));
        // The wall faces -y: a point at y = +0.02 is 2 cm behind it.
        assert!(
            (d[0] + 0.02).abs() < 1e-6 && (d[1] - 0.01).abs() < 1e-6,
            "{d:?}"
        );
        let mut r = crate::report::tests::sample_report();
        r.surfaces.truncate(1);
        let q = dir.path().join("design_foul.ply");
        write_design_foul(&q, &r, &[s]).unwrap();
        let text = String::from_utf8_lossy(&std::fs::read(&q).unwrap()).into_owned();
        assert!(
            text.contains("element vertex 8\n") && text.contains("element face 8\n"),
            "{}",
            &text[..300]
        );
    }

    #[test]
    fn ramp_ends_and_middle() {
        assert_eq!(ramp(0.0), [0, 200, 0]);
        assert_eq!(ramp(1.0), [255, 0, 0]);
        assert_eq!(ramp(-0.2), [0, 0, 255]);
        assert_eq!(ramp(0.025), [255, 220, 0]);
    }
}
