//! Regression tests of what the long fuzz run of issue 19 found, through the C ABI of the
//! packaged FMUs:
//! - every parameter reads back bit for bit as set (Battery's `cell.capacity` was kept in
//!   A h and converted back), for random-bit values across each declared range;
//! - no non-finite number reaches a master: with every Real parameter at each end of its
//!   declared range and the inputs at the ends of theirs, every read returns a finite value
//!   or is refused by the model with its cause, never by the runtime's last-resort check;
//! - the sequences the fuzzer found, replayed as the minimal calls that reproduce them;
//! - a forged FMU state (its checksum fixed) is refused by name when a number is not finite,
//!   a parameter is out of its declared range or a state breaks the model's invariants.

mod common;

use common::{fmu, Fmu, Value};
use fmi_import::md::{Causality, Kind, ScalarVariable};
use fmi_import::{Instance, ERROR};

/// The packaged FMUs (`packaging::FMUS`).
const FMUS: [&str; fmi_fuzz::FMU_IDS.len()] = fmi_fuzz::FMU_IDS;

/// The runtime's refusal of a non-finite value (tools/fmi-export/src/instance/access.rs): a cause
/// the model let through. Every message containing it fails these tests.
const GUARD: &str = "not a finite number, refused";

/// A deterministic generator (splitmix64), so that a failure names a reproducible value.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

/// Doubles in the order of their values as unsigned integers (negative ones flipped), so
/// that a uniform integer between two of them is a uniformly random bit pattern in between.
fn ordered(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | 1 << 63
    }
}

fn from_ordered(o: u64) -> f64 {
    f64::from_bits(if o >> 63 == 1 { o & !(1 << 63) } else { !o })
}

/// A Real parameter or input's declared range (unbounded ends as the largest doubles).
fn range(v: &ScalarVariable) -> (f64, f64) {
    (
        v.min_f64().unwrap_or(-f64::MAX),
        v.max_f64().unwrap_or(f64::MAX),
    )
}

fn reals(f: &Fmu, causality: Causality) -> Vec<&ScalarVariable> {
    f.md.variables
        .iter()
        .filter(|v| v.causality == causality && v.kind == Kind::Real)
        .collect()
}

/// Every Real the FMU declares, by value reference.
fn all_real_vrs(f: &Fmu) -> Vec<(u32, &str)> {
    f.md.variables
        .iter()
        .filter(|v| v.kind == Kind::Real)
        .map(|v| (v.value_reference, v.name.as_str()))
        .collect()
}

/// Random-bit values within `v`'s range, random mantissas near its start value, and the
/// awkward ones: both ends and their
/// neighbours inside, the smallest normal and subnormal doubles, -0.0, and the values the
/// fuzzer found.
fn awkward_values(v: &ScalarVariable, rng: &mut Rng, n: usize) -> Vec<f64> {
    let (lo, hi) = range(v);
    let (olo, ohi) = (ordered(lo), ordered(hi));
    let mut out: Vec<f64> = (0..n)
        .map(|_| from_ordered(olo + rng.next_u64() % (ohi - olo + 1)))
        .collect();
    // As many at the start value's magnitude (within a factor 4) with random mantissa bits,
    // where a model's arithmetic is exercised (15384.27767977267 was such a value).
    let start: f64 = v.start.as_ref().and_then(|t| t.as_f64()).unwrap_or(1.0);
    let start = if start == 0.0 { 1.0 } else { start };
    for _ in 0..n {
        let r = rng.next_u64();
        let exponent = ((start.to_bits() >> 52) & 0x7ff) as i64 + (r >> 60) as i64 % 5 - 2;
        let bits = (start.to_bits() & (1 << 63))
            | ((exponent.clamp(1, 0x7fe) as u64) << 52)
            | (r & ((1 << 52) - 1));
        out.push(f64::from_bits(bits));
    }
    let next_inside =
        |x: f64, up: bool| from_ordered(if up { ordered(x) + 1 } else { ordered(x) - 1 });
    out.extend([
        lo,
        hi,
        next_inside(lo, true),
        next_inside(hi, false),
        f64::MIN_POSITIVE,
        f64::from_bits(1),
        -0.0,
        0.0,
        1.0,
        15384.27767977267,
        2.2250738585072014e-308,
    ]);
    // What the FMU accepts: within the range, strict ends excluded (the runtime refuses them).
    out.retain(|x| x.is_finite() && *x >= lo && *x <= hi);
    out
}

