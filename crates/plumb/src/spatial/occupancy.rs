//! A sparse occupancy grid of a cloud with the directions of its normals, and the one question
//! it answers for several stages: which side of a scanned sheet is open space.

use super::CellGrid;
use crate::cloud::PointCloud;
use crate::geom::{is_level, Point3, Vector3};

/// Per cell, the distinct directions of its points' normals (sign-folded: PCA normals have
/// none), so that a probe counts only on a face parallel to the one it looks for.
pub(crate) struct Occupancy {
    cells: CellGrid<3, Vec<[i8; 3]>>,
}

impl Occupancy {
    /// The grid of `cloud` with cubic cells of edge `cell`, m.
    pub(crate) fn new(cloud: &PointCloud, cell: f64) -> Self {
        Self::of_points(&cloud.positions, &cloud.normals, cell)
    }

    /// The grid of points with their normals (ignored unless there is one per point).
    pub(crate) fn of_points(
        positions: &[Point3<f64>],
        normals: &[Vector3<f64>],
        cell: f64,
    ) -> Self {
        let mut cells: CellGrid<3, Vec<[i8; 3]>> = CellGrid::new(cell);
        let have_normals = normals.len() == positions.len();
        for (i, p) in positions.iter().enumerate() {
            let q = if have_normals {
                quantise(&normals[i])
            } else {
                [0, 0, 0]
            };
            let list = cells.at(cells.key(p.coords.into()));
            if list.len() < 6 && !list.iter().any(|o| folded_cos(o, &q) > 0.97) {
                list.push(q);
            }
        }
        Occupancy { cells }
    }

    /// Cell edge, m.
    pub(crate) fn cell(&self) -> f64 {
        self.cells.cell()
    }

    /// True when the cell of `p` holds a point on a face parallel to `n` (within 25°), or a
    /// point without a normal.
    pub(crate) fn hit(&self, p: &Point3<f64>, n: &[i8; 3]) -> bool {
        self.cells
            .get(&self.cells.key(p.coords.into()))
            .is_some_and(|list| {
                list.iter()
                    .any(|o| *o == [0, 0, 0] || folded_cos(o, n) >= 0.9)
            })
    }

    /// Distance along `dir` from `p` to the first parallel sheet, searched from twice the cell
    /// (beyond the sheet `p` lies on) to `reach`, in half-cell steps.
    fn first_sheet(
        &self,
        p: &Point3<f64>,
        dir: &Vector3<f64>,
        q: &[i8; 3],
        reach: f64,
    ) -> Option<f64> {
        let step = self.cell() / 2.0;
        let mut t = 2.0 * self.cell();
        while t <= reach {
            if self.hit(&(p + dir * t), q) {
                return Some(t);
            }
            t += step;
        }
        None
    }

    /// Which side of the horizontal sheet through `points` (unit normal `n`) is open: `Some(1.0)` along
    /// `n`, `Some(-1.0)` against it, `None` when the evidence does not say.
    ///
    /// A face of a built element has the element's other face a thickness (≤ `reach`) behind
    /// it and open space in front, where the scanner stood. Most probes must find a parallel
    /// sheet on one side and almost none on the other: a floor with a table above it, or a
    /// face whose element's far side was never scanned, stays unknown.
    ///
    /// Only horizontal sheets are judged. Two walls can face each other across a gap narrower
    /// than `reach` (a wall built into the space before another element) and look like the
    /// faces of one thick wall; a scanner that stands on floors with headroom never sees into
    /// a horizontal gap that thin, so a floor and a ceiling that close are one slab's faces.
    pub(crate) fn open_side(
        &self,
        points: &[Point3<f64>],
        n: &Vector3<f64>,
        reach: f64,
    ) -> Option<f64> {
        if points.is_empty() || !is_level(n) {
            return None;
        }
        let q = quantise(n);
        let (mut ahead, mut behind) = (0usize, 0usize);
        for p in points {
            ahead += self.first_sheet(p, n, &q, reach).is_some() as usize;
            behind += self.first_sheet(p, &-n, &q, reach).is_some() as usize;
        }
        let k = points.len() as f64;
        let (a, b) = (ahead as f64 / k, behind as f64 / k);
        if b >= 0.6 && a <= 0.1 {
            Some(1.0)
        } else if a >= 0.6 && b <= 0.1 {
            Some(-1.0)
        } else {
            None
        }
    }
}

