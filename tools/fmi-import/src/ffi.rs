//! Every `unsafe` of the importer: opening a binary, resolving its functions, the logger
//! callback the FMU calls back into, and each call of a live component. What makes the calls
//! sound is held by the types of this module: a [`Library`] keeps the loaded binary as long
//! as its function pointers exist, and a [`Component`] is only made by a successful
//! fmi2Instantiate of its library, keeps its logger environment alive, and is freed once, on
//! drop. Above this module the importer is safe Rust.

use crate::error::Error;
use crate::log::{LogCapture, LogLine};
use crate::status::{status_name, WARNING};
use fmi_sys::fmi2::*;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// The plain function pointer inside one of fmi-sys's `Option<fn>` types (bindgen makes every
/// fmi2...TYPE nullable; a resolved function is not).
pub trait FnPointer {
    type Plain: Copy;
    fn plain(self) -> Option<Self::Plain>;
}

impl<F: Copy> FnPointer for Option<F> {
    type Plain = F;
    fn plain(self) -> Option<F> {
        self
    }
}

macro_rules! api {
    ($($field:ident: $ty:ident = $symbol:literal,)*) => {
        /// Every function of fmi2Functions.h for co-simulation, resolved when the library is
        /// loaded. Calling one is `unsafe`: the arguments must be what FMI 2.0 asks for.
        #[allow(non_snake_case)]
        pub struct Api {
            $(pub $field: <$ty as FnPointer>::Plain,)*
        }

        /// The names of the 34 functions, for checks of the export table.
        pub const FUNCTION_NAMES: &[&str] = &[$($symbol,)*];

        impl Api {
            /// Every symbol, or an error naming the first one missing (or exported as NULL).
            fn resolve(lib: &libloading::Library, path: &Path) -> Result<Api, Error> {
                let missing = |symbol: &'static str, reason: String| Error::MissingFunction {
                    path: path.to_path_buf(),
                    symbol,
                    reason,
                };
                Ok(Api {
                    $($field: {
                        // SAFETY: the symbol is read at the type fmi2Functions.h gives it
                        // (fmi-sys's binding of the standard header); a binary that exports
                        // an FMI name at another type is not an FMI 2.0 binary. The pointer
                        // is copied out of the Symbol and stays valid while `lib` is loaded,
                        // which `Library` guarantees by owning it.
                        let symbol = unsafe { lib.get::<$ty>(concat!($symbol, "\0").as_bytes()) }
                            .map_err(|e| missing($symbol, e.to_string()))?;
                        (*symbol)
                            .plain()
                            .ok_or_else(|| missing($symbol, "exported as NULL".into()))?
                    },)*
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

/// A loaded FMU binary and its 34 functions.
pub struct Library {
    pub api: Api,
    pub path: PathBuf,
    // Dropped last: the function pointers above point into it.
    _lib: libloading::Library,
}

/// Opens a shared library.
fn open(path: &Path) -> Result<libloading::Library, libloading::Error> {
    // SAFETY: opening runs the library's initialisers. An FMU binary is code the user chose
    // to run (as every FMI importer does); the importer adds no assumption of its own.
    unsafe { libloading::Library::new(path) }
}

impl Library {
    /// Opens `path` (the loader's refusal is `Error::Open`) and resolves every function.
    pub(crate) fn open(path: &Path) -> Result<Arc<Library>, Error> {
        let lib = open(path).map_err(|source| Error::Open {
            path: path.to_path_buf(),
            source,
        })?;
        let api = Api::resolve(&lib, path)?;
        Ok(Arc::new(Library {
            api,
            path: path.to_path_buf(),
            _lib: lib,
        }))
    }

    /// Calls a text export of the binary, `size_t f(char *buffer, size_t capacity)`, which
    /// returns the size it needs (with the NUL) and writes at most `capacity` bytes (the
    /// fmi-export runtime's `evsim_model_description` and `evsim_documentation`).
    pub fn text_export(path: &Path, symbol: &str) -> Result<String, Error> {
        type Writer = unsafe extern "C" fn(*mut c_char, usize) -> usize;
        let lib = open(path).map_err(|source| Error::Open {
            path: path.to_path_buf(),
            source,
        })?;
        // SAFETY: the caller names an export of this type; `lib` outlives the Symbol.
        let write: libloading::Symbol<Writer> = unsafe {
            lib.get(format!("{symbol}\0").as_bytes())
        }
        .map_err(|source| Error::MissingExport {
            path: path.to_path_buf(),
            symbol: symbol.to_string(),
            source,
        })?;
        // SAFETY: a NULL buffer of capacity 0 asks for the size only.
        let needed = unsafe { write(std::ptr::null_mut(), 0) };
        if needed == 0 {
            return Err(Error::ExportFailed {
                path: path.to_path_buf(),
                symbol: symbol.to_string(),
            });
        }
        let mut buffer = vec![0u8; needed];
        // SAFETY: the buffer holds `needed` bytes, the capacity passed.
        unsafe { write(buffer.as_mut_ptr() as *mut c_char, needed) };
        buffer.pop();
        String::from_utf8(buffer).map_err(|source| Error::NotUtf8 {
            symbol: symbol.to_string(),
            source,
        })
    }
}

/// Loads `path` for the life of the process with its symbols visible to the libraries loaded
/// after it (RTLD_GLOBAL).
#[cfg(unix)]
pub(crate) fn open_global(path: &str) -> Result<(), String> {
    use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_NOW};
    // SAFETY: a libpython's initialisers only set up its own globals; it is never unloaded
    // (forgotten below), so nothing it exports can dangle.
    let lib =
        unsafe { Library::open(Some(path), RTLD_NOW | RTLD_GLOBAL) }.map_err(|e| e.to_string())?;
    std::mem::forget(lib);
    Ok(())
}

/// Windows has no RTLD_GLOBAL and needs none: a PythonFMU's DLL imports python3X.dll itself,
/// which the loader finds on PATH, so an undefined Python symbol cannot arise there.
#[cfg(not(unix))]
pub(crate) fn open_global(_path: &str) -> Result<(), String> {
    Err("preloading libpython applies to ELF platforms only".into())
}

extern "C" {
    // csrc/logger.c: formats with vsnprintf and hands the text to `fmi_import_log_message`.
    fn fmi_import_logger(
        env: *mut c_void,
        instance: *const c_char,
        status: fmi2Status,
        category: *const c_char,
        format: *const c_char,
        ...
    );
}

/// The importer's fmi2CallbackLogger. Its `componentEnvironment` must be a [`LogCapture`]
/// that outlives the instance (or NULL: the message is dropped); the lines go there.
pub const LOGGER: fmi2CallbackLogger = Some(fmi_import_logger);

/// Called by the C logger with the formatted message.
#[no_mangle]
extern "C" fn fmi_import_log_message(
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
            // SAFETY: the FMU passes NUL-terminated strings valid for the call (FMI 2.0
            // 2.1.5); the message is the C logger's own buffer.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    if env.is_null() {
        return;
    }
    // SAFETY: env is the componentEnvironment of an instantiation: a LogCapture that outlives
    // the instance (`Component` owns it and frees the instance first; LOGGER's contract for
    // the raw callers). Only shared access is taken: its lines sit behind a Mutex.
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

/// An FMU state handle of one instance. Free it with `Instance::free_fmu_state` (freeing the
/// instance frees it too).
pub struct FmuState(fmi2FMUstate);

impl FmuState {
    /// Wraps a handle obtained through the raw [`Api`].
    ///
    /// # Safety
    /// `handle` must be an FMU state of the instance it is given back to, or a handle that
    /// instance is known to check (the runtime of this project looks every handle up).
    pub unsafe fn from_raw(handle: fmi2FMUstate) -> FmuState {
        FmuState(handle)
    }

    pub fn as_raw(&self) -> fmi2FMUstate {
        self.0
    }
}

/// A live fmi2Component: made only by a successful fmi2Instantiate of `lib`, freed once, on
/// drop, before the logger environment and the callback struct it was given.
pub(crate) struct Component {
    lib: Arc<Library>,
    ptr: fmi2Component,
    log: Box<LogCapture>,
    // Kept alive for FMUs that keep a pointer to it (FMI 2.0 allows that).
    _callbacks: Box<fmi2CallbackFunctions>,
}

// SAFETY: a component is used by one thread at a time (it is not Sync); FMI 2.0 allows an
// instance to move between threads, and the LogCapture it logs into is behind a Mutex.
unsafe impl Send for Component {}

impl Component {
    /// fmi2Instantiate for co-simulation with the importer's logger. On NULL, the lines the
    /// FMU logged.
    pub(crate) fn instantiate(
        lib: &Arc<Library>,
        name: &CStr,
        guid: &CStr,
        resources: Option<&CStr>,
        logging_on: bool,
        echo: bool,
    ) -> Result<Component, Vec<LogLine>> {
        let log = Box::new(LogCapture {
            lines: Mutex::new(Vec::new()),
            echo,
        });
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: LOGGER,
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: &*log as *const LogCapture as *mut c_void,
        });
        // SAFETY: the strings are NUL-terminated and valid for the call (the FMU copies
        // them); `callbacks` and the LogCapture it points to are boxed and owned by the
        // Component, which frees the instance before them.
        let ptr = unsafe {
            (lib.api.instantiate)(
                name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                resources.map_or(std::ptr::null(), CStr::as_ptr),
                &*callbacks,
                0,
                logging_on as c_int,
            )
        };
        if ptr.is_null() {
            return Err(log.lines.lock().map(|l| l.clone()).unwrap_or_default());
        }
        Ok(Component {
            lib: lib.clone(),
            ptr,
            log,
            _callbacks: callbacks,
        })
    }

    pub(crate) fn library(&self) -> &Arc<Library> {
        &self.lib
    }

    pub(crate) fn log(&self) -> &LogCapture {
        &self.log
    }

    pub(crate) fn raw(&self) -> fmi2Component {
        self.ptr
    }

    // In every call below, `self.ptr` is a live component of `self.lib` (the type's
    // invariant) and the function pointer was resolved from that library, which `self.lib`
    // keeps loaded. What each SAFETY comment adds is about the other arguments.

    pub(crate) fn setup_experiment(&self, start: f64, stop: Option<f64>) -> u32 {
        // SAFETY: plain values only.
        unsafe {
            (self.lib.api.setup_experiment)(
                self.ptr,
                0,
                0.0,
                start,
                stop.is_some() as c_int,
                stop.unwrap_or(0.0),
            )
        }
    }

    pub(crate) fn enter_initialization_mode(&self) -> u32 {
        // SAFETY: no other argument.
        unsafe { (self.lib.api.enter_initialization_mode)(self.ptr) }
    }

    pub(crate) fn exit_initialization_mode(&self) -> u32 {
        // SAFETY: no other argument.
        unsafe { (self.lib.api.exit_initialization_mode)(self.ptr) }
    }

    pub(crate) fn terminate(&self) -> u32 {
        // SAFETY: no other argument.
        unsafe { (self.lib.api.terminate)(self.ptr) }
    }

    pub(crate) fn reset(&self) -> u32 {
        // SAFETY: no other argument.
        unsafe { (self.lib.api.reset)(self.ptr) }
    }

    #[inline]
    pub(crate) fn do_step(&self, t: f64, h: f64) -> u32 {
        // SAFETY: plain values only.
        unsafe { (self.lib.api.do_step)(self.ptr, t, h, 1) }
    }

    #[inline]
    pub(crate) fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> u32 {
        assert_eq!(vrs.len(), out.len());
        // SAFETY: both arrays hold vrs.len() elements, the count passed.
        unsafe { (self.lib.api.get_real)(self.ptr, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) }
    }

    #[inline]
    pub(crate) fn set_real(&self, vrs: &[u32], values: &[f64]) -> u32 {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: both arrays hold vrs.len() elements, the count passed.
        unsafe { (self.lib.api.set_real)(self.ptr, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub(crate) fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> u32 {
        assert_eq!(vrs.len(), out.len());
        // SAFETY: both arrays hold vrs.len() elements, the count passed.
        unsafe { (self.lib.api.get_integer)(self.ptr, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) }
    }

    pub(crate) fn set_integer(&self, vrs: &[u32], values: &[i32]) -> u32 {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: both arrays hold vrs.len() elements, the count passed.
        unsafe { (self.lib.api.set_integer)(self.ptr, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    #[inline]
    pub(crate) fn get_boolean(&self, vrs: &[u32], out: &mut [c_int]) -> u32 {
        assert_eq!(vrs.len(), out.len());
        // SAFETY: both arrays hold vrs.len() elements, the count passed (fmi2Boolean is int).
        unsafe { (self.lib.api.get_boolean)(self.ptr, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) }
    }

    #[inline]
    pub(crate) fn set_boolean(&self, vrs: &[u32], values: &[c_int]) -> u32 {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: both arrays hold vrs.len() elements, the count passed (fmi2Boolean is int).
        unsafe { (self.lib.api.set_boolean)(self.ptr, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    /// The status and the string (copied at once: the FMU's pointer is valid until its next
    /// call; empty when the call failed, whose pointer is not read).
    pub(crate) fn get_string(&self, vr: u32) -> (u32, String) {
        let mut p: fmi2String = std::ptr::null();
        // SAFETY: one value reference and one slot for the pointer, the count passed.
        let status = unsafe { (self.lib.api.get_string)(self.ptr, &vr, 1, &mut p) };
        let text = if p.is_null() || status > WARNING {
            String::new()
        } else {
            // SAFETY: a non-NULL fmi2String from the FMU is NUL-terminated and valid until
            // the FMU's next call; it is copied here, before any other.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        };
        (status, text)
    }

    pub(crate) fn set_string(&self, vr: u32, value: &CStr) -> u32 {
        let p = value.as_ptr();
        // SAFETY: one value reference and one NUL-terminated string, the count passed; the
        // FMU copies the string.
        unsafe { (self.lib.api.set_string)(self.ptr, &vr, 1, &p) }
    }

    pub(crate) fn boolean_status(&self, kind: fmi2StatusKind) -> (u32, bool) {
        let mut v: c_int = 0;
        // SAFETY: `v` is a valid fmi2Boolean slot for the call.
        let status = unsafe { (self.lib.api.get_boolean_status)(self.ptr, kind, &mut v) };
        (status, v != 0)
    }

    pub(crate) fn real_status(&self, kind: fmi2StatusKind) -> (u32, f64) {
        let mut v = 0.0;
        // SAFETY: `v` is a valid fmi2Real slot for the call.
        let status = unsafe { (self.lib.api.get_real_status)(self.ptr, kind, &mut v) };
        (status, v)
    }

    pub(crate) fn get_fmu_state(&self) -> (u32, FmuState) {
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: `state` is a valid slot; a NULL one asks the FMU for a new state.
        let status = unsafe { (self.lib.api.get_fmu_state)(self.ptr, &mut state) };
        (status, FmuState(state))
    }

    pub(crate) fn set_fmu_state(&self, state: &FmuState) -> u32 {
        // SAFETY: the handle came from this instance (FmuState's contract) and is passed by
        // value.
        unsafe { (self.lib.api.set_fmu_state)(self.ptr, state.0) }
    }

    pub(crate) fn free_fmu_state(&self, mut state: FmuState) -> u32 {
        // SAFETY: as set_fmu_state; the FmuState is consumed, so it is not used after.
        unsafe { (self.lib.api.free_fmu_state)(self.ptr, &mut state.0) }
    }

    pub(crate) fn serialized_fmu_state_size(&self, state: &FmuState) -> (u32, usize) {
        let mut size = 0usize;
        // SAFETY: as set_fmu_state; `size` is a valid slot.
        let status =
            unsafe { (self.lib.api.serialized_fmu_state_size)(self.ptr, state.0, &mut size) };
        (status, size)
    }

    pub(crate) fn serialize_fmu_state(&self, state: &FmuState, bytes: &mut [u8]) -> u32 {
        // SAFETY: as set_fmu_state; `bytes` holds the size passed.
        unsafe {
            (self.lib.api.serialize_fmu_state)(
                self.ptr,
                state.0,
                bytes.as_mut_ptr() as *mut fmi2Byte,
                bytes.len(),
            )
        }
    }

    pub(crate) fn deserialize_fmu_state(&self, bytes: &[u8]) -> (u32, FmuState) {
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: `bytes` holds the size passed; `state` is a valid slot, NULL for a new one.
        let status = unsafe {
            (self.lib.api.deserialize_fmu_state)(
                self.ptr,
                bytes.as_ptr() as *const fmi2Byte,
                bytes.len(),
                &mut state,
            )
        };
        (status, FmuState(state))
    }
}

impl Drop for Component {
    fn drop(&mut self) {
        // SAFETY: the component is live and this is its only free; nothing uses it after.
        unsafe { (self.lib.api.free_instance)(self.ptr) };
    }
}
