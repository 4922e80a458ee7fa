//! The errors a run reports at the crate's boundary, by kind: what the caller did wrong
//! (the options), what the system files hold (loading), or what an FMU did (running).
//! Callers that only print them take the message (`String: From<Error>`).

/// Why a run could not be made or finished.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The options cannot make a run (refused before anything is loaded).
    #[error("{0}")]
    Options(String),
    /// The SSP, an FMU or a parameter assignment cannot be loaded (refused before anything
    /// is simulated).
    #[error("{0}")]
    Load(String),
    /// An FMU call failed while the system ran, or its results could not be read.
    #[error("{0}")]
    Run(String),
    /// A run's files could not be written.
    #[error("{0}")]
    Output(String),
}

impl From<Error> for String {
    fn from(e: Error) -> String {
        e.to_string()
    }
}
