//! Battery physics against independent truth: closed forms of the constant-current response
//! written out here from model.md, roots found here by bisection, path-independent energy
//! integrals, and the energy balance.

// Tests read best as edits of the Mamba defaults.
#![allow(clippy::field_reassign_with_default)]

use fmi_export::check_set;
use fmu_battery::physics::{
    outputs, solve_bus, step, Inputs, OcvFit, Outputs, Params, State, StepOutcome,
};
use fmu_battery::Battery;

/// What the runtime does with a communication step: n = ceil(h / max_step) equal internal steps.
fn communication_step(p: &Params, s: &mut State, inputs: &Inputs, h: f64) -> StepOutcome {
    let n = (h / p.max_step).ceil().max(1.0) as usize;
    let dt = h / n as f64;
    for _ in 0..n {
        let outcome = step(p, s, inputs, dt);
        if outcome != StepOutcome::Continue {
            return outcome;
        }
    }
    StepOutcome::Continue
}

/// No auxiliaries, no cable: the pack current is exactly the load current.
fn ideal_params() -> Params {
    let mut p = Params::default();
    p.aux.p_lv = 0.0;
    p.aux.p_hv = 0.0;
    p.cable.length = 0.0;
    p
}

fn out(p: &Params, s: &State, inputs: &Inputs) -> Outputs {
    outputs(p, s, inputs).expect("bus solvable in this test")
}

fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// Pack-level constants computed from the raw parameters, independently of `Params::pack`.
struct Truth {
    n_s: f64,
    q: f64,
    r_s: f64,
    rc: [(f64, f64); 2], // (R, tau) of the short- and long-time pairs
    fit: OcvFit,
}

impl Truth {
    fn new(p: &Params) -> Self {
        let ratio = f64::from(p.n_s) / f64::from(p.n_p);
        let c = &p.cell;
        let tau = |r: f64, cap: f64| (ratio * r) * (cap / ratio);
        Self {
            n_s: f64::from(p.n_s),
            q: f64::from(p.n_p) * c.capacity * 3600.0,
            r_s: ratio * c.r_series,
            rc: [
                (ratio * c.r_ts, tau(c.r_ts, c.c_ts)),
                (ratio * c.r_tl, tau(c.r_tl, c.c_tl)),
            ],
            fit: p.ocv.clone(),
        }
    }

    fn ocv_pack(&self, soc: f64) -> f64 {
        let f = &self.fit;
        let x = (soc - f.x_mean) / f.x_scale;
        self.n_s * (f.a0 * (f.a1 * x).exp() + f.a2 * (f.a3 * x).exp())
    }

    /// Antiderivative of OCV_pack in SOC: E_ocv = Q (G(soc_start) - G(soc_end)) along any path.
    fn ocv_antiderivative(&self, soc: f64) -> f64 {
        let f = &self.fit;
        let x = (soc - f.x_mean) / f.x_scale;
        self.n_s * f.x_scale * (f.a0 / f.a1 * (f.a1 * x).exp() + f.a2 / f.a3 * (f.a3 * x).exp())
    }

    fn soc(&self, soc0: f64, i: f64, t: f64) -> f64 {
        soc0 - i * t / self.q
    }

    /// RC voltage from rest under constant current i.
    fn v_rc(&self, k: usize, i: f64, t: f64) -> f64 {
        let (r, tau) = self.rc[k];
        i * r * -(-t / tau).exp_m1()
    }

    fn v_terminal(&self, soc0: f64, i: f64, t: f64) -> f64 {
        self.ocv_pack(self.soc(soc0, i, t)) - i * self.r_s - self.v_rc(0, i, t) - self.v_rc(1, i, t)
    }

    /// Series plus both RC resistor losses from rest, integral of i^2 R + v^2 / R.
    fn internal_loss(&self, i: f64, t: f64) -> f64 {
        let rc: f64 = self
            .rc
            .iter()
            .map(|&(r, tau)| {
                let e1 = -(-t / tau).exp_m1();
                let e2 = -(-2.0 * t / tau).exp_m1();
                i * i * r * (t - 2.0 * tau * e1 + 0.5 * tau * e2)
            })
            .sum();
        i * i * self.r_s * t + rc
    }

