//! A small FMI 2.0 co-simulation importer over libloading: the native runner and the
//! C-ABI tests use it. It resolves every one of the 34 functions at load time, as strict
//! importers do, and captures what the FMU logs.

use fmi_sys::fmi2::*;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// FMI status codes, as returned.
pub const OK: u32 = fmi2Status_fmi2OK;
pub const WARNING: u32 = fmi2Status_fmi2Warning;
pub const DISCARD: u32 = fmi2Status_fmi2Discard;
pub const ERROR: u32 = fmi2Status_fmi2Error;
pub const FATAL: u32 = fmi2Status_fmi2Fatal;

pub fn status_name(status: u32) -> &'static str {
    match status {
        OK => "fmi2OK",
        WARNING => "fmi2Warning",
        DISCARD => "fmi2Discard",
        ERROR => "fmi2Error",
        FATAL => "fmi2Fatal",
        _ => "fmi2Pending/unknown",
    }
}

macro_rules! api {
    ($($field:ident: $ty:ident = $symbol:literal,)*) => {
        /// Every function of fmi2Functions.h for co-simulation.
        #[allow(non_snake_case)]
        pub struct Api {
            $(pub $field: $ty,)*
        }

        /// The names of the 34 functions, for checks of the export table.
        pub const FUNCTION_NAMES: &[&str] = &[$($symbol,)*];

        impl Api {
            /// # Safety
            /// `lib` must be an FMI 2.0 binary: the symbols are taken at their standard types.
            unsafe fn resolve(lib: &libloading::Library) -> Result<Api, String> {
                Ok(Api {
                    $($field: *lib
                        .get::<$ty>(concat!($symbol, "\0").as_bytes())
                        .map_err(|e| format!("missing FMI function {}: {e}", $symbol))?,)*
                })
            }
        }
    };
}

api! {
    get_types_platform: fmi2GetTypesPlatformTYPE = "fmi2GetTypesPlatform",
    get_version: fmi2GetVersionTYPE = "fmi2GetVersion",
    set_debug_logging: fmi2SetDebugLoggingTYPE = "fmi2SetDebugLogging",
    instantiate: fmi2InstantiateTYPE = "fmi2Instantiate",
    free_instance: fmi2FreeInstanceTYPE = "fmi2FreeInstance",
    setup_experiment: fmi2SetupExperimentTYPE = "fmi2SetupExperiment",
    enter_initialization_mode: fmi2EnterInitializationModeTYPE = "fmi2EnterInitializationMode",
    exit_initialization_mode: fmi2ExitInitializationModeTYPE = "fmi2ExitInitializationMode",
    terminate: fmi2TerminateTYPE = "fmi2Terminate",
    reset: fmi2ResetTYPE = "fmi2Reset",
    get_real: fmi2GetRealTYPE = "fmi2GetReal",
    get_integer: fmi2GetIntegerTYPE = "fmi2GetInteger",
    get_boolean: fmi2GetBooleanTYPE = "fmi2GetBoolean",
    get_string: fmi2GetStringTYPE = "fmi2GetString",
    set_real: fmi2SetRealTYPE = "fmi2SetReal",
    set_integer: fmi2SetIntegerTYPE = "fmi2SetInteger",
    set_boolean: fmi2SetBooleanTYPE = "fmi2SetBoolean",
    set_string: fmi2SetStringTYPE = "fmi2SetString",
    get_fmu_state: fmi2GetFMUstateTYPE = "fmi2GetFMUstate",
    set_fmu_state: fmi2SetFMUstateTYPE = "fmi2SetFMUstate",
    free_fmu_state: fmi2FreeFMUstateTYPE = "fmi2FreeFMUstate",
    serialized_fmu_state_size: fmi2SerializedFMUstateSizeTYPE = "fmi2SerializedFMUstateSize",
    serialize_fmu_state: fmi2SerializeFMUstateTYPE = "fmi2SerializeFMUstate",
    deserialize_fmu_state: fmi2DeSerializeFMUstateTYPE = "fmi2DeSerializeFMUstate",
    get_directional_derivative: fmi2GetDirectionalDerivativeTYPE = "fmi2GetDirectionalDerivative",
    set_real_input_derivatives: fmi2SetRealInputDerivativesTYPE = "fmi2SetRealInputDerivatives",
    get_real_output_derivatives: fmi2GetRealOutputDerivativesTYPE = "fmi2GetRealOutputDerivatives",
    do_step: fmi2DoStepTYPE = "fmi2DoStep",
    cancel_step: fmi2CancelStepTYPE = "fmi2CancelStep",
    get_status: fmi2GetStatusTYPE = "fmi2GetStatus",
    get_real_status: fmi2GetRealStatusTYPE = "fmi2GetRealStatus",
    get_integer_status: fmi2GetIntegerStatusTYPE = "fmi2GetIntegerStatus",
    get_boolean_status: fmi2GetBooleanStatusTYPE = "fmi2GetBooleanStatus",
    get_string_status: fmi2GetStringStatusTYPE = "fmi2GetStringStatus",
}

