//! Vehicle physics against closed forms, hand-computed values and conservation.

use fmi_export::check_set;
use fmu_vehicle::physics::{AxleLoads, Inputs, LoadsCache, Params, State, StepOutcome, GRAVITY};
use fmu_vehicle::Vehicle;

/// Steps like the runtime: communication step `h` split into ceil(h / max_step) steps.
fn advance(p: &Params, st: &mut State, inputs: &Inputs, h: f64, comm_steps: usize) {
    let n = (h / p.max_step).ceil();
    for _ in 0..comm_steps {
        for _ in 0..n as usize {
            assert_eq!(p.step(st, inputs, h / n), StepOutcome::Continue);
        }
    }
}

fn rel_err(x: f64, truth: f64) -> f64 {
    (x - truth).abs() / truth.abs()
}

/// No rolling resistance, no drag, flat: only drive, brake and grade act.
fn frictionless() -> Params {
    Params {
        rr_a: 0.0,
        rr_b: 0.0,
        rr_c: 0.0,
        rho_air: 0.0,
        ..Params::default()
    }
}

fn drag_only() -> Params {
    Params {
        rr_a: 0.0,
        rr_b: 0.0,
        rr_c: 0.0,
        ..Params::default()
    }
}

/// Coast-down error at time `t_end` with internal step `dt`.
fn coast_down_error(dt: f64, t_end: f64) -> f64 {
    let p = Params {
        v_0: 30.0,
        max_step: dt,
        ..drag_only()
    };
    let mut st = State::initial(&p);
    advance(
        &p,
        &mut st,
        &Inputs::default(),
        dt,
        (t_end / dt).round() as usize,
    );
    let k = 0.5 * p.rho_air * p.c_d * p.a_front;
    let truth = p.v_0 / (1.0 + k * p.v_0 * t_end / p.m_eq());
    rel_err(st.v, truth)
}

#[test]
fn coast_down_with_drag_only_matches_closed_form() {
    let p = Params {
        v_0: 30.0,
        ..drag_only()
    };
    let mut st = State::initial(&p);
    let t_end = 120.0;
    advance(&p, &mut st, &Inputs::default(), 0.1, 1200);
    let k = 0.5 * p.rho_air * p.c_d * p.a_front;
    let m_eq = p.m_eq();
    let v_truth = p.v_0 / (1.0 + k * p.v_0 * t_end / m_eq);
    let s_truth = m_eq / k * (1.0 + k * p.v_0 * t_end / m_eq).ln();
    assert!((st.time - t_end).abs() < 1e-9);
    // RK4 at 0.05 s: k v / m_eq * dt ~ 7e-4, local error ~ that^5, so 2400 steps stay far
    // below 1e-12; the bound leaves room for rounding only.
    assert!(rel_err(st.v, v_truth) < 1e-12, "v = {} vs {v_truth}", st.v);
    assert!(rel_err(st.s, s_truth) < 1e-12, "s = {} vs {s_truth}", st.s);
    // Drag alone took all the kinetic energy lost; the same integrator error bound applies.
    let de_kin = p.kinetic_energy(p.v_0) - p.kinetic_energy(st.v);
    assert!(rel_err(st.e_aero, de_kin) < 1e-12);
}

#[test]
fn rk4_is_fourth_order_and_default_max_step_is_converged() {
    // Steps of 4 s and 2 s make the truncation error dominate rounding, so the ratio shows
    // the order: 2^4 = 16 for RK4; [14, 18] tolerates the next term of the error expansion.
    let e4 = coast_down_error(4.0, 120.0);
    let e2 = coast_down_error(2.0, 120.0);
    let ratio = e4 / e2;
    assert!(
        (14.0..18.0).contains(&ratio),
        "ratio {ratio} (e4 {e4}, e2 {e2})"
    );
    // Scaled to the default 0.05 s by the fourth power, the error is ~e2 / 40^4, far below the
    // 1e-9 the energy shares need: the default step is converged.
    let e_default = coast_down_error(Params::default().max_step, 120.0);
    assert!(e_default < 1e-12, "error at default step {e_default}");
    assert!(e2 / 40f64.powi(4) < 1e-9);
}

