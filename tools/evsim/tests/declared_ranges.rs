//! Every range a modelDescription.xml declares is the range the FMU enforces, through the C
//! ABI of the packaged FMUs, for every Real, Integer and Enumeration parameter and input:
//! - the nearest value outside a declared `min` or `max` (an enumeration: outside its items)
//!   is refused with fmi2Error, a message that names the variable and says "out of range"
//!   ("is not an item of" for an enumeration), and no change;
//! - the bound itself is accepted, or, where the FMU's rule is strict, refused with a message
//!   that states the strict rule. FMI's min and max are inclusive, so a rule "> 0" is declared
//!   as min = 0: the XML is the closure of what the FMU accepts, never narrower.
//!
//! Parameters and inputs are checked in initialization mode; inputs again after
//! initialization, where fmi2SetReal takes its per-step path. The declaration that writes the
//! XML is the one the runtime checks against (fmi-export); this proves they agree end to end,
//! read back by an independent parser.

mod common;

use common::{expect_error, fmu, Fmu, Value};
use fmi_import::md::{Causality, Kind, ScalarVariable, Value as Declared};
use fmi_import::Instance;

/// One end of a declared range: the bound, the nearest value beyond it, and the strict rule
/// the FMU's message gives when it refuses the bound itself.
struct End {
    bound: Value,
    beyond: Value,
    /// As written in the XML.
    text: String,
    strict: &'static str,
    /// What the refusal of `beyond` says.
    refusal: &'static str,
}

/// The float next to finite `x`, above (`up`) or below (f64::next_up needs Rust 1.86; the
/// workspace declares 1.81).
fn adjacent(x: f64, up: bool) -> f64 {
    if x == 0.0 {
        let tiny = f64::from_bits(1);
        return if up { tiny } else { -tiny };
    }
    let bits = x.to_bits();
    f64::from_bits(if (x > 0.0) == up { bits + 1 } else { bits - 1 })
}

/// The declared ends of `v`'s range (none for Booleans and Strings).
fn ends(f: &Fmu, v: &ScalarVariable) -> Vec<End> {
    // Each end as (bound, the value beyond it, the bound as the XML and the messages write it).
    let (lo, hi, refusal) = match v.kind {
        Kind::Real => {
            let end = |t: &Declared, up: bool| {
                let x = t
                    .as_f64()
                    .unwrap_or_else(|| panic!("{}: bound {t:?}", v.name));
                (Value::Real(x), Value::Real(adjacent(x, up)), t.to_string())
            };
            let lo = v.min.as_ref().map(|t| end(t, false));
            (lo, v.max.as_ref().map(|t| end(t, true)), "out of range")
        }
        Kind::Integer | Kind::Enumeration => {
            // An enumeration's range is its items (values 1..n) unless the XML narrows it.
            let items = (v.kind == Kind::Enumeration).then(|| {
                let ty = v
                    .declared_type
                    .as_deref()
                    .unwrap_or_else(|| panic!("{}: an Enumeration without a declaredType", v.name));
                let n =
                    f.md.enumeration_items(ty)
                        .map_or(0, <[fmi_import::md::Item]>::len);
                assert!(n > 0, "{}: enumeration type {ty} has no items", v.name);
                n as i32
            });
            let end = |x: i32, up: bool| {
                let beyond = if up { x + 1 } else { x - 1 };
                (Value::Integer(x), Value::Integer(beyond), x.to_string())
            };
            let parsed = |t: &Option<Declared>| t.as_ref().and_then(Declared::as_i32);
            let lo = parsed(&v.min).or(items.map(|_| 1)).map(|x| end(x, false));
            let hi = parsed(&v.max).or(items).map(|x| end(x, true));
            let refusal = if items.is_some() {
                "is not an item of"
            } else {
                "out of range"
            };
            (lo, hi, refusal)
        }
        Kind::Boolean | Kind::String => (None, None, ""),
    };
    [(lo, ">"), (hi, "<")]
        .into_iter()
        .filter_map(|(end, strict)| {
            end.map(|(bound, beyond, text)| End {
                bound,
                beyond,
                text,
                strict,
                refusal,
            })
        })
        .collect()
}

/// Checks both ends of `v` on `inst`; returns how many ends it checked.
fn check_variable(f: &Fmu, inst: &Instance, v: &ScalarVariable, phase: &str) -> usize {
    let name = v.name.as_str();
    let ends = ends(f, v);
    if ends.is_empty() {
        return 0;
    }
    let before = f.value(inst, name);
    for end in &ends {
        let what = format!("{} {}: {} = {:?}", f.id, phase, v.name, end.beyond);
        let refused = f.try_set(inst, name, end.beyond);
        assert!(
            refused.is_err(),
            "{what}: beyond the declared bound {}, and accepted",
            end.text
        );
        let message = expect_error(refused, &[&v.name, end.refusal]);
        assert!(
            f.value(inst, name).bits() == before.bits(),
            "{what}: refused, but the value changed ({message})"
        );
        match f.try_set(inst, name, end.bound) {
            // Not read back: an input at its bound may be one the outputs cannot be computed
            // for (a battery load of 100 kA), which fmi2GetReal then reports.
            Ok(_) => {
                f.try_set(inst, name, before).unwrap_or_else(|e| {
                    panic!("{} {phase}: restoring {} = {before:?}: {e}", f.id, v.name)
                });
            }
            Err(e) => {
                let rule = format!("{} {}", end.strict, end.text);
                assert!(
                    e.messages
                        .iter()
                        .any(|m| m.contains(&v.name) && m.contains(&rule)),
                    "{} {phase}: the declared bound {} = {} is refused, and no message states \
                     the strict rule '{rule}' that would explain it: {e}",
                    f.id,
                    v.name,
                    end.text
                );
                assert!(
                    f.value(inst, name).bits() == before.bits(),
                    "{} {phase}: {}",
                    f.id,
                    v.name
                );
            }
        }
    }
    ends.len()
}

#[test]
fn declared_ranges_are_the_enforced_ranges() {
    for id in fmi_fuzz::FMU_IDS {
        let f = fmu(id);
        let settable =
            |v: &&ScalarVariable| matches!(v.causality, Causality::Parameter | Causality::Input);
        let inst = f.instantiate("ranges");
        inst.setup_experiment(0.0, None)
            .unwrap_or_else(|e| panic!("{e}"));
        inst.enter_initialization_mode()
            .unwrap_or_else(|e| panic!("{e}"));
        let mut checked = 0;
        for v in f.md.variables.iter().filter(settable) {
            checked += check_variable(f, &inst, v, "initialization mode");
        }
        // Every FMU declares ranges (physical parameters are positive, fractions lie in
        // [0, 1]); none found would mean the parser or the XML lost them.
        assert!(checked >= 4, "{id}: only {checked} declared bounds");
        inst.exit_initialization_mode()
            .unwrap_or_else(|e| panic!("{id}: the start values after the checks: {e}"));
        for v in
            f.md.variables
                .iter()
                .filter(|v| v.causality == Causality::Input)
        {
            check_variable(f, &inst, v, "step complete");
        }
        // The checks left a working instance.
        inst.do_step(0.0, 0.1)
            .unwrap_or_else(|e| panic!("{id}: a step after the checks: {e}"));
    }
}
