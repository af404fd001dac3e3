//! The visible region of a plane into surfaces: a 10 µm opening splits touching parts, slivers
//! are dropped, and each part gets a frame at its centroid with its rings in it.

use super::planes::{ring_signed_area, PlaneRegion};
use super::SurfaceOptions;
use crate::design::Surface;
use crate::geom::{PlaneFrame, Point2, Vector3};
use geo::{Area, Centroid, Coord, LineString, MultiPolygon, Polygon};

/// Morphological opening by 10 µm: the boolean difference can leave zero-width channels where
/// two hidden sections touch along a line (a wall section against a column section), which would
/// join parts that are not connected, e.g. a slab rim outside a wall to the room floor inside.
/// Square (mitred) joins keep every corner, so dimensions move by well under a micrometre.
///
/// Two clean-ups come first, because a plane hidden all but for hairline gaps between the faces
/// over it is float noise the offset pays for (road.ifc's ditch under 7,560 terrain triangles:
/// 18,656 parts, one a 0.6 m crumb of 32,801 vertices with a 40 nm median edge, 13 s):
/// - parts under `min_area` are dropped: an opening only removes area, so nothing they become
///   could pass `build_surface`'s own `min_area` test;
/// - vertices within `noise` of the chord between their neighbours are dropped
///   (Douglas-Peucker), a hundredth of the opening, as `drop_collinear` drops them afterwards.
pub(super) fn open_tiny(mp: &MultiPolygon<f64>, opts: &SurfaceOptions) -> MultiPolygon<f64> {
    use geo::algorithm::buffer::{Buffer, BufferStyle, LineJoin};
    const D: f64 = 1e-5;
    let mp = denoise(mp, opts);
    if mp.0.is_empty() {
        return mp;
    }
    let shrunk = mp.buffer_with_style(BufferStyle::new(-D).line_join(LineJoin::Miter(0.1)));
    let opened = shrunk.buffer_with_style(BufferStyle::new(D).line_join(LineJoin::Miter(0.1)));
    // The offsets leave collinear and near-duplicate vertices at the corners: drop them.
    MultiPolygon::new(
        opened
            .0
            .into_iter()
            .map(|p| {
                let (ext, holes) = p.into_inner();
                Polygon::new(
                    drop_collinear(&ext, opts.noise),
                    holes
                        .iter()
                        .map(|h| drop_collinear(h, opts.noise))
                        .collect(),
                )
            })
            .collect(),
    )
}

/// The parts of at least `min_area`, without rings of fewer than three distinct points; a part
/// whose outline is float noise (most of its edges under `noise`) loses the vertices within
/// `noise` of the chord between their neighbours (Douglas-Peucker). Only such parts: on a
/// true outline with a hairline sliver along one side (a slab edge face and a 30 nm strip
/// the length of the slab), Douglas-Peucker folds the sliver into a spike that i_overlay's
/// offset then drops with the whole face.
fn denoise(mp: &MultiPolygon<f64>, opts: &SurfaceOptions) -> MultiPolygon<f64> {
    use geo::Simplify;
    MultiPolygon::new(
        mp.0.iter()
            .filter(|p| p.unsigned_area() >= opts.min_area)
            .map(|p| {
                let p = if is_noise(p.exterior(), opts.noise) {
                    p.simplify(opts.noise)
                } else {
                    p.clone()
                };
                let (ext, holes) = p.into_inner();
                // i_overlay's offset indexes past the end of an empty ring.
                Polygon::new(ext, holes.into_iter().filter(|h| h.0.len() >= 4).collect())
            })
            .filter(|p| p.exterior().0.len() >= 4)
            .collect(),
    )
}

/// True when most of the ring's edges are shorter than `noise`: no design draws that, the
/// boolean difference leaves it where faces over a plane almost meet.
fn is_noise(ring: &LineString<f64>, noise: f64) -> bool {
    let mut edges: Vec<f64> = ring
        .lines()
        .map(|l| (l.end - l.start).x.hypot((l.end - l.start).y))
        .collect();
    let mid = edges.len() / 2;
    let (_, median, _) = edges.select_nth_unstable_by(mid, f64::total_cmp);
    *median < noise
}

/// The closed ring without vertices that lie within 0.1 µm of the line through their neighbours.
fn drop_collinear(ring: &LineString<f64>, noise: f64) -> LineString<f64> {
    let mut pts: Vec<Coord<f64>> = ring.0.clone();
    if pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    let mut changed = true;
    while changed && pts.len() > 3 {
        changed = false;
        let n = pts.len();
        for i in 0..n {
            let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            let (ux, uy, vx, vy) = (b.x - a.x, b.y - a.y, c.x - a.x, c.y - a.y);
            let len = (vx * vx + vy * vy).sqrt();
            let off = if len > 0.0 {
                (ux * vy - uy * vx).abs() / len
            } else {
                (ux * ux + uy * uy).sqrt()
            };
            if off < noise {
                pts.remove(i);
                changed = true;
                break;
            }
        }
    }
    LineString::new(pts)
}

fn ring_perimeter(r: &[Coord<f64>]) -> f64 {
    let n = r.len();
    (0..n)
        .map(|i| {
            let (a, b) = (r[i], r[(i + 1) % n]);
            ((b.x - a.x).powi(2) + (b.y - a.y).powi(2)).sqrt()
        })
        .sum()
}

