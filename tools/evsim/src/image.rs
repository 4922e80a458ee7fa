//! The SSP as the master runs it, read once: its SSD, its parameter sets and, per FMU file,
//! the parsed modelDescription.xml and the loaded binary of the platform this program runs
//! on. Everything the systems of one process run is shared from here (a sweep's variants,
//! its check before them), so nothing is extracted or parsed twice.
//!
//! The SSP is read into memory and each FMU opened inside it; of an FMU only the
//! modelDescription, the running platform's binary (dlopen needs a file) and the resources
//! (the FMU reads them by their `file:` URI) are written out, into one temporary directory,
//! removed when the image is dropped. Another platform's binaries, the documentation and
//! anything else in the archive are never inflated.

use crate::ssp::{self, ParameterSet, SystemStructure};
use fmi_import::md::ModelDescription;
use fmi_import::Library;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{Cursor, Read};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One FMU file of the SSP, loaded.
pub struct LoadedFmu {
    pub lib: Arc<Library>,
    pub md: Arc<ModelDescription>,
    /// The `file:` URI of its extracted resources/ folder.
    pub resources: String,
}

/// The loaded SSP; share it behind an `Arc` (each [`crate::system::System`] holds one).
pub struct Image {
    pub path: PathBuf,
    pub ssd: SystemStructure,
    sets: Vec<ParameterSet>,
    /// By the FMU's path in the SSP.
    fmus: BTreeMap<String, LoadedFmu>,
    // Dropped last: the libraries above were loaded from it.
    dir: tempfile::TempDir,
}

type Zip<'a> = zip::ZipArchive<Cursor<&'a [u8]>>;

fn entry_bytes(zip: &mut Zip, name: &str) -> Option<Result<Vec<u8>, String>> {
    let mut entry = zip.by_name(name).ok()?;
    let mut bytes = Vec::with_capacity(entry.size() as usize);
    Some(
        entry
            .read_to_end(&mut bytes)
            .map(|_| bytes)
            .map_err(|e| format!("{name}: {e}")),
    )
}

/// A stored (uncompressed) entry's bytes where they lie in `bytes`, the archive's: an FMU
/// inside an SSP written by `evsim package` is read in place, not copied (its own entries
/// carry the CRCs that are checked as they are read).
fn stored_entry<'a>(bytes: &'a [u8], zip: &mut Zip, name: &str) -> Option<&'a [u8]> {
    let entry = zip.by_name(name).ok()?;
    if entry.compression() != zip::CompressionMethod::Stored {
        return None;
    }
    let start = usize::try_from(entry.data_start()).ok()?;
    let len = usize::try_from(entry.compressed_size()).ok()?;
    bytes.get(start..start.checked_add(len)?)
}

impl Image {
    /// Reads the SSP at `path`: its SSD, parameter sets and every FMU it instantiates.
    pub fn open(path: &Path) -> Result<Arc<Image>, String> {
        let what = path.display();
        let bytes = std::fs::read(path).map_err(|e| format!("{what}: {e}"))?;
        let mut zip = zip::ZipArchive::new(Cursor::new(&bytes[..]))
            .map_err(|e| format!("{what}: not a zip archive: {e}"))?;
        let mut text = |name: &str| -> Result<String, String> {
            let bytes = entry_bytes(&mut zip, name).ok_or_else(|| format!("no {name}"))??;
            String::from_utf8(bytes).map_err(|e| format!("{name}: {e}"))
        };
        let ssd_text = text("SystemStructure.ssd")
            .map_err(|e| format!("{what}: no SystemStructure.ssd: {e}"))?;
        let ssd = ssp::parse_ssd(&ssd_text)?;
        let sets = ssp::named_parameter_sets(&ssd, &mut text)?;
        let dir = crate::scratch::temp_dir("evsim-")
            .map_err(|e| format!("a temporary directory: {e}"))?;
        let mut fmus = BTreeMap::new();
        for (index, (name, source)) in ssd.components.iter().enumerate() {
            if fmus.contains_key(source) {
                continue;
            }
            let archive = match stored_entry(&bytes, &mut zip, source) {
                Some(archive) => Cow::Borrowed(archive),
                None => match entry_bytes(&mut zip, source) {
                    Some(archive) => Cow::Owned(archive.map_err(|e| format!("{what}: {e}"))?),
                    None => {
                        return Err(format!(
                            "component {name}: FMU {source} is missing from {what}"
                        ))
                    }
                },
            };
            let unpacked = dir.path().join(format!("fmu-{index}"));
            let loaded = load_fmu(source, &archive, &unpacked)
                .map_err(|e| format!("component {name}: {e}"))?;
            fmus.insert(source.clone(), loaded);
        }
        Ok(Arc::new(Image {
            path: path.to_path_buf(),
            ssd,
            sets,
            fmus,
            dir,
        }))
    }

