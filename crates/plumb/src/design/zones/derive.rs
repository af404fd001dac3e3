//! Zones derived from the design on a voxel grid, for designs without zone meshes.

use crate::design::{Design, Zone, ZoneKind};
use crate::geom::{Aabb, Point3, Vector3};
use crate::mesh::Mesh;
use crate::spatial::BoxTree;
use std::collections::{HashMap, VecDeque};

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
