//! Locating the ends of a surface's sides, from an observed edge or a bounding surface's built
//! plane, with each end's uncertainty and the design-to-built map between the two passes.

use super::bounds::Bounds;
use super::edges::{observed_edge, stops_at, EDGE_WINDOW_SPACINGS};
use super::end_model::{axis_point, EndInfo};
use super::{EndEvidence, EndSource, MeasureOptions};
use crate::cloud::PointCloud;
use crate::design::Surface;
use crate::fit::PlaneFit;
use crate::geom::{segment_distance, Plane, Point2, Point3};
use crate::spatial::CellGrid;

/// How near an end line a bounding surface's points must be seen, metres.
const BOUND_REACH: f64 = 0.3;
/// How many of them.
const BOUND_POINTS: usize = 8;

/// How far short of a crease its faces' points may stop, in point spacings: segmentation
/// leaves out the blended-normal band along it, measured 1.0–1.1 neighbourhood radii wide
/// (radius 2.5 spacings) and straddling the crease, so each face loses up to about 1.4.
pub(super) const CREASE_GAP_SPACINGS: f64 = 1.5;

/// A 1D affine map `x -> a + b·x` from design to built coordinates along one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Affine1 {
    a: f64,
    b: f64,
}

impl Affine1 {
    pub(super) const IDENTITY: Affine1 = Affine1 { a: 0.0, b: 1.0 };

    fn apply(&self, x: f64) -> f64 {
        self.a + self.b * x
    }

    pub(super) fn inverse(&self, y: f64) -> f64 {
        (y - self.a) / self.b
    }
}

/// The ends of both sides of one surface as found.
#[derive(Debug, Clone, Copy)]
pub(super) struct Ends {
    pub(super) built: [Option<f64>; 2],
    pub(super) unc: [f64; 2],
    /// Each end's evidence, its position (`at_m`) and how it was found included.
    pub(super) evidence: [[EndEvidence; 2]; 2],
}

impl Ends {
    /// The design→built map along `axis`: both ends found gives the full map, one end a shift.
    pub(super) fn affine(&self, axis: usize, info: &[EndInfo; 2]) -> Affine1 {
        let [d0, d1] = [info[0].design, info[1].design];
        match self.evidence[axis].map(|e| e.at_m) {
            [Some(b0), Some(b1)] if (d1 - d0).abs() > 1e-9 => {
                let b = (b1 - b0) / (d1 - d0);
                if b > 0.2 {
                    Affine1 { a: b0 - b * d0, b }
                } else {
                    Affine1::IDENTITY
                }
            }
            [Some(b0), None] => Affine1 { a: b0 - d0, b: 1.0 },
            [None, Some(b1)] => Affine1 { a: b1 - d1, b: 1.0 },
            _ => Affine1::IDENTITY,
        }
    }
}

/// What finding the ends of one surface needs.
pub(super) struct EndContext<'a> {
    pub(super) s: &'a Surface,
    pub(super) frame: &'a crate::geom::PlaneFrame,
    pub(super) surfaces: &'a [Surface],
    pub(super) bounds: &'a Bounds<'a>,
    pub(super) cloud: &'a PointCloud,
    pub(super) assigned: &'a [Vec<u32>],
    pub(super) opts: &'a MeasureOptions,
    pub(super) sigma_pt: f64,
    /// Every cloud point by cell, for what lies beyond an edge whatever surface it went to.
    pub(super) grid: &'a CloudGrid,
    /// How far off the built plane a point still lies on it, metres (the edge points' own
    /// tolerance).
    pub(super) plane_tol: f64,
}

/// Every cloud point's index, by cubic cell of [`CloudGrid::CELL`].
pub(crate) struct CloudGrid(CellGrid<3, Vec<u32>>);

impl CloudGrid {
    /// Cell edge, metres: a few end-band windows' worth, so that a window visits a handful of
    /// cells.
    const CELL: f64 = 0.1;

    /// Buckets every point of `cloud`.
    pub(crate) fn new(cloud: &PointCloud) -> Self {
        let mut g = CellGrid::new(Self::CELL);
        for (i, p) in cloud.positions.iter().enumerate() {
            g.push([p.x, p.y, p.z], i as u32);
        }
        CloudGrid(g)
    }
}

