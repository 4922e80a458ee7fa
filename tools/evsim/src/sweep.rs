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
//! The output CSV stands alone: per variant, its number (`variant`, 1-based), the
//! provenance (`procedure`, `parameter_set`, `step_s`), the parameter columns (the values
//! as given; the header names the unit, `vehicle.m [kg]`), then [`RESULT_COLUMNS`], then
//! `error` (empty unless that variant failed; its other result columns are then empty).
//! `range_km` is filled only for a run that ended as a range test ends (depleted or
//! break-off); `distance_km` always. Numbers are written with Rust's `{}` (the shortest
//! text that reads back as the same f64, never in exponent notation), non-finite numbers
//! as empty fields; a field is quoted (RFC 4180) only if it holds a comma, a quote or a
//! line break. tools/dask_sweep.py writes the same format from each variant's summary.json.
//!
//! Rows go to the file as variants finish (each line written and flushed at once), so an
//! interrupted sweep loses only the variants that were running; at the end the file is
//! rewritten in variant order. `--resume` reads such a file back, keeps the rows of the
//! variants that succeeded (keyed by their parameter values; the provenance must match)
//! and runs only the others.

use crate::runner::{self, RunOptions, Summary};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The columns before the parameter columns.
pub const PROVENANCE_COLUMNS: &[&str] = &["variant", "procedure", "parameter_set", "step_s"];

/// The result columns after the parameter columns (then `error`).
pub const RESULT_COLUMNS: &[&str] = &[
    "range_km",
    "distance_km",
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
    "verdict",
    "warnings",
];

/// Stop reasons that end a range test: only these give the run's distance as a range.
pub const RANGE_STOPS: &[&str] = &["depleted", "break_off"];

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

/// One finished variant: its result fields ([`RESULT_COLUMNS`] then `error`) and whether
/// it succeeded.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub procedure: String,
    pub fields: Vec<String>,
    pub ok: bool,
    pub untrusted: bool,
}

impl Outcome {
    pub fn of(result: &Result<Summary, String>, procedure: &str) -> Outcome {
        match result {
            Ok(s) => {
                let mut fields = result_fields(s);
                fields.push(String::new());
                Outcome {
                    procedure: s.procedure.clone(),
                    fields,
                    ok: true,
                    untrusted: s.verdict() == "untrusted",
                }
            }
            Err(e) => {
                let mut fields: Vec<String> =
                    RESULT_COLUMNS.iter().map(|_| String::new()).collect();
                fields.push(field(e));
                Outcome {
                    procedure: procedure.to_string(),
                    fields,
                    ok: false,
                    untrusted: false,
                }
            }
        }
    }
}

/// The sweep's table: header and how a variant's line is written.
pub struct Table {
    pub header: String,
    pub parameter_set: String,
    pub step: String,
}

impl Table {
    /// `units[k]` is the unit of parameter `k`, if it has one.
    pub fn new(variants: &Variants, units: &[Option<String>], base: &RunOptions) -> Table {
        let mut header: Vec<String> = PROVENANCE_COLUMNS.iter().map(|c| c.to_string()).collect();
        for (name, unit) in variants.names.iter().zip(units) {
            header.push(field(&match unit {
                Some(u) if !u.is_empty() => format!("{name} [{u}]"),
                _ => name.clone(),
            }));
        }
        header.extend(RESULT_COLUMNS.iter().map(|c| c.to_string()));
        header.push("error".into());
        Table {
            header: header.join(","),
            parameter_set: base.parameter_set.clone(),
            step: number(base.step),
        }
    }

    /// Variant `k`'s line (no line end).
    pub fn line(&self, variants: &Variants, k: usize, outcome: &Outcome) -> String {
        let mut fields = vec![
            (k + 1).to_string(),
            field(&outcome.procedure),
            field(&self.parameter_set),
            self.step.clone(),
        ];
        fields.extend(variants.rows[k].iter().map(|v| field(v)));
        fields.extend(outcome.fields.iter().cloned());
        fields.join(",")
    }
}

