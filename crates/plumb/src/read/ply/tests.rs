//! The fixed-layout fast path against the general one, on whole and truncated files.

use super::*;
use crate::cloud::PointChunk;
use crate::geom::{Point3, Vector3};
use crate::read::PointSource;

/// A binary little-endian vertex file with a skipped field, f64 coords, f32 normals, u8 colours.
fn write_le(path: &Path, n: usize) {
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float intensity\n\
         property double x\nproperty double y\nproperty double z\nproperty float nx\n\
         property float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\n\
         property uchar blue\nend_header\n"
    )
    .into_bytes();
    for i in 0..n {
        let t = i as f64;
        b.extend_from_slice(&(t as f32 * 0.5).to_le_bytes());
        for c in [
            512_000.0 + t * 0.01,
            5_400_000.0 - t * 0.02,
            100.0 + t * 0.003,
        ] {
            b.extend_from_slice(&c.to_le_bytes());
        }
        for c in [0.0f32, 0.6, 0.8] {
            b.extend_from_slice(&c.to_le_bytes());
        }
        b.extend_from_slice(&[i as u8, 7, 255]);
    }
    std::fs::write(path, b).unwrap();
}

fn read(path: &Path, fast: bool, max: usize) -> PointChunk {
    let mut src = open_ply_points(path).unwrap();
    assert!(src.fast.is_some());
    if !fast {
        src.fast = None;
    }
    let mut out = PointChunk::default();
    while src.read_chunk(max, &mut out).unwrap() > 0 {}
    out
}

#[test]
fn fixed_layout_path_equals_the_general_path() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("le.ply");
    write_le(&p, 1000);
    let a = read(&p, true, 333);
    let b = read(&p, false, 1000);
    assert_eq!(a.len(), 1000);
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.normals, b.normals);
    assert_eq!(a.colors, b.colors);
    assert_eq!(a.positions[10], Point3::new(512_000.1, 5_399_999.8, 100.03));
    assert_eq!(a.colors[300], [44, 7, 255]);
    assert_eq!(a.normals[0], Vector3::new(0.0, 0.6, 0.8));
}

#[test]
fn fixed_layout_path_reports_a_truncated_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cut.ply");
    // Larger than the 64 KiB read buffer, so the cut is not already buffered.
    write_le(&p, 5000);
    let mut src = open_ply_points(&p).unwrap();
    // Cut the file after opening: the header check has passed, the block read must fail.
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() - 50]).unwrap();
    let mut out = PointChunk::default();
    let e = src.read_chunk(10_000, &mut out).unwrap_err().to_string();
    assert!(e.contains("cut.ply") && e.contains("truncated"), "{e}");
}
