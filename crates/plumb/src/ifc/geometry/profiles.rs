//! Profiles: the closed 2D rings that extrusions sweep.

use super::curves::circle2;
use super::polygons::signed_area2;
use super::{apply, Geo, G};
use crate::geom::{Point2, Point3};
use crate::ifc::step::Value;

impl Geo<'_> {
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
}
