//! Polygon meshes with named groups: designs (one group per element) and scan meshes.

use crate::geom::{newell_normal, Aabb, Point3, UnitVector3, Vector3};

/// One polygon face: vertex indices (counter-clockwise seen from outside) and its group.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Face {
    /// Indices into [`Mesh::positions`]; 3 or more.
    pub vertices: Vec<u32>,
    /// Index into [`Mesh::groups`].
    pub group: u32,
}

/// A polygon mesh in f64 world coordinates with named groups (OBJ `o`/`g`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Point3<f64>>,
    /// Faces; each refers to a group.
    pub faces: Vec<Face>,
    /// Group names; a mesh without groups has one group named "" (or none, when empty).
    pub groups: Vec<String>,
}

impl Mesh {
    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// Positions of one face's corners.
    pub fn face_points(&self, f: &Face) -> Vec<Point3<f64>> {
        f.vertices
            .iter()
            .map(|&i| self.positions[i as usize])
            .collect()
    }

    /// Newell normal of a face (length = twice the area).
    pub fn face_normal_raw(&self, f: &Face) -> Vector3<f64> {
        newell_normal(&self.face_points(f))
    }

    /// Unit normal of a face, `None` when the face has no area.
    pub fn face_normal(&self, f: &Face) -> Option<UnitVector3<f64>> {
        let n = self.face_normal_raw(f);
        let l = n.norm();
        (l > 1e-15).then(|| UnitVector3::new_unchecked(n / l))
    }

    /// Area of a face.
    pub fn face_area(&self, f: &Face) -> f64 {
        self.face_normal_raw(f).norm() * 0.5
    }

    /// Bounding box of the vertices that faces use.
    pub fn bbox(&self) -> Aabb {
        let mut b = Aabb::empty();
        for f in &self.faces {
            for &i in &f.vertices {
                b.extend(&self.positions[i as usize]);
            }
        }
        b
    }

    /// Total face area.
    pub fn area(&self) -> f64 {
        self.faces.iter().map(|f| self.face_area(f)).sum()
    }

    /// The faces of one group, as a mesh of its own (vertices compacted, one group).
    pub fn group_mesh(&self, group: u32) -> Mesh {
        let mut map = vec![u32::MAX; self.positions.len()];
        let mut out = Mesh {
            groups: vec![self.groups.get(group as usize).cloned().unwrap_or_default()],
            ..Mesh::default()
        };
        for f in self.faces.iter().filter(|f| f.group == group) {
            let vertices = f
                .vertices
                .iter()
                .map(|&i| {
                    let m = &mut map[i as usize];
                    if *m == u32::MAX {
                        *m = out.positions.len() as u32;
                        out.positions.push(self.positions[i as usize]);
                    }
                    *m
                })
                .collect();
            out.faces.push(Face { vertices, group: 0 });
        }
        out
    }

    /// Every group's [`Mesh::group_mesh`], in group order, in one pass over the faces (a call
    /// per group would rescan all faces for each group).
    pub fn split_groups(&self) -> Vec<Mesh> {
        let ng = self.groups.len();
        // Faces bucketed by group, each bucket in face order (counting sort).
        let mut start = vec![0usize; ng + 1];
        for f in &self.faces {
            if let Some(c) = start.get_mut(f.group as usize + 1) {
                *c += 1;
            }
        }
        for g in 0..ng {
            start[g + 1] += start[g];
        }
        let mut fill = start.clone();
        let mut by_group = vec![0usize; start[ng]];
        for (fi, f) in self.faces.iter().enumerate() {
            let g = f.group as usize;
            if g < ng {
                by_group[fill[g]] = fi;
                fill[g] += 1;
            }
        }
        // One vertex map shared by all groups; only the entries a group set are reset.
        let mut map = vec![u32::MAX; self.positions.len()];
        let mut out = Vec::with_capacity(ng);
        for g in 0..ng {
            let mut m = Mesh {
                groups: vec![self.groups[g].clone()],
                ..Mesh::default()
            };
            let mut used: Vec<u32> = Vec::new();
            for &fi in &by_group[start[g]..start[g + 1]] {
                let vertices = self.faces[fi]
                    .vertices
                    .iter()
                    .map(|&i| {
                        let slot = &mut map[i as usize];
                        if *slot == u32::MAX {
                            *slot = m.positions.len() as u32;
                            m.positions.push(self.positions[i as usize]);
                            used.push(i);
                        }
                        *slot
                    })
                    .collect();
                m.faces.push(Face { vertices, group: 0 });
            }
            for i in used {
                map[i as usize] = u32::MAX;
            }
            out.push(m);
        }
        out
    }

    /// Splits the faces of a polygon into triangles (ear clipping in the face plane; fans for
    /// convex faces), keeping the group. Degenerate faces are kept as degenerate triangles.
    pub fn triangulated(&self) -> Mesh {
        let mut out = Mesh {
            positions: self.positions.clone(),
            faces: Vec::with_capacity(self.faces.len()),
            groups: self.groups.clone(),
        };
        for f in &self.faces {
            for t in triangulate_face(self, f) {
                out.faces.push(Face {
                    vertices: t.to_vec(),
                    group: f.group,
                });
            }
        }
        out
    }
}

