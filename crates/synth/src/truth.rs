//! The truth of a case: visible design surfaces, their as-built counterparts, deltas, zones.

use super::building::{to_m, Building};
use super::grid::{axis_normal, contract_axes, plane_axes, CellGrid};
use super::pose::Pose;
use plumb::geom::iso_to_rows;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Absolute tolerance on a side length, m.
pub const LIMIT_ABS: f64 = 0.10;
/// Relative tolerance on a side length (fraction of the design length).
pub const LIMIT_REL: f64 = 0.02;
/// Visible cell-face patches smaller than this are dropped, m².
pub const MIN_AREA: f64 = 1.0e-6;

/// One connected visible patch of one element's skin, with its geometry.
#[derive(Debug, Clone)]
pub struct SkinSurface {
    /// `{element}:{k}`, k from 1 in the order documented at [`visible_skin`].
    pub id: String,
    /// Element name.
    pub element: String,
    /// Element index in [`Building::elements`].
    pub element_index: usize,
    /// Normal axis (0 x, 1 y, 2 z).
    pub axis: usize,
    /// Normal sign (±1).
    pub sign: i8,
    /// Plane coordinate along `axis`, m.
    pub plane: f64,
    /// The opening whose reveal this is, if any.
    pub opening: Option<String>,
    /// Index of the plane in the grid's breakpoints along `axis`.
    pub plane_idx: usize,
    /// In-plane grid cells of the patch (see `grid::plane_axes`).
    pub cells: Vec<(usize, usize)>,
    /// Cell-face rectangles `[[a0,a1],[b0,b1]]` along the in-plane axes (see `grid::plane_axes`).
    pub rects: Vec<[[f64; 2]; 2]>,
    /// Visible area, m².
    pub area: f64,
    /// Area centroid.
    pub centroid: [f64; 3],
    /// Contract measuring axes.
    pub axes: [[f64; 3]; 2],
    /// Extents along the axes.
    pub dims: [f64; 2],
    /// Extents along the axes in integer micrometres (exact).
    pub dims_um: [i64; 2],
    /// Bounding box minimum.
    pub bbox_min: [f64; 3],
    /// Bounding box maximum.
    pub bbox_max: [f64; 3],
}

impl SkinSurface {
    /// Outward unit normal.
    pub fn normal(&self) -> [f64; 3] {
        let n = axis_normal(self.axis, self.sign);
        [n.x, n.y, n.z]
    }
}

/// The exact visible skin of a building, one [`SkinSurface`] per connected visible patch of an
/// element's faces, with the grid it was computed on.
///
/// Numbering: per element, surfaces are ordered by normal (−x, +x, −y, +y, −z, +z), then by
/// plane position, then by the patch's lowest cell (along the first in-plane axis, then the
/// second, in x, y, z order); `k` counts from 1.
pub fn visible_skin(b: &Building) -> (CellGrid, Vec<SkinSurface>) {
    let grid = CellGrid::new(b);
    let mut counters = vec![0usize; b.elements.len()];
    let mut out = Vec::new();
    for p in grid.visible_patches() {
        let Some(el) = b.elements.get(p.element) else {
            continue;
        };
        let first = p.cells.first().copied();
        let Some(s) = surface_from_cells(
            &grid,
            el.name.clone(),
            p.element,
            p.axis,
            p.sign,
            p.plane_idx,
            p.cells,
        ) else {
            continue;
        };
        counters[p.element] += 1;
        let opening = reveal_of(b, &grid, &s, first, p.plane_idx);
        out.push(SkinSurface {
            id: format!("{}:{}", el.name, counters[p.element]),
            opening,
            ..s
        });
    }
    (grid, out)
}

