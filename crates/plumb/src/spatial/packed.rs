//! A packed point grid for fixed-radius queries: points sorted by cell, one contiguous run per
//! cell, positions stored relative to the grid's corner in f32 (exact enough after the shift,
//! and half the memory traffic of the region growing's neighbour loops).

use crate::geom::Point3;
use rayon::prelude::*;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Multiply-xorshift hasher for packed cell keys: std's SipHash dominated the neighbour queries.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(self.0 ^ u64::from(b));
        }
    }
    fn write_u64(&mut self, k: u64) {
        let h = (self.0 ^ k).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 29);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

type KeyMap<V> = HashMap<u64, V, BuildHasherDefault<KeyHasher>>;

/// Uniform grid over the points with cells of the search radius: a radius query reads the
/// 27 cells around the query; surface data leaves most cells empty, so a hash beats an array.
pub struct PackedGrid {
    cell: f64,
    origin: Point3<f64>,
    cells: KeyMap<(u32, u32)>,
    /// Point indices sorted by cell.
    order: Vec<u32>,
    /// Positions relative to `origin`, in `order` (f32 is safe after the shift).
    local: Vec<[f32; 3]>,
}

fn pack(c: [i64; 3]) -> u64 {
    // 21 bits per axis: 2 M cells, i.e. 100 km at 5 cm.
    let m = (1u64 << 21) - 1;
    ((c[0] as u64) & m) | (((c[1] as u64) & m) << 21) | (((c[2] as u64) & m) << 42)
}

impl PackedGrid {
    /// Builds the grid; `cell` must be > 0.
    pub fn new(points: &[Point3<f64>], cell: f64) -> PackedGrid {
        let origin = points
            .iter()
            .fold(Point3::from([f64::INFINITY; 3]), |a, p| a.inf(p));
        let origin = if points.is_empty() {
            Point3::origin()
        } else {
            origin
        };
        let mut keyed: Vec<(u64, u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| (pack(Self::coords(origin, cell, p)), i as u32))
            .collect();
        keyed.par_sort_unstable();
        let mut cells = KeyMap::default();
        let mut start = 0usize;
        for i in 1..=keyed.len() {
            if i == keyed.len() || keyed[i].0 != keyed[start].0 {
                cells.insert(keyed[start].0, (start as u32, i as u32));
                start = i;
            }
        }
        let order: Vec<u32> = keyed.iter().map(|k| k.1).collect();
        let local = order
            .iter()
            .map(|&i| {
                let d = points[i as usize] - origin;
                [d.x as f32, d.y as f32, d.z as f32]
            })
            .collect();
        PackedGrid {
            cell,
            origin,
            cells,
            order,
            local,
        }
    }

    fn coords(origin: Point3<f64>, cell: f64, p: &Point3<f64>) -> [i64; 3] {
        let d = (p - origin) / cell;
        [d.x.floor() as i64, d.y.floor() as i64, d.z.floor() as i64]
    }

    /// Calls `f(index, squared distance)` for every point within `r` (≤ cell) of `p`.
    pub fn for_each_within(&self, p: &Point3<f64>, r: f64, mut f: impl FnMut(u32, f32)) {
        let c = Self::coords(self.origin, self.cell, p);
        let d = p - self.origin;
        let q = [d.x as f32, d.y as f32, d.z as f32];
        let r2 = (r * r) as f32;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let key = [c[0] + dx, c[1] + dy, c[2] + dz];
                    if key.iter().any(|&k| k < 0) {
                        continue;
                    }
                    let Some(&(a, b)) = self.cells.get(&pack(key)) else {
                        continue;
                    };
                    for j in a as usize..b as usize {
                        let l = self.local[j];
                        let e = [l[0] - q[0], l[1] - q[1], l[2] - q[2]];
                        let d2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
                        if d2 <= r2 {
                            f(self.order[j], d2);
                        }
                    }
                }
            }
        }
    }
}
