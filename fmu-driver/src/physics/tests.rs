use super::*;

fn wltc() -> Trace {
    parse_trace(
        include_str!("../../resources/wltc_class3b.csv"),
        WLTC_CLASS3B_FILE,
    )
    .unwrap()
}

fn custom_driver(params: Params, text: &str) -> Driver {
    let params = Params {
        procedure: Procedure::Custom,
        cycle_file: "c.csv".into(),
        ..params
    };
    let trace = parse_trace(text, "c.csv").unwrap();
    Driver::new(params, Cycles::wltp(wltc(), Some(trace))).unwrap()
}

fn inputs(v: f64, soc: f64) -> Inputs {
    Inputs {
        v,
        soc,
        depleted: false,
    }
}

#[test]
fn limiter_truth_table() {
    let (regen, gain) = (0.96, 2.0);
    // (request, v, soc) -> (motor, brake)
    let table = [
        ((150.0, 10.0, 0.5), (150.0, 0.0)),   // drive
        ((150.0, 10.0, 0.99), (150.0, 0.0)),  // drive at high SOC
        ((150.0, -1.0, 0.5), (150.0, 0.0)),   // drive whatever v
        ((-150.0, 10.0, 0.5), (-150.0, 0.0)), // regenerate below soc_regen
        ((-150.0, 0.0, 0.5), (-150.0, 0.0)),  // v = 0 counts as v >= 0
        ((-150.0, 10.0, 0.96), (0.0, 300.0)), // at soc_regen: friction brake
        ((-150.0, 10.0, 1.0), (0.0, 300.0)),  // above: friction brake
        ((-150.0, -0.1, 0.5), (0.0, 0.0)),    // v < 0: neither
        ((-150.0, -0.1, 1.0), (0.0, 0.0)),
        ((0.0, 10.0, 0.5), (0.0, 0.0)), // no request
        ((0.0, 10.0, 1.0), (0.0, 0.0)),
        ((f64::NAN, 10.0, 0.5), (0.0, 0.0)),
    ];
    for ((request, v, soc), want) in table {
        assert_eq!(
            limit_torque(request, v, soc, regen, gain),
            want,
            "request {request}, v {v}, soc {soc}"
        );
    }
}

/// A stop reached with a wound integral: the car stands (v = 0) and v_ref stays 0 from
/// t = 2 s. While braking the integral is negative (the request regenerates); once
/// stopped the request is exactly 0 (no regenerative torque at zero speed, no brake
/// needed) and the integral rests at 0, so the start at t = 4 s begins from rest. A car
/// still rolling at v_ref = 0 is not parked: it keeps being braked.
#[test]
fn a_stopped_car_rests_the_pid() {
    let d = custom_driver(Params::default(), "time_s,speed_mps\n0,2\n2,0\n4,0\n5,1\n");
    let mut state = d.initial_state(0.0);
    // Braking: the car is ahead of the falling reference.
    for k in 0..20 {
        let v = 2.0 - 0.1 * k as f64 + 0.3;
        assert_eq!(
            d.step(&mut state, &inputs(v, 0.5), 0.1),
            StepOutcome::Continue
        );
    }
    assert!(
        state.integral < -0.1,
        "wound while braking: {}",
        state.integral
    );
    // Still rolling at v_ref = 0: braked (regeneration below soc_regen).
    let rolling = d.outputs(&state, &inputs(0.4, 0.5));
    assert!(rolling.t_ref < 0.0, "rolling car braked: {rolling:?}");
    // Stopped: nothing asked, and the integral rests.
    let stopped = d.outputs(&state, &inputs(0.0, 0.5));
    assert_eq!(
        (stopped.t_ref, stopped.t_brake, stopped.t_request),
        (0.0, 0.0, 0.0)
    );
    for _ in 0..19 {
        assert_eq!(
            d.step(&mut state, &inputs(0.0, 0.5), 0.1),
            StepOutcome::Continue
        );
        assert_eq!(d.outputs(&state, &inputs(0.0, 0.5)).t_ref, 0.0);
    }
    assert_eq!((state.integral, state.filter), (0.0, 0.0));
    // The reference rises at t = 4 s: the PID acts again, from rest (a drive request).
    assert_eq!(
        d.step(&mut state, &inputs(0.0, 0.5), 0.1),
        StepOutcome::Continue
    );
    for _ in 0..5 {
        assert_eq!(
            d.step(&mut state, &inputs(0.0, 0.5), 0.1),
            StepOutcome::Continue
        );
    }
    // At t = 4.5 s: e = 0.5 m/s, I = 0.125 m, the filtered slope ~1 m/s^2:
    // 200 0.5 + 100 0.125 + 25 ~1 = ~137 N m (a wound integral would still hold it < 0).
    let start = d.outputs(&state, &inputs(0.0, 0.5));
    assert!((start.t_ref - 137.0).abs() < 5.0, "moves off: {start:?}");
}

