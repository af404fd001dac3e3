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
mod tests {
    use super::*;
    use crate::geom::angle_deg;
    use crate::mesh::Face;
    use crate::repair::{repair, RepairOptions};

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    /// Adds a planar grid face (corner `o`, edges `a`, `b`; normal a × b) split into
    /// `n` x `n` quads (or 2 n² triangles), welding against existing vertices exactly.
    fn add_grid(
        m: &mut Mesh,
        o: Point3<f64>,
        a: Vector3<f64>,
        b: Vector3<f64>,
        n: usize,
        tris: bool,
        group: u32,
    ) {
        let mut idx = vec![vec![0u32; n + 1]; n + 1];
        for (i, row) in idx.iter_mut().enumerate() {
            for (j, slot) in row.iter_mut().enumerate() {
                let q = o + a * (i as f64 / n as f64) + b * (j as f64 / n as f64);
                *slot = match m.positions.iter().position(|x| (x - q).norm() < 1e-12) {
                    Some(k) => k as u32,
                    None => {
                        m.positions.push(q);
                        (m.positions.len() - 1) as u32
                    }
                };
            }
        }
        for i in 0..n {
            for j in 0..n {
                let (v00, v10, v11, v01) =
                    (idx[i][j], idx[i + 1][j], idx[i + 1][j + 1], idx[i][j + 1]);
                if tris {
                    m.faces.push(Face {
                        vertices: vec![v00, v10, v11],
                        group,
                    });
                    m.faces.push(Face {
                        vertices: vec![v00, v11, v01],
                        group,
                    });
                } else {
                    m.faces.push(Face {
                        vertices: vec![v00, v10, v11, v01],
                        group,
                    });
                }
            }
        }
    }

    /// Axis-aligned box with outward faces, each face an n x n grid.
    fn add_box(m: &mut Mesh, lo: Point3<f64>, size: Vector3<f64>, n: usize, tris: bool) {
        let (x, y, z) = (
            Vector3::x() * size.x,
            Vector3::y() * size.y,
            Vector3::z() * size.z,
        );
        let hi = lo + size;
        add_grid(m, lo, y, x, n, tris, 0); // bottom, -z
        add_grid(m, lo + z, x, y, n, tris, 0); // top, +z
        add_grid(m, lo, x, z, n, tris, 0); // front, -y
        add_grid(m, hi, -z, -x, n, tris, 0); // back, +y
        add_grid(m, lo, z, y, n, tris, 0); // left, -x
        add_grid(m, hi, -y, -z, n, tris, 0); // right, +x
    }

    fn new_mesh() -> Mesh {
        Mesh {
            groups: vec!["".into()],
            ..Mesh::default()
        }
    }

    fn opts() -> SegmentOptions {
        SegmentOptions::default()
    }

    fn assert_axis_normals(m: &Mesh, regions: &[MeshRegion]) {
        for r in regions {
            let n = r.plane.normal;
            assert!(
                n.x.abs().max(n.y.abs()).max(n.z.abs()) > 1.0 - 1e-12,
                "normal {n:?}"
            );
            for &f in &r.faces {
                let fnrm = m.face_normal(&m.faces[f as usize]).unwrap();
                assert!(fnrm.dot(&n) > 0.999);
            }
        }
    }

    #[test]
    fn box_of_six_quads_gives_six_regions() {
        let mut m = new_mesh();
        add_box(&mut m, p(0., 0., 0.), Vector3::new(2., 3., 4.), 1, false);
        let r = coplanar_regions(&m, &opts());
        assert_eq!(r.len(), 6);
        let areas: Vec<f64> = r.iter().map(|r| r.area).collect();
        for (a, e) in areas.iter().zip([12., 12., 8., 8., 6., 6.]) {
            assert!((a - e).abs() < 1e-9, "{areas:?}");
        }
        assert_axis_normals(&m, &r);
    }

    #[test]
    fn densified_triangulated_box_gives_six_regions() {
        let mut m = new_mesh();
        add_box(&mut m, p(0., 0., 0.), Vector3::new(2., 3., 4.), 5, true);
        assert_eq!(m.faces.len(), 6 * 50);
        let r = coplanar_regions(&m, &opts());
        assert_eq!(r.len(), 6);
        assert!(r.iter().all(|r| r.faces.len() == 50));
        assert!((r.iter().map(|r| r.area).sum::<f64>() - 52.0).abs() < 1e-9);
        assert_axis_normals(&m, &r);
        let top = r.iter().find(|r| r.plane.normal.z > 0.5).unwrap();
        assert!((top.plane.offset - 4.0).abs() < 1e-12);
    }

