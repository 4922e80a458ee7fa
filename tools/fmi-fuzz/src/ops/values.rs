//! fmi2Get*/fmi2Set* of every base type: declared, unknown and other types' references, NULL
//! arrays, NaN/inf/huge values, out-of-range values and strings; every value read back is the
//! value set.

use crate::oracle::*;
use crate::seq::{fmt_f, Seq};
use crate::target::{Base, Val, Var};
use fmi_import::{ERROR, FATAL, OK};
use fmi_sys::fmi2::*;
use std::ffi::{c_int, CStr, CString};

impl Seq<'_> {
    // ---- values ------------------------------------------------------------------------------

    /// Value references for a get or set of `base`: mostly declared ones, some unknown.
    pub(crate) fn pick_vrs(
        &mut self,
        base: Base,
        n: usize,
        settable_for: Option<Phase>,
    ) -> Vec<(u32, Option<usize>)> {
        let all = self.t.vars_of(base);
        let settable: Vec<usize> = match settable_for {
            Some(p) => all
                .iter()
                .copied()
                .filter(|&i| self.t.vars[i].settable_in(p))
                .collect(),
            None => Vec::new(),
        };
        let len = self.t.table_len[base.index()];
        (0..n)
            .map(|_| {
                if all.is_empty() || self.rng.chance(0.06) {
                    let vr = self.rng.pick(&[len, len + 1, len + 1000, u32::MAX]);
                    (vr, None)
                } else if !settable.is_empty() && self.rng.chance(0.8) {
                    let i = self.rng.pick(&settable);
                    (self.t.vars[i].vr, Some(i))
                } else {
                    let i = self.rng.pick(&all);
                    (self.t.vars[i].vr, Some(i))
                }
            })
            .collect()
    }

    pub(crate) fn op_get(&mut self, k: usize, base: Base) {
        let n = self.rng.pick(&[0, 1, 1, 2, 3, 5, 8]);
        let null_vr = n > 0 && self.rng.chance(0.05);
        let null_values = n > 0 && self.rng.chance(0.05);
        let null_at_zero = n == 0 && self.rng.chance(0.5);
        let picks = self.pick_vrs(base, n, None);
        let vrs: Vec<u32> = picks.iter().map(|p| p.0).collect();
        let inst = &self.insts[k];
        let c = inst.comp;
        let unknown_vr = picks.iter().any(|p| p.1.is_none());
        let want = if !inst.known() {
            Want::Any
        } else if null_vr || null_values || !inst.in_phase(MASK_GET_VALUES) || unknown_vr {
            Want::Error
        } else if self.strict(k) {
            Want::Ok
        } else {
            Want::OkOrError
        };
        let vr_ptr = if null_vr || null_at_zero {
            std::ptr::null()
        } else {
            vrs.as_ptr()
        };
        let api = &self.t.lib.api;
        let mut reals = vec![f64::from_bits(0x7ff4_dead_beef_0000); n];
        let mut ints = vec![0x5a5a_5a5a as c_int; n];
        let mut strs: Vec<fmi2String> = vec![std::ptr::null(); n];
        let (name, got) = match base {
            Base::Real => {
                let f = api.get_real;
                let out = if null_values || null_at_zero {
                    std::ptr::null_mut()
                } else {
                    reals.as_mut_ptr()
                };
                (
                    "fmi2GetReal",
                    self.call(7, "fmi2GetReal", || unsafe { f(c, vr_ptr, n, out) }),
                )
            }
            Base::Integer | Base::Boolean => {
                let out = if null_values || null_at_zero {
                    std::ptr::null_mut()
                } else {
                    ints.as_mut_ptr()
                };
                if base == Base::Integer {
                    let f = api.get_integer;
                    (
                        "fmi2GetInteger",
                        self.call(7, "fmi2GetInteger", || unsafe { f(c, vr_ptr, n, out) }),
                    )
                } else {
                    let f = api.get_boolean;
                    (
                        "fmi2GetBoolean",
                        self.call(7, "fmi2GetBoolean", || unsafe { f(c, vr_ptr, n, out) }),
                    )
                }
            }
            Base::String => {
                let f = api.get_string;
                let out = if null_values || null_at_zero {
                    std::ptr::null_mut()
                } else {
                    strs.as_mut_ptr()
                };
                (
                    "fmi2GetString",
                    self.call(7, "fmi2GetString", || unsafe { f(c, vr_ptr, n, out) }),
                )
            }
        };
        // Strings are valid until the next call into the instance: read them now.
        let texts: Vec<Option<String>> = strs
            .iter()
            .map(|&p| {
                (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
            })
            .collect();
        self.check(
            k,
            &format!(
                "{name}(vr {vrs:?}{}{})",
                if null_vr { ", vr NULL" } else { "" },
                if null_values { ", values NULL" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
        }
        if got == ERROR && base == Base::Real && self.refused_non_finite() {
            // The model let a non-finite output through to the runtime's last check: a
            // cause not refused up front (counted; the read itself was correct).
            self.note("a non-finite output refused by the runtime's check (fmi2GetReal Error)");
        }
        if got != OK || !self.insts[k].known() || n == 0 {
            return;
        }
        let strict = self.strict(k);
        for (j, (vr, idx)) in picks.iter().enumerate() {
            let Some(i) = *idx else { continue };
            let var = &self.t.vars[i];
            let got_val = match base {
                Base::Real => Val::R(reals[j]),
                Base::Integer => Val::I(ints[j]),
                Base::Boolean => {
                    if ints[j] != 0 && ints[j] != 1 {
                        self.fail(format!(
                            "fmi2GetBoolean of {} (vr {vr}) returned {}, not fmi2True/fmi2False",
                            var.name, ints[j]
                        ));
                    }
                    Val::B(ints[j] != 0)
                }
                Base::String => match &texts[j] {
                    Some(s) => Val::S(s.clone()),
                    None => self.fail(format!(
                        "fmi2GetString of {} (vr {vr}) returned OK with a NULL string",
                        var.name
                    )),
                },
            };
            if let Some(expected) = &self.insts[k].s.values[i] {
                if !expected.same(&got_val) {
                    self.fail(format!(
                        "{name} of {} (vr {vr}) returned {got_val:?}, expected {expected:?} (the value set or the start value)",
                        var.name
                    ));
                }
            }
            // A master propagates a NaN into every other FMU: an FMU must refuse the read
            // (fmi2Error) rather than hand out a non-finite number, in any state.
            if let Val::R(x) = got_val {
                if !x.is_finite() {
                    let after = if strict {
                        "with every input and parameter at its start value"
                    } else {
                        "after random inputs/parameters"
                    };
                    self.fail(format!(
                        "{name} of {} (vr {vr}) returned OK with the non-finite value {x} ({after})",
                        var.name
                    ));
                }
            }
        }
    }

    /// A random value for `var`, and whether the runtime must accept it (Some(true)), refuse it
    /// (Some(false)), or may do either (None: a value on a bound that may be exclusive).
    pub(crate) fn gen_value(&mut self, var: &Var, current: Option<&Val>) -> (Val, Option<bool>) {
        match var.base {
            Base::Real => {
                let start = match (current, &var.start) {
                    (Some(Val::R(v)), _) if self.rng.chance(0.5) => *v,
                    (_, Some(Val::R(v))) => *v,
                    _ => 0.0,
                };
                let v = match self.rng.below(11) {
                    0..=2 => start,
                    10 => {
                        let sign = if self.rng.chance(0.7) { 1.0 } else { -1.0 };
                        start + sign * 10f64.powf(self.rng.unit() * 4.0)
                    }
                    3..=4 => {
                        let f = 2f64.powf(self.rng.unit() * 2.0 - 1.0);
                        if start == 0.0 {
                            self.rng.unit() * 10.0 - 2.0
                        } else {
                            start * f
                        }
                    }
                    5 => match (var.min, var.max) {
                        (Some(lo), Some(hi)) => lo + (hi - lo) * self.rng.unit(),
                        (Some(lo), None) => lo + self.rng.unit() * 100.0,
                        _ => self.rng.unit() * 200.0 - 100.0,
                    },
                    6 => {
                        let bounds: Vec<f64> = [var.min, var.max].into_iter().flatten().collect();
                        if bounds.is_empty() {
                            -start - 1.0
                        } else {
                            let b = self.rng.pick(&bounds);
                            match self.rng.below(3) {
                                0 => b,
                                1 => b - 1e-3 * b.abs().max(1.0),
                                _ => b + 1e-3 * b.abs().max(1.0),
                            }
                        }
                    }
                    7 => self.rng.pick(&[
                        f64::NAN,
                        f64::INFINITY,
                        f64::NEG_INFINITY,
                        f64::from_bits(0x7ff0_0000_0000_0001),
                        -f64::NAN,
                    ]),
                    _ => self.rng.pick(&[
                        1e300,
                        -1e300,
                        f64::MAX,
                        -f64::MAX,
                        f64::MIN_POSITIVE,
                        5e-324,
                        -0.0,
                        1e30,
                        -1e30,
                        1e-30,
                    ]),
                };
                let verdict = if !v.is_finite()
                    || var.min.is_some_and(|lo| v < lo)
                    || var.max.is_some_and(|hi| v > hi)
                {
                    Some(false)
                } else if Some(v) == var.min || Some(v) == var.max {
                    None
                } else {
                    Some(true)
                };
                (Val::R(v), verdict)
            }
            Base::Integer => {
                if let Some(items) = var.enum_items {
                    let v = if self.rng.chance(0.7) && items > 0 {
                        1 + self.rng.below(items) as i32
                    } else {
                        self.rng
                            .pick(&[0, items as i32 + 1, -1, i32::MIN, i32::MAX])
                    };
                    return (Val::I(v), Some(v >= 1 && (v as usize) <= items));
                }
                let start = match (current, &var.start) {
                    (Some(Val::I(v)), _) if self.rng.chance(0.5) => *v,
                    (_, Some(Val::I(v))) => *v,
                    _ => 0,
                };
                let lo = var.min.map(|m| m as i32);
                let hi = var.max.map(|m| m as i32);
                let v = match self.rng.below(8) {
                    0..=2 => start,
                    3..=4 => lo.unwrap_or(0).saturating_add(self.rng.below(100) as i32),
                    5 => lo.map_or(-1, |l| l.saturating_sub(1)),
                    6 => hi.map_or(1000, |h| h.saturating_add(1)),
                    _ => self.rng.pick(&[i32::MIN, i32::MAX, 0, -1]),
                };
                let ok = lo.is_none_or(|l| v >= l) && hi.is_none_or(|h| v <= h);
                (Val::I(v), Some(ok))
            }
            Base::Boolean => (Val::B(self.rng.chance(0.5)), Some(true)),
            Base::String => {
                let s = match self.rng.below(7) {
                    0 => String::new(),
                    1 => "%s%n%s%n%x".to_string(),
                    2 => "nonexistent_cycle.csv".to_string(),
                    3 => "r\u{e9}sum\u{e9} \u{2206}".to_string(),
                    4 => "x".repeat(5000),
                    5 => "/".to_string(),
                    _ => match &var.start {
                        Some(Val::S(s)) => s.clone(),
                        _ => String::new(),
                    },
                };
                (Val::S(s), Some(true))
            }
        }
    }

    pub(crate) fn op_set(&mut self, k: usize, base: Base) {
        let n = self.rng.pick(&[0, 1, 1, 1, 2, 3]);
        let null_vr = n > 0 && self.rng.chance(0.04);
        let null_values = n > 0 && self.rng.chance(0.04);
        let null_element = base == Base::String && n > 0 && self.rng.chance(0.05);
        let null_at_zero = n == 0 && self.rng.chance(0.5);
        let phase = self.insts[k].s.phase;
        let picks = self.pick_vrs(base, n, Some(phase));
        let mut vals = Vec::with_capacity(n);
        // None: accepted; Some(false): refused; ambiguous otherwise.
        let mut verdict = Some(true);
        let mut merge = |v: Option<bool>| {
            verdict = match (verdict, v) {
                (Some(false), _) | (_, Some(false)) => Some(false),
                (None, _) | (_, None) => None,
                _ => Some(true),
            }
        };
        for &(_, idx) in &picks {
            match idx {
                None => {
                    merge(Some(false));
                    vals.push(match base {
                        Base::Real => Val::R(1.0),
                        Base::Integer => Val::I(1),
                        Base::Boolean => Val::B(true),
                        Base::String => Val::S(String::new()),
                    });
                }
                Some(i) => {
                    let var = self.t.vars[i].clone();
                    let current = self.insts[k].s.values[i].clone();
                    let (v, ok) = self.gen_value(&var, current.as_ref());
                    if !var.settable_in(phase) {
                        merge(Some(false));
                    } else {
                        merge(ok);
                    }
                    vals.push(v);
                }
            }
        }
        if null_vr || null_values || null_element {
            merge(Some(false));
        }
        let inst = &self.insts[k];
        let want = if !inst.known() {
            Want::Any
        } else if null_vr || null_values || null_element || !inst.in_phase(MASK_SET_VALUES) {
            Want::Error
        } else {
            match verdict {
                Some(true) => Want::Ok,
                Some(false) => Want::Error,
                None => Want::OkOrError,
            }
        };
        let c = inst.comp;
        let vrs: Vec<u32> = picks.iter().map(|p| p.0).collect();
        let vr_ptr = if null_vr || null_at_zero {
            std::ptr::null()
        } else {
            vrs.as_ptr()
        };
        let api = &self.t.lib.api;
        let got = match base {
            Base::Real => {
                let raw: Vec<f64> = vals
                    .iter()
                    .map(|v| if let Val::R(x) = v { *x } else { 0.0 })
                    .collect();
                let p = if null_values || null_at_zero {
                    std::ptr::null()
                } else {
                    raw.as_ptr()
                };
                let f = api.set_real;
                self.call(8, "fmi2SetReal", || unsafe { f(c, vr_ptr, n, p) })
            }
            Base::Integer | Base::Boolean => {
                let raw: Vec<c_int> = vals
                    .iter()
                    .map(|v| match v {
                        Val::I(x) => *x,
                        // fmi2True is 1, but any non-zero value is true.
                        Val::B(true) => self.rng.pick(&[1, 1, 2, -1]),
                        Val::B(false) => 0,
                        _ => 0,
                    })
                    .collect();
                let p = if null_values || null_at_zero {
                    std::ptr::null()
                } else {
                    raw.as_ptr()
                };
                if base == Base::Integer {
                    let f = api.set_integer;
                    self.call(8, "fmi2SetInteger", || unsafe { f(c, vr_ptr, n, p) })
                } else {
                    let f = api.set_boolean;
                    self.call(8, "fmi2SetBoolean", || unsafe { f(c, vr_ptr, n, p) })
                }
            }
            Base::String => {
                let owned: Vec<CString> = vals
                    .iter()
                    .map(|v| match v {
                        Val::S(s) => CString::new(s.clone()).expect("no NUL"),
                        _ => CString::default(),
                    })
                    .collect();
                let mut ptrs: Vec<fmi2String> = owned.iter().map(|s| s.as_ptr()).collect();
                if null_element {
                    let j = self.rng.below(n);
                    ptrs[j] = std::ptr::null();
                }
                let p = if null_values || null_at_zero {
                    std::ptr::null()
                } else {
                    ptrs.as_ptr()
                };
                let f = api.set_string;
                let got = self.call(8, "fmi2SetString", || unsafe { f(c, vr_ptr, n, p) });
                // The FMU copied the strings: overwrite ours before anything reads them back.
                drop(owned);
                got
            }
        };
        let shown: Vec<String> = vals
            .iter()
            .map(|v| match v {
                Val::R(x) => fmt_f(*x),
                Val::S(s) if s.len() > 20 => format!("{:?}...", &s[..10]),
                v => format!("{v:?}"),
            })
            .collect();
        let name = [
            "fmi2SetReal",
            "fmi2SetInteger",
            "fmi2SetBoolean",
            "fmi2SetString",
        ][base.index()];
        self.check(
            k,
            &format!(
                "{name}(vr {vrs:?} = {shown:?}{}{}{})",
                if null_vr { ", vr NULL" } else { "" },
                if null_values { ", values NULL" } else { "" },
                if null_element { ", a NULL string" } else { "" }
            ),
            got,
            want,
        );
        let inst = &mut self.insts[k];
        if got == FATAL {
            inst.s.phase = P::Fatal;
        }
        if got == OK && inst.known() {
            for ((_, idx), v) in picks.iter().zip(vals) {
                if let Some(i) = *idx {
                    inst.s.values[i] = Some(v);
                }
            }
        }
    }
}
