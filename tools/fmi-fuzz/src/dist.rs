//! Where the packaged FMUs are, and their extracted copies: the one zip cache and the one hash
//! of the fuzzer and of the C-ABI tests (which take this crate as a dev-dependency).
//!
//! A test needs no `evsim package` first: without `EVSIM_DIST`, [`test_dist`] builds the FMU
//! crates (cargo's own freshness check) and packages them into `target/test-dist`, once per
//! process and under a file lock, so that test binaries running in parallel do not race.

use evsim::package::{self, Platform, FMUS};
use fmi_import::Library;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::SystemTime;

/// The runtime's FNV-1a (it checksums FMU states), also the key of the extraction cache.
pub use fmi_export::hash::fnv1a;

/// `dir` as given, relative paths from the workspace root.
fn from_root(dir: PathBuf) -> PathBuf {
    if dir.is_absolute() {
        dir
    } else {
        package::workspace_root().join(dir)
    }
}

/// `$EVSIM_DIST`, if set and not empty.
fn env_dist() -> Option<PathBuf> {
    std::env::var_os("EVSIM_DIST")
        .filter(|d| !d.is_empty())
        .map(|d| from_root(PathBuf::from(d)))
}

/// The fuzzer's dist: `arg`, else `$EVSIM_DIST`, else `<workspace>/dist` (tools/test.sh
/// packages there first).
pub fn dist_dir(arg: Option<&Path>) -> PathBuf {
    arg.map(|a| from_root(a.to_path_buf()))
        .or_else(env_dist)
        .unwrap_or_else(|| package::workspace_root().join("dist"))
}

/// The tests' dist: `$EVSIM_DIST` if set, else `target/test-dist`, built and packaged from the
/// current sources (see the module doc). Panics with the reason when that fails.
pub fn test_dist() -> PathBuf {
    static DIST: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    DIST.get_or_init(|| match env_dist() {
        Some(d) => Ok(d),
        None => package_for_tests(&package::target_dir().join("test-dist")),
    })
    .clone()
    .unwrap_or_else(|e| panic!("packaging the FMUs for the tests: {e} (or set EVSIM_DIST)"))
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// The newest modification time of the files under `dir`.
fn newest_under(dir: &Path) -> Option<SystemTime> {
    let mut newest = None;
    for entry in std::fs::read_dir(dir).ok()?.flatten() {
        let path = entry.path();
        let t = if path.is_dir() {
            newest_under(&path)
        } else {
            modified(&path)
        };
        newest = newest.max(t);
    }
    newest
}

/// Builds the FMU crates and packages them into `out` unless `out` is newer than every built
/// library and resource file. Holds `<out>.lock` meanwhile; each archive is written beside and
/// renamed into place, so that a reader never sees half of one.
fn package_for_tests(out: &Path) -> Result<PathBuf, String> {
    let parent = out.parent().ok_or("no parent directory")?;
    std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    let lock_path = out.with_extension("lock");
    let lock =
        std::fs::File::create(&lock_path).map_err(|e| format!("{}: {e}", lock_path.display()))?;
    lock.lock()
        .map_err(|e| format!("{}: {e}", lock_path.display()))?;
    let started = std::time::Instant::now();
    package::build_release(&[Platform::Linux64])?;
    let stamp = out.join(".packaged");
    let inputs = FMUS
        .iter()
        .map(|f| {
            modified(&f.built_library(Platform::Linux64))
                .max(newest_under(&f.source_dir().join("resources")))
        })
        .max()
        .flatten();
    let fresh = matches!((modified(&stamp), inputs), (Some(s), Some(i)) if s >= i);
    if !fresh {
        let tmp = out.with_extension(format!("tmp{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        let written = package::package(&tmp, false, &[Platform::Linux64])?;
        std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
        for path in written {
            let name = path.file_name().ok_or("archive without a name")?;
            std::fs::rename(&path, out.join(name))
                .map_err(|e| format!("{}: {e}", path.display()))?;
        }
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::write(&stamp, b"").map_err(|e| format!("{}: {e}", stamp.display()))?;
        eprintln!(
            "fmi-fuzz: built and packaged the FMUs into {} in {:.1} s",
            out.display(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(out.to_path_buf())
}

/// Extracts the archive `fmu` into `dest` (created).
pub fn extract_into(fmu: &Path, dest: &Path) -> Result<(), String> {
    let bytes = std::fs::read(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
    extract_bytes(fmu, bytes, dest)
}

fn extract_bytes(fmu: &Path, bytes: Vec<u8>, dest: &Path) -> Result<(), String> {
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| format!("{}: not a zip archive: {e}", fmu.display()))?;
    std::fs::create_dir_all(dest).map_err(|e| format!("{}: {e}", dest.display()))?;
    archive
        .extract(dest)
        .map_err(|e| format!("extracting {} into {}: {e}", fmu.display(), dest.display()))
}

/// Extracts `fmu` into `<cache>/<stem>-<content hash>` once: concurrent processes share one
/// copy (each extracts beside it and renames), and a rebuilt archive gets a new directory.
pub fn extract_cached(fmu: &Path, cache: &Path) -> Result<PathBuf, String> {
    let bytes = std::fs::read(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let stem = fmu.file_stem().unwrap_or_default().to_string_lossy();
    let dir = cache.join(format!("{stem}-{:016x}", fnv1a(&bytes)));
    if dir.join(".complete").is_file() {
        return Ok(dir);
    }
    let tmp = cache.join(format!(".{stem}-tmp{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    extract_bytes(fmu, bytes, &tmp)?;
    std::fs::write(tmp.join(".complete"), b"").map_err(|e| e.to_string())?;
    if std::fs::rename(&tmp, &dir).is_err() {
        // Another process got there first: use its copy.
        let _ = std::fs::remove_dir_all(&tmp);
        if !dir.join(".complete").is_file() {
            return Err(format!(
                "cannot extract {} into {}",
                fmu.display(),
                dir.display()
            ));
        }
    }
    Ok(dir)
}

/// The extraction cache of the fuzzer binary and of the tests.
pub fn cache_dir() -> PathBuf {
    std::env::temp_dir().join("evsim-fuzz")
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
