//! IFC geometry: placements, units, curves, profiles and the body representations real files
//! use, turned into polygon soups (one `Vec<Point3>` per planar face, outward CCW) in file
//! length units; the caller scales to metres.
//!
//! What cannot be built returns `Err(reason)`, naming the entity; the caller records it as
//! skipped. Curved edges are tessellated so that no chord is further than [`CHORD_TOL_M`] from
//! the true curve.

use super::csg;
use super::step::{Entity, StepFile, Value};
use crate::geom::{Point2, Point3, Vector3};
use geo::TriangulateEarcut;
use nalgebra::{Matrix4, Vector4};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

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

    // ---------------------------------------------------------------- curves

    /// Points along a curve in its own coordinates (2D curves have z = 0); arcs tessellated.
    pub fn curve(&self, v: &Value) -> G<Vec<Point3<f64>>> {
        self.curve_at(v, 0)
    }

    fn curve_at(&self, v: &Value, depth: usize) -> G<Vec<Point3<f64>>> {
        let e = self.ent(v)?;
        self.visit(e, depth, "curve")?;
        let mut pts = match e.class.as_str() {
            "IFCPOLYLINE" => self
                .list(e, 0)?
                .iter()
                .map(|p| self.point(p))
                .collect::<G<Vec<_>>>()?,
            "IFCINDEXEDPOLYCURVE" => self.indexed_poly_curve(e)?,
            "IFCCOMPOSITECURVE" => {
                let mut out = Vec::new();
                for s in self.list(e, 0)? {
                    let seg = self.ent(s)?;
                    if seg.class != "IFCCOMPOSITECURVESEGMENT"
                        && seg.class != "IFCREPARAMETRISEDCOMPOSITECURVESEGMENT"
                    {
                        return Err(format!(
                            "#{}={}: unsupported composite segment",
                            seg.id, seg.class
                        ));
                    }
                    let mut p = self.curve_at(seg.arg(2), depth + 1)?;
                    if seg.arg(1).as_enum() == Some("F") {
                        p.reverse();
                    }
                    append_points(&mut out, p);
                }
                out
            }
            "IFCTRIMMEDCURVE" => self.trimmed_curve(e, depth)?,
            "IFCCIRCLE" | "IFCELLIPSE" => {
                let (x, r1, r2) = self.conic(e)?;
                let n = arc_segments(TAU, r1.max(r2), self.tol());
                (0..n)
                    .map(|k| conic_point(&x, r1, r2, TAU * k as f64 / n as f64))
                    .collect()
            }
            c => return Err(format!("#{}={c}: unsupported curve", e.id)),
        };
        pts.dedup_by(|a, b| (*a - *b).norm() < 1e-9);
        Ok(pts)
    }

    fn indexed_poly_curve(&self, e: &Entity) -> G<Vec<Point3<f64>>> {
        let list = self.ent(e.arg(0))?;
        let pts: Vec<Point3<f64>> = self
            .list(list, 0)?
            .iter()
            .map(|c| self.coords(c.as_list().unwrap_or(&[]), list))
            .collect::<G<_>>()?;
        let at = |i: &Value| -> G<Point3<f64>> {
            let k = i.as_f64().unwrap_or(0.0) as usize;
            k.checked_sub(1)
                .and_then(|k| pts.get(k))
                .copied()
                .ok_or_else(|| format!("#{}: point index {k} out of range", e.id))
        };
        let Some(segs) = e.arg(1).as_list() else {
            return Ok(pts.clone());
        };
        let mut out = Vec::new();
        for s in segs {
            let Value::Typed(kind, inner) = s else {
                return Err(format!(
                    "#{}: segment is not IFCLINEINDEX/IFCARCINDEX",
                    e.id
                ));
            };
            let idx = inner.as_list().unwrap_or(&[]);
            let p: Vec<Point3<f64>> = idx.iter().map(at).collect::<G<_>>()?;
            match (kind.as_str(), p.as_slice()) {
                ("IFCLINEINDEX", _) => append_points(&mut out, p),
                ("IFCARCINDEX", [a, b, c]) => append_points(&mut out, arc3(a, b, c, self.tol())),
                _ => return Err(format!("#{}: bad segment {kind}", e.id)),
            }
        }
        Ok(out)
    }

    /// A circle's or ellipse's placement and semi-axes.
    fn conic(&self, e: &Entity) -> G<(Xf, f64, f64)> {
        let x = self.axis_placement(e.arg(0))?;
        let r1 = self.num(e, 1)?;
        let r2 = if e.class == "IFCELLIPSE" {
            self.num(e, 2)?
        } else {
            r1
        };
        Ok((x, r1, r2))
    }

    fn trimmed_curve(&self, e: &Entity, depth: usize) -> G<Vec<Point3<f64>>> {
        let basis = self.ent(e.arg(0))?;
        let sense = e.arg(3).as_enum() != Some("F");
        let prefer_cartesian = e.arg(4).as_enum() == Some("CARTESIAN");
        let trim = |i: usize| -> (Option<f64>, Option<Point3<f64>>) {
            let mut par = None;
            let mut pt = None;
            for t in e.arg(i).as_list().unwrap_or(&[]) {
                match t {
                    Value::Typed(n, v) if n == "IFCPARAMETERVALUE" => par = v.as_f64(),
                    Value::Ref(_) => pt = self.point(t).ok(),
                    _ => {}
                }
            }
            (par, pt)
        };
        let (t1, t2) = (trim(1), trim(2));
        match basis.class.as_str() {
            "IFCCIRCLE" | "IFCELLIPSE" => {
                let (x, r1, r2) = self.conic(basis)?;
                let inv = x.try_inverse().ok_or("singular circle placement")?;
                let angle = |t: &(Option<f64>, Option<Point3<f64>>)| -> G<f64> {
                    match (t.0, t.1, prefer_cartesian) {
                        (Some(p), None, _) | (Some(p), Some(_), false) => Ok(p * self.angle_scale),
                        (_, Some(q), _) => {
                            let l = apply(&inv, &q);
                            Ok((l.y / r2).atan2(l.x / r1))
                        }
                        _ => Err(format!("#{}: trimmed curve without trims", e.id)),
                    }
                };
                let (a1, a2) = (angle(&t1)?, angle(&t2)?);
                let mut span = if sense { a2 - a1 } else { a1 - a2 };
                span = span.rem_euclid(TAU);
                if span < 1e-9 {
                    span = TAU;
                }
                let n = arc_segments(span, r1.max(r2), self.tol());
                let dir = if sense { 1.0 } else { -1.0 };
                Ok((0..=n)
                    .map(|k| conic_point(&x, r1, r2, a1 + dir * span * k as f64 / n as f64))
                    .collect())
            }
            "IFCLINE" => {
                let p0 = self.point(basis.arg(0))?;
                let vec = self.ent(basis.arg(1))?;
                let d = self.direction(vec.arg(0))? * vec.arg(1).as_f64().unwrap_or(1.0);
                let at = |t: &(Option<f64>, Option<Point3<f64>>)| -> G<Point3<f64>> {
                    match (t.0, t.1) {
                        (_, Some(q)) if prefer_cartesian || t.0.is_none() => Ok(q),
                        (Some(p), _) => Ok(p0 + d * p),
                        _ => Err(format!("#{}: trimmed line without trims", e.id)),
                    }
                };
                let (a, b) = (at(&t1)?, at(&t2)?);
                Ok(if sense { vec![a, b] } else { vec![b, a] })
            }
            "IFCPOLYLINE" | "IFCCOMPOSITECURVE" | "IFCINDEXEDPOLYCURVE"
                if t1.1.is_some() && t2.1.is_some() =>
            {
                // Trimmed polylines: kept whole between the trim points' nearest vertices.
                self.curve_at(e.arg(0), depth + 1)
            }
            c => Err(format!("#{}: trimmed curve on unsupported {c}", e.id)),
        }
    }

    // ---------------------------------------------------------------- profiles

    /// A profile's closed rings in its plane: outer first (CCW), then holes (CW).
    pub fn profile(&self, v: &Value) -> G<Vec<Vec<Point2<f64>>>> {
        let e = self.ent(v)?;
        let ring = |pts: Vec<Point3<f64>>| -> Vec<Point2<f64>> {
            let mut r: Vec<Point2<f64>> = pts.iter().map(|p| Point2::new(p.x, p.y)).collect();
            while r.len() > 1
                && r.first()
                    .zip(r.last())
                    .is_some_and(|(a, b)| (a - b).norm() < 1e-9)
            {
                r.pop();
            }
            r
        };
        let placed = |rings: Vec<Vec<Point2<f64>>>, pos: &Value| -> G<Vec<Vec<Point2<f64>>>> {
            let x = self.axis_placement(pos)?;
            Ok(rings
                .into_iter()
                .map(|r| {
                    r.iter()
                        .map(|p| {
                            let q = apply(&x, &Point3::new(p.x, p.y, 0.0));
                            Point2::new(q.x, q.y)
                        })
                        .collect()
                })
                .collect())
        };
        let mut rings = match e.class.as_str() {
            "IFCRECTANGLEPROFILEDEF" => {
                let (hx, hy) = (self.num(e, 3)? / 2.0, self.num(e, 4)? / 2.0);
                let r = vec![
                    Point2::new(-hx, -hy),
                    Point2::new(hx, -hy),
                    Point2::new(hx, hy),
                    Point2::new(-hx, hy),
                ];
                placed(vec![r], e.arg(2))?
            }
            "IFCCIRCLEPROFILEDEF" | "IFCCIRCLEHOLLOWPROFILEDEF" => {
                let r = self.num(e, 3)?;
                let mut rings = vec![circle2(r, self.tol())];
                if e.class == "IFCCIRCLEHOLLOWPROFILEDEF" {
                    let ri = r - self.num(e, 4)?;
                    rings.push(circle2(ri, self.tol()));
                }
                placed(rings, e.arg(2))?
            }
            "IFCRECTANGLEHOLLOWPROFILEDEF" => {
                let (hx, hy, t) = (
                    self.num(e, 3)? / 2.0,
                    self.num(e, 4)? / 2.0,
                    self.num(e, 5)?,
                );
                let rect = |hx: f64, hy: f64| {
                    vec![
                        Point2::new(-hx, -hy),
                        Point2::new(hx, -hy),
                        Point2::new(hx, hy),
                        Point2::new(-hx, hy),
                    ]
                };
                placed(vec![rect(hx, hy), rect(hx - t, hy - t)], e.arg(2))?
            }
            "IFCARBITRARYCLOSEDPROFILEDEF" => vec![ring(self.curve(e.arg(2))?)],
            "IFCARBITRARYPROFILEDEFWITHVOIDS" => {
                let mut rings = vec![ring(self.curve(e.arg(2))?)];
                for c in self.list(e, 3)? {
                    rings.push(ring(self.curve(c)?));
                }
                rings
            }
            c => return Err(format!("#{}={c}: unsupported profile", e.id)),
        };
        for (k, r) in rings.iter_mut().enumerate() {
            if r.len() < 3 {
                return Err(format!(
                    "#{}={}: ring with fewer than 3 points",
                    e.id, e.class
                ));
            }
            let ccw = signed_area2(r) > 0.0;
            if ccw != (k == 0) {
                r.reverse();
            }
        }
        Ok(rings)
    }

    // ---------------------------------------------------------------- solids

    /// The faces of one representation item, in the item's coordinates (file units).
    pub fn item(&self, v: &Value) -> G<Faces> {
        self.visits.set(0);
        self.item_depth(v, 0)
    }

    fn item_depth(&self, v: &Value, depth: usize) -> G<Faces> {
        let e = self.ent(v)?;
        self.visit(e, depth, "representation")?;
        match e.class.as_str() {
            "IFCEXTRUDEDAREASOLID" | "IFCEXTRUDEDAREASOLIDTAPERED" => {
                let rings = self.profile(e.arg(0))?;
                let x = self.axis_placement(e.arg(1))?;
                let d = self.direction(e.arg(2))?;
                let depth = self.num(e, 3)?;
                let mut faces = extrude(&rings, d * depth);
                transform_faces(&x, &mut faces);
                Ok(faces)
            }
            "IFCFACETEDBREP" | "IFCFACETEDBREPWITHVOIDS" => {
                let mut faces = self.shell(e.arg(0))?;
                if e.class.ends_with("WITHVOIDS") {
                    for s in e.arg(1).as_list().unwrap_or(&[]) {
                        faces.extend(self.shell(s)?);
                    }
                }
                Ok(faces)
            }
            "IFCFACEBASEDSURFACEMODEL" | "IFCSHELLBASEDSURFACEMODEL" => {
                let mut faces = Vec::new();
                for s in self.list(e, 0)? {
                    faces.extend(self.shell(s)?);
                }
                Ok(faces)
            }
            "IFCCLOSEDSHELL" | "IFCOPENSHELL" | "IFCCONNECTEDFACESET" => self.shell(v),
            "IFCPOLYGONALFACESET" => self.polygonal_face_set(e),
            "IFCTRIANGULATEDFACESET" | "IFCTRIANGULATEDIRREGULARNETWORK" => {
                self.triangulated_face_set(e)
            }
            "IFCMAPPEDITEM" => {
                let map = self.ent(e.arg(0))?;
                let origin = self.axis_placement(map.arg(0))?;
                let rep = self.ent(map.arg(1))?;
                let target = self.transform_operator(e.arg(1))?;
                let mut faces = Vec::new();
                for it in self.list(rep, 3)? {
                    faces.extend(self.item_depth(it, depth + 1)?);
                }
                transform_faces(&(target * origin), &mut faces);
                Ok(faces)
            }
            "IFCBOOLEANCLIPPINGRESULT" | "IFCBOOLEANRESULT" => {
                let op = e.arg(0).as_enum().unwrap_or("");
                let mut a = self.item_depth(e.arg(1), depth + 1)?;
                match op {
                    "DIFFERENCE" => {
                        let cutters = self.cutters(e.arg(2), &a, depth + 1)?;
                        for c in cutters {
                            a = csg::subtract(&a, &c);
                        }
                        Ok(a)
                    }
                    "UNION" => {
                        a.extend(self.item_depth(e.arg(2), depth + 1)?);
                        Ok(a)
                    }
                    o => Err(format!("#{}: boolean {o} not supported", e.id)),
                }
            }
            c => Err(format!("#{}={c}: unsupported representation item", e.id)),
        }
    }

    /// The second operand of a difference as convex polytopes (half-spaces bounded to the
    /// first operand's box, plus a margin).
    fn cutters(&self, v: &Value, a: &Faces, depth: usize) -> G<Vec<csg::Convex>> {
        let e = self.ent(v)?;
        let bb = crate::geom::Aabb::from_points(a.iter().flatten());
        if bb.is_empty() {
            return Ok(Vec::new());
        }
        let margin = bb.size().norm() + 1.0;
        let big = bb.inflated(margin);
        match e.class.as_str() {
            "IFCHALFSPACESOLID" | "IFCPOLYGONALBOUNDEDHALFSPACE" | "IFCBOXEDHALFSPACE" => {
                let plane = self.ent(e.arg(0))?;
                if plane.class != "IFCPLANE" {
                    return Err(format!(
                        "#{}: half-space on {} not supported",
                        e.id, plane.class
                    ));
                }
                let px = self.axis_placement(plane.arg(0))?;
                let o = apply(&px, &Point3::origin());
                let n = (px.fixed_view::<3, 1>(0, 2)).into_owned();
                // AgreementFlag TRUE: the normal points away from the half-space's material.
                let inward = if e.arg(1).as_enum() == Some("F") {
                    -n
                } else {
                    n
                };
                let mut base = csg::box_planes(&big);
                base.push(csg::Plane3 {
                    n: inward,
                    d: inward.dot(&o.coords),
                });
                if e.class != "IFCPOLYGONALBOUNDEDHALFSPACE" {
                    return Ok(vec![csg::Convex::from_planes(base)]
                        .into_iter()
                        .flatten()
                        .collect());
                }
                let bx = self.axis_placement(e.arg(2))?;
                let ring: Vec<Point2<f64>> = self
                    .curve(e.arg(3))?
                    .iter()
                    .map(|p| Point2::new(p.x, p.y))
                    .collect();
                let mut out = Vec::new();
                for piece in convex_pieces(&ring) {
                    let mut planes = base.clone();
                    let n = piece.len();
                    for k in 0..n {
                        let (p, q) = (piece[k], piece[(k + 1) % n]);
                        let a = apply(&bx, &Point3::new(p.x, p.y, 0.0));
                        let b = apply(&bx, &Point3::new(q.x, q.y, 0.0));
                        let z = bx.fixed_view::<3, 1>(0, 2).into_owned();
                        if let Some(nn) = unit((b - a).cross(&z)) {
                            planes.push(csg::Plane3 {
                                n: nn,
                                d: nn.dot(&a.coords),
                            });
                        }
                    }
                    out.extend(csg::Convex::from_planes(planes));
                }
                Ok(out)
            }
            _ => {
                let faces = self.item_depth(v, depth)?;
                csg::Convex::from_faces(&faces)
                    .map(|c| vec![c])
                    .ok_or_else(|| format!("#{}={}: boolean operand is not convex", e.id, e.class))
            }
        }
    }

    fn shell(&self, v: &Value) -> G<Faces> {
        let e = self.ent(v)?;
        let mut out = Vec::new();
        for fv in self.list(e, 0)? {
            let face = self.ent(fv)?;
            let mut outer: Option<Vec<Point3<f64>>> = None;
            let mut holes = Vec::new();
            for bv in self.list(face, 0)? {
                let b = self.ent(bv)?;
                let lp = self.ent(b.arg(0))?;
                if lp.class != "IFCPOLYLOOP" {
                    return Err(format!(
                        "#{}={}: face bound is not a poly loop",
                        lp.id, lp.class
                    ));
                }
                let mut pts: Vec<Point3<f64>> = self
                    .list(lp, 0)?
                    .iter()
                    .map(|p| self.point(p))
                    .collect::<G<_>>()?;
                if b.arg(1).as_enum() == Some("F") {
                    pts.reverse();
                }
                if b.class == "IFCFACEOUTERBOUND" && outer.is_none() {
                    outer = Some(pts);
                } else {
                    holes.push(pts);
                }
            }
            if outer.is_none() && !holes.is_empty() {
                // Bounds without an explicit outer one: the largest is the outer loop.
                let k = (0..holes.len())
                    .max_by(|&i, &j| {
                        crate::geom::polygon_area(&holes[i])
                            .total_cmp(&crate::geom::polygon_area(&holes[j]))
                    })
                    .unwrap_or(0);
                outer = Some(holes.remove(k));
            }
            if let Some(o) = outer {
                out.extend(face_with_holes(o, holes));
            }
        }
        Ok(out)
    }

    fn point_list(&self, v: &Value) -> G<Vec<Point3<f64>>> {
        let e = self.ent(v)?;
        self.list(e, 0)?
            .iter()
            .map(|c| self.coords(c.as_list().unwrap_or(&[]), e))
            .collect()
    }

    fn polygonal_face_set(&self, e: &Entity) -> G<Faces> {
        let pts = self.point_list(e.arg(0))?;
        let pn = index_list(e.arg(3));
        let lookup = |l: &[Value]| indexed_points(l, &pts, &pn, e.id);
        let mut out = Vec::new();
        for fv in self.list(e, 2)? {
            let f = self.ent(fv)?;
            let outer = lookup(self.list(f, 0)?)?;
            let holes = match f.class.as_str() {
                "IFCINDEXEDPOLYGONALFACEWITHVOIDS" => self
                    .list(f, 1)?
                    .iter()
                    .map(|h| lookup(h.as_list().unwrap_or(&[])))
                    .collect::<G<Vec<_>>>()?,
                _ => Vec::new(),
            };
            out.extend(face_with_holes(outer, holes));
        }
        Ok(out)
    }

    fn triangulated_face_set(&self, e: &Entity) -> G<Faces> {
        let pts = self.point_list(e.arg(0))?;
        // (Coordinates, Normals, Closed, CoordIndex, PnIndex) in IFC4 and IFC4X3 alike.
        let idx = 3;
        let pn = index_list(e.arg(4));
        let mut out = Vec::new();
        for t in self.list(e, idx)? {
            let tri = indexed_points(t.as_list().unwrap_or(&[]), &pts, &pn, e.id)?;
            if tri.len() == 3 {
                out.push(tri);
            }
        }
        Ok(out)
    }
}