    #[test]
    fn unwelded_seam_splits_a_wall_until_repaired() {
        // A 2 x 1 wall; its right half uses copies of the seam vertices 0.3 mm off.
        let mut m = new_mesh();
        add_grid(
            &mut m,
            p(0., 0., 0.),
            Vector3::x(),
            Vector3::z(),
            4,
            true,
            0,
        );
        let mut right = new_mesh();
        add_grid(
            &mut right,
            p(1.0003, 0., 0.),
            Vector3::x(),
            Vector3::z(),
            4,
            true,
            0,
        );
        let off = m.positions.len() as u32;
        m.positions.extend(right.positions);
        m.faces.extend(right.faces.into_iter().map(|f| Face {
            vertices: f.vertices.iter().map(|v| v + off).collect(),
            group: 0,
        }));
        assert_eq!(coplanar_regions(&m, &opts()).len(), 2);
        let (fixed, stats) = repair(&m, &RepairOptions::default());
        assert_eq!(stats.welded, 5);
        let r = coplanar_regions(&fixed, &opts());
        assert_eq!(r.len(), 1);
        assert!((r[0].area - 2.0).abs() < 1e-3);
    }

    /// Grouping the thesis way: union of faces that share a vertex with normals within 15
    /// degrees of each other; a face without a normal (zero area) matches anything.
    fn naive_groups(m: &Mesh) -> usize {
        let n = m.faces.len();
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(p: &mut [usize], i: usize) -> usize {
            let mut i = i;
            while p[i] != i {
                p[i] = p[p[i]];
                i = p[i];
            }
            i
        }
        let normals: Vec<_> = m.faces.iter().map(|f| m.face_normal(f)).collect();
        let adj = VertexFaces::new(m);
        for (i, f) in m.faces.iter().enumerate() {
            for &v in &f.vertices {
                for &j in adj.of(v) {
                    let ok = match (normals[i], normals[j as usize]) {
                        (Some(a), Some(b)) => angle_deg(&a, &b) <= 15.0,
                        _ => true,
                    };
                    if ok {
                        let (a, b) = (find(&mut parent, i), find(&mut parent, j as usize));
                        parent[a] = b;
                    }
                }
            }
        }
        (0..n).filter(|&i| find(&mut parent, i) == i).count()
    }

    fn two_boxes_with_bridge(apex: Point3<f64>) -> Mesh {
        let mut m = new_mesh();
        add_box(&mut m, p(0., 0., 0.), Vector3::new(1., 1., 1.), 2, true);
        add_box(&mut m, p(2., 0., 0.), Vector3::new(1., 1., 1.), 2, true);
        let a = m
            .positions
            .iter()
            .position(|q| *q == p(1., 0., 1.))
            .unwrap() as u32;
        let b = m
            .positions
            .iter()
            .position(|q| *q == p(2., 0., 1.))
            .unwrap() as u32;
        m.positions.push(apex);
        m.faces.push(Face {
            vertices: vec![a, (m.positions.len() - 1) as u32, b],
            group: 0,
        });
        m
    }

    #[test]
    fn zero_area_bridge_merges_naive_grouping_until_repaired() {
        let m = two_boxes_with_bridge(p(1.5, 0., 1.));
        // Naively the normal-less sliver glues the six box faces meeting at its two corners
        // (both tops, both fronts, the facing sides) into one group: 12 surfaces read as 7.
        assert_eq!(naive_groups(&m), 7);
        let (fixed, stats) = repair(&m, &RepairOptions::default());
        assert_eq!(stats.dropped_zero_area, 1);
        assert_eq!(naive_groups(&fixed), 12);
        assert_eq!(coplanar_regions(&fixed, &opts()).len(), 12);
    }

    #[test]
    fn sliver_touching_only_corners_does_not_bridge_coplanar_tops() {
        // A real (5e-5 m²) but 0.1 mm thin triangle facing up, coplanar with both tops, touching
        // each box only at a corner: adjacency needs shared boundary, so it bridges nothing, and
        // repair drops it as a sliver.
        let m = two_boxes_with_bridge(p(1.5, -1e-4, 1.));
        let before = coplanar_regions(&m, &opts());
        assert_eq!(before.len(), 12);
        assert!(
            before.iter().all(|r| r.area < 1.0 + 1e-3),
            "tops must not merge"
        );
        let (fixed, stats) = repair(&m, &RepairOptions::default());
        assert_eq!(stats.dropped_sliver, 1);
        let after = coplanar_regions(&fixed, &opts());
        assert_eq!(after.len(), 12);
        assert!(after.iter().all(|r| (r.area - 1.0).abs() < 1e-9));
    }

