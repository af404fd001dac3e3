//! The plumb command line: parses arguments, drives progress bars, maps errors to exit codes
//! (0 checked and compliant, 1 checked and out of limits, 2 bad input or usage, 3 checked but
//! inconclusive).

mod commands;

use clap::{Parser, Subcommand};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use plumb::check::{self, CheckOptions};
use plumb::judge::{CheckVerdict, Rules};
use plumb::progress::{Progress, Silent};
use std::collections::HashMap;
use std::fmt::Write as FmtWrite;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;

// glibc's allocator serialises the many small per-neighbourhood buffers of the parallel stages
// on its arena locks (8 % of a 10 M-point check went to its lock and free paths).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser)]
#[command(
    name = "plumb",
    version,
    about = "Checks an as-built scan against its as-designed BIM"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Register the scan to the design, measure every design surface and judge it.
    Check {
        /// As-designed model: .obj (one group per element) or .ifc.
        #[arg(long)]
        design: PathBuf,
        /// As-built capture: .las .laz .ply .e57 .xyz .txt point clouds, or .obj/.ply meshes;
        /// several files or folders (`--scan a.laz b.laz`, or repeated) are the stations of one
        /// survey, already registered to each other, streamed into one grid.
        #[arg(long, num_args = 1.., required = true)]
        scan: Vec<PathBuf>,
        /// Output directory for report.json, surfaces.csv and the other reports.
        #[arg(long)]
        out: PathBuf,
        /// Zone model: .obj whose groups z_ext* / z_in* are the envelope and the rooms.
        #[arg(long)]
        zones: Option<PathBuf>,
        /// Tolerance rules: a pack name (greek-nok, din18202, usibd-loa; see `plumb rules`) or a
        /// TOML rules file.
        #[arg(long, default_value = "greek-nok")]
        rules: String,
        /// Voxel size for downsampling the scan, metres.
        #[arg(long, default_value_t = 0.02)]
        voxel: f64,
        /// The scan is already in the design's coordinates (same survey control): refine the
        /// pose only, never search it.
        #[arg(long)]
        scan_in_design_frame: bool,
        /// Judge only these surfaces: zone names, `exterior`/`interior`, element names,
        /// GlobalIds or IFC classes (comma-separated or repeated; `*` wildcards), e.g. the room a
        /// scan covers. The rest is still measured and listed, outside the verdict.
        #[arg(long, value_delimiter = ',')]
        scope: Vec<String>,
        /// Print the evidence behind these surfaces' verdicts (surface ids as in report.json,
        /// comma-separated or repeated): which plane or edge placed each end, where, how sure.
        #[arg(long, value_delimiter = ',')]
        explain: Vec<String>,
        /// Hide the progress bars.
        #[arg(long)]
        no_progress: bool,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Memory budget for the scan's points, in the voxel grid and every stage after it, e.g.
        /// 1GiB, 800MiB, 2G (a bare number is MiB): a denser or larger scan is worked at a
        /// coarser voxel, which the report records.
        #[arg(long, default_value = "1GiB", value_parser = parse_memory)]
        memory: u64,
    },
    /// Print the evidence behind surfaces' verdicts from a saved report.json.
    Explain {
        /// A report written by `plumb check`.
        #[arg(long)]
        report: PathBuf,
        /// Surface ids, as in the report.
        #[arg(required = true)]
        surfaces: Vec<String>,
    },
    /// Print the design's visible surfaces (or a group-less mesh's coplanar regions).
    Surfaces {
        /// Design model (.obj) or a mesh without groups.
        #[arg(long)]
        design: PathBuf,
        /// Zone model (.obj with z_ext*/z_in* groups).
        #[arg(long)]
        zones: Option<PathBuf>,
        /// Print JSON: {"elements": [...], "surfaces": [...]}.
        #[arg(long)]
        json: bool,
    },
    /// Weld duplicate vertices, drop degenerate and duplicate faces; write the result.
    Repair {
        /// Input mesh (.obj or .ply).
        input: PathBuf,
        /// Output mesh (.obj or .ply, by extension).
        output: PathBuf,
        /// Welding tolerance, metres.
        #[arg(long, default_value_t = 0.001)]
        weld_tol: f64,
        /// Faces smaller than this are dropped, m².
        #[arg(long, default_value_t = 1e-8)]
        min_area: f64,
    },
    /// List the tolerance rule packs, or print one as TOML (a starting point for a rules file).
    Rules {
        /// Pack to print.
        name: Option<String>,
    },
    /// Simulate a terrestrial laser scan of a design (ray-cast stations, range noise,
    /// outliers, a ground plane): writes the scan and, per design surface, what the stations see.
    Simulate(SimulateArgs),
    /// Generate the thesis case study, scan it, and check it: a complete run with no inputs.
    Demo {
        /// Where to write the generated inputs and the report.
        #[arg(long, default_value = "plumb-demo")]
        out: PathBuf,
        /// Which as-built variant of the thesis building (1-4).
        #[arg(long, default_value_t = 3)]
        case: u8,
        /// Hide the progress bars.
        #[arg(long)]
        no_progress: bool,
    },
}

