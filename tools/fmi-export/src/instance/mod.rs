//! One FMU instance: the FMI 2.0 co-simulation state machine, value access by value
//! reference, stepping with the model's internal steps, and FMU states. Safe Rust: the C ABI
//! (ffi.rs) only converts arguments and forwards here. By job: the phases and the masks of
//! the calls allowed in each (phase.rs), value access with the per-step fast paths
//! (access.rs), stepping (here), FMU states and their validation (fmu_state.rs).

mod access;
mod fmu_state;
mod phase;

use fmu_state::check_declared_ranges;
pub use phase::*;

use crate::blob;
use crate::logging::{Category, LogSink, Status, CATEGORIES};
use crate::model::{EventLog, InitContext, Model, StepOutcome};
use crate::variables::{
    boolean_reads, check_integer_range, check_item, check_real_range, real_in_range,
    wrong_value_reference, Access, Causality, Kind, Read, RealSlot,
};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::ffi::CString;
use std::path::PathBuf;

/// Everything an FMU state holds: the model value and the runtime's own state.
#[derive(Clone, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Snapshot<M: Model> {
    model: M,
    phase: Phase,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    last_successful_time: f64,
    terminated: bool,
    needs_init: bool,
}

/// Adapts the instance's logger to the model's event log.
struct Events<'a> {
    sink: &'a dyn LogSink,
    on: bool,
    warnings_on: bool,
    /// A warning was reported: the call returns fmi2Warning.
    warned: bool,
}

impl EventLog for Events<'_> {
    fn event(&mut self, message: &str) {
        if self.on {
            self.sink.emit(Status::Ok, Category::Events, message);
        }
    }

    fn warning(&mut self, message: &str) {
        self.warned = true;
        if self.warnings_on {
            self.sink.emit(Status::Warning, Category::Warning, message);
        }
    }
}

pub struct Instance<M: Model> {
    sink: Box<dyn LogSink>,
    logging_on: bool,
    /// Categories switched off by name through fmi2SetDebugLogging.
    disabled: u8,
    /// Categories switched on by name (debug categories need this or loggingOn).
    enabled: u8,
    resource_dir: Option<PathBuf>,
    /// By value reference (`None` where the variable is of another type): the Reals for
    /// the per-step get and set, the Booleans for the per-step get.
    reals: Vec<Option<RealSlot<M>>>,
    booleans: Vec<Option<Read<M, bool>>>,
    s: Snapshot<M>,
    /// Outputs must be recomputed before the next read.
    outputs_stale: bool,
    /// The same for the outputs declared `derived` (recomputed only when one is read).
    derived_stale: bool,
    /// FMU states handed out by fmi2GetFMUstate / fmi2DeSerializeFMUstate, by address.
    states: HashMap<usize, Box<Snapshot<M>>>,
    /// Strings returned by fmi2GetString live until the next call that returns strings.
    returned: Vec<CString>,
    /// The blob measured by fmi2SerializedFMUstateSize, reused by fmi2SerializeFMUstate.
    serialized: Option<(usize, Vec<u8>)>,
}

/// Time comparison tolerance for communication points (masters accumulate time in floating point).
fn time_tolerance(t: f64, h: f64) -> f64 {
    1e-9 * t.abs().max(h.abs()).max(1.0)
}

impl<M: Model> Instance<M> {
    pub fn new(sink: Box<dyn LogSink>, logging_on: bool, resource_dir: Option<PathBuf>) -> Self {
        let reals = RealSlot::table(M::variables());
        let booleans = boolean_reads(M::variables());
        Instance {
            sink,
            logging_on,
            disabled: 0,
            enabled: 0,
            resource_dir,
            reals,
            booleans,
            s: Self::fresh_snapshot(),
            outputs_stale: true,
            derived_stale: true,
            states: HashMap::new(),
            returned: Vec::new(),
            serialized: None,
        }
    }

    fn fresh_snapshot() -> Snapshot<M> {
        Snapshot {
            model: M::new(),
            phase: Phase::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            last_successful_time: 0.0,
            terminated: false,
            needs_init: true,
        }
    }

    pub fn phase(&self) -> Phase {
        self.s.phase
    }

    pub fn model(&self) -> &M {
        &self.s.model
    }

    // ---- logging -------------------------------------------------------------------------

    #[inline]
    fn category_on(&self, category: Category) -> bool {
        let bit = category.bit();
        if self.disabled & bit != 0 {
            return false;
        }
        !category.is_debug() || self.logging_on || self.enabled & bit != 0
    }

