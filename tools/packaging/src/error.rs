//! Why building, packaging or extracting FMUs failed.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file or directory could not be read, written or renamed.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// An archive could not be written.
    #[error("{}: {source}", path.display())]
    Zip {
        path: PathBuf,
        source: zip::result::ZipError,
    },
    /// A file that should be an archive is not one.
    #[error("{}: not a zip archive: {source}", path.display())]
    NotZip {
        path: PathBuf,
        source: zip::result::ZipError,
    },
    /// An archive could not be extracted.
    #[error("extracting {} into {}: {source}", archive.display(), dest.display())]
    Extract {
        archive: PathBuf,
        dest: PathBuf,
        source: zip::result::ZipError,
    },
    /// Another process's extraction of the archive is not complete.
    #[error("cannot extract {} into {}", archive.display(), dest.display())]
    Extracted { archive: PathBuf, dest: PathBuf },
    /// A built library's text exports or model description.
    #[error(transparent)]
    Import(#[from] fmi_import::Error),
    /// The built library is another FMU than the list says.
    #[error("{}: modelIdentifier is {found}, expected {expected}", library.display())]
    ModelIdentifier {
        library: PathBuf,
        found: String,
        expected: &'static str,
    },
    #[error("unknown platform '{0}' (known: linux64, win64)")]
    UnknownPlatform(String),
    #[error("platforms '{0}': linux64 is always packaged (the modelDescription.xml comes from the Linux build)")]
    NoLinux64InList(String),
    #[error("linux64 is always packaged (the modelDescription.xml comes from it)")]
    NoLinux64,
    /// cargo (or tools/win64-cargo.sh) could not be started.
    #[error("cannot run cargo for {platform}: {source}")]
    Cargo {
        platform: &'static str,
        source: std::io::Error,
    },
    /// The build of the FMU crates failed.
    #[error("cargo build --release of the FMU crates for {platform} failed ({status})")]
    Build {
        platform: &'static str,
        status: std::process::ExitStatus,
    },
}

/// For callers whose own errors are still text.
impl From<Error> for String {
    fn from(e: Error) -> String {
        e.to_string()
    }
}

/// `Error::Io` for `path`.
pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}
