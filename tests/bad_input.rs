//! Bad input is normal input: every malformed file gives exit 2, one line naming the file, no
//! panic, no report left behind, and the input untouched.

use assert_cmd::Command;
use std::fs;
use std::path::{Path, PathBuf};

/// A one-room box design: four walls and a slab, one group each.
const DESIGN: &str =
    "o w1\nv 0 0 0\nv 4 0 0\nv 4 0.2 0\nv 0 0.2 0\nv 0 0 3\nv 4 0 3\nv 4 0.2 3\nv 0 0.2 3\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

fn plumb() -> Command {
    Command::cargo_bin("plumb").unwrap()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, bytes).unwrap();
    p
}

/// Runs `plumb check` on a bad scan or design and asserts the contract for bad input.
fn assert_rejected(design: &Path, scan: &Path, blame: &Path) {
    let out = design.parent().unwrap().join("out");
    let before_d = fs::read(design).unwrap_or_default();
    let before_s = fs::read(scan).unwrap_or_default();
    let a = plumb()
        .args(["check", "--no-progress", "--design"])
        .arg(design)
        .arg("--scan")
        .arg(scan)
        .arg("--out")
        .arg(&out)
        .assert()
        .code(2);
    let o = a.get_output();
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected, got:\n{err}");
    let name = blame.file_name().unwrap().to_string_lossy();
    assert!(
        lines[0].contains(&*name),
        "the error must name {name}: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !out.join("report.json").exists(),
        "no partial report may be left"
    );
    assert_eq!(
        fs::read(design).unwrap_or_default(),
        before_d,
        "design touched"
    );
    assert_eq!(fs::read(scan).unwrap_or_default(), before_s, "scan touched");
}

fn good_las(dir: &Path) -> PathBuf {
    let pts: Vec<_> = (0..2000)
        .map(|i| nalgebra::Point3::new((i % 40) as f64 * 0.1, (i / 40) as f64 * 0.1, 0.0))
        .collect();
    let p = dir.join("good.las");
    plumb::write::las::write_las(&p, &pts, None, false).unwrap();
    p
}

#[test]
fn malformed_scans_exit_2_with_one_line() {
    let d = tempfile::tempdir().unwrap();
    let design = write(d.path(), "design.obj", DESIGN.as_bytes());
    let las = fs::read(good_las(d.path())).unwrap();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("truncated.las", las[..las.len() / 2].to_vec()),
        ("badsig.las", [b"LASX".as_slice(), &las[4..]].concat()),
        ("empty.las", vec![]),
        ("nan.xyz", b"0 0 0\n1 nan 0\n".to_vec()),
        ("inf.xyz", b"0 0 0\n1 inf 0\n".to_vec()),
        ("text.xyz", b"0 0 0\n1 x 0\n".to_vec()),
        ("empty.xyz", b"".to_vec()),
        ("huge.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0".to_vec()),
        ("noend.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n".to_vec()),
        ("truncated.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0\0\0".to_vec()),
        ("nan.ply", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\nnan 0 0\n".to_vec()),
        ("badindex.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n".to_vec()),
        ("empty.obj", b"".to_vec()),
        ("scan.unknown", b"0 0 0\n".to_vec()),
    ];
    for (name, bytes) in cases {
        let scan = write(d.path(), name, &bytes);
        assert_rejected(&design, &scan, &scan);
    }
    let missing = d.path().join("missing.laz");
    assert_rejected(&design, &missing, &missing);
    // A folder of stations: none at all, or one bad among good ones, which is named.
    let empty = d.path().join("no-stations");
    fs::create_dir(&empty).unwrap();
    write(&empty, "readme.md", b"not a scan");
    assert_rejected(&design, &empty, &empty);
    let stations = d.path().join("stations");
    fs::create_dir(&stations).unwrap();
    fs::copy(good_las(d.path()), stations.join("a.las")).unwrap();
    let bad = write(&stations, "b.las", &las[..las.len() / 2]);
    assert_rejected(&design, &stations, &bad);
}

#[test]
fn malformed_designs_exit_2_with_one_line() {
    let d = tempfile::tempdir().unwrap();
    let scan = good_las(d.path());
    let cases: Vec<(&str, &[u8])> = vec![
        ("empty.obj", b""),
        ("nofaces.obj", b"v 0 0 0\nv 1 0 0\n"),
        ("zero.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"),
        ("range.obj", b"o w1\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"),
        ("nan.obj", b"o w1\nv 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"),
        ("design.stl", b"solid x\n"),
    ];
    for (name, bytes) in cases {
        let design = write(d.path(), name, bytes);
        assert_rejected(&design, &scan, &design);
    }
}

#[test]
fn surfaces_and_repair_reject_bad_files() {
    let d = tempfile::tempdir().unwrap();
    let empty = write(d.path(), "empty.obj", b"");
    let a = plumb()
        .args(["surfaces", "--design"])
        .arg(&empty)
        .assert()
        .code(2);
    assert!(String::from_utf8_lossy(&a.get_output().stderr).contains("empty.obj"));
    let out = d.path().join("out.obj");
    let a = plumb().arg("repair").arg(&empty).arg(&out).assert().code(2);
    assert!(String::from_utf8_lossy(&a.get_output().stderr).contains("empty.obj"));
    assert!(!out.exists());
}

#[test]
fn usage_errors_exit_2() {
    plumb()
        .args(["check", "--design", "a.obj"])
        .assert()
        .code(2);
    plumb().args(["frobnicate"]).assert().code(2);
}
