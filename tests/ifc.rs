//! IFC input on the real sample files: every product with a Body representation is read (per
//! class, counted here independently by a plain text scan), names and GUIDs survive, spaces
//! become zones, the parser fixtures pass or fail as they should through the real binary, and a
//! scan simulated from an IFC building with one wall moved is caught by `plumb check`.

mod common;
use common::{shared_data, surfaces_json};
use std::collections::{BTreeMap, HashMap, HashSet};

/// Classes with a body that are voids, rooms or helpers, not building elements.
const NOT_ELEMENTS: [&str; 6] = [
    "IFCOPENINGELEMENT",
    "IFCOPENINGSTANDARDCASE",
    "IFCSPACE",
    "IFCVIRTUALELEMENT",
    "IFCANNOTATION",
    "IFCGRID",
];

/// One `#id=CLASS(args)` statement, by a plain split on `;` at line ends.
struct Stmt {
    class: String,
    args: String,
}

fn statements(text: &str) -> HashMap<u32, Stmt> {
    let mut out = HashMap::new();
    for s in text.split(";\n").flat_map(|s| s.split(";\r\n")) {
        let s = s.trim();
        let Some(rest) = s.strip_prefix('#') else {
            continue;
        };
        let Some((id, rhs)) = rest.split_once('=') else {
            continue;
        };
        let Ok(id) = id.trim().parse::<u32>() else {
            continue;
        };
        let rhs = rhs.trim();
        let Some(p) = rhs.find('(') else { continue };
        out.insert(
            id,
            Stmt {
                class: rhs[..p].trim().to_string(),
                args: rhs[p..].to_string(),
            },
        );
    }
    out
}

fn refs(s: &str) -> Vec<u32> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'#' {
            let j = (i + 1..b.len())
                .find(|&k| !b[k].is_ascii_digit())
                .unwrap_or(b.len());
            if let Ok(v) = s[i + 1..j].parse() {
                out.push(v);
            }
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// The first three top-level parameters as raw text (GlobalId, OwnerHistory, Name).
fn first_params(args: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut in_str = false;
    let mut depth = 0;
    for c in args.chars().skip(1) {
        match c {
            '\'' => in_str = !in_str,
            '(' if !in_str => depth += 1,
            ')' if !in_str => depth -= 1,
            ',' if !in_str && depth == 0 => {
                out.push(String::new());
                if out.len() > 3 {
                    break;
                }
                continue;
            }
            _ => {}
        }
        if let Some(l) = out.last_mut() {
            l.push(c);
        }
    }
    out
}

/// Per class: the GUIDs and Names of products with a Body representation, by text scan.
fn products_with_body(text: &str) -> (BTreeMap<String, usize>, Vec<(String, String)>, usize) {
    let st = statements(text);
    let body_reps: HashSet<u32> = st
        .iter()
        .filter(|(_, s)| s.class == "IFCSHAPEREPRESENTATION")
        .filter(|(_, s)| s.args.to_ascii_lowercase().contains(",'body',"))
        .map(|(id, _)| *id)
        .collect();
    let body_shapes: HashSet<u32> = st
        .iter()
        .filter(|(_, s)| s.class == "IFCPRODUCTDEFINITIONSHAPE")
        .filter(|(_, s)| refs(&s.args).iter().any(|r| body_reps.contains(r)))
        .map(|(id, _)| *id)
        .collect();
    let mut counts = BTreeMap::new();
    let mut named = Vec::new();
    let mut spaces = 0;
    for s in st.values() {
        if s.class == "IFCSHAPEASPECT" || !refs(&s.args).iter().any(|r| body_shapes.contains(r)) {
            continue;
        }
        if s.class == "IFCSPACE" {
            spaces += 1;
        }
        if NOT_ELEMENTS.contains(&s.class.as_str()) {
            continue;
        }
        *counts.entry(s.class.clone()).or_insert(0) += 1;
        let p = first_params(&s.args);
        let unq = |x: &String| x.trim().trim_matches('\'').to_string();
        named.push((unq(&p[0]), unq(&p[2])));
    }
    (counts, named, spaces)
}

fn files() -> Vec<&'static str> {
    vec![
        "ifc/AC20-FZK-Haus.ifc",
        "ifc/Duplex_A_20110907.ifc",
        "ifc/IfcOpenHouse.ifc",
        "ifc/IfcOpenHouse_2014.ifc",
        "ifc/revit-columns-beams.ifc",
        "pairs/road/road.ifc",
    ]
}