/// Splits one CSV record (RFC 4180 quoting, as [`field`] writes it).
pub fn split_record(line: &str) -> Option<Vec<String>> {
    let mut fields = Vec::new();
    let mut current = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                current.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => current.push(c),
            (false, '"') if current.is_empty() => quoted = true,
            (false, ',') => fields.push(std::mem::take(&mut current)),
            (false, c) => current.push(c),
        }
    }
    if quoted {
        return None;
    }
    fields.push(current);
    Some(fields)
}

/// Splits a CSV text into records (a quoted field may hold a line break). A last record
/// without its line end (cut off by an interruption) is dropped.
pub fn records(text: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut pending = String::new();
    let mut rest = text;
    while let Some(end) = rest.find('\n') {
        pending.push_str(&rest[..end]);
        rest = &rest[end + 1..];
        if let Some(r) = split_record(pending.trim_end_matches('\r')) {
            out.push(r);
            pending.clear();
        } else {
            pending.push('\n');
        }
    }
    out
}

/// The successful rows of an earlier (possibly interrupted) run of the same sweep in
/// `text`, by variant: for each variant either its outcome or None (to be run).
pub fn resume_outcomes(
    text: &str,
    table: &Table,
    variants: &Variants,
    what: &str,
) -> Result<Vec<Option<Outcome>>, String> {
    let mut recs = records(text).into_iter();
    let header = recs.next().unwrap_or_default();
    let expected = split_record(&table.header).unwrap_or_default();
    if header != expected {
        return Err(format!(
            "--resume: {what} is not a table of this sweep (its header differs: other \
             parameters or an older format); choose another --out"
        ));
    }
    let p = PROVENANCE_COLUMNS.len();
    let n = variants.names.len();
    let mut outcomes: Vec<Option<Outcome>> = vec![None; variants.rows.len()];
    for rec in recs {
        if rec.len() != header.len() {
            continue;
        }
        if rec[2] != table.parameter_set || rec[3] != table.step {
            return Err(format!(
                "--resume: {what} holds a sweep of parameter set '{}' at step {} s, not '{}' \
                 at {} s; choose another --out",
                rec[2], rec[3], table.parameter_set, table.step
            ));
        }
        let error = rec.last().map_or("", String::as_str);
        if !error.is_empty() {
            continue; // a failed variant runs again
        }
        let values = &rec[p..p + n];
        let slot =
            (0..variants.rows.len()).find(|&k| outcomes[k].is_none() && variants.rows[k] == values);
        if let Some(k) = slot {
            let fields: Vec<String> = rec[p + n..].iter().map(|f| field(f)).collect();
            let verdict_at = p
                + n
                + RESULT_COLUMNS
                    .iter()
                    .position(|c| *c == "verdict")
                    .unwrap_or(0);
            outcomes[k] = Some(Outcome {
                procedure: rec[1].clone(),
                untrusted: rec[verdict_at] == "untrusted",
                fields,
                ok: true,
            });
        }
    }
    Ok(outcomes)
}

/// Runs the variants of `base` whose outcome is still None (its `sets` first, then the
/// variant's) on `jobs` threads; `finished(k, outcome)` is called, under a lock, as each
/// one finishes. `progress` reports each finished variant on stderr.
pub fn sweep(
    base: &RunOptions,
    variants: &Variants,
    outcomes: &mut [Option<Outcome>],
    jobs: usize,
    progress: bool,
    procedure: &str,
    finished: &mut (dyn FnMut(usize, &Outcome) + Send),
) {
    let todo: Vec<usize> = (0..outcomes.len())
        .filter(|&k| outcomes[k].is_none())
        .collect();
    let n = todo.len();
    let jobs = jobs.clamp(1, n.max(1));
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let shared = Mutex::new((outcomes, finished));
    let started = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::Relaxed);
                if j >= n {
                    break;
                }
                let k = todo[j];
                let mut opts = base.clone();
                opts.progress = false;
                opts.sets.extend(variants.sets(k));
                let result = std::panic::catch_unwind(|| runner::run(&opts))
                    .unwrap_or_else(|_| Err("the run panicked".into()))
                    .map(|(summary, _rows)| summary);
                let outcome = Outcome::of(&result, procedure);
                if progress {
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    let what = match &result {
                        Ok(s) => format!(
                            "{} after {:.2} km, {}",
                            s.stop_reason,
                            s.range_km,
                            s.verdict()
                        ),
                        Err(e) => format!("error: {}", e.lines().next().unwrap_or("")),
                    };
                    eprintln!(
                        "  [{d}/{n}, {:.1} s] variant {}: {what}",
                        started.elapsed().as_secs_f64(),
                        k + 1
                    );
                }
                let mut guard = shared.lock().unwrap_or_else(|e| e.into_inner());
                (guard.1)(k, &outcome);
                guard.0[k] = Some(outcome);
            });
        }
    });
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
    let range = if RANGE_STOPS.contains(&s.stop_reason.as_str()) {
        number(s.range_km)
    } else {
        String::new()
    };
    let mut fields = vec![
        range,
        number(s.range_km),
        number(s.driving_time_s),
        number(consumption),
        field(&s.stop_reason),
        number(s.energy_balance_residual),
    ];
    fields.extend(s.energies.groups().iter().map(|(_, j)| number(kwh(*j))));
    fields.push(number(s.wall_time_s));
    fields.push(s.verdict().to_string());
    fields.push(field(&crate::verdict::one_line(&s.warnings)));
    fields
}

