//! 1000 load / instantiate / step / free / unload cycles of each FMU's shared library: the
//! process's resident set must not grow (no leak per load, per instance or per unload), and the
//! library must really be unmapped after the last unload (no thread or TLS destructor pins it;
//! fmi2.md item 23). EVSIM_LOAD_CYCLES changes the count.

mod common;

use fmi_fuzz::cycles::{is_mapped, rss_bytes};
use fmi_import::{Instance, Library};
use std::path::{Path, PathBuf};
use std::time::Instant;

const WARMUP: usize = 50;
/// Allowed growth of the resident set between the end of the warm-up and the last cycle.
const MAX_GROWTH: u64 = 8 << 20;

/// A private extraction of dist/<id>.fmu, so that no other handle keeps this .so loaded.
fn private_copy(id: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("load-cycles")
        .join(format!("{id}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    packaging::dist::extract_into(&common::fmu_path(id), &dir).unwrap_or_else(|e| panic!("{e}"));
    dir
}

fn cycle(so: &Path, guid: &str, resources: &str, first: bool) {
    let lib = Library::load(so).unwrap_or_else(|e| panic!("{e}"));
    if first {
        // The unmapped check below means something only if a loaded library is seen.
        assert!(
            is_mapped(so),
            "{} not in /proc/self/maps while loaded",
            so.display()
        );
    }
    let inst = Instance::instantiate(&lib, "cycle", guid, Some(resources), false, false)
        .unwrap_or_else(|e| panic!("{e}"));
    inst.setup_experiment(0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.do_step(0.0, 0.01).unwrap();
    let mut out = [0.0];
    inst.get_real(&[0], &mut out).unwrap();
    drop(inst);
    // The last Arc: dlclose.
    drop(lib);
}

#[test]
fn load_instantiate_free_unload_cycles() {
    let cycles: usize = std::env::var("EVSIM_LOAD_CYCLES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000)
        .max(WARMUP + 1);
    for id in fmi_fuzz::FMU_IDS {
        let dir = private_copy(id);
        let xml = std::fs::read_to_string(dir.join("modelDescription.xml")).unwrap();
        let guid = fmi_import::md::parse(&xml).unwrap().guid.clone();
        let so = fmi_import::binary_path(&dir, id);
        let resources = fmi_import::file_uri(&dir.join("resources"));
        let started = Instant::now();
        let mut after_warmup = 0;
        for i in 0..cycles {
            cycle(&so, &guid, &resources, i == 0);
            if i + 1 == WARMUP {
                after_warmup = rss_bytes();
            }
        }
        let end = rss_bytes();
        let mapped = is_mapped(&so);
        let _ = std::fs::remove_dir_all(&dir);
        let line = format!(
            "{id}: {cycles} cycles in {:.1} s; RSS after {WARMUP}: {:.2} MB, after {cycles}: {:.2} MB ({:+.2} MB)",
            started.elapsed().as_secs_f64(),
            after_warmup as f64 / 1e6,
            end as f64 / 1e6,
            (end as f64 - after_warmup as f64) / 1e6
        );
        println!("{line}");
        assert!(
            end <= after_warmup + MAX_GROWTH,
            "{line}: the resident set grew by more than {} MB",
            MAX_GROWTH >> 20
        );
        assert!(
            !mapped,
            "{id}: {} is still mapped after the last unload (a thread or TLS destructor pins it)",
            so.display()
        );
    }
}
