//! The evsim command line: the arguments of every command (clap derive; each field's doc
//! comment is its `--help` text) and what each command does with them.
//!
//! Exit status: 0 success; 1 an error, including a usage error (clap's own default, 2, is
//! taken: it means an untrusted result here); 2 an untrusted result (`range`, `sweep`) or,
//! for `check`, a vendor FMU that is compatible once the proposed mapping is confirmed.

use crate::list::Catalog;
use crate::output;
use crate::study::{self, RunOptions};
use crate::sweep::configuration::{self, Configuration};
use crate::sweep::{self, Outcome, Table};
use crate::system::System;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Exit status of a run whose result is untrusted (errors are 1).
pub const UNTRUSTED: u8 = 2;

#[derive(Debug, Parser)]
#[command(
    name = "evsim",
    about = "FMI 2.0 co-simulation of a battery-electric vehicle (the Mamba study): package the \
             FMUs, run range tests and sweeps, check and swap vendor FMUs",
    after_help = main_after_help(),
    arg_required_else_help = true,
    max_term_width = 100
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Build the FMU crates (release) and write DIR/<Model>.fmu for each FMU and DIR/Mamba.ssp
    #[command(after_help = "Example:\n  evsim package --out dist --platforms linux64")]
    Package(PackageArgs),
    /// Co-simulate the system until the driver finishes: OUT/summary.json and OUT/trace.csv
    #[command(after_help = run_after_help("", RANGE_EXAMPLE))]
    Range(RangeArgs),
    /// Run many variants of the system (a grid or a list), one CSV row each
    #[command(after_help = run_after_help(" or a failed variant", SWEEP_EXAMPLE))]
    Sweep(SweepArgs),
    /// For evsim.dask_sweep: load the system once, then run one variant per line of stdin
    /// (JSON), one result line each on stdout (tools/evsim/src/sweep/worker.rs)
    #[command(hide = true)]
    SweepWorker(crate::sweep::worker::WorkerArgs),
    /// Smooth and resample a measured trip (e.g. a 10 Hz logger export) into a cycle file
    #[command(after_help = TRIP_EXAMPLE)]
    Trip(TripArgs),
    /// Check a vendor FMU against a role's contract (variables, units, behaviour probes)
    #[command(after_help = CHECK_HELP)]
    Check(CheckArgs),
    /// Copy an SSP with an instance's FMU replaced by a vendor FMU, connections mapped
    #[command(after_help = SWAP_EXAMPLE)]
    Swap(SwapArgs),
    /// Print the study definition (JSON): trace columns, energy groups, procedures, default step
    Study,
    /// List an SSP's parameter sets, procedures, and each instance's parameters
    #[command(after_help = LIST_EXAMPLE)]
    List(crate::list::ListArgs),
    /// A car from its datasheet (docs/datasheet.md): print what is derived, write its SSP
    #[command(
        after_help = "Example:\n  evsim vehicle --spec vehicles/model3-rwd-2022.toml --out out/model3.ssp\n  \
                            evsim range --ssp out/model3.ssp --procedure udds --out out/model3-udds"
    )]
    Vehicle(crate::datasheet::system::VehicleArgs),
}

const RANGE_EXAMPLE: &str = "\
Examples:
  evsim range --ssp dist/Mamba.ssp --parameter-set mamba-seed --procedure city --out out/city
  evsim range --ssp dist/Mamba.ssp --parameter-set mamba-wltp --procedure wltc --out out/heavy \\
      --set vehicle.m=900kg --set driver.css_speed=100km/h
  evsim list --ssp dist/Mamba.ssp --instance vehicle     # the parameters --set takes";

const SWEEP_EXAMPLE: &str = "\
Grids: --grid NAME=V1,V2,... (a list) or --grid NAME=START:STOP:STEP (inclusive); values may
carry one of the parameter's units (600kg, or 60:120:20km/h for the whole range); several
--grid give their cartesian product (the first varies slowest). --list FILE.csv instead: a
header of parameter names, one row per variant.

Examples:
  evsim sweep --ssp dist/Mamba.ssp --parameter-set mamba-seed --procedure city \\
      --grid vehicle.m=600:900:100 --grid vehicle.C_d=0.30,0.337 --out sweep.csv
  evsim sweep --ssp dist/Mamba.ssp --parameter-set mamba-seed --procedure stp \\
      --grid driver.css_speed=80,100,120km/h --out css.csv";

const TRIP_EXAMPLE: &str = "\
Example:
  evsim trip log.csv --out cycle.csv --time t --speed gps_speed --speed-unit kmh
  evsim range --ssp dist/Mamba.ssp --parameter-set mamba-seed --procedure custom \\
      --set driver.cycle_file=cycle.csv --out out/trip";

const CHECK_HELP: &str = "\
Exit status: 0 compatible (warnings allowed), 2 compatible once the proposed mapping is
confirmed (--map contract=vendor ...), 1 refused.

Example:
  evsim check vendor/VendorBattery.fmu --role battery --map E_ocv=W_chem --json check.json";

