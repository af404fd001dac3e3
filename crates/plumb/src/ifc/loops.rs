//! Clean-up of a face's vertex loop before it becomes a mesh face: what exporters leave in
//! B-rep loops that is not surface (points closer than the file's precision, zero-width
//! spikes, lobes of a self-touching loop that wind backwards).

use crate::geom::{newell_normal, Point3, Vector3};

/// The loop with its degenerate parts removed (see the module doc); `prec` in metres.
pub fn clean_loop(pos: &[Point3<f64>], verts: Vec<u32>, prec: f64) -> Vec<u32> {
    let mut v = drop_close(pos, verts, prec);
    loop {
        let n = v.len();
        v = drop_close(pos, drop_spikes(pos, v, prec), prec);
        if v.len() == n {
            break;
        }
    }
    drop_inverted_lobes(pos, v)
}

fn at(pos: &[Point3<f64>], i: u32) -> Point3<f64> {
    pos.get(i as usize).copied().unwrap_or(Point3::origin())
}

/// Drops every vertex closer than `prec` to the vertex kept before it (and a closing vertex
/// closer than `prec` to the first): such points are one point to the file's author.
fn drop_close(pos: &[Point3<f64>], verts: Vec<u32>, prec: f64) -> Vec<u32> {
    let mut out: Vec<u32> = Vec::with_capacity(verts.len());
    for i in verts {
        if out
            .last()
            .is_some_and(|&l| l == i || (at(pos, l) - at(pos, i)).norm() < prec)
        {
            continue;
        }
        out.push(i);
    }
    while out.len() > 1
        && out
            .first()
            .zip(out.last())
            .is_some_and(|(&a, &b)| a == b || (at(pos, a) - at(pos, b)).norm() < prec)
    {
        out.pop();
    }
    out
}

/// Removes spike tips: vertices where the loop runs out and back along one line (both
/// neighbours on the same side and within `prec` of that line), which bound no area.
fn drop_spikes(pos: &[Point3<f64>], verts: Vec<u32>, prec: f64) -> Vec<u32> {
    let n = verts.len();
    if n < 3 {
        return verts;
    }
    let get = |k: usize| at(pos, verts[k % n]);
    let spike = |k: usize| {
        let (a, v, b) = (get(k + n - 1), get(k), get(k + 1));
        let (da, db) = (a - v, b - v);
        let (long, short) = if da.norm() >= db.norm() {
            (da, db)
        } else {
            (db, da)
        };
        let Some(dir) = long.try_normalize(1e-300) else {
            return false;
        };
        short.dot(&dir) > 0.0 && (short - dir * short.dot(&dir)).norm() <= prec
    };
    let keep: Vec<bool> = (0..n).map(|k| !spike(k)).collect();
    verts
        .iter()
        .zip(keep)
        .filter_map(|(&i, k)| k.then_some(i))
        .collect()
}

/// A loop that passes through one vertex twice is two loops joined there. The face is the
/// region its boundary winds around positively (the fill rule IfcOpenShell's triangulation
/// follows): a lobe wound against the face's net normal is a hole when it lies inside
/// another lobe, and otherwise no part of the face, so it is cut out of the loop.
fn drop_inverted_lobes(pos: &[Point3<f64>], verts: Vec<u32>) -> Vec<u32> {
    let lobes = split_lobes(&verts);
    if lobes.len() < 2 {
        return verts;
    }
    let pts = |l: &[usize]| l.iter().map(|&k| at(pos, verts[k])).collect::<Vec<_>>();
    let all: Vec<Point3<f64>> = verts.iter().map(|&i| at(pos, i)).collect();
    let Some(n) = newell_normal(&all).try_normalize(1e-300) else {
        return verts;
    };
    let signed: Vec<f64> = lobes
        .iter()
        .map(|l| newell_normal(&pts(l)).dot(&n))
        .collect();
    let mut drop = vec![false; verts.len()];
    for (k, l) in lobes.iter().enumerate() {
        if signed[k] >= 0.0 {
            continue;
        }
        let probe = l.get(1).map(|&j| all[j]).unwrap_or(all[0]);
        let is_hole = lobes
            .iter()
            .zip(&signed)
            .any(|(o, &s)| s > 0.0 && inside(&probe, &pts(o), &n));
        if !is_hole {
            for &j in l {
                drop[j] = true;
            }
        }
    }
    verts
        .iter()
        .zip(drop)
        .filter_map(|(&i, d)| (!d).then_some(i))
        .collect()
}

