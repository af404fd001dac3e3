//! Whole-cloud k-nearest neighbours on a cell grid, proven exact per point.
//!
//! Every point looks only at the 3x3x3 cells around its own; that answer is kept when the k-th
//! distance is strictly shorter than the distance to the block's faces (no point outside can be
//! as close), and otherwise the k-d tree answers. Both give the `(distance², index)` order of a
//! brute-force scan, so which one answered never shows in the result. On surface scans the
//! block proves nearly every point, and its cells are contiguous runs of a sorted array.

use super::kdtree::Knn;
use crate::geom::Point3;
use rayon::prelude::*;

/// Points sampled to size the cells.
const SIZE_SAMPLES: usize = 2048;

/// Points sorted by cell key (z fastest), structure of arrays.
struct Grid {
    lo: [f64; 3],
    cell: f64,
    dims: [u64; 3],
    /// Safety margin on the proof, metres: covers rounding of the cell assignment.
    margin: f64,
    keys: Vec<u64>,
    xyz: Vec<[f64; 3]>,
    ids: Vec<u32>,
    /// `(key, first position)` of every occupied cell, in key order.
    cells: Vec<(u64, u32)>,
    /// Open-addressing table from cell key to index in `cells` (`u32::MAX`: empty slot).
    table: Vec<(u64, u32)>,
}

fn slot(key: u64, mask: usize) -> usize {
    (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 24) as usize & mask
}

fn make_table(cells: &[(u64, u32)]) -> Vec<(u64, u32)> {
    let size = (cells.len() * 2).next_power_of_two().max(2);
    let mut table = vec![(0u64, u32::MAX); size];
    let mask = size - 1;
    for (ci, &(key, _)) in cells.iter().enumerate() {
        let mut s = slot(key, mask);
        while table[s].1 != u32::MAX {
            s = (s + 1) & mask;
        }
        table[s] = (key, ci as u32);
    }
    table
}

