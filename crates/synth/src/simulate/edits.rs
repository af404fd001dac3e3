//! As-built variants with exact truth: the building scaled along a design axis, elements moved,
//! elements left out. Each built element is its design element under one affine map (the scale,
//! then the move), so every side length and every return can be taken back to the design exactly,
//! and a check's findings judged against what was really built.

use super::SurfaceSeen;
use plumb::design::{Design, Surface};
use plumb::error::{Error, Result};
use plumb::geom::{Point3, Vector3};
use serde::Serialize;

/// A design axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Design x.
    X,
    /// Design y.
    Y,
    /// Design z (up).
    Z,
}

impl Axis {
    fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// One way the building is built other than designed.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "edit", rename_all = "lowercase")]
pub enum Edit {
    /// The whole building scaled by `factor` along `axis`, about the design box's minimum on it.
    Scale {
        /// The design axis.
        axis: Axis,
        /// Built length over design length along the axis.
        factor: f64,
    },
    /// One element (by name or IFC GlobalId) built translated.
    Move {
        /// Element name or IFC GlobalId.
        element: String,
        /// The translation, metres, design frame.
        #[serde(rename = "by_m")]
        by: [f64; 3],
    },
    /// One element (by name or IFC GlobalId) not built.
    Delete {
        /// Element name or IFC GlobalId.
        element: String,
    },
}

impl Edit {
    /// Parses `--scale AXIS=FACTOR` (`x=1.03`).
    pub fn parse_scale(arg: &str) -> Result<Edit> {
        let bad = |why: &str| Error::Usage(format!("--scale {arg}: {why}"));
        let (axis, factor) = arg
            .split_once('=')
            .ok_or_else(|| bad("expected AXIS=FACTOR, e.g. x=1.03"))?;
        let axis = match axis.trim() {
            "x" | "X" => Axis::X,
            "y" | "Y" => Axis::Y,
            "z" | "Z" => Axis::Z,
            _ => return Err(bad("the axis is x, y or z")),
        };
        let factor: f64 = factor
            .trim()
            .parse()
            .map_err(|_| bad("the factor is not a number"))?;
        // A factor far from 1 is no construction error but another building; 0.5..2 keeps the
        // stations (placed from the design) round and inside what is built.
        if !(0.5..=2.0).contains(&factor) {
            return Err(bad("the factor must be in [0.5, 2]"));
        }
        Ok(Edit::Scale { axis, factor })
    }

    /// Parses `--move ELEMENT=dx,dy,dz` (metres).
    pub fn parse_move(arg: &str) -> Result<Edit> {
        let bad = |why: &str| Error::Usage(format!("--move {arg}: {why}"));
        // The offset has no `=`, a name may: split at the last one.
        let (element, by) = arg
            .rsplit_once('=')
            .filter(|(e, _)| !e.is_empty())
            .ok_or_else(|| bad("expected ELEMENT=dx,dy,dz"))?;
        let v: Vec<f64> = by
            .split(',')
            .map(|s| s.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| bad("the offset is three numbers dx,dy,dz"))?;
        match v[..] {
            [x, y, z] if [x, y, z].iter().all(|c| c.abs() <= 100.0) => Ok(Edit::Move {
                element: element.to_string(),
                by: [x, y, z],
            }),
            [_, _, _] => Err(bad("each offset must be within ±100 m")),
            _ => Err(bad("the offset is three numbers dx,dy,dz")),
        }
    }

    /// `--delete ELEMENT`.
    pub fn delete(element: &str) -> Edit {
        Edit::Delete {
            element: element.to_string(),
        }
    }

