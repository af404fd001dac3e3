//! Reader and writer integration tests: round trips, syntax coverage, real sample files and
//! malformed inputs (each must be a clean error naming the file, never a panic).

use std::io::Write;
use std::path::{Path, PathBuf};

use plumb::cloud::PointChunk;
use plumb::geom::{Point3, Vector3};
use plumb::mesh::{Face, Mesh};
use plumb::read::{self, las::open_las_points, obj, ply, PointSource, Scan};
use plumb::write::{self, PlyPointProps};

mod common;
use common::shared_data;

fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::File::create(&p).unwrap().write_all(bytes).unwrap();
    p
}

fn drain(src: &mut dyn PointSource, chunk: usize) -> plumb::Result<PointChunk> {
    let mut out = PointChunk::default();
    while src.read_chunk(chunk, &mut out)? > 0 {}
    Ok(out)
}

fn bbox(pts: &[Point3<f64>]) -> [[f64; 3]; 2] {
    let mut b = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
    for p in pts {
        for k in 0..3 {
            b[0][k] = b[0][k].min(p[k]);
            b[1][k] = b[1][k].max(p[k]);
        }
    }
    b
}

/// A georeferenced mesh with polygons in three groups.
fn sample_mesh() -> Mesh {
    let base = Vector3::new(500_123.456_789, 4_200_987.654_321, 87.125);
    let mut positions = Vec::new();
    for i in 0..12 {
        let a = i as f64 * 0.37;
        positions
            .push(Point3::new(a.cos() * 3.1, a.sin() * 2.7, (i % 3) as f64 * 0.333_333_333) + base);
    }
    let faces = vec![
        Face {
            vertices: vec![0, 1, 2],
            group: 0,
        },
        Face {
            vertices: vec![2, 3, 4, 5],
            group: 0,
        },
        Face {
            vertices: vec![5, 6, 7, 8, 9],
            group: 1,
        },
        Face {
            vertices: vec![9, 10, 11],
            group: 2,
        },
        Face {
            vertices: vec![11, 0, 3],
            group: 2,
        },
    ];
    Mesh {
        positions,
        faces,
        groups: vec!["wall 1".into(), "slab".into(), "roof_a".into()],
    }
}

#[test]
fn obj_round_trip_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.obj");
    let m = sample_mesh();
    write::write_obj(&p, &m).unwrap();
    let r = obj::read_obj(&p).unwrap();
    assert!(r.warnings.is_empty());
    assert_eq!(r.mesh, m);
    let Scan::Mesh(s) = read::open_scan(&p).unwrap() else {
        panic!("obj with faces must open as a mesh")
    };
    assert_eq!(s.mesh.faces.len(), 5);
}

#[test]
fn ply_mesh_round_trip_with_face_colours() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.ply");
    let m = sample_mesh();
    let colors: Vec<[u8; 3]> = (0..m.faces.len()).map(|i| [i as u8 * 40, 7, 255]).collect();
    write::write_ply_mesh(&p, &m, Some(&colors)).unwrap();
    assert!(ply::ply_has_faces(&p).unwrap());
    let r = ply::read_ply_mesh(&p).unwrap();
    assert_eq!(r.mesh.positions, m.positions);
    let got: Vec<&Vec<u32>> = r.mesh.faces.iter().map(|f| &f.vertices).collect();
    let want: Vec<&Vec<u32>> = m.faces.iter().map(|f| &f.vertices).collect();
    assert_eq!(got, want);
    assert!(matches!(read::open_scan(&p).unwrap(), Scan::Mesh(_)));
}