/// Triangles (as vertex-index triples) covering one polygon face.
pub fn triangulate_face(mesh: &Mesh, f: &Face) -> Vec<[u32; 3]> {
    let n = f.vertices.len();
    if n < 3 {
        return Vec::new();
    }
    if n == 3 {
        return vec![[f.vertices[0], f.vertices[1], f.vertices[2]]];
    }
    let pts = mesh.face_points(f);
    let normal = newell_normal(&pts);
    let Some(nu) = normal.try_normalize(1e-300) else {
        return (1..n - 1)
            .map(|i| [f.vertices[0], f.vertices[i], f.vertices[i + 1]])
            .collect();
    };
    let frame = crate::geom::PlaneFrame::with_surface_axes(pts[0], UnitVector3::new_unchecked(nu));
    let mut p2: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| {
            let q = frame.to_2d(p);
            [q.x, q.y]
        })
        .collect();
    // Ear clipping wants counter-clockwise order in the 2D frame.
    let signed: f64 = (0..n)
        .map(|i| {
            let a = p2[i];
            let b = p2[(i + 1) % n];
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    let mut idx: Vec<usize> = (0..n).collect();
    if signed < 0.0 {
        idx.reverse();
    }
    let pts2: Vec<[f64; 2]> = idx.iter().map(|&i| p2[i]).collect();
    p2 = pts2;
    let tris = ear_clip(&p2);
    tris.into_iter()
        .map(|[a, b, c]| {
            let t = [f.vertices[idx[a]], f.vertices[idx[b]], f.vertices[idx[c]]];
            if signed < 0.0 {
                [t[0], t[2], t[1]]
            } else {
                t
            }
        })
        .collect()
}

/// Ear clipping of a simple counter-clockwise 2D polygon; O(n^2), fine for design faces.
pub fn ear_clip(p: &[[f64; 2]]) -> Vec<[usize; 3]> {
    let cross = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let mut rem: Vec<usize> = (0..p.len()).collect();
    let mut out = Vec::with_capacity(p.len().saturating_sub(2));
    let mut guard = 0usize;
    while rem.len() > 3 && guard < p.len() * p.len() + 10 {
        guard += 1;
        let m = rem.len();
        let mut clipped = false;
        for i in 0..m {
            let (ia, ib, ic) = (rem[(i + m - 1) % m], rem[i], rem[(i + 1) % m]);
            let (a, b, c) = (p[ia], p[ib], p[ic]);
            if cross(a, b, c) <= 0.0 {
                continue;
            }
            let inside = rem.iter().any(|&j| {
                j != ia && j != ib && j != ic && {
                    let q = p[j];
                    cross(a, b, q) >= 0.0
                        && cross(b, c, q) >= 0.0
                        && cross(c, a, q) >= 0.0
                        && q != a
                        && q != b
                        && q != c
                }
            });
            if inside {
                continue;
            }
            out.push([ia, ib, ic]);
            rem.remove(i);
            clipped = true;
            break;
        }
        if !clipped {
            // Degenerate (collinear or self-touching) remainder: fan it rather than loop forever.
            break;
        }
    }
    if rem.len() >= 3 {
        for i in 1..rem.len() - 1 {
            out.push([rem[0], rem[i], rem[i + 1]]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn l_shape_triangulates_to_its_area() {
        let pts = [[0., 0.], [2., 0.], [2., 1.], [1., 1.], [1., 2.], [0., 2.]];
        let mesh = Mesh {
            positions: pts.iter().map(|&[x, y]| Point3::new(x, y, 0.0)).collect(),
            faces: vec![Face {
                vertices: (0..6).collect(),
                group: 0,
            }],
            groups: vec!["a".into()],
        };
        let t = mesh.triangulated();
        assert_eq!(t.faces.len(), 4);
        assert!((t.area() - 3.0).abs() < 1e-12);
        assert!((mesh.area() - 3.0).abs() < 1e-12);
        for f in &t.faces {
            assert!(t.face_normal(f).unwrap().z > 0.99);
        }
    }

    #[test]
    fn split_groups_equals_group_mesh_per_group() {
        // Interleaved groups sharing vertices, an empty group and a face of no listed group.
        let positions = (0..9)
            .map(|i| Point3::new(i as f64, (i * i) as f64, 0.0))
            .collect();
        let face = |v: &[u32], group| Face {
            vertices: v.to_vec(),
            group,
        };
        let mesh = Mesh {
            positions,
            faces: vec![
                face(&[0, 1, 2], 1),
                face(&[2, 3, 4], 0),
                face(&[4, 5, 0], 1),
                face(&[6, 7, 8], 3),
                face(&[8, 2, 5, 1], 0),
                face(&[1, 2, 3], 7),
            ],
            groups: vec!["a".into(), "b".into(), "empty".into(), "d".into()],
        };
        let split = mesh.split_groups();
        assert_eq!(split.len(), 4);
        for (g, m) in split.iter().enumerate() {
            let want = mesh.group_mesh(g as u32);
            assert_eq!(m.groups, want.groups);
            assert_eq!(m.positions, want.positions);
            let fv = |m: &Mesh| {
                m.faces
                    .iter()
                    .map(|f| (f.vertices.clone(), f.group))
                    .collect::<Vec<_>>()
            };
            assert_eq!(fv(m), fv(&want));
        }
        assert!(split[2].faces.is_empty());
    }
}
