//! Streaming voxel downsampling: chunks go in, one centroid per occupied voxel comes out.

use crate::cloud::{LocalFrame, PointChunk, PointCloud};
use crate::geom::{Point3, Vector3};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Integer voxel coordinates. i64 per axis: a 2 cm cell covers ±1.8e17 m, so no site overflows
/// (PCL packs keys into 32 bits and breaks at a few tens of metres with fine leaves).
pub type VoxelKey = [i64; 3];

/// An FxHash-style word mixer with a murmur finaliser for voxel keys: SipHash is needlessly slow
/// for integer triples, and hash order never leaks out because [`VoxelGrid::finish`] sorts by key.
///
/// `[i64; 3]` hashes as one 24-byte `write` (integer slices write their bytes at once) plus a
/// length prefix, so `write` takes 8-byte words rather than bytes.
#[derive(Default, Clone, Copy)]
pub struct KeyHasher(u64);

const SEED: u64 = 0x517c_c1b7_2722_0a95;

impl KeyHasher {
    #[inline]
    fn mix(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(5) ^ w).wrapping_mul(SEED);
    }
}

impl Hasher for KeyHasher {
    #[inline]
    fn finish(&self) -> u64 {
        // The finaliser spreads the low-entropy high bits (neighbouring voxels differ by 1)
        // over the bits hashbrown uses for buckets and tags.
        let mut h = self.0;
        h ^= h >> 33;
        h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^= h >> 33;
        h
    }

    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        let mut words = bytes.chunks_exact(8);
        for w in words.by_ref() {
            let mut a = [0u8; 8];
            a.copy_from_slice(w);
            self.mix(u64::from_le_bytes(a));
        }
        for &b in words.remainder() {
            self.mix(b as u64);
        }
    }

    #[inline]
    fn write_u64(&mut self, v: u64) {
        self.mix(v);
    }

    #[inline]
    fn write_i64(&mut self, v: i64) {
        self.mix(v as u64);
    }

    #[inline]
    fn write_usize(&mut self, v: usize) {
        self.mix(v as u64);
    }
}

/// Hash map builder for voxel keys.
pub type KeyBuild = BuildHasherDefault<KeyHasher>;

/// Running sums of one voxel (local coordinates).
#[derive(Debug, Clone, Copy)]
struct Acc {
    sum: Vector3<f64>,
    count: u32,
}

impl Acc {
    const EMPTY: Acc = Acc {
        sum: Vector3::new(0.0, 0.0, 0.0),
        count: 0,
    };
}

/// Bits per axis of a packed key: ±2^20 voxels is ±21 km at 2 cm, more than any site.
const PACK_BITS: u32 = 21;
const PACK_BIAS: i64 = 1 << (PACK_BITS - 1);
const PACK_MASK: u64 = (1 << PACK_BITS) - 1;

/// Packs a key into one word when every axis fits, biased so that the packed order is the
/// lexicographic order of the keys (which [`VoxelGrid::finish`] sorts by).
#[inline]
fn pack(k: &VoxelKey) -> Option<u64> {
    let mut w = 0u64;
    for &c in k {
        let b = c.checked_add(PACK_BIAS)?;
        if !(0..(1 << PACK_BITS)).contains(&b) {
            return None;
        }
        w = (w << PACK_BITS) | b as u64;
    }
    Some(w)
}

#[inline]
fn unpack(w: u64) -> VoxelKey {
    let axis = |shift: u32| ((w >> shift) & PACK_MASK) as i64 - PACK_BIAS;
    [axis(2 * PACK_BITS), axis(PACK_BITS), axis(0)]
}

/// The voxel of a local point; `as` saturates, so even absurd coordinates give a valid key.
#[inline]
fn key_of(l: &Vector3<f64>, cell: f64) -> VoxelKey {
    [
        floor_i64(l.x / cell),
        floor_i64(l.y / cell),
        floor_i64(l.z / cell),
    ]
}