/// The exact piecewise integration against the closed form for a ramp reference and
/// held v: e = s t - v, x = e - s T + (x0 - e0 + s T) exp(-t / T), I = s t^2 / 2 - v t.
#[test]
fn pid_matches_the_closed_form_for_a_ramp() {
    let params = Params {
        kp: 10.0,
        ki: 2.0,
        kd: 3.0,
        t_f: 0.3,
        t_max: 1e6,
        t_gen_max: 1e6,
        max_step: 1.0,
        ..Params::default()
    };
    let d = custom_driver(params, "time_s,speed_mps\n0,0\n100,50\n");
    let (s, v, tf) = (0.5, 1.0, 0.3);
    let held = inputs(v, 0.5);
    let mut state = d.initial_state(0.0);
    for k in 1..=40 {
        // Steps of 0.25 s, almost one T_f: an explicit integrator would be far off.
        assert_eq!(d.step(&mut state, &held, 0.25), StepOutcome::Continue);
        let t = 0.25 * k as f64;
        let e = s * t - v;
        let x = e - s * tf + (0.0 - (-v) + s * tf) * (-t / tf).exp();
        let integral = 0.5 * s * t * t - v * t;
        let u = 10.0 * e + 2.0 * integral + 3.0 * (e - x) / tf;
        // Values up to ~1e3 from a handful of operations: rounding ~1e-12.
        assert!((state.filter - x).abs() < 1e-9, "x at {t}");
        assert!((state.integral - integral).abs() < 1e-9, "I at {t}");
        assert!(
            (d.outputs(&state, &held).t_request - u).abs() < 1e-9,
            "u at {t}"
        );
    }
}

/// Kinks of v_ref inside the steps: compare with an independent fine explicit
/// integration (RK4 for the filter, trapezoid for the integral, dt = 1e-4 s).
#[test]
fn pid_is_exact_across_breakpoints_inside_a_step() {
    let params = Params {
        kp: 10.0,
        ki: 2.0,
        kd: 3.0,
        t_f: 0.05,
        t_max: 1e6,
        t_gen_max: 1e6,
        max_step: 1.0,
        ..Params::default()
    };
    let text = "time_s,speed_mps\n0,0\n1.3,1\n2,0.2\n5,3\n";
    let d = custom_driver(params, text);
    let trace = parse_trace(text, "c.csv").unwrap();
    let v = 0.4;
    let mut state = d.initial_state(0.0);
    let steps = 7;
    for _ in 0..steps {
        // 0.7 s steps: kinks at 1.3 and 2.0 s fall inside the 2nd and 3rd steps.
        assert_eq!(
            d.step(&mut state, &inputs(v, 0.5), 0.7),
            StepOutcome::Continue
        );
    }
    let error = |t: f64| trace.sample(t, 0.0).speed - v;
    let (mut x, mut integral, dt) = (0.0_f64, 0.0_f64, 1e-4);
    let n = (0.7 * steps as f64 / dt).round() as usize;
    let f = |t: f64, x: f64| (error(t) - x) / 0.05;
    for i in 0..n {
        let t = i as f64 * dt;
        let k1 = f(t, x);
        let k2 = f(t + dt / 2.0, x + dt / 2.0 * k1);
        let k3 = f(t + dt / 2.0, x + dt / 2.0 * k2);
        let k4 = f(t + dt, x + dt * k3);
        x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        integral += 0.5 * dt * (error(t) + error(t + dt));
    }
    // RK4 with dt / T_f = 2e-3 is ~1e-12 accurate on smooth pieces; its steps straddle
    // the two kinks, where it loses O(dt^2 |slope change|) ~ 1e-8 each.
    assert!((state.filter - x).abs() < 1e-7, "{} vs {x}", state.filter);
    assert!((state.integral - integral).abs() < 1e-7);
}