    #[test]
    fn five_cm_step_gives_three_regions() {
        let mut m = new_mesh();
        add_grid(
            &mut m,
            p(0., 0., 0.),
            Vector3::x(),
            Vector3::y(),
            3,
            true,
            0,
        );
        add_grid(
            &mut m,
            p(1., 0., 0.),
            Vector3::z() * 0.05,
            Vector3::y(),
            3,
            true,
            0,
        );
        add_grid(
            &mut m,
            p(1., 0., 0.05),
            Vector3::x(),
            Vector3::y(),
            3,
            true,
            0,
        );
        let r = coplanar_regions(&m, &opts());
        assert_eq!(r.len(), 3);
        let mut offsets: Vec<f64> = r
            .iter()
            .filter(|r| r.plane.normal.z > 0.99)
            .map(|r| r.plane.offset)
            .collect();
        offsets.sort_by(f64::total_cmp);
        assert_eq!(offsets.len(), 2);
        assert!((offsets[0] - 0.0).abs() < 1e-12 && (offsets[1] - 0.05).abs() < 1e-12);
    }

    #[test]
    fn gentle_fold_beyond_plane_tolerance_does_not_join() {
        // Second face rises 5 cm over 1 m (2.9 degrees): within the angle, beyond the plane.
        let pos = vec![
            p(0., 0., 0.),
            p(1., 0., 0.),
            p(1., 1., 0.),
            p(0., 1., 0.),
            p(-1., 0., 0.05),
            p(-1., 1., 0.05),
        ];
        let m = Mesh {
            positions: pos,
            faces: vec![
                Face {
                    vertices: vec![0, 1, 2, 3],
                    group: 0,
                },
                Face {
                    vertices: vec![4, 0, 3, 5],
                    group: 0,
                },
            ],
            groups: vec!["".into()],
        };
        assert_eq!(coplanar_regions(&m, &opts()).len(), 2);
        let loose = SegmentOptions {
            plane_tol: 0.06,
            ..opts()
        };
        assert_eq!(coplanar_regions(&m, &loose).len(), 1);
    }

    #[test]
    fn regions_do_not_drift_around_a_cylinder() {
        // 30 facets of 12 degrees each: neighbour-to-neighbour all are within 15 degrees.
        let mut m = new_mesh();
        let k = 30;
        for i in 0..k {
            let t = std::f64::consts::TAU * i as f64 / k as f64;
            m.positions.push(p(t.cos(), t.sin(), 0.));
            m.positions.push(p(t.cos(), t.sin(), 1.));
        }
        for i in 0..k as u32 {
            let j = (i + 1) % k as u32;
            m.faces.push(Face {
                vertices: vec![2 * i, 2 * j, 2 * j + 1, 2 * i + 1],
                group: 0,
            });
        }
        assert_eq!(naive_groups(&m), 1);
        let loose = SegmentOptions {
            plane_tol: 10.0,
            ..opts()
        };
        let r = coplanar_regions(&m, &loose);
        assert!(r.len() >= 10, "{} regions", r.len());
        for reg in &r {
            for &f in &reg.faces {
                let n = m.face_normal(&m.faces[f as usize]).unwrap();
                assert!(angle_deg(&n, &reg.plane.normal) <= 15.0 + 1e-9);
            }
        }
        assert_eq!(r.iter().map(|r| r.faces.len()).sum::<usize>(), k);
    }

    #[test]
    fn groups_are_kept_apart_only_when_asked() {
        let mut m = new_mesh();
        m.groups.push("col".into());
        add_grid(
            &mut m,
            p(0., 0., 0.),
            Vector3::x(),
            Vector3::z(),
            2,
            true,
            0,
        );
        add_grid(
            &mut m,
            p(1., 0., 0.),
            Vector3::x() * 0.5,
            Vector3::z(),
            2,
            true,
            1,
        );
        assert_eq!(coplanar_regions(&m, &opts()).len(), 1);
        let r = coplanar_regions_by_group(&m, &opts());
        assert_eq!(r.len(), 2);
        assert!((r[0].area - 1.0).abs() < 1e-12 && (r[1].area - 0.5).abs() < 1e-12);
    }

    #[test]
    fn small_regions_are_dropped_and_counted() {
        let mut m = new_mesh();
        add_grid(
            &mut m,
            p(0., 0., 0.),
            Vector3::x(),
            Vector3::y(),
            1,
            false,
            0,
        );
        add_grid(
            &mut m,
            p(5., 0., 0.),
            Vector3::x() * 0.01,
            Vector3::y() * 0.01,
            1,
            false,
            0,
        );
        let (r, s) = segment_mesh(&m, &opts(), false);
        assert_eq!(r.len(), 1);
        assert_eq!((s.regions_grown, s.regions_dropped_small), (2, 1));
        assert!((s.area_dropped_small - 1e-4).abs() < 1e-12);
    }