/// `v.floor() as i64` without the libm call that baseline x86-64 makes of `floor` (5 % of a
/// 40 M-point voxel pass): truncate, then step down where truncation rounded up.
#[inline]
fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    if (t as f64) > v {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// Packed keys never use the top bit (three 21-bit axes), so it marks an empty slot.
const FREE: u64 = u64::MAX;

/// An open-addressing table from packed key to running sums, linear probing, at most half
/// full. It exists for one reason: the voxel pass is one random memory access per point into
/// tens of megabytes, and a generic map gives the processor no chance to overlap those misses.
/// [`Table::add_batch`] first reads every point's home slot (independent loads, in flight
/// together), then walks the batch in order.
#[derive(Debug, Clone)]
struct Table {
    slots: Vec<(u64, Acc)>,
    len: usize,
}

/// Points whose home slots are loaded ahead of their update.
const BATCH: usize = 32;

impl Default for Table {
    fn default() -> Self {
        Table {
            slots: vec![(FREE, Acc::EMPTY); 1 << 10],
            len: 0,
        }
    }
}

impl Table {
    #[inline]
    fn home(&self, w: u64) -> usize {
        // A different multiplier from `shard_of`, so the shard and the slot do not correlate.
        let bits = self.slots.len().trailing_zeros();
        (w.wrapping_mul(0xff51_afd7_ed55_8ccd) >> (64 - bits)) as usize
    }

    fn len(&self) -> usize {
        self.len
    }

    #[cfg(test)]
    fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Room for `extra` more keys at most half full.
    fn reserve(&mut self, extra: usize) {
        if (self.len + extra) * 2 <= self.slots.len() {
            return;
        }
        let want = ((self.len + extra) * 2).next_power_of_two();
        let old = std::mem::replace(&mut self.slots, vec![(FREE, Acc::EMPTY); want]);
        let mask = want - 1;
        for (w, acc) in old.into_iter().filter(|e| e.0 != FREE) {
            let mut i = self.home(w);
            while self.slots[i].0 != FREE {
                i = (i + 1) & mask;
            }
            self.slots[i] = (w, acc);
        }
    }

    /// The sums of key `w`, from its probe start `i` (a new key is inserted; room is reserved).
    #[inline]
    fn entry_from(&mut self, w: u64, mut i: usize) -> &mut Acc {
        let mask = self.slots.len() - 1;
        loop {
            let k = self.slots[i].0;
            if k == w {
                break;
            }
            if k == FREE {
                self.slots[i].0 = w;
                self.len += 1;
                break;
            }
            i = (i + 1) & mask;
        }
        &mut self.slots[i].1
    }

    fn entry(&mut self, w: u64) -> &mut Acc {
        self.reserve(1);
        let i = self.home(w);
        self.entry_from(w, i)
    }

    /// Adds `(key, local point)` pairs in order (at most [`BATCH`]).
    fn add_batch(&mut self, batch: &[(u64, Vector3<f64>)]) {
        self.reserve(batch.len());
        let mut homes = [0usize; BATCH];
        let mut touch = 0u64;
        for (h, (w, _)) in homes.iter_mut().zip(batch) {
            *h = self.home(*w);
            // The load is the point: it starts the miss now. Its value feeds nothing but a
            // counter, which keeps the compiler from dropping it.
            touch = touch.wrapping_add(self.slots[*h].0);
        }
        std::hint::black_box(touch);
        for (h, (w, l)) in homes.iter().zip(batch) {
            let acc = self.entry_from(*w, *h);
            acc.sum += l;
            acc.count += 1;
        }
    }

    fn iter(&self) -> impl Iterator<Item = (u64, &Acc)> + '_ {
        self.slots
            .iter()
            .filter(|e| e.0 != FREE)
            .map(|(w, a)| (*w, a))
    }
}

/// Which shard a packed key belongs to: high bits of a multiplicative hash (the maps themselves
/// index buckets by the low bits of [`KeyHasher`], so the two do not correlate).
#[inline]
fn shard_of(w: u64, shards: usize) -> usize {
    ((w.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 32) as usize) % shards.max(1)
}

/// Coarsest cell a capped grid grows to, metres: the check's own limit on `--voxel`.
pub const MAX_CELL: f64 = 0.5;

