//! A static bounding-volume hierarchy over axis-aligned boxes: which boxes a query box (or any
//! monotone box predicate) may meet, without comparing against every box.
//!
//! Answers are exact and ordered: [`BoxTree::overlapping`] returns the same ascending index list
//! as a scan testing [`Aabb::intersects`] against every box, whatever the tree's shape, so callers
//! that fold results in index order (polygon booleans, first-match searches) stay bit-identical
//! to their brute-force form. A node's box is the exact min/max union of its boxes (no rounding),
//! so a subtree is skipped only when none of its boxes can pass.

use crate::geom::Aabb;

/// Boxes per leaf: small enough that a leaf scan is cheap, large enough to keep the tree shallow.
const LEAF: usize = 8;

#[derive(Debug, Clone)]
struct Node {
    bbox: Aabb,
    /// Leaf: first position in `order`; inner: index of the left child (the right one follows).
    first: u32,
    /// Leaf: number of boxes; inner: 0.
    count: u32,
}

/// A static box hierarchy built once over a list of boxes; queries return box indices.
#[derive(Debug, Clone)]
pub struct BoxTree {
    boxes: Vec<Aabb>,
    nodes: Vec<Node>,
    /// Box indices, each leaf's boxes contiguous.
    order: Vec<u32>,
    /// Boxes with a NaN or an inverted axis (other than [`Aabb::empty`]): the union bound of a
    /// node says nothing reliable about them, so every query tests them directly.
    odd: Vec<u32>,
    /// Boxes equal to [`Aabb::empty`] (elements without geometry): one predicate test answers
    /// for all of them.
    empties: Vec<u32>,
}

fn regular(b: &Aabb) -> bool {
    (0..3).all(|a| b.min[a] <= b.max[a])
}

impl BoxTree {
    /// Builds the tree over `boxes` (index `i` of a query answer is `boxes[i]`).
    pub fn new(boxes: Vec<Aabb>) -> BoxTree {
        let mut order: Vec<u32> = Vec::with_capacity(boxes.len());
        let mut odd = Vec::new();
        let mut empties = Vec::new();
        let empty = Aabb::empty();
        for (i, b) in boxes.iter().enumerate() {
            if regular(b) {
                order.push(i as u32);
            } else if b.min == empty.min && b.max == empty.max {
                empties.push(i as u32);
            } else {
                odd.push(i as u32);
            }
        }
        let mut tree = BoxTree {
            boxes,
            nodes: Vec::new(),
            order,
            odd,
            empties,
        };
        if !tree.order.is_empty() {
            let centres: Vec<[f64; 3]> = tree
                .boxes
                .iter()
                .map(|b| [0, 1, 2].map(|a| 0.5 * (b.min[a] + b.max[a])))
                .collect();
            let n = tree.order.len();
            tree.nodes.push(Node {
                bbox: Aabb::empty(),
                first: 0,
                count: 0,
            });
            tree.build(0, 0, n, &centres);
        }
        tree
    }

    /// Number of boxes.
    pub fn len(&self) -> usize {
        self.boxes.len()
    }

