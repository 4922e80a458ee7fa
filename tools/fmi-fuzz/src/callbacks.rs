//! The callbacks given to fmi2Instantiate: the importer's C logger and memory/stepFinished
//! functions that count their calls (the FMUs must never call them).

use fmi_sys::fmi2::*;
use std::ffi::{c_char, c_void};
use std::sync::atomic::{AtomicU64, Ordering};

extern "C" {
    // The importer's C logger (tools/evsim/csrc/logger.c): vsnprintf, then the LogCapture.
    pub(crate) fn evsim_fmi2_logger(
        env: *mut c_void,
        instance: *const c_char,
        status: fmi2Status,
        category: *const c_char,
        format: *const c_char,
        ...
    );
}

/// Calls of the memory and stepFinished callbacks: the FMUs declare
/// canNotUseMemoryManagementFunctions and canRunAsynchronuously="false", so these stay 0.
pub static CALLBACK_CALLS: AtomicU64 = AtomicU64::new(0);

pub(crate) unsafe extern "C" fn alloc_callback(_n: usize, _size: usize) -> *mut c_void {
    CALLBACK_CALLS.fetch_add(1, Ordering::SeqCst);
    std::ptr::null_mut()
}

pub(crate) unsafe extern "C" fn free_callback(_p: *mut c_void) {
    CALLBACK_CALLS.fetch_add(1, Ordering::SeqCst);
}

pub(crate) unsafe extern "C" fn step_finished_callback(_env: *mut c_void, _status: fmi2Status) {
    CALLBACK_CALLS.fetch_add(1, Ordering::SeqCst);
}
