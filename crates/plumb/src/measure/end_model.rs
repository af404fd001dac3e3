//! The design side of every end: the end bands, flush seams and bounding surfaces of each side
//! of each surface, worked out from the design alone before any point is looked at.

use crate::design::Surface;
use crate::geom::{point_in_ring, point_in_surface, segment_distance, Point2, Point3};

/// What the design says about one end of one side of a surface.
#[derive(Debug, Clone, Default)]
pub(super) struct EndInfo {
    /// Design coordinate of the end along the side's axis.
    pub(super) design: f64,
    /// Bands (along the other axis) whose design extreme is this end: (lo, hi).
    pub(super) bands: Vec<(f64, f64)>,
    /// The surface continues flush into a coplanar surface of another element here.
    pub(super) flush: bool,
    /// Surfaces whose planes bound this end.
    pub(super) bounding: Vec<usize>,
    /// The polygon reaches this end at a vertex, not along an edge (a spiral stair's tread, a
    /// gable's apex): the points thin out towards a corner, and their extreme falls short of
    /// it by an amount set by the corner's angle, so no edge of them places the end.
    pub(super) corner: bool,
}

/// Precomputed design-side geometry of every end of every surface.
#[derive(Debug, Clone)]
pub struct EndModel {
    pub(super) ends: Vec<[[EndInfo; 2]; 2]>,
}

const PLANE_TOL: f64 = 0.003;
/// A polygon edge lies on an end line when both its vertices are this close to it, metres: the
/// end bands' own tolerance.
const END_LINE_TOL: f64 = 0.01;

/// Length of the outer ring's edges that lie along the end line `axis = design`, metres.
fn edge_length_on_line(s: &Surface, axis: usize, design: f64) -> f64 {
    let Some(ring) = s.rings.first() else {
        return 0.0;
    };
    let other = 1 - axis;
    (0..ring.len())
        .map(|k| (ring[k], ring[(k + 1) % ring.len()]))
        .filter(|(a, b)| {
            (a[axis] - design).abs() < END_LINE_TOL && (b[axis] - design).abs() < END_LINE_TOL
        })
        .map(|(a, b)| (b[other] - a[other]).abs())
        .sum()
}

impl EndModel {
    /// Works out, for each surface side end, its end bands, flush seams and bounding surfaces.
    pub fn new(surfaces: &[Surface]) -> Self {
        Self::with_overlaps(surfaces, true)
    }

    /// [`EndModel::new`]; `overlaps` also makes an end flush where a coplanar face merely
    /// lies past it (see [`flush_at`]), which is how a design is drawn, not where an element
    /// was located: a beam located 25 cm along the facade of a building that grew overlaps
    /// the slab edge's design corner only because both grew, and the slab edge's points show
    /// where it ends.
    fn with_overlaps(surfaces: &[Surface], overlaps: bool) -> Self {
        let ends = surfaces
            .iter()
            .enumerate()
            .map(|(i, s)| end_infos(i, s, surfaces, overlaps))
            .collect();
        EndModel { ends }
    }

    /// The end model of surfaces moved with their elements (`located`), with the seams and
    /// bounding neighbours of the design (`design`, same surfaces unmoved).
    ///
    /// Which face bounds which is topology, and a building keeps it when an element is built
    /// elsewhere: a column built 55 cm along its facade still stands under the slab edge that
    /// grew to reach it, and still ends on the wall faces either side. Worked out on the moved
    /// surfaces instead, the column's face would lose its seam with the slab edge (whose design
    /// polygon stops short of the moved column) and measure the slab edge as its own height.
    /// A seam found either way is kept: a seam only ever withholds an end that the points
    /// cannot show.
    pub fn located(design: &[Surface], located: &[Surface]) -> Self {
        let moved = EndModel::with_overlaps(located, false);
        if design.len() != located.len() {
            return moved;
        }
        let mut model = EndModel::new(design);
        for (d, m) in model.ends.iter_mut().zip(moved.ends) {
            for (da, ma) in d.iter_mut().zip(m) {
                for (de, me) in da.iter_mut().zip(ma) {
                    de.flush |= me.flush;
                }
            }
        }
        model
    }
}

