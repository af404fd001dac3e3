//! The design side: elements (one per OBJ group or IFC product), their visible surfaces, zones.

pub mod measurable;
pub mod plausible;
pub mod surfaces;
pub mod zones;

use crate::geom::{Aabb, PlaneFrame, Point2, Point3};
use crate::mesh::Mesh;
use serde::Serialize;

/// One building element: a named closed (or nearly closed) solid given by its boundary faces.
#[derive(Debug, Clone)]
pub struct Element {
    /// Element name (OBJ group name; IFC Name or GlobalId).
    pub name: String,
    /// The element's boundary faces in design coordinates (openings already cut), one group.
    pub mesh: Mesh,
    /// IFC GlobalId, for IFC designs.
    pub ifc_guid: Option<String>,
    /// IFC class such as `IfcWall`, for IFC designs.
    pub ifc_class: Option<String>,
    /// Building storey name, when known.
    pub storey: Option<String>,
}

impl Element {
    /// Bounding box in design coordinates.
    pub fn bbox(&self) -> Aabb {
        self.mesh.bbox()
    }

    /// Whole boundary area (hidden parts included).
    pub fn raw_area(&self) -> f64 {
        self.mesh.area()
    }
}

/// A design model: its elements in design coordinates (metres, Z up).
#[derive(Debug, Clone, Default)]
pub struct Design {
    /// The elements, in file order.
    pub elements: Vec<Element>,
}

impl Design {
    /// One element per group of a grouped mesh (OBJ `o`/`g`); faces of empty groups are dropped.
    pub fn from_mesh(mesh: &Mesh) -> Design {
        let elements = mesh
            .split_groups()
            .into_iter()
            .zip(mesh.groups.iter())
            .filter(|(m, _)| !m.faces.is_empty())
            .map(|(m, name)| Element {
                name: name.clone(),
                mesh: m,
                ifc_guid: None,
                ifc_class: None,
                storey: None,
            })
            .collect();
        Design { elements }
    }
}

/// Whether a zone is the building envelope's outside or a room.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ZoneKind {
    /// The exterior zone: surfaces facing the outside of the building.
    Exterior,
    /// An interior zone: a room.
    Interior,
}

/// A zone: the exterior envelope or one room.
#[derive(Debug, Clone)]
pub struct Zone {
    /// Zone name (`z_ext_1`, `z_in_2`, an IfcSpace name, ...).
    pub name: String,
    /// Exterior or interior.
    pub kind: ZoneKind,
    /// Closed boundary mesh of the zone volume, when the zone came from a mesh.
    pub mesh: Option<Mesh>,
}

/// One visible design surface: a connected, planar, visible part of one element's faces.
#[derive(Debug, Clone)]
pub struct Surface {
    /// `element:index`, e.g. `w3:2`; stable for a given design.
    pub id: String,
    /// Index into [`Design::elements`].
    pub element: usize,
    /// Plane frame: origin on the plane, `u`/`v` the contract's measuring axes, outward normal.
    pub frame: PlaneFrame,
    /// Visible polygon in frame (u, v) coordinates: `[0]` the outer ring (counter-clockwise),
    /// the rest holes (clockwise).
    pub rings: Vec<Vec<Point2<f64>>>,
    /// Area centroid in design coordinates.
    pub centroid: Point3<f64>,
    /// Visible area, m².
    pub area: f64,
    /// `[min, max]` extents of the visible polygon along `u` and along `v` (frame coordinates).
    pub extent: [[f64; 2]; 2],
    /// Zone name, when the surface lies on a zone boundary.
    pub zone: Option<String>,
    /// Zone kind, when the surface lies on a zone boundary.
    pub zone_kind: Option<ZoneKind>,
}

impl Surface {
    /// Design dimensions along the two axes (the contract's `design_dims_m`).
    pub fn dims(&self) -> [f64; 2] {
        [
            self.extent[0][1] - self.extent[0][0],
            self.extent[1][1] - self.extent[1][0],
        ]
    }
}
