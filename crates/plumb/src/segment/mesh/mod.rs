//! Coplanar region segmentation of meshes.
//!
//! Region growing over vertex adjacency, seeded from the largest face. A neighbouring face joins
//! a region when its normal is within `max_angle_deg` of the region's area-weighted mean normal
//! and all its vertices lie within `plane_tol` of the region's current plane (through the
//! area-weighted centroid, along the mean normal). Testing against the region rather than the
//! neighbour keeps regions from drifting around curved or stepped geometry.
//! Faces are tested against the plane as it was when they joined; the final plane moves a
//! little as the region grows, so on noisy scans a few early faces can end slightly outside
//! the tolerances of the final plane (on the RGB-D test mesh: 2.3 cm and 21 degrees at worst,
//! medians 2 mm and 3 degrees).
//!
//! Run [`crate::repair::repair`] first: faces are adjacent only when they share a vertex, so
//! unwelded duplicates split a surface, and zero-area or sliver faces bridge separate surfaces.
//! Two coplanar faces of different surfaces that share vertices (a column flush with a wall)
//! become one region; that is right for a scan mesh, where the seam cannot be seen. Use
//! [`coplanar_regions_by_group`] to keep groups apart.

use crate::design::Surface;
use crate::geom::{Plane, PlaneFrame, Point2, Point3, UnitVector3, Vector3};
use crate::mesh::Mesh;
use std::collections::HashMap;

/// Thresholds for coplanar region growing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentOptions {
    /// Largest angle (degrees) between a face normal and the region's mean normal.
    pub max_angle_deg: f64,
    /// Largest distance (metres) of a joining face's vertices from the region's plane.
    pub plane_tol: f64,
    /// Regions with less area (m²) are left out of the result.
    pub min_region_area: f64,
}

impl Default for SegmentOptions {
    fn default() -> Self {
        SegmentOptions {
            max_angle_deg: 15.0,
            plane_tol: 0.02,
            min_region_area: 1e-3,
        }
    }
}

/// A set of connected, nearly coplanar faces.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshRegion {
    /// Face indices into the mesh, ascending.
    pub faces: Vec<u32>,
    /// Area-weighted plane: normal along the faces' mean normal, through their area centroid.
    pub plane: Plane,
    /// Sum of the face areas, m².
    pub area: f64,
}

/// What segmentation left out.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SegmentStats {
    /// Regions grown, including the small ones.
    pub regions_grown: usize,
    /// Regions below `min_region_area`, left out of the result.
    pub regions_dropped_small: usize,
    /// Area of the left-out small regions, m².
    pub area_dropped_small: f64,
    /// Faces without a normal (zero area or bad indices), never part of a region.
    pub faces_without_normal: usize,
}

/// Coplanar regions of the whole mesh, ignoring groups; by decreasing area.
///
/// ```
/// use plumb::geom::Point3;
/// use plumb::mesh::{Face, Mesh};
/// use plumb::segment::{coplanar_regions, region_surfaces, SegmentOptions};
///
/// // A floor quad and a wall quad sharing an edge: two regions.
/// let positions = [[0., 0., 0.], [2., 0., 0.], [2., 1., 0.], [0., 1., 0.], [2., 0., 1.], [0., 0., 1.]]
///     .map(|[x, y, z]| Point3::new(x, y, z))
///     .to_vec();
/// let faces = vec![
///     Face { vertices: vec![0, 1, 2, 3], group: 0 },
///     Face { vertices: vec![0, 5, 4, 1], group: 0 },
/// ];
/// let mesh = Mesh { positions, faces, groups: vec![String::new()] };
/// let regions = coplanar_regions(&mesh, &SegmentOptions::default());
/// assert_eq!(regions.len(), 2);
/// let surfaces = region_surfaces(&mesh, &regions);
/// assert_eq!(surfaces[1].dims(), [2.0, 1.0]);
/// ```
pub fn coplanar_regions(mesh: &Mesh, opts: &SegmentOptions) -> Vec<MeshRegion> {
    segment_mesh(mesh, opts, false).0
}

/// Coplanar regions that never mix faces of different groups; by decreasing area.
pub fn coplanar_regions_by_group(mesh: &Mesh, opts: &SegmentOptions) -> Vec<MeshRegion> {
    segment_mesh(mesh, opts, true).0
}