/// A loaded FMU binary.
pub struct Library {
    pub api: Api,
    pub path: PathBuf,
    // Dropped last: the function pointers above point into it.
    _lib: libloading::Library,
}

impl Library {
    pub fn load(path: &Path) -> Result<Arc<Library>, String> {
        // SAFETY: loading runs the library's initialisers; our FMUs have none beyond Rust's.
        let lib = match unsafe { libloading::Library::new(path) } {
            Ok(lib) => lib,
            // An FMU that embeds Python (PythonFMU) calls the C API of the process it is
            // loaded into without linking libpython: provide one and try again.
            Err(e) if python_symbol_missing(&e.to_string()) => {
                let python = preload_libpython().map_err(|why| {
                    format!(
                        "cannot load {}: {e} (it needs libpython in the process: {why})",
                        path.display()
                    )
                })?;
                // SAFETY: as above.
                unsafe { libloading::Library::new(path) }.map_err(|e| {
                    format!(
                        "cannot load {} even with {python} loaded: {e}",
                        path.display()
                    )
                })?
            }
            Err(e) => return Err(format!("cannot load {}: {e}", path.display())),
        };
        // SAFETY: the symbols are FMI 2.0 functions with the standard's signatures.
        let api = unsafe { Api::resolve(&lib) }.map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Arc::new(Library {
            api,
            path: path.to_path_buf(),
            _lib: lib,
        }))
    }

    /// Calls a packaging helper (`evsim_model_description` / `evsim_documentation`).
    pub fn packaging_text(path: &Path, symbol: &str) -> Result<String, String> {
        type Writer = unsafe extern "C" fn(*mut c_char, usize) -> usize;
        // SAFETY: as in `load`; the helper writes at most `capacity` bytes into our buffer.
        unsafe {
            let lib = libloading::Library::new(path)
                .map_err(|e| format!("cannot load {}: {e}", path.display()))?;
            let write: libloading::Symbol<Writer> = lib
                .get(format!("{symbol}\0").as_bytes())
                .map_err(|e| format!("{}: no {symbol}: {e}", path.display()))?;
            let needed = write(std::ptr::null_mut(), 0);
            if needed == 0 {
                return Err(format!("{}: {symbol} failed", path.display()));
            }
            let mut buffer = vec![0u8; needed];
            write(buffer.as_mut_ptr() as *mut c_char, needed);
            buffer.pop();
            String::from_utf8(buffer).map_err(|e| format!("{symbol}: not UTF-8: {e}"))
        }
    }
}

fn python_symbol_missing(error: &str) -> bool {
    error.contains("undefined symbol: Py") || error.contains("undefined symbol: _Py")
}

