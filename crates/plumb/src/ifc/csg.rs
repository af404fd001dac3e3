//! Subtracting a convex polytope from a polygon soup: openings through walls, half-space clips.
//!
//! `A - C` for convex `C`: every face of A is split by C's planes and the parts outside C kept;
//! every face of C is split by the planes of A's faces it crosses, and the pieces inside A
//! (both sides of the piece are in A's material, tested by ray parity) are added reversed, as
//! reveal or cap faces. A face of A lying on a face of C is kept when their materials are on
//! opposite sides and removed when C covers it. The result is watertight up to T-junctions.

use super::geometry::Faces;
use crate::geom::{newell_normal, Aabb, Point3, Vector3};

/// A plane `n·x = d`; the convex solid lies where `n·x <= d` (n outward).
#[derive(Debug, Clone, Copy)]
pub struct Plane3 {
    /// Outward unit normal.
    pub n: Vector3<f64>,
    /// Offset.
    pub d: f64,
}

impl Plane3 {
    fn dist(&self, p: &Point3<f64>) -> f64 {
        self.n.dot(&p.coords) - self.d
    }
}

/// A bounded convex polytope: its planes and its faces.
#[derive(Debug, Clone)]
pub struct Convex {
    /// Bounding planes, outward.
    pub planes: Vec<Plane3>,
    /// Faces, counter-clockwise from outside.
    pub faces: Faces,
    /// Bounding box.
    pub bbox: Aabb,
}

/// The six planes of a box.
pub fn box_planes(b: &Aabb) -> Vec<Plane3> {
    let mut out = Vec::new();
    for k in 0..3 {
        let mut n = Vector3::zeros();
        n[k] = 1.0;
        out.push(Plane3 { n, d: b.max[k] });
        out.push(Plane3 {
            n: -n,
            d: -b.min[k],
        });
    }
    out
}

impl Convex {
    /// The polytope bounded by `planes` (which must bound it); `None` when empty.
    pub fn from_planes(planes: Vec<Plane3>) -> Option<Convex> {
        let mut faces = Faces::new();
        // Large enough to hold the polytope (bounded by its planes), small enough for precision.
        let size = 4.0 * planes.iter().map(|p| p.d.abs()).fold(0.0, f64::max) + 1.0;
        for (i, p) in planes.iter().enumerate() {
            let mut poly = big_square(p, size);
            for (j, q) in planes.iter().enumerate() {
                if i != j {
                    poly = split(&poly, q, 1e-9).1;
                    if poly.len() < 3 {
                        break;
                    }
                }
            }
            if poly.len() >= 3 && newell_normal(&poly).norm() > 1e-12 {
                faces.push(poly);
            }
        }
        if faces.len() < 4 {
            return None;
        }
        let bbox = Aabb::from_points(faces.iter().flatten());
        Some(Convex {
            planes,
            faces,
            bbox,
        })
    }

    /// The polytope whose boundary is `faces`, when it is convex.
    pub fn from_faces(faces: &Faces) -> Option<Convex> {
        let pts: Vec<Point3<f64>> = faces.iter().flatten().copied().collect();
        let bbox = Aabb::from_points(&pts);
        if bbox.is_empty() {
            return None;
        }
        let tol = 1e-7 * bbox.size().norm().max(1e-9);
        let mut planes: Vec<Plane3> = Vec::new();
        for f in faces {
            let nr = newell_normal(f);
            let len = nr.norm();
            if len < 1e-12 {
                continue;
            }
            let n = nr / len;
            let c = f.iter().map(|p| p.coords).sum::<Vector3<f64>>() / f.len() as f64;
            let p = Plane3 { n, d: n.dot(&c) };
            if pts.iter().any(|q| p.dist(q) > tol * 10.0) {
                return None;
            }
            if !planes
                .iter()
                .any(|q| q.n.dot(&p.n) > 1.0 - 1e-9 && (q.d - p.d).abs() < tol)
            {
                planes.push(p);
            }
        }
        if planes.len() < 4 {
            return None;
        }
        Convex::from_planes(planes)
    }
}

