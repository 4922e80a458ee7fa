//! The FMI 2.0 C ABI: argument conversion, pointer checks and panic containment. Every
//! `unsafe` of the project lives here; the logic is in instance.rs.
//!
//! # Safety
//! Every `pub unsafe fn` here is called only by the exports of [`export_fmu!`] with the
//! arguments an FMI 2.0 importer passes: pointers are NULL or valid for the documented
//! lengths, and a component is one this runtime returned from fmi2Instantiate.
#![allow(clippy::missing_safety_doc)]

use crate::instance::{Instance, STATUS};
use crate::logging::{Category, LogSink, Status};
use crate::model::Model;
use crate::{documentation, model_description, resource};
use fmi_sys::fmi2::*;
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Marks a live instance; cleared when it is freed, so a stale or foreign pointer is refused
/// instead of being used (as far as a C ABI allows).
const MAGIC: u64 = 0x4556_5349_4d46_4d55; // "EVSIMFMU"

/// The mark of a live instance of model `M`: MAGIC mixed with the FMU's GUID, so that a live
/// component of another FMU built on this runtime (same header, different model) is refused
/// too instead of being read as an `Instance<M>`. Never 0, the mark of a freed instance.
fn magic<M: Model>() -> u64 {
    let mut hash = MAGIC;
    for b in M::INFO.guid.bytes() {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash | 1
}

#[repr(C)]
pub struct Component<M: Model> {
    magic: u64,
    instance: Instance<M>,
}

/// The importer's logger: message passed as "%s" + text so a '%' is never a format.
struct FmiLogger {
    callback: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
    name: CString,
}

fn to_c_string(text: &str) -> CString {
    CString::new(text.replace('\0', " ")).unwrap_or_default()
}

fn status_code(status: Status) -> fmi2Status {
    match status {
        Status::Ok => fmi2Status_fmi2OK,
        Status::Warning => fmi2Status_fmi2Warning,
        Status::Discard => fmi2Status_fmi2Discard,
        Status::Error => fmi2Status_fmi2Error,
        Status::Fatal => fmi2Status_fmi2Fatal,
    }
}

impl LogSink for FmiLogger {
    fn emit(&self, status: Status, category: Category, message: &str) {
        if let Some(callback) = self.callback {
            let category = to_c_string(category.name());
            let message = to_c_string(message);
            // SAFETY: the importer promised a valid logger for the lifetime of the instance;
            // every pointer passed is a NUL-terminated string we own for the call.
            unsafe {
                callback(
                    self.environment,
                    self.name.as_ptr(),
                    status_code(status),
                    category.as_ptr(),
                    c"%s".as_ptr(),
                    message.as_ptr(),
                )
            };
        }
    }
}

/// Reads an optional C string; None for NULL or invalid UTF-8 is reported as lossless text.
unsafe fn c_str<'a>(ptr: fmi2String) -> Option<std::borrow::Cow<'a, str>> {
    if ptr.is_null() {
        None
    } else {
        Some(CStr::from_ptr(ptr).to_string_lossy())
    }
}

unsafe fn slice<'a, T>(ptr: *const T, n: usize) -> &'a [T] {
    if n == 0 {
        &[]
    } else {
        std::slice::from_raw_parts(ptr, n)
    }
}

/// Booleans per call that the ABI converts in a stack buffer (masters exchange a few every
/// step; beyond this a call allocates).
const STACK_VALUES: usize = 16;

/// Runs `f` on a buffer of `n` default values: on the stack up to STACK_VALUES (Booleans are
/// exchanged every step: no allocation), on the heap beyond; one call either way, so a set
/// stays all-or-nothing whatever its size.
fn with_buffer<T: Copy + Default, R>(n: usize, f: impl FnOnce(&mut [T]) -> R) -> R {
    let mut stack = [T::default(); STACK_VALUES];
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

unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize) -> &'a mut [T] {
    if n == 0 {
        &mut []
    } else {
        std::slice::from_raw_parts_mut(ptr, n)
    }
}

