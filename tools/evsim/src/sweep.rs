//! Parameter sweeps: many variants of one system, each run as its own set of instances
//! (its own extracted SSP, its own copies of the FMU binaries, its own `runner::run`), spread
//! over worker threads that take the next variant from a shared atomic index.
//!
//! A variant is a list of `instance.parameter=value` overrides, applied after the parameter
//! set and after the sweep's fixed `--set`s. Variants come either from grids (their
//! cartesian product; the first grid varies slowest, as in nested loops written in the
//! order of the flags) or from a CSV list (header = qualified parameter names, one row per
//! variant).
//!
//! The output CSV has one row per variant, in variant order whatever the order in which
//! they finish: the parameter columns (the values as given), then [`RESULT_COLUMNS`], then
//! `error` (empty unless that variant failed; its other result columns are then empty).
//! Numbers are written with Rust's `{}` (the shortest text that reads back as the same f64,
//! never in exponent notation), non-finite numbers as empty fields; a field is quoted (RFC
//! 4180) only if it holds a comma, a quote or a line break. tools/dask_sweep.py writes the
//! same format from each variant's summary.json.

use crate::runner::{self, RunOptions, Summary};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The result columns after the parameter columns (then `error`).
pub const RESULT_COLUMNS: &[&str] = &[
    "range_km",
    "driving_time_s",
    "consumption_wh_per_km",
    "stop_reason",
    "energy_balance_residual",
    "rolling_resistance_kwh",
    "aerodynamic_drag_kwh",
    "motor_kwh",
    "drivetrain_kwh",
    "braking_kwh",
    "inverter_kwh",
    "hv_cable_kwh",
    "auxiliary_kwh",
    "battery_kwh",
    "unused_kwh",
    "kinetic_final_kwh",
    "grade_kwh",
    "wall_time_s",
];

/// The variants of a sweep: one value per parameter name in each row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Variants {
    pub names: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Variants {
    /// The overrides of variant `k`.
    pub fn sets(&self, k: usize) -> Vec<(String, String)> {
        self.names
            .iter()
            .cloned()
            .zip(self.rows[k].iter().cloned())
            .collect()
    }
}

/// Parses `instance.parameter=v1,v2,...`.
pub fn parse_grid(arg: &str) -> Result<(String, Vec<String>), String> {
    let (name, values) = arg
        .split_once('=')
        .ok_or_else(|| format!("--grid {arg} is not instance.parameter=v1,v2,..."))?;
    let name = name.trim();
    if !name.contains('.') {
        return Err(format!(
            "--grid {arg}: '{name}' is not of the form instance.parameter"
        ));
    }
    let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
    if values.iter().any(String::is_empty) {
        return Err(format!("--grid {arg}: an empty value"));
    }
    Ok((name.to_string(), values))
}

/// The cartesian product of the grids; the first grid varies slowest.
pub fn grid(grids: &[(String, Vec<String>)]) -> Result<Variants, String> {
    let names: Vec<String> = grids.iter().map(|(n, _)| n.clone()).collect();
    check_names(&names)?;
    let mut rows: Vec<Vec<String>> = vec![Vec::new()];
    for (_, values) in grids {
        rows = rows
            .iter()
            .flat_map(|row| {
                values.iter().map(move |v| {
                    let mut r = row.clone();
                    r.push(v.clone());
                    r
                })
            })
            .collect();
    }
    if grids.is_empty() {
        rows.clear();
    }
    Ok(Variants { names, rows })
}

fn check_names(names: &[String]) -> Result<(), String> {
    for (i, n) in names.iter().enumerate() {
        if !n.contains('.') {
            return Err(format!("'{n}' is not of the form instance.parameter"));
        }
        if names[..i].contains(n) {
            return Err(format!("parameter {n} is given twice"));
        }
    }
    Ok(())
}

/// Reads a variant list: a CSV whose header holds the qualified parameter names and each
/// further line one variant. Empty lines and lines starting with '#' are skipped; fields
/// are trimmed and may not be quoted.
pub fn parse_list(text: &str, what: &str) -> Result<Variants, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let split = |l: &str| -> Vec<String> { l.split(',').map(|f| f.trim().to_string()).collect() };
    let (_, header) = lines
        .next()
        .ok_or_else(|| format!("{what}: no header line"))?;
    let names = split(header);
    check_names(&names).map_err(|e| format!("{what}: header: {e}"))?;
    let mut rows = Vec::new();
    for (i, line) in lines {
        let row = split(line);
        if row.len() != names.len() {
            return Err(format!(
                "{what}:{}: {} fields, the header has {}",
                i + 1,
                row.len(),
                names.len()
            ));
        }
        if row.iter().any(String::is_empty) {
            return Err(format!("{what}:{}: an empty field", i + 1));
        }
        rows.push(row);
    }
    Ok(Variants { names, rows })
}

pub fn read_list(path: &Path) -> Result<Variants, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse_list(&text, &path.display().to_string())
}

