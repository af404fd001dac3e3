//! `report.html`: one self-contained page for the inspector (no network: inline CSS, inline
//! SVG, a few lines of inline script for sorting). Verdict first, then registration quality,
//! a plan and two elevations with every surface coloured by its verdict, summaries per
//! element, per zone and of the envelope, the sortable surface table and a histogram of the
//! point-to-design distances. Readable on a phone, printable.

use super::bcf::kind_name;
use super::deviations::status_rgb;
use super::{Report, Status, SurfaceReport};
use crate::design::{Surface, ZoneKind};
use crate::error::Result;
use crate::judge::CheckVerdict;
use std::fmt::Write as _;
use std::path::Path;

mod svg;

/// Escapes text for HTML content and attribute values.
pub fn esc(s: &str) -> String {
    super::bcf::xml_escape(s)
}

fn status_word(s: Status) -> &'static str {
    match s {
        Status::Ok => "ok",
        Status::OutOfLimits => "out of limits",
        Status::Undecidable => "undecidable",
        Status::NotFound => "not found",
        Status::InsufficientCoverage => "insufficient coverage",
        Status::NotMeasurable => "not measurable",
    }
}

fn css_rgb(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The SVG fill of a surface: its verdict colour, or the hatch pattern for too little coverage.
fn fill(s: &SurfaceReport) -> String {
    if s.status == Status::InsufficientCoverage {
        "url(#hatch)".into()
    } else {
        css_rgb(status_rgb(s))
    }
}

const STYLE: &str = r#"
:root{--ok:#2e9e44;--bad:#d62828;--amber:#f0a000;--und:#7b61c9;--nf:#9a9a9a}
*{box-sizing:border-box}
body{font:15px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#1d1d1f;background:#f5f5f7}
main{max-width:1100px;margin:0 auto;padding:12px}
section{background:#fff;border-radius:8px;padding:12px 14px;margin:0 0 12px;box-shadow:0 1px 3px #0002}
h1{font-size:1.3em;margin:.2em 0}h2{font-size:1.1em;margin:.2em 0 .5em}
.verdict{color:#fff;border-radius:8px;padding:14px 16px;margin:0 0 12px}
.verdict b{font-size:1.6em;display:block}
.pass{background:var(--ok)}.fail{background:var(--bad)}.unsure{background:#8a6d00}
.kv{display:grid;grid-template-columns:repeat(auto-fit,minmax(150px,1fr));gap:6px 14px}
.kv div span{display:block;color:#666;font-size:.85em}
.scroll{overflow-x:auto}
table{border-collapse:collapse;width:100%;font-size:.9em}
th,td{padding:3px 6px;border-bottom:1px solid #e3e3e8;text-align:right;white-space:nowrap}
th{background:#f0f0f4;position:sticky;top:0;cursor:pointer;user-select:none}
td.l,th.l{text-align:left}
.st{display:inline-block;border-radius:4px;padding:0 6px;color:#fff}
.st-insufficient_coverage{color:#333;background:repeating-linear-gradient(45deg,#ddd 0 4px,#aaa 4px 6px)}
.views{display:grid;grid-template-columns:repeat(auto-fit,minmax(320px,1fr));gap:10px}
figure{margin:0}figcaption{font-size:.9em;color:#444}
svg{width:100%;height:auto;background:#fafafa;border:1px solid #e3e3e8;border-radius:4px}
.legend span{display:inline-block;margin:2px 10px 2px 0;font-size:.9em}
.legend i{display:inline-block;width:14px;height:14px;vertical-align:-2px;margin-right:4px;border:1px solid #0003}
.muted{color:#666;font-size:.9em}
@media print{body{background:#fff}section{box-shadow:none;border:1px solid #ccc;break-inside:avoid}th{position:static}.scroll{overflow:visible}}
"#;

const SCRIPT: &str = r#"
document.querySelectorAll('table.sortable').forEach(function(t){
  t.querySelectorAll('th').forEach(function(th,i){
    th.addEventListener('click',function(){
      var b=t.tBodies[0],rows=Array.prototype.slice.call(b.rows),asc=th.dataset.asc!=='1';
      t.querySelectorAll('th').forEach(function(h){delete h.dataset.asc});
      th.dataset.asc=asc?'1':'0';
      rows.sort(function(a,c){
        var x=a.cells[i].dataset.v,y=c.cells[i].dataset.v;
        if(x===undefined)x=a.cells[i].textContent;if(y===undefined)y=c.cells[i].textContent;
        var nx=parseFloat(x),ny=parseFloat(y),r;
        if(!isNaN(nx)&&!isNaN(ny))r=nx-ny;else if(!isNaN(nx))r=-1;else if(!isNaN(ny))r=1;else r=x.localeCompare(y);
        return asc?r:-r;
      });
      rows.forEach(function(r){b.appendChild(r)});
    });
  });
});
"#;

/// Writes `report.html`, atomically. `distances` are the per-point signed distances of
/// `deviations.ply` (for the histogram).
pub fn write_html(
    path: &Path,
    report: &Report,
    surfaces: &[Surface],
    distances: &[f32],
) -> Result<()> {
    let page = render(report, surfaces, distances);
    crate::write::atomic_write(path, |w| std::io::Write::write_all(w, page.as_bytes()))
}

/// The whole page.
pub fn render(report: &Report, surfaces: &[Surface], distances: &[f32]) -> String {
    let mut h = String::with_capacity(64 * 1024);
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    let _ = writeln!(
        h,
        "<title>plumb report: {}</title>",
        esc(&file_name(&report.design.path))
    );
    let _ = writeln!(h, "<style>{STYLE}</style></head><body><main>");
    verdict(&mut h, report);
    registration(&mut h, report);
    svg::views(&mut h, report, surfaces);
    envelope(&mut h, report);
    element_summary(&mut h, report);
    zone_summary(&mut h, report);
    surface_table(&mut h, report);
    histogram(&mut h, distances);
    let _ = writeln!(
        h,
        "<p class=\"muted\">Written by plumb {}. Decision rule ISO 14253-1: a limit counts as exceeded (or met) only beyond the expanded measurement uncertainty; otherwise the surface is undecidable.</p>",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(h, "</main><script>{SCRIPT}</script></body></html>");
    h
}

fn file_name(p: &str) -> String {
    Path::new(p)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.to_string())
}

fn verdict(h: &mut String, r: &Report) {
    let s = &r.summary;
    let (class, word) = match s.verdict {
        CheckVerdict::Compliant => ("pass", "COMPLIANT"),
        CheckVerdict::OutOfLimits => ("fail", "OUT OF LIMITS"),
        CheckVerdict::Inconclusive => ("unsure", "INCONCLUSIVE"),
    };
    let _ = writeln!(
        h,
        "<div class=\"verdict {class}\"><b>{word}</b>{}. {} of {} surfaces out of limits ({} exterior, {} interior); {} undecidable, {} not found, {} insufficient coverage, {} not measurable.</div>",
        esc(&s.reason),
        s.out_of_limits,
        s.surfaces,
        s.exterior_out_of_limits,
        s.interior_out_of_limits,
        s.undecidable,
        s.not_found,
        s.insufficient_coverage,
        s.not_measurable
    );
    let _ = writeln!(
        h,
        "<section><h1>plumb check: {}</h1><div class=\"kv\"><div><span>design</span>{}</div><div><span>scan</span>{}</div><div><span>rules</span>{}</div><div><span>matched</span>{} / {}</div></div>",
        esc(&file_name(&r.design.path)),
        esc(&r.design.path),
        esc(&r.scan.path),
        esc(&r.rules.name),
        s.matched,
        s.surfaces
    );
    if let Some(src) = &r.rules.source {
        let _ = writeln!(h, "<p class=\"muted\">Rules: {}</p>", esc(src));
    }
    h.push_str("</section>\n");
}

fn registration(h: &mut String, r: &Report) {
    let g = &r.registration;
    // Fitness counts clutter against it (scaffolds, cars, ground), so the residual decides.
    let quality = if g.rmse_m <= 0.01 {
        "good"
    } else if g.rmse_m <= 0.03 {
        "fair: check the alignment"
    } else {
        "poor: the measurements are not reliable"
    };
    let _ = writeln!(
        h,
        "<section><h2>Registration</h2><div class=\"kv\"><div><span>RMS residual</span>{:.1} mm</div><div><span>fitness</span>{:.2}</div><div><span>ICP iterations</span>{}</div><div><span>points read / used</span>{} / {}</div><div><span>quality</span>{quality}</div></div>",
        g.rmse_m * 1000.0,
        g.fitness,
        g.iterations,
        r.scan.points_read,
        r.scan.points_used
    );
    h.push_str("<details><summary class=\"muted\">scan-to-design transform</summary><table>");
    for row in &g.transform {
        h.push_str("<tr>");
        for v in row {
            let _ = write!(h, "<td>{v:.6}</td>");
        }
        h.push_str("</tr>");
    }
    h.push_str("</table></details></section>\n");
}

/// The largest exterior face per horizontal direction: the envelope's length, width, height.
fn envelope(h: &mut String, r: &Report) {
    let ext: Vec<&SurfaceReport> = r
        .surfaces
        .iter()
        .filter(|s| {
            s.design.zone_kind == Some(ZoneKind::Exterior) && s.design.normal[2].abs() < 0.3
        })
        .collect();
    if ext.is_empty() {
        return;
    }
    h.push_str("<section><h2>Envelope</h2><p class=\"muted\">The largest exterior face facing each way: its horizontal side is the building's length or width there, its vertical side the height.</p><div class=\"scroll\"><table><thead><tr><th class=\"l\">face</th><th class=\"l\">surface</th><th>design m</th><th>built m</th><th>delta m</th><th class=\"l\">surface status</th></tr></thead><tbody>");
    for (label, dir) in [
        ("south", [0.0, -1.0]),
        ("north", [0.0, 1.0]),
        ("west", [-1.0, 0.0]),
        ("east", [1.0, 0.0]),
    ] {
        let best = ext
            .iter()
            .filter(|s| s.design.normal[0] * dir[0] + s.design.normal[1] * dir[1] > 0.9)
            .max_by(|a, b| a.design.area_m2.total_cmp(&b.design.area_m2));
        let Some(s) = best else { continue };
        for (k, what) in [(0, "length"), (1, "height")] {
            let what = if k == 0 && dir[0] != 0.0 {
                "width"
            } else {
                what
            };
            let built = s.built_dims_m.and_then(|b| b[k]);
            let delta = s.delta_m.and_then(|d| d[k]);
            let _ = write!(
                h,
                "<tr><td class=\"l\">{label} {what}</td><td class=\"l\">{}</td><td>{:.3}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
                esc(&s.design.id),
                s.design.design_dims_m[k],
                opt(built, 3),
                opt_signed(delta, 3),
                badge(s)
            );
        }
    }
    h.push_str("</tbody></table></div></section>\n");
}

fn opt(x: Option<f64>, p: usize) -> String {
    x.map_or("–".into(), |v| format!("{v:.p$}"))
}

fn opt_signed(x: Option<f64>, p: usize) -> String {
    x.map_or("–".into(), |v| format!("{v:+.p$}"))
}

fn badge(s: &SurfaceReport) -> String {
    let st = serde_json::to_value(s.status)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    let bg = if s.status == Status::InsufficientCoverage {
        String::new()
    } else {
        format!(" style=\"background:{}\"", css_rgb(status_rgb(s)))
    };
    format!(
        "<span class=\"st st-{st}\"{bg}>{}</span>",
        status_word(s.status)
    )
}

fn max_abs_delta(s: &SurfaceReport) -> Option<f64> {
    s.delta_m?
        .iter()
        .flatten()
        .map(|d| d.abs())
        .reduce(f64::max)
}

fn counts(list: &[&SurfaceReport]) -> [usize; 6] {
    let c = |st: Status| list.iter().filter(|s| s.status == st).count();
    [
        c(Status::Ok),
        c(Status::OutOfLimits),
        c(Status::Undecidable),
        c(Status::NotFound),
        c(Status::InsufficientCoverage),
        c(Status::NotMeasurable),
    ]
}

fn grouped(
    r: &Report,
    key: impl Fn(&SurfaceReport) -> String,
) -> Vec<(String, Vec<&SurfaceReport>)> {
    let mut out: Vec<(String, Vec<&SurfaceReport>)> = Vec::new();
    for s in &r.surfaces {
        let k = key(s);
        match out.iter_mut().find(|(n, _)| *n == k) {
            Some((_, v)) => v.push(s),
            None => out.push((k, vec![s])),
        }
    }
    out
}

const COUNT_HEADS: &str =
    "<th>ok</th><th>out of limits</th><th>undecidable</th><th>not found</th><th>insufficient</th><th>not measurable</th>";

fn element_summary(h: &mut String, r: &Report) {
    let _ = write!(h, "<section><h2>Elements</h2><div class=\"scroll\"><table class=\"sortable\"><thead><tr><th class=\"l\">element</th><th class=\"l\">class</th><th>surfaces</th>{COUNT_HEADS}<th>max |delta| m</th></tr></thead><tbody>");
    for (name, list) in grouped(r, |s| s.design.element.clone()) {
        let c = counts(&list);
        let worst = list
            .iter()
            .filter_map(|s| max_abs_delta(s))
            .reduce(f64::max);
        let class = list
            .first()
            .and_then(|s| s.design.ifc_class.clone())
            .unwrap_or_default();
        let _ = write!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td>{}<td>{}</td></tr>",
            esc(&name),
            esc(&class),
            list.len(),
            count_cells(&c),
            opt(worst, 3)
        );
    }
    h.push_str("</tbody></table></div></section>\n");
}

fn count_cells(c: &[usize; 6]) -> String {
    c.iter().map(|n| format!("<td>{n}</td>")).collect()
}

fn zone_summary(h: &mut String, r: &Report) {
    let _ = write!(h, "<section><h2>Zones</h2><div class=\"scroll\"><table class=\"sortable\"><thead><tr><th class=\"l\">zone</th><th class=\"l\">kind</th><th>surfaces</th>{COUNT_HEADS}<th>area m²</th></tr></thead><tbody>");
    for (name, list) in grouped(r, |s| {
        s.design.zone.clone().unwrap_or_else(|| "(none)".into())
    }) {
        let kind = list
            .first()
            .and_then(|s| s.design.zone_kind)
            .map_or("–", |k| match k {
                ZoneKind::Exterior => "exterior",
                ZoneKind::Interior => "interior",
            });
        let area: f64 = list.iter().map(|s| s.design.area_m2).sum();
        let _ = write!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{kind}</td><td>{}</td>{}<td>{area:.2}</td></tr>",
            esc(&name),
            list.len(),
            count_cells(&counts(&list))
        );
    }
    h.push_str("</tbody></table></div></section>\n");
}

fn num_cell(x: Option<f64>, p: usize, signed: bool) -> String {
    match x {
        Some(v) if signed => format!("<td data-v=\"{v}\">{v:+.p$}</td>"),
        Some(v) => format!("<td data-v=\"{v}\">{v:.p$}</td>"),
        None => "<td>–</td>".into(),
    }
}

fn surface_table(h: &mut String, r: &Report) {
    h.push_str("<section><h2>Surfaces</h2><p class=\"muted\">Tap a column to sort. Sides: u horizontal (or x on floors), v up (or y). Limits: all must hold.</p><div class=\"scroll\"><table class=\"sortable\"><thead><tr>");
    for (head, left) in [
        ("id", true),
        ("element", true),
        ("zone", true),
        ("status", true),
        ("foul", false),
        ("design u", false),
        ("design v", false),
        ("built u", false),
        ("built v", false),
        ("Δu m", false),
        ("Δv m", false),
        ("Δu %", false),
        ("Δv %", false),
        ("limit u m", false),
        ("limit v m", false),
        ("U m", false),
        ("coverage", false),
        ("flatness mm", false),
    ] {
        let _ = write!(
            h,
            "<th{}>{head}</th>",
            if left { " class=\"l\"" } else { "" }
        );
    }
    h.push_str("</tr></thead><tbody>");
    let order = |st: Status| match st {
        Status::OutOfLimits => 0,
        Status::Undecidable => 1,
        Status::InsufficientCoverage => 2,
        Status::NotFound => 3,
        Status::Ok => 4,
        Status::NotMeasurable => 5,
    };
    for s in &r.surfaces {
        let side = |a: Option<[Option<f64>; 2]>, k: usize| a.and_then(|a| a[k]);
        let lim = |k: usize| {
            let l = s
                .limits_m
                .as_ref()
                .map(|l| l[k].clone())
                .unwrap_or_default();
            let kind = s.side_kinds.map(|kk| kind_name(kk[k])).unwrap_or("");
            let tight = l.iter().copied().reduce(f64::min);
            match tight {
                Some(t) => format!(
                    "<td data-v=\"{t}\" title=\"{kind}\">{}</td>",
                    l.iter()
                        .map(|x| format!("{x:.3}"))
                        .collect::<Vec<_>>()
                        .join(" & ")
                ),
                None => "<td>–</td>".into(),
            }
        };
        let flat = s.flatness.as_ref().and_then(|f| {
            let a = f.at.iter().max_by(|a, b| a.deviation_m.total_cmp(&b.deviation_m))?;
            let lim = a.limit_m.map_or(String::new(), |l| format!(" / {:.0}", l * 1000.0));
            Some(format!(
                "<td data-v=\"{}\" title=\"largest Stichmaß, at this straightedge length\">{:.1}{lim} @{:.1} m</td>",
                a.deviation_m,
                a.deviation_m * 1000.0,
                a.spacing_m
            ))
        });
        let _ = write!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l\" data-v=\"{}\">{}</td>{}{}{}{}{}{}{}{}{}{}{}{}{}{}</tr>",
            esc(&s.design.id),
            esc(&s.design.element),
            esc(s.design.zone.as_deref().unwrap_or("–")),
            order(s.status),
            badge(s),
            num_cell(s.foul.map(f64::from), 0, false),
            num_cell(Some(s.design.design_dims_m[0]), 3, false),
            num_cell(Some(s.design.design_dims_m[1]), 3, false),
            num_cell(side(s.built_dims_m, 0), 3, false),
            num_cell(side(s.built_dims_m, 1), 3, false),
            num_cell(side(s.delta_m, 0), 3, true),
            num_cell(side(s.delta_m, 1), 3, true),
            num_cell(side(s.delta_pct, 0), 2, true),
            num_cell(side(s.delta_pct, 1), 2, true),
            lim(0),
            lim(1),
            num_cell(s.uncertainty_m.map(|u| u[0].max(u[1])), 3, false),
            num_cell(s.coverage, 2, false),
            flat.unwrap_or_else(|| "<td>–</td>".into())
        );
    }
    h.push_str("</tbody></table></div></section>\n");
}

/// Histogram bins of the signed distances: 2 mm bins over ±[`RAMP_M`](super::deviations::RAMP_M), plus the counts below
/// and above. Returns (bins, below, above).
pub fn histogram_bins(d: &[f32]) -> (Vec<usize>, usize, usize) {
    let range = super::deviations::RAMP_M;
    let n = 50usize;
    let w = 2.0 * range / n as f64;
    let mut bins = vec![0usize; n];
    let (mut below, mut above) = (0, 0);
    for &x in d.iter().filter(|x| x.is_finite()) {
        let x = x as f64;
        if x < -range {
            below += 1;
        } else if x >= range {
            above += 1;
        } else {
            let k = (((x + range) / w).floor() as usize).min(n - 1);
            bins[k] += 1;
        }
    }
    (bins, below, above)
}

/// Points farther than this from every design surface are clutter or ground, not the building.
const NEAR_M: f64 = 0.5;

fn histogram(h: &mut String, d: &[f32]) {
    let near: Vec<f32> = d
        .iter()
        .copied()
        .filter(|x| x.is_finite() && (*x as f64).abs() <= NEAR_M)
        .collect();
    let far = d.len() - near.len();
    let (bins, below, above) = histogram_bins(&near);
    let mut abs: Vec<f64> = near.iter().map(|x| (*x as f64).abs()).collect();
    h.push_str("<section><h2>Point-to-design distances</h2>");
    if abs.is_empty() {
        h.push_str("<p class=\"muted\">no points</p></section>");
        return;
    }
    abs.sort_by(f64::total_cmp);
    let q = |f: f64| abs[((abs.len() - 1) as f64 * f).round() as usize];
    let _ = write!(
        h,
        "<div class=\"kv\"><div><span>points within {NEAR_M} m of the design</span>{}</div><div><span>farther (clutter, ground)</span>{far}</div><div><span>median |d|</span>{:.1} mm</div><div><span>95 % of |d| below</span>{:.1} mm</div><div><span>beyond -50 / +50 mm</span>{} / {}</div></div>",
        abs.len(),
        q(0.5) * 1000.0,
        q(0.95) * 1000.0,
        below,
        above
    );
    let max = bins.iter().copied().max().unwrap_or(0).max(1) as f64;
    let (vw, vh, base) = (1000.0, 260.0, 225.0);
    let bw = (vw - 60.0) / bins.len() as f64;
    let _ = write!(
        h,
        "<svg viewBox=\"0 0 {vw} {vh}\" role=\"img\" aria-label=\"histogram of signed distances\">"
    );
    for (k, &c) in bins.iter().enumerate() {
        let bh = c as f64 / max * (base - 10.0);
        let mid = -super::deviations::RAMP_M
            + (k as f64 + 0.5) * 2.0 * super::deviations::RAMP_M / bins.len() as f64;
        let col = css_rgb(super::deviations::ramp(mid));
        let _ = write!(
            h,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{bh:.1}\" fill=\"{col}\" stroke=\"#555\" stroke-width=\"0.5\"><title>{:+.0} mm: {c}</title></rect>",
            30.0 + k as f64 * bw,
            base - bh,
            bw,
            mid * 1000.0
        );
    }
    let _ = write!(
        h,
        "<line x1=\"30\" y1=\"{base}\" x2=\"{}\" y2=\"{base}\" stroke=\"#333\"/>",
        vw - 30.0
    );
    for mm in [-50, -25, 0, 25, 50] {
        let xx = 30.0 + (mm as f64 + 50.0) / 100.0 * (vw - 60.0);
        let anchor = match mm {
            -50 => "start",
            50 => "end",
            _ => "middle",
        };
        let _ = write!(
            h,
            "<text x=\"{xx:.1}\" y=\"{}\" font-size=\"16\" text-anchor=\"{anchor}\">{mm:+} mm</text>",
            base + 22.0
        );
    }
    h.push_str("</svg><p class=\"muted\">Signed distance of the scan points near the design to their design surface (negative: behind the design face, positive: in front). Colours as in deviations.ply.</p></section>\n");
}

#[cfg(test)]
mod tests;