/// Share of its voxel cap that a capped grid coarsens to: high enough that the cell ends
/// within about 8 % of the finest that fits (on surfaces the count falls as the cell squared),
/// low enough that a scan still streaming in does not make it coarsen at every chunk (each
/// time sorts every voxel: on the road pair, from 2 to 3.9 cm, 3.4 s of a 10.4 s read).
const LAND: f64 = 0.85;

/// Chunks smaller than this are added on the calling thread.
const PARALLEL_MIN: usize = 4096;

/// A voxel grid fed chunk by chunk; memory grows with occupied voxels, not with points.
///
/// Keys within ±2^20 voxels of the origin (every real site) live in maps keyed by one packed
/// word (40 bytes a voxel instead of 56), sharded by key so that the rayon threads update them
/// in parallel, each shard seeing its points in chunk order (so sums, and results, do not depend
/// on the thread count); farther keys live in one map keyed by the full triple.
#[derive(Debug, Clone)]
pub struct VoxelGrid {
    cell: f64,
    max_voxels: usize,
    frame: Option<LocalFrame>,
    near: Vec<Table>,
    far: HashMap<VoxelKey, Acc, KeyBuild>,
    points_in: u64,
    non_finite: u64,
}

impl VoxelGrid {
    /// A grid of cubic cells of edge `cell` metres (non-positive or non-finite: 1 mm).
    pub fn new(cell: f64) -> Self {
        let cell = if cell.is_finite() && cell > 0.0 {
            cell
        } else {
            1e-3
        };
        VoxelGrid {
            cell,
            max_voxels: usize::MAX,
            frame: None,
            near: (0..rayon::current_num_threads().clamp(1, 16))
                .map(|_| Table::default())
                .collect(),
            far: HashMap::default(),
            points_in: 0,
            non_finite: 0,
        }
    }

    /// The same grid, which coarsens its cell whenever a chunk leaves it with more than
    /// `max_voxels` voxels (up to [`MAX_CELL`]): its memory then stays bounded on a site of any
    /// size and density, and the cloud it leaves fits the stages after it.
    pub fn with_max_voxels(mut self, max_voxels: usize) -> Self {
        self.max_voxels = max_voxels.max(1);
        self
    }

    /// The cell edge, metres (the one asked for, or larger once the grid has coarsened).
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Adds a chunk of world-coordinate points; the first finite point fixes the local origin.
    pub fn add_chunk(&mut self, chunk: &PointChunk) {
        self.add_chunk_uncapped(chunk);
        // Checked between chunks only, which the reader cuts the same way for any thread count.
        while self.voxels() > self.max_voxels && self.cell < MAX_CELL {
            self.coarsen();
        }
    }

    /// Re-grids at a coarser cell, chosen so that about [`LAND`] of `max_voxels` remain (a
    /// surface's voxels fall as the cell squared): each voxel's sums move to the coarse voxel
    /// that holds its centroid, merged in key order so that the sums do not depend on how the
    /// keys were sharded. A point thus lands at most one fine cell from where a direct grid of
    /// the coarse cell would put it.
    fn coarsen(&mut self) {
        let n = self.voxels() as f64;
        let grow = (n / (LAND * self.max_voxels as f64)).sqrt().max(1.01);
        let cell = ((self.cell * grow * 1e4).ceil() / 1e4).min(MAX_CELL);
        let new_key = |a: &Acc| key_of(&(a.sum / f64::from(a.count)), cell);
        let shards = self.near.len();
        // Keys computed once and compared as words: the sort is most of a coarsening's cost.
        let mut near: Vec<(u64, u64, Acc)> = Vec::with_capacity(self.voxels());
        let mut far: Vec<(VoxelKey, VoxelKey, Acc)> =
            self.far.drain().map(|(k, a)| (new_key(&a), k, a)).collect();
        // Each table is freed as soon as it is copied out.
        for table in std::mem::take(&mut self.near) {
            for (w, a) in table.iter() {
                match pack(&new_key(a)) {
                    Some(nw) => near.push((nw, w, *a)),
                    None => far.push((new_key(a), unpack(w), *a)),
                }
            }
        }
        near.sort_unstable_by_key(|&(nw, w, _)| (nw, w));
        far.sort_unstable_by_key(|&(nk, k, _)| (nk, k));
        self.near = (0..shards).map(|_| Table::default()).collect();
        self.cell = cell;
        let merged = (near.into_iter().map(|(nw, _, a)| (unpack(nw), a)))
            .chain(far.into_iter().map(|(nk, _, a)| (nk, a)));
        for (k, a) in merged {
            let acc = self.acc_mut(k);
            acc.sum += a.sum;
            acc.count += a.count;
        }
    }

