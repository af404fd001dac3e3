//! The check pipeline: the one entry point that the CLI, the tests and the benches call.
//!
//! Two branches run at once: the scan streams through the voxel grid on one thread while the
//! design is prepared (repair, visible surfaces, zones, registration target) on another; then
//! registration, segmentation, matching, measurement and judging run on the joined data.

use crate::clean::voxel::VoxelGrid;
use crate::cloud::{PointChunk, PointCloud};
use crate::design::{zones, Design, Surface};
use crate::error::{Error, Result};
use crate::geom::{iso_to_rows, Isometry3};
use crate::judge::{self, Rules, Scope, Verdict};
use crate::measure::{self, MeasureOptions, Measurement};
use crate::mesh::Mesh;
use crate::progress::Progress;
use crate::read::{self, Scan};
use crate::report::{self, ProcessingInfo, Report, Status, Summary, SurfaceReport};
use crossbeam::channel::{bounded, Receiver, Sender};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to check and how.
#[derive(Debug, Clone)]
pub struct CheckOptions {
    /// The as-designed model (`.obj`, later `.ifc`).
    pub design: PathBuf,
    /// The as-built capture.
    pub scan: PathBuf,
    /// Optional zone model (`.obj` with `z_ext*`/`z_in*` groups).
    pub zones: Option<PathBuf>,
    /// Tolerance rules.
    pub rules: Rules,
    /// Voxel size for downsampling, metres.
    pub voxel: f64,
    /// The scan is already in the design's coordinates (both tied to the same survey
    /// control): the pose is only refined, never searched, so a near-symmetric plan cannot
    /// be registered turned round.
    pub scan_in_design_frame: bool,
    /// The part of the design the verdict is about (`--scope`); the whole design by default.
    pub scope: Scope,
}

impl CheckOptions {
    /// Options with the defaults: `greek-nok` rules, 2 cm voxels.
    pub fn new(design: impl Into<PathBuf>, scan: impl Into<PathBuf>) -> Self {
        CheckOptions {
            design: design.into(),
            scan: scan.into(),
            zones: None,
            rules: Rules::greek_nok(),
            voxel: 0.02,
            scan_in_design_frame: false,
            scope: Scope::default(),
        }
    }
}

/// A finished check: the report and how long each stage took (timings stay out of the report
/// so that it is byte-identical across runs and thread counts), plus what the file reports
/// beside `report.json` draw: the registered cloud and the design surfaces.
#[derive(Debug, Clone)]
pub struct CheckOutcome {
    /// The report.
    pub report: Report,
    /// Stage name and seconds.
    pub timings: Vec<(&'static str, f64)>,
    /// The cleaned scan in the design frame.
    pub registered: PointCloud,
    /// The design surfaces, in report order.
    pub surfaces: Vec<Surface>,
    /// Indices into `registered` of the points assigned to each surface.
    pub assigned: Vec<Vec<u32>>,
    /// What an IFC design could not build and the check therefore left out (entity, type, why).
    pub skipped: Vec<String>,
}

/// The design side, prepared: elements, surfaces with zones.
#[derive(Debug, Clone)]
pub struct PreparedDesign {
    /// The elements.
    pub design: Design,
    /// Visible surfaces, zones assigned.
    pub surfaces: Vec<Surface>,
    /// What an IFC design could not build (entity id, type, why); empty for OBJ.
    pub skipped: Vec<String>,
}

/// Reads a design and computes its visible surfaces and zones.
pub fn prepare_design(path: &Path, zones_path: Option<&Path>) -> Result<PreparedDesign> {
    if is_ifc(path) {
        return prepare_ifc_design(path, zones_path);
    }
    let design = read_design(path)?;
    crate::design::plausible::check_plausible(&design, path, &Default::default())?;
    let mut surfaces = crate::design::surfaces::visible_surfaces(&design, &Default::default());
    if surfaces.is_empty() {
        return Err(Error::unusable(
            path,
            "the design has no visible planar surfaces",
        ));
    }
    let zone_list = match zones_path {
        Some(z) => {
            let m = read::read_mesh(z)?;
            Some(zones::zones_from_mesh(&m.mesh, z)?.zones)
        }
        None => None,
    };
    let _derived = zones::assign_zones(&design, &mut surfaces, zone_list.as_deref());
    Ok(PreparedDesign {
        design,
        surfaces,
        skipped: Vec::new(),
    })
}

fn is_ifc(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("ifc"))
}

