//! One run: its options, the loop (step until the driver finishes, an FMU terminates or the
//! time limit; one trace row per whole second), the progress line, the stop reason judged from
//! the driver's marks, and the summary with the checks' warnings.

use super::*;
use crate::error::Error;
use crate::system::System;
use crate::verdict;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub ssp: PathBuf,
    pub parameter_set: String,
    pub procedure: Option<String>,
    pub step: f64,
    /// `instance.parameter=value` overrides, applied after the parameter set.
    pub sets: Vec<(String, String)>,
    /// A sweep variant's overrides, applied after `sets` (and named as the variant's in
    /// what is wrong with one).
    pub variant: Vec<(String, String)>,
    pub progress: bool,
    /// Safety net: stop after this much simulated time even if nothing ended the run.
    pub max_time: f64,
}

impl RunOptions {
    pub fn new(ssp: &Path, parameter_set: &str) -> RunOptions {
        RunOptions {
            ssp: ssp.to_path_buf(),
            parameter_set: parameter_set.to_string(),
            procedure: None,
            step: DEFAULT_STEP,
            sets: Vec::new(),
            variant: Vec::new(),
            progress: false,
            max_time: 1e6,
        }
    }

    /// `--ambient T`: the weather's air temperature, as the first of the `--set`s (so that a
    /// sweep's configuration records it like one); refused beside a `--set` of it.
    pub fn set_ambient(&mut self, t: &str) -> Result<(), String> {
        if self.sets.iter().any(|(name, _)| name == RUN.ambient) {
            return Err(format!(
                "--ambient {t} and --set {}: give one of them",
                RUN.ambient
            ));
        }
        self.sets
            .insert(0, (RUN.ambient.to_string(), t.to_string()));
        Ok(())
    }
}

/// A (time s, distance km) mark of the driver.
pub type Mark = (f64, f64);

/// The result of one run.
#[derive(Clone, Debug)]
pub struct Summary {
    pub procedure: String,
    pub parameter_set: String,
    pub stop_reason: StopReason,
    pub range_km: f64,
    pub driving_time_s: f64,
    pub macro_step_s: f64,
    pub wall_time_s: f64,
    pub nominal_energy_j: f64,
    pub ocv_energy_j: f64,
    /// `supply.wall` at the end, if the battery has it.
    pub wall_energy_j: Option<f64>,
    pub energy_balance_residual: f64,
    pub break_off: Option<Mark>,
    pub depleted: Option<Mark>,
    pub energies: Energies,
    pub simulated_time_s: f64,
    /// What the run measured for the checks (SOC range, speed error, trace statistics).
    pub observations: verdict::Observations,
    /// The checks' findings (`verdict::check`); empty for a trusted result.
    /// Values the SSP gave for variables its FMUs lack (read instead of the FMU's).
    pub given: Vec<crate::ssp::Given>,
    pub warnings: Vec<verdict::Warning>,
}

/// J to kWh.
pub fn kwh(j: f64) -> f64 {
    j / 3.6e6
}

impl Summary {
    /// "trusted", "warnings" or "untrusted" (see [`verdict`]).
    pub fn verdict(&self) -> &'static str {
        verdict::verdict(&self.warnings)
    }

    /// Energy drawn from the cells per km driven (0 before the first metre).
    pub fn consumption_wh_per_km(&self) -> f64 {
        if self.range_km > 0.0 {
            kwh(self.ocv_energy_j) * 1000.0 / self.range_km
        } else {
            0.0
        }
    }

    /// Energy from the wall per km driven (through the battery's charging efficiency).
    pub fn consumption_wall_wh_per_km(&self) -> Option<f64> {
        let wall = self.wall_energy_j?;
        Some(if self.range_km > 0.0 {
            kwh(wall) * 1000.0 / self.range_km
        } else {
            0.0
        })
    }

    pub fn average_speed_kmh(&self) -> f64 {
        if self.driving_time_s > 0.0 {
            self.range_km / (self.driving_time_s / 3600.0)
        } else {
            0.0
        }
    }

    /// The distance, if the run ended as a range test ends.
    pub fn range_test_km(&self) -> Option<f64> {
        self.stop_reason.ends_range_test().then_some(self.range_km)
    }
}

/// Refuses a step or a time limit that cannot make a run (before anything is loaded).
pub fn validate(opts: &RunOptions) -> Result<(), Error> {
    if !(opts.step > 0.0 && opts.step.is_finite()) {
        return Err(Error::Options(format!(
            "--step {} must be a positive number of seconds (the default is {DEFAULT_STEP} s; \
             the results are accurate up to {} s)",
            opts.step,
            verdict::STEP_ACCURACY_LIMIT_S
        )));
    }
    if opts.max_time.is_nan() || opts.max_time <= 0.0 {
        return Err(Error::Options(format!(
            "--max-time {} must be a positive number of seconds of simulated time \
             (leave it out to run until the procedure ends)",
            opts.max_time
        )));
    }
    Ok(())
}

