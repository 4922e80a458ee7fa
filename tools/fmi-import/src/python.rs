//! A libpython for FMUs that embed an interpreter (PythonFMU): such a binary calls the Python
//! C API of the process it is loaded into without linking libpython, so a master that is not a
//! Python process provides one before loading it.

use crate::error::Error;
use crate::ffi::Library;
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Where to look for a shared libpython, first hit wins: `library` (then the only candidate:
/// a wrong explicit choice must not be papered over); the shared library of the first of
/// `interpreters` that reports one (sysconfig LIBDIR/INSTSONAME: the interpreter the user
/// works with, whose standard library is where it was built); the newest
/// `libpython3.*.so*` that `ldconfig -p` lists. `hint` ends the error when none is found.
#[derive(Clone, Debug)]
pub struct LibPython {
    pub library: Option<String>,
    pub interpreters: Vec<String>,
    pub hint: String,
}

impl Default for LibPython {
    fn default() -> Self {
        LibPython {
            library: None,
            interpreters: vec!["python3".into(), "python".into()],
            hint: "put a python3 with a shared libpython on PATH".into(),
        }
    }
}

impl LibPython {
    /// Loads the first candidate that loads into the process with RTLD_GLOBAL (once per
    /// process; it stays loaded) and returns its path.
    pub fn preload(&self) -> Result<String, Error> {
        static LOADED: Mutex<Option<String>> = Mutex::new(None);
        let mut loaded = LOADED
            .lock()
            .map_err(|_| Error::LibPython("poisoned lock".into()))?;
        if let Some(path) = loaded.as_ref() {
            return Ok(path.clone());
        }
        let mut tried = Vec::new();
        for candidate in self.candidates() {
            match crate::ffi::open_global(&candidate) {
                Ok(()) => {
                    *loaded = Some(candidate.clone());
                    return Ok(candidate);
                }
                Err(e) => tried.push(format!("{candidate}: {e}")),
            }
        }
        Err(Error::LibPython(if tried.is_empty() {
            format!("no libpython found: {}", self.hint)
        } else {
            format!("no libpython would load ({})", tried.join("; "))
        }))
    }

    fn candidates(&self) -> Vec<String> {
        if let Some(p) = &self.library {
            return vec![p.clone()];
        }
        let mut out = Vec::new();
        let script = "import sysconfig as s, os; d, n = s.get_config_var('LIBDIR'), s.get_config_var('INSTSONAME'); print(os.path.join(d, n) if d and n and s.get_config_var('Py_ENABLE_SHARED') else '')";
        for python in &self.interpreters {
            if let Ok(o) = std::process::Command::new(python)
                .args(["-c", script])
                .output()
            {
                let path = String::from_utf8_lossy(&o.stdout).trim().to_string();
                if o.status.success() && !path.is_empty() && Path::new(&path).is_file() {
                    out.push(path);
                }
            }
        }
        if let Ok(o) = std::process::Command::new("ldconfig").arg("-p").output() {
            let mut listed: Vec<String> = String::from_utf8_lossy(&o.stdout)
                .lines()
                .filter_map(|l| l.split(" => ").nth(1))
                .filter(|p| p.contains("/libpython3.") && p.contains(".so"))
                .map(|p| p.trim().to_string())
                .collect();
            listed.sort();
            listed.reverse();
            out.extend(listed);
        }
        out.dedup();
        out
    }
}

impl Library {
    /// Opens `path` and resolves every function; a PythonFMU gets the default [`LibPython`]
    /// search (the interpreters on PATH, then `ldconfig`).
    pub fn load(path: &Path) -> Result<Arc<Library>, Error> {
        Library::load_with(path, &LibPython::default())
    }

    /// Opens `path` and resolves every function. A binary that needs the Python C API of the
    /// process (a PythonFMU) gets a libpython from `python` and is opened again.
    pub fn load_with(path: &Path, python: &LibPython) -> Result<Arc<Library>, Error> {
        match Library::open(path) {
            Err(Error::Open { path, source }) if symbol_missing(&source.to_string()) => {
                let loaded = match python.preload() {
                    Ok(loaded) => loaded,
                    Err(why) => {
                        return Err(Error::NeedsPython {
                            path,
                            source,
                            why: Box::new(why),
                        })
                    }
                };
                Library::open(&path).map_err(|e| match e {
                    Error::Open { path, source } => Error::OpenWithPython {
                        path,
                        python: loaded,
                        source,
                    },
                    other => other,
                })
            }
            other => other,
        }
    }
}

/// Whether the loader's refusal is an undefined symbol of the Python C API.
fn symbol_missing(error: &str) -> bool {
    error.contains("undefined symbol: Py") || error.contains("undefined symbol: _Py")
}
