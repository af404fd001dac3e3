//! Element localisation: where each design element was actually built, as a translation.
//!
//! Matching and measuring look for a surface near its design position (0.6 m windows). An
//! element built farther off (the thesis' "over 50 cm" case: a whole bay 0.55 m longer, so its
//! columns, the end wall and its window stand 0.55 m east) leaves its narrow faces inside its
//! neighbours' windows instead: a column's 5 cm strips pick up the wall face beside them, and
//! the report flags faces whose only fault is that they are elsewhere. Sides do not depend on
//! translation, so plumb first finds each element's rigid translation from all its faces at
//! once (a column's four faces pin it in plan, which no single face does), then matches and
//! measures the element's surfaces where it stands. Only moves the evidence clearly prefers
//! are taken: a wall that grew at one end scores the same shifted or not, and stays; and since
//! scan normals carry no sign, hits a place gets only by laying one face of the element on
//! another's plane (a wall slid by its own thickness) count for neither place. An
//! element whose faces cannot tell its height (vertical faces only) takes the height of the
//! floor the scan shows under its foot: a storey above a taller one stands raised.

mod displace;
mod evidence;
mod floors;
mod search;

pub use displace::displaced;

use crate::cloud::PointCloud;
use crate::design::Surface;
use crate::geom::{Point3, Vector3};
use crate::spatial::Occupancy;
use evidence::{absent_across, axis_share, explained, DesignFaces};
use floors::with_floors_under;
use rayon::prelude::*;
use search::{coarse_candidates, element_samples, grid_best, line_best, refine, score};

/// Cell of the index of design faces, metres: about a column's width, so a query meets a few
/// faces.
const DESIGN_INDEX_CELL: f64 = 0.25;

/// Parameters of [`locate_elements`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocateOptions {
    /// Largest horizontal translation searched, m (beyond the 0.5 m the thesis requires).
    pub max_horizontal: f64,
    /// Largest vertical translation searched, m (0: plan only).
    pub max_vertical: f64,
    /// Translations shorter than this are left to matching, whose windows cover them, m.
    pub min_shift: f64,
    /// Samples per element (spread over its surfaces by area).
    pub samples: usize,
}

impl Default for LocateOptions {
    fn default() -> Self {
        LocateOptions {
            max_horizontal: 0.8,
            // A storey above one built taller stands raised as a whole: its walls reach where
            // the design put its beams, and a recessed wall face 1 cm from a beam's design
            // plane would take the beam's place. Elements that grew (a column 15 cm taller on
            // an unchanged floor) score the same raised or not, and stay.
            max_vertical: 0.4,
            min_shift: 0.12,
            samples: 400,
        }
    }
}

/// One element's translation and the evidence for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementShift {
    /// Design → built translation of the element (zero when it stands where designed).
    pub shift: Vector3<f64>,
    /// Share of the element's samples seen at the design position.
    pub support_at_design: f64,
    /// Share seen at the shifted position.
    pub support_shifted: f64,
}

/// Finds each element's translation (indexed by element; elements without surfaces get zero).
pub fn locate_elements(
    surfaces: &[Surface],
    cloud: &PointCloud,
    elements: usize,
    opts: &LocateOptions,
) -> Vec<ElementShift> {
    let zero = ElementShift {
        shift: Vector3::zeros(),
        support_at_design: 0.0,
        support_shifted: 0.0,
    };
    if cloud.is_empty() {
        return vec![zero; elements];
    }
    let coarse = Occupancy::new(cloud, 0.12);
    let fine = Occupancy::new(cloud, 0.025);
    let mut per: Vec<Vec<&Surface>> = vec![Vec::new(); elements];
    for s in surfaces {
        if let Some(v) = per.get_mut(s.element) {
            v.push(s);
        }
    }
    let design = DesignFaces::new(surfaces, DESIGN_INDEX_CELL);
    let shifts = per
        .par_iter()
        .enumerate()
        .map(|(e, ss)| locate_element(e, ss, &coarse, &fine, &design, opts).unwrap_or(zero))
        .collect::<Vec<_>>();
    with_floors_under(&per, cloud, shifts, opts)
}

