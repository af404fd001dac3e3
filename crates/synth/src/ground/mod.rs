//! The proving ground: random buildings, built with one random change of a known kind, scanned
//! by the ray caster of `plumb simulate` from random stations, checked by plumb's pipeline, and
//! scored side by side against the exact truth. A change to the check lands when the rates over
//! the whole ground improve, never for one seed.
//!
//! A case is a pure function of its seed: the plan, the change, the stations, the furniture,
//! the scan and the pose all come from one random stream.

pub mod change;
pub mod plan;
pub mod scan;
pub mod score;

pub use change::{Change, ChangeKind};
pub use plan::Plan;
pub use score::{score, CaseScore, Rates, Table};

use crate::grid::design_mesh;
use crate::pose::Pose;
use crate::simulate::SimOptions;
use crate::truth::Truth;
use plumb::check::{check, CheckOptions, CheckOutcome};
use plumb::error::{Error, Result};
use plumb::geom::{iso_to_rows, Point3, Vector3};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

/// One case of the ground, ready to check.
#[derive(Debug, Clone)]
pub struct GroundCase {
    /// Its seed.
    pub seed: u64,
    /// The plan as designed.
    pub plan: Plan,
    /// What was built.
    pub change: Change,
    /// The truth, with the seen share of each surface and the scan's pose.
    pub truth: Truth,
    /// The design OBJ.
    pub design: PathBuf,
    /// The scan.
    pub scan: PathBuf,
    /// Points in the scan, and stations.
    pub points: [usize; 2],
}

/// The change kind of case `seed`: the kinds in turn, so that every run of N cases holds each
/// kind N/10 times.
pub fn kind_of(seed: u64) -> ChangeKind {
    ChangeKind::ALL[(seed % ChangeKind::ALL.len() as u64) as usize]
}

/// Everything random about a case, drawn from its seed before anything is scanned.
#[derive(Debug, Clone)]
pub struct CaseDraw {
    /// The plan as designed.
    pub plan: Plan,
    /// What was built.
    pub change: Change,
    /// The stations, planned on the design.
    pub stations: Vec<crate::simulate::Station>,
    /// Furniture boxes in the rooms.
    pub furniture: Vec<plumb::geom::Aabb>,
    /// How the stations scan.
    pub scan: SimOptions,
    /// Where the scanner's frame stands.
    pub pose: Pose,
    /// The scan's file extension (`las`, `laz`, `ply`).
    pub format: &'static str,
}

/// Draws case `seed`: a plan that takes a change of [`kind_of`]`(seed)`, the change, the
/// survey and the pose.
pub fn draw_case(seed: u64) -> Result<CaseDraw> {
    let mut rng = SmallRng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5EED);
    let kind = kind_of(seed);
    // A plan may offer nothing to change that way (no opening, no free column): draw again.
    let (plan, change) = (0..50)
        .find_map(|_| {
            let plan = Plan::random(&mut rng);
            let change = change::apply(&plan, kind, &mut rng)?;
            Some((plan, change))
        })
        .ok_or_else(|| Error::Usage(format!("seed {seed}: no plan takes a {kind:?} change")))?;
    let design = plan.building();
    let stations = scan::stations(&design, &mut rng);
    let furniture = scan::furniture(&design, &stations, &mut rng);
    let scan = SimOptions {
        step_deg: rng.random_range(0.25..0.35),
        range_noise_m: rng.random_range(0.002..0.005),
        outlier_fraction: rng.random_range(0.002..0.01),
        ground: false,
        seed,
        ..SimOptions::default()
    };
    let pose = Pose {
        yaw_deg: rng.random_range(0.0..360.0),
        tilt_deg: rng.random_range(0.0..0.3),
        tilt_axis_deg: rng.random_range(0.0..360.0),
        translation: if rng.random_bool(0.3) {
            Vector3::new(452_000.5, 5_410_000.25, 80.0)
        } else {
            Vector3::new(
                rng.random_range(-20.0..20.0),
                rng.random_range(-20.0..20.0),
                rng.random_range(-2.0..2.0),
            )
        },
    };
    let format = match rng.random_range(0..10) {
        0..=5 => "las",
        6 | 7 => "laz",
        _ => "ply",
    };
    Ok(CaseDraw {
        plan,
        change,
        stations,
        furniture,
        scan,
        pose,
        format,
    })
}