/// The time of a trace row: the communication point's time rounded to the nanosecond, so
/// that k h reads as the decimal it stands for (30 * 0.1 s as 3, not 3.0000000000000004).
fn row_time(t: f64) -> f64 {
    (t * 1e9).round() / 1e9
}

fn mark(t: f64, s: f64) -> Option<Mark> {
    (t >= 0.0).then_some((t, s / 1000.0))
}

/// A driver's (time, distance) mark, if set (the marks are extras of our Driver.fmu; a
/// vendor driver without them still runs).
fn driver_mark(system: &System, (t, s): (&str, &str)) -> Option<Mark> {
    mark(
        system.real(t).unwrap_or(-1.0),
        system.real(s).unwrap_or(-1.0),
    )
}

/// How the loop ended.
enum LoopEnd {
    Finished,
    MaxTime,
    /// An FMU terminated at this time.
    FmuStop(f64),
}

/// Runs until the driver finishes (or an FMU terminates, or `max_time`); returns the
/// summary and the trace rows: one per whole second of simulated time (the first
/// communication point at or after it, to half a step), or one per communication point if
/// the step is longer; each row holds its own simulated time ([`DEFINITION`]'s columns).
pub fn run(opts: &RunOptions) -> Result<(Summary, Vec<Vec<f64>>), Error> {
    validate(opts)?;
    let started = Instant::now();
    let mut system = System::load(opts)?;
    run_loaded(&mut system, opts, started)
}

/// The run of a system loaded and initialized for `opts`.
pub(crate) fn run_loaded(
    system: &mut System,
    opts: &RunOptions,
    started: Instant,
) -> Result<(Summary, Vec<Vec<f64>>), Error> {
    let mut rows = Vec::new();
    let mut tracking = Tracking::new();
    let end = step_until_done(system, opts, &mut rows, &mut tracking).map_err(Error::Run)?;
    let summary = summarize(system, opts, end, tracking, started).map_err(Error::Run)?;
    Ok((summary, rows))
}

/// The run loop: steps `system`, sampling the trace into `rows`.
fn step_until_done(
    system: &mut System,
    opts: &RunOptions,
    rows: &mut Vec<Vec<f64>>,
    tracking: &mut Tracking,
) -> Result<LoopEnd, String> {
    let h = opts.step;
    let columns = DEFINITION.trace_columns;
    let mut next_sample = 0.0;
    let mut progress = Progress::new(opts.progress);
    let finished = system.boolean_probe(DEFINITION.finished_variable)?;
    let trace_names: Vec<&str> = columns.iter().filter_map(|c| c.variable).collect();
    let trace = system.trace_probe(&trace_names);
    let mut k: u64 = 0;
    let end = loop {
        if system.time + 0.5 * h >= next_sample {
            let mut row = Vec::with_capacity(columns.len());
            row.push(row_time(system.time));
            system.sample(&trace, &mut row);
            tracking.add(&row);
            rows.push(row);
            next_sample = (system.time + 0.5 * h).floor() + 1.0;
        }
        if system.read_boolean(&finished)? {
            break LoopEnd::Finished;
        }
        if system.time >= opts.max_time {
            break LoopEnd::MaxTime;
        }
        if let Some(t) = system.step(h).map_err(|e| step_hint(e, h))? {
            break LoopEnd::FmuStop(t);
        }
        k += 1;
        system.time = k as f64 * h;
        progress.stepped(system);
    };
    progress.end();
    Ok(end)
}

/// The progress line on stderr, when asked for and stderr is a terminal: time, distance and
/// SOC, rewritten at most every 200 ms.
struct Progress {
    on: bool,
    last: Instant,
}

impl Progress {
    fn new(wanted: bool) -> Progress {
        Progress {
            on: wanted && std::io::stderr().is_terminal(),
            last: Instant::now(),
        }
    }

    fn stepped(&mut self, system: &System) {
        if self.on && self.last.elapsed().as_millis() > 200 {
            self.last = Instant::now();
            eprint!(
                "\r  t = {:>8.0} s  s = {:>7.2} km  soc = {:>5.3}",
                system.time,
                system.real_or_zero(RUN.distance) / 1000.0,
                system.real_or_zero(RUN.soc)
            );
            let _ = std::io::stderr().flush();
        }
    }

    fn end(&self) {
        if self.on {
            eprintln!();
        }
    }
}