/// An IFC design: its spaces are the zones unless a zone model is given.
fn prepare_ifc_design(path: &Path, zones_path: Option<&Path>) -> Result<PreparedDesign> {
    let model = crate::ifc::read_ifc(path)?;
    crate::design::plausible::check_plausible(&model.design, path, &Default::default())?;
    let mut surfaces =
        crate::design::surfaces::visible_surfaces(&model.design, &Default::default());
    if surfaces.is_empty() {
        return Err(Error::unusable(
            path,
            "the design has no visible planar surfaces",
        ));
    }
    match zones_path {
        Some(z) => {
            let m = read::read_mesh(z)?;
            let zl = zones::zones_from_mesh(&m.mesh, z)?.zones;
            zones::assign_zones(&model.design, &mut surfaces, Some(&zl));
        }
        None => {
            crate::ifc::zones::assign_ifc_zones(&model, &mut surfaces);
        }
    }
    Ok(PreparedDesign {
        skipped: model.skipped.iter().map(ToString::to_string).collect(),
        design: model.design,
        surfaces,
    })
}

/// Reads a design file into elements (OBJ groups), after repairing each element's mesh.
pub fn read_design(path: &Path) -> Result<Design> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "obj" => {
            let read = read::obj::read_obj(path)?;
            if read.mesh.faces.is_empty() {
                return Err(Error::input(path, None, "the design has no faces"));
            }
            let (mesh, _) = crate::repair::repair(&read.mesh, &Default::default());
            let design = Design::from_mesh(&mesh);
            if design.elements.is_empty() {
                return Err(Error::input(
                    path,
                    None,
                    "the design has no elements with faces",
                ));
            }
            Ok(design)
        }
        "ifc" => Ok(crate::ifc::read_ifc(path)?.design),
        _ => Err(Error::format(
            path,
            "design must be .obj (one group per element) or .ifc",
        )),
    }
}

/// The scan, streamed through the voxel grid: a downsampled cloud in a local frame.
#[derive(Debug, Clone)]
pub struct VoxelisedScan {
    /// Voxel centroids.
    pub cloud: PointCloud,
    /// Points read (or sampled on a mesh scan).
    pub points_read: u64,
    /// Repair summary when the scan was a mesh.
    pub mesh_repair: Option<String>,
}

/// Points per chunk handed from the reader to the voxel grid: several 50 000-point LAZ chunks,
/// so that they decode in parallel, yet only a few MB per chunk in flight.
pub const READ_CHUNK: usize = 1 << 18;

/// Chunk buffers in circulation between the reader and the voxel grid (bounds memory).
const CHUNKS_IN_FLIGHT: usize = 3;

/// Streams a scan file chunk by chunk into a voxel grid; meshes are repaired and sampled.
///
/// With more than one rayon thread the reader decodes on this thread while another voxelises
/// (chunks go over a bounded channel and their buffers come back over a return channel);
/// with one thread both run here, one chunk after the other. The grid sees the chunks in file
/// order either way, so the result does not depend on the thread count.
pub fn voxelise_scan(path: &Path, voxel: f64, progress: &dyn Progress) -> Result<VoxelisedScan> {
    let mut grid = crate::clean::voxel::VoxelGrid::new(voxel);
    let mut mesh_repair = None;
    let points_read = match read::open_scan(path)? {
        Scan::Points(mut src) => {
            progress.start("read", src.total_hint());
            let n = if rayon::current_num_threads() > 1 {
                stream_pipelined(src.as_mut(), &mut grid, progress)?
            } else {
                stream_inline(src.as_mut(), &mut grid, progress)?
            };
            progress.finish("read");
            n
        }
        Scan::Mesh(m) => {
            let (mesh, stats) = crate::repair::repair(&m.mesh, &Default::default());
            mesh_repair = Some(stats.to_string());
            progress.start("read", None);
            let mut chunk = PointChunk::default();
            let mut n = 0u64;
            for_mesh_samples(&mesh, voxel / 2.0, READ_CHUNK, &mut chunk, |c| {
                n += c.len() as u64;
                grid.add_chunk(c);
                progress.advance("read", c.len() as u64);
            });
            progress.finish("read");
            n
        }
    };
    if points_read == 0 {
        return Err(Error::unusable(path, "the scan has no points"));
    }
    Ok(VoxelisedScan {
        cloud: grid.finish(),
        points_read,
        mesh_repair,
    })
}

