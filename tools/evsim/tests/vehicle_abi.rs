//! Vehicle.fmu through the C ABI of the packaged archive (dist/Vehicle.fmu): life cycle,
//! independent instances, wrong-state calls, refusals with their log lines, reset, FMU states,
//! the closed-form coast-down with drag only, and the energy balance over a scripted
//! torque/brake profile.

mod common;

use common::*;
use fmi_import::md::Kind;
use fmi_import::{Instance, ERROR, OK};
use std::ffi::CString;

fn vehicle() -> &'static Fmu {
    fmu("Vehicle")
}

/// The inputs of the scripted profile at time t: (T_motor_1, T_motor_2, T_brake, grade).
/// Drive away, cruise, climb, regenerate, brake hard to a stop, hold on a slope, drive off.
fn profile_at(t: f64) -> [f64; 4] {
    let phase = t % 120.0;
    let wiggle = 15.0 * (0.7 * t).sin();
    match phase {
        p if p < 20.0 => [180.0 + wiggle, 170.0 - wiggle, 0.0, 0.0],
        p if p < 40.0 => [40.0 + wiggle, 45.0, 0.0, 0.01],
        p if p < 55.0 => [120.0, 110.0 + wiggle, 0.0, 0.04],
        p if p < 70.0 => [-90.0 + wiggle, -80.0, 0.0, -0.02],
        p if p < 85.0 => [0.0, 0.0, 900.0 + 10.0 * wiggle, 0.0],
        p if p < 95.0 => [0.0, 0.0, 400.0, 0.03],
        _ => [60.0, 60.0 + wiggle, 0.0, -0.01],
    }
}

const INPUTS: [&str; 4] = ["T_motor_1", "T_motor_2", "T_brake", "grade"];

fn output_vrs() -> Vec<u32> {
    let f = vehicle();
    f.vrs(&f.names(Causality::Output, Some(Kind::Real)))
}

/// Steps `inst` from communication point k0 h over n steps of h with the profile; returns the
/// bits of every Real output after each step.
fn run_profile(inst: &Instance, k0: usize, h: f64, n: usize) -> Vec<Vec<u64>> {
    let f = vehicle();
    let out = output_vrs();
    let input_vrs = f.vrs(&INPUTS);
    let mut trace = Vec::with_capacity(n);
    for k in k0..k0 + n {
        let t = k as f64 * h;
        inst.set_real(&input_vrs, &profile_at(t))
            .unwrap_or_else(|e| panic!("{e}"));
        assert_status(
            inst.do_step(t, h).unwrap_or_else(|e| panic!("{e}")),
            OK,
            "fmi2DoStep",
        );
        trace.push(f.reals(inst, &out).iter().map(|v| v.to_bits()).collect());
    }
    trace
}

// ---- tests -------------------------------------------------------------------------------

#[test]
fn exports_and_guid() {
    let f = vehicle();
    // SAFETY: both return static NUL-terminated strings.
    let platform = unsafe { std::ffi::CStr::from_ptr((f.lib.api.get_types_platform)()) };
    let version = unsafe { std::ffi::CStr::from_ptr((f.lib.api.get_version)()) };
    assert_eq!(platform.to_str().unwrap(), "default");
    assert_eq!(version.to_str().unwrap(), "2.0");
    assert_eq!(f.md.guid, "{a0b6136d-49e4-4d8b-83ab-f8cd51b5ca0b}");
    for name in INPUTS {
        assert_eq!(f.var(name).causality, Causality::Input, "{name}");
    }
    for name in [
        "v",
        "s",
        "a",
        "w_motor_1",
        "w_motor_2",
        "F_rr",
        "F_aero",
        "F_grade",
        "F_zf",
        "F_zr",
        "E_rr",
        "E_aero",
        "E_grade",
        "E_brake",
        "E_drivetrain",
        "E_shaft",
        "E_kinetic",
    ] {
        assert_eq!(f.var(name).causality, Causality::Output, "{name}");
    }
    assert_eq!(f.var("m_eq").causality, Causality::CalculatedParameter);
}

