//! The procedures, end conditions and break-off, driven the way the runtime drives the
//! driver: communication steps of h with the inputs held, split into ceil(h / max_step)
//! equal internal steps. The "vehicle" is scripted (mostly v = v_ref at each
//! communication point), so every expected time and distance is known independently.

use fmu_driver::physics::*;

mod common;

use common::*;

#[test]
fn wltc_once_then_stop_and_hold() {
    for extra_high in [true, false] {
        let params = Params {
            procedure: Procedure::Wltc,
            extra_high,
            ..Params::default()
        };
        let end = if extra_high { 1800.0 } else { 1477.0 };
        let d = driver(params, None);
        let samples = run(&d, 0.5, end + 10.0, follow(0.5));
        let trace = wltc();
        for s in &samples {
            assert_eq!(s.out.segment, 0);
            assert_eq!(s.out.finished, s.time >= end, "finished at {}", s.time);
            // On the grid of whole seconds the reference is the trace point itself.
            if s.time < end && s.time.fract() == 0.0 {
                assert_eq!(s.out.v_ref, trace.speeds()[s.time as usize]);
            }
            assert_eq!(s.out.grade, 0.0);
        }
        let last = samples.last().unwrap();
        assert!((last.out.t_finished - end).abs() < T_TOL);
        // v held at v_ref(t_k) over each step integrates the trace exactly: the left sums
        // telescope to the trapezoid, and every kink lies on the 0.5 s grid.
        let exact = trapezoid(&trace, 0.0, end);
        assert!(
            (last.out.s_finished - exact).abs() < S_TOL,
            "{}",
            last.out.s_finished
        );
        assert!((if extra_high { 23266.2778 } else { 15012.1389 } - exact).abs() < 1e-3);
        assert_eq!(last.out.v_ref, 0.0);
        assert_eq!(last.out.segment, 0);

        // Finished: no traction; a rolling car is braked (PID restarted at the finish:
        // -Kp v = -1000 N.m saturates at -T_gen_max, times brake_gain 2), a stopped car
        // is held without push.
        let mut state = last.state.clone();
        let rolling = Inputs {
            v: 5.0,
            soc: 0.5,
            depleted: false,
        };
        let out = d.outputs(&state, &rolling);
        assert_eq!((out.t_ref, out.t_brake), (0.0, 800.0));
        assert_eq!(d.step(&mut state, &rolling, 0.05), StepOutcome::Continue);
        let stopped = Inputs { v: 0.0, ..rolling };
        let mut out = d.outputs(&state, &stopped);
        for _ in 0..100 {
            assert_eq!(d.step(&mut state, &stopped, 0.05), StepOutcome::Continue);
            out = d.outputs(&state, &stopped);
            assert_eq!(out.t_ref, 0.0);
            assert!(out.t_brake >= 0.0);
        }
        assert!(out.finished);
    }
}

#[test]
fn city_repeats_until_the_end_condition() {
    let d = driver(Params::default(), None);
    let samples = run(&d, 0.5, 3200.0, follow(0.5));
    let starts = segment_starts(&samples);
    let want = [(0, 0.0), (1, 1022.0), (2, 2044.0), (3, 3066.0)];
    assert_eq!(starts.len(), want.len());
    for ((seg, t), (wseg, wt)) in starts.iter().zip(want) {
        assert_eq!(*seg, wseg);
        assert!((t - wt).abs() < T_TOL, "segment {seg} starts at {t}");
    }
    let trace = wltc();
    for s in samples.iter().filter(|s| s.time.fract() == 0.0) {
        let into_cycle = s.time - 1022.0 * f64::from(s.out.segment);
        assert_eq!(s.out.v_ref, trace.speeds()[into_cycle.round() as usize]);
    }
    assert!(!samples.last().unwrap().out.finished);
    // Three whole city cycles by 3066 s (exact trace integral, see wltc test).
    let at = samples.iter().find(|s| s.time == 3066.0).unwrap();
    let exact = 3.0 * trapezoid(&trace, 0.0, 1022.0);
    assert!((at.out.distance - exact).abs() < S_TOL);
}

