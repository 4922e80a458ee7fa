//! What can go wrong before an FMU's functions are called: loading its binary, reading its
//! modelDescription.xml, instantiating it. A failed call of a live instance is a
//! [`CallError`](crate::CallError) instead, which carries the FMU's log.

use std::path::PathBuf;

/// Why an FMU could not be loaded, described or instantiated.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The dynamic loader refused the binary.
    #[error("cannot load {}: {source}", path.display())]
    Open {
        path: PathBuf,
        source: libloading::Error,
    },
    /// The binary calls the Python C API (a PythonFMU) and no libpython could be provided.
    #[error("cannot load {}: {source} (it needs libpython in the process: {why})", path.display())]
    NeedsPython {
        path: PathBuf,
        source: libloading::Error,
        why: Box<Error>,
    },
    /// The binary still does not load with a libpython in the process.
    #[error("cannot load {} even with {python} loaded: {source}", path.display())]
    OpenWithPython {
        path: PathBuf,
        python: String,
        source: libloading::Error,
    },
    /// No libpython could be found or loaded (the search's own words).
    #[error("{0}")]
    LibPython(String),
    /// One of the 34 functions of FMI 2.0 co-simulation is not exported.
    #[error("{}: missing FMI function {symbol}: {reason}", path.display())]
    MissingFunction {
        path: PathBuf,
        symbol: &'static str,
        reason: String,
    },
    /// A text export (`size_t f(char *buffer, size_t capacity)`) is missing.
    #[error("{}: no {symbol}: {source}", path.display())]
    MissingExport {
        path: PathBuf,
        symbol: String,
        source: libloading::Error,
    },
    /// A text export wrote nothing.
    #[error("{}: {symbol} failed", path.display())]
    ExportFailed { path: PathBuf, symbol: String },
    /// A text export wrote bytes that are not UTF-8.
    #[error("{symbol}: not UTF-8: {source}")]
    NotUtf8 {
        symbol: String,
        source: std::string::FromUtf8Error,
    },
    /// modelDescription.xml is not a valid FMI 2.0 model description.
    #[error(transparent)]
    Schema(#[from] fmi_schema::Error),
    /// modelDescription.xml describes no co-simulation FMU.
    #[error("modelDescription.xml lacks a guid or a CoSimulation modelIdentifier")]
    NotCoSimulation,
    /// A variable looked up by name is not in the model description.
    #[error("{model} has no variable '{name}'")]
    NoVariable { model: String, name: String },
    /// An argument of fmi2Instantiate cannot be a C string.
    #[error("{0} contains NUL")]
    Nul(&'static str),
    /// fmi2Instantiate returned NULL; `messages` is what the FMU logged.
    #[error("fmi2Instantiate of '{name}' from {} failed: {}", path.display(), messages.join("; "))]
    Instantiate {
        name: String,
        path: PathBuf,
        messages: Vec<String>,
    },
}

/// For callers whose own errors are still text.
impl From<Error> for String {
    fn from(e: Error) -> String {
        e.to_string()
    }
}