#[test]
fn life_cycle() {
    let f = vehicle();
    let inst = f.instantiate("vehicle");
    assert_status(
        inst.setup_experiment(0.0, Some(30.0)).unwrap(),
        OK,
        "fmi2SetupExperiment",
    );
    assert_status(
        inst.enter_initialization_mode().unwrap(),
        OK,
        "fmi2EnterInitializationMode",
    );
    // m_eq from the start values: m + n_paths (G^2 (J_rotor + J_gearbox) + G_diff^2 J_diff +
    // J_axle + J_wheel) / R_wheel^2 (model.md section 3, G = 1 for the Mamba).
    let p = |n: &str| f.start_real(n);
    let g = p("dt.G_gearbox") * p("dt.G_diff");
    let j_path = g * g * (p("dt.J_rotor") + p("dt.J_gearbox"))
        + p("dt.G_diff").powi(2) * p("dt.J_diff")
        + p("dt.J_axle")
        + p("dt.J_wheel");
    let m_eq = p("m") + p("n_paths") * j_path / p("R_wheel").powi(2);
    let got = f.real(&inst, "m_eq");
    assert!(close(got, m_eq, 1e-12, 0.0), "m_eq {got} vs {m_eq}");
    assert!((685.0..686.0).contains(&got), "m_eq = {got} kg");
    f.set_real(&inst, "T_motor_1", 100.0);
    f.set_real(&inst, "T_motor_2", 100.0);
    assert_status(
        inst.exit_initialization_mode().unwrap(),
        OK,
        "fmi2ExitInitializationMode",
    );
    assert_eq!(f.real(&inst, "v"), 0.0);
    let mut t = 0.0;
    for _ in 0..300 {
        assert_status(inst.do_step(t, 0.1).unwrap(), OK, "fmi2DoStep");
        t += 0.1;
    }
    let v = f.real(&inst, "v");
    assert!(v > 5.0 && v < 40.0, "v after 30 s at 2 x 100 N m: {v}");
    assert!(
        close(f.real(&inst, "w_motor_1"), g * v / p("R_wheel"), 1e-14, 0.0),
        "w_motor_1 = G v / R_wheel"
    );
    assert_eq!(f.real(&inst, "w_motor_1"), f.real(&inst, "w_motor_2"));
    assert!(f.real(&inst, "s") > 0.0);
    // Normal loads sum to the weight on the level.
    let fz = f.real(&inst, "F_zf") + f.real(&inst, "F_zr");
    assert!(close(fz, p("m") * 9.81, 1e-12, 0.0), "F_zf + F_zr = {fz}");
    // The force outputs are computed on demand: after an input changes (and a read of the
    // cheap outputs in between) they follow it, and m_eq a closes the force balance.
    let forces = |inst: &Instance| {
        let names = ["a", "T_wheel", "F_rr", "F_aero", "F_grade", "F_brake"];
        let mut out = [0.0; 6];
        inst.get_real(&f.vrs(&names), &mut out).unwrap();
        out
    };
    let before = forces(&inst);
    f.set_real(&inst, "T_motor_1", -60.0);
    f.set_real(&inst, "T_motor_2", -60.0);
    assert_eq!(f.real(&inst, "v"), v, "the state did not move");
    let [a, t_wheel, f_rr, f_aero, f_grade, f_brake] = forces(&inst);
    assert!(
        a < 0.0 && before[0] > 0.0,
        "a {} -> {a} after the torque reversed",
        before[0]
    );
    let balance = t_wheel / p("R_wheel") - f_rr - f_aero - f_grade - f_brake;
    assert!(
        close(m_eq * a, balance, 1e-12, 1e-9),
        "m_eq a = {} vs {balance}",
        m_eq * a
    );
    expect_error(
        inst.do_step(t, 0.1),
        &["fmi2DoStep", "past the stop time 30"],
    );
    assert_status(inst.terminate().unwrap(), OK, "fmi2Terminate");
    assert_eq!(
        f.real(&inst, "v"),
        v,
        "outputs readable after fmi2Terminate"
    );
    assert!(
        inst.take_log().is_empty(),
        "nothing logged on a clean run with loggingOn = false"
    );
    drop(inst);
}

