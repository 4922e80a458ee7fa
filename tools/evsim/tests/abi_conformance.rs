//! The C-ABI checks every FMU must pass, as one loop over the packaged FMUs (the list is
//! `packaging::FMUS`), parametrized by a per-FMU table of valid changes and inputs, as
//! Reference-FMUs' one test loop over its models:
//! - the state machine: calls in the wrong state are refused with a message naming the state,
//!   and leave the state as it was;
//! - fmi2Reset, from initialization mode, step complete and terminated, restores every start
//!   value, and the instance then runs like a fresh one (no stop time left over either);
//! - two instances of one library are independent, side by side and on two threads;
//! - an FMU state, taken and restored, serialized and deserialized (into the same and into a
//!   fresh instance), gives a bitwise equal continuation;
//! - misuse: NaN and infinite inputs, unknown value references and NULL-like arguments are
//!   refused with fmi2Error and change nothing.
//!
//! What is specific to one FMU's physics (its closed forms, events, resources, refusals of
//! inconsistent parameters) stays in that FMU's `*_abi.rs`; the declared ranges are checked
//! for every FMU in declared_ranges.rs, and random call sequences by fmi-fuzz.

mod common;

use common::{assert_status, check_wrong_state_refusals, expect_error, fmu, Fmu, Value};
use fmi_import::md::{Causality, Kind};
use fmi_import::{Instance, OK};

/// What the generic checks need to know of one FMU.
struct Case {
    id: &'static str,
    /// A valid value for every parameter (the test fails when one is missing) and input.
    changes: &'static [(&'static str, Value)],
    /// The inputs held while the checks step an instance (valid in every step).
    inputs: &'static [(&'static str, Value)],
    /// Parameters that differ between the two instances of the independence check.
    other: &'static [(&'static str, Value)],
    /// Communication step and number of steps of a run.
    h: f64,
    steps: usize,
    /// Parameters the table may leave alone (strings, with a file name).
    unchanged: &'static [&'static str],
    /// Whether `changes` must cover every parameter (Battery's many cell and OCV coefficients
    /// are changed by a representative few, as its own test always did).
    every_parameter: bool,
}