#[test]
fn moving_off_through_the_blend_band_is_converged() {
    // From rest, the 0.1 m/s rolling-resistance band is crossed in ~0.02 s, inside one
    // internal step; the step is cut at the band's edge so RK4 keeps its order there.
    let run = |max_step: f64| {
        let p = Params {
            max_step,
            ..Params::default()
        };
        let inputs = Inputs {
            t_motor_1: 250.0,
            t_motor_2: 250.0,
            ..Inputs::default()
        };
        let mut st = State::initial(&p);
        advance(&p, &mut st, &inputs, 0.1, 1);
        st
    };
    let coarse = run(Params::default().max_step);
    let fine = run(Params::default().max_step / 64.0); // error ~64^4 smaller: a reference
                                                       // Observed 3.4e-6 with the cut at the band edge and 3.5e-5 without it: 1e-5 tells the two apart.
    assert!(
        rel_err(coarse.v, fine.v) < 1e-5,
        "v {} vs {}",
        coarse.v,
        fine.v
    );
    assert!(rel_err(coarse.s, fine.s) < 1e-4);
}

#[test]
fn constant_torque_without_resistances_matches_closed_form() {
    for n_paths in [1, 2] {
        let p = Params {
            n_paths,
            v_0: 2.0,
            g_gearbox: 3.0,
            g_diff: 4.0,
            eta_clutch: 0.99,
            eta_gearbox: 0.97,
            eta_diff: 0.98,
            eta_axle: 0.995,
            j_gearbox: 0.01,
            j_diff: 0.05,
            ..frictionless()
        };
        assert_eq!(p.validate(), Ok(()));
        // Hand reflection: rotor and gearbox input at G = 12, differential input at 4.
        let j_refl = 144.0 * (0.368 + 0.01) + 16.0 * 0.05 + 6.15e-4 + 1.06;
        let m_eq = p.m + n_paths as f64 * j_refl / (p.r_wheel * p.r_wheel);
        assert!(rel_err(p.m_eq(), m_eq) < 1e-14);
        let torque = 50.0;
        let eta = 0.99 * 0.97 * 0.98 * 0.995;
        let force = n_paths as f64 * 12.0 * eta * torque / p.r_wheel;
        let inputs = Inputs {
            t_motor_1: torque,
            t_motor_2: torque,
            ..Inputs::default()
        };
        let mut st = State::initial(&p);
        let t = 10.0;
        advance(&p, &mut st, &inputs, 0.1, 100);
        // v is linear in t, so RK4 is exact: only rounding over 200 steps remains (1e-12).
        let v = p.v_0 + force / m_eq * t;
        let s = p.v_0 * t + 0.5 * force / m_eq * t * t;
        assert!(rel_err(st.v, v) < 1e-12, "v {} vs {v}", st.v);
        assert!(rel_err(st.s, s) < 1e-12, "s {} vs {s}", st.s);
        let e_shaft = n_paths as f64 * torque * 12.0 / p.r_wheel * s;
        assert!(rel_err(st.e_shaft, e_shaft) < 1e-12);
        assert!(rel_err(st.e_drivetrain, (1.0 - eta) * e_shaft) < 1e-12);
        let out = p.outputs(&st, &inputs).unwrap();
        assert!(rel_err(out.a, force / m_eq) < 1e-12);
        assert!(rel_err(out.w_motor_1, 12.0 * v / p.r_wheel) < 1e-12);
        assert_eq!(
            out.w_motor_2,
            if n_paths == 2 { out.w_motor_1 } else { 0.0 }
        );
    }
}

#[test]
fn regeneration_loses_on_the_way_back() {
    let p = Params {
        g_gearbox: 2.0,
        eta_axle: 0.8,
        ..Params::default()
    };
    // 2 * 0.8 * 100 and 2 * (-100) / 0.8, exact in binary to rounding.
    assert!((p.wheel_torque(100.0) - 160.0).abs() < 1e-12);
    assert!((p.wheel_torque(-100.0) + 250.0).abs() < 1e-12);
    // Loss = shaft power - wheel power, >= 0 both ways: 10 rad/s at the rotor, 5 at the wheel.
    assert!((p.drivetrain_loss(100.0, 10.0) - (1000.0 - 800.0)).abs() < 1e-9);
    assert!((p.drivetrain_loss(-100.0, 10.0) - (-1000.0 + 1250.0)).abs() < 1e-9);
}