/// MotorDrive's switching-loss ratings: both 0 (constant P_sw) or both >= 1.
const PARTNERS: &[(&str, &str)] = &[("sw.V_rated", "sw.I_rated"), ("sw.I_rated", "sw.V_rated")];

/// The parameter `name` read back bitwise equal to `want`, in the phase `phase` names.
fn expect_readback(f: &Fmu, inst: &Instance, name: &str, want: f64, phase: &str) {
    let got = f.real(inst, name);
    assert!(
        got.to_bits() == want.to_bits(),
        "{}: {name} set to {want:e} ({:#018x}) reads back as {got:e} ({:#018x}) {phase}",
        f.id,
        want.to_bits(),
        got.to_bits()
    );
}

/// Every Real parameter of every FMU, set to random-bit values across its declared range,
/// reads back bitwise as set: in initialization mode, after fmi2ExitInitializationMode and
/// after a step. (A value the model refuses together with the others, at initialization,
/// is skipped; at least 8 of each parameter's are compared.) The Integer parameters likewise.
#[test]
fn every_parameter_reads_back_bit_for_bit() {
    let mut rng = Rng(0x19_19_19);
    for id in FMUS {
        let f = fmu(id);
        let inst = f.instantiate("readback");
        let (mut checked, mut skipped) = (0, 0);
        for v in reals(f, Causality::Parameter) {
            let checked_before = checked;
            for x in awkward_values(v, &mut rng, 24) {
                inst.reset().unwrap_or_else(|e| panic!("{e}"));
                inst.setup_experiment(0.0, None)
                    .unwrap_or_else(|e| panic!("{e}"));
                // Parameters that are valid only in pairs get their partner first.
                for (name, partner) in PARTNERS {
                    if v.name == *name {
                        f.set_real(&inst, partner, 400.0);
                    }
                }
                if let Err(e) = f.try_set(&inst, &v.name, Value::Real(x)) {
                    // The XML's min and max are inclusive; the FMU's rule may be strict there.
                    let (lo, hi) = range(v);
                    assert!(
                        x == lo || x == hi,
                        "{id}: {} = {x:e} within its declared range refused: {e}",
                        v.name
                    );
                    continue;
                }
                inst.enter_initialization_mode()
                    .unwrap_or_else(|e| panic!("{e}"));
                let mut out = [0.0];
                if inst.get_real(&[v.value_reference], &mut out).is_err() {
                    // Initialization refused the combination (e.g. V_min above V_nom).
                    skipped += 1;
                    continue;
                }
                expect_readback(f, &inst, &v.name, x, "in initialization mode");
                inst.exit_initialization_mode()
                    .unwrap_or_else(|e| panic!("{e}"));
                expect_readback(f, &inst, &v.name, x, "after initialization");
                // (A step may end the run, and outputs that cannot be computed then refuse
                // every read: the values are compared where a read is answered.)
                let mut out = [0.0];
                if inst.do_step(0.0, 0.01).is_ok()
                    && inst.get_real(&[v.value_reference], &mut out).is_ok()
                {
                    expect_readback(f, &inst, &v.name, x, "after a step");
                }
                checked += 1;
            }
            // Random bits across a range up to f64::MAX often break the pack together with
            // the defaults; each parameter must still be compared for many values.
            assert!(
                checked - checked_before >= 8,
                "{id}: only {} values of {} were accepted at initialization",
                checked - checked_before,
                v.name
            );
        }
        for v in
            f.md.variables
                .iter()
                .filter(|v| v.causality == Causality::Parameter && v.kind == Kind::Integer)
        {
            let lo: i32 = v.min.as_ref().and_then(|b| b.as_i32()).unwrap_or(i32::MIN);
            let hi: i32 = v.max.as_ref().and_then(|b| b.as_i32()).unwrap_or(i32::MAX);
            for k in 0..16 {
                let span = (i64::from(hi) - i64::from(lo) + 1) as u64;
                let x = match k {
                    0 => lo,
                    1 => hi,
                    _ => (i64::from(lo) + (rng.next_u64() % span) as i64) as i32,
                };
                inst.reset().unwrap_or_else(|e| panic!("{e}"));
                f.set(&inst, &v.name, Value::Integer(x));
                inst.enter_initialization_mode()
                    .unwrap_or_else(|e| panic!("{e}"));
                let mut out = [0];
                if inst.get_integer(&[v.value_reference], &mut out).is_err() {
                    skipped += 1;
                    continue;
                }
                assert_eq!(out[0], x, "{id}: {} set to {x}", v.name);
                checked += 1;
            }
        }
        println!("{id}: {checked} parameter values read back bitwise ({skipped} refused together with the defaults at initialization)");
    }
}