    /// The edit as given on the command line, for error messages.
    fn flag(&self) -> String {
        match self {
            Edit::Scale { axis, factor } => {
                format!("--scale {}={factor}", ["x", "y", "z"][axis.index()])
            }
            Edit::Move { element, by } => {
                format!("--move {element}={},{},{}", by[0], by[1], by[2])
            }
            Edit::Delete { element } => format!("--delete {element}"),
        }
    }
}

/// The design as built under a list of edits, and how each design element maps onto its built
/// self.
#[derive(Debug, Clone)]
pub struct AsBuilt {
    /// The built elements (deleted ones left out), in design order.
    pub design: Design,
    /// For each built element, its index in the design.
    pub design_index: Vec<usize>,
    /// Built over design length along each design axis.
    pub scale: Vector3<f64>,
    /// The point the scale keeps in place: the design box's minimum.
    pub fixed: Point3<f64>,
    /// Per design element: its move, metres (zero when not moved).
    pub moved: Vec<Vector3<f64>>,
    /// Per design element: whether it is built.
    pub built: Vec<bool>,
}

impl AsBuilt {
    /// Where design point `p` of design element `e` is built.
    pub fn to_built(&self, e: usize, p: &Point3<f64>) -> Point3<f64> {
        let mut q = *p;
        for k in 0..3 {
            // Unscaled axes are left bit for bit: no edit must not move the design by rounding.
            if self.scale[k] != 1.0 {
                q[k] = self.fixed[k] + (p[k] - self.fixed[k]) * self.scale[k];
            }
        }
        q + self.moved.get(e).copied().unwrap_or_else(Vector3::zeros)
    }

    /// The design point of design element `e` that is built at `q`.
    pub fn to_design(&self, e: usize, q: &Point3<f64>) -> Point3<f64> {
        let mut p = q - self.moved.get(e).copied().unwrap_or_else(Vector3::zeros);
        for k in 0..3 {
            if self.scale[k] != 1.0 {
                p[k] = self.fixed[k] + (p[k] - self.fixed[k]) / self.scale[k];
            }
        }
        p
    }

    /// Built length of a design side of length `len` along unit direction `a`: `len·|S·a|`.
    pub fn built_length(&self, a: &Vector3<f64>, len: f64) -> f64 {
        len * a.component_mul(&self.scale).norm()
    }

    /// The surface's side lengths as built (along its frame's `u` and `v`); `None` when its
    /// element is not built.
    pub fn built_dims(&self, s: &Surface) -> Option<[f64; 2]> {
        if !self.built.get(s.element).copied().unwrap_or(false) {
            return None;
        }
        let [du, dv] = s.dims();
        Some([
            self.built_length(&s.frame.u, du),
            self.built_length(&s.frame.v, dv),
        ])
    }