/// The arguments of `plumb simulate`.
#[derive(clap::Args)]
struct SimulateArgs {
    /// Design model: .ifc or .obj (one group per element).
    #[arg(long)]
    design: PathBuf,
    /// Zone model (.obj with z_in* rooms): rooms get a station each.
    #[arg(long)]
    zones: Option<PathBuf>,
    /// Planned stations, one per line (`x y z` or `name x y z`, design frame, metres);
    /// default: 8 round the design and one per room.
    #[arg(long)]
    stations: Option<PathBuf>,
    /// The scan to write: .las, .laz or .ply.
    #[arg(long)]
    scan: PathBuf,
    /// The truth to write (JSON): per design surface, its points and seen share.
    #[arg(long)]
    truth: PathBuf,
    /// Angular step of each station's ray grid, degrees.
    #[arg(long, default_value_t = 0.2)]
    step: f64,
    /// Range noise (standard deviation along the ray), metres.
    #[arg(long, default_value_t = 0.003)]
    noise: f64,
    /// Share of the returns that are outliers.
    #[arg(long, default_value_t = 0.005)]
    outliers: f64,
    /// No ground plane.
    #[arg(long)]
    no_ground: bool,
    /// Seed of the noise and outliers.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Turn the scanner's frame by this yaw about the design's origin, degrees (an
    /// unregistered survey); the truth gives the transform back.
    #[arg(long, default_value_t = 0.0)]
    yaw: f64,
    /// Then move it by this offset, `x,y,z` metres (e.g. a georeferenced survey's 10^5 m).
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 0.0, 0.0])]
    offset: Vec<f64>,
    /// Build the whole building scaled along a design axis about its minimum on that axis,
    /// `AXIS=FACTOR` (e.g. `x=1.03`); once per axis.
    #[arg(long, value_name = "AXIS=FACTOR")]
    scale: Vec<String>,
    /// Build an element (by name or IFC GlobalId) translated, `ELEMENT=dx,dy,dz` metres;
    /// repeatable.
    #[arg(long = "move", value_name = "ELEMENT=DX,DY,DZ")]
    moves: Vec<String>,
    /// Leave an element (by name or IFC GlobalId) unbuilt; repeatable.
    #[arg(long, value_name = "ELEMENT")]
    delete: Vec<String>,
    /// Hide the progress bars.
    #[arg(long)]
    no_progress: bool,
}

/// Writes to stdout; a closed pipe (`plumb surfaces --json | head`) ends the program quietly
/// instead of panicking the way `print!` does.
fn emit(args: std::fmt::Arguments) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_fmt(args).and_then(|_| o.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("plumb: error: writing to stdout: {e}");
        std::process::exit(2);
    }
}

macro_rules! out {
    ($($t:tt)*) => { emit(format_args!($($t)*)) };
}

