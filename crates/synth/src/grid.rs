//! Coordinate compression of a building of boxes: the exact visible skin, element boundaries.
//!
//! Every box breakpoint along each axis makes a grid of cells; each cell is empty or belongs
//! to exactly one element (openings cleared from their host). A cell face between element E
//! and an empty cell is visible skin of E; between E and another element it is hidden.

use super::building::{to_m, Building, IBox};
use plumb::geom::{surface_axes, UnitVector3, Vector3};
use plumb::mesh::{Face, Mesh};
use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};

/// The in-plane axes of a face normal to `axis`, in increasing order.
pub fn plane_axes(axis: usize) -> (usize, usize) {
    match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

/// The unit outward normal of a face normal to `axis` with this sign.
pub fn axis_normal(axis: usize, sign: i8) -> Vector3<f64> {
    let mut n = Vector3::zeros();
    n[axis] = f64::from(sign);
    n
}

/// The labelled cell grid of a building.
#[derive(Debug, Clone)]
pub struct CellGrid {
    /// Breakpoints along x, y, z (micrometres, sorted, unique).
    pub breaks: [Vec<i64>; 3],
    /// Cell labels, x fastest: 0 empty, `e + 1` element `e`.
    pub labels: Vec<u16>,
}

/// A cell face key: (label, axis, sign, plane breakpoint index).
pub type FaceKey = (u16, usize, i8, usize);

/// One connected planar patch of cell faces.
#[derive(Debug, Clone)]
pub struct Patch {
    /// Element index (label − 1), or `usize::MAX` when the patch ignores elements.
    pub element: usize,
    /// Normal axis.
    pub axis: usize,
    /// Normal sign.
    pub sign: i8,
    /// Index of the plane in `breaks[axis]`.
    pub plane_idx: usize,
    /// In-plane cells (index along the first, then the second in-plane axis), sorted.
    pub cells: Vec<(usize, usize)>,
}

impl CellGrid {
    /// The grid of a building.
    pub fn new(b: &Building) -> CellGrid {
        let mut breaks: [Vec<i64>; 3] = Default::default();
        let boxes = b
            .elements
            .iter()
            .map(|e| e.bounds)
            .chain(b.openings.iter().map(|o| o.bounds));
        for bx in boxes {
            for (a, br) in breaks.iter_mut().enumerate() {
                br.push(bx.min[a]);
                br.push(bx.max[a]);
            }
        }
        for br in &mut breaks {
            br.sort_unstable();
            br.dedup();
        }
        let n = [
            breaks[0].len().saturating_sub(1),
            breaks[1].len().saturating_sub(1),
            breaks[2].len().saturating_sub(1),
        ];
        let mut g = CellGrid {
            breaks,
            labels: vec![0; n[0] * n[1] * n[2]],
        };
        for (e, el) in b.elements.iter().enumerate() {
            let label = (e + 1) as u16;
            g.for_cells(&el.bounds, |l| *l = label);
        }
        for o in &b.openings {
            let host = (o.host + 1) as u16;
            g.for_cells(&o.bounds, |l| {
                if *l == host {
                    *l = 0;
                }
            });
        }
        g
    }

    /// Number of cells along each axis.
    pub fn dims(&self) -> [usize; 3] {
        [
            self.breaks[0].len() - 1,
            self.breaks[1].len() - 1,
            self.breaks[2].len() - 1,
        ]
    }

    fn index(&self, c: [usize; 3]) -> usize {
        let n = self.dims();
        c[0] + n[0] * (c[1] + n[1] * c[2])
    }

    /// Label of a cell; cells outside the grid are empty.
    pub fn label(&self, c: [isize; 3]) -> u16 {
        let n = self.dims();
        if (0..3).any(|a| c[a] < 0 || c[a] as usize >= n[a]) {
            return 0;
        }
        self.labels[self.index([c[0] as usize, c[1] as usize, c[2] as usize])]
    }

    fn range(&self, axis: usize, lo: i64, hi: i64) -> std::ops::Range<usize> {
        let br = &self.breaks[axis];
        br.partition_point(|&v| v < lo)..br.partition_point(|&v| v < hi)
    }

    fn for_cells(&mut self, bx: &IBox, mut f: impl FnMut(&mut u16)) {
        let (rx, ry, rz) = (
            self.range(0, bx.min[0], bx.max[0]),
            self.range(1, bx.min[1], bx.max[1]),
            self.range(2, bx.min[2], bx.max[2]),
        );
        for k in rz {
            for j in ry.clone() {
                for i in rx.clone() {
                    let idx = self.index([i, j, k]);
                    f(&mut self.labels[idx]);
                }
            }
        }
    }

    /// Every boundary cell face of an element, keyed by (label, axis, sign, plane), with its
    /// in-plane cell. `visible_only` keeps faces towards empty cells only.
    pub fn boundary_faces(&self, visible_only: bool) -> BTreeMap<FaceKey, Vec<(usize, usize)>> {
        let n = self.dims();
        let mut out: BTreeMap<FaceKey, Vec<(usize, usize)>> = BTreeMap::new();
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let c = [i, j, k];
                    let l = self.labels[self.index(c)];
                    if l == 0 {
                        continue;
                    }
                    for axis in 0..3 {
                        for sign in [-1i8, 1] {
                            let mut nb = [i as isize, j as isize, k as isize];
                            nb[axis] += isize::from(sign);
                            let m = self.label(nb);
                            if m == l || (visible_only && m != 0) {
                                continue;
                            }
                            let plane = if sign > 0 { c[axis] + 1 } else { c[axis] };
                            let (a, b) = plane_axes(axis);
                            out.entry((l, axis, sign, plane))
                                .or_default()
                                .push((c[a], c[b]));
                        }
                    }
                }
            }
        }
        out
    }

    /// Connected components (4-neighbour in the plane) of visible faces, per element.
    pub fn visible_patches(&self) -> Vec<Patch> {
        let mut out = Vec::new();
        for ((l, axis, sign, plane_idx), cells) in self.boundary_faces(true) {
            for comp in components(&cells) {
                out.push(Patch {
                    element: usize::from(l) - 1,
                    axis,
                    sign,
                    plane_idx,
                    cells: comp,
                });
            }
        }
        out
    }

    /// Connected components of visible faces ignoring which element they belong to: the
    /// physically separable planar regions of the skin.
    pub fn merged_regions(&self) -> Vec<Patch> {
        let mut by_plane: BTreeMap<(usize, i8, usize), Vec<(usize, usize)>> = BTreeMap::new();
        for ((_, axis, sign, plane), cells) in self.boundary_faces(true) {
            by_plane
                .entry((axis, sign, plane))
                .or_default()
                .extend(cells);
        }
        let mut out = Vec::new();
        for ((axis, sign, plane_idx), cells) in by_plane {
            for comp in components(&cells) {
                out.push(Patch {
                    element: usize::MAX,
                    axis,
                    sign,
                    plane_idx,
                    cells: comp,
                });
            }
        }
        out
    }

    /// The in-plane rectangle of a cell face: `[[a0, a1], [b0, b1]]` in metres along the two
    /// in-plane axes of `axis`.
    pub fn cell_rect(&self, axis: usize, cell: (usize, usize)) -> [[f64; 2]; 2] {
        let (a, b) = plane_axes(axis);
        [
            [
                to_m(self.breaks[a][cell.0]),
                to_m(self.breaks[a][cell.0 + 1]),
            ],
            [
                to_m(self.breaks[b][cell.1]),
                to_m(self.breaks[b][cell.1 + 1]),
            ],
        ]
    }

    /// Plane coordinate (metres) of a patch.
    pub fn plane_coord(&self, axis: usize, plane_idx: usize) -> f64 {
        to_m(self.breaks[axis][plane_idx])
    }

    /// Cell index containing the point `p` (metres), when inside the grid.
    pub fn cell_of(&self, p: [f64; 3]) -> Option<[usize; 3]> {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let v = (p[a] * super::building::UM).round() as i64;
            let br = &self.breaks[a];
            let i = br.partition_point(|&x| x <= v);
            if i == 0 || i >= br.len() {
                return None;
            }
            c[a] = i - 1;
        }
        Some(c)
    }
}

