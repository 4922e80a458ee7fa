//! FMI status codes, as the functions return them.

use fmi_sys::fmi2::*;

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