#[test]
fn torque_outputs_feed_through_from_v_and_soc() {
    let d = Driver::new(Params::default(), Cycles::wltp(wltc(), None)).unwrap();
    let state = d.initial_state(0.0);
    let low = d.outputs(&state, &inputs(0.001, 0.5));
    let high = d.outputs(&state, &inputs(0.002, 0.5));
    // dT/dv = -(Kp + Kd / T_f) = -2700 N.m per m/s while unsaturated (1e-9: rounding).
    let slope = (high.t_request - low.t_request) / 0.001;
    assert!((slope + 2700.0).abs() < 1e-6, "{slope}");
    assert_eq!(low.t_ref, low.t_request);
    // Same request at a full battery: friction brake instead of regeneration.
    let full = d.outputs(&state, &inputs(0.001, 0.97));
    assert_eq!((full.t_ref, full.t_brake), (0.0, -2.0 * low.t_request));
    // v_ref and the other state outputs do not depend on the inputs.
    assert_eq!(
        (low.v_ref, low.grade, low.segment),
        (full.v_ref, full.grade, full.segment)
    );
}

/// A point-mass car (no drag) asked to jump from 0 to 25 m/s saturates the drive for
/// ~6 s. The same loop with a textbook PID without anti-windup (run alongside as the
/// contrast) winds its integral up to tens of metres and overshoots by metres per
/// second; ours freezes the integral while saturated.
#[test]
fn saturated_run_does_not_wind_up() {
    let params = Params {
        max_step: 0.01,
        ..Params::default()
    };
    let d = custom_driver(params.clone(), "time_s,speed_mps\n0,0\n0.1,25\n60,25\n");
    let (mass, radius, h) = (686.0, 0.3172, 0.01);
    let car = |v: f64, out_t_ref: f64, t_brake: f64| {
        (v + h * (2.0 * out_t_ref - t_brake) / radius / mass).max(0.0)
    };
    let mut state = d.initial_state(0.0);
    let mut v = 0.0_f64;
    let (mut v_max, mut saturated_for, mut integral_while_saturated) = (0.0_f64, 0.0, 0.0_f64);
    // The contrast: u = Kp e + Ki I + Kd D, I += e h unconditionally.
    let (mut v_naive, mut i_naive, mut x_naive, mut v_naive_max) = (0.0_f64, 0.0, 0.0, 0.0_f64);
    for k in 0..6000 {
        let inp = inputs(v, 0.5);
        let out = d.outputs(&state, &inp);
        if out.t_request == params.t_max {
            saturated_for += h;
            integral_while_saturated = integral_while_saturated.max(state.integral.abs());
        }
        assert_eq!(d.step(&mut state, &inp, h), StepOutcome::Continue);
        v = car(v, out.t_ref, out.t_brake);
        v_max = v_max.max(v);

        let e = (250.0 * k as f64 * h).min(25.0) - v_naive;
        let u = 200.0 * e + 100.0 * i_naive + 25.0 * (e - x_naive) / 0.01;
        let (t_ref, t_brake) = limit_torque(u.clamp(-400.0, 400.0), v_naive, 0.5, 0.96, 2.0);
        i_naive += e * h;
        x_naive = e + (x_naive - e) * (-h / 0.01_f64).exp();
        v_naive = car(v_naive, t_ref, t_brake);
        v_naive_max = v_naive_max.max(v_naive);
    }
    assert!(
        saturated_for > 5.0,
        "the run must saturate: {saturated_for} s"
    );
    // The contrast overshoots by 18 m/s.
    assert!(
        v_naive_max - 25.0 > 5.0,
        "contrast overshoot {}",
        v_naive_max - 25.0
    );
    // Frozen while saturated: already the first step ends saturated, so the integral
    // never moves from 0 until the drive leaves saturation.
    assert_eq!(integral_while_saturated, 0.0);
    // What is left is the unsaturated loop's own overshoot from the ~2 m/s error at
    // which the drive leaves saturation (0.39 m/s seen); 0.5 m/s keeps a margin while
    // any windup shows as metres per second.
    assert!(v_max - 25.0 < 0.5, "overshoot {}", v_max - 25.0);
    // Settles: at rest error 0 and I -> 0 (no drag to hold); 1e-3 m/s after 60 s.
    assert!((v - 25.0).abs() < 1e-3);
}

