//! Flatness by the DIN 18202 straightedge method, on the scan points assigned to a surface.
//!
//! A straightedge of length s rests on two points of the surface; the Stichmaß is the largest
//! gap between it and the surface in between. On a scan we take profiles along both measuring
//! axes (strips two cells wide), reduce each to the median height per cell (so that single noisy
//! points do not count as bumps), and for every measuring-point spacing s slide a chord between
//! two profile cells s apart, keeping the largest distance of an intermediate cell from it.
//! Noise still inflates a maximum over many cells, so the expanded uncertainty is 4σ of the cell
//! heights (σ from their second differences): a flatness limit counts as exceeded only beyond it.

use super::rules::interpolate;
use super::{judge_deviation, Verdict};
use crate::design::Surface;
use crate::geom::{median, robust_sigma, Point3};
use serde::Serialize;

/// Straightedge lengths of DIN 18202 Table 3, metres.
pub const SPACINGS_M: [f64; 5] = [0.1, 1.0, 4.0, 10.0, 15.0];
/// Profiles per axis, spread evenly across the surface.
const STRIPS: usize = 12;
/// Chord start positions per profile and spacing.
const STARTS: usize = 48;
/// Cells with fewer points than this are gaps in the profile.
const MIN_CELL_POINTS: usize = 1;
/// DIN 18202 measures flatness away from the edges (10 cm), where creases and neighbouring
/// elements would count as unevenness.
const EDGE_MARGIN_M: f64 = 0.10;
/// Profile cells are at least this many mean point spacings long, so that each cell's median
/// rests on several points.
const CELL_SPACINGS: f64 = 1.5;

/// The Stichmaß found at one measuring-point spacing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlatnessAt {
    /// Measuring-point spacing (straightedge length), metres.
    pub spacing_m: f64,
    /// Largest distance of the surface from the straightedge, metres.
    pub deviation_m: f64,
    /// The rule pack's limit at this spacing, metres (interpolated), when it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit_m: Option<f64>,
}

/// Flatness of one built surface.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlatnessReport {
    /// One entry per spacing that fits on the surface (the last may be the surface's length).
    pub at: Vec<FlatnessAt>,
    /// Noise of the profile cell heights (σ), metres.
    pub noise_m: f64,
    /// Expanded uncertainty of each Stichmaß, metres.
    pub uncertainty_m: f64,
    /// The flatness row judged against, when the pack has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub row: Option<String>,
    /// The flatness verdict (ISO 14253-1), when judged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub verdict: Option<Verdict>,
}

impl FlatnessReport {
    /// Judges every spacing against a `[spacing_m, limit_m]` row; the verdict is the worst.
    pub fn judge(&mut self, row_name: &str, row: &[[f64; 2]]) {
        let mut worst = Verdict::Ok;
        for a in &mut self.at {
            let Some(l) = interpolate(row, a.spacing_m) else {
                continue;
            };
            let l = crate::geom::r6(l);
            a.limit_m = Some(l);
            worst = worst.max(judge_deviation(&[l], a.deviation_m, self.uncertainty_m).verdict);
        }
        self.row = Some(row_name.to_string());
        self.verdict = Some(worst);
    }
}

/// Flatness of every surface from its assigned points (`None` where too few), in parallel.
pub fn flatness_all(
    surfaces: &[Surface],
    cloud: &crate::cloud::PointCloud,
    assigned: &[Vec<u32>],
    cell: f64,
) -> Vec<Option<FlatnessReport>> {
    use rayon::prelude::*;
    surfaces
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let pts = assigned.get(i).map(Vec::as_slice).unwrap_or_default();
            flatness(s, &cloud.positions, pts, cell)
        })
        .collect()
}

/// One profile: (position along the axis, median height) per occupied cell, ascending.
type Profile = Vec<(f64, f64)>;