/// The search reach for a move of `r`: `r` in plan, at most `max_vertical` in height.
fn reach(r: f64, opts: &LocateOptions) -> [f64; 3] {
    [r, r, r.min(opts.max_vertical)]
}

/// `r` along the pinned axes, zero along the others.
fn free(pinned: &[bool; 3], r: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|k| if pinned[k] { r[k] } else { 0.0 })
}

/// Element `e`'s translation from its surfaces `ss`; `None` when they give too few samples.
fn locate_element(
    e: usize,
    ss: &[&Surface],
    coarse: &Occupancy,
    fine: &Occupancy,
    design: &DesignFaces<'_>,
    opts: &LocateOptions,
) -> Option<ElementShift> {
    let samples = element_samples(ss, opts.samples);
    if samples.len() < 8 {
        return None;
    }
    let total = samples.len() as f64;
    // The best fit within the reach of matching: a face 6 cm off scores nothing at
    // the design position and nothing 2 cm nearer, so search that box on a grid first.
    let near = grid_best(
        fine,
        &samples,
        Vector3::zeros(),
        [opts.min_shift, opts.min_shift],
        0.02,
    );
    let (t0, s0) = refine(fine, &samples, near, 0.02, reach(opts.min_shift, opts));
    let mut out = ElementShift {
        shift: Vector3::zeros(),
        support_at_design: s0 as f64 / total,
        support_shifted: s0 as f64 / total,
    };
    // Seen well where designed: nothing to search for.
    if s0 as f64 >= 0.6 * total {
        return Some(out);
    }
    // Directions the element's faces do not pin stay at the design's: a beam has no
    // visible faces across its length (its ends sit on columns), so whatever slide
    // along it scores best is the neighbours' doing, not the beam's. The search runs
    // along pinned directions only, so that slides cannot crowd out the candidates.
    let pinned: [bool; 3] = [0, 1, 2]
        .map(|k| samples.iter().map(|(_, n)| axis_share(n, k)).sum::<f64>() / total >= 0.05);
    let refined = refined_candidates(coarse, fine, &samples, &pinned, opts);
    // Near-ties go to the shortest move: a beam that grew at one end fits shifted
    // along its length almost as well as in place.
    let top = refined.iter().map(|r| r.1).max().unwrap_or(0);
    let best = refined
        .iter()
        .filter(|r| r.1 as f64 >= 0.95 * top as f64)
        .min_by(|a, b| a.0.norm().total_cmp(&b.0.norm()))
        .copied();
    if let Some((t, _)) = best {
        let t = without_unneeded(fine, &samples, t, &t0, &pinned);
        let s = score(fine, &samples, &t);
        let fit = Fit {
            element: e,
            design,
            fine,
            surfaces: ss,
            samples: &samples,
            total,
            t0,
            s0,
        };
        let moved = Vector3::from_fn(|k, _| if pinned[k] { t[k] - t0[k] } else { 0.0 });
        if fit.clearly_moved(&t, s, top) && moved.norm() >= opts.min_shift {
            out.shift = t;
            out.support_shifted = s as f64 / total;
        }
    }
    Some(out)
}

/// The best few places on the coarse grid within the search reach, each refined on the fine
/// grid, with their scores.
fn refined_candidates(
    coarse: &Occupancy,
    fine: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    pinned: &[bool; 3],
    opts: &LocateOptions,
) -> Vec<(Vector3<f64>, usize)> {
    // The coarse grid scores a thinned sample set; refinement uses all of it.
    let stride = (samples.len() / 150).max(1);
    let thin: Vec<_> = samples.iter().step_by(stride).copied().collect();
    let coarse_reach = free(
        pinned,
        [opts.max_horizontal, opts.max_horizontal, opts.max_vertical],
    );
    coarse_candidates(coarse, &thin, coarse_reach)
        .into_iter()
        .map(|c| {
            // The fine grid is flat a cell off a face, and the true place may lie
            // a coarse step from a candidate (its neighbours are suppressed):
            // search that box in plan, then in height, before descending.
            let r = free(pinned, reach(0.12, opts));
            let c = grid_best(fine, samples, c, [r[0], r[1]], 0.02);
            let c = line_best(fine, samples, c, 2, r[2], 0.02);
            refine(fine, samples, c, 0.02, r)
        })
        .collect()
}

