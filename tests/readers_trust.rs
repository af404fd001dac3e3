//! Issue 18 ("Trust"): reader defects found by review and fuzzing. Each test runs the real
//! binary in a child process with a deadline (and, where the old behaviour was to eat memory,
//! an address-space limit), so a hang, a stack overflow or an out-of-memory abort shows up as
//! a failed assertion instead of taking the test harness down with it.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use plumb::read;

/// A one-room box design: four walls and a slab in one group.
const DESIGN: &str =
    "o w1\nv 0 0 0\nv 4 0 0\nv 4 0.2 0\nv 0 0.2 0\nv 0 0 3\nv 4 0 3\nv 4 0.2 3\nv 0 0.2 3\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

/// How a child run ended.
struct Run {
    /// Exit code; None when killed by a signal or by the deadline.
    code: Option<i32>,
    timed_out: bool,
    stderr: String,
    took: Duration,
}

/// Runs plumb with `args`, killing it after `limit`; `mem_mib` caps its address space.
fn run(args: &[&std::ffi::OsStr], limit: Duration, mem_mib: Option<u64>) -> Run {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_plumb"));
    let mut cmd = match mem_mib {
        Some(m) => {
            let mut c = Command::new("sh");
            c.arg("-c")
                .arg(format!("ulimit -v {} && exec \"$0\" \"$@\"", m * 1024))
                .arg(&bin);
            c
        }
        None => Command::new(&bin),
    };
    let start = Instant::now();
    let mut child = cmd
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn plumb");
    let mut timed_out = false;
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if start.elapsed() > limit {
            timed_out = true;
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out: Output = child.wait_with_output().expect("collect output");
    Run {
        code: out.status.code(),
        timed_out,
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        took: start.elapsed(),
    }
}

/// `plumb check` of `design` against `scan`, with a deadline and a memory cap.
fn check(design: &Path, scan: &Path, out: &Path, limit: Duration, mem_mib: Option<u64>) -> Run {
    run(
        &[
            "check".as_ref(),
            "--no-progress".as_ref(),
            "--threads".as_ref(),
            "1".as_ref(),
            "--design".as_ref(),
            design.as_os_str(),
            "--scan".as_ref(),
            scan.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        limit,
        mem_mib,
    )
}

/// `plumb check` of `scan` against the box design, within 60 s and 1 GiB, meets the bad-input
/// contract ([`assert_clean_error`]), naming the scan.
fn assert_refused(scan: &Path, needle: &str) {
    let d = tempfile::tempdir().unwrap();
    let r = check(
        &design(d.path()),
        scan,
        &d.path().join("out"),
        Duration::from_secs(60),
        Some(1024),
    );
    assert_clean_error(&r, scan, needle);
}

/// Asserts the bad-input contract: exit 2, in time, one line naming `blame`, containing `needle`.
fn assert_clean_error(r: &Run, blame: &Path, needle: &str) {
    assert!(!r.timed_out, "still running after {:?}", r.took);
    assert_eq!(r.code, Some(2), "exit code (None = killed): {}", r.stderr);
    let lines: Vec<&str> = r.stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected, got:\n{}", r.stderr);
    let name = blame.file_name().unwrap().to_string_lossy();
    assert!(lines[0].contains(&*name), "must name {name}: {}", r.stderr);
    assert!(
        lines[0].contains(needle),
        "must say {needle:?}: {}",
        r.stderr
    );
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, bytes).unwrap();
    p
}

fn design(dir: &Path) -> PathBuf {
    write(dir, "design.obj", DESIGN.as_bytes())
}

/// A scan of points on the box's outer faces, as text.
fn scan_text() -> String {
    let mut s = String::new();
    for i in 0..40 {
        for j in 0..30 {
            let (x, z) = (i as f64 * 0.1, j as f64 * 0.1);
            s += &format!("{x:.3} 0 {z:.3}\n{x:.3} 0.2 {z:.3}\n");
        }
    }
    s
}

fn err_of<T>(r: plumb::Result<T>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

// ------------------------------------------------------------------------- 1: ASCII PLY

const PLY_HEAD: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nend_header\n";

#[test]
fn ascii_ply_extra_value_is_an_error_at_its_line() {
    let d = tempfile::tempdir().unwrap();
    // Line 9 carries four values: before, every later point shifted by one value.
    let p = write(
        d.path(),
        "extra.ply",
        format!("{PLY_HEAD}0 0 0\n1 0 0 7\n0 1 0\n0 0 1\n").as_bytes(),
    );
    let e = err_of(read::read_all_points(&p));
    assert!(
        e.contains("extra.ply: line 9: vertex 1 has 4 values"),
        "{e}"
    );
    match read::read_all_points(&p) {
        Err(plumb::Error::Input { at, .. }) => assert_eq!(at.as_deref(), Some("line 9")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn ascii_ply_missing_value_is_an_error_at_its_line() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "short.ply",
        format!("{PLY_HEAD}0.000 0.000 0.000\n1 0\n0.000 1.000 0.000\n0.000 0.000 1.000\n")
            .as_bytes(),
    );
    let e = err_of(read::read_all_points(&p));
    assert!(
        e.contains("short.ply: line 9: vertex 1 has 2 values"),
        "{e}"
    );
}

#[test]
fn ascii_ply_face_list_count_is_checked_per_line() {
    let d = tempfile::tempdir().unwrap();
    let head = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n";
    // Face 0 says 3 corners and lists 4; before, the 4th index was read as face 1's count.
    let p = write(
        d.path(),
        "face.ply",
        format!("{head}0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2 3\n3 0 2 3\n").as_bytes(),
    );
    let e = err_of(read::read_mesh(&p));
    assert!(e.contains("face.ply: line 14: face 0 has 5 values"), "{e}");
    // A well-formed ascii mesh with blank-free lines still reads.
    let p = write(
        d.path(),
        "ok.ply",
        format!("{head}0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n").as_bytes(),
    );
    assert_eq!(read::read_mesh(&p).unwrap().mesh.faces.len(), 2);
}

// --------------------------------------------------------------- 2: deep STEP and IFC chains

const IFC_HEAD: &str = "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION((''),'2;1');\nFILE_NAME('','',(''),(''),'','','');\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n";
const IFC_TAIL: &str = "ENDSEC;\nEND-ISO-10303-21;\n";

fn ifc(dir: &Path, name: &str, data: &str) -> PathBuf {
    write(
        dir,
        name,
        format!("{IFC_HEAD}{data}\n{IFC_TAIL}").as_bytes(),
    )
}

#[test]
fn deeply_nested_step_list_is_an_error_not_a_stack_overflow() {
    let d = tempfile::tempdir().unwrap();
    let scan = write(d.path(), "scan.xyz", scan_text().as_bytes());
    let n = 100_000;
    let data = format!("#1=IFCX({}{});", "(".repeat(n), ")".repeat(n));
    let dz = ifc(d.path(), "deep.ifc", &data);
    let r = check(
        &dz,
        &scan,
        &d.path().join("out"),
        Duration::from_secs(60),
        None,
    );
    assert_clean_error(&r, &dz, "#1: lists nested deeper than 64");
}

/// A product whose body is the extruded box `#9` and whose placement is `placement`.
fn product(placement: &str, body: &str) -> String {
    format!(
        "#3=IFCCARTESIANPOINT((0.,0.));#4=IFCAXIS2PLACEMENT2D(#3,$);\
         #5=IFCRECTANGLEPROFILEDEF(.AREA.,$,#4,4.,0.2);#6=IFCCARTESIANPOINT((2.,0.1,0.));\
         #7=IFCAXIS2PLACEMENT3D(#6,$,$);#8=IFCDIRECTION((0.,0.,1.));\
         #9=IFCEXTRUDEDAREASOLID(#5,#7,#8,3.);#10=IFCSHAPEREPRESENTATION($,'Body','SweptSolid',({body}));\
         #11=IFCPRODUCTDEFINITIONSHAPE($,$,(#10));#12=IFCCARTESIANPOINT((0.,0.,0.));\
         #13=IFCAXIS2PLACEMENT3D(#12,$,$);\
         #15=IFCWALL('2O2Fr$t4X7Zf8NOew3FLOH',$,'W1',$,$,{placement},#11,$,$);\n"
    )
}

#[test]
fn ifc_reference_cycles_and_long_chains_are_errors() {
    let d = tempfile::tempdir().unwrap();
    let scan = write(d.path(), "scan.xyz", scan_text().as_bytes());
    let deep_chain = {
        let mut s = product("#100", "#9");
        let n = 100_000;
        for k in 0..n {
            s += &format!("#{}=IFCLOCALPLACEMENT(#{},#13);\n", 100 + k, 101 + k);
        }
        s += &format!("#{}=IFCLOCALPLACEMENT($,#13);\n", 100 + n);
        s
    };
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "placement_cycle.ifc",
            product("#20", "#9") + "#20=IFCLOCALPLACEMENT(#21,#13);#21=IFCLOCALPLACEMENT(#20,#13);",
            "placement chain",
        ),
        ("placement_chain.ifc", deep_chain, "placement chain"),
        (
            // The second operand of a difference is itself: before, an endless recursion.
            "boolean_cycle.ifc",
            product("#14", "#30") + "#14=IFCLOCALPLACEMENT($,#13);#30=IFCBOOLEANRESULT(.DIFFERENCE.,#9,#30);",
            "too deep",
        ),
        (
            "curve_cycle.ifc",
            product("#14", "#33")
                + "#14=IFCLOCALPLACEMENT($,#13);#30=IFCCOMPOSITECURVE((#31),.F.);\
                   #31=IFCCOMPOSITECURVESEGMENT(.CONTINUOUS.,.T.,#30);\
                   #32=IFCARBITRARYCLOSEDPROFILEDEF(.AREA.,$,#30);#33=IFCEXTRUDEDAREASOLID(#32,#7,#8,3.);",
            "too deep",
        ),
        (
            "mapped_cycle.ifc",
            product("#14", "#30")
                + "#14=IFCLOCALPLACEMENT($,#13);#30=IFCMAPPEDITEM(#31,#32);\
                   #31=IFCREPRESENTATIONMAP(#13,#10);\
                   #32=IFCCARTESIANTRANSFORMATIONOPERATOR3D($,$,#12,$,$);",
            "too deep",
        ),
    ];
    for (name, data, needle) in cases {
        let p = ifc(d.path(), name, &data);
        let r = check(
            &p,
            &scan,
            &d.path().join("out"),
            Duration::from_secs(60),
            None,
        );
        assert_clean_error(&r, &p, needle);
    }
}

#[test]
fn ifc_shared_operands_do_not_explode() {
    // Each union uses the next one twice: 2^28 leaves if walked as a tree.
    let d = tempfile::tempdir().unwrap();
    let scan = write(d.path(), "scan.xyz", scan_text().as_bytes());
    let mut data = product("#14", "#100") + "#14=IFCLOCALPLACEMENT($,#13);";
    for k in 0..28 {
        data += &format!(
            "#{}=IFCBOOLEANRESULT(.UNION.,#{},#{});",
            100 + k,
            101 + k,
            101 + k
        );
    }
    data += "#128=IFCBOOLEANRESULT(.UNION.,#9,#9);";
    let p = ifc(d.path(), "dag.ifc", &data);
    let r = check(
        &p,
        &scan,
        &d.path().join("out"),
        Duration::from_secs(60),
        None,
    );
    assert_clean_error(&r, &p, "too many");
}

// -------------------------------------------------------------------- 3: unbounded lines

#[cfg(unix)]
#[test]
fn endless_lines_are_bounded() {
    let d = tempfile::tempdir().unwrap();
    let design = design(d.path());
    let scan = write(d.path(), "scan.xyz", scan_text().as_bytes());
    let out = d.path().join("out");
    // /dev/zero never ends a line: before, each reader grew one buffer until memory ran out.
    for name in ["zero.xyz", "zero.obj"] {
        let z = d.path().join(name);
        std::os::unix::fs::symlink("/dev/zero", &z).unwrap();
        let r = check(&design, &z, &out, Duration::from_secs(60), Some(1024));
        assert_clean_error(&r, &z, "line 1: longer than");
    }
    let z = d.path().join("zero.ifc");
    std::os::unix::fs::symlink("/dev/zero", &z).unwrap();
    let r = check(&z, &scan, &out, Duration::from_secs(60), Some(1024));
    assert_clean_error(&r, &z, "line 1: an entity instance longer than 64 MiB");
    // A 2 MiB line in a file (PLY body, OBJ) is refused at its line.
    let long = "1".repeat(2 << 20);
    let p = write(
        d.path(),
        "long.ply",
        format!("{PLY_HEAD}0 0 0\n{long}\n").as_bytes(),
    );
    let r = check(&design, &p, &out, Duration::from_secs(60), Some(1024));
    assert_clean_error(&r, &p, "line 9: longer than");
    let p = write(
        d.path(),
        "long.obj",
        format!("v 0 0 0\nv {long}\n").as_bytes(),
    );
    let r = check(&design, &p, &out, Duration::from_secs(60), Some(1024));
    assert_clean_error(&r, &p, "line 2: longer than");
}

// ------------------------------------------------------------------------ 4: FIFOs, pipes

/// Makes a FIFO at `p`.
#[cfg(unix)]
fn mkfifo(p: &Path) {
    let ok = Command::new("mkfifo").arg(p).status().unwrap().success();
    assert!(ok, "mkfifo {}", p.display());
}

/// Writes `bytes` into the FIFO `p` on a thread (its open blocks until plumb opens the FIFO).
#[cfg(unix)]
fn feed(p: &Path, bytes: Vec<u8>) -> std::thread::JoinHandle<()> {
    let p = p.to_path_buf();
    std::thread::spawn(move || {
        if let Ok(mut f) = fs::OpenOptions::new().write(true).open(&p) {
            // plumb may stop reading early on an error; a broken pipe is its business.
            let _ = f.write_all(&bytes);
        }
    })
}

#[cfg(unix)]
#[test]
fn fifo_scans_read_like_files_and_never_hang() {
    let d = tempfile::tempdir().unwrap();
    let design = design(d.path());
    let pts: Vec<_> = scan_text()
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split(' ').map(|t| t.parse().unwrap()).collect();
            nalgebra::Point3::new(v[0], v[1], v[2])
        })
        .collect();
    let las = d.path().join("file.las");
    plumb::write::las::write_las(&las, &pts, None, false).unwrap();
    let ply = d.path().join("file.ply");
    plumb::write::write_ply_points(&ply, &pts, &Default::default()).unwrap();
    let files: Vec<(&str, Vec<u8>)> = vec![
        ("xyz", scan_text().into_bytes()),
        ("las", fs::read(&las).unwrap()),
        ("ply", fs::read(&ply).unwrap()),
        (
            "obj",
            scan_text()
                .lines()
                .map(|l| format!("v {l}\n"))
                .collect::<String>()
                .into_bytes(),
        ),
    ];
    for (ext, bytes) in files {
        let regular = write(d.path(), &format!("regular.{ext}"), &bytes);
        let want = check(
            &design,
            &regular,
            &d.path().join("out-r"),
            Duration::from_secs(60),
            None,
        );
        assert!(
            !want.timed_out && want.code.is_some(),
            "{ext}: {}",
            want.stderr
        );
        let fifo = d.path().join(format!("fifo.{ext}"));
        mkfifo(&fifo);
        let writer = feed(&fifo, bytes);
        let got = check(
            &design,
            &fifo,
            &d.path().join("out-f"),
            Duration::from_secs(30),
            None,
        );
        assert!(!got.timed_out, "{ext}: FIFO with a writer hung");
        assert_eq!(
            got.code, want.code,
            "{ext}: {}\nvs regular file: {}",
            got.stderr, want.stderr
        );
        writer.join().unwrap();
    }
    // No writer at all: an immediate, clear error for every format, never a wait.
    for (ext, needle) in [
        ("xyz", "no points"),
        ("ply", "not a PLY file"),
        ("las", "not a LAS/LAZ file"),
        ("obj", "no vertices"),
        ("laz", "not a regular file"),
        ("e57", "not a regular file"),
    ] {
        let fifo = d.path().join(format!("lonely.{ext}"));
        mkfifo(&fifo);
        let r = check(
            &design,
            &fifo,
            &d.path().join("out-n"),
            Duration::from_secs(15),
            None,
        );
        assert_clean_error(&r, &fifo, needle);
    }
    // A LAZ or E57 through a FIFO with a writer is refused at once too.
    for ext in ["laz", "e57"] {
        let fifo = d.path().join(format!("fed.{ext}"));
        mkfifo(&fifo);
        let _writer = feed(&fifo, b"LASF".repeat(100));
        let r = check(
            &design,
            &fifo,
            &d.path().join("out-z"),
            Duration::from_secs(60),
            None,
        );
        assert_clean_error(&r, &fifo, "not a regular file");
        // The writer thread may stay blocked in its open if plumb never opened the FIFO;
        // it ends with the test process.
    }
}