/// 4-neighbour connected components of a set of grid cells, each sorted.
pub fn components(cells: &[(usize, usize)]) -> Vec<Vec<(usize, usize)>> {
    let set: HashSet<(usize, usize)> = cells.iter().copied().collect();
    let mut sorted: Vec<(usize, usize)> = set.iter().copied().collect();
    sorted.sort_unstable();
    let mut seen: HashSet<(usize, usize)> = HashSet::new();
    let mut out = Vec::new();
    for &start in &sorted {
        if !seen.insert(start) {
            continue;
        }
        let mut comp = vec![start];
        let mut queue = VecDeque::from([start]);
        while let Some((i, j)) = queue.pop_front() {
            let nbs = [
                (i.wrapping_sub(1), j),
                (i + 1, j),
                (i, j.wrapping_sub(1)),
                (i, j + 1),
            ];
            for nb in nbs {
                if set.contains(&nb) && seen.insert(nb) {
                    comp.push(nb);
                    queue.push_back(nb);
                }
            }
        }
        comp.sort_unstable();
        out.push(comp);
    }
    out
}

/// Greedy cover of a cell set by maximal rectangles: `(i0, i1, j0, j1)` half-open cell ranges.
pub fn greedy_rects(cells: &[(usize, usize)]) -> Vec<(usize, usize, usize, usize)> {
    let mut left: HashSet<(usize, usize)> = cells.iter().copied().collect();
    let mut order: Vec<(usize, usize)> = left.iter().copied().collect();
    // Scan along the second axis first so that long wall faces become single rectangles.
    order.sort_unstable_by_key(|&(i, j)| (j, i));
    let mut out = Vec::new();
    for (i, j) in order {
        if !left.contains(&(i, j)) {
            continue;
        }
        let mut i1 = i + 1;
        while left.contains(&(i1, j)) {
            i1 += 1;
        }
        let mut j1 = j + 1;
        while (i..i1).all(|x| left.contains(&(x, j1))) {
            j1 += 1;
        }
        for jj in j..j1 {
            for ii in i..i1 {
                left.remove(&(ii, jj));
            }
        }
        out.push((i, i1, j, j1));
    }
    out
}

