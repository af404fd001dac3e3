//! A design must be a building in metres before anything is sized from it: the registration
//! target, the voxel grids and the surface sampling all scale with the design's area in square
//! metres, so a model in millimetres would ask for 10⁶ times the memory (22 GB before the
//! kernel stopped it). Such a design is refused with a line that names the likely unit.

use super::Design;
use crate::error::{Error, Result};
use crate::geom::Aabb;
use std::path::Path;

/// Bounds of what a building in metres looks like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlausibleBuilding {
    /// Largest extent of the whole design, m. Ten kilometres holds any building or campus; a
    /// 10 m house in millimetres measures 10 000 units.
    pub max_extent_m: f64,
    /// Largest median, over the elements, of each element's thinnest extent, m. Walls, slabs,
    /// columns and beams are a few decimetres thick, so half of a building's elements are
    /// thinner than a couple of metres; in millimetres that median is in the hundreds.
    pub max_typical_thickness_m: f64,
}

impl Default for PlausibleBuilding {
    fn default() -> Self {
        PlausibleBuilding {
            max_extent_m: 10_000.0,
            max_typical_thickness_m: 5.0,
        }
    }
}

/// Fails with a one-line error suggesting the unit when `design` cannot be a building in metres.
pub fn check_plausible(design: &Design, path: &Path, limits: &PlausibleBuilding) -> Result<()> {
    let mut whole = Aabb::empty();
    let mut thinnest = Vec::with_capacity(design.elements.len());
    for e in &design.elements {
        let b = e.bbox();
        if b.is_empty() {
            continue;
        }
        let d = b.max - b.min;
        if !d.iter().all(|c| c.is_finite()) {
            return Err(Error::input(
                path,
                None,
                format!("element '{}' has a coordinate that is not finite", e.name),
            ));
        }
        whole.extend(&b.min);
        whole.extend(&b.max);
        thinnest.push(d.min());
    }
    if whole.is_empty() {
        return Ok(());
    }
    let extent = (whole.max - whole.min).max();
    if extent > limits.max_extent_m {
        return Err(Error::unusable(
            path,
            format!(
                "the design is {extent:.0} units across, implausible for a building in metres \
                 (at most {:.0}): is it in millimetres? Export it in metres",
                limits.max_extent_m
            ),
        ));
    }
    thinnest.sort_by(f64::total_cmp);
    let typical = thinnest[thinnest.len() / 2];
    if typical > limits.max_typical_thickness_m {
        return Err(Error::unusable(
            path,
            format!(
                "half of the design's elements are over {typical:.0} units thick, implausible for \
                 walls, slabs and columns in metres (at most {:.0}): is it in millimetres? \
                 Export it in metres",
                limits.max_typical_thickness_m
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::Element;
    use crate::mesh::Mesh;

    /// A box element from `min` to `max`.
    fn slab(name: &str, min: [f64; 3], max: [f64; 3]) -> Element {
        let mut mesh = Mesh::default();
        for k in 0..8 {
            mesh.positions.push(crate::geom::Point3::new(
                if k & 1 == 0 { min[0] } else { max[0] },
                if k & 2 == 0 { min[1] } else { max[1] },
                if k & 4 == 0 { min[2] } else { max[2] },
            ));
        }
        // One face over all corners: the box is what the faces span.
        mesh.faces.push(crate::mesh::Face {
            vertices: (0..8).collect(),
            group: 0,
        });
        Element {
            name: name.into(),
            mesh,
            ifc_guid: None,
            ifc_class: None,
            storey: None,
        }
    }

    fn house(scale: f64) -> Design {
        let s = |v: [f64; 3]| v.map(|c| c * scale);
        Design {
            elements: vec![
                slab("s1", s([0.0, 0.0, 0.0]), s([5.5, 7.0, 0.25])),
                slab("w1", s([0.0, 0.0, 0.25]), s([5.5, 0.25, 3.0])),
                slab("w2", s([0.0, 0.0, 0.25]), s([0.25, 7.0, 3.0])),
                slab("c1", s([2.0, 2.0, 0.25]), s([2.3, 2.3, 3.0])),
            ],
        }
    }

    #[test]
    fn a_house_in_metres_passes_and_in_millimetres_names_the_unit() {
        let p = Path::new("house.obj");
        let lim = PlausibleBuilding::default();
        assert!(check_plausible(&house(1.0), p, &lim).is_ok());
        // A small house in millimetres is only 7 km across: the thickness test catches it.
        let e = check_plausible(&house(1000.0), p, &lim).unwrap_err();
        assert!(e.to_string().contains("millimetres"), "{e}");
        assert!(e.to_string().starts_with("house.obj: half of"), "{e}");
        let e = check_plausible(&house(3000.0), p, &lim).unwrap_err();
        assert!(e.to_string().contains("units across"), "{e}");
    }
}