/// Reads and voxelises on the calling thread.
fn stream_inline(
    src: &mut dyn read::PointSource,
    grid: &mut VoxelGrid,
    progress: &dyn Progress,
) -> Result<u64> {
    let mut chunk = PointChunk::default();
    let mut total = 0u64;
    loop {
        chunk.clear();
        let n = src.read_chunk(READ_CHUNK, &mut chunk)?;
        if n == 0 {
            return Ok(total);
        }
        total += n as u64;
        grid.add_chunk(&chunk);
        progress.advance("read", n as u64);
    }
}

/// Reads on the calling thread while a scoped thread voxelises; buffers are recycled.
fn stream_pipelined(
    src: &mut dyn read::PointSource,
    grid: &mut VoxelGrid,
    progress: &dyn Progress,
) -> Result<u64> {
    let (full_tx, full_rx) = bounded::<PointChunk>(CHUNKS_IN_FLIGHT);
    let (empty_tx, empty_rx) = bounded::<PointChunk>(CHUNKS_IN_FLIGHT);
    std::thread::scope(|s| {
        s.spawn(move || {
            for chunk in full_rx {
                grid.add_chunk(&chunk);
                progress.advance("read", chunk.len() as u64);
                // The reader may have stopped; the buffer is then dropped.
                let _ = empty_tx.try_send(chunk);
            }
        });
        // `full_tx` moves into the reader and is dropped when it returns, which ends the voxel
        // loop before the scope joins it.
        read_chunks(src, full_tx, empty_rx)
    })
}

/// The reading half of [`stream_pipelined`]: fills recycled buffers and sends them on.
fn read_chunks(
    src: &mut dyn read::PointSource,
    full: Sender<PointChunk>,
    empty: Receiver<PointChunk>,
) -> Result<u64> {
    let mut total = 0u64;
    loop {
        let mut chunk = empty.try_recv().unwrap_or_default();
        chunk.clear();
        let n = src.read_chunk(READ_CHUNK, &mut chunk)?;
        if n == 0 {
            return Ok(total);
        }
        total += n as u64;
        if full.send(chunk).is_err() {
            return Err(Error::Usage("the voxel thread stopped early".into()));
        }
    }
}

/// Samples a mesh's triangles on a regular barycentric lattice at `spacing`, chunk by chunk:
/// deterministic, and dense enough that every voxel on the surface is hit.
fn for_mesh_samples(
    mesh: &Mesh,
    spacing: f64,
    chunk_len: usize,
    chunk: &mut PointChunk,
    mut emit: impl FnMut(&PointChunk),
) {
    chunk.clear();
    let tri = mesh.triangulated();
    for f in &tri.faces {
        let [a, b, c] = [0, 1, 2].map(|k| tri.positions[f.vertices[k] as usize]);
        let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
        let n = ((longest / spacing).ceil() as usize).clamp(1, 4096);
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                chunk.positions.push(a + (b - a) * s + (c - a) * t);
                if chunk.positions.len() >= chunk_len {
                    emit(chunk);
                    chunk.clear();
                }
            }
        }
    }
    if !chunk.is_empty() {
        emit(chunk);
        chunk.clear();
    }
}