// ------------------------------------------------------------------ 5: claims and lengths

#[test]
fn laz_header_claiming_a_trillion_points_says_so() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("huge.laz");
    let mut b = las::Builder::from((1, 4));
    b.point_format = las::point::Format::new(0).unwrap();
    b.point_format.is_compressed = true;
    let mut w = las::Writer::from_path(&p, b.into_header().unwrap()).unwrap();
    for i in 0..100 {
        w.write_point(las::Point {
            x: i as f64,
            y: 0.0,
            z: 0.0,
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
    drop(w);
    let mut bytes = fs::read(&p).unwrap();
    // LAS 1.4 keeps the 64-bit point count at byte 247; the legacy 32-bit one at 107 is 0.
    bytes[247..255].copy_from_slice(&1_000_000_000_000u64.to_le_bytes());
    bytes[107..111].copy_from_slice(&0u32.to_le_bytes());
    fs::write(&p, &bytes).unwrap();
    let e = err_of(read::read_all_points(&p));
    let want = format!(
        "huge.laz: header claims 1000000000000 points but the file is only {} bytes",
        bytes.len()
    );
    assert!(e.contains(&want), "{e}");
}

#[test]
fn ply_vertex_claim_is_checked_against_the_length() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "claim.ply",
        PLY_HEAD
            .replace("vertex 4", "vertex 1000000000000")
            .as_bytes(),
    );
    let e = err_of(read::read_all_points(&p));
    assert!(
        e.contains("claim.ply: header says 1000000000000 vertices"),
        "{e}"
    );
}

