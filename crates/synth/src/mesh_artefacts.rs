//! A scan mesh as MeshLab-style tools deliver it: the as-built skin triangulated surface by
//! surface into one group, with unwelded seams, sliver faces and duplicate faces.

use super::building::{to_m, Building};
use super::grid::{plane_axes, CellGrid};
use super::pose::Pose;
use super::truth::{visible_skin, SkinSurface};
use plumb::geom::Point3;
use plumb::mesh::{Face, Mesh};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};

/// Target triangle leg length of the densified grid, m.
pub const TRI_SIZE: f64 = 0.35;

/// What was injected into an artefact mesh.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ArtefactStats {
    /// Surfaces triangulated.
    pub surfaces: usize,
    /// Triangles of the clean skin (before artefacts).
    pub skin_triangles: usize,
    /// Surfaces cut along a line of duplicated vertices.
    pub split_lines: usize,
    /// Vertices duplicated on those lines (identical, or 0.1 mm off in-plane).
    pub duplicate_vertices: usize,
    /// Zero-area triangles across a seam between coplanar surfaces.
    pub slivers_coplanar: usize,
    /// Zero-area triangles across a 90° crease between surfaces.
    pub slivers_crease: usize,
    /// Faces repeated with their vertices in rotated order.
    pub duplicate_faces: usize,
    /// Faces repeated on new vertices moved 0.05 mm within the face's plane.
    pub near_duplicate_faces: usize,
    /// Area of the repeated and near-repeated faces, m².
    pub duplicate_area: f64,
}

/// Subdivision of every grid interval into pieces of at most [`TRI_SIZE`]; shared by all
/// surfaces so that vertices along a seam coincide exactly.
struct SubGrid {
    values: [Vec<f64>; 3],
    start: [Vec<usize>; 3],
}

impl SubGrid {
    fn new(grid: &CellGrid) -> SubGrid {
        let mut values: [Vec<f64>; 3] = Default::default();
        let mut start: [Vec<usize>; 3] = Default::default();
        for a in 0..3 {
            let br = &grid.breaks[a];
            for w in br.windows(2) {
                let (x0, x1) = (to_m(w[0]), to_m(w[1]));
                let n = ((x1 - x0) / TRI_SIZE).ceil().max(1.0) as usize;
                start[a].push(values[a].len());
                for k in 0..n {
                    values[a].push(x0 + (x1 - x0) * k as f64 / n as f64);
                }
            }
            start[a].push(values[a].len());
            if let Some(&last) = br.last() {
                values[a].push(to_m(last));
            }
        }
        SubGrid { values, start }
    }
}

struct SurfaceMesh {
    verts: HashMap<(usize, usize, bool), u32>,
    by_pos: Vec<([u64; 3], u32)>,
}

fn pos_key(p: &[f64; 3]) -> [u64; 3] {
    p.map(f64::to_bits)
}

