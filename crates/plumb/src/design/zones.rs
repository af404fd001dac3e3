//! Zones: the exterior envelope and the rooms, from a zone model or derived from the design.
//!
//! A surface belongs to the zone in FRONT of it. Sample points of its visible polygon (centroid
//! and interior grid points) are moved [`FRONT_OFFSET`] along the outward normal and classified;
//! the surface takes the majority label (ties go to the centroid's label, then to the lowest
//! zone index), so the result is deterministic.
//!
//! With zone meshes: a point inside a room's closed mesh is in that room (ray parity along three
//! fixed skew directions, majority); otherwise a point outside an exterior envelope mesh or within
//! 2 cm of its boundary is exterior; otherwise it is on no zone boundary (window reveals, the top
//! of a partition between two rooms).
//!
//! Without zone meshes, zones are derived on a voxel grid, see [`derive_zones`].

use super::{Design, Surface, Zone, ZoneKind};
use crate::error::{Error, Result};
use crate::geom::{Aabb, Point3, Vector3};
use crate::mesh::{triangulate_face, Mesh};
use crate::spatial::BoxTree;
use geo::{Contains, Coord, InteriorPoint, LineString, Polygon};
use std::collections::{HashMap, VecDeque};
use std::path::Path;

/// How far in front of a surface its sample points are taken, m.
pub const FRONT_OFFSET: f64 = 0.02;

/// Zones read from a zone model, with the groups that were not zones.
#[derive(Debug, Clone, Default)]
pub struct ZoneRead {
    /// The zones, in file order.
    pub zones: Vec<Zone>,
    /// One line per ignored group.
    pub warnings: Vec<String>,
}

/// Zones from a zone model's groups: `z_ext*` exterior, `z_in*` interior; other groups are
/// ignored with a warning. Fails when no group is a zone.
pub fn zones_from_mesh(mesh: &Mesh, path: &Path) -> Result<ZoneRead> {
    let mut out = ZoneRead::default();
    for (name, m) in mesh.groups.iter().zip(mesh.split_groups()) {
        let kind = if name.starts_with("z_ext") {
            ZoneKind::Exterior
        } else if name.starts_with("z_in") {
            ZoneKind::Interior
        } else {
            if !m.faces.is_empty() {
                out.warnings.push(format!(
                    "group '{name}' is not a zone (names start with z_ext or z_in); ignored"
                ));
            }
            continue;
        };
        if m.faces.is_empty() {
            out.warnings
                .push(format!("zone '{name}' has no faces; ignored"));
            continue;
        }
        out.zones.push(Zone {
            name: name.clone(),
            kind,
            mesh: Some(m),
        });
    }
    if out.zones.is_empty() {
        return Err(Error::unusable(
            path,
            "no zone groups: zone meshes must be groups named z_ext* (envelope) or z_in* (rooms)",
        ));
    }
    Ok(out)
}

/// Sets `zone`/`zone_kind` of every surface from the given zones, or from zones derived from the
/// design when `zones` is `None`; returns the derived zones (empty when zones were given).
pub fn assign_zones(
    design: &Design,
    surfaces: &mut [Surface],
    zones: Option<&[Zone]>,
) -> Vec<Zone> {
    match zones {
        Some(zs) => {
            let classifier = MeshZones::new(zs);
            label_surfaces(surfaces, zs, |p, n| classifier.classify(p, n));
            Vec::new()
        }
        None => {
            let derived = derive_zones(design, &DeriveOptions::default());
            label_surfaces(surfaces, &derived.zones, |p, n| derived.classify(p, n));
            derived.zones
        }
    }
}

fn label_surfaces(
    surfaces: &mut [Surface],
    zones: &[Zone],
    classify: impl Fn(&Point3<f64>, &Vector3<f64>) -> Option<usize>,
) {
    for s in surfaces.iter_mut() {
        let n = s.frame.normal.into_inner();
        let labels: Vec<Option<usize>> = sample_points(s)
            .iter()
            .map(|p| classify(&(p + n * FRONT_OFFSET), &n))
            .collect();
        let z = majority(&labels).and_then(|i| zones.get(i));
        s.zone = z.map(|z| z.name.clone());
        s.zone_kind = z.map(|z| z.kind);
    }
}