/// A face set's optional `PnIndex` list (empty when `$`).
fn index_list(v: &Value) -> Vec<usize> {
    v.as_list()
        .map(|l| {
            l.iter()
                .filter_map(|x| x.as_f64())
                .map(|x| x as usize)
                .collect()
        })
        .unwrap_or_default()
}

/// Points of a face set by their 1-based indices, through the optional 1-based `PnIndex`.
fn indexed_points(
    idx: &[Value],
    pts: &[Point3<f64>],
    pn: &[usize],
    id: impl std::fmt::Display,
) -> G<Vec<Point3<f64>>> {
    idx.iter()
        .map(|i| {
            let k = i.as_f64().unwrap_or(0.0) as usize;
            let k = if pn.is_empty() {
                Some(k)
            } else {
                k.checked_sub(1).and_then(|j| pn.get(j)).copied()
            };
            k.and_then(|k| k.checked_sub(1))
                .and_then(|k| pts.get(k))
                .copied()
                .ok_or_else(|| format!("#{id}: coordinate index out of range"))
        })
        .collect()
}

fn append_points(out: &mut Vec<Point3<f64>>, p: Vec<Point3<f64>>) {
    for q in p {
        if out.last().is_none_or(|l| (l - q).norm() > 1e-9) {
            out.push(q);
        }
    }
}