    #[test]
    fn zero_area_faces_are_never_seeds() {
        let m = Mesh {
            positions: vec![p(0., 0., 0.), p(1., 0., 0.), p(2., 0., 0.)],
            faces: vec![
                Face {
                    vertices: vec![0, 1, 2],
                    group: 0,
                },
                Face {
                    vertices: vec![0, 1, 7],
                    group: 0,
                },
            ],
            groups: vec!["".into()],
        };
        let (r, s) = segment_mesh(&m, &opts(), false);
        assert!(r.is_empty());
        assert_eq!(s.faces_without_normal, 2);
    }

    fn l_shape_wall() -> Mesh {
        // L in the y = 0 wall, facing -y: u = x, v = z.
        let pts = [[0., 0.], [2., 0.], [2., 1.], [1., 1.], [1., 2.], [0., 2.]];
        Mesh {
            positions: pts.iter().map(|&[x, z]| p(x, 0., z)).collect(),
            faces: vec![Face {
                vertices: (0..6).collect(),
                group: 0,
            }],
            groups: vec!["".into()],
        }
    }

    #[test]
    fn l_shaped_face_gives_one_region_with_six_corners() {
        for m in [l_shape_wall(), l_shape_wall().triangulated()] {
            let r = coplanar_regions(&m, &opts());
            assert_eq!(r.len(), 1);
            let s = &region_surfaces(&m, &r)[0];
            assert_eq!(s.id, "r0");
            assert_eq!(s.rings.len(), 1);
            assert_eq!(s.rings[0].len(), 6);
            assert!((signed_area_2d(&s.rings[0]) - 3.0).abs() < 1e-12);
            assert!((s.area - 3.0).abs() < 1e-12);
            assert!((s.frame.normal.y + 1.0).abs() < 1e-12);
            assert!((s.frame.u.x - 1.0).abs() < 1e-12 && (s.frame.v.z - 1.0).abs() < 1e-12);
            let c = 2.5 / 3.0;
            assert!(
                (s.centroid - p(c, 0., c)).norm() < 1e-12,
                "{:?}",
                s.centroid
            );
            for axis in s.extent {
                assert!(
                    (axis[0] + c).abs() < 1e-12 && (axis[1] - (2.0 - c)).abs() < 1e-12,
                    "{:?}",
                    s.extent
                );
            }
            assert_eq!(s.dims(), [2.0, 2.0]);
        }
    }

    #[test]
    fn face_with_rectangular_hole_gives_outer_and_hole_rings() {
        // 4 x 3 floor of unit quads without the cell [1,2] x [1,2].
        let mut m = new_mesh();
        for i in 0..4 {
            for j in 0..3 {
                if (i, j) != (1, 1) {
                    add_grid(
                        &mut m,
                        p(i as f64, j as f64, 0.),
                        Vector3::x(),
                        Vector3::y(),
                        1,
                        false,
                        0,
                    );
                }
            }
        }
        let r = coplanar_regions(&m, &opts());
        assert_eq!(r.len(), 1);
        let s = &region_surfaces(&m, &r)[0];
        assert!((s.area - 11.0).abs() < 1e-12);
        assert_eq!(s.rings.len(), 2);
        assert_eq!(s.rings[0].len(), 4);
        assert_eq!(s.rings[1].len(), 4);
        assert!((signed_area_2d(&s.rings[0]) - 12.0).abs() < 1e-12);
        assert!((signed_area_2d(&s.rings[1]) + 1.0).abs() < 1e-12);
        let ring_area: f64 = s.rings.iter().map(|r| signed_area_2d(r)).sum();
        assert!((ring_area - s.area).abs() < 1e-12);
        assert_eq!(s.dims(), [4.0, 3.0]);
        assert_eq!(region_surfaces_with(&m, &r, 0.5)[0].rings.len(), 2);
        let filtered = &region_surfaces_with(&m, &r, 1.5)[0];
        assert_eq!(filtered.rings.len(), 1);
        assert!((filtered.area - 11.0).abs() < 1e-12);
    }

    #[test]
    fn segmentation_is_deterministic() {
        let mut m = new_mesh();
        add_box(&mut m, p(0., 0., 0.), Vector3::new(1., 1., 1.), 4, true);
        add_box(
            &mut m,
            p(0.3, 0.3, 1.),
            Vector3::new(0.4, 0.4, 0.4),
            3,
            true,
        );
        let a = coplanar_regions(&m, &opts());
        let b = coplanar_regions(&m, &opts());
        assert_eq!(a, b);
        assert_eq!(a.len(), 12);
    }
}
