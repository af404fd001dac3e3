//! IFC geometry: placements, units, curves, profiles and the body representations real files
//! use, turned into polygon soups (one `Vec<Point3>` per planar face, outward CCW) in file
//! length units; the caller scales to metres.
//!
//! What cannot be built returns `Err(reason)`, naming the entity; the caller records it as
//! skipped. Curved edges are tessellated so that no chord is further than [`CHORD_TOL_M`] from
//! the true curve.

use super::step::{Entity, StepFile, Value};
use crate::geom::{Point3, Vector3};
use nalgebra::{Matrix4, Vector4};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;

mod curves;
mod polygons;
mod profiles;
mod solids;

pub use polygons::{extrude, face_with_holes};

/// Maximum distance between a tessellated curve and the true curve, metres.
pub const CHORD_TOL_M: f64 = 0.0005;

/// Deepest chain of nested items (mapped items, boolean operands) or curves (composite
/// segments, trimmed bases) followed. Real files nest two or three; a reference cycle would
/// otherwise recurse until the stack overflows.
pub const MAX_NESTING: usize = 32;

/// Longest `IfcLocalPlacement.PlacementRelTo` chain followed (site, building, storey, element
/// and a few more in real files); beyond it the chain is taken for a cycle.
pub const MAX_PLACEMENT_CHAIN: usize = 64;

/// Most items and curves visited for one representation item: operands shared between
/// several booleans are walked once per use, so a short chain of them can stand for an
/// exponential number of visits.
pub const MAX_VISITS: usize = 1 << 20;

/// A geometry failure: what could not be built, naming the entity.
pub type G<T> = std::result::Result<T, String>;

/// An affine transform in homogeneous coordinates (placements, mapping operators with scale).
pub type Xf = Matrix4<f64>;

/// A polygon soup: planar faces as point loops, counter-clockwise seen from outside.
pub type Faces = Vec<Vec<Point3<f64>>>;

/// Geometry context: the file, its units and a placement cache.
pub struct Geo<'a> {
    /// The parsed file.
    pub f: &'a StepFile,
    /// Metres per file length unit.
    pub length_scale: f64,
    /// Radians per file plane-angle unit.
    pub angle_scale: f64,
    placements: RefCell<HashMap<u32, Xf>>,
    /// Items and curves visited for the representation item being built.
    visits: Cell<usize>,
}

/// Applies an affine transform to a point.
pub fn apply(x: &Xf, p: &Point3<f64>) -> Point3<f64> {
    let v = x * Vector4::new(p.x, p.y, p.z, 1.0);
    Point3::new(v.x, v.y, v.z)
}

/// Transforms every face; a mirroring transform (negative determinant) reverses the loops so
/// that they stay counter-clockwise from outside.
pub fn transform_faces(x: &Xf, faces: &mut Faces) {
    let mirror = x.fixed_view::<3, 3>(0, 0).determinant() < 0.0;
    for f in faces.iter_mut() {
        for p in f.iter_mut() {
            *p = apply(x, p);
        }
        if mirror {
            f.reverse();
        }
    }
}

fn frame(o: Point3<f64>, x: Vector3<f64>, y: Vector3<f64>, z: Vector3<f64>) -> Xf {
    Matrix4::new(
        x.x, y.x, z.x, o.x, x.y, y.y, z.y, o.y, x.z, y.z, z.z, o.z, 0.0, 0.0, 0.0, 1.0,
    )
}

fn unit(v: Vector3<f64>) -> Option<Vector3<f64>> {
    let n = v.norm();
    (n > 1e-12 && n.is_finite()).then(|| v / n)
}

impl<'a> Geo<'a> {
    /// A context for a file with its unit scales.
    pub fn new(f: &'a StepFile, length_scale: f64, angle_scale: f64) -> Self {
        Geo {
            f,
            length_scale,
            angle_scale,
            placements: RefCell::new(HashMap::new()),
            visits: Cell::new(0),
        }
    }

