//! The check pipeline: the one entry point that the CLI, the tests and the benches call.
//!
//! Two branches run at once: the scan streams through the voxel grid on one thread while the
//! design is prepared (repair, visible surfaces, zones) on another; then clean, register,
//! segment, locate, match, measure and judge run on the joined data, one stage after the
//! other, each timed by one [`StageClock`].

mod design;
mod out;
mod scan;

pub use design::{prepare_design, read_design, PreparedDesign};
pub use out::{check_inputs, prepare_out, scan_files, write_outputs};
pub use scan::{voxelise_scan, voxelise_scans, VoxelisedScan, READ_CHUNK};

use crate::clean::resolution::WorkingResolution;
use crate::cloud::PointCloud;
use crate::design::{measurable, Design, Surface};
use crate::error::{Error, Result};
use crate::geom::{iso_to_rows, Isometry3, Vector3};
use crate::judge::{self, Rules, Scope, SurfaceEvidence};
use crate::matching::{MatchOptions, Matching};
use crate::measure::{self, MeasureOptions, Measurement};
use crate::progress::{Progress, StageClock};
use crate::register::Registration;
use crate::report::{self, ProcessingInfo, Report, Summary, SurfaceReport};
use std::path::PathBuf;
use std::time::Instant;

/// What to check and how.
#[derive(Debug, Clone)]
pub struct CheckOptions {
    /// The as-designed model: `.obj` (one group per element) or `.ifc`.
    pub design: PathBuf,
    /// The as-built capture: a file, or a folder of station files.
    pub scan: PathBuf,
    /// Further station files or folders, streamed after `scan` into the same voxel grid: the
    /// stations of one survey, already registered to each other.
    pub more_scans: Vec<PathBuf>,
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
    /// Memory budget for the scan's points, in the voxel grid and every stage after it, bytes
    /// (`--memory`): a scan that would need more is worked at a coarser voxel
    /// ([`crate::clean::resolution`]).
    pub memory_budget: u64,
}

impl CheckOptions {
    /// Options with the defaults: `greek-nok` rules, 2 cm voxels.
    pub fn new(design: impl Into<PathBuf>, scan: impl Into<PathBuf>) -> Self {
        CheckOptions {
            design: design.into(),
            scan: scan.into(),
            more_scans: Vec::new(),
            zones: None,
            rules: Rules::greek_nok(),
            voxel: 0.02,
            scan_in_design_frame: false,
            scope: Scope::default(),
            memory_budget: DEFAULT_MEMORY_BUDGET,
        }
    }
}

/// The default `--memory`: 1 GiB, what a site laptop spares beside the viewer it runs.
pub const DEFAULT_MEMORY_BUDGET: u64 = 1 << 30;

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
    /// Signed distance of each registered point to the design, metres (the heat maps).
    pub deviations: Vec<f32>,
    /// What an IFC design could not build and the check therefore left out (entity, type, why).
    pub skipped: Vec<String>,
}

