//! The FMI 2.0 C ABI: argument conversion, pointer checks and panic containment. Every
//! `unsafe` of the FMU runtime lives in this module (here: the component, the logger and
//! the life cycle; values.rs, fmu_state.rs: the calls of their names; export.rs: the
//! exported symbols); the logic is in instance/.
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

mod export;
mod fmu_state;
mod values;

pub use fmu_state::*;
pub use values::*;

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