/// Runs every variant of `base` (its `sets` first, then the variant's) on `jobs` threads;
/// returns the results in variant order. `progress` reports each finished variant on stderr.
pub fn sweep(
    base: &RunOptions,
    variants: &Variants,
    jobs: usize,
    progress: bool,
) -> Vec<Result<Summary, String>> {
    let n = variants.rows.len();
    let jobs = jobs.clamp(1, n.max(1));
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<Summary, String>>>> = Mutex::new(vec![None; n]);
    let started = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= n {
                    break;
                }
                let mut opts = base.clone();
                opts.progress = false;
                opts.sets.extend(variants.sets(k));
                let result = std::panic::catch_unwind(|| runner::run(&opts))
                    .unwrap_or_else(|_| Err("the run panicked".into()))
                    .map(|(summary, _rows)| summary);
                if progress {
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    let what = match &result {
                        Ok(s) => format!("{} after {:.2} km", s.stop_reason, s.range_km),
                        Err(e) => format!("error: {}", e.lines().next().unwrap_or("")),
                    };
                    eprintln!(
                        "  [{d}/{n}, {:.1} s] variant {}: {what}",
                        started.elapsed().as_secs_f64(),
                        k + 1
                    );
                }
                results.lock().unwrap_or_else(|e| e.into_inner())[k] = Some(result);
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err("not run".into())))
        .collect()
}

