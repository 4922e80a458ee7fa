//! The native master's former home, kept as paths for the callers that still use them: the
//! system is in [`crate::system`] (loading and stepping) and [`crate::state`] (snapshots),
//! the study's run and summary in [`crate::study`], its files in [`crate::output`].

pub use crate::output::{prepare_output_dir, write_outputs};
pub use crate::quantity::parse_value;
pub use crate::state::SystemState;
pub use crate::study::{
    energies, run, validate, Balance, Energies, RunOptions, StopReason, Summary, DEFAULT_STEP,
};
pub use crate::system::{BooleanProbe, System, TraceProbe};
use std::path::PathBuf;

/// A temporary directory removed on drop (`tempfile::TempDir` with its path in `.0`, the
/// shape the integration tests use; the second field is held for its Drop).
pub struct TempDir(pub PathBuf, #[allow(dead_code)] tempfile::TempDir);

impl TempDir {
    pub fn new(prefix: &str) -> Result<TempDir, String> {
        let dir = tempfile::Builder::new()
            .prefix(&format!("{prefix}-"))
            .tempdir()
            .map_err(|e| format!("a temporary directory: {e}"))?;
        Ok(TempDir(dir.path().to_path_buf(), dir))
    }
}