/// Loads a shared libpython into the process with RTLD_GLOBAL (once; it stays loaded), so
/// that FMUs embedding an interpreter find the Python C API. Where from, first hit wins:
/// `$EVSIM_LIBPYTHON` (a path); the shared library of the first of `$EVSIM_PYTHON`,
/// `python3`, `python` on PATH that reports one (sysconfig LIBDIR/INSTSONAME: the
/// interpreter the user works with, whose standard library is where it was built); the
/// newest `libpython3.*.so*` that `ldconfig -p` lists. Returns the path loaded.
pub fn preload_libpython() -> Result<String, String> {
    static LOADED: Mutex<Option<String>> = Mutex::new(None);
    let mut loaded = LOADED.lock().map_err(|_| "poisoned lock".to_string())?;
    if let Some(path) = loaded.as_ref() {
        return Ok(path.clone());
    }
    let mut tried = Vec::new();
    for candidate in libpython_candidates() {
        match open_global(&candidate) {
            Ok(()) => {
                *loaded = Some(candidate.clone());
                return Ok(candidate);
            }
            Err(e) => tried.push(format!("{candidate}: {e}")),
        }
    }
    Err(if tried.is_empty() {
        "no libpython found: set EVSIM_LIBPYTHON=/path/to/libpython3.X.so.1.0, or put a python3 with a shared libpython on PATH".into()
    } else {
        format!("no libpython would load ({})", tried.join("; "))
    })
}

/// Loads `path` for the life of the process with its symbols visible to the libraries loaded
/// after it (RTLD_GLOBAL).
#[cfg(unix)]
fn open_global(path: &str) -> Result<(), String> {
    use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_NOW};
    // SAFETY: libpython's initialisers only set up its own globals; it is never unloaded.
    let lib =
        unsafe { Library::open(Some(path), RTLD_NOW | RTLD_GLOBAL) }.map_err(|e| e.to_string())?;
    std::mem::forget(lib);
    Ok(())
}

/// Windows has no RTLD_GLOBAL and needs none: a PythonFMU's DLL imports python3X.dll itself,
/// which the loader finds on PATH, so an undefined Python symbol cannot arise there.
#[cfg(not(unix))]
fn open_global(_path: &str) -> Result<(), String> {
    Err("preloading libpython applies to ELF platforms only".into())
}

fn libpython_candidates() -> Vec<String> {
    let mut out = Vec::new();
    if let Some(p) = std::env::var_os("EVSIM_LIBPYTHON") {
        // An explicit choice is the only candidate: a wrong one must not be papered over.
        return vec![p.to_string_lossy().into_owned()];
    }
    let mut interpreters: Vec<String> = Vec::new();
    if let Some(p) = std::env::var_os("EVSIM_PYTHON") {
        interpreters.push(p.to_string_lossy().into_owned());
    }
    interpreters.extend(["python3".to_string(), "python".to_string()]);
    let script = "import sysconfig as s, os; d, n = s.get_config_var('LIBDIR'), s.get_config_var('INSTSONAME'); print(os.path.join(d, n) if d and n and s.get_config_var('Py_ENABLE_SHARED') else '')";
    for python in interpreters {
        if let Ok(o) = std::process::Command::new(&python)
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

/// One message an FMU logged.
#[derive(Clone, Debug)]
pub struct LogLine {
    pub instance: String,
    pub status: u32,
    pub category: String,
    pub message: String,
}

/// Where an instance's log lines go; `echo` also prints them to stderr.
#[derive(Default)]
pub struct LogCapture {
    pub lines: Mutex<Vec<LogLine>>,
    pub echo: bool,
}

extern "C" {
    fn evsim_fmi2_logger(
        env: *mut c_void,
        instance: *const c_char,
        status: fmi2Status,
        category: *const c_char,
        format: *const c_char,
        ...
    );
}

/// Called by the C logger with the formatted message.
#[no_mangle]
extern "C" fn evsim_log_message(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    let text = |p: *const c_char| {
        if p.is_null() {
            "(NULL)".to_string()
        } else {
            // SAFETY: the FMU passes NUL-terminated strings valid for the call.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    if env.is_null() {
        return;
    }
    // SAFETY: env is the LogCapture we passed as componentEnvironment; it outlives the instance.
    let capture = unsafe { &*(env as *const LogCapture) };
    let line = LogLine {
        instance: text(instance),
        status: status as u32,
        category: text(category),
        message: text(message),
    };
    if capture.echo {
        eprintln!(
            "[{}] {} {}: {}",
            line.instance,
            status_name(line.status),
            line.category,
            line.message
        );
    }
    if let Ok(mut lines) = capture.lines.lock() {
        lines.push(line);
    }
}

/// An error from an FMI call, with what the FMU logged during it.
#[derive(Debug, Clone)]
pub struct CallError {
    pub call: &'static str,
    pub status: u32,
    pub messages: Vec<String>,
}

impl std::fmt::Display for CallError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} returned {}", self.call, status_name(self.status))?;
        if !self.messages.is_empty() {
            write!(f, ": {}", self.messages.join("; "))?;
        }
        Ok(())
    }
}