#[test]
fn every_product_with_a_body_is_read_with_name_and_guid() {
    for rel in files() {
        let path = shared_data(rel);
        let text = std::fs::read_to_string(&path).unwrap();
        let (want, named, spaces) = products_with_body(&text);
        let m = plumb::ifc::read_ifc(&path).unwrap();
        let mut got: BTreeMap<String, usize> = BTreeMap::new();
        for e in &m.design.elements {
            let c = e.ifc_class.clone().unwrap().to_ascii_uppercase();
            *got.entry(c).or_insert(0) += 1;
        }
        println!(
            "{rel}: {} elements {got:?}, {} spaces, {} skipped",
            m.design.elements.len(),
            m.spaces.len(),
            m.skipped.len()
        );
        assert_eq!(got, want, "{rel}: per-class counts");
        assert_eq!(m.spaces.len(), spaces, "{rel}: spaces");
        let by_guid: HashMap<&str, &plumb::design::Element> = m
            .design
            .elements
            .iter()
            .map(|e| (e.ifc_guid.as_deref().unwrap(), e))
            .collect();
        assert_eq!(
            by_guid.len(),
            named.len(),
            "{rel}: GUIDs are unique and all present"
        );
        for (guid, name) in &named {
            let e = by_guid
                .get(guid.as_str())
                .unwrap_or_else(|| panic!("{rel}: GUID {guid} missing"));
            if name != "$" && !name.contains('\\') && !name.is_empty() {
                assert!(
                    e.name == *name || e.name.starts_with(&format!("{name}#")),
                    "{rel}: {guid}: name {} vs {name}",
                    e.name
                );
            }
            assert!(e.mesh.area() > 0.0);
        }
    }
}

#[test]
fn units_storeys_and_coordinates_survive() {
    let fzk = shared_data("ifc/AC20-FZK-Haus.ifc");
    let m = plumb::ifc::read_ifc(&fzk).unwrap();
    assert_eq!(m.schema, "IFC4");
    assert_eq!(m.storeys.len(), 2);
    let walls = m
        .design
        .elements
        .iter()
        .filter(|e| e.ifc_class.as_deref() == Some("IfcWallStandardCase"))
        .count();
    assert_eq!(walls, 13);
    assert!(
        m.design
            .elements
            .iter()
            .filter(|e| e.storey.is_some())
            .count()
            > 70
    );
    let b = plumb::ifc::model_bbox(&m);
    // FZK-Haus is about 12 x 10 m in plan and 7 to 10 m high; metres, not millimetres.
    assert!(b.size().x > 10.0 && b.size().x < 20.0, "{b:?}");
    assert!(m
        .design
        .elements
        .iter()
        .any(|e| e.name == "Wand-Ext-ERDG-1"));

    // Millimetre file: the 2014 IfcOpenHouse is still a few metres across.
    let oh = shared_data("ifc/IfcOpenHouse_2014.ifc");
    let m = plumb::ifc::read_ifc(&oh).unwrap();
    assert!((m.length_scale - 0.001).abs() < 1e-15);
    let b = plumb::ifc::model_bbox(&m);
    assert!(b.size().x > 5.0 && b.size().x < 30.0, "{b:?}");

    // The road keeps its Lambert-72 coordinates.
    let road = shared_data("pairs/road/road.ifc");
    let m = plumb::ifc::read_ifc(&road).unwrap();
    let b = plumb::ifc::model_bbox(&m);
    assert!(b.min.x > 100_000.0 && b.max.x < 101_000.0, "{b:?}");
    assert!(b.min.y > 196_000.0 && b.max.y < 197_000.0, "{b:?}");
}

#[test]
fn revit_columns_and_beams_and_dangling_reference_named() {
    let p = shared_data("ifc/revit-columns-beams.ifc");
    let m = plumb::ifc::read_ifc(&p).unwrap();
    let n = |c: &str| {
        m.design
            .elements
            .iter()
            .filter(|e| e.ifc_class.as_deref() == Some(c))
            .count()
    };
    assert_eq!(n("IfcColumn"), 42);
    assert_eq!(n("IfcBeam"), 43);
    assert!(m.skipped.iter().any(
        |s| s.to_string().contains("#14315=IFCWINDOWSTYLE") && s.to_string().contains("#14688")
    ));
}