#[test]
fn consecutive_alternates_wltc_and_city() {
    for extra_high in [true, false] {
        let params = Params {
            procedure: Procedure::Consecutive,
            extra_high,
            ..Params::default()
        };
        let w = if extra_high { 1800.0 } else { 1477.0 };
        let d = driver(params.clone(), None);
        let samples = run(&d, 0.5, 2.0 * (w + 1022.0) + 100.0, follow(0.5));
        let starts = segment_starts(&samples);
        let want = [0.0, w, w + 1022.0, 2.0 * w + 1022.0, 2.0 * (w + 1022.0)];
        assert_eq!(starts.len(), want.len());
        for (k, ((seg, t), wt)) in starts.iter().zip(want).enumerate() {
            assert_eq!(*seg, k as i32);
            assert!((t - wt).abs() < T_TOL, "segment {seg} starts at {t}");
            let kind = params.segment_kind(*seg);
            let expected = if k % 2 == 0 {
                SegmentKind::Wltc
            } else {
                SegmentKind::City
            };
            assert_eq!(kind, Some(expected));
        }
    }
}

#[test]
fn custom_once_or_repeated_with_grade() {
    let text = "time_s,speed_kmh,grade_percent\n0,0,0\n4,36,2\n10,0,-4\n";
    for repeat in [false, true] {
        let params = Params {
            procedure: Procedure::Custom,
            cycle_file: "custom.csv".into(),
            repeat,
            ..Params::default()
        };
        let d = driver(params, custom(text));
        let samples = run(&d, 0.25, 35.0, follow(0.5));
        let starts = segment_starts(&samples);
        let finished = samples.last().unwrap().out.finished;
        if repeat {
            assert_eq!(starts.len(), 4);
            for (k, (seg, t)) in starts.iter().enumerate() {
                assert_eq!(*seg, k as i32);
                assert!((t - 10.0 * k as f64).abs() < T_TOL);
            }
            assert!(!finished);
        } else {
            assert_eq!(starts.len(), 1);
            assert!(finished);
            assert!((samples.last().unwrap().out.t_finished - 10.0).abs() < T_TOL);
        }
        // Grade interpolated like the speed: at 2 s halfway between 0 and atan(0.02), at
        // 7 s halfway between atan(0.02) and atan(-0.04); rounding only.
        let at = |t: f64| samples.iter().find(|s| s.time == t).unwrap();
        assert!((at(2.0).out.grade - 0.5 * 0.02_f64.atan()).abs() < 1e-15);
        let mid = 0.5 * (0.02_f64.atan() + (-0.04_f64).atan());
        assert!((at(7.0).out.grade - mid).abs() < 1e-15);
        assert!((at(2.0).out.v_ref - 5.0).abs() < 1e-12);
        if !repeat {
            assert_eq!(at(20.0).out.grade, 0.0);
        }
    }
}

fn stp_params(css_m_duration: f64) -> Params {
    Params {
        procedure: Procedure::Stp,
        css_m_duration,
        ..Params::default()
    }
}

#[test]
fn stp_with_fixed_css_m_and_depletion_end() {
    let params = stp_params(100.0);
    let v_css = params.css_speed;
    let up = v_css / params.ramp_accel;
    let down = v_css / params.ramp_decel;
    let d = driver(params, None);
    let ds = 1800.0 + 1022.0;
    let css_m = up + 100.0 + down;
    let t_depletion = 2.0 * ds + css_m + 300.0;
    let samples = run(&d, 0.5, t_depletion + 20.0, |t, v_ref, _| Inputs {
        v: v_ref,
        soc: 0.5,
        depleted: t >= t_depletion - 1e-6,
    });
    let starts = segment_starts(&samples);
    let want = [
        0.0,
        1800.0,
        ds,
        ds + css_m,
        ds + css_m + 1800.0,
        2.0 * ds + css_m,
    ];
    assert_eq!(starts.len(), want.len());
    for (k, ((seg, t), wt)) in starts.iter().zip(want).enumerate() {
        assert_eq!(*seg, k as i32);
        assert!(
            (t - wt).abs() < T_TOL,
            "segment {seg} starts at {t}, want {wt}"
        );
    }
    // The CSS_M reference: ramp, hold, ramp (1e-9: rounding of times ~3000 s).
    let v_ref_at = |t: f64| {
        samples
            .iter()
            .find(|s| (s.time - t).abs() < 1e-6)
            .map(|s| s.out.v_ref)
            .unwrap()
    };
    assert!((v_ref_at(ds + 20.0) - 20.0 * 0.5).abs() < 1e-9);
    assert!((v_ref_at((ds + up + 50.0).round()) - v_css).abs() < 1e-9);
    let into_down = (ds + up + 100.0 + 20.0).round();
    let want = v_css - 0.5 * (into_down - (ds + up + 100.0));
    assert!((v_ref_at(into_down) - want).abs() < 1e-9);
    // CSS_E holds until the end condition, which comes at the communication point where
    // depleted is first true.
    let css_e = 2.0 * ds + css_m;
    assert!((v_ref_at((css_e + up + 100.0).round()) - v_css).abs() < 1e-9);
    let last = samples.last().unwrap();
    assert!(last.out.finished);
    assert!((last.out.t_depleted - t_depletion).abs() < 0.5 + T_TOL);
    assert_eq!(last.out.t_finished, last.out.t_depleted);
    assert_eq!(last.out.segment, 5);
    let seen = samples.iter().find(|s| s.inputs.depleted).unwrap();
    assert_eq!(last.out.t_depleted, seen.time);
    assert_eq!(last.out.s_depleted, seen.out.distance);
}

