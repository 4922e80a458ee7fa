//! The callbacks given to fmi2Instantiate besides the importer's logger
//! (`fmi_import::LOGGER`): memory and stepFinished functions that count their calls (the
//! FMUs must never call them).

use fmi_sys::fmi2::*;
use std::ffi::c_void;
use std::sync::atomic::{AtomicU64, Ordering};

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
