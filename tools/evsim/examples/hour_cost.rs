//! The cost of one simulated hour at a 0.1 s communication step, per FMU, through the C ABI
//! of the packaged FMUs: each step sets representative inputs, steps and reads every output,
//! as a master does. A benchmark, not a test:
//!     cargo run --release -p evsim --example hour_cost
//! (the FMUs from $EVSIM_DIST, else built and packaged into target/test-dist). That an hour of
//! each FMU steps cleanly with finite outputs is a test: abi_conformance.rs.

use fmi_fuzz::Target;
use fmi_import::Instance;
use std::time::Instant;

/// A start value of the hour's instance.
#[derive(Clone, Copy)]
enum Value {
    Real(f64),
}

fn vr(t: &Target, name: &str) -> u32 {
    t.vars
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("{} has no variable {name}", t.id))
        .vr
}

/// Steps `id` for one simulated hour with `inputs(t)` and returns the wall time per hour.
fn hour(
    id: &str,
    start: &[(&str, Value)],
    inputs: &[&str],
    signal: fn(f64) -> Vec<f64>,
) -> std::time::Duration {
    let loaded =
        fmi_fuzz::dist::load(&packaging::dist::test_dist(), id).unwrap_or_else(|e| panic!("{e}"));
    let t = &loaded.target;
    let inst = Instance::instantiate(&t.lib, "hour", &t.guid, Some(&t.resource_uri), false, false)
        .unwrap_or_else(|e| panic!("{e}"));
    inst.setup_experiment(0.0, None).unwrap();
    for (name, Value::Real(v)) in start {
        inst.set_real(&[vr(t, name)], &[*v]).unwrap();
    }
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let in_vrs: Vec<u32> = inputs.iter().map(|n| vr(t, n)).collect();
    let out_vrs: Vec<u32> = t
        .vars
        .iter()
        .filter(|v| {
            v.causality == fmi_import::md::Causality::Output && v.base == fmi_fuzz::Base::Real
        })
        .map(|v| v.vr)
        .collect();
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

fn main() {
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
