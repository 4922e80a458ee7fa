//! The evsim command line.

use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "\
usage:
  evsim package --out DIR [--no-build]
      build the FMU crates (release) and write DIR/<Model>.fmu for each FMU and DIR/Mamba.ssp
  evsim range --ssp DIR/Mamba.ssp --parameter-set NAME [--procedure P] --out OUT
              [--step S] [--max-time S] [--set instance.parameter=value ...]
      co-simulate the system until the driver finishes (or --max-time s of simulated time);
      write OUT/summary.json, OUT/trace.csv
  evsim sweep --ssp DIR/Mamba.ssp --parameter-set NAME [--procedure P] [--step S]
              (--grid instance.parameter=v1,v2,... ... | --list VARIANTS.csv)
              [--set instance.parameter=value ...] [--jobs N] --out FILE.csv
      run every variant (the grids' cartesian product, or each row of the list) as its own
      system on N threads (default: the available cores); one CSV row per variant
  evsim check VENDOR.fmu --role battery|motor-drive|vehicle|driver
              [--map contract_name=vendor_name | --map FILE ...] [--json OUT]
      a vendor FMU against the role's contract: variables, units, a proposed name mapping,
      behaviour probes; exit 0 compatible, 2 once the proposed mapping is confirmed, 1 refused
  evsim swap --ssp DIR/Mamba.ssp --replace INSTANCE=VENDOR.fmu [--replace ...]
             [--map [INSTANCE:]contract_name=vendor_name | --map FILE ...] [--no-observables]
             --out NEW.ssp
      a copy of the SSP with the instance's FMU replaced, connections mapped and converted
      (ssc:LinearTransformation), the study's observables as system connectors";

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

fn run(args: &[String]) -> Result<(), String> {
    match args.first().map(String::as_str) {
        Some("package") => {
            let rest = &args[1..];
            for a in rest.iter().filter(|a| a.starts_with("--")) {
                if !matches!(a.as_str(), "--out" | "--no-build") {
                    return Err(format!("package: unknown option {a}\n{USAGE}"));
                }
            }
            let out = value_of(rest, "--out")?
                .ok_or_else(|| format!("package: --out DIR is required\n{USAGE}"))?;
            let build = !rest.iter().any(|a| a == "--no-build");
            for path in evsim::package::package(&PathBuf::from(out), build)? {
                let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
                println!("wrote {} ({} bytes)", path.display(), size);
            }
            Ok(())
        }
        Some("range") => range(&args[1..]),
        Some("sweep") => evsim::sweep::command(&args[1..]),
        Some("swap") => evsim::swap::command(&args[1..]),
        Some("-h" | "--help" | "help") => {
            println!("{USAGE}");
            Ok(())
        }
        Some(other) => Err(format!("unknown command '{other}'\n{USAGE}")),
        None => Err(USAGE.to_string()),
    }
}

fn range(rest: &[String]) -> Result<(), String> {
    let mut i = 0;
    let mut ssp = None;
    let mut set_name = None;
    let mut out = None;
    let mut opts = evsim::runner::RunOptions::new(std::path::Path::new(""), "");
    while i < rest.len() {
        let flag = rest[i].as_str();
        let value = rest
            .get(i + 1)
            .cloned()
            .ok_or_else(|| format!("range: {flag} needs a value\n{USAGE}"));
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
            other => return Err(format!("range: unknown option {other}\n{USAGE}")),
        }
        i += 2;
    }
    opts.ssp = ssp.ok_or_else(|| format!("range: --ssp is required\n{USAGE}"))?;
    opts.parameter_set =
        set_name.ok_or_else(|| format!("range: --parameter-set is required\n{USAGE}"))?;
    let out = out.ok_or_else(|| format!("range: --out is required\n{USAGE}"))?;
    opts.progress = true;
    let (summary, rows) = evsim::runner::run(&opts)?;
    evsim::runner::write_outputs(&out, &summary, &rows)?;
    println!(
        "{}: {} after {:.2} km in {:.0} s ({:.2} s wall); residual {:.2e}",
        summary.procedure,
        summary.stop_reason,
        summary.range_km,
        summary.driving_time_s,
        summary.wall_time_s,
        summary.energy_balance_residual
    );
    Ok(())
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
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("evsim: {msg}");
            ExitCode::FAILURE
        }
    }
}