const CASES: &[Case] = &[
    Case {
        id: "Battery",
        changes: &[
            ("N_p", Value::Integer(24)),
            ("N_s", Value::Integer(40)),
            ("soc_0", Value::Real(0.6)),
            ("cell.R_series", Value::Real(0.03)),
            ("cell.capacity", Value::Real(3.1 * 3600.0)),
            ("ocv.a0", Value::Real(3.7)),
            ("aux.P_LV", Value::Real(400.0)),
            ("aux.t_on", Value::Real(1.0)),
            ("cable.length", Value::Real(12.0)),
            ("stop_on_depletion", Value::Boolean(false)),
            ("solver.max_step", Value::Real(0.5)),
            ("i_load_1", Value::Real(150.0)),
            ("i_load_2", Value::Real(-20.0)),
        ],
        inputs: &[
            ("i_load_1", Value::Real(30.0)),
            ("i_load_2", Value::Real(20.0)),
        ],
        other: &[
            ("N_p", Value::Integer(24)),
            ("soc_0", Value::Real(0.8)),
            ("aux.P_LV", Value::Real(250.0)),
        ],
        h: 0.1,
        steps: 600,
        unchanged: &[],
        every_parameter: false,
    },
    Case {
        id: "Vehicle",
        changes: &[
            ("m", Value::Real(800.0)),
            ("f", Value::Real(1.3)),
            ("r", Value::Real(1.1)),
            ("h", Value::Real(0.5)),
            ("tyre.pressure", Value::Real(220e3)),
            ("rr.a", Value::Real(0.12)),
            ("rr.b", Value::Real(3e-4)),
            ("rr.c", Value::Real(9e-7)),
            ("rr.alpha", Value::Real(-0.3)),
            ("rr.beta", Value::Real(0.9)),
            ("rr.v_blend", Value::Real(0.2)),
            ("R_wheel", Value::Real(0.3)),
            ("rho_air", Value::Real(1.2)),
            ("C_d", Value::Real(0.3)),
            ("A_front", Value::Real(1.6)),
            ("v_wind", Value::Real(2.0)),
            ("v_0", Value::Real(12.0)),
            ("n_paths", Value::Integer(1)),
            ("dt.G_gearbox", Value::Real(2.0)),
            ("dt.G_diff", Value::Real(3.0)),
            ("dt.eta_clutch", Value::Real(0.99)),
            ("dt.eta_gearbox", Value::Real(0.97)),
            ("dt.eta_diff", Value::Real(0.98)),
            ("dt.eta_axle", Value::Real(0.99)),
            ("dt.J_gearbox", Value::Real(0.01)),
            ("dt.J_diff", Value::Real(0.02)),
            ("dt.J_axle", Value::Real(0.001)),
            ("dt.J_wheel", Value::Real(1.2)),
            ("dt.J_rotor", Value::Real(0.1)),
            ("solver.max_step", Value::Real(0.02)),
            ("road_load", Value::Integer(2)),
            ("coastdown.A", Value::Real(120.0)),
            ("coastdown.B", Value::Real(1.5)),
            ("coastdown.C", Value::Real(0.4)),
            ("coastdown.rho_ref", Value::Real(1.2)),
            ("T_motor_1", Value::Real(20.0)),
            ("T_motor_2", Value::Real(10.0)),
            ("T_brake", Value::Real(5.0)),
            ("grade", Value::Real(0.01)),
        ],
        inputs: &[
            ("T_motor_1", Value::Real(20.0)),
            ("T_motor_2", Value::Real(20.0)),
        ],
        other: &[
            ("m", Value::Real(900.0)),
            ("n_paths", Value::Integer(1)),
            ("C_d", Value::Real(0.4)),
        ],
        h: 0.1,
        steps: 600,
        unchanged: &[],
        every_parameter: true,
    },
    Case {
        id: "Driver",
        changes: &[
            ("procedure", Value::Integer(3)),
            ("extra_high", Value::Boolean(false)),
            ("css_speed", Value::Real(25.0)),
            ("css_m_duration", Value::Real(100.0)),
            ("css_energy_fraction", Value::Real(0.2)),
            ("repeat", Value::Boolean(true)),
            ("Kp", Value::Real(150.0)),
            ("Ki", Value::Real(50.0)),
            ("Kd", Value::Real(10.0)),
            ("T_f", Value::Real(0.02)),
            ("T_max", Value::Real(300.0)),
            ("T_gen_max", Value::Real(200.0)),
            ("soc_regen", Value::Real(0.9)),
            ("brake_gain", Value::Real(3.0)),
            ("break_off.tolerance", Value::Real(1.0)),
            ("break_off.duration", Value::Real(2.0)),
            ("stop_on", Value::Integer(3)),
            ("ramp.accel", Value::Real(0.8)),
            ("ramp.decel", Value::Real(0.7)),
            ("stop_on_finish", Value::Boolean(true)),
            ("solver.max_step", Value::Real(0.02)),
            ("mct.csc_speed", Value::Real(27.0)),
            ("v", Value::Real(4.0)),
            ("soc", Value::Real(0.5)),
            ("depleted", Value::Boolean(false)),
        ],
        inputs: &[
            ("v", Value::Real(3.0)),
            ("soc", Value::Real(0.8)),
            ("depleted", Value::Boolean(false)),
        ],
        other: &[("procedure", Value::Integer(3)), ("Kp", Value::Real(300.0))],
        h: 0.1,
        steps: 600,
        unchanged: &["cycle_file"],
        every_parameter: true,
    },
    Case {
        id: "MotorDrive",
        changes: &[
            ("pole_pairs", Value::Integer(8)),
            ("psi_f", Value::Real(0.12)),
            ("L_d", Value::Real(1e-4)),
            ("L_q", Value::Real(2e-4)),
            ("R_s", Value::Real(0.06)),
            ("B_m", Value::Real(0.01)),
            ("kp", Value::Real(60.0)),
            ("ki", Value::Real(800.0)),
            ("R_on", Value::Real(0.012)),
            ("P_sw", Value::Real(50.0)),
            ("sw.V_rated", Value::Real(300.0)),
            ("sw.I_rated", Value::Real(200.0)),
            ("sw.I_threshold", Value::Real(0.2)),
            ("cable.length", Value::Real(1.0)),
            ("cable.area", Value::Real(25e-6)),
            ("cable.resistivity", Value::Real(1.7e-8)),
            ("T_max", Value::Real(300.0)),
            ("voltage_limit", Value::Integer(2)),
            ("anti_windup", Value::Boolean(false)),
            ("sw.loss_in_regen", Value::Boolean(false)),
            ("w_rotor.extrapolate", Value::Boolean(false)),
            ("solver.max_step", Value::Real(0.02)),
            ("current_control", Value::Integer(2)),
            ("I_max", Value::Real(300.0)),
            ("P_max", Value::Real(20e3)),
            ("fw.voltage_reserve", Value::Real(0.1)),
            ("iron.P_ref", Value::Real(150.0)),
            ("iron.w_ref", Value::Real(80.0)),
            ("iron.eddy_share", Value::Real(0.3)),
            ("T_ref", Value::Real(120.0)),
            ("w_rotor", Value::Real(40.0)),
            ("v_dc", Value::Real(140.0)),
        ],
        inputs: &[
            ("T_ref", Value::Real(50.0)),
            ("w_rotor", Value::Real(100.0)),
            ("v_dc", Value::Real(150.0)),
        ],
        other: &[
            ("voltage_limit", Value::Integer(2)),
            ("R_s", Value::Real(0.08)),
            ("pole_pairs", Value::Integer(10)),
        ],
        h: 0.05,
        steps: 200,
        unchanged: &[],
        every_parameter: true,
    },
    Case {
        id: "Cabin",
        // A cold day with a heat pump and the pack heated, so that every output moves.
        changes: &[
            ("weather.T_amb", Value::Real(268.15)),
            ("weather.irradiance", Value::Real(300.0)),
            ("weather.elevation", Value::Real(200.0)),
            ("cabin.C", Value::Real(80e3)),
            ("cabin.length", Value::Real(4.5)),
            ("cabin.width", Value::Real(1.8)),
            ("cabin.h_shell", Value::Real(12.0)),
            ("cabin.h_stopped", Value::Real(200.0)),
            ("cabin.v_stopped", Value::Real(1.0)),
            ("cabin.glazing_area", Value::Real(2.0)),
            ("cabin.transmissivity", Value::Real(0.6)),
            ("cabin.occupants", Value::Integer(2)),
            ("cabin.occupant_heat", Value::Real(80.0)),
            ("hvac.mode", Value::Integer(2)),
            ("hvac.heater", Value::Integer(3)),
            ("hvac.T_set", Value::Real(294.15)),
            ("hvac.deadband", Value::Real(1.0)),
            ("hvac.Kp", Value::Real(800.0)),
            ("hvac.Ki", Value::Real(3.0)),
            ("hvac.Kd", Value::Real(8.0)),
            ("hvac.P_i_max", Value::Real(12e3)),
            ("hvac.P_thermal_max", Value::Real(12e3)),
            ("hvac.P_electric_max", Value::Real(6e3)),
            ("hvac.cop_fraction", Value::Real(0.2)),
            ("hvac.cop_dT_min", Value::Real(4.0)),
            ("hvac.heat_pump_T_min", Value::Real(258.15)),
            ("battery.heater", Value::Integer(2)),
            ("battery.cooling", Value::Boolean(false)),
            ("battery.T_set", Value::Real(288.15)),
            ("battery.deadband", Value::Real(10.0)),
            ("battery.Kp", Value::Real(900.0)),
            ("battery.Ki", Value::Real(1.2)),
            ("battery.Kd", Value::Real(8.0)),
            ("battery.P_i_max", Value::Real(12e3)),
            ("battery.P_thermal_max", Value::Real(12e3)),
            ("battery.P_electric_max", Value::Real(4e3)),
            ("solver.max_step", Value::Real(0.5)),
            ("v", Value::Real(10.0)),
            ("T_batt", Value::Real(270.0)),
            ("Q_battery", Value::Real(20.0)),
        ],
        inputs: &[
            ("v", Value::Real(15.0)),
            ("T_batt", Value::Real(270.0)),
            ("Q_battery", Value::Real(50.0)),
        ],
        other: &[
            ("weather.T_amb", Value::Real(263.15)),
            ("hvac.T_set", Value::Real(296.15)),
        ],
        h: 0.5,
        steps: 200,
        unchanged: &[],
        every_parameter: true,
    },
];

