//! MotorDrive.fmu through the C ABI of the packaged archive (dist/MotorDrive.fmu): life cycle
//! with the MTPA steady state, independent instances (the Mamba runs two), wrong-state calls,
//! refusals with their log lines, reset, FMU states, and the drive's energy balance.

mod common;

use common::*;
use fmi_import::md::Kind;
use fmi_import::{Instance, OK, WARNING};

fn drive() -> &'static Fmu {
    fmu("MotorDrive")
}

const INPUTS: [&str; 3] = ["T_ref", "w_rotor", "v_dc"];

/// (T_ref, w_rotor, v_dc) of the scripted profile at t: drive, coast, regenerate, high speed
/// against the bus, a sagging bus.
fn profile_at(t: f64) -> [f64; 3] {
    let phase = t % 20.0;
    let w = 20.0 + 15.0 * (0.3 * t).sin() + 4.0 * t.min(20.0);
    let v_dc = 150.0 - 8.0 * (0.2 * t).sin();
    match phase {
        p if p < 4.0 => [150.0 + 30.0 * (2.0 * t).sin(), w, v_dc],
        p if p < 7.0 => [0.0, w, v_dc],
        p if p < 11.0 => [-120.0 + 20.0 * t.cos(), w, v_dc],
        p if p < 15.0 => [400.0, w, v_dc - 20.0],
        _ => [60.0, 0.5 * w, v_dc],
    }
}

fn output_vrs() -> Vec<u32> {
    let f = drive();
    f.vrs(&f.names(Causality::Output, Some(Kind::Real)))
}

