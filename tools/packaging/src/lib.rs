//! packaging: the workspace's FMU crates (the one list, [`FMUS`]), their release build for
//! each platform, and their `.fmu` archives: linux64 (.so, the host build) and win64 (.dll,
//! cross-built by tools/win64-cargo.sh). The modelDescription.xml and documentation come from
//! the Linux library (a DLL cannot be loaded here); both are generated from the same variable
//! table, and the Wine tests check that the DLL writes the same XML. Archives are
//! byte-identical for identical inputs: entries sorted, fixed timestamps and permissions.
//!
//! `evsim package` writes these archives and the system's SSP beside them; [`dist`] is the
//! packaged FMUs of the tests and the fuzzer. Nothing here knows a system or a study.

pub mod dist;
mod error;

pub use error::Error;

use error::io;
use fmi_import::Library;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A platform an FMU carries a binary for (an FMI 2.0 `binaries/` folder name).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Platform {
    Linux64,
    Win64,
}

impl Platform {
    /// What `evsim package` writes by default.
    pub const ALL: &'static [Platform] = &[Platform::Linux64, Platform::Win64];

    pub fn name(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
        }
    }

    /// A comma-separated list such as `linux64,win64`. linux64 must be in it: the
    /// modelDescription.xml is read from the Linux library.
    pub fn parse_list(list: &str) -> Result<Vec<Platform>, Error> {
        let mut platforms = Vec::new();
        for name in list.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            let platform = Platform::ALL
                .iter()
                .copied()
                .find(|p| p.name() == name)
                .ok_or_else(|| Error::UnknownPlatform(name.to_string()))?;
            if !platforms.contains(&platform) {
                platforms.push(platform);
            }
        }
        if !platforms.contains(&Platform::Linux64) {
            return Err(Error::NoLinux64InList(list.to_string()));
        }
        Ok(platforms)
    }
}

/// An FMU crate of the workspace.
pub struct FmuCrate {
    pub package: &'static str,
    pub model_identifier: &'static str,
}

impl FmuCrate {
    /// The library cargo builds, in the platform's release directory.
    pub fn built_library(&self, platform: Platform) -> PathBuf {
        let stem = self.package.replace('-', "_");
        match platform {
            Platform::Linux64 => target_dir().join("release").join(format!("lib{stem}.so")),
            Platform::Win64 => win64_release_dir().join(format!("{stem}.dll")),
        }
    }
    /// Its path in the archive.
    pub fn archive_binary(&self, platform: Platform) -> String {
        let extension = match platform {
            Platform::Linux64 => "so",
            Platform::Win64 => "dll",
        };
        format!(
            "binaries/{}/{}.{extension}",
            platform.name(),
            self.model_identifier
        )
    }
    pub fn source_dir(&self) -> PathBuf {
        workspace_root().join(self.package)
    }
}