fn surface_from_cells(
    grid: &CellGrid,
    element: String,
    element_index: usize,
    axis: usize,
    sign: i8,
    plane_idx: usize,
    cells: Vec<(usize, usize)>,
) -> Option<SkinSurface> {
    let (a, b) = plane_axes(axis);
    let plane = grid.plane_coord(axis, plane_idx);
    let rects: Vec<[[f64; 2]; 2]> = cells.iter().map(|&c| grid.cell_rect(axis, c)).collect();
    let mut area = 0.0;
    let mut c = [0.0; 3];
    let mut lo = [i64::MAX; 3];
    let mut hi = [i64::MIN; 3];
    for (r, &(i, j)) in rects.iter().zip(&cells) {
        let w = (r[0][1] - r[0][0]) * (r[1][1] - r[1][0]);
        area += w;
        c[a] += w * 0.5 * (r[0][0] + r[0][1]);
        c[b] += w * 0.5 * (r[1][0] + r[1][1]);
        lo[a] = lo[a].min(grid.breaks[a][i]);
        hi[a] = hi[a].max(grid.breaks[a][i + 1]);
        lo[b] = lo[b].min(grid.breaks[b][j]);
        hi[b] = hi[b].max(grid.breaks[b][j + 1]);
    }
    if area < MIN_AREA {
        return None;
    }
    c[a] /= area;
    c[b] /= area;
    c[axis] = plane;
    lo[axis] = grid.breaks[axis][plane_idx];
    hi[axis] = lo[axis];
    let axes = contract_axes(axis, sign);
    // Contract axes of an axis-aligned face are ± world axes: the extent is the box side.
    let ext = |v: &plumb::geom::Vector3<f64>| {
        let w = (0..3)
            .max_by(|&i, &j| v[i].abs().total_cmp(&v[j].abs()))
            .unwrap_or(0);
        hi[w] - lo[w]
    };
    let dims_um = [ext(&axes[0]), ext(&axes[1])];
    Some(SkinSurface {
        id: String::new(),
        element,
        element_index,
        axis,
        sign,
        plane,
        plane_idx,
        cells,
        opening: None,
        dims: dims_um.map(to_m),
        dims_um,
        axes: axes.map(|v| [v.x, v.y, v.z]),
        rects,
        area,
        centroid: c,
        bbox_min: lo.map(to_m),
        bbox_max: hi.map(to_m),
    })
}

/// The opening whose cut box holds the empty cell in front of the patch, if it is one of the
/// element's openings: the patch is then a reveal of it.
fn reveal_of(
    b: &Building,
    grid: &CellGrid,
    s: &SkinSurface,
    cell: Option<(usize, usize)>,
    plane_idx: usize,
) -> Option<String> {
    let cell = cell?;
    let (a, bb) = plane_axes(s.axis);
    let front = if s.sign > 0 {
        plane_idx
    } else {
        plane_idx.checked_sub(1)?
    };
    let mid = |axis: usize, i: usize| -> Option<f64> {
        let br = &grid.breaks[axis];
        Some(0.5 * (to_m(*br.get(i)?) + to_m(*br.get(i + 1)?)))
    };
    let mut p = [0.0; 3];
    p[s.axis] = mid(s.axis, front)?;
    p[a] = mid(a, cell.0)?;
    p[bb] = mid(bb, cell.1)?;
    b.openings
        .iter()
        .filter(|o| o.host == s.element_index)
        .find(|o| {
            let bx = o.bounds.aabb();
            (0..3).all(|i| bx.min[i] < p[i] && p[i] < bx.max[i])
        })
        .map(|o| o.id.clone())
}

/// Zone of a surface: the point 2 cm in front of its centroid is in a room (interior, that
/// room), outside the envelope or on its boundary (exterior, `z_ext_1`), or neither (null).
pub fn zone_of(
    b: &Building,
    centroid: [f64; 3],
    normal: [f64; 3],
) -> (Option<String>, Option<String>) {
    let p = [0, 1, 2].map(|i| centroid[i] + 0.02 * normal[i]);
    for r in &b.rooms {
        let bx = r.bounds.aabb();
        if (0..3).all(|i| bx.min[i] <= p[i] && p[i] <= bx.max[i]) {
            return (Some(r.name.clone()), Some("interior".into()));
        }
    }
    let env = b.envelope.aabb();
    if (0..3).all(|i| env.min[i] < p[i] && p[i] < env.max[i]) {
        (None, None)
    } else {
        (Some("z_ext_1".into()), Some("exterior".into()))
    }
}