const SWAP_EXAMPLE: &str = "\
Example:
  evsim swap --ssp dist/Mamba.ssp --replace battery=vendor/VendorBattery.fmu \\
      --map battery:E_ocv=W_chem --out my.ssp";

const LIST_EXAMPLE: &str = "\
Examples:
  evsim list --ssp dist/Mamba.ssp
  evsim list --ssp dist/Mamba.ssp --instance vehicle
  evsim list --ssp dist/Mamba.ssp --json > catalog.json";

fn main_after_help() -> String {
    format!(
        "{}\n\nExit status: 0 success, 1 error (also a usage error), 2 untrusted result (range, \
         sweep; check: compatible once the mapping is confirmed).\n\n\
         Start with:\n  evsim package --out dist\n  evsim list --ssp dist/Mamba.ssp\n  \
         evsim range --ssp dist/Mamba.ssp --parameter-set mamba-seed --procedure city --out out/city\n\n\
         `evsim COMMAND --help` describes each command.",
        procedures_help()
    )
}

/// The procedures with one line each, from the study definition.
fn procedures_help() -> String {
    let all = crate::list::study_procedures();
    let w = all.iter().map(|p| p.name.len()).max().unwrap_or(0);
    let mut out = String::from("Procedures (--procedure):");
    for p in &all {
        out.push_str(&format!("\n  {:<w$}  {}", p.name, p.description));
    }
    out
}

fn run_after_help(failed: &str, example: &str) -> String {
    let sets: Vec<&str> = crate::mamba::parameter_sets()
        .iter()
        .map(|(name, _, _)| *name)
        .collect();
    format!(
        "{}\n\nParameter sets of the Mamba.ssp `evsim package` writes: {}; `evsim list --ssp \
         FILE.ssp` lists an SSP's sets and each instance's parameters.\n\n\
         Exit status: 0 trusted (or warnings), 1 error{failed}, 2 untrusted (unless \
         --accept-untrusted).\n\n{example}",
        procedures_help(),
        sets.join(", ")
    )
}

#[derive(Debug, Args)]
pub struct PackageArgs {
    /// Directory to write the .fmu files and Mamba.ssp into
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Package the binaries already built (skip `cargo build --release`)
    #[arg(long)]
    pub no_build: bool,
    /// Platforms to include, comma-separated: linux64, win64 (default: $EVSIM_PLATFORMS, else
    /// both; linux64 alone skips the Windows cross build)
    #[arg(long, value_name = "LIST")]
    pub platforms: Option<String>,
}

/// The system to run and how: shared by `range` and `sweep`.
#[derive(Debug, Args)]
pub struct SystemArgs {
    /// The system, an SSP written by `evsim package` (e.g. dist/Mamba.ssp)
    #[arg(long, value_name = "FILE.ssp")]
    pub ssp: PathBuf,
    /// The parameter set (an SSP variant), e.g. mamba-seed or mamba-wltp
    #[arg(long, value_name = "NAME")]
    pub parameter_set: String,
    /// The test procedure (default: the parameter set's); see Procedures below
    #[arg(long, value_name = "NAME")]
    pub procedure: Option<String>,
    /// Communication step in seconds (results are accurate up to 0.5 s; see docs/trust.md)
    #[arg(long, value_name = "S", default_value_t = study::DEFAULT_STEP, allow_negative_numbers = true)]
    pub step: f64,
    /// Stop after S seconds of simulated time (default: when the procedure ends)
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub max_time: Option<f64>,
    /// Override a parameter after the set; a Real may carry one of its units (900kg,
    /// 100km/h, 2.5bar); repeatable
    #[arg(long = "set", value_name = "INSTANCE.PARAMETER=VALUE", value_parser = parse_set)]
    pub sets: Vec<(String, String)>,
    /// The weather: ambient air temperature, also the soak temperature of cabin and pack at
    /// the start (e.g. -6.7degC, 95degF); sets cabin.weather.T_amb, so the system needs a
    /// cabin (a datasheet car with [climate]; its parameter set <car>-climate runs the HVAC)
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    pub ambient: Option<String>,
    /// Exit 0 for an untrusted result too (it is written all the same)
    #[arg(long)]
    pub accept_untrusted: bool,
}

impl SystemArgs {
    pub fn run_options(&self) -> Result<RunOptions, String> {
        if self.ssp.is_dir() {
            return Err(format!(
                "--ssp {}: is a directory; give the .ssp file (e.g. {})",
                self.ssp.display(),
                self.ssp.join("Mamba.ssp").display()
            ));
        }
        let mut opts = RunOptions::new(&self.ssp, &self.parameter_set);
        opts.procedure = self.procedure.clone();
        opts.step = self.step;
        if let Some(t) = self.max_time {
            opts.max_time = t;
        }
        opts.sets = self.sets.clone();
        if let Some(t) = &self.ambient {
            opts.set_ambient(t)?;
        }
        Ok(opts)
    }
}

