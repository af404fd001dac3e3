//! A surface's own points (the patches that reach its design polygon) and the share of that
//! polygon they cover.

use crate::design::Surface;
use crate::geom::{point_in_surface, polygon_distance, Point2};
use crate::spatial::CellGrid;

/// How far from its design polygon a patch of a surface's points may start, metres: a strip
/// built a few centimetres off still touches it; the same element's other strip on the far
/// side of a wall (0.2 m away, coplanar) does not.
pub(super) const PATCH_REACH: f64 = 0.1;

/// The points in patches (connected on a grid of a few spacings) that reach the design
/// polygon. Matching may hand a surface coplanar points of another face of the same plane —
/// a column's second strip beyond the wall, the next beam's underside beyond a column — and
/// those would stretch its sides to the far patch. Occlusion splits a face into patches too,
/// but each of those still overlaps the design polygon. With no patch near, all are kept.
pub(super) fn near_patches(s: &Surface, pts: Vec<Point2<f64>>, spacing: f64) -> Vec<Point2<f64>> {
    let cell = (2.5 * spacing).max(0.03);
    let mut cells: CellGrid<2, usize> = CellGrid::new(cell);
    for p in &pts {
        let n = cells.len();
        cells.entry(cells.key([p.x, p.y])).or_insert(n);
    }
    // Union-find over occupied cells, 8-connected.
    let mut parent: Vec<usize> = (0..cells.len()).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for (&[x, y], &i) in cells.iter() {
        for (dx, dy) in [(1, 0), (0, 1), (1, 1), (1, -1)] {
            if let Some(&j) = cells.get(&[x + dx, y + dy]) {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
    }
    let mut near = vec![false; cells.len()];
    for (&[x, y], &i) in cells.iter() {
        let root = find(&mut parent, i);
        if near[root] {
            continue;
        }
        let c = Point2::new((x as f64 + 0.5) * cell, (y as f64 + 0.5) * cell);
        if polygon_distance(&s.rings, &c) <= PATCH_REACH + cell {
            near[root] = true;
        }
    }
    if !near.iter().any(|&b| b) {
        return pts;
    }
    pts.into_iter()
        .filter(|p| {
            cells
                .get(&cells.key([p.x, p.y]))
                .is_some_and(|&i| near[find(&mut parent, i)])
        })
        .collect()
}

/// Observed fraction of the design polygon: cells of a grid over it that hold a point.
pub(super) fn coverage(s: &Surface, pts: &[Point2<f64>], spacing: f64) -> f64 {
    let cell = (2.5 * spacing).max(0.02);
    let [[u0, u1], [v0, v1]] = s.extent;
    let nu = (((u1 - u0) / cell).ceil() as usize).max(1);
    let nv = (((v1 - v0) / cell).ceil() as usize).max(1);
    if nu.saturating_mul(nv) > 50_000_000 {
        return 0.0;
    }
    let cu = (u1 - u0) / nu as f64;
    let cv = (v1 - v0) / nv as f64;
    let mut hit = vec![false; nu * nv];
    for p in pts {
        let iu = ((p.x - u0) / cu).floor();
        let iv = ((p.y - v0) / cv).floor();
        if iu >= 0.0 && iv >= 0.0 && (iu as usize) < nu && (iv as usize) < nv {
            hit[iv as usize * nu + iu as usize] = true;
        }
    }
    let (mut inside, mut seen) = (0usize, 0usize);
    for iv in 0..nv {
        for iu in 0..nu {
            let c = Point2::new(u0 + (iu as f64 + 0.5) * cu, v0 + (iv as f64 + 0.5) * cv);
            if point_in_surface(&s.rings, &c) {
                inside += 1;
                seen += hit[iv * nu + iu] as usize;
            }
        }
    }
    if inside == 0 {
        // A strip narrower than a cell: judge by whether points lie along it at all.
        return if pts.is_empty() { 0.0 } else { 1.0 };
    }
    seen as f64 / inside as f64
}