/// Coplanar regions (by decreasing area, ties in seed order) and what was left out.
pub fn segment_mesh(
    mesh: &Mesh,
    opts: &SegmentOptions,
    by_group: bool,
) -> (Vec<MeshRegion>, SegmentStats) {
    let origin = mesh
        .positions
        .first()
        .copied()
        .unwrap_or_else(Point3::origin);
    let faces = face_data(mesh, &origin);
    let adj = VertexFaces::new(mesh);
    let mut stats = SegmentStats {
        faces_without_normal: faces.iter().filter(|f| f.is_none()).count(),
        ..Default::default()
    };

    let mut seeds: Vec<usize> = (0..faces.len()).filter(|&i| faces[i].is_some()).collect();
    seeds.sort_by(|&a, &b| {
        area_of(&faces, b)
            .total_cmp(&area_of(&faces, a))
            .then(a.cmp(&b))
    });

    let mut owner = vec![u32::MAX; faces.len()];
    let mut queued = vec![u32::MAX; faces.len()];
    let mut regions = Vec::new();
    for seed in seeds {
        if owner[seed] != u32::MAX {
            continue;
        }
        let id = regions.len() as u32;
        let group = if by_group {
            mesh.faces.get(seed).map(|f| f.group)
        } else {
            None
        };
        let grown = grow(
            mesh,
            &faces,
            &adj,
            seed,
            id,
            group,
            opts,
            &mut owner,
            &mut queued,
        );
        regions.push(grown);
    }
    stats.regions_grown = regions.len();

    let mut out: Vec<MeshRegion> = Vec::with_capacity(regions.len());
    for r in regions {
        if r.area < opts.min_region_area {
            stats.regions_dropped_small += 1;
            stats.area_dropped_small += r.area;
        } else {
            out.push(r);
        }
    }
    out.sort_by(|a, b| b.area.total_cmp(&a.area));
    (out, stats)
}

/// Per-face unit normal, area and area centroid (relative to the mesh's local origin).
#[derive(Debug, Clone, Copy)]
struct FaceData {
    normal: Vector3<f64>,
    area: f64,
    centroid: Vector3<f64>,
}

fn area_of(faces: &[Option<FaceData>], i: usize) -> f64 {
    faces.get(i).copied().flatten().map_or(0.0, |f| f.area)
}

fn face_data(mesh: &Mesh, origin: &Point3<f64>) -> Vec<Option<FaceData>> {
    mesh.faces
        .iter()
        .map(|f| {
            let pts = local_points(mesh, &f.vertices, origin)?;
            let (raw, centroid) = area_vector_and_centroid(&pts);
            let len = raw.norm();
            (len > 1e-15 && len.is_finite()).then(|| FaceData {
                normal: raw / len,
                area: 0.5 * len,
                centroid,
            })
        })
        .collect()
}

/// Face corners relative to `origin`; `None` when an index is out of range.
fn local_points(mesh: &Mesh, ids: &[u32], origin: &Point3<f64>) -> Option<Vec<Vector3<f64>>> {
    ids.iter()
        .map(|&i| mesh.positions.get(i as usize).map(|p| p - origin))
        .collect()
}

/// Newell vector (twice the area along the normal) and area centroid of a planar polygon,
/// from a fan around the vertex mean (correct for non-convex faces).
fn area_vector_and_centroid(pts: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
    let n = pts.len();
    if n == 0 {
        return (Vector3::zeros(), Vector3::zeros());
    }
    let m = pts.iter().sum::<Vector3<f64>>() / n as f64;
    let mut raw = Vector3::zeros();
    for i in 0..n {
        raw += (pts[i] - m).cross(&(pts[(i + 1) % n] - m));
    }
    let Some(dir) = raw.try_normalize(1e-300) else {
        return (raw, m);
    };
    let (mut w, mut c) = (0.0, Vector3::zeros());
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        let wi = (a - m).cross(&(b - m)).dot(&dir);
        w += wi;
        c += (m + a + b) * (wi / 3.0);
    }
    let centroid = if w.abs() > 1e-300 { c / w } else { m };
    (raw, centroid)
}

/// Faces around each vertex (compressed rows, ascending face index).
struct VertexFaces {
    start: Vec<usize>,
    faces: Vec<u32>,
}