/// Most frequent label; ties go to the first sample's label (the centroid when it lies inside),
/// then to the smallest label.
fn majority(labels: &[Option<usize>]) -> Option<usize> {
    let mut counts: HashMap<Option<usize>, usize> = HashMap::new();
    for l in labels {
        *counts.entry(*l).or_insert(0) += 1;
    }
    let best = counts.values().copied().max().unwrap_or(0);
    let first = labels.first().copied().flatten();
    if counts.get(&labels.first().copied().flatten()).copied() == Some(best) && !labels.is_empty() {
        return first;
    }
    let mut tied: Vec<Option<usize>> = counts
        .into_iter()
        .filter(|&(_, c)| c == best)
        .map(|(l, _)| l)
        .collect();
    tied.sort();
    tied.first().copied().flatten()
}

/// The centroid (when inside the polygon) and the centres of a 5 x 5 grid over the extent that
/// lie inside; an interior point when none does. Design coordinates, on the surface plane.
fn sample_points(s: &Surface) -> Vec<Point3<f64>> {
    let ring = |r: &Vec<crate::geom::Point2<f64>>| {
        LineString::new(r.iter().map(|p| Coord { x: p.x, y: p.y }).collect())
    };
    let Some(outer) = s.rings.first() else {
        return vec![s.centroid];
    };
    let poly = Polygon::new(ring(outer), s.rings.iter().skip(1).map(ring).collect());
    let mut pts = Vec::new();
    let centre = s.frame.to_2d(&s.centroid);
    if poly.contains(&geo::Point::new(centre.x, centre.y)) {
        pts.push(centre);
    }
    let [[u0, u1], [v0, v1]] = s.extent;
    for i in 0..5 {
        for j in 0..5 {
            let q = crate::geom::Point2::new(
                u0 + (u1 - u0) * (i as f64 + 0.5) / 5.0,
                v0 + (v1 - v0) * (j as f64 + 0.5) / 5.0,
            );
            if poly.contains(&geo::Point::new(q.x, q.y)) {
                pts.push(q);
            }
        }
    }
    if pts.is_empty() {
        match poly.interior_point() {
            Some(p) => pts.push(crate::geom::Point2::new(p.x(), p.y())),
            None => return vec![s.centroid],
        }
    }
    pts.iter().map(|q| s.frame.to_3d(q)).collect()
}

/// Triangles of a zone mesh around a local origin (georeferenced zone files keep precision).
struct TriMesh {
    tris: Vec<[Point3<f64>; 3]>,
    bbox: Aabb,
}

