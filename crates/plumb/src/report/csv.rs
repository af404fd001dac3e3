//! `surfaces.csv` writer: one row per design surface, for spreadsheets.

use super::{Report, SurfaceReport};
use crate::error::Result;
use std::io::Write;
use std::path::Path;

const HEADER: &str = "id,element,zone,zone_kind,status,foul,design_u_m,design_v_m,built_u_m,built_v_m,delta_u_m,delta_v_m,delta_u_pct,delta_v_pct,uncertainty_u_m,uncertainty_v_m,offset_m,coverage,match_distance_m,scan_region,area_m2,normal_x,normal_y,normal_z,centroid_x,centroid_y,centroid_z";

/// Writes the surface table, atomically.
pub fn write_surfaces_csv(path: &Path, report: &Report) -> Result<()> {
    crate::write::atomic_write(path, |w| {
        writeln!(w, "{HEADER}")?;
        for s in &report.surfaces {
            writeln!(w, "{}", row(s))?;
        }
        Ok(())
    })
}

fn row(r: &SurfaceReport) -> String {
    let s = &r.design;
    let f = |x: Option<f64>| x.map(|v| format!("{v}")).unwrap_or_default();
    let side = |a: Option<[Option<f64>; 2]>, i: usize| f(a.and_then(|a| a[i]));
    let status = serde_json::to_value(r.status)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    let kind = s
        .zone_kind
        .and_then(|k| serde_json::to_value(k).ok())
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    let cells = [
        quote(&s.id),
        quote(&s.element),
        quote(s.zone.as_deref().unwrap_or("")),
        kind,
        status,
        r.foul.map(|x| x.to_string()).unwrap_or_default(),
        format!("{}", s.design_dims_m[0]),
        format!("{}", s.design_dims_m[1]),
        side(r.built_dims_m, 0),
        side(r.built_dims_m, 1),
        side(r.delta_m, 0),
        side(r.delta_m, 1),
        side(r.delta_pct, 0),
        side(r.delta_pct, 1),
        f(r.uncertainty_m.map(|u| u[0])),
        f(r.uncertainty_m.map(|u| u[1])),
        f(r.offset_m),
        f(r.coverage),
        f(r.match_distance_m),
        quote(r.scan_region.as_deref().unwrap_or("")),
        format!("{}", s.area_m2),
        format!("{}", s.normal[0]),
        format!("{}", s.normal[1]),
        format!("{}", s.normal[2]),
        format!("{}", s.centroid[0]),
        format!("{}", s.centroid[1]),
        format!("{}", s.centroid[2]),
    ];
    cells.join(",")
}

/// CSV quoting (RFC 4180) for names that may hold commas or quotes.
fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
