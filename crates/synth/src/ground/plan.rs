//! Random rectilinear buildings: a grid of bays, some of them left out (L, T and U plans, a
//! courtyard), 1–3 storeys of columns at the grid nodes, walls and beams between the column
//! faces, partitions on some inner grid lines, slabs under every storey, doors and windows.
//!
//! A [`Plan`] is the parameters; [`Plan::building`] derives every box from them, so an as-built
//! variant that changes a parameter (a bay, a storey height, an opening) keeps every element's
//! name and the truth stays exact.

use crate::building::{to_um, Building, ElementBox, ElementKind, IBox, OpeningBox, RoomBox};
use crate::params::BuildingParams;
use rand::rngs::SmallRng;
use rand::Rng;
use serde::Serialize;
use std::collections::BTreeSet;

/// A grid segment: `(axis it runs along, index of the grid line across, index of the bay along)`.
/// `(0, j, i)` runs along x on the line `ys[j]` over the bay `xs[i]..xs[i+1]`.
pub type Seg = (usize, usize, usize);

/// One door or window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanOpening {
    /// Stable id (`o3`).
    pub id: String,
    /// The host wall's segment.
    pub seg: Seg,
    /// The host wall's storey.
    pub storey: usize,
    /// From the wall's start (a column face) to the opening, metres.
    pub offset: f64,
    /// Width along the wall, metres.
    pub width: f64,
    /// Above the wall's bottom, metres (0: a door).
    pub sill: f64,
    /// Clear height, metres.
    pub height: f64,
}

/// The parameters of a random building, metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// Shape of the plan (`rect`, `L`, `T`, `U`, `courtyard`).
    pub shape: String,
    /// Grid lines along x.
    pub xs: Vec<f64>,
    /// Grid lines along y.
    pub ys: Vec<f64>,
    /// `occupied[i][j]`: the bay `xs[i]..xs[i+1]` × `ys[j]..ys[j+1]` is built.
    pub occupied: Vec<Vec<bool>>,
    /// Per storey: slab top to beam top (the column height).
    pub storey_heights: Vec<f64>,
    /// Beam depth: a wall stops this far below its storey's column top.
    pub beam_depth: f64,
    /// Slab thickness.
    pub slab: f64,
    /// Column section side.
    pub column: f64,
    /// Exterior wall thickness (centred on its grid line; equal to `column`: flush faces).
    pub ext_wall: f64,
    /// Partition thickness.
    pub partition: f64,
    /// Beam width (equal to a wall's thickness: flush faces).
    pub beam_width: f64,
    /// Inner segments that carry a partition (every storey).
    pub partitions: BTreeSet<Seg>,
    /// Inner segments that carry a beam (every storey).
    pub inner_beams: BTreeSet<Seg>,
    /// A roof slab on the top storey's beams.
    pub roof: bool,
    /// Doors and windows.
    pub openings: Vec<PlanOpening>,
}

/// A length drawn in `lo..hi`, rounded to 5 mm so that generated faces never make slivers.
fn draw(rng: &mut SmallRng, lo: f64, hi: f64) -> f64 {
    (rng.random_range(lo..hi) / 0.005).round() * 0.005
}