/// Every FMU of the package list, each with its table entry.
fn each(check: impl Fn(&Fmu, &Case)) {
    for id in fmi_fuzz::FMU_IDS {
        let case = CASES
            .iter()
            .find(|c| c.id == id)
            .unwrap_or_else(|| panic!("abi_conformance.rs has no table entry for {id}"));
        check(fmu(id), case);
    }
}

/// `n` steps from communication point `k0` with the case's inputs held: the bits of every
/// output after each step.
fn run(f: &Fmu, c: &Case, inst: &Instance, k0: usize, n: usize) -> Vec<Vec<u64>> {
    let outputs: Vec<&str> = f.names(Causality::Output, None);
    (k0..k0 + n)
        .map(|k| {
            for (name, v) in c.inputs {
                f.set(inst, name, *v);
            }
            assert_status(
                inst.do_step(k as f64 * c.h, c.h).unwrap(),
                OK,
                &format!("{}: fmi2DoStep {k}", f.id),
            );
            outputs.iter().map(|o| f.value(inst, o).bits()).collect()
        })
        .collect()
}

#[test]
fn calls_in_the_wrong_state_are_refused_and_leave_the_state() {
    each(|f, c| check_wrong_state_refusals(f, c.inputs));
}

#[test]
fn reset_restores_every_start_value() {
    each(|f, c| {
        let fresh_values = {
            let fresh = f.instantiate("fresh");
            fresh.enter_initialization_mode().unwrap();
            f.all_values(&fresh)
        };
        // Every parameter and input reads its modelDescription start value.
        for v in f.md.variables.iter() {
            if v.start.is_none() || v.kind == Kind::String {
                continue;
            }
            let (_, bits) = fresh_values.iter().find(|(n, _)| *n == v.name).unwrap();
            assert_eq!(
                *bits,
                f.start(&v.name).bits(),
                "{}: {} does not start at its start value {:?}",
                f.id,
                v.name,
                v.start
            );
        }
        for p in f.names(Causality::Parameter, None) {
            assert!(
                !c.every_parameter
                    || c.unchanged.contains(&p)
                    || c.changes.iter().any(|(n, _)| *n == p),
                "{}: the table changes no value of parameter {p}",
                f.id
            );
        }
        for case in ["initialization mode", "step complete", "terminated"] {
            let inst = f.instantiate("reset");
            inst.setup_experiment(0.0, Some(c.h * 50.0)).unwrap();
            for (n, v) in c.changes {
                f.set(&inst, n, *v);
            }
            inst.enter_initialization_mode().unwrap();
            if case != "initialization mode" {
                inst.exit_initialization_mode().unwrap();
                for j in 0..20 {
                    inst.do_step(j as f64 * c.h, c.h).unwrap();
                }
                if case == "terminated" {
                    assert_status(inst.terminate().unwrap(), OK, "fmi2Terminate");
                }
            }
            assert_ne!(
                f.all_values(&inst),
                fresh_values,
                "{}, {case}: the table changed nothing",
                f.id
            );
            assert_status(inst.reset().unwrap(), OK, "fmi2Reset");
            expect_error(inst.do_step(0.0, c.h), &["'instantiated'"]);
            inst.enter_initialization_mode().unwrap();
            for ((name, a), (_, b)) in f.all_values(&inst).iter().zip(&fresh_values) {
                assert_eq!(
                    a, b,
                    "{}, from {case}: {name} after fmi2Reset differs from a fresh instance",
                    f.id
                );
            }
            for s in f.names(Causality::Parameter, Some(Kind::String)) {
                assert_eq!(
                    inst.get_string(f.vr(s)).unwrap(),
                    f.var(s)
                        .start
                        .as_ref()
                        .and_then(|v| v.as_str())
                        .unwrap_or_default()
                        .to_string(),
                    "{}, from {case}: {s} after fmi2Reset",
                    f.id
                );
            }
            // It runs like a fresh one, past the stop time set before the reset.
            inst.exit_initialization_mode().unwrap();
            let fresh = f.start_instance("fresh", None, &[]);
            assert!(
                run(f, c, &inst, 0, 100) == run(f, c, &fresh, 0, 100),
                "{}, from {case}: the run after fmi2Reset differs from a fresh one",
                f.id
            );
        }
    });
}