// ------------------------------------------------------------ found by fuzzing (cargo fuzz)

/// A LAZ file written by plumb, with its chunk table's chunk count overwritten.
fn laz_with_chunk_count(dir: &Path, count: u32) -> PathBuf {
    let pts: Vec<_> = (0..500)
        .map(|i| nalgebra::Point3::new(i as f64 * 0.01, 0.0, 1.0))
        .collect();
    let p = dir.join("chunks.laz");
    plumb::write::las::write_las(&p, &pts, None, true).unwrap();
    let mut b = fs::read(&p).unwrap();
    let data = u32::from_le_bytes(b[96..100].try_into().unwrap()) as usize;
    let table = i64::from_le_bytes(b[data..data + 8].try_into().unwrap()) as usize;
    b[table + 4..table + 8].copy_from_slice(&count.to_le_bytes());
    fs::write(&p, &b).unwrap();
    p
}

#[test]
fn laz_chunk_table_claiming_billions_of_chunks_is_refused() {
    // Fuzzing found it (las target, first minute): the LAZ decoder reserved 16 bytes per
    // claimed chunk, 32 GB here, and the process aborted.
    let d = tempfile::tempdir().unwrap();
    let p = laz_with_chunk_count(d.path(), 2_023_071_091);
    assert_refused(&p, "chunk table claims 2023071091 chunks");
}

