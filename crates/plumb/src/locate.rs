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

use crate::cloud::PointCloud;
use crate::design::Surface;
use crate::geom::{faces_down, faces_up, is_level, polygon_distance, Point3, Vector3};
use crate::spatial::{quantise, CellGrid, Occupancy};
use rayon::prelude::*;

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

/// Samples of one element's surfaces: positions and quantised normals.
fn element_samples(surfaces: &[&Surface], budget: usize) -> Vec<(Point3<f64>, [i8; 3])> {
    let area: f64 = surfaces.iter().map(|s| s.area).sum();
    if area.is_nan() || area <= 0.0 {
        return Vec::new();
    }
    // Every face gets a few samples: narrow faces are the ones that fix the element in plan.
    let spacing = (area / budget as f64).sqrt().clamp(0.02, 0.5);
    let mut out = Vec::new();
    for s in surfaces {
        let target = crate::register::sample_surfaces(std::slice::from_ref(*s), spacing);
        let target = if target.len() < 8 {
            crate::register::sample_surfaces(std::slice::from_ref(*s), spacing / 3.0)
        } else {
            target
        };
        let n = quantise(&s.frame.normal.into_inner());
        out.extend(target.points.into_iter().map(|p| (p, n)));
    }
    out
}

fn score(occ: &Occupancy, samples: &[(Point3<f64>, [i8; 3])], t: &Vector3<f64>) -> usize {
    samples.iter().filter(|(p, n)| occ.hit(&(p + t), n)).count()
}

/// Greedy coordinate descent on the fine grid from `t`, steps `step` then `step / 2`.
fn refine(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    mut t: Vector3<f64>,
    step: f64,
    reach: [f64; 3],
) -> (Vector3<f64>, usize) {
    let start = t;
    let mut best = score(occ, samples, &t);
    for h in [step, step / 2.0] {
        loop {
            let mut improved = false;
            for k in 0..3 {
                for sgn in [-1.0, 1.0] {
                    let mut c = t;
                    c[k] += sgn * h;
                    if (c[k] - start[k]).abs() > reach[k] {
                        continue;
                    }
                    let sc = score(occ, samples, &c);
                    if sc > best {
                        best = sc;
                        t = c;
                        improved = true;
                    }
                }
            }
            if !improved {
                break;
            }
        }
    }
    (t, best)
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
    let reach = |r: f64| [r, r, r.min(opts.max_vertical)];
    let shifts = per
        .par_iter()
        .map(|ss| {
            let samples = element_samples(ss, opts.samples);
            if samples.len() < 8 {
                return zero;
            }
            let total = samples.len() as f64;
            // The best fit within the reach of matching: a face 6 cm off scores nothing at
            // the design position and nothing 2 cm nearer, so search that box on a grid first.
            let near = grid_best(
                &fine,
                &samples,
                Vector3::zeros(),
                [opts.min_shift, opts.min_shift],
                0.02,
            );
            let (t0, s0) = refine(&fine, &samples, near, 0.02, reach(opts.min_shift));
            let mut out = ElementShift {
                shift: Vector3::zeros(),
                support_at_design: s0 as f64 / total,
                support_shifted: s0 as f64 / total,
            };
            // Seen well where designed: nothing to search for.
            if s0 as f64 >= 0.6 * total {
                return out;
            }
            // Directions the element's faces do not pin stay at the design's: a beam has no
            // visible faces across its length (its ends sit on columns), so whatever slide
            // along it scores best is the neighbours' doing, not the beam's. The search runs
            // along pinned directions only, so that slides cannot crowd out the candidates.
            let pinned: [bool; 3] = [0, 1, 2].map(|k| {
                samples.iter().map(|(_, n)| axis_share(n, k)).sum::<f64>() / total >= 0.05
            });
            let free = |r: [f64; 3]| [0, 1, 2].map(|k| if pinned[k] { r[k] } else { 0.0 });
            // The coarse grid scores a thinned sample set; refinement uses all of it.
            let stride = (samples.len() / 150).max(1);
            let thin: Vec<_> = samples.iter().step_by(stride).copied().collect();
            let coarse_reach = free([opts.max_horizontal, opts.max_horizontal, opts.max_vertical]);
            let refined: Vec<(Vector3<f64>, usize)> =
                coarse_candidates(&coarse, &thin, coarse_reach)
                    .into_iter()
                    .map(|c| {
                        // The fine grid is flat a cell off a face, and the true place may lie
                        // a coarse step from a candidate (its neighbours are suppressed):
                        // search that box in plan before descending.
                        let [rx, ry, _] = free([0.12, 0.12, 0.0]);
                        let c = grid_best(&fine, &samples, c, [rx, ry], 0.02);
                        refine(&fine, &samples, c, 0.02, free(reach(0.12)))
                    })
                    .collect();
            // Near-ties go to the shortest move: a beam that grew at one end fits shifted
            // along its length almost as well as in place.
            let top = refined.iter().map(|r| r.1).max().unwrap_or(0);
            let best = refined
                .iter()
                .filter(|r| r.1 as f64 >= 0.95 * top as f64)
                .min_by(|a, b| a.0.norm().total_cmp(&b.0.norm()))
                .copied();
            if let Some((mut t, _)) = best {
                let s = score(&fine, &samples, &t);
                // Of the rest, components the score does not need (a column's height).
                for k in (0..3).filter(|&k| pinned[k]) {
                    let mut c = t;
                    c[k] = t0[k];
                    if score(&fine, &samples, &c) as f64 >= 0.97 * s as f64 {
                        t = c;
                    }
                }
                let s = score(&fine, &samples, &t);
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
                let claimed0 = explained(&fine, ss, &samples, &t0, &t);
                let claimed = explained(&fine, ss, &samples, &t, &t0);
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
                    && absent_across(&fine, &samples, (&t0, &claimed0), (&t, &claimed));
                let clear = (absent || across)
                    && s as f64 >= 0.95 * top as f64
                    && s as f64 >= 0.15 * total
                    && (s0 as f64) < 0.95 * top as f64;
                let moved = Vector3::from_fn(|k, _| if pinned[k] { t[k] - t0[k] } else { 0.0 });
                if clear && moved.norm() >= opts.min_shift {
                    out.shift = t;
                    out.support_shifted = s as f64 / total;
                }
            }
            out
        })
        .collect::<Vec<_>>();
    with_floors_under(&per, cloud, shifts, opts)
}

