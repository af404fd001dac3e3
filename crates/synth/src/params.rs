//! Parameters of a generated building: the thesis building and its as-built variants.
//!
//! Every box of the building derives from these numbers (see [`super::building`]); an as-built
//! variant changes parameters, never a mesh.

use serde::{Deserialize, Serialize};

/// An opening (door or window) cut through the full thickness of one wall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpeningParams {
    /// Stable opening id (`d1`, `win2`); a moved opening keeps its id.
    pub id: String,
    /// Name of the host wall (`w1`..`w7`).
    pub wall: String,
    /// Distance from the wall's start (its low end along its length axis) to the opening's edge.
    pub offset: f64,
    /// Width along the wall, m.
    pub width: f64,
    /// Height of the opening's bottom above the wall's bottom (0 for a door), m.
    pub sill: f64,
    /// Clear height, m.
    pub height: f64,
}

/// The dimensions of a two-room building of columns, beams, walls and a floor slab.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BuildingParams {
    /// Outside length along X (column outer faces), m.
    pub length_x: f64,
    /// Outside length along Y, m.
    pub length_y: f64,
    /// Y of the middle grid line (partition wall and columns c5, c6), m.
    pub grid_y_mid: f64,
    /// Column height = top of the beams, m.
    pub height: f64,
    /// Wall height = underside of the beams, m.
    pub wall_height: f64,
    /// Column section side, m.
    pub column_size: f64,
    /// Exterior wall thickness (centred on the grid line), m.
    pub ext_wall_thickness: f64,
    /// Partition wall thickness (centred on the middle grid line), m.
    pub partition_thickness: f64,
    /// Beam width (centred on the grid line), m.
    pub beam_width: f64,
    /// Floor slab thickness (below z = 0), m.
    pub slab_thickness: f64,
    /// Doors and windows (of the ground storey; every upper storey repeats them).
    pub openings: Vec<OpeningParams>,
    /// Storeys stacked one on the other, each on its own floor slab (1 for the thesis).
    #[serde(default = "one")]
    pub storeys: u8,
}

fn one() -> u8 {
    1
}

fn opening(id: &str, wall: &str, offset: f64, width: f64, sill: f64, height: f64) -> OpeningParams {
    OpeningParams {
        id: id.into(),
        wall: wall.into(),
        offset,
        width,
        sill,
        height,
    }
}

impl BuildingParams {
    /// The 2015 thesis building: 5.50 × 7.00 m, two rooms, 6 columns, 6 beams, 7 walls, 1 slab.
    ///
    /// Openings (offsets from the wall's low end; walls start at a column face):
    /// - `d1` door 0.90 × 2.10 in the south wall w1, x 1.30..2.20;
    /// - `win1` window 1.20 × 1.20, sill 0.90, in the north wall w2, x 2.10..3.30;
    /// - `win2` window in the east wall of room 1 (w5), y 1.10..2.30;
    /// - `win3` window in the west wall of room 2 (w4), y 4.47..5.67;
    /// - `d2` door 0.80 × 2.10 in the partition w7, x 0.90..1.70.
    pub fn thesis() -> Self {
        BuildingParams {
            length_x: 5.50,
            length_y: 7.00,
            grid_y_mid: 3.32,
            height: 3.00,
            wall_height: 2.60,
            column_size: 0.30,
            ext_wall_thickness: 0.20,
            partition_thickness: 0.15,
            beam_width: 0.30,
            slab_thickness: 0.20,
            openings: vec![
                opening("d1", "w1", 1.00, 0.90, 0.0, 2.10),
                opening("win1", "w2", 1.80, 1.20, 0.90, 1.20),
                opening("win2", "w5", 0.80, 1.20, 0.90, 1.20),
                opening("win3", "w4", 1.00, 1.20, 0.90, 1.20),
                opening("d2", "w7", 0.60, 0.80, 0.0, 2.10),
            ],
            storeys: 1,
        }
    }

    /// As-built variant `k` of the thesis building (k = 0: the design itself; k > 4 is 4).
    ///
    /// 1. X +6 cm (walls along X 4.90 → 4.96 m, 1.2 %): within limits;
    /// 2. X +6 cm and Y +4 cm (added to room 2): within limits;
    /// 3. case 2 plus walls and columns 15 cm higher (15 cm and > 2 %): out of limits;
    /// 4. X +55 cm, partition moved +0.30 m in Y, window `win1` moved +0.60 m along its wall,
    ///    door `d1` missing (walled up): out of limits, reveals of `d1` vanish.
    pub fn thesis_variant(k: u8) -> Self {
        Self::thesis().variant(k)
    }

    /// A second plan for checking that the method is not tuned to the thesis building:
    /// 7.20 × 5.40 m, a partition at 2.40 m, 3.20 m storey, thicker walls and columns, and its
    /// openings elsewhere (same ids, so [`BuildingParams::variant`] applies to it).
    pub fn other_plan() -> Self {
        BuildingParams {
            length_x: 7.20,
            length_y: 5.40,
            grid_y_mid: 2.40,
            height: 3.20,
            wall_height: 2.80,
            column_size: 0.35,
            ext_wall_thickness: 0.25,
            partition_thickness: 0.12,
            beam_width: 0.35,
            slab_thickness: 0.25,
            openings: vec![
                opening("d1", "w1", 2.20, 1.00, 0.0, 2.10),
                opening("win1", "w2", 0.80, 1.50, 1.00, 1.30),
                opening("win2", "w5", 0.50, 0.90, 0.90, 1.20),
                opening("win3", "w4", 0.90, 1.00, 0.90, 1.20),
                opening("d2", "w7", 3.00, 0.90, 0.0, 2.10),
            ],
            storeys: 1,
        }
    }

    /// The same plan with `n` storeys (each storey's floor slab sits on the columns below).
    pub fn with_storeys(mut self, n: u8) -> Self {
        self.storeys = n.max(1);
        self
    }

    /// The as-built variant `k` of any plan, with the changes of [`BuildingParams::thesis_variant`].
    pub fn variant(&self, k: u8) -> Self {
        let mut p = self.clone();
        match k {
            0 => {}
            1 => p.length_x += 0.06,
            2 => {
                p.length_x += 0.06;
                p.length_y += 0.04;
            }
            3 => {
                p.length_x += 0.06;
                p.length_y += 0.04;
                p.height += 0.15;
                p.wall_height += 0.15;
            }
            _ => {
                p.length_x += 0.55;
                p.grid_y_mid += 0.30;
                p.openings.retain(|o| o.id != "d1");
                for o in p.openings.iter_mut().filter(|o| o.id == "win1") {
                    o.offset += 0.60;
                }
            }
        }
        p
    }
}
