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

mod hidden;
mod parts;
mod planes;
mod solid;

use super::{Design, Surface};
use crate::geom::Aabb;
use crate::spatial::BoxTree;
use hidden::subtract_hidden;
use parts::{build_surface, open_tiny};
use planes::{cancel_internal_faces, plane_regions};
use serde::Serialize;
use solid::{solid_of, Solid};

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
    /// Deviation from a straight edge that is float noise, m (0.1 µm, a hundredth of the
    /// 10 µm opening that splits touching parts): outline vertices within it of the chord
    /// between their neighbours are dropped, and an outline whose edges are mostly shorter is
    /// the residue of a plane hidden all but for hairline gaps.
    pub noise: f64,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        SurfaceOptions {
            hide_eps: 0.002,
            coplanar_angle_deg: 0.5,
            coplanar_dist: 0.0005,
            min_area: 1e-4,
            noise: 1e-7,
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
            let visible = open_tiny(&subtract_hidden(reg, ei, &solids, &tree, opts), opts);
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

#[cfg(test)]
pub(crate) mod tests;