/// Runs the whole check (no files written; see [`write_outputs`]).
pub fn check(opts: &CheckOptions, progress: &dyn Progress) -> Result<CheckOutcome> {
    if !(opts.voxel > 0.0 && opts.voxel <= 0.5) {
        return Err(Error::Usage(format!(
            "--voxel must be in (0, 0.5] m, got {}",
            opts.voxel
        )));
    }
    let mut timings = Vec::new();
    let t0 = Instant::now();
    // The design is prepared while the scan streams in (the slow, decode-bound part); with a
    // single thread allowed, one after the other.
    let prepare = || {
        let t = Instant::now();
        prepare_design(&opts.design, opts.zones.as_deref()).map(|d| (d, t.elapsed().as_secs_f64()))
    };
    let (design, scan) = if rayon::current_num_threads() > 1 {
        std::thread::scope(|s| {
            let d = s.spawn(prepare);
            let scan = voxelise_scan(&opts.scan, opts.voxel, progress);
            let design = d
                .join()
                .unwrap_or_else(|_| Err(Error::Usage("design preparation failed".into())));
            (design, scan)
        })
    } else {
        let design = prepare();
        (design, voxelise_scan(&opts.scan, opts.voxel, progress))
    };
    let (design, t_design) = design?;
    check_scope(&opts.scope, &design)?;
    let scan = scan?;
    timings.push(("design", t_design));
    timings.push(("read+voxel", t0.elapsed().as_secs_f64()));

    let t = Instant::now();
    progress.start("clean", Some(scan.cloud.len() as u64));
    let (cloud, clean_stats) = crate::clean::clean(
        scan.cloud,
        &crate::clean::CleanOptions {
            voxel: opts.voxel,
            ..Default::default()
        },
    );
    progress.finish("clean");
    if cloud.len() < 100 {
        return Err(Error::unusable(
            &opts.scan,
            format!("only {} usable points after cleaning", cloud.len()),
        ));
    }
    timings.push(("clean", t.elapsed().as_secs_f64()));

    let t = Instant::now();
    progress.start("register", None);
    let target = crate::register::sample_surfaces(&design.surfaces, 0.02);
    let ropts = crate::register::RegisterOptions {
        scan_path: opts.scan.clone(),
        facing_cell: (2.0 * opts.voxel).max(0.03),
        search_pose: !opts.scan_in_design_frame,
        ..Default::default()
    };
    let regs = crate::register::register_candidates(&cloud, &target, &ropts)?;
    progress.finish("register");
    timings.push(("register", t.elapsed().as_secs_f64()));

    // Poses the points alone cannot tell apart are each carried through segmentation,
    // location and matching; the one under which more design surfaces are found wins (the
    // best-registered first on a tie).
    let match_opts = crate::matching::MatchOptions::default();
    let mut stage = [0.0f64; 3];
    let mut best: Option<(crate::register::Registration, Placed)> = None;
    for reg in regs {
        let placed = place(
            &cloud,
            &reg,
            &design,
            opts,
            &match_opts,
            progress,
            &mut stage,
        );
        if best
            .as_ref()
            .is_none_or(|(_, b)| placed.found() > b.found())
        {
            best = Some((reg, placed));
        }
    }
    let Some((reg, placed)) = best else {
        return Err(Error::unusable(&opts.scan, "registration found no pose"));
    };
    for (name, secs) in ["segment", "locate", "match"].into_iter().zip(stage) {
        timings.push((name, secs));
    }
    let Placed {
        registered,
        regions,
        shifts,
        located,
        matching,
    } = placed;

    let t = Instant::now();
    let assigned: Vec<Vec<u32>> = matching
        .per_surface
        .iter()
        .map(|m| m.as_ref().map(|m| m.points.clone()).unwrap_or_default())
        .collect();
    let mopts = MeasureOptions {
        spacing: opts.voxel,
        search_margin: match_opts.footprint_margin,
        ..Default::default()
    };
    progress.start("measure", Some(design.surfaces.len() as u64));
    let measurements =
        measure::measure_located(&design.surfaces, &located, &registered, &assigned, &mopts);
    progress.finish("measure");
    timings.push(("measure", t.elapsed().as_secs_f64()));

    let t = Instant::now();
    let flat = judge::flatness::flatness_all(&located, &registered, &assigned, opts.voxel);
    let kinds = judge::sides::side_kinds(&design.surfaces);
    timings.push(("flatness", t.elapsed().as_secs_f64()));

    let surfaces: Vec<SurfaceReport> = design
        .surfaces
        .iter()
        .zip(&matching.per_surface)
        .zip(&measurements)
        .zip(kinds.into_iter().zip(flat))
        .map(|(((s, m), meas), (kinds, flat))| {
            let found = Found {
                m: m.as_ref(),
                meas: meas.as_ref(),
                kinds,
                flat,
                shift: shifts
                    .get(s.element)
                    .map_or_else(crate::geom::Vector3::zeros, |sh| sh.shift),
            };
            judge_surface(&design.design, s, found, &opts.rules, &mopts)
        })
        .collect();
    let mut surfaces = surfaces;
    for (r, s) in surfaces.iter_mut().zip(&design.surfaces) {
        r.in_scope = opts.scope.contains(surface_names(&design.design, s));
    }
    let summary = Summary::from_surfaces(
        &surfaces,
        matching.unmatched_regions.len(),
        share_on_design(&assigned, registered.len()),
        &opts.rules.evidence,
        (!opts.scope.is_whole()).then(|| opts.scope.patterns.clone()),
    );
    let report = Report {
        schema: report::SCHEMA,
        design: report::DesignInfo {
            path: opts.design.display().to_string(),
            elements: design.design.elements.len(),
            surfaces: design.surfaces.len(),
            skipped_entities: is_ifc(&opts.design).then_some(design.skipped.len()),
        },
        scan: report::ScanInfo {
            path: opts.scan.display().to_string(),
            points_read: scan.points_read,
            points_used: registered.len() as u64,
        },
        registration: report::RegistrationInfo {
            // Full precision: the rotation applies to georeferenced scan coordinates (~10^6 m),
            // where rounding an entry to 1e-7 would move the building by decimetres.
            transform: iso_to_rows(&reg.transform),
            rmse_m: report::r6(reg.rmse_m),
            fitness: report::r6(reg.fitness),
            iterations: reg.iterations,
        },
        surfaces,
        summary,
        rules: report::RulesInfo::of(&opts.rules),
        processing: ProcessingInfo {
            voxel_m: opts.voxel,
            outliers_removed: clean_stats.removed_outliers as u64,
            regions: regions.len(),
            scan_mesh_repair: scan.mesh_repair,
        },
    };
    Ok(CheckOutcome {
        report,
        timings,
        registered,
        surfaces: design.surfaces,
        assigned,
        skipped: design.skipped,
    })
}