impl Plan {
    /// A random plan.
    pub fn random(rng: &mut SmallRng) -> Plan {
        let nx = rng.random_range(1..=4usize);
        let ny = rng.random_range(if nx == 1 { 2 } else { 1 }..=3usize);
        let lines = |rng: &mut SmallRng, n: usize| {
            let mut v = vec![0.0];
            for _ in 0..n {
                let last = *v.last().unwrap_or(&0.0);
                v.push(last + draw(rng, 2.6, 6.0));
            }
            v
        };
        let (xs, ys) = (lines(rng, nx), lines(rng, ny));
        let (shape, occupied) = shape(rng, nx, ny);
        let storeys = rng.random_range(1..=3usize);
        let h = draw(rng, 2.7, 3.4);
        let storey_heights = vec![h; storeys];
        let column = draw(rng, 0.25, 0.45);
        let proud = if rng.random_bool(0.25) {
            0.0
        } else {
            draw(rng, 0.03, 0.08)
        };
        let ext_wall = column - 2.0 * proud;
        let partition = draw(rng, 0.10, 0.20).min(ext_wall);
        let beam_width = if rng.random_bool(0.4) {
            ext_wall
        } else {
            draw(rng, 0.2, column + 0.001).min(column)
        };
        let mut plan = Plan {
            shape,
            xs,
            ys,
            occupied,
            storey_heights,
            beam_depth: draw(rng, 0.3, 0.5),
            slab: draw(rng, 0.18, 0.30),
            column,
            ext_wall,
            partition,
            beam_width,
            partitions: BTreeSet::new(),
            inner_beams: BTreeSet::new(),
            roof: rng.random_bool(0.5),
            openings: Vec::new(),
        };
        for s in plan.segments() {
            if plan.cells_beside(s).iter().all(|&c| c) {
                if rng.random_bool(0.6) {
                    plan.partitions.insert(s);
                }
                if rng.random_bool(0.5) {
                    plan.inner_beams.insert(s);
                }
            }
        }
        plan.openings = plan.random_openings(rng);
        plan
    }

    /// Every grid segment with a built bay on at least one side.
    pub fn segments(&self) -> Vec<Seg> {
        let (nx, ny) = (self.xs.len() - 1, self.ys.len() - 1);
        let mut out = Vec::new();
        for j in 0..=ny {
            for i in 0..nx {
                out.push((0, j, i));
            }
        }
        for i in 0..=nx {
            for j in 0..ny {
                out.push((1, i, j));
            }
        }
        out.retain(|&s| self.cells_beside(s).iter().any(|&c| c));
        out
    }

    /// Whether the bays on either side of a segment are built.
    pub fn cells_beside(&self, (axis, line, bay): Seg) -> [bool; 2] {
        let occ = |i: isize, j: isize| {
            i >= 0
                && j >= 0
                && self
                    .occupied
                    .get(i as usize)
                    .and_then(|c| c.get(j as usize))
                    .copied()
                    .unwrap_or(false)
        };
        let (l, b) = (line as isize, bay as isize);
        if axis == 0 {
            [occ(b, l - 1), occ(b, l)]
        } else {
            [occ(l - 1, b), occ(l, b)]
        }
    }

    /// A segment on the outline (a built bay on one side only).
    pub fn is_exterior(&self, s: Seg) -> bool {
        let [a, b] = self.cells_beside(s);
        a != b
    }

    /// Segments that carry a wall: the outline and the partitions.
    pub fn wall_segments(&self) -> Vec<Seg> {
        self.segments()
            .into_iter()
            .filter(|&s| self.is_exterior(s) || self.partitions.contains(&s))
            .collect()
    }

    /// The floor level (slab top) of storey `k`.
    pub fn level(&self, k: usize) -> f64 {
        self.storey_heights[..k.min(self.storey_heights.len())]
            .iter()
            .map(|h| h + self.slab)
            .sum()
    }

    /// A segment's run between the column faces along it, and its grid coordinate across.
    fn run(&self, (axis, line, bay): Seg) -> (f64, f64, f64) {
        let c = self.column / 2.0;
        let (along, across) = if axis == 0 {
            (&self.xs, &self.ys)
        } else {
            (&self.ys, &self.xs)
        };
        (along[bay] + c, along[bay + 1] - c, across[line])
    }

    fn wall_thickness(&self, s: Seg) -> f64 {
        if self.is_exterior(s) {
            self.ext_wall
        } else {
            self.partition
        }
    }