/// Measures the flatness of `points` (design frame, indices into `positions`) on surface `s`
/// with profile cells of `cell` metres. None when too few points make a profile of 0.1 m.
pub fn flatness(
    s: &Surface,
    positions: &[Point3<f64>],
    points: &[u32],
    cell: f64,
) -> Option<FlatnessReport> {
    let pts: Vec<([f64; 2], f64)> = points
        .iter()
        .filter_map(|&i| positions.get(i as usize))
        .filter_map(|p| {
            let q = s.frame.to_2d(p);
            (crate::geom::boundary_distance(&s.rings, &q) >= EDGE_MARGIN_M)
                .then(|| ([q.x, q.y], s.frame.height(p)))
        })
        .collect();
    if pts.len() < 10 {
        return None;
    }
    let spacing = (s.area.max(0.0) / pts.len() as f64).sqrt();
    let cell = cell.max(CELL_SPACINGS * spacing).max(0.005);
    let profiles: Vec<Profile> = (0..2).flat_map(|a| profiles(&pts, a, cell)).collect();
    let longest = profiles
        .iter()
        .filter_map(|p| Some(p.last()?.0 - p.first()?.0))
        .fold(0.0, f64::max);
    // A straightedge needs cells between its supports to measure anything.
    let mut spacings: Vec<f64> = SPACINGS_M
        .iter()
        .copied()
        .filter(|&s| s <= longest && s >= 2.5 * cell)
        .collect();
    let clipped = spacings.last().is_none_or(|&l| longest > l + cell);
    if longest >= 2.5 * cell && clipped && longest < SPACINGS_M[4] {
        spacings.push(longest);
    }
    if spacings.is_empty() {
        return None;
    }
    let at = spacings
        .iter()
        .map(|&sp| FlatnessAt {
            spacing_m: crate::geom::r6(sp),
            deviation_m: crate::geom::r6(
                profiles
                    .iter()
                    .map(|p| stichmass(p, sp, cell))
                    .fold(0.0, f64::max),
            ),
            limit_m: None,
        })
        .collect();
    let noise = noise_sigma(&profiles, cell);
    Some(FlatnessReport {
        at,
        noise_m: crate::geom::r6(noise),
        uncertainty_m: crate::geom::r6(4.0 * noise),
        row: None,
        verdict: None,
    })
}

/// Profiles along axis `a`: strips across the other axis, each reduced to median cell heights.
fn profiles(pts: &[([f64; 2], f64)], a: usize, cell: f64) -> Vec<Profile> {
    let b = 1 - a;
    let (lo_a, hi_a) = range(pts.iter().map(|p| p.0[a]));
    let (lo_b, hi_b) = range(pts.iter().map(|p| p.0[b]));
    let n_cells = (((hi_a - lo_a) / cell).floor() as usize + 1).min(100_000);
    let strips = STRIPS.min(((hi_b - lo_b) / (2.0 * cell)).floor() as usize + 1);
    let pitch = (hi_b - lo_b) / strips as f64;
    let mut cells: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); n_cells]; strips];
    for (q, h) in pts {
        let k = (((q[b] - lo_b) / pitch.max(1e-12)).floor() as usize).min(strips - 1);
        let centre = lo_b + (k as f64 + 0.5) * pitch;
        if (q[b] - centre).abs() > cell && strips > 1 {
            continue;
        }
        let c = (((q[a] - lo_a) / cell).floor() as usize).min(n_cells - 1);
        if let Some(v) = cells.get_mut(k).and_then(|s| s.get_mut(c)) {
            v.push(*h);
        }
    }
    cells
        .into_iter()
        .map(|strip| {
            strip
                .into_iter()
                .enumerate()
                .filter(|(_, v)| v.len() >= MIN_CELL_POINTS)
                .map(|(i, mut v)| (lo_a + (i as f64 + 0.5) * cell, median(&mut v)))
                .collect::<Profile>()
        })
        .filter(|p| p.len() >= 3)
        .collect()
}

/// The largest distance of a profile cell from a chord between two cells `spacing` apart.
fn stichmass(p: &Profile, spacing: f64, cell: f64) -> f64 {
    let n = p.len();
    let stride = (n / STARTS).max(1);
    let mut worst = 0.0f64;
    for i in (0..n).step_by(stride) {
        let (x0, h0) = p[i];
        // The far support: the first cell at least `spacing` away, if it is not past a gap.
        let Some(j) = (i + 1..n).find(|&j| p[j].0 >= x0 + spacing - 0.5 * cell) else {
            break;
        };
        let (x1, h1) = p[j];
        if x1 > x0 + spacing + 1.5 * cell {
            continue;
        }
        for &(x, h) in &p[i + 1..j] {
            let t = (x - x0) / (x1 - x0);
            worst = worst.max((h - (h0 + t * (h1 - h0))).abs());
        }
    }
    worst
}

/// σ of the cell heights from second differences of adjacent cells (robust: MAD).
fn noise_sigma(profiles: &[Profile], cell: f64) -> f64 {
    let mut d2: Vec<f64> = profiles
        .iter()
        .flat_map(|p| {
            p.windows(3).filter_map(move |w| {
                let adjacent = (w[2].0 - w[0].0 - 2.0 * cell).abs() < 0.1 * cell;
                adjacent.then(|| (w[0].1 - 2.0 * w[1].1 + w[2].1).abs())
            })
        })
        .collect();
    if d2.is_empty() {
        return 0.0;
    }
    robust_sigma(&mut d2) / 6f64.sqrt()
}