/// The automatic CSS_M: soc falls linearly with the distance driven (a battery whose
/// draw is proportional to distance), so DS2 draws exactly what DS1 drew and the ramp
/// down draws its distance times the hold's rate: CSS_E must start with 10 % left.
#[test]
fn stp_automatic_css_m_leaves_the_energy_fraction_for_css_e() {
    let params = stp_params(0.0);
    let fraction = params.css_energy_fraction;
    let d = driver(params, None);
    // 1 per 80 km: DS1 + DS2 ~ 62 km, leaving ~10 km of CSS_M hold to reach 10 %.
    let k = 1.0 / 80_000.0;
    let h = 0.1;
    let samples = run(&d, h, 9000.0, |_, v_ref, s| Inputs {
        v: v_ref,
        soc: 1.0 - k * s,
        depleted: false,
    });
    let starts = segment_starts(&samples);
    assert_eq!(
        starts.iter().map(|s| s.0).collect::<Vec<_>>(),
        vec![0, 1, 2, 3, 4, 5]
    );
    // The rule at the decision: the first communication point where the estimate falls
    // to the fraction (ds1 drop and hold rate are exactly k x distance here).
    let css_m: Vec<&Sample> = samples.iter().filter(|s| s.out.segment == 2).collect();
    let ds1_drop = 1.0 - css_m[0].state.ds1_soc_end.unwrap();
    let ds1_distance = css_m[0].out.distance;
    assert!((ds1_drop - k * ds1_distance).abs() < 1e-12);
    let v_css = d.params().css_speed;
    let ramp_down_distance = 0.5 * v_css * v_css / d.params().ramp_decel;
    let estimate = |s: &Sample| s.inputs.soc - ds1_drop - k * ramp_down_distance;
    let decided = css_m
        .iter()
        .position(|s| s.state.css_hold_end.is_some())
        .unwrap();
    // The decision is taken inside the step that starts at the first point satisfying the
    // rule, so the state shows it from the next point on.
    assert!(estimate(css_m[decided - 1]) <= fraction);
    assert!(estimate(css_m[decided - 2]) > fraction);
    // The outcome: soc at the start of CSS_E. Three sources of error, all from the
    // communication step h: the decision lags the exact crossing by under one step
    // (v_css h = 2.8 m); v held at the start of each step overruns the ramp-down's
    // distance by v_css h / 2 = 1.4 m; DS2's kinks fall off the step grid (DS1's do not),
    // well under 0.5 m. Total < 4.7 m, i.e. k x 4.7 m < 6e-5 (seen: 3.5e-5).
    let css_e = samples.iter().find(|s| s.out.segment == 5).unwrap();
    let soc_at_css_e = 1.0 - k * css_e.state.distance;
    assert!(
        (soc_at_css_e - fraction).abs() < 6e-5,
        "soc at CSS_E start {soc_at_css_e}"
    );
    assert!(soc_at_css_e <= fraction + 1e-12);
}

fn constant_trace_driver(stop_on: StopOn, stop_on_finish: bool) -> Driver {
    let params = Params {
        procedure: Procedure::Custom,
        cycle_file: "custom.csv".into(),
        stop_on,
        stop_on_finish,
        ..Params::default()
    };
    driver(params, custom("time_s,speed_mps\n0,10\n200,10\n"))
}

