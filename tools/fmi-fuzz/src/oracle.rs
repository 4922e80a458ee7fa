//! The oracle: the FMI 2.0 co-simulation state machine as the fuzzer predicts it, one mask of
//! allowed states per entry point (as Reference-FMUs' `MASK_fmi2*`), written from the table of
//! the standard (FMI 2.0.4, section 4.2.4, "state machine of calling sequence from master to
//! slave") and not from the runtime's code:
//!
//! | function                          | instantiated | init | stepComplete | stepFailed | terminated |
//! |-----------------------------------|:-:|:-:|:-:|:-:|:-:|
//! | fmi2SetupExperiment               | x |   |   |   |   |
//! | fmi2EnterInitializationMode       | x |   |   |   |   |
//! | fmi2ExitInitializationMode        |   | x |   |   |   |
//! | fmi2Terminate                     |   |   | x | x |   |
//! | fmi2Get{Real,Integer,Boolean,String} |   | x | x | x | x |
//! | fmi2Set{Real,Integer,Boolean,String} | x (1) | x (1) | x (2) |   |   |
//! | fmi2DoStep                        |   |   | x |   |   |
//! | fmi2Get*Status                    |   |   | x | x | x |
//! | fmi2Get/Set/Free/Serialize FMUstate | x | x | x | x | x |
//! | fmi2Reset, fmi2FreeInstance       | every state but fatal (Reset: and error) |
//!
//! (1) variables with causality input or parameter (initial exact/approx), (2) inputs only
//! (no tunable parameters here). The standard also lets a master read values in the error
//! state, for debugging; our runtime refuses that, and the error state is only reached by a
//! failed initialization, so the mask leaves it out. In the fatal state every call returns
//! fmi2Fatal. `Phase::Unknown` follows a forged FMU state: until fmi2Reset, anything but a crash.

use crate::seq::Seq;
use crate::target::{Target, Val};
use fmi_import::LogCapture;
use fmi_import::{LogLine, DISCARD, ERROR, FATAL, OK, WARNING};
use fmi_sys::fmi2::*;

/// A status as the fuzzer's reports name it ("OK", "Error"): evsim's name without "fmi2".
pub(crate) fn status_name(status: u32) -> &'static str {
    let name = fmi_import::status_name(status);
    name.strip_prefix("fmi2").unwrap_or(name)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    Init,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    Fatal,
    /// After a forged FMU state was restored: anything may happen until fmi2Reset.
    Unknown,
}

pub(crate) use Phase as P;

pub(crate) const MASK_SETUP_EXPERIMENT: &[Phase] = &[P::Instantiated];
pub(crate) const MASK_ENTER_INITIALIZATION_MODE: &[Phase] = &[P::Instantiated];
pub(crate) const MASK_EXIT_INITIALIZATION_MODE: &[Phase] = &[P::Init];
pub(crate) const MASK_TERMINATE: &[Phase] = &[P::StepComplete, P::StepFailed];
pub(crate) const MASK_GET_VALUES: &[Phase] =
    &[P::Init, P::StepComplete, P::StepFailed, P::Terminated];
pub(crate) const MASK_SET_VALUES: &[Phase] = &[P::Instantiated, P::Init, P::StepComplete];
pub(crate) const MASK_DO_STEP: &[Phase] = &[P::StepComplete];
pub(crate) const MASK_GET_STATUS: &[Phase] = &[P::StepComplete, P::StepFailed, P::Terminated];
pub(crate) const MASK_FMU_STATE: &[Phase] = &[
    P::Instantiated,
    P::Init,
    P::StepComplete,
    P::StepFailed,
    P::Terminated,
];

/// The runtime's part of an FMU state, as far as the fuzzer knows it.
#[derive(Clone, Debug)]
pub(crate) struct Snap {
    pub(crate) phase: Phase,
    pub(crate) time: f64,
    pub(crate) stop: Option<f64>,
    pub(crate) start_time: f64,
    pub(crate) last_ok: f64,
    pub(crate) terminated: bool,
    /// The value of each input and parameter (None: not tracked or unknown).
    pub(crate) values: Vec<Option<Val>>,
}

impl Snap {
    pub(crate) fn fresh(t: &Target) -> Snap {
        Snap {
            phase: P::Instantiated,
            time: 0.0,
            stop: None,
            start_time: 0.0,
            last_ok: 0.0,
            terminated: false,
            values: t.start_values(),
        }
    }
    pub(crate) fn unknown(t: &Target) -> Snap {
        Snap {
            phase: P::Unknown,
            values: vec![None; t.vars.len()],
            ..Snap::fresh(t)
        }
    }
}

pub(crate) struct StateEntry {
    pub(crate) handle: usize,
    pub(crate) snap: Snap,
    pub(crate) generation: u64,
}

pub(crate) const CATEGORIES: [&str; 6] = [
    "logEvents",
    "logStatusWarning",
    "logStatusDiscard",
    "logStatusError",
    "logStatusFatal",
    "logAll",
];
pub(crate) const CAT_DISCARD: usize = 2;
pub(crate) const CAT_ERROR: usize = 3;
pub(crate) const CAT_FATAL: usize = 4;

