//! The FMI 2.0 modelDescription.xml schema as Rust types, read and written with quick-xml:
//! the one description of an FMU's interface that the exporter writes and every importer
//! (the native master, the SSP writer, the vendor checks, the fuzzer) reads.
//!
//! Modules, data at the bottom: `types` (the enumerated attributes, `Value`, `format_real`)
//! → `model` (the elements) → {`read`, `write`}; `error` is the reader's refusal.
//!
//! ```
//! let xml = r#"<?xml version="1.0" encoding="UTF-8"?>
//! <fmiModelDescription fmiVersion="2.0" modelName="M" guid="{0}">
//!   <CoSimulation modelIdentifier="M"/>
//!   <ModelVariables>
//!     <ScalarVariable name="k" valueReference="0" causality="parameter" variability="fixed">
//!       <Real min="0" start="1"/>
//!     </ScalarVariable>
//!   </ModelVariables>
//!   <ModelStructure/>
//! </fmiModelDescription>"#;
//! let md = fmi_schema::parse(xml).unwrap();
//! let k = md.variable("k").unwrap();
//! assert_eq!(k.causality, fmi_schema::Causality::Parameter);
//! assert_eq!(k.min_f64(), Some(0.0));
//! assert_eq!(fmi_schema::parse(&fmi_schema::write(&md)).unwrap(), md);
//! ```

mod error;
mod model;
mod read;
mod types;
mod write;

pub use error::{Error, ErrorKind};
pub use model::{
    BaseUnit, CoSimulation, DefaultExperiment, DisplayUnit, Item, LogCategory, ModelDescription,
    ModelStructure, ScalarVariable, SimpleType, SimpleTypeKind, Unit, Unknown,
};
pub use read::parse;
pub use types::{
    format_real, Causality, DependencyKind, Initial, Kind, NamingConvention, UnknownWord, Value,
    Variability,
};
pub use write::{escape, write};
