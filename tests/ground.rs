//! Seeds of the proving ground (`plumb_synth::ground`, `cargo run --release --example ground`)
//! that once failed, checked with the defaults. Heavy (a few million points each): run with
//! `cargo test --release --test ground -- --ignored`.

use plumb_synth::ground::{check_case, make_case, score, GroundCase};

/// Makes case `seed` and checks it as `plumb check` does, with the defaults.
fn checked(seed: u64) -> (GroundCase, plumb::report::Report, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let case = make_case(seed, dir.path()).unwrap();
    let report = check_case(&case).unwrap().report;
    (case, report, dir)
}

/// Storeys built alike correlate a storey off as well as in place, and the ground round the
/// building pairs with a ceiling or a roof: seeds 0 and 10 (built exactly, 3 and 2 storeys)
/// registered 3.64 m and 3.64 m high (10 also turned 180°), seed 11 (a bay 3.9 cm longer)
/// 3.19 m high, seed 13 (one storey, a roof, built 15 cm lower) 3.03 m high.
#[test]
#[ignore = "heavy: seven scans of a few million points; run with --release -- --ignored"]
fn registration_holds_on_storeys_built_alike_and_under_a_roof() {
    // Seeds 4, 73 and 83 (storeys built 5-7 cm lower) then still registered a storey high
    // (3.07-3.68 m): the right vertical offset was only the sixth plane-correlation peak.
    let seeds = [
        (0, 0.005),
        (10, 0.005),
        (11, 0.05),
        (13, 0.2),
        (4, 0.1),
        (73, 0.1),
        (83, 0.1),
    ];
    for (seed, max_m) in seeds {
        let (case, report, _dir) = checked(seed);
        let s = score(&report, &case.truth);
        let [rot, shift] = s.registration;
        assert!(
            rot < 0.05 && shift < max_m,
            "seed {seed} ({}): registration off by {rot:.4}° and {shift:.3} m",
            case.change.what
        );
    }
}

/// Elements that did not move stay where designed: seed 7 (3 storeys and an extra partition)
/// raised every beam that sits on a wider wall by its own depth (the slab's underside over the
/// wall's top strip passed for a raised floor): 21 false alarms. Seed 9 (an opening 7.8 cm
/// narrower) slid a corner column 0.38 m onto its neighbours' faces: 5 false alarms.
#[test]
#[ignore = "heavy: two scans of a few million points; run with --release -- --ignored"]
fn elements_that_did_not_move_stay_where_designed() {
    for seed in [7, 9] {
        let (case, report, _dir) = checked(seed);
        for s in &report.surfaces {
            let shift = s.element_shift_m.unwrap_or_default();
            let norm = shift.iter().map(|c| c * c).sum::<f64>().sqrt();
            assert!(
                norm < 0.12,
                "seed {seed} ({}): {} located {shift:?} m from its design",
                case.change.what,
                s.design.element
            );
        }
        if seed == 7 {
            let right = score(&report, &case.truth).verdict_right;
            assert!(right, "seed 7: {:?}", report.summary.verdict);
        }
    }
}

/// Points shared out at a seam the scan cannot see are no edge: seed 63 (every storey 17.6 cm
/// taller, beams 5 mm proud of the walls below them) measured 29 beam faces from the design
/// seam, where matching split their points from the wall's, up to their raised tops: 18 cm
/// too deep, 32 false alarms in all.
#[test]
#[ignore = "heavy: a scan of four million points; run with --release -- --ignored"]
fn points_shared_out_at_an_unseen_seam_make_no_edge() {
    let (case, report, _dir) = checked(63);
    let s = score(&report, &case.truth);
    assert!(
        s.false_out.len() <= 3,
        "seed 63 ({}): {} false alarms: {:?}",
        case.change.what,
        s.false_out.len(),
        s.false_out
    );
}
