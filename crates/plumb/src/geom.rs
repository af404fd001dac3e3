//! Geometry types shared by every stage. One precision policy: f64 everywhere for coordinates;
//! only origin-shifted data may be narrowed to f32 (k-d trees).

pub use nalgebra::{
    Isometry3, Matrix3, Matrix4, Point2, Point3, Rotation3, Translation3, UnitQuaternion,
    UnitVector3, Vector2, Vector3,
};

/// What "level" means, said once: a face is level (a floor, a ceiling, a slab's top or soffit)
/// when its unit normal's vertical component is at least this in magnitude, i.e. within about
/// 25.8° of vertical. Scanned normals of a floor stay well inside it at 3 mm noise; a 30° roof
/// pitch falls outside, so a pitched roof is never taken for a floor.
pub const LEVEL_COS: f64 = 0.9;

/// True when a face with unit normal `n` faces up and is level ([`LEVEL_COS`]).
pub fn faces_up(n: &Vector3<f64>) -> bool {
    n.z >= LEVEL_COS
}

/// True when a face with unit normal `n` faces down and is level ([`LEVEL_COS`]).
pub fn faces_down(n: &Vector3<f64>) -> bool {
    n.z <= -LEVEL_COS
}

/// True when a face with unit normal `n` is level, facing up or down ([`LEVEL_COS`]).
pub fn is_level(n: &Vector3<f64>) -> bool {
    n.z.abs() >= LEVEL_COS
}

/// σ of Gaussian noise per unit of median absolute deviation (1 / Φ⁻¹(3/4)).
pub const MAD_SIGMA: f64 = 1.4826;

/// The median of `v` (the upper one of an even count; 0 for an empty slice), reordering `v`.
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let m = v.len() / 2;
    v.select_nth_unstable_by(m, f64::total_cmp);
    v[m]
}

/// The robust σ of residuals: [`MAD_SIGMA`] × the median of their absolute values (0 for
/// none). `v` is replaced by the absolute values, reordered.
pub fn robust_sigma(v: &mut [f64]) -> f64 {
    v.iter_mut().for_each(|x| *x = x.abs());
    MAD_SIGMA * median(v)
}

/// The vertical direction of the design frame (designs are Z-up, like IFC and the contract).
pub fn up() -> UnitVector3<f64> {
    Vector3::z_axis()
}

/// An oriented plane `normal · x = offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal (outward for design surfaces).
    pub normal: UnitVector3<f64>,
    /// Signed distance of the plane from the origin along `normal`.
    pub offset: f64,
}

impl Plane {
    /// The plane through `p` with normal `n`.
    pub fn from_point_normal(p: &Point3<f64>, n: UnitVector3<f64>) -> Self {
        Plane {
            normal: n,
            offset: n.dot(&p.coords),
        }
    }

    /// Signed distance of `p` from the plane (positive on the normal's side).
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) - self.offset
    }

    /// Orthogonal projection of `p` onto the plane.
    pub fn project(&self, p: &Point3<f64>) -> Point3<f64> {
        p - self.normal.into_inner() * self.signed_distance(p)
    }

    /// The plane moved by an isometry.
    pub fn transformed(&self, iso: &Isometry3<f64>) -> Self {
        let n = UnitVector3::new_unchecked(iso.rotation * self.normal.into_inner());
        let p = iso * Point3::from(self.normal.into_inner() * self.offset);
        Plane::from_point_normal(&p, n)
    }
}

/// Axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Point3<f64>,
    /// Largest corner.
    pub max: Point3<f64>,
}

impl Aabb {
    /// The empty box (extending it with a point gives that point).
    pub fn empty() -> Self {
        Aabb {
            min: Point3::from([f64::INFINITY; 3]),
            max: Point3::from([f64::NEG_INFINITY; 3]),
        }
    }

    /// True when no point was added.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// Grows the box to contain `p`.
    pub fn extend(&mut self, p: &Point3<f64>) {
        self.min = self.min.inf(p);
        self.max = self.max.sup(p);
    }

