//! fmi2SetDebugLogging: categories on and off, unknown categories, NULL arrays.

use crate::oracle::*;
use crate::seq::Seq;
use fmi_import::{FATAL, OK};
use fmi_sys::fmi2::*;
use std::ffi::{c_int, CString};

impl Seq<'_> {
    pub(crate) fn op_debug_logging(&mut self, k: usize) {
        let n = self.rng.pick(&[0, 0, 1, 1, 2, 3]);
        let null_array = n > 0 && self.rng.chance(0.05);
        let mut names: Vec<Option<&str>> = Vec::new();
        for _ in 0..n {
            names.push(match self.rng.below(12) {
                0 => Some("logFoo"),
                1 => Some(""),
                2 => Some("LOGALL"),
                3 => Some("%s%n"),
                4 if self.rng.chance(0.5) => None,
                // Switching logStatusError off is rare: refusals are then silent.
                5 if self.rng.chance(0.3) => Some("logStatusError"),
                _ => Some(self.rng.pick(&[
                    "logEvents",
                    "logStatusWarning",
                    "logStatusDiscard",
                    "logStatusFatal",
                    "logAll",
                    "logAll",
                ])),
            });
        }
        let on = self.rng.chance(0.6);
        let owned: Vec<Option<CString>> = names
            .iter()
            .map(|n| n.map(|s| CString::new(s).expect("no NUL")))
            .collect();
        let ptrs: Vec<fmi2String> = owned
            .iter()
            .map(|o| o.as_ref().map_or(std::ptr::null(), |s| s.as_ptr()))
            .collect();
        let any_null = names.iter().any(|n| n.is_none());
        let any_unknown = names.iter().flatten().any(|n| !CATEGORIES.contains(n));
        let inst = &self.insts[k];
        let want = if null_array || any_null || any_unknown {
            Want::Error
        } else {
            Want::Ok
        };
        let want = if inst.known() { want } else { Want::Any };
        let c = inst.comp;
        let f = self.t.lib.api.set_debug_logging;
        let p = if null_array || (n == 0 && self.rng.chance(0.5)) {
            std::ptr::null()
        } else {
            ptrs.as_ptr()
        };
        let got = self.call(11, "fmi2SetDebugLogging", || unsafe {
            f(c, on as c_int, n, p)
        });
        self.check(
            k,
            &format!(
                "fmi2SetDebugLogging(on {on}, {names:?}{})",
                if null_array { ", array NULL" } else { "" }
            ),
            got,
            want,
        );
        let inst = &mut self.insts[k];
        if got == FATAL {
            inst.s.phase = P::Fatal;
        }
        if got != OK {
            return;
        }
        if n == 0 {
            inst.logging_on = on;
            inst.disabled = 0;
            inst.enabled = 0;
            return;
        }
        let mut bits = 0u8;
        for name in names.iter().flatten() {
            if let Some(i) = CATEGORIES.iter().position(|c| c == name) {
                bits |= 1 << i;
            }
        }
        if on {
            inst.enabled |= bits;
            inst.disabled &= !bits;
        } else {
            inst.disabled |= bits;
            inst.enabled &= !bits;
        }
    }
}