/// Issue 19's findings, sequence 127261 and 130214 of seed 20261217, in two calls each.
#[test]
fn battery_capacity_reads_back_as_set() {
    let f = fmu("Battery");
    for x in [15384.27767977267, 2.2250738585072014e-308] {
        let inst = f.instantiate("capacity");
        f.set_real(&inst, "cell.capacity", x);
        inst.enter_initialization_mode().unwrap();
        // The subnormal capacity in A h is refused together (a cell of 6e-312 A h); the
        // value set must still read back exactly where reading is allowed.
        let mut out = [0.0];
        if inst.get_real(&[f.vr("cell.capacity")], &mut out).is_ok() {
            assert_eq!(out[0].to_bits(), x.to_bits(), "cell.capacity = {x:e}");
        }
        let state = inst.get_fmu_state().unwrap();
        let bytes = inst.serialize_fmu_state(&state).unwrap();
        let back = inst.deserialize_fmu_state(&bytes).unwrap();
        inst.set_fmu_state(&back).unwrap();
        inst.free_fmu_state(state).unwrap();
        inst.free_fmu_state(back).unwrap();
        if inst.get_real(&[f.vr("cell.capacity")], &mut out).is_ok() {
            assert_eq!(
                out[0].to_bits(),
                x.to_bits(),
                "cell.capacity = {x:e} restored"
            );
        }
    }
}

/// Reads every Real; an Error must be the model's refusal with its cause, not the runtime's
/// last check. Returns how many values were finite.
fn read_all(f: &Fmu, inst: &Instance, what: &str) -> usize {
    let mut finite = 0;
    for (vr, name) in all_real_vrs(f) {
        let mut out = [0.0];
        match inst.get_real(&[vr], &mut out) {
            Ok(_) => {
                assert!(
                    out[0].is_finite(),
                    "{} {what}: {name} read as {} with fmi2OK",
                    f.id,
                    out[0]
                );
                finite += 1;
            }
            Err(e) => {
                assert_eq!(e.status, ERROR, "{} {what}: reading {name}: {e}", f.id);
                assert!(
                    !e.messages.iter().any(|m| m.contains(GUARD)),
                    "{} {what}: {name} was non-finite and only the runtime's check caught it: {e}",
                    f.id
                );
            }
        }
    }
    finite
}

/// The inputs at the ends of their declared ranges, and at zero, in a few combinations.
fn input_cases(f: &Fmu) -> Vec<Vec<(u32, f64)>> {
    let inputs = reals(f, Causality::Input);
    let at = |pick: &dyn Fn(usize, f64, f64) -> f64| -> Vec<(u32, f64)> {
        inputs
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let (lo, hi) = range(v);
                let (lo, hi) = (lo.max(-1e300), hi.min(1e300));
                (v.value_reference, pick(k, lo, hi))
            })
            .collect()
    };
    vec![
        at(&|_, lo, _| lo),
        at(&|_, _, hi| hi),
        at(&|k, lo, hi| if k % 2 == 0 { lo } else { hi }),
        at(&|k, lo, hi| if k % 2 == 0 { hi } else { lo }),
        at(&|_, lo, hi| 0f64.clamp(lo, hi)),
        // A bus voltage or speed just above zero.
        at(&|_, lo, hi| f64::from_bits(1).clamp(lo, hi)),
    ]
}