#[test]
fn out_of_range_parameters_are_refused_with_the_variable_value_and_range() {
    let f = vehicle();
    let inst = f.instantiate("bad");
    let vr = |n: &str| [f.vr(n)];
    for phase in ["instantiated", "initialization mode"] {
        let m = expect_error(
            inst.set_real(&vr("m"), &[0.0]),
            &["m = 0", "out of range", ">= 1 kg"],
        );
        assert!(m.contains("fmi2SetReal"), "{m}");
        expect_error(
            inst.set_real(&vr("dt.eta_axle"), &[1.5]),
            &["dt.eta_axle = 1.5", "out of range", "<= 1"],
        );
        expect_error(
            inst.set_real(&vr("dt.eta_axle"), &[0.0]),
            &["dt.eta_axle = 0", "out of range", ">= 0.01"],
        );
        expect_error(
            inst.set_integer(&vr("n_paths"), &[3]),
            &["n_paths = 3", "out of range", "1", "2"],
        );
        expect_error(
            inst.set_integer(&vr("n_paths"), &[0]),
            &["n_paths = 0", "out of range"],
        );
        expect_error(
            inst.set_real(&vr("R_wheel"), &[-1.0]),
            &["R_wheel = -1", "out of range", ">= 0.01 m"],
        );
        expect_error(
            inst.set_real(&vr("dt.J_wheel"), &[-1.0]),
            &["dt.J_wheel = -1", "out of range", ">= 0"],
        );
        expect_error(
            inst.set_real(&vr("C_d"), &[f64::NAN]),
            &["C_d = NaN", "finite"],
        );
        // Finite but implausible: a value in the wrong unit or an absurd magnitude would
        // otherwise run and silently give nonsense (a 1e300 m/s head wind: 0 km driven).
        expect_error(
            inst.set_real(&vr("v_wind"), &[1e300]),
            &["v_wind = 1e300 m/s", "<= 100 m/s"],
        );
        expect_error(
            inst.set_real(&vr("tyre.pressure"), &[2.5]),
            &["tyre.pressure = 2.5 Pa", ">= 10000 Pa"],
        );
        expect_error(
            inst.set_real(&vr("m"), &[657e3]),
            &["m = 657000 kg", "<= 100000 kg"],
        );
        // A refused call changes nothing, even the valid values before the bad one.
        expect_error(
            inst.set_real(&[f.vr("m"), f.vr("R_wheel")], &[700.0, -1.0]),
            &["R_wheel = -1"],
        );
        if phase == "instantiated" {
            inst.setup_experiment(0.0, None).unwrap();
            inst.enter_initialization_mode().unwrap();
        }
        assert_eq!(f.real(&inst, "m"), 657.0, "{phase}");
        assert_eq!(f.real(&inst, "dt.eta_axle"), 0.995, "{phase}");
        assert_eq!(f.integer(&inst, "n_paths"), 2, "{phase}");
        assert_eq!(f.real(&inst, "R_wheel"), 0.3172, "{phase}");
        assert_eq!(f.real(&inst, "dt.J_wheel"), 1.06, "{phase}");
    }
    assert_status(
        inst.exit_initialization_mode().unwrap(),
        OK,
        "exit after refusals",
    );
    assert!(
        inst.take_log().is_empty(),
        "a refusal logs once, in its own call"
    );
}