#[test]
fn ply_points_round_trip_in_chunks_of_seven() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("pts.ply");
    let n = 1000;
    let pos: Vec<Point3<f64>> = (0..n)
        .map(|i| {
            Point3::new(
                100_500.0 + i as f64 * 1e-3,
                196_200.0 - i as f64 * 0.01,
                (i as f64).sqrt(),
            )
        })
        .collect();
    let normals: Vec<Vector3<f32>> = (0..n)
        .map(|i| Vector3::new(0.0, (i as f32).sin(), (i as f32).cos()))
        .collect();
    let colors: Vec<[u8; 3]> = (0..n)
        .map(|i| [(i % 256) as u8, (i / 4) as u8, 9])
        .collect();
    let dist: Vec<f32> = (0..n).map(|i| i as f32 * 0.5).collect();
    let props = PlyPointProps {
        colors: Some(&colors),
        normals: Some(&normals),
        scalars: vec![("scalar_distance", &dist)],
    };
    write::write_ply_points(&p, &pos, &props).unwrap();
    assert!(!ply::ply_has_faces(&p).unwrap());
    let mut src = ply::open_ply_points(&p).unwrap();
    assert_eq!(src.total_hint(), Some(n as u64));
    let mut out = PointChunk::default();
    let mut calls = 0;
    loop {
        let got = src.read_chunk(7, &mut out).unwrap();
        if got == 0 {
            break;
        }
        assert!(got <= 7);
        calls += 1;
    }
    assert_eq!(calls, 143);
    assert_eq!(out.positions, pos);
    assert_eq!(out.normals, normals);
    assert_eq!(out.colors, colors);
    let header = String::from_utf8_lossy(&std::fs::read(&p).unwrap()[..400]).into_owned();
    assert!(
        header.contains("property float scalar_distance\nend_header"),
        "{header}"
    );
}

#[test]
fn las_round_trip_las_and_laz_to_the_millimetre() {
    let dir = tempfile::tempdir().unwrap();
    let pos: Vec<Point3<f64>> = (0..5000)
        .map(|i| {
            Point3::new(
                512_345.678 + (i % 71) as f64 * 0.0131,
                5_412_000.25 + (i / 71) as f64 * 0.0173,
                301.5 + (i % 13) as f64 * 0.001,
            )
        })
        .collect();
    for name in ["g.las", "g.laz"] {
        let p = dir.path().join(name);
        write::write_las(&p, &pos, None, name.ends_with("laz")).unwrap();
        let Scan::Points(mut src) = read::open_scan(&p).unwrap() else {
            panic!("las opens as points")
        };
        let out = drain(src.as_mut(), 999).unwrap();
        assert_eq!(out.len(), pos.len());
        assert!(out.colors.is_empty());
        let worst = out
            .positions
            .iter()
            .zip(&pos)
            .map(|(a, b)| (a - b).abs().max())
            .fold(0.0, f64::max);
        assert!(worst <= 0.000_500_1, "{name}: worst {worst}");
    }
}

#[test]
fn ascii_and_big_endian_ply_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let ascii = "ply\r\nformat ascii 1.0\r\ncomment hand made\r\nelement vertex 4\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\nproperty list uchar int extra\r\nproperty float red\r\nproperty float green\r\nproperty float blue\r\nelement edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\nelement face 2\r\nproperty uchar flags\r\nproperty list uint8 uint32 vertex_index\r\nend_header\r\n0 0 0 2 5 6 1 0 0.5\r\n1 0 0 0 1 1 1\r\n1 1 0 1 9 0 0 0\r\n0 1 0 0 0 0 1\r\n0 1\r\n3 3 0 1 2\r\n7 4 0 2 3 3\r\n";
    let p = write_file(dir.path(), "a.ply", ascii.as_bytes());
    let r = ply::read_ply_mesh(&p).unwrap();
    assert_eq!(r.mesh.positions[2], Point3::new(1.0, 1.0, 0.0));
    assert_eq!(r.mesh.faces.len(), 2);
    assert_eq!(r.mesh.faces[1].vertices, vec![0, 2, 3]);
    let pts = drain(&mut ply::open_ply_points(&p).unwrap(), 3).unwrap();
    assert_eq!(pts.colors[0], [255, 0, 128]);

    // Big endian: an unknown element before the vertices, int16 coordinates, a list property on vertex.
    let mut b = b"ply\nformat binary_big_endian 1.0\nelement camera 2\nproperty double k\nelement vertex 3\nproperty short x\nproperty int16 y\nproperty double z\nproperty list ushort uchar tags\nelement face 1\nproperty list int uint vertex_indices\nend_header\n".to_vec();
    b.extend(1.5f64.to_be_bytes());
    b.extend((-2.5f64).to_be_bytes());
    for (i, (x, y, z)) in [(1i16, -2i16, 0.25f64), (300, 4, -1.5), (-7, 8, 1e3)]
        .into_iter()
        .enumerate()
    {
        b.extend(x.to_be_bytes());
        b.extend(y.to_be_bytes());
        b.extend(z.to_be_bytes());
        b.extend((i as u16).to_be_bytes());
        b.extend(std::iter::repeat_n(0xAB, i));
    }
    b.extend(3i32.to_be_bytes());
    for v in [2u32, 1, 0] {
        b.extend(v.to_be_bytes());
    }
    let p = write_file(dir.path(), "be.ply", &b);
    let r = ply::read_ply_mesh(&p).unwrap();
    assert_eq!(
        r.mesh.positions,
        vec![
            Point3::new(1.0, -2.0, 0.25),
            Point3::new(300.0, 4.0, -1.5),
            Point3::new(-7.0, 8.0, 1000.0)
        ]
    );
    assert_eq!(r.mesh.faces[0].vertices, vec![2, 1, 0]);
}

