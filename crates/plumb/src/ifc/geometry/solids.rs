//! Solids: representation items (extrusions, mapped items, booleans, breps and face sets)
//! turned into faces.

use super::polygons::{convex_pieces, extrude, face_with_holes};
use super::{apply, transform_faces, unit, Faces, Geo, G};
use crate::geom::{Point2, Point3};
use crate::ifc::csg;
use crate::ifc::step::{Entity, Value};

impl Geo<'_> {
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