#[test]
fn kinetic_energy_counts_each_part_at_its_own_speed() {
    let p = Params {
        g_gearbox: 3.0,
        g_diff: 4.0,
        j_gearbox: 0.01,
        j_diff: 0.05,
        ..Params::default()
    };
    let v = 17.0;
    let w_wheel = v / p.r_wheel;
    let per_path = 0.5 * (p.j_rotor + p.j_gearbox) * (12.0 * w_wheel).powi(2)
        + 0.5 * p.j_diff * (4.0 * w_wheel).powi(2)
        + 0.5 * (p.j_axle + p.j_wheel) * w_wheel.powi(2);
    let truth = 0.5 * p.m * v * v + 2.0 * per_path;
    // Same sums in another order: rounding only.
    assert!(rel_err(p.kinetic_energy(v), truth) < 1e-13);
}

#[test]
fn normal_loads_and_rolling_resistance_match_hand_values() {
    let p = Params::default();
    // Independent evaluation (Python, double precision) of model.md's formulas at
    // grade 0.05 rad, a = 1.5 m/s^2, v = 20 m/s = 72 km/h, P = 250 kPa.
    let (f_zf, f_zr) = p.normal_loads(0.05, 1.5);
    // 1e-12: the same formulas, differences only from rounding in sin/cos/powf.
    assert!(rel_err(f_zf, 2783.914398968515) < 1e-12, "{f_zf}");
    assert!(rel_err(f_zr, 3653.2008168213106) < 1e-12, "{f_zr}");
    // Weight transfer moves load between axles but not their sum.
    assert!(rel_err(f_zf + f_zr, p.m * GRAVITY * 0.05f64.cos()) < 1e-14);
    assert!(rel_err(p.rolling_resistance(20.0, f_zf, f_zr), 62.197415080526824) < 1e-12);
    // Inside the blend band: x = 0.5 gives 0.75 of the J2452 value at 0.18 km/h (hand value
    // at the static flat-road loads).
    let (f0, r0) = p.normal_loads(0.0, 0.0);
    assert!(rel_err(p.rolling_resistance(0.05, f0, r0), 38.80120352402402) < 1e-12);
    assert_eq!(p.rolling_resistance(0.0, f0, r0), 0.0);
    assert_eq!(p.rr_blend(p.rr_v_blend), 1.0);
    // The ISO 28580 recipe of model.md: a = C_rr, alpha = 0, beta = 1 gives C_rr F_z.
    let iso = Params {
        rr_a: 0.008,
        rr_b: 0.0,
        rr_c: 0.0,
        rr_alpha: 0.0,
        rr_beta: 1.0,
        ..Params::default()
    };
    assert!(
        rel_err(
            iso.rolling_resistance(20.0, f_zf, f_zr),
            0.008 * (f_zf + f_zr)
        ) < 1e-14
    );
}

