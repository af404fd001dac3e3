//! Neighbour search shared by cleaning and registration: a static k-d tree in f64.
//!
//! An own tree rather than kiddo: kiddo's query order for equal distances is not specified, and
//! every result here must be bit-for-bit reproducible, so ties are broken by point index inside
//! the search itself (the candidate set is ordered by `(distance², index)`). f64 keeps
//! georeferenced inputs exact without a second origin shift.
//!
//! Because the answer is defined by `(distance², index)` alone, it does not depend on how the
//! tree is built or walked: the build runs in parallel, whole-cloud queries
//! ([`Knn::map_self_knn`]) run in tree order and start from the query's own leaf, and all of
//! them still return exactly what a brute-force scan would.

use crate::geom::Point3;
use rayon::prelude::*;

/// Points per leaf: small enough for cheap leaf scans, large enough to keep the tree shallow.
const LEAF: usize = 16;

/// Largest `k` served by the fixed-size candidate array (larger `k` use a growable one).
pub(crate) const SMALL_K: usize = 32;

/// Subtrees at least this large are built on two threads.
const PAR_BUILD: usize = 1 << 15;

#[derive(Debug, Clone, Copy)]
enum Kind {
    Leaf {
        start: u32,
        end: u32,
    },
    Split {
        axis: u8,
        value: f64,
        left: u32,
        right: u32,
    },
}

/// A tree node with the bounding box of its points: the box prunes far tighter than the
/// splitting planes alone on surface-like data, where most of a cell is empty.
#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    kind: Kind,
}

const EMPTY: Node = Node {
    lo: [0.0; 3],
    hi: [0.0; 3],
    kind: Kind::Leaf { start: 0, end: 0 },
};

impl Node {
    /// Squared distance from `q` to the box, summed in the same axis order as point
    /// distances: rounding is monotone, so it never exceeds the computed d² of a point inside
    /// and pruning on it is exact.
    #[inline]
    fn box_d2(&self, q: &[f64; 3]) -> f64 {
        let gap = |a: usize| (self.lo[a] - q[a]).max(q[a] - self.hi[a]).max(0.0);
        gap(0).powi(2) + gap(1).powi(2) + gap(2).powi(2)
    }
}

/// A static k-d tree over a point set, answering k-nearest, nearest and radius queries.
#[derive(Debug, Clone)]
pub struct Knn {
    /// Points in tree order.
    pts: Vec<[f64; 3]>,
    /// Original index of each point in tree order.
    ids: Vec<u32>,
    nodes: Vec<Node>,
    /// Leaf node indices in tree order (leaf `i` covers the points after leaf `i - 1`).
    leaves: Vec<u32>,
    /// Parent of each node (`u32::MAX` for the root).
    parent: Vec<u32>,
    /// Tree position of each original index (`u32::MAX`: not indexed).
    pos_of: Vec<u32>,
    /// First tree position of each leaf of `leaves`.
    leaf_starts: Vec<u32>,
}

/// Collects the best candidates of one query, ordered by `(d², index)`.
pub(crate) trait Collect {
    /// Squared distance beyond which nothing can enter (ties at it still can).
    fn bound(&self) -> f64;
    /// Offers a candidate; `d2` is already known to be `<= bound()`.
    fn offer(&mut self, d2: f64, id: u32);
}

/// The `k <= N` best so far in a fixed array: no allocation per query.
pub(crate) struct Small<const N: usize> {
    k: usize,
    len: usize,
    r2: f64,
    items: [(f64, u32); N],
}

impl<const N: usize> Small<N> {
    pub(crate) fn new(k: usize, r2: f64) -> Self {
        Small {
            k: k.min(N),
            len: 0,
            r2,
            items: [(0.0, 0); N],
        }
    }

    pub(crate) fn as_slice(&self) -> &[(f64, u32)] {
        &self.items[..self.len]
    }
}

impl<const N: usize> Collect for Small<N> {
    #[inline]
    fn bound(&self) -> f64 {
        if self.len < self.k {
            self.r2
        } else {
            self.items[self.len - 1].0.min(self.r2)
        }
    }