/// Generates case `seed`, scans it and writes its design and scan into `dir`.
pub fn make_case(seed: u64, dir: &Path) -> Result<GroundCase> {
    let d = draw_case(seed)?;
    let design = d.plan.building();
    let truth = Truth::new(&format!("ground_{seed}"), &design, &d.change.built);
    let scene = scan::scene(&d.change.built, &d.furniture);
    let sim = crate::simulate::simulate(&scene, &d.stations, &d.scan);
    let mut truth = scan::with_seen(truth, &d.change.built, &sim);
    truth.scan_to_design = Some(iso_to_rows(&d.pose.scan_to_design()));
    let to_scan = d.pose.design_to_scan();
    let pts: Vec<Point3<f64>> = sim.positions.iter().map(|p| to_scan * p).collect();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let design_path = dir.join("design.obj");
    plumb::write::write_obj(&design_path, &design_mesh(&design))?;
    let scan_path = dir.join(format!("scan.{}", d.format));
    match d.format {
        "ply" => plumb::write::write_ply_points(&scan_path, &pts, &Default::default())?,
        f => plumb::write::write_las(&scan_path, &pts, None, f == "laz")?,
    }
    Ok(GroundCase {
        seed,
        plan: d.plan,
        change: d.change,
        truth,
        design: design_path,
        scan: scan_path,
        points: [pts.len(), d.stations.len()],
    })
}

/// Checks a case the way `plumb check` does, with the defaults.
pub fn check_case(case: &GroundCase) -> Result<CheckOutcome> {
    let opts = CheckOptions::new(&case.design, &case.scan);
    check(&opts, &plumb::progress::Silent)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::Station;

    #[test]
    fn a_case_is_a_function_of_its_seed_and_every_kind_is_drawn() {
        let mut kinds = std::collections::BTreeSet::new();
        for seed in 0..40 {
            let (a, b) = (draw_case(seed).unwrap(), draw_case(seed).unwrap());
            assert_eq!(a.plan, b.plan);
            assert_eq!(a.change.what, b.change.what);
            assert_eq!(a.change.built, b.change.built);
            assert_eq!(a.stations, b.stations);
            assert_eq!(a.change.kind, kind_of(seed));
            assert!(a.change.built.problems().is_empty(), "seed {seed}");
            // The exact build is the design; every other kind changes it (an opening moved
            // changes a box, a missing element the count).
            let design = a.plan.building();
            assert_eq!(
                a.change.kind == ChangeKind::Exact,
                design == a.change.built,
                "seed {seed}"
            );
            kinds.insert(a.change.kind);
        }
        assert_eq!(kinds.len(), ChangeKind::ALL.len());
    }

    #[test]
    fn the_seen_share_comes_from_the_returns_on_each_built_face() {
        let d = draw_case(1).unwrap();
        let built = &d.change.built;
        let design = d.plan.building();
        let truth = Truth::new("t", &design, built);
        // One station 3 m south of the outline's middle, rays 2.6 cm apart there: the south faces are
        // seen, nothing that faces north is.
        let out = built.outline.aabb();
        let st = Station {
            name: "south".into(),
            position: Point3::new(out.center().x, out.min.y - 3.0, out.min.z + 1.5),
        };
        let opts = SimOptions {
            step_deg: 0.5,
            ground: false,
            outlier_fraction: 0.0,
            ..SimOptions::default()
        };
        let sim = crate::simulate::simulate(&scan::scene(built, &[]), &[st], &opts);
        let t = scan::with_seen(truth, built, &sim);
        let north = t.surfaces.iter().filter(|s| s.normal[1] > 0.9);
        assert!(north.clone().count() > 0);
        assert!(north.into_iter().all(|s| s.visible_fraction == 0.0));
        let best = t
            .surfaces
            .iter()
            .map(|s| s.visible_fraction)
            .fold(0.0, f64::max);
        assert!(best > 0.5 && best <= 1.0, "{best}");
    }
}