#[test]
fn two_instances_are_independent() {
    each(|f, c| {
        let n = c.steps;
        let start = |name: &str, params: &[(&str, Value)]| f.start_instance(name, None, params);
        let (a, b) = (start("a", &[]), start("b", c.other));
        let (mut ta, mut tb) = (Vec::new(), Vec::new());
        for k in (0..n).step_by(100) {
            ta.extend(run(f, c, &a, k, 100));
            tb.extend(run(f, c, &b, k, 100));
        }
        // Start values the other instance set do not leak.
        for (name, v) in c.other {
            assert_eq!(f.value(&b, name), *v, "{}: b's {name}", f.id);
            assert_eq!(f.value(&a, name), f.start(name), "{}: a's {name}", f.id);
        }
        drop((a, b));
        let a_alone = run(f, c, &start("a", &[]), 0, n);
        let b_alone = run(f, c, &start("b", c.other), 0, n);
        assert!(ta == a_alone, "{}: a differs when b runs beside it", f.id);
        assert!(tb == b_alone, "{}: b differs when a runs beside it", f.id);
        assert!(ta != tb, "{}: different parameters, same results", f.id);
        std::thread::scope(|s| {
            let (a, b) = (start("a", &[]), start("b", c.other));
            let ja = s.spawn(move || run(f, c, &a, 0, n));
            let jb = s.spawn(move || run(f, c, &b, 0, n));
            assert!(ja.join().unwrap() == a_alone, "{}: a on a thread", f.id);
            assert!(jb.join().unwrap() == b_alone, "{}: b on a thread", f.id);
        });
    });
}

