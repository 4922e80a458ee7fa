//! fmi-import: an FMI 2.0 co-simulation importer over libloading. It loads an FMU binary and
//! resolves every one of the 34 functions at load time, as strict importers do (a missing one
//! is an error naming it), instantiates it with a logger that captures what the FMU logs, and
//! calls it: every call returns `Result`, a failure carrying the FMU's own log lines.
//!
//! Layout: [`ffi`] holds every `unsafe` of the importer (the raw [`Api`], the [`Library`], the
//! logger callback, the calls of a live component); [`Instance`] (instance.rs) is the safe
//! master's view of one component; [`md`] reads modelDescription.xml into fmi-schema's types;
//! [`LibPython`] (python.rs) provides a libpython to FMUs that embed an interpreter and loads
//! a library with it ([`Library::load`]); paths.rs knows where an extracted FMU keeps its
//! binary and how its resources are named; error.rs, log.rs and status.rs are leaves.

mod error;
pub mod ffi;
mod instance;
mod log;
pub mod md;
mod paths;
mod python;
mod status;

pub use error::Error;
pub use ffi::{Api, FmuState, Library, FUNCTION_NAMES, LOGGER};
pub use instance::{CallError, Instance};
pub use log::{LogCapture, LogLine};
pub use md::ModelDescription;
pub use paths::{binary_path, file_uri, LIBRARY_EXTENSION, PLATFORM};
pub use python::LibPython;
pub use status::{status_name, DISCARD, ERROR, FATAL, OK, WARNING};

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn a_library_without_the_fmi_functions_is_refused_by_the_first_missing_name() {
        // The C math library is loadable everywhere this runs and exports no FMI function.
        let Err(e) = Library::load(Path::new("libm.so.6")) else {
            panic!("libm loaded as an FMU");
        };
        match &e {
            Error::MissingFunction { symbol, .. } => assert_eq!(*symbol, "fmi2GetTypesPlatform"),
            other => panic!("{other}"),
        }
        assert!(
            e.to_string()
                .contains("missing FMI function fmi2GetTypesPlatform"),
            "{e}"
        );
    }

    #[test]
    fn a_binary_that_is_not_there_is_an_open_error() {
        let e = Library::load(Path::new("/nonexistent/Model.so"))
            .err()
            .unwrap();
        assert!(matches!(e, Error::Open { .. }), "{e}");
        assert!(
            e.to_string()
                .starts_with("cannot load /nonexistent/Model.so: "),
            "{e}"
        );
    }

    #[test]
    fn file_uris_percent_encode() {
        assert_eq!(
            file_uri(Path::new("/tmp/my fmu/resources")),
            "file:///tmp/my%20fmu/resources"
        );
    }
}