#[test]
fn obj_syntax_coverage() {
    let dir = tempfile::tempdir().unwrap();
    let text = "# exported\r\nmtllib x.mtl\r\nv 0 0 0 1\r\nv 1 0 0 0.5 0.5 0.5\r\nv 1 1 0\r\nv 0 1 0\r\nvt 0 0\r\nvn 0 0 1\r\n\r\ns off\r\nf 1/1/1 2/1/1 3/1/1 4/1/1\r\no Wall-001\r\ng Wall-001 layer\r\nusemtl brick\r\nf 1//1 2//1 3//1\r\nl 1 2\r\no Slab\r\nf -4 -3 -1\r\nf 1 2 2\r\n";
    let p = write_file(dir.path(), "c.obj", text.as_bytes());
    let r = obj::read_obj(&p).unwrap();
    assert_eq!(r.mesh.positions.len(), 4);
    assert_eq!(r.mesh.groups, vec!["default", "Wall-001 layer", "Slab"]);
    let faces: Vec<(Vec<u32>, u32)> = r
        .mesh
        .faces
        .iter()
        .map(|f| (f.vertices.clone(), f.group))
        .collect();
    assert_eq!(
        faces,
        vec![
            (vec![0, 1, 2, 3], 0),
            (vec![0, 1, 2], 1),
            (vec![0, 1, 3], 2)
        ]
    );
    assert_eq!(
        r.warnings,
        vec!["line 19: face with 2 distinct vertices skipped"]
    );

    let p = write_file(dir.path(), "pts.obj", b"v 1 2 3\nv 4 5 6\n");
    assert!(obj::read_obj(&p)
        .unwrap_err()
        .to_string()
        .contains("no faces"));
    let Scan::Points(mut s) = read::open_scan(&p).unwrap() else {
        panic!("vertex-only obj opens as points")
    };
    assert_eq!(
        drain(s.as_mut(), 1).unwrap().positions[1],
        Point3::new(4.0, 5.0, 6.0)
    );
}

/// Every LAS/LAZ sample: count equals the header, bbox equals the header bounds within a scale step.
#[test]
fn real_las_files_match_their_headers() {
    let dir = shared_data("las");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        let ext = p
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        if ext != "las" && ext != "laz" {
            continue;
        }
        let header = las::Reader::from_path(&p).unwrap().header().clone();
        let Scan::Points(mut src) = read::open_scan(&p).unwrap() else {
            panic!()
        };
        let out = drain(src.as_mut(), 10_000).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            out.len() as u64,
            header.number_of_points(),
            "{}",
            p.display()
        );
        let b = bbox(&out.positions);
        let hb = header.bounds();
        let t = header.transforms();
        let (lo, hi, step) = (
            [hb.min.x, hb.min.y, hb.min.z],
            [hb.max.x, hb.max.y, hb.max.z],
            [t.x.scale, t.y.scale, t.z.scale],
        );
        for k in 0..3 {
            assert!(
                (b[0][k] - lo[k]).abs() <= step[k] * 1.01
                    && (b[1][k] - hi[k]).abs() <= step[k] * 1.01,
                "{}: axis {k} bbox {:?} vs header {lo:?} {hi:?}",
                p.display(),
                b
            );
        }
        assert_eq!(
            out.colors.len(),
            if header.point_format().has_color {
                out.len()
            } else {
                0
            }
        );
        println!(
            "{}: {} points, format {}",
            p.display(),
            out.len(),
            header.point_format()
        );
        seen += 1;
    }
    assert!(seen >= 8, "only {seen} las files");
}

