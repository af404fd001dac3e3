//! Direct matches of narrow faces that region growing cannot resolve: the points over a face's
//! footprint, histogrammed by height above its design plane, straight from the cloud.

use super::distance::thesis_distance;
use super::estimates::{element_displacements, mean_spacing};
use super::footprint::Footprint;
use super::{MatchOptions, SurfaceMatch};
use crate::cloud::PointCloud;
use crate::geom::{Point2, Point3, UnitVector3, Vector3};
use crate::spatial::CellGrid;
use nalgebra::Matrix3;
use std::collections::HashMap;

const CELL: f64 = 0.25;
const MARGIN: f64 = 0.02;
const BIN: f64 = 0.01;
const BAND: f64 = 0.02;
/// A point no surface owns.
const NONE: u32 = u32::MAX;

/// A candidate point of a face: (point, height above the design plane, inside the footprint
/// proper).
type StripPoint = (u32, f64, bool);

/// Points of narrow surfaces, straight from the cloud.
///
/// Region growing cannot resolve a face a few point spacings wide (a column protruding 5 cm
/// from a wall, a beam's underside beside the wall it sits on): its points' normals blend with
/// the neighbouring faces and its region is dropped as too thin. Yet such strips bound the
/// faces next to them, so the measurement needs their built planes. For every surface still
/// unmatched, the points over its footprint whose normals are not perpendicular to it are
/// histogrammed by height above the design plane; the strongest peak within `max_offset` is
/// the built face, and the points within 2 cm of it are its match.
pub(super) fn direct_matches(
    feet: &[Footprint],
    cloud: &PointCloud,
    per_surface: &mut [Option<SurfaceMatch>],
    opts: &MatchOptions,
) {
    // How far past its outline a face's points are taken: the growth and moves regions are
    // matched over.
    let grow = opts.footprint_margin.max(MARGIN);
    if cloud.is_empty() {
        return;
    }
    let mut grid: CellGrid<3, Vec<u32>> = CellGrid::new(CELL);
    for (i, p) in cloud.positions.iter().enumerate() {
        grid.push(p.coords.into(), i as u32);
    }
    let have_normals = cloud.normals.len() == cloud.len();
    let search = Search {
        feet,
        cloud,
        opts,
        grid,
        have_normals,
        grow,
    };
    // Points that regions already gave to a surface stay with it, unless they lie nearer to
    // the strip: a region that runs on past its face (two beam undersides that meet once the
    // building grew) hands its whole far end to the one face that matched.
    let mut owner = region_owners(cloud, per_surface);
    let mut stolen: Vec<(u32, u32)> = Vec::new();
    let spacing = mean_spacing(cloud);
    let moves = element_displacements(feet, cloud, per_surface);
    for (s, slot) in per_surface.iter_mut().enumerate() {
        let f = &feet[s];
        // A region match that brought only a sliver (the beam face's region reaching a few
        // centimetres down the column strip below it) is no measurement of the face: look
        // for the face itself, and keep the sliver with it.
        let expected = f.s.area / (spacing * spacing);
        let weak = slot
            .as_ref()
            .is_some_and(|m| (m.points.len() as f64) < 0.1 * expected);
        if slot.is_some() && !weak {
            continue;
        }
        let place = Place::of(f, &moves, opts);
        let Some(cand) = search.candidates(s, &place, &owner) else {
            continue;
        };
        let Some(peak) = strongest_peak(&cand, expected, place.known, opts) else {
            continue;
        };
        let Some(mut points) = band_points(&cand, peak, opts) else {
            continue;
        };
        for &id in &points {
            let o = std::mem::replace(&mut owner[id as usize], s as u32);
            if o != NONE && o != s as u32 {
                stolen.push((o, id));
            }
        }
        let (regions, region_label) = match slot.take() {
            Some(old) => {
                points.extend(old.points);
                (old.regions, format!("{}+direct", old.region_label))
            }
            None => (Vec::new(), "direct".to_string()),
        };
        points.sort_unstable();
        points.dedup();
        let distance = thesis_distance(f, cloud, &points, opts.d_max);
        *slot = Some(SurfaceMatch {
            regions,
            points,
            distance,
            region_label,
        });
    }
    remove_stolen(per_surface, stolen);
}