#[test]
fn implicit_acceleration_matches_an_independent_root() {
    let p = Params {
        h: 0.6, // more weight transfer than the Mamba, so the coupling is not negligible
        ..Params::default()
    };
    let inputs = Inputs {
        t_motor_1: 300.0,
        t_motor_2: 300.0,
        t_brake: 0.0,
        grade: 0.08,
    };
    let v = 20.0;
    let st = State {
        v,
        ..State::initial(&p)
    };
    let out = p.outputs(&st, &inputs).unwrap();
    // Residual of m_eq a = F(a), solved here by plain bisection on [-10, 10] m/s^2.
    let f_ext = 2.0 * p.wheel_torque(300.0) / p.r_wheel - p.aero_drag(v) - p.grade_force(0.08);
    let residual = |a: f64| {
        let (zf, zr) = p.normal_loads(0.08, a);
        p.m_eq() * a + p.rolling_resistance(v, zf, zr) - f_ext
    };
    let (mut lo, mut hi) = (-10.0, 10.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if residual(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    // 1e-12 m/s^2: both roots are converged to rounding of a ~1 m/s^2 value.
    assert!((out.a - lo).abs() < 1e-12, "a {} vs {lo}", out.a);
    let (zf, zr) = p.normal_loads(0.08, lo);
    assert!((out.f_zf - zf).abs() < 1e-9 && (out.f_zr - zr).abs() < 1e-9);
    // The coupling matters: with F_rr at a = 0 the answer would differ measurably.
    let (zf0, zr0) = p.normal_loads(0.08, 0.0);
    let a_decoupled = (f_ext - p.rolling_resistance(v, zf0, zr0)) / p.m_eq();
    assert!((a_decoupled - lo).abs() > 1e-6);
}

#[test]
fn brake_holds_smaller_torque_and_releases_larger() {
    let p = Params::default();
    let mut st = State::initial(&p);
    let weak_drive = Inputs {
        t_motor_1: 100.0,
        t_motor_2: 100.0,
        t_brake: 500.0,
        grade: 0.0,
    };
    advance(&p, &mut st, &weak_drive, 0.1, 100);
    // Held exactly: no creep at all.
    assert_eq!((st.v, st.s, st.e_brake), (0.0, 0.0, 0.0));
    let out = p.outputs(&st, &weak_drive).unwrap();
    assert_eq!(out.a, 0.0);
    // The brake carries exactly the drive force 2 * 0.995 * 100 / R (rounding only).
    assert!(rel_err(out.f_brake, 199.0 / p.r_wheel) < 1e-12);

    let strong_drive = Inputs {
        t_motor_1: 300.0,
        t_motor_2: 300.0,
        ..weak_drive
    };
    let out = p.outputs(&st, &strong_drive).unwrap();
    // Rolling resistance is 0 at standstill: a = (597 - 500) / R / m_eq exactly.
    assert!(rel_err(out.a, 97.0 / p.r_wheel / p.m_eq()) < 1e-12);
    advance(&p, &mut st, &strong_drive, 0.1, 1);
    assert!(st.v > 0.0);
}

#[test]
fn grade_is_held_by_the_brake_and_never_rolls_back() {
    let p = Params::default();
    let grade = 0.1;
    let hold_torque = p.grade_force(grade) * p.r_wheel; // ~ 210 N m
    for t_brake in [1.5 * hold_torque, 0.5 * hold_torque, 0.0] {
        let inputs = Inputs {
            t_brake,
            grade,
            ..Inputs::default()
        };
        let mut st = State::initial(&p);
        advance(&p, &mut st, &inputs, 0.1, 50);
        assert_eq!((st.v, st.s), (0.0, 0.0));
        let out = p.outputs(&st, &inputs).unwrap();
        assert_eq!(out.a, 0.0);
        // The brake holds against rolling back (negative force) up to its capacity.
        let expected = -(p.grade_force(grade)).min(t_brake / p.r_wheel);
        assert!(
            (out.f_brake - expected).abs() < 1e-9,
            "{} vs {expected}",
            out.f_brake
        );
    }

    // Rolling uphill with a weak brake: stops exactly and stays, not rolling back.
    let inputs = Inputs {
        t_brake: 0.5 * hold_torque,
        grade,
        ..Inputs::default()
    };
    let mut st = State {
        v: 5.0,
        ..State::initial(&p)
    };
    advance(&p, &mut st, &inputs, 0.1, 60);
    assert_eq!(st.v, 0.0);
    let s_stop = st.s;
    assert!(s_stop > 0.0);
    advance(&p, &mut st, &inputs, 0.1, 30);
    assert_eq!((st.v, st.s), (0.0, s_stop));
}

#[test]
fn braking_to_a_stop_lands_exactly_on_zero_and_stays() {
    let p = Params {
        v_0: 10.0,
        ..frictionless()
    };
    let inputs = Inputs {
        t_brake: 1000.0,
        ..Inputs::default()
    };
    let decel = inputs.t_brake / p.r_wheel / p.m_eq();
    let t_stop = p.v_0 / decel; // ~ 6.85 s, inside a communication step
    let mut st = State::initial(&p);
    let mut v_prev = st.v;
    while st.time < t_stop + 5.0 {
        advance(&p, &mut st, &inputs, 0.1, 1);
        assert!(st.v >= 0.0 && st.v <= v_prev, "v {} at t {}", st.v, st.time);
        v_prev = st.v;
    }
    assert_eq!(st.v, 0.0);
    // v is linear in t, so RK4 is exact and the located stop is exact to the root finder's
    // tolerance (1e-13 of the step's speed change): 1e-12 relative on distance and energy.
    let s_stop = p.v_0 * p.v_0 / (2.0 * decel);
    assert!(rel_err(st.s, s_stop) < 1e-12, "s {} vs {s_stop}", st.s);
    assert!(rel_err(st.e_brake, p.kinetic_energy(p.v_0)) < 1e-12);
    let out = p.outputs(&st, &inputs).unwrap();
    assert_eq!(out.a, 0.0);

    // With every resistance on, speed is monotone, never negative, and stays 0 after the stop.
    let p = Params {
        v_0: 10.0,
        ..Params::default()
    };
    let mut st = State::initial(&p);
    let mut v_prev = st.v;
    for _ in 0..200 {
        advance(&p, &mut st, &inputs, 0.1, 1);
        assert!(st.v >= 0.0 && st.v <= v_prev);
        v_prev = st.v;
    }
    assert_eq!(st.v, 0.0);
}

#[test]
fn energy_balance_closes_over_drive_regen_brake_profile() {
    let p = Params {
        v_wind: 3.0,
        ..Params::default()
    };
    let mut st = State::initial(&p);
    let phases = [
        // (torque per motor, brake, grade, seconds)
        (250.0, 0.0, 0.0, 20.0),
        (120.0, 0.0, 0.04, 30.0),
        (-150.0, 0.0, 0.0, 15.0),
        (-80.0, 0.0, -0.03, 10.0),
        (0.0, 900.0, 0.0, 30.0), // brakes to a stop and holds
        (200.0, 0.0, 0.02, 10.0),
        (-200.0, 300.0, 0.0, 20.0), // regen and friction together to a stop
    ];
    let mut max_kinetic: f64 = 0.0;
    for (torque, t_brake, grade, seconds) in phases {
        let inputs = Inputs {
            t_motor_1: torque,
            t_motor_2: torque,
            t_brake,
            grade,
        };
        for _ in 0..(seconds * 10.0) as usize {
            advance(&p, &mut st, &inputs, 0.1, 1);
            max_kinetic = max_kinetic.max(p.kinetic_energy(st.v));
        }
    }
    assert_eq!(st.v, 0.0);
    assert!(st.e_brake > 0.0 && st.e_drivetrain > 0.0 && st.e_rr > 0.0);
    let residual = st.e_shaft
        - (p.kinetic_energy(st.v) - p.kinetic_energy(p.v_0)
            + st.e_rr
            + st.e_aero
            + st.e_grade
            + st.e_brake
            + st.e_drivetrain);
    // The power balance is exact at every RK4 stage; what remains is RK4's truncation of
    // integral(m_eq a v) against 0.5 m_eq v^2. It comes almost all from the two moves-off and
    // two stops, where the 0.1 m/s rolling-resistance band is crossed in about 0.02 s (~1e-5 J
    // each, shrinking as max_step^4). Observed 1.7e-10 of the peak kinetic energy; the bound
    // 1e-9 is far inside the 1e-6 asked for and fails if the stops or the blend go wrong.
    let relative = residual.abs() / max_kinetic;
    assert!(
        relative < 1e-9,
        "residual {residual} J, relative {relative}"
    );
}

#[test]
fn internal_splitting_matches_explicit_steps() {
    let p = Params {
        v_0: 15.0,
        ..Params::default()
    };
    let inputs = Inputs {
        t_motor_1: 80.0,
        t_motor_2: 80.0,
        t_brake: 0.0,
        grade: 0.02,
    };
    let mut split = State::initial(&p);
    let mut explicit = split.clone();
    assert_eq!(p.step(&mut split, &inputs, 0.5), StepOutcome::Continue);
    for _ in 0..10 {
        assert_eq!(p.step(&mut explicit, &inputs, 0.05), StepOutcome::Continue);
    }
    // Same arithmetic in the same order: rounding of the time sum only.
    assert!((split.v - explicit.v).abs() < 1e-13);
    assert!((split.e_shaft - explicit.e_shaft).abs() < 1e-9);
    assert_eq!(split.time, 0.5);
}

#[test]
fn single_path_ignores_the_second_torque() {
    let p = Params {
        n_paths: 1,
        v_0: 5.0,
        ..Params::default()
    };
    let st = State::initial(&p);
    let one = Inputs {
        t_motor_1: 100.0,
        ..Inputs::default()
    };
    let both = Inputs {
        t_motor_2: 400.0,
        ..one.clone()
    };
    assert_eq!(p.outputs(&st, &one), p.outputs(&st, &both));
    let out = p.outputs(&st, &one).unwrap();
    assert_eq!(out.w_motor_2, 0.0);
    assert!(rel_err(out.t_wheel, 99.5) < 1e-14);
}

#[test]
fn bad_step_length_fails_and_leaves_the_state() {
    let p = Params {
        v_0: 3.0,
        ..Params::default()
    };
    let mut st = State::initial(&p);
    let before = st.clone();
    for dt in [-0.1, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            p.step(&mut st, &Inputs::default(), dt),
            StepOutcome::Err(_)
        ));
        assert_eq!(st, before);
    }
}