    /// First time the terminal voltage is below `v_min` under constant current from rest:
    /// a 1 s scan, then 200 bisections.
    fn depletion_time(&self, soc0: f64, i: f64, v_min: f64) -> f64 {
        let below = |t: f64| self.v_terminal(soc0, i, t) < v_min;
        let mut hi = 1.0;
        while !below(hi) {
            hi += 1.0;
            assert!(hi < 1e5, "no depletion found");
        }
        let mut lo = hi - 1.0;
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if below(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }
}

/// E_ocv minus everything it went into, relative to the largest flow.
fn balance_residual(o: &Outputs) -> f64 {
    let sinks = [
        o.e_loss_internal,
        o.e_loss_cable,
        o.e_aux,
        o.e_load,
        o.e_rc_stored,
        o.e_hvac,
    ];
    let scale = sinks.iter().fold(o.e_ocv.abs(), |m, v| m.max(v.abs()));
    (o.e_ocv - sinks.iter().sum::<f64>()).abs() / scale
}

#[test]
fn constant_current_discharge_matches_closed_forms() {
    let i_load = Inputs {
        i_load_1: 100.0,
        i_load_2: 50.0,
        ..Inputs::default()
    };
    let i = i_load.i_load();
    // (communication step, max step): equal, splitting, and step larger than both time constants.
    let cases = [
        (0.01, 0.01),
        (0.1, 0.01),
        (0.1, 0.1),
        (1.0, 1.0),
        (1.0, 0.1),
        (10.0, 10.0),
        (10.0, 1.0),
    ];
    for (h, max_step) in cases {
        let mut p = ideal_params();
        p.max_step = max_step;
        let truth = Truth::new(&p);
        let mut s = State::initial(&p, 0.0);
        let end: f64 = 200.0;
        let n = (end / h).round() as usize;
        for k in 1..=n {
            assert_eq!(
                communication_step(&p, &mut s, &i_load, h),
                StepOutcome::Continue
            );
            let t = k as f64 * h;
            if k % (n / 20).max(1) != 0 {
                continue;
            }
            // 1e-9: the update is the exact solution, so only rounding accumulates, about
            // 1e-16 per internal step over at most 20 000 steps.
            let o = out(&p, &s, &i_load);
            let ctx = format!("h = {h}, max_step = {max_step}, t = {t}");
            assert!(rel_err(s.soc, truth.soc(p.soc_0, i, t)) < 1e-9, "soc {ctx}");
            assert!(rel_err(s.v_ts, truth.v_rc(0, i, t)) < 1e-9, "v_ts {ctx}");
            assert!(rel_err(s.v_tl, truth.v_rc(1, i, t)) < 1e-9, "v_tl {ctx}");
            assert!(
                rel_err(o.v_terminal, truth.v_terminal(p.soc_0, i, t)) < 1e-9,
                "v_term {ctx}"
            );
            assert!(rel_err(o.i_batt, i) < 1e-15, "i_batt {ctx}");
        }
        let soc_end = truth.soc(p.soc_0, i, end);
        let e_ocv =
            truth.q * (truth.ocv_antiderivative(p.soc_0) - truth.ocv_antiderivative(soc_end));
        // 1e-9 as above; the antiderivative difference loses only ~30x to cancellation.
        assert!(rel_err(s.e_ocv, e_ocv) < 1e-9, "E_ocv h = {h}");
        assert!(
            rel_err(s.e_loss_internal, truth.internal_loss(i, end)) < 1e-9,
            "E_loss h = {h}"
        );
        assert_eq!(s.e_loss_cable, 0.0);
        assert_eq!(s.e_aux, 0.0);
        // Energy into the loads, i times the integral of the terminal voltage, in closed form.
        let rc_integral: f64 = truth
            .rc
            .iter()
            .map(|&(r, tau)| i * r * (end + tau * (-end / tau).exp_m1()))
            .sum();
        let e_load = e_ocv - i * i * truth.r_s * end - i * rc_integral;
        assert!(rel_err(s.e_load, e_load) < 1e-9, "E_load h = {h}");
    }
}

fn check_depletion(p: &Params, soc_0: f64, i: f64, h: f64) {
    let mut p = p.clone();
    p.soc_0 = soc_0;
    let truth = Truth::new(&p);
    let v_min = f64::from(p.n_s) * p.cell.v_min;
    let t_star = truth.depletion_time(soc_0, i, v_min);
    let inputs = Inputs {
        i_load_1: i,
        i_load_2: 0.0,
        ..Inputs::default()
    };

    // Stopping: the step ends at the located crossing.
    let mut s = State::initial(&p, 0.0);
    let outcome = loop {
        match communication_step(&p, &mut s, &inputs, h) {
            StepOutcome::Continue => assert!(s.time < t_star + h, "ran past the crossing"),
            other => break other,
        }
    };
    let StepOutcome::Depleted { time } = outcome else {
        panic!("{outcome:?}")
    };
    // 1e-6 s (the brief's bound); the bisection itself resolves ~1e-12 s, and the time
    // accumulated over a few hundred steps is good to ~1e-13 s.
    assert!(
        (time - t_star).abs() < 1e-6,
        "depletion at {time}, truth {t_star}, h = {h}"
    );
    assert_eq!(s.time, time);
    assert!(s.depleted && s.t_depleted == Some(time));
    // 1e-9: the state at the stop is the exact solution at the located time.
    assert!(rel_err(s.soc, truth.soc(soc_0, i, time)) < 1e-9);
    let o = out(&p, &s, &inputs);
    assert!(o.depleted && o.v_terminal <= v_min);
    // 1e-12 relative: rounding only, as in the varying-profile balance test.
    assert!(
        balance_residual(&o) < 1e-12,
        "balance {}",
        balance_residual(&o)
    );
    // Latched and stopped: further steps do nothing.
    let frozen = s.clone();
    assert_eq!(
        step(&p, &mut s, &inputs, 0.5),
        StepOutcome::Depleted { time }
    );
    assert_eq!(s, frozen);

    // Not stopping: flagged at the same time, integration goes on to the end of the step.
    p.stop_on_depletion = false;
    let mut s = State::initial(&p, 0.0);
    // Up to the end of the step holding the crossing (past the knee the OCV fit collapses).
    let steps = (t_star / h).floor() as usize + 1;
    for _ in 0..steps {
        assert_eq!(
            communication_step(&p, &mut s, &inputs, h),
            StepOutcome::Continue
        );
    }
    let t_end = steps as f64 * h;
    assert!(s.depleted);
    assert!((s.t_depleted.unwrap_or(f64::NAN) - t_star).abs() < 1e-6);
    assert!(rel_err(s.soc, truth.soc(soc_0, i, t_end)) < 1e-9);
    assert!(rel_err(s.v_tl, truth.v_rc(1, i, t_end)) < 1e-9);
}

#[test]
fn end_of_discharge_time_matches_an_independent_root() {
    // Crossing inside a step of several internal steps, of one step, and of a step longer than
    // the short time constant.
    check_depletion(&ideal_params(), 0.2, 300.0, 1.0);
    check_depletion(&ideal_params(), 0.15, 120.0, 0.05);
    let mut p = ideal_params();
    p.max_step = 20.0;
    check_depletion(&p, 0.12, 200.0, 20.0);
}

#[test]
fn uncentred_ocv_fit_is_selectable_by_parameters() {
    let mut p = ideal_params();
    p.ocv.a0 = 3.278;
    p.ocv.a1 = 0.2279;
    p.ocv.a2 = -0.7642;
    p.ocv.a3 = -49.0;
    p.ocv.x_mean = 0.0;
    p.ocv.x_scale = 1.0;
    assert_eq!(p.ocv, OcvFit::init_script());
    assert_ne!(p.ocv, Params::default().ocv);
    for soc in [0.0f64, 0.01, 0.1, 0.5, 1.0] {
        let expected = 3.278 * (0.2279 * soc).exp() - 0.7642 * (-49.0 * soc).exp();
        // A few ulps: the same expression, evaluated through (soc - 0) / 1.
        assert!(rel_err(p.ocv_cell(soc), expected) < 1e-15, "soc {soc}");
        assert!(rel_err(p.ocv_pack(soc), 42.0 * expected) < 1e-15);
    }
    // This fit reaches 2.5 V per cell only just above SOC 0, so discharge from 0.1.
    check_depletion(&p, 0.1, 150.0, 1.0);
}

#[test]
fn published_ocv_fit_values() {
    let p = Params::default();
    for soc in [0.05f64, 0.3, 0.8, 1.0] {
        let x = (soc - 0.4983) / 0.2503;
        let expected = 3.672 * (0.06615 * x).exp() - 1.907e-11 * (-14.22 * x).exp();
        assert!(rel_err(p.ocv_cell(soc), expected) < 1e-15, "soc {soc}");
    }
    // E_nom = 42 * 48 * 2.9 Ah * 3.6 V = 21.047 kWh; exact to rounding.
    assert!(rel_err(p.e_nom(), 42.0 * 48.0 * 2.9 * 3.6 * 3600.0) < 1e-15);
    // R_cable = 1.68e-8 * 8 / 95e-6 = 1.4147 mohm.
    assert!(rel_err(p.r_cable(), 1.68e-8 * 8.0 / 95e-6) < 1e-15);
}

#[test]
fn already_below_at_the_start_stops_at_the_start() {
    let mut p = Params::default();
    p.soc_0 = 0.075;
    let inputs = Inputs {
        i_load_1: 900.0,
        i_load_2: 0.0,
        ..Inputs::default()
    };
    let mut s = State::initial(&p, 12.5);
    let before = out(&p, &s, &inputs);
    assert!(
        before.v_ocv > p.v_min_pack(),
        "precondition: open-circuit above V_min"
    );
    assert!(
        before.v_terminal < p.v_min_pack(),
        "precondition: loaded below V_min"
    );
    assert_eq!(
        step(&p, &mut s, &inputs, 1.0),
        StepOutcome::Depleted { time: 12.5 }
    );
    assert!(s.depleted && s.t_depleted == Some(12.5));
    let mut expected = State::initial(&p, 12.5);
    expected.depleted = true;
    expected.t_depleted = Some(12.5);
    assert_eq!(s, expected);
}

/// Independent high root of v^2 - b v + P R = 0 by bisection on [b/2, b].
fn bus_root_by_bisection(b: f64, p_r: f64) -> f64 {
    let f = |v: f64| v * v - b * v + p_r;
    let (mut lo, mut hi) = (0.5 * b, b);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

#[test]
fn bus_loop_is_solved_exactly_on_the_high_root() {
    let mut p = Params::default();
    p.aux.p_hv = 3000.0;
    let p_aux = 100.0 / 0.92 + 3000.0;
    let truth = Truth::new(&p);
    let r_cable = 1.68e-8 * 8.0 / 95e-6;
    let mut s = State::initial(&p, 0.0);
    for (soc, v_ts, v_tl) in [(1.0, 0.0, 0.0), (0.5, 1.7, -0.6), (0.1, -2.0, 3.0)] {
        s.soc = soc;
        s.v_ts = v_ts;
        s.v_tl = v_tl;
        for i_load in [-400.0, -50.0, 0.0, 60.0, 350.0] {
            let inputs = Inputs {
                i_load_1: 0.25 * i_load,
                i_load_2: 0.75 * i_load,
                ..Inputs::default()
            };
            let o = out(&p, &s, &inputs);
            let ctx = format!("soc {soc}, i_load {i_load}");
            // 1e-9 (brief); in fact a few ulps, since i_aux = P / v_bus by construction.
            assert!(rel_err(o.v_bus * o.i_aux, p_aux) < 1e-9, "power {ctx}");
            let e = truth.ocv_pack(soc) - v_ts - v_tl;
            let v_term = e - o.i_batt * truth.r_s;
            // The defining relations, to 1e-12 relative (rounding of a handful of operations).
            assert!(rel_err(o.v_terminal, v_term) < 1e-12, "v_term {ctx}");
            assert!(
                rel_err(o.v_bus, o.v_terminal - o.i_batt * r_cable) < 1e-12,
                "cable {ctx}"
            );
            assert!(rel_err(o.i_batt, i_load + o.i_aux) < 1e-12, "kcl {ctx}");
            let root = bus_root_by_bisection(
                e - i_load * (truth.r_s + r_cable),
                p_aux * (truth.r_s + r_cable),
            );
            // 1e-9: both are the same root to rounding; the low root is ~1e5 times smaller.
            assert!(rel_err(o.v_bus, root) < 1e-9, "root {ctx}");
        }
    }
}

#[test]
fn auxiliaries_draw_nothing_before_t_on_and_the_step_splits_there() {
    let mut p = Params::default();
    p.aux.t_on = 0.7;
    let inputs = Inputs {
        i_load_1: 80.0,
        i_load_2: 20.0,
        ..Inputs::default()
    };
    let s0 = State::initial(&p, 0.0);
    assert_eq!(out(&p, &s0, &inputs).i_aux, 0.0);
    let mut at_on = s0.clone();
    at_on.time = 0.7;
    assert!(out(&p, &at_on, &inputs).i_aux > 0.0);

    let mut whole = s0.clone();
    assert_eq!(step(&p, &mut whole, &inputs, 2.0), StepOutcome::Continue);
    let mut split = s0.clone();
    assert_eq!(step(&p, &mut split, &inputs, 0.7), StepOutcome::Continue);
    assert_eq!(step(&p, &mut split, &inputs, 1.3), StepOutcome::Continue);
    // 1e-12: identical operations up to the rounding of 2 - 0.7 against 1.3.
    for (a, b) in [
        (whole.soc, split.soc),
        (whole.v_ts, split.v_ts),
        (whole.e_aux, split.e_aux),
        (whole.e_load, split.e_load),
    ] {
        assert!(rel_err(a, b) < 1e-12, "{a} vs {b}");
    }
    // The auxiliaries ran 1.3 s; holding i_aux over the step changes E_aux by the relative bus
    // drift within it, about (100 A / 800 F) * 1.3 s / 170 V ~ 1e-3, hence 2e-3.
    let p_aux = 100.0 / 0.92;
    assert!(
        rel_err(whole.e_aux, p_aux * 1.3) < 2e-3,
        "E_aux {}",
        whole.e_aux
    );
}

#[test]
fn energy_balance_closes_over_a_varying_profile_with_regeneration() {
    let mut p = Params::default();
    p.soc_0 = 0.9;
    p.aux.p_hv = 400.0;
    p.aux.t_on = 1.3;
    let truth = Truth::new(&p);
    let mut s = State::initial(&p, 0.0);
    let mut t = 0.0;
    let mut k = 0usize;
    let mut saw_regen = false;
    let mut worst: f64 = 0.0;
    while t < 1800.0 {
        // Irregular communication steps, some split into several internal steps.
        let h = [0.1, 0.05, 2.5, 0.3][k % 4];
        let i_load = 60.0
            + 150.0 * (t / 97.0 * std::f64::consts::TAU).sin()
            + 80.0 * (t / 31.0 * std::f64::consts::TAU).sin().signum();
        saw_regen |= i_load < -100.0;
        let inputs = Inputs {
            i_load_1: 0.6 * i_load,
            i_load_2: 0.4 * i_load,
            ..Inputs::default()
        };
        assert_eq!(
            communication_step(&p, &mut s, &inputs, h),
            StepOutcome::Continue
        );
        t += h;
        k += 1;
        worst = worst.max(balance_residual(&out(&p, &s, &inputs)));
    }
    assert!(saw_regen);
    // 1e-12 (the brief asks 1e-9): each closed form is exact, so the residual is rounding
    // only, at most ~1e-16 per step relative to the running totals over ~1500 steps (seen: 3e-15).
    assert!(worst < 1e-12, "worst balance residual {worst:e}");
    // E_ocv is path independent: Q times the OCV integral between the end SOCs, to 1e-9.
    let e_ocv = truth.q * (truth.ocv_antiderivative(p.soc_0) - truth.ocv_antiderivative(s.soc));
    assert!(
        rel_err(s.e_ocv, e_ocv) < 1e-9,
        "E_ocv {} vs {e_ocv}",
        s.e_ocv
    );
    assert!(s.e_loss_internal > 0.0 && s.e_loss_cable > 0.0 && s.e_aux > 0.0);
}

#[test]
fn tiny_and_zero_currents_integrate_without_cancellation() {
    let p = ideal_params();
    let truth = Truth::new(&p);
    for i in [0.0, 1e-12, -1e-9] {
        let inputs = Inputs {
            i_load_1: i,
            i_load_2: 0.0,
            ..Inputs::default()
        };
        let mut s = State::initial(&p, 0.0);
        assert_eq!(step(&p, &mut s, &inputs, 1.0), StepOutcome::Continue);
        // The SOC moves by i/Q ~ 1e-18, so E_ocv = i OCV(soc_0) h to 1e-13 relative; a
        // difference of antiderivatives would have lost every digit.
        let expected = i * truth.ocv_pack(p.soc_0) * 1.0;
        if i == 0.0 {
            assert_eq!(s.e_ocv, 0.0);
        } else {
            assert!(
                rel_err(s.e_ocv, expected) < 1e-13,
                "i {i}: {} vs {expected}",
                s.e_ocv
            );
        }
        assert!(s.e_loss_internal >= 0.0 && s.e_loss_internal < 1e-15);
    }
}

#[test]
fn zero_step_is_a_no_op_and_bad_steps_are_refused() {
    let p = Params::default();
    let inputs = Inputs {
        i_load_1: 50.0,
        i_load_2: 50.0,
        ..Inputs::default()
    };
    let mut s = State::initial(&p, 3.0);
    let before = s.clone();
    assert_eq!(step(&p, &mut s, &inputs, 0.0), StepOutcome::Continue);
    assert_eq!(s, before);
    for dt in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(step(&p, &mut s, &inputs, dt), StepOutcome::Err(_)),
            "dt {dt}"
        );
        assert_eq!(s, before);
    }
}