/// Elements whose faces do not pin their height (a column or wall has vertical faces only;
/// its top is hidden or unseen) stand on the floor under their foot: on a storey above one
/// built taller they stand as raised as that floor. Located in place instead, a column that is
/// also taller reaches above its design outline by both amounts, and its top is handed to the
/// raised beams beside it. The floor's height is read off the scan's up-facing points around
/// the foot, where the design has another element's up-facing face.
fn with_floors_under(
    per: &[Vec<&Surface>],
    cloud: &PointCloud,
    mut shifts: Vec<ElementShift>,
    opts: &LocateOptions,
) -> Vec<ElementShift> {
    const TOUCH: f64 = 0.02;
    const CELL: f64 = 0.25;
    const BIN: f64 = 0.01;
    if cloud.normals.len() != cloud.len() || opts.max_vertical <= 0.0 {
        return shifts;
    }
    let mut floor: CellGrid<2, Vec<Point3<f64>>> = CellGrid::new(CELL);
    for (p, n) in cloud.positions.iter().zip(&cloud.normals) {
        if faces_up(n) {
            floor.push([p.x, p.y], *p);
        }
    }
    for (e, ss) in per.iter().enumerate() {
        let area: f64 = ss.iter().map(|s| s.area).sum();
        let up: f64 = ss.iter().map(|s| s.area * s.frame.normal.z.powi(2)).sum();
        if !(area > 0.0 && up < 0.05 * area) || shifts.get(e).is_none_or(|sh| sh.shift.z != 0.0) {
            continue;
        }
        let pts: Vec<Point3<f64>> = ss
            .iter()
            .flat_map(|s| s.rings.iter().flatten().map(|q| s.frame.to_3d(q)))
            .collect();
        let z0 = pts.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
        let foot: Vec<Point3<f64>> = pts.into_iter().filter(|p| p.z <= z0 + TOUCH).collect();
        let supports: Vec<&Surface> = per
            .iter()
            .enumerate()
            .filter(|(o, _)| *o != e)
            .flat_map(|(_, os)| os.iter().copied())
            .filter(|s| {
                faces_up(&s.frame.normal)
                    && (s.frame.origin.z - z0).abs() <= TOUCH
                    && foot.iter().any(|p| {
                        crate::geom::polygon_distance(&s.rings, &s.frame.to_2d(p)) <= TOUCH
                    })
            })
            .collect();
        if supports.is_empty() {
            continue;
        }
        // Only points over the floor it stands on: the ground outside a corner column is
        // no floor of its.
        let over_support = |x: f64, y: f64| {
            supports.iter().any(|s| {
                let q = s.frame.to_2d(&Point3::new(x, y, s.frame.origin.z));
                crate::geom::polygon_distance(&s.rings, &q) <= TOUCH
            })
        };
        // Up-facing points within a cell or two of the foot, within the vertical reach.
        let (mut lo, mut hi) = ([i64::MAX; 2], [i64::MIN; 2]);
        for p in &foot {
            let k = floor.key([p.x, p.y]);
            for a in 0..2 {
                lo[a] = lo[a].min(k[a] - 1);
                hi[a] = hi[a].max(k[a] + 1);
            }
        }
        let nb = (2.0 * opts.max_vertical / BIN).ceil() as usize + 1;
        let mut hist = vec![0usize; nb];
        for (_, pts) in floor.block(lo, hi) {
            for p in pts {
                let h = p.z - z0 + opts.max_vertical;
                if (0.0..2.0 * opts.max_vertical).contains(&h) && over_support(p.x, p.y) {
                    hist[((h / BIN) as usize).min(nb - 1)] += 1;
                }
            }
        }
        let score = |b: usize| {
            hist[b.saturating_sub(1)..(b + 2).min(nb)]
                .iter()
                .sum::<usize>()
        };
        if (0..nb).map(score).max().unwrap_or(0) < 20 {
            continue;
        }
        // A floor that is a slab's top comes with the slab's underside one thickness lower
        // (the ceiling of the storey below, whose normals need not point down): the pair
        // is scored together, so neither that ceiling nor a low box top passes for the floor.
        let thickness = supports
            .iter()
            .filter_map(|s| {
                per.get(s.element)?
                    .iter()
                    .filter(|d| faces_down(&d.frame.normal) && d.frame.origin.z < z0 - TOUCH)
                    .map(|d| z0 - d.frame.origin.z)
                    .min_by(f64::total_cmp)
            })
            .min_by(f64::total_cmp);
        let below = thickness.map(|t| (t / BIN).round() as usize);
        let pair = |b: usize| score(b) + below.and_then(|k| b.checked_sub(k)).map_or(0, score);
        // The best pair, the nearest the design floor among ties.
        let Some(best) = (0..nb).max_by_key(|&b| (pair(b), std::cmp::Reverse(b.abs_diff(nb / 2))))
        else {
            continue;
        };
        let dz = (best as f64 + 0.5) * BIN - opts.max_vertical;
        // Within a couple of bins of the design floor: standing where designed.
        if dz.abs() > 2.0 * BIN {
            shifts[e].shift.z = dz;
        }
    }
    shifts
}