/// A square on plane `p` large enough to hold any solid of this model (clipped afterwards).
fn big_square(p: &Plane3, s: f64) -> Vec<Point3<f64>> {
    let n = p.n;
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = n.cross(&a).normalize();
    let v = n.cross(&u);
    let o = Point3::from(n * p.d);
    vec![
        o - u * s - v * s,
        o + u * s - v * s,
        o + u * s + v * s,
        o - u * s + v * s,
    ]
}

/// Splits a convex polygon by a plane: (part in front `dist > 0`, part behind). Vertices
/// within `eps` of the plane belong to both.
fn split(poly: &[Point3<f64>], p: &Plane3, eps: f64) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
    let d: Vec<f64> = poly
        .iter()
        .map(|q| {
            let x = p.dist(q);
            if x.abs() <= eps {
                0.0
            } else {
                x
            }
        })
        .collect();
    let (mut front, mut back) = (Vec::new(), Vec::new());
    let n = poly.len();
    for i in 0..n {
        let j = (i + 1) % n;
        let (a, b) = (poly[i], poly[j]);
        let (da, db) = (d[i], d[j]);
        if da >= 0.0 {
            front.push(a);
        }
        if da <= 0.0 {
            back.push(a);
        }
        if (da > 0.0 && db < 0.0) || (da < 0.0 && db > 0.0) {
            let t = da / (da - db);
            let m = a + (b - a) * t;
            front.push(m);
            back.push(m);
        }
    }
    let clean = |v: Vec<Point3<f64>>| if v.len() >= 3 { v } else { Vec::new() };
    (clean(front), clean(back))
}

fn is_convex(poly: &[Point3<f64>]) -> bool {
    let n = newell_normal(poly);
    let k = poly.len();
    (0..k).all(|i| {
        let (a, b, c) = (poly[i], poly[(i + 1) % k], poly[(i + 2) % k]);
        (b - a).cross(&(c - b)).dot(&n) >= -1e-12 * n.norm()
    })
}

/// Convex pieces of a planar face (ear-clipped when it is not convex).
fn convex_faces(f: &[Point3<f64>]) -> Faces {
    if f.len() <= 3 || is_convex(f) {
        return vec![f.to_vec()];
    }
    let mesh = crate::mesh::Mesh {
        positions: f.to_vec(),
        faces: vec![crate::mesh::Face {
            vertices: (0..f.len() as u32).collect(),
            group: 0,
        }],
        groups: vec![String::new()],
    };
    let tri = crate::mesh::triangulate_face(&mesh, &mesh.faces[0]);
    tri.iter()
        .filter_map(|t| {
            let p: Vec<Point3<f64>> = t
                .iter()
                .filter_map(|&k| f.get(k as usize).copied())
                .collect();
            (p.len() == 3).then_some(p)
        })
        .collect()
}

/// Point-in-solid by ray parity along three skew directions (majority), for a closed soup.
fn inside(faces: &Faces, normals: &[Vector3<f64>], p: &Point3<f64>) -> bool {
    let dirs = [
        Vector3::new(0.5773, 0.5774, 0.5775),
        Vector3::new(-0.6125, 0.3017, 0.7306),
        Vector3::new(0.2311, -0.8519, 0.4699),
    ];
    let votes = dirs
        .iter()
        .filter(|d| {
            let mut hits = 0usize;
            for (f, n) in faces.iter().zip(normals) {
                if ray_hits(f, n, p, d) {
                    hits += 1;
                }
            }
            hits % 2 == 1
        })
        .count();
    votes >= 2
}

