//! The phases of the FMI 2.0 co-simulation state machine and, for each call, the phases it is
//! allowed in (Reference-FMUs' masks).

use serde::{Deserialize, Serialize};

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
    /// Every phase, in the enum's order (the order a refusal lists them in).
    pub const ALL: [Phase; 7] = [
        Phase::Instantiated,
        Phase::InitializationMode,
        Phase::StepComplete,
        Phase::StepFailed,
        Phase::Terminated,
        Phase::Error,
        Phase::Fatal,
    ];

    const fn bit(self) -> u8 {
        1 << (self as u8)
    }
    pub fn describe(self) -> &'static str {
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

impl Allowed {
    pub fn contains(self, phase: Phase) -> bool {
        self.0 & phase.bit() != 0
    }
}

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

/// The phases of `mask`, for a refusal's message.
pub fn describe_mask(mask: Allowed) -> String {
    Phase::ALL
        .iter()
        .filter(|&&p| mask.contains(p))
        .map(|p| p.describe())
        .collect::<Vec<_>>()
        .join(", ")
}
