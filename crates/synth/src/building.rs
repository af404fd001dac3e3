//! The boxes of a generated building, derived from [`BuildingParams`].
//!
//! Coordinates are stored as integer micrometres so that boxes that touch share exactly the
//! same coordinate (no 1-ulp slivers when the skin is computed on the cell grid).

use super::params::BuildingParams;
use plumb::geom::{Aabb, Point3};
use serde::{Deserialize, Serialize};

/// Micrometres per metre.
pub const UM: f64 = 1.0e6;

/// Metres to integer micrometres.
pub fn to_um(m: f64) -> i64 {
    (m * UM).round() as i64
}

/// Integer micrometres to metres.
pub fn to_m(um: i64) -> f64 {
    um as f64 / UM
}

/// An axis-aligned box in integer micrometres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct IBox {
    /// Smallest corner.
    pub min: [i64; 3],
    /// Largest corner.
    pub max: [i64; 3],
}

impl IBox {
    /// The box `[x0,x1]×[y0,y1]×[z0,z1]` given in metres.
    pub fn from_m(x: [f64; 2], y: [f64; 2], z: [f64; 2]) -> Self {
        IBox {
            min: [to_um(x[0]), to_um(y[0]), to_um(z[0])],
            max: [to_um(x[1]), to_um(y[1]), to_um(z[1])],
        }
    }

    /// The box in metres.
    pub fn aabb(&self) -> Aabb {
        Aabb {
            min: Point3::new(to_m(self.min[0]), to_m(self.min[1]), to_m(self.min[2])),
            max: Point3::new(to_m(self.max[0]), to_m(self.max[1]), to_m(self.max[2])),
        }
    }

    /// True when the interiors overlap.
    pub fn overlaps(&self, o: &IBox) -> bool {
        (0..3).all(|i| self.min[i] < o.max[i] && o.min[i] < self.max[i])
    }

    /// True when `o` lies inside (or on) this box.
    pub fn contains_box(&self, o: &IBox) -> bool {
        (0..3).all(|i| self.min[i] <= o.min[i] && o.max[i] <= self.max[i])
    }

    /// True when the box has positive volume.
    pub fn is_solid(&self) -> bool {
        (0..3).all(|i| self.min[i] < self.max[i])
    }
}

/// What an element is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ElementKind {
    /// A column.
    Column,
    /// A beam.
    Beam,
    /// A wall (exterior or partition).
    Wall,
    /// A floor slab.
    Slab,
}

/// One element: a single box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElementBox {
    /// Element name (`c1`, `b2`, `w3`, `s1`).
    pub name: String,
    /// Kind of element.
    pub kind: ElementKind,
    /// Its box.
    pub bounds: IBox,
}

/// An opening box, cut from its host wall only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpeningBox {
    /// Opening id (`d1`, `win2`).
    pub id: String,
    /// Index of the host element in [`Building::elements`].
    pub host: usize,
    /// The cut box (the wall's full thickness).
    pub bounds: IBox,
}

/// A room: the clear box between the walls' inner faces, from the floor up to the column tops.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoomBox {
    /// Zone name (`z_in_1` south, `z_in_2` north).
    pub name: String,
    /// The room box.
    pub bounds: IBox,
}

/// A building of boxes, every coordinate derived from its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Building {
    /// The parameters it was made from.
    pub params: BuildingParams,
    /// Elements storey by storey, each in the order c1..c6, b1..b6, w1..w7, s1 (storey 2:
    /// c7..c12, b7..b12, w8..w14, s2).
    pub elements: Vec<ElementBox>,
    /// Openings whose host wall exists.
    pub openings: Vec<OpeningBox>,
    /// Rooms (interior zones).
    pub rooms: Vec<RoomBox>,
    /// The exterior zone boundary: the box of the exterior walls' outer faces, from the slab's
    /// bottom to the column tops (columns and slab edges stand 5 cm proud of it).
    pub envelope: IBox,
    /// The building's outer box: column outer faces, slab bottom to column tops.
    pub outline: IBox,
}