fn ray_hits(f: &[Point3<f64>], n: &Vector3<f64>, p: &Point3<f64>, d: &Vector3<f64>) -> bool {
    let Some(&o) = f.first() else { return false };
    let den = n.dot(d);
    if den.abs() < 1e-12 {
        return false;
    }
    let t = n.dot(&(o - p)) / den;
    if t <= 0.0 {
        return false;
    }
    let q = p + d * t;
    // Crossing-number test in the face plane, dropping the dominant normal axis.
    let k = n.iamax();
    let (a, b) = match k {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    let mut c = false;
    let m = f.len();
    for i in 0..m {
        let (u, v) = (f[i], f[(i + 1) % m]);
        if (u[b] > q[b]) != (v[b] > q[b]) {
            let x = u[a] + (q[b] - u[b]) / (v[b] - u[b]) * (v[a] - u[a]);
            if q[a] < x {
                c = !c;
            }
        }
    }
    c
}

/// `a - c`.
pub fn subtract(a: &Faces, c: &Convex) -> Faces {
    let abox = Aabb::from_points(a.iter().flatten());
    if abox.is_empty() || !abox.intersects(&c.bbox) {
        return a.clone();
    }
    let scale = abox.size().norm().max(1e-9);
    let eps = 1e-9 * scale.max(1.0);
    let (mut out, mut touched) = parts_outside(a, c, eps);
    // Faces of C inside A become A's new boundary (reversed).
    let normals = unit_normals(a);
    let aplanes = planes_near(a, &normals, c, eps);
    let probe = 1e-6 * scale;
    let caps = caps_inside(a, &normals, &aplanes, c, &abox, eps, probe);
    touched |= !caps.is_empty();
    out.extend(caps);
    if !touched {
        return a.clone();
    }
    out.retain(|f| f.len() >= 3 && newell_normal(f).norm() > 1e-14 * scale * scale);
    out
}

/// The parts of A's faces outside C, and whether any face reached into C.
fn parts_outside(a: &Faces, c: &Convex, eps: f64) -> (Faces, bool) {
    let mut out = Faces::new();
    let mut touched = false;
    for f in a {
        let fb = Aabb::from_points(f);
        if !fb.inflated(eps).intersects(&c.bbox) {
            out.push(f.clone());
            continue;
        }
        let fnrm = newell_normal(f);
        for piece in convex_faces(f) {
            let mut rem = piece;
            for p in &c.planes {
                let dists: Vec<f64> = rem.iter().map(|q| p.dist(q)).collect();
                if dists.iter().all(|x| x.abs() <= eps * 10.0) {
                    // Coplanar: kept when the materials are on opposite sides.
                    if fnrm.dot(&p.n) < 0.0 {
                        out.push(rem);
                        rem = Vec::new();
                        break;
                    }
                    continue;
                }
                let (front, back) = split(&rem, p, eps);
                if !front.is_empty() {
                    out.push(front);
                }
                rem = back;
                if rem.is_empty() {
                    break;
                }
            }
            if !rem.is_empty() {
                touched = true;
            }
        }
    }
    (out, touched)
}

/// Each face's unit normal (zero for a degenerate face).
fn unit_normals(a: &Faces) -> Vec<Vector3<f64>> {
    a.iter()
        .map(|f| {
            let n = newell_normal(f);
            let l = n.norm();
            if l > 0.0 {
                n / l
            } else {
                n
            }
        })
        .collect()
}

/// The distinct planes of A's faces that come near C: where C's faces are cut so that each
/// piece lies wholly inside or outside A.
fn planes_near(a: &Faces, normals: &[Vector3<f64>], c: &Convex, eps: f64) -> Vec<Plane3> {
    let mut aplanes: Vec<Plane3> = Vec::new();
    for (f, n) in a.iter().zip(normals) {
        if n.norm() < 0.5 || !Aabb::from_points(f).inflated(eps).intersects(&c.bbox) {
            continue;
        }
        let p = Plane3 {
            n: *n,
            d: n.dot(&f[0].coords),
        };
        if !aplanes.iter().any(|q| {
            (q.n.dot(&p.n).abs() > 1.0 - 1e-12)
                && (q.d * q.n.dot(&p.n).signum() - p.d).abs() < eps * 10.0
        }) {
            aplanes.push(p);
        }
    }
    aplanes
}

/// The pieces of C's faces inside A (probed `probe` to both sides), reversed to face out of
/// the difference.
fn caps_inside(
    a: &Faces,
    normals: &[Vector3<f64>],
    aplanes: &[Plane3],
    c: &Convex,
    abox: &Aabb,
    eps: f64,
    probe: f64,
) -> Faces {
    let mut caps = Faces::new();
    for cf in &c.faces {
        let cn = newell_normal(cf);
        let l = cn.norm();
        if l < 1e-15 {
            continue;
        }
        let cn = cn / l;
        let mut pieces = vec![clip_to_box(cf, &abox.inflated(eps * 10.0))];
        pieces.retain(|p| p.len() >= 3);
        if pieces.is_empty() {
            continue;
        }
        for ap in aplanes {
            if ap.n.dot(&cn).abs() > 1.0 - 1e-9 {
                continue;
            }
            let mut next = Vec::new();
            for p in pieces {
                let (f, b) = split(&p, ap, eps);
                if !f.is_empty() && !b.is_empty() {
                    next.push(f);
                    next.push(b);
                } else {
                    next.push(p);
                }
            }
            pieces = next;
            if pieces.len() > 4096 {
                break;
            }
        }
        for p in pieces {
            let ctr =
                Point3::from(p.iter().map(|q| q.coords).sum::<Vector3<f64>>() / p.len() as f64);
            if inside(a, normals, &(ctr + cn * probe)) && inside(a, normals, &(ctr - cn * probe)) {
                let mut r = p;
                r.reverse();
                caps.push(r);
            }
        }
    }
    caps
}

fn clip_to_box(f: &[Point3<f64>], b: &Aabb) -> Vec<Point3<f64>> {
    let mut p = f.to_vec();
    for pl in box_planes(b) {
        p = split(&p, &pl, 0.0).1;
        if p.is_empty() {
            break;
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::polygon_area;

    fn cuboid(min: [f64; 3], max: [f64; 3]) -> Faces {
        Convex::from_planes(box_planes(&Aabb {
            min: Point3::from(min),
            max: Point3::from(max),
        }))
        .unwrap()
        .faces
    }

    fn area(f: &Faces) -> f64 {
        f.iter().map(|p| polygon_area(p)).sum()
    }

    #[test]
    fn opening_through_a_wall_adds_reveals() {
        // 4 x 0.2 x 3 wall, 1 x 1 window opening through it (opening deeper than the wall).
        let wall = cuboid([0.0, 0.0, 0.0], [4.0, 0.2, 3.0]);
        let hole = Convex::from_faces(&cuboid([1.0, -0.1, 1.0], [2.0, 0.3, 2.0])).unwrap();
        let cut = subtract(&wall, &hole);
        let before = area(&wall);
        let want = before - 2.0 * 1.0 + 4.0 * 1.0 * 0.2;
        assert!((area(&cut) - want).abs() < 1e-9, "{} vs {want}", area(&cut));
        // The reveals face into the opening: the bottom reveal at z = 1 points up.
        let reveal = cut
            .iter()
            .find(|f| f.iter().all(|p| (p.z - 1.0).abs() < 1e-12) && polygon_area(f) > 0.1)
            .unwrap();
        assert!(newell_normal(reveal).z > 0.0);
    }

    #[test]
    fn flush_opening_removes_the_wall_faces() {
        let wall = cuboid([0.0, 0.0, 0.0], [4.0, 0.2, 3.0]);
        let hole = Convex::from_faces(&cuboid([1.0, 0.0, 1.0], [2.0, 0.2, 2.0])).unwrap();
        let cut = subtract(&wall, &hole);
        let want = area(&wall) - 2.0 + 0.8;
        assert!((area(&cut) - want).abs() < 1e-9, "{} vs {want}", area(&cut));
    }

    #[test]
    fn disjoint_cutter_changes_nothing() {
        let wall = cuboid([0.0, 0.0, 0.0], [4.0, 0.2, 3.0]);
        let far = Convex::from_faces(&cuboid([10.0, 0.0, 0.0], [11.0, 1.0, 1.0])).unwrap();
        assert_eq!(subtract(&wall, &far).len(), wall.len());
    }

    #[test]
    fn non_convex_faces_are_not_accepted_as_cutters() {
        let mut l = cuboid([0.0, 0.0, 0.0], [2.0, 1.0, 1.0]);
        l.extend(cuboid([0.0, 1.0, 0.0], [1.0, 2.0, 1.0]));
        assert!(Convex::from_faces(&l).is_none());
    }
}
