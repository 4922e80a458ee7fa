//! The evsim command line.

use std::path::PathBuf;
use std::process::ExitCode;

const USAGE_HEAD: &str = "\
usage:
  evsim package --out DIR [--no-build] [--platforms linux64,win64]
      build the FMU crates (release) and write DIR/<Model>.fmu for each FMU and DIR/Mamba.ssp,
      with binaries for each platform (default: $EVSIM_PLATFORMS, else linux64,win64;
      linux64 alone skips the Windows cross build)
  evsim range --ssp DIR/Mamba.ssp --parameter-set NAME [--procedure P] --out OUT
              [--step S] [--max-time S] [--set instance.parameter=value ...]
              [--accept-untrusted]
      co-simulate the system until the driver finishes (or --max-time s of simulated time);
      write OUT/summary.json (with a verdict and its warnings), OUT/trace.csv; an untrusted
      result exits with status 2 unless --accept-untrusted
{SWEEP}
{TRIP}
  evsim check VENDOR.fmu --role battery|motor-drive|vehicle|driver
              [--map contract_name=vendor_name | --map FILE ...] [--json OUT]
      a vendor FMU against the role's contract: variables, units, a proposed name mapping,
      behaviour probes; exit 0 compatible, 2 once the proposed mapping is confirmed, 1 refused
  evsim swap --ssp DIR/Mamba.ssp --replace INSTANCE=VENDOR.fmu [--replace ...]
             [--map [INSTANCE:]contract_name=vendor_name | --map FILE ...] [--no-observables]
             --out NEW.ssp
      a copy of the SSP with the instance's FMU replaced, connections mapped and converted
      (ssc:LinearTransformation), the study's observables as system connectors";

fn usage() -> String {
    USAGE_HEAD
        // (a string's first line loses its indent to the line continuation)
        .replace("{SWEEP}", &format!("  {}", evsim::sweep::USAGE))
        .replace("{TRIP}", &format!("  {}", evsim::trip::USAGE))
}

/// Exit status of a run whose result is untrusted (errors are 1).
const UNTRUSTED: u8 = 2;

fn value_of(args: &[String], flag: &str) -> Result<Option<String>, String> {
    match args.iter().position(|a| a == flag) {
        Some(i) => args
            .get(i + 1)
            .cloned()
            .map(Some)
            .ok_or_else(|| format!("{flag} needs a value")),
        None => Ok(None),
    }
}

fn run(args: &[String]) -> Result<ExitCode, String> {
    match args.first().map(String::as_str) {
        Some("package") => {
            let rest = &args[1..];
            for a in rest.iter().filter(|a| a.starts_with("--")) {
                if !matches!(a.as_str(), "--out" | "--no-build" | "--platforms") {
                    return Err(format!(
                        "package: unknown option {a}
{}",
                        usage()
                    ));
                }
            }
            let out = value_of(rest, "--out")?
                .ok_or_else(|| format!("package: --out DIR is required\n{}", usage()))?;
            let build = !rest.iter().any(|a| a == "--no-build");
            let platforms = match value_of(rest, "--platforms")? {
                Some(list) => list,
                None => std::env::var("EVSIM_PLATFORMS").unwrap_or_default(),
            };
            let platforms = if platforms.trim().is_empty() {
                evsim::package::Platform::ALL.to_vec()
            } else {
                evsim::package::Platform::parse_list(&platforms)?
            };
            for path in evsim::package::package(&PathBuf::from(out), build, &platforms)? {
                let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
                println!("wrote {} ({} bytes)", path.display(), size);
            }
            Ok(ExitCode::SUCCESS)
        }
        Some("range") => range(&args[1..]),
        Some("sweep") => evsim::sweep::command(&args[1..]),
        Some("trip") => evsim::trip::command(&args[1..]).map(|()| ExitCode::SUCCESS),
        Some("swap") => evsim::swap::command(&args[1..]).map(|()| ExitCode::SUCCESS),
        Some("-h" | "--help" | "help") => {
            println!("{}", usage());
            Ok(ExitCode::SUCCESS)
        }
        Some(other) => Err(format!("unknown command '{other}'\n{}", usage())),
        None => Err(usage()),
    }
}

fn range(rest: &[String]) -> Result<ExitCode, String> {
    let mut i = 0;
    let mut ssp = None;
    let mut set_name = None;
    let mut out = None;
    let mut accept_untrusted = false;
    let mut opts = evsim::runner::RunOptions::new(std::path::Path::new(""), "");
    while i < rest.len() {
        let flag = rest[i].as_str();
        if flag == "--accept-untrusted" {
            accept_untrusted = true;
            i += 1;
            continue;
        }
        let value = rest
            .get(i + 1)
            .cloned()
            .ok_or_else(|| format!("range: {flag} needs a value\n{}", usage()));
        match flag {
            "--ssp" => ssp = Some(PathBuf::from(value?)),
            "--parameter-set" => set_name = Some(value?),
            "--procedure" => opts.procedure = Some(value?),
            "--out" => out = Some(PathBuf::from(value?)),
            "--step" => {
                let v = value?;
                opts.step = v
                    .parse()
                    .map_err(|_| format!("range: --step {v} is not a number"))?;
            }
            "--max-time" => {
                let v = value?;
                opts.max_time = v
                    .parse()
                    .map_err(|_| format!("range: --max-time {v} is not a number"))?;
            }
            "--set" => {
                let v = value?;
                let (name, val) = v
                    .split_once('=')
                    .ok_or_else(|| format!("range: --set {v} is not instance.parameter=value"))?;
                opts.sets.push((name.to_string(), val.to_string()));
            }
            other => return Err(format!("range: unknown option {other}\n{}", usage())),
        }
        i += 2;
    }
    opts.ssp = ssp.ok_or_else(|| format!("range: --ssp is required\n{}", usage()))?;
    opts.parameter_set =
        set_name.ok_or_else(|| format!("range: --parameter-set is required\n{}", usage()))?;
    let out = out.ok_or_else(|| format!("range: --out is required\n{}", usage()))?;
    opts.progress = true;
    // Everything that can be refused without running is refused before the run.
    evsim::runner::validate(&opts)?;
    evsim::runner::prepare_output_dir(&out)?;
    let (summary, rows) = evsim::runner::run(&opts)?;
    evsim::runner::write_outputs(&out, &summary, &rows)?;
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
        if accept_untrusted {
            eprintln!("evsim: the result is untrusted; accepted (--accept-untrusted)");
        } else {
            let step_hint = if summary.warnings.iter().any(|w| w.check == "step") {
                format!(" (the default --step is {} s)", evsim::runner::DEFAULT_STEP)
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

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("check") {
        // check's verdict is its exit code (0, 1 or 2)
        return match evsim::check::command(&args[1..]) {
            Ok(code) => ExitCode::from(code),
            Err(msg) => {
                eprintln!("evsim: {msg}");
                ExitCode::FAILURE
            }
        };
    }
    match run(&args) {
        Ok(code) => code,
        Err(msg) => {
            eprintln!("evsim: {msg}");
            ExitCode::FAILURE
        }
    }
}
