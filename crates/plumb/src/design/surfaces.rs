//! The visible skin of a design: each element's planar faces minus what other elements hide.
//!
//! Method (exact, 2D polygon booleans per plane, no sampling):
//! 1. All coordinates are shifted by a design-wide local origin (the design's bbox minimum) so
//!    that georeferenced models keep their sub-millimetre precision.
//! 2. Per element, faces are clustered by plane (outward normal within `coplanar_angle_deg`,
//!    offset within `coplanar_dist`); each cluster's faces are projected into the plane's
//!    contract frame and unioned. Coplanar opposite clusters of the SAME element cancel where they
//!    overlap (internal faces of an element built from touching boxes).
//! 3. What other elements hide: the plane is moved `hide_eps` outward and every other element
//!    whose bbox reaches the plane is sectioned by it. The section of a closed mesh is computed by
//!    ray parity: a point of the plane is inside the solid iff a ray from it along the normal
//!    crosses the solid's boundary an odd number of times, so the section is the even-odd fill of
//!    the projections of the triangle parts that lie beyond the plane. This needs no loop
//!    chaining, tolerates T-junctions, and treats contact faces, penetrations and overlaps alike.
//!    Elements whose mesh is open fall back to projecting their faces that lie within
//!    `hide_eps` of the plane and face it (contact only; an open mesh cannot hide by penetration).
//! 4. The difference splits into connected polygons; slivers (area < `min_area` or
//!    area / perimeter < 1 mm, i.e. narrower than about 2 mm) are dropped.
//!
//! Each part's frame has its origin at the part's area centroid (on the plane) and the
//! contract's axes for its outward normal; rings are in that frame, open (no repeated closing
//! point), outer counter-clockwise then holes clockwise. The clipper works on a 2^29 grid over
//! the plane's extent, so coordinates are exact to about 2e-9 per metre of extent.
//!
//! Coplanar faces of different elements are never merged; flush faces of two elements give two
//! surfaces. Overlapping coplanar same-direction faces of two elements both stay visible.
//!
//! Cost: nothing compares all pairs. Elements are found through a box tree over their bboxes,
//! the triangles a section needs through a tree over each big solid's triangles (only those that
//! can reach the plane's region), and coplanar or opposite clusters through a grid over normals.
//! Every search returns exactly the candidates a full scan would accept, in the same order, so
//! the polygon booleans see the same inputs in the same order and the output is unchanged.

use super::{Design, Surface};
use crate::geom::{Aabb, PlaneFrame, Point2, Point3, UnitVector3, Vector3};
use crate::mesh::{triangulate_face, Mesh};
use crate::spatial::{max_dot, min_dot, BoxTree, CellGrid};
use geo::algorithm::bool_ops::FillRule;
use geo::{Area, BooleanOps, Centroid, Coord, LineString, MultiPolygon, Polygon};
use serde::Serialize;
use std::collections::HashMap;

/// Tolerances of the visible-surface computation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceOptions {
    /// How far in front of a face another element must reach to hide it, m (2 mm).
    pub hide_eps: f64,
    /// Faces whose normals differ by less than this are coplanar, degrees (0.5°).
    pub coplanar_angle_deg: f64,
    /// Faces whose plane offsets differ by less than this are coplanar, m (0.5 mm).
    pub coplanar_dist: f64,
    /// Visible parts smaller than this are dropped, m² (1 cm²).
    pub min_area: f64,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        SurfaceOptions {
            hide_eps: 0.002,
            coplanar_angle_deg: 0.5,
            coplanar_dist: 0.0005,
            min_area: 1e-4,
        }
    }
}

/// One element of `plumb surfaces --json`'s `elements` list.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ElementSummary {
    /// Element name.
    pub name: String,
    /// Bounding box minimum, design coordinates.
    pub bbox_min: [f64; 3],
    /// Bounding box maximum, design coordinates.
    pub bbox_max: [f64; 3],
    /// Whole boundary area of the element (hidden parts included), m².
    pub raw_area_m2: f64,
    /// IFC GlobalId, for IFC designs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ifc_guid: Option<String>,
    /// IFC class, for IFC designs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ifc_class: Option<String>,
}

/// Name, bbox and raw area of every element, in design order.
pub fn element_summary(design: &Design) -> Vec<ElementSummary> {
    design
        .elements
        .iter()
        .map(|e| {
            let b = e.bbox();
            let (bmin, bmax) = if b.is_empty() {
                ([0.0; 3], [0.0; 3])
            } else {
                (b.min.coords.into(), b.max.coords.into())
            };
            ElementSummary {
                name: e.name.clone(),
                bbox_min: bmin,
                bbox_max: bmax,
                raw_area_m2: e.raw_area(),
                ifc_guid: e.ifc_guid.clone(),
                ifc_class: e.ifc_class.clone(),
            }
        })
        .collect()
}

/// Below this many faces (triangles for a closed solid, polygons for an open one) a solid is
/// scanned whole: building and walking a tree costs more than testing a few faces.
const TREE_MIN_FACES: usize = 32;

/// A face is skipped by a tree search only when its box misses the searched region by more than
/// this, m: far above the rounding of the projections (about 1e-12 m at 1 km from the origin),
/// so a skipped face is one the full scan would have rejected too.
const SKIP_MARGIN: f64 = 1e-6;

/// An element's geometry in local (origin-shifted) coordinates.
struct Solid {
    polys: Vec<Vec<Point3<f64>>>,
    tris: Vec<[Point3<f64>; 3]>,
    bbox: Aabb,
    closed: bool,
    /// Over `tris` (closed solids) or `polys` (open ones), when there are many.
    faces_tree: Option<BoxTree>,
}

/// Faces of one element sharing a plane.
struct Cluster {
    normal: UnitVector3<f64>,
    offset: f64,
    faces: Vec<usize>,
    bbox: Aabb,
}

