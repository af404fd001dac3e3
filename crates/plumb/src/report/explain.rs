//! `plumb check --explain SURFACE_ID`: the evidence behind one surface's verdict, in words a
//! surveyor can check against the scan (which plane or edge placed each end, where, and how
//! sure), read from the surface's report entry so that a saved `report.json` explains itself.

use serde_json::Value;
use std::fmt::Write;

/// The explanation of the surface with this id in a report (as JSON), or `None` when the
/// report has no such surface.
pub fn explain(report: &Value, id: &str) -> Option<String> {
    let s = report
        .get("surfaces")?
        .as_array()?
        .iter()
        .find(|s| s.get("id").and_then(Value::as_str) == Some(id))?;
    Some(explain_surface(s))
}

/// The explanation of one surface entry of a report.
pub fn explain_surface(s: &Value) -> String {
    let text = |k: &str| s.get(k).and_then(Value::as_str).unwrap_or("-").to_string();
    let mut out = String::new();
    let class = s.get("ifc_class").and_then(Value::as_str);
    let _ = writeln!(
        out,
        "surface {} (element {}{}): {}{}",
        text("id"),
        text("element"),
        class.map(|c| format!(", {c}")).unwrap_or_default(),
        text("status"),
        s.get("foul")
            .and_then(Value::as_u64)
            .map(|f| format!(", foul {f}"))
            .unwrap_or_default(),
    );
    if let Some(r) = s.get("not_measurable").and_then(Value::as_str) {
        let _ = writeln!(out, "  not measurable: {r}");
    }
    let (Some(region), Some(dist)) = (
        s.get("scan_region").and_then(Value::as_str),
        s.get("match_distance_m").and_then(Value::as_f64),
    ) else {
        let _ = writeln!(out, "  no scan region matched it");
        return out;
    };
    let _ = writeln!(
        out,
        "  matched {region} at {dist:.3} m; coverage {}; plane offset {} m{}",
        num(s.get("coverage"), 2),
        signed(s.get("offset_m")),
        s.get("element_shift_m")
            .map(|v| format!("; element located {} m from its design", v))
            .unwrap_or_default(),
    );
    for (axis, name) in ["u", "v"].iter().enumerate() {
        let at = |k: &str| s.get(k).and_then(|v| v.get(axis));
        let limits = at("limits_m")
            .and_then(Value::as_array)
            .map(|l| {
                let l: Vec<String> = l.iter().map(|x| num(Some(x), 4)).collect();
                l.join(" and ")
            })
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            out,
            "  {name} ({}): design {} m, built {} m ± {} (k = 2), deviation {} m; limits {limits} m",
            at("side_kinds").and_then(Value::as_str).unwrap_or("-"),
            num(at("design_dims_m"), 3),
            num(at("built_dims_m"), 3),
            num(at("uncertainty_m"), 4),
            signed(at("delta_m")),
        );
        let ends = s.get("end_evidence").and_then(|e| e.get(axis));
        for (e, side) in ["min", "max"].iter().enumerate() {
            if let Some(end) = ends.and_then(|x| x.get(e)) {
                let _ = writeln!(out, "    {name}_{side}: {}", end_line(end));
            }
        }
    }
    out
}

/// One end in one line: what placed it, where, and what else the evidence said.
fn end_line(e: &Value) -> String {
    let f = |k: &str| e.get(k).and_then(Value::as_f64);
    let source = e.get("source").and_then(Value::as_str).unwrap_or("-");
    let mut line = match (source, f("built_m")) {
        ("unobserved", _) | (_, None) => "unobserved".to_string(),
        (src, Some(b)) => format!(
            "{} at {b:.4} ± {} (k = 1)",
            src.replace('_', " "),
            num(e.get("sigma_m"), 4)
        ),
    };
    let _ = write!(line, "; design {}", num(e.get("design_m"), 4));
    match f("edge_m") {
        Some(x) => {
            let _ = write!(line, "; the points stop at {x:.4}");
        }
        None => line.push_str("; the points show no edge"),
    }
    let _ = write!(line, " (in {} end bands)", num(e.get("bands"), 0));
    if let Some(by) = e.get("bounded_by").and_then(Value::as_str) {
        let _ = write!(
            line,
            "; bounding plane of {by} puts it at {}",
            num(e.get("bounding_m"), 4)
        );
    }
    if e.get("flush").and_then(Value::as_bool) == Some(true) {
        line.push_str("; flush with a coplanar face (no edge can show the seam)");
    }
    line
}

fn num(v: Option<&Value>, digits: usize) -> String {
    match v.and_then(Value::as_f64) {
        Some(x) => format!("{x:.digits$}"),
        None => "-".into(),
    }
}

fn signed(v: Option<&Value>) -> String {
    match v.and_then(Value::as_f64) {
        Some(x) => format!("{x:+.4}"),
        None => "-".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_end_names_the_plane_that_placed_it() {
        let r = serde_json::json!({"surfaces": [{
            "id": "w1:2", "element": "w1", "status": "out_of_limits", "foul": 1,
            "scan_region": "r3", "match_distance_m": 0.004, "coverage": 0.9, "offset_m": 0.002,
            "design_dims_m": [0.13, 2.0], "built_dims_m": [0.19, null],
            "uncertainty_m": [0.008, 0.0], "delta_m": [0.06, null],
            "side_kinds": ["opening", "opening"], "limits_m": [[0.1, 0.0026], [0.1, 0.04]],
            "end_evidence": [[
                {"source": "bounding_plane", "design_m": 0.0, "built_m": 0.0, "sigma_m": 0.001,
                 "edge_m": 0.004, "bounded_by": "f6:0", "bounding_m": 0.0, "bands": 12},
                {"source": "edge", "design_m": 0.13, "built_m": 0.19, "sigma_m": 0.003,
                 "edge_m": 0.19, "bands": 12}
            ], [
                {"source": "unobserved", "design_m": 0.0, "bands": 3, "flush": true},
                {"source": "edge", "design_m": 2.0, "built_m": 2.0, "sigma_m": 0.002,
                 "edge_m": 2.0, "bands": 3}
            ]]
        }]});
        let text = explain(&r, "w1:2").unwrap();
        assert!(text.contains("out_of_limits, foul 1"), "{text}");
        assert!(text.contains("bounding plane of f6:0"), "{text}");
        assert!(text.contains("u_max: edge at 0.1900"), "{text}");
        assert!(text.contains("v_min: unobserved"), "{text}");
        assert!(text.contains("flush with a coplanar face"), "{text}");
        assert!(explain(&r, "w9:0").is_none());
    }

    #[test]
    fn an_unmatched_surface_says_so() {
        let r =
            serde_json::json!({"surfaces": [{"id": "s:0", "element": "s", "status": "not_found"}]});
        let text = explain(&r, "s:0").unwrap();
        assert!(
            text.contains("not_found") && text.contains("no scan region"),
            "{text}"
        );
    }
}