#[test]
fn break_off_only_after_a_continuous_excursion_longer_than_the_duration() {
    let d = constant_trace_driver(StopOn::Depletion, false);
    // Excursions to 9 m/s (1 m/s > 0.556 m/s off): 3.5 s; two of 3 s separated by 0.2 s
    // back in the band; 3.9 s; then 4.5 s, which must latch 4 s into it.
    let out_of_band = |t: f64| {
        let inside = |a: f64, b: f64| t >= a - 1e-6 && t < b - 1e-6;
        inside(20.0, 23.5)
            || inside(40.0, 43.0)
            || inside(43.2, 46.2)
            || inside(60.0, 63.9)
            || inside(100.0, 104.5)
    };
    let samples = run(&d, 0.1, 150.0, |t, v_ref, _| Inputs {
        v: if out_of_band(t) { v_ref - 1.0 } else { v_ref },
        soc: 0.5,
        depleted: false,
    });
    // (At 104 s itself the latch may fall on either side of the point by rounding.)
    for s in samples.iter().filter(|s| (s.time - 104.0).abs() > 1e-6) {
        assert_eq!(s.out.break_off, s.time > 104.0, "at {} s", s.time);
    }
    let last = samples.last().unwrap();
    assert!((last.out.t_break_off - 104.0).abs() < T_TOL);
    // Distance by hand: 10 m/s except 9 m/s during 3.5 + 3 + 3 + 3.9 + 4 s before 104 s.
    let slow = 3.5 + 3.0 + 3.0 + 3.9 + 4.0;
    let want = 10.0 * 104.0 - slow;
    assert!((last.out.s_break_off - want).abs() < S_TOL);
    // stop_on = depletion: reported, not finished.
    assert!(!last.out.finished);
}

#[test]
fn break_off_is_located_inside_a_step_and_can_end_the_run() {
    let params = Params {
        procedure: Procedure::Custom,
        cycle_file: "ramp.csv".into(),
        stop_on: StopOn::BreakOff,
        stop_on_finish: true,
        ..Params::default()
    };
    // v_ref = t (1 m/s^2) while the car does not move: |v - v_ref| leaves the band at
    // t = tolerance, inside a 0.3 s step, and break-off follows 4 s later.
    let d = driver(params, custom("time_s,speed_mps\n0,0\n20,20\n"));
    let samples = run(&d, 0.3, 20.0, |_, _, _| Inputs {
        v: 0.0,
        soc: 0.5,
        depleted: false,
    });
    let mut state = samples.last().unwrap().state.clone();
    let inputs = samples.last().unwrap().inputs;
    let outcome = comm_step(&d, &mut state, &inputs, 0.3);
    let want = d.params().break_off_tolerance + d.params().break_off_duration;
    match outcome {
        StepOutcome::Stop { time } => assert!((time - want).abs() < T_TOL, "{time}"),
        other => panic!("expected a stop, got {other:?}"),
    }
    assert!((state.time - want).abs() < T_TOL);
    let out = d.outputs(&state, &inputs);
    assert!(out.finished && out.break_off);
    assert_eq!((out.t_finished, out.s_break_off), (out.t_break_off, 0.0));
    // A further step refuses to move past the stop.
    assert_eq!(
        d.step(&mut state, &inputs, 0.1),
        StepOutcome::Stop {
            time: out.t_finished
        }
    );
}

#[test]
fn depletion_is_always_reported_and_ends_only_when_selected() {
    for stop_on in [StopOn::Depletion, StopOn::BreakOff, StopOn::Either] {
        let params = Params {
            stop_on,
            ..Params::default()
        };
        let d = driver(params, None);
        let samples = run(&d, 0.5, 700.0, |t, v_ref, _| Inputs {
            v: v_ref,
            soc: 0.5,
            depleted: t >= 500.0,
        });
        let last = samples.last().unwrap();
        assert_eq!(last.out.t_depleted, 500.0);
        let at_500 = samples.iter().find(|s| s.time == 500.0).unwrap();
        assert_eq!(last.out.s_depleted, at_500.out.distance);
        assert_eq!(last.out.finished, stop_on != StopOn::BreakOff);
        assert!(!last.out.break_off);
        if last.out.finished {
            assert_eq!(last.out.t_finished, 500.0);
            // The depleted input acts at the next step, not as feedthrough.
            assert!(!at_500.out.finished);
        }
    }
}
