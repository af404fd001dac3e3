//! The packs' tables and bands, TOML round trips and the line a bad rule file names.

use super::*;

fn mm(x: f64) -> f64 {
    (x * 1000.0 * 1e6).round() / 1e6
}

#[test]
fn din18202_table1_by_nominal_size() {
    let r = Rules::preset("din18202").unwrap();
    // (kind, design length m) -> limit mm, DIN 18202:2019 Table 1.
    let table = [
        (SideKind::Plan, 0.8, 10.0),
        (SideKind::Plan, 1.0, 10.0), // "bis 1" includes 1 m
        (SideKind::Plan, 2.5, 12.0),
        (SideKind::Plan, 5.5, 16.0),
        (SideKind::Plan, 7.0, 20.0),
        (SideKind::Plan, 20.0, 24.0),
        (SideKind::Plan, 31.0, 30.0),
        (SideKind::Elevation, 3.0, 16.0),
        (SideKind::Elevation, 3.2, 16.0),
        (SideKind::Elevation, 16.0, 30.0),
        (SideKind::ClearPlan, 4.0, 20.0),
        (SideKind::ClearPlan, 40.0, 30.0), // "—" above 30 m: last value
        (SideKind::ClearElevation, 2.8, 20.0),
        (SideKind::ClearElevation, 10.0, 30.0),
        (SideKind::Opening, 0.9, 10.0),
        (SideKind::Opening, 2.1, 12.0),
        (SideKind::Opening, 4.0, 16.0),
    ];
    for (k, d, want) in table {
        let l = r.side_limits("w1", None, k, d);
        assert_eq!(l.len(), 1, "{k:?} {d}");
        assert_eq!(mm(l[0]), want, "{k:?} {d} m");
    }
    let finished = &DIN18202_TABLE1_MM[5].1;
    assert_eq!(finished[..3], [Some(8.), Some(10.), Some(12.)]);
}

#[test]
fn din18202_table3_flatness_interpolates() {
    let r = Rules::preset("din18202").unwrap();
    let (name, wall) = r.flatness_row("w1", None, 0.0).unwrap();
    assert_eq!(name, "5_unfinished_walls_soffits");
    // Published points of row 5: 5/10/15/25/30 mm at 0.1/1/4/10/15 m.
    for (s, want) in [
        (0.1, 5.0),
        (1.0, 10.0),
        (4.0, 15.0),
        (10.0, 25.0),
        (15.0, 30.0),
    ] {
        assert_eq!(mm(interpolate(wall, s).unwrap()), want);
    }
    // Linear between points: 2.5 m on row 5 is 10 + 1.5/3 * 5 = 12.5 mm; 7 m is 20 mm.
    assert_eq!(mm(interpolate(wall, 2.5).unwrap()), 12.5);
    assert_eq!(mm(interpolate(wall, 7.0).unwrap()), 20.0);
    assert_eq!(mm(interpolate(wall, 20.0).unwrap()), 30.0);
    let (fname, floor) = r.flatness_row("s1", None, 1.0).unwrap();
    assert_eq!(fname, "1_unfinished_slab_tops");
    assert_eq!(mm(interpolate(floor, 1.0).unwrap()), 15.0);
    let f = r.flatness.as_ref().unwrap();
    let row6 = &f.rows["6_finished_walls_soffits"];
    assert_eq!(
        row6.iter().map(|r| mm(r[1])).collect::<Vec<_>>(),
        [3., 5., 10., 20., 25.]
    );
    let row3 = &f.rows["3_finished_floors"];
    assert_eq!(mm(interpolate(row3, 2.5).unwrap()), 7.0);
}

#[test]
fn usibd_bands() {
    let r = Rules::preset("usibd-loa").unwrap();
    assert_eq!(
        r.side_limits("c1", None, SideKind::Elevation, 3.0),
        vec![0.015]
    );
    for (name, want) in [
        ("usibd-loa20", 0.050),
        ("usibd-loa30", 0.015),
        ("usibd-loa40", 0.005),
        ("usibd-loa50", 0.001),
    ] {
        let r = Rules::preset(name).unwrap();
        assert_eq!(
            r.side_limits("x", None, SideKind::Plan, 7.0),
            vec![want],
            "{name}"
        );
    }
    // LOA10 has no upper bound: not a usable limit.
    assert!(Rules::preset("usibd-loa10").is_none());
    // Bands are contiguous.
    for w in USIBD_LOA_MM.windows(2) {
        assert_eq!(w[0].1, w[1].2);
    }
}

#[test]
fn greek_nok_is_abs_and_rel() {
    let r = Rules::greek_nok();
    assert_eq!(
        r.side_limits("x", None, SideKind::Opening, 3.0),
        vec![0.10, 0.06]
    );
    assert_eq!(r.uniform_abs_rel(), (Some(0.10), Some(2.0)));
    assert_eq!(
        Rules::preset("din18202").unwrap().uniform_abs_rel(),
        (None, None)
    );
    assert!(r.flatness_row("x", None, 0.0).is_none());
}

#[test]
fn every_pack_round_trips_through_toml() {
    for name in Rules::preset_names() {
        let r = Rules::preset(name).unwrap();
        let text = r.to_toml();
        let back = Rules::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e:?}\n{text}"));
        assert_eq!(back, r, "{name}");
    }
}

#[test]
fn toml_rules_per_element_pattern() {
    let text = r#"
name = "site"
[limits]
plan = { abs_m = 0.02 }
elevation = { rel_pct = 1.0 }
[[rule]]
match = "c*"
plan = { table = [[1.0, 0.005], [inf, 0.008]] }
[[rule]]
match = "IfcSlab"
elevation = { abs_m = 0.01, rel_pct = 0.5 }
"#;
    let r = Rules::from_toml(text).unwrap();
    assert_eq!(r.side_limits("c12", None, SideKind::Plan, 0.4), vec![0.005]);
    assert_eq!(r.side_limits("C12", None, SideKind::Plan, 4.0), vec![0.008]);
    // The column rule has no elevation: the pack's applies.
    assert_eq!(
        r.side_limits("c12", None, SideKind::Elevation, 3.0),
        vec![0.03]
    );
    assert_eq!(
        r.side_limits("Slab-3", Some("IfcSlab"), SideKind::Elevation, 4.0),
        vec![0.01, 0.02]
    );
    assert_eq!(
        r.side_limits("w1", None, SideKind::Opening, 4.0),
        vec![0.02]
    );
}

#[test]
fn bad_toml_names_the_line() {
    let (at, what) = Rules::from_toml("name = \"x\"\n[limits]\nplan = { abs = 1 }\n").unwrap_err();
    assert_eq!(at.as_deref(), Some("line 3"), "{what}");
    let (_, what) =
        Rules::from_toml("name = \"x\"\n[limits]\nplan = { abs_m = -1 }\n").unwrap_err();
    assert!(what.contains("not negative"), "{what}");
    let (_, what) =
        Rules::from_toml("name = \"x\"\n[limits]\nelevation = { abs_m = 1 }\n").unwrap_err();
    assert!(what.contains("plan"), "{what}");
}

#[test]
fn glob() {
    assert!(glob_match("c*", "c1"));
    assert!(glob_match("*wall*", "IfcWallStandardCase"));
    assert!(!glob_match("c*", "w1"));
    assert!(glob_match("w1", "W1"));
    assert!(!glob_match("w1", "w12"));
}