macro_rules! outln {
    ($($t:tt)*) => { emit(format_args!("{}\n", format_args!($($t)*))) };
}

fn main() -> ExitCode {
    quiet_decoder_panics();
    let cli = Cli::parse();
    match run(cli.cmd) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("plumb: error: {}", one_line(&e));
            ExitCode::from(2)
        }
    }
}

fn run(cmd: Cmd) -> anyhow::Result<u8> {
    match cmd {
        Cmd::Check {
            design,
            scan,
            out,
            zones,
            rules,
            voxel,
            scan_in_design_frame,
            scope,
            explain,
            no_progress,
            threads,
            memory,
        } => {
            set_threads(threads)?;
            let mut scans = scan.into_iter();
            let first = scans.next().unwrap_or_default();
            let mut opts = CheckOptions::new(design, first);
            opts.more_scans = scans.collect();
            opts.memory_budget = memory;
            opts.zones = zones;
            opts.rules = resolve_rules(&rules)?;
            opts.voxel = voxel;
            opts.scan_in_design_frame = scan_in_design_frame;
            opts.scope = plumb::judge::Scope { patterns: scope };
            check::check_inputs(&opts)?;
            check::prepare_out(&out)?;
            let bars = Bars::new(no_progress);
            let mut outcome = check::check(&opts, bars.as_progress())?;
            let t = std::time::Instant::now();
            check::write_outputs(&out, &outcome)?;
            outcome.timings.push(("write", t.elapsed().as_secs_f64()));
            drop(bars);
            warn_skipped(&opts.design, &outcome.skipped);
            print_summary(&outcome, &out);
            print_explanations(&outcome, &explain)?;
            Ok(exit_code(outcome.report.summary.verdict))
        }
        Cmd::Explain { report, surfaces } => {
            out!("{}", commands::explain_report(&report, &surfaces)?);
            Ok(0)
        }
        Cmd::Surfaces {
            design,
            zones,
            json,
        } => {
            let text = commands::surfaces_listing(&design, zones.as_deref(), json)?;
            out!("{text}");
            Ok(0)
        }
        Cmd::Repair {
            input,
            output,
            weld_tol,
            min_area,
        } => {
            let summary = commands::repair_file(&input, &output, weld_tol, min_area)?;
            outln!("{summary}");
            Ok(0)
        }
        Cmd::Rules { name } => {
            match name {
                Some(n) => out!("{}", resolve_rules(&n)?.to_toml()),
                None => {
                    for n in Rules::preset_names() {
                        let r = resolve_rules(n)?;
                        outln!("{n:<12} {}", r.source.unwrap_or_default());
                    }
                }
            }
            Ok(0)
        }
        Cmd::Simulate(args) => simulate(args),
        Cmd::Demo {
            out,
            case,
            no_progress,
        } => {
            let bars = Bars::new(no_progress);
            let demo = commands::run_demo(&out, case, bars.as_progress())?;
            drop(bars);
            let inputs: Vec<String> = demo
                .inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect();
            outln!("inputs: {}", inputs.join(", "));
            print_summary(&demo.outcome, &out.join("report"));
            outln!("{}", demo.truth_line);
            Ok(0)
        }
    }
}

/// `check --explain`: the report is written by now, so an id it lacks is worth a warning line,
/// not the verdict's exit code.
fn print_explanations(outcome: &check::CheckOutcome, ids: &[String]) -> anyhow::Result<()> {
    if ids.is_empty() {
        return Ok(());
    }
    let report = serde_json::to_value(&outcome.report)?;
    for id in ids {
        match commands::explain_surfaces(&report, std::slice::from_ref(id)) {
            Ok(t) => out!("{t}"),
            Err(e) => eprintln!("plumb: warning: {e}"),
        }
    }
    Ok(())
}

