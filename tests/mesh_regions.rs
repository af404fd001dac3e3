//! Repair + coplanar segmentation of the as-built artefact meshes returns exactly the true
//! number of planar regions (the thesis found 62, 62, 137 and 59 for 63, 63, 63 and 59), both
//! in the library and through `plumb surfaces` on a group-less mesh file.

mod common;
use common::surfaces_json;
use plumb::repair::{repair, RepairOptions};
use plumb::segment::mesh::{coplanar_regions, SegmentOptions};
use plumb_synth::{artefact_mesh, thesis_case, Pose};

#[test]
fn artefact_meshes_segment_into_the_true_region_count() {
    for k in 0..=4u8 {
        let case = thesis_case(k);
        for (name, pose) in [
            ("random", Pose::random()),
            ("georef", Pose::georeferenced()),
        ] {
            let (mesh, stats) = artefact_mesh(&case.built, &pose, 11 + k as u64);
            let naive = coplanar_regions(&mesh, &SegmentOptions::default()).len();
            let (fixed, rs) = repair(&mesh, &RepairOptions::default());
            let regions = coplanar_regions(&fixed, &SegmentOptions::default()).len();
            println!("case {k} {name}: {regions} regions after repair ({naive} before; truth {}); {rs}; artefacts {stats:?}", case.truth.mesh_regions);
            assert_eq!(regions, case.truth.mesh_regions, "case {k} {name}");
            assert_ne!(
                naive, case.truth.mesh_regions,
                "the artefacts must matter (case {k} {name})"
            );
        }
    }
}

#[test]
fn plumb_surfaces_on_a_scan_mesh_lists_its_regions() {
    let d = tempfile::tempdir().unwrap();
    let case = thesis_case(2);
    let (mesh, _) = artefact_mesh(&case.built, &Pose::random(), 5);
    let path = d.path().join("scan.ply");
    plumb::write::write_ply_mesh(&path, &mesh, None).unwrap();
    let v = surfaces_json(&[std::ffi::OsStr::new("--design"), path.as_os_str()]);
    assert_eq!(
        v["surfaces"].as_array().unwrap().len(),
        case.truth.mesh_regions
    );
}