#[allow(clippy::needless_range_loop)] // `axis` indexes several per-axis arrays at once.
fn end_infos(i: usize, s: &Surface, all: &[Surface], overlaps: bool) -> [[EndInfo; 2]; 2] {
    let mut out: [[EndInfo; 2]; 2] = Default::default();
    for axis in 0..2 {
        let other = 1 - axis;
        let [lo, hi] = s.extent[other];
        let nb = (((hi - lo) / 0.25).round() as usize).clamp(3, 12);
        let bands: Vec<(f64, f64)> = (0..nb)
            .map(|k| {
                let a = lo + (hi - lo) * k as f64 / nb as f64;
                let b = lo + (hi - lo) * (k + 1) as f64 / nb as f64;
                (a, b)
            })
            .collect();
        for (e, end) in out[axis].iter_mut().enumerate() {
            let design = s.extent[axis][e];
            let is_max = e == 1;
            end.design = design;
            end.bands = bands
                .iter()
                .copied()
                .filter(|&(a, b)| {
                    ring_extreme_in_band(&s.rings[..1.min(s.rings.len())], axis, a, b, is_max)
                        .is_some_and(|x| (x - design).abs() < END_LINE_TOL)
                })
                .collect();
            end.corner = edge_length_on_line(s, axis, design) < END_LINE_TOL;
            let p0 = s.frame.to_3d(&axis_point(axis, design, lo));
            let p1 = s.frame.to_3d(&axis_point(axis, design, hi));
            let dir = if axis == 0 { s.frame.u } else { s.frame.v };
            let across_line = |t: &Surface| {
                let tp = t.frame.plane();
                t.frame.normal.dot(&dir).abs() > 10f64.to_radians().cos()
                    && tp.signed_distance(&p0).abs() < PLANE_TOL
                    && tp.signed_distance(&p1).abs() < PLANE_TOL
            };
            let mut seam_elements = Vec::new();
            for (j, t) in all.iter().enumerate() {
                if j == i {
                    continue;
                }
                let tn = t.frame.normal;
                let tp = t.frame.plane();
                let near = segment_near_surface(&p0, &p1, t, 0.05);
                if !near {
                    continue;
                }
                if tn.dot(&s.frame.normal) > 0.999 && (tp.signed_distance(&p0)).abs() < PLANE_TOL {
                    // Coplanar, same side: a seam if t's polygon reaches the end line.
                    if flush_at(s, t, axis, design, overlaps) {
                        end.flush = true;
                        seam_elements.push(t.element);
                    }
                } else if across_line(t) {
                    end.bounding.push(j);
                }
            }
            // A flush seam (a column under a slab edge, the facade running on) is met at most
            // by a strip nobody sees; it lies in the plane of the faces of the element across
            // it (the slab's underside, the floor above), wherever those are seen.
            if end.flush {
                for j in 0..all.len() {
                    if j != i
                        && seam_elements.contains(&all[j].element)
                        && across_line(&all[j])
                        && !end.bounding.contains(&j)
                    {
                        end.bounding.push(j);
                    }
                }
            }
            // A bounding face is often a strip nobody sees (the 5 cm of slab top outside a
            // recessed wall); its element's coplanar faces (the floor beyond the wall) lie in
            // the same plane built as designed, and are seen.
            let direct = end.bounding.clone();
            for &k in &direct {
                let b = &all[k];
                for (j, t) in all.iter().enumerate() {
                    if j != i
                        && t.element == b.element
                        && t.frame.normal.dot(&b.frame.normal) > 0.999
                        && b.frame.plane().signed_distance(&t.centroid).abs() < PLANE_TOL
                        && !end.bounding.contains(&j)
                    {
                        end.bounding.push(j);
                    }
                }
            }
        }
    }
    out
}

pub(super) fn axis_point(axis: usize, along: f64, across: f64) -> Point2<f64> {
    if axis == 0 {
        Point2::new(along, across)
    } else {
        Point2::new(across, along)
    }
}

/// True when surface `t` comes within `d` of the 3D segment p0-p1 (checked on t's polygon edges).
fn segment_near_surface(p0: &Point3<f64>, p1: &Point3<f64>, t: &Surface, d: f64) -> bool {
    let q0 = t.frame.to_2d(p0);
    let q1 = t.frame.to_2d(p1);
    let h0 = t.frame.height(p0);
    let h1 = t.frame.height(p1);
    if h0.abs() > d && h1.abs() > d && h0.signum() == h1.signum() {
        return false;
    }
    // Distance in t's plane between the projected segment and t's polygon (inside counts as 0).
    let Some(outer) = t.rings.first() else {
        return false;
    };
    if point_in_ring(outer, &q0) || point_in_ring(outer, &q1) {
        return true;
    }
    (0..outer.len()).any(|k| seg_seg_dist(&q0, &q1, &outer[k], &outer[(k + 1) % outer.len()]) <= d)
}