pub(crate) struct Inst {
    pub(crate) comp: fmi2Component,
    pub(crate) log: Box<LogCapture>,
    pub(crate) _callbacks: Box<fmi2CallbackFunctions>,
    pub(crate) has_logger: bool,
    /// Instantiated with the FMU's resources/ location (the Driver reads its cycle there).
    pub(crate) resources_ok: bool,
    /// The instance name the FMU reports in its log lines.
    pub(crate) name: String,
    pub(crate) logging_on: bool,
    pub(crate) disabled: u8,
    pub(crate) enabled: u8,
    pub(crate) s: Snap,
    pub(crate) states: Vec<StateEntry>,
    /// The last fmi2SerializedFMUstateSize: (handle, generation of that state, size).
    pub(crate) last_size: Option<(usize, u64, usize)>,
}

impl Inst {
    pub(crate) fn category_on(&self, cat: usize) -> bool {
        let bit = 1u8 << cat;
        if self.disabled & bit != 0 {
            return false;
        }
        let debug = cat == 0 || cat == 5;
        !debug || self.logging_on || self.enabled & bit != 0
    }
    pub(crate) fn state(&self, handle: usize) -> Option<&StateEntry> {
        self.states.iter().find(|s| s.handle == handle)
    }
    pub(crate) fn in_phase(&self, allowed: &[Phase]) -> bool {
        allowed.contains(&self.s.phase)
    }
    pub(crate) fn known(&self) -> bool {
        !matches!(self.s.phase, P::Unknown)
    }
}

// ---- statistics -----------------------------------------------------------------------------

// ---- what a result must be -------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Want {
    Ok,
    Error,
    Discard,
    OkOrError,
    /// Unknown phase: anything but a crash (logs are still checked).
    Any,
    /// A step that can run: OK, Warning (the model reported something and went on, e.g. a
    /// motor drive without bus voltage), Discard (stopped early) or Error (integration failed).
    Step,
}

impl Seq<'_> {
    /// The verdict on one call's result: its status against `want` (or fmi2Fatal in the fatal
    /// state), and its log lines against the categories that are on.
    /// Checks the status and the log lines of one call on instance `k`.
    pub(crate) fn check(&mut self, k: usize, call: &str, got: u32, want: Want) {
        if got <= FATAL {
            self.stats.by_status[got as usize] += 1;
        }
        let function = call.split(['(', ' ']).next().unwrap_or(call);
        *self
            .stats
            .by_result
            .entry(format!("{function} {}", status_name(got)))
            .or_default() += 1;
        let lines: Vec<LogLine> = self.insts[k]
            .log
            .lines
            .lock()
            .map(|mut l| std::mem::take(&mut *l))
            .unwrap_or_default();
        self.record(format!(
            "[{k}] {call} -> {}{}",
            status_name(got),
            lines
                .iter()
                .map(|l| format!(" | {} {}: {}", status_name(l.status), l.category, l.message))
                .collect::<String>()
        ));
        let inst = &self.insts[k];
        let phase = inst.s.phase;
        let want = if phase == P::Unknown { Want::Any } else { want };
        if inst.s.phase == P::Fatal {
            if got != FATAL {
                self.fail(format!(
                    "{call} in the fatal state returned {}, expected Fatal",
                    status_name(got)
                ));
            }
        } else {
            let ok = match want {
                Want::Ok => got == OK,
                Want::Error => got == ERROR,
                Want::Discard => got == DISCARD,
                Want::OkOrError => got == OK || got == ERROR,
                Want::Any => got <= FATAL && got != WARNING,
                Want::Step => got <= ERROR,
            };
            if got == FATAL && want != Want::Any {
                self.fail(format!(
                    "{call} returned Fatal (a panic inside the FMU) in state {phase:?}"
                ));
            }
            if !ok {
                self.fail(format!(
                    "{call} in state {phase:?} returned {}, expected {want:?}",
                    status_name(got)
                ));
            }
        }
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
        }
        let inst = &self.insts[k];
        if !inst.has_logger {
            return;
        }
        for l in &lines {
            let Some(cat) = CATEGORIES.iter().position(|c| *c == l.category) else {
                self.fail(format!(
                    "{call}: log line under an undeclared category: {l:?}"
                ));
            };
            if !inst.category_on(cat) {
                self.fail(format!(
                    "{call}: logged under {} although that category is off: {l:?}",
                    l.category
                ));
            }
            let status_ok = match cat {
                1 => l.status == WARNING,
                CAT_DISCARD => l.status == DISCARD,
                CAT_ERROR => l.status == ERROR,
                CAT_FATAL => l.status == FATAL,
                _ => l.status == OK,
            };
            if !status_ok {
                self.fail(format!("{call}: status and category disagree: {l:?}"));
            }
            if l.instance != inst.name {
                self.fail(format!(
                    "{call}: log line names instance {:?}, expected {:?}",
                    l.instance, inst.name
                ));
            }
            if l.message.is_empty() {
                self.fail(format!("{call}: empty log message"));
            }
        }
        let has = |status: u32| lines.iter().any(|l| l.status == status);
        let need = |cat: usize, status: u32| inst.category_on(cat) && !has(status);
        let missing = match got {
            ERROR => need(CAT_ERROR, ERROR),
            DISCARD => need(CAT_DISCARD, DISCARD),
            FATAL => need(CAT_FATAL, FATAL),
            _ => false,
        };
        if missing {
            self.fail(format!(
                "{call} returned {} without a log line saying why",
                status_name(got)
            ));
        }
        if got == OK && (has(ERROR) || has(FATAL)) {
            self.fail(format!("{call} returned OK but logged an error"));
        }
    }
}
