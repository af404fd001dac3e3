//! Mesh repair: weld duplicate vertices, drop degenerate and duplicate faces.
//!
//! Scan meshes exported from tools such as MeshLab carry two defects that break coplanar
//! segmentation: unwelded duplicate vertices (one surface falls apart into several regions) and
//! zero-area or needle-thin faces across seams (two separate surfaces get bridged into one).
//! [`repair`] removes both and counts what it removed, by cause, in [`RepairStats`].
//!
//! Welding uses *leader clustering*: vertices are visited in index order (only vertices that some
//! face uses); a vertex joins the lowest-indexed existing leader within `weld_tol`, otherwise it
//! becomes a leader itself. Leaders keep their own position (no averaging, which would drift
//! on every run). Because a new leader only appears when no earlier leader is within `weld_tol`,
//! all output vertices are pairwise farther apart than `weld_tol`, which is what makes a second
//! [`repair`] a no-op.

use crate::geom::{Point3, Vector3};
use crate::mesh::{Face, Mesh};
use serde::Serialize;
use std::collections::{HashMap, HashSet};
use std::fmt;

/// Thresholds for [`repair`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RepairOptions {
    /// Vertices at most this far apart (metres) become one vertex.
    pub weld_tol: f64,
    /// Faces with a smaller area (m²) are dropped as zero-area.
    pub min_area: f64,
    /// Faces thinner than this (metres) are dropped as slivers; `None` means `weld_tol`.
    pub sliver_height: Option<f64>,
    /// A triangle with a smaller angle (degrees) is a sliver when it is also thinner than
    /// ten times the sliver height.
    pub min_angle_deg: f64,
}

impl Default for RepairOptions {
    fn default() -> Self {
        RepairOptions {
            weld_tol: 1e-3,
            min_area: 1e-8,
            sliver_height: None,
            min_angle_deg: 1.0,
        }
    }
}

impl RepairOptions {
    /// The sliver height in effect (`sliver_height`, or `weld_tol` when unset).
    pub fn effective_sliver_height(&self) -> f64 {
        self.sliver_height.unwrap_or(self.weld_tol)
    }
}

/// What [`repair`] changed, by cause. `vertices_in = vertices_out + welded + unused_removed`
/// and `faces_in = faces_out + the four dropped counts`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct RepairStats {
    /// Vertices in the input mesh.
    pub vertices_in: usize,
    /// Vertices in the repaired mesh.
    pub vertices_out: usize,
    /// Vertices merged into another vertex within the weld tolerance.
    pub welded: usize,
    /// Vertices removed because no (remaining) face uses them.
    pub unused_removed: usize,
    /// Faces left with fewer than 3 distinct vertices after welding.
    pub dropped_repeated_index: usize,
    /// Faces with an area below `min_area`.
    pub dropped_zero_area: usize,
    /// Needle, cap and nearly-collinear faces.
    pub dropped_sliver: usize,
    /// Faces repeating an earlier face of the same group.
    pub dropped_duplicate: usize,
    /// Faces in the input mesh.
    pub faces_in: usize,
    /// Faces in the repaired mesh.
    pub faces_out: usize,
}

impl RepairStats {
    /// True when repair changed nothing.
    pub fn is_noop(&self) -> bool {
        self.welded == 0
            && self.unused_removed == 0
            && self.dropped_faces() == 0
            && self.vertices_in == self.vertices_out
            && self.faces_in == self.faces_out
    }

    /// Faces dropped for any cause.
    pub fn dropped_faces(&self) -> usize {
        self.dropped_repeated_index
            + self.dropped_zero_area
            + self.dropped_sliver
            + self.dropped_duplicate
    }
}

impl fmt::Display for RepairStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "vertices {} -> {} (welded {}, unused removed {}); faces {} -> {} (dropped: repeated index {}, zero area {}, sliver {}, duplicate {})",
            self.vertices_in,
            self.vertices_out,
            self.welded,
            self.unused_removed,
            self.faces_in,
            self.faces_out,
            self.dropped_repeated_index,
            self.dropped_zero_area,
            self.dropped_sliver,
            self.dropped_duplicate
        )
    }
}

/// Why a face was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Defect {
    RepeatedIndex,
    ZeroArea,
    Sliver,
}

