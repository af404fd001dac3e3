//! Ray casting against the design's triangles: the laser's first return.
//!
//! parry3d-f64's `TriMesh` and its BVH do the casting: measured against `bvh` and `obvhs` on the
//! FZK-Haus and Duplex IFCs (`benches/raycast.rs`, README "Dependencies"), it is f64 end to end,
//! gives the triangle, distance and normal in one call, agrees with brute force on every ray
//! and casts 3.6–4.4 M rays/s on two cores. Its answer does not depend on the thread count.

use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::TriMesh;
use plumb::geom::{Point3, Vector3};

/// A first return.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray, metres.
    pub dist: f64,
    /// What the triangle belongs to (an element index, or a source code such as the ground's).
    pub owner: u32,
    /// The triangle's index in the scene.
    pub triangle: u32,
}

/// The triangles a laser can hit, each with its owner.
pub struct Scene {
    mesh: Option<TriMesh>,
    owner: Vec<u32>,
}

impl Scene {
    /// A scene of `tris`, `owner[i]` owning `tris[i]`. Triangles with no area are left out
    /// (they cannot return a beam).
    pub fn new(tris: Vec<[Point3<f64>; 3]>, owner: Vec<u32>) -> Scene {
        let mut verts = Vec::with_capacity(tris.len() * 3);
        let mut idx = Vec::with_capacity(tris.len());
        let mut own = Vec::with_capacity(tris.len());
        for (t, &o) in tris.iter().zip(&owner) {
            if (t[1] - t[0]).cross(&(t[2] - t[0])).norm() <= 1e-14 {
                continue;
            }
            let base = verts.len() as u32;
            verts.extend(t.iter().map(|p| PVec::new(p.x, p.y, p.z)));
            idx.push([base, base + 1, base + 2]);
            own.push(o);
        }
        let mesh = if idx.is_empty() {
            None
        } else {
            TriMesh::new(verts, idx).ok()
        };
        Scene { mesh, owner: own }
    }

    /// Triangles in the scene.
    pub fn len(&self) -> usize {
        self.owner.len()
    }

    /// True when nothing can be hit.
    pub fn is_empty(&self) -> bool {
        self.mesh.is_none()
    }

    /// The first return along the unit direction `d` from `o`, within `max` metres.
    pub fn cast(&self, o: &Point3<f64>, d: &Vector3<f64>, max: f64) -> Option<Hit> {
        let mesh = self.mesh.as_ref()?;
        let ray = Ray::new(PVec::new(o.x, o.y, o.z), PVec::new(d.x, d.y, d.z));
        let h = mesh.cast_local_ray_and_get_normal(&ray, max, false)?;
        let triangle = h.subshape;
        Some(Hit {
            dist: h.time_of_impact,
            owner: *self.owner.get(triangle as usize)?,
            triangle,
        })
    }
}

/// Möller–Trumbore: the distance along `d` from `o` to triangle `t`, when the ray hits it in
/// front of `o` (no culling: a laser sees both sides of a face).
pub fn ray_triangle(o: &Point3<f64>, d: &Vector3<f64>, t: [&Point3<f64>; 3]) -> Option<f64> {
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let p = d.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-14 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - t[0];
    let u = s.dot(&p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(&e1);
    let v = d.dot(&q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let dist = e2.dot(&q) * inv;
    (dist > 1e-9).then_some(dist)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    #[test]
    fn first_returns_match_brute_force() {
        let mut rng = SmallRng::seed_from_u64(5);
        let mut p = || {
            Point3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(0.0..3.0),
            )
        };
        let tris: Vec<[Point3<f64>; 3]> = (0..300).map(|_| [p(), p(), p()]).collect();
        let owner: Vec<u32> = (0..300).map(|i| i / 10).collect();
        let scene = Scene::new(tris.clone(), owner.clone());
        let mut rng = SmallRng::seed_from_u64(6);
        for _ in 0..2000 {
            let o = Point3::new(
                rng.random_range(-8.0..8.0),
                rng.random_range(-8.0..8.0),
                1.5,
            );
            let d = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let d = d.normalize();
            let brute = tris
                .iter()
                .enumerate()
                .filter_map(|(i, t)| ray_triangle(&o, &d, [&t[0], &t[1], &t[2]]).map(|x| (x, i)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let hit = scene.cast(&o, &d, 100.0);
            match (brute, hit) {
                (None, None) => {}
                (Some((x, i)), Some(h)) => {
                    assert!((x - h.dist).abs() < 1e-6, "{x} vs {}", h.dist);
                    // Ties between triangles at one distance may go either way; the owner of
                    // the nearest one is the one reported when the distances differ.
                    if (x - h.dist).abs() < 1e-12 {
                        assert_eq!(owner[i], h.owner);
                    }
                }
                (b, h) => panic!("brute force {b:?}, scene {h:?}"),
            }
        }
        assert_eq!(scene.cast(&Point3::origin(), &Vector3::x(), 0.0), None);
    }

    #[test]
    fn an_empty_scene_returns_nothing() {
        let s = Scene::new(Vec::new(), Vec::new());
        assert!(s.is_empty());
        assert_eq!(s.cast(&Point3::origin(), &Vector3::z(), 10.0), None);
    }
}