    #[inline]
    fn offer(&mut self, d2: f64, id: u32) {
        let c = (d2, id);
        if self.len == self.k {
            if c >= self.items[self.len - 1] {
                return;
            }
            self.len -= 1;
        }
        let mut pos = self.len;
        while pos > 0 && self.items[pos - 1] > c {
            self.items[pos] = self.items[pos - 1];
            pos -= 1;
        }
        self.items[pos] = c;
        self.len += 1;
    }
}

/// The `k` best so far for large `k` (radius queries): a sorted, growable list.
struct Many {
    k: usize,
    r2: f64,
    items: Vec<(f64, u32)>,
}

impl Collect for Many {
    fn bound(&self) -> f64 {
        if self.items.len() < self.k {
            self.r2
        } else {
            self.items.last().map_or(self.r2, |x| x.0.min(self.r2))
        }
    }

    fn offer(&mut self, d2: f64, id: u32) {
        if self.items.len() == self.k {
            match self.items.last() {
                Some(&w) if (d2, id) >= w => return,
                _ => {}
            }
            self.items.pop();
        }
        let pos = self.items.partition_point(|&x| x < (d2, id));
        self.items.insert(pos, (d2, id));
    }
}

fn to_public(items: &[(f64, u32)]) -> Vec<(usize, f64)> {
    items
        .iter()
        .map(|&(d2, i)| (i as usize, d2.sqrt()))
        .collect()
}