/// `plumb simulate`: scan the design, write the scan and the truth, print what was seen.
fn simulate(a: SimulateArgs) -> anyhow::Result<u8> {
    let SimulateArgs {
        design,
        zones,
        stations,
        scan,
        truth,
        step,
        noise,
        outliers,
        no_ground,
        seed,
        yaw,
        offset,
        scale,
        moves,
        delete,
        no_progress,
    } = a;
    use plumb_synth::simulate::Edit;
    let mut edits: Vec<Edit> = scale
        .iter()
        .map(|s| Edit::parse_scale(s))
        .collect::<Result<_, _>>()?;
    edits.extend(
        moves
            .iter()
            .map(|m| Edit::parse_move(m))
            .collect::<Result<Vec<_>, _>>()?,
    );
    edits.extend(delete.iter().map(|d| Edit::delete(d)));
    let [x, y, z] = offset[..] else {
        anyhow::bail!("--offset takes one x,y,z");
    };
    let pose = plumb::geom::Isometry3::new(
        plumb::geom::Vector3::new(x, y, z),
        plumb::geom::Vector3::z() * yaw.to_radians(),
    );
    let req = plumb_synth::simulate::SimRequest {
        design,
        zones,
        stations,
        scan,
        truth,
        options: plumb_synth::simulate::SimOptions {
            step_deg: step,
            range_noise_m: noise,
            outlier_fraction: outliers,
            ground: !no_ground,
            seed,
            ..Default::default()
        },
        placement: Default::default(),
        coverage_cell_m: 0.05,
        pose,
        edits,
    };
    let bars = Bars::new(no_progress);
    let t = plumb_synth::simulate::simulate_design(&req, bars.as_progress())?;
    drop(bars);
    let seen = t.surfaces.iter().filter(|s| s.seen_share > 0.5).count();
    outln!(
        "simulated {} points ({} outliers) from {} stations, {} rays; {seen} of {} design surfaces seen over half",
        t.points,
        t.outliers,
        t.stations.len(),
        t.rays,
        t.surfaces.len()
    );
    outln!("scan: {}", req.scan.display());
    outln!("truth: {}", req.truth.display());
    Ok(0)
}

/// The LAZ reader turns a panic inside the `laz` decoder (its own assertions on corrupt point
/// bytes) into an input error naming the file; the default hook would print that panic first
/// and break the one-line rule. Every other panic is printed as before.
fn quiet_decoder_panics() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let in_laz = info.location().is_some_and(|l| {
            let f = l.file().replace('\\', "/");
            f.contains("/laz-") || f.starts_with("laz-")
        });
        if !in_laz {
            default(info);
        }
    }));
}

/// The contract's exit status for a finished check.
fn exit_code(v: CheckVerdict) -> u8 {
    match v {
        CheckVerdict::Compliant => 0,
        CheckVerdict::OutOfLimits => 1,
        CheckVerdict::Inconclusive => 3,
    }
}

/// Most worker threads `--threads` accepts: beyond it a typo, not a machine.
const MAX_THREADS: usize = 1024;

fn set_threads(threads: Option<usize>) -> anyhow::Result<()> {
    if let Some(n) = threads {
        if !(1..=MAX_THREADS).contains(&n) {
            anyhow::bail!("--threads must be between 1 and {MAX_THREADS}, got {n}");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| anyhow::anyhow!("--threads {n}: cannot start the worker threads ({e})"))?;
    }
    Ok(())
}

/// An IFC entity the reader could not build is left out of the check: say so where the user
/// looks, not only in `report.json`.
fn warn_skipped(design: &std::path::Path, skipped: &[String]) {
    if let Some(first) = skipped.first() {
        let more = match skipped.len() {
            1 => String::new(),
            n => format!(" and {} more", n - 1),
        };
        eprintln!(
            "plumb: warning: {}: left out of the check, could not be built: {first}{more} (plumb surfaces --design lists them)",
            design.display()
        );
    }
}

