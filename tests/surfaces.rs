//! `plumb surfaces` on the thesis design returns exactly the generator's visible surfaces:
//! the same count, each surface's dimensions within 1 mm, and the same zone kinds, with the
//! zone model and with zones derived from the design alone.

mod common;
use common::surfaces_json;
use plumb_synth::{design_mesh, thesis_case, zones_mesh, TruthSurface};
use serde_json::Value;

fn pair<'a>(t: &TruthSurface, got: &'a [Value]) -> Option<&'a Value> {
    got.iter().find(|s| {
        let n: Vec<f64> = s["normal"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let c: Vec<f64> = s["centroid"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        s["element"] == t.element.as_str()
            && (0..3).map(|k| n[k] * t.normal[k]).sum::<f64>() > 0.999
            && (0..3)
                .map(|k| (c[k] - t.centroid[k]).powi(2))
                .sum::<f64>()
                .sqrt()
                < 1e-3
    })
}

#[test]
fn thesis_design_surfaces_equal_the_truth() {
    for k in [0u8, 4] {
        let case = thesis_case(k);
        let d = tempfile::tempdir().unwrap();
        let design = d.path().join("design.obj");
        let zones = d.path().join("zones.obj");
        plumb::write::write_obj(&design, &design_mesh(&case.built)).unwrap();
        plumb::write::write_obj(&zones, &zones_mesh(&case.built)).unwrap();
        // The as-built of case k is itself a design: its truth is its own skin.
        let truth = plumb_synth::Truth::new("self", &case.built, &case.built);
        for with_zones in [true, false] {
            let mut args = vec![std::ffi::OsStr::new("--design"), design.as_os_str()];
            if with_zones {
                args.extend([std::ffi::OsStr::new("--zones"), zones.as_os_str()]);
            }
            let v = surfaces_json(&args);
            let got = v["surfaces"].as_array().unwrap();
            assert_eq!(
                got.len(),
                truth.surfaces.len(),
                "case {k} zones {with_zones}: surface count"
            );
            assert_eq!(v["elements"].as_array().unwrap().len(), 20);
            let mut worst: f64 = 0.0;
            for t in &truth.surfaces {
                let s = pair(t, got).unwrap_or_else(|| panic!("case {k}: no surface for {}", t.id));
                for i in 0..2 {
                    worst = worst
                        .max((s["design_dims_m"][i].as_f64().unwrap() - t.design_dims[i]).abs());
                }
                let kind = s["zone_kind"].as_str().map(str::to_string);
                assert_eq!(
                    kind, t.zone_kind,
                    "case {k} zones {with_zones}: zone kind of {}",
                    t.id
                );
            }
            assert!(worst <= 1e-3, "case {k}: worst dims error {worst} m");
            println!(
                "case {k} zones {with_zones}: {} surfaces, worst dims error {worst:.1e} m",
                got.len()
            );
        }
    }
}