/// Runs the whole check (no files written; see [`write_outputs`]).
///
/// ```no_run
/// use plumb::check::{check, CheckOptions};
/// use plumb::progress::Silent;
///
/// let opts = CheckOptions::new("design.ifc", "scan.laz");
/// let outcome = check(&opts, &Silent)?;
/// println!("{:?}: {}", outcome.report.summary.verdict, outcome.report.summary.reason);
/// # Ok::<(), plumb::Error>(())
/// ```
pub fn check(opts: &CheckOptions, progress: &dyn Progress) -> Result<CheckOutcome> {
    if !(opts.voxel > 0.0 && opts.voxel <= 0.5) {
        return Err(Error::Usage(format!(
            "--voxel must be in (0, 0.5] m, got {}",
            opts.voxel
        )));
    }
    let mut clock = StageClock::new(progress);
    let (design, scan) = read_inputs(opts, &mut clock)?;
    let resolution = working_resolution(opts, &scan, clock.progress());
    // Every stage from here on works at the working voxel.
    let working = CheckOptions {
        voxel: resolution.voxel_m,
        ..opts.clone()
    };
    let opts = &working;
    let (cloud, clean_stats) = clock.run("clean", Some(scan.cloud.len() as u64), || {
        let copts = crate::clean::CleanOptions {
            voxel: opts.voxel,
            ..Default::default()
        };
        crate::clean::clean(scan.cloud, &copts)
    });
    if cloud.len() < 100 {
        return Err(Error::unusable(
            &opts.scan,
            format!("only {} usable points after cleaning", cloud.len()),
        ));
    }
    let unmeasurable = measurable::classify(
        &design.surfaces,
        &measurable::MeasurableOptions::at_voxel(opts.voxel),
    );
    let regs = clock.run("register", None, || {
        register_seen(&cloud, &design.surfaces, &unmeasurable, opts)
    })?;
    let match_opts = MatchOptions::default();
    let place = |reg: &Registration, clock: &mut StageClock<'_>| {
        place(
            &cloud,
            reg,
            &design,
            &unmeasurable,
            opts,
            &match_opts,
            clock,
        )
    };
    let Some((reg, placed)) =
        crate::register::best_pose(regs, |reg| place(reg, &mut clock), Placed::found)
    else {
        return Err(Error::unusable(&opts.scan, "registration found no pose"));
    };
    let assigned: Vec<Vec<u32>> = (placed.matching.per_surface.iter())
        .map(|m| m.as_ref().map(|m| m.points.clone()).unwrap_or_default())
        .collect();
    let mopts = MeasureOptions {
        spacing: opts.voxel,
        voxel: opts.voxel,
        search_margin: match_opts.footprint_margin,
        ..Default::default()
    };
    let (surfaces, located, registered) = (&design.surfaces, &placed.located, &placed.registered);
    let measurements = clock.run("measure", Some(surfaces.len() as u64), || {
        measure::measure_located(surfaces, located, registered, &assigned, &mopts)
    });
    let (flat, kinds) = clock.time("flatness", || {
        let flat = judge::flatness::flatness_all(located, registered, &assigned, opts.voxel);
        (flat, judge::sides::side_kinds(surfaces))
    });
    let judged = judge_surfaces(
        &design,
        &placed,
        &measurements,
        (kinds, flat, &unmeasurable),
        opts,
        &mopts,
    );
    let deviations = clock.time("deviations", || {
        measure::deviation::point_distances(&registered.positions, surfaces, &assigned)
    });
    let counts = Counts {
        points_read: scan.points_read,
        outliers_removed: clean_stats.removed_outliers as u64,
        mesh_repair: scan.mesh_repair,
        resolution,
        files: scan.files,
    };
    let report = assemble_report(opts, &design, &reg, &placed, judged, &assigned, counts);
    Ok(CheckOutcome {
        report,
        timings: clock.into_timings(),
        registered: placed.registered,
        surfaces: design.surfaces,
        assigned,
        deviations,
        skipped: design.skipped,
    })
}

/// The resolution the grid worked the scan at within the memory budget; said when coarser
/// than asked.
fn working_resolution(
    opts: &CheckOptions,
    scan: &VoxelisedScan,
    progress: &dyn Progress,
) -> WorkingResolution {
    let resolution = WorkingResolution::new(
        opts.voxel,
        opts.memory_budget,
        scan.voxel,
        scan.cloud.len() as u64,
    );
    if resolution.coarsened() {
        progress.note(&format!(
            "working resolution {:.1} cm: the scan at {:.1} cm exceeds the {} MiB budget",
            resolution.voxel_m * 100.0,
            opts.voxel * 100.0,
            resolution.memory_budget_mib
        ));
    }
    resolution
}

/// Registers the cleaned scan onto the design surfaces a station can see: a buried footing's
/// underside would otherwise take the ground plane.
fn register_seen(
    cloud: &PointCloud,
    surfaces: &[Surface],
    unmeasurable: &[Option<measurable::Unmeasurable>],
    opts: &CheckOptions,
) -> Result<Vec<Registration>> {
    let seen: Vec<Surface> = (surfaces.iter().zip(unmeasurable))
        .filter(|(_, u)| measurable::visible(**u))
        .map(|(s, _)| s.clone())
        .collect();
    let target = crate::register::sample_surfaces(&seen, 0.02);
    let ropts = crate::register::RegisterOptions {
        scan_path: opts.scan.clone(),
        facing_cell: (2.0 * opts.voxel).max(0.03),
        search_pose: !opts.scan_in_design_frame,
        ..Default::default()
    };
    crate::register::register_candidates(cloud, &target, &ropts)
}