/// The FMUs the workspace packages, the ABI tests check and the fuzzer fuzzes. The order is
/// the fuzzer's FMU numbering (its sequence seeds), so a new FMU goes at the end.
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
    FmuCrate {
        package: "fmu-cabin",
        model_identifier: "Cabin",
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

/// Where tools/win64-cargo.sh puts the release DLLs (a target directory of its own).
pub fn win64_release_dir() -> PathBuf {
    workspace_root().join("target/win64/x86_64-pc-windows-gnu/release")
}

/// Builds the FMU crates (release) for each platform: Linux with the cargo that built us,
/// win64 with tools/win64-cargo.sh (Debian's Rust and mingw-w64, see there).
pub fn build_release(platforms: &[Platform]) -> Result<(), Error> {
    for &platform in platforms {
        let mut cmd = match platform {
            Platform::Linux64 => {
                Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            }
            Platform::Win64 => Command::new(workspace_root().join("tools/win64-cargo.sh")),
        };
        cmd.current_dir(workspace_root())
            .args(["build", "--release", "--quiet"]);
        for f in FMUS {
            cmd.args(["-p", f.package]);
        }
        let status = cmd.status().map_err(|source| Error::Cargo {
            platform: platform.name(),
            source,
        })?;
        if !status.success() {
            return Err(Error::Build {
                platform: platform.name(),
                status,
            });
        }
    }
    Ok(())
}

/// The files of one FMU archive, by archive path: the modelDescription.xml and
/// documentation from the Linux library, and the library of every platform.
pub fn fmu_entries(f: &FmuCrate, platforms: &[Platform]) -> Result<Vec<(String, Vec<u8>)>, Error> {
    let linux = f.built_library(Platform::Linux64);
    let xml = Library::text_export(&linux, "evsim_model_description")?;
    let parsed = fmi_import::md::parse(&xml)?;
    if parsed.model_identifier != f.model_identifier {
        return Err(Error::ModelIdentifier {
            library: linux,
            found: parsed.model_identifier,
            expected: f.model_identifier,
        });
    }
    let html = Library::text_export(&linux, "evsim_documentation")?;
    let mut entries = vec![
        ("modelDescription.xml".to_string(), xml.into_bytes()),
        ("documentation/index.html".to_string(), html.into_bytes()),
    ];
    for &platform in platforms {
        let library = f.built_library(platform);
        let binary = std::fs::read(&library).map_err(io(&library))?;
        entries.push((f.archive_binary(platform), binary));
    }
    let resources = f.source_dir().join("resources");
    if resources.is_dir() {
        collect_files(&resources, "resources", &mut entries)?;
    }
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(entries)
}

fn collect_files(dir: &Path, prefix: &str, out: &mut Vec<(String, Vec<u8>)>) -> Result<(), Error> {
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .map_err(io(dir))?
        .filter_map(|e| e.ok())
        .collect();
    names.sort_by_key(|e| e.file_name());
    for entry in names {
        let path = entry.path();
        let name = format!("{prefix}/{}", entry.file_name().to_string_lossy());
        if path.is_dir() {
            collect_files(&path, &name, out)?;
        } else if path.is_file() {
            out.push((name, std::fs::read(&path).map_err(io(&path))?));
        }
    }
    Ok(())
}

/// Writes a zip with sorted entries, deflated, with a fixed timestamp and permissions. An
/// entry that is an archive itself (an SSP's `.fmu`) is stored: deflating a zip gains
/// nothing, and every run of the SSP would inflate it again byte by byte.
pub fn write_zip(path: &Path, entries: &[(String, Vec<u8>)]) -> Result<(), Error> {
    let zip_error = |source| Error::Zip {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io(path))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644);
    let stored = options.compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in entries {
        let options = if name.ends_with(".fmu") {
            stored
        } else {
            options
        };
        zip.start_file(name.as_str(), options).map_err(zip_error)?;
        zip.write_all(bytes).map_err(io(path))?;
    }
    zip.finish().map_err(zip_error)?;
    Ok(())
}

/// Packages every FMU of [`FMUS`] into `out/<modelIdentifier>.fmu` with a binary for each of
/// `platforms` (linux64 among them), building them first if `build`; returns the paths
/// written.
pub fn package_fmus(
    out: &Path,
    build: bool,
    platforms: &[Platform],
) -> Result<Vec<PathBuf>, Error> {
    if !platforms.contains(&Platform::Linux64) {
        return Err(Error::NoLinux64);
    }
    if build {
        build_release(platforms)?;
    }
    std::fs::create_dir_all(out).map_err(io(out))?;
    let mut written = Vec::new();
    for f in FMUS {
        let entries = fmu_entries(f, platforms)?;
        let path = out.join(format!("{}.fmu", f.model_identifier));
        write_zip(&path, &entries)?;
        written.push(path);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn platform_lists() {
        use Platform::{Linux64, Win64};
        assert_eq!(Platform::parse_list("linux64").unwrap(), vec![Linux64]);
        assert_eq!(
            Platform::parse_list(" win64, linux64,win64 ").unwrap(),
            vec![Win64, Linux64]
        );
        assert!(Platform::parse_list("win64")
            .unwrap_err()
            .to_string()
            .contains("linux64 is always"));
        assert!(Platform::parse_list("linux64,darwin64")
            .unwrap_err()
            .to_string()
            .contains("unknown platform 'darwin64'"));
        assert_eq!(FMUS[0].archive_binary(Win64), "binaries/win64/Battery.dll");
    }
}
