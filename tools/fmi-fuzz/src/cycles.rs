//! Load/unload cycles: a library loaded, instantiated, stepped, freed and unloaded many times must not grow the process.

use fmi_import::Library;

use std::path::Path;

/// Resident set size of this process, bytes (/proc/self/statm, 4 KiB pages).
pub fn rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .nth(1)
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map_or(0, |pages| pages * 4096)
}

/// Whether `path` is mapped into this process.
pub fn is_mapped(path: &Path) -> bool {
    let maps = std::fs::read_to_string("/proc/self/maps").unwrap_or_default();
    let p = path.to_string_lossy();
    maps.lines().any(|l| l.ends_with(&*p))
}

/// `cycles` times: load the .so, instantiate, step once, free, unload. Returns the RSS after
/// `warmup` cycles and after all of them.
pub fn load_cycles(
    so: &Path,
    guid: &str,
    resource_uri: &str,
    cycles: usize,
    warmup: usize,
) -> Result<(u64, u64), String> {
    let mut after_warmup = rss_bytes();
    for i in 0..cycles {
        let lib = Library::load(so)?;
        let inst = fmi_import::Instance::instantiate(
            &lib,
            "cycle",
            guid,
            Some(resource_uri),
            false,
            false,
        )?;
        inst.setup_experiment(0.0, None)
            .map_err(|e| e.to_string())?;
        inst.enter_initialization_mode()
            .map_err(|e| e.to_string())?;
        inst.exit_initialization_mode().map_err(|e| e.to_string())?;
        inst.do_step(0.0, 0.01).map_err(|e| e.to_string())?;
        drop(inst);
        drop(lib);
        if i + 1 == warmup.min(cycles) {
            after_warmup = rss_bytes();
        }
    }
    Ok((after_warmup, rss_bytes()))
}
