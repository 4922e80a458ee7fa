//! evsim's setting of the importer (fmi-import): where a PythonFMU's libpython comes from.
//! `$EVSIM_LIBPYTHON` (a path) is then the only candidate; else the first of
//! `$EVSIM_PYTHON`, `python3`, `python` on PATH that reports a shared libpython; else the
//! newest one `ldconfig -p` lists.

use fmi_import::{LibPython, Library};
use std::path::Path;
use std::sync::Arc;

/// The libpython search, from the environment.
pub fn libpython() -> LibPython {
    let var = |name: &str| std::env::var_os(name).map(|p| p.to_string_lossy().into_owned());
    let mut interpreters: Vec<String> = var("EVSIM_PYTHON").into_iter().collect();
    interpreters.extend(["python3".to_string(), "python".to_string()]);
    LibPython {
        library: var("EVSIM_LIBPYTHON"),
        interpreters,
        hint: "set EVSIM_LIBPYTHON=/path/to/libpython3.X.so.1.0, or put a python3 with a shared libpython on PATH".into(),
    }
}

/// Loads an FMU binary (a vendor's too) with evsim's libpython search.
pub fn load(path: &Path) -> Result<Arc<Library>, fmi_import::Error> {
    Library::load_with(path, &libpython())
}
