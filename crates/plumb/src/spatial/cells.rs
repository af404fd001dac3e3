//! The one sparse cell grid: square (D = 2) or cubic (D = 3) cells keyed by integer cell
//! coordinates, holding whatever a stage buckets in them (point ids, normals, heights, counts).
//!
//! Sparse because scans are surfaces: most cells of a building's box are empty. Queries that
//! visit several cells ([`CellGrid::block`], [`CellGrid::around`]) do so in lexicographic key
//! order (last axis fastest), so a caller that collects in visit order gets the same list on
//! every run; [`CellGrid::iter`] is unordered and suits only order-free folds.

use std::collections::hash_map::Entry;
use std::collections::HashMap;

/// A sparse grid: cell `k` covers `origin[a] + cell·k[a] ≤ x[a] < origin[a] + cell·(k[a] + 1)`.
#[derive(Debug, Clone)]
pub struct CellGrid<const D: usize, V> {
    cell: f64,
    origin: [f64; D],
    cells: HashMap<[i64; D], V>,
}

impl<const D: usize, V> CellGrid<D, V> {
    /// An empty grid of cells of edge `cell` (same unit as the coordinates) anchored at zero.
    pub fn new(cell: f64) -> Self {
        Self::with_origin(cell, [0.0; D])
    }

    /// An empty grid whose cell `[0; D]` starts at `origin`.
    pub fn with_origin(cell: f64, origin: [f64; D]) -> Self {
        CellGrid {
            cell,
            origin,
            cells: HashMap::new(),
        }
    }

    /// Cell edge.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// The key of the cell holding `p` (coordinates beyond ±2⁶³ cells saturate).
    pub fn key(&self, p: [f64; D]) -> [i64; D] {
        std::array::from_fn(|a| ((p[a] - self.origin[a]) / self.cell).floor() as i64)
    }

    /// Lower corner of cell `k`.
    pub fn corner(&self, k: [i64; D]) -> [f64; D] {
        std::array::from_fn(|a| self.origin[a] + k[a] as f64 * self.cell)
    }

    /// The value of cell `k`, if it was ever filled.
    pub fn get(&self, k: &[i64; D]) -> Option<&V> {
        self.cells.get(k)
    }

    /// The map entry of cell `k`, for inserts that look at what is there.
    pub fn entry(&mut self, k: [i64; D]) -> Entry<'_, [i64; D], V> {
        self.cells.entry(k)
    }

    /// Occupied cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// True when no cell is occupied.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Every occupied cell with its value, in no particular order.
    pub fn iter(&self) -> impl Iterator<Item = (&[i64; D], &V)> {
        self.cells.iter()
    }

    /// Occupied cells with keys in the box `lo..=hi` (per axis), in lexicographic key order.
    /// The box is walked cell by cell: callers bound its volume.
    pub fn block(&self, lo: [i64; D], hi: [i64; D]) -> impl Iterator<Item = ([i64; D], &V)> {
        let mut next = (0..D).all(|a| lo[a] <= hi[a]).then_some(lo);
        std::iter::from_fn(move || loop {
            let k = next?;
            next = step(k, &lo, &hi);
            if let Some(v) = self.cells.get(&k) {
                return Some((k, v));
            }
        })
    }

    /// Occupied cells within `r` cells of `k` on every axis, in lexicographic key order.
    pub fn around(&self, k: [i64; D], r: i64) -> impl Iterator<Item = ([i64; D], &V)> {
        self.block(
            k.map(|c| c.saturating_sub(r)),
            k.map(|c| c.saturating_add(r)),
        )
    }
}

impl<const D: usize, V: Default> CellGrid<D, V> {
    /// The value of cell `k`, created empty on first use.
    pub fn at(&mut self, k: [i64; D]) -> &mut V {
        self.cells.entry(k).or_default()
    }
}

impl<const D: usize, T> CellGrid<D, Vec<T>> {
    /// Appends `t` to the cell holding `p`.
    pub fn push(&mut self, p: [f64; D], t: T) {
        let k = self.key(p);
        self.at(k).push(t);
    }

    /// The items of cell `k` (empty when the cell is).
    pub fn items(&self, k: &[i64; D]) -> &[T] {
        self.cells.get(k).map_or(&[], Vec::as_slice)
    }
}

/// The key after `k` in lexicographic order within `lo..=hi`, or `None` past the end.
fn step<const D: usize>(mut k: [i64; D], lo: &[i64; D], hi: &[i64; D]) -> Option<[i64; D]> {
    for a in (0..D).rev() {
        if k[a] < hi[a] {
            k[a] += 1;
            return Some(k);
        }
        k[a] = lo[a];
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn keys_follow_the_origin_and_the_floor() {
        let g: CellGrid<2, ()> = CellGrid::with_origin(0.5, [1.0, -1.0]);
        assert_eq!(g.key([1.0, -1.0]), [0, 0]);
        assert_eq!(g.key([0.99, -1.01]), [-1, -1]);
        assert_eq!(g.key([2.25, 0.0]), [2, 2]);
        assert_eq!(g.corner([2, 2]), [2.0, 0.0]);
    }

    proptest! {
        /// A box query returns exactly the occupied cells a scan of every cell finds inside the
        /// box, in lexicographic order.
        #[test]
        fn block_is_the_brute_force_answer(
            pts in prop::collection::vec(prop::array::uniform3(-3.0f64..3.0), 0..60),
            lo in prop::array::uniform3(-5i64..5),
            ext in prop::array::uniform3(0i64..5),
        ) {
            let mut g: CellGrid<3, Vec<usize>> = CellGrid::new(0.7);
            for (i, p) in pts.iter().enumerate() {
                g.push(*p, i);
            }
            let hi = [lo[0] + ext[0], lo[1] + ext[1], lo[2] + ext[2]];
            let got: Vec<([i64; 3], Vec<usize>)> =
                g.block(lo, hi).map(|(k, v)| (k, v.clone())).collect();
            let mut want: Vec<([i64; 3], Vec<usize>)> = g
                .iter()
                .filter(|(k, _)| (0..3).all(|a| lo[a] <= k[a] && k[a] <= hi[a]))
                .map(|(k, v)| (*k, v.clone()))
                .collect();
            want.sort();
            prop_assert_eq!(got, want);
        }

        /// `around` with radius 1 holds every point within one cell edge of the query's cell.
        #[test]
        fn around_holds_every_near_point(
            pts in prop::collection::vec(prop::array::uniform2(-2.0f64..2.0), 1..40),
            q in prop::array::uniform2(-2.0f64..2.0),
        ) {
            let cell = 0.4;
            let mut g: CellGrid<2, Vec<usize>> = CellGrid::new(cell);
            for (i, p) in pts.iter().enumerate() {
                g.push(*p, i);
            }
            let near: Vec<usize> =
                g.around(g.key(q), 1).flat_map(|(_, v)| v.iter().copied()).collect();
            for (i, p) in pts.iter().enumerate() {
                if (p[0] - q[0]).hypot(p[1] - q[1]) < cell {
                    prop_assert!(near.contains(&i));
                }
            }
        }
    }
}
