//! A generic FMI 2.0 co-simulation wrapper over a small safe model API.
//!
//! An FMU crate implements [`Model`] for a plain value type (parameters, inputs, state and
//! outputs in one cloneable struct), declares its variables once in a [`Variable`] table,
//! and writes `fmi_export::export_fmu!(MyModel);`. The runtime then provides all 34
//! functions of fmi2Functions.h with the state machine, logging, value-reference dispatch,
//! stepping with internal steps, and FMU state get/set/serialize; modelDescription.xml and
//! documentation/index.html are generated from the same table.

pub mod blob;
mod doc;
pub mod ffi;
pub mod finite;
pub mod instance;
pub mod model;
pub mod resource;
pub mod units;
pub mod variables;
mod xml;

pub use doc::{check_committed_docs, documentation, markdown_tables};
pub use model::{EventLog, InitContext, Model, ModelInfo, StepOutcome};
pub use variables::{Access, Bound, Causality, Variability, Variable};
pub use xml::{check_committed_model_description, format_real, model_description};

/// The FMI 2.0 C types (from the official headers, through fmi-sys), for the export macro.
pub mod fmi2 {
    pub use fmi_sys::fmi2::{
        fmi2Boolean, fmi2Byte, fmi2CallbackFunctions, fmi2Char, fmi2Component, fmi2FMUstate,
        fmi2Integer, fmi2Real, fmi2Status, fmi2StatusKind, fmi2String, fmi2Type,
        fmi2ValueReference,
    };
}