/// Segments so that the sagitta of each chord is at most `tol` (at least 1; 8 for a full turn).
fn arc_segments(span: f64, r: f64, tol: f64) -> usize {
    let r = r.abs();
    let step = if r <= tol {
        PI
    } else {
        2.0 * (1.0 - tol / r).acos()
    };
    let n = (span.abs() / step.max(1e-3)).ceil() as usize;
    let min = if span.abs() > TAU - 1e-6 { 8 } else { 1 };
    n.clamp(min, 4096)
}

fn conic_point(x: &Xf, r1: f64, r2: f64, t: f64) -> Point3<f64> {
    apply(x, &Point3::new(r1 * t.cos(), r2 * t.sin(), 0.0))
}

fn circle2(r: f64, tol: f64) -> Vec<Point2<f64>> {
    let n = arc_segments(TAU, r, tol);
    (0..n)
        .map(|k| {
            let t = TAU * k as f64 / n as f64;
            Point2::new(r * t.cos(), r * t.sin())
        })
        .collect()
}

/// An arc through three points (start, mid, end), tessellated.
fn arc3(a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>, tol: f64) -> Vec<Point3<f64>> {
    let (ab, ac) = (b - a, c - a);
    let n = ab.cross(&ac);
    let nn = n.norm_squared();
    if nn < 1e-18 {
        return vec![*a, *c];
    }
    // Circumcentre of the triangle.
    let centre =
        a + (ac.norm_squared() * n.cross(&ab) + ab.norm_squared() * ac.cross(&n)) / (2.0 * nn);
    let r = (a - centre).norm();
    let u = (a - centre) / r;
    let w = n.normalize().cross(&u);
    let ang = |p: &Point3<f64>| {
        let d = p - centre;
        d.dot(&w).atan2(d.dot(&u)).rem_euclid(TAU)
    };
    let span = ang(c);
    let k = arc_segments(span, r, tol);
    (0..=k)
        .map(|i| {
            let t = span * i as f64 / k as f64;
            centre + (u * t.cos() + w * t.sin()) * r
        })
        .collect()
}

