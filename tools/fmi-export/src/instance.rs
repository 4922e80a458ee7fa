//! One FMU instance: the FMI 2.0 co-simulation state machine, value access by value
//! reference, stepping with the model's internal steps, and FMU states. Safe Rust: the C ABI
//! (ffi.rs) only converts arguments and forwards here.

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

/// The states of the FMI 2.0 co-simulation state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    Fatal,
}

impl Phase {
    const fn bit(self) -> u8 {
        1 << (self as u8)
    }
    fn describe(self) -> &'static str {
        match self {
            Phase::Instantiated => "instantiated",
            Phase::InitializationMode => "initialization mode",
            Phase::StepComplete => "step complete",
            Phase::StepFailed => "step failed",
            Phase::Terminated => "terminated",
            Phase::Error => "error",
            Phase::Fatal => "fatal",
        }
    }
}

/// A set of phases, as a bit mask (Reference-FMUs style).
#[derive(Clone, Copy)]
pub struct Allowed(u8);

const fn allowed(phases: &[Phase]) -> Allowed {
    let mut mask = 0;
    let mut i = 0;
    while i < phases.len() {
        mask |= phases[i].bit();
        i += 1;
    }
    Allowed(mask)
}

use Phase::*;
pub const SETUP_EXPERIMENT: Allowed = allowed(&[Instantiated]);
pub const ENTER_INIT: Allowed = allowed(&[Instantiated]);
pub const EXIT_INIT: Allowed = allowed(&[InitializationMode]);
pub const TERMINATE: Allowed = allowed(&[StepComplete, StepFailed]);
pub const RESET: Allowed = allowed(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
]);
pub const GET: Allowed = allowed(&[InitializationMode, StepComplete, StepFailed, Terminated]);
pub const SET: Allowed = allowed(&[Instantiated, InitializationMode, StepComplete]);
pub const DO_STEP: Allowed = allowed(&[StepComplete]);
pub const STATUS: Allowed = allowed(&[StepComplete, StepFailed, Terminated]);
pub const GET_STATE: Allowed = allowed(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
]);
pub const SET_STATE: Allowed = allowed(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
]);
pub const ANY_BUT_FATAL: Allowed = allowed(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
]);