    pub fn log(&self, status: Status, category: Category, message: &str) {
        if self.category_on(category) {
            self.sink.emit(status, category, message);
        }
    }

    /// Logs a refusal and returns fmi2Error.
    pub fn error(&self, message: &str) -> Status {
        self.log(Status::Error, Category::Error, message);
        Status::Error
    }

    /// Logs a successful call under logAll; the message is built only when someone listens.
    #[inline]
    pub fn trace(&self, message: impl FnOnce() -> String) {
        if self.category_on(Category::All) {
            self.sink.emit(Status::Ok, Category::All, &message());
        }
    }

    /// Marks the instance fatal after a panic inside a call.
    pub fn fatal(&mut self, message: &str) -> Status {
        self.s.phase = Phase::Fatal;
        self.log(Status::Fatal, Category::Fatal, message);
        Status::Fatal
    }

    /// The state-machine check every call makes first (the refusal built out of line).
    #[inline]
    pub fn check(&self, call: &str, mask: Allowed) -> Result<(), Status> {
        if mask.contains(self.s.phase) {
            Ok(())
        } else {
            Err(self.refuse_in_state(call, mask))
        }
    }

    #[cold]
    #[inline(never)]
    fn refuse_in_state(&self, call: &str, mask: Allowed) -> Status {
        self.error(&format!(
            "{call}: not allowed in state '{}'; allowed in: {}",
            self.s.phase.describe(),
            describe_mask(mask)
        ))
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        if let Err(s) = self.check("fmi2SetDebugLogging", ANY_BUT_FATAL) {
            return s;
        }
        if categories.is_empty() {
            self.logging_on = on;
            self.disabled = 0;
            self.enabled = 0;
            return Status::Ok;
        }
        let mut bits = 0u8;
        for name in categories {
            match CATEGORIES.iter().find(|c| c.1 == name.as_str()) {
                Some(c) => bits |= c.0.bit(),
                None => {
                    let known: Vec<&str> = CATEGORIES.iter().map(|c| c.1).collect();
                    return self.error(&format!(
                        "fmi2SetDebugLogging: unknown log category '{name}'; known: {}",
                        known.join(", ")
                    ));
                }
            }
        }
        if on {
            self.enabled |= bits;
            self.disabled &= !bits;
        } else {
            self.disabled |= bits;
            self.enabled &= !bits;
        }
        Status::Ok
    }

    // ---- life cycle ----------------------------------------------------------------------

    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Status {
        if let Err(s) = self.check("fmi2SetupExperiment", SETUP_EXPERIMENT) {
            return s;
        }
        if !start.is_finite() {
            return self.error(&format!(
                "fmi2SetupExperiment: startTime = {start} is not a finite number"
            ));
        }
        if let Some(stop) = stop {
            if stop.is_nan() || stop < start {
                return self.error(&format!(
                    "fmi2SetupExperiment: stopTime = {stop} must be a number >= startTime = {start}"
                ));
            }
        }
        self.s.start_time = start;
        self.s.time = start;
        self.s.last_successful_time = start;
        self.s.stop_time = stop;
        self.s.needs_init = true;
        self.trace(|| format!("fmi2SetupExperiment(start = {start}, stop = {stop:?})"));
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.check("fmi2EnterInitializationMode", ENTER_INIT) {
            return s;
        }
        self.s.phase = Phase::InitializationMode;
        self.s.needs_init = true;
        self.invalidate_outputs();
        self.trace(|| "fmi2EnterInitializationMode".into());
        Status::Ok
    }