#[test]
fn fmu_state_round_trips_give_bitwise_equal_continuations() {
    each(|f, c| {
        let half = c.steps / 2;
        let inst = f.start_instance("state", None, &[]);
        run(f, c, &inst, 0, half);
        let state = inst.get_fmu_state().unwrap();
        let blob = inst.serialize_fmu_state(&state).unwrap();
        let first = run(f, c, &inst, half, half);
        assert_status(inst.set_fmu_state(&state).unwrap(), OK, "fmi2SetFMUstate");
        assert!(
            run(f, c, &inst, half, half) == first,
            "{}: after fmi2SetFMUstate",
            f.id
        );
        let restored = inst.deserialize_fmu_state(&blob).unwrap();
        assert_status(
            inst.set_fmu_state(&restored).unwrap(),
            OK,
            "set deserialized",
        );
        assert!(
            run(f, c, &inst, half, half) == first,
            "{}: after deserializing into the same instance",
            f.id
        );
        let other = f.start_instance("other", None, &[]);
        let into_other = other.deserialize_fmu_state(&blob).unwrap();
        assert_status(
            other.set_fmu_state(&into_other).unwrap(),
            OK,
            "set in another",
        );
        assert!(
            run(f, c, &other, half, half) == first,
            "{}: after deserializing into another instance",
            f.id
        );
        for s in [state, restored] {
            inst.free_fmu_state(s).unwrap();
        }
        other.free_fmu_state(into_other).unwrap();
    });
}

#[test]
fn nan_infinite_and_unknown_references_are_refused_and_change_nothing() {
    each(|f, c| {
        let inst = f.start_instance("misuse", None, &[]);
        run(f, c, &inst, 0, 1);
        let before = f.all_values(&inst);
        for input in f.names(Causality::Input, Some(Kind::Real)) {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                expect_error(
                    inst.set_real(&[f.vr(input)], &[bad]),
                    &["fmi2SetReal", input],
                );
            }
        }
        let unknown =
            f.md.variables
                .iter()
                .map(|v| v.value_reference)
                .max()
                .unwrap()
                + 1000;
        let mut out = [0.0];
        expect_error(inst.get_real(&[unknown], &mut out), &["fmi2GetReal"]);
        expect_error(inst.set_real(&[unknown], &[1.0]), &["fmi2SetReal"]);
        assert_eq!(
            f.all_values(&inst),
            before,
            "{}: a refusal changed a value",
            f.id
        );
        // The instance goes on: a refusal is not an error state.
        run(f, c, &inst, 1, 1);
    });
}

/// One simulated hour at 0.1 s with the table's inputs: every step returns fmi2OK and every
/// Real output stays finite (the timing of such an hour: examples/hour_cost.rs).
#[test]
fn one_simulated_hour_steps_cleanly_with_finite_outputs() {
    each(|f, c| {
        let inst = f.start_instance("hour", None, &[]);
        let in_vrs: Vec<(u32, Value)> = c.inputs.iter().map(|(n, v)| (f.vr(n), *v)).collect();
        let out_vrs = f.vrs(&f.names(Causality::Output, Some(Kind::Real)));
        let mut out = vec![0.0; out_vrs.len()];
        let h = 0.1;
        for k in 0..36_000 {
            for (vr, v) in &in_vrs {
                match v {
                    Value::Real(x) => inst.set_real(&[*vr], &[*x]),
                    Value::Integer(i) => inst.set_integer(&[*vr], &[*i]),
                    Value::Boolean(b) => inst.set_boolean(&[*vr], &[*b]),
                }
                .unwrap();
            }
            inst.do_step(k as f64 * h, h).unwrap();
            inst.get_real(&out_vrs, &mut out).unwrap();
            assert!(
                out.iter().all(|v| v.is_finite()),
                "{}: a non-finite output at t = {} s",
                f.id,
                k as f64 * h
            );
        }
    });
}