/// Resolves the component pointer and runs `f` with panics contained. NULL or a pointer that
/// is not a live instance yields fmi2Error (nothing to log to).
unsafe fn with<M: Model>(
    c: fmi2Component,
    call: &str,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> fmi2Status {
    if c.is_null() {
        return fmi2Status_fmi2Error;
    }
    let component = c as *mut Component<M>;
    if (*component).magic != magic::<M>() {
        return fmi2Status_fmi2Error;
    }
    let instance = &mut (*component).instance;
    if instance.phase() == crate::instance::Phase::Fatal && call != "fmi2FreeInstance" {
        instance.log(
            Status::Fatal,
            Category::Fatal,
            &format!(
                "{call}: the instance is in the fatal state; only fmi2FreeInstance is allowed"
            ),
        );
        return fmi2Status_fmi2Fatal;
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut *instance))) {
        Ok(status) => status_code(status),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            // SAFETY: the instance is still allocated; the panic unwound out of `f` only.
            let instance = &mut (*component).instance;
            status_code(instance.fatal(&format!(
                "{call}: internal error (panic: {what}); the instance is unusable"
            )))
        }
    }
}

/// Like `with`, for calls that check array arguments: NULL arrays with n > 0 are refused.
unsafe fn with_arrays<M: Model>(
    c: fmi2Component,
    call: &str,
    n: usize,
    pointers_ok: bool,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> fmi2Status {
    with::<M>(c, call, |inst| {
        if n > 0 && !pointers_ok {
            return inst.error(&format!("{call}: NULL array argument with {n} values"));
        }
        f(inst)
    })
}

pub unsafe fn instantiate<M: Model>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        let functions = *functions;
        let name = c_str(instance_name)
            .map(|s| s.into_owned())
            .unwrap_or_default();
        let logger = FmiLogger {
            callback: functions.logger,
            environment: functions.componentEnvironment,
            name: to_c_string(if name.is_empty() {
                M::INFO.identifier
            } else {
                &name
            }),
        };
        let refuse = |msg: String| {
            logger.emit(
                Status::Error,
                Category::Error,
                &format!("fmi2Instantiate: {msg}"),
            );
            std::ptr::null_mut()
        };
        if name.trim().is_empty() {
            return refuse(format!(
                "instanceName is {}: a non-empty name is required",
                if instance_name.is_null() {
                    "NULL"
                } else {
                    "empty"
                }
            ));
        }
        if fmu_type != fmi2Type_fmi2CoSimulation {
            return refuse(format!(
                "fmuType = {fmu_type}: {} supports only co-simulation (fmi2CoSimulation = 1)",
                M::INFO.identifier
            ));
        }
        match c_str(guid) {
            Some(g) if g == M::INFO.guid => {}
            Some(g) => return refuse(format!("GUID '{g}' does not match this FMU's GUID '{}': wrong modelDescription.xml for this binary", M::INFO.guid)),
            None => return refuse(format!("GUID is NULL; expected '{}'", M::INFO.guid)),
        }
        let resource_dir = c_str(resource_location).and_then(|l| resource::resource_dir(&l));
        let instance = Instance::<M>::new(Box::new(logger), logging_on != 0, resource_dir);
        instance.trace(|| format!("fmi2Instantiate('{name}')"));
        Box::into_raw(Box::new(Component {
            magic: magic::<M>(),
            instance,
        })) as fmi2Component
    }));
    result.unwrap_or(std::ptr::null_mut())
}

pub unsafe fn free_instance<M: Model>(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    let component = c as *mut Component<M>;
    if (*component).magic != magic::<M>() {
        return;
    }
    (*component).magic = 0;
    let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(component))));
}