impl EndContext<'_> {
    /// Whether bounding surface `j`'s built plane can place the end `line`: it is seen over a
    /// fair share of its polygon, or a few of its points lie on it within [`BOUND_REACH`] of
    /// the line. A plane fitted to a few points elsewhere says nothing about this end: under
    /// occlusion a wall's hidden inner face may be matched to a few points near its design
    /// plane far from the window it bounds, while the wall was built 6 cm off.
    fn seen_near(&self, j: usize, line: &[Point3<f64>; 2]) -> bool {
        self.bounds.well_seen.get(j).copied().unwrap_or(false) || self.seen_at(j, line)
    }

    /// Whether [`BOUND_POINTS`] of bounding surface `j`'s points lie on its built plane within
    /// [`BOUND_REACH`] of the end line: the face is observed standing at this end.
    fn seen_at(&self, j: usize, line: &[Point3<f64>; 2]) -> bool {
        let (Some(Some(fit)), Some(idx)) = (self.bounds.fits.get(j), self.assigned.get(j)) else {
            return false;
        };
        let tol = (4.0 * fit.rms).max(0.01);
        idx.iter()
            .filter_map(|&k| self.cloud.positions.get(k as usize))
            .filter(|p| fit.plane.signed_distance(p).abs() <= tol)
            .filter(|p| segment_distance(p, &line[0], &line[1]) <= BOUND_REACH)
            .take(BOUND_POINTS)
            .count()
            >= BOUND_POINTS
    }

    /// The end bands of `info` (bands along axis `other`) mapped onto the built surface by
    /// that axis' map `m`, and kept clear of the perpendicular ends.
    fn built_bands(&self, info: &EndInfo, other: usize, m: &Affine1) -> Vec<(f64, f64)> {
        let (s, opts) = (self.s, self.opts);
        let across = [m.apply(s.extent[other][0]), m.apply(s.extent[other][1])];
        // Keep clear of the perpendicular ends, where the neighbouring faces' points are.
        let inset = (1.5 * opts.spacing).min(0.2 * (across[1] - across[0]).abs());
        info.bands
            .iter()
            .map(|&(lo, hi)| {
                (
                    m.apply(lo).max(across[0] + inset),
                    m.apply(hi).min(across[1] - inset),
                )
            })
            .filter(|(lo, hi)| hi > lo)
            .collect()
    }

    /// Whether the surface's plane runs on past the edge at `at`: in most end bands that hold
    /// the edge, the cloud (whatever surface its points were given to) has points on the
    /// built plane just beyond it, at [`MeasureOptions::continuation_share`] of the density
    /// just inside. Then the points did not stop there: they were shared out at a seam the
    /// scan cannot see (a beam face 5 mm proud of the wall below it, the floor running on
    /// through a door), and no edge was observed. An observed edge has empty space or
    /// another plane beyond it.
    fn runs_on(
        &self,
        pts2: &[Point2<f64>],
        axis: usize,
        is_max: bool,
        bands: &[(f64, f64)],
        at: f64,
    ) -> bool {
        let h = self.opts.spacing;
        let other = 1 - axis;
        let sign = if is_max { 1.0 } else { -1.0 };
        // Past the crease band a perpendicular neighbour's points could fill (see
        // CREASE_GAP_SPACINGS), and as deep as the edge window `stops_at` reads.
        let (near, far) = (CREASE_GAP_SPACINGS * h, EDGE_WINDOW_SPACINGS * h);
        let inside_depth = far - near;
        let (mut held, mut running) = (0usize, 0usize);
        for &(lo, hi) in bands {
            let inside = pts2
                .iter()
                .filter(|p| p[other] >= lo && p[other] < hi)
                .filter(|p| (0.0..=inside_depth).contains(&(sign * (at - p[axis]))))
                .count();
            if inside < 3 {
                continue;
            }
            held += 1;
            let beyond = self.cloud_in_window(axis, (lo, hi), (at + sign * near, at + sign * far));
            if beyond as f64 >= self.opts.continuation_share * inside as f64 {
                running += 1;
            }
        }
        held > 0 && 2 * running > held
    }

    /// Cloud points on the built plane (within [`EndContext::plane_tol`]) whose built-frame
    /// coordinates lie in `along` on `axis` and in `across` on the other.
    fn cloud_in_window(&self, axis: usize, across: (f64, f64), along: (f64, f64)) -> usize {
        let other = 1 - axis;
        let (a0, a1) = (along.0.min(along.1), along.0.max(along.1));
        let n = self.frame.normal.into_inner() * self.plane_tol;
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for (x, y) in [a0, a1]
            .into_iter()
            .flat_map(|x| [across.0, across.1].map(|y| (x, y)))
        {
            let p = self.frame.to_3d(&axis_point(axis, x, y));
            for p in [p + n, p - n] {
                for d in 0..3 {
                    lo[d] = lo[d].min(p[d]);
                    hi[d] = hi[d].max(p[d]);
                }
            }
        }
        let g = &self.grid.0;
        let mut count = 0;
        for (_, ids) in g.block(g.key(lo), g.key(hi)) {
            for p in ids
                .iter()
                .filter_map(|&i| self.cloud.positions.get(i as usize))
            {
                if self.frame.height(p).abs() > self.plane_tol {
                    continue;
                }
                let q = self.frame.to_2d(p);
                if q[axis] >= a0 && q[axis] <= a1 && q[other] >= across.0 && q[other] < across.1 {
                    count += 1;
                }
            }
        }
        count
    }

    /// Finds every end, with the end bands of each side mapped by the other axis' map.
    #[allow(clippy::needless_range_loop)] // `axis` indexes several per-axis arrays at once.
    pub(super) fn ends(
        &self,
        infos: &[[EndInfo; 2]; 2],
        pts2: &[Point2<f64>],
        map: &[Affine1; 2],
    ) -> Ends {
        let (s, opts) = (self.s, self.opts);
        let mut out = Ends {
            built: [None; 2],
            unc: [0.0; 2],
            evidence: [[EndEvidence::default(); 2]; 2],
        };
        for axis in 0..2 {
            let other = 1 - axis;
            let mut sig = [0.0; 2];
            for e in 0..2 {
                let info = &infos[axis][e];
                let bands = self.built_bands(info, other, &map[other]);
                let sign = if e == 1 { 1.0 } else { -1.0 };
                let window = info.design + sign * (opts.search_margin - 2.0 * opts.spacing);
                let edge = observed_edge(pts2, axis, e == 1, &bands, opts)
                    .filter(|x| sign * (x.0 - window) < 0.0)
                    .filter(|x| !self.runs_on(pts2, axis, e == 1, &bands, x.0));
                let [lo, hi] = s.extent[other];
                let line = [lo, hi].map(|x| s.frame.to_3d(&axis_point(axis, info.design, x)));
                let seen_near = |j: usize| self.seen_near(j, &line);
                let bound = bounding_position(
                    s,
                    self.frame,
                    axis,
                    info,
                    self.surfaces,
                    self.bounds.fits,
                    &seen_near,
                );
                out.evidence[axis][e] = EndEvidence {
                    source: EndSource::Unobserved,
                    design_m: info.design,
                    at_m: None,
                    sigma_m: None,
                    edge_m: edge.map(|x| x.0),
                    bounded_by: bound.map(|b| b.2),
                    bounding_m: bound.map(|b| b.0),
                    bands: bands.len(),
                    flush: info.flush,
                };
                let found = Found {
                    axis,
                    is_max: e == 1,
                    edge,
                    bound: bound.map(|b| (b.0, b.1)),
                    // A neighbour observed standing at this end: no face runs on through it.
                    stands_here: bound.is_some_and(|b| self.seen_at(b.2, &line)),
                    bands: &bands,
                };
                let pick = self.choose(info, &found, pts2);
                if let Some(((p, sg), src)) = pick {
                    // Plus a systematic part: every end sits on voxel centroids, which near a
                    // crease blend the two faces; a sixth of the spacing per end (3 mm at 2 cm)
                    // is what the generated cases show beside the statistical part.
                    let systematic = opts.spacing / 6.0;
                    sig[e] = sg.max(self.sigma_pt / 4.0).hypot(systematic);
                    let ev = &mut out.evidence[axis][e];
                    (ev.source, ev.at_m, ev.sigma_m) = (src, Some(p), Some(sig[e]));
                }
            }
            if let [Some(p0), Some(p1)] = out.evidence[axis].map(|e| e.at_m) {
                out.built[axis] = Some(p1 - p0);
                out.unc[axis] = 2.0 * (sig[0] * sig[0] + sig[1] * sig[1]).sqrt();
            }
        }
        out
    }

    /// Which of the edge and the bounding plane places one end, if either does.
    fn choose(
        &self,
        info: &EndInfo,
        found: &Found<'_>,
        pts2: &[Point2<f64>],
    ) -> Option<((f64, f64), EndSource)> {
        let opts = self.opts;
        let Found {
            axis,
            is_max,
            edge,
            bound,
            stands_here,
            bands,
        } = *found;
        let sign = if is_max { 1.0 } else { -1.0 };
        // An edge found where the design has a crease stops short of the crease
        // itself by anything up to the blended band: that one-sided gap is part of
        // the end's uncertainty (a rectangular distribution over it).
        let crease_gap = CREASE_GAP_SPACINGS * opts.spacing / 3f64.sqrt();
        // Positive: the observed edge lies beyond (outward of) the other position.
        let beyond = |x: f64, of: f64| sign * (x - of);
        match (edge, bound, info.flush) {
            (_, Some(b), true) => Some((b, EndSource::BoundingPlane)),
            (_, None, true) => None,
            // Points running past the bounding plane: the design's neighbour is not
            // where this face ends any more (a moved partition); the points are the
            // evidence. Not where the neighbour is seen standing at the end line: the
            // points past it belong to another face in about this plane (a window
            // frame's side beyond a reveal).
            // Unless the points stop at it and resume farther out: those lie beyond
            // the body of a neighbour that stands there (a strip's window reaching
            // through a column moved onto it picks up the next bay's strip).
            (Some(x), Some(b), false)
                if !stands_here
                    && beyond(x.0, b.0) > opts.agree_tol
                    && !stops_at(pts2, axis, is_max, bands, b.0, opts.spacing) =>
            {
                Some(((x.0, x.1.hypot(crease_gap)), EndSource::Edge))
            }
            // Short of it or agreeing: the face runs to its neighbour, the rest is shadow.
            (_, Some(b), false) => Some((b, EndSource::BoundingPlane)),
            // Points stopping short of a free end prove nothing: the rest may lie in a
            // scan shadow — behind furniture, or seen by no station, where no occluder
            // was scanned at all. Only an edge at or beyond the design end is observed.
            // An end the design closes with a perpendicular face is a crease, and
            // crease points are left out above: the points stop up to a spacing or
            // two short of it. Without that face's plane only points reaching the
            // design end show where it is.
            // The points' extreme at a vertex is no edge (see `EndInfo::corner`).
            (Some(_), None, false) if info.corner => None,
            (Some(x), None, false) if !info.bounding.is_empty() => {
                let short = -beyond(x.0, info.design) > 0.5 * opts.spacing;
                (!short).then_some(((x.0, x.1.hypot(crease_gap)), EndSource::Edge))
            }
            (Some(x), None, false) => {
                let short = -beyond(x.0, info.design) > opts.agree_tol;
                (!short).then_some((x, EndSource::Edge))
            }
            (None, None, false) => None,
        }
    }
}