/// Welds vertices, then drops faces with repeated indices, zero area, sliver shape or that
/// duplicate an earlier face of the same group (in that order), and removes unused vertices.
/// Groups are kept; duplicates across different groups are kept (touching elements).
/// Deterministic and idempotent: repairing the result again changes nothing.
///
/// ```
/// use plumb::geom::Point3;
/// use plumb::mesh::{Face, Mesh};
/// use plumb::repair::{repair, RepairOptions};
///
/// // Two triangles of a unit square; the second uses a copy of vertex 0 that is 0.2 mm off,
/// // and a third face is the first one again, started elsewhere.
/// let positions = vec![
///     Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0),
///     Point3::new(1.0, 1.0, 0.0), Point3::new(0.0, 1.0, 0.0),
///     Point3::new(0.0002, 0.0, 0.0),
/// ];
/// let faces = [[0, 1, 2], [4, 2, 3], [1, 2, 0]]
///     .map(|v| Face { vertices: v.to_vec(), group: 0 })
///     .to_vec();
/// let mesh = Mesh { positions, faces, groups: vec![String::new()] };
/// let (fixed, stats) = repair(&mesh, &RepairOptions::default());
/// assert_eq!((stats.welded, stats.dropped_duplicate), (1, 1));
/// assert_eq!((fixed.positions.len(), fixed.faces.len()), (4, 2));
/// assert!(repair(&fixed, &RepairOptions::default()).1.is_noop());
/// ```
pub fn repair(mesh: &Mesh, opts: &RepairOptions) -> (Mesh, RepairStats) {
    let mut stats = RepairStats {
        vertices_in: mesh.positions.len(),
        faces_in: mesh.faces.len(),
        ..Default::default()
    };
    let used = used_vertices(mesh);
    let (leader_of, welded) = weld(&mesh.positions, &used, opts.weld_tol);
    stats.welded = welded;

    let mut kept: Vec<Face> = Vec::with_capacity(mesh.faces.len());
    let mut seen: HashSet<(u32, Vec<u32>)> = HashSet::new();
    for f in &mesh.faces {
        let vertices = dedup_cyclic(
            f.vertices
                .iter()
                .map(|&i| leader_of.get(i as usize).copied().unwrap_or(u32::MAX)),
        );
        match classify(&mesh.positions, &vertices, opts) {
            Some(Defect::RepeatedIndex) => stats.dropped_repeated_index += 1,
            Some(Defect::ZeroArea) => stats.dropped_zero_area += 1,
            Some(Defect::Sliver) => stats.dropped_sliver += 1,
            None => {
                if seen.insert((f.group, canonical_cycle(&vertices))) {
                    kept.push(Face {
                        vertices,
                        group: f.group,
                    });
                } else {
                    stats.dropped_duplicate += 1;
                }
            }
        }
    }

    let out = compact(&mesh.positions, kept, mesh.groups.clone());
    stats.vertices_out = out.positions.len();
    stats.faces_out = out.faces.len();
    stats.unused_removed = stats
        .vertices_in
        .saturating_sub(stats.vertices_out + stats.welded);
    (out, stats)
}

/// Marks the vertices that at least one face refers to (out-of-range indices are ignored).
fn used_vertices(mesh: &Mesh) -> Vec<bool> {
    let mut used = vec![false; mesh.positions.len()];
    for f in &mesh.faces {
        for &i in &f.vertices {
            if let Some(u) = used.get_mut(i as usize) {
                *u = true;
            }
        }
    }
    used
}

type Cell = (i64, i64, i64);

fn cell_of(p: &Point3<f64>, inv_cell: f64) -> Cell {
    // `as` saturates for huge or non-finite values, which only costs welding, never safety.
    (
        (p.x * inv_cell).floor() as i64,
        (p.y * inv_cell).floor() as i64,
        (p.z * inv_cell).floor() as i64,
    )
}

/// Leader clustering on a hash grid: returns, per input vertex, the index of its leader
/// (itself for leaders; `u32::MAX` for unused vertices) and the number of welded vertices.
fn weld(positions: &[Point3<f64>], used: &[bool], tol: f64) -> (Vec<u32>, usize) {
    let mut leader_of = vec![u32::MAX; positions.len()];
    let mut welded = 0;
    if !(tol > 0.0 && tol.is_finite()) {
        for (i, l) in leader_of.iter_mut().enumerate() {
            if used.get(i).copied().unwrap_or(false) {
                *l = i as u32;
            }
        }
        return (leader_of, welded);
    }
    // A cell slightly larger than tol keeps every pair within tol in neighbouring cells even
    // after rounding of p / cell.
    let inv_cell = 1.0 / (tol * (1.0 + 1e-6));
    let tol2 = tol * tol;
    let mut grid: HashMap<Cell, Vec<u32>> = HashMap::new();
    for (i, p) in positions.iter().enumerate() {
        if !used.get(i).copied().unwrap_or(false) {
            continue;
        }
        let c = cell_of(p, inv_cell);
        match nearest_earlier_leader(&grid, positions, p, c, tol2) {
            Some(l) => {
                leader_of[i] = l;
                welded += 1;
            }
            None => {
                leader_of[i] = i as u32;
                grid.entry(c).or_default().push(i as u32);
            }
        }
    }
    (leader_of, welded)
}