/// Each Real parameter at each end of its declared range (the adjacent value inside a strict
/// end, the largest double at an open one), the others at their defaults; the inputs at the
/// ends of theirs. Every output read is finite or refused by the model with its cause, after
/// initialization and after steps (a step may fail: the model says why).
#[test]
fn no_non_finite_output_at_the_ends_of_the_declared_ranges() {
    for id in FMUS {
        let f = fmu(id);
        let inst = f.instantiate("ends");
        let mut finite = 0;
        let mut cases = 0;
        for v in reals(f, Causality::Parameter) {
            let (lo, hi) = range(v);
            let inside =
                |x: f64, up: bool| from_ordered(if up { ordered(x) + 1 } else { ordered(x) - 1 });
            for x in [lo, hi, inside(lo, true), inside(hi, false)] {
                for inputs in input_cases(f) {
                    inst.reset().unwrap();
                    inst.setup_experiment(0.0, None).unwrap();
                    if f.try_set(&inst, &v.name, Value::Real(x)).is_err() {
                        continue; // a strict end
                    }
                    for (vr, u) in &inputs {
                        inst.set_real(&[*vr], &[*u]).unwrap();
                    }
                    cases += 1;
                    let what = format!("{} = {x:e}, inputs {inputs:?}", v.name);
                    inst.enter_initialization_mode().unwrap();
                    if inst.exit_initialization_mode().is_err() {
                        continue; // refused together with the defaults, with a message
                    }
                    finite += read_all(f, &inst, &format!("{what}, initialized"));
                    let mut t = 0.0;
                    for h in [1e-3, 0.1, 1.0] {
                        if inst.do_step(t, h).is_err() {
                            break;
                        }
                        t += h;
                        finite += read_all(f, &inst, &format!("{what}, at t = {t}"));
                    }
                }
            }
        }
        println!("{id}: {cases} cases, {finite} finite values read");
        // Most cases initialize and step (a few are refused together with the defaults).
        assert!(
            finite > 10 * cases,
            "{id}: too few values read ({finite} in {cases} cases)"
        );
    }
}