#[test]
fn extreme_inputs_never_panic_nor_reverse() {
    let p = Params::default();
    let mut st = State {
        v: 20.0,
        ..State::initial(&p)
    };
    // A fixed linear congruential sequence: reproducible, covers signs and magnitudes.
    let mut seed: u64 = 12345;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut failures = 0;
    let mut moving_steps = 0;
    for _ in 0..300 {
        let inputs = Inputs {
            t_motor_1: 2000.0 * next(),
            t_motor_2: 2000.0 * next(),
            t_brake: 5000.0 * next(),
            grade: 1.5 * next(),
        };
        let before = st.clone();
        match p.step(&mut st, &inputs, 0.1) {
            StepOutcome::Continue => assert!(st.v >= 0.0 && st.v.is_finite()),
            StepOutcome::Err(message) => {
                eprintln!("{message}");
                failures += 1;
                assert_eq!(st, before);
            }
        }
        moving_steps += usize::from(st.v > 0.0);
        let _ = p.outputs(&st, &inputs);
    }
    // Steep grades lift an axle, which the solver handles: nothing here is a numerical
    // failure, and the sequence keeps the car moving often enough to exercise the stops.
    assert_eq!(failures, 0);
    assert!(moving_steps > 30, "moving in {moving_steps} steps");
}

