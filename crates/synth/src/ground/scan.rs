//! The proving ground's survey: stations planned on the design (a ring outside, one in most
//! rooms), furniture in some rooms, and the as-built scanned by the ray caster of
//! `plumb simulate`; the truth's seen share of each surface comes from the exact returns.

use crate::building::Building;
use crate::grid::design_mesh;
use crate::simulate::{Scene, SimScan, Station, SRC_GROUND};
use crate::truth::{visible_skin, SkinSurface, Truth};
use plumb::geom::{Aabb, Point3};
use rand::rngs::SmallRng;
use rand::Rng;
use std::collections::HashSet;

/// Source of a return on furniture.
pub const SRC_CLUTTER: u32 = u32::MAX - 1;

/// Cell of the seen-share grid on each surface, metres (as `plumb simulate`'s default).
pub const SEEN_CELL_M: f64 = 0.05;

/// Where the stations stand: a ring of 4–8 outside at 3–8 m, and one in each of up to six
/// rooms (each room with probability 0.8, the first six drawn) at a jittered centre, 1.5 m
/// above its floor; rooms left without a station are the occlusion a real survey has. Planned on the design, so they
/// stand where they were planned whatever was built.
pub fn stations(design: &Building, rng: &mut SmallRng) -> Vec<Station> {
    let out = design.outline.aabb();
    let c = out.center();
    let half = (out.max - out.min) / 2.0;
    let ground = out.min.z;
    let ring = rng.random_range(4..=8usize);
    let clearance = rng.random_range(3.0..8.0);
    let phase = rng.random_range(0.0..std::f64::consts::TAU);
    let mut st: Vec<Station> = (0..ring)
        .map(|k| {
            let a = phase + k as f64 * std::f64::consts::TAU / ring as f64;
            let (dx, dy) = (a.cos(), a.sin());
            let t = ((half.x + clearance) / dx.abs().max(1e-9))
                .min((half.y + clearance) / dy.abs().max(1e-9));
            Station {
                name: format!("ring-{}", k + 1),
                position: Point3::new(c.x + t * dx, c.y + t * dy, ground + 1.5),
            }
        })
        .collect();
    let mut order: Vec<usize> = (0..design.rooms.len()).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let mut inside = 0;
    for r in order.iter().map(|&i| &design.rooms[i]) {
        if inside == 6 || !rng.random_bool(0.8) {
            continue;
        }
        inside += 1;
        let b = r.bounds.aabb();
        let (sx, sy) = ((b.max.x - b.min.x) / 2.0, (b.max.y - b.min.y) / 2.0);
        let p = Point3::new(
            b.center().x + rng.random_range(-0.15..0.15) * sx,
            b.center().y + rng.random_range(-0.15..0.15) * sy,
            b.min.z + 1.5_f64.min(b.max.z - b.min.z - 0.3),
        );
        st.push(Station {
            name: r.name.clone(),
            position: p,
        });
    }
    st
}

/// Furniture: in about half the rooms, one to three boxes (a table, a cabinet against a wall),
/// kept 0.8 m clear of the room's station.
pub fn furniture(design: &Building, stations: &[Station], rng: &mut SmallRng) -> Vec<Aabb> {
    let mut out = Vec::new();
    for r in &design.rooms {
        if !rng.random_bool(0.5) {
            continue;
        }
        let b = r.bounds.aabb();
        let st = stations
            .iter()
            .find(|s| s.name == r.name)
            .map(|s| s.position);
        for _ in 0..rng.random_range(1..=3) {
            let (w, d, h) = (
                rng.random_range(0.4..1.5),
                rng.random_range(0.4..0.9),
                rng.random_range(0.4..2.0f64),
            );
            let (lx, ly) = if rng.random_bool(0.5) { (w, d) } else { (d, w) };
            if lx > b.max.x - b.min.x - 0.2 || ly > b.max.y - b.min.y - 0.2 {
                continue;
            }
            // Against a wall (a few centimetres off it) or free in the room.
            let gap = rng.random_range(0.02..0.06);
            let x0 = match rng.random_range(0..3) {
                0 => b.min.x + gap,
                1 => b.max.x - gap - lx,
                _ => rng.random_range(b.min.x + 0.1..b.max.x - 0.1 - lx),
            };
            let y0 = rng.random_range(b.min.y + 0.1..b.max.y - 0.1 - ly);
            let bx = Aabb {
                min: Point3::new(x0, y0, b.min.z),
                max: Point3::new(x0 + lx, y0 + ly, b.min.z + h.min(b.max.z - b.min.z - 0.1)),
            };
            let clear = st.is_none_or(|p| {
                (p.x < bx.min.x - 0.8 || p.x > bx.max.x + 0.8)
                    || (p.y < bx.min.y - 0.8 || p.y > bx.max.y + 0.8)
            });
            if clear {
                out.push(bx);
            }
        }
    }
    out
}

