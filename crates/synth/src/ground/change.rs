//! As-built changes of every kind the proving ground tries, each with exact truth: a change of
//! the plan's parameters (a bay, a storey, an opening) rebuilds every box from them, so names
//! and correspondences hold; a moved, missing or extra element edits the built boxes directly.

use super::plan::Plan;
use crate::building::{to_um, Building, ElementBox, ElementKind, IBox};
use rand::rngs::SmallRng;
use rand::Rng;
use serde::Serialize;

/// What was built other than designed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ChangeKind {
    /// Built exactly as designed.
    Exact,
    /// One bay longer or shorter along x.
    Length,
    /// One bay longer or shorter along y.
    Width,
    /// Every storey taller or lower.
    Height,
    /// One storey taller or lower.
    StoreyHeight,
    /// One wall or free-standing column built displaced.
    Moved,
    /// One column, beam or wall not built.
    Missing,
    /// A wall built that the design does not have.
    Extra,
    /// One opening built displaced along its wall.
    OpeningMoved,
    /// One opening built wider, narrower, taller or lower.
    OpeningResized,
}

impl ChangeKind {
    /// Every kind, in the order the evaluation prints them.
    pub const ALL: [ChangeKind; 10] = [
        ChangeKind::Exact,
        ChangeKind::Length,
        ChangeKind::Width,
        ChangeKind::Height,
        ChangeKind::StoreyHeight,
        ChangeKind::Moved,
        ChangeKind::Missing,
        ChangeKind::Extra,
        ChangeKind::OpeningMoved,
        ChangeKind::OpeningResized,
    ];

    /// The snake-case name.
    pub fn name(self) -> &'static str {
        match self {
            ChangeKind::Exact => "exact",
            ChangeKind::Length => "length",
            ChangeKind::Width => "width",
            ChangeKind::Height => "height",
            ChangeKind::StoreyHeight => "storey_height",
            ChangeKind::Moved => "moved",
            ChangeKind::Missing => "missing",
            ChangeKind::Extra => "extra",
            ChangeKind::OpeningMoved => "opening_moved",
            ChangeKind::OpeningResized => "opening_resized",
        }
    }
}

/// The as-built building and a one-line account of the change.
#[derive(Debug, Clone)]
pub struct Change {
    /// Its kind.
    pub kind: ChangeKind,
    /// What was changed, and by how much (`bay x2 +0.083 m`).
    pub what: String,
    /// The building as built.
    pub built: Building,
}

/// A deviation: 1–20 cm either way, so that the sides it changes fall clearly within, near
/// and clearly beyond the limits.
fn deviation(rng: &mut SmallRng) -> f64 {
    let m = (rng.random_range(0.01..0.20f64) / 0.001).round() * 0.001;
    if rng.random_bool(0.5) {
        m
    } else {
        -m
    }
}

/// Applies a random change of `kind` to `plan`; `None` when the plan has nothing to change that
/// way (no opening to move, no free column).
pub fn apply(plan: &Plan, kind: ChangeKind, rng: &mut SmallRng) -> Option<Change> {
    let d = deviation(rng);
    let rebuilt = |p: Plan, what: String| {
        let built = p.building();
        built
            .problems()
            .is_empty()
            .then_some(Change { kind, what, built })
    };
    match kind {
        ChangeKind::Exact => rebuilt(plan.clone(), "built as designed".into()),
        ChangeKind::Length | ChangeKind::Width => {
            let mut p = plan.clone();
            let lines = if kind == ChangeKind::Length {
                &mut p.xs
            } else {
                &mut p.ys
            };
            let i = rng.random_range(1..lines.len());
            for v in lines.iter_mut().skip(i) {
                *v += d;
            }
            let axis = if kind == ChangeKind::Length { 'x' } else { 'y' };
            rebuilt(p, format!("bay {axis}{i} {d:+.3} m"))
        }
        ChangeKind::Height => {
            let mut p = plan.clone();
            p.storey_heights.iter_mut().for_each(|h| *h += d);
            rebuilt(p, format!("every storey {d:+.3} m"))
        }
        ChangeKind::StoreyHeight => {
            let mut p = plan.clone();
            let k = rng.random_range(0..p.storey_heights.len());
            p.storey_heights[k] += d;
            rebuilt(p, format!("storey {} {d:+.3} m", k + 1))
        }
        ChangeKind::OpeningMoved | ChangeKind::OpeningResized => {
            if plan.openings.is_empty() {
                return None;
            }
            let mut p = plan.clone();
            let k = rng.random_range(0..p.openings.len());
            let o = &mut p.openings[k];
            let what = if kind == ChangeKind::OpeningMoved {
                o.offset += d;
                format!("opening {} moved {d:+.3} m", o.id)
            } else if rng.random_bool(0.5) {
                o.width += d;
                format!("opening {} width {d:+.3} m", o.id)
            } else {
                o.height += d;
                format!("opening {} height {d:+.3} m", o.id)
            };
            rebuilt(p, what)
        }
        ChangeKind::Moved => moved(plan, d, rng),
        ChangeKind::Missing => missing(plan, rng),
        ChangeKind::Extra => extra(plan, rng),
    }
}

