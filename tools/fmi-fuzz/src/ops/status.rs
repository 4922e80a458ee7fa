//! fmi2Get*Status (the kinds that exist and those that do not) and the functions a
//! co-simulation FMU without those capabilities must refuse.

use crate::oracle::*;
use crate::seq::Seq;
use fmi_import::{FATAL, OK};
use fmi_sys::fmi2::*;
use std::ffi::c_int;

impl Seq<'_> {
    // ---- status functions --------------------------------------------------------------------

    pub(crate) fn real_status(&mut self, k: usize, kind: fmi2StatusKind) -> (u32, f64) {
        let c = self.insts[k].comp;
        let f = self.t.lib.api.get_real_status;
        let mut v = f64::NAN;
        let st = self.call(10, "fmi2GetRealStatus", || unsafe { f(c, kind, &mut v) });
        (st, v)
    }

    pub(crate) fn boolean_status(&mut self, k: usize, kind: fmi2StatusKind) -> (u32, c_int) {
        let c = self.insts[k].comp;
        let f = self.t.lib.api.get_boolean_status;
        let mut v: c_int = -7;
        let st = self.call(10, "fmi2GetBooleanStatus", || unsafe { f(c, kind, &mut v) });
        (st, v)
    }

    pub(crate) fn op_status(&mut self, k: usize) {
        let which = self.rng.below(5);
        let kind: fmi2StatusKind = self.rng.pick(&[0, 1, 2, 2, 3, 3, 4, 99, u32::MAX]);
        let null = self.rng.chance(0.08);
        let inst = &self.insts[k];
        let c = inst.comp;
        let defined = (which == 1 && kind == fmi2StatusKind_fmi2LastSuccessfulTime)
            || (which == 3 && kind == fmi2StatusKind_fmi2Terminated);
        let want = if !inst.known() {
            Want::Any
        } else if null || !inst.in_phase(MASK_GET_STATUS) {
            Want::Error
        } else if defined {
            Want::Ok
        } else {
            Want::Discard
        };
        let api = &self.t.lib.api;
        let mut status_out: fmi2Status = 77;
        let mut real_out = f64::NAN;
        let mut int_out: c_int = -7;
        let mut str_out: fmi2String = std::ptr::null();
        let (name, got) = match which {
            0 => {
                let f = api.get_status;
                let p = if null {
                    std::ptr::null_mut()
                } else {
                    &mut status_out as *mut _
                };
                (
                    "fmi2GetStatus",
                    self.call(10, "fmi2GetStatus", || unsafe { f(c, kind, p) }),
                )
            }
            1 => {
                let f = api.get_real_status;
                let p = if null {
                    std::ptr::null_mut()
                } else {
                    &mut real_out as *mut _
                };
                (
                    "fmi2GetRealStatus",
                    self.call(10, "fmi2GetRealStatus", || unsafe { f(c, kind, p) }),
                )
            }
            2 => {
                let f = api.get_integer_status;
                let p = if null {
                    std::ptr::null_mut()
                } else {
                    &mut int_out as *mut _
                };
                (
                    "fmi2GetIntegerStatus",
                    self.call(10, "fmi2GetIntegerStatus", || unsafe { f(c, kind, p) }),
                )
            }
            3 => {
                let f = api.get_boolean_status;
                let p = if null {
                    std::ptr::null_mut()
                } else {
                    &mut int_out as *mut _
                };
                (
                    "fmi2GetBooleanStatus",
                    self.call(10, "fmi2GetBooleanStatus", || unsafe { f(c, kind, p) }),
                )
            }
            _ => {
                let f = api.get_string_status;
                let p = if null {
                    std::ptr::null_mut()
                } else {
                    &mut str_out as *mut _
                };
                (
                    "fmi2GetStringStatus",
                    self.call(10, "fmi2GetStringStatus", || unsafe { f(c, kind, p) }),
                )
            }
        };
        self.check(
            k,
            &format!(
                "{name}(kind {kind}{})",
                if null { ", value NULL" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
        }
        if got == OK && self.insts[k].known() {
            let s = &self.insts[k].s;
            if which == 1 && real_out != s.last_ok {
                self.fail(format!(
                    "fmi2GetRealStatus(fmi2LastSuccessfulTime) = {real_out}, expected {}",
                    s.last_ok
                ));
            }
            if which == 3 && int_out != s.terminated as c_int {
                self.fail(format!(
                    "fmi2GetBooleanStatus(fmi2Terminated) = {int_out}, expected {}",
                    s.terminated as c_int
                ));
            }
        }
    }

    pub(crate) fn op_unsupported(&mut self, k: usize) {
        let c = self.insts[k].comp;
        let want = if self.insts[k].known() {
            Want::Error
        } else {
            Want::Any
        };
        let api = &self.t.lib.api;
        let which = self.rng.below(4);
        let vr = [0u32; 2];
        let mut out = [0.0f64; 2];
        let order = [1 as c_int; 2];
        let n = self.rng.pick(&[0usize, 2]);
        let (name, got) = match which {
            0 => {
                let f = api.get_directional_derivative;
                (
                    "fmi2GetDirectionalDerivative",
                    self.call(13, "fmi2GetDirectionalDerivative", || unsafe {
                        f(
                            c,
                            vr.as_ptr(),
                            n,
                            std::ptr::null(),
                            n,
                            out.as_ptr(),
                            out.as_mut_ptr(),
                        )
                    }),
                )
            }
            1 => {
                let f = api.set_real_input_derivatives;
                (
                    "fmi2SetRealInputDerivatives",
                    self.call(13, "fmi2SetRealInputDerivatives", || unsafe {
                        f(c, vr.as_ptr(), n, order.as_ptr(), out.as_ptr())
                    }),
                )
            }
            2 => {
                let f = api.get_real_output_derivatives;
                (
                    "fmi2GetRealOutputDerivatives",
                    self.call(13, "fmi2GetRealOutputDerivatives", || unsafe {
                        f(c, std::ptr::null(), n, order.as_ptr(), out.as_mut_ptr())
                    }),
                )
            }
            _ => {
                let f = api.cancel_step;
                (
                    "fmi2CancelStep",
                    self.call(13, "fmi2CancelStep", || unsafe { f(c) }),
                )
            }
        };
        self.check(k, name, got, want);
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
        }
    }
}