/// Which samples seen at `from` land on another parallel face of the same element placed at
/// `to` (within a cell of its plane and outline). Only another face: on its own face the
/// overlap is what an element that grew shows in place and moved alike.
fn explained(
    occ: &Occupancy,
    surfaces: &[&Surface],
    samples: &[(Point3<f64>, [i8; 3])],
    from: &Vector3<f64>,
    to: &Vector3<f64>,
) -> Vec<bool> {
    let tol = occ.cell();
    samples
        .iter()
        .map(|(p, n)| {
            let q = p + from;
            let qn = Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64);
            let l = qn.norm();
            let local = q - to;
            l > 0.0
                && occ.hit(&q, n)
                && surfaces.iter().any(|s| {
                    (s.frame.normal.dot(&qn) / l).abs() >= 0.9
                        && s.frame.height(p).abs() > tol
                        && s.frame.height(&local).abs() <= tol
                        && polygon_distance(&s.rings, &s.frame.to_2d(&local)) <= tol
                })
        })
        .collect()
}

/// True when the samples on faces across the move `from → to` (weighted by the square of
/// their normal's share along it) are mostly unseen at `from` and mostly seen at `to`. Each
/// place comes with the samples whose hits there the other place explains, which count for
/// neither.
fn absent_across(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    (from, claimed_from): (&Vector3<f64>, &[bool]),
    (to, claimed_to): (&Vector3<f64>, &[bool]),
) -> bool {
    let d = to - from;
    let len = d.norm();
    if len.is_nan() || len <= 0.0 {
        return false;
    }
    let d = d / len;
    let (mut total, mut at_from, mut at_to) = (0.0, 0.0, 0.0);
    for (i, (p, n)) in samples.iter().enumerate() {
        let c = share_along(n, &d);
        total += c;
        if !claimed_from.get(i).copied().unwrap_or(false) && occ.hit(&(p + from), n) {
            at_from += c;
        }
        if !claimed_to.get(i).copied().unwrap_or(false) && occ.hit(&(p + to), n) {
            at_to += c;
        }
    }
    total >= 8.0 && at_to >= 0.2 * total && at_from <= 0.25 * at_to
}

