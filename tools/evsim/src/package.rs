//! `evsim package`: the FMU archives of the workspace's FMUs (the packaging crate: the FMU
//! list, the release build, the deterministic archives) and, beside them, the Mamba system's
//! SSP, written from those archives.

use packaging::{Platform, FMUS};
use std::path::{Path, PathBuf};

/// Packages every FMU into `out` with a binary for each of `platforms` (linux64 among
/// them), building them first if `build`, then `Mamba.ssp`; returns the paths written.
pub fn package(out: &Path, build: bool, platforms: &[Platform]) -> Result<Vec<PathBuf>, String> {
    let mut written = packaging::package_fmus(out, build, platforms)?;
    written.extend(write_ssp(out)?);
    Ok(written)
}

/// `out/Mamba.ssp` from the FMU archives in `out`, when the FMU list holds every FMU the
/// Mamba system instantiates.
pub fn write_ssp(out: &Path) -> Result<Option<PathBuf>, String> {
    if !crate::mamba::INSTANCES
        .iter()
        .all(|(_, id)| FMUS.iter().any(|f| f.model_identifier == *id))
    {
        return Ok(None);
    }
    let path = out.join("Mamba.ssp");
    let entries = crate::ssp::write::ssp_entries(&crate::mamba::system(), out)?;
    packaging::write_zip(&path, &entries)?;
    Ok(Some(path))
}