/// Zone of a whole surface: the area-weighted majority of [`zone_of`] over its cells, so that a
/// U-shaped column face whose centroid falls behind a partition still takes the rooms it faces.
/// Ties go to the first label in sorted order (null, then zone names).
pub fn zone_of_surface(b: &Building, s: &SkinSurface) -> (Option<String>, Option<String>) {
    let (a0, a1) = super::grid::plane_axes(s.axis);
    let normal = s.normal();
    let mut votes: BTreeMap<(Option<String>, Option<String>), f64> = BTreeMap::new();
    for r in &s.rects {
        let mut c = [0.0; 3];
        c[s.axis] = s.plane;
        c[a0] = 0.5 * (r[0][0] + r[0][1]);
        c[a1] = 0.5 * (r[1][0] + r[1][1]);
        let area = (r[0][1] - r[0][0]) * (r[1][1] - r[1][0]);
        *votes.entry(zone_of(b, c, normal)).or_default() += area;
    }
    let best = votes.iter().fold(
        None::<(&(Option<String>, Option<String>), f64)>,
        |acc, (k, &w)| match acc {
            Some((_, bw)) if bw >= w - 1e-12 => acc,
            _ => Some((k, w)),
        },
    );
    best.map(|(k, _)| k.clone()).unwrap_or((None, None))
}

/// Number of limits (|Δ| > 0.10 m, |Δ|/design > 2 %) one side length exceeds.
pub fn side_foul(design: f64, delta: f64) -> u8 {
    u8::from(delta.abs() > LIMIT_ABS) + u8::from(design > 0.0 && delta.abs() / design > LIMIT_REL)
}

/// Per-axis piecewise-linear maps from as-built to design coordinates, from the element boxes
/// (which keep their order in every variant).
struct AxisMaps([Vec<(f64, f64)>; 3]);

impl AxisMaps {
    fn new(design: &Building, built: &Building) -> AxisMaps {
        let mut maps: [Vec<(f64, f64)>; 3] = Default::default();
        for be in &built.elements {
            let Some(de) = design.elements.iter().find(|d| d.name == be.name) else {
                continue;
            };
            for (a, m) in maps.iter_mut().enumerate() {
                m.push((to_m(be.bounds.min[a]), to_m(de.bounds.min[a])));
                m.push((to_m(be.bounds.max[a]), to_m(de.bounds.max[a])));
            }
        }
        for m in &mut maps {
            m.sort_by(|p, q| p.0.total_cmp(&q.0));
            m.dedup_by(|p, q| (p.0 - q.0).abs() < 1e-9);
        }
        AxisMaps(maps)
    }

    fn map(&self, axis: usize, v: f64) -> f64 {
        let m = &self.0[axis];
        let i = m.partition_point(|p| p.0 <= v);
        match (i.checked_sub(1).and_then(|j| m.get(j)), m.get(i)) {
            (Some(&(x0, y0)), Some(&(x1, y1))) if x1 > x0 => y0 + (v - x0) * (y1 - y0) / (x1 - x0),
            (Some(&(x0, y0)), _) => y0 + (v - x0),
            (None, Some(&(x1, y1))) => y1 + (v - x1),
            (None, None) => v,
        }
    }
}

/// Overlap area of a built surface mapped into design coordinates with a design surface.
fn mapped_overlap(maps: &AxisMaps, d: &SkinSurface, bs: &SkinSurface) -> f64 {
    if (maps.map(d.axis, bs.plane) - d.plane).abs() > 1e-6 {
        return 0.0;
    }
    let (a, b) = plane_axes(d.axis);
    let mut sum = 0.0;
    for rb in &bs.rects {
        let m = [
            [maps.map(a, rb[0][0]), maps.map(a, rb[0][1])],
            [maps.map(b, rb[1][0]), maps.map(b, rb[1][1])],
        ];
        for rd in &d.rects {
            let w = (m[0][1].min(rd[0][1]) - m[0][0].max(rd[0][0])).max(0.0);
            let h = (m[1][1].min(rd[1][1]) - m[1][0].max(rd[1][0])).max(0.0);
            sum += w * h;
        }
    }
    sum
}