/// The causes the 240 s fuzz run found (MotorDrive sequences 91890, 14398, 70971 and Vehicle
/// 95033 of seed 20261217), as the calls that reproduce them: each value that led to a NaN
/// or infinite output is now refused when set, and the same products at the new bounds stay
/// finite.
#[test]
fn the_fuzzers_non_finite_outputs_are_refused_up_front() {
    let md = fmu("MotorDrive");
    // psi_f = f64::MAX made 1.5 N psi_f infinite: T_em = inf * 0 = NaN (91890, 70971); B_m =
    // f64::MAX made T_shaft = -B_m w_rotor = -inf (14398).
    for (name, x) in [("psi_f", f64::MAX), ("B_m", f64::MAX)] {
        let inst = md.instantiate("cause");
        let e = md
            .try_set(&inst, name, Value::Real(x))
            .expect_err("a value past the declared maximum");
        assert!(
            e.messages
                .iter()
                .any(|m| m.contains(name) && m.contains("out of range")),
            "{name}: {e}"
        );
    }
    let inst = md.instantiate("bounds");
    md.set(&inst, "pole_pairs", Value::Integer(100));
    md.set_real(&inst, "psi_f", 10.0);
    md.set_real(&inst, "B_m", 100.0);
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    md.set_real(&inst, "T_ref", 1e5);
    md.set_real(&inst, "w_rotor", -1e5);
    inst.do_step(0.0, 0.1).unwrap();
    read_all(md, &inst, "at the new bounds");
    for name in ["T_em", "T_shaft", "P_dc", "i_dc"] {
        assert!(md.real(&inst, name).is_finite(), "{name}");
    }

    // i_dc = P_dc / v_dc at a bus voltage just above zero: refused by the model, by name. (A
    // Set acts in the next step, so the step with that voltage comes first; issue 23.)
    let inst = md.start_instance("tiny bus", None, &[]);
    md.set_real(&inst, "T_ref", 100.0);
    md.set_real(&inst, "w_rotor", 100.0);
    inst.do_step(0.0, 0.1).unwrap();
    md.set_real(&inst, "v_dc", f64::from_bits(1));
    inst.do_step(0.1, 0.1).unwrap();
    let mut out = [0.0];
    let e = inst
        .get_real(&[md.vr("i_dc")], &mut out)
        .expect_err("i_dc at v_dc = 5e-324 V");
    assert!(
        e.messages
            .iter()
            .any(|m| m.contains("i_dc = P_dc / v_dc overflows")),
        "{e}"
    );

    // Vehicle 95033: dt.eta_clutch = 5e-324 made T_wheel = G T / eta = -inf while
    // regenerating, and P_wheel = -inf * 0 = NaN.
    let ve = fmu("Vehicle");
    let inst = ve.instantiate("eta");
    let e = ve
        .try_set(&inst, "dt.eta_clutch", Value::Real(5e-324))
        .expect_err("an efficiency below the declared minimum");
    assert!(
        e.messages.iter().any(|m| m.contains("dt.eta_clutch")),
        "{e}"
    );
    for name in [
        "dt.eta_clutch",
        "dt.eta_gearbox",
        "dt.eta_diff",
        "dt.eta_axle",
    ] {
        ve.set_real(&inst, name, 0.01);
    }
    ve.set_real(&inst, "dt.G_gearbox", 100.0);
    ve.set_real(&inst, "dt.G_diff", 100.0);
    inst.enter_initialization_mode().unwrap();
    ve.set_real(&inst, "T_motor_1", -1e5);
    ve.set_real(&inst, "T_motor_2", -1e5);
    inst.exit_initialization_mode().unwrap();
    for name in ["T_wheel", "P_wheel"] {
        let x = ve.real(&inst, name);
        assert!(x.is_finite(), "{name} = {x}");
    }
}

// ---- forged FMU states ---------------------------------------------------------------------

/// `blob` with the one occurrence of `old`'s bytes in its payload replaced by `new`'s and the
/// checksum recomputed (the layout of tools/fmi-export/src/blob.rs): it passes every integrity
/// check, as a state edited by hand or assembled by a tool would.
fn forge(blob: &[u8], old: f64, new: f64) -> Vec<u8> {
    let needle = old.to_le_bytes();
    let at: Vec<usize> = (0..blob.len() - 8 - 8)
        .filter(|&i| blob[i..i + 8] == needle)
        .collect();
    assert_eq!(
        at.len(),
        1,
        "{old:e} occurs {} times in the state",
        at.len()
    );
    let mut out = blob.to_vec();
    out[at[0]..at[0] + 8].copy_from_slice(&new.to_le_bytes());
    let body = out.len() - 8;
    let sum = packaging::dist::fnv1a(&out[..body]);
    out[body..].copy_from_slice(&sum.to_le_bytes());
    out
}

/// The forged blob is refused with fmi2Error and a message containing `needles`.
fn expect_refused(f: &Fmu, inst: &Instance, bytes: &[u8], needles: &[&str]) {
    match inst.deserialize_fmu_state(bytes) {
        Ok(s) => {
            inst.free_fmu_state(s).unwrap();
            panic!("{}: a forged state ({needles:?}) was accepted", f.id)
        }
        Err(e) => {
            assert_eq!(e.status, ERROR, "{e}");
            assert!(
                e.messages
                    .iter()
                    .any(|m| m.contains("refused") && needles.iter().all(|n| m.contains(n))),
                "{}: expected a refusal naming {needles:?}: {e}",
                f.id
            );
        }
    }
}