fn signed_area2(r: &[Point2<f64>]) -> f64 {
    let n = r.len();
    (0..n)
        .map(|i| {
            let (p, q) = (r[i], r[(i + 1) % n]);
            p.x * q.y - q.x * p.y
        })
        .sum::<f64>()
        / 2.0
}

/// Triangulates a polygon with holes in 2D: triangles as index triples into the concatenated
/// rings.
fn triangulate2(rings: &[Vec<Point2<f64>>]) -> Vec<[usize; 3]> {
    let Some(outer) = rings.first() else {
        return Vec::new();
    };
    if rings
        .iter()
        .flatten()
        .any(|p| !p.x.is_finite() || !p.y.is_finite())
    {
        return Vec::new();
    }
    let ls = |r: &Vec<Point2<f64>>| {
        geo::LineString::from(r.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>())
    };
    let poly = geo::Polygon::new(ls(outer), rings.iter().skip(1).map(ls).collect());
    let raw = poly.earcut_triangles_raw();
    let coords: Vec<Point2<f64>> = raw
        .vertices
        .chunks(2)
        .map(|c| Point2::new(c[0], c.get(1).copied().unwrap_or(0.0)))
        .collect();
    // Map earcut's vertices back to ring indices (it may add closing duplicates).
    let all: Vec<Point2<f64>> = rings.iter().flatten().copied().collect();
    let find = |p: &Point2<f64>| all.iter().position(|q| (q - p).norm() < 1e-12);
    let map: Vec<Option<usize>> = coords.iter().map(find).collect();
    raw.triangle_indices
        .chunks(3)
        .filter_map(|t| {
            let a = map.get(*t.first()?).copied().flatten()?;
            let b = map.get(*t.get(1)?).copied().flatten()?;
            let c = map.get(*t.get(2)?).copied().flatten()?;
            Some([a, b, c])
        })
        .collect()
}