    /// The box of a set of points.
    pub fn from_points<'a>(pts: impl IntoIterator<Item = &'a Point3<f64>>) -> Self {
        let mut b = Aabb::empty();
        for p in pts {
            b.extend(p);
        }
        b
    }

    /// Smallest box containing both.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.inf(&o.min),
            max: self.max.sup(&o.max),
        }
    }

    /// The box grown by `d` on every side.
    pub fn inflated(&self, d: f64) -> Aabb {
        let v = Vector3::repeat(d);
        Aabb {
            min: self.min - v,
            max: self.max + v,
        }
    }

    /// True when the boxes overlap (touching counts).
    pub fn intersects(&self, o: &Aabb) -> bool {
        (0..3).all(|i| self.min[i] <= o.max[i] && o.min[i] <= self.max[i])
    }

    /// True when `p` is inside or on the box.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|i| self.min[i] <= p[i] && p[i] <= self.max[i])
    }

    /// Edge lengths.
    pub fn size(&self) -> Vector3<f64> {
        self.max - self.min
    }

    /// Centre point.
    pub fn center(&self) -> Point3<f64> {
        nalgebra::center(&self.min, &self.max)
    }
}

/// Newell's normal of a polygon: direction is the right-hand normal, length is twice the area.
/// Robust for non-convex and slightly non-planar polygons, unlike a single cross product.
pub fn newell_normal(pts: &[Point3<f64>]) -> Vector3<f64> {
    let mut n = Vector3::zeros();
    if pts.is_empty() {
        return n;
    }
    // Centre first: keeps georeferenced coordinates from cancelling catastrophically.
    let c = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / pts.len() as f64;
    for i in 0..pts.len() {
        let a = pts[i].coords - c;
        let b = pts[(i + 1) % pts.len()].coords - c;
        n += a.cross(&b);
    }
    n
}

/// Area of a (planar) 3D polygon.
pub fn polygon_area(pts: &[Point3<f64>]) -> f64 {
    newell_normal(pts).norm() * 0.5
}

/// The contract's in-plane measuring axes for a surface with this normal: for vertical (and
/// tilted) surfaces the horizontal in-plane direction first, then the in-plane "up"; for
/// horizontal surfaces the design X then Y axes.
pub fn surface_axes(normal: &UnitVector3<f64>) -> [UnitVector3<f64>; 2] {
    let z = Vector3::z();
    let h = z.cross(normal);
    if h.norm() < 1e-6 {
        // Horizontal surface: measure along X and Y so that plan dimensions read naturally.
        let u = Vector3::x();
        let v = normal.cross(&u);
        let v = if v.y < 0.0 { -v } else { v };
        return [UnitVector3::new_normalize(u), UnitVector3::new_normalize(v)];
    }
    let u = UnitVector3::new_normalize(h);
    let v = UnitVector3::new_normalize(normal.cross(&u));
    [u, v]
}

/// A right-handed frame on a plane: 3D points map to (u, v) coordinates and back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFrame {
    /// A point on the plane, the 2D origin.
    pub origin: Point3<f64>,
    /// First in-plane axis.
    pub u: UnitVector3<f64>,
    /// Second in-plane axis.
    pub v: UnitVector3<f64>,
    /// Plane normal (u × v for a right-handed frame; may be −(u × v) for contract axes).
    pub normal: UnitVector3<f64>,
}

impl PlaneFrame {
    /// A frame with the contract's measuring axes (see [`surface_axes`]).
    pub fn with_surface_axes(origin: Point3<f64>, normal: UnitVector3<f64>) -> Self {
        let [u, v] = surface_axes(&normal);
        PlaneFrame {
            origin,
            u,
            v,
            normal,
        }
    }

    /// (u, v) coordinates of `p` projected onto the plane.
    pub fn to_2d(&self, p: &Point3<f64>) -> Point2<f64> {
        let d = p - self.origin;
        Point2::new(d.dot(&self.u), d.dot(&self.v))
    }

    /// Height of `p` above the plane along the normal.
    pub fn height(&self, p: &Point3<f64>) -> f64 {
        (p - self.origin).dot(&self.normal)
    }

    /// The 3D point at (u, v) on the plane.
    pub fn to_3d(&self, q: &Point2<f64>) -> Point3<f64> {
        self.origin + self.u.into_inner() * q.x + self.v.into_inner() * q.y
    }

    /// The plane of this frame.
    pub fn plane(&self) -> Plane {
        Plane::from_point_normal(&self.origin, self.normal)
    }
}