pub unsafe fn set_debug_logging<M: Model>(
    c: fmi2Component,
    on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with_arrays::<M>(c, "fmi2SetDebugLogging", n, !categories.is_null(), |inst| {
        let mut names = Vec::with_capacity(n);
        for &p in slice(categories, n) {
            match c_str(p) {
                Some(s) => names.push(s.into_owned()),
                None => return inst.error("fmi2SetDebugLogging: a category name is NULL"),
            }
        }
        inst.set_debug_logging(on != 0, &names)
    })
}

pub unsafe fn setup_experiment<M: Model>(
    c: fmi2Component,
    _tolerance_defined: fmi2Boolean,
    _tolerance: fmi2Real,
    start: fmi2Real,
    stop_defined: fmi2Boolean,
    stop: fmi2Real,
) -> fmi2Status {
    with::<M>(c, "fmi2SetupExperiment", |inst| {
        inst.setup_experiment(start, (stop_defined != 0).then_some(stop))
    })
}

pub unsafe fn enter_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    with::<M>(c, "fmi2EnterInitializationMode", |inst| {
        inst.enter_initialization_mode()
    })
}

pub unsafe fn exit_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    with::<M>(c, "fmi2ExitInitializationMode", |inst| {
        inst.exit_initialization_mode()
    })
}

pub unsafe fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    with::<M>(c, "fmi2Terminate", |inst| inst.terminate())
}

pub unsafe fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    with::<M>(c, "fmi2Reset", |inst| inst.reset())
}

pub unsafe fn get_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2GetReal",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| inst.get_real(slice(vr, n), slice_mut(value, n)),
    )
}

pub unsafe fn get_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2GetInteger",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| inst.get_integer(slice(vr, n), slice_mut(value, n)),
    )
}

pub unsafe fn get_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2GetBoolean",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| {
            let out = slice_mut(value, n);
            with_buffer(n, |flags: &mut [bool]| {
                let status = inst.get_boolean(slice(vr, n), flags);
                if status == Status::Ok {
                    for (out, flag) in out.iter_mut().zip(flags.iter()) {
                        *out = *flag as c_int;
                    }
                }
                status
            })
        },
    )
}

pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2GetString",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| match inst.get_string(slice(vr, n)) {
            Ok(strings) => {
                for (out, s) in slice_mut(value, n).iter_mut().zip(strings) {
                    *out = s.as_ptr();
                }
                Status::Ok
            }
            Err(status) => status,
        },
    )
}

pub unsafe fn set_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2SetReal",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| inst.set_real(slice(vr, n), slice(value, n)),
    )
}

pub unsafe fn set_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2SetInteger",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| inst.set_integer(slice(vr, n), slice(value, n)),
    )
}

pub unsafe fn set_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2SetBoolean",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| {
            with_buffer(n, |flags: &mut [bool]| {
                for (flag, &b) in flags.iter_mut().zip(slice(value, n)) {
                    *flag = b != 0;
                }
                inst.set_boolean(slice(vr, n), flags)
            })
        },
    )
}

pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2String,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2SetString",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| {
            let mut owned = Vec::with_capacity(n);
            for &p in slice(value, n) {
                match c_str(p) {
                    Some(s) => owned.push(s.into_owned()),
                    None => return inst.error("fmi2SetString: a string value is NULL"),
                }
            }
            let refs: Vec<&str> = owned.iter().map(String::as_str).collect();
            inst.set_string(slice(vr, n), &refs)
        },
    )
}

pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    with::<M>(c, "fmi2GetFMUstate", |inst| {
        if state.is_null() {
            return inst.error("fmi2GetFMUstate: FMUstate pointer is NULL");
        }
        let existing = (!(*state).is_null()).then(|| *state as usize);
        match inst.get_fmu_state(existing) {
            Ok(handle) => {
                *state = handle as fmi2FMUstate;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    with::<M>(c, "fmi2SetFMUstate", |inst| {
        if state.is_null() {
            return inst.error("fmi2SetFMUstate: FMUstate is NULL");
        }
        inst.set_fmu_state(state as usize)
    })
}

pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    with::<M>(c, "fmi2FreeFMUstate", |inst| {
        // NULL, or a pointer to NULL, is a no-op (FMI 2.0.x).
        if state.is_null() || (*state).is_null() {
            return Status::Ok;
        }
        let status = inst.free_fmu_state(*state as usize);
        if status == Status::Ok {
            *state = std::ptr::null_mut();
        }
        status
    })
}

pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with::<M>(c, "fmi2SerializedFMUstateSize", |inst| {
        if size.is_null() || state.is_null() {
            return inst.error("fmi2SerializedFMUstateSize: NULL FMUstate or size pointer");
        }
        match inst.serialized_size(state as usize) {
            Ok(n) => {
                *size = n;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with::<M>(c, "fmi2SerializeFMUstate", |inst| {
        if state.is_null() || (bytes.is_null() && size > 0) {
            return inst.error("fmi2SerializeFMUstate: NULL FMUstate or buffer");
        }
        inst.serialize(state as usize, slice_mut(bytes as *mut u8, size))
    })
}

pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    with::<M>(c, "fmi2DeSerializeFMUstate", |inst| {
        if state.is_null() || (bytes.is_null() && size > 0) {
            return inst.error("fmi2DeSerializeFMUstate: NULL buffer or FMUstate pointer");
        }
        let into = (!(*state).is_null()).then(|| *state as usize);
        match inst.deserialize(slice(bytes as *const u8, size), into) {
            Ok(handle) => {
                *state = handle as fmi2FMUstate;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

/// Calls whose capability is declared false: they exist (importers resolve every symbol)
/// and refuse with a message.
pub unsafe fn unsupported<M: Model>(c: fmi2Component, call: &str, capability: &str) -> fmi2Status {
    with::<M>(c, call, |inst| {
        inst.error(&format!(
            "{call}: not supported ({capability} is false in modelDescription.xml)"
        ))
    })
}

pub unsafe fn do_step<M: Model>(
    c: fmi2Component,
    t: fmi2Real,
    h: fmi2Real,
    _no_set_prior: fmi2Boolean,
) -> fmi2Status {
    with::<M>(c, "fmi2DoStep", |inst| inst.do_step(t, h))
}

pub unsafe fn get_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    with::<M>(c, "fmi2GetStatus", |inst| {
        if value.is_null() {
            return inst.error("fmi2GetStatus: value pointer is NULL");
        }
        // The whole status family is allowed in step complete, step failed and terminated only.
        if let Err(s) = inst.check("fmi2GetStatus", STATUS) {
            return s;
        }
        if kind == fmi2StatusKind_fmi2DoStepStatus {
            // Steps are synchronous: there is never a pending step to report on.
            inst.log(
                Status::Discard,
                Category::Discard,
                "fmi2GetStatus(fmi2DoStepStatus): no asynchronous step is running",
            );
            return Status::Discard;
        }
        inst.log(
            Status::Discard,
            Category::Discard,
            &format!("fmi2GetStatus: status kind {kind} is not available"),
        );
        Status::Discard
    })
}

pub unsafe fn get_real_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    with::<M>(c, "fmi2GetRealStatus", |inst| {
        if value.is_null() {
            return inst.error("fmi2GetRealStatus: value pointer is NULL");
        }
        // The whole status family is allowed in step complete, step failed and terminated only.
        if let Err(s) = inst.check("fmi2GetRealStatus", STATUS) {
            return s;
        }
        if kind != fmi2StatusKind_fmi2LastSuccessfulTime {
            inst.log(
                Status::Discard,
                Category::Discard,
                &format!(
                    "fmi2GetRealStatus: only fmi2LastSuccessfulTime (2) is available, not {kind}"
                ),
            );
            return Status::Discard;
        }
        match inst.last_successful_time() {
            Ok(t) => {
                *value = t;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn get_integer_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with::<M>(c, "fmi2GetIntegerStatus", |inst| {
        if value.is_null() {
            return inst.error("fmi2GetIntegerStatus: value pointer is NULL");
        }
        // The whole status family is allowed in step complete, step failed and terminated only.
        if let Err(s) = inst.check("fmi2GetIntegerStatus", STATUS) {
            return s;
        }
        inst.log(
            Status::Discard,
            Category::Discard,
            &format!("fmi2GetIntegerStatus: status kind {kind} is not available"),
        );
        Status::Discard
    })
}

pub unsafe fn get_boolean_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with::<M>(c, "fmi2GetBooleanStatus", |inst| {
        if value.is_null() {
            return inst.error("fmi2GetBooleanStatus: value pointer is NULL");
        }
        // The whole status family is allowed in step complete, step failed and terminated only.
        if let Err(s) = inst.check("fmi2GetBooleanStatus", STATUS) {
            return s;
        }
        if kind != fmi2StatusKind_fmi2Terminated {
            inst.log(
                Status::Discard,
                Category::Discard,
                &format!("fmi2GetBooleanStatus: only fmi2Terminated (3) is available, not {kind}"),
            );
            return Status::Discard;
        }
        match inst.terminated() {
            Ok(t) => {
                *value = t as c_int;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn get_string_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    with::<M>(c, "fmi2GetStringStatus", |inst| {
        if value.is_null() {
            return inst.error("fmi2GetStringStatus: value pointer is NULL");
        }
        // The whole status family is allowed in step complete, step failed and terminated only.
        if let Err(s) = inst.check("fmi2GetStringStatus", STATUS) {
            return s;
        }
        inst.log(
            Status::Discard,
            Category::Discard,
            &format!("fmi2GetStringStatus: status kind {kind} is not available"),
        );
        Status::Discard
    })
}

/// Copies `text` (NUL-terminated) into the caller's buffer when it fits; returns the size needed.
unsafe fn copy_out(text: &str, buffer: *mut c_char, capacity: usize) -> usize {
    let needed = text.len() + 1;
    if !buffer.is_null() && capacity >= needed {
        std::ptr::copy_nonoverlapping(text.as_ptr(), buffer as *mut u8, text.len());
        *buffer.add(text.len()) = 0;
    }
    needed
}

/// For the packaging tool: the modelDescription.xml this binary implements.
pub unsafe fn write_model_description<M: Model>(buffer: *mut c_char, capacity: usize) -> usize {
    match catch_unwind(model_description::<M>) {
        Ok(Ok(xml)) => copy_out(&xml, buffer, capacity),
        _ => 0,
    }
}

/// For the packaging tool: documentation/index.html.
pub unsafe fn write_documentation<M: Model>(buffer: *mut c_char, capacity: usize) -> usize {
    match catch_unwind(documentation::<M>) {
        Ok(html) => copy_out(&html, buffer, capacity),
        _ => 0,
    }
}

/// Exports the 34 functions of fmi2Functions.h (common and co-simulation) for model type `$m`,
/// plus the two packaging helpers. The only FFI an FMU crate contains is this one line.
#[macro_export]
macro_rules! export_fmu {
    ($m:ty) => {
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        mod fmi2_exports {
            use super::*;
            use $crate::ffi;
            use $crate::fmi2::*;

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const fmi2Char {
                c"default".as_ptr()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const fmi2Char {
                c"2.0".as_ptr()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                on: fmi2Boolean,
                n: usize,
                cats: *const fmi2String,
            ) -> fmi2Status {
                ffi::set_debug_logging::<$m>(c, on, n, cats)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: fmi2String,
                kind: fmi2Type,
                guid: fmi2String,
                resources: fmi2String,
                functions: *const fmi2CallbackFunctions,
                visible: fmi2Boolean,
                logging_on: fmi2Boolean,
            ) -> fmi2Component {
                ffi::instantiate::<$m>(name, kind, guid, resources, functions, visible, logging_on)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                ffi::free_instance::<$m>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: fmi2Component,
                tol_def: fmi2Boolean,
                tol: fmi2Real,
                start: fmi2Real,
                stop_def: fmi2Boolean,
                stop: fmi2Real,
            ) -> fmi2Status {
                ffi::setup_experiment::<$m>(c, tol_def, tol, start, stop_def, stop)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                ffi::enter_initialization_mode::<$m>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                ffi::exit_initialization_mode::<$m>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                ffi::terminate::<$m>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                ffi::reset::<$m>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                ffi::get_real::<$m>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Integer,
            ) -> fmi2Status {
                ffi::get_integer::<$m>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                ffi::get_boolean::<$m>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2String,
            ) -> fmi2Status {
                ffi::get_string::<$m>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Real,
            ) -> fmi2Status {
                ffi::set_real::<$m>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Integer,
            ) -> fmi2Status {
                ffi::set_integer::<$m>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Boolean,
            ) -> fmi2Status {
                ffi::set_boolean::<$m>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2String,
            ) -> fmi2Status {
                ffi::set_string::<$m>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: fmi2Component,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                ffi::get_fmu_state::<$m>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
            ) -> fmi2Status {
                ffi::set_fmu_state::<$m>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: fmi2Component,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                ffi::free_fmu_state::<$m>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                s: fmi2FMUstate,
                size: *mut usize,
            ) -> fmi2Status {
                ffi::serialized_fmu_state_size::<$m>(c, s, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
                bytes: *mut fmi2Byte,
                size: usize,
            ) -> fmi2Status {
                ffi::serialize_fmu_state::<$m>(c, s, bytes, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                bytes: *const fmi2Byte,
                size: usize,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                ffi::deserialize_fmu_state::<$m>(c, bytes, size, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: fmi2Component,
                _unknowns: *const fmi2ValueReference,
                _n_unknowns: usize,
                _knowns: *const fmi2ValueReference,
                _n_knowns: usize,
                _dv_known: *const fmi2Real,
                _dv_unknown: *mut fmi2Real,
            ) -> fmi2Status {
                ffi::unsupported::<$m>(
                    c,
                    "fmi2GetDirectionalDerivative",
                    "providesDirectionalDerivative",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _v: *const fmi2Real,
            ) -> fmi2Status {
                ffi::unsupported::<$m>(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _v: *mut fmi2Real,
            ) -> fmi2Status {
                ffi::unsupported::<$m>(
                    c,
                    "fmi2GetRealOutputDerivatives",
                    "maxOutputDerivativeOrder > 0",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: fmi2Component,
                t: fmi2Real,
                h: fmi2Real,
                no_prior: fmi2Boolean,
            ) -> fmi2Status {
                ffi::do_step::<$m>(c, t, h, no_prior)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                ffi::unsupported::<$m>(c, "fmi2CancelStep", "canRunAsynchronuously")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Status,
            ) -> fmi2Status {
                ffi::get_status::<$m>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                ffi::get_real_status::<$m>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Integer,
            ) -> fmi2Status {
                ffi::get_integer_status::<$m>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                ffi::get_boolean_status::<$m>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2String,
            ) -> fmi2Status {
                ffi::get_string_status::<$m>(c, kind, v)
            }
            /// Packaging helper: writes modelDescription.xml into `buffer`; returns the size needed.
            #[no_mangle]
            pub unsafe extern "C" fn evsim_model_description(
                buffer: *mut ::std::ffi::c_char,
                capacity: usize,
            ) -> usize {
                ffi::write_model_description::<$m>(buffer, capacity)
            }
            /// Packaging helper: writes documentation/index.html into `buffer`; returns the size needed.
            #[no_mangle]
            pub unsafe extern "C" fn evsim_documentation(
                buffer: *mut ::std::ffi::c_char,
                capacity: usize,
            ) -> usize {
                ffi::write_documentation::<$m>(buffer, capacity)
            }
        }
    };
}