/// Extrudes closed rings (outer CCW, holes CW) by vector `d`: caps and side quads, outward.
pub fn extrude(rings: &[Vec<Point2<f64>>], d: Vector3<f64>) -> Faces {
    let mut out = Faces::new();
    let lift = |p: &Point2<f64>, top: bool| {
        let b = Point3::new(p.x, p.y, 0.0);
        if top {
            b + d
        } else {
            b
        }
    };
    let flip = d.z < 0.0;
    let push = |mut f: Vec<Point3<f64>>, out: &mut Faces| {
        if flip {
            f.reverse();
        }
        out.push(f);
    };
    for r in rings {
        let n = r.len();
        for i in 0..n {
            let (a, b) = (&r[i], &r[(i + 1) % n]);
            push(
                vec![lift(a, false), lift(b, false), lift(b, true), lift(a, true)],
                &mut out,
            );
        }
    }
    if rings.len() == 1 {
        let r = &rings[0];
        push(r.iter().rev().map(|p| lift(p, false)).collect(), &mut out);
        push(r.iter().map(|p| lift(p, true)).collect(), &mut out);
    } else {
        let all: Vec<Point2<f64>> = rings.iter().flatten().copied().collect();
        for t in triangulate2(rings) {
            let [a, b, c] = t.map(|k| all[k]);
            let ccw = (b - a).perp(&(c - a)) > 0.0;
            let (b, c) = if ccw { (b, c) } else { (c, b) };
            push(
                vec![lift(&a, true), lift(&b, true), lift(&c, true)],
                &mut out,
            );
            push(
                vec![lift(&a, false), lift(&c, false), lift(&b, false)],
                &mut out,
            );
        }
    }
    out
}

