//! Where an extracted FMU keeps this platform's binary, and the `file:` URI of its resources.

use std::path::{Path, PathBuf};

/// The `binaries/` folder of an FMU for the platform this program runs on, and the file
/// extension of its libraries there.
pub const PLATFORM: &str = if cfg!(windows) { "win64" } else { "linux64" };
pub const LIBRARY_EXTENSION: &str = if cfg!(windows) { "dll" } else { "so" };

/// `binaries/<platform>/<model_identifier>.<ext>` of an extracted FMU, for this platform.
pub fn binary_path(fmu_dir: &Path, model_identifier: &str) -> PathBuf {
    fmu_dir
        .join("binaries")
        .join(PLATFORM)
        .join(format!("{model_identifier}.{LIBRARY_EXTENSION}"))
}

/// `file:` URI of a directory, percent-encoding what a URI path cannot hold. On Windows the
/// absolute path's drive goes into the URI path (`file:///C:/x/y`), as Windows importers
/// write it.
pub fn file_uri(dir: &Path) -> String {
    let path = uri_path(dir);
    // A share (//host/share) names its host; a drive path needs the third slash.
    let mut uri = String::from(match path.as_bytes() {
        [b'/', b'/', ..] => "file:",
        [b'/', ..] => "file://",
        _ => "file:///",
    });
    for (i, b) in path.bytes().enumerate() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => {
                uri.push(b as char)
            }
            // The drive's colon, C: (never the first character, so not in a Unix path's).
            b':' if cfg!(windows) && i == 1 => uri.push(':'),
            _ => uri.push_str(&format!("%{b:02X}")),
        }
    }
    uri
}

#[cfg(not(windows))]
fn uri_path(dir: &Path) -> String {
    dir.to_string_lossy().into_owned()
}

/// `C:/x/y` for `C:\x\y` (or a path relative to the current drive), without the `\\?\`
/// prefix canonicalize adds.
#[cfg(windows)]
fn uri_path(dir: &Path) -> String {
    let absolute = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    let text = absolute.to_string_lossy().replace('\\', "/");
    match text.strip_prefix("//?/") {
        Some(rest) => rest
            .strip_prefix("UNC/")
            .map(|r| format!("//{r}"))
            .unwrap_or(rest.to_string()),
        None => text,
    }
}
