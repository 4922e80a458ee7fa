//! The cost of one simulated hour at a 0.1 s communication step, per FMU, through the C ABI
//! of the packaged FMUs: each step sets representative inputs, steps and reads every output,
//! as a master does. Printed with `--nocapture` (the figures of the issue notes); the test
//! asserts that every step succeeds and the outputs stay finite.

mod common;

use common::{fmu, Causality, Value};
use std::time::Instant;

/// Steps `id` for one simulated hour with `inputs(t)` and returns the wall time per hour.
fn hour(
    id: &str,
    start: &[(&str, Value)],
    inputs: &[&str],
    signal: fn(f64) -> Vec<f64>,
) -> std::time::Duration {
    let f = fmu(id);
    let inst = f.start_instance("hour", None, start);
    let in_vrs = f.vrs(inputs);
    let out_names = f.names(Causality::Output, Some(evsim::md::Kind::Real));
    let out_vrs = f.vrs(&out_names);
    let mut out = vec![0.0; out_vrs.len()];
    let (h, steps) = (0.1, 36_000usize);
    let t0 = Instant::now();
    for k in 0..steps {
        let t = k as f64 * h;
        inst.set_real(&in_vrs, &signal(t)).unwrap();
        inst.do_step(t, h).unwrap();
        inst.get_real(&out_vrs, &mut out).unwrap();
    }
    let elapsed = t0.elapsed();
    assert!(
        out.iter().all(|v| v.is_finite()),
        "{id}: non-finite outputs after an hour"
    );
    elapsed
}

#[test]
fn one_simulated_hour_per_fmu() {
    let battery = hour("Battery", &[], &["i_load_1", "i_load_2"], |t| {
        let i = 30.0 + 25.0 * (0.02 * t).sin();
        vec![i, i]
    });
    let motor = hour("MotorDrive", &[], &["T_ref", "w_rotor", "v_dc"], |t| {
        vec![
            150.0 * (0.05 * t).sin(),
            60.0 + 40.0 * (0.01 * t).sin(),
            165.0,
        ]
    });
    let vehicle = hour(
        "Vehicle",
        &[("v_0", Value::Real(10.0))],
        &["T_motor_1", "T_motor_2"],
        |t| {
            let torque = 60.0 * (0.05 * t).sin();
            vec![torque, torque]
        },
    );
    let driver = hour("Driver", &[], &["v", "soc"], |t| {
        vec![(8.0 + 6.0 * (0.03 * t).sin()).max(0.0), 0.8]
    });
    for (id, d) in [
        ("Battery", battery),
        ("MotorDrive", motor),
        ("Vehicle", vehicle),
        ("Driver", driver),
    ] {
        println!(
            "{id:>10}: one simulated hour at 0.1 s (36,000 x SetReal + DoStep + GetReal of all outputs): {:.1} ms ({:.2} us/step)",
            d.as_secs_f64() * 1e3,
            d.as_secs_f64() * 1e6 / 36_000.0
        );
    }
}