/// The stop reason and the (time, distance) the run ended at, from the driver's marks.
fn stop_reason(system: &System, end: &LoopEnd) -> Result<(StopReason, Mark), String> {
    let depleted = driver_mark(system, RUN.depleted);
    let break_off = driver_mark(system, RUN.break_off);
    let finished = driver_mark(system, RUN.finished);
    let here = (system.time, system.real(RUN.distance)? / 1000.0);
    Ok(match *end {
        LoopEnd::FmuStop(t) => {
            // The others stepped to the end of the step: take the distance back to the stop.
            let s_stop = system.real(RUN.distance)? - system.real(RUN.speed)? * (system.time - t);
            (StopReason::Depleted, (t, s_stop / 1000.0))
        }
        _ => match (finished, depleted, break_off) {
            (Some(f), Some(d), _) if (f.0 - d.0).abs() < 1e-9 => (StopReason::Depleted, d),
            (Some(f), _, Some(b)) if (f.0 - b.0).abs() < 1e-9 => (StopReason::BreakOff, b),
            _ if matches!(end, LoopEnd::MaxTime) => (StopReason::MaxTime, here),
            (Some(f), _, _) => (StopReason::EndOfProcedure, f),
            (None, _, _) => (StopReason::EndOfProcedure, here),
        },
    })
}

/// The summary of a finished loop, with the checks' warnings.
fn summarize(
    system: &System,
    opts: &RunOptions,
    end: LoopEnd,
    mut tracking: Tracking,
    started: Instant,
) -> Result<Summary, String> {
    let (energies, balance) = energies(system)?;
    let (stop_reason, (driving_time_s, range_km)) = stop_reason(system, &end)?;
    if let Ok(soc) = system.real(RUN.soc) {
        tracking.soc(soc);
    }
    let observations = verdict::Observations {
        trace_acceleration_max: system
            .real(RUN.trace_acceleration_max)
            .ok()
            .filter(|a| a.is_finite()),
        ..tracking.observations()
    };
    let mut summary = Summary {
        procedure: system
            .enumeration_item(RUN.procedure)
            .unwrap_or_else(|| "unknown".into()),
        parameter_set: opts.parameter_set.clone(),
        stop_reason,
        range_km,
        driving_time_s,
        macro_step_s: opts.step,
        wall_time_s: started.elapsed().as_secs_f64(),
        nominal_energy_j: balance.e_nom,
        ocv_energy_j: balance.e_ocv,
        wall_energy_j: system.real(DEFINITION.supply.wall).ok(),
        energy_balance_residual: balance.residual,
        break_off: driver_mark(system, RUN.break_off),
        depleted: driver_mark(system, RUN.depleted),
        energies,
        simulated_time_s: system.time,
        observations,
        given: system.given().to_vec(),
        warnings: Vec::new(),
    };
    summary.warnings = verdict::check(&summary, &summary.observations);
    Ok(summary)
}

/// An FMU's step failure at a step beyond the stability limit names the likely cause.
fn step_hint(e: String, h: f64) -> String {
    if h >= verdict::STEP_STABILITY_LIMIT_S {
        format!(
            "{e}\n(the step {h} s is beyond the speed loop's stability limit of {} s: \
             use a smaller --step; the default is {DEFAULT_STEP} s)",
            verdict::STEP_STABILITY_LIMIT_S
        )
    } else {
        e
    }
}

/// The position of the trace column `name` (a name the definition must have).
fn trace_column(name: &str) -> usize {
    DEFINITION
        .trace_columns
        .iter()
        .position(|c| c.name == name)
        .expect("a trace column of the definition")
}

/// SOC range and speed error over the trace rows.
struct Tracking {
    soc_min: f64,
    soc_max: f64,
    speed_error_squared: f64,
    samples: usize,
    v: usize,
    v_ref: usize,
    soc: usize,
}

impl Tracking {
    fn new() -> Tracking {
        Tracking {
            soc_min: f64::INFINITY,
            soc_max: f64::NEG_INFINITY,
            speed_error_squared: 0.0,
            samples: 0,
            v: trace_column("v"),
            v_ref: trace_column("v_ref"),
            soc: trace_column("soc"),
        }
    }

    fn soc(&mut self, soc: f64) {
        // NaN must fail the range check: keep it.
        self.soc_min = if soc.is_nan() {
            soc
        } else {
            self.soc_min.min(soc)
        };
        self.soc_max = if soc.is_nan() {
            soc
        } else {
            self.soc_max.max(soc)
        };
    }

    fn add(&mut self, row: &[f64]) {
        self.soc(row[self.soc]);
        let e = row[self.v] - row[self.v_ref];
        self.speed_error_squared += e * e;
        self.samples += 1;
    }

    fn observations(&self) -> verdict::Observations {
        verdict::Observations {
            soc_min: self.soc_min,
            soc_max: self.soc_max,
            speed_error_rms: (self.speed_error_squared / self.samples.max(1) as f64).sqrt(),
            trace_acceleration_max: None,
        }
    }
}
