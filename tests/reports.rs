//! The report files of `plumb check`, through the real binary on a small generated case: all
//! six files exist, the HTML is self-contained, the PLYs carry their properties, the BCF is a
//! ZIP with the expected entries, and a rules pack printed as TOML judges identically.
//! `cargo test --test reports -- --ignored --nocapture` also renders the HTML in headless
//! Chromium and validates the BCF XML with xmllint when those tools are installed.

use assert_cmd::Command;
use plumb_synth::files::{write_case, CaseFiles, ScanKind};
use plumb_synth::{thesis_case, Pose, ScanOptions};
use std::path::{Path, PathBuf};

fn plumb() -> Command {
    Command::cargo_bin("plumb").unwrap()
}

fn small_case(dir: &Path, k: u8) -> CaseFiles {
    let opts = ScanOptions {
        target_points: 80_000,
        seed: 5,
        ..ScanOptions::default()
    };
    write_case(dir, &thesis_case(k), &Pose::yaw(20.0), ScanKind::Ply, &opts).unwrap()
}

fn check(files: &CaseFiles, out: &Path, rules: &str) -> std::process::Output {
    check_with(files, out, &["--rules", rules])
}

/// `plumb check` of the case with extra arguments.
fn check_with(files: &CaseFiles, out: &Path, extra: &[&str]) -> std::process::Output {
    plumb()
        .args(["check", "--no-progress"])
        .args(extra)
        .arg("--design")
        .arg(&files.design)
        .arg("--zones")
        .arg(&files.zones)
        .arg("--scan")
        .arg(&files.scan)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// Names of a ZIP's entries, from its central directory.
fn zip_names(z: &[u8]) -> Vec<String> {
    let u16at = |i: usize| u16::from_le_bytes([z[i], z[i + 1]]) as usize;
    let u32at = |i: usize| u32::from_le_bytes([z[i], z[i + 1], z[i + 2], z[i + 3]]) as usize;
    let eocd = z.len() - 22;
    assert_eq!(u32at(eocd), 0x0605_4b50, "no end of central directory");
    let (n, mut p) = (u16at(eocd + 10), u32at(eocd + 16));
    (0..n)
        .map(|_| {
            assert_eq!(u32at(p), 0x0201_4b50);
            let len = u16at(p + 28);
            let name = String::from_utf8(z[p + 46..p + 46 + len].to_vec()).unwrap();
            p += 46 + len;
            name
        })
        .collect()
}

fn ply_header(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap();
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("PLY header");
    String::from_utf8(bytes[..end].to_vec()).unwrap()
}

#[test]
fn every_report_file_is_written_and_well_formed() {
    let dir = tempfile::tempdir().unwrap();
    // Case 3 has out-of-limits elements, so the BCF has topics.
    let files = small_case(dir.path(), 3);
    let out = dir.path().join("out");
    let o = check(&files, &out, "greek-nok");
    assert!(
        o.status.code() == Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for f in plumb::report::FILES {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 6, "stray files: {names:?}");

    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        !html.to_lowercase().contains("http"),
        "the page references the network"
    );
    assert!(html.contains("OUT OF LIMITS") && html.contains("<svg"));

    let dev = ply_header(&out.join("deviations.ply"));
    assert!(dev.contains("property float scalar_distance"), "{dev}");
    assert!(dev.contains("property uchar red"), "{dev}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let used = report["scan"]["points_used"].as_u64().unwrap();
    assert!(dev.contains(&format!("element vertex {used}\n")), "{dev}");
    let foul = ply_header(&out.join("design_foul.ply"));
    assert!(
        foul.contains("element face") && foul.contains("property uchar red"),
        "{foul}"
    );

    let z = std::fs::read(out.join("issues.bcfzip")).unwrap();
    let entries = zip_names(&z);
    assert_eq!(entries[0], "bcf.version");
    let offending: std::collections::BTreeSet<&str> = report["surfaces"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["status"] == "out_of_limits")
        .map(|s| s["element"].as_str().unwrap())
        .collect();
    let markups = entries
        .iter()
        .filter(|e| e.ends_with("/markup.bcf"))
        .count();
    assert_eq!(markups, offending.len(), "one topic per offending element");
    assert!(markups > 0);
    for e in entries.iter().filter(|e| e.ends_with("/markup.bcf")) {
        let topic = e.trim_end_matches("/markup.bcf");
        assert!(
            entries.contains(&format!("{topic}/viewpoint.bcfv")),
            "{topic}"
        );
    }

    // Byte-identical across runs.
    let again = dir.path().join("again");
    check(&files, &again, "greek-nok");
    for f in plumb::report::FILES {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f} differs between runs"
        );
    }
}