#[test]
fn nan_and_infinite_inputs_are_refused() {
    let f = vehicle();
    let inst = f.start_instance("nan", None, &[("v_0", Value::Real(10.0))]);
    f.set_real(&inst, "T_motor_1", 50.0);
    let vr = |n: &str| [f.vr(n)];
    expect_error(
        inst.set_real(&vr("T_motor_1"), &[f64::NAN]),
        &["fmi2SetReal", "T_motor_1 = NaN", "not a finite number"],
    );
    expect_error(
        inst.set_real(&vr("T_motor_2"), &[f64::INFINITY]),
        &["T_motor_2 = inf", "not a finite number"],
    );
    expect_error(
        inst.set_real(&vr("T_brake"), &[f64::NEG_INFINITY]),
        &["T_brake = -inf", "not a finite number"],
    );
    expect_error(
        inst.set_real(&vr("grade"), &[f64::NAN]),
        &["grade = NaN", "not a finite number"],
    );
    assert_eq!(f.real(&inst, "T_motor_1"), 50.0, "the held input is kept");
    assert_eq!(f.real(&inst, "T_motor_2"), 0.0);
    assert_eq!(f.real(&inst, "T_brake"), 0.0);
    assert_eq!(f.real(&inst, "grade"), 0.0);
    inst.do_step(0.0, 1.0).unwrap();
    for name in f.names(Causality::Output, Some(Kind::Real)) {
        assert!(f.real(&inst, name).is_finite(), "{name}");
    }
}

#[test]
fn fmu_state_get_set_and_serialization_give_bitwise_equal_continuations() {
    let f = vehicle();
    let inst = f.start_instance("state", None, &[("v_0", Value::Real(3.0))]);
    let h = 0.1;
    run_profile(&inst, 0, h, 500);
    let k1 = 500;
    let state = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&state).unwrap();
    assert_eq!(
        bytes,
        inst.serialize_fmu_state(&state).unwrap(),
        "serialization is deterministic"
    );
    // The continuation covers stops, brake hold and drive-off (t = 50 .. 140 s).
    let first = run_profile(&inst, k1, h, 900);
    assert_status(inst.set_fmu_state(&state).unwrap(), OK, "fmi2SetFMUstate");
    expect_error(
        inst.do_step(140.0, h),
        &["currentCommunicationPoint = 140", "ended at 50"],
    );
    let second = run_profile(&inst, k1, h, 900);
    assert!(
        first == second,
        "continuation after fmi2SetFMUstate differs"
    );

    // Deserialized into the same instance.
    let back = inst.deserialize_fmu_state(&bytes).unwrap();
    inst.set_fmu_state(&back).unwrap();
    assert!(
        run_profile(&inst, k1, h, 900) == first,
        "deserialized into the same instance"
    );

    // Into a fresh instance with other parameters: the state carries everything.
    let fresh = f.instantiate("fresh");
    f.set_real(&fresh, "m", 1200.0);
    let s = fresh.deserialize_fmu_state(&bytes).unwrap();
    assert_status(
        fresh.set_fmu_state(&s).unwrap(),
        OK,
        "fmi2SetFMUstate into a fresh instance",
    );
    assert_eq!(f.real(&fresh, "m"), 657.0);
    assert_eq!(f.real(&fresh, "v_0"), 3.0);
    assert!(
        run_profile(&fresh, k1, h, 900) == first,
        "deserialized into a fresh instance"
    );

    // Bad blobs are refused; the instance stays usable.
    let other = f.start_instance("other", None, &[]);
    expect_error(
        other.deserialize_fmu_state(&bytes[..bytes.len() - 1]),
        &["fmi2DeSerializeFMUstate", "truncated"],
    );
    let mut corrupted = bytes.clone();
    let mid = bytes.len() / 2;
    corrupted[mid] ^= 0x5a;
    expect_error(
        other.deserialize_fmu_state(&corrupted),
        &["fmi2DeSerializeFMUstate", "checksum"],
    );
    // A Battery state is not a Vehicle state.
    let battery = fmu("Battery");
    let b = battery.start_instance("battery", None, &[]);
    let b_state = b.get_fmu_state().unwrap();
    let b_bytes = b.serialize_fmu_state(&b_state).unwrap();
    expect_error(
        other.deserialize_fmu_state(&b_bytes),
        &["fmi2DeSerializeFMUstate", &battery.md.guid, &f.md.guid],
    );
    expect_error(
        other.set_fmu_state(&state),
        &["fmi2SetFMUstate", "not created by this instance"],
    );
    assert_status(other.do_step(0.0, h).unwrap(), OK, "usable after refusals");

    inst.free_fmu_state(state).unwrap();
    inst.free_fmu_state(back).unwrap();
    fresh.free_fmu_state(s).unwrap();
    b.free_fmu_state(b_state).unwrap();
}

