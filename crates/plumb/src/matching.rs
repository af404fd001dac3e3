//! Design surface ↔ scan region matching.
//!
//! The base is the thesis metric: a region is a candidate for a design surface when their planes
//! are parallel, and their distance is the larger of two mean truncated nearest-point distances
//! (surface samples → region points, region points → surface polygon). plumb adds what the
//! thesis lacked:
//! * candidates are limited to plane offsets of `max_offset` and to points inside the surface's
//!   footprint (polygon grown by `footprint_margin`), so built-elsewhere surfaces still match;
//! * assignment is global and greedy by cost, and a surface only accepts regions coplanar with
//!   the ones it already has: a nearer parallel face that has its own region cannot steal;
//! * two antiparallel surfaces with overlapping footprints (the two faces of a wall, facing
//!   walls across a gap) must keep their order along the normal in the scan, and one region
//!   can never be both; with reliably oriented point normals the sign must also agree;
//! * many-to-many: coplanar regions of one surface are merged (occlusion splits walls); a region
//!   assigned to several flush surfaces has its points split by the surfaces' footprints.

use crate::cloud::PointCloud;
use crate::design::Surface;
use crate::geom::{segment_distance, Point2, Point3, Vector3};
use crate::segment::cloud::Region;
use crate::spatial::CellGrid;
use nalgebra::Matrix3;
use std::collections::HashMap;

/// Parameters of [`match_surfaces`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchOptions {
    /// Largest angle between a region's plane and a surface, degrees: the thesis' 5°, far above
    /// the plane-fit error of a region and below any real change of direction between faces.
    pub max_angle_deg: f64,
    /// Truncation of nearest-point distances, m (thesis: 2 m): keeps one unobserved corner from
    /// dominating the mean.
    pub d_max: f64,
    /// Largest plane offset between region and surface, m: surfaces built up to 0.5 m from their
    /// design position must still match, plus margin for the plane fit.
    pub max_offset: f64,
    /// Growth of a surface's polygon when deciding which points it may own, m: a surface built
    /// 0.5 m off in its own plane must still own its points.
    pub footprint_margin: f64,
    /// Regions of one surface must lie on one plane within this, m: occlusion splits a wall into
    /// coplanar pieces (mm apart), whereas a parallel face of another element is ≥ 5 cm away.
    pub coplanar_tol: f64,
    /// Fewest points a region must give a surface for the pair to count.
    pub min_points: usize,
    /// A region off a surface's plane must have a quarter of its footprint points within this
    /// in-plane distance of the polygon, m.
    pub overlap_reach: f64,
    /// Trust the signs of the cloud's normals (e.g. oriented towards the scanner). PCA normals
    /// have no sign, so this is off by default; even when on, a region whose normals disagree
    /// among themselves is treated as unoriented.
    pub oriented_normals: bool,
}

impl Default for MatchOptions {
    fn default() -> Self {
        MatchOptions {
            max_angle_deg: 5.0,
            d_max: 2.0,
            max_offset: 0.6,
            footprint_margin: 0.6,
            coplanar_tol: 0.03,
            min_points: 10,
            overlap_reach: 0.05,
            oriented_normals: false,
        }
    }
}

/// The scan evidence found for one design surface.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMatch {
    /// Ids of the regions that contributed points, ascending.
    pub regions: Vec<usize>,
    /// Cloud points assigned to this surface, ascending.
    pub points: Vec<u32>,
    /// The thesis distance, m, over all assigned points (merged regions).
    pub distance: f64,
    /// Report label of the regions, e.g. `r17` or `r17+r20`.
    pub region_label: String,
}

/// Result of [`match_surfaces`].
#[derive(Debug, Clone, PartialEq)]
pub struct Matching {
    /// One entry per design surface, in the order given; `None` when no region matched.
    pub per_surface: Vec<Option<SurfaceMatch>>,
    /// Ids of regions that matched no surface (clutter, ground, unmodelled elements), ascending.
    pub unmatched_regions: Vec<usize>,
}

/// Signed in-plane distance helpers for one design surface.
struct Footprint<'a> {
    s: &'a Surface,
    bbox: [[f64; 2]; 2],
}

impl<'a> Footprint<'a> {
    fn new(s: &'a Surface) -> Self {
        let mut bbox = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
        for q in s.rings.iter().flatten() {
            for (k, c) in [q.x, q.y].into_iter().enumerate() {
                bbox[k][0] = bbox[k][0].min(c);
                bbox[k][1] = bbox[k][1].max(c);
            }
        }
        Footprint { s, bbox }
    }

    /// In-plane distance from `q` to the polygon (0 inside); infinite for an empty polygon.
    fn distance_2d(&self, q: &Point2<f64>) -> f64 {
        let mut inside = false;
        let mut best = f64::INFINITY;
        for ring in &self.s.rings {
            for (i, a) in ring.iter().enumerate() {
                let b = &ring[(i + 1) % ring.len()];
                if (a.y > q.y) != (b.y > q.y) && q.x < a.x + (q.y - a.y) * (b.x - a.x) / (b.y - a.y)
                {
                    inside = !inside;
                }
                best = best.min(segment_distance(q, a, b));
            }
        }
        if inside {
            0.0
        } else {
            best
        }
    }

    /// True when `q` may lie within `margin` of the polygon (cheap box test first).
    fn near_box(&self, q: &Point2<f64>, margin: f64) -> bool {
        q.x >= self.bbox[0][0] - margin
            && q.x <= self.bbox[0][1] + margin
            && q.y >= self.bbox[1][0] - margin
            && q.y <= self.bbox[1][1] + margin
    }

    /// (in-plane distance to the polygon, height above the plane) of a 3D point.
    fn locate(&self, p: &Point3<f64>, margin: f64) -> Option<(f64, f64)> {
        let q = self.s.frame.to_2d(p);
        if !self.near_box(&q, margin) {
            return None;
        }
        let d = self.distance_2d(&q);
        (d <= margin).then(|| (d, self.s.frame.height(p)))
    }
}

/// One admissible (region, surface) pairing.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    region: usize,
    surface: usize,
    /// Mean height of the region's in-footprint points above the surface plane.
    offset: f64,
    /// Mean truncated 3D distance of those points to the polygon: the greedy order.
    cost: f64,
}