/// For each design surface, the index of its as-built counterpart: the reveal of the same
/// opening on the same side, or else the built patch of the same element and normal whose area,
/// mapped back to design coordinates, overlaps it most (one-to-one, largest overlaps first).
pub fn correspond(
    design: &Building,
    ds: &[SkinSurface],
    built: &Building,
    bs: &[SkinSurface],
) -> Vec<Option<usize>> {
    let maps = AxisMaps::new(design, built);
    let mut out = vec![None; ds.len()];
    let mut taken = vec![false; bs.len()];
    let mut cands = Vec::new();
    for (i, d) in ds.iter().enumerate() {
        for (j, b) in bs.iter().enumerate() {
            if b.element != d.element || b.axis != d.axis || b.sign != d.sign {
                continue;
            }
            match (&d.opening, &b.opening) {
                (Some(x), Some(y)) if x == y => cands.push((f64::INFINITY, i, j)),
                (None, None) => {
                    let o = mapped_overlap(&maps, d, b);
                    if o > MIN_AREA {
                        cands.push((o, i, j));
                    }
                }
                _ => {}
            }
        }
    }
    cands.sort_by(|p, q| q.0.total_cmp(&p.0).then(p.1.cmp(&q.1)).then(p.2.cmp(&q.2)));
    for (_, i, j) in cands {
        if out[i].is_none() && !taken[j] {
            out[i] = Some(j);
            taken[j] = true;
        }
    }
    out
}

/// One design surface with its truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthSurface {
    /// Design surface id `{element}:{k}`.
    pub id: String,
    /// Element name.
    pub element: String,
    /// Correspondence key: `{element}/{normal}/reveal:{opening}` or `{element}/{normal}/face`.
    pub role: String,
    /// Opening whose reveal this is.
    pub opening: Option<String>,
    /// Outward unit normal.
    pub normal: [f64; 3],
    /// Plane offset (normal · x).
    pub plane_offset: f64,
    /// Visible design area, m².
    pub area: f64,
    /// Area centroid.
    pub centroid: [f64; 3],
    /// Contract measuring axes.
    pub axes: [[f64; 3]; 2],
    /// Design side lengths along the axes.
    pub design_dims: [f64; 2],
    /// Bounding box minimum.
    pub bbox_min: [f64; 3],
    /// Bounding box maximum.
    pub bbox_max: [f64; 3],
    /// Zone name.
    pub zone: Option<String>,
    /// `exterior`, `interior`, or null.
    pub zone_kind: Option<String>,
    /// Id of the as-built counterpart in [`Truth::built`].
    pub built_id: Option<String>,
    /// As-built side lengths; None when the surface was not built (a walled-up opening).
    pub built_dims: Option<[f64; 2]>,
    /// As-built visible area.
    pub built_area: Option<f64>,
    /// built − design per side, m.
    pub delta: Option<[f64; 2]>,
    /// delta / design per side, %.
    pub delta_pct: Option<[f64; 2]>,
    /// Number of limits exceeded, max over the two sides (0..2).
    pub foul: u8,
    /// Fraction of the built counterpart's area observed by a scan (1.0 in the plain truth).
    pub visible_fraction: f64,
}

/// One as-built visible surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BuiltSurface {
    /// Built surface id `{element}:{k}` (numbered on the built skin).
    pub id: String,
    /// Element name.
    pub element: String,
    /// Opening whose reveal this is.
    pub opening: Option<String>,
    /// Outward unit normal.
    pub normal: [f64; 3],
    /// Plane offset (normal · x).
    pub plane_offset: f64,
    /// Area, m².
    pub area: f64,
    /// Area centroid (design frame).
    pub centroid: [f64; 3],
    /// Side lengths along the contract axes.
    pub dims: [f64; 2],
    /// The design surface it builds, if any.
    pub design_id: Option<String>,
}

/// Summary counts of a case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthSummary {
    /// Number of visible design surfaces.
    pub surfaces: usize,
    /// Design surfaces with a built counterpart.
    pub matched: usize,
    /// Design surfaces without a built counterpart.
    pub missing: usize,
    /// Matched design surfaces with foul ≥ 1.
    pub out_of_limits: usize,
    /// Of those, the exterior ones.
    pub exterior_out_of_limits: usize,
    /// Of those, the interior ones.
    pub interior_out_of_limits: usize,
    /// No matched surface is out of limits.
    pub compliant: bool,
}

