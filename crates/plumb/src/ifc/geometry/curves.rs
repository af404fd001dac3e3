//! Curves: polylines, indexed poly curves, conics and trimmed arcs, tessellated within the
//! chord tolerance.

use super::{apply, Geo, Xf, G};
use crate::geom::{Point2, Point3};
use crate::ifc::step::{Entity, Value};
use std::f64::consts::{PI, TAU};

impl Geo<'_> {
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

pub(super) fn circle2(r: f64, tol: f64) -> Vec<Point2<f64>> {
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