fn describe_mask(mask: Allowed) -> String {
    [
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
        Fatal,
    ]
    .iter()
    .filter(|p| mask.0 & p.bit() != 0)
    .map(|p| p.describe())
    .collect::<Vec<_>>()
    .join(", ")
}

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
        if mask.0 & self.s.phase.bit() != 0 {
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

    // ---- values --------------------------------------------------------------------------

    /// The table index of value reference `vr` if it names a variable of `base`.
    fn lookup(&self, call: &str, base: Kind, vr: u32) -> Result<usize, Status> {
        let vars = M::variables();
        match vars.get(vr as usize) {
            Some(v) if v.base_type() == base => Ok(vr as usize),
            _ => Err(self.error(&format!(
                "{call}: {}",
                wrong_value_reference(vars, base, vr)
            ))),
        }
    }

    /// An input, a parameter or the state changed: every output is recomputed before it is read.
    fn invalidate_outputs(&mut self) {
        self.outputs_stale = true;
        self.derived_stale = true;
    }

    /// Recomputes the `derived` outputs if they are stale (after the others).
    fn refresh_derived(&mut self, call: &str) -> Result<(), Status> {
        self.refresh_outputs(call)?;
        if self.derived_stale {
            if let Err(msg) = self.s.model.update_derived_outputs() {
                return Err(self.error(&format!("{call}: cannot compute the outputs: {msg}")));
            }
            self.derived_stale = false;
        }
        Ok(())
    }

    fn refresh_outputs(&mut self, call: &str) -> Result<(), Status> {
        if self.outputs_stale {
            if let Err(msg) = self.s.model.update_outputs() {
                return Err(self.error(&format!("{call}: cannot compute the outputs: {msg}")));
            }
            self.outputs_stale = false;
        }
        Ok(())
    }

    fn prepare_get(&mut self, call: &str) -> Result<(), Status> {
        self.check(call, GET)?;
        if self.s.phase == Phase::InitializationMode {
            self.ensure_initialized(call)?;
        }
        self.refresh_outputs(call)
    }

    /// Reads values through `read`, one per value reference, after the common checks.
    fn get_values<T>(
        &mut self,
        call: &str,
        base: Kind,
        vrs: &[u32],
        out: &mut [T],
        read: impl Fn(&Access<M>, &M) -> T,
    ) -> Status {
        if let Err(s) = self.prepare_get(call) {
            return s;
        }
        let vars = M::variables();
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let i = match self.lookup(call, base, *vr) {
                Ok(i) => i,
                Err(s) => return s,
            };
            if vars[i].derived && self.derived_stale {
                if let Err(s) = self.refresh_derived(call) {
                    return s;
                }
            }
            *slot = read(&vars[i].access, &self.s.model);
        }
        Status::Ok
    }

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        if self.get_real_fast(vrs, out) {
            return Status::Ok;
        }
        let status = self.get_values("fmi2GetReal", Kind::Real, vrs, out, |a, m| match a {
            Access::Real { get, .. } => get(m),
            _ => f64::NAN,
        });
        if status != Status::Ok {
            return status;
        }
        // No NaN or infinity ever leaves with fmi2OK: a master would carry it into every
        // other FMU. The models refuse what leads there; this catches what they miss.
        match vrs.iter().zip(out.iter()).find(|(_, v)| !v.is_finite()) {
            Some((&vr, &v)) => self.refuse_non_finite(vr, v),
            None => Status::Ok,
        }
    }

    #[cold]
    #[inline(never)]
    fn refuse_non_finite(&self, vr: u32, value: f64) -> Status {
        // A value reference is the variable's position in the table.
        let name = M::variables().get(vr as usize).map_or("?", |v| v.name);
        self.error(&format!(
            "fmi2GetReal: {name} (vr {vr}) evaluates to {value} with the present inputs, parameters and state: not a finite number, refused"
        ))
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_values("fmi2GetInteger", Kind::Integer, vrs, out, |a, m| match a {
            Access::Integer { get, .. } | Access::Enumeration { get, .. } => get(m),
            _ => 0,
        })
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Status {
        if self.get_fast(
            vrs,
            out,
            |i, vr| i.booleans.get(vr).copied().flatten(),
            |_| true,
        ) {
            return Status::Ok;
        }
        self.get_values("fmi2GetBoolean", Kind::Boolean, vrs, out, |a, m| match a {
            Access::Boolean { get, .. } => get(m),
            _ => false,
        })
    }

    /// The returned C strings stay valid until the next fmi2GetString on this instance.
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<&[CString], Status> {
        self.prepare_get("fmi2GetString")?;
        let vars = M::variables();
        let mut strings = Vec::with_capacity(vrs.len());
        for vr in vrs {
            let i = self.lookup("fmi2GetString", Kind::String, *vr)?;
            if let Access::String { get, .. } = &vars[i].access {
                let text = get(&self.s.model).replace('\0', " ");
                strings.push(CString::new(text).unwrap_or_default());
            }
        }
        self.returned = strings;
        Ok(&self.returned)
    }

    /// Validates every value first, then applies them all: a refused call changes nothing.
    fn set_values<T: Copy>(
        &mut self,
        call: &str,
        base: Kind,
        vrs: &[u32],
        values: &[T],
        check: impl Fn(&Access<M>, &'static str, T) -> Result<(), String>,
        write: impl Fn(&Access<M>, &mut M, T),
    ) -> Status {
        if let Err(s) = self.check(call, SET) {
            return s;
        }
        let vars = M::variables();
        // Two passes, so that a refused value changes nothing: check all, then write all.
        // (The per-step sets of inputs take `set_real_fast` instead.)
        for (vr, value) in vrs.iter().zip(values) {
            let i = match self.lookup(call, base, *vr) {
                Ok(i) => i,
                Err(s) => return s,
            };
            let var = &vars[i];
            let phase_ok = match var.causality {
                Causality::Input => true,
                Causality::Parameter => self.s.phase != Phase::StepComplete,
                _ => false,
            };
            if !phase_ok {
                let why = match var.causality {
                    Causality::Parameter => format!(
                        "is a fixed parameter and can only be set before fmi2ExitInitializationMode (state is '{}')",
                        self.s.phase.describe()
                    ),
                    c => format!("is a variable of causality '{}' and cannot be set", c.as_str()),
                };
                return self.error(&format!("{call}: {} (vr {vr}) {why}", var.name));
            }
            if let Err(msg) = check(&var.access, var.name, *value) {
                return self.error(&format!("{call}: {msg}"));
            }
        }
        // Initialization reads the inputs as well as the parameters (the battery soaks at its
        // ambient temperature), so in initialization mode any change reruns it.
        let mut initialization_changed = self.s.phase == Phase::InitializationMode;
        for (vr, value) in vrs.iter().zip(values) {
            // Every reference was found in the first pass.
            let var = &vars[*vr as usize];
            write(&var.access, &mut self.s.model, *value);
            initialization_changed |= var.causality == Causality::Parameter;
        }
        if initialization_changed {
            self.s.needs_init = true;
        }
        self.invalidate_outputs();
        Status::Ok
    }

    /// The per-step read (after initialization, every reference known, no output update
    /// failing): straight from the slots that `slot` finds by value reference. Returns false,
    /// having changed nothing a retry would see, when the general path must decide and report
    /// (also for a value `accept` refuses).
    fn get_fast<T>(
        &mut self,
        vrs: &[u32],
        out: &mut [T],
        slot: impl Fn(&Self, usize) -> Option<Read<M, T>>,
        accept: impl Fn(&T) -> bool,
    ) -> bool {
        if !matches!(
            self.s.phase,
            Phase::StepComplete | Phase::StepFailed | Phase::Terminated
        ) || vrs.iter().any(|&vr| slot(self, vr as usize).is_none())
        {
            return false;
        }
        if self.outputs_stale && self.s.model.update_outputs().is_err() {
            return false;
        }
        self.outputs_stale = false;
        for (&vr, value) in vrs.iter().zip(out.iter_mut()) {
            let Some(read) = slot(self, vr as usize) else {
                return false;
            };
            if read.derived && self.derived_stale {
                if self.s.model.update_derived_outputs().is_err() {
                    return false;
                }
                self.derived_stale = false;
            }
            *value = (read.get)(&self.s.model);
            if !accept(value) {
                return false;
            }
        }
        true
    }

    /// The per-step Real read: as `get_fast`, and a non-finite value sends the call to the
    /// general path, which refuses it by name.
    fn get_real_fast(&mut self, vrs: &[u32], out: &mut [f64]) -> bool {
        self.get_fast(
            vrs,
            out,
            |i, vr| i.reals.get(vr).and_then(Option::as_ref).map(|r| r.read),
            |v| v.is_finite(),
        )
    }

    /// The per-step set (inputs only, every value in range): straight into the slots, all
    /// or nothing. Returns false, having changed nothing, when the general path must decide
    /// and report (a parameter, an unknown reference, a refused value or phase).
    fn set_real_fast(&mut self, vrs: &[u32], values: &[f64]) -> bool {
        // In initialization mode an input reruns the initialization (set_values).
        if SET.0 & self.s.phase.bit() == 0 || self.s.phase == Phase::InitializationMode {
            return false;
        }
        let accepted = vrs.iter().zip(values).all(|(&vr, &v)| {
            self.reals
                .get(vr as usize)
                .and_then(Option::as_ref)
                .is_some_and(|r| r.set_input.is_some() && real_in_range(v, r.min, r.max))
        });
        if !accepted {
            return false;
        }
        for (&vr, &v) in vrs.iter().zip(values) {
            if let Some(set) = self.reals[vr as usize].as_ref().and_then(|r| r.set_input) {
                set(&mut self.s.model, v);
            }
        }
        self.invalidate_outputs();
        true
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        if self.set_real_fast(vrs, values) {
            return Status::Ok;
        }
        self.set_values(
            "fmi2SetReal",
            Kind::Real,
            vrs,
            values,
            |a, name, v| match a {
                Access::Real { min, max, unit, .. } => check_real_range(name, v, *min, *max, unit),
                _ => Ok(()),
            },
            |a, m, v| {
                if let Access::Real { set: Some(set), .. } = a {
                    set(m, v)
                }
            },
        )
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        self.set_values(
            "fmi2SetInteger",
            Kind::Integer,
            vrs,
            values,
            |a, name, v| match a {
                Access::Integer { min, max, .. } => check_integer_range(name, v, *min, *max),
                Access::Enumeration {
                    items, type_name, ..
                } => check_item(name, v, type_name, items),
                _ => Ok(()),
            },
            |a, m, v| match a {
                Access::Integer { set: Some(set), .. }
                | Access::Enumeration { set: Some(set), .. } => set(m, v),
                _ => {}
            },
        )
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Status {
        self.set_values(
            "fmi2SetBoolean",
            Kind::Boolean,
            vrs,
            values,
            |_, _, _| Ok(()),
            |a, m, v| {
                if let Access::Boolean { set: Some(set), .. } = a {
                    set(m, v)
                }
            },
        )
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Status {
        self.set_values(
            "fmi2SetString",
            Kind::String,
            vrs,
            values,
            |_, _, _| Ok(()),
            |a, m, v| {
                if let Access::String { set: Some(set), .. } = a {
                    set(m, v)
                }
            },
        )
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

    // ---- FMU states ----------------------------------------------------------------------

    /// Stores a copy of the whole state; returns its handle (an address owned by the instance).
    /// With `into` naming an existing handle, that state is overwritten.
    pub fn get_fmu_state(&mut self, into: Option<usize>) -> Result<usize, Status> {
        self.check("fmi2GetFMUstate", GET_STATE)?;
        if let Some(handle) = into {
            match self.states.get_mut(&handle) {
                Some(state) => {
                    **state = self.s.clone();
                    // A blob measured by fmi2SerializedFMUstateSize is now stale.
                    self.serialized = None;
                    return Ok(handle);
                }
                None => {
                    return Err(self.error(&format!(
                        "fmi2GetFMUstate: *FMUstate = {handle:#x} is not a state of this instance (pass NULL for a new one)"
                    )))
                }
            }
        }
        Ok(self.adopt(Box::new(self.s.clone())))
    }

    fn adopt(&mut self, state: Box<Snapshot<M>>) -> usize {
        let handle = &*state as *const Snapshot<M> as usize;
        self.states.insert(handle, state);
        handle
    }

    fn state_of(&self, call: &str, handle: usize) -> Result<&Snapshot<M>, Status> {
        self.states.get(&handle).map(|b| &**b).ok_or_else(|| {
            self.error(&format!(
                "{call}: FMUstate {handle:#x} was not created by this instance or was freed"
            ))
        })
    }

    pub fn set_fmu_state(&mut self, handle: usize) -> Status {
        if let Err(s) = self.check("fmi2SetFMUstate", SET_STATE) {
            return s;
        }
        match self.state_of("fmi2SetFMUstate", handle) {
            Ok(state) => {
                self.s = state.clone();
                self.invalidate_outputs();
                Status::Ok
            }
            Err(s) => s,
        }
    }

    pub fn free_fmu_state(&mut self, handle: usize) -> Status {
        if let Err(s) = self.check("fmi2FreeFMUstate", ANY_BUT_FATAL) {
            return s;
        }
        if self.states.remove(&handle).is_none() {
            return self.error(&format!("fmi2FreeFMUstate: FMUstate {handle:#x} was not created by this instance or was freed"));
        }
        // A new state may get this address: never serve it the freed state's blob.
        self.serialized = None;
        Status::Ok
    }

    fn encode_state(&self, call: &str, handle: usize) -> Result<Vec<u8>, Status> {
        let state = self.state_of(call, handle)?;
        blob::encode(M::INFO.guid, state).map_err(|msg| self.error(&format!("{call}: {msg}")))
    }

    pub fn serialized_size(&mut self, handle: usize) -> Result<usize, Status> {
        self.check("fmi2SerializedFMUstateSize", GET_STATE)?;
        let bytes = self.encode_state("fmi2SerializedFMUstateSize", handle)?;
        let len = bytes.len();
        self.serialized = Some((handle, bytes));
        Ok(len)
    }

    pub fn serialize(&mut self, handle: usize, out: &mut [u8]) -> Status {
        if let Err(s) = self.check("fmi2SerializeFMUstate", GET_STATE) {
            return s;
        }
        let bytes = match self.serialized.take() {
            Some((h, bytes)) if h == handle && self.states.contains_key(&handle) => bytes,
            _ => match self.encode_state("fmi2SerializeFMUstate", handle) {
                Ok(b) => b,
                Err(s) => return s,
            },
        };
        if out.len() != bytes.len() {
            return self.error(&format!(
                "fmi2SerializeFMUstate: size = {} but this state serializes to {} bytes (ask fmi2SerializedFMUstateSize)",
                out.len(),
                bytes.len()
            ));
        }
        out.copy_from_slice(&bytes);
        Status::Ok
    }

    /// Decodes a serialized state; with `into` naming a state of this instance, that state is
    /// overwritten (as fmi2GetFMUstate does), otherwise a new one is created.
    pub fn deserialize(&mut self, bytes: &[u8], into: Option<usize>) -> Result<usize, Status> {
        self.check("fmi2DeSerializeFMUstate", SET_STATE)?;
        let state = blob::decode::<Snapshot<M>>(M::INFO.guid, bytes)
            .and_then(|state| validate_restored(&state).map(|()| state))
            .map_err(|msg| self.error(&format!("fmi2DeSerializeFMUstate: {msg}")))?;
        if let Some(existing) = into.and_then(|h| self.states.get_mut(&h)) {
            **existing = state;
            self.serialized = None;
            return Ok(into.unwrap_or_default());
        }
        Ok(self.adopt(Box::new(state)))
    }
}

/// The checks a restored FMU state gets before it is accepted, the same a set value gets:
/// the runtime's own fields consistent, every number finite, every parameter and input within
/// its declared range (from the variable table), then the model's own invariants. A blob
/// edited by hand, written by another version or assembled by a tool passes the checksum;
/// this is what keeps it from breaking the model. The message names the field.
fn validate_restored<M: Model>(s: &Snapshot<M>) -> Result<(), String> {
    let refuse = |what: String| Err(format!("the FMU state is refused: {what}"));
    if GET_STATE.0 & s.phase.bit() == 0 {
        return refuse(format!(
            "its state '{}' is not one an FMU state can be taken in",
            s.phase.describe()
        ));
    }
    for (name, v) in [
        ("time", s.time),
        ("start_time", s.start_time),
        ("last_successful_time", s.last_successful_time),
    ] {
        if !v.is_finite() {
            return refuse(format!("{name} = {v} is not a finite number"));
        }
    }
    // As fmi2SetupExperiment checks it (an infinite stop time is allowed).
    if s.stop_time
        .is_some_and(|stop| stop.is_nan() || stop < s.start_time)
    {
        return refuse(format!(
            "stop_time = {:?} must be a number >= start_time = {}",
            s.stop_time, s.start_time
        ));
    }
    // (time itself may lie a rounding tolerance before start_time: fmi2DoStep accepts a
    // communication point that close to the previous end.)
    if s.last_successful_time > s.time {
        return refuse(format!(
            "last_successful_time = {} is after time = {}",
            s.last_successful_time, s.time
        ));
    }
    if let Some((path, v)) = crate::finite::first_non_finite(&s.model) {
        return refuse(format!("model.{path} = {v} is not a finite number"));
    }
    if s.terminated != (s.phase == Phase::StepFailed) && s.phase != Phase::Terminated {
        return refuse(format!(
            "terminated = {} does not go with the state '{}'",
            s.terminated,
            s.phase.describe()
        ));
    }
    let before_init = matches!(s.phase, Phase::Instantiated | Phase::InitializationMode);
    if !before_init && s.needs_init {
        return refuse(format!(
            "needs_init = true in the state '{}' (initialized states only)",
            s.phase.describe()
        ));
    }
    // Parameters and inputs only: outputs are recomputed after a restore, and a calculated
    // parameter (rho L / A) may overflow before initialization checks the parameters together.
    check_declared_ranges(&s.model).or_else(refuse)?;
    s.model.validate_restored(!s.needs_init).or_else(refuse)
}

/// Every parameter and input within its declared range (the variable table is the one
/// declaration of single-variable ranges; the models' own checks relate several).
fn check_declared_ranges<M: Model>(model: &M) -> Result<(), String> {
    M::variables()
        .iter()
        .filter(|v| v.is_settable())
        .try_for_each(|v| v.check_range(model))
}