/// The truth of a design/as-built pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Case name.
    pub case: String,
    /// Number of design elements.
    pub elements: usize,
    /// Visible design surfaces with their as-built truth.
    pub surfaces: Vec<TruthSurface>,
    /// As-built visible surfaces.
    pub built: Vec<BuiltSurface>,
    /// Physically separable planar regions of the as-built skin (coplanar same-orientation
    /// surfaces sharing an edge merged): what segmenting a group-less scan mesh must find.
    pub mesh_regions: usize,
    /// The same count for the design skin.
    pub design_mesh_regions: usize,
    /// Net room areas of the design (zone name, m²).
    pub room_areas: Vec<(String, f64)>,
    /// Net room areas as built.
    pub built_room_areas: Vec<(String, f64)>,
    /// Counts.
    pub summary: TruthSummary,
    /// Scan → design transform (row-major 4x4), once a pose is chosen.
    pub scan_to_design: Option<[[f64; 4]; 4]>,
}

fn normal_name(axis: usize, sign: i8) -> String {
    format!(
        "{}{}",
        if sign < 0 { '-' } else { '+' },
        ['x', 'y', 'z'][axis]
    )
}

fn built_surface(s: &SkinSurface, design_id: Option<String>) -> BuiltSurface {
    BuiltSurface {
        id: s.id.clone(),
        element: s.element.clone(),
        opening: s.opening.clone(),
        normal: s.normal(),
        plane_offset: f64::from(s.sign) * s.plane + 0.0,
        area: s.area,
        centroid: s.centroid,
        dims: s.dims,
        design_id,
    }
}

impl Truth {
    /// The truth of building `built` against `design`, computed on their own cell grids.
    pub fn new(case: &str, design: &Building, built: &Building) -> Truth {
        let (dgrid, ds) = visible_skin(design);
        let (bgrid, bs) = visible_skin(built);
        let corr = correspond(design, &ds, built, &bs);
        let mut back: Vec<Option<String>> = vec![None; bs.len()];
        let surfaces: Vec<TruthSurface> = ds
            .iter()
            .zip(&corr)
            .map(|(d, c)| {
                let b = c.and_then(|j| bs.get(j));
                if let (Some(j), Some(_)) = (c, b) {
                    back[*j] = Some(d.id.clone());
                }
                let delta = b.map(|b| {
                    [
                        to_m(b.dims_um[0] - d.dims_um[0]),
                        to_m(b.dims_um[1] - d.dims_um[1]),
                    ]
                });
                let foul = delta.map_or(0, |dl| {
                    side_foul(d.dims[0], dl[0]).max(side_foul(d.dims[1], dl[1]))
                });
                let (zone, zone_kind) = zone_of_surface(design, d);
                let role = match &d.opening {
                    Some(o) => {
                        format!("{}/{}/reveal:{}", d.element, normal_name(d.axis, d.sign), o)
                    }
                    None => format!("{}/{}/face", d.element, normal_name(d.axis, d.sign)),
                };
                TruthSurface {
                    id: d.id.clone(),
                    element: d.element.clone(),
                    role,
                    opening: d.opening.clone(),
                    normal: d.normal(),
                    plane_offset: f64::from(d.sign) * d.plane + 0.0,
                    area: d.area,
                    centroid: d.centroid,
                    axes: d.axes,
                    design_dims: d.dims,
                    bbox_min: d.bbox_min,
                    bbox_max: d.bbox_max,
                    zone,
                    zone_kind,
                    built_id: b.map(|b| b.id.clone()),
                    built_dims: b.map(|b| b.dims),
                    built_area: b.map(|b| b.area),
                    delta,
                    delta_pct: delta
                        .map(|dl| [100.0 * dl[0] / d.dims[0], 100.0 * dl[1] / d.dims[1]]),
                    foul,
                    visible_fraction: 1.0,
                }
            })
            .collect();
        let built_out = bs
            .iter()
            .zip(back)
            .map(|(s, d)| built_surface(s, d))
            .collect();
        let summary = summarize(&surfaces);
        Truth {
            case: case.to_string(),
            elements: design.elements.len(),
            surfaces,
            built: built_out,
            mesh_regions: bgrid.merged_regions().len(),
            design_mesh_regions: dgrid.merged_regions().len(),
            room_areas: design.room_areas(),
            built_room_areas: built.room_areas(),
            summary,
            scan_to_design: None,
        }
    }

    /// The truth with a chosen scan pose recorded.
    pub fn with_pose(mut self, pose: &Pose) -> Truth {
        self.scan_to_design = Some(iso_to_rows(&pose.scan_to_design()));
        self
    }