#[test]
fn each_parameter_range_is_the_tables_and_validate_relates_parameters() {
    assert_eq!(Params::default().validate(), Ok(()));
    // Single parameters: refused by their declared range, naming variable, value and range.
    let declared: &[(&str, f64)] = &[
        ("m", 0.0),
        ("m", -1.0),
        ("f", 0.0),
        ("r", -0.5),
        ("h", -0.1),
        ("tyre.pressure", 0.0),
        ("rr.a", -0.1),
        ("rr.beta", 0.0),
        ("rr.v_blend", 0.0),
        ("R_wheel", 0.0),
        ("rho_air", -1.0),
        ("v_0", -1.0),
        ("n_paths", 0.0),
        ("n_paths", 3.0),
        ("dt.G_gearbox", 0.0),
        ("dt.G_diff", -2.0),
        ("dt.eta_clutch", 0.0),
        ("dt.eta_gearbox", 1.01),
        ("dt.eta_diff", -0.5),
        ("dt.eta_axle", 2.0),
        ("dt.J_gearbox", -1.0),
        ("dt.J_diff", -1.0),
        ("dt.J_axle", -1.0),
        ("dt.J_wheel", -1.0),
        ("dt.J_rotor", -1.0),
        ("solver.max_step", 0.0),
        ("C_d", f64::NAN),
        ("v_wind", f64::INFINITY),
    ];
    for &(name, value) in declared {
        let err = check_set::<Vehicle>(name, value).expect_err(name);
        assert!(
            err.starts_with(&format!("{name} = "))
                && (err.contains("out of range: must be") || err.contains("not a finite number")),
            "{name} = {value}: {err}"
        );
    }
    assert_eq!(check_set::<Vehicle>("dt.eta_axle", 1.0), Ok(()));

    // Cross-parameter: a blend band this narrow is unstable for RK4 at 0.05 s.
    let narrow = Params {
        rr_v_blend: 0.001,
        ..Params::default()
    };
    let message = narrow.validate().expect_err("narrow blend band");
    assert!(
        message.starts_with("rr.v_blend = 0.001 ") && message.contains("out of range: must be"),
        "{message}"
    );
    // A narrow band is fine with a small enough step.
    let ok = Params {
        eta_axle: 1.0,
        rr_v_blend: 0.001,
        max_step: 0.0005,
        ..Params::default()
    };
    assert_eq!(ok.validate(), Ok(()));
}

/// x^y for x > 0 in double-double arithmetic (about 1e-30 relative), rounded once: a
/// reference that does not depend on the platform's `pow`. glibc's `pow` is within an ulp,
/// but msvcrt's (the win64 build's C library) is off by a few ulp at these loads, which made
/// a `powf` reference miss its own bound under Wine. Products are Dekker's (no FMA: mingw's
/// `fma` is not trusted either); `ln` and `exp` of f64 only seed Newton and the reduction.
mod exact {
    #[derive(Clone, Copy, Debug)]
    struct Dd(f64, f64);