/// Even-odd point-in-polygon for one ring.
pub fn point_in_ring(ring: &[Point2<f64>], p: &Point2<f64>) -> bool {
    let mut inside = false;
    let n = ring.len();
    for k in 0..n {
        let a = ring[k];
        let b = ring[(k + n - 1) % n];
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
    }
    inside
}

/// True when `p` lies inside the outer ring and outside every hole.
pub fn point_in_surface(rings: &[Vec<Point2<f64>>], p: &Point2<f64>) -> bool {
    let mut it = rings.iter();
    match it.next() {
        Some(outer) if point_in_ring(outer, p) => !it.any(|h| point_in_ring(h, p)),
        _ => false,
    }
}

/// Distance from `p` to the surface polygon (0 inside).
pub fn polygon_distance(rings: &[Vec<Point2<f64>>], p: &Point2<f64>) -> f64 {
    if point_in_surface(rings, p) {
        return 0.0;
    }
    boundary_distance(rings, p)
}

/// Distance from `p` to the nearest edge of any ring, inside or out (frame coordinates).
pub fn boundary_distance(rings: &[Vec<Point2<f64>>], p: &Point2<f64>) -> f64 {
    rings
        .iter()
        .flat_map(|r| (0..r.len()).map(move |k| (r[k], r[(k + 1) % r.len()])))
        .map(|(a, b)| segment_distance(p, &a, &b))
        .fold(f64::INFINITY, f64::min)
}

/// Rounds to 0.1 µm (or 1e-7 absolute for unitless values): the precision every figure plumb
/// reports carries, so reports are readable and free of last-bit noise without losing any
/// meaningful digit. Stages round with it where a judged value must equal the reported one.
pub fn r6(x: f64) -> f64 {
    if x.is_finite() {
        (x * 1e7).round() / 1e7
    } else {
        x
    }
}

/// Distance from `p` to the segment `a`-`b` (to `a` when the segment has no length), in 2D or 3D.
pub fn segment_distance<const D: usize>(
    p: &nalgebra::Point<f64, D>,
    a: &nalgebra::Point<f64, D>,
    b: &nalgebra::Point<f64, D>,
) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// Angle between two unit directions in degrees (0..180).
pub fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let c = a.dot(b) / (a.norm() * b.norm());
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Row-major 4x4 matrix of an isometry, as written in `report.json`.
pub fn iso_to_rows(iso: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = iso.to_homogeneous();
    let mut r = [[0.0; 4]; 4];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = m[(i, j)];
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_follow_contract() {
        let [u, v] = surface_axes(&UnitVector3::new_normalize(Vector3::new(0.0, -1.0, 0.0)));
        assert!((u.into_inner() - Vector3::x()).norm() < 1e-12);
        assert!((v.into_inner() - Vector3::z()).norm() < 1e-12);
        let [u, v] = surface_axes(&Vector3::z_axis());
        assert!((u.into_inner() - Vector3::x()).norm() < 1e-12);
        assert!((v.into_inner() - Vector3::y()).norm() < 1e-12);
        let [u, v] = surface_axes(&-Vector3::z_axis());
        assert!((u.into_inner() - Vector3::x()).norm() < 1e-12);
        assert!((v.into_inner() - Vector3::y()).norm() < 1e-12);
    }

    #[test]
    fn newell_area_of_georeferenced_square() {
        let o = Vector3::new(5.0e5, 4.0e6, 100.0);
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 3.0], [0.0, 3.0]]
            .map(|[x, y]| Point3::new(x, y, 0.0) + o);
        assert!((polygon_area(&sq) - 6.0).abs() < 1e-9);
        assert!(newell_normal(&sq).z > 0.0);
    }

    #[test]
    fn plane_distance_and_transform() {
        let p = Plane::from_point_normal(&Point3::new(0.0, 0.0, 2.0), Vector3::z_axis());
        assert!((p.signed_distance(&Point3::new(1.0, 1.0, 3.0)) - 1.0).abs() < 1e-12);
        let iso = Isometry3::translation(0.0, 0.0, 1.0);
        assert!((p.transformed(&iso).offset - 3.0).abs() < 1e-12);
    }
}