    /// True when the tree holds no box.
    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }

    /// The box of index `i`.
    pub fn get(&self, i: usize) -> Option<&Aabb> {
        self.boxes.get(i)
    }

    fn build(&mut self, node: usize, lo: usize, hi: usize, centres: &[[f64; 3]]) {
        let mut bbox = Aabb::empty();
        let mut cmin = [f64::INFINITY; 3];
        let mut cmax = [f64::NEG_INFINITY; 3];
        for &i in &self.order[lo..hi] {
            let b = &self.boxes[i as usize];
            bbox = bbox.union(b);
            let c = &centres[i as usize];
            for a in 0..3 {
                cmin[a] = cmin[a].min(c[a]);
                cmax[a] = cmax[a].max(c[a]);
            }
        }
        self.nodes[node].bbox = bbox;
        let spread = [0, 1, 2].map(|a| cmax[a] - cmin[a]);
        let axis = (0..3).fold(0, |best, a| if spread[a] > spread[best] { a } else { best });
        // Infinite boxes give infinite or NaN centres; such a set cannot be split usefully.
        if hi - lo <= LEAF || !(spread[axis] > 0.0 && spread[axis].is_finite()) {
            self.nodes[node].first = lo as u32;
            self.nodes[node].count = (hi - lo) as u32;
            return;
        }
        let mid = lo + (hi - lo) / 2;
        self.order[lo..hi].select_nth_unstable_by(mid - lo, |&x, &y| {
            centres[x as usize][axis]
                .total_cmp(&centres[y as usize][axis])
                .then(x.cmp(&y))
        });
        let left = self.nodes.len();
        for _ in 0..2 {
            self.nodes.push(Node {
                bbox: Aabb::empty(),
                first: 0,
                count: 0,
            });
        }
        self.nodes[node].first = left as u32;
        self.nodes[node].count = 0;
        self.build(left, lo, mid, centres);
        self.build(left + 1, mid, hi, centres);
    }

    /// Indices, ascending, of the boxes that intersect `q` (touching counts, as in
    /// [`Aabb::intersects`]).
    pub fn overlapping(&self, q: &Aabb) -> Vec<usize> {
        self.query(|b| b.intersects(q))
    }

    /// Indices, ascending, of the boxes `b` with `pred(b)`. `pred` must be monotone: true for a
    /// box implies true for every box containing it (a box meeting a convex region, a box
    /// reaching above a plane); subtrees whose bound fails it are skipped.
    pub fn query(&self, pred: impl Fn(&Aabb) -> bool) -> Vec<usize> {
        let mut out: Vec<usize> = self
            .odd
            .iter()
            .map(|&i| i as usize)
            .filter(|&i| pred(&self.boxes[i]))
            .collect();
        if !self.empties.is_empty() && pred(&Aabb::empty()) {
            out.extend(self.empties.iter().map(|&i| i as usize));
        }
        if !self.nodes.is_empty() {
            let mut stack = vec![0usize];
            while let Some(n) = stack.pop() {
                let node = &self.nodes[n];
                if !pred(&node.bbox) {
                    continue;
                }
                if node.count > 0 {
                    let (s, e) = (node.first as usize, (node.first + node.count) as usize);
                    out.extend(
                        self.order[s..e]
                            .iter()
                            .map(|&i| i as usize)
                            .filter(|&i| pred(&self.boxes[i])),
                    );
                } else {
                    let l = node.first as usize;
                    stack.push(l + 1);
                    stack.push(l);
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// Every pair `(i, j)`, `i < j`, of intersecting boxes, in lexicographic order.
    pub fn pairs(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for (i, b) in self.boxes.iter().enumerate() {
            out.extend(
                self.overlapping(b)
                    .into_iter()
                    .filter(|&j| j > i)
                    .map(|j| (i, j)),
            );
        }
        out
    }
}

/// The largest value of `a · p` over the box (`f64::NEG_INFINITY` for an empty box).
pub fn max_dot(b: &Aabb, a: &[f64; 3]) -> f64 {
    // A zero component contributes nothing, even over an infinite or empty extent (no 0 x inf).
    (0..3)
        .filter(|&k| a[k] != 0.0)
        .map(|k| {
            if a[k] > 0.0 {
                a[k] * b.max[k]
            } else {
                a[k] * b.min[k]
            }
        })
        .sum()
}

/// The smallest value of `a · p` over the box (`f64::INFINITY` for an empty box).
pub fn min_dot(b: &Aabb, a: &[f64; 3]) -> f64 {
    (0..3)
        .filter(|&k| a[k] != 0.0)
        .map(|k| {
            if a[k] > 0.0 {
                a[k] * b.min[k]
            } else {
                a[k] * b.max[k]
            }
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point3;
    use proptest::prelude::*;

    fn boxes_from(raw: &[([f64; 3], [f64; 3])]) -> Vec<Aabb> {
        raw.iter()
            .map(|(c, s)| Aabb {
                min: Point3::from(*c),
                max: Point3::new(c[0] + s[0], c[1] + s[1], c[2] + s[2]),
            })
            .collect()
    }

    fn brute_pairs(b: &[Aabb]) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for i in 0..b.len() {
            for j in i + 1..b.len() {
                if b[i].intersects(&b[j]) {
                    out.push((i, j));
                }
            }
        }
        out
    }

    // Coordinates on a 0.25 grid make exact touching (shared faces) common.
    fn raw_box() -> impl Strategy<Value = ([f64; 3], [f64; 3])> {
        (
            prop::array::uniform3(0i32..80),
            prop::array::uniform3(0i32..12),
        )
            .prop_map(|(c, s)| (c.map(|x| x as f64 * 0.25), s.map(|x| x as f64 * 0.25)))
    }

    proptest! {
        #[test]
        fn pairs_equal_brute_force(raw in prop::collection::vec(raw_box(), 0..300)) {
            let b = boxes_from(&raw);
            let tree = BoxTree::new(b.clone());
            prop_assert_eq!(tree.pairs(), brute_pairs(&b));
        }

        #[test]
        fn queries_equal_brute_force(
            raw in prop::collection::vec(raw_box(), 1..200),
            q in raw_box(),
            dir in prop::array::uniform3(-1.0f64..1.0),
            off in -20.0f64..40.0,
        ) {
            let b = boxes_from(&raw);
            let tree = BoxTree::new(b.clone());
            let qb = boxes_from(&[q])[0];
            let want: Vec<usize> = (0..b.len()).filter(|&i| b[i].intersects(&qb)).collect();
            prop_assert_eq!(tree.overlapping(&qb), want);
            // A half-space predicate (monotone): boxes reaching above a plane.
            let above: Vec<usize> = (0..b.len()).filter(|&i| max_dot(&b[i], &dir) >= off).collect();
            prop_assert_eq!(tree.query(|x| max_dot(x, &dir) >= off), above);
        }
    }

    #[test]
    fn odd_boxes_are_answered_like_brute_force() {
        let mut b = boxes_from(&[([0.; 3], [1.; 3]), ([2.; 3], [1.; 3])]);
        b.push(Aabb::empty());
        b.push(Aabb::empty());
        // Inverted on x only: `intersects` is true for a query spanning the inversion.
        b.push(Aabb {
            min: Point3::new(5.0, 0.0, 0.0),
            max: Point3::new(3.0, 1.0, 1.0),
        });
        b.push(Aabb {
            min: Point3::new(f64::NAN, 0.0, 0.0),
            max: Point3::new(1.0, 1.0, 1.0),
        });
        let tree = BoxTree::new(b.clone());
        let q = Aabb {
            min: Point3::new(0.0, 0.0, 0.0),
            max: Point3::new(10.0, 10.0, 10.0),
        };
        let want: Vec<usize> = (0..b.len()).filter(|&i| b[i].intersects(&q)).collect();
        assert_eq!(want, vec![0, 1, 4]);
        assert_eq!(tree.overlapping(&q), want);
        assert_eq!(tree.pairs(), brute_pairs(&b));
        // Only an all-infinite query meets the empty box.
        let all = Aabb {
            min: Point3::from([f64::NEG_INFINITY; 3]),
            max: Point3::from([f64::INFINITY; 3]),
        };
        let want: Vec<usize> = (0..b.len()).filter(|&i| b[i].intersects(&all)).collect();
        assert_eq!(want, vec![0, 1, 2, 3, 4]);
        assert_eq!(tree.overlapping(&all), want);
        assert!(BoxTree::new(Vec::new()).overlapping(&q).is_empty());
    }

    #[test]
    fn box_extremes_of_a_linear_function() {
        let b = boxes_from(&[([1., 2., 3.], [1., 1., 1.])])[0];
        assert_eq!(max_dot(&b, &[1., -1., 0.5]), 2.0 - 2.0 + 2.0);
        assert_eq!(min_dot(&b, &[1., -1., 0.5]), 1.0 - 3.0 + 1.5);
    }
}
