//! The evsim command line.

use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "\
usage:
  evsim package --out DIR [--no-build]
      build the FMU crates (release) and write DIR/<Model>.fmu for each FMU";

fn value_of(args: &[String], flag: &str) -> Result<Option<String>, String> {
    match args.iter().position(|a| a == flag) {
        Some(i) => args.get(i + 1).cloned().map(Some).ok_or_else(|| format!("{flag} needs a value")),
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
            let out = value_of(rest, "--out")?.ok_or_else(|| format!("package: --out DIR is required\n{USAGE}"))?;
            let build = !rest.iter().any(|a| a == "--no-build");
            for path in evsim::package::package(&PathBuf::from(out), build)? {
                let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
                println!("wrote {} ({} bytes)", path.display(), size);
            }
            Ok(())
        }
        Some("-h" | "--help" | "help") => {
            println!("{USAGE}");
            Ok(())
        }
        Some(other) => Err(format!("unknown command '{other}'\n{USAGE}")),
        None => Err(USAGE.to_string()),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("evsim: {msg}");
            ExitCode::FAILURE
        }
    }
}