impl VertexFaces {
    fn new(mesh: &Mesh) -> Self {
        let nv = mesh.positions.len();
        let mut count = vec![0usize; nv + 1];
        for f in &mesh.faces {
            for &v in &f.vertices {
                if let Some(c) = count.get_mut(v as usize + 1).filter(|_| (v as usize) < nv) {
                    *c += 1;
                }
            }
        }
        for i in 0..nv {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut faces = vec![0u32; count[nv]];
        for (fi, f) in mesh.faces.iter().enumerate() {
            for &v in &f.vertices {
                if let Some(slot) = fill.get_mut(v as usize).filter(|_| (v as usize) < nv) {
                    faces[*slot] = fi as u32;
                    *slot += 1;
                }
            }
        }
        VertexFaces {
            start: count,
            faces,
        }
    }

    fn of(&self, v: u32) -> &[u32] {
        let v = v as usize;
        match (self.start.get(v), self.start.get(v + 1)) {
            (Some(&a), Some(&b)) => &self.faces[a..b],
            _ => &[],
        }
    }
}

/// Running area-weighted sums of a growing region.
struct Accum {
    sum_an: Vector3<f64>,
    sum_a: f64,
    sum_ac: Vector3<f64>,
    fallback: Vector3<f64>,
}

impl Accum {
    fn add(&mut self, f: &FaceData) {
        self.sum_an += f.normal * f.area;
        self.sum_a += f.area;
        self.sum_ac += f.centroid * f.area;
    }

    fn normal(&self) -> Vector3<f64> {
        self.sum_an.try_normalize(1e-12).unwrap_or(self.fallback)
    }

