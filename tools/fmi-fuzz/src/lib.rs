//! fmi-fuzz: a fuzzer of the FMI 2.0 C ABI of the packaged FMUs, and a load/unload loop.
//!
//! Random sequences of FMI calls with random arguments go through the raw function pointers
//! (`Library::api`): NULL pointers, unknown value references, n = 0 and n > 0 with NULL arrays,
//! NaN/inf/huge values, calls in every state, FMU states (own, foreign, freed, serialized,
//! truncated, corrupted, forged), the status functions, SetDebugLogging, the unsupported
//! functions, Reset, FreeInstance and several instances at once. The [`oracle`], the FMI 2.0
//! co-simulation state machine, predicts every result; the fuzzer asserts: no crash, no hang (the
//! [`watchdog`] bounds every call), a refused call returns fmi2Error (fmi2Discard for the status
//! kinds that do not exist, fmi2Fatal in the fatal state) and logs at least one line when its
//! category is on, a call that should succeed returns fmi2OK, and every value read back is the
//! value set.
//!
//! Never passed: freed components, random addresses (undefined behaviour the standard does not
//! ask an FMU to survive). FMU state handles of other instances and handles freed by us are
//! passed: the runtime keeps states in a per-instance map and only looks handles up.
//!
//! Layout: [`rng`] (the seeded PRNG), [`target`] (what is fuzzed, from the model description),
//! [`oracle`] (what each call must return), `seq` (one sequence, and the choice of its next
//! call), `ops` (the calls, one module per family), [`watchdog`], [`cycles`] (load/unload),
//! [`dist`] (the fuzzer's dist and its FMUs loaded; the packaging and extraction are the
//! packaging crate's, shared with the C-ABI tests), [`cli`].
//!
//! The binary: `cargo run --release -p fmi-fuzz --bin evsim-fuzz -- --help`.

pub mod callbacks;
pub mod cli;
pub mod cycles;
pub mod dist;
mod ops;
pub mod oracle;
pub mod rng;
mod seq;
pub mod stats;
pub mod target;
pub mod watchdog;

pub use callbacks::CALLBACK_CALLS;
pub use rng::{sequence_seed, Rng};
pub use seq::{panic_text, run_sequence, sample_blob, Config, Foreign};
pub use stats::Stats;
pub use target::{Base, Target, Val, Var};

use packaging::FMUS;

/// The model identifiers of the packaged FMUs, in `packaging::FMUS` order (an FMU's
/// position is its number in the sequence seeds, so the order fixes the sequences).
pub const FMU_IDS: [&str; FMUS.len()] = {
    let mut ids = [""; FMUS.len()];
    let mut i = 0;
    while i < FMUS.len() {
        ids[i] = FMUS[i].model_identifier;
        i += 1;
    }
    ids
};