/// Drag only (no rolling resistance, no torque, brake or grade): m_eq dv/dt = -k v^2 with
/// k = 0.5 rho C_d A_front, so v(t) = v0 / (1 + k v0 t / m_eq) and
/// s(t) = m_eq / k ln(1 + k v0 t / m_eq); the drag dissipates what the car loses in kinetic
/// energy.
#[test]
fn coast_down_with_drag_only_matches_the_closed_form() {
    let f = vehicle();
    let v0 = 30.0;
    let inst = f.instantiate("coast");
    inst.setup_experiment(0.0, Some(60.0)).unwrap();
    for (n, v) in [("rr.a", 0.0), ("rr.b", 0.0), ("rr.c", 0.0), ("v_0", v0)] {
        f.set_real(&inst, n, v);
    }
    inst.enter_initialization_mode().unwrap();
    let m_eq = f.real(&inst, "m_eq");
    inst.exit_initialization_mode().unwrap();
    let k = 0.5 * f.real(&inst, "rho_air") * f.real(&inst, "C_d") * f.real(&inst, "A_front");
    assert!(k > 0.0 && f.real(&inst, "v_wind") == 0.0);
    let e0 = 0.5 * m_eq * v0 * v0;
    assert!(close(f.real(&inst, "E_kinetic"), e0, 1e-14, 0.0));
    assert!(close(f.real(&inst, "F_aero"), k * v0 * v0, 1e-14, 0.0));
    let vrs = f.vrs(&["v", "s", "E_aero", "E_kinetic", "F_rr", "a"]);
    let mut worst = 0.0f64;
    for j in 0..600 {
        let t0 = j as f64 * 0.1;
        assert_status(inst.do_step(t0, 0.1).unwrap(), OK, "fmi2DoStep");
        let t = (j + 1) as f64 * 0.1;
        let y = f.reals(&inst, &vrs);
        let x = 1.0 + k * v0 * t / m_eq;
        let v_exact = v0 / x;
        let s_exact = m_eq / k * x.ln();
        let rel = (y[0] - v_exact).abs() / v_exact;
        worst = worst.max(rel);
        assert!(
            rel <= 1e-9,
            "v({t}) = {} vs closed form {v_exact} (rel {rel:.2e})",
            y[0]
        );
        assert!(
            close(y[1], s_exact, 1e-9, 0.0),
            "s({t}) = {} vs {s_exact}",
            y[1]
        );
        assert!(
            close(y[2], e0 - y[3], 1e-9, 0.0),
            "E_aero({t}) = {} vs E_kinetic(0) - E_kinetic = {}",
            y[2],
            e0 - y[3]
        );
        assert_eq!(y[4], 0.0, "no rolling resistance");
        assert!(
            close(y[5], -k * v_exact * v_exact / m_eq, 1e-8, 0.0),
            "a({t})"
        );
    }
    println!("coast-down: largest relative deviation of v from the closed form {worst:.2e}");
    for n in ["E_rr", "E_grade", "E_brake", "E_drivetrain", "E_shaft"] {
        assert_eq!(f.real(&inst, n), 0.0, "{n} in a drag-only coast-down");
    }
}