/// One plane cluster after its own faces were unioned: frame and polygon.
struct PlaneRegion {
    frame: PlaneFrame,
    offset: f64,
    bbox: Aabb,
    region: MultiPolygon<f64>,
}

/// The visible surfaces of a design, each element's in a deterministic order (`name:0`, ...).
pub fn visible_surfaces(design: &Design, opts: &SurfaceOptions) -> Vec<Surface> {
    let mut all = Aabb::empty();
    for e in &design.elements {
        let b = e.bbox();
        if !b.is_empty() {
            all = all.union(&b);
        }
    }
    if all.is_empty() {
        return Vec::new();
    }
    let origin = all.min.coords;
    let solids: Vec<Solid> = design
        .elements
        .iter()
        .map(|e| solid_of(&e.mesh, &origin))
        .collect();
    let tree = BoxTree::new(solids.iter().map(|s| s.bbox).collect());
    let mut out = Vec::new();
    for (ei, solid) in solids.iter().enumerate() {
        let mut regions = plane_regions(solid, opts);
        cancel_internal_faces(&mut regions, opts);
        let mut surfaces = Vec::new();
        for reg in &regions {
            let visible = open_tiny(&subtract_hidden(reg, ei, &solids, &tree, opts));
            for poly in visible.0 {
                if let Some(s) = build_surface(&poly, reg, ei, &origin, opts) {
                    surfaces.push(s);
                }
            }
        }
        surfaces.sort_by_key(sort_key);
        let name = &design.elements[ei].name;
        for (k, s) in surfaces.iter_mut().enumerate() {
            s.id = format!("{name}:{k}");
        }
        out.extend(surfaces);
    }
    out
}

fn sort_key(s: &Surface) -> [i64; 6] {
    let q = |x: f64| (x * 1e4).round() as i64;
    let n = s.frame.normal;
    let c = s.centroid;
    [q(n.x), q(n.y), q(n.z), q(c.x), q(c.y), q(c.z)]
}