impl Building {
    /// Builds every box from the parameters.
    pub fn new(p: &BuildingParams) -> Building {
        let d = Dims::of(p);
        let elements = element_boxes(&d);
        let openings = opening_boxes(p, &elements, d.storeys);
        let rooms = room_boxes(&d);
        let Dims {
            x,
            y,
            h,
            g,
            te,
            t,
            storeys,
            ..
        } = d;
        let top = d.level(storeys - 1) + h;
        // The exterior walls' outer faces bound the envelope: their faces, recessed 5 cm behind
        // the columns, must test as exterior.
        let envelope = IBox::from_m([g - te, x - g + te], [g - te, y - g + te], [-t, top]);
        let outline = IBox::from_m([0.0, x], [0.0, y], [-t, top]);
        Building {
            params: p.clone(),
            elements,
            openings,
            rooms,
            envelope,
            outline,
        }
    }

    /// Index of the element with this name.
    pub fn element_index(&self, name: &str) -> Option<usize> {
        self.elements.iter().position(|e| e.name == name)
    }

    /// Problems with the building: overlapping elements, openings not inside their host wall or
    /// with less than 0.30 m of wall on either side. Empty for a sound building.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (i, a) in self.elements.iter().enumerate() {
            if !a.bounds.is_solid() {
                out.push(format!("{} has no volume", a.name));
            }
            for b in &self.elements[i + 1..] {
                if a.bounds.overlaps(&b.bounds) {
                    out.push(format!("{} overlaps {}", a.name, b.name));
                }
            }
        }
        let margin = to_um(0.30);
        for o in &self.openings {
            let w = self.elements[o.host].bounds;
            if !w.contains_box(&o.bounds) {
                out.push(format!("opening {} leaves its wall", o.id));
                continue;
            }
            let along = if w.max[0] - w.min[0] >= w.max[1] - w.min[1] {
                0
            } else {
                1
            };
            if o.bounds.min[along] - w.min[along] < margin
                || w.max[along] - o.bounds.max[along] < margin
            {
                out.push(format!(
                    "opening {} has less than 0.30 m of wall beside it",
                    o.id
                ));
            }
        }
        out
    }

    /// Net floor area of each room box (zone name, m²).
    pub fn room_areas(&self) -> Vec<(String, f64)> {
        self.rooms
            .iter()
            .map(|r| {
                let b = r.bounds;
                (
                    r.name.clone(),
                    to_m(b.max[0] - b.min[0]) * to_m(b.max[1] - b.min[1]),
                )
            })
            .collect()
    }
}

/// The measures every box is derived from, metres: outline, mid grid line, heights, half
/// thicknesses and the storey count.
#[derive(Clone, Copy)]
struct Dims {
    x: f64,
    y: f64,
    ym: f64,
    h: f64,
    hw: f64,
    /// Half the column size.
    c: f64,
    /// Where the grid lines sit in from the outline.
    g: f64,
    te: f64,
    tp: f64,
    bw: f64,
    /// Slab thickness.
    t: f64,
    storeys: usize,
}

impl Dims {
    fn of(p: &BuildingParams) -> Dims {
        let (x, y, ym, h, hw) = (
            p.length_x,
            p.length_y,
            p.grid_y_mid,
            p.height,
            p.wall_height,
        );
        let c = p.column_size / 2.0;
        let g = c; // grid lines sit half a column in from the outline
        let (te, tp, bw) = (
            p.ext_wall_thickness / 2.0,
            p.partition_thickness / 2.0,
            p.beam_width / 2.0,
        );
        let t = p.slab_thickness;
        let storeys = usize::from(p.storeys.max(1));
        Dims {
            x,
            y,
            ym,
            h,
            hw,
            c,
            g,
            te,
            tp,
            bw,
            t,
            storeys,
        }
    }

    /// The floor of storey `k`: it stands on its own slab, its columns start at the slab's top.
    fn level(&self, k: usize) -> f64 {
        k as f64 * (self.h + self.t)
    }
}

