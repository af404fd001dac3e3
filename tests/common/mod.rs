//! Helpers shared by the integration tests.

use std::path::PathBuf;

/// A real sample file from `shared/data` (beside the repository, as CI lays it out, or
/// `$PLUMB_SHARED_DATA`). A test that needs it fails when it is missing: a test that passes
/// without its data proves nothing.
#[allow(dead_code)] // not every test binary that includes `common` reads shared data
pub fn shared_data(rel: &str) -> PathBuf {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let roots = [
        std::env::var_os("PLUMB_SHARED_DATA").map(PathBuf::from),
        Some(manifest.join("../shared/data")),
        Some(PathBuf::from("/work/shared/data")),
    ];
    let found = roots
        .into_iter()
        .flatten()
        .map(|r| r.join(rel))
        .find(|p| p.exists());
    match found {
        Some(p) => p,
        None => panic!(
            "shared/data/{rel} is missing: put the shared data beside the repository or set PLUMB_SHARED_DATA"
        ),
    }
}

/// `plumb surfaces --json ARGS…` through the real binary, parsed; panics with its stderr on failure.
#[allow(dead_code)] // not every test binary that includes `common` lists surfaces
pub fn surfaces_json(args: &[&std::ffi::OsStr]) -> serde_json::Value {
    let out = assert_cmd::Command::cargo_bin("plumb")
        .expect("plumb binary")
        .arg("surfaces")
        .arg("--json")
        .args(args)
        .output()
        .expect("run plumb");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

/// A scan mesh of the design itself: every element's faces, element `i` moved by `shift(i)`.
#[allow(dead_code)] // not every test binary that includes `common` builds scan meshes
pub fn design_as_scan_mesh(
    design: &plumb::design::Design,
    shift: impl Fn(usize) -> plumb::geom::Vector3<f64>,
) -> plumb::mesh::Mesh {
    let mut scan = plumb::mesh::Mesh::default();
    for (i, e) in design.elements.iter().enumerate() {
        let base = scan.positions.len() as u32;
        let d = shift(i);
        scan.positions
            .extend(e.mesh.positions.iter().map(|q| q + d));
        scan.faces
            .extend(e.mesh.faces.iter().map(|f| plumb::mesh::Face {
                vertices: f.vertices.iter().map(|v| v + base).collect(),
                group: 0,
            }));
    }
    scan.groups = vec!["scan".into()];
    scan
}

/// A 4x4 matrix from JSON rows.
#[allow(dead_code)]
pub fn rows(v: &serde_json::Value) -> nalgebra::Matrix4<f64> {
    nalgebra::Matrix4::from_fn(|r, c| v[r][c].as_f64().unwrap())
}

/// A JSON file, parsed.
#[allow(dead_code)]
pub fn json(p: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// Rotation angle (degrees) and displacement (m) at `c` between two scan → design transforms.
#[allow(dead_code)]
pub fn pose_error(
    got: &nalgebra::Matrix4<f64>,
    want: &nalgebra::Matrix4<f64>,
    c: &nalgebra::Point3<f64>,
) -> (f64, f64) {
    let scan = want.try_inverse().unwrap().transform_point(c);
    let moved = (got.transform_point(&scan) - c).norm();
    let r = got.fixed_view::<3, 3>(0, 0).transpose() * want.fixed_view::<3, 3>(0, 0);
    let cos = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    (cos.acos().to_degrees(), moved)
}

/// `plumb simulate --no-progress ARGS… --design D [--zones Z] --scan S --truth T` through the
/// real binary; panics with the design and stderr when it fails.
#[allow(dead_code)]
pub fn simulate(
    design: &std::path::Path,
    zones: Option<&std::path::Path>,
    scan: &std::path::Path,
    truth: &std::path::Path,
    args: &[&str],
) {
    let mut cmd = assert_cmd::Command::cargo_bin("plumb").unwrap();
    cmd.args(["simulate", "--no-progress"]).args(args);
    cmd.arg("--design").arg(design);
    if let Some(z) = zones {
        cmd.arg("--zones").arg(z);
    }
    let out = cmd
        .arg("--scan")
        .arg(scan)
        .arg("--truth")
        .arg(truth)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "simulate {}: {}",
        design.display(),
        String::from_utf8_lossy(&out.stderr)
    );
}