/// The names `--scope` matches a surface by: its element's name, GlobalId and IFC class, its
/// zone and zone kind.
fn surface_names<'a>(design: &'a Design, s: &'a Surface) -> Vec<&'a str> {
    let mut names = Vec::with_capacity(5);
    if let Some(e) = design.elements.get(s.element) {
        names.push(e.name.as_str());
        names.extend(e.ifc_guid.as_deref());
        names.extend(e.ifc_class.as_deref());
    }
    names.extend(s.zone.as_deref());
    names.extend(s.zone_kind.map(|k| match k {
        crate::design::ZoneKind::Exterior => "exterior",
        crate::design::ZoneKind::Interior => "interior",
    }));
    names
}

/// Fails when a `--scope` pattern names nothing in the design (a typo would otherwise judge
/// an empty scope, which can only be inconclusive, after the whole run).
fn check_scope(scope: &Scope, design: &PreparedDesign) -> Result<()> {
    let stray = scope.unmatched(
        design
            .surfaces
            .iter()
            .map(|s| surface_names(&design.design, s)),
    );
    match stray.first() {
        None => Ok(()),
        Some(p) => Err(Error::Usage(format!(
            "--scope '{p}' matches no zone, element, GlobalId or IFC class of the design"
        ))),
    }
}

/// Share of the registered points that some matched surface claimed.
fn share_on_design(assigned: &[Vec<u32>], points: usize) -> f64 {
    if points == 0 {
        return 0.0;
    }
    let mut on = vec![false; points];
    for &i in assigned.iter().flatten() {
        if let Some(f) = on.get_mut(i as usize) {
            *f = true;
        }
    }
    on.iter().filter(|&&f| f).count() as f64 / points as f64
}

/// The scan under one registration: in the design frame, segmented, its elements located and
/// its regions matched to the design surfaces.
struct Placed {
    registered: PointCloud,
    regions: Vec<crate::segment::cloud::Region>,
    shifts: Vec<crate::locate::ElementShift>,
    located: Vec<Surface>,
    matching: crate::matching::Matching,
}

impl Placed {
    /// Design surfaces matched.
    fn found(&self) -> usize {
        self.matching.per_surface.iter().flatten().count()
    }
}

/// Segments, locates and matches the scan under `reg`, adding each stage's seconds to `stage`.
fn place(
    cloud: &PointCloud,
    reg: &crate::register::Registration,
    design: &PreparedDesign,
    opts: &CheckOptions,
    match_opts: &crate::matching::MatchOptions,
    progress: &dyn Progress,
    stage: &mut [f64; 3],
) -> Placed {
    // Everything downstream works in the design frame.
    let registered = transform_cloud(cloud, &reg.local_transform);

    let t = Instant::now();
    progress.start("segment", Some(registered.len() as u64));
    let regions = crate::segment::cloud::grow_regions(
        &registered,
        &crate::segment::cloud::RegionOptions {
            radius: 2.5 * opts.voxel,
            ..Default::default()
        },
    );
    progress.finish("segment");
    stage[0] += t.elapsed().as_secs_f64();

    // Elements built far from their design position are matched and measured where they stand.
    let t = Instant::now();
    progress.start("locate", Some(design.design.elements.len() as u64));
    let shifts = crate::locate::locate_elements(
        &design.surfaces,
        &registered,
        design.design.elements.len(),
        &Default::default(),
    );
    let located = crate::locate::displaced(&design.surfaces, &shifts);
    progress.finish("locate");
    stage[1] += t.elapsed().as_secs_f64();

    let t = Instant::now();
    progress.start("match", Some(design.surfaces.len() as u64));
    let matching = crate::matching::match_surfaces(&located, &registered, &regions, match_opts);
    progress.finish("match");
    stage[2] += t.elapsed().as_secs_f64();
    Placed {
        registered,
        regions,
        shifts,
        located,
        matching,
    }
}

