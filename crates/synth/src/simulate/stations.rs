//! Where the scanner stands: a ring of stations outside the design and one in each room, or a
//! list the user plans (one station per line).

use plumb::design::{Design, Zone, ZoneKind};
use plumb::geom::{Aabb, Point3, Vector3};
use std::path::Path;

/// One scanner position, design frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Station {
    /// Name in the truth file (`ring-3`, a room's name, or the file's).
    pub name: String,
    /// Optical centre, metres.
    #[serde(serialize_with = "xyz")]
    pub position: Point3<f64>,
}

fn xyz<S: serde::Serializer>(p: &Point3<f64>, s: S) -> Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&[p.x, p.y, p.z], s)
}

/// How stations are placed automatically.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationOptions {
    /// Stations on the ring around the design.
    pub ring: usize,
    /// Distance of the ring outside the design's plan bounding box, metres: a surveyor keeps a
    /// few metres off the facade so that the scanner sees it at a useful angle.
    pub ring_clearance_m: f64,
    /// Height of the optical centre above the ground (a tripod), metres.
    pub height_m: f64,
    /// Smallest floor that gets a station when rooms are not modelled, m²: smaller ones hold
    /// no tripod and its operator (a stair tread, a sill).
    pub min_room_floor_m2: f64,
    /// Farthest a ceiling may be above a floor for the floor to count as covered (a room, not
    /// a terrace), metres.
    pub max_ceiling_m: f64,
}

impl Default for StationOptions {
    fn default() -> Self {
        StationOptions {
            ring: 8,
            ring_clearance_m: 5.0,
            height_m: 1.5,
            min_room_floor_m2: 4.0,
            max_ceiling_m: 20.0,
        }
    }
}

/// The level the scanner stands on outside: the lowest bottom of the walls (IFC class
/// `IfcWall*`, or OBJ groups named `w…`), else the design's lowest point. Footings and
/// foundations under the terrain sit lower than the walls start; a tripod does not.
pub fn ground_level(design: &Design) -> f64 {
    let walls = design
        .elements
        .iter()
        .filter(|e| match &e.ifc_class {
            Some(c) => c.starts_with("IfcWall"),
            None => e.name.starts_with('w'),
        })
        .map(|e| e.bbox())
        .filter(|b| !b.is_empty())
        .map(|b| b.min.z)
        .fold(f64::INFINITY, f64::min);
    if walls.is_finite() {
        return walls;
    }
    design_bbox(design).min.z
}

/// The bounding box of every element.
pub fn design_bbox(design: &Design) -> Aabb {
    design
        .elements
        .iter()
        .fold(Aabb::empty(), |b, e| b.union(&e.bbox()))
}

/// `opts.ring` stations evenly round the design, `ring_clearance_m` outside its plan box, then
/// one per room (`spaces`) at the room's plan centre when that lies inside the room.
pub fn auto_stations(design: &Design, spaces: &[Zone], opts: &StationOptions) -> Vec<Station> {
    let bb = design_bbox(design);
    if bb.is_empty() {
        return Vec::new();
    }
    let c = Point3::from((bb.min.coords + bb.max.coords) / 2.0);
    let half = (bb.max - bb.min) / 2.0;
    let z = ground_level(design) + opts.height_m;
    let mut out: Vec<Station> = (0..opts.ring)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / opts.ring as f64;
            // On the rectangle `clearance` outside the box, along the ray from the centre at `a`.
            let (dx, dy) = (a.cos(), a.sin());
            let tx = (half.x + opts.ring_clearance_m) / dx.abs().max(1e-9);
            let ty = (half.y + opts.ring_clearance_m) / dy.abs().max(1e-9);
            let t = tx.min(ty);
            Station {
                name: format!("ring-{}", k + 1),
                position: Point3::new(c.x + t * dx, c.y + t * dy, z),
            }
        })
        .collect();
    for s in spaces.iter().filter(|s| s.kind == ZoneKind::Interior) {
        let Some(mesh) = &s.mesh else { continue };
        let b = mesh.bbox();
        if b.is_empty() {
            continue;
        }
        let height = (b.max.z - b.min.z).min(opts.height_m + 0.5);
        let p = Point3::new(
            (b.min.x + b.max.x) / 2.0,
            (b.min.y + b.max.y) / 2.0,
            b.min.z + height.min(opts.height_m),
        );
        if inside_mesh(mesh, &p) {
            out.push(Station {
                name: s.name.clone(),
                position: p,
            });
        }
    }
    out
}