#[test]
fn load_beyond_the_deliverable_power_is_an_error_not_nan() {
    let p = Params::default();
    let mut s = State::initial(&p, 0.0);
    // 176 V behind ~18 mohm delivers at most ~430 kW: 1e5 A is far beyond.
    let inputs = Inputs {
        i_load_1: 1e5,
        i_load_2: 0.0,
        ..Inputs::default()
    };
    let err = outputs(&p, &s, &inputs).expect_err("no bus solution");
    assert!(err.contains("deliverable power"), "{err}");
    assert!(solve_bus(&p, &s, 1e5, 0.0).is_err());
    let before = s.clone();
    let StepOutcome::Err(msg) = step(&p, &mut s, &inputs, 0.5) else {
        panic!("expected Err")
    };
    assert!(msg.contains("deliverable power"), "{msg}");
    assert_eq!(s, before);
}

#[test]
fn each_parameter_range_is_the_tables_and_validate_relates_parameters() {
    assert_eq!(Params::default().validate(), Ok(()));
    let mut zero_cable = Params::default();
    zero_cable.cable.length = 0.0;
    assert_eq!(zero_cable.validate(), Ok(()));

    // Single parameters: refused by their declared range, naming variable, value and range.
    let declared: [(&str, f64); 20] = [
        ("cell.capacity", 0.0),
        ("cell.capacity", f64::NAN),
        ("aux.eta_dcdc", 1.1),
        ("aux.eta_dcdc", 0.0),
        ("N_s", 0.0),
        ("N_p", -3.0),
        ("cable.length", -1.0),
        ("cable.area", 0.0),
        ("cable.resistivity", -1e-8),
        ("cell.R_series", -0.01),
        ("cell.R_ts", 0.0),
        ("cell.C_tl", -1.0),
        ("cell.C_ts", f64::INFINITY),
        ("soc_0", 1.5),
        ("solver.max_step", 0.0),
        ("aux.P_LV", -5.0),
        ("aux.t_on", -1.0),
        ("ocv.a0", f64::NAN),
        ("cell.V_min", -1.0),
        ("i_load_1", 2e5),
    ];
    for (name, value) in declared {
        let err = check_set::<Battery>(name, value).expect_err(name);
        let shown = if value.is_nan() {
            "NaN".to_string()
        } else if value.is_infinite() {
            "inf".to_string()
        } else {
            fmi_export::format_real(value)
        };
        assert!(
            err.starts_with(&format!("{name} = {shown}"))
                && (err.contains("out of range: must be") || err.contains("not a finite number")),
            "{name} = {value}: {err}"
        );
    }
    assert_eq!(check_set::<Battery>("soc_0", 1.0), Ok(()));
    assert_eq!(check_set::<Battery>("cable.length", 0.0), Ok(()));

    // Rules relating parameters (and x_scale != 0, which no range can say): validate's.
    type Edit = fn(&mut Params);
    let cases: [(Edit, &str); 5] = [
        (|p| p.ocv.x_scale = 0.0, "ocv.x_scale = 0"),
        (
            |p| p.cell.v_min = 3.6,
            "cell.V_min = 3.6 is out of range: must be below cell.V_nom = 3.6 V",
        ),
        // The published fit is negative at SOC 0: no pack can start there.
        (|p| p.soc_0 = 0.0, "soc_0 = 0"),
        (
            |p| p.cable.area = 1e-320,
            "cable.resistivity * cable.length / cable.area",
        ),
        (
            |p| (p.cell.r_ts, p.cell.c_ts) = (1e-160, 1e-170),
            "cell.R_ts * cell.C_ts",
        ),
    ];
    for (edit, expected) in cases {
        let mut p = Params::default();
        edit(&mut p);
        let err = p.validate().expect_err(expected);
        assert!(
            err.contains(expected),
            "got {err:?}, expected it to contain {expected:?}"
        );
    }
}

