//! The design branch of the check: read the design (OBJ or IFC), repair it, find its visible
//! surfaces and assign their zones.

use crate::design::{zones, Design, Surface, Zone};
use crate::error::{Error, Result};
use crate::read;
use std::path::Path;

/// The design side, prepared: elements, surfaces with zones.
#[derive(Debug, Clone)]
pub struct PreparedDesign {
    /// The elements.
    pub design: Design,
    /// Visible surfaces, zones assigned.
    pub surfaces: Vec<Surface>,
    /// What an IFC design could not build (entity id, type, why); empty for OBJ.
    pub skipped: Vec<String>,
    /// The zones given (a zone model) or read (an IFC's spaces); empty when none were.
    pub zones: Vec<Zone>,
}

/// Reads a design and computes its visible surfaces and zones.
pub fn prepare_design(path: &Path, zones_path: Option<&Path>) -> Result<PreparedDesign> {
    if is_ifc(path) {
        return prepare_ifc_design(path, zones_path);
    }
    let design = read_design(path)?;
    let mut surfaces = checked_surfaces(&design, path)?;
    let zone_list = zones_path.map(read_zones).transpose()?;
    let _derived = zones::assign_zones(&design, &mut surfaces, zone_list.as_deref());
    Ok(PreparedDesign {
        design,
        surfaces,
        skipped: Vec::new(),
        zones: zone_list.unwrap_or_default(),
    })
}

/// The design's visible surfaces, after refusing a design that cannot be a building in metres
/// or that shows no planar surface at all.
fn checked_surfaces(design: &Design, path: &Path) -> Result<Vec<Surface>> {
    crate::design::plausible::check_plausible(design, path, &Default::default())?;
    let surfaces = crate::design::surfaces::visible_surfaces(design, &Default::default());
    if surfaces.is_empty() {
        return Err(Error::unusable(
            path,
            "the design has no visible planar surfaces",
        ));
    }
    Ok(surfaces)
}

/// The zones of a zone model (`z_ext*` / `z_in*` groups).
fn read_zones(z: &Path) -> Result<Vec<Zone>> {
    let m = read::read_mesh(z)?;
    Ok(zones::zones_from_mesh(&m.mesh, z)?.zones)
}

pub(super) fn is_ifc(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("ifc"))
}

/// An IFC design: its spaces are the zones unless a zone model is given.
fn prepare_ifc_design(path: &Path, zones_path: Option<&Path>) -> Result<PreparedDesign> {
    let model = crate::ifc::read_ifc(path)?;
    let mut surfaces = checked_surfaces(&model.design, path)?;
    let zone_list = match zones_path {
        Some(z) => {
            let zl = read_zones(z)?;
            zones::assign_zones(&model.design, &mut surfaces, Some(&zl));
            zl
        }
        None => {
            crate::ifc::zones::assign_ifc_zones(&model, &mut surfaces);
            model.spaces.clone()
        }
    };
    Ok(PreparedDesign {
        skipped: model.skipped.iter().map(ToString::to_string).collect(),
        design: model.design,
        surfaces,
        zones: zone_list,
    })
}

/// Reads a design file into elements (OBJ groups), after repairing each element's mesh.
pub fn read_design(path: &Path) -> Result<Design> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "obj" => {
            let read = read::obj::read_obj(path)?;
            if read.mesh.faces.is_empty() {
                return Err(Error::input(path, None, "the design has no faces"));
            }
            let (mesh, _) = crate::repair::repair(&read.mesh, &Default::default());
            let design = Design::from_mesh(&mesh);
            if design.elements.is_empty() {
                return Err(Error::input(
                    path,
                    None,
                    "the design has no elements with faces",
                ));
            }
            Ok(design)
        }
        "ifc" => Ok(crate::ifc::read_ifc(path)?.design),
        _ => Err(Error::format(
            path,
            "design must be .obj (one group per element) or .ifc",
        )),
    }
}