/// A ring's points without the closing repeat.
fn open_ring(ls: &LineString<f64>) -> Vec<Coord<f64>> {
    let mut v = ls.0.clone();
    if v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
    v
}

fn is_sliver(ring: &[Coord<f64>], min_area: f64) -> bool {
    let a = ring_signed_area(ring).abs();
    a < min_area || a / ring_perimeter(ring).max(1e-300) < 1e-3
}

pub(super) fn build_surface(
    poly: &Polygon<f64>,
    reg: &PlaneRegion,
    element: usize,
    origin: &Vector3<f64>,
    opts: &SurfaceOptions,
) -> Option<Surface> {
    let outer = open_ring(poly.exterior());
    if outer.len() < 3 || is_sliver(&outer, opts.min_area) {
        return None;
    }
    let holes: Vec<Vec<Coord<f64>>> = poly
        .interiors()
        .iter()
        .map(open_ring)
        .filter(|h| h.len() >= 3 && !is_sliver(h, opts.min_area))
        .collect();
    let cleaned = Polygon::new(
        LineString::new(outer.clone()),
        holes.iter().map(|h| LineString::new(h.clone())).collect(),
    );
    let area = cleaned.unsigned_area();
    let c2 = cleaned.centroid()?;
    let c_local = reg.frame.to_3d(&Point2::new(c2.x(), c2.y()));
    let shift = |ring: &[Coord<f64>], ccw: bool| -> Vec<Point2<f64>> {
        let mut r: Vec<Point2<f64>> = ring
            .iter()
            .map(|c| Point2::new(c.x - c2.x(), c.y - c2.y()))
            .collect();
        let signed: f64 = (0..r.len())
            .map(|i| {
                let (a, b) = (r[i], r[(i + 1) % r.len()]);
                a.x * b.y - b.x * a.y
            })
            .sum();
        if (signed > 0.0) != ccw {
            r.reverse();
        }
        r
    };
    let mut rings = vec![shift(&outer, true)];
    rings.extend(holes.iter().map(|h| shift(h, false)));
    let mut extent = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
    for p in &rings[0] {
        extent[0] = [extent[0][0].min(p.x), extent[0][1].max(p.x)];
        extent[1] = [extent[1][0].min(p.y), extent[1][1].max(p.y)];
    }
    let centroid = c_local + origin;
    Some(Surface {
        id: String::new(),
        element,
        frame: PlaneFrame::with_surface_axes(centroid, reg.frame.normal),
        rings,
        centroid,
        area,
        extent,
        zone: None,
        zone_kind: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(pts: &[(f64, f64)]) -> LineString<f64> {
        LineString::from(pts.to_vec())
    }

    /// A 1 m square whose bottom edge runs through 20,000 vertices of 20 nm float jitter, 50 nm
    /// apart (the residue of a plane that faces over it hide all but for hairline gaps).
    fn noisy_square() -> Polygon<f64> {
        let mut pts = vec![(0.0, 0.0)];
        for i in 1..20_000 {
            let x = i as f64 * 5e-8;
            pts.push((x, if i % 2 == 0 { 2e-8 } else { -2e-8 }));
        }
        pts.extend([(1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)]);
        Polygon::new(ring(&pts), vec![])
    }

    #[test]
    fn float_jitter_along_an_edge_never_reaches_the_offset() {
        let mp = MultiPolygon::new(vec![noisy_square()]);
        let clean = denoise(&mp, &SurfaceOptions::default());
        let n = clean.0[0].exterior().0.len();
        assert!(n <= 6, "{n} vertices of a square go to the offset");
        let out = open_tiny(&mp, &SurfaceOptions::default());
        assert_eq!(out.0.len(), 1);
        assert!((out.unsigned_area() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_face_with_a_hairline_sliver_along_it_is_kept() {
        // A slab edge face 5.12 x 0.255 m, and a 30 nm strip along its foot the whole 15.31 m
        // of the slab (ground seed 42): Douglas-Peucker would fold the strip into a spike and
        // the offset drop the face with it.
        let (y0, y1) = (-0.127_500_01, 0.127_5);
        let face = Polygon::new(
            ring(&[
                (-7.655, y0),
                (-7.655, y0 - 1.5e-8),
                (7.655, y0 - 1.5e-8),
                (7.655, y0 + 1.5e-8),
                (1.935, y0 + 1.5e-8),
                (1.935, y1),
                (-3.185, y1),
                (-3.185, y0),
                (-7.655, y0),
            ]),
            vec![],
        );
        let out = open_tiny(&MultiPolygon::new(vec![face]), &SurfaceOptions::default());
        assert!(
            (out.unsigned_area() - 1.3056).abs() < 1e-4,
            "{}",
            out.unsigned_area()
        );
    }

    #[test]
    fn parts_under_the_minimum_area_and_empty_rings_are_dropped() {
        let crumb = Polygon::new(
            ring(&[(2.0, 0.0), (2.005, 0.0), (2.005, 0.005), (2.0, 0.0)]),
            vec![],
        );
        // i_overlay's offset would index into an empty ring past its end.
        let degenerate_hole = Polygon::new(
            ring(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)]),
            vec![LineString::new(vec![]), ring(&[(0.5, 0.5), (0.5, 0.5)])],
        );
        let out = open_tiny(
            &MultiPolygon::new(vec![crumb, degenerate_hole]),
            &SurfaceOptions::default(),
        );
        assert_eq!(out.0.len(), 1);
        assert!((out.unsigned_area() - 1.0).abs() < 1e-6);
    }
}