/// True when coplanar surface `t` continues `s` past its end line `axis = design`: its outline
/// touches the line from beyond, or `t` lies just beyond the line anywhere along it (a rafter's
/// underside drawn inside the soffit it is set into: no scan tells the two apart there).
fn flush_at(s: &Surface, t: &Surface, axis: usize, design: f64, overlaps: bool) -> bool {
    outline_flush_at(s, t, axis, design) || (overlaps && continues_past(s, t, axis, design))
}

/// Whether some of the points just past the end line, along its length, lie on `t`.
fn continues_past(s: &Surface, t: &Surface, axis: usize, design: f64) -> bool {
    let [lo, hi] = s.extent[1 - axis];
    let outward = if design >= 0.5 * (s.extent[axis][0] + s.extent[axis][1]) {
        1.0
    } else {
        -1.0
    };
    let at = design + outward * 2.0 * PLANE_TOL;
    [0.1, 0.3, 0.5, 0.7, 0.9].iter().any(|f| {
        let q = s.frame.to_3d(&axis_point(axis, at, lo + f * (hi - lo)));
        point_in_surface(&t.rings, &t.frame.to_2d(&q))
    })
}

/// True when the outline of coplanar surface `t` touches the end line from beyond.
fn outline_flush_at(s: &Surface, t: &Surface, axis: usize, design: f64) -> bool {
    let Some(outer) = t.rings.first() else {
        return false;
    };
    let pts: Vec<Point2<f64>> = outer
        .iter()
        .map(|q| s.frame.to_2d(&t.frame.to_3d(q)))
        .collect();
    let other = 1 - axis;
    let [lo, hi] = s.extent[other];
    let (mn, mx) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[axis]), b.max(p[axis]))
        });
    let (omn, omx) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[other]), b.max(p[other]))
        });
    let touches = (mn - design).abs() < PLANE_TOL || (mx - design).abs() < PLANE_TOL;
    touches && omx > lo + 0.01 && omn < hi - 0.01
}

/// The extreme coordinate along `axis` of the rings' parts inside the band `lo..hi` of the other axis.
pub fn ring_extreme_in_band(
    rings: &[Vec<Point2<f64>>],
    axis: usize,
    lo: f64,
    hi: f64,
    max: bool,
) -> Option<f64> {
    let other = 1 - axis;
    let mut best: Option<f64> = None;
    let mut take = |x: f64| {
        best = Some(match best {
            None => x,
            Some(b) if max => b.max(x),
            Some(b) => b.min(x),
        })
    };
    for ring in rings {
        for k in 0..ring.len() {
            let a = ring[k];
            let b = ring[(k + 1) % ring.len()];
            let (ta, tb) = (a[other], b[other]);
            // Clip the edge to the band in the other coordinate.
            let (t0, t1) = if (tb - ta).abs() < 1e-15 {
                if ta < lo || ta > hi {
                    continue;
                }
                (0.0, 1.0)
            } else {
                let s0 = (lo - ta) / (tb - ta);
                let s1 = (hi - ta) / (tb - ta);
                let (s0, s1) = (s0.min(s1).max(0.0), s0.max(s1).min(1.0));
                if s0 > s1 {
                    continue;
                }
                (s0, s1)
            };
            take(a[axis] + (b[axis] - a[axis]) * t0);
            take(a[axis] + (b[axis] - a[axis]) * t1);
        }
    }
    best
}

fn seg_seg_dist(a0: &Point2<f64>, a1: &Point2<f64>, b0: &Point2<f64>, b1: &Point2<f64>) -> f64 {
    let cross = |o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>| (a - o).perp(&(b - o));
    let d1 = cross(b0, b1, a0);
    let d2 = cross(b0, b1, a1);
    let d3 = cross(a0, a1, b0);
    let d4 = cross(a0, a1, b1);
    if ((d1 > 0.0) != (d2 > 0.0)) && ((d3 > 0.0) != (d4 > 0.0)) {
        return 0.0;
    }
    segment_distance(a0, b0, b1)
        .min(segment_distance(a1, b0, b1))
        .min(segment_distance(b0, a0, a1))
        .min(segment_distance(b1, a0, a1))
}
