//! Value access by value reference: the checks, the stale-output refresh and the per-step
//! fast paths of the Real and Boolean exchange.

use super::*;

impl<M: Model> Instance<M> {
    /// The table index of value reference `vr` if it names a variable of `base`.
    pub(super) fn lookup(&self, call: &str, base: Kind, vr: u32) -> Result<usize, Status> {
        let vars = M::variables();
        match vars.get(vr as usize) {
            Some(v) if v.base_type() == base => Ok(vr as usize),
            _ => Err(self.error(&format!(
                "{call}: {}",
                wrong_value_reference(vars, base, vr)
            ))),
        }
    }

    /// An input, a parameter or the state changed: every output is recomputed before it is read.
    pub(super) fn invalidate_outputs(&mut self) {
        self.outputs_stale = true;
        self.derived_stale = true;
    }

    /// Recomputes the `derived` outputs if they are stale (after the others).
    pub(super) fn refresh_derived(&mut self, call: &str) -> Result<(), Status> {
        self.refresh_outputs(call)?;
        if self.derived_stale {
            if let Err(msg) = self.s.model.update_derived_outputs() {
                return Err(self.error(&format!("{call}: cannot compute the outputs: {msg}")));
            }
            self.derived_stale = false;
        }
        Ok(())
    }

    pub(super) fn refresh_outputs(&mut self, call: &str) -> Result<(), Status> {
        if self.outputs_stale {
            if let Err(msg) = self.s.model.update_outputs() {
                return Err(self.error(&format!("{call}: cannot compute the outputs: {msg}")));
            }
            self.outputs_stale = false;
        }
        Ok(())
    }

    pub(super) fn prepare_get(&mut self, call: &str) -> Result<(), Status> {
        self.check(call, GET)?;
        if self.s.phase == Phase::InitializationMode {
            self.ensure_initialized(call)?;
        }
        self.refresh_outputs(call)
    }

