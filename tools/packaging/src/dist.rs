//! The packaged FMUs of the tests and the fuzzer, and their extracted copies: the one zip
//! cache and the one hash of the C-ABI tests and of the fuzzer.
//!
//! A test needs no `evsim package` first: without `EVSIM_DIST`, [`test_dist`] builds the FMU
//! crates (cargo's own freshness check) and packages them into `target/test-dist`, once per
//! process and under a file lock, so that test binaries running in parallel do not race. A
//! crate above this one adds its own archives (evsim's tests: the system's SSP) with
//! [`test_dist_with`].

use crate::error::{io, Error};
use crate::{build_release, package_fmus, target_dir, workspace_root, Platform, FMUS};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::SystemTime;

/// The runtime's FNV-1a (it checksums FMU states), also the key of the extraction cache.
pub use fmi_export::hash::fnv1a;

/// Archives a crate above writes into the tests' dist beside the FMUs: `files` (their names,
/// whose absence makes the dist stale) written by `write` into the directory it is given,
/// where the FMUs already are.
pub struct Extra {
    pub files: &'static [&'static str],
    pub write: fn(&Path) -> Result<(), String>,
}

/// `dir` as given, relative paths from the workspace root.
pub fn from_root(dir: PathBuf) -> PathBuf {
    if dir.is_absolute() {
        dir
    } else {
        workspace_root().join(dir)
    }
}

/// `$EVSIM_DIST`, if set and not empty.
pub fn env_dist() -> Option<PathBuf> {
    std::env::var_os("EVSIM_DIST")
        .filter(|d| !d.is_empty())
        .map(|d| from_root(PathBuf::from(d)))
}

/// The tests' dist: `$EVSIM_DIST` if set, else `target/test-dist`, built and packaged from the
/// current sources (see the module doc). Panics with the reason when that fails.
pub fn test_dist() -> PathBuf {
    test_dist_with(&Extra {
        files: &[],
        write: |_| Ok(()),
    })
}

/// [`test_dist`] with `extra`'s archives beside the FMUs.
pub fn test_dist_with(extra: &Extra) -> PathBuf {
    static DIST: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    DIST.get_or_init(|| match env_dist() {
        Some(d) => Ok(d),
        None => package_for_tests(&target_dir().join("test-dist"), extra),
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

/// Builds the FMU crates and packages them (and `extra`) into `out` unless `out` is newer
/// than every built library and resource file and the running program, and holds every
/// archive. Holds `<out>.lock`
/// meanwhile; each archive is written beside and renamed into place, so that a reader never
/// sees half of one.
fn package_for_tests(out: &Path, extra: &Extra) -> Result<PathBuf, String> {
    let parent = out.parent().ok_or("no parent directory")?;
    std::fs::create_dir_all(parent).map_err(io(parent))?;
    let lock_path = out.with_extension("lock");
    let lock = std::fs::File::create(&lock_path).map_err(io(&lock_path))?;
    lock.lock().map_err(io(&lock_path))?;
    let started = std::time::Instant::now();
    build_release(&[Platform::Linux64])?;
    let stamp = out.join(".packaged");
    let inputs = FMUS
        .iter()
        .map(|f| {
            modified(&f.built_library(Platform::Linux64))
                .max(newest_under(&f.source_dir().join("resources")))
        })
        .max()
        .flatten()
        // The extra files (the SSP and its study definition) come from the running test
        // program's code: a rebuilt one writes them again.
        .max(std::env::current_exe().ok().and_then(|exe| modified(&exe)));
    let complete = extra.files.iter().all(|name| out.join(name).is_file());
    let fresh = complete && matches!((modified(&stamp), inputs), (Some(s), Some(i)) if s >= i);
    if !fresh {
        let tmp = out.with_extension(format!("tmp{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        let mut written = package_fmus(&tmp, false, &[Platform::Linux64])?;
        (extra.write)(&tmp)?;
        written.extend(extra.files.iter().map(|name| tmp.join(name)));
        std::fs::create_dir_all(out).map_err(io(out))?;
        for path in written {
            let name = path.file_name().ok_or("archive without a name")?;
            std::fs::rename(&path, out.join(name)).map_err(io(&path))?;
        }
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::write(&stamp, b"").map_err(io(&stamp))?;
        eprintln!(
            "packaging: built and packaged the FMUs into {} in {:.1} s",
            out.display(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(out.to_path_buf())
}

/// Extracts the archive `fmu` into `dest` (created).
pub fn extract_into(fmu: &Path, dest: &Path) -> Result<(), Error> {
    let bytes = std::fs::read(fmu).map_err(io(fmu))?;
    extract_bytes(fmu, bytes, dest)
}

fn extract_bytes(fmu: &Path, bytes: Vec<u8>, dest: &Path) -> Result<(), Error> {
    let mut archive =
        zip::ZipArchive::new(std::io::Cursor::new(bytes)).map_err(|source| Error::NotZip {
            path: fmu.to_path_buf(),
            source,
        })?;
    std::fs::create_dir_all(dest).map_err(io(dest))?;
    archive.extract(dest).map_err(|source| Error::Extract {
        archive: fmu.to_path_buf(),
        dest: dest.to_path_buf(),
        source,
    })
}

/// Extracts `fmu` into `<cache>/<stem>-<content hash>` once: concurrent processes share one
/// copy (each extracts beside it and renames), and a rebuilt archive gets a new directory.
pub fn extract_cached(fmu: &Path, cache: &Path) -> Result<PathBuf, Error> {
    let bytes = std::fs::read(fmu).map_err(io(fmu))?;
    let stem = fmu.file_stem().unwrap_or_default().to_string_lossy();
    let dir = cache.join(format!("{stem}-{:016x}", fnv1a(&bytes)));
    if dir.join(".complete").is_file() {
        return Ok(dir);
    }
    let tmp = cache.join(format!(".{stem}-tmp{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    extract_bytes(fmu, bytes, &tmp)?;
    let complete = tmp.join(".complete");
    std::fs::write(&complete, b"").map_err(io(&complete))?;
    if std::fs::rename(&tmp, &dir).is_err() {
        // Another process got there first: use its copy.
        let _ = std::fs::remove_dir_all(&tmp);
        if !dir.join(".complete").is_file() {
            return Err(Error::Extracted {
                archive: fmu.to_path_buf(),
                dest: dir,
            });
        }
    }
    Ok(dir)
}

/// The extraction cache of the fuzzer binary and of the tests.
pub fn cache_dir() -> PathBuf {
    std::env::temp_dir().join("evsim-fuzz")
}