    fn random_openings(&self, rng: &mut SmallRng) -> Vec<PlanOpening> {
        let mut out = Vec::new();
        let hw = self.storey_heights[0] - self.beam_depth;
        for k in 0..self.storey_heights.len() {
            for s in self.wall_segments() {
                let (a, b, _) = self.run(s);
                let len = b - a;
                let door = !self.is_exterior(s) || (k == 0 && rng.random_bool(0.3));
                let (w, sill, h) = if door {
                    (draw(rng, 0.8, 1.0), 0.0, draw(rng, 2.0, 2.2).min(hw - 0.2))
                } else {
                    let sill = draw(rng, 0.6, 1.0);
                    (
                        draw(rng, 0.6, 1.8),
                        sill,
                        draw(rng, 1.0, 1.5).min(hw - sill - 0.15),
                    )
                };
                // Room for 0.30 m of wall on either side, and not every wall has one.
                if len < w + 0.7 || h < 0.5 || !rng.random_bool(0.6) {
                    continue;
                }
                let offset = draw(rng, 0.35, len - w - 0.35 + 0.001).min(len - w - 0.35);
                out.push(PlanOpening {
                    id: format!("o{}", out.len() + 1),
                    seg: s,
                    storey: k,
                    offset,
                    width: w,
                    sill,
                    height: h,
                });
            }
        }
        out
    }

    /// Every box of the building: per storey its columns, beams, walls and slab pieces, then
    /// the roof; openings cut from their walls; one room per built bay and storey.
    pub fn building(&self) -> Building {
        let c = self.column / 2.0;
        let mut elements: Vec<ElementBox> = Vec::new();
        let mut names = [0usize; 4];
        let mut push = |kind: ElementKind, b: IBox| {
            let (k, p) = match kind {
                ElementKind::Column => (0, "c"),
                ElementKind::Beam => (1, "b"),
                ElementKind::Wall => (2, "w"),
                ElementKind::Slab => (3, "s"),
            };
            names[k] += 1;
            elements.push(ElementBox {
                name: format!("{p}{}", names[k]),
                kind,
                bounds: b,
            });
            elements.len() - 1
        };
        let along_box = |(axis, ..): Seg, s: f64, e: f64, across: f64, half: f64, z: [f64; 2]| {
            if axis == 0 {
                IBox::from_m([s, e], [across - half, across + half], z)
            } else {
                IBox::from_m([across - half, across + half], [s, e], z)
            }
        };
        let nodes = self.column_nodes();
        let mut wall_index = std::collections::BTreeMap::new();
        let storeys = self.storey_heights.len();
        for k in 0..storeys {
            let (z0, h) = (self.level(k), self.storey_heights[k]);
            let hw = h - self.beam_depth;
            for &(i, j) in &nodes {
                let (x, y) = (self.xs[i], self.ys[j]);
                push(
                    ElementKind::Column,
                    IBox::from_m([x - c, x + c], [y - c, y + c], [z0, z0 + h]),
                );
            }
            for s in self.segments() {
                if self.is_exterior(s) || self.inner_beams.contains(&s) {
                    let (a, b, across) = self.run(s);
                    let bw = self.beam_width / 2.0;
                    push(
                        ElementKind::Beam,
                        along_box(s, a, b, across, bw, [z0 + hw, z0 + h]),
                    );
                }
            }
            for s in self.wall_segments() {
                let (a, b, across) = self.run(s);
                let t = self.wall_thickness(s) / 2.0;
                let i = push(
                    ElementKind::Wall,
                    along_box(s, a, b, across, t, [z0, z0 + hw]),
                );
                wall_index.insert((s, k), i);
            }
            for b in self.slab_boxes([z0 - self.slab, z0]) {
                push(ElementKind::Slab, b);
            }
        }
        if self.roof {
            let top = self.level(storeys - 1) + self.storey_heights[storeys - 1];
            for b in self.slab_boxes([top, top + self.slab]) {
                push(ElementKind::Slab, b);
            }
        }
        let openings = self.opening_boxes(&elements, &wall_index);
        let rooms = self.room_boxes();
        let outline = self.outline();
        Building {
            params: BuildingParams::thesis(),
            elements,
            openings,
            rooms,
            envelope: outline,
            outline,
        }
    }