    fn two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        let v = s - a;
        Dd(s, (a - (s - v)) + (b - v))
    }

    fn split(a: f64) -> (f64, f64) {
        let t = 134_217_729.0 * a; // 2^27 + 1
        let hi = t - (t - a);
        (hi, a - hi)
    }

    fn two_prod(a: f64, b: f64) -> Dd {
        let p = a * b;
        let ((ah, al), (bh, bl)) = (split(a), split(b));
        Dd(p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
    }

    fn add(a: Dd, b: Dd) -> Dd {
        let s = two_sum(a.0, b.0);
        let t = two_sum(a.1, b.1);
        let u = two_sum(s.0, s.1 + t.0);
        two_sum(u.0, u.1 + t.1)
    }

    fn mul(a: Dd, b: Dd) -> Dd {
        let p = two_prod(a.0, b.0);
        two_sum(p.0, p.1 + (a.0 * b.1 + a.1 * b.0))
    }

    fn div(a: Dd, b: f64) -> Dd {
        let q = a.0 / b;
        let p = two_prod(q, b);
        two_sum(q, ((a.0 - p.0) - p.1 + a.1) / b)
    }

    fn neg(a: Dd) -> Dd {
        Dd(-a.0, -a.1)
    }

    /// ln 2, to 107 bits.
    const LN2: Dd = Dd(std::f64::consts::LN_2, 2.319_046_813_846_299_6e-17);

    /// e^x: x = k ln 2 + r, e^(r / 2^10) by Taylor (|r / 2^10| < 4e-4: 10 terms reach
    /// 1e-35), squared ten times.
    fn exp(x: Dd) -> Dd {
        let k = (x.0 / LN2.0).round();
        let r = add(x, neg(mul(Dd(k, 0.0), LN2)));
        let r = Dd(r.0 / 1024.0, r.1 / 1024.0);
        let (mut sum, mut term) = (Dd(1.0, 0.0), Dd(1.0, 0.0));
        for n in 1..=10 {
            term = div(mul(term, r), n as f64);
            sum = add(sum, term);
        }
        for _ in 0..10 {
            sum = mul(sum, sum);
        }
        let scale = 2f64.powi(k as i32);
        Dd(sum.0 * scale, sum.1 * scale)
    }

    /// ln x by Newton on e^y = x from the f64 logarithm: y + x e^-y - 1, twice.
    fn ln(x: f64) -> Dd {
        let mut y = Dd(x.ln(), 0.0);
        for _ in 0..2 {
            let e = mul(Dd(x, 0.0), exp(neg(y)));
            y = add(y, add(e, Dd(-1.0, 0.0)));
        }
        y
    }

    fn pow_dd(x: f64, y: f64) -> Dd {
        exp(mul(Dd(y, 0.0), ln(x)))
    }

    /// x1^y + x2^y (x1, x2 > 0), rounded once to f64.
    pub fn pow_sum(x1: f64, x2: f64, y: f64) -> f64 {
        let sum = add(pow_dd(x1, y), pow_dd(x2, y));
        sum.0 + sum.1
    }

    #[test]
    fn exact_powers_are_exact() {
        assert_eq!(pow_sum(2.0, 2.0, 10.0), 2048.0);
        assert_eq!(pow_sum(4.0, 9.0, 0.5), 5.0);
        assert_eq!(pow_sum(0.25, 0.0625, 0.5), 0.75);
        assert_eq!(pow_sum(1e3, 1e3, -1.0), 2e-3);
        // 0.1 is not exactly a tenth; 2^(10 * 0.1) is still 2 after rounding.
        assert_eq!(pow_sum(1024.0, 1.0, 0.1), 3.0);
    }

    /// glibc's pow is within an ulp (its manual): the reference agrees with it to that at
    /// axle loads. Not on Windows, whose msvcrt pow is the reason this reference exists.
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn agrees_with_glibc_pow_within_an_ulp() {
        for i in 0..200 {
            let x = 1500.0 + 17.3 * i as f64;
            let want = x.powf(0.94);
            let got = pow_dd(x, 0.94);
            let ulp = f64::from_bits(want.to_bits() + 1) - want;
            assert!(
                (got.0 + got.1 - want).abs() <= ulp,
                "{x}^0.94: {got:?} vs {want}"
            );
        }
    }
}