impl Grid {
    fn new(points: &[Point3<f64>], cell: f64) -> Option<Grid> {
        let finite = |p: &&Point3<f64>| p.coords.iter().all(|c| c.is_finite());
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points.iter().filter(finite) {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if !(cell.is_finite() && cell > 0.0) || lo[0] > hi[0] {
            return None;
        }
        let mut dims = [0u64; 3];
        let mut scale = 0.0f64;
        for a in 0..3 {
            let n = ((hi[a] - lo[a]) / cell).floor() + 1.0;
            if n.is_nan() || n >= (1u64 << 40) as f64 {
                return None;
            }
            dims[a] = n as u64;
            scale = scale.max(hi[a].abs()).max(lo[a].abs()).max(hi[a] - lo[a]);
        }
        dims[0].checked_mul(dims[1])?.checked_mul(dims[2])?;
        let key_of = |p: &Point3<f64>| -> u64 {
            let i = |a: usize| (((p[a] - lo[a]) / cell).floor().max(0.0) as u64).min(dims[a] - 1);
            (i(0) * dims[1] + i(1)) * dims[2] + i(2)
        };
        let mut order: Vec<(u64, u32)> = points
            .par_iter()
            .enumerate()
            .filter(|(_, p)| finite(p))
            .map(|(i, p)| (key_of(p), i as u32))
            .collect();
        order.par_sort_unstable();
        let mut cells = Vec::new();
        for (j, &(key, _)) in order.iter().enumerate() {
            if cells.last().is_none_or(|&(k, _)| k != key) {
                cells.push((key, j as u32));
            }
        }
        let xyz = order
            .par_iter()
            .map(|&(_, i)| {
                let p = points[i as usize];
                [p.x, p.y, p.z]
            })
            .collect();
        let (keys, ids) = order.into_iter().unzip();
        let table = make_table(&cells);
        Some(Grid {
            table,
            lo,
            cell,
            dims,
            margin: 1e-9 * scale + 1e-6 * cell,
            keys,
            xyz,
            ids,
            cells,
        })
    }

    fn cell_coords(&self, key: u64) -> [u64; 3] {
        let z = key % self.dims[2];
        let y = (key / self.dims[2]) % self.dims[1];
        [key / (self.dims[2] * self.dims[1]), y, z]
    }

    /// Index in `cells` of the cell with `key`, if occupied.
    fn find(&self, key: u64) -> Option<usize> {
        let mask = self.table.len() - 1;
        let mut s = slot(key, mask);
        loop {
            let (k, ci) = *self.table.get(s)?;
            if ci == u32::MAX {
                return None;
            }
            if k == key {
                return Some(ci as usize);
            }
            s = (s + 1) & mask;
        }
    }

    /// Position range of cell `ci`.
    fn cell_range(&self, ci: usize) -> std::ops::Range<usize> {
        let s = self.cells.get(ci).map_or(0, |c| c.1 as usize);
        let e = self
            .cells
            .get(ci + 1)
            .map_or(self.keys.len(), |c| c.1 as usize);
        s..e
    }

    /// Position range of the occupied cells with keys in `a..=b` (consecutive cells are
    /// adjacent in `cells`, so any occupied subset of them is one run).
    fn range(&self, a: u64, b: u64) -> std::ops::Range<usize> {
        let (mut s, mut e) = (usize::MAX, 0);
        for key in a..=b {
            if let Some(ci) = self.find(key) {
                let r = self.cell_range(ci);
                s = s.min(r.start);
                e = e.max(r.end);
            }
        }
        if s == usize::MAX {
            0..0
        } else {
            s..e
        }
    }

    /// The nine runs of positions (columns of three cells) around cell `c`, and the block's
    /// lower and upper corners (infinite where the grid ends: nothing lies beyond).
    fn block(&self, c: [u64; 3]) -> (Vec<std::ops::Range<usize>>, [f64; 3], [f64; 3]) {
        let mut runs = Vec::with_capacity(9);
        let (z0, z1) = (c[2].saturating_sub(1), (c[2] + 1).min(self.dims[2] - 1));
        for x in c[0].saturating_sub(1)..=(c[0] + 1).min(self.dims[0] - 1) {
            for y in c[1].saturating_sub(1)..=(c[1] + 1).min(self.dims[1] - 1) {
                let base = (x * self.dims[1] + y) * self.dims[2];
                let r = self.range(base + z0, base + z1);
                if !r.is_empty() {
                    runs.push(r);
                }
            }
        }
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        for a in 0..3 {
            lo[a] = if c[a] == 0 {
                f64::NEG_INFINITY
            } else {
                self.lo[a] + (c[a] - 1) as f64 * self.cell
            };
            hi[a] = if c[a] + 1 >= self.dims[a] {
                f64::INFINITY
            } else {
                self.lo[a] + (c[a] + 2) as f64 * self.cell
            };
        }
        (runs, lo, hi)
    }
}

/// For every point of `points`, calls `f(index, neighbours)` with its `k` nearest points (itself
/// included), exactly as `tree.nearest_k` would return them; `tree` must be built on `points`.
pub(crate) fn map_self_knn<T, F>(
    tree: &Knn,
    points: &[Point3<f64>],
    k: usize,
    f: &F,
) -> Option<Vec<T>>
where
    T: Send + Default + Clone,
    F: Fn(usize, &[(usize, f64)]) -> T + Sync,
{
    if k == 0 || k > super::kdtree::SMALL_K || tree.len() < k {
        return None;
    }
    let cell = cell_size(tree, points, k)?;
    let grid = Grid::new(points, cell)?;
    let answered: Vec<(u32, Option<T>)> = grid
        .cells
        .par_iter()
        .enumerate()
        .with_min_len(16)
        .flat_map_iter(|(ci, &(key, start))| {
            let end = grid
                .cells
                .get(ci + 1)
                .map_or(grid.keys.len(), |c| c.1 as usize);
            let (runs, blo, bhi) = grid.block(grid.cell_coords(key));
            let mut nb = Vec::with_capacity(k);
            let mut buf: Vec<(f64, u32)> = Vec::with_capacity(256);
            (start as usize..end)
                .map(|j| {
                    let q = grid.xyz[j];
                    // All candidates first, then one selection: cheaper than keeping a
                    // sorted k-best when the block holds only a few times k points.
                    buf.clear();
                    for r in &runs {
                        for (a, &id) in grid.xyz[r.clone()].iter().zip(&grid.ids[r.clone()]) {
                            let d2 = (a[0] - q[0]).powi(2)
                                + (a[1] - q[1]).powi(2)
                                + (a[2] - q[2]).powi(2);
                            buf.push((d2, id));
                        }
                    }
                    let by =
                        |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
                    if buf.len() > k {
                        buf.select_nth_unstable_by(k - 1, by);
                        buf.truncate(k);
                    }
                    buf.sort_unstable_by(by);
                    let id = grid.ids[j];
                    let gap = (0..3)
                        .map(|a| (q[a] - blo[a]).min(bhi[a] - q[a]))
                        .fold(f64::INFINITY, f64::min)
                        - grid.margin;
                    let items = &buf[..];
                    let proven = items.len() == k
                        && gap > 0.0
                        && items.last().is_some_and(|w| w.0 < gap * gap);
                    if !proven {
                        return (id, None);
                    }
                    nb.clear();
                    nb.extend(items.iter().map(|&(d2, i)| (i as usize, d2.sqrt())));
                    (id, Some(f(id as usize, &nb)))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let mut out = vec![T::default(); points.len()];
    let mut done = vec![false; points.len()];
    let mut rest = Vec::new();
    for (id, t) in answered {
        match t {
            Some(t) => {
                out[id as usize] = t;
                done[id as usize] = true;
            }
            None => rest.push(id as usize),
        }
    }
    rest.extend(
        (0..points.len()).filter(|&i| !done[i] && !points[i].coords.iter().all(|c| c.is_finite())),
    );
    let late: Vec<(usize, T)> = rest
        .par_iter()
        .map(|&i| (i, f(i, &tree.nearest_k(&points[i], k))))
        .collect();
    for (i, t) in late {
        out[i] = t;
    }
    Some(out)
}

/// A cell edge that holds the k nearest neighbours of most points: the 90th percentile of the
/// k-th neighbour distance over an even sample, at most 1.5x its median.
fn cell_size(tree: &Knn, points: &[Point3<f64>], k: usize) -> Option<f64> {
    let step = (points.len() / SIZE_SAMPLES).max(1);
    let mut d: Vec<f64> = points
        .par_iter()
        .step_by(step)
        .filter_map(|p| tree.nearest_k(p, k).last().map(|x| x.1))
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    if d.is_empty() {
        return None;
    }
    let i = (d.len() * 9 / 10).min(d.len() - 1);
    d.select_nth_unstable_by(i, f64::total_cmp);
    let p90 = d[i];
    let m = d.len() / 2;
    d.select_nth_unstable_by(m, f64::total_cmp);
    // Capped at 1.5x the median: on a dense scan a tenth of the voxels can be isolated noise
    // (one stray point makes one voxel), and its distances would size every surface point's
    // block at several times what it needs (40 M points: 10 % noise voxels, clean 4x slower
    // per voxel than at 10 M).
    Some(p90.min(1.5 * d[m]))
}