#[test]
fn real_plane_laz_is_georeferenced() {
    let p = shared_data("las/plane.laz");
    let out = read::read_all_points(&p).unwrap();
    let b = bbox(&out.positions);
    println!("plane.laz: {} points, bbox {:?}", out.len(), b);
    assert!(b[0][0] > 1.4e6 && b[1][0] < 1.45e6, "{b:?}");
    assert!(
        (b[1][0] - b[0][0] - 2.2).abs() < 0.3 && (b[1][1] - b[0][1] - 2.0).abs() < 0.3,
        "{b:?}"
    );
}

/// Header vertex/face counts, read independently of the library.
fn ply_header_counts(p: &Path) -> (String, u64, u64) {
    let bytes = std::fs::read(p).unwrap();
    let end = bytes.windows(10).position(|w| w == b"end_header").unwrap();
    let text = String::from_utf8_lossy(&bytes[..end]).into_owned();
    let count = |el: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("element {el} ")))
            .map_or(0, |n| n.trim().parse().unwrap())
    };
    let format = text
        .lines()
        .find_map(|l| l.strip_prefix("format "))
        .unwrap()
        .to_string();
    (format, count("vertex"), count("face"))
}

/// The iPad scans: vertex count equals the header; ascii ones also match an independent parse.
#[test]
fn real_ipad_scans() {
    let dir = shared_data("scans/ipad-rooms");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_none_or(|e| e != "ply") {
            continue;
        }
        let (format, nv, nf) = ply_header_counts(&p);
        assert_eq!(nf, 0);
        let Scan::Points(mut src) = read::open_scan(&p).unwrap() else {
            panic!()
        };
        let out = drain(src.as_mut(), 4096).unwrap();
        assert_eq!(out.len() as u64, nv, "{}", p.display());
        assert_eq!(out.colors.len(), out.len());
        let b = bbox(&out.positions);
        if format.starts_with("ascii") {
            let text = std::fs::read_to_string(&p).unwrap();
            let body = text.split("end_header").nth(1).unwrap();
            let pts: Vec<Point3<f64>> = body
                .lines()
                .filter(|l| !l.trim().is_empty())
                .map(|l| {
                    let v: Vec<f64> = l
                        .split_whitespace()
                        .take(3)
                        .map(|t| t.parse().unwrap())
                        .collect();
                    Point3::new(v[0], v[1], v[2])
                })
                .collect();
            assert_eq!(pts.len() as u64, nv);
            assert_eq!(bbox(&pts), b, "{}", p.display());
        }
        // Room scans: finite, a few metres to tens of metres across.
        for (k, (hi, lo)) in b[1].iter().zip(&b[0]).enumerate() {
            let size = hi - lo;
            assert!(
                size.is_finite() && size > 0.5 && size < 200.0,
                "{}: axis {k} size {size}",
                p.display()
            );
        }
        println!(
            "{}: {format}, {} points, bbox {:?}",
            p.display(),
            out.len(),
            b
        );
        seen += 1;
    }
    assert_eq!(seen, 4);
}

#[test]
fn real_road_mesh() {
    let p = shared_data("pairs/road/road.ply");
    let r = read::read_mesh(&p).unwrap();
    assert_eq!(r.mesh.positions.len(), 26_002);
    assert_eq!(r.mesh.faces.len() + r.warnings.len(), 49_999);
    let b = bbox(&r.mesh.positions);
    println!(
        "road.ply: {} faces kept, {} warnings, bbox {:?}",
        r.mesh.faces.len(),
        r.warnings.len(),
        b
    );
    assert!(b[0][0] > 100_400.0 && b[1][0] < 100_700.0, "{b:?}");
    assert!(b[0][1] > 196_100.0 && b[1][1] < 196_400.0, "{b:?}");
}