    /// The truth with each design surface's `visible_fraction` taken from a scan of the
    /// as-built building (0 for surfaces that were not built), and the scan's pose.
    pub fn with_scan(mut self, scan: &super::scan::SampledScan) -> Truth {
        for s in &mut self.surfaces {
            s.visible_fraction = s
                .built_id
                .as_ref()
                .and_then(|id| scan.visible_fraction.get(id))
                .copied()
                .unwrap_or(0.0);
        }
        self.scan_to_design = Some(scan.scan_to_design);
        self
    }

    /// The design surface with this id.
    pub fn surface(&self, id: &str) -> Option<&TruthSurface> {
        self.surfaces.iter().find(|s| s.id == id)
    }

    /// Total visible design area, m².
    pub fn design_area(&self) -> f64 {
        self.surfaces.iter().map(|s| s.area).sum()
    }

    /// Total visible as-built area, m².
    pub fn built_area(&self) -> f64 {
        self.built.iter().map(|s| s.area).sum()
    }
}

fn summarize(surfaces: &[TruthSurface]) -> TruthSummary {
    let matched = surfaces.iter().filter(|s| s.built_dims.is_some()).count();
    let foul: Vec<&TruthSurface> = surfaces
        .iter()
        .filter(|s| s.built_dims.is_some() && s.foul >= 1)
        .collect();
    let kind = |k: &str| {
        foul.iter()
            .filter(|s| s.zone_kind.as_deref() == Some(k))
            .count()
    };
    TruthSummary {
        surfaces: surfaces.len(),
        matched,
        missing: surfaces.len() - matched,
        out_of_limits: foul.len(),
        exterior_out_of_limits: kind("exterior"),
        interior_out_of_limits: kind("interior"),
        compliant: foul.is_empty(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BuildingParams;

    #[test]
    fn two_storeys_stack_into_a_sound_building() {
        let p = BuildingParams::thesis().with_storeys(2);
        let b = Building::new(&p);
        assert!(b.problems().is_empty(), "{:?}", b.problems());
        assert_eq!(b.elements.len(), 40);
        assert_eq!(b.rooms.len(), 4);
        assert_eq!(b.openings.len(), 10);
        // The upper slab sits on the columns below; the upper columns on it.
        let z = |name: &str| b.elements[b.element_index(name).unwrap()].bounds;
        assert_eq!(z("s2").min[2], z("c1").max[2]);
        assert_eq!(z("c7").min[2], z("s2").max[2]);
        // A taller ground storey raises the whole storey above it; the truth still pairs
        // every design surface with its built counterpart.
        let t = Truth::new("x2_3", &b, &Building::new(&p.variant(3)));
        assert!(t.surfaces.iter().all(|s| s.built_id.is_some()));
    }

    #[test]
    fn foul_counts_each_limit() {
        assert_eq!(side_foul(4.90, 0.06), 0);
        assert_eq!(side_foul(2.60, 0.15), 2);
        assert_eq!(side_foul(10.0, 0.15), 1); // 15 cm but 1.5 %
        assert_eq!(side_foul(2.0, 0.05), 1); // 5 cm but 2.5 %
        assert_eq!(side_foul(4.90, -0.55), 2);
    }

    #[test]
    fn zones_follow_the_front_point() {
        let b = super::super::thesis_design();
        assert_eq!(
            zone_of(&b, [0.25, 1.0, 1.0], [1.0, 0.0, 0.0]).0.as_deref(),
            Some("z_in_1")
        );
        assert_eq!(
            zone_of(&b, [0.05, 1.0, 1.0], [-1.0, 0.0, 0.0]).1.as_deref(),
            Some("exterior")
        );
        assert_eq!(zone_of(&b, [2.0, 3.32, 2.6], [0.0, 0.0, 1.0]).0, None);
        assert_eq!(
            zone_of(&b, [2.0, 6.0, 0.0], [0.0, 0.0, 1.0]).0.as_deref(),
            Some("z_in_2")
        );
    }

    #[test]
    fn identical_buildings_correspond_one_to_one() {
        let b = super::super::thesis_design();
        let (_, s) = visible_skin(&b);
        let c = correspond(&b, &s, &b, &s);
        assert!(c.iter().enumerate().all(|(i, j)| *j == Some(i)));
    }
}