/// The whole CSV in variant order: header, then one line per variant.
pub fn to_csv(table: &Table, variants: &Variants, outcomes: &[Option<Outcome>]) -> String {
    let mut csv = table.header.clone();
    csv.push('\n');
    for (k, outcome) in outcomes.iter().enumerate() {
        if let Some(o) = outcome {
            csv.push_str(&table.line(variants, k, o));
            csv.push('\n');
        }
    }
    csv
}

/// Usage of `evsim sweep` (also in main.rs's usage).
pub const USAGE: &str = "\
  evsim sweep --ssp DIR/Mamba.ssp --parameter-set NAME [--procedure P] [--step S]
              [--max-time S] (--grid instance.parameter=v1,v2,... ... | --list VARIANTS.csv)
              [--set instance.parameter=value ...] [--jobs N] --out FILE.csv [--resume]
              [--accept-untrusted] [--dry-run]
      run every variant (the grids' cartesian product, or each row of the list) as its own
      system on N threads (default: the available cores); one CSV row per variant, written
      as it finishes; --resume continues an interrupted FILE.csv; exits 1 if a variant
      failed, 2 if one is untrusted (unless --accept-untrusted); --dry-run checks the
      arguments and prints the table's header as JSON without running anything";

/// Checks --out before anything runs: the directory is created, the file must not be a
/// directory, and must not exist unless resuming.
fn prepare_output_file(out: &Path, resume: bool) -> Result<Option<String>, String> {
    let hint = "choose a writable file with --out";
    if out.is_dir() {
        return Err(format!("--out {}: is a directory; {hint}", out.display()));
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        if dir.exists() && !dir.is_dir() {
            return Err(format!(
                "--out {}: {} is not a directory (Not a directory); {hint}",
                out.display(),
                dir.display()
            ));
        }
        std::fs::create_dir_all(dir).map_err(|e| {
            format!(
                "--out {}: cannot create {}: {e}; {hint}",
                out.display(),
                dir.display()
            )
        })?;
    }
    if out.exists() {
        if !resume {
            return Err(format!(
                "--out {} exists: pass --resume to continue that sweep, or remove it or \
                 choose another file",
                out.display()
            ));
        }
        let text =
            std::fs::read_to_string(out).map_err(|e| format!("--out {}: {e}", out.display()))?;
        std::fs::OpenOptions::new()
            .append(true)
            .open(out)
            .map_err(|e| format!("--out {}: cannot write it: {e}; {hint}", out.display()))?;
        return Ok(Some(text));
    }
    std::fs::File::create(out)
        .map_err(|e| format!("--out {}: cannot write it: {e}; {hint}", out.display()))?;
    Ok(None)
}

/// `evsim sweep ARGS`; the exit status: 0, 1 (a variant failed) or 2 (one is untrusted).
pub fn command(rest: &[String]) -> Result<std::process::ExitCode, String> {
    let mut ssp = None;
    let mut set_name = None;
    let mut out = None;
    let mut list = None;
    let mut grids = Vec::new();
    let mut jobs = None;
    let mut resume = false;
    let mut accept_untrusted = false;
    let mut dry_run = false;
    let mut opts = RunOptions::new(Path::new(""), "");
    let mut i = 0;
    while i < rest.len() {
        let flag = rest[i].as_str();
        match flag {
            "--resume" | "--accept-untrusted" | "--dry-run" => {
                resume |= flag == "--resume";
                accept_untrusted |= flag == "--accept-untrusted";
                dry_run |= flag == "--dry-run";
                i += 1;
                continue;
            }
            _ => {}
        }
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
            "--max-time" => {
                let v = value?;
                opts.max_time = v
                    .parse()
                    .map_err(|_| format!("sweep: --max-time {v} is not a number"))?;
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
    runner::validate(&opts).map_err(|e| format!("sweep: {e}"))?;
    // The system once, before any variant: the parameter names exist (and their units).
    let system = runner::System::load(&opts)?;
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
    if dry_run {
        // For evsim.dask_sweep: everything checked, nothing run, the table's format and the
        // variants (so that Python never expands a grid or reads a list itself).
        let strings = |v: &[String]| {
            let quoted: Vec<String> = v
                .iter()
                .map(|s| format!("\"{}\"", crate::verdict::json_escape(s)))
                .collect();
            format!("[{}]", quoted.join(", "))
        };
        let rows: Vec<String> = variants.rows.iter().map(|r| strings(r)).collect();
        println!(
            "{{\"procedure\": \"{}\", \"step_s\": \"{}\", \"header\": \"{}\", \"names\": {}, \"rows\": [{}]}}",
            crate::verdict::json_escape(&procedure),
            table.step,
            crate::verdict::json_escape(&table.header),
            strings(&variants.names),
            rows.join(", ")
        );
        return Ok(std::process::ExitCode::SUCCESS);
    }
    let earlier = prepare_output_file(&out, resume)?;
    let mut outcomes = match &earlier {
        Some(text) => resume_outcomes(text, &table, &variants, &out.display().to_string())?,
        None => vec![None; variants.rows.len()],
    };
    let kept = outcomes.iter().filter(|o| o.is_some()).count();
    // The journal: what is kept (replacing the file at once, so that an interruption now
    // loses nothing), then each variant's line as it finishes.
    let sorted = std::path::PathBuf::from(format!("{}.sorting", out.display()));
    let mut journal = std::fs::write(&sorted, to_csv(&table, &variants, &outcomes))
        .and_then(|()| std::fs::rename(&sorted, &out))
        .and_then(|()| std::fs::OpenOptions::new().append(true).open(&out))
        .map_err(|e| format!("{}: {e}", out.display()))?;
    let jobs = jobs
        .unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        })
        .min(variants.rows.len() - kept)
        .max(1);
    let n = variants.rows.len();
    eprintln!(
        "sweep: {} variant(s) of {} on {jobs} thread(s){}",
        n - kept,
        opts.parameter_set,
        if resume {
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
    sweep(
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
    std::fs::write(&sorted, to_csv(&table, &variants, &outcomes))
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
        return Ok(std::process::ExitCode::FAILURE);
    }
    if !untrusted.is_empty() {
        if accept_untrusted {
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
            return Ok(std::process::ExitCode::from(2));
        }
    }
    Ok(std::process::ExitCode::SUCCESS)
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
        let base = RunOptions::new(Path::new("x.ssp"), "seed");
        let table = Table::new(&v, &[Some("kg".into())], &base);
        assert!(table
            .header
            .starts_with("variant,procedure,parameter_set,step_s,vehicle.m [kg],"));
        let o = Outcome::of(&Err("x, y".into()), "wltc");
        let csv = to_csv(&table, &v, &[Some(o.clone())]);
        let lines: Vec<&str> = csv.lines().collect();
        let columns = PROVENANCE_COLUMNS.len() + 1 + RESULT_COLUMNS.len() + 1;
        assert_eq!(lines[0].split(',').count(), columns);
        assert_eq!(
            lines[1],
            format!(
                "1,wltc,seed,0.1,600{}\"x, y\"",
                ",".repeat(RESULT_COLUMNS.len() + 1)
            )
        );
        // read back: a failed row runs again, a cut-off last line is dropped
        assert_eq!(records("a,\"b\nc\",d\ne,f"), [vec!["a", "b\nc", "d"]]);
        let kept = resume_outcomes(&csv, &table, &v, "f.csv").unwrap();
        assert_eq!(kept, [None]);
    }
}
