//! The plan and the two elevations: every surface facing the viewer drawn as an SVG path
//! coloured by its verdict, walls seen edge-on as lines, ids as labels where they fit.

use super::{css_rgb, esc, fill, status_word};
use crate::design::Surface;
use crate::geom::Vector3;
use crate::report::deviations::status_rgb;
use crate::report::{Report, Status};
use std::fmt::Write as _;

mod labels;

/// A view direction: screen right, screen up, and towards the viewer.
struct View {
    name: &'static str,
    right: Vector3<f64>,
    up: Vector3<f64>,
    toward: Vector3<f64>,
}

/// The three views: the plan and the two elevations.
fn view_list() -> [View; 3] {
    [
        View {
            name: "Plan (from above)",
            right: Vector3::x(),
            up: Vector3::y(),
            toward: Vector3::z(),
        },
        View {
            name: "Elevation from the south (looking +y)",
            right: Vector3::x(),
            up: Vector3::z(),
            toward: -Vector3::y(),
        },
        View {
            name: "Elevation from the east (looking -x)",
            right: Vector3::y(),
            up: Vector3::z(),
            toward: Vector3::x(),
        },
    ]
}

/// The drawings section: the verdict legend, then the plan and the two elevations.
pub(super) fn views(h: &mut String, r: &Report, surfaces: &[Surface]) {
    h.push_str("<section><h2>Views</h2><div class=\"legend\">");
    for (label, style) in [
        ("ok", "background:var(--ok)"),
        ("1 limit exceeded", "background:var(--amber)"),
        ("2 limits exceeded", "background:var(--bad)"),
        ("undecidable", "background:var(--und)"),
        ("not found", "background:var(--nf)"),
        ("not measurable", "background:#ebebeb"),
        (
            "insufficient coverage",
            "background:repeating-linear-gradient(45deg,#ddd 0 3px,#888 3px 5px)",
        ),
    ] {
        let _ = write!(h, "<span><i style=\"{style}\"></i>{label}</span>");
    }
    h.push_str("</div><div class=\"views\">");
    for v in &view_list() {
        svg_view(h, v, r, surfaces);
    }
    h.push_str("</div><p class=\"muted\">Each view shows the surfaces facing the viewer, far ones first. Ids are written where they fit, out-of-limits and undecidable surfaces first; hover any surface for its id and verdict, or find it in the tables below.</p></section>\n");
}

/// A surface in a view: depth towards the viewer, index, screen rings, screen centroid.
type Projected = (f64, usize, Vec<Vec<[f64; 2]>>, [f64; 2]);

/// A surface seen edge-on in a view: index and its screen segment.
type Edge = (usize, [f64; 2], [f64; 2]);

/// View coordinates to SVG units: 1000 wide, y down, padded on every side.
struct Screen {
    lo: [f64; 2],
    hi: [f64; 2],
    pad: f64,
    scale: f64,
}

impl Screen {
    fn x(&self, p: f64) -> f64 {
        (p - self.lo[0] + self.pad) * self.scale
    }

    fn y(&self, p: f64) -> f64 {
        (self.hi[1] - p + self.pad) * self.scale
    }

    /// The drawing's width and height in SVG units (the width is always 1000).
    fn size(&self) -> [f64; 2] {
        [
            (self.hi[0] - self.lo[0] + 2.0 * self.pad) * self.scale,
            (self.hi[1] - self.lo[1] + 2.0 * self.pad) * self.scale,
        ]
    }
}

/// A view laid out on screen: the facing surfaces (far first), the edge-on ones, the
/// screen mapping and the base label font.
struct Layout {
    items: Vec<Projected>,
    edges: Vec<Edge>,
    screen: Screen,
    font: f64,
}

/// The layout of `v`, or `None` when nothing faces that way.
fn layout(v: &View, surfaces: &[Surface]) -> Option<Layout> {
    let (mut items, edges) = project_surfaces(v, surfaces);
    let (lo, hi) = screen_bounds(&items, &edges);
    if (items.is_empty() && edges.is_empty()) || hi[0] <= lo[0] || hi[1] <= lo[1] {
        return None;
    }
    items.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let (w, ht) = (hi[0] - lo[0], hi[1] - lo[1]);
    let pad = 0.04 * w.max(ht);
    let scale = 1000.0 / (w + 2.0 * pad);
    let screen = Screen { lo, hi, pad, scale };
    let [vw, vh] = screen.size();
    Some(Layout {
        items,
        edges,
        screen,
        font: vw.max(vh) * 0.022,
    })
}

fn svg_view(h: &mut String, v: &View, r: &Report, surfaces: &[Surface]) {
    let _ = write!(h, "<figure><figcaption>{}</figcaption>", v.name);
    let Some(lay) = layout(v, surfaces) else {
        h.push_str("<p class=\"muted\">no surface faces this way</p></figure>");
        return;
    };
    let [vw, vh] = lay.screen.size();
    let _ = write!(
        h,
        "<svg viewBox=\"0 0 {vw:.0} {vh:.0}\" role=\"img\" aria-label=\"{}\"><defs><pattern id=\"hatch\" width=\"8\" height=\"8\" patternUnits=\"userSpaceOnUse\" patternTransform=\"rotate(45)\"><rect width=\"8\" height=\"8\" fill=\"#dddddd\"/><line x1=\"0\" y1=\"0\" x2=\"0\" y2=\"8\" stroke=\"#888\" stroke-width=\"3\"/></pattern></defs>",
        v.name
    );
    svg_faces(h, &lay.items, r, &lay.screen);
    svg_edges(h, &lay.edges, r, &lay.screen, vw.max(vh) * 0.008);
    labels::write(h, r, &view_labels(v, r, &lay));
    h.push_str("</svg></figure>");
}