/// Corner positions (metres) of an in-plane rectangle, counter-clockwise seen from the side the
/// outward normal points to.
pub fn rect_corners(
    axis: usize,
    sign: i8,
    plane: f64,
    ra: [f64; 2],
    rb: [f64; 2],
) -> [[f64; 3]; 4] {
    let (a, b) = plane_axes(axis);
    let at = |u: f64, v: f64| {
        let mut p = [0.0; 3];
        p[axis] = plane;
        p[a] = u;
        p[b] = v;
        p
    };
    let quad = [
        at(ra[0], rb[0]),
        at(ra[1], rb[0]),
        at(ra[1], rb[1]),
        at(ra[0], rb[1]),
    ];
    // e_a × e_b is +x, −y, +z for axes 0, 1, 2; reverse when the outward normal is opposite.
    let natural: i8 = if axis == 1 { -1 } else { 1 };
    if natural == sign {
        quad
    } else {
        [quad[0], quad[3], quad[2], quad[1]]
    }
}

/// Mesh builder that shares vertices with identical coordinates within one group.
#[derive(Default)]
pub struct MeshBuilder {
    /// The mesh being built.
    pub mesh: Mesh,
    index: HashMap<(u32, [u64; 3]), u32>,
}

impl MeshBuilder {
    /// Adds a group and returns its index.
    pub fn group(&mut self, name: &str) -> u32 {
        self.mesh.groups.push(name.to_string());
        (self.mesh.groups.len() - 1) as u32
    }

    /// Adds a polygon to a group, sharing vertices with the same coordinates in that group.
    pub fn polygon(&mut self, group: u32, pts: &[[f64; 3]]) {
        let vertices = pts
            .iter()
            .map(|p| {
                let key = (group, [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()]);
                *self.index.entry(key).or_insert_with(|| {
                    self.mesh
                        .positions
                        .push(plumb::geom::Point3::new(p[0], p[1], p[2]));
                    (self.mesh.positions.len() - 1) as u32
                })
            })
            .collect();
        self.mesh.faces.push(Face { vertices, group });
    }
}