/// A planar face with holes as simple polygons: itself when it has none, else triangles.
pub fn face_with_holes(outer: Vec<Point3<f64>>, holes: Vec<Vec<Point3<f64>>>) -> Faces {
    if outer.len() < 3 {
        return Vec::new();
    }
    if holes.is_empty() {
        return vec![outer];
    }
    let Some(n) = unit(crate::geom::newell_normal(&outer)) else {
        return Vec::new();
    };
    let u = unit(
        if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        }
        .cross(&n),
    )
    .unwrap_or(Vector3::x());
    let v = n.cross(&u);
    let o = outer[0];
    let to2 = |p: &Point3<f64>| Point2::new((p - o).dot(&u), (p - o).dot(&v));
    let mut rings: Vec<Vec<Point2<f64>>> = vec![outer.iter().map(to2).collect()];
    rings.extend(
        holes
            .iter()
            .filter(|h| h.len() >= 3)
            .map(|h| h.iter().map(to2).collect()),
    );
    let all3: Vec<Point3<f64>> = std::iter::once(&outer)
        .chain(holes.iter().filter(|h| h.len() >= 3))
        .flatten()
        .copied()
        .collect();
    triangulate2(&rings)
        .into_iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| all3[k]);
            if (b - a).cross(&(c - a)).dot(&n) >= 0.0 {
                vec![a, b, c]
            } else {
                vec![a, c, b]
            }
        })
        .collect()
}