/// The simple sub-loops of a loop, as index lists into it: innermost repeats first; each
/// lobe's list holds the first visit of its junction vertex and its inner vertices (so that
/// removing a lobe's indices leaves the rest of the loop joined at the junction's other visit).
fn split_lobes(verts: &[u32]) -> Vec<Vec<usize>> {
    let mut rest: Vec<usize> = (0..verts.len()).collect();
    let mut lobes = Vec::new();
    loop {
        let mut best: Option<(usize, usize)> = None;
        for i in 0..rest.len() {
            for j in i + 1..rest.len() {
                if verts[rest[i]] == verts[rest[j]] && best.is_none_or(|(a, b)| j - i < b - a) {
                    best = Some((i, j));
                    break;
                }
            }
        }
        let Some((i, j)) = best else {
            break;
        };
        lobes.push(rest.drain(i..j).collect());
    }
    lobes.push(rest);
    lobes
}

/// Whether `p` lies inside the planar polygon `ring` (normal `n`), by the crossing rule in
/// the polygon's plane.
fn inside(p: &Point3<f64>, ring: &[Point3<f64>], n: &Vector3<f64>) -> bool {
    let u = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    }
    .cross(n)
    .normalize();
    let w = n.cross(&u);
    let to2 = |q: &Point3<f64>| ((q - p).dot(&u), (q - p).dot(&w));
    let r: Vec<(f64, f64)> = ring.iter().map(to2).collect();
    let mut c = false;
    for k in 0..r.len() {
        let (a, b) = (r[k], r[(k + r.len() - 1) % r.len()]);
        if (a.1 > 0.0) != (b.1 > 0.0) && 0.0 < (b.0 - a.0) * (0.0 - a.1) / (b.1 - a.1) + a.0 {
            c = !c;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, z: f64) -> Point3<f64> {
        Point3::new(x, 0.0, z)
    }

    fn area(pos: &[Point3<f64>], v: &[u32]) -> f64 {
        let pts: Vec<_> = v.iter().map(|&i| pos[i as usize]).collect();
        crate::geom::polygon_area(&pts)
    }

    /// A unit square in the x-z plane (counter-clockwise in (x, z)) with a second lobe
    /// (0.5, 0) -> (l, top) -> (r, top) -> (0.5, 0) joined at its bottom edge.
    fn square_with_lobe(l: f64, r: f64, top: f64) -> (Vec<Point3<f64>>, Vec<u32>) {
        let pos = vec![
            p(0.0, 0.0),
            p(0.5, 0.0),
            p(l, top),
            p(r, top),
            p(1.0, 0.0),
            p(1.0, 1.0),
            p(0.0, 1.0),
        ];
        (pos, vec![0, 1, 2, 3, 1, 4, 5, 6])
    }

    #[test]
    fn inverted_outside_lobe_is_cut_out() {
        // Below the square and clockwise: a flap facing the other way.
        let (pos, v) = square_with_lobe(0.6, 0.4, -0.3);
        let net = area(&pos, &v);
        let out = clean_loop(&pos, v, 1e-5);
        assert_eq!(out, vec![0, 1, 4, 5, 6]);
        assert!(
            (area(&pos, &out) - 1.0).abs() < 1e-12,
            "{}",
            area(&pos, &out)
        );
        assert!(
            (net - 0.97).abs() < 1e-12,
            "Newell nets the lobe off: {net}"
        );
    }

    #[test]
    fn co_wound_lobe_and_keyhole_hole_are_kept() {
        let (pos, v) = square_with_lobe(0.4, 0.6, -0.3);
        assert_eq!(clean_loop(&pos, v.clone(), 1e-5), v);
        assert!((area(&pos, &v) - 1.03).abs() < 1e-12);
        // Inside the square and clockwise: a hole reached through its corner.
        let (pos, v) = square_with_lobe(0.4, 0.6, 0.3);
        let out = clean_loop(&pos, v.clone(), 1e-5);
        assert_eq!(out, v);
        assert!((area(&pos, &out) - 0.97).abs() < 1e-12);
    }

    #[test]
    fn close_points_and_zero_width_spike_go() {
        // Bottom edge of a unit square with a 0.3 m spike of 2 um width down from (0.5, 0),
        // and a point 3 um from the last corner.
        let pos = vec![
            p(0.0, 0.0),
            p(0.5, 0.0),
            p(0.500_001, -0.3),
            p(0.500_002, 0.0),
            p(1.0, 0.0),
            p(1.0, 1.0),
            p(0.0, 1.0),
            p(0.0, 1.0 - 3e-6),
        ];
        let out = clean_loop(&pos, (0..8).collect(), 1e-5);
        assert_eq!(out, vec![0, 1, 4, 5, 6]);
        // A spike 1 mm wide is surface and stays.
        let mut wide = pos.clone();
        wide[2] = p(0.501, -0.3);
        wide[3] = p(0.502, 0.0);
        assert_eq!(clean_loop(&wide, (0..7).collect(), 1e-5).len(), 7);
    }
}