/// A small deterministic generator, so the test needs no dependency.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        let k = (self.next() * items.len() as f64) as usize;
        items[k.min(items.len() - 1)]
    }
}

#[test]
fn wild_inputs_and_parameters_never_panic_or_leave_non_finite_state() {
    let mut rng = Lcg(7);
    let currents = [
        0.0, 1e-300, -3.0, 250.0, -800.0, 5e3, 1e6, -1e6, 1e300, -1e300,
    ];
    let dts = [0.0, 1e-300, 1e-3, 1.0, 60.0, 1e6, 1e300];
    let mut bad = Params::default();
    bad.cell.capacity = 0.0;
    bad.ocv.x_scale = 0.0;
    bad.cell.r_ts = 0.0;
    let mut no_stop = Params::default();
    no_stop.stop_on_depletion = false;
    for p in [Params::default(), no_stop, ideal_params(), bad] {
        let mut s = State::initial(&p, 0.0);
        for _ in 0..400 {
            let inputs = Inputs {
                i_load_1: rng.pick(&currents),
                i_load_2: rng.pick(&currents),
                ..Inputs::default()
            };
            let before = s.clone();
            match step(&p, &mut s, &inputs, rng.pick(&dts)) {
                StepOutcome::Err(_) => assert_eq!(s, before),
                StepOutcome::Continue | StepOutcome::Depleted { .. } => {
                    for v in [s.time, s.soc, s.v_ts, s.v_tl, s.e_ocv, s.e_load, s.e_aux] {
                        assert!(v.is_finite(), "{s:?}");
                    }
                }
            }
            if let Ok(o) = outputs(&p, &s, &inputs) {
                assert!(o.v_bus.is_finite() && o.v_bus > 0.0, "{o:?}");
            }
        }
    }
}