/// The surface each point's region match gave it to (`NONE` for none).
fn region_owners(cloud: &PointCloud, per_surface: &[Option<SurfaceMatch>]) -> Vec<u32> {
    let mut owner = vec![NONE; cloud.len()];
    for (s, m) in per_surface.iter().enumerate() {
        for &p in m.iter().flat_map(|m| m.points.iter()) {
            if let Some(o) = owner.get_mut(p as usize) {
                *o = s as u32;
            }
        }
    }
    owner
}

/// Takes the points direct matches took over out of the matches that had them.
fn remove_stolen(per_surface: &mut [Option<SurfaceMatch>], mut stolen: Vec<(u32, u32)>) {
    stolen.sort_unstable();
    for (o, id) in stolen {
        if let Some(Some(m)) = per_surface.get_mut(o as usize) {
            if let Ok(k) = m.points.binary_search(&id) {
                m.points.remove(k);
            }
        }
    }
}

/// Where one face's points are looked for, from where the rest of its element was found.
struct Place {
    /// The face's design normal.
    n: UnitVector3<f64>,
    /// The element's displacement pins this face's normal direction.
    known: bool,
    /// Expected height of the built face above its design plane.
    h0: f64,
    /// Largest distance of a point from `h0` along the normal.
    window: f64,
    /// The element's displacement within the face's plane.
    slide: Vector3<f64>,
}

impl Place {
    fn of(
        f: &Footprint,
        moves: &HashMap<usize, (Vector3<f64>, Matrix3<f64>)>,
        opts: &MatchOptions,
    ) -> Place {
        let n = f.s.frame.normal;
        // Where the rest of this element was found: a column built 0.5 m east takes its
        // narrow strips with it.
        // Known along this face's normal only when the element's matched faces pin that
        // direction (a column seen only on its east and west faces says nothing of its y).
        let mv = moves.get(&f.s.element);
        let d = mv.map_or_else(Vector3::zeros, |m| m.0);
        let known = mv.filter(|m| (n.into_inner().transpose() * m.1 * n.into_inner())[0] > 0.05);
        let h0 = if known.is_some() { n.dot(&d) } else { 0.0 };
        // With the element located, its strip is within a few cm of where the element puts
        // it; a wider window would reach the element's far face (a column's back, 0.3 m away).
        let window = if known.is_some() {
            0.1f64.min(opts.max_offset)
        } else {
            opts.max_offset
        };
        let slide = d - n.into_inner() * h0;
        Place {
            n,
            known: known.is_some(),
            h0,
            window,
            slide,
        }
    }
}

/// The cloud in cells, and what direct matching of every surface shares.
struct Search<'a> {
    feet: &'a [Footprint<'a>],
    cloud: &'a PointCloud,
    opts: &'a MatchOptions,
    grid: CellGrid<3, Vec<u32>>,
    have_normals: bool,
    grow: f64,
}