/// The best translation on a plan grid of `step` within `reach` (along x and y) of `centre`
/// (the one nearest `centre` among ties).
fn grid_best(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    centre: Vector3<f64>,
    reach: [f64; 2],
    step: f64,
) -> Vector3<f64> {
    let n = reach.map(|r| (r / step).round() as i64);
    let mut best = (score(occ, samples, &centre), centre);
    for i in -n[0]..=n[0] {
        for j in -n[1]..=n[1] {
            let t = centre + Vector3::new(i as f64, j as f64, 0.0) * step;
            let sc = score(occ, samples, &t);
            if sc > best.0 || (sc == best.0 && (t - centre).norm() < (best.1 - centre).norm()) {
                best = (sc, t);
            }
        }
    }
    best.1
}

/// Squared share of a quantised normal along axis `k` (1 for a face facing along it).
fn axis_share(n: &[i8; 3], k: usize) -> f64 {
    share_along(n, &Vector3::ith(k, 1.0))
}

/// Squared share of a quantised normal along the unit direction `d` (0 for no normal).
fn share_along(n: &[i8; 3], d: &Vector3<f64>) -> f64 {
    let l2: i32 = n.iter().map(|&x| x as i32 * x as i32).sum();
    if l2 == 0 {
        return 0.0;
    }
    (n[0] as f64 * d.x + n[1] as f64 * d.y + n[2] as f64 * d.z).powi(2) / l2 as f64
}

/// The best few translations on the coarse grid within `reach` (per axis) of the design
/// position (distinct by at least two steps).
fn coarse_candidates(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    reach: [f64; 3],
) -> Vec<Vector3<f64>> {
    const STEP: f64 = 0.08;
    let n = reach.map(|r| (r / STEP).round() as i64);
    let mut scored: Vec<(usize, Vector3<f64>)> = Vec::new();
    for i in -n[0]..=n[0] {
        for j in -n[1]..=n[1] {
            for k in -n[2]..=n[2] {
                let t = Vector3::new(i as f64, j as f64, k as f64) * STEP;
                scored.push((score(occ, samples, &t), t));
            }
        }
    }
    scored.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.norm().total_cmp(&b.1.norm())));
    let mut out: Vec<Vector3<f64>> = Vec::new();
    for (_, t) in scored {
        if out.iter().all(|o| (o - t).amax() >= 2.0 * STEP - 1e-9) {
            out.push(t);
            if out.len() == 16 {
                break;
            }
        }
    }
    out
}

/// The surfaces moved with their elements (frames and centroids translated; polygons, which
/// live in the frame, unchanged); a slab's level face that a moved element stands on, with
/// nothing bounding it on the far side, follows that element (a ledge outside a moved wall).
pub fn displaced(surfaces: &[Surface], shifts: &[ElementShift]) -> Vec<Surface> {
    surfaces
        .iter()
        .zip(surface_moves(surfaces, shifts))
        .map(|(s, m)| {
            let mut d = s.clone();
            d.frame.origin += m;
            d.centroid += m;
            d
        })
        .collect()
}