#[test]
fn real_rgbd_fragment_mesh() {
    let p = shared_data("meshes/rgbd-fragment-mesh.ply");
    let (_, nv, nf) = ply_header_counts(&p);
    assert_eq!((nv, nf), (64_365, 127_229));
    let r = read::read_mesh(&p).unwrap();
    assert_eq!(r.mesh.positions.len(), 64_365);
    // Zero-area faces with three distinct indices are kept; only repeated-index faces are dropped.
    assert_eq!(r.mesh.faces.len() + r.warnings.len(), 127_229);
    assert!(r.mesh.faces.iter().all(|f| f.vertices.len() == 3));
    println!(
        "rgbd: {} faces, {} warnings",
        r.mesh.faces.len(),
        r.warnings.len()
    );
    let pts = drain(&mut ply::open_ply_points(&p).unwrap(), 10_000).unwrap();
    assert_eq!(
        (pts.len(), pts.normals.len(), pts.colors.len()),
        (64_365, 64_365, 64_365)
    );
    assert_eq!(pts.positions, r.mesh.positions);
}

/// Runs `f` and returns its error text, which must name the file.
fn err_text<T>(p: &Path, r: plumb::Result<T>) -> String {
    let e = match r {
        Ok(_) => panic!("{}: expected an error", p.display()),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains(&p.display().to_string()),
        "error does not name the file: {e}"
    );
    assert!(!e.contains('\n'), "error is not one line: {e}");
    e
}

fn open_all(p: &Path) -> plumb::Result<PointChunk> {
    read::read_all_points(p)
}

#[test]
fn malformed_las() {
    let dir = tempfile::tempdir().unwrap();
    let pos: Vec<Point3<f64>> = (0..2000)
        .map(|i| Point3::new(i as f64, 2.0 * i as f64, 0.5))
        .collect();
    for name in ["t.las", "t.laz"] {
        let p = dir.path().join(name);
        write::write_las(
            &p,
            &pos,
            Some(&vec![[1, 2, 3]; 2000]),
            name.ends_with("laz"),
        )
        .unwrap();
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let e = err_text(&p, open_all(&p));
        println!("{e}");
        if name == "t.las" {
            assert!(
                e.contains("truncated: header says 2000 points, file ended after 9"),
                "{e}"
            );
        }
    }
    let p = dir.path().join("bad.las");
    write::write_las(&p, &pos, None, false).unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    bytes[..4].copy_from_slice(b"LASX");
    std::fs::write(&p, &bytes).unwrap();
    let e = err_text(&p, open_all(&p));
    assert!(e.contains("not a LAS/LAZ file"), "{e}");
    let p = write_file(dir.path(), "empty.las", b"");
    err_text(&p, open_all(&p));
    let p = write_file(dir.path(), "short.las", b"LASF\x00\x00");
    err_text(&p, open_las_points(&p));
}