    /// The openings cut from their walls (`wall_index`: element index of each storey's wall).
    fn opening_boxes(
        &self,
        elements: &[ElementBox],
        wall_index: &std::collections::BTreeMap<(Seg, usize), usize>,
    ) -> Vec<OpeningBox> {
        self.openings
            .iter()
            .filter_map(|o| {
                let host = *wall_index.get(&(o.seg, o.storey))?;
                let w: IBox = elements[host].bounds;
                let along = o.seg.0;
                let mut b = w;
                b.min[along] = w.min[along] + to_um(o.offset);
                b.max[along] = b.min[along] + to_um(o.width);
                b.min[2] = w.min[2] + to_um(o.sill);
                b.max[2] = b.min[2] + to_um(o.height);
                Some(OpeningBox {
                    id: o.id.clone(),
                    host,
                    bounds: b,
                })
            })
            .collect()
    }

    /// One room per built bay and storey, between the column faces, floor to beam underside.
    fn room_boxes(&self) -> Vec<RoomBox> {
        let c = self.column / 2.0;
        let mut rooms = Vec::new();
        for k in 0..self.storey_heights.len() {
            let z = [
                self.level(k),
                self.level(k) + self.storey_heights[k] - self.beam_depth,
            ];
            for (i, col) in self.occupied.iter().enumerate() {
                for (j, &occ) in col.iter().enumerate() {
                    if occ {
                        rooms.push(RoomBox {
                            name: format!("z_in_{}", rooms.len() + 1),
                            bounds: IBox::from_m(
                                [self.xs[i] + c, self.xs[i + 1] - c],
                                [self.ys[j] + c, self.ys[j + 1] - c],
                                z,
                            ),
                        });
                    }
                }
            }
        }
        rooms
    }

    /// The building's outer box: column outer faces, lowest slab's bottom to the top.
    fn outline(&self) -> IBox {
        let c = self.column / 2.0;
        let storeys = self.storey_heights.len();
        let top = self.level(storeys - 1)
            + self.storey_heights[storeys - 1]
            + if self.roof { self.slab } else { 0.0 };
        let (x1, y1) = (
            self.xs.last().copied().unwrap_or(0.0),
            self.ys.last().copied().unwrap_or(0.0),
        );
        IBox::from_m([-c, x1 + c], [-c, y1 + c], [-self.slab, top])
    }

    /// Grid nodes that touch a built bay: where the columns stand.
    fn column_nodes(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for i in 0..self.xs.len() {
            for j in 0..self.ys.len() {
                let touches = [(0, 0), (1, 0), (0, 1), (1, 1)].iter().any(|&(di, dj)| {
                    i >= di
                        && j >= dj
                        && self
                            .occupied
                            .get(i - di)
                            .and_then(|c| c.get(j - dj))
                            .copied()
                            .unwrap_or(false)
                });
                if touches {
                    out.push((i, j));
                }
            }
        }
        out
    }

    /// The slab footprint (every built bay out to its columns' outer faces) as boxes: runs
    /// along x of each row of the grid of column faces, merged with equal runs of the row
    /// below. An L plan gives two pieces meeting flush, never an overlap or a sliver.
    fn slab_boxes(&self, z: [f64; 2]) -> Vec<IBox> {
        let c = self.column / 2.0;
        let fine = |v: &[f64]| {
            let mut f: Vec<f64> = v.iter().flat_map(|&g| [g - c, g + c]).collect();
            f.sort_by(f64::total_cmp);
            f
        };
        let (fx, fy) = (fine(&self.xs), fine(&self.ys));
        let covered = |x: f64, y: f64| {
            self.occupied.iter().enumerate().any(|(i, col)| {
                col.iter().enumerate().any(|(j, &occ)| {
                    occ && self.xs[i] - c < x
                        && x < self.xs[i + 1] + c
                        && self.ys[j] - c < y
                        && y < self.ys[j + 1] + c
                })
            })
        };
        // Open pieces: [x0, x1, y0, y1] whose last row is the previous one.
        let mut done: Vec<[f64; 4]> = Vec::new();
        let mut open: Vec<[f64; 4]> = Vec::new();
        for w in fy.windows(2) {
            let ym = 0.5 * (w[0] + w[1]);
            let mut runs: Vec<[f64; 2]> = Vec::new();
            for v in fx.windows(2) {
                if !covered(0.5 * (v[0] + v[1]), ym) {
                    continue;
                }
                match runs.last_mut() {
                    Some(r) if r[1] == v[0] => r[1] = v[1],
                    _ => runs.push([v[0], v[1]]),
                }
            }
            let mut next = Vec::new();
            for r in runs {
                match open.iter().position(|o| o[0] == r[0] && o[1] == r[1]) {
                    Some(k) => {
                        let mut o = open.swap_remove(k);
                        o[3] = w[1];
                        next.push(o);
                    }
                    None => next.push([r[0], r[1], w[0], w[1]]),
                }
            }
            done.append(&mut open);
            open = next;
        }
        done.append(&mut open);
        done.sort_by(|a, b| a[2].total_cmp(&b[2]).then(a[0].total_cmp(&b[0])));
        done.into_iter()
            .map(|[x0, x1, y0, y1]| IBox::from_m([x0, x1], [y0, y1], z))
            .collect()
    }
}