    /// Reads values through `read`, one per value reference, after the common checks.
    pub(super) fn get_values<T>(
        &mut self,
        call: &str,
        base: Kind,
        vrs: &[u32],
        out: &mut [T],
        read: impl Fn(&Access<M>, &M) -> T,
    ) -> Status {
        if let Err(s) = self.prepare_get(call) {
            return s;
        }
        let vars = M::variables();
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let i = match self.lookup(call, base, *vr) {
                Ok(i) => i,
                Err(s) => return s,
            };
            if vars[i].derived && self.derived_stale {
                if let Err(s) = self.refresh_derived(call) {
                    return s;
                }
            }
            *slot = read(&vars[i].access, &self.s.model);
        }
        Status::Ok
    }

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        if self.get_real_fast(vrs, out) {
            return Status::Ok;
        }
        let status = self.get_values("fmi2GetReal", Kind::Real, vrs, out, |a, m| match a {
            Access::Real { get, .. } => get(m),
            _ => f64::NAN,
        });
        if status != Status::Ok {
            return status;
        }
        // No NaN or infinity ever leaves with fmi2OK: a master would carry it into every
        // other FMU. The models refuse what leads there; this catches what they miss.
        match vrs.iter().zip(out.iter()).find(|(_, v)| !v.is_finite()) {
            Some((&vr, &v)) => self.refuse_non_finite(vr, v),
            None => Status::Ok,
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn refuse_non_finite(&self, vr: u32, value: f64) -> Status {
        // A value reference is the variable's position in the table.
        let name = M::variables().get(vr as usize).map_or("?", |v| v.name);
        self.error(&format!(
            "fmi2GetReal: {name} (vr {vr}) evaluates to {value} with the present inputs, parameters and state: not a finite number, refused"
        ))
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_values("fmi2GetInteger", Kind::Integer, vrs, out, |a, m| match a {
            Access::Integer { get, .. } | Access::Enumeration { get, .. } => get(m),
            _ => 0,
        })
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Status {
        if self.get_fast(
            vrs,
            out,
            |i, vr| i.booleans.get(vr).copied().flatten(),
            |_| true,
        ) {
            return Status::Ok;
        }
        self.get_values("fmi2GetBoolean", Kind::Boolean, vrs, out, |a, m| match a {
            Access::Boolean { get, .. } => get(m),
            _ => false,
        })
    }

    /// The returned C strings stay valid until the next fmi2GetString on this instance.
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<&[CString], Status> {
        self.prepare_get("fmi2GetString")?;
        let vars = M::variables();
        let mut strings = Vec::with_capacity(vrs.len());
        for vr in vrs {
            let i = self.lookup("fmi2GetString", Kind::String, *vr)?;
            if let Access::String { get, .. } = &vars[i].access {
                let text = get(&self.s.model).replace('\0', " ");
                strings.push(CString::new(text).unwrap_or_default());
            }
        }
        self.returned = strings;
        Ok(&self.returned)
    }

    /// Validates every value first, then applies them all: a refused call changes nothing.
    pub(super) fn set_values<T: Copy>(
        &mut self,
        call: &str,
        base: Kind,
        vrs: &[u32],
        values: &[T],
        check: impl Fn(&Access<M>, &'static str, T) -> Result<(), String>,
        write: impl Fn(&Access<M>, &mut M, T),
    ) -> Status {
        if let Err(s) = self.check(call, SET) {
            return s;
        }
        let vars = M::variables();
        // Two passes, so that a refused value changes nothing: check all, then write all.
        // (The per-step sets of inputs take `set_real_fast` instead.)
        for (vr, value) in vrs.iter().zip(values) {
            let i = match self.lookup(call, base, *vr) {
                Ok(i) => i,
                Err(s) => return s,
            };
            let var = &vars[i];
            let phase_ok = match var.causality {
                Causality::Input => true,
                Causality::Parameter => self.s.phase != Phase::StepComplete,
                _ => false,
            };
            if !phase_ok {
                let why = match var.causality {
                    Causality::Parameter => format!(
                        "is a fixed parameter and can only be set before fmi2ExitInitializationMode (state is '{}')",
                        self.s.phase.describe()
                    ),
                    c => format!("is a variable of causality '{}' and cannot be set", c.as_str()),
                };
                return self.error(&format!("{call}: {} (vr {vr}) {why}", var.name));
            }
            if let Err(msg) = check(&var.access, var.name, *value) {
                return self.error(&format!("{call}: {msg}"));
            }
        }
        // Initialization reads the inputs as well as the parameters (the battery soaks at its
        // ambient temperature), so in initialization mode any change reruns it.
        let mut initialization_changed = self.s.phase == Phase::InitializationMode;
        for (vr, value) in vrs.iter().zip(values) {
            // Every reference was found in the first pass.
            let var = &vars[*vr as usize];
            write(&var.access, &mut self.s.model, *value);
            initialization_changed |= var.causality == Causality::Parameter;
        }
        if initialization_changed {
            self.s.needs_init = true;
        }
        self.invalidate_outputs();
        Status::Ok
    }

    /// The per-step read (after initialization, every reference known, no output update
    /// failing): straight from the slots that `slot` finds by value reference. Returns false,
    /// having changed nothing a retry would see, when the general path must decide and report
    /// (also for a value `accept` refuses).
    pub(super) fn get_fast<T>(
        &mut self,
        vrs: &[u32],
        out: &mut [T],
        slot: impl Fn(&Self, usize) -> Option<Read<M, T>>,
        accept: impl Fn(&T) -> bool,
    ) -> bool {
        if !matches!(
            self.s.phase,
            Phase::StepComplete | Phase::StepFailed | Phase::Terminated
        ) || vrs.iter().any(|&vr| slot(self, vr as usize).is_none())
        {
            return false;
        }
        if self.outputs_stale && self.s.model.update_outputs().is_err() {
            return false;
        }
        self.outputs_stale = false;
        for (&vr, value) in vrs.iter().zip(out.iter_mut()) {
            let Some(read) = slot(self, vr as usize) else {
                return false;
            };
            if read.derived && self.derived_stale {
                if self.s.model.update_derived_outputs().is_err() {
                    return false;
                }
                self.derived_stale = false;
            }
            *value = (read.get)(&self.s.model);
            if !accept(value) {
                return false;
            }
        }
        true
    }

    /// The per-step Real read: as `get_fast`, and a non-finite value sends the call to the
    /// general path, which refuses it by name.
    pub(super) fn get_real_fast(&mut self, vrs: &[u32], out: &mut [f64]) -> bool {
        self.get_fast(
            vrs,
            out,
            |i, vr| i.reals.get(vr).and_then(Option::as_ref).map(|r| r.read),
            |v| v.is_finite(),
        )
    }

    /// The per-step set (inputs only, every value in range): straight into the slots, all
    /// or nothing. Returns false, having changed nothing, when the general path must decide
    /// and report (a parameter, an unknown reference, a refused value or phase).
    pub(super) fn set_real_fast(&mut self, vrs: &[u32], values: &[f64]) -> bool {
        // In initialization mode an input reruns the initialization (set_values).
        if !SET.contains(self.s.phase) || self.s.phase == Phase::InitializationMode {
            return false;
        }
        let accepted = vrs.iter().zip(values).all(|(&vr, &v)| {
            self.reals
                .get(vr as usize)
                .and_then(Option::as_ref)
                .is_some_and(|r| r.set_input.is_some() && real_in_range(v, r.min, r.max))
        });
        if !accepted {
            return false;
        }
        for (&vr, &v) in vrs.iter().zip(values) {
            if let Some(set) = self.reals[vr as usize].as_ref().and_then(|r| r.set_input) {
                set(&mut self.s.model, v);
            }
        }
        self.invalidate_outputs();
        true
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        if self.set_real_fast(vrs, values) {
            return Status::Ok;
        }
        self.set_values(
            "fmi2SetReal",
            Kind::Real,
            vrs,
            values,
            |a, name, v| match a {
                Access::Real { min, max, unit, .. } => check_real_range(name, v, *min, *max, unit),
                _ => Ok(()),
            },
            |a, m, v| {
                if let Access::Real { set: Some(set), .. } = a {
                    set(m, v)
                }
            },
        )
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        self.set_values(
            "fmi2SetInteger",
            Kind::Integer,
            vrs,
            values,
            |a, name, v| match a {
                Access::Integer { min, max, .. } => check_integer_range(name, v, *min, *max),
                Access::Enumeration {
                    items, type_name, ..
                } => check_item(name, v, type_name, items),
                _ => Ok(()),
            },
            |a, m, v| match a {
                Access::Integer { set: Some(set), .. }
                | Access::Enumeration { set: Some(set), .. } => set(m, v),
                _ => {}
            },
        )
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Status {
        self.set_values(
            "fmi2SetBoolean",
            Kind::Boolean,
            vrs,
            values,
            |_, _, _| Ok(()),
            |a, m, v| {
                if let Access::Boolean { set: Some(set), .. } = a {
                    set(m, v)
                }
            },
        )
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Status {
        self.set_values(
            "fmi2SetString",
            Kind::String,
            vrs,
            values,
            |_, _, _| Ok(()),
            |a, m, v| {
                if let Access::String { set: Some(set), .. } = a {
                    set(m, v)
                }
            },
        )
    }
}