    /// The chord tolerance in file units.
    fn tol(&self) -> f64 {
        CHORD_TOL_M / self.length_scale
    }

    /// Counts a visit of `e` at nesting `depth`; fails past [`MAX_NESTING`] or [`MAX_VISITS`].
    fn visit(&self, e: &Entity, depth: usize, what: &str) -> G<()> {
        if depth > MAX_NESTING {
            return Err(format!(
                "#{}: {what} nesting too deep (more than {MAX_NESTING} levels; a reference cycle?)",
                e.id
            ));
        }
        let n = self.visits.get() + 1;
        self.visits.set(n);
        if n > MAX_VISITS {
            return Err(format!(
                "#{}: too many nested items and curves (more than {MAX_VISITS}; shared operands?)",
                e.id
            ));
        }
        Ok(())
    }

    /// The entity a reference value points at.
    pub fn ent(&self, v: &Value) -> G<&'a Entity> {
        let id = v
            .as_ref_id()
            .ok_or_else(|| format!("expected a reference, found {v:?}"))?;
        self.f
            .get(id)
            .ok_or_else(|| format!("#{id} is not defined"))
    }

    fn num(&self, e: &Entity, i: usize) -> G<f64> {
        e.arg(i)
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("#{}={}: parameter {} is not a number", e.id, e.class, i + 1))
    }

    fn list<'v>(&self, e: &'v Entity, i: usize) -> G<&'v [Value]> {
        e.arg(i)
            .as_list()
            .ok_or_else(|| format!("#{}={}: parameter {} is not a list", e.id, e.class, i + 1))
    }

    fn coords(&self, l: &[Value], e: &Entity) -> G<Point3<f64>> {
        let c: Vec<f64> = l.iter().filter_map(Value::as_f64).collect();
        if c.len() != l.len() || c.len() < 2 || c.iter().any(|x| !x.is_finite()) {
            return Err(format!("#{}={}: bad coordinates", e.id, e.class));
        }
        Ok(Point3::new(c[0], c[1], c.get(2).copied().unwrap_or(0.0)))
    }

    /// An `IfcCartesianPoint` (2D points get z = 0).
    pub fn point(&self, v: &Value) -> G<Point3<f64>> {
        let e = self.ent(v)?;
        if e.class != "IFCCARTESIANPOINT" {
            return Err(format!("#{}={} is not a cartesian point", e.id, e.class));
        }
        self.coords(self.list(e, 0)?, e)
    }

    /// An `IfcDirection`, normalised.
    pub fn direction(&self, v: &Value) -> G<Vector3<f64>> {
        let e = self.ent(v)?;
        if e.class != "IFCDIRECTION" {
            return Err(format!("#{}={} is not a direction", e.id, e.class));
        }
        let p = self.coords(self.list(e, 0)?, e)?;
        unit(p.coords).ok_or_else(|| format!("#{}=IFCDIRECTION has zero length", e.id))
    }

    /// `IfcAxis2Placement3D` or `IfcAxis2Placement2D` as a transform.
    pub fn axis_placement(&self, v: &Value) -> G<Xf> {
        if matches!(v, Value::Null) {
            return Ok(Xf::identity());
        }
        let e = self.ent(v)?;
        match e.class.as_str() {
            "IFCAXIS2PLACEMENT3D" => {
                let o = self.point(e.arg(0))?;
                let z = match e.arg(1) {
                    Value::Null => Vector3::z(),
                    a => self.direction(a)?,
                };
                let r = match e.arg(2) {
                    Value::Null => {
                        if z.x.abs() > 0.9 {
                            Vector3::y()
                        } else {
                            Vector3::x()
                        }
                    }
                    a => self.direction(a)?,
                };
                let x = unit(r - z * r.dot(&z))
                    .ok_or_else(|| format!("#{}: RefDirection parallel to Axis", e.id))?;
                Ok(frame(o, x, z.cross(&x), z))
            }
            "IFCAXIS2PLACEMENT2D" => {
                let o = self.point(e.arg(0))?;
                let r = match e.arg(1) {
                    Value::Null => Vector3::x(),
                    a => self.direction(a)?,
                };
                let x = unit(Vector3::new(r.x, r.y, 0.0))
                    .ok_or_else(|| format!("#{}: zero RefDirection", e.id))?;
                Ok(frame(o, x, Vector3::z().cross(&x), Vector3::z()))
            }
            "IFCAXIS1PLACEMENT" => {
                let o = self.point(e.arg(0))?;
                let z = match e.arg(1) {
                    Value::Null => Vector3::z(),
                    a => self.direction(a)?,
                };
                let r = if z.x.abs() > 0.9 {
                    Vector3::y()
                } else {
                    Vector3::x()
                };
                let x = unit(r - z * r.dot(&z)).unwrap_or(Vector3::x());
                Ok(frame(o, x, z.cross(&x), z))
            }
            c => Err(format!("#{}={c}: unsupported placement", e.id)),
        }
    }

    /// The world transform of an `IfcLocalPlacement` chain (cached; cycles are refused).
    pub fn object_placement(&self, v: &Value) -> G<Xf> {
        self.placement_depth(v, 0)
    }

    fn placement_depth(&self, v: &Value, depth: usize) -> G<Xf> {
        if matches!(v, Value::Null) {
            return Ok(Xf::identity());
        }
        let e = self.ent(v)?;
        if let Some(x) = self.placements.borrow().get(&e.id) {
            return Ok(*x);
        }
        if depth > MAX_PLACEMENT_CHAIN {
            return Err(format!(
                "#{}: placement chain too deep (more than {MAX_PLACEMENT_CHAIN} levels; a cycle?)",
                e.id
            ));
        }
        let x = match e.class.as_str() {
            "IFCLOCALPLACEMENT" => {
                let parent = self.placement_depth(e.arg(0), depth + 1)?;
                parent * self.axis_placement(e.arg(1))?
            }
            c => return Err(format!("#{}={c}: unsupported object placement", e.id)),
        };
        self.placements.borrow_mut().insert(e.id, x);
        Ok(x)
    }

    /// An `IfcCartesianTransformationOperator2D/3D` (uniform or not) as a transform.
    pub fn transform_operator(&self, v: &Value) -> G<Xf> {
        let e = self.ent(v)?;
        let is3 = e.class.contains("3D");
        let opt_dir = |i: usize| -> G<Option<Vector3<f64>>> {
            match e.arg(i) {
                Value::Null => Ok(None),
                a => self.direction(a).map(Some),
            }
        };
        let a1 = opt_dir(0)?;
        let a2 = opt_dir(1)?;
        let o = self.point(e.arg(2))?;
        let s = match e.arg(3) {
            Value::Null => 1.0,
            x => x.as_f64().ok_or_else(|| format!("#{}: bad Scale", e.id))?,
        };
        let a3 = if is3 { opt_dir(4)? } else { None };
        let (s2, s3) = if e.class.ends_with("NONUNIFORM") {
            let o2 = e.arg(if is3 { 5 } else { 4 }).as_f64().unwrap_or(s);
            let o3 = if is3 {
                e.arg(6).as_f64().unwrap_or(s)
            } else {
                s
            };
            (o2, o3)
        } else {
            (s, s)
        };
        // ISO 10303-42 base_axis: Z first, X projected off Z, Y projected off both.
        let z = a3.unwrap_or(Vector3::z());
        let x0 = a1.unwrap_or(if z.x.abs() > 0.9 {
            Vector3::y()
        } else {
            Vector3::x()
        });
        let x = unit(x0 - z * x0.dot(&z))
            .ok_or_else(|| format!("#{}: Axis1 parallel to Axis3", e.id))?;
        let y0 = a2.unwrap_or(z.cross(&x));
        let y = unit(y0 - z * y0.dot(&z) - x * y0.dot(&x))
            .ok_or_else(|| format!("#{}: Axis2 degenerate", e.id))?;
        Ok(frame(o, x * s, y * s2, z * s3))
    }
}

#[cfg(test)]
mod tests;