/// Triangulates one surface into `mesh`; with `split = Some((line, jitter))`, vertices on that
/// sub-grid line are duplicated for the faces on its high side.
fn triangulate_surface(
    s: &SkinSurface,
    sub: &SubGrid,
    split: Option<(usize, f64)>,
    mesh: &mut Mesh,
    dups: &mut usize,
) -> SurfaceMesh {
    let (a, b) = plane_axes(s.axis);
    let mut sm = SurfaceMesh {
        verts: HashMap::new(),
        by_pos: Vec::new(),
    };
    let natural: i8 = if s.axis == 1 { -1 } else { 1 };
    for &(ci, cj) in &s.cells {
        let (Some(&ia0), Some(&ia1), Some(&ib0), Some(&ib1)) = (
            sub.start[a].get(ci),
            sub.start[a].get(ci + 1),
            sub.start[b].get(cj),
            sub.start[b].get(cj + 1),
        ) else {
            continue;
        };
        for sa in ia0..ia1 {
            for sb in ib0..ib1 {
                let mut vid = |ua: usize, ub: usize| -> u32 {
                    let dup = split.is_some_and(|(line, _)| ua == line && sa >= line);
                    if let Some(&v) = sm.verts.get(&(ua, ub, dup)) {
                        return v;
                    }
                    let mut p = [0.0; 3];
                    p[s.axis] = s.plane;
                    p[a] = sub.values[a][ua];
                    p[b] = sub.values[b][ub];
                    if dup {
                        p[b] += split.map_or(0.0, |(_, j)| j);
                        *dups += 1;
                    }
                    let id = mesh.positions.len() as u32;
                    mesh.positions.push(Point3::new(p[0], p[1], p[2]));
                    sm.verts.insert((ua, ub, dup), id);
                    sm.by_pos.push((pos_key(&p), id));
                    id
                };
                let q = [
                    vid(sa, sb),
                    vid(sa + 1, sb),
                    vid(sa + 1, sb + 1),
                    vid(sa, sb + 1),
                ];
                let tris = if natural == s.sign {
                    [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
                } else {
                    [[q[0], q[2], q[1]], [q[0], q[3], q[2]]]
                };
                for t in tris {
                    mesh.faces.push(Face {
                        vertices: t.to_vec(),
                        group: 0,
                    });
                }
            }
        }
    }
    sm
}

/// The as-built skin as one ungrouped triangle mesh with injected artefacts, in the scan frame.
pub fn artefact_mesh(built: &Building, pose: &Pose, seed: u64) -> (Mesh, ArtefactStats) {
    let (grid, skin) = visible_skin(built);
    let sub = SubGrid::new(&grid);
    let mut mesh = Mesh {
        groups: vec![String::new()],
        ..Mesh::default()
    };
    let mut stats = ArtefactStats {
        surfaces: skin.len(),
        ..ArtefactStats::default()
    };
    let stride = 3 + (seed % 3) as usize;
    let mut parts = Vec::with_capacity(skin.len());
    for (i, s) in skin.iter().enumerate() {
        let split = (i % stride == 0)
            .then(|| split_line(s, &sub))
            .flatten()
            .map(|line| (line, if i % 2 == 0 { 0.0 } else { 1.0e-4 }));
        let before = stats.duplicate_vertices;
        parts.push(triangulate_surface(
            s,
            &sub,
            split,
            &mut mesh,
            &mut stats.duplicate_vertices,
        ));
        if stats.duplicate_vertices > before {
            stats.split_lines += 1;
        }
    }
    stats.skin_triangles = mesh.faces.len();
    add_slivers(&skin, &parts, &mut mesh, &mut stats);
    add_duplicate_faces(&mut mesh, &mut stats, seed);
    let iso = pose.design_to_scan();
    for p in &mut mesh.positions {
        *p = iso * *p;
    }
    (mesh, stats)
}

/// A sub-grid line strictly inside the surface along its first in-plane axis.
fn split_line(s: &SkinSurface, sub: &SubGrid) -> Option<usize> {
    let (a, _) = plane_axes(s.axis);
    let lo = s.cells.iter().filter_map(|c| sub.start[a].get(c.0)).min()?;
    let hi = s
        .cells
        .iter()
        .filter_map(|c| sub.start[a].get(c.0 + 1))
        .max()?;
    (hi - lo >= 2).then_some((lo + hi) / 2)
}

/// Zero-area triangles over three consecutive collinear seam points, taking the ends from one
/// surface and the middle from its neighbour.
fn add_slivers(
    skin: &[SkinSurface],
    parts: &[SurfaceMesh],
    mesh: &mut Mesh,
    stats: &mut ArtefactStats,
) {
    const MAX_EACH: usize = 12;
    let mut at: HashMap<[u64; 3], Vec<(usize, u32)>> = HashMap::new();
    for (si, part) in parts.iter().enumerate() {
        for &(k, v) in &part.by_pos {
            at.entry(k).or_default().push((si, v));
        }
    }
    let mut pairs: BTreeMap<(usize, usize), Vec<[u64; 3]>> = BTreeMap::new();
    for (k, list) in &at {
        for x in list {
            for y in list {
                if x.0 < y.0 {
                    pairs.entry((x.0, y.0)).or_default().push(*k);
                }
            }
        }
    }
    for ((sa, sb), keys) in pairs {
        let (s, t) = (&skin[sa], &skin[sb]);
        let coplanar = s.axis == t.axis && s.sign == t.sign;
        let crease = s.axis != t.axis;
        if (coplanar && stats.slivers_coplanar >= MAX_EACH)
            || (crease && stats.slivers_crease >= MAX_EACH)
            || !(coplanar || crease)
        {
            continue;
        }
        let Some([p0, p1, p2]) = three_on_a_line(&keys) else {
            continue;
        };
        let find =
            |part: &SurfaceMesh, k: [u64; 3]| part.by_pos.iter().find(|e| e.0 == k).map(|e| e.1);
        let (Some(a0), Some(b1), Some(a2)) = (
            find(&parts[sa], p0),
            find(&parts[sb], p1),
            find(&parts[sa], p2),
        ) else {
            continue;
        };
        mesh.faces.push(Face {
            vertices: vec![a0, b1, a2],
            group: 0,
        });
        if coplanar {
            stats.slivers_coplanar += 1;
        } else {
            stats.slivers_crease += 1;
        }
    }
}

/// A point's position along a line and its coordinate bits.
type PointOnLine = (f64, [u64; 3]);

/// Three consecutive points of a set that lie on one axis-parallel line.
fn three_on_a_line(keys: &[[u64; 3]]) -> Option<[[u64; 3]; 3]> {
    for va in 0..3 {
        let mut lines: BTreeMap<(u64, u64), Vec<PointOnLine>> = BTreeMap::new();
        let (o1, o2) = ((va + 1) % 3, (va + 2) % 3);
        for k in keys {
            lines
                .entry((k[o1], k[o2]))
                .or_default()
                .push((f64::from_bits(k[va]), *k));
        }
        for (_, mut pts) in lines {
            if pts.len() >= 3 {
                pts.sort_by(|x, y| x.0.total_cmp(&y.0));
                return Some([pts[0].1, pts[1].1, pts[2].1]);
            }
        }
    }
    None
}

fn add_duplicate_faces(mesh: &mut Mesh, stats: &mut ArtefactStats, seed: u64) {
    let n = stats.skin_triangles;
    if n == 0 {
        return;
    }
    for k in 0..8usize {
        let i = (k * n / 8 + seed as usize % 7) % n;
        let v = mesh.faces[i].vertices.clone();
        let dup = if k % 2 == 0 {
            stats.duplicate_faces += 1;
            Face {
                vertices: vec![v[1], v[2], v[0]],
                group: 0,
            }
        } else {
            // Shift along one edge so the copy stays in the face's plane.
            let (a, b) = (mesh.positions[v[0] as usize], mesh.positions[v[1] as usize]);
            let shift = (b - a).normalize() * 5.0e-5;
            let base = mesh.positions.len() as u32;
            for &j in &v {
                let p = mesh.positions[j as usize] + shift;
                mesh.positions.push(p);
            }
            stats.near_duplicate_faces += 1;
            Face {
                vertices: vec![base, base + 1, base + 2],
                group: 0,
            }
        };
        stats.duplicate_area += mesh.face_area(&dup);
        mesh.faces.push(dup);
    }
}