/// Matches design surfaces to scan regions (see the module docs). `regions[i].id` must be `i`'s
/// id as returned by [`crate::segment::cloud::grow_regions`].
pub fn match_surfaces(
    surfaces: &[Surface],
    cloud: &PointCloud,
    regions: &[Region],
    opts: &MatchOptions,
) -> Matching {
    let feet: Vec<Footprint> = surfaces.iter().map(Footprint::new).collect();
    let mut cands = candidates(&feet, cloud, regions, opts);
    cands.sort_by(|a, b| {
        a.cost
            .total_cmp(&b.cost)
            .then(a.region.cmp(&b.region))
            .then(a.surface.cmp(&b.surface))
    });
    let assigned = assign(&cands, &feet, regions, opts);
    let owned = split_points(&assigned, &feet, cloud, regions, opts);

    let mut used = vec![false; regions.len()];
    let per_surface: Vec<Option<SurfaceMatch>> = owned
        .into_iter()
        .enumerate()
        .map(|(s, parts)| {
            let parts: Vec<(usize, Vec<u32>)> = parts
                .into_iter()
                .filter(|(_, p)| p.len() >= opts.min_points)
                .collect();
            if parts.is_empty() {
                return None;
            }
            let mut ids: Vec<usize> = parts.iter().map(|(r, _)| regions[*r].id).collect();
            ids.sort_unstable();
            for (r, _) in &parts {
                used[*r] = true;
            }
            let mut points: Vec<u32> = parts.into_iter().flat_map(|(_, p)| p).collect();
            points.sort_unstable();
            let distance = thesis_distance(&feet[s], cloud, &points, opts.d_max);
            let region_label = ids
                .iter()
                .map(|i| format!("r{i}"))
                .collect::<Vec<_>>()
                .join("+");
            Some(SurfaceMatch {
                regions: ids,
                points,
                distance,
                region_label,
            })
        })
        .collect();
    let mut per_surface = per_surface;
    direct_matches(&feet, cloud, &mut per_surface, opts);
    let mut unmatched_regions: Vec<usize> = regions
        .iter()
        .zip(&used)
        .filter(|(_, u)| !**u)
        .map(|(r, _)| r.id)
        .collect();
    unmatched_regions.sort_unstable();
    Matching {
        per_surface,
        unmatched_regions,
    }
}

/// Points of narrow surfaces, straight from the cloud.
///
/// Region growing cannot resolve a face a few point spacings wide (a column protruding 5 cm
/// from a wall, a beam's underside beside the wall it sits on): its points' normals blend with
/// the neighbouring faces and its region is dropped as too thin. Yet such strips bound the
/// faces next to them, so the measurement needs their built planes. For every surface still
/// unmatched, the points over its footprint whose normals are not perpendicular to it are
/// histogrammed by height above the design plane; the strongest peak within `max_offset` is
/// the built face, and the points within 2 cm of it are its match.
fn direct_matches(
    feet: &[Footprint],
    cloud: &PointCloud,
    per_surface: &mut [Option<SurfaceMatch>],
    opts: &MatchOptions,
) {
    const CELL: f64 = 0.25;
    const MARGIN: f64 = 0.02;
    const BIN: f64 = 0.01;
    const BAND: f64 = 0.02;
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
    // Points that regions already gave to a surface stay with it, unless they lie nearer to
    // the strip: a region that runs on past its face (two beam undersides that meet once the
    // building grew) hands its whole far end to the one face that matched.
    const NONE: u32 = u32::MAX;
    let mut owner = vec![NONE; cloud.len()];
    for (s, m) in per_surface.iter().enumerate() {
        for &p in m.iter().flat_map(|m| m.points.iter()) {
            if let Some(o) = owner.get_mut(p as usize) {
                *o = s as u32;
            }
        }
    }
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
        // The 3D box over the footprint, extruded both ways by the offset search range.
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (u, v) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            let q = Point2::new(f.bbox[0][u], f.bbox[1][v]);
            for h in [-opts.max_offset, opts.max_offset] {
                let p = f.s.frame.to_3d(&q) + n.into_inner() * (h + h0) + slide;
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k] - grow);
                    hi[k] = hi[k].max(p[k] + grow);
                }
            }
        }
        let (klo, khi) = (grid.key(lo), grid.key(hi));
        if (0..3)
            .map(|k| (khi[k] - klo[k] + 1).max(0))
            .product::<i64>()
            > 4_000_000
        {
            continue;
        }
        // (point, height above the design plane, inside the footprint proper)
        let mut cand: Vec<(u32, f64, bool)> = Vec::new();
        for (_, ids) in grid.block(klo, khi) {
            for &id in ids {
                let p = &cloud.positions[id as usize];
                if have_normals && cloud.normals[id as usize].dot(&n).abs() < 0.6 {
                    continue;
                }
                let Some((d, h)) = f.locate(&(p - slide), grow) else {
                    continue;
                };
                if (h - h0).abs() > window {
                    continue;
                }
                let o = owner[id as usize];
                if o != NONE && o != s as u32 {
                    let mine = d.hypot(h - h0);
                    let owner = &feet[o as usize];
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
                        && owner.s.frame.normal.dot(&n) > 0.9;
                    if their_d.hypot(their_h) <= mine && !over_mine {
                        continue;
                    }
                }
                cand.push((id, h - h0, d <= MARGIN));
            }
        }
        if cand.iter().filter(|c| c.2).count() < opts.min_points {
            continue;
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
        let share = if known.is_some() { 0.05 } else { 0.1 };
        let need = (share * expected).max(opts.min_points as f64) as usize;
        let local_max = |b: usize| {
            score(b) >= score(b.saturating_sub(1)) && score(b) >= score((b + 1).min(nb - 1))
        };
        let Some(best) = (0..nb)
            .filter(|&b| score(b) >= need && local_max(b))
            .min_by(|&a, &b| centre(a).abs().total_cmp(&centre(b).abs()))
        else {
            continue;
        };
        let peak = centre(best);
        // The face is found over its footprint; its points are taken beyond it as well,
        // since a face that grew (a column 15 cm taller on a storey that stands 15 cm higher
        // than designed) runs past its design outline: cut at the outline, its end would look
        // observed there. Coplanar points of other faces that come along lie in separate
        // patches, which measuring drops.
        let mut points: Vec<u32> = cand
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
            continue;
        }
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
    stolen.sort_unstable();
    for (o, id) in stolen {
        if let Some(Some(m)) = per_surface.get_mut(o as usize) {
            if let Ok(k) = m.points.binary_search(&id) {
                m.points.remove(k);
            }
        }
    }
}