/// E_shaft = (E_kinetic - E_kinetic(0)) + E_rr + E_aero + E_grade + E_brake + E_drivetrain at
/// every communication point of the scripted profile (drive, regeneration, braking to a stop,
/// holding on a slope, driving off), for both path counts and a drivetrain with losses on
/// every element.
#[test]
fn energy_balance_closes_over_a_scripted_profile() {
    let f = vehicle();
    let names = [
        "E_shaft",
        "E_kinetic",
        "E_rr",
        "E_aero",
        "E_grade",
        "E_brake",
        "E_drivetrain",
    ];
    let vrs = f.vrs(&names);
    let cases: [(&str, Vec<(&str, Value)>); 3] = [
        ("Mamba", vec![("v_0", Value::Real(2.0))]),
        (
            "geared, one path, head wind",
            vec![
                ("n_paths", Value::Integer(1)),
                ("dt.G_gearbox", Value::Real(2.5)),
                ("dt.G_diff", Value::Real(3.0)),
                ("dt.eta_clutch", Value::Real(0.99)),
                ("dt.eta_gearbox", Value::Real(0.97)),
                ("dt.eta_diff", Value::Real(0.96)),
                ("dt.J_gearbox", Value::Real(0.01)),
                ("dt.J_diff", Value::Real(0.02)),
                ("dt.J_rotor", Value::Real(0.05)),
                ("v_wind", Value::Real(3.0)),
            ],
        ),
        ("from rest", vec![]),
    ];
    for (what, params) in cases {
        let inst = f.start_instance(what, None, &params);
        let e_kin0 = f.real(&inst, "E_kinetic");
        let mut worst = 0.0f64;
        let mut stops = 0;
        let mut moving = f.real(&inst, "v") > 0.0;
        let (h, n) = (0.1, 2400);
        let input_vrs = f.vrs(&INPUTS);
        for k in 0..n {
            let t = k as f64 * h;
            inst.set_real(&input_vrs, &profile_at(t)).unwrap();
            inst.do_step(t, h).unwrap_or_else(|e| panic!("{what}: {e}"));
            let e = f.reals(&inst, &vrs);
            let sum = (e[1] - e_kin0) + e[2] + e[3] + e[4] + e[5] + e[6];
            // Relative to the largest term, with a floor of 100 J: the first step of a drive-off
            // from rest runs RK4 through the rolling-resistance blend (0 -> full force within
            // rr.v_blend = 0.1 m/s), which leaves a truncation offset of 2.5e-5 J at
            // solver.max_step = 0.05 s (it falls as max_step^4: 1.2e-6 J at 0.025 s), i.e.
            // 3e-6 of the 8.6 J of the first 0.1 s.
            let scale = e.iter().map(|x| x.abs()).fold(100.0, f64::max);
            let rel = (e[0] - sum).abs() / scale;
            worst = worst.max(rel);
            assert!(
                rel <= 1e-6,
                "{what}, t = {}: E_shaft = {} but the sum of the terms is {sum} \
                 (rel {rel:.2e}); terms {e:?}",
                t + h,
                e[0]
            );
            let v = f.real(&inst, "v");
            assert!(v >= 0.0, "{what}: v = {v} < 0 at t = {}", t + h);
            if moving && v == 0.0 {
                stops += 1;
            }
            moving = v > 0.0;
        }
        assert!(stops >= 1, "{what}: the profile should stop the car");
        let e = f.reals(&inst, &vrs);
        assert!(e[5] > 0.0, "{what}: braking dissipated energy");
        assert!(e[2] > 0.0 && e[3] > 0.0, "{what}: E_rr and E_aero");
        println!(
            "{what}: largest relative energy-balance residual {worst:.2e} (tolerance 1e-6); \
             E_shaft {:.1} kJ, E_drivetrain {:.1} kJ, {stops} stop(s)",
            e[0] / 1e3,
            e[6] / 1e3
        );
    }
}

#[test]
fn instantiate_refusals_and_debug_logging() {
    let f = vehicle();
    let name = CString::new("vehicle").unwrap();
    let guid = CString::new(f.md.guid.clone()).unwrap();
    let cs = fmi_sys::fmi2::fmi2Type_fmi2CoSimulation;
    let (created, _) = raw_instantiate(&f.lib, Some(&name), cs, Some(&guid), None);
    assert!(created, "a NULL resource location is fine for the vehicle");
    let battery_guid = CString::new(fmu("Battery").md.guid.clone()).unwrap();
    let (created, log) = raw_instantiate(&f.lib, Some(&name), cs, Some(&battery_guid), None);
    assert!(!created, "another FMU's GUID is refused");
    find_log(&log, ERROR, &["fmi2Instantiate", "GUID", &f.md.guid]);

    let inst = f.instantiate_with("dbg", true);
    inst.setup_experiment(0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.do_step(0.0, 0.1).unwrap();
    find_log(&inst.take_log(), OK, &["fmi2DoStep(t = 0, h = 0.1)"]);
}