#[test]
fn malformed_ply() {
    let dir = tempfile::tempdir().unwrap();
    let head = "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    let mut b = head.as_bytes().to_vec();
    b.extend(std::iter::repeat_n(0u8, 12 * 6 + 5));
    let p = write_file(dir.path(), "trunc.ply", &b);
    // Fixed-size records: the shortfall is found from the file size before reading.
    let e = err_text(&p, open_all(&p));
    assert!(
        e.contains("header says 10 vertices but the file has room for at most 6"),
        "{e}"
    );
    // Variable-size faces pass the size check and run out in the middle of a face.
    let mesh_head = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n";
    let mut b = mesh_head.as_bytes().to_vec();
    b.extend(std::iter::repeat_n(0u8, 36));
    b.extend([3, 0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0]);
    b.extend([3, 0, 0, 0, 0, 1]);
    b.extend([0, 0]);
    let p = write_file(dir.path(), "trunc_faces.ply", &b);
    let e = err_text(&p, ply::read_ply_mesh(&p));
    let data_start = mesh_head.len() + 36 + 13;
    assert!(
        e.contains(&format!(
            "face 1, byte {}: truncated: file ended in face 1 of 4",
            data_start + 5
        )),
        "{e}"
    );

    let p = write_file(
        dir.path(),
        "noend.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n",
    );
    assert!(err_text(&p, open_all(&p)).contains("end_header"));
    let p = write_file(
        dir.path(),
        "badline.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty flot x\nend_header\n1\n",
    );
    assert!(err_text(&p, open_all(&p)).contains("line 4: bad property line"));
    let p = write_file(dir.path(), "notply.ply", b"PLY?\n");
    assert!(err_text(&p, open_all(&p)).contains("not a PLY file"));

    let huge = head.replace("vertex 10", "vertex 1000000000000");
    let p = write_file(dir.path(), "huge.ply", huge.as_bytes());
    let e = err_text(&p, open_all(&p));
    assert!(
        e.contains("header says 1000000000000 vertices but the file has room for at most 0"),
        "{e}"
    );
    let e = err_text(&p, ply::read_ply_mesh(&p));
    assert!(e.contains("room for at most"), "{e}");

    let p = write_file(dir.path(), "range.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
    let e = err_text(&p, ply::read_ply_mesh(&p));
    assert!(
        e.contains("range.ply: line 13: face 0: vertex index 3 out of range (3 vertices)"),
        "{e}"
    );

    let p = write_file(dir.path(), "nan.ply", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 nan 0\n");
    let e = err_text(&p, open_all(&p));
    assert!(e.contains("vertex 1: coordinate is not a finite"), "{e}");
    // No newline after the last value is still a complete file.
    let p = write_file(dir.path(), "nonl.ply", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 2 3");
    assert_eq!(
        open_all(&p).unwrap().positions[1],
        Point3::new(1.0, 2.0, 3.0)
    );
    let p = write_file(dir.path(), "empty.ply", b"");
    err_text(&p, open_all(&p));
    let p = write_file(dir.path(), "novert.ply", b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
    assert!(err_text(&p, open_all(&p)).contains("no vertices"));
}

#[test]
fn malformed_obj_and_xyz() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_file(dir.path(), "nan.obj", b"v 0 0 0\nv inf 0 0\n");
    assert!(err_text(&p, obj::read_obj(&p)).contains("line 2: coordinate is not a finite"));
    let p = write_file(
        dir.path(),
        "range.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n",
    );
    assert!(err_text(&p, obj::read_obj(&p)).contains("line 4: vertex index -4 out of range"));
    let p = write_file(
        dir.path(),
        "zero.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
    );
    assert!(err_text(&p, read::read_mesh(&p)).contains("line 4: vertex index 0"));
    let p = write_file(dir.path(), "empty.obj", b"# nothing\n");
    assert!(err_text(&p, obj::read_obj(&p)).contains("no vertices"));
    assert!(err_text(&p, open_all(&p)).contains("no vertices"));

    let p = write_file(dir.path(), "text.xyz", b"1 2 3\n4 five 6\n");
    assert!(err_text(&p, open_all(&p)).contains("line 2: \"five\" is not a number"));
    let p = write_file(dir.path(), "nan.txt", b"1 2 3\n4 5 NaN\n");
    assert!(err_text(&p, open_all(&p)).contains("line 2: coordinate is not a finite"));
    let p = write_file(dir.path(), "empty.xyz", b"");
    assert!(err_text(&p, open_all(&p)).contains("no points"));
    let p = write_file(dir.path(), "scan.e57x", b"x");
    assert!(err_text(&p, read::open_scan(&p).map(|_| ())).contains("supported: .las"));
}

/// Corrupted (not cut) LAZ bytes must give an error or plausible points, never a panic.
#[test]
fn corrupted_laz_never_panics() {
    let dir = tempfile::tempdir().unwrap();
    let pos: Vec<Point3<f64>> = (0..3000)
        .map(|i| Point3::new(i as f64 * 0.01, (i % 17) as f64, 1.0))
        .collect();
    let p = dir.path().join("c.laz");
    write::write_las(&p, &pos, None, true).unwrap();
    let clean = std::fs::read(&p).unwrap();
    let mut errors = 0;
    for seed in 0..20usize {
        let mut b = clean.clone();
        for k in 0..8 {
            let at = 400 + (seed * 7919 + k * 104_729) % (b.len() - 500);
            b[at] ^= 0x5A;
        }
        std::fs::write(&p, &b).unwrap();
        match std::panic::catch_unwind(|| read::read_all_points(&p)) {
            Err(_) => panic!("seed {seed}: reader panicked on corrupted LAZ"),
            Ok(Err(e)) => {
                errors += 1;
                assert!(e.to_string().contains("c.laz"));
            }
            Ok(Ok(c)) => assert!(c.positions.iter().all(|q| q.iter().all(|v| v.is_finite()))),
        }
    }
    println!("corrupted LAZ: {errors} of 20 rejected");
}