/// A number as the CSV writes it: `{}`, or empty if not finite.
pub fn number(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// A field, quoted only if it needs to be.
pub fn field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The result fields of one run, as [`RESULT_COLUMNS`] (computed as in summary.json).
pub fn result_fields(s: &Summary) -> Vec<String> {
    let kwh = |j: f64| j / 3.6e6;
    let consumption = if s.range_km > 0.0 {
        kwh(s.ocv_energy_j) * 1000.0 / s.range_km
    } else {
        0.0
    };
    let mut fields = vec![
        number(s.range_km),
        number(s.driving_time_s),
        number(consumption),
        field(&s.stop_reason),
        number(s.energy_balance_residual),
    ];
    fields.extend(s.energies.groups().iter().map(|(_, j)| number(kwh(*j))));
    fields.push(number(s.wall_time_s));
    fields
}

/// The whole CSV: header, then one line per variant.
pub fn to_csv(variants: &Variants, results: &[Result<Summary, String>]) -> String {
    let mut header: Vec<String> = variants.names.iter().map(|n| field(n)).collect();
    header.extend(RESULT_COLUMNS.iter().map(|c| c.to_string()));
    header.push("error".into());
    let mut csv = header.join(",");
    csv.push('\n');
    for (row, result) in variants.rows.iter().zip(results) {
        let mut fields: Vec<String> = row.iter().map(|v| field(v)).collect();
        match result {
            Ok(s) => {
                fields.extend(result_fields(s));
                fields.push(String::new());
            }
            Err(e) => {
                fields.extend(RESULT_COLUMNS.iter().map(|_| String::new()));
                fields.push(field(e));
            }
        }
        csv.push_str(&fields.join(","));
        csv.push('\n');
    }
    csv
}

/// Usage of `evsim sweep` (also in main.rs's usage).
pub const USAGE: &str = "\
  evsim sweep --ssp DIR/Mamba.ssp --parameter-set NAME [--procedure P] [--step S]
              (--grid instance.parameter=v1,v2,... ... | --list VARIANTS.csv)
              [--set instance.parameter=value ...] [--jobs N] --out FILE.csv
      run every variant (the grids' cartesian product, or each row of the list) as its own
      system on N threads (default: the available cores); one CSV row per variant";

/// `evsim sweep ARGS`.
pub fn command(rest: &[String]) -> Result<(), String> {
    let mut ssp = None;
    let mut set_name = None;
    let mut out = None;
    let mut list = None;
    let mut grids = Vec::new();
    let mut jobs = None;
    let mut opts = RunOptions::new(Path::new(""), "");
    let mut i = 0;
    while i < rest.len() {
        let flag = rest[i].as_str();
        let value = rest
            .get(i + 1)
            .cloned()
            .ok_or_else(|| format!("sweep: {flag} needs a value\nusage:\n{USAGE}"));
        match flag {
            "--ssp" => ssp = Some(std::path::PathBuf::from(value?)),
            "--parameter-set" => set_name = Some(value?),
            "--procedure" => opts.procedure = Some(value?),
            "--out" => out = Some(std::path::PathBuf::from(value?)),
            "--list" => list = Some(std::path::PathBuf::from(value?)),
            "--grid" => grids.push(parse_grid(&value?)?),
            "--step" => {
                let v = value?;
                opts.step = v
                    .parse()
                    .map_err(|_| format!("sweep: --step {v} is not a number"))?;
            }
            "--jobs" => {
                let v = value?;
                jobs = Some(
                    v.parse::<usize>()
                        .ok()
                        .filter(|&j| j > 0)
                        .ok_or_else(|| format!("sweep: --jobs {v} is not a positive integer"))?,
                );
            }
            "--set" => {
                let v = value?;
                let (name, val) = v
                    .split_once('=')
                    .ok_or_else(|| format!("sweep: --set {v} is not instance.parameter=value"))?;
                opts.sets.push((name.to_string(), val.to_string()));
            }
            other => return Err(format!("sweep: unknown option {other}\nusage:\n{USAGE}")),
        }
        i += 2;
    }
    opts.ssp = ssp.ok_or_else(|| format!("sweep: --ssp is required\nusage:\n{USAGE}"))?;
    opts.parameter_set =
        set_name.ok_or_else(|| format!("sweep: --parameter-set is required\nusage:\n{USAGE}"))?;
    let out = out.ok_or_else(|| format!("sweep: --out is required\nusage:\n{USAGE}"))?;
    let variants = match (list, grids.is_empty()) {
        (Some(_), false) => return Err("sweep: give either --grid or --list, not both".into()),
        (Some(path), true) => read_list(&path)?,
        (None, false) => grid(&grids)?,
        (None, true) => {
            return Err(format!(
                "sweep: no variants (--grid or --list)\nusage:\n{USAGE}"
            ))
        }
    };
    if variants.rows.is_empty() {
        return Err("sweep: the variant list is empty".into());
    }
    let jobs = jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let jobs = jobs.min(variants.rows.len());
    eprintln!(
        "sweep: {} variants of {} on {jobs} thread(s)",
        variants.rows.len(),
        opts.parameter_set
    );
    let started = Instant::now();
    let results = sweep(&opts, &variants, jobs, true);
    let wall = started.elapsed().as_secs_f64();
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(&out, to_csv(&variants, &results))
        .map_err(|e| format!("{}: {e}", out.display()))?;
    let failed = results.iter().filter(|r| r.is_err()).count();
    let cpu: f64 = results
        .iter()
        .filter_map(|r| r.as_ref().ok())
        .map(|s| s.wall_time_s)
        .sum();
    println!(
        "wrote {} ({} variants, {failed} failed) in {wall:.2} s wall on {jobs} thread(s); \
         sum of the variants' run times {cpu:.2} s",
        out.display(),
        results.len()
    );
    if failed == results.len() {
        return Err(format!(
            "sweep: every variant failed; first: {}",
            results[0].as_ref().err().map_or("", |e| e.as_str())
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(arg: &str) -> (String, Vec<String>) {
        parse_grid(arg).unwrap()
    }

    #[test]
    fn grid_is_the_cartesian_product_first_slowest() {
        let v = grid(&[g("vehicle.m=600,657,800"), g("vehicle.C_d=0.3, 0.337")]).unwrap();
        assert_eq!(v.names, ["vehicle.m", "vehicle.C_d"]);
        let rows: Vec<String> = v.rows.iter().map(|r| r.join("/")).collect();
        assert_eq!(
            rows,
            [
                "600/0.3",
                "600/0.337",
                "657/0.3",
                "657/0.337",
                "800/0.3",
                "800/0.337"
            ]
        );
        assert_eq!(
            v.sets(1),
            [
                ("vehicle.m".to_string(), "600".to_string()),
                ("vehicle.C_d".to_string(), "0.337".to_string())
            ]
        );
        assert!(grid(&[]).unwrap().rows.is_empty());
        assert!(grid(&[g("vehicle.m=1"), g("vehicle.m=2")]).is_err());
        assert!(parse_grid("vehicle.m").is_err());
        assert!(parse_grid("m=1,2").is_err());
        assert!(parse_grid("vehicle.m=1,,2").is_err());
    }

    #[test]
    fn list_rows_in_order() {
        let v = parse_list(
            "# variants\nvehicle.m, battery.soc_0\n600,0.9\n\n800 ,1\n",
            "l.csv",
        )
        .unwrap();
        assert_eq!(v.names, ["vehicle.m", "battery.soc_0"]);
        assert_eq!(v.rows, [["600", "0.9"], ["800", "1"]]);
        assert!(parse_list("vehicle.m\n1,2\n", "l.csv")
            .unwrap_err()
            .contains("l.csv:2"));
        assert!(parse_list("", "l.csv").is_err());
    }

    #[test]
    fn csv_format() {
        assert_eq!(number(1.0), "1");
        assert_eq!(number(0.1 + 0.2), "0.30000000000000004");
        assert_eq!(number(1e-20), "0.00000000000000000001");
        assert_eq!(number(f64::NAN), "");
        assert_eq!(field("a,b \"c\""), "\"a,b \"\"c\"\"\"");
        let v = Variants {
            names: vec!["vehicle.m".into()],
            rows: vec![vec!["600".into()]],
        };
        let csv = to_csv(&v, &[Err("x, y".into())]);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0].split(',').count(), 1 + RESULT_COLUMNS.len() + 1);
        assert_eq!(
            lines[1],
            format!("600{}\"x, y\"", ",".repeat(RESULT_COLUMNS.len() + 1))
        );
    }
}