fn range(it: impl Iterator<Item = f64>) -> (f64, f64) {
    it.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
        (lo.min(x), hi.max(x))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{PlaneFrame, Point2, UnitVector3, Vector3};
    use rand::{Rng, SeedableRng};

    fn wall(len: f64, height: f64) -> Surface {
        let frame = PlaneFrame::with_surface_axes(
            Point3::origin(),
            UnitVector3::new_normalize(Vector3::new(0.0, -1.0, 0.0)),
        );
        Surface {
            id: "w1:0".into(),
            element: 0,
            frame,
            rings: vec![vec![
                Point2::new(0.0, 0.0),
                Point2::new(len, 0.0),
                Point2::new(len, height),
                Point2::new(0.0, height),
            ]],
            centroid: frame.to_3d(&Point2::new(len / 2.0, height / 2.0)),
            area: len * height,
            extent: [[0.0, len], [0.0, height]],
            zone: None,
            zone_kind: None,
        }
    }

    /// A grid of points on the wall with height `f(u, v)` plus Gaussian-ish noise `sigma`.
    fn grid(s: &Surface, step: f64, sigma: f64, f: impl Fn(f64, f64) -> f64) -> Vec<Point3<f64>> {
        let mut rng = rand::rngs::SmallRng::seed_from_u64(7);
        let [[u0, u1], [v0, v1]] = s.extent;
        let mut out = Vec::new();
        let mut u = u0;
        while u <= u1 {
            let mut v = v0;
            while v <= v1 {
                // Sum of uniforms: close enough to a normal for a noise floor.
                let n: f64 = (0..4).map(|_| rng.random::<f64>() - 0.5).sum::<f64>() * sigma * 1.73;
                let p =
                    s.frame.to_3d(&Point2::new(u, v)) + s.frame.normal.into_inner() * (f(u, v) + n);
                out.push(p);
                v += step;
            }
            u += step;
        }
        out
    }

    fn run(s: &Surface, pts: &[Point3<f64>]) -> FlatnessReport {
        let idx: Vec<u32> = (0..pts.len() as u32).collect();
        flatness(s, pts, &idx, 0.02).unwrap()
    }

    #[test]
    fn flat_wall_reads_noise_only_and_passes_din_row5() {
        let s = wall(6.0, 3.0);
        let pts = grid(&s, 0.01, 0.0005, |_, _| 0.0);
        let mut r = run(&s, &pts);
        let sp: Vec<f64> = r.at.iter().map(|a| a.spacing_m).collect();
        assert_eq!(sp[..3], [0.1, 1.0, 4.0], "{sp:?}");
        // Clipped to the wall, less the 10 cm edge margins (cell centres: 5.78 m).
        assert!(
            sp.len() == 4 && (sp[3] - 5.78).abs() < 0.03,
            "clipped: {sp:?}"
        );
        for a in &r.at {
            assert!(a.deviation_m < 0.002, "{a:?}");
        }
        assert!(r.noise_m > 0.0 && r.noise_m < 0.0008, "{}", r.noise_m);
        let rules = super::super::Rules::preset("din18202").unwrap();
        let (name, row) = rules.flatness_row("w1", None, 0.0).unwrap();
        r.judge(name, row);
        assert_eq!(r.verdict, Some(Verdict::Ok));
        assert_eq!(r.at[1].limit_m, Some(0.010));
    }

    #[test]
    fn a_bulge_shows_at_the_spacing_that_spans_it() {
        // A 2 m wide, 25 mm high bump (cosine) in the middle of a 6 m wall: a 4 m straightedge
        // spanning it sees ~25 mm; a 0.1 m one sees almost nothing.
        let s = wall(6.0, 3.0);
        let bump = |u: f64, _v: f64| {
            let d = (u - 3.0).abs();
            if d < 1.0 {
                0.0125 * (1.0 + (std::f64::consts::PI * d).cos())
            } else {
                0.0
            }
        };
        let pts = grid(&s, 0.01, 0.0003, bump);
        let mut r = run(&s, &pts);
        let at = |sp: f64| r.at.iter().find(|a| a.spacing_m == sp).unwrap().deviation_m;
        assert!((at(4.0) - 0.025).abs() < 0.002, "4 m: {}", at(4.0));
        assert!(at(0.1) < 0.002, "0.1 m: {}", at(0.1));
        assert!(at(1.0) > 0.005, "1 m: {}", at(1.0));
        let rules = super::super::Rules::preset("din18202").unwrap();
        let (name, row) = rules.flatness_row("w1", None, 0.0).unwrap();
        r.judge(name, row);
        // Row 5 allows 15 mm at 4 m: 25 mm is beyond it by far more than the uncertainty.
        assert_eq!(r.verdict, Some(Verdict::OutOfLimits));
    }

    #[test]
    fn too_few_points_is_none() {
        let s = wall(1.0, 1.0);
        let pts = vec![Point3::new(0.0, 0.0, 0.0); 5];
        assert!(flatness(&s, &pts, &[0, 1, 2, 3, 4], 0.02).is_none());
    }
}