fn transform_cloud(cloud: &PointCloud, iso: &Isometry3<f64>) -> PointCloud {
    PointCloud {
        frame: Default::default(),
        positions: cloud.positions.iter().map(|p| iso * p).collect(),
        normals: cloud.normals.iter().map(|n| iso.rotation * n).collect(),
    }
}

/// What the scan says about one surface, for judging.
struct Found<'a> {
    m: Option<&'a crate::matching::SurfaceMatch>,
    meas: Option<&'a Measurement>,
    kinds: [judge::SideKind; 2],
    flat: Option<judge::flatness::FlatnessReport>,
    /// Where its element was located, relative to the design.
    shift: crate::geom::Vector3<f64>,
}

fn judge_surface(
    design: &Design,
    s: &Surface,
    found: Found<'_>,
    rules: &Rules,
    mopts: &MeasureOptions,
) -> SurfaceReport {
    let mut r = report::design_surface_report(design, s);
    let design_dims = s.dims();
    let el = design.elements.get(s.element);
    let (name, class) = (
        el.map(|e| e.name.as_str()).unwrap_or_default(),
        el.and_then(|e| e.ifc_class.as_deref()),
    );
    let limits = [0, 1].map(|k| rules.side_limits(name, class, found.kinds[k], design_dims[k]));
    r.side_kinds = Some(found.kinds);
    r.limits_m = Some(
        limits
            .clone()
            .map(|l| l.into_iter().map(report::r6).collect()),
    );
    let (Some(m), Some(meas)) = (found.m, found.meas) else {
        if let Some(m) = found.m {
            r.scan_region = Some(m.region_label.clone());
            r.match_distance_m = Some(report::r6(m.distance));
            r.status = Status::InsufficientCoverage;
        }
        return r;
    };
    r.scan_region = Some(m.region_label.clone());
    r.match_distance_m = Some(report::r6(m.distance));
    r.coverage = Some(report::r6(meas.coverage));
    // Measured from where the element was located; reported from where it was designed.
    r.offset_m = Some(report::r6(meas.offset + s.frame.normal.dot(&found.shift)));
    if found.shift != crate::geom::Vector3::zeros() {
        r.element_shift_m = Some([0, 1, 2].map(|k| report::r6(found.shift[k])));
    }
    r.built_dims_m = Some(meas.built.map(|b| b.map(report::r6)));
    r.delta_m = Some([0, 1].map(|k| meas.built[k].map(|b| report::r6(b - design_dims[k]))));
    r.delta_pct = Some([0, 1].map(|k| {
        meas.built[k]
            .filter(|_| design_dims[k] > 0.0)
            .map(|b| report::r6((b - design_dims[k]) / design_dims[k] * 100.0))
    }));
    r.uncertainty_m = Some(meas.uncertainty.map(report::r6));
    r.ends = Some(meas.ends);
    r.flatness = found.flat;
    if let (Some(f), Some((row_name, row))) = (
        r.flatness.as_mut(),
        rules.flatness_row(name, class, s.frame.normal.z),
    ) {
        f.judge(row_name, row);
    }
    if meas.coverage < mopts.min_coverage || meas.built.iter().all(Option::is_none) {
        r.status = Status::InsufficientCoverage;
        return r;
    }
    let mut sides: Vec<judge::SideJudgement> = (0..2)
        .map(|k| match meas.built[k] {
            Some(b) => judge::judge_limits(&limits[k], design_dims[k], b, meas.uncertainty[k]),
            None => judge::SideJudgement {
                verdict: Verdict::Undecidable,
                foul: 0,
                foul_raw: 0,
            },
        })
        .collect();
    // A flatness limit is one more limit of the surface (packs without one never judge it).
    if let Some(v) = r.flatness.as_ref().and_then(|f| f.verdict) {
        let foul = u8::from(v == Verdict::OutOfLimits);
        sides.push(judge::SideJudgement {
            verdict: v,
            foul,
            foul_raw: foul,
        });
    }
    let j = judge::combine(&sides);
    r.foul = Some(j.foul);
    r.status = match j.verdict {
        Verdict::Ok => Status::Ok,
        Verdict::Undecidable => Status::Undecidable,
        Verdict::OutOfLimits => Status::OutOfLimits,
    };
    r
}

