//! Which surface ids a view writes over its drawing. On a real house a view holds thousands of
//! surfaces, so writing every id gives an unreadable block: a label is written only where its
//! text fits inside the surface's shape on screen, never over another label, and the ones an
//! inspector needs first win the contested spots. The rest stay reachable by hover (every
//! path and line keeps its `<title>`) and in the tables.

use super::Screen;
use crate::report::html::esc;
use crate::report::{Report, Status, SurfaceReport};
use std::fmt::Write as _;

/// Average advance of a label glyph, in font sizes: ids are digits, letters and `:`, and a
/// sans-serif face sets those narrower than this, so the estimate errs towards too wide.
const CHAR_W: f64 = 0.6;
/// Height of a label's line box, in font sizes.
const LINE_H: f64 = 1.2;
/// Smallest label, as a share of the view's base font: a surface too small for this gets no
/// label, since text shrunk further is noise at the size a page shows the view.
const MIN_SHARE: f64 = 0.7;
/// Clear space between two labels, in font sizes, so neighbours read as separate words.
const GAP: f64 = 0.2;

/// An axis-aligned box in SVG units: left, top, right, bottom.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    /// The box of size `w` by `h` centred on `c`.
    fn around(c: [f64; 2], w: f64, h: f64) -> Rect {
        Rect {
            x0: c[0] - w / 2.0,
            y0: c[1] - h / 2.0,
            x1: c[0] + w / 2.0,
            y1: c[1] + h / 2.0,
        }
    }

    /// The box grown by `d` on every side.
    fn grown(self, d: f64) -> Rect {
        Rect {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: self.x1 + d,
            y1: self.y1 + d,
        }
    }

    /// True when the two boxes share interior (touching edges do not count).
    fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
}

/// A label that could be written: the surface, its text box on screen and its priority.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Candidate {
    /// Index into the report's surfaces.
    surface: usize,
    /// 0 out of limits, 1 undecidable, 2 any other verdict: lower is placed first.
    rank: u8,
    /// The surface's design area, m²: among equal ranks, larger is placed first.
    area: f64,
    /// The text's box on screen, already turned for a vertical label.
    text: Rect,
    /// Font size, SVG units.
    font: f64,
    /// Runs bottom to top, along a wall drawn upright in the plan.
    vertical: bool,
}

/// Placement order: what needs the inspector's attention, then what is big.
fn rank(s: Status) -> u8 {
    match s {
        Status::OutOfLimits => 0,
        Status::Undecidable => 1,
        _ => 2,
    }
}

/// Width and height of a label of `chars` characters at `font`.
fn text_size(chars: usize, font: f64) -> [f64; 2] {
    [CHAR_W * chars.max(1) as f64 * font, LINE_H * font]
}

/// The label of a face drawn as `rings` (view coordinates, outer first) with its centroid at
/// `c`, when the text fits inside the outer ring; shrinks towards [`MIN_SHARE`] of `font`
/// before giving up, since a slanted outline (a gable) may fit a smaller label only.
pub(super) fn face(
    rep: &SurfaceReport,
    surface: usize,
    rings: &[Vec<[f64; 2]>],
    c: [f64; 2],
    screen: &Screen,
    font: f64,
) -> Option<Candidate> {
    let outer = rings.first()?;
    let chars = rep.design.id.chars().count();
    let size = ring_size(outer);
    let [w1, h1] = text_size(chars, 1.0);
    let fit = (size[0] * screen.scale / w1)
        .min(size[1] * screen.scale / h1)
        .min(font);
    // A few sizes only: below MIN_SHARE the label is dropped anyway, and a bounded count
    // cannot spin on a degenerate font.
    (0..4)
        .map(|k| fit * 0.85f64.powi(k))
        .take_while(|f| *f >= MIN_SHARE * font)
        .find_map(|f| {
            let [w, h] = text_size(chars, f);
            let (hw, hh) = (w / 2.0 / screen.scale, h / 2.0 / screen.scale);
            let corners = [[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh], [0.0, 0.0]];
            // The outer ring only: a wall's centroid often sits in its window opening, and
            // dropping the label there would lose the largest surfaces' ids.
            if !(corners.iter()).all(|d| inside(outer, [c[0] + d[0], c[1] + d[1]])) {
                return None;
            }
            let at = [screen.x(c[0]), screen.y(c[1])];
            candidate(rep, surface, Rect::around(at, w, h), f, false, screen)
        })
}