fn solid_of(mesh: &Mesh, origin: &Vector3<f64>) -> Solid {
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

fn plane_regions(solid: &Solid, opts: &SurfaceOptions) -> Vec<PlaneRegion> {
    let clusters = cluster_faces(solid, opts);
    clusters
        .into_iter()
        .filter_map(|c| {
            // Frame origin near the cluster keeps the 2D numbers small for the polygon clipper.
            let origin = Plane0 {
                n: c.normal,
                off: c.offset,
            }
            .project(&c.bbox.center());
            let frame = PlaneFrame::with_surface_axes(origin, c.normal);
            let polys: Vec<Polygon<f64>> = c
                .faces
                .iter()
                .filter_map(|&fi| solid.polys.get(fi))
                .map(|p| ccw_polygon(&frame, p))
                .collect();
            let region = geo::unary_union(&polys);
            (!region.0.is_empty()).then_some(PlaneRegion {
                frame,
                offset: c.offset,
                bbox: c.bbox,
                region,
            })
        })
        .collect()
}

struct Plane0 {
    n: UnitVector3<f64>,
    off: f64,
}

impl Plane0 {
    fn project(&self, p: &Point3<f64>) -> Point3<f64> {
        p - self.n.into_inner() * (self.n.dot(&p.coords) - self.off)
    }
}

fn ccw_polygon(frame: &PlaneFrame, pts: &[Point3<f64>]) -> Polygon<f64> {
    let mut ring: Vec<Coord<f64>> = pts
        .iter()
        .map(|p| {
            let q = frame.to_2d(p);
            Coord { x: q.x, y: q.y }
        })
        .collect();
    if ring_signed_area(&ring) < 0.0 {
        ring.reverse();
    }
    Polygon::new(LineString::new(ring), vec![])
}

fn ring_signed_area(r: &[Coord<f64>]) -> f64 {
    let n = r.len();
    (0..n)
        .map(|i| {
            let (a, b) = (r[i], r[(i + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum::<f64>()
        * 0.5
}

fn cluster_faces(solid: &Solid, opts: &SurfaceOptions) -> Vec<Cluster> {
    let cos_tol = opts.coplanar_angle_deg.to_radians().cos();
    cluster_faces_by(solid, opts, NormalGrid::new(cos_tol))
}

/// [`cluster_faces`] with the cluster search through `grid`, or a scan of all clusters.
fn cluster_faces_by(
    solid: &Solid,
    opts: &SurfaceOptions,
    mut grid: Option<NormalGrid>,
) -> Vec<Cluster> {
    let mut faces: Vec<(usize, Vector3<f64>, f64, Point3<f64>)> = solid
        .polys
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let n = crate::geom::newell_normal(p);
            let a = n.norm() * 0.5;
            let c =
                Point3::from(p.iter().fold(Vector3::zeros(), |s, q| s + q.coords) / p.len() as f64);
            (a > 1e-12).then(|| (i, n / (2.0 * a), a, c))
        })
        .collect();
    // Largest first: the plane of a cluster is set by its biggest face, not by a sliver.
    faces.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
    let cos_tol = opts.coplanar_angle_deg.to_radians().cos();
    // Seed normal and offset come from the cluster's largest face; the sum is area-weighted.
    struct Seed {
        normal: Vector3<f64>,
        offset: f64,
        nsum: Vector3<f64>,
        faces: Vec<usize>,
    }
    let mut clusters: Vec<Seed> = Vec::new();
    for (i, n, a, c) in faces {
        let fits = |cl: &Seed| {
            cl.normal.dot(&n) >= cos_tol
                && (cl.normal.dot(&c.coords) - cl.offset).abs() <= opts.coplanar_dist
        };
        // The first fitting cluster in creation order, as a scan of all clusters would find.
        let hit = match &grid {
            Some(g) => g.near(&n).filter(|&k| fits(&clusters[k])).min(),
            None => clusters.iter().position(fits),
        };
        match hit {
            Some(k) => {
                let cl = &mut clusters[k];
                cl.nsum += n * a;
                cl.faces.push(i);
            }
            None => {
                if let Some(g) = &mut grid {
                    g.insert(&n, clusters.len());
                }
                clusters.push(Seed {
                    normal: n,
                    offset: n.dot(&c.coords),
                    nsum: n * a,
                    faces: vec![i],
                });
            }
        }
    }
    clusters
        .into_iter()
        .map(|Seed { nsum, faces, .. }| {
            let normal = UnitVector3::new_normalize(nsum);
            let mut wsum = 0.0;
            let mut osum = 0.0;
            let mut bbox = Aabb::empty();
            for &fi in &faces {
                if let Some(p) = solid.polys.get(fi) {
                    let a = crate::geom::polygon_area(p);
                    for q in p {
                        osum += a * normal.dot(&q.coords) / p.len() as f64;
                        bbox.extend(q);
                    }
                    wsum += a;
                }
            }
            Cluster {
                normal,
                offset: osum / wsum.max(1e-300),
                faces,
                bbox,
            }
        })
        .collect()
}

/// Opposite coplanar clusters of one element are internal faces where they overlap.
fn cancel_internal_faces(regions: &mut [PlaneRegion], opts: &SurfaceOptions) {
    let cos_tol = opts.coplanar_angle_deg.to_radians().cos();
    // The pairs depend on normals, offsets and boxes only, which the differences leave alone,
    // so they are found first and then cut in the (a, b) order of the nested scan.
    let pairs = facing_pairs(regions, opts, NormalGrid::new(cos_tol));
    for (a, b) in pairs {
        let (ra, rb) = (&regions[a], &regions[b]);
        let b_in_a = reframe(&rb.region, &rb.frame, &ra.frame);
        let a_in_b = reframe(&ra.region, &ra.frame, &rb.frame);
        let new_a = ra.region.difference(&b_in_a);
        let new_b = rb.region.difference(&a_in_b);
        regions[a].region = new_a;
        regions[b].region = new_b;
    }
}

/// Pairs `a < b` of opposite coplanar overlapping regions, in lexicographic order; candidates
/// come from `grid`, or from a scan of all pairs.
fn facing_pairs(
    regions: &[PlaneRegion],
    opts: &SurfaceOptions,
    grid: Option<NormalGrid>,
) -> Vec<(usize, usize)> {
    let cos_tol = opts.coplanar_angle_deg.to_radians().cos();
    let facing = |ra: &PlaneRegion, rb: &PlaneRegion| {
        let opposite = ra.frame.normal.dot(&rb.frame.normal) <= -cos_tol
            && (ra.offset + rb.offset).abs() <= opts.coplanar_dist;
        opposite && ra.bbox.inflated(opts.coplanar_dist).intersects(&rb.bbox)
    };
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    match grid {
        Some(mut g) => {
            for (k, r) in regions.iter().enumerate() {
                g.insert(&r.frame.normal, k);
            }
            for (a, ra) in regions.iter().enumerate() {
                let flipped = -ra.frame.normal.into_inner();
                pairs.extend(
                    g.near(&flipped)
                        .filter(|&b| b > a && facing(ra, &regions[b]))
                        .map(|b| (a, b)),
                );
            }
            pairs.sort_unstable();
        }
        None => {
            for a in 0..regions.len() {
                for b in a + 1..regions.len() {
                    if facing(&regions[a], &regions[b]) {
                        pairs.push((a, b));
                    }
                }
            }
        }
    }
    pairs
}

/// Unit normals bucketed on a grid whose cells are as wide as the chord of the coplanar angle:
/// every normal within that angle of a query lies in the 27 cells around the query's cell.
struct NormalGrid {
    cells: CellGrid<3, Vec<usize>>,
}

impl NormalGrid {
    /// `None` when the tolerance gives no usable cell (NaN): callers then scan everything.
    fn new(cos_tol: f64) -> Option<NormalGrid> {
        // |a - b|² = 2 - 2 a·b for unit vectors; the 1 % and 1e-6 cover unit-length and dot
        // rounding (a dot that rounds to 1 still allows |a - b| ~ 1e-8).
        let chord = (2.0 - 2.0 * cos_tol).max(0.0).sqrt();
        let cell = chord * 1.01 + 1e-6;
        cell.is_finite().then(|| NormalGrid {
            cells: CellGrid::new(cell),
        })
    }

    fn insert(&mut self, n: &Vector3<f64>, id: usize) {
        self.cells.push((*n).into(), id);
    }

    /// Ids of the normals in the 27 cells around `n` (a superset of those within the angle).
    fn near<'a>(&'a self, n: &Vector3<f64>) -> impl Iterator<Item = usize> + 'a {
        let k = self.cells.key((*n).into());
        self.cells
            .around(k, 1)
            .flat_map(|(_, ids)| ids.iter().copied())
    }
}

fn reframe(mp: &MultiPolygon<f64>, from: &PlaneFrame, to: &PlaneFrame) -> MultiPolygon<f64> {
    let map = |ls: &LineString<f64>| {
        LineString::new(
            ls.0.iter()
                .map(|c| {
                    let q = to.to_2d(&from.to_3d(&Point2::new(c.x, c.y)));
                    Coord { x: q.x, y: q.y }
                })
                .collect(),
        )
    };
    MultiPolygon::new(
        mp.0.iter()
            .map(|p| Polygon::new(map(p.exterior()), p.interiors().iter().map(map).collect()))
            .collect(),
    )
}

/// `tree` indexes the solids' bboxes; the solids reaching the region are cut in index order.
fn subtract_hidden(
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

/// Morphological opening by 10 µm: the boolean difference can leave zero-width channels where
/// two hidden sections touch along a line (a wall section against a column section), which would
/// join parts that are not connected, e.g. a slab rim outside a wall to the room floor inside.
/// Square (mitred) joins keep every corner, so dimensions move by well under a micrometre.
fn open_tiny(mp: &MultiPolygon<f64>) -> MultiPolygon<f64> {
    use geo::algorithm::buffer::{Buffer, BufferStyle, LineJoin};
    const D: f64 = 1e-5;
    if mp.0.is_empty() {
        return mp.clone();
    }
    let shrunk = mp.buffer_with_style(BufferStyle::new(-D).line_join(LineJoin::Miter(0.1)));
    let opened = shrunk.buffer_with_style(BufferStyle::new(D).line_join(LineJoin::Miter(0.1)));
    // The offsets leave collinear and near-duplicate vertices at the corners: drop them.
    MultiPolygon::new(
        opened
            .0
            .into_iter()
            .map(|p| {
                let (ext, holes) = p.into_inner();
                Polygon::new(
                    drop_collinear(&ext),
                    holes.iter().map(drop_collinear).collect(),
                )
            })
            .collect(),
    )
}

/// The closed ring without vertices that lie within 0.1 µm of the line through their neighbours.
fn drop_collinear(ring: &LineString<f64>) -> LineString<f64> {
    let mut pts: Vec<Coord<f64>> = ring.0.clone();
    if pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    let mut changed = true;
    while changed && pts.len() > 3 {
        changed = false;
        let n = pts.len();
        for i in 0..n {
            let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            let (ux, uy, vx, vy) = (b.x - a.x, b.y - a.y, c.x - a.x, c.y - a.y);
            let len = (vx * vx + vy * vy).sqrt();
            let off = if len > 0.0 {
                (ux * vy - uy * vx).abs() / len
            } else {
                (ux * ux + uy * uy).sqrt()
            };
            if off < 1e-7 {
                pts.remove(i);
                changed = true;
                break;
            }
        }
    }
    LineString::new(pts)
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

fn ring_perimeter(r: &[Coord<f64>]) -> f64 {
    let n = r.len();
    (0..n)
        .map(|i| {
            let (a, b) = (r[i], r[(i + 1) % n]);
            ((b.x - a.x).powi(2) + (b.y - a.y).powi(2)).sqrt()
        })
        .sum()
}

/// A ring's points without the closing repeat.
fn open_ring(ls: &LineString<f64>) -> Vec<Coord<f64>> {
    let mut v = ls.0.clone();
    if v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
    v
}

fn is_sliver(ring: &[Coord<f64>], min_area: f64) -> bool {
    let a = ring_signed_area(ring).abs();
    a < min_area || a / ring_perimeter(ring).max(1e-300) < 1e-3
}

fn build_surface(
    poly: &Polygon<f64>,
    reg: &PlaneRegion,
    element: usize,
    origin: &Vector3<f64>,
    opts: &SurfaceOptions,
) -> Option<Surface> {
    let outer = open_ring(poly.exterior());
    if outer.len() < 3 || is_sliver(&outer, opts.min_area) {
        return None;
    }
    let holes: Vec<Vec<Coord<f64>>> = poly
        .interiors()
        .iter()
        .map(open_ring)
        .filter(|h| h.len() >= 3 && !is_sliver(h, opts.min_area))
        .collect();
    let cleaned = Polygon::new(
        LineString::new(outer.clone()),
        holes.iter().map(|h| LineString::new(h.clone())).collect(),
    );
    let area = cleaned.unsigned_area();
    let c2 = cleaned.centroid()?;
    let c_local = reg.frame.to_3d(&Point2::new(c2.x(), c2.y()));
    let shift = |ring: &[Coord<f64>], ccw: bool| -> Vec<Point2<f64>> {
        let mut r: Vec<Point2<f64>> = ring
            .iter()
            .map(|c| Point2::new(c.x - c2.x(), c.y - c2.y()))
            .collect();
        let signed: f64 = (0..r.len())
            .map(|i| {
                let (a, b) = (r[i], r[(i + 1) % r.len()]);
                a.x * b.y - b.x * a.y
            })
            .sum();
        if (signed > 0.0) != ccw {
            r.reverse();
        }
        r
    };
    let mut rings = vec![shift(&outer, true)];
    rings.extend(holes.iter().map(|h| shift(h, false)));
    let mut extent = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
    for p in &rings[0] {
        extent[0] = [extent[0][0].min(p.x), extent[0][1].max(p.x)];
        extent[1] = [extent[1][0].min(p.y), extent[1][1].max(p.y)];
    }
    let centroid = c_local + origin;
    Some(Surface {
        id: String::new(),
        element,
        frame: PlaneFrame::with_surface_axes(centroid, reg.frame.normal),
        rings,
        centroid,
        area,
        extent,
        zone: None,
        zone_kind: None,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::design::Element;
    use crate::mesh::Face;

    /// A closed axis-aligned box as one group with 6 outward quads.
    pub(crate) fn box_mesh(name: &str, min: [f64; 3], max: [f64; 3]) -> Mesh {
        let mut m = Mesh {
            groups: vec![name.to_string()],
            ..Mesh::default()
        };
        add_box(&mut m, min, max);
        m
    }

    pub(crate) fn add_box(m: &mut Mesh, a: [f64; 3], b: [f64; 3]) {
        let base = m.positions.len() as u32;
        for i in 0..8 {
            let p = [
                if i & 1 == 0 { a[0] } else { b[0] },
                if i & 2 == 0 { a[1] } else { b[1] },
                if i & 4 == 0 { a[2] } else { b[2] },
            ];
            m.positions.push(Point3::from(p));
        }
        for q in [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ] {
            m.faces.push(Face {
                vertices: q.iter().map(|&i| base + i).collect(),
                group: 0,
            });
        }
    }

    pub(crate) fn design_of(meshes: &[Mesh]) -> Design {
        Design {
            elements: meshes
                .iter()
                .map(|m| Element {
                    name: m.groups[0].clone(),
                    mesh: m.clone(),
                    ifc_guid: None,
                    ifc_class: None,
                    storey: None,
                })
                .collect(),
        }
    }

    pub(crate) fn shifted(m: &Mesh, o: [f64; 3]) -> Mesh {
        let mut m = m.clone();
        for p in &mut m.positions {
            *p += Vector3::from(o);
        }
        m
    }

    fn of<'a>(s: &'a [Surface], d: &Design, name: &str) -> Vec<&'a Surface> {
        s.iter()
            .filter(|x| d.elements[x.element].name == name)
            .collect()
    }

    fn with_normal<'a>(s: &[&'a Surface], n: [f64; 3]) -> Vec<&'a Surface> {
        s.iter()
            .copied()
            .filter(|x| (x.frame.normal.into_inner() - Vector3::from(n)).norm() < 1e-6)
            .collect()
    }

    fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
        (a[0] - b[0]).abs() < tol && (a[1] - b[1]).abs() < tol
    }

    #[test]
    fn single_box_has_six_exact_surfaces() {
        let d = design_of(&[box_mesh("c1", [0., 0., 0.], [0.3, 0.4, 3.0])]);
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        assert_eq!(s.len(), 6);
        let ids: Vec<&str> = s.iter().map(|x| x.id.as_str()).collect();
        for k in 0..6 {
            assert!(ids.contains(&format!("c1:{k}").as_str()));
        }
        let f = with_normal(&s.iter().collect::<Vec<_>>(), [0., -1., 0.]);
        assert_eq!(f.len(), 1);
        assert!((f[0].frame.u.into_inner() - Vector3::x()).norm() < 1e-12);
        assert!((f[0].frame.v.into_inner() - Vector3::z()).norm() < 1e-12);
        assert!(close(f[0].dims(), [0.3, 3.0], 1e-6), "{:?}", f[0].dims());
        let err = (f[0].dims()[0] - 0.3)
            .abs()
            .max((f[0].dims()[1] - 3.0).abs());
        println!("single box: dims error {err:.2e} m");
        assert!((f[0].area - 0.9).abs() < 1e-6);
        assert!((f[0].centroid - Point3::new(0.15, 0.0, 1.5)).norm() < 1e-6);
        let top = with_normal(&s.iter().collect::<Vec<_>>(), [0., 0., 1.]);
        assert!(close(top[0].dims(), [0.3, 0.4], 1e-6));
        // Outward: every centroid lies on the box side its normal points to.
        let c = Point3::new(0.15, 0.2, 1.5);
        for x in &s {
            assert!((x.centroid - c).dot(&x.frame.normal) > 0.1);
            assert_eq!(x.rings.len(), 1);
            assert_eq!(x.rings[0].len(), 4);
        }
    }

    #[test]
    fn corner_walls_hide_end_face_and_shrink_inner_face() {
        // w1 along x, w2 along y butting against w1's +y face.
        let w1 = box_mesh("w1", [0., 0., 0.], [5.0, 0.2, 3.0]);
        let w2 = box_mesh("w2", [0., 0.2, 0.], [0.2, 4.0, 3.0]);
        let d = design_of(&[w1, w2]);
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        let s2 = of(&s, &d, "w2");
        assert_eq!(
            with_normal(&s2, [0., -1., 0.]).len(),
            0,
            "w2's end face is hidden"
        );
        assert_eq!(s2.len(), 5);
        let s1 = of(&s, &d, "w1");
        let inner = with_normal(&s1, [0., 1., 0.]);
        assert_eq!(inner.len(), 1);
        assert!(
            close(inner[0].dims(), [4.8, 3.0], 1e-6),
            "{:?}",
            inner[0].dims()
        );
        // The top of w1 stays whole (nothing above it).
        assert!(close(
            with_normal(&s1, [0., 0., 1.])[0].dims(),
            [5.0, 0.2],
            1e-6
        ));
    }

    #[test]
    fn flush_column_is_separate_and_protrusion_strips_are_5cm() {
        // Wall from x=0.3 to 5, column 0..0.3 flush with the wall's y=0 face.
        let w = box_mesh("w1", [0.3, 0., 0.], [5.0, 0.2, 3.0]);
        let c = box_mesh("c1", [0., 0., 0.], [0.3, 0.3, 3.0]);
        let d = design_of(&[w, c.clone()]);
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        let wf = with_normal(&of(&s, &d, "w1"), [0., -1., 0.]);
        let cf = with_normal(&of(&s, &d, "c1"), [0., -1., 0.]);
        assert_eq!((wf.len(), cf.len()), (1, 1));
        assert!(close(wf[0].dims(), [4.7, 3.0], 1e-6));
        assert!(close(cf[0].dims(), [0.3, 3.0], 1e-6));
        // The column's +x face is hidden where the wall touches it (y 0..0.2), visible 0.2..0.3.
        let cx = with_normal(&of(&s, &d, "c1"), [1., 0., 0.]);
        assert_eq!(cx.len(), 1);
        assert!(close(cx[0].dims(), [0.1, 3.0], 1e-6), "{:?}", cx[0].dims());

        // Column protruding 5 cm in front of the wall (y = -0.05).
        let c = box_mesh("c1", [0., -0.05, 0.], [0.3, 0.3, 3.0]);
        let w = box_mesh("w1", [0.3, 0., 0.], [5.0, 0.2, 3.0]);
        let d = design_of(&[w, c]);
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        let cx = with_normal(&of(&s, &d, "c1"), [1., 0., 0.]);
        assert_eq!(
            cx.len(),
            2,
            "strip in front of the wall and strip behind it"
        );
        let mut widths: Vec<f64> = cx.iter().map(|x| x.dims()[0]).collect();
        widths.sort_by(f64::total_cmp);
        assert!((widths[0] - 0.05).abs() < 1e-6, "{widths:?}");
        assert!((widths[1] - 0.1).abs() < 1e-6, "{widths:?}");
    }

    #[test]
    fn wall_on_slab_hides_footprint_and_bottom() {
        let slab = box_mesh("s1", [0., 0., -0.2], [6.0, 5.0, 0.0]);
        let w = box_mesh("w1", [1., 1., 0.], [4.0, 1.2, 3.0]);
        let d = design_of(&[slab, w]);
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        let top = with_normal(&of(&s, &d, "s1"), [0., 0., 1.]);
        assert_eq!(top.len(), 1);
        assert_eq!(top[0].rings.len(), 2, "footprint is a hole");
        assert!((top[0].area - (30.0 - 0.6)).abs() < 1e-6, "{}", top[0].area);
        assert!(close(top[0].dims(), [6.0, 5.0], 1e-6));
        assert!(with_normal(&of(&s, &d, "w1"), [0., 0., -1.]).is_empty());
        assert_eq!(of(&s, &d, "w1").len(), 5);
    }

    /// A closed wall 0..4 x 0..0.3 x 0..3 with a window hole x 1..2.2, z 0.9..2.1, as quads with
    /// T-junctions (front and back faces split into 4 quads each).
    pub(crate) fn wall_with_window(name: &str, o: [f64; 3]) -> Mesh {
        let (l, t, h) = (4.0, 0.3, 3.0);
        let (x0, x1, z0, z1) = (1.0, 2.2, 0.9, 2.1);
        let mut m = Mesh {
            groups: vec![name.to_string()],
            ..Mesh::default()
        };
        let mut quad = |pts: [[f64; 3]; 4]| {
            let b = m.positions.len() as u32;
            for p in pts {
                m.positions
                    .push(Point3::new(p[0] + o[0], p[1] + o[1], p[2] + o[2]));
            }
            m.faces.push(Face {
                vertices: vec![b, b + 1, b + 2, b + 3],
                group: 0,
            });
        };
        // Front (y=0, normal -y): CCW seen from -y means x right, z up => (x,z) order a,b,c,d.
        for y in [0.0, t] {
            let rects = [
                [0.0, 0.0, x0, h],
                [x1, 0.0, l, h],
                [x0, 0.0, x1, z0],
                [x0, z1, x1, h],
            ];
            for [a, b, c, d] in rects {
                if y == 0.0 {
                    quad([[a, y, b], [c, y, b], [c, y, d], [a, y, d]]);
                } else {
                    quad([[a, y, b], [a, y, d], [c, y, d], [c, y, b]]);
                }
            }
        }
        quad([[0., 0., 0.], [0., t, 0.], [l, t, 0.], [l, 0., 0.]]); // bottom -z
        quad([[0., 0., h], [l, 0., h], [l, t, h], [0., t, h]]); // top +z
        quad([[0., 0., 0.], [0., 0., h], [0., t, h], [0., t, 0.]]); // -x end
        quad([[l, 0., 0.], [l, t, 0.], [l, t, h], [l, 0., h]]); // +x end
                                                                // Reveals, normals pointing into the hole.
        quad([[x0, 0., z0], [x1, 0., z0], [x1, t, z0], [x0, t, z0]]); // sill top, normal +z
        quad([[x0, 0., z1], [x0, t, z1], [x1, t, z1], [x1, 0., z1]]); // head, normal -z
        quad([[x0, 0., z0], [x0, t, z0], [x0, t, z1], [x0, 0., z1]]); // jamb at x0, normal +x
        quad([[x1, 0., z0], [x1, 0., z1], [x1, t, z1], [x1, t, z0]]); // jamb at x1, normal -x
        m
    }

    fn check_face_orientation(m: &Mesh) {
        // Every face normal must point away from the solid: sanity for the hand-built mesh.
        let sum = m
            .faces
            .iter()
            .fold(Vector3::zeros(), |a, f| a + m.face_normal_raw(f));
        assert!(sum.norm() < 1e-6, "closed: {sum:?}");
    }

    #[test]
    fn wall_with_window_has_hole_and_four_reveals() {
        let m = wall_with_window("w1", [0.; 3]);
        check_face_orientation(&m);
        let d = design_of(&[m]);
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        let all: Vec<&Surface> = s.iter().collect();
        assert_eq!(s.len(), 10);
        for n in [[0., -1., 0.], [0., 1., 0.]] {
            let f = with_normal(&all, n);
            assert_eq!(f.len(), 1);
            assert_eq!(f[0].rings.len(), 2);
            assert!(close(f[0].dims(), [4.0, 3.0], 1e-6));
            assert!((f[0].area - (12.0 - 1.2 * 1.2)).abs() < 1e-6);
        }
        let sill = with_normal(&all, [0., 0., 1.]);
        assert_eq!(sill.len(), 2, "wall top and sill");
        let mut dims: Vec<[f64; 2]> = sill.iter().map(|x| x.dims()).collect();
        dims.sort_by(|a, b| a[0].total_cmp(&b[0]));
        assert!(
            close(dims[0], [1.2, 0.3], 1e-6) && close(dims[1], [4.0, 0.3], 1e-6),
            "{dims:?}"
        );
        let jamb = with_normal(&all, [1., 0., 0.]);
        assert_eq!(jamb.len(), 2);
        let j: Vec<&&Surface> = jamb.iter().filter(|x| x.dims()[1] < 2.0).collect();
        // Normal +x: u = z × x = +y, so dims are [depth, height].
        assert!(close(j[0].dims(), [0.3, 1.2], 1e-6), "{:?}", j[0].dims());
    }

    #[test]
    fn wall_from_four_boxes_cancels_internal_faces() {
        let mut m = Mesh {
            groups: vec!["w1".into()],
            ..Mesh::default()
        };
        add_box(&mut m, [0., 0., 0.], [1.0, 0.3, 3.0]);
        add_box(&mut m, [2.2, 0., 0.], [4.0, 0.3, 3.0]);
        add_box(&mut m, [1.0, 0., 0.], [2.2, 0.3, 0.9]);
        add_box(&mut m, [1.0, 0., 2.1], [2.2, 0.3, 3.0]);
        let d = design_of(&[m]);
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        let all: Vec<&Surface> = s.iter().collect();
        assert_eq!(
            s.len(),
            10,
            "{:?}",
            s.iter()
                .map(|x| (x.frame.normal, x.dims()))
                .collect::<Vec<_>>()
        );
        let jamb: Vec<[f64; 2]> = with_normal(&all, [1., 0., 0.])
            .iter()
            .map(|x| x.dims())
            .filter(|d| d[1] < 2.0)
            .collect();
        assert_eq!(jamb.len(), 1);
        assert!(close(jamb[0], [0.3, 1.2], 1e-6));
    }

    #[test]
    fn beam_on_column_gives_two_top_surfaces() {
        // Column 0..0.3 square up to z=3; beam from x=0.3 to 5 at the same top, z 2.5..3.
        let c = box_mesh("c1", [0., 0., 0.], [0.3, 0.3, 3.0]);
        let b = box_mesh("b1", [0.3, 0., 2.5], [5.0, 0.3, 3.0]);
        let d = design_of(&[c, b]);
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        let tops: Vec<&Surface> = s.iter().filter(|x| x.frame.normal.z > 0.99).collect();
        assert_eq!(tops.len(), 2);
        let ct = tops.iter().find(|x| x.element == 0).map(|x| x.dims());
        let bt = tops.iter().find(|x| x.element == 1).map(|x| x.dims());
        assert!(close(ct.unwrap_or_default(), [0.3, 0.3], 1e-6));
        assert!(close(bt.unwrap_or_default(), [4.7, 0.3], 1e-6));
        // The column's +x face loses the beam's end (z 2.5..3).
        let cx = with_normal(&of(&s, &d, "c1"), [1., 0., 0.]);
        assert_eq!(cx.len(), 1);
        assert!(close(cx[0].dims(), [0.3, 2.5], 1e-6), "{:?}", cx[0].dims());
    }

    #[test]
    fn column_through_slab_hides_its_section() {
        let slab = box_mesh("s1", [0., 0., 0.], [4.0, 4.0, 0.2]);
        let c = box_mesh("c1", [1., 1., -1.], [1.4, 1.3, 3.0]);
        let d = design_of(&[slab, c]);
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        for n in [[0., 0., 1.], [0., 0., -1.]] {
            let f = with_normal(&of(&s, &d, "s1"), n);
            assert_eq!(f.len(), 1);
            assert_eq!(f[0].rings.len(), 2);
            assert!((f[0].area - (16.0 - 0.12)).abs() < 1e-6);
            let hole = &f[0].rings[1];
            let xs: Vec<f64> = hole.iter().map(|p| p.x).collect();
            let w = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                - xs.iter().cloned().fold(f64::INFINITY, f64::min);
            assert!((w - 0.4).abs() < 1e-6);
        }
        // The column's sides are split by the slab: 4 sides x 2 parts + top + bottom.
        let cs = of(&s, &d, "c1");
        assert_eq!(cs.len(), 10);
        let side: Vec<[f64; 2]> = with_normal(&cs, [1., 0., 0.])
            .iter()
            .map(|x| x.dims())
            .collect();
        assert!(
            side.iter().any(|d| close(*d, [0.3, 1.0], 1e-6))
                && side.iter().any(|d| close(*d, [0.3, 2.8], 1e-6)),
            "{side:?}"
        );
    }

    #[test]
    fn georeferenced_design_keeps_dims() {
        let o = [5.0e5, 5.0e6, 0.0];
        let parts = [
            box_mesh("w1", [0., 0., 0.], [5.0, 0.2, 3.0]),
            box_mesh("w2", [0., 0.2, 0.], [0.2, 4.0, 3.0]),
            box_mesh("s1", [-1., -1., -0.2], [6.0, 5.0, 0.0]),
            wall_with_window("w3", [0., 4.0, 0.]),
        ];
        let local = design_of(&parts);
        let geo_ref = design_of(&parts.iter().map(|m| shifted(m, o)).collect::<Vec<_>>());
        let a = visible_surfaces(&local, &SurfaceOptions::default());
        let b = visible_surfaces(&geo_ref, &SurfaceOptions::default());
        assert_eq!(a.len(), b.len());
        let mut worst: f64 = 0.0;
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.id, y.id);
            worst = worst
                .max((x.dims()[0] - y.dims()[0]).abs())
                .max((x.dims()[1] - y.dims()[1]).abs());
            assert!((x.area - y.area).abs() < 1e-6);
            assert!((x.centroid + Vector3::from(o) - y.centroid).norm() < 1e-6);
        }
        assert!(worst < 1e-6, "worst dims difference {worst}");
    }

    #[test]
    fn open_mesh_falls_back_to_contact_faces() {
        let slab = box_mesh("s1", [0., 0., -0.2], [6.0, 5.0, 0.0]);
        let mut w = box_mesh("w1", [1., 1., 0.], [4.0, 1.2, 3.0]);
        // Remove the wall's top face: the mesh is open now.
        w.faces.retain(|f| f.vertices != vec![4, 5, 7, 6]);
        let solid = solid_of(&w, &Vector3::zeros());
        assert!(!solid.closed);
        let d = design_of(&[slab, w]);
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        let top = with_normal(&of(&s, &d, "s1"), [0., 0., 1.]);
        assert!((top[0].area - (30.0 - 0.6)).abs() < 1e-6);
    }

    /// 4 storeys x (1 slab + 49 walls in a 6 x 6 room grid) = 200 elements.
    pub(crate) fn grid_building() -> Vec<Mesh> {
        let mut out = Vec::new();
        for st in 0..4 {
            let z0 = st as f64 * 3.2;
            out.push(box_mesh(
                &format!("s{st}"),
                [0., 0., z0 - 0.2],
                [30.2, 30.2, z0],
            ));
            for a in 0..7 {
                let y = a as f64 * 5.0;
                out.push(box_mesh(
                    &format!("wx{st}_{a}"),
                    [0., y, z0],
                    [30.2, y + 0.2, z0 + 3.0],
                ));
            }
            for a in 0..7 {
                for b in 0..6 {
                    let (x, y) = (a as f64 * 5.0, b as f64 * 5.0);
                    out.push(box_mesh(
                        &format!("wy{st}_{a}_{b}"),
                        [x, y + 0.2, z0],
                        [x + 0.2, y + 5.0, z0 + 3.0],
                    ));
                }
            }
        }
        out
    }

    #[test]
    fn two_hundred_elements_are_fast() {
        let d = design_of(&grid_building());
        assert_eq!(d.elements.len(), 200);
        let t = std::time::Instant::now();
        let s = visible_surfaces(&d, &SurfaceOptions::default());
        let dt = t.elapsed().as_secs_f64();
        println!("200 elements: {} surfaces in {dt:.3} s", s.len());
        // Every y-wall segment keeps its two long faces; each room floor is one slab-top part.
        let floors = s
            .iter()
            .filter(|x| x.frame.normal.z > 0.99 && d.elements[x.element].name.starts_with('s'))
            .count();
        assert_eq!(floors, 4 * 36);
        assert!(dt < 10.0, "{dt} s (debug build)");
    }

    /// A random solid of small triangles on a few planes (and their opposites), with normals
    /// and offsets jittered around the coplanar tolerances so that every grouping case occurs.
    fn jittered_faces(seed: u64, n: usize) -> Mesh {
        let mut state = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut rnd = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let bases = [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(-0.6, 0.8, 0.0),
            Vector3::new(0.6, -0.8, 0.0),
        ];
        let mut m = Mesh {
            groups: vec!["j".into()],
            ..Mesh::default()
        };
        for _ in 0..n {
            let b = bases[(rnd() * bases.len() as f64) as usize % bases.len()];
            // Up to about 0.8° off the base normal, up to 0.8 mm off one of three offsets.
            let jitter = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.028;
            let nrm = (b + jitter).normalize();
            let off = [0.0, 0.2, 3.0][(rnd() * 3.0) as usize % 3] * b.z.signum().max(0.0)
                + (rnd() - 0.5) * 0.0016;
            let [u, v] =
                crate::geom::surface_axes(&UnitVector3::new_normalize(nrm)).map(|a| a.into_inner());
            let c = nrm * off + u * (rnd() * 4.0 - 2.0) + v * (rnd() * 4.0 - 2.0);
            let s = 0.05 + rnd() * 0.5;
            let mut tri = [c, c + u * s, c + v * s];
            if u.cross(&v).dot(&nrm) < 0.0 {
                tri.swap(1, 2);
            }
            let base = m.positions.len() as u32;
            m.positions.extend(tri.iter().map(|p| Point3::from(*p)));
            m.faces.push(Face {
                vertices: vec![base, base + 1, base + 2],
                group: 0,
            });
        }
        m
    }

    #[test]
    fn grid_searches_equal_full_scans() {
        for angle in [0.0, 0.5, 2.0, 90.0, 180.0] {
            let opts = SurfaceOptions {
                coplanar_angle_deg: angle,
                ..SurfaceOptions::default()
            };
            let cos_tol = angle.to_radians().cos();
            for seed in 0..40 {
                let solid = solid_of(&jittered_faces(seed, 80), &Vector3::zeros());
                let fast = cluster_faces_by(&solid, &opts, NormalGrid::new(cos_tol));
                let slow = cluster_faces_by(&solid, &opts, None);
                let key = |c: &[Cluster]| {
                    c.iter()
                        .map(|c| {
                            (
                                c.faces.clone(),
                                c.normal.map(f64::to_bits),
                                c.offset.to_bits(),
                            )
                        })
                        .collect::<Vec<_>>()
                };
                assert_eq!(key(&fast), key(&slow), "angle {angle} seed {seed}");
                let regions = plane_regions(&solid, &opts);
                let fast = facing_pairs(&regions, &opts, NormalGrid::new(cos_tol));
                let slow = facing_pairs(&regions, &opts, None);
                assert_eq!(fast, slow, "angle {angle} seed {seed}");
            }
        }
    }

    #[test]
    fn jittered_faces_exercise_both_outcomes() {
        // The test above is only meaningful when faces both join and miss clusters.
        let opts = SurfaceOptions::default();
        let solid = solid_of(&jittered_faces(3, 200), &Vector3::zeros());
        let clusters = cluster_faces(&solid, &opts);
        assert!(clusters.iter().any(|c| c.faces.len() > 1));
        assert!(clusters.len() > 15, "{}", clusters.len());
        let regions = plane_regions(&solid, &opts);
        assert!(!facing_pairs(&regions, &opts, None).is_empty());
    }

    #[test]
    fn summary_lists_elements() {
        let d = design_of(&[box_mesh("c1", [0., 0., 0.], [1.0, 2.0, 3.0])]);
        let s = element_summary(&d);
        assert_eq!(s[0].name, "c1");
        assert_eq!(s[0].bbox_max, [1.0, 2.0, 3.0]);
        assert!((s[0].raw_area_m2 - 22.0).abs() < 1e-12);
        let j = serde_json::to_string(&s[0]).unwrap_or_default();
        assert!(
            j.contains("\"raw_area_m2\":22.0") && !j.contains("ifc_guid"),
            "{j}"
        );
    }
}
