//! The platforms of each packaged FMU (dist/<Model>.fmu), from the side of the platform this
//! test runs on: natively it checks binaries/linux64, cross-built and run under Wine
//! (tools/test-wine.sh) binaries/win64. The archive carries exactly the two binaries; this
//! platform's loads with all 34 functions, reports "default" and "2.0", and writes the very
//! modelDescription.xml and documentation in the archive. Packaging reads those from the
//! Linux library (a DLL cannot be loaded on Linux), so under Wine this proves the DLL agrees.

mod common;

use common::*;
use fmi_import::Library;
use std::io::Read;

/// The packaged FMUs (`packaging::FMUS`).
const FMUS: [&str; fmi_fuzz::FMU_IDS.len()] = fmi_fuzz::FMU_IDS;

/// The archive's entries under binaries/, sorted.
fn binaries(f: &Fmu) -> Vec<String> {
    let file = std::fs::File::open(&f.path).unwrap();
    let archive = zip::ZipArchive::new(file).unwrap();
    let mut names: Vec<String> = archive
        .file_names()
        .filter(|n| n.starts_with("binaries/"))
        .map(str::to_string)
        .collect();
    names.sort();
    names
}

fn archive_text(f: &Fmu, name: &str) -> String {
    let file = std::fs::File::open(&f.path).unwrap();
    let mut archive = zip::ZipArchive::new(file).unwrap();
    let mut text = String::new();
    archive
        .by_name(name)
        .unwrap_or_else(|e| panic!("{}: no {name}: {e}", f.path.display()))
        .read_to_string(&mut text)
        .unwrap();
    text
}

/// Both platforms, unless packaged for Linux alone (`EVSIM_PLATFORMS=linux64`).
#[test]
fn archives_carry_linux64_and_win64() {
    let linux_only = std::env::var("EVSIM_PLATFORMS").is_ok_and(|p| p.trim() == "linux64");
    for id in FMUS {
        let f = fmu(id);
        let mut want = vec![format!("binaries/linux64/{id}.so")];
        if !linux_only {
            want.push(format!("binaries/win64/{id}.dll"));
        }
        assert_eq!(binaries(f), want, "{}", f.path.display());
    }
}

#[test]
fn this_platforms_binary_exports_the_34_functions_and_the_archives_xml() {
    assert_eq!(fmi_import::FUNCTION_NAMES.len(), 34);
    for id in FMUS {
        let f = fmu(id);
        let expected = format!(
            "{}/{id}.{}",
            fmi_import::PLATFORM,
            fmi_import::LIBRARY_EXTENSION
        );
        assert!(
            f.so.to_string_lossy()
                .replace('\\', "/")
                .ends_with(&expected),
            "{} is not binaries/{expected}",
            f.so.display()
        );
        // Library::load resolves every one of the 34 functions (a strict importer's check).
        let lib = Library::load(&f.so).unwrap_or_else(|e| panic!("{e}"));
        // SAFETY: both return static NUL-terminated strings.
        let platform = unsafe { std::ffi::CStr::from_ptr((lib.api.get_types_platform)()) };
        let version = unsafe { std::ffi::CStr::from_ptr((lib.api.get_version)()) };
        assert_eq!(platform.to_str().unwrap(), "default", "{id}");
        assert_eq!(version.to_str().unwrap(), "2.0", "{id}");

        let xml = Library::text_export(&f.so, "evsim_model_description").unwrap();
        assert!(
            xml == f.xml,
            "{}: its modelDescription.xml differs from the archive's",
            f.so.display()
        );
        let html = Library::text_export(&f.so, "evsim_documentation").unwrap();
        assert!(
            html == archive_text(f, "documentation/index.html"),
            "{}: its documentation differs from the archive's",
            f.so.display()
        );
    }
}