/// Columns, beams, walls and the slab of every storey, in the documented order.
fn element_boxes(d: &Dims) -> Vec<ElementBox> {
    let Dims {
        x,
        y,
        ym,
        h,
        hw,
        c,
        g,
        te,
        tp,
        bw,
        t,
        storeys,
    } = *d;
    let gx = [g, x - g];
    let gy = [g, ym, y - g];
    let mut elements = Vec::new();
    let mut push = |name: &str, kind, b: IBox| {
        elements.push(ElementBox {
            name: name.into(),
            kind,
            bounds: b,
        })
    };
    let cols = [
        (gx[0], gy[0]),
        (gx[1], gy[0]),
        (gx[1], gy[2]),
        (gx[0], gy[2]),
        (gx[0], gy[1]),
        (gx[1], gy[1]),
    ];
    // Wall runs between column faces: (axis along, grid coordinate across, start, end).
    let runs = [
        (0, gy[0], gx[0] + c, gx[1] - c),
        (0, gy[2], gx[0] + c, gx[1] - c),
        (1, gx[0], gy[0] + c, gy[1] - c),
        (1, gx[0], gy[1] + c, gy[2] - c),
        (1, gx[1], gy[0] + c, gy[1] - c),
        (1, gx[1], gy[1] + c, gy[2] - c),
    ];
    let run_box = |axis: usize, across: f64, half: f64, s: f64, e: f64, z: [f64; 2]| {
        if axis == 0 {
            IBox::from_m([s, e], [across - half, across + half], z)
        } else {
            IBox::from_m([across - half, across + half], [s, e], z)
        }
    };
    for k in 0..storeys {
        let z0 = d.level(k);
        for (i, &(cx, cy)) in cols.iter().enumerate() {
            let b = IBox::from_m([cx - c, cx + c], [cy - c, cy + c], [z0, z0 + h]);
            push(&format!("c{}", i + 1 + 6 * k), ElementKind::Column, b);
        }
        for (i, &(a, across, s, e)) in runs.iter().enumerate() {
            let b = run_box(a, across, bw, s, e, [z0 + hw, z0 + h]);
            push(&format!("b{}", i + 1 + 6 * k), ElementKind::Beam, b);
        }
        for (i, &(a, across, s, e)) in runs.iter().enumerate() {
            let b = run_box(a, across, te, s, e, [z0, z0 + hw]);
            push(&format!("w{}", i + 1 + 7 * k), ElementKind::Wall, b);
        }
        let b = run_box(0, gy[1], tp, gx[0] + c, gx[1] - c, [z0, z0 + hw]);
        push(&format!("w{}", 7 + 7 * k), ElementKind::Wall, b);
        let b = IBox::from_m([0.0, x], [0.0, y], [z0 - t, z0]);
        push(&format!("s{}", k + 1), ElementKind::Slab, b);
    }
    elements
}

/// The openings whose host wall exists, cut from their walls.
///
/// Upper storeys repeat the ground storey's openings in their own walls (`w8` is the `w1` of
/// storey 2), with the storey number appended to the id (`d1_2`).
fn opening_boxes(p: &BuildingParams, elements: &[ElementBox], storeys: usize) -> Vec<OpeningBox> {
    (0..storeys)
        .flat_map(|k| p.openings.iter().map(move |o| (k, o)))
        .filter_map(|(k, o)| {
            let n: usize = o.wall.strip_prefix('w')?.parse().ok()?;
            let wall = format!("w{}", n + 7 * k);
            let host = elements.iter().position(|e| e.name == wall)?;
            let w = elements[host].bounds;
            let along = if w.max[0] - w.min[0] >= w.max[1] - w.min[1] {
                0
            } else {
                1
            };
            let mut b = w;
            b.min[along] = w.min[along] + to_um(o.offset);
            b.max[along] = b.min[along] + to_um(o.width);
            b.min[2] = w.min[2] + to_um(o.sill);
            b.max[2] = b.min[2] + to_um(o.height);
            let id = if k == 0 {
                o.id.clone()
            } else {
                format!("{}_{}", o.id, k + 1)
            };
            Some(OpeningBox {
                id,
                host,
                bounds: b,
            })
        })
        .collect()
}

/// The two rooms of every storey, south then north of the partition.
fn room_boxes(d: &Dims) -> Vec<RoomBox> {
    let Dims {
        x,
        y,
        ym,
        h,
        g,
        te,
        tp,
        storeys,
        ..
    } = *d;
    (0..storeys)
        .flat_map(|k| {
            let z = [d.level(k), d.level(k) + h];
            [
                RoomBox {
                    name: format!("z_in_{}", 2 * k + 1),
                    bounds: IBox::from_m([g + te, x - g - te], [g + te, ym - tp], z),
                },
                RoomBox {
                    name: format!("z_in_{}", 2 * k + 2),
                    bounds: IBox::from_m([g + te, x - g - te], [ym + tp, y - g - te], z),
                },
            ]
        })
        .collect()
}