    fn add_chunk_uncapped(&mut self, chunk: &PointChunk) {
        let first = chunk
            .positions
            .iter()
            .position(|p| p.coords.iter().all(|c| c.is_finite()));
        let parallel = self.near.len() > 1 && chunk.len() >= PARALLEL_MIN;
        let (Some(first), true) = (first, parallel) else {
            for p in &chunk.positions {
                self.add_point(p);
            }
            return;
        };
        // Points before the first finite one are all non-finite; this one fixes the origin.
        for p in &chunk.positions[..=first] {
            self.add_point(p);
        }
        let rest = &chunk.positions[first + 1..];
        self.add_parallel(rest);
    }

    /// Adds points with the frame fixed: each shard's thread walks all of them and keeps its own;
    /// the first shard's thread also takes the far keys and counts the non-finite points.
    fn add_parallel(&mut self, pts: &[Point3<f64>]) {
        use rayon::prelude::*;
        let frame = self.frame.unwrap_or_default();
        let (cell, shards) = (self.cell, self.near.len());
        let far = std::sync::Mutex::new((&mut self.far, 0u64));
        self.near.par_iter_mut().enumerate().for_each(|(s, map)| {
            let mut far = if s == 0 { far.lock().ok() } else { None };
            let mut batch: Vec<(u64, Vector3<f64>)> = Vec::with_capacity(BATCH);
            for p in pts {
                if !p.coords.iter().all(|c| c.is_finite()) {
                    if let Some(f) = far.as_mut() {
                        f.1 += 1;
                    }
                    continue;
                }
                let l = frame.to_local(p).coords;
                let key = key_of(&l, cell);
                match pack(&key) {
                    Some(w) if shard_of(w, shards) == s => {
                        batch.push((w, l));
                        if batch.len() == BATCH {
                            map.add_batch(&batch);
                            batch.clear();
                        }
                    }
                    Some(_) => {}
                    None => {
                        if let Some(f) = far.as_mut() {
                            let acc = f.0.entry(key).or_insert(Acc::EMPTY);
                            acc.sum += l;
                            acc.count += 1;
                        }
                    }
                }
            }
            map.add_batch(&batch);
        });
        let non_finite = far.into_inner().map_or(0, |f| f.1);
        self.points_in += pts.len() as u64;
        self.non_finite += non_finite;
    }

    /// Adds one world-coordinate point.
    #[inline]
    pub fn add_point(&mut self, p: &Point3<f64>) {
        self.points_in += 1;
        if !p.coords.iter().all(|c| c.is_finite()) {
            self.non_finite += 1;
            return;
        }
        let frame = *self.frame.get_or_insert(LocalFrame { origin: p.coords });
        let l = frame.to_local(p).coords;
        let acc = self.acc_mut(key_of(&l, self.cell));
        acc.sum += l;
        acc.count += 1;
    }

    /// The sums of voxel `key`, inserted empty when new.
    fn acc_mut(&mut self, key: VoxelKey) -> &mut Acc {
        let shards = self.near.len();
        let packed = pack(&key).map(|w| (w, shard_of(w, shards)));
        // `new` makes at least one shard, so the far map only ever takes unpackable keys.
        match packed.and_then(|(w, s)| Some((w, self.near.get_mut(s)?))) {
            Some((w, map)) => map.entry(w),
            None => self.far.entry(key).or_insert(Acc::EMPTY),
        }
    }

    /// Points offered so far (finite or not).
    pub fn points_in(&self) -> u64 {
        self.points_in
    }

    /// Points skipped because a coordinate was NaN or infinite.
    pub fn non_finite(&self) -> u64 {
        self.non_finite
    }

    /// Occupied voxels so far.
    pub fn voxels(&self) -> usize {
        self.near.iter().map(Table::len).sum::<usize>() + self.far.len()
    }

