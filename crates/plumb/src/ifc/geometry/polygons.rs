//! Planar polygon work: triangulating rings with holes, extruding them, and splitting faces
//! into convex pieces.

use super::{unit, Faces};
use crate::geom::{Point2, Point3, Vector3};
use geo::TriangulateEarcut;

pub(super) fn signed_area2(r: &[Point2<f64>]) -> f64 {
    let n = r.len();
    (0..n)
        .map(|i| {
            let (p, q) = (r[i], r[(i + 1) % n]);
            p.x * q.y - q.x * p.y
        })
        .sum::<f64>()
        / 2.0
}

/// Triangulates a polygon with holes in 2D: triangles as index triples into the concatenated
/// rings.
fn triangulate2(rings: &[Vec<Point2<f64>>]) -> Vec<[usize; 3]> {
    let Some(outer) = rings.first() else {
        return Vec::new();
    };
    if rings
        .iter()
        .flatten()
        .any(|p| !p.x.is_finite() || !p.y.is_finite())
    {
        return Vec::new();
    }
    let ls = |r: &Vec<Point2<f64>>| {
        geo::LineString::from(r.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>())
    };
    let poly = geo::Polygon::new(ls(outer), rings.iter().skip(1).map(ls).collect());
    let raw = poly.earcut_triangles_raw();
    let coords: Vec<Point2<f64>> = raw
        .vertices
        .chunks(2)
        .map(|c| Point2::new(c[0], c.get(1).copied().unwrap_or(0.0)))
        .collect();
    // Map earcut's vertices back to ring indices (it may add closing duplicates).
    let all: Vec<Point2<f64>> = rings.iter().flatten().copied().collect();
    let find = |p: &Point2<f64>| all.iter().position(|q| (q - p).norm() < 1e-12);
    let map: Vec<Option<usize>> = coords.iter().map(find).collect();
    raw.triangle_indices
        .chunks(3)
        .filter_map(|t| {
            let a = map.get(*t.first()?).copied().flatten()?;
            let b = map.get(*t.get(1)?).copied().flatten()?;
            let c = map.get(*t.get(2)?).copied().flatten()?;
            Some([a, b, c])
        })
        .collect()
}

/// Extrudes closed rings (outer CCW, holes CW) by vector `d`: caps and side quads, outward.
pub fn extrude(rings: &[Vec<Point2<f64>>], d: Vector3<f64>) -> Faces {
    let mut out = Faces::new();
    let lift = |p: &Point2<f64>, top: bool| {
        let b = Point3::new(p.x, p.y, 0.0);
        if top {
            b + d
        } else {
            b
        }
    };
    let flip = d.z < 0.0;
    let push = |mut f: Vec<Point3<f64>>, out: &mut Faces| {
        if flip {
            f.reverse();
        }
        out.push(f);
    };
    for r in rings {
        let n = r.len();
        for i in 0..n {
            let (a, b) = (&r[i], &r[(i + 1) % n]);
            push(
                vec![lift(a, false), lift(b, false), lift(b, true), lift(a, true)],
                &mut out,
            );
        }
    }
    if rings.len() == 1 {
        let r = &rings[0];
        push(r.iter().rev().map(|p| lift(p, false)).collect(), &mut out);
        push(r.iter().map(|p| lift(p, true)).collect(), &mut out);
    } else {
        let all: Vec<Point2<f64>> = rings.iter().flatten().copied().collect();
        for t in triangulate2(rings) {
            let [a, b, c] = t.map(|k| all[k]);
            let ccw = (b - a).perp(&(c - a)) > 0.0;
            let (b, c) = if ccw { (b, c) } else { (c, b) };
            push(
                vec![lift(&a, true), lift(&b, true), lift(&c, true)],
                &mut out,
            );
            push(
                vec![lift(&a, false), lift(&c, false), lift(&b, false)],
                &mut out,
            );
        }
    }
    out
}

/// A planar face with holes as simple polygons: itself when it has none, else triangles.
pub fn face_with_holes(outer: Vec<Point3<f64>>, holes: Vec<Vec<Point3<f64>>>) -> Faces {
    if outer.len() < 3 {
        return Vec::new();
    }
    if holes.is_empty() {
        return vec![outer];
    }
    let Some(n) = unit(crate::geom::newell_normal(&outer)) else {
        return Vec::new();
    };
    let u = unit(
        if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        }
        .cross(&n),
    )
    .unwrap_or(Vector3::x());
    let v = n.cross(&u);
    let o = outer[0];
    let to2 = |p: &Point3<f64>| Point2::new((p - o).dot(&u), (p - o).dot(&v));
    let mut rings: Vec<Vec<Point2<f64>>> = vec![outer.iter().map(to2).collect()];
    rings.extend(
        holes
            .iter()
            .filter(|h| h.len() >= 3)
            .map(|h| h.iter().map(to2).collect()),
    );
    let all3: Vec<Point3<f64>> = std::iter::once(&outer)
        .chain(holes.iter().filter(|h| h.len() >= 3))
        .flatten()
        .copied()
        .collect();
    triangulate2(&rings)
        .into_iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| all3[k]);
            if (b - a).cross(&(c - a)).dot(&n) >= 0.0 {
                vec![a, b, c]
            } else {
                vec![a, c, b]
            }
        })
        .collect()
}

/// Convex pieces of a simple polygon: itself when convex, else its triangles.
pub(super) fn convex_pieces(ring: &[Point2<f64>]) -> Vec<Vec<Point2<f64>>> {
    let mut r: Vec<Point2<f64>> = ring.to_vec();
    while r.len() > 1
        && r.first()
            .zip(r.last())
            .is_some_and(|(a, b)| (a - b).norm() < 1e-9)
    {
        r.pop();
    }
    if r.len() < 3 {
        return Vec::new();
    }
    if signed_area2(&r) < 0.0 {
        r.reverse();
    }
    let n = r.len();
    let convex =
        (0..n).all(|i| (r[(i + 1) % n] - r[i]).perp(&(r[(i + 2) % n] - r[(i + 1) % n])) >= -1e-12);
    if convex {
        return vec![r];
    }
    triangulate2(std::slice::from_ref(&r))
        .into_iter()
        .map(|t| {
            let mut p = t.map(|k| r[k]).to_vec();
            if signed_area2(&p) < 0.0 {
                p.reverse();
            }
            p
        })
        .collect()
}