/// The load term F_zf^beta + F_zr^beta that the implicit acceleration solves with, from the
/// binomial series around the static loads, against the exact (correctly rounded) sum of
/// the loads' powers, for accelerations whose weight transfer stays inside the series' 5 %
/// (here |a| <= 1.3 m/s^2) and beyond it (where `powf` takes over), on three grades. The
/// bound, 1e-15 relative (~5 ulp), is the series' rounding (truncation ~1e-18) plus the
/// platform `pow`'s error in the two static-load powers it starts from; with `powf` as the
/// reference the reference's own `pow` error was in it too. The slope against the analytic
/// derivative beta F^(beta-1) dF/da, 1e-14 of the size of its two terms.
#[test]
fn series_load_term_matches_exact_powers() {
    let p = Params::default();
    let transfer = p.m * p.h / (p.f + p.r);
    let mut worst: f64 = 0.0;
    for grade in [0.0, 0.06, -0.06] {
        let loads = fmu_vehicle::physics::AxleLoads::new(&p, grade);
        for i in -60..=60 {
            let a = i as f64 * 0.05;
            let (f_zf, f_zr) = p.normal_loads(grade, a);
            let truth = exact::pow_sum(f_zf, f_zr, p.rr_beta);
            let slope_truth =
                transfer * p.rr_beta * (f_zr.powf(p.rr_beta - 1.0) - f_zf.powf(p.rr_beta - 1.0));
            let (load, slope) = loads.load_terms(&p, a);
            worst = worst.max(rel_err(load, truth));
            assert!(
                rel_err(load, truth) < 1e-15,
                "a = {a}, grade {grade}: {load} vs {truth}"
            );
            // The slope is a difference of two terms of ~60 N per m/s^2 that nearly cancel:
            // measure its error against their size.
            let scale =
                transfer * p.rr_beta * (f_zr.powf(p.rr_beta - 1.0) + f_zf.powf(p.rr_beta - 1.0));
            assert!(
                (slope - slope_truth).abs() <= 1e-14 * scale,
                "slope at a = {a}: {slope} vs {slope_truth}"
            );
        }
    }
    println!("worst relative difference to the exact powers: {worst:e}");
}

/// The load-term cache is invisible: one cache kept over steps whose grade and mass change
/// gives bitwise the steps and outputs of a fresh cache each time.
#[test]
fn loads_cache_changes_no_result() {
    let mut cache = LoadsCache::default();
    let mut p = Params::default();
    let (mut kept, mut fresh) = (State::initial(&p), State::initial(&p));
    for k in 0..60 {
        if k == 40 {
            p.m *= 1.5;
        }
        let inputs = Inputs {
            t_motor_1: 80.0 + 100.0 * (0.3 * k as f64).sin(),
            t_motor_2: 80.0 + 100.0 * (0.3 * k as f64).sin(),
            grade: if k % 20 < 10 { 0.0 } else { 0.03 },
            ..Inputs::default()
        };
        assert_eq!(
            p.step_cached(&mut cache, &mut kept, &inputs, 0.1),
            StepOutcome::Continue
        );
        assert_eq!(p.step(&mut fresh, &inputs, 0.1), StepOutcome::Continue);
        assert_eq!(format!("{kept:?}"), format!("{fresh:?}"), "step {k}");
        let cached = p.outputs_cached(&mut cache, &kept, &inputs).unwrap();
        let direct = p.outputs(&fresh, &inputs).unwrap();
        assert_eq!(format!("{cached:?}"), format!("{direct:?}"), "step {k}");
    }
    assert!(kept.v > 0.0, "the car moved");
}

/// The normal loads kept per grade are bitwise the direct formula's, uphill and downhill.
#[test]
fn kept_normal_loads_match_the_formula_bitwise() {
    let p = Params::default();
    for grade in [-0.2, -0.03, 0.0, 0.05, 0.3] {
        let loads = AxleLoads::new(&p, grade);
        for a in [-6.0, -0.7, 0.0, 1e-9, 1.3, 4.0] {
            let (kept, direct) = (loads.normal_loads(&p, a), p.normal_loads(grade, a));
            assert_eq!(kept.0.to_bits(), direct.0.to_bits(), "grade {grade}, a {a}");
            assert_eq!(kept.1.to_bits(), direct.1.to_bits(), "grade {grade}, a {a}");
        }
    }
}