#[test]
fn laz_items_that_do_not_make_up_the_point_record_are_refused() {
    // Found by the corpus pass (tests/fuzz_corpus.rs, las, a mutated record length): the LAZ
    // decoder asserts that its items fill the header's point record, and panicked.
    let d = tempfile::tempdir().unwrap();
    let p = laz_with_chunk_count(d.path(), 1);
    let mut b = fs::read(&p).unwrap();
    // Point record length, u16 at byte 105: format 0 is 20 bytes; 21 claims one extra byte.
    b[105..107].copy_from_slice(&21u16.to_le_bytes());
    fs::write(&p, &b).unwrap();
    let e = err_of(std::panic::catch_unwind(|| read::read_all_points(&p)).expect("no panic"));
    assert!(
        e.contains("chunks.laz: the laszip VLR's items take 20 bytes a point, but the header's point records are 21 bytes"),
        "{e}"
    );
}

#[test]
fn corrupt_laz_point_bytes_are_errors_not_panics() {
    // Found by fuzzing (las target): a mutation of laspy's plane.laz sample (BSD-2-Clause,
    // fixtures/fuzz/corpus/LICENSE-laspy.txt) on which the LAZ arithmetic decoder fails its own
    // assertion in the middle of the points. It must be an error naming the file.
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/fuzz/corpus/las/regress-laz-decoder-assert.laz");
    let r = std::panic::catch_unwind(|| read::read_all_points(&p)).expect("no panic");
    let e = err_of(r);
    // Which of the damaged chunks fails first (the assertion or a short read) depends on the
    // order the parallel decoder finishes them; both name the file as corrupt.
    assert!(
        e.contains("regress-laz-decoder-assert.laz") && e.contains("corrupt"),
        "{e}"
    );
}