/// The two input branches: the design is prepared while the scan streams in (the slow,
/// decode-bound part); with a single thread allowed, one after the other.
fn read_inputs(
    opts: &CheckOptions,
    clock: &mut StageClock<'_>,
) -> Result<(PreparedDesign, VoxelisedScan)> {
    let progress = clock.progress();
    let files = scan_files(opts)?;
    let max_voxels = usize::try_from(crate::clean::resolution::max_points(opts.memory_budget))
        .unwrap_or(usize::MAX);
    let t0 = Instant::now();
    let prepare = || {
        let t = Instant::now();
        prepare_design(&opts.design, opts.zones.as_deref()).map(|d| (d, t.elapsed().as_secs_f64()))
    };
    let (design, scan) = if rayon::current_num_threads() > 1 {
        std::thread::scope(|s| {
            let d = s.spawn(prepare);
            let scan = voxelise_scans(&files, opts.voxel, max_voxels, progress);
            let design = d
                .join()
                .unwrap_or_else(|_| Err(Error::Usage("design preparation failed".into())));
            (design, scan)
        })
    } else {
        let design = prepare();
        (
            design,
            voxelise_scans(&files, opts.voxel, max_voxels, progress),
        )
    };
    let (design, t_design) = design?;
    check_scope(&opts.scope, &design)?;
    let scan = scan?;
    clock.record("design", t_design);
    clock.record("read+voxel", t0.elapsed().as_secs_f64());
    Ok((design, scan))
}

/// Per design surface: side kinds, flatness and why it cannot be measured.
type PerSurface<'a> = (
    Vec<[judge::SideKind; 2]>,
    Vec<Option<judge::flatness::FlatnessReport>>,
    &'a [Option<measurable::Unmeasurable>],
);

/// Judges every surface on what the stages found, and marks those `--scope` leaves out.
fn judge_surfaces(
    design: &PreparedDesign,
    placed: &Placed,
    measurements: &[Option<Measurement>],
    (kinds, flat, unmeasurable): PerSurface<'_>,
    opts: &CheckOptions,
    mopts: &MeasureOptions,
) -> Vec<SurfaceReport> {
    (design.surfaces.iter().enumerate())
        .zip(kinds.into_iter().zip(flat))
        .map(|((i, s), (kinds, flat))| {
            let ev = SurfaceEvidence {
                matched: placed.matching.per_surface.get(i).and_then(Option::as_ref),
                measured: measurements.get(i).and_then(Option::as_ref),
                kinds,
                shift: (placed.shifts.get(s.element)).map_or_else(Vector3::zeros, |sh| sh.shift),
                unmeasurable: unmeasurable.get(i).copied().flatten(),
            };
            let j = judge::judge_surface(
                &design.design,
                s,
                &ev,
                flat,
                &opts.rules,
                mopts.min_coverage,
            );
            let mut r = report::surface_report(&design.design, s, &ev, j);
            r.end_evidence = ev
                .measured
                .map(|m| report::end_reports(m, &design.surfaces));
            r.in_scope = opts.scope.contains(surface_names(&design.design, s));
            r
        })
        .collect()
}

/// What the scan branch and the cleaning counted, for the report.
struct Counts {
    points_read: u64,
    outliers_removed: u64,
    mesh_repair: Option<String>,
    resolution: WorkingResolution,
    files: Vec<(PathBuf, u64)>,
}

/// The report of a finished check, from what the stages computed.
fn assemble_report(
    opts: &CheckOptions,
    design: &PreparedDesign,
    reg: &Registration,
    placed: &Placed,
    surfaces: Vec<SurfaceReport>,
    assigned: &[Vec<u32>],
    counts: Counts,
) -> Report {
    let summary = Summary::from_surfaces(
        &surfaces,
        placed.matching.unmatched_regions.len(),
        share_on_design(assigned, placed.registered.len()),
        &opts.rules.evidence,
        (!opts.scope.is_whole()).then(|| opts.scope.patterns.clone()),
    );
    Report {
        schema: report::SCHEMA,
        design: report::DesignInfo {
            path: opts.design.display().to_string(),
            elements: design.design.elements.len(),
            surfaces: design.surfaces.len(),
            skipped_entities: design::is_ifc(&opts.design).then_some(design.skipped.len()),
        },
        scan: report::ScanInfo {
            path: opts.scan.display().to_string(),
            points_read: counts.points_read,
            points_used: placed.registered.len() as u64,
            files: if counts.files.len() > 1 {
                (counts.files.iter())
                    .map(|(p, n)| report::ScanFileInfo {
                        path: p.display().to_string(),
                        points_read: *n,
                    })
                    .collect()
            } else {
                Vec::new()
            },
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
            outliers_removed: counts.outliers_removed,
            regions: placed.regions.len(),
            scan_mesh_repair: counts.mesh_repair,
            resolution: counts.resolution,
        },
    }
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
    matching: Matching,
}