/// The lowest-indexed leader within `sqrt(tol2)` of `p` in the 27 cells around `c`.
fn nearest_earlier_leader(
    grid: &HashMap<Cell, Vec<u32>>,
    positions: &[Point3<f64>],
    p: &Point3<f64>,
    c: Cell,
    tol2: f64,
) -> Option<u32> {
    let mut best: Option<u32> = None;
    for dx in -1..=1i64 {
        for dy in -1..=1i64 {
            for dz in -1..=1i64 {
                let key = (
                    c.0.saturating_add(dx),
                    c.1.saturating_add(dy),
                    c.2.saturating_add(dz),
                );
                let Some(cands) = grid.get(&key) else {
                    continue;
                };
                for &l in cands {
                    let close = positions
                        .get(l as usize)
                        .is_some_and(|q| (q - p).norm_squared() <= tol2);
                    if close && best.is_none_or(|b| l < b) {
                        best = Some(l);
                    }
                }
            }
        }
    }
    best
}

/// Removes consecutive repeats, including the wrap-around from last to first.
fn dedup_cyclic(ids: impl Iterator<Item = u32>) -> Vec<u32> {
    let mut v: Vec<u32> = Vec::new();
    for i in ids {
        if v.last() != Some(&i) {
            v.push(i);
        }
    }
    while v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
    v
}

/// The first defect of a (welded, deduplicated) face, in the order causes are counted.
fn classify(positions: &[Point3<f64>], vertices: &[u32], opts: &RepairOptions) -> Option<Defect> {
    let mut distinct: Vec<u32> = vertices.to_vec();
    distinct.sort_unstable();
    distinct.dedup();
    if distinct.len() < 3
        || distinct
            .last()
            .is_some_and(|&m| m as usize >= positions.len())
    {
        // Out-of-range indices cannot come from a valid reader; treat them like a collapsed face.
        return Some(Defect::RepeatedIndex);
    }
    let pts: Vec<Point3<f64>> = vertices
        .iter()
        .filter_map(|&i| positions.get(i as usize).copied())
        .collect();
    let area = crate::geom::polygon_area(&pts);
    if area.is_nan() || area < opts.min_area {
        return Some(Defect::ZeroArea);
    }
    is_sliver(&pts, area, opts).then_some(Defect::Sliver)
}

/// Needle, cap or nearly collinear face: thin compared to its length.
fn is_sliver(pts: &[Point3<f64>], area: f64, opts: &RepairOptions) -> bool {
    let h = opts.effective_sliver_height();
    let t = thickness(pts, area);
    if t < h {
        return true;
    }
    // Sharp angle alone is not enough: a 7 m x 5 cm wall strip has a 0.4 degree angle.
    pts.len() == 3 && t < 10.0 * h && min_angle_deg(pts) < opts.min_angle_deg
}

/// 2·area / longest vertex-to-vertex distance: a triangle's height over its longest edge.
pub fn thickness(pts: &[Point3<f64>], area: f64) -> f64 {
    let mut longest2: f64 = 0.0;
    for (i, a) in pts.iter().enumerate() {
        for b in &pts[i + 1..] {
            longest2 = longest2.max((b - a).norm_squared());
        }
    }
    if longest2 > 0.0 {
        2.0 * area / longest2.sqrt()
    } else {
        0.0
    }
}

/// Smallest interior angle of a triangle, degrees.
fn min_angle_deg(p: &[Point3<f64>]) -> f64 {
    let angle = |a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>| {
        let (u, v): (Vector3<f64>, Vector3<f64>) = (b - a, c - a);
        u.cross(&v).norm().atan2(u.dot(&v)).to_degrees()
    };
    match p {
        [a, b, c] => angle(a, b, c).min(angle(b, c, a)).min(angle(c, a, b)),
        _ => 180.0,
    }
}

/// The face's cycle started at its smallest index, in whichever direction makes the second
/// entry smaller: equal for the same face regardless of starting vertex and orientation.
fn canonical_cycle(v: &[u32]) -> Vec<u32> {
    let n = v.len();
    let Some(start) = (0..n).min_by_key(|&i| v[i]) else {
        return Vec::new();
    };
    let fwd: Vec<u32> = (0..n).map(|k| v[(start + k) % n]).collect();
    let bwd: Vec<u32> = (0..n).map(|k| v[(start + n - k) % n]).collect();
    fwd.min(bwd)
}

/// A mesh of the kept faces with only the vertices they use, in original index order.
fn compact(positions: &[Point3<f64>], mut faces: Vec<Face>, groups: Vec<String>) -> Mesh {
    let mut used = vec![false; positions.len()];
    for f in &faces {
        for &i in &f.vertices {
            used[i as usize] = true;
        }
    }
    let mut map = vec![u32::MAX; positions.len()];
    let mut out_pos = Vec::new();
    for (i, p) in positions.iter().enumerate() {
        if used[i] {
            map[i] = out_pos.len() as u32;
            out_pos.push(*p);
        }
    }
    for f in &mut faces {
        for i in &mut f.vertices {
            *i = map[*i as usize];
        }
    }
    Mesh {
        positions: out_pos,
        faces,
        groups,
    }
}

#[cfg(test)]
mod tests;
