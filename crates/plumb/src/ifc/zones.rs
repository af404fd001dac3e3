//! Zones of an IFC design: its spaces are the rooms; the exterior comes from the voxel
//! derivation of [`crate::design::zones`], and `IsExternal` marks envelope faces that face
//! neither a space nor the derived exterior. A file without spaces gets derived zones only.

use super::IfcModel;
use crate::design::{zones, Surface, Zone, ZoneKind};

/// Labels every surface: inside a space's mesh (in front of the surface) -> that space; else
/// exterior when the derivation says so or the element has `IsExternal = TRUE`; else no zone
/// (the spaces decide the rooms: a derived room that no space models is not one). Returns the
/// zones used.
pub fn assign_ifc_zones(model: &IfcModel, surfaces: &mut [Surface]) -> Vec<Zone> {
    let design = &model.design;
    let derived = zones::assign_zones(design, surfaces, None);
    if model.spaces.is_empty() {
        return derived;
    }
    let mut by_space = surfaces.to_vec();
    zones::assign_zones(design, &mut by_space, Some(&model.spaces));
    let ext_name = derived
        .iter()
        .find(|z| z.kind == ZoneKind::Exterior)
        .map(|z| z.name.clone())
        .unwrap_or_else(|| "z_ext_1".to_string());
    for (s, sp) in surfaces.iter_mut().zip(by_space) {
        let external = model.is_external.get(s.element).copied().flatten() == Some(true);
        if sp.zone.is_some() {
            s.zone = sp.zone;
            s.zone_kind = sp.zone_kind;
        } else if s.zone_kind == Some(ZoneKind::Exterior) || external {
            s.zone = Some(ext_name.clone());
            s.zone_kind = Some(ZoneKind::Exterior);
        } else {
            s.zone = None;
            s.zone_kind = None;
        }
    }
    let mut used: Vec<Zone> = model.spaces.clone();
    used.extend(derived.into_iter().filter(|z| z.kind == ZoneKind::Exterior));
    used
}