fn run_profile(inst: &Instance, k0: usize, h: f64, n: usize) -> Vec<Vec<u64>> {
    let f = drive();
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
fn exports_and_interface() {
    let f = drive();
    // SAFETY: both return static NUL-terminated strings.
    let platform = unsafe { std::ffi::CStr::from_ptr((f.lib.api.get_types_platform)()) };
    let version = unsafe { std::ffi::CStr::from_ptr((f.lib.api.get_version)()) };
    assert_eq!(platform.to_str().unwrap(), "default");
    assert_eq!(version.to_str().unwrap(), "2.0");
    for name in INPUTS {
        assert_eq!(f.var(name).causality, Causality::Input, "{name}");
    }
    for name in [
        "T_shaft",
        "i_dc",
        "P_dc",
        "i_d",
        "i_q",
        "v_d",
        "v_q",
        "E_dc",
        "E_shaft",
        "E_loss_copper",
        "E_loss_friction",
        "E_loss_conduction",
        "E_loss_switching",
        "E_loss_cable",
    ] {
        assert_eq!(f.var(name).causality, Causality::Output, "{name}");
    }
    for name in [
        "pole_pairs",
        "psi_f",
        "L_d",
        "L_q",
        "I_max",
        "P_max",
        "fw.voltage_reserve",
        "iron.P_ref",
        "iron.w_ref",
        "iron.eddy_share",
        "R_s",
        "B_m",
        "kp",
        "ki",
        "R_on",
        "P_sw",
        "sw.V_rated",
        "sw.I_rated",
        "cable.length",
        "cable.area",
        "cable.resistivity",
        "T_max",
        "voltage_limit",
        "anti_windup",
    ] {
        assert_eq!(f.var(name).causality, Causality::Parameter, "{name}");
    }
    let vl = f.var("voltage_limit").declared_type.clone().unwrap();
    assert_eq!(f.md.enumeration_names(&vl).unwrap(), ["seed", "svpwm"]);
}

/// Life cycle; a constant request settles to the MTPA point i_d = 0,
/// i_q = T_ref / (1.5 N psi_f), T_shaft = T_ref - B_m w.
#[test]
fn life_cycle_settles_to_mtpa() {
    let f = drive();
    let inst = f.instantiate("motor");
    assert_status(
        inst.setup_experiment(0.0, Some(3.0)).unwrap(),
        OK,
        "fmi2SetupExperiment",
    );
    assert_status(
        inst.enter_initialization_mode().unwrap(),
        OK,
        "fmi2EnterInitializationMode",
    );
    let r_cable = f.start_real("cable.resistivity") * f.start_real("cable.length")
        / f.start_real("cable.area");
    assert!(close(
        f.real(&inst, "cable.resistance"),
        r_cable,
        1e-12,
        0.0
    ));
    let (t_ref, w, v_dc) = (100.0, 50.0, 150.0);
    for (n, v) in INPUTS.iter().zip([t_ref, w, v_dc]) {
        f.set_real(&inst, n, v);
    }
    assert_status(
        inst.exit_initialization_mode().unwrap(),
        OK,
        "fmi2ExitInitializationMode",
    );
    let mut t = 0.0;
    for _ in 0..30 {
        assert_status(inst.do_step(t, 0.1).unwrap(), OK, "fmi2DoStep");
        t += 0.1;
    }
    let n = f.start_real("pole_pairs");
    let psi = f.start_real("psi_f");
    let i_q = t_ref / (1.5 * n * psi);
    let got = f.real(&inst, "i_q");
    assert!(close(got, i_q, 1e-6, 0.0), "i_q {got} vs MTPA {i_q}");
    assert!(
        f.real(&inst, "i_d").abs() < 1e-6 * i_q,
        "i_d = {}",
        f.real(&inst, "i_d")
    );
    let t_shaft = f.real(&inst, "T_shaft");
    let want = t_ref - f.start_real("B_m") * w;
    assert!(
        close(t_shaft, want, 1e-6, 0.0),
        "T_shaft {t_shaft} vs {want}"
    );
    let p_dc = f.real(&inst, "P_dc");
    assert!(close(f.real(&inst, "i_dc"), p_dc / v_dc, 1e-12, 0.0));
    assert!(
        p_dc > t_shaft * w,
        "P_dc {p_dc} covers the shaft power and the losses"
    );
    expect_error(
        inst.do_step(t, 0.1),
        &["fmi2DoStep", "past the stop time 3"],
    );
    assert_status(inst.terminate().unwrap(), OK, "fmi2Terminate");
    assert_eq!(
        f.real(&inst, "T_shaft"),
        t_shaft,
        "outputs after fmi2Terminate"
    );
    assert!(
        inst.take_log().is_empty(),
        "nothing logged on a clean run with loggingOn = false"
    );
}

#[test]
fn out_of_range_parameters_are_refused_with_the_variable_value_and_range() {
    let f = drive();
    let inst = f.instantiate("bad");
    let vr = |n: &str| [f.vr(n)];
    for phase in ["instantiated", "initialization mode"] {
        let m = expect_error(
            inst.set_real(&vr("L_d"), &[0.0]),
            &["L_d = 0", "out of range", "> 0"],
        );
        assert!(m.contains("fmi2SetReal"), "{m}");
        expect_error(
            inst.set_real(&vr("R_s"), &[0.0]),
            &["R_s = 0", "out of range", "> 0"],
        );
        expect_error(
            inst.set_integer(&vr("pole_pairs"), &[0]),
            &["pole_pairs = 0", "out of range", "between 1 and 100"],
        );
        expect_error(
            inst.set_real(&vr("psi_f"), &[-1.0]),
            &["psi_f = -1", "out of range", ">= 0.0001"],
        );
        expect_error(
            inst.set_real(&vr("cable.length"), &[-1.0]),
            &["cable.length = -1", "out of range", ">= 0"],
        );
        expect_error(
            inst.set_integer(&vr("voltage_limit"), &[3]),
            &["voltage_limit = 3", "seed", "svpwm"],
        );
        expect_error(
            inst.set_real(&[f.vr("R_s"), f.vr("L_d")], &[0.1, 0.0]),
            &["L_d = 0"],
        );
        if phase == "instantiated" {
            inst.setup_experiment(0.0, None).unwrap();
            inst.enter_initialization_mode().unwrap();
        }
        assert_eq!(f.real(&inst, "L_d"), 87.5e-6, "{phase}");
        assert_eq!(f.real(&inst, "R_s"), 0.0544, "{phase}");
        assert_eq!(f.integer(&inst, "pole_pairs"), 12, "{phase}");
        assert_eq!(f.real(&inst, "psi_f"), 0.11367, "{phase}");
        assert_eq!(f.real(&inst, "cable.length"), 0.8, "{phase}");
    }
    assert_status(
        inst.exit_initialization_mode().unwrap(),
        OK,
        "exit after refusals",
    );
}

#[test]
fn nan_and_infinite_inputs_are_refused() {
    let f = drive();
    let inst = f.start_instance("nan", None, &[]);
    f.set_real(&inst, "T_ref", 80.0);
    f.set_real(&inst, "v_dc", 140.0);
    let vr = |n: &str| [f.vr(n)];
    expect_error(
        inst.set_real(&vr("T_ref"), &[f64::NAN]),
        &["fmi2SetReal", "T_ref = NaN", "not a finite number"],
    );
    expect_error(
        inst.set_real(&vr("w_rotor"), &[f64::INFINITY]),
        &["w_rotor = inf", "not a finite number"],
    );
    expect_error(
        inst.set_real(&vr("v_dc"), &[f64::NEG_INFINITY]),
        &["v_dc = -inf", "not a finite number"],
    );
    assert_eq!(f.real(&inst, "T_ref"), 80.0);
    assert_eq!(f.real(&inst, "w_rotor"), 0.0);
    assert_eq!(f.real(&inst, "v_dc"), 140.0);
    inst.do_step(0.0, 0.1).unwrap();
    for name in f.names(Causality::Output, Some(Kind::Real)) {
        assert!(f.real(&inst, name).is_finite(), "{name}");
    }
    // A negative bus voltage is a reversed connection, not an outage: refused, unchanged.
    expect_error(
        inst.set_real(&vr("v_dc"), &[-1.0]),
        &["fmi2SetReal", "v_dc = -1 V", "out of range"],
    );
    assert_eq!(f.real(&inst, "v_dc"), 140.0);
}

/// Without bus voltage (v_dc = 0, as masters that start every input at 0 send before the
/// first exchange) the drive rides through: no torque, no DC current, friction only on the
/// shaft, one warning per outage with fmi2Warning; once the voltage is back it drives to
/// the MTPA point as before. The energy balance closes throughout.
#[test]
fn no_bus_voltage_disables_the_inverter_and_the_drive_recovers() {
    let f = drive();
    let inst = f.instantiate_with("outage", true);
    inst.setup_experiment(0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let input_vrs = f.vrs(&INPUTS);
    let energies = f.vrs(&[
        "E_dc",
        "E_shaft",
        "E_magnetic",
        "E_loss_copper",
        "E_loss_friction",
        "E_loss_conduction",
        "E_loss_switching",
        "E_loss_cable",
    ]);
    let balance = |when: &str| {
        let e = f.reals(&inst, &energies);
        let sum: f64 = e[1..].iter().sum();
        let scale = e.iter().map(|x| x.abs()).fold(1.0, f64::max);
        assert!(
            (e[0] - sum).abs() <= 1e-12 * scale,
            "{when}: E_dc {} vs sum {sum} {e:?}",
            e[0]
        );
    };
    let b_m = f.start_real("B_m");
    let t_ref = 100.0;
    let i_q_mtpa = t_ref / (1.5 * f.start_real("pole_pairs") * f.start_real("psi_f"));
    let h = 0.1;
    let mut k = 0;
    let mut step = |inputs: [f64; 3], want: u32, what: &str| {
        inst.set_real(&input_vrs, &inputs).unwrap();
        let status = inst
            .do_step(k as f64 * h, h)
            .unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_status(status, want, what);
        k += 1;
    };
    let warnings = |lines: &[fmi_import::LogLine]| {
        lines
            .iter()
            .filter(|l| l.status == WARNING)
            .cloned()
            .collect::<Vec<_>>()
    };

    // The first exchange of such a master: every input 0 at t = 0.
    step([0.0, 0.0, 0.0], WARNING, "first step without bus voltage");
    let lines = inst.take_log();
    let line = find_log(
        &lines,
        WARNING,
        &["v_dc = 0 V at t = 0 s", "no bus voltage", "disabled"],
    );
    assert_eq!(line.category, "logStatusWarning");
    assert_eq!(warnings(&lines).len(), 1);
    // Still no voltage, now with a request and a turning rotor: no torque, no current.
    for k in 0..5 {
        step([t_ref, 40.0, 0.0], OK, &format!("outage step {k}"));
        for name in ["T_em", "i_dc", "P_dc", "i_d", "i_q", "v_d", "v_q", "E_dc"] {
            assert_eq!(f.real(&inst, name), 0.0, "{name} during the outage");
        }
        // The mean over the step, at the speed the drive integrated with (the first outage
        // step extrapolates the speed from 0 to 40 rad/s to the step's midpoint).
        let w_step = f.real(&inst, "w_rotor.step");
        assert_eq!(f.real(&inst, "T_shaft"), -b_m * w_step, "friction only");
        balance("outage");
    }
    assert!(
        warnings(&inst.take_log()).is_empty(),
        "one warning per outage"
    );
    let friction = f.real(&inst, "E_loss_friction");
    assert!(friction > 0.0 && f.real(&inst, "E_shaft") == -friction);

    // The bus is back: the drive reaches the MTPA point as it does from a cold start.
    for _ in 0..20 {
        step([t_ref, 50.0, 150.0], OK, "bus back");
        balance("bus back");
    }
    let lines = inst.take_log();
    find_log(&lines, OK, &["bus voltage back at t = 0.6", "drives again"]);
    assert!(warnings(&lines).is_empty());
    let i_q = f.real(&inst, "i_q");
    assert!(
        close(i_q, i_q_mtpa, 1e-6, 0.0),
        "i_q {i_q} vs MTPA {i_q_mtpa}"
    );
    assert!(close(
        f.real(&inst, "T_shaft"),
        t_ref - b_m * 50.0,
        1e-6,
        0.0
    ));
    assert!(f.real(&inst, "i_dc") > 0.0);
    let magnetic = f.real(&inst, "E_magnetic");
    assert!(magnetic > 0.0);

    // A second outage while driving: warned again; the stored energy goes into the losses.
    let losses = |inst: &Instance| {
        ["E_loss_copper", "E_loss_conduction", "E_loss_cable"]
            .map(|n| f.real(inst, n))
            .iter()
            .sum::<f64>()
    };
    let before = losses(&inst);
    let e_dc = f.real(&inst, "E_dc");
    step([t_ref, 50.0, 0.0], WARNING, "second outage");
    find_log(
        &inst.take_log(),
        WARNING,
        &["v_dc = 0 V at t = 2.6", "no bus voltage"],
    );
    assert_eq!(
        f.real(&inst, "E_dc"),
        e_dc,
        "no energy from a bus without voltage"
    );
    assert_eq!(f.real(&inst, "E_magnetic"), 0.0);
    let dissipated = losses(&inst) - before;
    assert!(
        close(dissipated, magnetic, 1e-12, 0.0),
        "stored {magnetic} J, dissipated {dissipated} J"
    );
    assert_eq!(f.real(&inst, "T_em"), 0.0);
    balance("second outage");
}

#[test]
fn fmu_state_get_set_and_serialization_give_bitwise_equal_continuations() {
    for voltage_limit in [1, 2] {
        let f = drive();
        let params = [("voltage_limit", Value::Integer(voltage_limit))];
        let inst = f.start_instance("state", None, &params);
        let h = 0.05;
        run_profile(&inst, 0, h, 150);
        let k1 = 150;
        let state = inst.get_fmu_state().unwrap();
        let bytes = inst.serialize_fmu_state(&state).unwrap();
        let first = run_profile(&inst, k1, h, 400);
        inst.set_fmu_state(&state).unwrap();
        let second = run_profile(&inst, k1, h, 400);
        assert!(
            first == second,
            "voltage_limit {voltage_limit}: continuation after fmi2SetFMUstate differs"
        );
        let back = inst.deserialize_fmu_state(&bytes).unwrap();
        inst.set_fmu_state(&back).unwrap();
        assert!(
            run_profile(&inst, k1, h, 400) == first,
            "voltage_limit {voltage_limit}: deserialized into the same instance"
        );
        let fresh = f.instantiate("fresh");
        let s = fresh.deserialize_fmu_state(&bytes).unwrap();
        fresh.set_fmu_state(&s).unwrap();
        assert_eq!(f.integer(&fresh, "voltage_limit"), voltage_limit);
        assert!(
            run_profile(&fresh, k1, h, 400) == first,
            "voltage_limit {voltage_limit}: deserialized into a fresh instance"
        );
        let mut corrupted = bytes.clone();
        corrupted[bytes.len() / 2] ^= 0x44;
        expect_error(inst.deserialize_fmu_state(&corrupted), &["checksum"]);
        inst.free_fmu_state(state).unwrap();
        inst.free_fmu_state(back).unwrap();
        fresh.free_fmu_state(s).unwrap();
    }
}

/// E_dc = E_shaft + E_magnetic + every loss, at every communication point of the profile.
#[test]
fn energy_balance_closes() {
    let f = drive();
    let names = [
        "E_dc",
        "E_shaft",
        "E_magnetic",
        "E_loss_copper",
        "E_loss_friction",
        "E_loss_conduction",
        "E_loss_switching",
        "E_loss_cable",
    ];
    let vrs = f.vrs(&names);
    for voltage_limit in [1, 2] {
        let inst = f.start_instance(
            "balance",
            None,
            &[("voltage_limit", Value::Integer(voltage_limit))],
        );
        let input_vrs = f.vrs(&INPUTS);
        let mut worst = 0.0f64;
        let h = 0.05;
        for k in 0..800 {
            let t = k as f64 * h;
            inst.set_real(&input_vrs, &profile_at(t)).unwrap();
            inst.do_step(t, h).unwrap_or_else(|e| panic!("{e}"));
            let e = f.reals(&inst, &vrs);
            let sum: f64 = e[1..].iter().sum();
            let scale = e.iter().map(|x| x.abs()).fold(1.0, f64::max);
            let rel = (e[0] - sum).abs() / scale;
            worst = worst.max(rel);
            assert!(
                rel <= 1e-9,
                "voltage_limit {voltage_limit}, t = {}: E_dc {} vs sum {sum} (rel {rel:.2e}) {e:?}",
                t + h,
                e[0]
            );
        }
        println!("voltage_limit {voltage_limit}: largest energy-balance residual {worst:.2e}");
    }
}