#[test]
fn laz_evlr_claiming_terabytes_is_refused() {
    // Found by fuzzing (las target): a LAS 1.4 LAZ whose first EVLR claims 8.9 TB; the las
    // crate sized a buffer by it and the process aborted.
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("evlr.laz");
    let mut b = las::Builder::from((1, 4));
    b.point_format = las::point::Format::new(6).unwrap();
    b.point_format.is_compressed = true;
    b.evlrs.push(las::Vlr {
        user_id: "plumb".into(),
        record_id: 1,
        description: "test".into(),
        data: vec![7; 16],
    });
    let mut w = las::Writer::from_path(&p, b.into_header().unwrap()).unwrap();
    for i in 0..50 {
        w.write_point(las::Point {
            x: i as f64,
            return_number: 1,
            number_of_returns: 1,
            gps_time: Some(i as f64),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
    drop(w);
    let mut bytes = fs::read(&p).unwrap();
    // LAS 1.4 header: start of first EVLR, u64 at byte 235; its length field 20 bytes in.
    let at = u64::from_le_bytes(bytes[235..243].try_into().unwrap()) as usize;
    bytes[at + 20..at + 28].copy_from_slice(&8_933_597_511_680u64.to_le_bytes());
    fs::write(&p, &bytes).unwrap();
    assert_refused(&p, "claims 8933597511680 bytes");
}

#[test]
fn laz_layer_sizes_the_chunk_cannot_hold_are_refused() {
    // Found by fuzzing (las target): a 33 KB LAS 1.4 LAZ whose chunk 15 claims 18 GB of layers;
    // the LAZ 1.4 decoder sized a 3.9 GB buffer by one claim, and aborted under a memory limit.
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/fuzz/corpus/las/regress-laz-layer-claim.laz");
    assert_refused(&p, "claims 18244616411 bytes of layers");
}

#[test]
fn a_header_size_field_that_lies_does_not_skip_the_laz_checks() {
    // Found by fuzzing (las target, 2026-12-24): a LAS 1.2 LAZ whose header-size field says 29
    // bytes. The LAZ checks looked for the laszip VLR at byte 29, found none and let the file
    // through; the `las` crate reads the VLRs after the 227 header bytes it parsed, where the
    // chunk table's claims sized a buffer past isize::MAX ("capacity overflow", a panic).
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/fuzz/corpus/las/regress-laz-header-size.laz");
    let r = std::panic::catch_unwind(|| read::read_all_points(&p)).expect("no panic");
    let e = err_of(r);
    assert!(e.contains("regress-laz-header-size.laz"), "{e}");
    // Refused by the checks before any decoding, not caught after the decoder's panic.
    assert!(!e.contains("gave up"), "{e}");
    assert_refused(&p, "regress-laz-header-size.laz");
}

#[test]
fn laz_chunk_table_sums_that_overflow_are_errors_not_panics() {
    // Found by fuzzing (las target): a chunk table whose byte counts sum past u64::MAX. The LAZ
    // crate's sum overflows, which panics in debug builds (as tests run) and wraps in release.
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/fuzz/corpus/las/regress-laz-table-overflow.laz");
    let r = std::panic::catch_unwind(|| read::read_all_points(&p)).expect("no panic");
    let e = err_of(r);
    assert!(e.contains("regress-laz-table-overflow.laz"), "{e}");
}