impl TriMesh {
    fn new(m: &Mesh, origin: &Vector3<f64>) -> TriMesh {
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
    fn contains(&self, p: &Point3<f64>) -> bool {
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

    fn distance(&self, p: &Point3<f64>) -> f64 {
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

struct MeshZones {
    origin: Vector3<f64>,
    meshes: Vec<(ZoneKind, TriMesh)>,
    /// The meshes' bboxes, so a point tests only the rooms whose box holds it.
    tree: BoxTree,
}

impl MeshZones {
    fn new(zones: &[Zone]) -> MeshZones {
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

    fn classify(&self, p: &Point3<f64>, _n: &Vector3<f64>) -> Option<usize> {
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

/// Settings of the voxel zone derivation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeriveOptions {
    /// Smallest voxel edge, m (5 cm); grown for big buildings to respect `max_voxels`.
    pub voxel: f64,
    /// Upper bound on the grid's voxel count (bounds memory: 5 bytes per voxel).
    pub max_voxels: usize,
    /// Height above each floor at which room connectivity is judged, m.
    pub working_height: f64,
    /// Rooms whose plan at working height is smaller than this are dropped, m².
    pub min_room_area: f64,
    /// Rooms narrower than this (2 x area / perimeter of their plan) are dropped, m.
    pub min_room_width: f64,
}

impl Default for DeriveOptions {
    fn default() -> Self {
        DeriveOptions {
            voxel: 0.05,
            max_voxels: 6_000_000,
            working_height: 1.2,
            min_room_area: 0.5,
            min_room_width: 0.3,
        }
    }
}

const EMPTY: u8 = 0;
const SOLID: u8 = 1;
const CAP: u8 = 2;
const UNLABELED: i32 = -1;
const EXTERIOR: i32 = 0;

/// An element's filled solid: its bbox and k-DOP half-spaces `d·p <= off`.
type Fill = (Aabb, Vec<(Vector3<f64>, f64)>);

/// Zones derived from the design on a voxel grid, and the grid to classify points with.
///
/// 1. Each element is voxelised FILLED: as the intersection of the half-spaces bounding it along
///    its own face normals plus the axes (a k-DOP; for box-like walls it is the box, so window and
///    door openings are filled and do not connect rooms to the outside). A voxel is solid when
///    its cube meets the k-DOP along those normals (conservative: thin walls never leak).
/// 2. The building is capped: its plan footprint (the solid's plan projection with enclosed
///    holes filled) gets a virtual lid one voxel above the top and a floor one below the bottom,
///    so roofless rooms are not reached from above or below.
/// 3. Empty voxels reached by a flood fill from the grid border are exterior.
/// 4. Rooms are judged at working height: in each column, the interior voxels
///    `working_height` above the floor of their vertical run form a band; 26-connected
///    components of the band (of a reasonable plan area and width) are rooms. A partition lower
///    than working height + its floor does not join rooms above it, as a 3D flood fill would.
/// 5. Every interior vertical run takes the room of its band voxel; runs without one (the air
///    above a low partition, crawl spaces) are on no zone.
pub struct DerivedZones {
    /// `z_ext_1` first, then rooms `z_in_1`.. in grid scan order; meshes are `None`.
    pub zones: Vec<Zone>,
    origin: Point3<f64>,
    h: f64,
    n: [usize; 3],
    cells: Vec<u8>,
    labels: Vec<i32>,
    /// Each element's filled solid (bbox, k-DOP half-spaces `d·p <= off`), for exact tests.
    fills: Vec<Fill>,
    /// The fills' bboxes grown by [`FILL_SLACK`], so a point finds the fills it may be in.
    fill_tree: BoxTree,
}

/// Rounding slack of the exact fill test, m: a point may lie this far outside an element's bbox,
/// but must lie this far inside every k-DOP plane (a point on a face is not in the fill).
const FILL_SLACK: f64 = 1e-6;

impl DerivedZones {
    fn idx(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.n[1] + j) * self.n[0] + i
    }

    fn cell_of(&self, p: &Point3<f64>) -> Option<usize> {
        let q = (p - self.origin) / self.h;
        let c = [q.x.floor(), q.y.floor(), q.z.floor()];
        if c.iter().zip(self.n).any(|(&x, n)| x < 0.0 || x >= n as f64) {
            return None;
        }
        Some(self.idx(c[0] as usize, c[1] as usize, c[2] as usize))
    }

    /// Zone index of a point seen from a surface with outward normal `n`: steps outward past
    /// solid and lid voxels (conservative voxelisation makes walls up to half a voxel thicker).
    pub fn classify(&self, p: &Point3<f64>, n: &Vector3<f64>) -> Option<usize> {
        for step in 0..6 {
            let q = p + n * (step as f64 * self.h * 0.5);
            let Some(c) = self.cell_of(&q) else {
                return self.exterior_index();
            };
            if self.cells.get(c).copied() == Some(EMPTY) {
                return self.label_of(c);
            }
        }
        // The voxels say solid, but they are conservative: if the point is exactly in free
        // space (a narrow strip beside a wall), the room is in a neighbouring voxel.
        if self.in_fill(p) {
            return None;
        }
        self.nearest_front_label(p, n)
    }

    fn in_fill(&self, p: &Point3<f64>) -> bool {
        let at = Aabb { min: *p, max: *p };
        self.fill_tree.overlapping(&at).into_iter().any(|i| {
            self.fills.get(i).is_some_and(|(_, planes)| {
                planes
                    .iter()
                    .all(|(d, off)| d.dot(&p.coords) < off - FILL_SLACK)
            })
        })
    }

    fn label_of(&self, c: usize) -> Option<usize> {
        match self.labels.get(c).copied().unwrap_or(UNLABELED) {
            UNLABELED => None,
            l => Some(l as usize),
        }
    }

    /// The nearest empty voxel in front of `p` within two voxels: a narrow strip beside a wall
    /// (a column protruding 5 cm) looks along the wall's thickened voxels, but the room is
    /// right beside it.
    fn nearest_front_label(&self, p: &Point3<f64>, n: &Vector3<f64>) -> Option<usize> {
        let q = (p - self.origin) / self.h;
        let c = [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64];
        let mut best: Option<(f64, usize)> = None;
        for dk in -2..=2i64 {
            for dj in -2..=2i64 {
                for di in -2..=2i64 {
                    let (i, j, k) = (c[0] + di, c[1] + dj, c[2] + dk);
                    if i < 0
                        || j < 0
                        || k < 0
                        || i >= self.n[0] as i64
                        || j >= self.n[1] as i64
                        || k >= self.n[2] as i64
                    {
                        continue;
                    }
                    let idx = self.idx(i as usize, j as usize, k as usize);
                    if self.cells.get(idx).copied() != Some(EMPTY) {
                        continue;
                    }
                    let centre = self.origin
                        + Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * self.h;
                    let d = centre - p;
                    if d.dot(n) <= 0.0 {
                        continue;
                    }
                    let dist = d.norm();
                    if best.is_none_or(|(bd, _)| dist < bd) {
                        best = Some((dist, idx));
                    }
                }
            }
        }
        best.and_then(|(_, idx)| self.label_of(idx))
    }

    fn exterior_index(&self) -> Option<usize> {
        self.zones.iter().position(|z| z.kind == ZoneKind::Exterior)
    }
}

/// Derives the exterior zone and the rooms from the design alone (see [`DerivedZones`]).
pub fn derive_zones(design: &Design, opts: &DeriveOptions) -> DerivedZones {
    let mut bbox = Aabb::empty();
    for e in &design.elements {
        let b = e.bbox();
        if !b.is_empty() {
            bbox = bbox.union(&b);
        }
    }
    let ext = Zone {
        name: "z_ext_1".into(),
        kind: ZoneKind::Exterior,
        mesh: None,
    };
    if bbox.is_empty() {
        return DerivedZones {
            zones: vec![ext],
            origin: Point3::origin(),
            h: 1.0,
            n: [0; 3],
            cells: Vec::new(),
            labels: Vec::new(),
            fills: Vec::new(),
            fill_tree: BoxTree::new(Vec::new()),
        };
    }
    let size = bbox.size();
    let vol = (size.x + 0.5) * (size.y + 0.5) * (size.z + 0.5);
    let h = opts.voxel.max((vol / opts.max_voxels.max(1) as f64).cbrt());
    let pad = 3.0 * h;
    let origin = bbox.min - Vector3::repeat(pad);
    let n = [0, 1, 2].map(|a| ((size[a] + 2.0 * pad) / h).ceil() as usize + 1);
    let total = n[0] * n[1] * n[2];
    let fills: Vec<Fill> = design
        .elements
        .iter()
        .map(|e| (e.bbox(), kdop_planes(&e.mesh)))
        .collect();
    let fill_tree = BoxTree::new(fills.iter().map(|(b, _)| b.inflated(FILL_SLACK)).collect());
    let mut g = DerivedZones {
        zones: vec![ext],
        origin,
        h,
        n,
        cells: vec![EMPTY; total],
        labels: vec![UNLABELED; total],
        fills,
        fill_tree,
    };
    for e in &design.elements {
        rasterise_kdop(&mut g, &e.mesh);
    }
    add_caps(&mut g, &bbox);
    flood_exterior(&mut g);
    let rooms = label_rooms(&mut g, opts);
    for k in 1..=rooms {
        g.zones.push(Zone {
            name: format!("z_in_{k}"),
            kind: ZoneKind::Interior,
            mesh: None,
        });
    }
    g
}

/// Half-space directions of an element's fill: its distinct face normals (largest faces first,
/// at most 32) and the six axis directions.
fn kdop_planes(m: &Mesh) -> Vec<(Vector3<f64>, f64)> {
    let mut normals: Vec<(Vector3<f64>, f64)> = m
        .faces
        .iter()
        .filter_map(|f| m.face_normal(f).map(|n| (n.into_inner(), m.face_area(f))))
        .collect();
    normals.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut dirs: Vec<Vector3<f64>> = vec![
        Vector3::x(),
        -Vector3::x(),
        Vector3::y(),
        -Vector3::y(),
        Vector3::z(),
        -Vector3::z(),
    ];
    for (nv, _) in normals {
        if dirs.len() >= 38 {
            break;
        }
        if dirs.iter().all(|d| d.dot(&nv) < 0.9998) {
            dirs.push(nv);
        }
    }
    let pts: Vec<Point3<f64>> = m
        .faces
        .iter()
        .flat_map(|f| f.vertices.iter())
        .filter_map(|&i| m.positions.get(i as usize))
        .copied()
        .collect();
    dirs.into_iter()
        .map(|d| {
            (
                d,
                pts.iter()
                    .map(|p| d.dot(&p.coords))
                    .fold(f64::NEG_INFINITY, f64::max),
            )
        })
        .collect()
}

fn rasterise_kdop(g: &mut DerivedZones, m: &Mesh) {
    let b = m.bbox();
    if b.is_empty() {
        return;
    }
    // Planes relative to the grid origin, so georeferenced offsets cancel before the tests.
    let planes: Vec<(Vector3<f64>, f64, f64)> = kdop_planes(m)
        .into_iter()
        .map(|(d, off)| {
            (
                d,
                off - d.dot(&g.origin.coords),
                0.5 * g.h * (d.x.abs() + d.y.abs() + d.z.abs()),
            )
        })
        .collect();
    let lo =
        [0, 1, 2].map(|a| (((b.min[a] - g.origin[a]) / g.h).floor() as i64 - 1).max(0) as usize);
    let hi = [0, 1, 2].map(|a| {
        (((b.max[a] - g.origin[a]) / g.h).ceil() as i64 + 1).clamp(0, g.n[a] as i64 - 1) as usize
    });
    for k in lo[2]..=hi[2] {
        for j in lo[1]..=hi[1] {
            for i in lo[0]..=hi[0] {
                let c = Vector3::new(
                    (i as f64 + 0.5) * g.h,
                    (j as f64 + 0.5) * g.h,
                    (k as f64 + 0.5) * g.h,
                );
                if planes.iter().all(|(d, off, r)| d.dot(&c) <= off + r) {
                    let id = g.idx(i, j, k);
                    g.cells[id] = SOLID;
                }
            }
        }
    }
}

/// Virtual lid and floor over the building's plan footprint (plan of the solid, enclosed holes
/// filled by a 2D flood from the border).
fn add_caps(g: &mut DerivedZones, bbox: &Aabb) {
    let [nx, ny, nz] = g.n;
    let mut occupied = vec![false; nx * ny];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if g.cells[g.idx(i, j, k)] == SOLID {
                    occupied[j * nx + i] = true;
                }
            }
        }
    }
    let mut outside = vec![false; nx * ny];
    let mut queue = VecDeque::new();
    for j in 0..ny {
        for i in 0..nx {
            if (i == 0 || j == 0 || i == nx - 1 || j == ny - 1) && !occupied[j * nx + i] {
                outside[j * nx + i] = true;
                queue.push_back((i, j));
            }
        }
    }
    while let Some((i, j)) = queue.pop_front() {
        let nb = [
            (i.wrapping_sub(1), j),
            (i + 1, j),
            (i, j.wrapping_sub(1)),
            (i, j + 1),
        ];
        for (a, b) in nb {
            if a < nx && b < ny && !outside[b * nx + a] && !occupied[b * nx + a] {
                outside[b * nx + a] = true;
                queue.push_back((a, b));
            }
        }
    }
    let layer = |z: f64| ((z - g.origin.z) / g.h).floor() as i64;
    let top = (layer(bbox.max.z) + 1).clamp(0, nz as i64 - 1) as usize;
    let bottom = (layer(bbox.min.z) - 1).clamp(0, nz as i64 - 1) as usize;
    for j in 0..ny {
        for i in 0..nx {
            if !outside[j * nx + i] {
                for k in [top, bottom] {
                    let id = g.idx(i, j, k);
                    if g.cells[id] == EMPTY {
                        g.cells[id] = CAP;
                    }
                }
            }
        }
    }
}

fn neighbours6(
    n: [usize; 3],
    i: usize,
    j: usize,
    k: usize,
) -> impl Iterator<Item = (usize, usize, usize)> {
    let c = [
        (i.wrapping_sub(1), j, k),
        (i + 1, j, k),
        (i, j.wrapping_sub(1), k),
        (i, j + 1, k),
        (i, j, k.wrapping_sub(1)),
        (i, j, k + 1),
    ];
    c.into_iter()
        .filter(move |&(a, b, d)| a < n[0] && b < n[1] && d < n[2])
}

fn flood_exterior(g: &mut DerivedZones) {
    let [nx, ny, nz] = g.n;
    let mut queue = VecDeque::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let border =
                    i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1;
                let id = g.idx(i, j, k);
                if border && g.cells[id] == EMPTY {
                    g.labels[id] = EXTERIOR;
                    queue.push_back((i, j, k));
                }
            }
        }
    }
    while let Some((i, j, k)) = queue.pop_front() {
        for (a, b, c) in neighbours6(g.n, i, j, k) {
            let id = g.idx(a, b, c);
            if g.cells[id] == EMPTY && g.labels[id] == UNLABELED {
                g.labels[id] = EXTERIOR;
                queue.push_back((a, b, c));
            }
        }
    }
}