/// One station on each covered floor: every up-facing level design surface of at least
/// `opts.min_room_floor_m2` whose plan centre lies on it and has the design above it within
/// `opts.max_ceiling_m` (a roof or the storey above). For designs whose rooms are not modelled.
pub fn floor_stations(
    surfaces: &[plumb::design::Surface],
    scene: &super::raycast::Scene,
    opts: &StationOptions,
) -> Vec<Station> {
    let mut out: Vec<Station> = Vec::new();
    for s in surfaces {
        if !plumb::geom::faces_up(&s.frame.normal) || s.area < opts.min_room_floor_m2 {
            continue;
        }
        let q = s.frame.to_2d(&s.centroid);
        if !plumb::geom::point_in_surface(&s.rings, &q) {
            continue;
        }
        let p = s.centroid + Vector3::z() * opts.height_m;
        let covered = scene
            .cast(
                &(s.centroid + Vector3::z() * 0.05),
                &Vector3::z(),
                opts.max_ceiling_m,
            )
            .is_some_and(|h| h.dist > opts.height_m + 0.3);
        // The ray starts just above the floor so that the floor itself is not its hit, and the
        // ceiling must clear the scanner's head; a station within a metre of another (two
        // coplanar floor pieces of one room) adds nothing.
        let taken = out.iter().any(|o| (o.position - p).norm() < 1.0);
        if covered && !taken {
            out.push(Station {
                name: format!("floor-{}", s.id),
                position: p,
            });
        }
    }
    out
}

/// Ray parity: a point is inside a closed mesh when a ray from it crosses the mesh an odd
/// number of times (the ray direction is skewed so that it misses edges and vertices).
fn inside_mesh(mesh: &plumb::mesh::Mesh, p: &Point3<f64>) -> bool {
    let d = Vector3::new(0.5773, 0.5774, 0.5775).normalize();
    let tri = mesh.triangulated();
    let crossings = tri
        .faces
        .iter()
        .filter_map(|f| {
            let v = [0, 1, 2].map(|k| {
                f.vertices
                    .get(k)
                    .and_then(|&i| tri.positions.get(i as usize))
            });
            match v {
                [Some(a), Some(b), Some(c)] => super::raycast::ray_triangle(p, &d, [a, b, c]),
                _ => None,
            }
        })
        .count();
    crossings % 2 == 1
}

/// Reads planned stations: one per line, `x y z` or `name x y z` (commas or spaces), `#`
/// comments; design coordinates in metres.
pub fn read_stations(path: &Path) -> plumb::Result<Vec<Station>> {
    let text = std::fs::read_to_string(path).map_err(|e| plumb::Error::io(path, e))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or_default().trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|f| !f.is_empty())
            .collect();
        let (name, xyz) = match fields.len() {
            3 => (format!("station-{}", out.len() + 1), &fields[..]),
            4 => (fields[0].to_string(), &fields[1..]),
            n => {
                return Err(plumb::Error::input(
                    path,
                    Some(format!("line {}", i + 1)),
                    format!("a station is `x y z` or `name x y z`, this line has {n} fields"),
                ))
            }
        };
        let mut c = [0.0; 3];
        for (k, f) in xyz.iter().enumerate() {
            c[k] = f
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    plumb::Error::input(
                        path,
                        Some(format!("line {}", i + 1)),
                        format!("`{f}` is not a coordinate"),
                    )
                })?;
        }
        out.push(Station {
            name,
            position: Point3::from(c),
        });
    }
    if out.is_empty() {
        return Err(plumb::Error::input(path, None, "no stations in the file"));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::raycast::Scene;
    use plumb::design::Surface;
    use plumb::geom::{PlaneFrame, Point2, UnitVector3};

    /// An up-facing `w` x `w` square centred at `c`.
    fn floor(id: &str, c: Point3<f64>, w: f64) -> Surface {
        let frame = PlaneFrame::with_surface_axes(c, UnitVector3::new_normalize(Vector3::z()));
        let h = w / 2.0;
        Surface {
            id: id.into(),
            element: 0,
            frame,
            rings: vec![vec![
                Point2::new(-h, -h),
                Point2::new(h, -h),
                Point2::new(h, h),
                Point2::new(-h, h),
            ]],
            centroid: c,
            area: w * w,
            extent: [[-h, h], [-h, h]],
            zone: None,
            zone_kind: None,
        }
    }

    #[test]
    fn a_station_stands_on_each_covered_floor_big_enough_for_a_tripod() {
        // A roof 3 m over the floor at the origin; nothing over the terrace at x = 20.
        let roof = [[-4.0, -4.0], [4.0, -4.0], [4.0, 4.0], [-4.0, 4.0]]
            .map(|[x, y]| Point3::new(x, y, 3.0));
        let scene = Scene::new(
            vec![[roof[0], roof[1], roof[2]], [roof[0], roof[2], roof[3]]],
            vec![0, 0],
        );
        let surfaces = vec![
            floor("room", Point3::new(0.0, 0.0, 0.0), 5.0),
            floor("again", Point3::new(0.2, 0.0, 0.0), 5.0),
            floor("tread", Point3::new(2.0, 2.0, 0.5), 1.0),
            floor("terrace", Point3::new(20.0, 0.0, 0.0), 5.0),
        ];
        let st = floor_stations(&surfaces, &scene, &StationOptions::default());
        let names: Vec<&str> = st.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["floor-room"]);
        assert!((st[0].position - Point3::new(0.0, 0.0, 1.5)).norm() < 1e-12);
    }
}
