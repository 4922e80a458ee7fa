//! The Mamba study, defined once: what a run records (the trace columns), how its energy is
//! accounted (the energy groups, the stored terms, the supply), when and why it stops, and
//! what its summary holds. [`DEFINITION`] is the single source: the native master reads it,
//! the sweep's result columns come from it, and `evsim package` ships it in the SSP as
//! `resources/evsim-study.json` ([`definition_json`]) for the Python side (FMPy master, Dask
//! sweep, report), so no other place lists a group or a column.
//!
//! By job: the definition and the variables the run reads besides it (definition.rs), the
//! energy accounting over a system's outputs (energy.rs), and the run: options, the loop, its
//! progress line, the stop reason and the summary (run.rs).

mod definition;
mod energy;
mod run;

pub use definition::*;
pub use energy::*;
pub use run::*;

#[cfg(test)]
mod tests;