    /// Fills in, per surface of the truth, whether it is built, its built dims and its move.
    pub fn annotate(&self, seen: &mut [SurfaceSeen], surfaces: &[Surface]) {
        for (t, s) in seen.iter_mut().zip(surfaces) {
            t.built_dims_m = self.built_dims(s);
            t.built = t.built_dims_m.is_some();
            t.moved_m = self
                .moved
                .get(s.element)
                .filter(|m| t.built && **m != Vector3::zeros())
                .map(|m| [m.x, m.y, m.z]);
        }
    }
}

/// The index of the element `name` names: its IFC GlobalId, else its name (which must then be
/// unique, or the edit would silently hit the wrong one of several).
fn element_named(design: &Design, edit: &Edit, name: &str) -> Result<usize> {
    let es = &design.elements;
    if let Some(i) = es.iter().position(|e| e.ifc_guid.as_deref() == Some(name)) {
        return Ok(i);
    }
    let named: Vec<usize> = (0..es.len()).filter(|&i| es[i].name == name).collect();
    match named[..] {
        [i] => Ok(i),
        [] => Err(Error::Usage(format!(
            "{}: no element has that name or IFC GlobalId",
            edit.flag()
        ))),
        _ => Err(Error::Usage(format!(
            "{}: {} elements have that name; give the IFC GlobalId",
            edit.flag(),
            named.len()
        ))),
    }
}

/// Builds `design` under `edits`. An edit naming no element, an axis scaled twice and an element
/// both moved and deleted are usage errors; moves of one element add up.
pub fn apply_edits(design: &Design, edits: &[Edit]) -> Result<AsBuilt> {
    let n = design.elements.len();
    let mut scale = Vector3::new(1.0, 1.0, 1.0);
    let mut scaled = [false; 3];
    let mut moved = vec![Vector3::zeros(); n];
    let mut built = vec![true; n];
    let mut was_moved = vec![false; n];
    for edit in edits {
        match edit {
            Edit::Scale { axis, factor } => {
                let k = axis.index();
                if std::mem::replace(&mut scaled[k], true) {
                    return Err(Error::Usage(format!(
                        "{}: that axis is scaled twice",
                        edit.flag()
                    )));
                }
                scale[k] = *factor;
            }
            Edit::Move { element, by } => {
                let i = element_named(design, edit, element)?;
                moved[i] += Vector3::from(*by);
                was_moved[i] = true;
            }
            Edit::Delete { element } => built[element_named(design, edit, element)?] = false,
        }
    }
    if let Some(edit) = edits.iter().find(|e| match e {
        Edit::Move { element, .. } => {
            element_named(design, e, element).is_ok_and(|i| was_moved[i] && !built[i])
        }
        _ => false,
    }) {
        return Err(Error::Usage(format!(
            "{}: that element is also deleted",
            edit.flag()
        )));
    }
    let mut out = AsBuilt {
        design: Design::default(),
        design_index: Vec::new(),
        scale,
        fixed: super::stations::design_bbox(design).min,
        moved,
        built,
    };
    for (i, e) in design.elements.iter().enumerate() {
        if !out.built[i] {
            continue;
        }
        let mut e = e.clone();
        for p in &mut e.mesh.positions {
            *p = out.to_built(i, p);
        }
        out.design.elements.push(e);
        out.design_index.push(i);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use plumb::design::surfaces::visible_surfaces;
    use plumb::geom::{PlaneFrame, Point2, UnitVector3};

    fn thesis() -> Design {
        Design::from_mesh(&crate::grid::design_mesh(&crate::thesis_design()))
    }

    /// A 2 m by 3 m vertical side whose `u` runs at `deg` degrees from design x.
    fn side(deg: f64) -> Surface {
        let a = deg.to_radians();
        let u = Vector3::new(a.cos(), a.sin(), 0.0);
        let frame = PlaneFrame {
            origin: Point3::new(1.0, 2.0, 0.0),
            u: UnitVector3::new_normalize(u),
            v: Vector3::z_axis(),
            normal: UnitVector3::new_normalize(u.cross(&Vector3::z())),
        };
        let ring = [(0.0, 0.0), (2.0, 0.0), (2.0, 3.0), (0.0, 3.0)];
        Surface {
            id: "w:0".into(),
            element: 0,
            frame,
            rings: vec![ring.iter().map(|&(x, y)| Point2::new(x, y)).collect()],
            centroid: Point3::new(1.0, 2.0, 1.5),
            area: 6.0,
            extent: [[0.0, 2.0], [0.0, 3.0]],
            zone: None,
            zone_kind: None,
        }
    }

    #[test]
    fn a_scale_lengthens_a_side_by_its_share_along_the_axis() {
        let design = thesis();
        let b = apply_edits(&design, &[Edit::parse_scale("x=1.03").unwrap()]).unwrap();
        let along_x = b.built_dims(&side(0.0)).unwrap();
        assert!((along_x[0] - 2.0 * 1.03).abs() < 1e-12, "{along_x:?}");
        assert!((along_x[1] - 3.0).abs() < 1e-12, "{along_x:?}");
        // At 45° only half of the square length is stretched: 2·√((1.03² + 1)/2).
        let diagonal = b.built_dims(&side(45.0)).unwrap();
        let want = 2.0 * ((1.03f64.powi(2) + 1.0) / 2.0).sqrt();
        assert!((diagonal[0] - want).abs() < 1e-12, "{diagonal:?} {want}");
        // The same as the distance between the side's two ends once built.
        let s = side(45.0);
        let (p0, p1) = (
            s.frame.origin,
            s.frame.origin + s.frame.u.into_inner() * 2.0,
        );
        assert!(((b.to_built(0, &p1) - b.to_built(0, &p0)).norm() - want).abs() < 1e-12);
        // The building grows from its minimum x, and returns map back onto the design.
        let bb = super::super::stations::design_bbox(&design);
        let built_bb = super::super::stations::design_bbox(&b.design);
        assert_eq!(built_bb.min, bb.min);
        let want_x = bb.min.x + (bb.max.x - bb.min.x) * 1.03;
        assert!((built_bb.max.x - want_x).abs() < 1e-12);
        assert_eq!(built_bb.max.y, bb.max.y);
        let q = b.to_built(3, &bb.max);
        assert!((b.to_design(3, &q) - bb.max).norm() < 1e-12);
    }

    #[test]
    fn move_and_delete_find_their_element_by_name() {
        let design = thesis();
        let name = design.elements[2].name.clone();
        let other = design.elements[5].name.clone();
        let edits = [
            Edit::parse_move(&format!("{name}=0.01,-0.02,0")).unwrap(),
            Edit::delete(&other),
        ];
        let b = apply_edits(&design, &edits).unwrap();
        assert_eq!(b.design.elements.len(), design.elements.len() - 1);
        assert!(!b.design_index.contains(&5));
        let (e, built) = (&design.elements[2], &b.design.elements[2]);
        for (p, q) in e.mesh.positions.iter().zip(&built.mesh.positions) {
            assert!((q - p - Vector3::new(0.01, -0.02, 0.0)).norm() < 1e-12);
        }
        // Elements not edited are built bit for bit as designed.
        assert_eq!(b.design.elements[0].mesh, design.elements[0].mesh);

        let surfaces = visible_surfaces(&design, &Default::default());
        let mut seen: Vec<SurfaceSeen> = surfaces
            .iter()
            .map(|s| SurfaceSeen {
                id: s.id.clone(),
                design_dims_m: s.dims(),
                points: 0,
                seen_share: 0.0,
                built: true,
                built_dims_m: Some(s.dims()),
                moved_m: None,
            })
            .collect();
        b.annotate(&mut seen, &surfaces);
        for (t, s) in seen.iter().zip(&surfaces) {
            match s.element {
                2 => {
                    assert_eq!(t.moved_m, Some([0.01, -0.02, 0.0]));
                    assert_eq!(t.built_dims_m, Some(s.dims()), "a move keeps the dims");
                }
                5 => assert!(!t.built && t.built_dims_m.is_none() && t.moved_m.is_none()),
                _ => assert!(t.built && t.moved_m.is_none()),
            }
        }
    }

    #[test]
    fn an_element_that_matches_nothing_is_refused_in_one_line() {
        let design = thesis();
        for edit in [
            Edit::parse_move("nope=0,0,1").unwrap(),
            Edit::delete("nope"),
        ] {
            let e = apply_edits(&design, &[edit]).unwrap_err().to_string();
            assert!(e.contains("nope") && e.contains("no element"), "{e}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
        assert!(apply_edits(&design, &[Edit::delete("nope")])
            .unwrap_err()
            .to_string()
            .contains("--delete nope"));
        for bad in ["q=1.1", "x", "x=abc", "x=0"] {
            assert!(Edit::parse_scale(bad).is_err(), "{bad}");
        }
        for bad in ["w1=1,2", "=1,2,3", "w1=1,2,x"] {
            assert!(Edit::parse_move(bad).is_err(), "{bad}");
        }
        let twice = [
            Edit::parse_scale("x=1.1").unwrap(),
            Edit::parse_scale("x=1.2").unwrap(),
        ];
        assert!(apply_edits(&design, &twice).is_err());
    }
}
