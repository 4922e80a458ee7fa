//! `evsim package`: builds the FMU crates in release mode and writes one .fmu per FMU.
//! Archives are byte-identical for identical inputs: entries sorted, fixed timestamps and
//! permissions.

use crate::fmu::Library;
use crate::md;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// An FMU crate of the workspace.
pub struct FmuCrate {
    pub package: &'static str,
    pub model_identifier: &'static str,
}

impl FmuCrate {
    pub fn library_file(&self) -> String {
        format!("lib{}.so", self.package.replace('-', "_"))
    }
    pub fn source_dir(&self) -> PathBuf {
        workspace_root().join(self.package)
    }
}

pub const FMUS: &[FmuCrate] = &[
    FmuCrate {
        package: "fmu-battery",
        model_identifier: "Battery",
    },
    FmuCrate {
        package: "fmu-vehicle",
        model_identifier: "Vehicle",
    },
    FmuCrate {
        package: "fmu-driver",
        model_identifier: "Driver",
    },
    FmuCrate {
        package: "fmu-motor-drive",
        model_identifier: "MotorDrive",
    },
];

pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap_or_else(|_| PathBuf::from("."))
}

pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("target"))
}

/// Builds the FMU crates (release) with the cargo that built us.
pub fn build_release() -> Result<(), String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(workspace_root())
        .args(["build", "--release", "--quiet"]);
    for f in FMUS {
        cmd.args(["-p", f.package]);
    }
    let status = cmd.status().map_err(|e| format!("cannot run cargo: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!(
            "cargo build --release of the FMU crates failed ({status})"
        ))
    }
}

/// The files of one FMU archive, by archive path.
pub fn fmu_entries(f: &FmuCrate, library: &Path) -> Result<Vec<(String, Vec<u8>)>, String> {
    let xml = Library::packaging_text(library, "evsim_model_description")?;
    let parsed = md::parse(&xml)?;
    if parsed.model_identifier != f.model_identifier {
        return Err(format!(
            "{}: modelIdentifier is {}, expected {}",
            library.display(),
            parsed.model_identifier,
            f.model_identifier
        ));
    }
    let html = Library::packaging_text(library, "evsim_documentation")?;
    let binary = std::fs::read(library).map_err(|e| format!("{}: {e}", library.display()))?;
    let mut entries = vec![
        ("modelDescription.xml".to_string(), xml.into_bytes()),
        (
            format!("binaries/linux64/{}.so", f.model_identifier),
            binary,
        ),
        ("documentation/index.html".to_string(), html.into_bytes()),
    ];
    let resources = f.source_dir().join("resources");
    if resources.is_dir() {
        collect_files(&resources, "resources", &mut entries)?;
    }
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(entries)
}

fn collect_files(dir: &Path, prefix: &str, out: &mut Vec<(String, Vec<u8>)>) -> Result<(), String> {
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok())
        .collect();
    names.sort_by_key(|e| e.file_name());
    for entry in names {
        let path = entry.path();
        let name = format!("{prefix}/{}", entry.file_name().to_string_lossy());
        if path.is_dir() {
            collect_files(&path, &name, out)?;
        } else if path.is_file() {
            out.push((
                name,
                std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?,
            ));
        }
    }
    Ok(())
}

/// Writes a zip with sorted entries, deflated, with a fixed timestamp and permissions.
pub fn write_zip(path: &Path, entries: &[(String, Vec<u8>)]) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644);
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        zip.write_all(bytes)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    zip.finish()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(())
}

/// Packages every FMU into `out`; returns the paths written.
pub fn package(out: &Path, build: bool) -> Result<Vec<PathBuf>, String> {
    if build {
        build_release()?;
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let release = target_dir().join("release");
    let mut written = Vec::new();
    for f in FMUS {
        let library = release.join(f.library_file());
        let entries = fmu_entries(f, &library)?;
        let path = out.join(format!("{}.fmu", f.model_identifier));
        write_zip(&path, &entries)?;
        written.push(path);
    }
    if crate::ssp::INSTANCES
        .iter()
        .all(|(_, id)| FMUS.iter().any(|f| f.model_identifier == *id))
    {
        let path = out.join("Mamba.ssp");
        write_zip(&path, &crate::ssp::ssp_entries(out)?)?;
        written.push(path);
    }
    Ok(written)
}