/// What was found at one end of one side, before choosing between the edge and the plane.
#[derive(Clone, Copy)]
struct Found<'b> {
    axis: usize,
    is_max: bool,
    /// The observed edge and its σ.
    edge: Option<(f64, f64)>,
    /// The bounding plane's position and its σ.
    bound: Option<(f64, f64)>,
    /// The bounding surface is observed standing at the end line.
    stands_here: bool,
    bands: &'b [(f64, f64)],
}

/// The end position from the built plane of an observed bounding surface, at mid-side: the
/// position, its standard uncertainty and the bounding surface's index.
fn bounding_position(
    s: &Surface,
    frame: &crate::geom::PlaneFrame,
    axis: usize,
    info: &EndInfo,
    surfaces: &[Surface],
    fits: &[Option<PlaneFit>],
    seen_near: &dyn Fn(usize) -> bool,
) -> Option<(f64, f64, usize)> {
    let other = 1 - axis;
    let mid = 0.5 * (s.extent[other][0] + s.extent[other][1]);
    let dir = if axis == 0 { frame.u } else { frame.v };
    let odir = if axis == 0 { frame.v } else { frame.u };
    let best = info
        .bounding
        .iter()
        .filter_map(|&j| fits[j].map(|f| (j, f)))
        .filter(|&(j, _)| seen_near(j))
        .max_by_key(|(_, f)| f.inliers)?;
    let (j, f) = best;
    let t = &surfaces[j];
    // The bounding face's built position, with its design direction: a slab edge 0.2 m tall or
    // a 5 cm strip pins its offset well but not its tilt, and a tilt extrapolated to the middle
    // of a 3 m wall would move the end by centimetres.
    let plane = Plane::from_point_normal(&f.centroid, t.frame.normal);
    let base = frame.origin + odir.into_inner() * mid;
    let den = plane.normal.dot(&dir);
    if den.abs() < 0.5 {
        return None;
    }
    let x = (plane.offset - plane.normal.dot(&base.coords)) / den;
    let sigma = (f.rms / (f.inliers as f64).sqrt()).max(0.5e-3);
    Some((x, sigma, j))
}