fn parse_set(arg: &str) -> Result<(String, String), String> {
    let (name, value) = arg
        .split_once('=')
        .ok_or_else(|| format!("'{arg}' is not instance.parameter=value (e.g. vehicle.m=900kg)"))?;
    Ok((name.trim().to_string(), value.to_string()))
}

#[derive(Debug, Args)]
pub struct RangeArgs {
    #[command(flatten)]
    pub system: SystemArgs,
    /// Directory for summary.json (with the verdict) and trace.csv (1 Hz)
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub system: SystemArgs,
    /// A parameter's values: NAME=V1,V2,... or NAME=START:STOP:STEP; repeatable
    #[arg(long = "grid", value_name = "INSTANCE.PARAMETER=VALUES")]
    pub grids: Vec<String>,
    /// The variants from a CSV file instead (header: parameter names; one row per variant)
    #[arg(long, value_name = "FILE.csv", conflicts_with = "grids")]
    pub list: Option<PathBuf>,
    /// Worker threads (default: the available cores)
    #[arg(long, value_name = "N", value_parser = positive_integer)]
    pub jobs: Option<usize>,
    /// The CSV to write, one row per variant as it finishes
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
    /// Continue an interrupted sweep in FILE.csv (keeps its successful rows)
    #[arg(long)]
    pub resume: bool,
    /// Check the arguments and print the plan as JSON (the CSV header, the variants as run),
    /// without running anything
    #[arg(long)]
    pub dry_run: bool,
    /// Words after a --grid's value: a grid's values are separated by commas, not spaces
    #[arg(hide = true)]
    pub stray: Vec<String>,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SpeedUnit {
    Kmh,
    Mps,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum GradeUnit {
    Percent,
    Rad,
}

fn positive_integer(v: &str) -> Result<usize, String> {
    v.parse::<usize>()
        .ok()
        .filter(|&n| n > 0)
        .ok_or_else(|| format!("{v} is not a positive integer"))
}

fn positive(v: &str) -> Result<f64, String> {
    v.parse::<f64>()
        .ok()
        .filter(|x| *x > 0.0 && x.is_finite())
        .ok_or_else(|| format!("{v} is not a positive number"))
}

fn non_negative(v: &str) -> Result<f64, String> {
    v.parse::<f64>()
        .ok()
        .filter(|x| *x >= 0.0 && x.is_finite())
        .ok_or_else(|| format!("{v} is not a number >= 0"))
}

#[derive(Debug, Args)]
pub struct TripArgs {
    /// The measured trip: a CSV with a header line (`#` comments; other columns are ignored)
    #[arg(value_name = "IN.csv")]
    pub input: PathBuf,
    /// The cycle file to write (time_s,speed_kmh[,grade_percent])
    #[arg(long, value_name = "CYCLE.csv")]
    pub out: PathBuf,
    /// The time column (default: time_s or time)
    #[arg(long, value_name = "COLUMN")]
    pub time: Option<String>,
    /// The speed column (default: speed_kmh or speed_mps)
    #[arg(long, value_name = "COLUMN")]
    pub speed: Option<String>,
    /// The speed column's unit (default: from its name)
    #[arg(long, value_name = "UNIT")]
    pub speed_unit: Option<SpeedUnit>,
    /// The grade column (default: grade_percent or grade_rad, if there is one)
    #[arg(long, value_name = "COLUMN")]
    pub grade: Option<String>,
    /// The grade column's unit (default: from its name)
    #[arg(long, value_name = "UNIT")]
    pub grade_unit: Option<GradeUnit>,
    /// Width of the centred moving average, s
    #[arg(long, value_name = "S", default_value_t = crate::trip::DEFAULT_WINDOW_S, value_parser = positive, allow_negative_numbers = true)]
    pub window: f64,
    /// Rate of the cycle file, Hz
    #[arg(long, value_name = "HZ", default_value_t = crate::trip::DEFAULT_RATE_HZ, value_parser = positive, allow_negative_numbers = true)]
    pub rate: f64,
    /// Speeds below this (km/h; GPS jitter at rest) become 0
    #[arg(long, value_name = "KMH", default_value_t = crate::trip::DEFAULT_STOP_BELOW_KMH, value_parser = non_negative, allow_negative_numbers = true)]
    pub stop_below: f64,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The vendor's FMI 2.0 co-simulation FMU
    #[arg(value_name = "VENDOR.fmu")]
    pub fmu: PathBuf,
    /// The role it is to play: battery, motor-drive, vehicle or driver
    #[arg(long, value_name = "ROLE")]
    pub role: String,
    /// A name mapping contract_name=vendor_name, or a FILE of such lines; repeatable
    #[arg(long = "map", value_name = "PAIR|FILE")]
    pub maps: Vec<String>,
    /// Also write the report as JSON
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct SwapArgs {
    /// The system to copy
    #[arg(long, value_name = "FILE.ssp")]
    pub ssp: PathBuf,
    /// The instance and its replacement: INSTANCE=VENDOR.fmu; repeatable
    #[arg(long = "replace", value_name = "INSTANCE=VENDOR.fmu", required = true)]
    pub replaces: Vec<String>,
    /// A name mapping [INSTANCE:]contract_name=vendor_name, or a FILE of pairs; repeatable
    #[arg(long = "map", value_name = "PAIR|FILE")]
    pub maps: Vec<String>,
    /// Do not add the study's observables as system connectors (for masters that refuse
    /// connections to the system's own connectors, such as Ecos 0.7.2)
    #[arg(long)]
    pub no_observables: bool,
    /// The battery's nominal energy with its unit (J, kJ, MJ, Wh, kWh), for a battery FMU
    /// without one: the summary reads it and says it was given (e.g. 55.4kWh)
    #[arg(long, value_name = "ENERGY")]
    pub nominal_energy: Option<String>,
    /// The SSP to write
    #[arg(long, value_name = "NEW.ssp")]
    pub out: PathBuf,
}

/// Writes to stdout; a closed pipe (`evsim list ... | head`) ends the output quietly.
fn print_out(text: &str) -> Result<(), String> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(format!("stdout: {e}")),
        _ => Ok(()),
    }
}

/// Parses the arguments and runs the command; the process's exit status.
pub fn main(version: &'static str) -> ExitCode {
    use clap::{CommandFactory, FromArgMatches};
    let parsed = Cli::command()
        .version(version)
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m));
    let cli = match parsed {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            use clap::error::ErrorKind;
            return match e.kind() {
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => ExitCode::SUCCESS,
                _ => ExitCode::FAILURE,
            };
        }
    };
    match run(cli.command) {
        Ok(code) => code,
        Err(msg) => {
            // not eprintln!, which panics on a closed pipe (`evsim ... 2>&1 | head -1`)
            let _ = writeln!(std::io::stderr(), "evsim: {msg}");
            ExitCode::FAILURE
        }
    }
}

