//! The heat-map PLYs: `deviations.ply` (the registered scan with its signed distance to the
//! design as the scalar field `scalar_distance` and a colour ramp) and `design_foul.ply` (the
//! design surfaces triangulated, holes kept, coloured by verdict).

use super::{Report, Status, SurfaceReport};
use crate::design::Surface;
use crate::error::Result;
use crate::geom::{point_in_surface, Point2, Point3};
use crate::mesh::{Face, Mesh};
use std::path::Path;

/// The colour ramp saturates at this distance, metres.
pub const RAMP_M: f64 = 0.05;

/// Verdict colours shared by the PLY and the HTML.
pub fn status_rgb(s: &SurfaceReport) -> [u8; 3] {
    match (s.status, s.foul.unwrap_or(0)) {
        (Status::Ok, _) => [46, 158, 68],
        (Status::OutOfLimits, f) if f >= 2 => [214, 40, 40],
        (Status::OutOfLimits, _) => [240, 160, 0],
        (Status::Undecidable, _) => [123, 97, 201],
        (Status::NotFound, _) => [154, 154, 154],
        (Status::InsufficientCoverage, _) => [205, 205, 205],
        (Status::NotMeasurable, _) => [235, 235, 235],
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

/// Writes `deviations.ply`: x y z (double), red green blue, `scalar_distance` (float, metres),
/// from the distances of [`crate::measure::deviation::point_distances`].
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
            point_in_surface(rings, &centre).then_some([a as u32, b as u32, c as u32])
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
    use crate::measure::deviation::tests::square_with_hole;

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
    fn ply_headers_carry_the_scalar_field_and_colours() {
        let dir = tempfile::tempdir().unwrap();
        let s = square_with_hole();
        let pts = vec![Point3::new(1.0, 0.02, 1.0), Point3::new(3.0, -0.01, 2.0)];
        let d = vec![-0.02f32, 0.01];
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