/// Every surface facing the viewer with its rings in screen coordinates, and the surfaces seen
/// edge-on (walls in the plan) as segments, which are drawn as thick lines on top so the plan
/// shows them.
fn project_surfaces(v: &View, surfaces: &[Surface]) -> (Vec<Projected>, Vec<Edge>) {
    let mut items: Vec<Projected> = Vec::new();
    let mut edges: Vec<Edge> = Vec::new();
    for (i, s) in surfaces.iter().enumerate() {
        let facing = s.frame.normal.dot(&v.toward);
        if facing.abs() < 0.05 {
            if let Some(e) = edge_on(s, v) {
                edges.push((i, e.0, e.1));
            }
            continue;
        }
        if facing < 0.2 {
            continue;
        }
        let rings: Vec<Vec<[f64; 2]>> = s
            .rings
            .iter()
            .map(|ring| {
                ring.iter()
                    .map(|q| {
                        let p = s.frame.to_3d(q).coords;
                        [p.dot(&v.right), p.dot(&v.up)]
                    })
                    .collect()
            })
            .collect();
        let c = s.centroid.coords;
        items.push((c.dot(&v.toward), i, rings, [c.dot(&v.right), c.dot(&v.up)]));
    }
    (items, edges)
}

/// The screen-coordinate bounding box (low corner, high corner) of all rings and edges.
fn screen_bounds(items: &[Projected], edges: &[Edge]) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let edge_pts: Vec<[f64; 2]> = edges.iter().flat_map(|e| [e.1, e.2]).collect();
    let ring_pts = items.iter().flat_map(|it| it.2.iter().flatten());
    for p in ring_pts.chain(&edge_pts) {
        lo = [lo[0].min(p[0]), lo[1].min(p[1])];
        hi = [hi[0].max(p[0]), hi[1].max(p[1])];
    }
    (lo, hi)
}

/// The facing surfaces as filled paths, in the given (far first) order.
fn svg_faces(h: &mut String, items: &[Projected], r: &Report, screen: &Screen) {
    for (_, i, rings, _) in items {
        let Some(rep) = r.surfaces.get(*i) else {
            continue;
        };
        let mut d = String::new();
        for ring in rings {
            for (k, p) in ring.iter().enumerate() {
                let _ = write!(
                    d,
                    "{}{:.1} {:.1}",
                    if k == 0 { "M" } else { "L" },
                    screen.x(p[0]),
                    screen.y(p[1])
                );
            }
            d.push('Z');
        }
        let dash = if rep.status == Status::Undecidable {
            " stroke-dasharray=\"6 3\""
        } else {
            ""
        };
        let _ = write!(
            h,
            "<path d=\"{d}\" fill=\"{}\" fill-rule=\"evenodd\" fill-opacity=\"0.9\" stroke=\"#333\" stroke-width=\"1\"{dash}><title>{}: {}</title></path>",
            fill(rep),
            esc(&rep.design.id),
            status_word(rep.status)
        );
    }
}

/// The edge-on surfaces as lines `stroke` wide, coloured by verdict.
fn svg_edges(h: &mut String, edges: &[Edge], r: &Report, screen: &Screen, stroke: f64) {
    for (i, a, b) in edges {
        let Some(rep) = r.surfaces.get(*i) else {
            continue;
        };
        let col = if rep.status == Status::InsufficientCoverage {
            "#aaaaaa".to_string()
        } else {
            css_rgb(status_rgb(rep))
        };
        let _ = write!(
            h,
            "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{col}\" stroke-width=\"{stroke:.1}\" stroke-linecap=\"butt\"><title>{}: {}</title></line>",
            screen.x(a[0]),
            screen.y(a[1]),
            screen.x(b[0]),
            screen.y(b[1]),
            esc(&rep.design.id),
            status_word(rep.status)
        );
    }
}

/// The labels `v` writes: every face and (in the plan) every wall seen edge-on offers one,
/// [`labels::place`] keeps those that are readable and clear of each other.
fn view_labels(v: &View, r: &Report, lay: &Layout) -> Vec<labels::Candidate> {
    let (screen, font) = (&lay.screen, lay.font);
    let faces = (lay.items.iter()).filter_map(|(_, i, rings, c)| {
        labels::face(r.surfaces.get(*i)?, *i, rings, *c, screen, font)
    });
    // Edge-on labels only in the plan (walls); in elevations they are reveals, whose
    // labels would crowd the openings.
    let plan = v.toward.z > 0.5;
    let edges = (lay.edges.iter().filter(|_| plan))
        .filter_map(|(i, a, b)| labels::edge(r.surfaces.get(*i)?, *i, [*a, *b], screen, font));
    labels::place(faces.chain(edges).collect())
}

/// The screen segment of a surface seen edge-on: its extent along the in-plane direction
/// that is not the view direction, at the surface's lowest (plan) or nearest point.
fn edge_on(s: &Surface, v: &View) -> Option<([f64; 2], [f64; 2])> {
    let pts: Vec<[f64; 2]> = s
        .rings
        .first()?
        .iter()
        .map(|q| {
            let p = s.frame.to_3d(q).coords;
            [p.dot(&v.right), p.dot(&v.up)]
        })
        .collect();
    let (a, b) = pts
        .iter()
        .flat_map(|a| pts.iter().map(move |b| (*a, *b)))
        .max_by(|x, y| {
            let d = |(a, b): &([f64; 2], [f64; 2])| (a[0] - b[0]).hypot(a[1] - b[1]);
            d(x).total_cmp(&d(y))
        })?;
    ((a[0] - b[0]).hypot(a[1] - b[1]) > 1e-6).then_some((a, b))
}