/// The label of a surface seen edge-on as the segment `ab` (view coordinates), written along
/// the segment's longer screen axis when the segment is as long as the text.
pub(super) fn edge(
    rep: &SurfaceReport,
    surface: usize,
    [a, b]: [[f64; 2]; 2],
    screen: &Screen,
    font: f64,
) -> Option<Candidate> {
    let (dx, dy) = ((a[0] - b[0]).abs(), (a[1] - b[1]).abs());
    let vertical = dy > dx;
    let chars = rep.design.id.chars().count();
    let f = (dx.max(dy) * screen.scale / text_size(chars, 1.0)[0]).min(font);
    if f < MIN_SHARE * font {
        return None;
    }
    let [w, h] = text_size(chars, f);
    let (w, h) = if vertical { (h, w) } else { (w, h) };
    let at = [screen.x((a[0] + b[0]) / 2.0), screen.y((a[1] + b[1]) / 2.0)];
    candidate(rep, surface, Rect::around(at, w, h), f, vertical, screen)
}

/// A candidate, unless its box leaves the drawing (the SVG would clip the text).
fn candidate(
    rep: &SurfaceReport,
    surface: usize,
    text: Rect,
    font: f64,
    vertical: bool,
    screen: &Screen,
) -> Option<Candidate> {
    let [vw, vh] = screen.size();
    let on_page = text.x0 >= 0.0 && text.y0 >= 0.0 && text.x1 <= vw && text.y1 <= vh;
    on_page.then_some(Candidate {
        surface,
        rank: rank(rep.status),
        area: rep.design.area_m2,
        text,
        font,
        vertical,
    })
}

/// The labels to write: greedily in priority order (rank, then larger area, then surface
/// index so equal candidates always resolve the same way), each kept only when its box,
/// with [`GAP`] around it, is clear of every label kept before.
pub(super) fn place(mut list: Vec<Candidate>) -> Vec<Candidate> {
    list.sort_by(|a, b| {
        (a.rank.cmp(&b.rank))
            .then(b.area.total_cmp(&a.area))
            .then(a.surface.cmp(&b.surface))
    });
    let mut kept: Vec<(Rect, Candidate)> = Vec::new();
    for c in list {
        let room = c.text.grown(GAP * c.font / 2.0);
        if kept.iter().all(|(r, _)| !r.overlaps(&room)) {
            kept.push((room, c));
        }
    }
    kept.into_iter().map(|(_, c)| c).collect()
}

/// The placed labels as `<text>`; they let the pointer through so hovering a label still
/// shows the `<title>` of the surface under it.
pub(super) fn write(h: &mut String, r: &Report, placed: &[Candidate]) {
    for c in placed {
        let Some(rep) = r.surfaces.get(c.surface) else {
            continue;
        };
        let (x, y) = ((c.text.x0 + c.text.x1) / 2.0, (c.text.y0 + c.text.y1) / 2.0);
        let turn = if c.vertical {
            format!(" transform=\"rotate(-90 {x:.1} {y:.1})\"")
        } else {
            String::new()
        };
        let _ = write!(
            h,
            "<text x=\"{x:.1}\" y=\"{y:.1}\" font-size=\"{:.1}\" text-anchor=\"middle\" dominant-baseline=\"middle\" fill=\"#111\" stroke=\"#fff\" stroke-width=\"{:.1}\" paint-order=\"stroke\" pointer-events=\"none\"{turn}>{}</text>",
            c.font,
            c.font * 0.25,
            esc(&rep.design.id)
        );
    }
}

/// Width and height of a ring's bounding box.
fn ring_size(ring: &[[f64; 2]]) -> [f64; 2] {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in ring {
        lo = [lo[0].min(p[0]), lo[1].min(p[1])];
        hi = [hi[0].max(p[0]), hi[1].max(p[1])];
    }
    if ring.is_empty() {
        return [0.0; 2];
    }
    [hi[0] - lo[0], hi[1] - lo[1]]
}

/// Even-odd point-in-polygon test (a point on the boundary may fall either way).
fn inside(ring: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    let mut prev = match ring.last() {
        Some(q) => *q,
        None => return false,
    };
    for &q in ring {
        if (q[1] > p[1]) != (prev[1] > p[1])
            && p[0] < (prev[0] - q[0]) * (p[1] - q[1]) / (prev[1] - q[1]) + q[0]
        {
            inside = !inside;
        }
        prev = q;
    }
    inside
}

#[cfg(test)]
mod tests;