/// A state forged field by field: a number made NaN or infinite, a parameter pushed out of
/// its declared range, a loss made negative, a latched flag without its time, the two forms
/// of the battery capacity made to disagree, each refused by name; the genuine state is
/// accepted and restores bitwise.
#[test]
fn a_forged_state_is_refused_by_name() {
    let f = fmu("Battery");
    // Distinctive values, so that each occurs once in the payload.
    let r_series = 0.001_234_567_890_123;
    let capacity = 51_840.123_456_789;
    let inst = f.start_instance(
        "forged",
        None,
        &[
            ("cell.R_series", Value::Real(r_series)),
            ("cell.capacity", Value::Real(capacity)),
            ("soc_0", Value::Real(0.912_345_678_9)),
        ],
    );
    f.set_real(&inst, "i_load_1", 80.0);
    let mut t = 0.0;
    for _ in 0..5 {
        inst.do_step(t, 0.1).unwrap();
        t += 0.1;
    }
    let state = inst.get_fmu_state().unwrap();
    let blob = inst.serialize_fmu_state(&state).unwrap();
    let before = f.all_values(&inst);

    expect_refused(
        f,
        &inst,
        &forge(&blob, r_series, f64::NAN),
        &["r_series", "not a finite number"],
    );
    expect_refused(
        f,
        &inst,
        &forge(&blob, r_series, f64::INFINITY),
        &["r_series", "inf"],
    );
    expect_refused(
        f,
        &inst,
        &forge(&blob, r_series, -1.0),
        &["cell.R_series", "out of range"],
    );
    expect_refused(
        f,
        &inst,
        &forge(&blob, 0.912_345_678_9, 1.5),
        &["soc_0", "out of range"],
    );
    expect_refused(
        f,
        &inst,
        &forge(&blob, capacity, capacity * 2.0),
        &["cell.capacity"],
    );
    let loss = f.real(&inst, "E_loss_internal");
    assert!(loss > 0.0);
    expect_refused(
        f,
        &inst,
        &forge(&blob, loss, -loss),
        &["E_loss_internal", "negative"],
    );
    let soc = f.real(&inst, "soc");
    expect_refused(
        f,
        &inst,
        &forge(&blob, soc, f64::NAN),
        &["model.s.soc", "not a finite number"],
    );

    // The genuine blob: accepted, and it restores every value bitwise.
    for _ in 0..3 {
        inst.do_step(t, 0.1).unwrap();
        t += 0.1;
    }
    let back = inst.deserialize_fmu_state(&blob).unwrap();
    inst.set_fmu_state(&back).unwrap();
    assert_eq!(f.all_values(&inst), before);
    for s in [state, back] {
        inst.free_fmu_state(s).unwrap();
    }

    // The runtime's own fields: the last successful time after the time. The snapshot holds time,
    // start_time and last_successful_time in this order, all 12.375 after SetupExperiment.
    let m = fmu("MotorDrive");
    let inst = m.instantiate("forged time");
    inst.setup_experiment(12.375, None).unwrap();
    let state = inst.get_fmu_state().unwrap();
    let blob = inst.serialize_fmu_state(&state).unwrap();
    let needle = 12.375f64.to_le_bytes();
    let at: Vec<usize> = (0..blob.len() - 16)
        .filter(|&i| blob[i..i + 8] == needle)
        .collect();
    assert_eq!(at.len(), 3, "time, start_time, last_successful_time");
    let mut forged = blob.clone();
    forged[at[0]..at[0] + 8].copy_from_slice(&0.0f64.to_le_bytes());
    let body = forged.len() - 8;
    let sum = packaging::dist::fnv1a(&forged[..body]);
    forged[body..].copy_from_slice(&sum.to_le_bytes());
    expect_refused(
        m,
        &inst,
        &forged,
        &["last_successful_time = 12.375 is after time = 0"],
    );
    inst.free_fmu_state(state).unwrap();
}