impl Knn {
    /// Builds the tree (O(n log n), in parallel); non-finite points are never returned by queries.
    pub fn new(points: &[Point3<f64>]) -> Self {
        let mut items: Vec<([f64; 3], u32)> = points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.coords.iter().all(|c| c.is_finite()))
            .map(|(i, p)| ([p.x, p.y, p.z], i as u32))
            .collect();
        let mut nodes = Vec::new();
        if !items.is_empty() {
            nodes = vec![EMPTY; node_count(items.len())];
            build(&mut items, 0, 0, &mut nodes);
        }
        let leaves: Vec<u32> = nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| matches!(n.kind, Kind::Leaf { .. }))
            .map(|(i, _)| i as u32)
            .collect();
        let mut parent = vec![u32::MAX; nodes.len()];
        for (i, n) in nodes.iter().enumerate() {
            if let Kind::Split { left, right, .. } = n.kind {
                parent[left as usize] = i as u32;
                parent[right as usize] = i as u32;
            }
        }
        let (pts, ids): (Vec<[f64; 3]>, Vec<u32>) = items.into_iter().unzip();
        let mut pos_of = vec![u32::MAX; points.len()];
        for (j, &i) in ids.iter().enumerate() {
            pos_of[i as usize] = j as u32;
        }
        let leaf_starts = leaves
            .iter()
            .filter_map(|&l: &u32| match nodes.get(l as usize).map(|n| n.kind) {
                Some(Kind::Leaf { start, .. }) => Some(start),
                _ => None,
            })
            .collect();
        Knn {
            leaf_starts,
            pos_of,
            pts,
            ids,
            nodes,
            leaves,
            parent,
        }
    }

    /// Number of searchable points.
    pub fn len(&self) -> usize {
        self.pts.len()
    }

    /// True when the tree holds no point.
    pub fn is_empty(&self) -> bool {
        self.pts.is_empty()
    }

    /// The `k` nearest points as `(index, distance)`, nearest first, ties by index.
    pub fn nearest_k(&self, p: &Point3<f64>, k: usize) -> Vec<(usize, f64)> {
        self.search(p, k, f64::INFINITY)
    }

    /// The `k` nearest points no farther than `r`.
    pub fn nearest_k_within(&self, p: &Point3<f64>, k: usize, r: f64) -> Vec<(usize, f64)> {
        self.search(p, k, r * r)
    }

    /// The nearest point `(index, distance)`; `(usize::MAX, inf)` for an empty tree.
    pub fn nearest(&self, p: &Point3<f64>) -> (usize, f64) {
        self.nearest_within(p, f64::INFINITY)
            .unwrap_or((usize::MAX, f64::INFINITY))
    }

    /// The nearest point no farther than `r`, if any.
    pub fn nearest_within(&self, p: &Point3<f64>, r: f64) -> Option<(usize, f64)> {
        let r2 = r * r;
        if self.nodes.is_empty() || r2.is_nan() {
            return None;
        }
        let mut best = Small::<1>::new(1, r2);
        self.visit(0, &[p.x, p.y, p.z], u32::MAX, &mut best);
        best.as_slice()
            .first()
            .map(|&(d2, i)| (i as usize, d2.sqrt()))
    }

    /// [`Knn::nearest_within`] with point `hint` offered first: the same answer, found faster
    /// when the hint is close (ICP passes the previous iteration's match).
    pub fn nearest_within_hint(
        &self,
        p: &Point3<f64>,
        r: f64,
        hint: usize,
    ) -> Option<(usize, f64)> {
        let r2 = r * r;
        if self.nodes.is_empty() || r2.is_nan() {
            return None;
        }
        let q = [p.x, p.y, p.z];
        let mut best = Small::<1>::new(1, r2);
        let leaf = self.pos_of.get(hint).and_then(|&j| self.leaf_at(j));
        match leaf {
            // Bottom-up from the hint's leaf: no descent from the root.
            Some((node, range)) => {
                self.scan_leaf(range, &q, &mut best);
                self.visit_up(node, &q, &mut best);
            }
            None => self.visit(0, &q, u32::MAX, &mut best),
        }
        best.as_slice()
            .first()
            .map(|&(d2, i)| (i as usize, d2.sqrt()))
    }

    /// The leaf holding tree position `pos`: its node and position range.
    fn leaf_at(&self, pos: u32) -> Option<(u32, std::ops::Range<usize>)> {
        let i = self
            .leaf_starts
            .partition_point(|&s| s <= pos)
            .checked_sub(1)?;
        let node = *self.leaves.get(i)?;
        match self.nodes.get(node as usize)?.kind {
            Kind::Leaf { start, end } if pos < end => Some((node, start as usize..end as usize)),
            _ => None,
        }
    }

    /// All points within distance `r` (inclusive), nearest first, ties by index.
    pub fn within(&self, p: &Point3<f64>, r: f64) -> Vec<(usize, f64)> {
        self.search(p, usize::MAX, r * r)
    }

    /// For every point of `points` — the slice this tree was built from — calls `f(index,
    /// neighbours)` with its `k` nearest points (itself included, as [`Knn::nearest_k`] would
    /// return them) and returns the results by index. Much faster than one query per point:
    /// a cell grid answers most points (see `grid`), the tree the rest.
    pub fn map_self_knn<T, F>(&self, points: &[Point3<f64>], k: usize, f: F) -> Vec<T>
    where
        T: Send + Default + Clone,
        F: Fn(usize, &[(usize, f64)]) -> T + Sync,
    {
        if self.ids.iter().any(|&i| i as usize >= points.len()) {
            return self.map_each(points, k, &f);
        }
        if let Some(out) = super::knn_block::map_self_knn(self, points, k, &f) {
            return out;
        }
        self.map_self_tree(points, k, f)
    }

    fn map_each<T, F>(&self, points: &[Point3<f64>], k: usize, f: &F) -> Vec<T>
    where
        T: Send + Default + Clone,
        F: Fn(usize, &[(usize, f64)]) -> T + Sync,
    {
        let mut out = vec![T::default(); points.len()];
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            if let Some(p) = points.get(i) {
                *o = f(i, &self.nearest_k(p, k));
            }
        });
        out
    }

    /// [`Knn::map_self_knn`] on the tree alone: tree order, seeded by the own leaf.
    pub(crate) fn map_self_tree<T, F>(&self, points: &[Point3<f64>], k: usize, f: F) -> Vec<T>
    where
        T: Send + Default + Clone,
        F: Fn(usize, &[(usize, f64)]) -> T + Sync,
    {
        let mut out = vec![T::default(); points.len()];
        if k > SMALL_K || self.ids.iter().any(|&i| i as usize >= points.len()) {
            // Not built from `points` (or a large k): plain queries give the same answer.
            out.par_iter_mut().enumerate().for_each(|(i, o)| {
                if let Some(p) = points.get(i) {
                    *o = f(i, &self.nearest_k(p, k));
                }
            });
            return out;
        }
        let in_tree: Vec<T> = self
            .leaves
            .par_iter()
            .with_min_len(64)
            .flat_map_iter(|&leaf| self.leaf_queries(leaf, k, &f))
            .collect();
        let mut seen = vec![false; points.len()];
        for (t, &id) in in_tree.into_iter().zip(&self.ids) {
            out[id as usize] = t;
            seen[id as usize] = true;
        }
        // Non-finite points are not in the tree; answer them as a plain query would.
        for (i, p) in points.iter().enumerate() {
            if !seen[i] {
                out[i] = f(i, &self.nearest_k(p, k));
            }
        }
        out
    }

    /// The self-queries of every point of one leaf, in tree order.
    fn leaf_queries<T, F>(&self, leaf: u32, k: usize, f: &F) -> Vec<T>
    where
        F: Fn(usize, &[(usize, f64)]) -> T,
    {
        let Some(Node {
            kind: Kind::Leaf { start, end },
            ..
        }) = self.nodes.get(leaf as usize).copied()
        else {
            return Vec::new();
        };
        let range = start as usize..end as usize;
        let mut nb = Vec::with_capacity(k);
        range
            .clone()
            .map(|j| {
                let q = self.pts[j];
                let mut best = Small::<SMALL_K>::new(k, f64::INFINITY);
                self.scan_leaf(range.clone(), &q, &mut best);
                self.visit_up(leaf, &q, &mut best);
                nb.clear();
                nb.extend(
                    best.as_slice()
                        .iter()
                        .map(|&(d2, i)| (i as usize, d2.sqrt())),
                );
                f(self.ids[j] as usize, &nb)
            })
            .collect()
    }

    fn search(&self, p: &Point3<f64>, k: usize, r2: f64) -> Vec<(usize, f64)> {
        if self.nodes.is_empty() || k == 0 || r2.is_nan() {
            return Vec::new();
        }
        let q = [p.x, p.y, p.z];
        if k <= SMALL_K {
            let mut best = Small::<SMALL_K>::new(k, r2);
            self.visit(0, &q, u32::MAX, &mut best);
            return to_public(best.as_slice());
        }
        let mut best = Many {
            k,
            r2,
            items: Vec::with_capacity(64),
        };
        self.visit(0, &q, u32::MAX, &mut best);
        to_public(&best.items)
    }

    #[inline]
    fn scan_leaf<C: Collect>(&self, range: std::ops::Range<usize>, q: &[f64; 3], best: &mut C) {
        let (Some(pts), Some(ids)) = (self.pts.get(range.clone()), self.ids.get(range)) else {
            return;
        };
        for (a, &id) in pts.iter().zip(ids) {
            let d2 = (a[0] - q[0]).powi(2) + (a[1] - q[1]).powi(2) + (a[2] - q[2]).powi(2);
            if d2 <= best.bound() {
                best.offer(d2, id);
            }
        }
    }

    /// Searches everything outside the subtree of `node` (already searched), sibling subtree
    /// by sibling subtree on the way up to the root: no descent is repeated from the root.
    fn visit_up<C: Collect>(&self, node: u32, q: &[f64; 3], best: &mut C) {
        let mut child = node;
        while let Some(&up) = self.parent.get(child as usize) {
            // Once the ball of the current bound lies strictly inside this subtree's box,
            // every point outside the subtree is farther: the rest of the climb finds nothing.
            if self.holds_ball(child, q, best.bound()) {
                return;
            }
            if let Some(Kind::Split { left, right, .. }) =
                self.nodes.get(up as usize).map(|n| n.kind)
            {
                let sibling = if left == child { right } else { left };
                self.visit(sibling, q, u32::MAX, best);
            }
            child = up;
        }
    }

    /// True when the ball of squared radius `r2` around `q` lies strictly inside `node`'s box
    /// (with a relative margin far above the rounding of the distances compared to it).
    #[inline]
    fn holds_ball(&self, node: u32, q: &[f64; 3], r2: f64) -> bool {
        let Some(n) = self.nodes.get(node as usize) else {
            return false;
        };
        let r = r2.sqrt() * (1.0 + 1e-9) + 1e-12;
        r.is_finite() && (0..3).all(|a| q[a] - r > n.lo[a] && q[a] + r < n.hi[a])
    }

    /// Depth-first search below `node`, skipping node `skip` (already scanned).
    fn visit<C: Collect>(&self, node: u32, q: &[f64; 3], skip: u32, best: &mut C) {
        let Some(n) = self.nodes.get(node as usize) else {
            return;
        };
        // Equal distance still visits: a tie may carry a smaller index.
        if node == skip || n.box_d2(q) > best.bound() {
            return;
        }
        match n.kind {
            Kind::Leaf { start, end } => self.scan_leaf(start as usize..end as usize, q, best),
            Kind::Split {
                axis,
                value,
                left,
                right,
            } => {
                let (near, far) = if q[axis as usize] <= value {
                    (left, right)
                } else {
                    (right, left)
                };
                self.visit(near, q, skip, best);
                self.visit(far, q, skip, best);
            }
        }
    }
}

