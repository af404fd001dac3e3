//! What other elements hide of a plane region: the section of each closed solid that reaches
//! it (ray parity, see the module docs), or the contact faces of an open one.

use super::planes::{ccw_polygon, ring_signed_area, PlaneRegion};
use super::solid::Solid;
use super::SurfaceOptions;
use crate::geom::Point3;
use crate::spatial::{max_dot, min_dot, BoxTree};
use geo::algorithm::bool_ops::FillRule;
use geo::{BooleanOps, Coord, LineString, MultiPolygon, Polygon};

/// A face is skipped by a tree search only when its box misses the searched region by more than
/// this, m: far above the rounding of the projections (about 1e-12 m at 1 km from the origin),
/// so a skipped face is one the full scan would have rejected too.
const SKIP_MARGIN: f64 = 1e-6;

/// `tree` indexes the solids' bboxes; the solids reaching the region are cut in index order.
pub(super) fn subtract_hidden(
    reg: &PlaneRegion,
    own: usize,
    solids: &[Solid],
    tree: &BoxTree,
    opts: &SurfaceOptions,
) -> MultiPolygon<f64> {
    let reach = reg.bbox.inflated(2.0 * opts.hide_eps + opts.coplanar_dist);
    let rect = region_rect(&reg.region, 0.01);
    let mut visible = reg.region.clone();
    for j in tree.overlapping(&reach) {
        let Some(other) = solids.get(j) else { continue };
        if j == own || other.bbox.is_empty() || visible.0.is_empty() {
            continue;
        }
        let hidden = if other.closed {
            section(other, reg, opts.hide_eps, rect)
        } else {
            contact_faces(other, reg, opts)
        };
        if !hidden.0.is_empty() {
            visible = visible.difference(&hidden);
        }
    }
    visible
}

type Rect = [f64; 4];

fn region_rect(mp: &MultiPolygon<f64>, pad: f64) -> Rect {
    let mut r = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in &mp.0 {
        for c in p.exterior().0.iter() {
            r = [r[0].min(c.x), r[1].min(c.y), r[2].max(c.x), r[3].max(c.y)];
        }
    }
    [r[0] - pad, r[1] - pad, r[2] + pad, r[3] + pad]
}

/// Section of a closed solid by the region's plane moved `eps` outward (ray-parity construction,
/// see the module docs), clipped to `rect`.
fn section(solid: &Solid, reg: &PlaneRegion, eps: f64, rect: Rect) -> MultiPolygon<f64> {
    let n = reg.frame.normal;
    let off = reg.offset + eps;
    let mut polys = Vec::new();
    let candidates: Vec<usize> = match &solid.faces_tree {
        Some(tree) => {
            let f = &reg.frame;
            let (nv, uv, vv) = (n.into_inner(), f.u.into_inner(), f.v.into_inner());
            let (nn, uu, vvv) = ([nv.x, nv.y, nv.z], [uv.x, uv.y, uv.z], [vv.x, vv.y, vv.z]);
            let (u0, v0) = (uv.dot(&f.origin.coords), vv.dot(&f.origin.coords));
            // A triangle wholly behind the plane, or whose projection is wholly off one side
            // of `rect`, gives nothing below: skip the boxes that are.
            tree.query(|b| {
                max_dot(b, &nn) >= off - SKIP_MARGIN
                    && max_dot(b, &uu) - u0 >= rect[0] - SKIP_MARGIN
                    && min_dot(b, &uu) - u0 <= rect[2] + SKIP_MARGIN
                    && max_dot(b, &vvv) - v0 >= rect[1] - SKIP_MARGIN
                    && min_dot(b, &vvv) - v0 <= rect[3] + SKIP_MARGIN
            })
        }
        None => (0..solid.tris.len()).collect(),
    };
    for t in candidates.iter().filter_map(|&i| solid.tris.get(i)) {
        let d = t.map(|p| n.dot(&p.coords) - off);
        if d.iter().all(|&x| x < 0.0) {
            continue;
        }
        let clipped = clip_beyond(t, &d);
        let pts2: Vec<[f64; 2]> = clipped
            .iter()
            .map(|p| {
                let q = reg.frame.to_2d(p);
                [q.x, q.y]
            })
            .collect();
        let pts2 = clip_rect(&pts2, rect);
        if pts2.len() < 3 {
            continue;
        }
        let ring: Vec<Coord<f64>> = pts2.iter().map(|&[x, y]| Coord { x, y }).collect();
        if ring_signed_area(&ring).abs() < 1e-14 {
            continue;
        }
        polys.push(Polygon::new(LineString::new(ring), vec![]));
    }
    if polys.is_empty() {
        return MultiPolygon::new(vec![]);
    }
    MultiPolygon::new(polys).union_with_fill_rule(&MultiPolygon::new(vec![]), FillRule::EvenOdd)
}