    fn centroid(&self) -> Vector3<f64> {
        self.sum_ac / self.sum_a
    }
}

/// Grows one region from `seed` (breadth first, ascending face order within a vertex).
/// A face rejected while the region was small is queued again when another neighbour joins.
#[allow(clippy::too_many_arguments)]
fn grow(
    mesh: &Mesh,
    faces: &[Option<FaceData>],
    adj: &VertexFaces,
    seed: usize,
    id: u32,
    group: Option<u32>,
    opts: &SegmentOptions,
    owner: &mut [u32],
    queued: &mut [u32],
) -> MeshRegion {
    let origin = mesh
        .positions
        .first()
        .copied()
        .unwrap_or_else(Point3::origin);
    let cos_max = opts.max_angle_deg.to_radians().cos();
    let seed_fd = faces[seed].unwrap_or(FaceData {
        normal: Vector3::z(),
        area: 0.0,
        centroid: Vector3::zeros(),
    });
    let mut acc = Accum {
        sum_an: Vector3::zeros(),
        sum_a: 0.0,
        sum_ac: Vector3::zeros(),
        fallback: seed_fd.normal,
    };
    let mut members = Vec::new();
    let mut queue = std::collections::VecDeque::from([seed as u32]);
    queued[seed] = id;
    while let Some(fi) = queue.pop_front() {
        let i = fi as usize;
        queued[i] = u32::MAX;
        let (Some(fd), Some(face)) = (faces[i], mesh.faces.get(i)) else {
            continue;
        };
        if owner[i] != u32::MAX {
            continue;
        }
        if !members.is_empty()
            && !fits(
                mesh,
                &face.vertices,
                &fd,
                &acc,
                &origin,
                cos_max,
                opts.plane_tol,
            )
        {
            continue;
        }
        owner[i] = id;
        acc.add(&fd);
        members.push(fi);
        for &v in &face.vertices {
            for &g in adj.of(v) {
                let gi = g as usize;
                let same_group =
                    group.is_none_or(|gr| mesh.faces.get(gi).is_some_and(|f| f.group == gr));
                if owner[gi] == u32::MAX
                    && queued[gi] != id
                    && faces[gi].is_some()
                    && same_group
                    && touch_along_segment(mesh, face, mesh.faces.get(gi), v)
                {
                    queued[gi] = id;
                    queue.push_back(g);
                }
            }
        }
    }
    members.sort_unstable();
    let normal = UnitVector3::new_unchecked(acc.normal());
    MeshRegion {
        faces: members,
        plane: Plane::from_point_normal(&(origin + acc.centroid()), normal),
        area: acc.sum_a,
    }
}

/// True when two faces sharing vertex `v` also share a piece of boundary through it: an edge
/// from `v` of one runs the same way as an edge from `v` of the other. That is a shared edge,
/// or the T-junction left where repair dropped a sliver; two coplanar faces that only touch at
/// a corner (two beam undersides meeting at a column corner) stay apart, as they are apart in
/// the building.
fn touch_along_segment(
    mesh: &Mesh,
    a: &crate::mesh::Face,
    b: Option<&crate::mesh::Face>,
    v: u32,
) -> bool {
    let Some(b) = b else { return false };
    let dirs = |f: &crate::mesh::Face| -> Vec<Vector3<f64>> {
        let n = f.vertices.len();
        let Some(k) = f.vertices.iter().position(|&x| x == v) else {
            return Vec::new();
        };
        let p = mesh.positions[v as usize];
        [f.vertices[(k + 1) % n], f.vertices[(k + n - 1) % n]]
            .iter()
            .filter_map(|&w| mesh.positions.get(w as usize))
            .filter_map(|q| (q - p).try_normalize(1e-12))
            .collect()
    };
    let (da, db) = (dirs(a), dirs(b));
    da.iter().any(|x| db.iter().any(|y| x.dot(y) > 1.0 - 1e-6))
}

/// Whether a face may join: close in angle to the region's mean normal and within the
/// plane tolerance of the region's current plane at every corner.
fn fits(
    mesh: &Mesh,
    ids: &[u32],
    fd: &FaceData,
    acc: &Accum,
    origin: &Point3<f64>,
    cos_max: f64,
    tol: f64,
) -> bool {
    let n = acc.normal();
    if fd.normal.dot(&n) < cos_max {
        return false;
    }
    let c = acc.centroid();
    ids.iter().all(|&v| {
        mesh.positions
            .get(v as usize)
            .is_some_and(|p| ((p - origin) - c).dot(&n).abs() <= tol)
    })
}

/// Design-style surfaces of mesh regions: id `r{k}` with `k` the index into `regions`, element
/// index 0 (a scan mesh has no elements), frame on the region plane with the contract's axes
/// and the faces' normal, rings from the region boundary (outer counter-clockwise, holes
/// clockwise, exactly collinear corners removed), area the sum of face areas. Every hole is
/// kept; see [`region_surfaces_with`] to leave out the specks a noisy scan mesh leaves.
pub fn region_surfaces(mesh: &Mesh, regions: &[MeshRegion]) -> Vec<Surface> {
    region_surfaces_with(mesh, regions, 0.0)
}

/// Like [`region_surfaces`], but holes smaller than `min_hole_area` (m²) are left out of the
/// rings (single rejected faces and dropped slivers inside a scan region; the area stays the
/// sum of face areas).
pub fn region_surfaces_with(
    mesh: &Mesh,
    regions: &[MeshRegion],
    min_hole_area: f64,
) -> Vec<Surface> {
    regions
        .iter()
        .enumerate()
        .filter_map(|(k, r)| region_surface(mesh, k, r, min_hole_area))
        .collect()
}

fn region_surface(mesh: &Mesh, k: usize, r: &MeshRegion, min_hole_area: f64) -> Option<Surface> {
    let first = r
        .faces
        .iter()
        .find_map(|&f| mesh.faces.get(f as usize))
        .and_then(|f| f.vertices.first())?;
    let origin = *mesh.positions.get(*first as usize)?;
    let (mut w, mut c) = (0.0, Vector3::zeros());
    for &fi in &r.faces {
        let Some(pts) = mesh
            .faces
            .get(fi as usize)
            .and_then(|f| local_points(mesh, &f.vertices, &origin))
        else {
            continue;
        };
        let (raw, centroid) = area_vector_and_centroid(&pts);
        let a = 0.5 * raw.norm();
        w += a;
        c += centroid * a;
    }
    let centroid = if w > 0.0 { origin + c / w } else { origin };
    let frame = PlaneFrame::with_surface_axes(centroid, r.plane.normal);

    let mut extent = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
    for &fi in &r.faces {
        for &v in mesh
            .faces
            .get(fi as usize)
            .map_or(&[][..], |f| &f.vertices[..])
        {
            if let Some(p) = mesh.positions.get(v as usize) {
                let q = frame.to_2d(p);
                for (e, x) in extent.iter_mut().zip([q.x, q.y]) {
                    e[0] = e[0].min(x);
                    e[1] = e[1].max(x);
                }
            }
        }
    }
    let loops = boundary_loops(mesh, &r.faces);
    let mut rings = rings_in_frame(mesh, &loops, &frame);
    let holes = rings.split_off(rings.len().min(1));
    rings.extend(
        holes
            .into_iter()
            .filter(|r| signed_area_2d(r).abs() >= min_hole_area),
    );
    Some(Surface {
        id: format!("r{k}"),
        element: 0,
        frame,
        rings,
        centroid,
        area: r.area,
        extent,
        zone: None,
        zone_kind: None,
    })
}

/// Closed loops of the region's boundary edges (edges used once among its faces), each
/// following the faces' orientation. At a vertex with several outgoing boundary edges the
/// lowest-numbered free edge is taken, which keeps the result deterministic.
pub fn boundary_loops(mesh: &Mesh, faces: &[u32]) -> Vec<Vec<u32>> {
    let mut uses: HashMap<(u32, u32), (u32, (u32, u32))> = HashMap::new();
    for &fi in faces {
        let Some(f) = mesh.faces.get(fi as usize) else {
            continue;
        };
        let n = f.vertices.len();
        for i in 0..n {
            let (a, b) = (f.vertices[i], f.vertices[(i + 1) % n]);
            if a == b {
                continue;
            }
            let e = uses.entry((a.min(b), a.max(b))).or_insert((0, (a, b)));
            e.0 += 1;
        }
    }
    let mut edges: Vec<(u32, u32)> = uses
        .values()
        .filter(|(c, _)| *c == 1)
        .map(|(_, e)| *e)
        .collect();
    edges.sort_unstable();
    let mut out_of: HashMap<u32, Vec<usize>> = HashMap::new();
    for (i, &(a, _)) in edges.iter().enumerate() {
        out_of.entry(a).or_default().push(i);
    }
    let mut used = vec![false; edges.len()];
    let mut loops = Vec::new();
    for start in 0..edges.len() {
        if used[start] {
            continue;
        }
        let mut ring = Vec::new();
        let mut cur = start;
        loop {
            used[cur] = true;
            let (a, b) = edges[cur];
            ring.push(a);
            if b == edges[start].0 {
                break;
            }
            let next = out_of
                .get(&b)
                .and_then(|v| v.iter().copied().find(|&e| !used[e]));
            match next {
                Some(e) => cur = e,
                // Inconsistently oriented faces can leave an open chain; close it as it is.
                None => break,
            }
        }
        if ring.len() >= 3 {
            loops.push(ring);
        }
    }
    loops
}

/// Loops projected into the frame, collinear corners removed, the largest counter-clockwise
/// first and the rest clockwise.
fn rings_in_frame(mesh: &Mesh, loops: &[Vec<u32>], frame: &PlaneFrame) -> Vec<Vec<Point2<f64>>> {
    let mut rings: Vec<(f64, Vec<Point2<f64>>)> = loops
        .iter()
        .map(|l| {
            l.iter()
                .filter_map(|&v| mesh.positions.get(v as usize))
                .map(|p| frame.to_2d(p))
                .collect::<Vec<_>>()
        })
        .map(drop_collinear)
        .filter(|r| r.len() >= 3)
        .map(|r| (signed_area_2d(&r), r))
        .collect();
    let Some(outer) = (0..rings.len()).max_by(|&a, &b| {
        rings[a]
            .0
            .abs()
            .total_cmp(&rings[b].0.abs())
            .then(b.cmp(&a))
    }) else {
        return Vec::new();
    };
    let first = rings.remove(outer);
    std::iter::once((first, true))
        .chain(rings.into_iter().map(|r| (r, false)))
        .map(|((a, mut r), ccw)| {
            if (a > 0.0) != ccw {
                r.reverse();
            }
            r
        })
        .collect()
}

/// Signed area of a 2D ring (positive when counter-clockwise).
pub fn signed_area_2d(r: &[Point2<f64>]) -> f64 {
    let n = r.len();
    0.5 * (0..n)
        .map(|i| r[i].x * r[(i + 1) % n].y - r[(i + 1) % n].x * r[i].y)
        .sum::<f64>()
}

/// Removes corners that lie on the line through their neighbours (densified edges).
fn drop_collinear(mut r: Vec<Point2<f64>>) -> Vec<Point2<f64>> {
    let mut changed = true;
    while changed && r.len() > 3 {
        changed = false;
        let n = r.len();
        for i in 0..n {
            let (a, b, c) = (r[(i + n - 1) % n], r[i], r[(i + 1) % n]);
            let (ab, ac) = (b - a, c - a);
            let len = ac.norm();
            let off_line = (ab.x * ac.y - ab.y * ac.x).abs() / len.max(1e-300);
            if off_line <= 1e-9 * (1.0 + len) {
                r.remove(i);
                changed = true;
                break;
            }
        }
    }
    r
}

#[cfg(test)]
mod tests;
