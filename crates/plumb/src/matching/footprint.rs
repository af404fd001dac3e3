//! A design surface's polygon in its own frame: in-plane distance and the cheap box test.

use crate::design::Surface;
use crate::geom::{segment_distance, Point2, Point3};

/// Signed in-plane distance helpers for one design surface.
pub(super) struct Footprint<'a> {
    pub(super) s: &'a Surface,
    pub(super) bbox: [[f64; 2]; 2],
}

impl<'a> Footprint<'a> {
    pub(super) fn new(s: &'a Surface) -> Self {
        let mut bbox = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
        for q in s.rings.iter().flatten() {
            for (k, c) in [q.x, q.y].into_iter().enumerate() {
                bbox[k][0] = bbox[k][0].min(c);
                bbox[k][1] = bbox[k][1].max(c);
            }
        }
        Footprint { s, bbox }
    }

    /// In-plane distance from `q` to the polygon (0 inside); infinite for an empty polygon.
    pub(super) fn distance_2d(&self, q: &Point2<f64>) -> f64 {
        let mut inside = false;
        let mut best = f64::INFINITY;
        for ring in &self.s.rings {
            for (i, a) in ring.iter().enumerate() {
                let b = &ring[(i + 1) % ring.len()];
                if (a.y > q.y) != (b.y > q.y) && q.x < a.x + (q.y - a.y) * (b.x - a.x) / (b.y - a.y)
                {
                    inside = !inside;
                }
                best = best.min(segment_distance(q, a, b));
            }
        }
        if inside {
            0.0
        } else {
            best
        }
    }

    /// True when `q` may lie within `margin` of the polygon (cheap box test first).
    pub(super) fn near_box(&self, q: &Point2<f64>, margin: f64) -> bool {
        q.x >= self.bbox[0][0] - margin
            && q.x <= self.bbox[0][1] + margin
            && q.y >= self.bbox[1][0] - margin
            && q.y <= self.bbox[1][1] + margin
    }

    /// (in-plane distance to the polygon, height above the plane) of a 3D point.
    pub(super) fn locate(&self, p: &Point3<f64>, margin: f64) -> Option<(f64, f64)> {
        let q = self.s.frame.to_2d(p);
        if !self.near_box(&q, margin) {
            return None;
        }
        let d = self.distance_2d(&q);
        (d <= margin).then(|| (d, self.s.frame.height(p)))
    }
}