/// The design mesh: one group per element holding its whole boundary (hidden faces included,
/// openings cut), coplanar cell faces merged greedily into rectangles.
pub fn design_mesh(b: &Building) -> Mesh {
    let grid = CellGrid::new(b);
    let faces = grid.boundary_faces(false);
    let mut mb = MeshBuilder::default();
    for e in &b.elements {
        mb.group(&e.name);
    }
    for ((l, axis, sign, plane_idx), cells) in faces {
        let (a, bb) = plane_axes(axis);
        let plane = grid.plane_coord(axis, plane_idx);
        for (i0, i1, j0, j1) in greedy_rects(&cells) {
            let ra = [to_m(grid.breaks[a][i0]), to_m(grid.breaks[a][i1])];
            let rb = [to_m(grid.breaks[bb][j0]), to_m(grid.breaks[bb][j1])];
            mb.polygon(u32::from(l) - 1, &rect_corners(axis, sign, plane, ra, rb));
        }
    }
    mb.mesh
}

/// Closed outward-facing box surfaces of the zones: `z_ext_1` (the envelope) and the rooms.
pub fn zones_mesh(b: &Building) -> Mesh {
    let mut mb = MeshBuilder::default();
    let zones = std::iter::once(("z_ext_1".to_string(), b.envelope))
        .chain(b.rooms.iter().map(|r| (r.name.clone(), r.bounds)));
    for (name, bx) in zones {
        let g = mb.group(&name);
        let bb = bx.aabb();
        for axis in 0..3 {
            let (a, c) = plane_axes(axis);
            for sign in [-1i8, 1] {
                let plane = if sign > 0 { bb.max[axis] } else { bb.min[axis] };
                mb.polygon(
                    g,
                    &rect_corners(
                        axis,
                        sign,
                        plane,
                        [bb.min[a], bb.max[a]],
                        [bb.min[c], bb.max[c]],
                    ),
                );
            }
        }
    }
    mb.mesh
}

/// The contract's measuring axes for an axis-aligned outward normal.
pub fn contract_axes(axis: usize, sign: i8) -> [Vector3<f64>; 2] {
    let n = UnitVector3::new_normalize(axis_normal(axis, sign));
    let [u, v] = surface_axes(&n);
    [u.into_inner(), v.into_inner()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_are_four_connected() {
        // Two cells touching only at a corner are separate; an L of three is one.
        let comps = components(&[(0, 0), (1, 1), (5, 5), (5, 6), (6, 6)]);
        assert_eq!(comps.len(), 3);
        assert_eq!(comps[2], vec![(5, 5), (5, 6), (6, 6)]);
    }

    #[test]
    fn greedy_rects_cover_a_frame_exactly() {
        // A 4×4 frame around a 2×2 hole.
        let cells: Vec<_> = (0..4)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .filter(|&(i, j)| !(1..3).contains(&i) || !(1..3).contains(&j))
            .collect();
        let rects = greedy_rects(&cells);
        let covered: usize = rects.iter().map(|r| (r.1 - r.0) * (r.3 - r.2)).sum();
        assert_eq!(covered, 12);
        assert_eq!(rects.len(), 4);
    }

    #[test]
    fn rect_corners_wind_outward() {
        for axis in 0..3 {
            for sign in [-1i8, 1] {
                let q = rect_corners(axis, sign, 1.0, [0.0, 2.0], [0.0, 3.0])
                    .map(plumb::geom::Point3::from);
                let n = plumb::geom::newell_normal(&q);
                assert!(
                    (n.normalize() - axis_normal(axis, sign)).norm() < 1e-12,
                    "{axis} {sign}"
                );
                assert!((n.norm() * 0.5 - 6.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn opening_cells_are_empty() {
        let b = super::super::thesis_design();
        let g = CellGrid::new(&b);
        let inside_door = g.cell_of([1.75, 0.15, 1.0]).unwrap();
        let l = g.label([
            inside_door[0] as isize,
            inside_door[1] as isize,
            inside_door[2] as isize,
        ]);
        assert_eq!(l, 0);
        let in_wall = g.cell_of([1.0, 0.15, 1.0]).unwrap();
        let w1 = b.element_index("w1").unwrap() as u16 + 1;
        assert_eq!(
            g.label([
                in_wall[0] as isize,
                in_wall[1] as isize,
                in_wall[2] as isize
            ]),
            w1
        );
    }
}