/// The triangles of the as-built (owner: the element index), the ground 30 m round it at the
/// lowest slab's bottom, and the furniture.
pub fn scene(built: &Building, furniture: &[Aabb]) -> Scene {
    let mesh = design_mesh(built).triangulated();
    let mut tris = Vec::new();
    let mut owner = Vec::new();
    for f in &mesh.faces {
        let v = [0, 1, 2].map(|k| {
            f.vertices
                .get(k)
                .and_then(|&j| mesh.positions.get(j as usize))
        });
        if let [Some(a), Some(b), Some(c)] = v {
            tris.push([*a, *b, *c]);
            owner.push(f.group);
        }
    }
    let out = built.outline.aabb();
    let g = Aabb {
        min: Point3::new(out.min.x - 30.0, out.min.y - 30.0, out.min.z),
        max: Point3::new(out.max.x + 30.0, out.max.y + 30.0, out.min.z),
    };
    for (b, src) in
        std::iter::once((g, SRC_GROUND)).chain(furniture.iter().map(|b| (*b, SRC_CLUTTER)))
    {
        for t in box_triangles(&b) {
            tris.push(t);
            owner.push(src);
        }
    }
    Scene::new(tris, owner)
}

/// The twelve triangles of a box (two for a flat one).
fn box_triangles(b: &Aabb) -> Vec<[Point3<f64>; 3]> {
    let p = |i: usize| {
        Point3::new(
            if i & 1 == 0 { b.min.x } else { b.max.x },
            if i & 2 == 0 { b.min.y } else { b.max.y },
            if i & 4 == 0 { b.min.z } else { b.max.z },
        )
    };
    let quads: [[usize; 4]; 6] = [
        [0, 1, 3, 2],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 3, 7, 5],
    ];
    let flat = b.max.z - b.min.z < 1e-9;
    quads
        .iter()
        .take(if flat { 1 } else { 6 })
        .flat_map(|q| [[p(q[0]), p(q[1]), p(q[2])], [p(q[0]), p(q[2]), p(q[3])]])
        .collect()
}

/// The truth with each design surface's seen share: the share of its built counterpart's
/// `SEEN_CELL_M` cells that hold an exact return of its element.
pub fn with_seen(mut truth: Truth, built: &Building, scan: &SimScan) -> Truth {
    let (_, skin) = visible_skin(built);
    let mut by_element: Vec<Vec<usize>> = vec![Vec::new(); built.elements.len()];
    for (i, s) in skin.iter().enumerate() {
        by_element[s.element_index].push(i);
    }
    let mut cells: Vec<HashSet<(i64, i64)>> = vec![HashSet::new(); skin.len()];
    for (x, &src) in scan.exact.iter().zip(&scan.source) {
        let Some(of) = by_element.get(src as usize) else {
            continue;
        };
        if let Some((i, c)) = of
            .iter()
            .find_map(|&i| cell_on(&skin[i], x).map(|c| (i, c)))
        {
            cells[i].insert(c);
        }
    }
    let share: std::collections::HashMap<&str, f64> = skin
        .iter()
        .zip(&cells)
        .map(|(s, c)| (s.id.as_str(), seen_share(s, c)))
        .collect();
    for t in &mut truth.surfaces {
        t.visible_fraction = t
            .built_id
            .as_deref()
            .and_then(|id| share.get(id))
            .copied()
            .unwrap_or(0.0);
    }
    truth
}

/// The seen-share cell of `x` when it lies on the surface.
fn cell_on(s: &SkinSurface, x: &Point3<f64>) -> Option<(i64, i64)> {
    if (x[s.axis] - s.plane).abs() > 1e-4 {
        return None;
    }
    let (a, b) = crate::grid::plane_axes(s.axis);
    let inside = s.rects.iter().any(|r| {
        r[0][0] - 1e-6 <= x[a]
            && x[a] <= r[0][1] + 1e-6
            && r[1][0] - 1e-6 <= x[b]
            && x[b] <= r[1][1] + 1e-6
    });
    inside.then(|| {
        (
            (x[a] / SEEN_CELL_M).floor() as i64,
            (x[b] / SEEN_CELL_M).floor() as i64,
        )
    })
}

/// Seen cells over the cells whose centre lies on the surface.
fn seen_share(s: &SkinSurface, seen: &HashSet<(i64, i64)>) -> f64 {
    let mut inside = HashSet::new();
    for r in &s.rects {
        let (i0, i1) = (
            (r[0][0] / SEEN_CELL_M).floor() as i64,
            (r[0][1] / SEEN_CELL_M).ceil() as i64,
        );
        let (j0, j1) = (
            (r[1][0] / SEEN_CELL_M).floor() as i64,
            (r[1][1] / SEEN_CELL_M).ceil() as i64,
        );
        for i in i0..i1 {
            for j in j0..j1 {
                let (u, v) = (
                    (i as f64 + 0.5) * SEEN_CELL_M,
                    (j as f64 + 0.5) * SEEN_CELL_M,
                );
                if r[0][0] <= u && u <= r[0][1] && r[1][0] <= v && v <= r[1][1] {
                    inside.insert((i, j));
                }
            }
        }
    }
    if inside.is_empty() {
        return if seen.is_empty() { 0.0 } else { 1.0 };
    }
    inside.iter().filter(|c| seen.contains(c)).count() as f64 / inside.len() as f64
}