/// Convex pieces of a simple polygon: itself when convex, else its triangles.
fn convex_pieces(ring: &[Point2<f64>]) -> Vec<Vec<Point2<f64>>> {
    let mut r: Vec<Point2<f64>> = ring.to_vec();
    while r.len() > 1
        && r.first()
            .zip(r.last())
            .is_some_and(|(a, b)| (a - b).norm() < 1e-9)
    {
        r.pop();
    }
    if r.len() < 3 {
        return Vec::new();
    }
    if signed_area2(&r) < 0.0 {
        r.reverse();
    }
    let n = r.len();
    let convex =
        (0..n).all(|i| (r[(i + 1) % n] - r[i]).perp(&(r[(i + 2) % n] - r[(i + 1) % n])) >= -1e-12);
    if convex {
        return vec![r];
    }
    triangulate2(std::slice::from_ref(&r))
        .into_iter()
        .map(|t| {
            let mut p = t.map(|k| r[k]).to_vec();
            if signed_area2(&p) < 0.0 {
                p.reverse();
            }
            p
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ifc::step::parse_step;
    use std::path::Path;

    fn file(data: &str) -> StepFile {
        let t = format!(
            "ISO-10303-21;HEADER;FILE_DESCRIPTION((''),'2;1');FILE_NAME('','',(''),(''),'','','');FILE_SCHEMA(('IFC4'));ENDSEC;DATA;\n{data}\nENDSEC;END-ISO-10303-21;"
        );
        parse_step(t.as_bytes(), Path::new("t.ifc")).unwrap()
    }

    fn area(f: &Faces) -> f64 {
        f.iter().map(|p| crate::geom::polygon_area(p)).sum()
    }

    #[test]
    fn placement_chain_composes() {
        let f = file(
            "#1=IFCCARTESIANPOINT((10.,0.,0.));#2=IFCDIRECTION((0.,0.,1.));#3=IFCDIRECTION((0.,1.,0.));\
             #4=IFCAXIS2PLACEMENT3D(#1,#2,#3);#5=IFCLOCALPLACEMENT($,#4);\
             #6=IFCCARTESIANPOINT((1.,2.,3.));#7=IFCAXIS2PLACEMENT3D(#6,$,$);#8=IFCLOCALPLACEMENT(#5,#7);",
        );
        let g = Geo::new(&f, 1.0, 1.0);
        let x = g.object_placement(&Value::Ref(8)).unwrap();
        // Parent rotated 90° about Z: local (1,2,3) -> (-2,1,3), then moved by (10,0,0).
        let p = apply(&x, &Point3::origin());
        assert!((p - Point3::new(8.0, 1.0, 3.0)).norm() < 1e-12, "{p}");
    }

    #[test]
    fn rectangle_extrusion_area_and_box() {
        let f = file(
            "#1=IFCCARTESIANPOINT((0.,0.));#2=IFCAXIS2PLACEMENT2D(#1,$);\
             #3=IFCRECTANGLEPROFILEDEF(.AREA.,$,#2,4.,0.2);#4=IFCCARTESIANPOINT((0.,0.,0.));\
             #5=IFCAXIS2PLACEMENT3D(#4,$,$);#6=IFCDIRECTION((0.,0.,1.));\
             #7=IFCEXTRUDEDAREASOLID(#3,#5,#6,3.);",
        );
        let g = Geo::new(&f, 1.0, 1.0);
        let faces = g.item(&Value::Ref(7)).unwrap();
        assert_eq!(faces.len(), 6);
        let want = 2.0 * (4.0 * 0.2 + 4.0 * 3.0 + 0.2 * 3.0);
        assert!((area(&faces) - want).abs() < 1e-9);
        let bb = crate::geom::Aabb::from_points(faces.iter().flatten());
        assert!((bb.min - Point3::new(-2.0, -0.1, 0.0)).norm() < 1e-12);
        assert!((bb.max - Point3::new(2.0, 0.1, 3.0)).norm() < 1e-12);
        // Outward: the top face's normal points up.
        let top = faces
            .iter()
            .find(|f| f.iter().all(|p| (p.z - 3.0).abs() < 1e-12))
            .unwrap();
        assert!(crate::geom::newell_normal(top).z > 0.0);
    }

    #[test]
    fn profile_with_void_and_circle_tolerance() {
        let f = file(
            "#1=IFCCARTESIANPOINT((0.,0.));#2=IFCCARTESIANPOINT((2.,0.));#3=IFCCARTESIANPOINT((2.,2.));\
             #4=IFCCARTESIANPOINT((0.,2.));#5=IFCPOLYLINE((#1,#2,#3,#4,#1));\
             #6=IFCCARTESIANPOINTLIST2D(((0.5,0.5),(1.5,0.5),(1.5,1.5),(0.5,1.5)));\
             #7=IFCINDEXEDPOLYCURVE(#6,(IFCLINEINDEX((1,2,3,4,1))),$);\
             #8=IFCARBITRARYPROFILEDEFWITHVOIDS(.AREA.,$,#5,(#7));\
             #9=IFCCARTESIANPOINT((0.,0.,0.));#10=IFCAXIS2PLACEMENT3D(#9,$,$);#11=IFCDIRECTION((0.,0.,1.));\
             #12=IFCEXTRUDEDAREASOLID(#8,#10,#11,1.);\
             #13=IFCCIRCLEPROFILEDEF(.AREA.,$,$,0.5);#14=IFCEXTRUDEDAREASOLID(#13,#10,#11,1.);",
        );
        let g = Geo::new(&f, 1.0, 1.0);
        let faces = g.item(&Value::Ref(12)).unwrap();
        // Caps 2 x (4 - 1), outer sides 8, hole sides 4.
        assert!(
            (area(&faces) - (6.0 + 8.0 + 4.0)).abs() < 1e-9,
            "{}",
            area(&faces)
        );
        let cyl = g.item(&Value::Ref(14)).unwrap();
        let exact = 2.0 * PI * 0.25 + 2.0 * PI * 0.5;
        let rel = (area(&cyl) - exact).abs() / exact;
        assert!(rel < 0.002, "{rel}");
        // Every vertex on the circle, chord sagitta within tolerance.
        let n = cyl.len() - 2;
        let sag = 0.5 * (1.0 - (PI / n as f64).cos());
        assert!(sag <= CHORD_TOL_M + 1e-12, "{sag}");
    }

    #[test]
    fn trimmed_arc_in_degrees_and_composite() {
        let f = file(
            "#1=IFCCARTESIANPOINT((0.,0.));#2=IFCAXIS2PLACEMENT2D(#1,$);#3=IFCCIRCLE(#2,1.);\
             #4=IFCTRIMMEDCURVE(#3,(IFCPARAMETERVALUE(0.)),(IFCPARAMETERVALUE(90.)),.T.,.PARAMETER.);",
        );
        let g = Geo::new(&f, 1.0, PI / 180.0);
        let p = g.curve(&Value::Ref(4)).unwrap();
        assert!((p[0] - Point3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((p.last().unwrap() - Point3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
        assert!(p.iter().all(|q| (q.coords.norm() - 1.0).abs() < 1e-12));
    }

    #[test]
    fn mapped_item_with_scale_and_faceted_brep() {
        let f = file(
            "#1=IFCCARTESIANPOINT((0.,0.,0.));#2=IFCCARTESIANPOINT((1.,0.,0.));#3=IFCCARTESIANPOINT((0.,1.,0.));\
             #4=IFCPOLYLOOP((#1,#2,#3));#5=IFCFACEOUTERBOUND(#4,.T.);#6=IFCFACE((#5));\
             #7=IFCCLOSEDSHELL((#6));#8=IFCFACETEDBREP(#7);\
             #9=IFCAXIS2PLACEMENT3D(#1,$,$);#10=IFCSHAPEREPRESENTATION($,'Body','Brep',(#8));\
             #11=IFCREPRESENTATIONMAP(#9,#10);#12=IFCCARTESIANPOINT((5.,0.,0.));\
             #13=IFCCARTESIANTRANSFORMATIONOPERATOR3D($,$,#12,2.,$);#14=IFCMAPPEDITEM(#11,#13);",
        );
        let g = Geo::new(&f, 1.0, 1.0);
        let faces = g.item(&Value::Ref(14)).unwrap();
        assert_eq!(faces.len(), 1);
        assert!((area(&faces) - 2.0).abs() < 1e-12);
        assert!((faces[0][1] - Point3::new(7.0, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn half_space_clip_cuts_a_box() {
        // A 1 m cube clipped by the plane z = 0.5 (normal up, material below: flag .F. keeps
        // what lies below? No: DIFFERENCE removes the half-space's material).
        let f = file(
            "#1=IFCCARTESIANPOINT((0.,0.));#2=IFCAXIS2PLACEMENT2D(#1,$);\
             #3=IFCRECTANGLEPROFILEDEF(.AREA.,$,#2,1.,1.);#4=IFCCARTESIANPOINT((0.,0.,0.));\
             #5=IFCAXIS2PLACEMENT3D(#4,$,$);#6=IFCDIRECTION((0.,0.,1.));\
             #7=IFCEXTRUDEDAREASOLID(#3,#5,#6,1.);#8=IFCCARTESIANPOINT((0.,0.,0.5));\
             #9=IFCAXIS2PLACEMENT3D(#8,$,$);#10=IFCPLANE(#9);#11=IFCHALFSPACESOLID(#10,.F.);\
             #12=IFCBOOLEANCLIPPINGRESULT(.DIFFERENCE.,#7,#11);",
        );
        let g = Geo::new(&f, 1.0, 1.0);
        let faces = g.item(&Value::Ref(12)).unwrap();
        // Flag .F.: the material is on the normal's side (above), so the lower half remains.
        let bb = crate::geom::Aabb::from_points(faces.iter().flatten());
        assert!(
            (bb.max.z - 0.5).abs() < 1e-9 && bb.min.z.abs() < 1e-9,
            "{bb:?}"
        );
        assert!(
            (area(&faces) - (1.0 + 1.0 + 4.0 * 0.5)).abs() < 1e-9,
            "{}",
            area(&faces)
        );
    }

    #[test]
    fn face_sets_with_and_without_pn_index() {
        let f = file(
            "#1=IFCCARTESIANPOINTLIST3D(((0.,0.,0.),(1.,0.,0.),(1.,1.,0.),(0.,1.,0.),(9.,9.,9.)));\
             #2=IFCTRIANGULATEDFACESET(#1,$,.F.,((1,2,3),(1,3,4)),$);\
             #3=IFCINDEXEDPOLYGONALFACE((1,2,3,4));#4=IFCPOLYGONALFACESET(#1,.F.,(#3),(1,2,3,4,5));\
             #5=IFCTRIANGULATEDFACESET(#1,$,.F.,((1,2,9)),$);",
        );
        let g = Geo::new(&f, 1.0, 1.0);
        assert!((area(&g.item(&Value::Ref(2)).unwrap()) - 1.0).abs() < 1e-12);
        assert!((area(&g.item(&Value::Ref(4)).unwrap()) - 1.0).abs() < 1e-12);
        let e = g.item(&Value::Ref(5)).unwrap_err();
        assert!(e.contains("#5") && e.contains("out of range"), "{e}");
    }

    #[test]
    fn polygonal_bounded_half_space_cuts_only_inside_its_boundary() {
        // A 4 x 1 x 1 box; the bounded half-space removes z > 0.5 only where 0 <= x <= 2.
        let f = file(
            "#1=IFCCARTESIANPOINT((2.,0.5));#2=IFCAXIS2PLACEMENT2D(#1,$);\
             #3=IFCRECTANGLEPROFILEDEF(.AREA.,$,#2,4.,1.);#4=IFCCARTESIANPOINT((0.,0.,0.));\
             #5=IFCAXIS2PLACEMENT3D(#4,$,$);#6=IFCDIRECTION((0.,0.,1.));\
             #7=IFCEXTRUDEDAREASOLID(#3,#5,#6,1.);#8=IFCCARTESIANPOINT((0.,0.,0.5));\
             #9=IFCAXIS2PLACEMENT3D(#8,$,$);#10=IFCPLANE(#9);\
             #11=IFCCARTESIANPOINT((0.,-1.));#12=IFCCARTESIANPOINT((2.,-1.));#13=IFCCARTESIANPOINT((2.,2.));\
             #14=IFCCARTESIANPOINT((0.,2.));#15=IFCPOLYLINE((#11,#12,#13,#14,#11));\
             #16=IFCPOLYGONALBOUNDEDHALFSPACE(#10,.F.,#5,#15);\
             #17=IFCBOOLEANCLIPPINGRESULT(.DIFFERENCE.,#7,#16);",
        );
        let g = Geo::new(&f, 1.0, 1.0);
        let faces = g.item(&Value::Ref(17)).unwrap();
        // Left half 2 x 1 x 0.5, right half 2 x 1 x 1 (an L in section).
        let want = 2.0 * (2.0 * 0.5 + 2.0 * 1.0) // front and back
            + 0.5 + 1.0 // end faces
            + 4.0 // bottom
            + 2.0 + 2.0 // the two tops
            + 0.5; // the step
        assert!(
            (area(&faces) - want).abs() < 1e-9,
            "{} vs {want}",
            area(&faces)
        );
    }
}