/// The error and its causes on one line, each cause once: `Error::Io` already prints its OS
/// error, which anyhow's chain would print again.
fn one_line(e: &anyhow::Error) -> String {
    let mut line = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !line.contains(&c) {
            line.push_str(": ");
            line.push_str(&c);
        }
    }
    line.replace('\n', " ")
}

/// Least `--memory` accepted: below it not even the design fits.
const MIN_MEMORY: u64 = 64 << 20;

/// `--memory`: a size with an optional unit (KiB, MiB, GiB, TiB; K, M, G, T are the same
/// binary units; B for bytes); a bare number is MiB.
fn parse_memory(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let value: f64 = num
        .parse()
        .map_err(|_| format!("'{s}' is not a size such as 1GiB or 800MiB"))?;
    let shift = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "m" | "mb" | "mib" => 20,
        "b" => 0,
        "k" | "kb" | "kib" => 10,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        u => {
            return Err(format!(
                "unknown unit '{u}' in '{s}' (use KiB, MiB, GiB or TiB)"
            ))
        }
    };
    let bytes = value * (1u64 << shift) as f64;
    if !(bytes.is_finite() && bytes >= MIN_MEMORY as f64 && bytes < u64::MAX as f64) {
        return Err(format!("'{s}': the budget must be at least 64 MiB"));
    }
    Ok(bytes as u64)
}

fn resolve_rules(name: &str) -> anyhow::Result<Rules> {
    Ok(Rules::resolve(name)?)
}

fn print_summary(o: &check::CheckOutcome, out: &std::path::Path) {
    let r = &o.report;
    let s = &r.summary;
    outln!(
        "registration: rmse {:.1} mm, fitness {:.2}, {} iterations",
        r.registration.rmse_m * 1000.0,
        r.registration.fitness,
        r.registration.iterations
    );
    outln!(
        "surfaces: {} in design, {} matched, {} out of limits ({} exterior, {} interior), {} undecidable, {} not found, {} insufficient coverage",
        s.surfaces, s.matched, s.out_of_limits, s.exterior_out_of_limits, s.interior_out_of_limits, s.undecidable, s.not_found, s.insufficient_coverage
    );
    let times: Vec<String> = o
        .timings
        .iter()
        .map(|(n, t)| format!("{n} {t:.2}s"))
        .collect();
    let res = &r.processing.resolution;
    let voxels = if res.voxel_m > res.requested_voxel_m {
        format!(
            "{:.1} cm voxels, coarsened from {:.1} cm for the {} MiB budget",
            res.voxel_m * 100.0,
            res.requested_voxel_m * 100.0,
            res.memory_budget_mib
        )
    } else {
        format!("{:.1} cm voxels", res.voxel_m * 100.0)
    };
    outln!("stages ({voxels}): {}", times.join(", "));
    let word = match s.verdict {
        CheckVerdict::Compliant => "COMPLIANT",
        CheckVerdict::OutOfLimits => "OUT OF LIMITS",
        CheckVerdict::Inconclusive => "INCONCLUSIVE",
    };
    outln!("verdict: {word}: {}", s.reason);
    outln!("report: {}", out.join("report.json").display());
    outln!(
        "open {} in a browser; heat map: deviations.ply, design_foul.ply; BCF: issues.bcfzip",
        out.join("report.html").display()
    );
}

/// indicatif bars, one per stage; hidden when stderr is not a terminal or with --no-progress.
struct Bars {
    multi: Option<MultiProgress>,
    bars: Mutex<HashMap<String, ProgressBar>>,
}

impl Bars {
    fn new(no_progress: bool) -> Self {
        let show = !no_progress && std::io::stderr().is_terminal();
        let multi = show.then(|| MultiProgress::with_draw_target(ProgressDrawTarget::stderr()));
        Bars {
            multi,
            bars: Mutex::new(HashMap::new()),
        }
    }

    fn as_progress(&self) -> &dyn Progress {
        if self.multi.is_some() {
            self
        } else {
            &Silent
        }
    }
}