/// The part of a triangle with signed distance >= 0. Edge intersections are computed from the
/// endpoints in a canonical order so that neighbouring triangles get bit-identical points.
fn clip_beyond(t: &[Point3<f64>; 3], d: &[f64; 3]) -> Vec<Point3<f64>> {
    let mut out = Vec::with_capacity(4);
    for i in 0..3 {
        let j = (i + 1) % 3;
        if d[i] >= 0.0 {
            out.push(t[i]);
        }
        if (d[i] >= 0.0) != (d[j] >= 0.0) {
            let (a, b, da, db) = if lex_less(&t[i], &t[j]) {
                (t[i], t[j], d[i], d[j])
            } else {
                (t[j], t[i], d[j], d[i])
            };
            let s = da / (da - db);
            out.push(a + (b - a) * s);
        }
    }
    out
}

fn lex_less(a: &Point3<f64>, b: &Point3<f64>) -> bool {
    (a.x, a.y, a.z) < (b.x, b.y, b.z)
}

/// Sutherland-Hodgman clipping of a polygon to an axis-aligned rectangle.
fn clip_rect(poly: &[[f64; 2]], r: Rect) -> Vec<[f64; 2]> {
    let mut cur = poly.to_vec();
    // (axis, bound, keep-greater)
    for (axis, bound, ge) in [
        (0, r[0], true),
        (1, r[1], true),
        (0, r[2], false),
        (1, r[3], false),
    ] {
        if cur.is_empty() {
            break;
        }
        let inside = |p: &[f64; 2]| {
            if ge {
                p[axis] >= bound
            } else {
                p[axis] <= bound
            }
        };
        let mut next = Vec::with_capacity(cur.len() + 2);
        for i in 0..cur.len() {
            let (a, b) = (cur[i], cur[(i + 1) % cur.len()]);
            if inside(&a) {
                next.push(a);
            }
            if inside(&a) != inside(&b) {
                let s = (bound - a[axis]) / (b[axis] - a[axis]);
                let mut p = [a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s];
                p[axis] = bound;
                next.push(p);
            }
        }
        cur = next;
    }
    cur
}

/// Fallback for open meshes: the other element's faces that lie within `hide_eps` of the plane
/// and face it.
fn contact_faces(solid: &Solid, reg: &PlaneRegion, opts: &SurfaceOptions) -> MultiPolygon<f64> {
    let n = reg.frame.normal;
    let tol = opts.hide_eps + opts.coplanar_dist;
    let candidates: Vec<usize> = match &solid.faces_tree {
        Some(tree) => {
            let nn = [n.x, n.y, n.z];
            // Only faces whose box meets the slab within `tol` of the plane can qualify.
            tree.query(|b| {
                min_dot(b, &nn) <= reg.offset + tol + SKIP_MARGIN
                    && max_dot(b, &nn) >= reg.offset - tol - SKIP_MARGIN
            })
        }
        None => (0..solid.polys.len()).collect(),
    };
    let polys: Vec<Polygon<f64>> = candidates
        .iter()
        .filter_map(|&i| solid.polys.get(i))
        .filter(|p| {
            let fn_ = crate::geom::newell_normal(p);
            fn_.dot(&n) < 0.0
                && p.iter()
                    .all(|q| (n.dot(&q.coords) - reg.offset).abs() <= tol)
        })
        .map(|p| ccw_polygon(&reg.frame, p))
        .collect();
    if polys.is_empty() {
        return MultiPolygon::new(vec![]);
    }
    geo::unary_union(&polys)
}