#[test]
fn spf_fixtures_pass_or_fail_with_one_clear_line() {
    let dir = shared_data("ifc/spf-fixtures");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    let (mut pass, mut fail) = (0, 0);
    for p in names {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if name.starts_with("fail_") {
            let out = assert_cmd::Command::cargo_bin("plumb")
                .unwrap()
                .args(["surfaces", "--design"])
                .arg(&p)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{name}: {err}");
            assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
            assert!(
                err.contains(&name) && err.contains("line "),
                "{name}: {err}"
            );
            println!("{name}: {}", err.trim());
            fail += 1;
        } else {
            plumb::ifc::step::read_step(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
            pass += 1;
        }
    }
    assert!(fail >= 12 && pass >= 5, "{fail} fail, {pass} pass fixtures");
}

#[test]
fn surfaces_json_carries_guid_class_and_skipped_count() {
    let p = shared_data("ifc/IfcOpenHouse.ifc");
    let doc = surfaces_json(&[std::ffi::OsStr::new("--design"), p.as_os_str()]);
    let els = doc["elements"].as_array().unwrap();
    assert_eq!(els.len(), 12);
    assert!(els
        .iter()
        .all(|e| e["ifc_guid"].is_string() && e["ifc_class"].is_string()));
    let surfs = doc["surfaces"].as_array().unwrap();
    assert!(surfs.len() > 50);
    assert!(surfs
        .iter()
        .all(|s| s["ifc_guid"].is_string() && s["ifc_class"].is_string()));
    assert_eq!(doc["skipped_entities"].as_u64(), Some(0));
}

#[test]
fn ifc_spaces_become_the_interior_zones() {
    let p = shared_data("ifc/AC20-FZK-Haus.ifc");
    let m = plumb::ifc::read_ifc(&p).unwrap();
    let names: HashSet<String> = m.spaces.iter().map(|z| z.name.clone()).collect();
    let prepared = plumb::check::prepare_design(&p, None).unwrap();
    let interior: HashSet<String> = prepared
        .surfaces
        .iter()
        .filter(|s| s.zone_kind == Some(plumb::design::ZoneKind::Interior))
        .filter_map(|s| s.zone.clone())
        .collect();
    println!("spaces {names:?}, used as zones {interior:?}");
    assert!(interior.len() >= 5, "{interior:?}");
    assert!(interior.is_subset(&names), "{interior:?} vs {names:?}");
    let ext = prepared
        .surfaces
        .iter()
        .filter(|s| s.zone_kind == Some(plumb::design::ZoneKind::Exterior))
        .count();
    assert!(ext > 20, "{ext} exterior surfaces");
}

/// A scan simulated from the IfcOpenHouse's own element meshes, with one wall moved 0.2 m
/// along its thin axis: `plumb check` finds that wall's surfaces displaced or out of limits.
#[test]
fn check_finds_a_wall_moved_in_a_scan_simulated_from_the_ifc() {
    let p = shared_data("ifc/IfcOpenHouse.ifc");
    let m = plumb::ifc::read_ifc(&p).unwrap();
    let walls: Vec<usize> = (0..m.design.elements.len())
        .filter(|&i| m.design.elements[i].ifc_class.as_deref() == Some("IfcWall"))
        .collect();
    assert_eq!(walls.len(), 4);
    let moved = walls[0];
    let el = &m.design.elements[moved];
    let b = el.bbox();
    let s = b.size();
    // Move across the wall (its thin horizontal axis), outward from the house centre.
    let centre = plumb::ifc::model_bbox(&m).center();
    let axis = if s.x < s.y { 0 } else { 1 };
    let sign = if b.center()[axis] > centre[axis] {
        1.0
    } else {
        -1.0
    };
    let mut shift = plumb::geom::Vector3::zeros();
    shift[axis] = 0.2 * sign;
    let scan = common::design_as_scan_mesh(&m.design, |i| {
        if i == moved {
            shift
        } else {
            plumb::geom::Vector3::zeros()
        }
    });
    let dir = tempfile::tempdir().unwrap();
    let scan_path = dir.path().join("scan.ply");
    plumb::write::ply::write_ply_mesh(&scan_path, &scan, None).unwrap();
    let mut opts = plumb::check::CheckOptions::new(&p, &scan_path);
    opts.voxel = 0.04;
    let t = std::time::Instant::now();
    let out = plumb::check::check(&opts, &plumb::progress::Silent).unwrap();
    println!(
        "check took {:.1} s: {:?}",
        t.elapsed().as_secs_f64(),
        out.timings
    );
    let name = &el.name;
    let mine: Vec<&plumb::report::SurfaceReport> = out
        .report
        .surfaces
        .iter()
        .filter(|r| &r.design.element == name)
        .collect();
    let flagged = mine
        .iter()
        .filter(|r| {
            r.status == plumb::report::Status::OutOfLimits
                || r.offset_m.is_some_and(|o| (o.abs() - 0.2).abs() < 0.05)
        })
        .count();
    for r in &mine {
        println!(
            "{} {:?} offset {:?} delta {:?}",
            r.design.id, r.status, r.offset_m, r.delta_m
        );
    }
    assert!(flagged >= 1, "the moved wall {name} was not caught");
    // Walls that were not moved are not reported displaced by 0.2 m.
    let others_displaced = out
        .report
        .surfaces
        .iter()
        .filter(|r| {
            &r.design.element != name
                && walls
                    .iter()
                    .any(|&w| m.design.elements[w].name == r.design.element)
        })
        .filter(|r| r.offset_m.is_some_and(|o| (o.abs() - 0.2).abs() < 0.05))
        .count();
    assert_eq!(others_displaced, 0);
}

/// Timing of the design side per file (not a test of speed: `cargo test --release --test ifc
/// -- --ignored --nocapture`): read_ifc, visible surfaces, zones.
#[test]
#[ignore]
fn timing_of_the_design_stages() {
    for rel in files() {
        let path = shared_data(rel);
        let t = std::time::Instant::now();
        let m = plumb::ifc::read_ifc(&path).unwrap();
        let t_read = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let mut s = plumb::design::surfaces::visible_surfaces(&m.design, &Default::default());
        let t_surf = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        plumb::ifc::zones::assign_ifc_zones(&m, &mut s);
        let t_zones = t.elapsed().as_secs_f64();
        println!(
            "{rel}: read_ifc {t_read:.3} s, visible surfaces {t_surf:.3} s ({} surfaces), zones {t_zones:.3} s",
            s.len()
        );
    }
}