/// `t` with the pinned components the score does not need (a column's height) set back to
/// those of `t0`.
fn without_unneeded(
    fine: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    mut t: Vector3<f64>,
    t0: &Vector3<f64>,
    pinned: &[bool; 3],
) -> Vector3<f64> {
    let s = score(fine, samples, &t);
    // Of the rest, components the score does not need (a column's height).
    for k in (0..3).filter(|&k| pinned[k]) {
        let mut c = t;
        c[k] = t0[k];
        if score(fine, samples, &c) as f64 >= 0.97 * s as f64 {
            t = c;
        }
    }
    t
}

/// An element's samples and its best place within the reach of matching.
struct Fit<'a> {
    element: usize,
    /// Every design face, to discount the hits its neighbours explain where designed.
    design: &'a DesignFaces<'a>,
    fine: &'a Occupancy,
    surfaces: &'a [&'a Surface],
    samples: &'a [(Point3<f64>, [i8; 3])],
    total: f64,
    /// The best place near the design position, and its score.
    t0: Vector3<f64>,
    s0: usize,
}

impl Fit<'_> {
    /// True when the evidence clearly prefers `t` (score `s`; `top` the best candidate's) over
    /// the place near the design position.
    fn clearly_moved(&self, t: &Vector3<f64>, s: usize, top: usize) -> bool {
        let (fine, samples, total, t0, s0) =
            (self.fine, self.samples, self.total, &self.t0, self.s0);
        // A clear preference only: clearly more of the element seen, and a fair share
        // of it; a tie (a wall that grew at one end) keeps the design position.
        // Only elements essentially absent where designed move: one seen there in part
        // (raised with a taller storey, occluded) is measured in place, where its
        // grown sides show, and a partial fit elsewhere proves nothing.
        // Hits that one place shows only by laying a face on another face's built
        // plane (normals carry no sign) prove nothing for it: a wall moved twice its
        // thickness, slid one thickness, half-fits in place; a slab lifted by its
        // thickness lays its underside on the floor. Each place is judged by the hits
        // the other cannot claim so.
        // Nor do hits on a neighbour's face where the design has it: "nothing moved" already
        // explains them (a column slid onto the wall face beside it, a slab onto the next).
        let or = |a: Vec<bool>, b: Vec<bool>| a.iter().zip(&b).map(|(x, y)| *x || *y).collect();
        let claimed0: Vec<bool> = or(
            explained(fine, self.surfaces, samples, t0, t),
            self.design.others_explain(fine, self.element, samples, t0),
        );
        let claimed: Vec<bool> = or(
            explained(fine, self.surfaces, samples, t, t0),
            self.design.others_explain(fine, self.element, samples, t),
        );
        let count = |m: &[bool]| m.iter().filter(|&&c| c).count();
        let own0 = s0 - count(&claimed0);
        let own = s - count(&claimed);
        let absent = (own0 as f64) < 0.25 * total
            && own as f64 >= 1.5 * own0 as f64 + 8.0
            && own as f64 >= 0.15 * total;
        // Or absent as far as the faces that can tell: a column moved along the wall
        // it stands in keeps its faces parallel to the move on the wall's planes, so
        // only the faces across the move (its 5 cm strips) show where it went. Moved
        // by its own width, its strips at the design place lie on its built strips
        // facing the other way: those hits, too, count for neither place.
        let across = own as f64 >= 1.5 * own0 as f64 + 8.0
            && absent_across(fine, samples, (t0, &claimed0), (t, &claimed));
        (absent || across)
            && s as f64 >= 0.95 * top as f64
            && s as f64 >= 0.15 * total
            && (s0 as f64) < 0.95 * top as f64
    }
}

#[cfg(test)]
mod tests;