/// Nodes of the tree over `n` points (the same split rule as [`build`]).
fn node_count(n: usize) -> usize {
    if n <= LEAF {
        1
    } else {
        1 + node_count(n / 2) + node_count(n - n / 2)
    }
}

/// Recursively splits `items` (tree positions `base..`) at the median of the widest axis into
/// `nodes` (this subtree's node slice, whose first node gets index `me`).
fn build(items: &mut [([f64; 3], u32)], base: u32, me: u32, nodes: &mut [Node]) {
    let Some((head, rest)) = nodes.split_first_mut() else {
        return;
    };
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (p, _) in items.iter() {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    if items.len() <= LEAF {
        *head = Node {
            lo,
            hi,
            kind: Kind::Leaf {
                start: base,
                end: base + items.len() as u32,
            },
        };
        return;
    }
    let axis = (0..3).fold(0, |b, a| if hi[a] - lo[a] > hi[b] - lo[b] { a } else { b });
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| {
        a.0[axis].total_cmp(&b.0[axis]).then(a.1.cmp(&b.1))
    });
    let value = items[mid].0[axis];
    let left_nodes = node_count(mid);
    let (l_nodes, r_nodes) = rest.split_at_mut(left_nodes);
    let (left, right) = (me + 1, me + 1 + left_nodes as u32);
    *head = Node {
        lo,
        hi,
        kind: Kind::Split {
            axis: axis as u8,
            value,
            left,
            right,
        },
    };
    let (l, r) = items.split_at_mut(mid);
    let rbase = base + mid as u32;
    if l.len() + r.len() >= PAR_BUILD {
        rayon::join(
            || build(l, base, left, l_nodes),
            || build(r, rbase, right, r_nodes),
        );
    } else {
        build(l, base, left, l_nodes);
        build(r, rbase, right, r_nodes);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::SmallRng, Rng, SeedableRng};

    fn brute(pts: &[Point3<f64>], q: &Point3<f64>, k: usize) -> Vec<(usize, f64)> {
        let mut v: Vec<(f64, usize)> = pts
            .iter()
            .enumerate()
            .map(|(i, p)| ((p - q).norm_squared(), i))
            .collect();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v.into_iter().take(k).map(|(d, i)| (i, d.sqrt())).collect()
    }

    #[test]
    fn matches_brute_force_with_duplicates() {
        let mut rng = SmallRng::seed_from_u64(7);
        // Millimetre-quantised coordinates: many points share coordinates and distances.
        let pts: Vec<Point3<f64>> = (0..3000)
            .map(|_| {
                Point3::new(
                    rng.random_range(0..40) as f64 * 0.001,
                    rng.random_range(0..40) as f64 * 0.001,
                    0.0,
                )
            })
            .collect();
        let tree = Knn::new(&pts);
        for _ in 0..200 {
            let q = Point3::new(
                rng.random_range(-0.01..0.05),
                rng.random_range(-0.01..0.05),
                0.001,
            );
            let a = tree.nearest_k(&q, 10);
            let b = brute(&pts, &q, 10);
            assert_eq!(
                a.iter().map(|x| x.0).collect::<Vec<_>>(),
                b.iter().map(|x| x.0).collect::<Vec<_>>()
            );
            assert_eq!(tree.nearest(&q).0, b[0].0);
            let w = tree.within(&q, 0.004);
            let bw: Vec<usize> = brute(&pts, &q, pts.len())
                .into_iter()
                .filter(|x| x.1 <= 0.004)
                .map(|x| x.0)
                .collect();
            assert_eq!(w.iter().map(|x| x.0).collect::<Vec<_>>(), bw);
        }
    }

    #[test]
    fn self_queries_equal_single_queries() {
        let mut rng = SmallRng::seed_from_u64(11);
        // Surface-like clusters with duplicates, a far outlier and a non-finite point.
        let mut pts: Vec<Point3<f64>> = (0..5000)
            .map(|i| {
                let (u, v) = (rng.random_range(0..300), rng.random_range(0..300));
                let z = if i % 2 == 0 { 0.0 } else { 0.25 };
                Point3::new(u as f64 * 0.003, v as f64 * 0.003, z)
            })
            .collect();
        pts.push(Point3::new(50.0, 50.0, 50.0));
        pts.push(Point3::new(f64::NAN, 0.0, 0.0));
        let tree = Knn::new(&pts);
        for k in [1, 5, 17, 40] {
            let got = tree.map_self_knn(&pts, k, |i, nb| (i, nb.to_vec()));
            assert_eq!(got.len(), pts.len());
            for (i, (gi, nb)) in got.iter().enumerate() {
                assert_eq!(*gi, i);
                assert_eq!(*nb, tree.nearest_k(&pts[i], k), "point {i}, k {k}");
            }
        }
        let brute_nb = brute(&pts[..5001], &pts[17], 17);
        let got = tree.map_self_knn(&pts, 17, |_, nb| nb.to_vec());
        assert_eq!(
            got[17].iter().map(|x| x.0).collect::<Vec<_>>(),
            brute_nb.iter().map(|x| x.0).collect::<Vec<_>>()
        );
    }

    #[test]
    fn hinted_nearest_equals_plain_nearest() {
        let mut rng = SmallRng::seed_from_u64(13);
        let pts: Vec<Point3<f64>> = (0..4000)
            .map(|_| {
                Point3::new(
                    rng.random_range(0..60) as f64 * 0.01,
                    rng.random_range(0..60) as f64 * 0.01,
                    0.0,
                )
            })
            .collect();
        let tree = Knn::new(&pts);
        for i in 0..500 {
            let q = Point3::new(
                rng.random_range(-0.1..0.7),
                rng.random_range(-0.1..0.7),
                0.0,
            );
            let hint = (i * 7919) % (pts.len() + 3);
            for r in [0.005, 0.05, 1.0] {
                assert_eq!(
                    tree.nearest_within_hint(&q, r, hint),
                    tree.nearest_within(&q, r)
                );
            }
        }
    }

    #[test]
    fn empty_and_radius_limits() {
        let t = Knn::new(&[]);
        assert!(t.nearest_k(&Point3::origin(), 3).is_empty());
        assert_eq!(t.nearest(&Point3::origin()).0, usize::MAX);
        let t = Knn::new(&[Point3::new(1.0, 0.0, 0.0), Point3::new(f64::NAN, 0.0, 0.0)]);
        assert_eq!(t.len(), 1);
        assert!(t.nearest_within(&Point3::origin(), 0.5).is_none());
        assert_eq!(
            t.nearest_within(&Point3::origin(), 1.0).map(|x| x.0),
            Some(0)
        );
    }
}