/// Each element's displacement from its design position, from the surfaces regions matched:
/// least squares over `n_s · d = median height of s's points above its design plane`, weighted
/// by point count; directions no matched face constrains stay at zero (a small ridge term).
fn element_displacements(
    feet: &[Footprint],
    cloud: &PointCloud,
    per_surface: &[Option<SurfaceMatch>],
) -> HashMap<usize, (Vector3<f64>, Matrix3<f64>)> {
    let mut systems: HashMap<usize, (Matrix3<f64>, Vector3<f64>)> = HashMap::new();
    for (f, m) in feet.iter().zip(per_surface) {
        let Some(m) = m else { continue };
        let mut h: Vec<f64> = m
            .points
            .iter()
            .filter_map(|&i| cloud.positions.get(i as usize))
            .map(|p| f.s.frame.height(p))
            .collect();
        if h.is_empty() {
            continue;
        }
        h.sort_by(f64::total_cmp);
        let med = h[h.len() / 2];
        let w = (h.len() as f64).min(1000.0);
        let n = f.s.frame.normal.into_inner();
        let e = systems
            .entry(f.s.element)
            .or_insert((Matrix3::zeros(), Vector3::zeros()));
        e.0 += n * n.transpose() * w;
        e.1 += n * (med * w);
    }
    systems
        .into_iter()
        .filter_map(|(el, (a, b))| {
            let tr = a.trace().max(1e-9);
            let d = (a + Matrix3::identity() * (1e-3 * tr)).try_inverse()? * b;
            // The normal matrix scaled to unit trace: nᵀ·m·n says how well direction n is pinned.
            Some((el, (d, a / tr)))
        })
        .collect()
}

/// Typical point spacing: the cloud's voxel size, estimated from a sample of nearest-neighbour
/// distances (the median, so outliers do not count).
fn mean_spacing(cloud: &PointCloud) -> f64 {
    const CELL: f64 = 0.1;
    let mut grid: CellGrid<3, Vec<u32>> = CellGrid::new(CELL);
    for (i, p) in cloud.positions.iter().enumerate() {
        grid.push(p.coords.into(), i as u32);
    }
    let step = (cloud.len() / 2000).max(1);
    let mut d: Vec<f64> = (0..cloud.len())
        .step_by(step)
        .filter_map(|i| {
            let p = &cloud.positions[i];
            let mut best = f64::INFINITY;
            for (_, ids) in grid.around(grid.key(p.coords.into()), 1) {
                for &j in ids {
                    if j as usize != i {
                        best = best.min((cloud.positions[j as usize] - p).norm());
                    }
                }
            }
            best.is_finite().then_some(best)
        })
        .collect();
    if d.is_empty() {
        return 0.02;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2].max(1e-3)
}

/// The region's normal sign when its point normals agree on one (≥ 90 %), else `None`.
fn oriented_sign(cloud: &PointCloud, r: &Region) -> Option<f64> {
    if cloud.normals.len() != cloud.positions.len() || r.points.is_empty() {
        return None;
    }
    let n = r.plane.normal.into_inner();
    let pos = r
        .points
        .iter()
        .filter(|&&i| {
            cloud
                .normals
                .get(i as usize)
                .is_some_and(|m| m.dot(&n) > 0.0)
        })
        .count();
    let f = pos as f64 / r.points.len() as f64;
    if f >= 0.9 {
        Some(1.0)
    } else if f <= 0.1 {
        Some(-1.0)
    } else {
        None
    }
}

fn candidates(
    feet: &[Footprint],
    cloud: &PointCloud,
    regions: &[Region],
    opts: &MatchOptions,
) -> Vec<Candidate> {
    let cos_max = opts.max_angle_deg.to_radians().cos();
    let mut out = Vec::new();
    for (ri, r) in regions.iter().enumerate() {
        let rn = r.plane.normal.into_inner();
        let sign = if opts.oriented_normals {
            oriented_sign(cloud, r).or(r.facing)
        } else {
            r.facing
        };
        for (si, f) in feet.iter().enumerate() {
            let sn = f.s.frame.normal.into_inner();
            let c = rn.dot(&sn);
            if c.abs() < cos_max
                || f.s.frame.height(&r.centroid).abs() > opts.max_offset + opts.footprint_margin
            {
                continue;
            }
            // An oriented region faces where the scanner was, i.e. out of the built element.
            if sign.is_some_and(|sg| sg * c < 0.0) {
                continue;
            }
            let (mut k, mut over, mut sum_h, mut sum_d) = (0usize, 0usize, 0.0, 0.0);
            for &i in &r.points {
                let Some(p) = cloud.positions.get(i as usize) else {
                    continue;
                };
                if let Some((d2, h)) = f.locate(p, opts.footprint_margin) {
                    k += 1;
                    over += (d2 <= opts.overlap_reach) as usize;
                    sum_h += h;
                    sum_d += (d2 * d2 + h * h).sqrt().min(opts.d_max);
                }
            }
            if k < opts.min_points {
                continue;
            }
            let offset = sum_h / k as f64;
            // Off the design plane and beside the polygon rather than over it: a neighbouring
            // parallel face (the partition face running up to a moved column's 5 cm strip, a
            // few centimetres in front of it), not this surface built elsewhere. A surface
            // built off its plane still lies over its polygon; one that grew in its plane
            // stays on it.
            let beside = 4 * over < k;
            if offset.abs() <= opts.max_offset && !(beside && offset.abs() > opts.coplanar_tol) {
                out.push(Candidate {
                    region: ri,
                    surface: si,
                    offset,
                    cost: sum_d / k as f64,
                });
            }
        }
    }
    out
}