/// Each surface's translation: its element's, except that a level face of an element that
/// stayed in plan (a slab that grew) follows an element standing on one of its edges, across
/// that edge, when nothing else bounds it on the far side. The slab's ledge outside an end
/// wall that moved with its bay lies outside the moved wall, not under the floor the wall
/// left; a floor, bounded by walls on both sides, grows instead.
fn surface_moves(surfaces: &[Surface], shifts: &[ElementShift]) -> Vec<Vector3<f64>> {
    const ON: f64 = 0.01;
    let shift_of = |e: usize| shifts.get(e).map_or_else(Vector3::zeros, |s| s.shift);
    let in_plan = |e: usize| shift_of(e).xy().norm() > 0.0;
    // Nothing moved in plan (the usual check): every face is where its element is.
    if !shifts.iter().any(|s| s.shift.xy().norm() > 0.0) {
        return surfaces.iter().map(|s| shift_of(s.element)).collect();
    }
    let upright: Vec<&Surface> = surfaces
        .iter()
        .filter(|f| f.frame.normal.z.abs() < 0.2)
        .collect();
    surfaces
        .iter()
        .map(|s| {
            let own = shift_of(s.element);
            if in_plan(s.element) || !is_level(&s.frame.normal) {
                return own;
            }
            let Some(ring) = s.rings.first() else {
                return own;
            };
            let edges: Vec<(Point3<f64>, Point3<f64>)> = (0..ring.len())
                .map(|k| {
                    (
                        s.frame.to_3d(&ring[k]),
                        s.frame.to_3d(&ring[(k + 1) % ring.len()]),
                    )
                })
                .collect();
            let stands_on = |f: &Surface| {
                f.element != s.element
                    && edges.iter().any(|(p0, p1)| {
                        f.frame.height(p0).abs() <= ON
                            && f.frame.height(p1).abs() <= ON
                            && polygon_distance(&f.rings, &f.frame.to_2d(&nalgebra::center(p0, p1)))
                                <= ON
                    })
            };
            // Only faces that a moved element stands on can follow one.
            if !upright.iter().any(|f| in_plan(f.element) && stands_on(f)) {
                return own;
            }
            // Upright faces of other elements standing on an edge of this face.
            let touching: Vec<&Surface> =
                upright.iter().copied().filter(|f| stands_on(f)).collect();
            let mut m = own;
            let mut done: Vec<Vector3<f64>> = Vec::new();
            for f in &touching {
                let axis = f.frame.normal.into_inner();
                if done.iter().any(|d| d.dot(&axis).abs() > 0.9) {
                    continue;
                }
                done.push(axis);
                let group: Vec<&&Surface> = touching
                    .iter()
                    .filter(|g| g.frame.normal.dot(&axis).abs() > 0.9)
                    .collect();
                // Faces on two planes across this direction bound the face on both sides.
                let at = |g: &Surface| g.frame.origin.coords.dot(&axis);
                if group.iter().any(|g| (at(g) - at(f)).abs() > 2.0 * ON) {
                    continue;
                }
                let along: Vec<f64> = group
                    .iter()
                    .map(|g| shift_of(g.element).dot(&axis))
                    .collect();
                if along.iter().all(|a| (a - along[0]).abs() <= 2.0 * ON) {
                    m += axis * along[0];
                }
            }
            m
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::surfaces::tests::box_mesh;
    use crate::design::Design;

    /// The surfaces of one box element standing on nothing, and a cloud of it built `at` off.
    fn box_built_at(lo: [f64; 3], hi: [f64; 3], at: Vector3<f64>) -> (Vec<Surface>, PointCloud) {
        let design = Design::from_mesh(&box_mesh("e", lo, hi));
        let surfaces = crate::design::surfaces::visible_surfaces(&design, &Default::default());
        let moved = displaced(
            &surfaces,
            &[ElementShift {
                shift: at,
                support_at_design: 0.0,
                support_shifted: 0.0,
            }],
        );
        (surfaces, sampled(&moved))
    }

    /// A 0.3 m column standing on nothing, sampled as a cloud at `at`.
    fn column_cloud(at: Vector3<f64>) -> (Vec<Surface>, PointCloud) {
        box_built_at([0.0, 0.0, 0.0], [0.3, 0.3, 3.0], at)
    }

    #[test]
    fn a_column_built_55cm_off_is_found_there() {
        let at = Vector3::new(0.55, -0.21, 0.0);
        let (surfaces, cloud) = column_cloud(at);
        let shifts = locate_elements(&surfaces, &cloud, 1, &LocateOptions::default());
        assert!(
            (shifts[0].shift - at).norm() < 0.03,
            "found {:?}",
            shifts[0].shift
        );
        assert!(shifts[0].support_shifted > 0.8 && shifts[0].support_at_design < 0.2);
    }

    /// A column (x 0-0.3) standing in a 20 cm wall along y that it overlaps by 5 cm each side,
    /// with the column at `y0`; surfaces of the design and a cloud of the build with the
    /// column at `built_y0`.
    fn column_in_wall(y0: f64, built_y0: f64) -> (Vec<Surface>, PointCloud) {
        use crate::design::surfaces::tests::{box_mesh, design_of};
        let layout = |y: f64| {
            design_of(&[
                box_mesh("c", [0.0, y, 0.0], [0.3, y + 0.3, 3.0]),
                box_mesh("w", [0.05, -3.0, 0.0], [0.25, 6.0, 3.0]),
            ])
        };
        let opts = Default::default();
        let surfaces = crate::design::surfaces::visible_surfaces(&layout(y0), &opts);
        let built = crate::design::surfaces::visible_surfaces(&layout(built_y0), &opts);
        (surfaces, sampled(&built))
    }

    /// A noiseless 2 cm sample of built surfaces, with their normals.
    fn sampled(built: &[Surface]) -> PointCloud {
        let t = crate::register::sample_surfaces(built, 0.02);
        PointCloud {
            frame: Default::default(),
            normals: t.normals.iter().map(|n| n.into_inner()).collect(),
            positions: t.points,
        }
    }

    #[test]
    fn a_column_built_30cm_along_its_wall_is_found_there() {
        // Its big faces lie on planes the wall keeps either way; only the strips across the
        // move show where it stands.
        let (surfaces, cloud) = column_in_wall(1.0, 1.3);
        let shifts = locate_elements(&surfaces, &cloud, 2, &LocateOptions::default());
        assert!(
            (shifts[0].shift - Vector3::new(0.0, 0.3, 0.0)).norm() < 0.03,
            "found {:?}",
            shifts[0].shift
        );
        assert_eq!(shifts[1].shift, Vector3::zeros(), "the wall stays");
        let (surfaces, cloud) = column_in_wall(1.0, 1.0);
        let shifts = locate_elements(&surfaces, &cloud, 2, &LocateOptions::default());
        assert_eq!(shifts[0].shift, Vector3::zeros());
    }

    #[test]
    fn a_column_built_its_own_width_along_its_wall_is_found_there() {
        // Moved 0.3 m, its width, its design strips on one side lie on its built strips on
        // the other: hits that only say where the built strips are. A scan's 3 mm noise.
        use rand::{rngs::SmallRng, Rng, SeedableRng};
        let mut rng = SmallRng::seed_from_u64(3);
        for (y0, dy) in [(1.0, 0.3), (1.013, 0.3), (0.991, -0.3)] {
            let (surfaces, mut cloud) = column_in_wall(y0, y0 + dy);
            for (p, n) in cloud.positions.iter_mut().zip(&cloud.normals) {
                *p += n * rng.random_range(-0.003..0.003);
            }
            let shifts = locate_elements(&surfaces, &cloud, 2, &LocateOptions::default());
            assert!(
                (shifts[0].shift - Vector3::new(0.0, dy, 0.0)).norm() < 0.03,
                "at {y0} found {:?}",
                shifts[0]
            );
            assert_eq!(shifts[1].shift, Vector3::zeros(), "the wall stays");
        }
    }

    #[test]
    fn a_beam_on_a_taller_storey_is_found_raised() {
        let mesh = box_mesh("b1", [0.0, 0.0, 2.6], [4.0, 0.3, 3.0]);
        let surfaces = crate::design::surfaces::visible_surfaces(
            &Design::from_mesh(&mesh),
            &Default::default(),
        );
        let up = Vector3::new(0.0, 0.0, 0.15);
        let moved = displaced(
            &surfaces,
            &[ElementShift {
                shift: up,
                support_at_design: 0.0,
                support_shifted: 0.0,
            }],
        );
        let shifts = locate_elements(&surfaces, &sampled(&moved), 1, &LocateOptions::default());
        assert!(
            (shifts[0].shift - up).norm() < 0.03,
            "found {:?}",
            shifts[0].shift
        );
    }

    #[test]
    fn a_column_rises_with_the_slab_it_stands_on() {
        // A storey above one built 15 cm taller: its slab stands 15 cm higher, and its
        // column, 15 cm taller as well, reaches 30 cm above its design top.
        use crate::design::surfaces::tests::design_of;
        let layout = |dz: f64, grown: f64| {
            design_of(&[
                box_mesh("s", [0.0, 0.0, 3.0 + dz], [3.0, 3.0, 3.2 + dz]),
                box_mesh("c", [1.0, 1.0, 3.2 + dz], [1.3, 1.3, 6.2 + dz + grown]),
            ])
        };
        let opts = Default::default();
        let surfaces = crate::design::surfaces::visible_surfaces(&layout(0.0, 0.0), &opts);
        let built = crate::design::surfaces::visible_surfaces(&layout(0.15, 0.15), &opts);
        let shifts = locate_elements(&surfaces, &sampled(&built), 2, &LocateOptions::default());
        assert!(
            (shifts[0].shift.z - 0.15).abs() < 0.03,
            "slab {:?}",
            shifts[0]
        );
        assert!(
            (shifts[1].shift.z - 0.15).abs() < 0.03,
            "column {:?}",
            shifts[1]
        );
    }

    /// Asserts that a free-standing wall along x, `thick` thick, with its near face at
    /// y = `y0`, is located `dy` farther along y, where it was built.
    fn assert_wall_found(y0: f64, thick: f64, dy: f64) {
        let at = Vector3::new(0.0, dy, 0.0);
        let (surfaces, cloud) = box_built_at([0.0, y0, 0.0], [5.0, y0 + thick, 2.6], at);
        let found = locate_elements(&surfaces, &cloud, 1, &LocateOptions::default())[0].shift;
        assert!((found - at).norm() < 0.03, "found {found:?}");
    }

    #[test]
    fn a_wall_moved_twice_its_thickness_is_found_there() {
        // Slid one thickness, either face lies on the other's built plane: half the wall fits
        // near its design position, all of it where it was built.
        assert_wall_found(0.0, 0.12, 0.24);
    }

    #[test]
    fn a_wall_moved_between_coarse_steps_is_found_there() {
        // On the 12 cm coarse grid 0.24 and 0.32 score alike here, and 0.24, the shorter,
        // suppresses its neighbour; the fine grid is flat 6 cm off a face, so descent alone
        // from 0.24 finds nothing.
        assert_wall_found(3.245, 0.15, 0.30);
    }

    #[test]
    fn a_ledge_follows_the_wall_that_moved_and_a_floor_does_not() {
        use crate::design::surfaces::tests::{box_mesh, design_of};
        let design = design_of(&[
            box_mesh("s", [0.0, 0.0, -0.2], [5.0, 3.0, 0.0]),
            box_mesh("ww", [0.05, 0.0, 0.0], [0.25, 3.0, 2.6]),
            box_mesh("we", [4.75, 0.0, 0.0], [4.95, 3.0, 2.6]),
        ]);
        let surfaces = crate::design::surfaces::visible_surfaces(&design, &Default::default());
        let stay = ElementShift {
            shift: Vector3::zeros(),
            support_at_design: 0.5,
            support_shifted: 0.5,
        };
        let moved = ElementShift {
            shift: Vector3::new(0.5, 0.0, 0.0),
            ..stay
        };
        let located = displaced(&surfaces, &[stay, stay, moved]);
        let mut seen = [0; 3];
        for (s, l) in surfaces.iter().zip(&located) {
            if s.element != 0 || !faces_up(&s.frame.normal) {
                continue;
            }
            let dx = l.frame.origin.x - s.frame.origin.x;
            let [[x0, x1], _] = [0, 1].map(|k| {
                let v: Vec<f64> = s.rings[0].iter().map(|q| s.frame.to_3d(q)[k]).collect();
                [
                    v.iter().copied().fold(f64::MAX, f64::min),
                    v.iter().copied().fold(f64::MIN, f64::max),
                ]
            });
            if x0 > 4.9 {
                assert!((dx - 0.5).abs() < 1e-9, "east ledge {x0}-{x1} moved {dx}");
                seen[0] += 1;
            } else if x1 < 0.1 {
                assert_eq!(dx, 0.0, "west ledge");
                seen[1] += 1;
            } else {
                assert_eq!(dx, 0.0, "floor {x0}-{x1}");
                seen[2] += 1;
            }
        }
        assert_eq!(seen, [1, 1, 1], "ledges and floor as separate faces");
    }

    #[test]
    fn a_column_where_designed_stays() {
        let (surfaces, cloud) = column_cloud(Vector3::new(0.03, 0.0, 0.0));
        let shifts = locate_elements(&surfaces, &cloud, 1, &LocateOptions::default());
        assert_eq!(shifts[0].shift, Vector3::zeros());
    }
}
