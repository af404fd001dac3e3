//! Zone meshes: a point is in a room by ray parity against its closed mesh, and exterior
//! outside (or near) the envelope mesh.

use super::FRONT_OFFSET;
use crate::design::{Zone, ZoneKind};
use crate::geom::{Aabb, Point3, Vector3};
use crate::mesh::{triangulate_face, Mesh};
use crate::spatial::BoxTree;

/// Triangles of a zone mesh around a local origin (georeferenced zone files keep precision).
pub(super) struct TriMesh {
    tris: Vec<[Point3<f64>; 3]>,
    bbox: Aabb,
}

impl TriMesh {
    pub(super) fn new(m: &Mesh, origin: &Vector3<f64>) -> TriMesh {
        let mut tris = Vec::new();
        for f in &m.faces {
            if f.vertices.iter().any(|&i| i as usize >= m.positions.len()) {
                continue;
            }
            for t in triangulate_face(m, f) {
                tris.push(t.map(|i| m.positions[i as usize] - origin));
            }
        }
        let bbox = Aabb::from_points(tris.iter().flatten());
        TriMesh { tris, bbox }
    }

    /// Inside by ray parity, majority of three skew directions (robust to rays grazing edges).
    pub(super) fn contains(&self, p: &Point3<f64>) -> bool {
        if self.bbox.is_empty() || !self.bbox.contains(p) {
            return false;
        }
        let dirs = [
            Vector3::new(0.57, 0.41, 0.71),
            Vector3::new(-0.6, 0.5291, -0.6),
            Vector3::new(0.2673, -0.8018, 0.5345),
        ];
        let odd = dirs
            .iter()
            .filter(|d| self.tris.iter().filter(|t| ray_hits(p, d, t)).count() % 2 == 1)
            .count();
        odd >= 2
    }

    pub(super) fn distance(&self, p: &Point3<f64>) -> f64 {
        self.tris
            .iter()
            .map(|t| (closest_on_triangle(p, t) - p).norm())
            .fold(f64::INFINITY, f64::min)
    }
}

/// Möller-Trumbore ray/triangle test, ray origin `o`, direction `d`, hits at t > 0.
fn ray_hits(o: &Point3<f64>, d: &Vector3<f64>, t: &[Point3<f64>; 3]) -> bool {
    let e1 = t[1] - t[0];
    let e2 = t[2] - t[0];
    let p = d.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-14 {
        return false;
    }
    let s = o - t[0];
    let u = s.dot(&p) / det;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = s.cross(&e1);
    let v = d.dot(&q) / det;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    e2.dot(&q) / det > 0.0
}

/// Closest point of a triangle to `p` (Ericson, Real-Time Collision Detection 5.1.5).
fn closest_on_triangle(p: &Point3<f64>, t: &[Point3<f64>; 3]) -> Point3<f64> {
    let (a, b, c) = (t[0], t[1], t[2]);
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom.abs() < 1e-300 {
        return a;
    }
    a + ab * (vb / denom) + ac * (vc / denom)
}

pub(super) struct MeshZones {
    origin: Vector3<f64>,
    meshes: Vec<(ZoneKind, TriMesh)>,
    /// The meshes' bboxes, so a point tests only the rooms whose box holds it.
    tree: BoxTree,
}

impl MeshZones {
    pub(super) fn new(zones: &[Zone]) -> MeshZones {
        let mut all = Aabb::empty();
        for z in zones.iter().filter_map(|z| z.mesh.as_ref()) {
            let b = z.bbox();
            if !b.is_empty() {
                all = all.union(&b);
            }
        }
        let origin = if all.is_empty() {
            Vector3::zeros()
        } else {
            all.min.coords
        };
        let meshes = zones
            .iter()
            .map(|z| {
                (
                    z.kind,
                    z.mesh
                        .as_ref()
                        .map(|m| TriMesh::new(m, &origin))
                        .unwrap_or(TriMesh {
                            tris: Vec::new(),
                            bbox: Aabb::empty(),
                        }),
                )
            })
            .collect::<Vec<_>>();
        let tree = BoxTree::new(meshes.iter().map(|(_, m)| m.bbox).collect());
        MeshZones {
            origin,
            meshes,
            tree,
        }
    }

    pub(super) fn classify(&self, p: &Point3<f64>, _n: &Vector3<f64>) -> Option<usize> {
        let q = p - self.origin;
        // `contains` is false outside a mesh's bbox, so the first room holding the point is the
        // first (lowest index) among those whose box holds it.
        let room = self
            .tree
            .overlapping(&Aabb { min: q, max: q })
            .into_iter()
            .find(|&i| {
                self.meshes
                    .get(i)
                    .is_some_and(|(k, m)| *k == ZoneKind::Interior && m.contains(&q))
            });
        room.or_else(|| {
            self.meshes.iter().position(|(k, m)| {
                *k == ZoneKind::Exterior
                    && !m.tris.is_empty()
                    && (!m.contains(&q) || m.distance(&q) <= FRONT_OFFSET + 1e-3)
            })
        })
    }
}