/// True when two surfaces face opposite ways and their grown footprints overlap in plan.
fn antiparallel_overlap(a: &Footprint, b: &Footprint, cos_max: f64, margin: f64) -> bool {
    if a.s.frame.normal.dot(&b.s.frame.normal) > -cos_max {
        return false;
    }
    let mut bb = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
    for q in b.s.rings.iter().flatten() {
        let q = a.s.frame.to_2d(&b.s.frame.to_3d(q));
        bb[0] = [bb[0][0].min(q.x), bb[0][1].max(q.x)];
        bb[1] = [bb[1][0].min(q.y), bb[1][1].max(q.y)];
    }
    (0..2)
        .all(|k| bb[k][0] <= a.bbox[k][1] + 2.0 * margin && a.bbox[k][0] <= bb[k][1] + 2.0 * margin)
}

/// Overlap in plan, m, below which two opposite faces only meet at an edge.
const EDGE_CONTACT: f64 = 0.01;

/// Greedy global assignment by cost; returns, per surface, its regions.
fn assign(
    cands: &[Candidate],
    feet: &[Footprint],
    regions: &[Region],
    opts: &MatchOptions,
) -> Vec<Vec<usize>> {
    let cos_max = opts.max_angle_deg.to_radians().cos();
    let mut per_surface: Vec<Vec<Candidate>> = vec![Vec::new(); feet.len()];
    for c in cands {
        let mine = &per_surface[c.surface];
        if mine
            .first()
            .is_some_and(|a| (a.offset - c.offset).abs() > opts.coplanar_tol)
        {
            continue;
        }
        let fs = &feet[c.surface];
        let conflict = per_surface.iter().enumerate().any(|(t, theirs)| {
            t != c.surface
                && !theirs.is_empty()
                && antiparallel_overlap(fs, &feet[t], cos_max, opts.footprint_margin)
                && theirs.iter().any(|o| {
                    // One region on both faces of a thin element only where they lie over
                    // each other: faces that merely meet at an edge in plan (a partition's top
                    // beside the soffit of a beam raised to its height) share a coplanar
                    // region, which the points' footprints split.
                    if o.region == c.region {
                        return antiparallel_overlap(fs, &feet[t], cos_max, -EDGE_CONTACT);
                    }
                    // Order along this surface's normal must be the design's order.
                    let h = fs.s.frame.height(&feet[t].s.centroid);
                    let g = fs.s.frame.height(&regions[o.region].centroid)
                        - fs.s.frame.height(&regions[c.region].centroid);
                    g * h.signum() <= 0.0
                })
        });
        if !conflict {
            per_surface[c.surface].push(*c);
        }
    }
    per_surface
        .into_iter()
        .map(|v| v.into_iter().map(|c| c.region).collect())
        .collect()
}

/// Gives each point of each assigned region to the nearest (3D, to the polygon) of the surfaces
/// it was assigned to whose footprint holds it. Returns, per surface, (region, points).
fn split_points(
    assigned: &[Vec<usize>],
    feet: &[Footprint],
    cloud: &PointCloud,
    regions: &[Region],
    opts: &MatchOptions,
) -> Vec<Vec<(usize, Vec<u32>)>> {
    let mut owners: Vec<Vec<usize>> = vec![Vec::new(); regions.len()];
    for (s, rs) in assigned.iter().enumerate() {
        for &r in rs {
            owners[r].push(s);
        }
    }
    let mut out: Vec<Vec<(usize, Vec<u32>)>> = vec![Vec::new(); feet.len()];
    for (r, surfs) in owners.iter().enumerate() {
        if surfs.is_empty() {
            continue;
        }
        let mut parts: Vec<Vec<u32>> = vec![Vec::new(); surfs.len()];
        for &i in &regions[r].points {
            let Some(p) = cloud.positions.get(i as usize) else {
                continue;
            };
            let best = surfs
                .iter()
                .enumerate()
                .filter_map(|(k, &s)| {
                    feet[s]
                        .locate(p, opts.footprint_margin)
                        .map(|(d, h)| (k, d * d + h * h))
                })
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((k, _)) = best {
                parts[k].push(i);
            }
        }
        for (k, pts) in parts.into_iter().enumerate() {
            out[surfs[k]].push((r, pts));
        }
    }
    out
}

/// 2D grid of points in a surface's frame for truncated nearest-point queries.
struct PlaneGrid {
    grid: CellGrid<2, Vec<[f64; 3]>>,
}

impl PlaneGrid {
    fn new(pts: Vec<[f64; 3]>, cell: f64) -> Self {
        let mut min = [f64::INFINITY; 2];
        for p in &pts {
            for k in 0..2 {
                min[k] = min[k].min(p[k]);
            }
        }
        let mut grid = CellGrid::with_origin(cell, min);
        for p in pts {
            grid.push([p[0], p[1]], p);
        }
        PlaneGrid { grid }
    }

    /// Distance from (u, v, 0) to the nearest point, or `d_max` when none is nearer.
    fn nearest(&self, q: Point2<f64>, d_max: f64) -> f64 {
        let cell = self.grid.cell();
        let ci = self.grid.key([q.x, q.y]);
        let mut best = d_max * d_max;
        let rings = (d_max / cell).ceil() as i64 + 1;
        for k in 0..=rings {
            // Cells of ring k are at least (k - 1) cells away.
            let lower = ((k - 1).max(0) as f64) * cell;
            if lower * lower >= best {
                break;
            }
            for (c, pts) in self.grid.around(ci, k) {
                if (c[0] - ci[0]).abs() != k && (c[1] - ci[1]).abs() != k {
                    continue;
                }
                for p in pts {
                    let d2 = (p[0] - q.x).powi(2) + (p[1] - q.y).powi(2) + p[2] * p[2];
                    best = best.min(d2);
                }
            }
        }
        best.sqrt()
    }
}

/// Regular samples of the surface polygon, at most about 2000.
fn polygon_samples(f: &Footprint) -> Vec<Point2<f64>> {
    let step = (f.s.area.max(0.0) / 2000.0).sqrt().max(0.02);
    let mut out = Vec::new();
    let mut v = f.bbox[1][0] + step / 2.0;
    while v < f.bbox[1][1] {
        let mut u = f.bbox[0][0] + step / 2.0;
        while u < f.bbox[0][1] {
            let q = Point2::new(u, v);
            if f.distance_2d(&q) == 0.0 {
                out.push(q);
            }
            u += step;
        }
        v += step;
    }
    out
}

