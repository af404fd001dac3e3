//! Which hits prove a place: samples another face of the element explains, and the faces
//! across a move, weighted by their normals' share along it.

use crate::design::Surface;
use crate::geom::{polygon_distance, Point3, Vector3};
use crate::spatial::Occupancy;

/// Which samples seen at `from` land on another parallel face of the same element placed at
/// `to` (within a cell of its plane and outline). Only another face: on its own face the
/// overlap is what an element that grew shows in place and moved alike.
pub(super) fn explained(
    occ: &Occupancy,
    surfaces: &[&Surface],
    samples: &[(Point3<f64>, [i8; 3])],
    from: &Vector3<f64>,
    to: &Vector3<f64>,
) -> Vec<bool> {
    let tol = occ.cell();
    samples
        .iter()
        .map(|(p, n)| {
            let q = p + from;
            let local = q - to;
            occ.hit(&q, n)
                && surfaces
                    .iter()
                    .any(|s| s.frame.height(p).abs() > tol && lies_on(s, &local, n, tol))
        })
        .collect()
}

/// True when `q`, with the quantised normal `n`, lies on the parallel face `s`: within `tol`
/// of its plane and its outline.
fn lies_on(s: &Surface, q: &Point3<f64>, n: &[i8; 3], tol: f64) -> bool {
    let qn = Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64);
    let l = qn.norm();
    l > 0.0
        && (s.frame.normal.dot(&qn) / l).abs() >= 0.9
        && s.frame.height(q).abs() <= tol
        && polygon_distance(&s.rings, &s.frame.to_2d(q)) <= tol
}

/// True when the samples on faces across the move `from → to` (weighted by the square of
/// their normal's share along it) are mostly unseen at `from` and mostly seen at `to`. Each
/// place comes with the samples whose hits there the other place explains, which count for
/// neither.
pub(super) fn absent_across(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    (from, claimed_from): (&Vector3<f64>, &[bool]),
    (to, claimed_to): (&Vector3<f64>, &[bool]),
) -> bool {
    let d = to - from;
    let len = d.norm();
    if len.is_nan() || len <= 0.0 {
        return false;
    }
    let d = d / len;
    let (mut total, mut at_from, mut at_to) = (0.0, 0.0, 0.0);
    for (i, (p, n)) in samples.iter().enumerate() {
        let c = share_along(n, &d);
        total += c;
        if !claimed_from.get(i).copied().unwrap_or(false) && occ.hit(&(p + from), n) {
            at_from += c;
        }
        if !claimed_to.get(i).copied().unwrap_or(false) && occ.hit(&(p + to), n) {
            at_to += c;
        }
    }
    total >= 8.0 && at_to >= 0.2 * total && at_from <= 0.25 * at_to
}

/// Squared share of a quantised normal along axis `k` (1 for a face facing along it).
pub(super) fn axis_share(n: &[i8; 3], k: usize) -> f64 {
    share_along(n, &Vector3::ith(k, 1.0))
}

/// Squared share of a quantised normal along the unit direction `d` (0 for no normal).
fn share_along(n: &[i8; 3], d: &Vector3<f64>) -> f64 {
    let l2: i32 = n.iter().map(|&x| x as i32 * x as i32).sum();
    if l2 == 0 {
        return 0.0;
    }
    (n[0] as f64 * d.x + n[1] as f64 * d.y + n[2] as f64 * d.z).powi(2) / l2 as f64
}

/// The design's faces on a plan-and-height grid, to tell which scan hits the design already
/// explains with every element standing where designed.
pub(super) struct DesignFaces<'a> {
    surfaces: &'a [Surface],
    cell: f64,
    grid: std::collections::HashMap<[i64; 3], Vec<u32>>,
}

impl<'a> DesignFaces<'a> {
    /// Indexes `surfaces` by the `cell`-sized cubes their bounding boxes touch (the cell only
    /// trades memory for candidates per query; it decides nothing).
    pub(super) fn new(surfaces: &'a [Surface], cell: f64) -> Self {
        let mut grid: std::collections::HashMap<[i64; 3], Vec<u32>> = Default::default();
        let key = |p: &Point3<f64>| [p.x, p.y, p.z].map(|c| (c / cell).floor() as i64);
        for (i, s) in surfaces.iter().enumerate() {
            let [[u0, u1], [v0, v1]] = s.extent;
            let corners = [(u0, v0), (u0, v1), (u1, v0), (u1, v1)]
                .map(|(u, v)| s.frame.to_3d(&crate::geom::Point2::new(u, v)));
            let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
            for c in &corners {
                let k = key(c);
                for a in 0..3 {
                    lo[a] = lo[a].min(k[a]);
                    hi[a] = hi[a].max(k[a]);
                }
            }
            // A face spanning a whole storey in a fine grid is many cells; its bounding box
            // is what a query can land in, so the box (one cell wider) is indexed.
            for x in lo[0] - 1..=hi[0] + 1 {
                for y in lo[1] - 1..=hi[1] + 1 {
                    for z in lo[2] - 1..=hi[2] + 1 {
                        grid.entry([x, y, z]).or_default().push(i as u32);
                    }
                }
            }
        }
        DesignFaces {
            surfaces,
            cell,
            grid,
        }
    }

    /// Which samples of `element`, placed at `at`, hit the scan where a parallel face of
    /// another element lies as designed (within a cell of its plane and outline): a hit there is that
    /// element's, standing where designed, and proves nothing about where this one stands.
    pub(super) fn others_explain(
        &self,
        occ: &Occupancy,
        element: usize,
        samples: &[(Point3<f64>, [i8; 3])],
        at: &Vector3<f64>,
    ) -> Vec<bool> {
        let tol = occ.cell();
        samples
            .iter()
            .map(|(p, n)| {
                let q = p + at;
                let k = [q.x, q.y, q.z].map(|c| (c / self.cell).floor() as i64);
                occ.hit(&q, n)
                    && self.grid.get(&k).is_some_and(|cands| {
                        cands.iter().any(|&i| {
                            let s = &self.surfaces[i as usize];
                            s.element != element && lies_on(s, &q, n, tol)
                        })
                    })
            })
            .collect()
    }
}