/// One FMU instance; freed on drop.
pub struct Instance {
    pub lib: Arc<Library>,
    component: fmi2Component,
    pub log: Box<LogCapture>,
    // Keeps the callback struct alive for FMUs that keep a pointer to it.
    _callbacks: Box<fmi2CallbackFunctions>,
    pub name: String,
}

// The instance is only used by one thread at a time; our FMUs keep no thread affinity.
unsafe impl Send for Instance {}

fn call<T>(f: Option<T>) -> T {
    // Every symbol was resolved at load time, so the Option is always Some.
    f.expect("FMI function resolved at load time")
}

impl Instance {
    /// `resource_uri` is the `file:` URI of the extracted resources/ folder, if any.
    pub fn instantiate(
        lib: &Arc<Library>,
        name: &str,
        guid: &str,
        resource_uri: Option<&str>,
        logging_on: bool,
        echo: bool,
    ) -> Result<Instance, String> {
        let log = Box::new(LogCapture {
            lines: Mutex::new(Vec::new()),
            echo,
        });
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(evsim_fmi2_logger),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: &*log as *const LogCapture as *mut c_void,
        });
        let c_name = CString::new(name).map_err(|_| "instance name contains NUL".to_string())?;
        let c_guid = CString::new(guid).map_err(|_| "GUID contains NUL".to_string())?;
        let c_res = resource_uri
            .map(CString::new)
            .transpose()
            .map_err(|_| "resource URI contains NUL".to_string())?;
        // SAFETY: all pointers are valid for the call; the FMU copies them.
        let component = unsafe {
            call(lib.api.instantiate)(
                c_name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                c_guid.as_ptr(),
                c_res.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                &*callbacks,
                0,
                logging_on as c_int,
            )
        };
        if component.is_null() {
            let lines = log
                .lines
                .lock()
                .map(|l| l.iter().map(|x| x.message.clone()).collect::<Vec<_>>())
                .unwrap_or_default();
            return Err(format!(
                "fmi2Instantiate of '{name}' from {} failed: {}",
                lib.path.display(),
                lines.join("; ")
            ));
        }
        Ok(Instance {
            lib: lib.clone(),
            component,
            log,
            _callbacks: callbacks,
            name: name.to_string(),
        })
    }

    pub fn raw(&self) -> fmi2Component {
        self.component
    }

    /// Log lines captured so far (and clears them).
    pub fn take_log(&self) -> Vec<LogLine> {
        self.log
            .lines
            .lock()
            .map(|mut l| std::mem::take(&mut *l))
            .unwrap_or_default()
    }

    /// Every call's status goes through here; the failure, with its log, is built out of line.
    #[inline]
    fn check(&self, call: &'static str, status: u32) -> Result<u32, CallError> {
        if status <= WARNING {
            Ok(status)
        } else {
            Err(self.failure(call, status))
        }
    }

    #[cold]
    #[inline(never)]
    fn failure(&self, call: &'static str, status: u32) -> CallError {
        CallError {
            call,
            status,
            messages: self.take_log().into_iter().map(|l| l.message).collect(),
        }
    }

    pub fn setup_experiment(&self, start: f64, stop: Option<f64>) -> Result<u32, CallError> {
        // SAFETY: a live component.
        let s = unsafe {
            call(self.lib.api.setup_experiment)(
                self.component,
                0,
                0.0,
                start,
                stop.is_some() as c_int,
                stop.unwrap_or(0.0),
            )
        };
        self.check("fmi2SetupExperiment", s)
    }

    pub fn enter_initialization_mode(&self) -> Result<u32, CallError> {
        let s = unsafe { call(self.lib.api.enter_initialization_mode)(self.component) };
        self.check("fmi2EnterInitializationMode", s)
    }

    pub fn exit_initialization_mode(&self) -> Result<u32, CallError> {
        let s = unsafe { call(self.lib.api.exit_initialization_mode)(self.component) };
        self.check("fmi2ExitInitializationMode", s)
    }

    pub fn terminate(&self) -> Result<u32, CallError> {
        let s = unsafe { call(self.lib.api.terminate)(self.component) };
        self.check("fmi2Terminate", s)
    }

    pub fn reset(&self) -> Result<u32, CallError> {
        let s = unsafe { call(self.lib.api.reset)(self.component) };
        self.check("fmi2Reset", s)
    }

    /// Status of a step: Ok(OK), Ok(DISCARD) when the FMU stopped early, Err otherwise.
    pub fn do_step(&self, t: f64, h: f64) -> Result<u32, CallError> {
        let s = unsafe { call(self.lib.api.do_step)(self.component, t, h, 1) };
        if s == DISCARD {
            return Ok(s);
        }
        self.check("fmi2DoStep", s)
    }

    pub fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> Result<u32, CallError> {
        assert_eq!(vrs.len(), out.len());
        let s = unsafe {
            call(self.lib.api.get_real)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
        };
        self.check("fmi2GetReal", s)
    }

    pub fn set_real(&self, vrs: &[u32], values: &[f64]) -> Result<u32, CallError> {
        assert_eq!(vrs.len(), values.len());
        let s = unsafe {
            call(self.lib.api.set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        self.check("fmi2SetReal", s)
    }

    pub fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> Result<u32, CallError> {
        assert_eq!(vrs.len(), out.len());
        let s = unsafe {
            call(self.lib.api.get_integer)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                out.as_mut_ptr(),
            )
        };
        self.check("fmi2GetInteger", s)
    }

    pub fn set_integer(&self, vrs: &[u32], values: &[i32]) -> Result<u32, CallError> {
        assert_eq!(vrs.len(), values.len());
        let s = unsafe {
            call(self.lib.api.set_integer)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        self.check("fmi2SetInteger", s)
    }

    pub fn get_boolean(&self, vrs: &[u32], out: &mut [bool]) -> Result<u32, CallError> {
        assert_eq!(vrs.len(), out.len());
        with_buffer(vrs.len(), |raw: &mut [c_int]| {
            // SAFETY: a live component; vrs and raw have vrs.len() elements.
            let s = unsafe {
                call(self.lib.api.get_boolean)(
                    self.component,
                    vrs.as_ptr(),
                    vrs.len(),
                    raw.as_mut_ptr(),
                )
            };
            let status = self.check("fmi2GetBoolean", s)?;
            for (o, r) in out.iter_mut().zip(raw.iter()) {
                *o = *r != 0;
            }
            Ok(status)
        })
    }

    /// One fmi2SetBoolean for all values, so the FMU takes all of them or none.
    pub fn set_boolean(&self, vrs: &[u32], values: &[bool]) -> Result<u32, CallError> {
        assert_eq!(vrs.len(), values.len());
        with_buffer(vrs.len(), |raw: &mut [c_int]| {
            for (r, &b) in raw.iter_mut().zip(values) {
                *r = b as c_int;
            }
            // SAFETY: a live component; vrs and raw have vrs.len() elements.
            let s = unsafe {
                call(self.lib.api.set_boolean)(
                    self.component,
                    vrs.as_ptr(),
                    vrs.len(),
                    raw.as_ptr(),
                )
            };
            self.check("fmi2SetBoolean", s)
        })
    }

    pub fn get_string(&self, vr: u32) -> Result<String, CallError> {
        let mut p: fmi2String = std::ptr::null();
        let s = unsafe { call(self.lib.api.get_string)(self.component, &vr, 1, &mut p) };
        self.check("fmi2GetString", s)?;
        Ok(if p.is_null() {
            String::new()
        } else {
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        })
    }

    pub fn set_string(&self, vr: u32, value: &str) -> Result<u32, CallError> {
        let c = CString::new(value).map_err(|_| CallError {
            call: "fmi2SetString",
            status: ERROR,
            messages: vec!["NUL in string".into()],
        })?;
        let p = c.as_ptr();
        let s = unsafe { call(self.lib.api.set_string)(self.component, &vr, 1, &p) };
        self.check("fmi2SetString", s)
    }

    pub fn terminated(&self) -> Result<bool, CallError> {
        let mut v: c_int = 0;
        let s = unsafe {
            call(self.lib.api.get_boolean_status)(
                self.component,
                fmi2StatusKind_fmi2Terminated,
                &mut v,
            )
        };
        self.check("fmi2GetBooleanStatus", s)?;
        Ok(v != 0)
    }

    pub fn last_successful_time(&self) -> Result<f64, CallError> {
        let mut v = 0.0;
        let s = unsafe {
            call(self.lib.api.get_real_status)(
                self.component,
                fmi2StatusKind_fmi2LastSuccessfulTime,
                &mut v,
            )
        };
        self.check("fmi2GetRealStatus", s)?;
        Ok(v)
    }

    pub fn get_fmu_state(&self) -> Result<FmuState, CallError> {
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        let s = unsafe { call(self.lib.api.get_fmu_state)(self.component, &mut state) };
        self.check("fmi2GetFMUstate", s)?;
        Ok(FmuState(state))
    }

    pub fn set_fmu_state(&self, state: &FmuState) -> Result<u32, CallError> {
        let s = unsafe { call(self.lib.api.set_fmu_state)(self.component, state.0) };
        self.check("fmi2SetFMUstate", s)
    }

    pub fn free_fmu_state(&self, mut state: FmuState) -> Result<u32, CallError> {
        let s = unsafe { call(self.lib.api.free_fmu_state)(self.component, &mut state.0) };
        self.check("fmi2FreeFMUstate", s)
    }

    pub fn serialize_fmu_state(&self, state: &FmuState) -> Result<Vec<u8>, CallError> {
        let mut size = 0usize;
        let s = unsafe {
            call(self.lib.api.serialized_fmu_state_size)(self.component, state.0, &mut size)
        };
        self.check("fmi2SerializedFMUstateSize", s)?;
        let mut bytes = vec![0u8; size];
        let s = unsafe {
            call(self.lib.api.serialize_fmu_state)(
                self.component,
                state.0,
                bytes.as_mut_ptr() as *mut fmi2Byte,
                size,
            )
        };
        self.check("fmi2SerializeFMUstate", s)?;
        Ok(bytes)
    }

    pub fn deserialize_fmu_state(&self, bytes: &[u8]) -> Result<FmuState, CallError> {
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        let s = unsafe {
            call(self.lib.api.deserialize_fmu_state)(
                self.component,
                bytes.as_ptr() as *const fmi2Byte,
                bytes.len(),
                &mut state,
            )
        };
        self.check("fmi2DeSerializeFMUstate", s)?;
        Ok(FmuState(state))
    }
}

/// An FMU state handle; free it with `Instance::free_fmu_state` (or the instance frees it).
pub struct FmuState(pub fmi2FMUstate);

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the component is live; after this it is never used again.
        unsafe { call(self.lib.api.free_instance)(self.component) };
    }
}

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

/// Runs `f` on a buffer of `n` default values: on the stack up to 16 (the Booleans exchanged
/// every step: no allocation), on the heap beyond.
fn with_buffer<T: Copy + Default, R>(n: usize, f: impl FnOnce(&mut [T]) -> R) -> R {
    let mut stack = [T::default(); 16];
    let mut heap = Vec::new();
    let buffer = match stack.get_mut(..n) {
        Some(buffer) => buffer,
        None => {
            heap.resize(n, T::default());
            &mut heap[..]
        }
    };
    f(buffer)
}
