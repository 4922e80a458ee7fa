//! The fuzzer's packaged FMUs: where its dist is, and one FMU of it extracted and loaded as a
//! [`Target`](crate::Target). The packaging, the extraction cache and its hash are the
//! packaging crate's (`packaging::dist`), shared with the C-ABI tests.

use fmi_import::Library;
pub use packaging::dist::fnv1a;
use packaging::dist::{cache_dir, env_dist, extract_cached, from_root};
use std::path::{Path, PathBuf};

/// The fuzzer's dist: `arg`, else `$EVSIM_DIST`, else `<workspace>/dist` (tools/test.sh
/// packages there first).
pub fn dist_dir(arg: Option<&Path>) -> PathBuf {
    arg.map(|a| from_root(a.to_path_buf()))
        .or_else(env_dist)
        .unwrap_or_else(|| packaging::workspace_root().join("dist"))
}

/// One packaged FMU, extracted and loaded.
pub struct Loaded {
    pub target: crate::Target,
    /// Where the archive was extracted.
    pub dir: PathBuf,
    /// Its modelDescription.xml.
    pub xml: String,
}

/// `<dist>/<id>.fmu`, extracted and loaded.
pub fn load(dist: &Path, id: &str) -> Result<Loaded, String> {
    let fmu = dist.join(format!("{id}.fmu"));
    if !fmu.is_file() {
        return Err(format!(
            "{}: no such file (package with: cargo run --release -p evsim -- package --out dist)",
            fmu.display()
        ));
    }
    let dir = extract_cached(&fmu, &cache_dir())?;
    let xml =
        std::fs::read_to_string(dir.join("modelDescription.xml")).map_err(|e| e.to_string())?;
    let so = fmi_import::binary_path(&dir, id);
    let lib = Library::load(&so)?;
    let uri = fmi_import::file_uri(&dir.join("resources"));
    Ok(Loaded {
        target: crate::Target::new(lib, &xml, &uri)?,
        dir,
        xml,
    })
}