/// Follows the first 600 s of the WLTC with a point-mass Mamba (686 kg, 2 paths,
/// R = 0.3172 m) closed through a master that holds v and T_ref over each step. At
/// h = 0.1 s the sampled derivative tracks as well as the near-continuous loop at
/// h = 0.01 s (worst error 0.71 m/s there, within 10 %); fed raw jumps, the filtered
/// derivative acts as a 2500 N m per m/s gain held for h and the loop oscillates (4.6 m/s).
#[test]
fn sampled_derivative_keeps_the_held_speed_loop_stable() {
    let d = Driver::new(
        Params {
            procedure: Procedure::Wltc,
            ..Params::default()
        },
        Cycles::wltp(wltc(), None),
    )
    .unwrap();
    let (mass, radius) = (686.0, 0.3172);
    let run = |h: f64, sampled: bool| {
        let mut state = d.initial_state(0.0);
        let mut v = 0.0_f64;
        let mut worst = 0.0_f64;
        for _ in 0..(600.0 / h).round() as usize {
            let inp = inputs(v, 0.5);
            let out = d.outputs(&state, &inp);
            worst = worst.max((out.v_ref - v).abs());
            if sampled {
                d.begin_communication_step(&mut state, &inp);
            }
            for _ in 0..2 {
                assert_eq!(d.step(&mut state, &inp, h / 2.0), StepOutcome::Continue);
            }
            v = (v + h * (2.0 * out.t_ref - out.t_brake) / radius / mass).max(0.0);
        }
        worst
    };
    let reference = run(0.01, true);
    let sampled = run(0.1, true);
    let raw = run(0.1, false);
    assert!(
        sampled < 1.1 * reference,
        "sampled derivative at 0.1 s: {sampled} m/s vs {reference} m/s at 0.01 s"
    );
    assert!(
        raw > 3.0 * reference,
        "raw derivative should not hold the trace at 0.1 s: {raw} m/s"
    );
}

/// The ramp correction is the exact response of the filter to a ramp over h.
#[test]
fn sampled_filter_is_the_ramp_response() {
    let d = Driver::new(Params::default(), Cycles::wltp(wltc(), None)).unwrap();
    let mut state = d.initial_state(0.0);
    state.filter = 0.3;
    state.v_sample = Some((2.0, 10.0));
    state.time = 10.2;
    let (h, t_f, c) = (0.2_f64, 0.01_f64, 1.5_f64);
    let reached = c * (1.0 - t_f / h * (1.0 - (-h / t_f).exp()));
    // error input falls by c along the ramp, so the filter falls by `reached`
    assert!((d.sampled_filter(&state, 2.0 + c) - (0.3 - reached)).abs() < 1e-15);
    assert_eq!(d.sampled_filter(&state, 2.0), 0.3);
    d.begin_communication_step(&mut state, &inputs(3.5, 0.5));
    assert!((state.filter - (0.3 - reached)).abs() < 1e-15);
    assert_eq!(state.v_sample, Some((3.5, 10.2)));
}

