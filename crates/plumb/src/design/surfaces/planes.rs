//! Each element's faces clustered by plane and unioned per plane into regions; opposite
//! coplanar regions of one element cancel where they overlap (internal faces).

use super::solid::Solid;
use super::SurfaceOptions;
use crate::geom::{Aabb, PlaneFrame, Point2, Point3, UnitVector3, Vector3};
use crate::spatial::CellGrid;
use geo::{BooleanOps, Coord, LineString, MultiPolygon, Polygon};

/// Faces of one element sharing a plane.
pub(super) struct Cluster {
    pub(super) normal: UnitVector3<f64>,
    pub(super) offset: f64,
    pub(super) faces: Vec<usize>,
    pub(super) bbox: Aabb,
}

/// One plane cluster after its own faces were unioned: frame and polygon.
pub(super) struct PlaneRegion {
    pub(super) frame: PlaneFrame,
    pub(super) offset: f64,
    pub(super) bbox: Aabb,
    pub(super) region: MultiPolygon<f64>,
}

pub(super) fn plane_regions(solid: &Solid, opts: &SurfaceOptions) -> Vec<PlaneRegion> {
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

pub(super) fn ccw_polygon(frame: &PlaneFrame, pts: &[Point3<f64>]) -> Polygon<f64> {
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

pub(super) fn ring_signed_area(r: &[Coord<f64>]) -> f64 {
    let n = r.len();
    (0..n)
        .map(|i| {
            let (a, b) = (r[i], r[(i + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum::<f64>()
        * 0.5
}

pub(super) fn cluster_faces(solid: &Solid, opts: &SurfaceOptions) -> Vec<Cluster> {
    let cos_tol = opts.coplanar_angle_deg.to_radians().cos();
    cluster_faces_by(solid, opts, NormalGrid::new(cos_tol))
}

/// [`cluster_faces`] with the cluster search through `grid`, or a scan of all clusters.
pub(super) fn cluster_faces_by(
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
pub(super) fn cancel_internal_faces(regions: &mut [PlaneRegion], opts: &SurfaceOptions) {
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
pub(super) fn facing_pairs(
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
pub(super) struct NormalGrid {
    cells: CellGrid<3, Vec<usize>>,
}

impl NormalGrid {
    /// `None` when the tolerance gives no usable cell (NaN): callers then scan everything.
    pub(super) fn new(cos_tol: f64) -> Option<NormalGrid> {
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