/// Steps 4 and 5 of [`DerivedZones`]; returns the number of rooms (labels 1..=rooms).
fn label_rooms(g: &mut DerivedZones, opts: &DeriveOptions) -> usize {
    let [nx, ny, nz] = g.n;
    let kb = ((opts.working_height / g.h) - 0.5).round().max(0.0) as usize;
    let interior = |g: &DerivedZones, id: usize| g.cells[id] == EMPTY && g.labels[id] == UNLABELED;
    // Runs: (column, start k, end k exclusive) of interior voxels; band voxel = start + kb.
    let mut runs: Vec<(usize, usize, usize, usize)> = Vec::new();
    let mut band: HashMap<usize, usize> = HashMap::new(); // voxel id -> run index
    for j in 0..ny {
        for i in 0..nx {
            let mut k = 0;
            while k < nz {
                if !interior(g, g.idx(i, j, k)) {
                    k += 1;
                    continue;
                }
                let start = k;
                while k < nz && interior(g, g.idx(i, j, k)) {
                    k += 1;
                }
                if start + kb < k {
                    band.insert(g.idx(i, j, start + kb), runs.len());
                }
                runs.push((i, j, start, k));
            }
        }
    }
    // Components of the band, 26-connected, in voxel-id order (deterministic).
    let mut ids: Vec<usize> = band.keys().copied().collect();
    ids.sort_unstable();
    let mut comp: HashMap<usize, usize> = HashMap::new();
    let mut comps: Vec<Vec<usize>> = Vec::new();
    for &seed in &ids {
        if comp.contains_key(&seed) {
            continue;
        }
        let c = comps.len();
        let mut members = vec![seed];
        comp.insert(seed, c);
        let mut q = 0;
        while q < members.len() {
            let id = members[q];
            q += 1;
            let (i, j, k) = (id % nx, (id / nx) % ny, id / (nx * ny));
            for dk in -1i64..=1 {
                for dj in -1i64..=1 {
                    for di in -1i64..=1 {
                        let (a, b, d) = (i as i64 + di, j as i64 + dj, k as i64 + dk);
                        if a < 0
                            || b < 0
                            || d < 0
                            || a >= nx as i64
                            || b >= ny as i64
                            || d >= nz as i64
                        {
                            continue;
                        }
                        let nid = g.idx(a as usize, b as usize, d as usize);
                        if band.contains_key(&nid) && !comp.contains_key(&nid) {
                            comp.insert(nid, c);
                            members.push(nid);
                        }
                    }
                }
            }
        }
        comps.push(members);
    }
    let mut room_of_comp = vec![0usize; comps.len()];
    let mut rooms = 0;
    for (c, members) in comps.iter().enumerate() {
        if room_sized(members, nx, ny, g.h, opts) {
            rooms += 1;
            room_of_comp[c] = rooms;
        }
    }
    for (&id, &run) in &band {
        let room = comp.get(&id).map(|&c| room_of_comp[c]).unwrap_or(0);
        if room == 0 {
            continue;
        }
        if let Some(&(i, j, s, e)) = runs.get(run) {
            for k in s..e {
                let vid = g.idx(i, j, k);
                g.labels[vid] = room as i32;
            }
        }
    }
    rooms
}