#[test]
fn rules_toml_round_trips_to_the_same_report() {
    let dir = tempfile::tempdir().unwrap();
    let files = small_case(dir.path(), 1);
    let listing = plumb().arg("rules").output().unwrap();
    let text = String::from_utf8(listing.stdout).unwrap();
    for pack in ["greek-nok", "din18202", "usibd-loa"] {
        assert!(text.contains(pack), "{text}");
    }
    let toml = plumb().args(["rules", "din18202"]).output().unwrap();
    assert!(toml.status.success());
    let path: PathBuf = dir.path().join("r.toml");
    std::fs::write(&path, &toml.stdout).unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    check(&files, &a, "din18202");
    check(&files, &b, path.to_str().unwrap());
    let ra = std::fs::read_to_string(a.join("report.json")).unwrap();
    let rb = std::fs::read_to_string(b.join("report.json")).unwrap();
    assert!(ra.contains("\"name\": \"din18202\""));
    assert_eq!(ra, rb, "the printed pack judges differently");
    // DIN 18202 limits are tables by nominal size (tens of millimetres), not 10 cm.
    let v: serde_json::Value = serde_json::from_str(&ra).unwrap();
    let lim = v["surfaces"][0]["limits_m"][0][0].as_f64().unwrap();
    assert!((0.010..=0.030).contains(&lim), "{lim}");
    assert!(v["rules"]["abs_m"].is_null());
    let bad = plumb()
        .args([
            "check",
            "--rules",
            "nope-pack",
            "--design",
            "x.obj",
            "--scan",
            "y.las",
            "--out",
        ])
        .arg(dir.path().join("c"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("nope-pack"));
}

#[test]
fn explain_names_what_placed_each_end() {
    let dir = tempfile::tempdir().unwrap();
    let files = small_case(dir.path(), 0);
    let out = dir.path().join("a");
    assert!(check(&files, &out, "greek-nok").status.success());
    let report = out.join("report.json");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let ok = v["surfaces"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["status"] == "ok")
        .expect("an ok surface");
    let id = ok["id"].as_str().unwrap();
    // Every measured surface records the evidence of its four ends.
    assert_eq!(ok["end_evidence"].as_array().map(Vec::len), Some(2), "{ok}");
    let saved = plumb()
        .args(["explain", "--report"])
        .arg(&report)
        .arg(id)
        .output()
        .unwrap();
    assert!(saved.status.success());
    let text = String::from_utf8(saved.stdout).unwrap();
    assert!(text.starts_with(&format!("surface {id} ")), "{text}");
    for end in ["u_min:", "u_max:", "v_min:", "v_max:"] {
        assert!(text.contains(end), "{text}");
    }
    // `check --explain` prints the same after its summary.
    let live = check_with(&files, &dir.path().join("b"), &["--explain", id]);
    assert!(String::from_utf8(live.stdout).unwrap().ends_with(&text));
    let missing = plumb()
        .args(["explain", "--report"])
        .arg(&report)
        .arg("no-such:0")
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no-such:0"));
}

fn tool(name: &str) -> bool {
    std::process::Command::new("sh")
        .args(["-c", &format!("command -v {name}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Renders the HTML in headless Chromium and validates the BCF against the 2.1 XSDs; prints
/// where the screenshot is. Needs `chromium`, `xmllint`, `unzip` and the XSDs.
#[test]
#[ignore]
fn browser_render_and_bcf_schema() {
    let xsd = Path::new("/work/shared/data/bcf-xsd/2.1");
    let keep = std::env::temp_dir().join("plumb-reports-render");
    let _ = std::fs::remove_dir_all(&keep);
    let files = small_case(&keep, 3);
    let out = keep.join("out");
    check(&files, &out, "din18202");
    if tool("chromium") {
        let png = keep.join("report.png");
        let ok = std::process::Command::new("chromium")
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--hide-scrollbars",
            ])
            .arg(format!("--screenshot={}", png.display()))
            .arg("--window-size=1200,3000")
            .arg(format!("file://{}", out.join("report.html").display()))
            .output()
            .unwrap();
        assert!(png.is_file(), "{}", String::from_utf8_lossy(&ok.stderr));
        println!("screenshot: {}", png.display());
    } else {
        println!("skipped: chromium not installed");
    }
    if !(tool("xmllint") && tool("unzip") && xsd.is_dir()) {
        println!("skipped: xmllint, unzip or the XSDs missing");
        return;
    }
    let x = keep.join("bcf");
    let st = std::process::Command::new("unzip")
        .args(["-q", "-o"])
        .arg(out.join("issues.bcfzip"))
        .arg("-d")
        .arg(&x)
        .status()
        .unwrap();
    assert!(st.success());
    let mut checked = 0;
    let mut validate = |schema: &str, file: &Path| {
        let o = std::process::Command::new("xmllint")
            .args(["--noout", "--schema"])
            .arg(xsd.join(schema))
            .arg(file)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{}: {}",
            file.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        checked += 1;
    };
    validate("version.xsd", &x.join("bcf.version"));
    for topic in std::fs::read_dir(&x)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
    {
        for f in std::fs::read_dir(&topic)
            .unwrap()
            .map(|e| e.unwrap().path())
        {
            match f.extension().and_then(|e| e.to_str()) {
                Some("bcf") => validate("markup.xsd", &f),
                Some("bcfv") => validate("visinfo.xsd", &f),
                _ => {}
            }
        }
    }
    println!("xmllint: {checked} BCF files valid");
}