    /// The FMU file `source` (a component's source in the SSD).
    pub fn fmu(&self, source: &str) -> &LoadedFmu {
        // Every component's source was loaded in `open`.
        &self.fmus[source]
    }

    /// The modelIdentifier of an FMU that may be instantiated only once per process
    /// (canBeInstantiatedOnlyOncePerProcess), if there is one: its library is shared, so
    /// two systems of this image cannot exist at once.
    pub fn once_per_process(&self) -> Option<&str> {
        self.fmus.values().find_map(|f| {
            let once =
                f.md.co_simulation
                    .as_ref()
                    .is_some_and(|cs| cs.can_be_instantiated_only_once_per_process);
            once.then_some(f.md.model_identifier.as_str())
        })
    }

    /// The temporary directory the binaries and resources were written to.
    pub fn dir(&self) -> &Path {
        self.dir.path()
    }

    /// The parameter sets, in the SSD's order.
    pub fn parameter_sets(&self) -> &[ParameterSet] {
        &self.sets
    }

    /// The parameter set by name, among the SSD's bindings (see ssp::named_parameter_sets).
    pub fn parameter_set(&self, name: &str) -> Result<&ParameterSet, String> {
        self.sets.iter().find(|s| s.name == name).ok_or_else(|| {
            let names: Vec<&str> = self.sets.iter().map(|s| s.name.as_str()).collect();
            format!(
                "no parameter set '{name}' in {}; it has: {}{}",
                self.path.display(),
                names.join(", "),
                crate::suggest::did_you_mean_name(name, names.iter().copied())
            )
        })
    }
}

/// Opens the FMU `source` (its bytes in `archive`), writes what runs into `unpacked` and loads
/// its binary.
fn load_fmu(source: &str, archive: &[u8], unpacked: &Path) -> Result<LoadedFmu, String> {
    let mut zip = zip::ZipArchive::new(Cursor::new(archive))
        .map_err(|e| format!("{source}: not a zip archive: {e}"))?;
    let xml = entry_bytes(&mut zip, "modelDescription.xml")
        .ok_or_else(|| format!("{source} has no modelDescription.xml"))??;
    let md = fmi_import::md::parse(&String::from_utf8_lossy(&xml))?;
    let binary = format!(
        "binaries/{}/{}.{}",
        fmi_import::PLATFORM,
        md.model_identifier,
        fmi_import::LIBRARY_EXTENSION
    );
    let wanted = |name: &str| name == binary || name.starts_with("resources/");
    let names: Vec<String> = zip.file_names().map(String::from).collect();
    if !names.contains(&binary) {
        let others: Vec<&str> = names
            .iter()
            .filter(|n| n.starts_with("binaries/") && !n.ends_with('/'))
            .map(String::as_str)
            .collect();
        return Err(format!(
            "{source} has no binary for {} ({binary}); it has {}",
            fmi_import::PLATFORM,
            if others.is_empty() {
                "none".to_string()
            } else {
                others.join(", ")
            }
        ));
    }
    std::fs::create_dir_all(unpacked.join("resources"))
        .map_err(|e| format!("{}: {e}", unpacked.display()))?;
    for name in names.iter().filter(|n| wanted(n)) {
        let mut entry = zip.by_name(name).map_err(|e| format!("{source}: {e}"))?;
        let rel = entry
            .enclosed_name()
            .ok_or_else(|| format!("{source}: unsafe entry name {name}"))?;
        let target = unpacked.join(rel);
        if entry.is_dir() {
            std::fs::create_dir_all(&target).map_err(|e| format!("{}: {e}", target.display()))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        }
        let mut out =
            std::fs::File::create(&target).map_err(|e| format!("{}: {e}", target.display()))?;
        std::io::copy(&mut entry, &mut out).map_err(|e| format!("{}: {e}", target.display()))?;
    }
    let lib = crate::importer::load(&fmi_import::binary_path(unpacked, &md.model_identifier))?;
    Ok(LoadedFmu {
        lib,
        md: Arc::new(md),
        resources: fmi_import::file_uri(&unpacked.join("resources")),
    })
}