    /// Per-voxel centroids in the local frame, sorted by voxel key (independent of hash order,
    /// chunking and thread count).
    pub fn finish(self) -> PointCloud {
        let frame = self.frame.unwrap_or_default();
        let centroid = |a: &Acc| Point3::from(a.sum / a.count as f64);
        let mut near: Vec<(u64, Point3<f64>)> = Vec::with_capacity(self.voxels());
        for shard in self.near {
            near.extend(shard.iter().map(|(k, a)| (k, centroid(a))));
        }
        near.sort_unstable_by_key(|c| c.0);
        let mut all: Vec<(VoxelKey, Point3<f64>)> = Vec::new();
        if !self.far.is_empty() {
            all = self.far.iter().map(|(k, a)| (*k, centroid(a))).collect();
            all.extend(near.iter().map(|(w, p)| (unpack(*w), *p)));
            all.sort_unstable_by_key(|c| c.0);
        }
        let positions = if all.is_empty() {
            near.into_iter().map(|c| c.1).collect()
        } else {
            all.into_iter().map(|c| c.1).collect()
        };
        PointCloud {
            frame,
            positions,
            normals: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chunk(pts: &[[f64; 3]]) -> PointChunk {
        PointChunk {
            positions: pts.iter().map(|p| Point3::from(*p)).collect(),
            ..Default::default()
        }
    }

    #[test]
    fn centroids_and_counts() {
        let mut g = VoxelGrid::new(1.0);
        g.add_chunk(&chunk(&[
            [10.0, 10.0, 10.0],
            [10.5, 10.2, 10.4],
            [11.5, 10.0, 10.0],
            [f64::NAN, 0.0, 0.0],
        ]));
        assert_eq!(g.points_in(), 4);
        assert_eq!(g.non_finite(), 1);
        assert_eq!(g.voxels(), 2);
        let c = g.finish();
        assert_eq!(c.frame.origin, Vector3::new(10.0, 10.0, 10.0));
        assert_eq!(c.len(), 2);
        assert!((c.positions[0] - Point3::new(0.25, 0.1, 0.2)).norm() < 1e-12);
        assert!((c.positions[1] - Point3::new(1.5, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn georeferenced_keys_do_not_overflow_and_keep_submillimetre() {
        let mut g = VoxelGrid::new(0.03);
        let pts: Vec<[f64; 3]> = (0..200)
            .map(|i| {
                let s = if i % 2 == 0 { 1.0 } else { -1.0 };
                [
                    5.0e5 + s * 1.0e7 + (i as f64) * 0.0001,
                    4.0e6 - s * 1.0e7,
                    1.0e7 * s + 0.001,
                ]
            })
            .collect();
        g.add_chunk(&chunk(&pts));
        let c = g.finish();
        // Two far-apart clusters (±1e7 m) stay separate voxels, each with the right centroid.
        assert_eq!(c.len(), 2);
        let w: Vec<Point3<f64>> = c.positions.iter().map(|p| c.frame.to_world(p)).collect();
        let mean_x_even =
            5.0e5 + 1.0e7 + (0..100).map(|k| (2 * k) as f64 * 0.0001).sum::<f64>() / 100.0;
        assert!(w
            .iter()
            .any(|p| (p.x - mean_x_even).abs() < 1e-6 && (p.z - (1.0e7 + 0.001)).abs() < 1e-6));
    }

    #[test]
    fn ten_km_site_at_3cm_from_a_1e7_origin_keeps_exact_keys() {
        let mut g = VoxelGrid::new(0.03);
        let o = [1.0e7 + 0.004, 1.0e7 + 0.004, 100.004];
        // Corners of a 10 km square site, 1 cm inside their voxels.
        for (dx, dy) in [
            (0.0, 0.0),
            (10_000.0, 0.0),
            (0.0, 10_000.0),
            (10_000.0, 10_000.0),
        ] {
            g.add_point(&Point3::new(o[0] + dx, o[1] + dy, o[2]));
        }
        assert!(g.far.is_empty(), "a 10 km site packs into one word");
        let keys: Vec<VoxelKey> = g
            .near
            .iter()
            .flat_map(|m| m.iter())
            .map(|(w, _)| unpack(w))
            .collect();
        let far = keys.iter().map(|k| k[0].max(k[1])).max().unwrap();
        // 10 000 m / 3 cm = 333 333.33: the far corner is in voxel 333 333 along each axis.
        assert_eq!(far, 333_333);
        assert_eq!(g.voxels(), 4);
    }

    #[test]
    fn the_table_keeps_every_key_through_growth_as_a_map_does() {
        use rand::{rngs::SmallRng, Rng, SeedableRng};
        let mut rng = SmallRng::seed_from_u64(3);
        let mut table = Table::default();
        let mut map: HashMap<u64, (Vector3<f64>, u32)> = HashMap::new();
        for round in 0..400 {
            // Clustered keys (neighbouring voxels) with repeats, in batches of every size.
            let n = round % (BATCH + 1);
            let batch: Vec<(u64, Vector3<f64>)> = (0..n)
                .map(|_| {
                    let w = rng.random_range(0..5000u64) * 3;
                    (w, Vector3::new(rng.random(), rng.random(), rng.random()))
                })
                .collect();
            if round % 7 == 0 {
                for (w, l) in &batch {
                    let acc = table.entry(*w);
                    acc.sum += l;
                    acc.count += 1;
                }
            } else {
                table.add_batch(&batch);
            }
            for (w, l) in &batch {
                let e = map.entry(*w).or_insert((Vector3::zeros(), 0));
                e.0 += l;
                e.1 += 1;
            }
        }
        assert!(table.slots.len() > 1 << 10, "the table grew");
        assert_eq!(table.len(), map.len());
        for (w, acc) in table.iter() {
            let (sum, count) = map[&w];
            assert_eq!(acc.count, count);
            assert_eq!(acc.sum, sum, "same sums in the same order");
        }
    }

    #[test]
    fn packing_keeps_the_key_order_and_round_trips() {
        let keys: Vec<VoxelKey> = vec![
            [-PACK_BIAS, 5, -3],
            [-1, PACK_BIAS - 1, 0],
            [0, -PACK_BIAS, 7],
            [0, 0, -1],
            [0, 0, 0],
            [3, -2, PACK_BIAS - 1],
        ];
        let packed: Vec<u64> = keys.iter().map(|k| pack(k).unwrap()).collect();
        assert!(
            packed.windows(2).all(|w| w[0] < w[1]),
            "packed order follows key order"
        );
        for (k, w) in keys.iter().zip(&packed) {
            assert_eq!(unpack(*w), *k);
        }
        assert_eq!(pack(&[PACK_BIAS, 0, 0]), None);
        assert_eq!(pack(&[0, i64::MIN, 0]), None);
    }

    #[test]
    fn near_and_far_voxels_come_out_in_key_order() {
        let mut g = VoxelGrid::new(1.0);
        // Origin at 0; one voxel beyond the packed range on each side, two near ones.
        for x in [0.5, 3.0e6, -2.5, -3.0e6, 1.5] {
            g.add_point(&Point3::new(x, 0.5, 0.5));
        }
        assert_eq!((g.voxels() - g.far.len(), g.far.len()), (3, 2));
        let xs: Vec<f64> = g.finish().positions.iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![-3.0e6 - 0.5, -3.0, 0.0, 1.0, 3.0e6 - 0.5]);
    }

    #[test]
    fn key_hashes_of_neighbours_differ_in_their_low_bits() {
        use std::hash::BuildHasher;
        let b = KeyBuild::default();
        let mut low: Vec<u64> = (0..64i64)
            .map(|i| b.hash_one([i, 0i64, 0i64]) & 0x3ff)
            .collect();
        low.sort_unstable();
        low.dedup();
        // 64 neighbours into 1024 buckets: a poor hash would pile them into a few.
        assert!(low.len() >= 55, "{}", low.len());
    }

    #[test]
    fn sharded_parallel_adds_equal_one_shard_sequential_adds() {
        let pts: Vec<[f64; 3]> = (0..50_000)
            .map(|i| {
                let t = i as f64;
                let bad = if i % 997 == 5 { f64::NAN } else { 0.0 };
                let far = if i % 1501 == 7 { 1.0e5 } else { 0.0 };
                [
                    (t * 0.37).sin() * 30.0 + bad,
                    (t * 0.11).cos() * 20.0,
                    (t * 0.07).sin() + far,
                ]
            })
            .collect();
        let mut one = VoxelGrid::new(0.05);
        one.near.truncate(1);
        let mut many = VoxelGrid::new(0.05);
        many.near = (0..5).map(|_| Table::default()).collect();
        for c in pts.chunks(10_000) {
            one.add_chunk(&chunk(c));
            many.add_chunk(&chunk(c));
        }
        assert_eq!(many.points_in(), 50_000);
        assert_eq!(one.non_finite(), many.non_finite());
        assert!(many.non_finite() > 40);
        assert!(!many.far.is_empty(), "far keys are exercised");
        assert!(
            many.near.iter().all(|m| !m.is_empty()),
            "every shard is used"
        );
        let (a, b) = (one.finish(), many.finish());
        assert!(a.len() > 1000);
        assert_eq!(a.positions, b.positions);
    }

    #[test]
    fn result_does_not_depend_on_chunking_or_order() {
        let pts: Vec<[f64; 3]> = (0..5000)
            .map(|i| {
                let t = i as f64;
                [
                    (t * 0.37).sin() * 3.0,
                    (t * 0.11).cos() * 2.0,
                    (t * 0.07).sin(),
                ]
            })
            .collect();
        let mut a = VoxelGrid::new(0.1);
        a.add_chunk(&chunk(&pts));
        let mut b = VoxelGrid::new(0.1);
        // Same first point (it fixes the origin), then the rest in chunks of 333.
        for c in pts.chunks(333) {
            b.add_chunk(&chunk(c));
        }
        let (a, b) = (a.finish(), b.finish());
        assert_eq!(a.len(), b.len());
        assert!(a.len() > 100);
        assert_eq!(a.positions, b.positions);
    }

    /// 200,000 points on a 20 x 10 m slope, 1 cm apart, georeferenced.
    fn slope() -> Vec<[f64; 3]> {
        (0..200_000)
            .map(|i| {
                let (x, y) = ((i % 2000) as f64 * 0.01, (i / 2000) as f64 * 0.1);
                [5e5 + x, 4e6 + y, 12.0 + 0.3 * x]
            })
            .collect()
    }

    fn capped(pts: &[[f64; 3]], cell: f64, max: usize) -> VoxelGrid {
        let mut g = VoxelGrid::new(cell).with_max_voxels(max);
        for c in pts.chunks(20_000) {
            g.add_chunk(&chunk(c));
        }
        g
    }

    #[test]
    fn a_capped_grid_coarsens_to_fit_and_keeps_the_surface() {
        let pts = slope();
        let fine = capped(&pts, 0.02, usize::MAX).voxels();
        let g = capped(&pts, 0.02, fine / 3);
        let (cell, n) = (g.cell(), g.voxels());
        assert!(n <= fine / 3 && n >= fine / 6, "{n} voxels of {fine}");
        // Not much coarser than the grid that fits: a direct grid at 80 % of the cell would not.
        assert!(cell > 0.02 && capped(&pts, cell * 0.8, usize::MAX).voxels() > n);
        // Whole fine voxels move, never split, so it leaves fewer than a direct grid: here,
        // rows 10 cm apart coarsened four times, a fifth fewer.
        let direct = capped(&pts, cell, usize::MAX).voxels();
        assert!(
            n <= direct && n * 10 > direct * 7,
            "{n} voxels, {direct} in a direct grid"
        );
        let c = g.finish();
        for p in &c.positions {
            // Local frame: the first point (x = 5e5, z = 12) is the origin.
            assert!((p.z - 0.3 * p.x).abs() < 1e-9, "{p}");
        }
    }

    #[test]
    fn a_capped_grid_does_not_depend_on_the_thread_count() {
        let pts = slope();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| capped(&pts, 0.01, 40_000).finish())
        };
        let (one, three) = (run(1), run(3));
        assert!(one.len() > 1000);
        assert_eq!(one.positions, three.positions);
    }
}