    /// Runs the model's initialization if parameters changed since the last one.
    fn ensure_initialized(&mut self, call: &str) -> Result<(), Status> {
        if !self.s.needs_init {
            return Ok(());
        }
        let ctx = InitContext {
            start_time: self.s.start_time,
            resource_dir: self.resource_dir.as_deref(),
        };
        let on = self.category_on(Category::Events);
        let warnings_on = self.category_on(Category::Warning);
        let mut events = Events {
            sink: &*self.sink,
            on,
            warnings_on,
            warned: false,
        };
        let checked = check_declared_ranges(&self.s.model)
            .and_then(|()| self.s.model.initialize(&ctx, &mut events));
        match checked {
            Ok(()) => {
                self.s.needs_init = false;
                self.invalidate_outputs();
                Ok(())
            }
            Err(msg) => Err(self.error(&format!("{call}: initialization failed: {msg}"))),
        }
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.check("fmi2ExitInitializationMode", EXIT_INIT) {
            return s;
        }
        if let Err(s) = self.ensure_initialized("fmi2ExitInitializationMode") {
            self.s.phase = Phase::Error;
            return s;
        }
        if let Err(s) = self.refresh_derived("fmi2ExitInitializationMode") {
            self.s.phase = Phase::Error;
            return s;
        }
        self.s.phase = Phase::StepComplete;
        self.trace(|| "fmi2ExitInitializationMode".into());
        Status::Ok
    }

    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.check("fmi2Terminate", TERMINATE) {
            return s;
        }
        self.s.phase = Phase::Terminated;
        self.trace(|| "fmi2Terminate".into());
        Status::Ok
    }

    pub fn reset(&mut self) -> Status {
        if let Err(s) = self.check("fmi2Reset", RESET) {
            return s;
        }
        self.s = Self::fresh_snapshot();
        self.invalidate_outputs();
        self.serialized = None;
        self.trace(|| "fmi2Reset".into());
        Status::Ok
    }

    // ---- stepping ------------------------------------------------------------------------

    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        if let Err(s) = self.check("fmi2DoStep", DO_STEP) {
            return s;
        }
        if !(h > 0.0 && h.is_finite()) {
            return self.error(&format!(
                "fmi2DoStep: communicationStepSize = {h} must be a finite number > 0"
            ));
        }
        if !t.is_finite() || (t - self.s.time).abs() > time_tolerance(self.s.time, h) {
            return self.error(&format!(
                "fmi2DoStep: currentCommunicationPoint = {t} does not continue from the previous step, which ended at {}",
                self.s.time
            ));
        }
        if let Some(stop) = self.s.stop_time {
            if t + h > stop + time_tolerance(stop, h) {
                return self.error(&format!(
                    "fmi2DoStep: the step from {t} by {h} ends past the stop time {stop} given to fmi2SetupExperiment"
                ));
            }
        }
        let max_step = self.s.model.max_step();
        // One internal step, the common case, without the ceil.
        let substeps = if h <= max_step {
            1.0
        } else {
            (h / max_step).ceil().max(1.0)
        };
        if substeps.is_nan() || substeps > 1e9 {
            return self.error(&format!(
                "fmi2DoStep: a step of {h} s needs {substeps} internal steps of solver.max_step = {max_step} s: too many"
            ));
        }
        let n = substeps as u64;
        self.invalidate_outputs();
        self.s.model.begin_communication_step(t, h);
        let on = self.category_on(Category::Events);
        let warnings_on = self.category_on(Category::Warning);
        let mut events = Events {
            sink: &*self.sink,
            on,
            warnings_on,
            warned: false,
        };
        let mut t_k = t;
        for k in 1..=n {
            // Internal points from the master's time directly, so the last one is exactly t + h.
            let t_next = if k == n {
                t + h
            } else {
                t + h * (k as f64 / n as f64)
            };
            match self.s.model.step(t_k, t_next - t_k, &mut events) {
                StepOutcome::Continue => {}
                StepOutcome::Stop { time, reason } => {
                    self.s.time = time;
                    self.s.last_successful_time = time;
                    self.s.terminated = true;
                    self.s.phase = Phase::StepFailed;
                    self.log(
                        Status::Discard,
                        Category::Discard,
                        &format!("fmi2DoStep: stopped at t = {time} s: {reason}"),
                    );
                    return Status::Discard;
                }
                StepOutcome::Fail(msg) => {
                    self.s.phase = Phase::Error;
                    return self.error(&format!(
                        "fmi2DoStep: integration failed at t = {t_k} s: {msg}"
                    ));
                }
            }
            t_k = t_next;
        }
        let warned = events.warned;
        self.s.time = t + h;
        self.s.last_successful_time = t + h;
        self.trace(|| format!("fmi2DoStep(t = {t}, h = {h}): {n} internal steps"));
        if warned {
            Status::Warning
        } else {
            Status::Ok
        }
    }

    pub fn terminated(&self) -> Result<bool, Status> {
        self.check("fmi2GetBooleanStatus", STATUS)?;
        Ok(self.s.terminated)
    }

    pub fn last_successful_time(&self) -> Result<f64, Status> {
        self.check("fmi2GetRealStatus", STATUS)?;
        Ok(self.s.last_successful_time)
    }
}