#[test]
fn each_parameter_range_is_the_tables_and_validate_relates_parameters() {
    assert_eq!(Params::default().validate(), Ok(()));
    // Single parameters: refused by their declared range, naming variable, value and range.
    let declared: [(&str, f64, &str); 18] = [
        (
            "css_speed",
            0.0,
            "css_speed = 0 m/s is out of range: must be > 0 m/s",
        ),
        (
            "css_speed",
            f64::NAN,
            "css_speed = NaN is not a finite number",
        ),
        (
            "css_m_duration",
            -1.0,
            "css_m_duration = -1 s is out of range: must be >= 0 s",
        ),
        (
            "css_energy_fraction",
            1.0,
            "css_energy_fraction = 1 is out of range: must be >= 0 and < 1",
        ),
        (
            "css_energy_fraction",
            -0.1,
            "css_energy_fraction = -0.1 is out of range: must be >= 0 and < 1",
        ),
        ("Kp", -1.0, "Kp = -1 N.s is out of range"),
        ("Ki", -1.0, "Ki = -1 N is out of range"),
        ("Kd", f64::INFINITY, "Kd = inf is not a finite number"),
        ("T_f", 0.0, "T_f = 0 s is out of range: must be > 0 s"),
        ("T_max", 0.0, "T_max = 0 N.m is out of range"),
        ("T_gen_max", -5.0, "T_gen_max = -5 N.m is out of range"),
        (
            "soc_regen",
            1.5,
            "soc_regen = 1.5 is out of range: must be >= 0 and <= 1",
        ),
        ("brake_gain", -2.0, "brake_gain = -2 is out of range"),
        (
            "break_off.tolerance",
            0.0,
            "break_off.tolerance = 0 m/s is out of range",
        ),
        (
            "break_off.duration",
            -1.0,
            "break_off.duration = -1 s is out of range",
        ),
        (
            "ramp.accel",
            0.0,
            "ramp.accel = 0 m/s2 is out of range: must be > 0 m/s2",
        ),
        ("ramp.decel", -1.0, "ramp.decel = -1 m/s2 is out of range"),
        (
            "solver.max_step",
            0.0,
            "solver.max_step = 0 s is out of range",
        ),
    ];
    for (name, value, want) in declared {
        let err = fmi_export::check_set::<crate::DriverFmu>(name, value).expect_err(name);
        assert!(err.starts_with(want), "{name} = {value}: {err}");
    }
    // Rules relating parameters: validate's, and Driver::new refuses the same.
    type Edit = fn(&mut Params);
    let cases: [(Edit, &str); 4] = [
        (
            |p| p.ramp_accel = 1e-310,
            "ramp.accel = 1e-310 is out of range: css_speed / ramp.accel must be a finite \
             ramp time",
        ),
        (
            |p| p.t_f = 1e-320,
            "T_f = 1e-320 is out of range: Kd / T_f must be finite",
        ),
        (
            |p| p.procedure = Procedure::Custom,
            "cycle_file = \"\" is out of range: procedure = custom needs a cycle file",
        ),
        (
            |p| {
                p.procedure = Procedure::Custom;
                p.cycle_file = "  ".into();
            },
            "cycle_file = \"\" is out of range: procedure = custom needs a cycle file",
        ),
    ];
    for (edit, want) in cases {
        let mut p = Params::default();
        edit(&mut p);
        assert_eq!(p.validate(), Err(want.to_string()));
        assert_eq!(
            Driver::new(p, Cycles::wltp(wltc(), None)),
            Err(want.to_string())
        );
    }
}

#[test]
fn driver_needs_the_traces_its_procedure_uses() {
    let custom = Params {
        procedure: Procedure::Custom,
        cycle_file: "mine.csv".into(),
        ..Params::default()
    };
    assert_eq!(
        Driver::new(custom, Cycles::wltp(wltc(), None)),
        Err("cycle_file = \"mine.csv\": procedure = custom needs its trace".to_string())
    );
    let short = parse_trace("time_s,speed_kmh\n0,0\n1500,0\n", "short.csv").unwrap();
    let wltc_proc = Params {
        procedure: Procedure::Wltc,
        ..Params::default()
    };
    assert_eq!(
        Driver::new(wltc_proc.clone(), Cycles::wltp(short.clone(), None)),
        Err("wltc_class3b.csv: the trace lasts 1500 s, the procedure needs 1800 s".into())
    );
    // Three phases fit in 1500 s.
    let three = Params {
        extra_high: false,
        ..wltc_proc
    };
    assert!(Driver::new(three, Cycles::wltp(short, None)).is_ok());
}

#[test]
fn bad_steps_are_errors_not_panics() {
    let d = Driver::new(Params::default(), Cycles::wltp(wltc(), None)).unwrap();
    let mut state = d.initial_state(0.0);
    for (v, soc, dt) in [
        (f64::NAN, 0.5, 0.1),
        (1.0, f64::INFINITY, 0.1),
        (1.0, 0.5, -0.1),
        (1.0, 0.5, f64::NAN),
    ] {
        let outcome = d.step(&mut state, &inputs(v, soc), dt);
        assert!(matches!(outcome, StepOutcome::Err(_)), "{outcome:?}");
    }
    assert_eq!(state, d.initial_state(0.0));
    // Zero-length steps are fine and change nothing.
    assert_eq!(
        d.step(&mut state, &inputs(1.0, 0.5), 0.0),
        StepOutcome::Continue
    );
    assert_eq!(state.time, 0.0);
    // A custom trace with points 1e-9 s apart, repeated, cannot hang a step: it ends
    // with an error once the event budget is spent.
    let tiny = custom_driver(
        Params {
            repeat: true,
            ..Params::default()
        },
        "time_s,speed_mps\n0,0\n0.000000001,0\n",
    );
    let mut state = tiny.initial_state(0.0);
    let outcome = tiny.step(&mut state, &inputs(0.0, 0.5), 0.01);
    assert!(matches!(outcome, StepOutcome::Err(_)), "{outcome:?}");
}