/// Prefix of the staging folders inside `--out`; the writing process's id follows it, so that a
/// later run can tell a folder left by a killed run from one that a live run is filling.
const STAGING_PREFIX: &str = ".plumb-out.";

/// How old a staging folder without a readable process id must be before it counts as left
/// behind, seconds: no run spends a day writing its reports.
const STALE_STAGING_S: u64 = 24 * 3600;

fn staging_dir(out: &Path) -> Result<tempfile::TempDir> {
    tempfile::Builder::new()
        .prefix(&format!("{STAGING_PREFIX}{}.", std::process::id()))
        .tempdir_in(out)
        .map_err(|e| Error::io(out, e))
}

/// Makes `--out` ready before any stage runs, so that a typo costs nothing: creates it, proves
/// it writable (a staging folder is made and removed), and removes the staging folders that
/// killed runs left behind (plumb's own prefix only, and never a live run's).
pub fn prepare_out(out: &Path) -> Result<()> {
    if out.exists() && !out.is_dir() {
        return Err(Error::Usage(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    drop(staging_dir(out)?);
    let Ok(entries) = std::fs::read_dir(out) else {
        return Ok(());
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(STAGING_PREFIX)) else {
            continue;
        };
        if entry.file_type().is_ok_and(|t| t.is_dir()) && staging_is_stale(rest, &entry) {
            // Best effort: a folder that cannot be removed now is tried again next run.
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
    Ok(())
}

/// Whether the staging folder whose name continues with `rest` was left by a run that ended.
fn staging_is_stale(rest: &str, entry: &std::fs::DirEntry) -> bool {
    let pid = rest.split('.').next().and_then(|p| p.parse::<u32>().ok());
    let proc_fs = Path::new("/proc/self").exists();
    match pid {
        Some(pid) if pid == std::process::id() => false,
        Some(pid) if proc_fs => !Path::new(&format!("/proc/{pid}")).exists(),
        _ => entry
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age.as_secs() > STALE_STAGING_S),
    }
}

/// Fails, naming the file, when an input cannot be read; runs before any stage so that a
/// missing file is reported at once (metadata only: a FIFO is not opened here).
pub fn check_inputs(opts: &CheckOptions) -> Result<()> {
    let inputs = [Some(&opts.design), Some(&opts.scan), opts.zones.as_ref()];
    for p in inputs.into_iter().flatten() {
        let m = std::fs::metadata(p).map_err(|e| Error::io(p, e))?;
        if m.is_dir() {
            return Err(Error::input(p, None, "is a directory, not a file"));
        }
    }
    Ok(())
}

/// Writes every report file into `out` (created if missing): `report.json`, `surfaces.csv`,
/// `report.html`, `deviations.ply`, `design_foul.ply`, `issues.bcfzip`. They are all written
/// into a staging folder inside `out` first and moved into place only when every one of them
/// is complete, so an error leaves no half-written or mismatched set behind.
pub fn write_outputs(out: &Path, outcome: &CheckOutcome) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let stage = staging_dir(out)?;
    let created = std::fs::metadata(&outcome.report.scan.path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_secs());
    let names = report::write_all(
        stage.path(),
        &report::ReportInputs {
            report: &outcome.report,
            positions: &outcome.registered.positions,
            surfaces: &outcome.surfaces,
            assigned: &outcome.assigned,
            created_unix_s: created,
        },
    )?;
    for name in names {
        let from = stage.path().join(name);
        // Temporary files are private (0600); reports are for sharing.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&from, std::fs::Permissions::from_mode(0o644))
                .map_err(|e| Error::io(&from, e))?;
        }
        let to = out.join(name);
        std::fs::rename(&from, &to).map_err(|e| Error::io(&to, e))?;
    }
    Ok(())
}