impl Placed {
    /// Design surfaces matched.
    fn found(&self) -> usize {
        self.matching.per_surface.iter().flatten().count()
    }
}

/// Segments, locates and matches the scan under `reg`.
fn place(
    cloud: &PointCloud,
    reg: &Registration,
    design: &PreparedDesign,
    unmeasurable: &[Option<measurable::Unmeasurable>],
    opts: &CheckOptions,
    match_opts: &MatchOptions,
    clock: &mut StageClock<'_>,
) -> Placed {
    // Everything downstream works in the design frame.
    let registered = transform_cloud(cloud, &reg.local_transform);
    let regions = clock.run("segment", Some(registered.len() as u64), || {
        let ropts = crate::segment::cloud::RegionOptions {
            radius: 2.5 * opts.voxel,
            ..Default::default()
        };
        crate::segment::cloud::grow_regions(&registered, &ropts)
    });
    // Elements built far from their design position are matched and measured where they stand.
    let elements = design.design.elements.len();
    let (shifts, located) = clock.run("locate", Some(elements as u64), || {
        let shifts = crate::locate::locate_elements(
            &design.surfaces,
            &registered,
            elements,
            &Default::default(),
        );
        let located = crate::locate::displaced(&design.surfaces, &shifts);
        (shifts, located)
    });
    // What no station can see takes no region. A narrow surface stays: it claims its own
    // points, which would otherwise stretch the neighbour they were merged into.
    let kept: Vec<usize> = (0..located.len())
        .filter(|&i| measurable::visible(unmeasurable.get(i).copied().flatten()))
        .collect();
    let matching = clock.run("match", Some(kept.len() as u64), || {
        let sub: Vec<Surface> = kept.iter().map(|&i| located[i].clone()).collect();
        let mut m = crate::matching::match_surfaces(&sub, &registered, &regions, match_opts);
        let mut per_surface = vec![None; located.len()];
        for (&i, sm) in kept.iter().zip(std::mem::take(&mut m.per_surface)) {
            per_surface[i] = sm;
        }
        m.per_surface = per_surface;
        m
    });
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{Element, ZoneKind};

    fn one_wall() -> PreparedDesign {
        let design = Design {
            elements: vec![Element {
                name: "w1".into(),
                mesh: Default::default(),
                ifc_guid: Some("2O2Fr$t4X7Zf8NOew3FLOH".into()),
                ifc_class: Some("IfcWall".into()),
                storey: None,
            }],
        };
        let mut s = crate::measure::deviation::tests::square_with_hole();
        s.zone = Some("z_ext_1".into());
        s.zone_kind = Some(ZoneKind::Exterior);
        PreparedDesign {
            design,
            surfaces: vec![s],
            skipped: Vec::new(),
            zones: Vec::new(),
        }
    }

    #[test]
    fn scope_names_are_element_guid_class_and_zone() {
        let d = one_wall();
        let names = surface_names(&d.design, &d.surfaces[0]);
        assert_eq!(
            names,
            [
                "w1",
                "2O2Fr$t4X7Zf8NOew3FLOH",
                "IfcWall",
                "z_ext_1",
                "exterior"
            ]
        );
        let scope = |p: &str| Scope {
            patterns: vec![p.into()],
        };
        assert!(check_scope(&scope("IfcWall"), &d).is_ok());
        assert!(check_scope(&Scope::default(), &d).is_ok());
        // A typo is refused before any stage runs, naming the pattern.
        let err = check_scope(&scope("z_in_7"), &d).unwrap_err().to_string();
        assert!(err.contains("z_in_7"), "{err}");
    }

    #[test]
    fn share_on_design_counts_each_point_once() {
        // Point 1 is claimed twice, 9 is out of range (ignored), 2 and 3 by nobody.
        let assigned = vec![vec![0, 1], vec![1, 9]];
        assert_eq!(share_on_design(&assigned, 4), 0.5);
        assert_eq!(share_on_design(&assigned, 0), 0.0);
    }

    #[test]
    fn a_voxel_outside_its_range_is_a_usage_error() {
        let mut opts = CheckOptions::new("missing.obj", "missing.las");
        opts.voxel = 0.0;
        let err = check(&opts, &crate::progress::Silent).unwrap_err();
        assert!(matches!(err, Error::Usage(_)), "{err}");
    }
}