impl Search<'_> {
    /// The 3D box over the footprint, extruded both ways by the offset search range.
    fn search_box(&self, f: &Footprint, place: &Place) -> ([f64; 3], [f64; 3]) {
        let n = place.n;
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (u, v) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            let q = Point2::new(f.bbox[0][u], f.bbox[1][v]);
            for h in [-self.opts.max_offset, self.opts.max_offset] {
                let p = f.s.frame.to_3d(&q) + n.into_inner() * (h + place.h0) + place.slide;
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k] - self.grow);
                    hi[k] = hi[k].max(p[k] + self.grow);
                }
            }
        }
        (lo, hi)
    }

    /// The points surface `s` may take, within its window of `place`; `None` when the box to
    /// search is too large.
    fn candidates(&self, s: usize, place: &Place, owner: &[u32]) -> Option<Vec<StripPoint>> {
        let f = &self.feet[s];
        let n = place.n;
        let (lo, hi) = self.search_box(f, place);
        let (klo, khi) = (self.grid.key(lo), self.grid.key(hi));
        if (0..3)
            .map(|k| (khi[k] - klo[k] + 1).max(0))
            .product::<i64>()
            > 4_000_000
        {
            return None;
        }
        let mut cand: Vec<StripPoint> = Vec::new();
        for (_, ids) in self.grid.block(klo, khi) {
            for &id in ids {
                let p = &self.cloud.positions[id as usize];
                if self.have_normals && self.cloud.normals[id as usize].dot(&n).abs() < 0.6 {
                    continue;
                }
                let Some((d, h)) = f.locate(&(p - place.slide), self.grow) else {
                    continue;
                };
                if (h - place.h0).abs() > place.window {
                    continue;
                }
                let o = owner[id as usize];
                if o != NONE && o != s as u32 && self.stays_with_owner(o, p, (d, h), place) {
                    continue;
                }
                cand.push((id, h - place.h0, d <= MARGIN));
            }
        }
        Some(cand)
    }

    /// True when point `p`, at (in-plane distance, height) `(d, h)` from this face, is no
    /// nearer to it than to the face `o` that owns it.
    fn stays_with_owner(&self, o: u32, p: &Point3<f64>, (d, h): (f64, f64), place: &Place) -> bool {
        let mine = d.hypot(h - place.h0);
        let owner = &self.feet[o as usize];
        let (their_d, their_h) = owner
            .locate(p, f64::INFINITY)
            .unwrap_or((f64::INFINITY, 0.0));
        // On the plane of a face that looks the same way, over this
        // face's outline and off that face's, a point is this face's
        // whatever the heights: a column top that grew 15 cm lies as far
        // from its design plane as from the raised beam top beside it.
        let over_mine = d <= 0.0
            && their_d > 0.0
            && their_h.abs() <= BAND
            && owner.s.frame.normal.dot(&place.n) > 0.9;
        their_d.hypot(their_h) <= mine && !over_mine
    }
}

/// Height of the built face relative to `h0`: the peak of the inside candidates' histogram
/// nearest the design plane that holds enough points; `None` when there is none.
fn strongest_peak(
    cand: &[StripPoint],
    expected: f64,
    known: bool,
    opts: &MatchOptions,
) -> Option<f64> {
    if cand.iter().filter(|c| c.2).count() < opts.min_points {
        return None;
    }
    let nb = (2.0 * opts.max_offset / BIN).ceil() as usize + 1;
    let mut hist = vec![0usize; nb];
    for &(_, h, _) in cand.iter().filter(|c| c.2) {
        hist[(((h + opts.max_offset) / BIN) as usize).min(nb - 1)] += 1;
    }
    // The 3-bin window nearest the design plane that holds a share of the points the
    // face would give if fully seen: the face itself, not a bigger parallel face behind it.
    let score = |b: usize| {
        hist[b.saturating_sub(1)..(b + 2).min(nb)]
            .iter()
            .sum::<usize>()
    };
    let centre = |b: usize| -opts.max_offset + (b as f64 + 0.5) * BIN;
    // Within the narrow window of a located element a twentieth suffices: most of a
    // strip's points lie on the crease with its wall and belong to the wall.
    let share = if known { 0.05 } else { 0.1 };
    let need = (share * expected).max(opts.min_points as f64) as usize;
    let local_max =
        |b: usize| score(b) >= score(b.saturating_sub(1)) && score(b) >= score((b + 1).min(nb - 1));
    let best = (0..nb)
        .filter(|&b| score(b) >= need && local_max(b))
        .min_by(|&a, &b| centre(a).abs().total_cmp(&centre(b).abs()))?;
    Some(centre(best))
}

/// The candidates within `BAND` of the peak; `None` when too few of them lie inside the
/// footprint proper.
fn band_points(cand: &[StripPoint], peak: f64, opts: &MatchOptions) -> Option<Vec<u32>> {
    // The face is found over its footprint; its points are taken beyond it as well,
    // since a face that grew (a column 15 cm taller on a storey that stands 15 cm higher
    // than designed) runs past its design outline: cut at the outline, its end would look
    // observed there. Coplanar points of other faces that come along lie in separate
    // patches, which measuring drops.
    let points: Vec<u32> = cand
        .iter()
        .filter(|(_, h, _)| (h - peak).abs() <= BAND)
        .map(|(id, _, _)| *id)
        .collect();
    if cand
        .iter()
        .filter(|(_, h, inside)| *inside && (h - peak).abs() <= BAND)
        .count()
        < opts.min_points
    {
        return None;
    }
    Some(points)
}