/// A direction as three signed bytes (the zero vector for no direction).
pub(crate) fn quantise(n: &Vector3<f64>) -> [i8; 3] {
    let l = n.norm();
    if l.is_nan() || l <= 0.0 {
        return [0, 0, 0];
    }
    let m = n / l * 127.0;
    [m.x.round() as i8, m.y.round() as i8, m.z.round() as i8]
}

/// |cos| of the angle between two quantised directions.
fn folded_cos(a: &[i8; 3], b: &[i8; 3]) -> f64 {
    let d: i32 = (0..3).map(|k| a[k] as i32 * b[k] as i32).sum();
    let na: i32 = a.iter().map(|&x| x as i32 * x as i32).sum();
    let nb: i32 = b.iter().map(|&x| x as i32 * x as i32).sum();
    if na == 0 || nb == 0 {
        return 0.0;
    }
    (d as f64).abs() / ((na as f64) * (nb as f64)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square sheet at height `z`, normals up, on a 2 cm grid.
    fn sheet(z: f64, out: &mut PointCloud) {
        for i in 0..50 {
            for j in 0..50 {
                out.positions
                    .push(Point3::new(i as f64 * 0.02, j as f64 * 0.02, z));
                out.normals.push(Vector3::z());
            }
        }
    }

    #[test]
    fn a_slab_seen_from_both_sides_faces_out_on_both() {
        let mut c = PointCloud::default();
        sheet(3.0, &mut c); // ceiling of the storey below
        sheet(3.2, &mut c); // floor of the storey above
        sheet(0.0, &mut c); // floor below, far
        let occ = Occupancy::new(&c, 0.04);
        let probe = |z: f64| -> Vec<Point3<f64>> {
            (0..20)
                .map(|i| Point3::new(0.1 + i as f64 * 0.04, 0.5, z))
                .collect()
        };
        let up = Vector3::z();
        assert_eq!(occ.open_side(&probe(3.2), &up, 0.6), Some(1.0));
        assert_eq!(occ.open_side(&probe(3.0), &up, 0.6), Some(-1.0));
        // The ground floor has nothing within reach on either side.
        assert_eq!(occ.open_side(&probe(0.0), &up, 0.6), None);
    }

    #[test]
    fn walls_facing_across_a_narrow_gap_are_not_judged() {
        let mut c = PointCloud::default();
        for x in [3.3, 3.6] {
            for j in 0..50 {
                for k in 0..50 {
                    c.positions
                        .push(Point3::new(x, j as f64 * 0.02, k as f64 * 0.02));
                    c.normals.push(Vector3::x());
                }
            }
        }
        let occ = Occupancy::new(&c, 0.04);
        let probe: Vec<Point3<f64>> = (0..20)
            .map(|i| Point3::new(3.6, 0.1 + i as f64 * 0.04, 0.5))
            .collect();
        assert_eq!(occ.open_side(&probe, &Vector3::x(), 0.6), None);
    }

    #[test]
    fn a_perpendicular_face_is_no_sheet() {
        let mut c = PointCloud::default();
        sheet(0.0, &mut c);
        // A wall rising from the floor, normals along x.
        for j in 0..50 {
            for k in 0..50 {
                c.positions
                    .push(Point3::new(0.5, j as f64 * 0.02, k as f64 * 0.02));
                c.normals.push(Vector3::x());
            }
        }
        let occ = Occupancy::new(&c, 0.04);
        let probe: Vec<Point3<f64>> = (0..20)
            .map(|i| Point3::new(0.5, 0.1 + i as f64 * 0.04, 0.0))
            .collect();
        assert_eq!(occ.open_side(&probe, &Vector3::z(), 0.6), None);
    }
}