/// max(mean truncated distance samples → points, mean truncated distance points → polygon).
fn thesis_distance(f: &Footprint, cloud: &PointCloud, points: &[u32], d_max: f64) -> f64 {
    let local: Vec<[f64; 3]> = points
        .iter()
        .filter_map(|&i| cloud.positions.get(i as usize))
        .map(|p| {
            let q = f.s.frame.to_2d(p);
            [q.x, q.y, f.s.frame.height(p)]
        })
        .collect();
    if local.is_empty() {
        return d_max;
    }
    let to_poly = local
        .iter()
        .map(|p| {
            (f.distance_2d(&Point2::new(p[0], p[1])).powi(2) + p[2] * p[2])
                .sqrt()
                .min(d_max)
        })
        .sum::<f64>()
        / local.len() as f64;
    let samples = polygon_samples(f);
    let grid = PlaneGrid::new(local, 0.1);
    let to_points = if samples.is_empty() {
        0.0
    } else {
        samples.iter().map(|q| grid.nearest(*q, d_max)).sum::<f64>() / samples.len() as f64
    };
    to_poly.max(to_points)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{PlaneFrame, UnitVector3, Vector3};
    use crate::segment::cloud::tests::rect;
    use crate::segment::cloud::{grow_regions, RegionOptions};
    use rand::rngs::SmallRng;
    use rand::SeedableRng;

    const S: f64 = 0.025;
    const SIGMA: f64 = 0.003;

    /// Axis-aligned rectangle surface (`lo[axis] == hi[axis]`) with outward normal `sign` × axis.
    fn rect_surface(id: &str, element: usize, lo: [f64; 3], hi: [f64; 3], sign: f64) -> Surface {
        let axis = (0..3).find(|&i| (hi[i] - lo[i]).abs() < 1e-12).unwrap();
        let mut n = Vector3::zeros();
        n[axis] = sign;
        let c = Point3::from(std::array::from_fn(|i| 0.5 * (lo[i] + hi[i])));
        let frame = PlaneFrame::with_surface_axes(c, UnitVector3::new_normalize(n));
        let (a, b) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let corners = [
            (lo[a], lo[b]),
            (hi[a], lo[b]),
            (hi[a], hi[b]),
            (lo[a], hi[b]),
        ]
        .map(|(x, y)| {
            let mut p = c;
            p[a] = x;
            p[b] = y;
            frame.to_2d(&p)
        });
        let mut ring = corners.to_vec();
        let area2: f64 = (0..4)
            .map(|i| ring[i].x * ring[(i + 1) % 4].y - ring[(i + 1) % 4].x * ring[i].y)
            .sum();
        if area2 < 0.0 {
            ring.reverse();
        }
        let ext = |k: usize| {
            let it = ring.iter().map(|q| if k == 0 { q.x } else { q.y });
            [
                it.clone().fold(f64::INFINITY, f64::min),
                it.fold(f64::NEG_INFINITY, f64::max),
            ]
        };
        let extent = [ext(0), ext(1)];
        let area = (extent[0][1] - extent[0][0]) * (extent[1][1] - extent[1][0]);
        Surface {
            id: id.into(),
            element,
            frame,
            rings: vec![ring],
            centroid: c,
            area,
            extent,
            zone: None,
            zone_kind: None,
        }
    }

    /// The 6 outward faces of a solid box element.
    fn box_surfaces(element: usize, lo: [f64; 3], hi: [f64; 3]) -> Vec<Surface> {
        let mut out = Vec::new();
        for axis in 0..3 {
            for (k, (side, sign)) in [(lo[axis], -1.0), (hi[axis], 1.0)].into_iter().enumerate() {
                let (mut a, mut b) = (lo, hi);
                a[axis] = side;
                b[axis] = side;
                out.push(rect_surface(
                    &format!("e{element}:{}", 2 * axis + k),
                    element,
                    a,
                    b,
                    sign,
                ));
            }
        }
        out
    }

    /// The room's interior faces (normals into the room): floor and four walls.
    fn room_surfaces(element0: usize, lo: [f64; 3], hi: [f64; 3]) -> Vec<Surface> {
        box_surfaces(element0, lo, hi)
            .into_iter()
            .enumerate()
            .filter(|(k, _)| *k != 5)
            .map(|(k, mut s)| {
                s.frame = PlaneFrame::with_surface_axes(s.frame.origin, -s.frame.normal);
                s.element = element0 + k;
                s.id = format!("room:{k}");
                let corners: Vec<Point3<f64>> = s.rings[0]
                    .iter()
                    .map(|q| box_surfaces(0, lo, hi)[k].frame.to_3d(q))
                    .collect();
                let mut ring: Vec<Point2<f64>> = corners.iter().map(|p| s.frame.to_2d(p)).collect();
                let a2: f64 = (0..4)
                    .map(|i| ring[i].x * ring[(i + 1) % 4].y - ring[(i + 1) % 4].x * ring[i].y)
                    .sum();
                if a2 < 0.0 {
                    ring.reverse();
                }
                s.extent = [0, 1].map(|c| {
                    let it = ring.iter().map(|q| if c == 0 { q.x } else { q.y });
                    [
                        it.clone().fold(f64::INFINITY, f64::min),
                        it.fold(f64::NEG_INFINITY, f64::max),
                    ]
                });
                s.rings = vec![ring];
                s
            })
            .collect()
    }

    fn run(surfaces: &[Surface], pts: Vec<Point3<f64>>) -> (PointCloud, Vec<Region>, Matching) {
        let cloud = PointCloud {
            positions: pts,
            ..Default::default()
        };
        let regions = grow_regions(
            &cloud,
            &RegionOptions {
                radius: 3.0 * S,
                ..Default::default()
            },
        );
        let m = match_surfaces(surfaces, &cloud, &regions, &MatchOptions::default());
        (cloud, regions, m)
    }

    /// Mean of one coordinate over a match's points.
    fn mean(cloud: &PointCloud, m: &SurfaceMatch, k: usize) -> f64 {
        m.points
            .iter()
            .map(|&i| cloud.positions[i as usize][k])
            .sum::<f64>()
            / m.points.len() as f64
    }

    #[test]
    fn a_sliver_of_a_neighbours_region_is_no_match_for_a_strip() {
        // The region of the beam face above handed the strip only its top few points: the
        // strip's own points are found as for an unmatched strip, the sliver kept with them.
        let strip = rect_surface("c:0", 0, [1.0, 0.0, 0.0], [1.05, 0.0, 2.5], -1.0);
        let mut rng = SmallRng::seed_from_u64(11);
        let mut pts = Vec::new();
        rect(
            &mut rng,
            [1.0, 0.0, 0.0],
            [1.05, 0.0, 2.5],
            S,
            SIGMA,
            &mut pts,
        );
        let cloud = PointCloud {
            positions: pts,
            ..Default::default()
        };
        let sliver: Vec<u32> = (0..cloud.len() as u32)
            .filter(|&i| cloud.positions[i as usize].z > 2.4)
            .collect();
        assert!(sliver.len() < 20, "{} sliver points", sliver.len());
        let mut per = vec![Some(SurfaceMatch {
            regions: vec![7],
            distance: 0.0,
            region_label: "r7".into(),
            points: sliver,
        })];
        let feet = vec![Footprint::new(&strip)];
        direct_matches(&feet, &cloud, &mut per, &MatchOptions::default());
        let m = per[0].as_ref().unwrap();
        assert_eq!(m.region_label, "r7+direct");
        assert!(
            m.points.len() > cloud.len() / 2,
            "{} of {}",
            m.points.len(),
            cloud.len()
        );
    }

    /// A column top (design z 3.0) left unmatched and a neighbouring face `other` whose
    /// region owns a sampled sheet at `z` over x 0-1 m, run through [`direct_matches`].
    fn top_beside(other: &Surface, z: f64, seed: u64) -> (PointCloud, Vec<Option<SurfaceMatch>>) {
        let top = rect_surface("c:0", 0, [0.0, 0.0, 3.0], [0.3, 0.3, 3.0], 1.0);
        let mut rng = SmallRng::seed_from_u64(seed);
        let mut pts = Vec::new();
        rect(&mut rng, [0.0, 0.0, z], [1.0, 0.3, z], S, SIGMA, &mut pts);
        let cloud = PointCloud {
            positions: pts,
            ..Default::default()
        };
        let mut per = vec![
            None,
            Some(SurfaceMatch {
                regions: vec![3],
                distance: 0.0,
                region_label: "r3".into(),
                points: (0..cloud.len() as u32).collect(),
            }),
        ];
        let feet = vec![Footprint::new(&top), Footprint::new(other)];
        direct_matches(&feet, &cloud, &mut per, &MatchOptions::default());
        (cloud, per)
    }

    #[test]
    fn a_grown_column_top_is_taken_back_from_the_raised_beam_beside_it() {
        // The column grew 15 cm; the beam beside it was located 15 cm up, and its region ran
        // on over the column's top. Over the column's outline and off the beam's, on the
        // beam's plane, those points are the column top's, though they lie as far from its
        // design plane as from the beam's outline.
        let beam = rect_surface("b:0", 1, [0.3, 0.0, 3.15], [5.0, 0.3, 3.15], 1.0);
        let (cloud, per) = top_beside(&beam, 3.15, 13);
        let m = per[0].as_ref().expect("the column top is matched");
        let over = m
            .points
            .iter()
            .filter(|&&i| cloud.positions[i as usize].x < 0.3)
            .count();
        let under = cloud.positions.iter().filter(|p| p.x < 0.3).count();
        assert_eq!(
            over, under,
            "{over} of the {under} points over the column top"
        );
        assert!(per[1].as_ref().unwrap().points.len() + m.points.len() == cloud.len());
    }

    #[test]
    fn a_face_looking_the_other_way_keeps_its_points_over_a_strip() {
        // A beam underside (facing down) over a column top's outline in plan, 25 cm below
        // the top: its points are not the top's, however they project.
        let under = rect_surface("b:0", 1, [0.2, 0.0, 2.75], [5.0, 0.3, 2.75], -1.0);
        let (cloud, per) = top_beside(&under, 2.75, 17);
        assert_eq!(per[1].as_ref().unwrap().points.len(), cloud.len());
    }

    #[test]
    fn a_strip_that_grew_keeps_its_points_past_its_outline() {
        // A column's 5 cm strip, too thin for a region, built 30 cm taller than designed:
        // its points above the design top are its own, or its top would look observed there.
        let strip = rect_surface("c:0", 0, [1.0, 0.0, 0.0], [1.05, 0.0, 2.5], -1.0);
        let mut rng = SmallRng::seed_from_u64(9);
        let mut pts = Vec::new();
        rect(
            &mut rng,
            [1.0, 0.0, 0.0],
            [1.05, 0.0, 2.8],
            S,
            SIGMA,
            &mut pts,
        );
        let (cloud, _, m) = run(std::slice::from_ref(&strip), pts);
        let got = m.per_surface[0].as_ref().expect("the strip is matched");
        let top = got
            .points
            .iter()
            .map(|&i| cloud.positions[i as usize].z)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(top > 2.75, "{} ends at {top}", got.region_label);
    }

    #[test]
    fn a_parallel_face_beside_a_strip_is_not_the_strip() {
        // A column's 5 cm strip (x 1.00-1.05, facing -y at y = 0) whose own points are
        // missing, and a wall face 7 cm in front of its plane running up to it from the side.
        let strip = rect_surface("c:0", 0, [1.0, 0.0, 0.0], [1.05, 0.0, 2.5], -1.0);
        let mut rng = SmallRng::seed_from_u64(5);
        let mut pts = Vec::new();
        rect(
            &mut rng,
            [0.3, -0.07, 0.0],
            [0.99, -0.07, 2.5],
            S,
            SIGMA,
            &mut pts,
        );
        let (_, _, m) = run(std::slice::from_ref(&strip), pts.clone());
        assert!(
            m.per_surface[0]
                .as_ref()
                .is_none_or(|s| s.regions.is_empty()),
            "{:?}",
            m.per_surface[0].as_ref().map(|s| &s.region_label)
        );
        // The same strip grown to 30 cm in its own plane is still itself.
        let mut grown = Vec::new();
        rect(
            &mut rng,
            [0.75, 0.0, 0.0],
            [1.05, 0.0, 2.5],
            S,
            SIGMA,
            &mut grown,
        );
        let (_, _, m) = run(std::slice::from_ref(&strip), grown);
        assert!(m.per_surface[0]
            .as_ref()
            .is_some_and(|s| !s.regions.is_empty()));
    }

    #[test]
    fn room_and_thick_wall_faces_match_their_own_side() {
        let mut rng = SmallRng::seed_from_u64(21);
        let (lo, hi) = ([0.0, 0.0, 0.0], [3.0, 3.0, 2.5]);
        let mut surfaces = room_surfaces(0, lo, hi);
        // A free-standing 20 cm wall across the room, x in [1.4, 1.6], y in [0.5, 2.5].
        let w = box_surfaces(10, [1.4, 0.5, 0.0], [1.6, 2.5, 2.5]);
        surfaces.push(w[0].clone()); // x = 1.4, normal -x
        surfaces.push(w[1].clone()); // x = 1.6, normal +x
        let mut pts = Vec::new();
        // Room shell scanned as designed, minus the ceiling.
        rect(
            &mut rng,
            [0.0, 0.0, 0.0],
            [3.0, 3.0, 0.0],
            S,
            SIGMA,
            &mut pts,
        );
        for (a, b) in [
            ([0.0, 0.0, 0.0], [3.0, 0.0, 2.5]),
            ([0.0, 3.0, 0.0], [3.0, 3.0, 2.5]),
            ([0.0, 0.0, 0.0], [0.0, 3.0, 2.5]),
            ([3.0, 0.0, 0.0], [3.0, 3.0, 2.5]),
        ] {
            rect(&mut rng, a, b, S, SIGMA, &mut pts);
        }
        // The wall built 8 cm towards +x: each face is nearer its own design plane than the other's.
        rect(
            &mut rng,
            [1.48, 0.5, 0.0],
            [1.48, 2.5, 2.5],
            S,
            SIGMA,
            &mut pts,
        );
        rect(
            &mut rng,
            [1.68, 0.5, 0.0],
            [1.68, 2.5, 2.5],
            S,
            SIGMA,
            &mut pts,
        );
        let (cloud, _, m) = run(&surfaces, pts);
        let n = surfaces.len();
        let minus = m.per_surface[n - 2].as_ref().expect("wall -x face matched");
        let plus = m.per_surface[n - 1].as_ref().expect("wall +x face matched");
        assert!(
            (mean(&cloud, minus, 0) - 1.48).abs() < 0.01,
            "{}",
            mean(&cloud, minus, 0)
        );
        assert!(
            (mean(&cloud, plus, 0) - 1.68).abs() < 0.01,
            "{}",
            mean(&cloud, plus, 0)
        );
        assert!(
            (minus.distance - 0.08).abs() < 0.02 && (plus.distance - 0.08).abs() < 0.02,
            "{} {}",
            minus.distance,
            plus.distance
        );
        for (k, s) in m.per_surface[..5].iter().enumerate() {
            let s = s
                .as_ref()
                .unwrap_or_else(|| panic!("room surface {k} unmatched"));
            assert!(s.distance < 0.05, "room {k}: {}", s.distance);
        }
    }

    #[test]
    fn displaced_surface_matches_despite_nearer_facing_face() {
        let mut rng = SmallRng::seed_from_u64(22);
        // A: wall face at x = 4 facing -x; B: another element's face at x = 3.3 facing +x.
        let a = rect_surface("a:0", 0, [4.0, 0.0, 0.0], [4.0, 3.0, 2.5], -1.0);
        let b = rect_surface("b:0", 1, [3.3, 0.0, 0.0], [3.3, 3.0, 2.5], 1.0);
        let mut pts = Vec::new();
        // A built 0.4 m into the gap: 0.3 m from B's plane, 0.4 m from its own.
        rect(
            &mut rng,
            [3.6, 0.0, 0.0],
            [3.6, 3.0, 2.5],
            S,
            SIGMA,
            &mut pts,
        );
        rect(
            &mut rng,
            [3.3, 0.0, 0.0],
            [3.3, 3.0, 2.5],
            S,
            SIGMA,
            &mut pts,
        );
        let (cloud, regions, m) = run(&[a, b], pts);
        assert_eq!(regions.len(), 2);
        let ma = m.per_surface[0].as_ref().expect("A matched");
        let mb = m.per_surface[1].as_ref().expect("B matched");
        assert!((mean(&cloud, ma, 0) - 3.6).abs() < 0.005);
        assert!((mean(&cloud, mb, 0) - 3.3).abs() < 0.005);
        assert!((ma.distance - 0.4).abs() < 0.02, "{}", ma.distance);
        assert!(m.unmatched_regions.is_empty());
    }

    #[test]
    fn clutter_box_is_unmatched() {
        let mut rng = SmallRng::seed_from_u64(23);
        let floor = rect_surface("s:0", 0, [0.0, 0.0, 0.0], [3.0, 3.0, 0.0], 1.0);
        let wall = rect_surface("w:0", 1, [0.0, 3.0, 0.0], [3.0, 3.0, 2.5], -1.0);
        let mut pts = Vec::new();
        rect(
            &mut rng,
            [0.0, 0.0, 0.0],
            [3.0, 3.0, 0.0],
            S,
            SIGMA,
            &mut pts,
        );
        rect(
            &mut rng,
            [0.0, 3.0, 0.0],
            [3.0, 3.0, 2.5],
            S,
            SIGMA,
            &mut pts,
        );
        // A cupboard 0.3 m in front of the wall, 0.5 m tall: its back face is 0.3 m from the
        // wall plane and its top 0.5 m above the floor, both within max_offset.
        let before = pts.len();
        // Sides and top only: the underside stands on the floor, unseen.
        let (a, b) = ([1.0, 2.2, 0.0], [2.0, 2.7, 0.5]);
        for (p, q) in [
            ([a[0], a[1], a[2]], [b[0], a[1], b[2]]),
            ([a[0], b[1], a[2]], [b[0], b[1], b[2]]),
            ([a[0], a[1], a[2]], [a[0], b[1], b[2]]),
            ([b[0], a[1], a[2]], [b[0], b[1], b[2]]),
            ([a[0], a[1], b[2]], [b[0], b[1], b[2]]),
        ] {
            rect(&mut rng, p, q, S, SIGMA, &mut pts);
        }
        let clutter: std::collections::HashSet<u32> = (before as u32..pts.len() as u32).collect();
        let surfaces = [floor, wall];
        let (cloud, regions, m) = run(&surfaces, pts);
        assert!(regions.len() >= 6, "{} regions", regions.len());
        let matched: Vec<&SurfaceMatch> = m
            .per_surface
            .iter()
            .map(|s| s.as_ref().expect("matched"))
            .collect();
        for (s, d) in matched.iter().zip(&surfaces) {
            // Only the cupboard's crease band touching the floor (within plane_tol) may join.
            let stolen: Vec<f64> = s
                .points
                .iter()
                .filter(|i| clutter.contains(i))
                .map(|&i| d.frame.height(&cloud.positions[i as usize]).abs())
                .collect();
            assert!(
                stolen.iter().all(|h| *h < 0.02),
                "clutter in {}: {stolen:?}",
                s.region_label
            );
            assert!(stolen.len() < 200, "{} crease points", stolen.len());
            assert!(s.distance < 0.3, "{}", s.distance);
        }
        let clutter_regions = regions
            .iter()
            .filter(|r| r.points.iter().all(|i| clutter.contains(i)))
            .count();
        assert!(clutter_regions >= 4);
        assert_eq!(m.unmatched_regions.len(), regions.len() - 2);
    }

    #[test]
    fn flush_plane_is_split_by_footprint() {
        let mut rng = SmallRng::seed_from_u64(24);
        let wall = rect_surface("w:0", 0, [0.0, 0.0, 0.0], [2.0, 0.0, 2.5], -1.0);
        let col = rect_surface("c:0", 1, [2.0, 0.0, 0.0], [2.4, 0.0, 2.5], -1.0);
        let mut pts = Vec::new();
        rect(
            &mut rng,
            [0.0, 0.0, 0.0],
            [2.4, 0.0, 2.5],
            S,
            SIGMA,
            &mut pts,
        );
        let (cloud, regions, m) = run(&[wall, col], pts);
        assert_eq!(regions.len(), 1);
        let w = m.per_surface[0].as_ref().expect("wall");
        let c = m.per_surface[1].as_ref().expect("column");
        assert_eq!(w.region_label, "r0");
        assert_eq!(c.region_label, "r0");
        assert!(w
            .points
            .iter()
            .all(|&i| cloud.positions[i as usize].x <= 2.0 + 0.01));
        assert!(c
            .points
            .iter()
            .all(|&i| cloud.positions[i as usize].x >= 2.0 - 0.01));
        assert_eq!(w.points.len() + c.points.len(), regions[0].points.len());
        let frac = c.points.len() as f64 / regions[0].points.len() as f64;
        assert!((frac - 0.4 / 2.4).abs() < 0.02, "{frac}");
        assert!(
            w.distance < 0.03 && c.distance < 0.03,
            "{} {}",
            w.distance,
            c.distance
        );
    }

    #[test]
    fn a_partition_top_and_a_soffit_beside_it_share_their_coplanar_region() {
        // Walls 15 cm taller lift the beam: its soffit strip comes to the height of the
        // partition top it meets at an edge, and the two read as one region with no sign.
        let mut rng = SmallRng::seed_from_u64(31);
        let top = rect_surface("w:0", 0, [0.3, 0.0, 2.75], [3.0, 0.15, 2.75], 1.0);
        let soffit = rect_surface("b:0", 1, [0.0, -1.0, 2.75], [0.3, 1.0, 2.75], -1.0);
        let mut pts = Vec::new();
        rect(
            &mut rng,
            [0.3, 0.0, 2.75],
            [3.0, 0.15, 2.75],
            S,
            SIGMA,
            &mut pts,
        );
        rect(
            &mut rng,
            [0.0, -1.0, 2.75],
            [0.3, 1.0, 2.75],
            S,
            SIGMA,
            &mut pts,
        );
        let (cloud, regions, m) = run(&[top, soffit], pts);
        assert_eq!(regions.len(), 1);
        let t = m.per_surface[0].as_ref().expect("partition top");
        let b = m.per_surface[1].as_ref().expect("soffit");
        assert_eq!(
            (t.region_label.as_str(), b.region_label.as_str()),
            ("r0", "r0")
        );
        assert!(t
            .points
            .iter()
            .all(|&i| cloud.positions[i as usize].x >= 0.29));
        assert!(b
            .points
            .iter()
            .all(|&i| cloud.positions[i as usize].x <= 0.31));
    }

    #[test]
    fn occluded_wall_merges_its_regions_and_empty_surface_is_none() {
        let mut rng = SmallRng::seed_from_u64(25);
        let wall = rect_surface("w:0", 0, [0.0, 0.0, 0.0], [4.0, 0.0, 2.5], -1.0);
        let far = rect_surface("w:1", 1, [0.0, 8.0, 0.0], [4.0, 8.0, 2.5], -1.0);
        let mut pts = Vec::new();
        // A 0.6 m strip of the wall hidden behind something.
        rect(
            &mut rng,
            [0.0, 0.0, 0.0],
            [1.7, 0.0, 2.5],
            S,
            SIGMA,
            &mut pts,
        );
        rect(
            &mut rng,
            [2.3, 0.0, 0.0],
            [4.0, 0.0, 2.5],
            S,
            SIGMA,
            &mut pts,
        );
        let (_, regions, m) = run(&[wall, far], pts);
        assert_eq!(regions.len(), 2);
        let w = m.per_surface[0].as_ref().expect("wall");
        assert_eq!(w.regions, vec![0, 1]);
        assert_eq!(w.region_label, "r0+r1");
        assert_eq!(
            w.points.len(),
            regions[0].points.len() + regions[1].points.len()
        );
        // Samples in the hidden strip are up to 0.3 m from any point: mean ≈ 0.15 × 0.6 / 4.
        assert!(w.distance > 0.01 && w.distance < 0.05, "{}", w.distance);
        assert!(m.per_surface[1].is_none());
        assert!(m.unmatched_regions.is_empty());
    }
}