/// A wall slid across its thickness, or a free-standing column slid in plan, with its openings.
fn moved(plan: &Plan, d: f64, rng: &mut SmallRng) -> Option<Change> {
    let mut built = plan.building();
    let cands: Vec<usize> = (0..built.elements.len())
        .filter(|&i| {
            let e = &built.elements[i];
            e.kind == ElementKind::Wall || (e.kind == ElementKind::Column && free(&built, i))
        })
        .collect();
    let i = *cands.get(rng.random_range(0..cands.len().max(1)))?;
    let e = &built.elements[i];
    let b = e.bounds;
    let axis = if e.kind == ElementKind::Column {
        rng.random_range(0..2)
    } else if b.max[0] - b.min[0] >= b.max[1] - b.min[1] {
        1
    } else {
        0
    };
    let by = to_um(d);
    let shift = |b: &mut IBox| {
        b.min[axis] += by;
        b.max[axis] += by;
    };
    shift(&mut built.elements[i].bounds);
    for o in built.openings.iter_mut().filter(|o| o.host == i) {
        shift(&mut o.bounds);
    }
    let what = format!(
        "{} moved {d:+.3} m along {}",
        built.elements[i].name,
        ['x', 'y'][axis]
    );
    built.problems().is_empty().then_some(Change {
        kind: ChangeKind::Moved,
        what,
        built,
    })
}

/// A column that no wall or beam touches.
fn free(b: &Building, i: usize) -> bool {
    let c = b.elements[i].bounds;
    b.elements.iter().enumerate().all(|(j, e)| {
        j == i
            || e.kind == ElementKind::Slab
            || e.kind == ElementKind::Column
            || !(0..3).all(|k| e.bounds.min[k] <= c.max[k] && c.min[k] <= e.bounds.max[k])
    })
}

/// One column, beam or wall left out (its openings with it).
fn missing(plan: &Plan, rng: &mut SmallRng) -> Option<Change> {
    let mut built = plan.building();
    let cands: Vec<usize> = (0..built.elements.len())
        .filter(|&i| built.elements[i].kind != ElementKind::Slab)
        .collect();
    let i = *cands.get(rng.random_range(0..cands.len().max(1)))?;
    let name = built.elements.remove(i).name;
    built.openings.retain(|o| o.host != i);
    for o in &mut built.openings {
        if o.host > i {
            o.host -= 1;
        }
    }
    Some(Change {
        kind: ChangeKind::Missing,
        what: format!("{name} not built"),
        built,
    })
}

/// A free-standing partition across the middle of a bay, clear of the walls round it.
fn extra(plan: &Plan, rng: &mut SmallRng) -> Option<Change> {
    let mut built = plan.building();
    let rooms: Vec<usize> = (0..built.rooms.len()).collect();
    let r = built.rooms[*rooms.get(rng.random_range(0..rooms.len().max(1)))?].bounds;
    let along = rng.random_range(0..2usize);
    let across = 1 - along;
    let (half, clear) = (to_um(0.05), to_um(0.6));
    let mid = (r.min[across] + r.max[across]) / 2;
    let mut b = r;
    b.min[along] = r.min[along] + clear;
    b.max[along] = r.max[along] - clear;
    b.min[across] = mid - half;
    b.max[across] = mid + half;
    if b.max[along] - b.min[along] < to_um(1.0) {
        return None;
    }
    built.elements.push(ElementBox {
        name: "w_extra".into(),
        kind: ElementKind::Wall,
        bounds: b,
    });
    built.problems().is_empty().then_some(Change {
        kind: ChangeKind::Extra,
        what: "a partition built that the design does not have".into(),
        built,
    })
}