fn room_sized(members: &[usize], nx: usize, ny: usize, h: f64, opts: &DeriveOptions) -> bool {
    let plan: std::collections::HashSet<(usize, usize)> = members
        .iter()
        .map(|&id| (id % nx, (id / nx) % ny))
        .collect();
    let area = plan.len() as f64 * h * h;
    let mut perimeter = 0usize;
    for &(i, j) in &plan {
        for nb in [
            (i.wrapping_sub(1), j),
            (i + 1, j),
            (i, j.wrapping_sub(1)),
            (i, j + 1),
        ] {
            if !plan.contains(&nb) {
                perimeter += 1;
            }
        }
    }
    let width = 2.0 * area / (perimeter as f64 * h).max(1e-12);
    area >= opts.min_room_area && width >= opts.min_room_width
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::surfaces::tests::{box_mesh, design_of, shifted, wall_with_window};
    use crate::design::surfaces::{visible_surfaces, SurfaceOptions};

    /// Two rooms on a slab, roofless: south wall with a window (w1) and w2, north w3, west w4,
    /// east w5, partition w6 at x = 4 of height `hp`.
    fn two_rooms(hp: f64) -> Vec<Mesh> {
        vec![
            box_mesh("s1", [0., 0., -0.2], [8., 5., 0.]),
            wall_with_window("w1", [0., 0., 0.]),
            box_mesh("w2", [4., 0., 0.], [8., 0.3, 3.]),
            box_mesh("w3", [0., 4.7, 0.], [8., 5., 3.]),
            box_mesh("w4", [0., 0.3, 0.], [0.3, 4.7, 3.]),
            box_mesh("w5", [7.7, 0.3, 0.], [8., 4.7, 3.]),
            box_mesh("w6", [3.95, 0.3, 0.], [4.05, 4.7, hp]),
        ]
    }

    fn zone_model() -> Mesh {
        let mut m = box_mesh("z_ext_1", [0., 0., -0.2], [8., 5., 3.]);
        for (g, (name, a, b)) in [
            ("z_in_a", [0.3, 0.3, 0.], [3.95, 4.7, 3.]),
            ("z_in_b", [4.05, 0.3, 0.], [7.7, 4.7, 3.]),
        ]
        .into_iter()
        .enumerate()
        {
            let r = box_mesh(name, a, b);
            let base = m.positions.len() as u32;
            m.positions.extend(r.positions);
            m.groups.push(name.into());
            for f in r.faces {
                m.faces.push(crate::mesh::Face {
                    vertices: f.vertices.iter().map(|v| v + base).collect(),
                    group: g as u32 + 1,
                });
            }
        }
        m.groups.push("notes".into());
        m
    }

    fn find<'a>(
        s: &'a [Surface],
        d: &Design,
        name: &str,
        n: [f64; 3],
        pick: impl Fn(&Surface) -> bool,
    ) -> &'a Surface {
        let hits: Vec<&Surface> = s
            .iter()
            .filter(|x| {
                d.elements[x.element].name == name
                    && (x.frame.normal.into_inner() - Vector3::from(n)).norm() < 1e-6
                    && pick(x)
            })
            .collect();
        assert_eq!(hits.len(), 1, "{name} {n:?}");
        hits[0]
    }

    /// Checks the labels of the surfaces that the two-room building must get right.
    fn check(s: &[Surface], d: &Design, room_a: &str, room_b: &str, low_partition: bool, ox: f64) {
        let z = |x: &Surface| (x.zone.clone(), x.zone_kind);
        let ext = (Some("z_ext_1".to_string()), Some(ZoneKind::Exterior));
        let a = (Some(room_a.to_string()), Some(ZoneKind::Interior));
        let b = (Some(room_b.to_string()), Some(ZoneKind::Interior));
        assert_eq!(z(find(s, d, "w1", [0., -1., 0.], |_| true)), ext);
        assert_eq!(z(find(s, d, "w3", [0., 1., 0.], |_| true)), ext);
        assert_eq!(z(find(s, d, "w5", [1., 0., 0.], |_| true)), ext);
        assert_eq!(z(find(s, d, "w1", [0., 1., 0.], |_| true)), a);
        assert_eq!(z(find(s, d, "w2", [0., 1., 0.], |_| true)), b);
        assert_eq!(z(find(s, d, "w4", [1., 0., 0.], |_| true)), a);
        assert_eq!(z(find(s, d, "w6", [-1., 0., 0.], |_| true)), a);
        assert_eq!(z(find(s, d, "w6", [1., 0., 0.], |_| true)), b);
        assert_eq!(
            z(find(s, d, "s1", [0., 0., 1.], |x| x.centroid.x - ox < 4.0)),
            a
        );
        assert_eq!(
            z(find(s, d, "s1", [0., 0., 1.], |x| x.centroid.x - ox > 4.0)),
            b
        );
        assert_eq!(
            z(find(s, d, "w1", [1., 0., 0.], |x| x.dims()[1] < 2.0)),
            (None, None),
            "jamb reveal"
        );
        assert_eq!(
            z(find(s, d, "w1", [0., 0., 1.], |x| x.dims()[0] < 2.0)),
            (None, None),
            "sill reveal"
        );
        if low_partition {
            assert_eq!(
                z(find(s, d, "w6", [0., 0., 1.], |_| true)),
                (None, None),
                "partition top"
            );
        }
    }

    #[test]
    fn zones_from_mesh_reads_groups_and_warns() {
        let r = zones_from_mesh(&zone_model(), Path::new("z.obj")).unwrap();
        assert_eq!(r.zones.len(), 3);
        assert_eq!(r.zones[0].kind, ZoneKind::Exterior);
        assert_eq!(r.zones[2].kind, ZoneKind::Interior);
        assert!(
            r.warnings.is_empty(),
            "empty group 'notes' has no faces: {:?}",
            r.warnings
        );
        let bad = box_mesh("room", [0.; 3], [1.; 3]);
        assert!(zones_from_mesh(&bad, Path::new("z.obj")).is_err());
    }

    #[test]
    fn mesh_zones_label_two_rooms() {
        for hp in [3.0, 2.0] {
            let d = design_of(&two_rooms(hp));
            let mut s = visible_surfaces(&d, &SurfaceOptions::default());
            let zr = zones_from_mesh(&zone_model(), Path::new("z.obj")).unwrap();
            let derived = assign_zones(&d, &mut s, Some(&zr.zones));
            assert!(derived.is_empty());
            check(&s, &d, "z_in_a", "z_in_b", hp < 3.0, 0.0);
        }
    }

    #[test]
    fn derived_zones_find_two_rooms_even_with_low_partition_and_no_roof() {
        for hp in [3.0, 2.0] {
            let d = design_of(&two_rooms(hp));
            let mut s = visible_surfaces(&d, &SurfaceOptions::default());
            let zones = assign_zones(&d, &mut s, None);
            let rooms: Vec<&Zone> = zones
                .iter()
                .filter(|z| z.kind == ZoneKind::Interior)
                .collect();
            assert_eq!(rooms.len(), 2, "partition height {hp}");
            // Scan order is x-fastest, so the room at small x is found first.
            check(&s, &d, "z_in_1", "z_in_2", hp < 3.0, 0.0);
        }
    }

    #[test]
    fn derived_zones_survive_georeferencing() {
        let d = design_of(
            &two_rooms(2.0)
                .iter()
                .map(|m| shifted(m, [5.0e5, 5.0e6, 0.0]))
                .collect::<Vec<_>>(),
        );
        let mut s = visible_surfaces(&d, &SurfaceOptions::default());
        let zones = assign_zones(&d, &mut s, None);
        assert_eq!(zones.len(), 3);
        check(&s, &d, "z_in_1", "z_in_2", true, 5.0e5);
    }

    #[test]
    fn derived_zones_of_a_200_element_building() {
        let d = design_of(&crate::design::surfaces::tests::grid_building());
        let mut s = visible_surfaces(&d, &SurfaceOptions::default());
        let t = std::time::Instant::now();
        let zones = assign_zones(&d, &mut s, None);
        let dt = t.elapsed().as_secs_f64();
        let rooms = zones
            .iter()
            .filter(|z| z.kind == ZoneKind::Interior)
            .count();
        let unzoned = s.iter().filter(|x| x.zone.is_none()).count();
        println!(
            "200 elements: {rooms} rooms, {unzoned} of {} surfaces unzoned, {dt:.3} s",
            s.len()
        );
        assert_eq!(rooms, 4 * 36);
        // Every room-floor part faces a room, each a different one.
        let mut floor_rooms: Vec<&str> = s
            .iter()
            .filter(|x| x.frame.normal.z > 0.99 && d.elements[x.element].name.starts_with('s'))
            .filter_map(|x| x.zone.as_deref())
            .collect();
        floor_rooms.sort_unstable();
        floor_rooms.dedup();
        assert_eq!(floor_rooms.len(), 4 * 36);
    }

    #[test]
    fn point_in_mesh_and_distance() {
        let m = TriMesh::new(&box_mesh("b", [0.; 3], [1.; 3]), &Vector3::zeros());
        assert!(m.contains(&Point3::new(0.5, 0.5, 0.5)));
        assert!(m.contains(&Point3::new(0.5, 0.5, 0.999)));
        assert!(!m.contains(&Point3::new(0.5, 0.5, 1.001)));
        assert!((m.distance(&Point3::new(0.5, 0.5, 1.25)) - 0.25).abs() < 1e-12);
        assert!((m.distance(&Point3::new(2.0, 2.0, 0.5)) - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn majority_is_deterministic() {
        assert_eq!(majority(&[Some(1), Some(2), Some(2)]), Some(2));
        assert_eq!(majority(&[Some(1), Some(2)]), Some(1));
        assert_eq!(majority(&[None, Some(2)]), None);
        assert_eq!(majority(&[]), None);
    }
}
