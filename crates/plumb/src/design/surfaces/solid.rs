//! An element's geometry in local (origin-shifted) coordinates: its faces, their triangles,
//! whether the mesh is closed, and a box tree over its faces when there are many.

use crate::geom::{Aabb, Point3, Vector3};
use crate::mesh::{triangulate_face, Mesh};
use crate::spatial::BoxTree;
use std::collections::HashMap;

/// Below this many faces (triangles for a closed solid, polygons for an open one) a solid is
/// scanned whole: building and walking a tree costs more than testing a few faces.
const TREE_MIN_FACES: usize = 32;

/// An element's geometry in local (origin-shifted) coordinates.
pub(super) struct Solid {
    pub(super) polys: Vec<Vec<Point3<f64>>>,
    pub(super) tris: Vec<[Point3<f64>; 3]>,
    pub(super) bbox: Aabb,
    pub(super) closed: bool,
    /// Over `tris` (closed solids) or `polys` (open ones), when there are many.
    pub(super) faces_tree: Option<BoxTree>,
}

pub(super) fn solid_of(mesh: &Mesh, origin: &Vector3<f64>) -> Solid {
    let mut polys = Vec::with_capacity(mesh.faces.len());
    let mut tris = Vec::new();
    let mut bbox = Aabb::empty();
    for f in &mesh.faces {
        let pts: Option<Vec<Point3<f64>>> = f
            .vertices
            .iter()
            .map(|&i| mesh.positions.get(i as usize).map(|p| p - origin))
            .collect();
        let Some(pts) = pts else { continue };
        if pts.len() < 3 {
            continue;
        }
        for p in &pts {
            bbox.extend(p);
        }
        if f.vertices
            .iter()
            .all(|&i| (i as usize) < mesh.positions.len())
        {
            for t in triangulate_face(mesh, f) {
                let idx = t.map(|i| i as usize);
                if idx.iter().all(|&i| i < mesh.positions.len()) {
                    tris.push(idx.map(|i| mesh.positions[i] - origin));
                }
            }
        }
        polys.push(pts);
    }
    let closed = is_closed(&polys);
    let faces_tree = if closed && tris.len() >= TREE_MIN_FACES {
        Some(BoxTree::new(
            tris.iter().map(|t| Aabb::from_points(t.iter())).collect(),
        ))
    } else if !closed && polys.len() >= TREE_MIN_FACES {
        Some(BoxTree::new(
            polys.iter().map(|p| Aabb::from_points(p.iter())).collect(),
        ))
    } else {
        None
    };
    Solid {
        polys,
        tris,
        bbox,
        closed,
        faces_tree,
    }
}

/// Closed when every welded edge is used an even number of times, or, failing that (T-junctions
/// break edge matching), when the faces' area vectors cancel, as they do for any closed surface.
fn is_closed(polys: &[Vec<Point3<f64>>]) -> bool {
    if polys.is_empty() {
        return false;
    }
    let key = |p: &Point3<f64>| {
        [
            (p.x * 1e5).round() as i64,
            (p.y * 1e5).round() as i64,
            (p.z * 1e5).round() as i64,
        ]
    };
    let mut edges: HashMap<([i64; 3], [i64; 3]), u32> = HashMap::new();
    let mut sum = Vector3::zeros();
    let mut total = 0.0;
    for poly in polys {
        let n = crate::geom::newell_normal(poly);
        sum += n;
        total += n.norm();
        for i in 0..poly.len() {
            let (a, b) = (key(&poly[i]), key(&poly[(i + 1) % poly.len()]));
            if a == b {
                continue;
            }
            let k = if a < b { (a, b) } else { (b, a) };
            *edges.entry(k).or_insert(0) += 1;
        }
    }
    edges.values().all(|&c| c % 2 == 0) || sum.norm() < 1e-6 * total.max(1e-12)
}