pub fn run(command: Command) -> Result<ExitCode, String> {
    // What killed runs left behind (see scratch); a run ending normally removes its own.
    crate::scratch::remove_abandoned(&std::env::temp_dir(), crate::scratch::PREFIXES);
    match command {
        Command::Package(a) => package(a),
        Command::Range(a) => range(a),
        Command::Sweep(a) => sweep(a),
        Command::SweepWorker(a) => crate::sweep::worker::serve(a),
        Command::Trip(a) => trip(a).map(|()| ExitCode::SUCCESS),
        Command::Check(a) => check(a),
        Command::Swap(a) => swap(a).map(|()| ExitCode::SUCCESS),
        Command::Study => print_out(&crate::study::definition_json()).map(|()| ExitCode::SUCCESS),
        Command::List(a) => crate::list::run(&a)
            .and_then(|text| print_out(&text))
            .map(|()| ExitCode::SUCCESS),
        Command::Vehicle(a) => crate::datasheet::system::run(&a.spec, &a.fmus, a.out.as_deref())
            .and_then(|text| print_out(&text))
            .map(|()| ExitCode::SUCCESS),
    }
}

fn package(a: PackageArgs) -> Result<ExitCode, String> {
    let platforms = a
        .platforms
        .unwrap_or_else(|| std::env::var("EVSIM_PLATFORMS").unwrap_or_default());
    let platforms = if platforms.trim().is_empty() {
        packaging::Platform::ALL.to_vec()
    } else {
        packaging::Platform::parse_list(&platforms)?
    };
    for path in crate::package::package(&a.out, !a.no_build, &platforms)? {
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        println!("wrote {} ({} bytes)", path.display(), size);
    }
    Ok(ExitCode::SUCCESS)
}