/// What a stage's bar counts.
fn stage_unit(stage: &str) -> &'static str {
    match stage {
        "read" | "clean" | "segment" => "pts",
        "locate" => "elements",
        "match" | "measure" => "surfaces",
        "scan" => "stations",
        _ => "",
    }
}

/// A count in human units: `1.2 M`, `611 k`, `950`.
fn compact(x: f64) -> String {
    match x {
        x if !x.is_finite() => "-".into(),
        x if x >= 1e9 => format!("{:.1} G", x / 1e9),
        x if x >= 1e6 => format!("{:.1} M", x / 1e6),
        x if x >= 1e4 => format!("{:.0} k", x / 1e3),
        x if x >= 1e3 => format!("{:.1} k", x / 1e3),
        x => format!("{x:.0}"),
    }
}

impl Progress for Bars {
    fn start(&self, stage: &str, total: Option<u64>) {
        let Some(multi) = &self.multi else { return };
        let unit = stage_unit(stage);
        let bar = match total {
            Some(t) => ProgressBar::new(t).with_style(
                ProgressStyle::with_template(
                    "{prefix:>9} [{bar:30}] {count}/{total} {unit} {rate} eta {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .with_key("count", |s: &ProgressState, w: &mut dyn FmtWrite| {
                    let _ = w.write_str(&compact(s.pos() as f64));
                })
                .with_key("total", |s: &ProgressState, w: &mut dyn FmtWrite| {
                    let _ = w.write_str(&s.len().map_or("?".into(), |l| compact(l as f64)));
                })
                .with_key("unit", move |_: &ProgressState, w: &mut dyn FmtWrite| {
                    let _ = w.write_str(unit);
                })
                .with_key("rate", |s: &ProgressState, w: &mut dyn FmtWrite| {
                    let _ = write!(w, "{}/s", compact(s.per_sec()));
                })
                .progress_chars("=> "),
            ),
            None => {
                let s = ProgressBar::new_spinner().with_style(
                    ProgressStyle::with_template("{prefix:>9} {spinner} {human_pos} {elapsed}")
                        .unwrap_or_else(|_| ProgressStyle::default_spinner()),
                );
                // A stage without a count still shows that it is alive.
                s.enable_steady_tick(std::time::Duration::from_millis(120));
                s
            }
        };
        let bar = multi.add(bar.with_prefix(stage.to_string()));
        if let Ok(mut m) = self.bars.lock() {
            m.insert(stage.to_string(), bar);
        }
    }

    fn advance(&self, stage: &str, done: u64) {
        if let Some(b) = self.bars.lock().ok().and_then(|m| m.get(stage).cloned()) {
            b.inc(done);
        }
    }

    fn finish(&self, stage: &str) {
        if let Some(b) = self.bars.lock().ok().and_then(|m| m.get(stage).cloned()) {
            b.finish();
        }
    }

    fn note(&self, msg: &str) {
        if let Some(m) = &self.multi {
            let _ = m.println(msg);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_sizes_read_with_binary_units() {
        assert_eq!(parse_memory("1GiB"), Ok(1 << 30));
        assert_eq!(parse_memory("800"), Ok(800 << 20));
        assert_eq!(parse_memory("1.5g"), Ok(3 << 29));
        assert_eq!(parse_memory("512 MiB"), Ok(512 << 20));
        assert!(parse_memory("12 parsecs").is_err());
        assert!(parse_memory("1KiB").is_err(), "under the 64 MiB floor");
        assert!(parse_memory("").is_err());
    }

    #[test]
    fn rates_and_counts_read_in_human_units() {
        assert_eq!(compact(611_976.896_5), "612 k");
        assert_eq!(compact(1_234_567.0), "1.2 M");
        assert_eq!(compact(2_500.0), "2.5 k");
        assert_eq!(compact(950.4), "950");
        assert_eq!(compact(3.2e9), "3.2 G");
        assert_eq!(compact(f64::NAN), "-");
        assert_eq!(stage_unit("read"), "pts");
    }
}
