//! Zones: the exterior envelope and the rooms, from a zone model or derived from the design.
//!
//! A surface belongs to the zone in FRONT of it. Sample points of its visible polygon (centroid
//! and interior grid points) are moved [`FRONT_OFFSET`] along the outward normal and classified;
//! the surface takes the majority label (ties go to the centroid's label, then to the lowest
//! zone index), so the result is deterministic.
//!
//! With zone meshes: a point inside a room's closed mesh is in that room (ray parity along three
//! fixed skew directions, majority); otherwise a point outside an exterior envelope mesh or within
//! 2 cm of its boundary is exterior; otherwise it is on no zone boundary (window reveals, the top
//! of a partition between two rooms).
//!
//! Without zone meshes, zones are derived on a voxel grid, see [`derive_zones`].

use super::{Design, Surface, Zone, ZoneKind};
use crate::error::{Error, Result};
use crate::geom::{Point3, Vector3};
use crate::mesh::Mesh;
use geo::{Contains, Coord, InteriorPoint, LineString, Polygon};
use std::collections::HashMap;
use std::path::Path;

mod derive;
mod meshes;

pub use derive::{derive_zones, DeriveOptions, DerivedZones};
use meshes::MeshZones;

/// How far in front of a surface its sample points are taken, m.
pub const FRONT_OFFSET: f64 = 0.02;

/// Zones read from a zone model, with the groups that were not zones.
#[derive(Debug, Clone, Default)]
pub struct ZoneRead {
    /// The zones, in file order.
    pub zones: Vec<Zone>,
    /// One line per ignored group.
    pub warnings: Vec<String>,
}

/// Zones from a zone model's groups: `z_ext*` exterior, `z_in*` interior; other groups are
/// ignored with a warning. Fails when no group is a zone.
pub fn zones_from_mesh(mesh: &Mesh, path: &Path) -> Result<ZoneRead> {
    let mut out = ZoneRead::default();
    for (name, m) in mesh.groups.iter().zip(mesh.split_groups()) {
        let kind = if name.starts_with("z_ext") {
            ZoneKind::Exterior
        } else if name.starts_with("z_in") {
            ZoneKind::Interior
        } else {
            if !m.faces.is_empty() {
                out.warnings.push(format!(
                    "group '{name}' is not a zone (names start with z_ext or z_in); ignored"
                ));
            }
            continue;
        };
        if m.faces.is_empty() {
            out.warnings
                .push(format!("zone '{name}' has no faces; ignored"));
            continue;
        }
        out.zones.push(Zone {
            name: name.clone(),
            kind,
            mesh: Some(m),
        });
    }
    if out.zones.is_empty() {
        return Err(Error::unusable(
            path,
            "no zone groups: zone meshes must be groups named z_ext* (envelope) or z_in* (rooms)",
        ));
    }
    Ok(out)
}

/// Sets `zone`/`zone_kind` of every surface from the given zones, or from zones derived from the
/// design when `zones` is `None`; returns the derived zones (empty when zones were given).
pub fn assign_zones(
    design: &Design,
    surfaces: &mut [Surface],
    zones: Option<&[Zone]>,
) -> Vec<Zone> {
    match zones {
        Some(zs) => {
            let classifier = MeshZones::new(zs);
            label_surfaces(surfaces, zs, |p, n| classifier.classify(p, n));
            Vec::new()
        }
        None => {
            let derived = derive_zones(design, &DeriveOptions::default());
            label_surfaces(surfaces, &derived.zones, |p, n| derived.classify(p, n));
            derived.zones
        }
    }
}

fn label_surfaces(
    surfaces: &mut [Surface],
    zones: &[Zone],
    classify: impl Fn(&Point3<f64>, &Vector3<f64>) -> Option<usize>,
) {
    for s in surfaces.iter_mut() {
        let n = s.frame.normal.into_inner();
        let labels: Vec<Option<usize>> = sample_points(s)
            .iter()
            .map(|p| classify(&(p + n * FRONT_OFFSET), &n))
            .collect();
        let z = majority(&labels).and_then(|i| zones.get(i));
        s.zone = z.map(|z| z.name.clone());
        s.zone_kind = z.map(|z| z.kind);
    }
}

/// Most frequent label; ties go to the first sample's label (the centroid when it lies inside),
/// then to the smallest label.
fn majority(labels: &[Option<usize>]) -> Option<usize> {
    let mut counts: HashMap<Option<usize>, usize> = HashMap::new();
    for l in labels {
        *counts.entry(*l).or_insert(0) += 1;
    }
    let best = counts.values().copied().max().unwrap_or(0);
    let first = labels.first().copied().flatten();
    if counts.get(&labels.first().copied().flatten()).copied() == Some(best) && !labels.is_empty() {
        return first;
    }
    let mut tied: Vec<Option<usize>> = counts
        .into_iter()
        .filter(|&(_, c)| c == best)
        .map(|(l, _)| l)
        .collect();
    tied.sort();
    tied.first().copied().flatten()
}

/// The centroid (when inside the polygon) and the centres of a 5 x 5 grid over the extent that
/// lie inside; an interior point when none does. Design coordinates, on the surface plane.
fn sample_points(s: &Surface) -> Vec<Point3<f64>> {
    let ring = |r: &Vec<crate::geom::Point2<f64>>| {
        LineString::new(r.iter().map(|p| Coord { x: p.x, y: p.y }).collect())
    };
    let Some(outer) = s.rings.first() else {
        return vec![s.centroid];
    };
    let poly = Polygon::new(ring(outer), s.rings.iter().skip(1).map(ring).collect());
    let mut pts = Vec::new();
    let centre = s.frame.to_2d(&s.centroid);
    if poly.contains(&geo::Point::new(centre.x, centre.y)) {
        pts.push(centre);
    }
    let [[u0, u1], [v0, v1]] = s.extent;
    for i in 0..5 {
        for j in 0..5 {
            let q = crate::geom::Point2::new(
                u0 + (u1 - u0) * (i as f64 + 0.5) / 5.0,
                v0 + (v1 - v0) * (j as f64 + 0.5) / 5.0,
            );
            if poly.contains(&geo::Point::new(q.x, q.y)) {
                pts.push(q);
            }
        }
    }
    if pts.is_empty() {
        match poly.interior_point() {
            Some(p) => pts.push(crate::geom::Point2::new(p.x(), p.y())),
            None => return vec![s.centroid],
        }
    }
    pts.iter().map(|q| s.frame.to_3d(q)).collect()
}

#[cfg(test)]
mod tests;