/// The built bays of an `nx` × `ny` grid for one of the plan shapes the grid allows.
fn shape(rng: &mut SmallRng, nx: usize, ny: usize) -> (String, Vec<Vec<bool>>) {
    let mut occ = vec![vec![true; ny]; nx];
    let mut kinds = vec!["rect"];
    if nx >= 2 && ny >= 2 {
        kinds.push("L");
    }
    if nx >= 3 && ny >= 2 {
        kinds.extend(["T", "U"]);
    }
    if nx >= 3 && ny >= 3 {
        kinds.push("courtyard");
    }
    let kind = kinds[rng.random_range(0..kinds.len())];
    match kind {
        "L" => occ[nx - 1][ny - 1] = false,
        "T" => {
            occ[0][0] = false;
            occ[nx - 1][0] = false;
        }
        "U" => {
            for col in occ.iter_mut().take(nx - 1).skip(1) {
                col[ny - 1] = false;
            }
        }
        "courtyard" => occ[nx / 2][ny / 2] = false,
        _ => {}
    }
    (kind.to_string(), occ)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn random_plans_are_sound_buildings() {
        let mut shapes = BTreeSet::new();
        for seed in 0..200 {
            let mut rng = SmallRng::seed_from_u64(seed);
            let plan = Plan::random(&mut rng);
            let b = plan.building();
            assert!(b.problems().is_empty(), "seed {seed}: {:?}", b.problems());
            assert!(b.elements.len() >= 10, "seed {seed}");
            assert!(!b.rooms.is_empty());
            shapes.insert(plan.shape.clone());
        }
        assert_eq!(shapes.len(), 5, "{shapes:?}");
    }

    #[test]
    fn an_l_plan_has_its_notch_walled_and_its_slab_in_two_pieces() {
        let plan = Plan {
            shape: "L".into(),
            xs: vec![0.0, 4.0, 8.0],
            ys: vec![0.0, 3.0, 6.0],
            occupied: vec![vec![true, true], vec![true, false]],
            storey_heights: vec![3.0],
            beam_depth: 0.4,
            slab: 0.2,
            column: 0.3,
            ext_wall: 0.2,
            partition: 0.1,
            beam_width: 0.2,
            partitions: BTreeSet::new(),
            inner_beams: BTreeSet::new(),
            roof: false,
            openings: vec![],
        };
        let b = plan.building();
        let count = |k| b.elements.iter().filter(|e| e.kind == k).count();
        // 8 outline segments: 8 walls and 8 beams; 8 nodes touch a bay.
        assert_eq!(count(ElementKind::Wall), 8);
        assert_eq!(count(ElementKind::Beam), 8);
        assert_eq!(count(ElementKind::Column), 8);
        assert_eq!(count(ElementKind::Slab), 2);
        assert!(b.problems().is_empty(), "{:?}", b.problems());
    }
}
