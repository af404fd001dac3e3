//! Translation search on occupancy grids: an element's face samples, their score at a
//! translation, plan-grid and coarse-grid searches and coordinate descent.

use crate::design::Surface;
use crate::geom::{Point3, Vector3};
use crate::spatial::{quantise, Occupancy};

/// Samples of one element's surfaces: positions and quantised normals.
pub(super) fn element_samples(surfaces: &[&Surface], budget: usize) -> Vec<(Point3<f64>, [i8; 3])> {
    let area: f64 = surfaces.iter().map(|s| s.area).sum();
    if area.is_nan() || area <= 0.0 {
        return Vec::new();
    }
    // Every face gets a few samples: narrow faces are the ones that fix the element in plan.
    let spacing = (area / budget as f64).sqrt().clamp(0.02, 0.5);
    let mut out = Vec::new();
    for s in surfaces {
        let target = crate::register::sample_surfaces(std::slice::from_ref(*s), spacing);
        let target = if target.len() < 8 {
            crate::register::sample_surfaces(std::slice::from_ref(*s), spacing / 3.0)
        } else {
            target
        };
        let n = quantise(&s.frame.normal.into_inner());
        out.extend(target.points.into_iter().map(|p| (p, n)));
    }
    out
}

pub(super) fn score(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    t: &Vector3<f64>,
) -> usize {
    samples.iter().filter(|(p, n)| occ.hit(&(p + t), n)).count()
}

/// Greedy coordinate descent on the fine grid from `t`, steps `step` then `step / 2`.
pub(super) fn refine(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    mut t: Vector3<f64>,
    step: f64,
    reach: [f64; 3],
) -> (Vector3<f64>, usize) {
    let start = t;
    let mut best = score(occ, samples, &t);
    for h in [step, step / 2.0] {
        loop {
            let mut improved = false;
            for k in 0..3 {
                for sgn in [-1.0, 1.0] {
                    let mut c = t;
                    c[k] += sgn * h;
                    if (c[k] - start[k]).abs() > reach[k] {
                        continue;
                    }
                    let sc = score(occ, samples, &c);
                    if sc > best {
                        best = sc;
                        t = c;
                        improved = true;
                    }
                }
            }
            if !improved {
                break;
            }
        }
    }
    (t, best)
}

/// The best translation on a plan grid of `step` within `reach` (along x and y) of `centre`
/// (the one nearest `centre` among ties).
pub(super) fn grid_best(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    centre: Vector3<f64>,
    reach: [f64; 2],
    step: f64,
) -> Vector3<f64> {
    let n = reach.map(|r| (r / step).round() as i64);
    let offsets = (-n[0]..=n[0])
        .flat_map(|i| (-n[1]..=n[1]).map(move |j| Vector3::new(i as f64, j as f64, 0.0) * step));
    best_of(occ, samples, centre, offsets)
}

/// The best translation along axis `k` on a grid of `step` within `reach` of `centre` (the
/// one nearest `centre` among ties). The fine grid is flat more than a cell off a face, so a
/// descent started a coarse step above a slab that was built 13 cm lower never finds it:
/// the level is searched outright, as the plan is by [`grid_best`].
pub(super) fn line_best(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    centre: Vector3<f64>,
    k: usize,
    reach: f64,
    step: f64,
) -> Vector3<f64> {
    let n = (reach / step).round() as i64;
    let offsets = (-n..=n).map(|i| Vector3::ith(k, i as f64 * step));
    best_of(occ, samples, centre, offsets)
}

/// The best of `centre` moved by each of `offsets` (the one nearest `centre` among ties).
fn best_of(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    centre: Vector3<f64>,
    offsets: impl Iterator<Item = Vector3<f64>>,
) -> Vector3<f64> {
    let mut best = (score(occ, samples, &centre), centre);
    for d in offsets {
        let t = centre + d;
        let sc = score(occ, samples, &t);
        if sc > best.0 || (sc == best.0 && (t - centre).norm() < (best.1 - centre).norm()) {
            best = (sc, t);
        }
    }
    best.1
}

/// The best few translations on the coarse grid within `reach` (per axis) of the design
/// position (distinct by at least two steps).
pub(super) fn coarse_candidates(
    occ: &Occupancy,
    samples: &[(Point3<f64>, [i8; 3])],
    reach: [f64; 3],
) -> Vec<Vector3<f64>> {
    const STEP: f64 = 0.08;
    let n = reach.map(|r| (r / STEP).round() as i64);
    let mut scored: Vec<(usize, Vector3<f64>)> = Vec::new();
    for i in -n[0]..=n[0] {
        for j in -n[1]..=n[1] {
            for k in -n[2]..=n[2] {
                let t = Vector3::new(i as f64, j as f64, k as f64) * STEP;
                scored.push((score(occ, samples, &t), t));
            }
        }
    }
    scored.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.norm().total_cmp(&b.1.norm())));
    let mut out: Vec<Vector3<f64>> = Vec::new();
    for (_, t) in scored {
        if out.iter().all(|o| (o - t).amax() >= 2.0 * STEP - 1e-9) {
            out.push(t);
            if out.len() == 16 {
                break;
            }
        }
    }
    out
}