fn range(a: RangeArgs) -> Result<ExitCode, String> {
    let mut opts = a.system.run_options()?;
    opts.progress = true;
    let out = a.out;
    // Everything that can be refused without running is refused before the run.
    study::validate(&opts)?;
    output::prepare_output_dir(&out)?;
    let (summary, rows) = study::run(&opts)?;
    output::write_outputs(&out, &summary, &rows)?;
    println!(
        "{}: {} after {:.2} km in {:.0} s ({:.2} s wall); residual {:.2e}; {}",
        summary.procedure,
        summary.stop_reason,
        summary.range_km,
        summary.driving_time_s,
        summary.wall_time_s,
        summary.energy_balance_residual,
        summary.verdict()
    );
    for w in &summary.warnings {
        eprintln!("evsim: {}: {}: {}", w.severity.as_str(), w.check, w.message);
    }
    if summary.verdict() == "untrusted" {
        if a.system.accept_untrusted {
            eprintln!("evsim: the result is untrusted; accepted (--accept-untrusted)");
        } else {
            let step_hint = if summary.warnings.iter().any(|w| w.check == "step") {
                format!(" (the default --step is {} s)", study::DEFAULT_STEP)
            } else {
                String::new()
            };
            eprintln!(
                "evsim: the result in {} is untrusted: remove the cause the warnings name{step_hint}, \
                 or pass --accept-untrusted to accept it",
                out.display()
            );
            return Ok(ExitCode::from(UNTRUSTED));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Most values one grid may expand to (a typo such as 600:900:0.001 is refused, not run).
const MAX_GRID_VALUES: usize = 10_000;

/// Decimal places of a number as written (`0.05` -> 2, `1e-3` -> 3, `600` -> 0).
fn decimals(text: &str) -> usize {
    let (mantissa, exponent) = match text.find(['e', 'E']) {
        Some(i) => (&text[..i], text[i + 1..].parse::<i64>().unwrap_or(0)),
        None => (text, 0),
    };
    let places = mantissa.split_once('.').map_or(0, |(_, f)| f.len()) as i64;
    (places - exponent).max(0) as usize
}

/// `START:STOP:STEP` (inclusive of STOP when it lies on the grid) as the texts of its values,
/// each with the decimals of START and STEP; a unit after STOP (or after each number) stays
/// on every value.
fn expand_range(arg: &str, range: &str) -> Result<Vec<String>, String> {
    let parts: Vec<&str> = range.split(':').map(str::trim).collect();
    let bad = |why: &str| {
        format!("--grid {arg}: {why}; a range is START:STOP:STEP, e.g. vehicle.m=600:900:100")
    };
    let [start, stop, step] = parts[..] else {
        return Err(bad("not three numbers"));
    };
    let split = crate::quantity::split;
    let nan = |t: &str| bad(&format!("'{t}' is not a number"));
    let (a, ua) = split(start).ok_or_else(|| nan(start))?;
    let (b, ub) = split(stop).ok_or_else(|| nan(stop))?;
    let (h, uh) = split(step).ok_or_else(|| nan(step))?;
    let unit = ub.or(ua).or(uh);
    if [ua, ub, uh].iter().any(|u| u.is_some() && *u != unit) {
        return Err(bad("the numbers carry different units"));
    }
    if !(a.is_finite() && b.is_finite() && h.is_finite()) {
        return Err(bad("the numbers must be finite"));
    }
    if h == 0.0 || (b - a) * h < 0.0 {
        // MATLAB's order is START:STEP:STOP; say so when that reading would work
        if b != 0.0 && (h - a) * b > 0.0 {
            return Err(bad(&format!(
                "STEP must be non-zero and lead from START to STOP (for {start} to {step} in \
                 steps of {stop}, write {start}:{step}:{stop})"
            )));
        }
        return Err(bad("STEP must be non-zero and lead from START to STOP"));
    }
    let span = (b - a) / h;
    // STOP is included when it is on the grid up to rounding (0.3:0.4:0.05 has three values)
    let n = (span + 1e-9 * span.abs().max(1.0)).floor() as usize + 1;
    if n > MAX_GRID_VALUES {
        return Err(bad(&format!("{n} values; at most {MAX_GRID_VALUES}")));
    }
    let number_part = |t: &str| match crate::quantity::split(t) {
        Some((_, Some(u))) => t.trim().trim_end_matches(u).trim().to_string(),
        _ => t.trim().to_string(),
    };
    let places = decimals(&number_part(start)).max(decimals(&number_part(step)));
    Ok((0..n)
        .map(|k| {
            let x = a + k as f64 * h;
            // the decimals written, without a trailing ".000" of an integer grid
            let text = format!("{x:.places$}");
            match unit {
                Some(u) => format!("{text}{u}"),
                None => text,
            }
        })
        .collect())
}

/// `instance.parameter=v1,v2,...` or `instance.parameter=START:STOP:STEP`; a unit after the
/// last value of a list applies to the values without one (`80,100,120km/h`).
pub fn parse_grid(arg: &str) -> Result<(String, Vec<String>), String> {
    let form = "instance.parameter=v1,v2,... or instance.parameter=START:STOP:STEP";
    let (name, values) = arg
        .split_once('=')
        .ok_or_else(|| format!("--grid {arg} is not {form}"))?;
    let name = name.trim();
    if !name.contains('.') {
        return Err(format!(
            "--grid {arg}: '{name}' is not of the form instance.parameter"
        ));
    }
    let values: Vec<String> = if values.contains(':') {
        expand_range(arg, values)?
    } else {
        let values: Vec<&str> = values.split(',').map(str::trim).collect();
        if values.iter().any(|v| v.is_empty()) {
            return Err(format!("--grid {arg}: an empty value"));
        }
        let last_unit = match values.last().and_then(|v| crate::quantity::split(v)) {
            Some((_, Some(u))) => Some(u),
            _ => None,
        };
        values
            .iter()
            .map(|v| match (crate::quantity::split(v), last_unit) {
                (Some((_, None)), Some(u)) => format!("{v}{u}"),
                _ => v.to_string(),
            })
            .collect()
    };
    Ok((name.to_string(), values))
}

fn sweep(a: SweepArgs) -> Result<ExitCode, String> {
    if let Some(first) = a.stray.first() {
        let example = a
            .grids
            .last()
            .map(|g| format!("--grid {g},{}", a.stray.join(",")))
            .unwrap_or_else(|| "--grid vehicle.m=600,700".into());
        return Err(format!(
            "sweep: unexpected '{first}': a grid's values are separated by commas, without \
             spaces: {example} (or a range START:STOP:STEP, e.g. --grid vehicle.m=600:900:100)"
        ));
    }
    let opts = a.system.run_options()?;
    let grids = a
        .grids
        .iter()
        .map(|g| parse_grid(g))
        .collect::<Result<Vec<_>, _>>()?;
    let mut variants = match (&a.list, grids.is_empty()) {
        (Some(path), _) => sweep::read_list(path)?,
        (None, false) => sweep::grid(&grids)?,
        (None, true) => return Err("sweep: no variants: give --grid or --list".into()),
    };
    if variants.rows.is_empty() {
        return Err("sweep: the variant list is empty".into());
    }
    study::validate(&opts).map_err(|e| format!("sweep: {e}"))?;
    // Names checked (with suggestions) and values with units written in the declared unit,
    // so that a column `vehicle.m [kg]` holds kilograms.
    // The SSP read once, for everything below: the names, the check and the variants.
    let image = crate::image::Image::open(&opts.ssp)?;
    let catalog = Catalog::of(&image);
    for (k, row) in variants.rows.iter_mut().enumerate() {
        for (name, value) in variants.names.iter().zip(row.iter_mut()) {
            *value = catalog
                .in_declared_unit(name, value)
                .map_err(|e| match &a.list {
                    Some(list) => {
                        format!("sweep: --list {}, variant {}: {e}", list.display(), k + 1)
                    }
                    None => format!("sweep: a --grid value: {e}"),
                })?;
        }
    }
    // The system once, before any variant: the parameter names exist (and their units).
    let system = System::from_image(&image, &opts)?;
    let units = variants
        .names
        .iter()
        .map(|n| system.parameter_unit(n).map_err(|e| format!("sweep: {e}")))
        .collect::<Result<Vec<_>, _>>()?;
    let procedure = system
        .enumeration_item("driver.procedure")
        .unwrap_or_else(|| "unknown".into());
    drop(system);
    let table = Table::new(&variants, &units, &opts);
    let configuration = Configuration {
        format: configuration::FORMAT.into(),
        ssp_sha256: configuration::sha256_of(&opts.ssp).map_err(|e| format!("sweep: {e}"))?,
        parameter_set: opts.parameter_set.clone(),
        procedure: procedure.clone(),
        step_s: table.step.clone(),
        max_time_s: sweep::number(opts.max_time),
        sets: opts.sets.clone(),
        parameters: variants.names.clone(),
        variants: variants.rows.clone(),
    };
    let out = a.out;
    if a.dry_run {
        // For the Dask sweep: everything checked (a --resume of --out too), nothing run; the
        // table's format, the variants as this sweep runs them (grids expanded, values in the
        // declared units) and the configuration record to write beside --out.
        if a.resume && out.exists() {
            configuration.check_resume(&out)?;
        }
        let plan = serde_json::json!({
            "procedure": procedure,
            "step_s": table.step,
            "header": table.header,
            "names": variants.names,
            "rows": variants.rows,
            "configuration": configuration,
        });
        print_out(&format!("{plan}\n"))?;
        return Ok(ExitCode::SUCCESS);
    }
    let earlier = sweep::prepare_output_file(&out, a.resume)?;
    if earlier.is_some() {
        configuration.check_resume(&out)?;
    }
    configuration.write_for(&out)?;
    let mut outcomes = match &earlier {
        Some(text) => sweep::resume_outcomes(text, &table, &variants, &out.display().to_string())?,
        None => vec![None; variants.rows.len()],
    };
    let kept = outcomes.iter().filter(|o| o.is_some()).count();
    // The journal: what is kept (replacing the file at once, so that an interruption now
    // loses nothing), then each variant's line as it finishes.
    let sorted = PathBuf::from(format!("{}.sorting", out.display()));
    let mut journal = std::fs::write(&sorted, sweep::to_csv(&table, &variants, &outcomes))
        .and_then(|()| std::fs::rename(&sorted, &out))
        .and_then(|()| std::fs::OpenOptions::new().append(true).open(&out))
        .map_err(|e| format!("{}: {e}", out.display()))?;
    let jobs = sweep::threads(a.jobs, variants.rows.len() - kept, &image);
    let n = variants.rows.len();
    eprintln!(
        "sweep: {} variant(s) of {} on {jobs} thread(s){}",
        n - kept,
        opts.parameter_set,
        if a.resume {
            format!(" ({kept} of {n} kept from {})", out.display())
        } else {
            String::new()
        }
    );
    let started = Instant::now();
    let mut write_error = None;
    let mut record = |k: usize, o: &Outcome| {
        let line = table.line(&variants, k, o) + "\n";
        if let Err(e) = journal
            .write_all(line.as_bytes())
            .and_then(|()| journal.flush())
        {
            write_error.get_or_insert(e);
        }
    };
    sweep::sweep(
        &image,
        &opts,
        &variants,
        &mut outcomes,
        jobs,
        true,
        &procedure,
        &mut record,
    );
    if let Some(e) = write_error {
        return Err(format!("{}: {e}", out.display()));
    }
    let wall = started.elapsed().as_secs_f64();
    // In variant order, replacing the journal at once.
    std::fs::write(&sorted, sweep::to_csv(&table, &variants, &outcomes))
        .and_then(|()| std::fs::rename(&sorted, &out))
        .map_err(|e| format!("{}: {e}", out.display()))?;
    let outcomes: Vec<Outcome> = outcomes.into_iter().flatten().collect();
    let failed: Vec<usize> = (0..n).filter(|&k| !outcomes[k].ok).collect();
    let untrusted: Vec<usize> = (0..n).filter(|&k| outcomes[k].untrusted).collect();
    println!(
        "wrote {} ({n} variant(s): {} ran, {kept} kept, {} failed, {} untrusted) in {wall:.2} s wall \
         on {jobs} thread(s)",
        out.display(),
        n - kept,
        failed.len(),
        untrusted.len(),
    );
    let which = |ks: &[usize]| {
        let shown: Vec<String> = ks
            .iter()
            .take(10)
            .map(|&k| {
                let sets: Vec<String> = variants
                    .sets(k)
                    .iter()
                    .map(|(a, b)| format!("{a}={b}"))
                    .collect();
                format!("{} ({})", k + 1, sets.join(" "))
            })
            .collect();
        let more = if ks.len() > 10 {
            format!(" and {} more", ks.len() - 10)
        } else {
            String::new()
        };
        format!("{}{more}", shown.join(", "))
    };
    if !failed.is_empty() {
        eprintln!(
            "evsim: sweep: {} of {n} variant(s) failed: {}; see the error column of {}",
            failed.len(),
            which(&failed),
            out.display()
        );
        return Ok(ExitCode::FAILURE);
    }
    if !untrusted.is_empty() {
        if a.system.accept_untrusted {
            eprintln!(
                "evsim: sweep: {} untrusted variant(s) accepted (--accept-untrusted)",
                untrusted.len()
            );
        } else {
            eprintln!(
                "evsim: sweep: {} of {n} variant(s) untrusted: {}; see the verdict and warnings \
                 columns of {}, or pass --accept-untrusted",
                untrusted.len(),
                which(&untrusted),
                out.display()
            );
            return Ok(ExitCode::from(UNTRUSTED));
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn trip(a: TripArgs) -> Result<(), String> {
    use crate::trip::{max_acceleration, parse, smooth, to_csv, Columns};
    let c = Columns {
        time: a.time,
        speed: a.speed,
        speed_kmh: a.speed_unit.map(|u| matches!(u, SpeedUnit::Kmh)),
        grade: a.grade,
        grade_percent: a.grade_unit.map(|u| matches!(u, GradeUnit::Percent)),
    };
    let (input, out) = (a.input, a.out);
    if out.is_dir() {
        return Err(format!(
            "trip: --out {} is a directory; choose a file",
            out.display()
        ));
    }
    let text = std::fs::read_to_string(&input).map_err(|e| format!("{}: {e}", input.display()))?;
    let trip = parse(&text, &input.display().to_string(), &c)?;
    let smoothed = smooth(&trip, a.window, a.rate, a.stop_below / 3.6);
    let comment = format!(
        "evsim trip {}: centred moving average over {} s, {} Hz, speeds below {} km/h set to 0",
        input.display(),
        a.window,
        a.rate,
        a.stop_below
    );
    std::fs::write(&out, to_csv(&smoothed, &comment))
        .map_err(|e| format!("--out {}: {e}; choose a writable file", out.display()))?;
    println!(
        "wrote {} ({} points from {}); largest acceleration {:.2} m/s^2 (the log's: {:.2})",
        out.display(),
        smoothed.time.len(),
        trip.time.len(),
        max_acceleration(&smoothed.time, &smoothed.speed),
        max_acceleration(&trip.time, &trip.speed)
    );
    Ok(())
}

fn check(a: CheckArgs) -> Result<ExitCode, String> {
    let role = crate::contract::role(&a.role).map_err(|e| format!("check: --role: {e}"))?;
    let map = crate::check::parse_maps(&a.maps)?;
    let report = crate::check::check(&a.fmu, role, &map)?;
    print!("{}", report.text());
    if let Some(out) = a.json {
        std::fs::write(&out, report.json()).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    Ok(ExitCode::from(report.verdict().1))
}

fn swap(a: SwapArgs) -> Result<(), String> {
    let mut replaces: Vec<(String, PathBuf)> = Vec::new();
    for v in &a.replaces {
        let (inst, path) = v
            .split_once('=')
            .ok_or_else(|| format!("swap: --replace {v} is not INSTANCE=VENDOR.fmu"))?;
        crate::contract::role_of_instance(inst).map_err(|e| format!("swap: --replace {v}: {e}"))?;
        replaces.push((inst.to_string(), PathBuf::from(path)));
    }
    // `INSTANCE:a=b` binds a pair to one instance; a plain pair or a file to all of them
    let mut replacements = Vec::new();
    for (inst, fmu) in replaces {
        let mine: Vec<String> = a
            .maps
            .iter()
            .filter_map(|m| match m.split_once(':') {
                Some((who, pair)) if pair.contains('=') && !who.contains('=') => {
                    (who == inst).then(|| pair.to_string())
                }
                _ => Some(m.clone()),
            })
            .collect();
        replacements.push(crate::swap::Replacement {
            instance: inst,
            fmu,
            map: crate::check::parse_maps(&mine)?,
            observables: !a.no_observables,
            given: std::collections::BTreeMap::new(),
        });
    }
    if let Some(text) = &a.nominal_energy {
        let joules = nominal_energy(text)?;
        let battery = replacements
            .iter_mut()
            .find(|r| r.instance == "battery")
            .ok_or_else(|| {
                "--nominal-energy is the battery's: it needs --replace battery=VENDOR.fmu"
                    .to_string()
            })?;
        battery
            .given
            .insert("E_nom".to_string(), (joules, text.trim().to_string()));
    }
    let report = crate::swap::swap(&a.ssp, &replacements, &a.out)?;
    for l in &report.lines {
        println!("{l}");
    }
    println!("wrote {}", a.out.display());
    Ok(())
}

/// `--nominal-energy`: a positive energy with its unit, in J.
fn nominal_energy(text: &str) -> Result<f64, String> {
    let units = [
        ("J", 1.0),
        ("kJ", 1e3),
        ("MJ", 1e6),
        ("Wh", 3600.0),
        ("kWh", 3.6e6),
    ];
    let bad = || {
        format!(
            "--nominal-energy '{}': give a positive energy with its unit ({}), e.g. 55.4kWh",
            text.trim(),
            units.map(|u| u.0).join(", ")
        )
    };
    let (x, unit) = crate::quantity::split(text).ok_or_else(bad)?;
    let factor = units.iter().find(|u| Some(u.0) == unit).ok_or_else(bad)?.1;
    let j = x * factor;
    if j.is_finite() && j > 0.0 {
        Ok(j)
    } else {
        Err(bad())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn a_nominal_energy_needs_its_unit_and_is_positive() {
        assert_eq!(nominal_energy("55.4kWh"), Ok(55.4 * 3.6e6));
        assert_eq!(nominal_energy(" 2e8 J "), Ok(2e8));
        for bad in ["55.4", "55.4 kW", "-3kWh", "0 J", "kWh", "inf kWh"] {
            assert!(nominal_energy(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_parser_is_consistent() {
        Cli::command().debug_assert();
    }

    fn g(arg: &str) -> Vec<String> {
        parse_grid(arg).unwrap().1
    }

    #[test]
    fn grids_as_lists_and_inclusive_ranges() {
        assert_eq!(g("vehicle.m=600,700, 800"), ["600", "700", "800"]);
        assert_eq!(g("vehicle.m=600:900:100"), ["600", "700", "800", "900"]);
        assert_eq!(g("vehicle.m=600:950:100"), ["600", "700", "800", "900"]);
        assert_eq!(g("vehicle.C_d=0.3:0.4:0.05"), ["0.30", "0.35", "0.40"]);
        assert_eq!(g("vehicle.C_d=0.30:0.40:0.05"), ["0.30", "0.35", "0.40"]);
        assert_eq!(g("x.y=1:0:-0.5"), ["1.0", "0.5", "0.0"]);
        assert_eq!(g("x.y=1e-3:3e-3:1e-3"), ["0.001", "0.002", "0.003"]);
        // units: after STOP (or on each number), or after a list's last value
        assert_eq!(
            g("driver.css_speed=60:120:20km/h"),
            ["60km/h", "80km/h", "100km/h", "120km/h"]
        );
        assert_eq!(
            g("vehicle.m=600kg:800kg:100kg"),
            ["600kg", "700kg", "800kg"]
        );
        assert_eq!(
            g("driver.css_speed=80,100,120km/h"),
            ["80km/h", "100km/h", "120km/h"]
        );
        assert_eq!(g("vehicle.m=600kg,0.7"), ["600kg", "0.7"]);
        for bad in [
            "vehicle.m=600:900",
            "vehicle.m=600:900:0",
            "vehicle.m=900:600:100",
            "vehicle.m=600:900:abc",
            "vehicle.m=600kg:900:100g",
            "vehicle.m=0:1:1e-9",
            "vehicle.m",
            "m=1,2",
            "vehicle.m=1,,2",
        ] {
            assert!(parse_grid(bad).is_err(), "{bad}");
        }
        let e = parse_grid("vehicle.m=600:100:900").unwrap_err();
        assert!(e.contains("write 600:900:100"), "{e}");
        let e = parse_grid("vehicle.m=600:900").unwrap_err();
        assert!(
            e.contains("START:STOP:STEP, e.g. vehicle.m=600:900:100"),
            "{e}"
        );
    }
}
