//! Neighbour search shared by cleaning and registration: a static k-d tree in f64.
//!
//! An own tree rather than kiddo: kiddo's query order for equal distances is not specified, and
//! every result here must be bit-for-bit reproducible, so ties are broken by point index inside
//! the search itself (the candidate set is ordered by `(distance², index)`). f64 keeps
//! georeferenced inputs exact without a second origin shift.

use crate::geom::Point3;

/// Points per leaf: small enough for cheap leaf scans, large enough to keep the tree shallow.
const LEAF: usize = 12;

#[derive(Debug, Clone, Copy)]
enum Node {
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

/// A static k-d tree over a point set, answering k-nearest, nearest and radius queries.
#[derive(Debug, Clone)]
pub struct Knn {
    /// Points in tree order.
    pts: Vec<[f64; 3]>,
    /// Original index of each point in tree order.
    ids: Vec<u32>,
    nodes: Vec<Node>,
}

/// The k best candidates so far, ordered by `(d², index)`.
struct Best {
    k: usize,
    items: Vec<(f64, u32)>,
}

impl Best {
    fn worst(&self) -> f64 {
        if self.items.len() < self.k {
            f64::INFINITY
        } else {
            self.items.last().map_or(f64::INFINITY, |x| x.0)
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

impl Knn {
    /// Builds the tree (O(n log n)); non-finite points are never returned by queries.
    pub fn new(points: &[Point3<f64>]) -> Self {
        let mut order: Vec<u32> = (0..points.len() as u32)
            .filter(|&i| points[i as usize].coords.iter().all(|c| c.is_finite()))
            .collect();
        let mut nodes = Vec::new();
        if !order.is_empty() {
            build(points, &mut order, 0, &mut nodes);
        }
        let pts = order.iter().map(|&i| {
            let p = &points[i as usize];
            [p.x, p.y, p.z]
        });
        Knn {
            pts: pts.collect(),
            ids: order,
            nodes,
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
        self.search(p, 1, f64::INFINITY)
            .first()
            .copied()
            .unwrap_or((usize::MAX, f64::INFINITY))
    }

    /// The nearest point no farther than `r`, if any.
    pub fn nearest_within(&self, p: &Point3<f64>, r: f64) -> Option<(usize, f64)> {
        self.search(p, 1, r * r).first().copied()
    }

    /// All points within distance `r` (inclusive), nearest first, ties by index.
    pub fn within(&self, p: &Point3<f64>, r: f64) -> Vec<(usize, f64)> {
        self.search(p, usize::MAX, r * r)
    }

    fn search(&self, p: &Point3<f64>, k: usize, r2: f64) -> Vec<(usize, f64)> {
        if self.nodes.is_empty() || k == 0 || r2.is_nan() {
            return Vec::new();
        }
        let q = [p.x, p.y, p.z];
        let mut best = Best {
            k,
            items: Vec::with_capacity(k.min(64)),
        };
        self.visit(0, &q, r2, &mut best);
        best.items
            .into_iter()
            .map(|(d2, i)| (i as usize, d2.sqrt()))
            .collect()
    }

    fn visit(&self, node: u32, q: &[f64; 3], r2: f64, best: &mut Best) {
        let Some(n) = self.nodes.get(node as usize) else {
            return;
        };
        match *n {
            Node::Leaf { start, end } => {
                for j in start as usize..end as usize {
                    let (Some(a), Some(&id)) = (self.pts.get(j), self.ids.get(j)) else {
                        continue;
                    };
                    let d2 = (a[0] - q[0]).powi(2) + (a[1] - q[1]).powi(2) + (a[2] - q[2]).powi(2);
                    if d2 <= r2 {
                        best.offer(d2, id);
                    }
                }
            }
            Node::Split {
                axis,
                value,
                left,
                right,
            } => {
                let d = q[axis as usize] - value;
                let (near, far) = if d <= 0.0 {
                    (left, right)
                } else {
                    (right, left)
                };
                self.visit(near, q, r2, best);
                // Equal distance still visits: a tie may carry a smaller index.
                if d * d <= r2 && d * d <= best.worst() {
                    self.visit(far, q, r2, best);
                }
            }
        }
    }
}

/// Recursively splits `ids` (which occupy tree positions `base..`) at the median of the widest
/// axis; returns the node index.
fn build(points: &[Point3<f64>], ids: &mut [u32], base: u32, nodes: &mut Vec<Node>) -> u32 {
    let me = nodes.len() as u32;
    if ids.len() <= LEAF {
        nodes.push(Node::Leaf {
            start: base,
            end: base + ids.len() as u32,
        });
        return me;
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in ids.iter() {
        let p = &points[i as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let axis = (0..3).fold(0, |b, a| if hi[a] - lo[a] > hi[b] - lo[b] { a } else { b });
    let mid = ids.len() / 2;
    let key = |i: &u32| (points[*i as usize][axis], *i);
    ids.select_nth_unstable_by(mid, |a, b| {
        key(a)
            .partial_cmp(&key(b))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let value = points[ids[mid] as usize][axis];
    nodes.push(Node::Leaf { start: 0, end: 0 });
    let (l, r) = ids.split_at_mut(mid);
    let left = build(points, l, base, nodes);
    let right = build(points, r, base + mid as u32, nodes);
    nodes[me as usize] = Node::Split {
        axis: axis as u8,
        value,
        left,
        right,
    };
    me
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
