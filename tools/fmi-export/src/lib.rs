//! A generic FMI 2.0 co-simulation wrapper over a small safe model API.
//!
//! An FMU crate implements [`Model`] for a plain value type (parameters, inputs, state and
//! outputs in one cloneable struct), declares its variables once in a [`Variable`] table,
//! and writes `fmi_export::export_fmu!(MyModel);`. The runtime then provides all 34
//! functions of fmi2Functions.h with the state machine, logging, value-reference dispatch,
//! stepping with internal steps, and FMU state get/set/serialize; modelDescription.xml and
//! documentation/index.html are generated from the same table.
//!
//! Modules, each using only those to its left (no cycles; data at the bottom):
//!
//! ```text
//! fmi-schema (Causality, Variability, Kind, Value, format_real; the XML schema)
//!   → {units, logging, hash, finite, resource}   data and small helpers
//!   → variables                                   the table, ranges, per-step slots
//!   → model                                       the trait an FMU implements
//!   → blob (hash)                                 the FMU-state byte format
//!   → {xml, doc, instance}                        descriptions; the state machine
//!   → ffi                                         the C ABI and export_fmu! (all the unsafe)
//! ```

pub mod blob;
mod doc;
pub mod ffi;
pub mod finite;
pub mod hash;
pub mod instance;
pub mod logging;
pub mod model;
pub mod resource;
pub mod units;
pub mod variables;
mod xml;

pub use doc::{check_committed_docs, documentation, markdown_tables};
pub use fmi_schema::{self as schema, format_real, Causality, Kind, Value, Variability};
pub use model::{check_set, EventLog, InitContext, Model, ModelInfo, StepOutcome};
pub use variables::{Access, Bound, Variable};
pub use xml::{check_committed_model_description, model_description, schema as description};

/// The FMI 2.0 C types (from the official headers, through fmi-sys), for the export macro.
pub mod fmi2 {
    pub use fmi_sys::fmi2::{
        fmi2Boolean, fmi2Byte, fmi2CallbackFunctions, fmi2Char, fmi2Component, fmi2FMUstate,
        fmi2Integer, fmi2Real, fmi2Status, fmi2StatusKind, fmi2String, fmi2Type,
        fmi2ValueReference,
    };
}
