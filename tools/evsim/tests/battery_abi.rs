//! Battery.fmu through the C ABI of the packaged archive (dist/Battery.fmu): life cycle, the
//! closed-form reference, independent instances, refusals with their log lines, reset, FMU
//! states, end of discharge, step arguments, and a timing print (`-- --nocapture`). One test
//! program (`--test battery_abi`, also under Wine); its modules below hold the topics, this
//! file what several of them use.

#[path = "battery_abi/closed_form.rs"]
mod closed_form;
mod common;
#[path = "battery_abi/discharge.rs"]
mod discharge;
#[path = "battery_abi/logging.rs"]
mod logging;
#[path = "battery_abi/refusals.rs"]
mod refusals;
#[path = "battery_abi/state.rs"]
mod state;

use common::*;
use fmi_import::md::Kind;
use fmi_import::{Instance, DISCARD, ERROR, OK};
use fmi_sys::fmi2::*;
use std::ffi::CString;
use std::time::Instant;

fn battery() -> &'static Fmu {
    fmu("Battery")
}

#[test]
fn exports_types_platform_and_version() {
    let f = battery();
    assert_eq!(fmi_import::FUNCTION_NAMES.len(), 34);
    // SAFETY: only symbol lookups, no calls.
    let raw = unsafe { libloading::Library::new(&f.so) }.unwrap();
    for name in fmi_import::FUNCTION_NAMES {
        let symbol = unsafe { raw.get::<*const ()>(format!("{name}\0").as_bytes()) };
        assert!(
            symbol.is_ok(),
            "{name} is not exported by {}",
            f.so.display()
        );
    }
    // SAFETY: both return static NUL-terminated strings.
    let platform = unsafe { std::ffi::CStr::from_ptr((f.lib.api.get_types_platform)()) };
    let version = unsafe { std::ffi::CStr::from_ptr((f.lib.api.get_version)()) };
    assert_eq!(platform.to_str().unwrap(), "default");
    assert_eq!(version.to_str().unwrap(), "2.0");
    assert_eq!(f.md.guid, "{a8e94e2f-e0d6-4d10-b536-3060ffb2d996}");
}

/// Inputs of the multi-step scenarios: a deterministic load profile.
fn load_at(t: f64) -> f64 {
    90.0 + 60.0 * (0.05 * t).sin() - 30.0 * (0.013 * t).cos()
}

fn output_vrs() -> Vec<u32> {
    let f = battery();
    f.vrs(&f.names(Causality::Output, Some(Kind::Real)))
}

/// Steps `inst` from communication point k0 h over n steps of h (t_k = k h, as FMPy computes
/// them) with the load profile; returns the bits of every Real output (and `depleted`) after
/// each step.
fn run_profile(inst: &Instance, k0: usize, h: f64, n: usize) -> Vec<Vec<u64>> {
    let f = battery();
    let vrs = output_vrs();
    let i1 = [f.vr("i_load_1"), f.vr("i_load_2")];
    let mut trace = Vec::with_capacity(n);
    for k in k0..k0 + n {
        let t = k as f64 * h;
        inst.set_real(&i1, &[load_at(t), 0.25 * load_at(t + 7.0)])
            .unwrap();
        assert_status(
            inst.do_step(t, h).unwrap_or_else(|e| panic!("{e}")),
            OK,
            "fmi2DoStep",
        );
        let mut row: Vec<u64> = f.reals(inst, &vrs).iter().map(|v| v.to_bits()).collect();
        row.push(u64::from(f.boolean(inst, "depleted")));
        trace.push(row);
    }
    trace
}

/// The end-of-discharge scenario: from soc_0 = 0.1 at 200 A the pack reaches N_s V_min within
/// a minute or so.
fn depletion_params(stop: bool) -> Vec<(&'static str, Value)> {
    vec![
        ("soc_0", Value::Real(0.1)),
        ("i_load_1", Value::Real(200.0)),
        ("stop_on_depletion", Value::Boolean(stop)),
    ]
}
