//! Tests against independent truth: closed forms of the dq model and the PI loop,
//! independently solved equilibria, and conservation of energy.

use super::*;
use crate::drive::Mode;
use crate::params::*;

fn mamba() -> Params {
    Params::default()
}

fn inputs(t_ref: f64, w_rotor: f64, v_dc: f64) -> Inputs {
    Inputs {
        t_ref,
        w_rotor,
        v_dc,
    }
}

fn run(p: &Params, s: &mut State, inp: &Inputs, dt: f64, n: usize) {
    let mut cache = StepCache::new();
    for _ in 0..n {
        if let StepOutcome::Err(e) = p.step_cached(&mut cache, s, inp, dt) {
            panic!("step failed: {e}");
        }
    }
}

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale
}

/// Exact steady state of the unclamped loop: i = i*, v* = R i - wL J i + w psi e_q.
fn steady_state(p: &Params, t_ref: f64, w: f64) -> State {
    let i = t_ref / p.torque_constant();
    let we = f64::from(p.pole_pairs) * w;
    State {
        i_q: i,
        z_d: -we * p.inductance * i / p.ki,
        z_q: (p.phase_resistance() * i + we * p.psi_f) / p.ki,
        ..State::default()
    }
}

fn v_star(p: &Params, s: &State, t_ref: f64) -> (f64, f64) {
    let iq_ref = t_ref.clamp(-p.t_max, p.t_max) / p.torque_constant();
    (
        -p.kp * s.i_d + p.ki * s.z_d,
        p.kp * (iq_ref - s.i_q) + p.ki * s.z_q,
    )
}

/// E_dc - (E_shaft + losses + change of magnetic energy), and the energy throughput
/// it is measured against (sum of the magnitudes of every term).
fn balance(p: &Params, s0: &State, s1: &State) -> (f64, f64) {
    let d = |a: f64, b: f64| a - b;
    let dc = d(s1.e_dc, s0.e_dc);
    let terms = [
        d(s1.e_shaft, s0.e_shaft),
        d(s1.e_loss_copper, s0.e_loss_copper),
        d(s1.e_loss_friction, s0.e_loss_friction),
        d(s1.e_loss_conduction, s0.e_loss_conduction),
        d(s1.e_loss_switching, s0.e_loss_switching),
        d(s1.e_loss_cable, s0.e_loss_cable),
        s1.magnetic_energy(p) - s0.magnetic_energy(p),
    ];
    let residual = dc - terms.iter().sum::<f64>();
    let scale = dc.abs() + terms.iter().map(|t| t.abs()).sum::<f64>();
    (residual, scale)
}

/// Roots (fast, slow) of L s^2 + (kp + R) s + ki = 0: the q loop at standstill.
fn loop_poles(p: &Params) -> (f64, f64) {
    let (a, b, c) = (p.inductance, p.kp + p.phase_resistance(), p.ki);
    let fast = (-b - (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
    (fast, c / (a * fast))
}

/// i(t) = i_inf + c1 e^{s1 t} + c2 e^{s2 t} with i(0) = i0, i'(0) = di0.
fn second_order(p: &Params, i_inf: f64, i0: f64, di0: f64, t: f64) -> f64 {
    let (s1, s2) = loop_poles(p);
    let c1 = (di0 - s2 * (i0 - i_inf)) / (s1 - s2);
    let c2 = (i0 - i_inf) - c1;
    i_inf + c1 * (s1 * t).exp() + c2 * (s2 * t).exp()
}

#[test]
fn steady_state_matches_closed_form() {
    // Motoring and regeneration, both below base speed (unclamped).
    for (t_ref, w) in [(150.0, 50.0), (-200.0, 80.0)] {
        let p = mamba();
        let inp = inputs(t_ref, w, 300.0);
        let mut s = State::default();
        // 3 s: the slowest loop mode, exp(-ki/(kp+R) t), has decayed to e^-37.
        run(&p, &mut s, &inp, 0.01, 300);
        let s0 = s.clone();
        run(&p, &mut s, &inp, 0.01, 50);
        let dt = s.time - s0.time;
        let o = p.outputs(&s, &inp);

        let n = f64::from(p.pole_pairs);
        let we = n * w;
        let r = p.phase_resistance();
        let i = t_ref / p.torque_constant();
        let v_d = -we * p.inductance * i;
        let v_q = r * i + we * p.psi_f;
        let p_ac = 1.5 * v_q * i;
        let p_cond = 1.5 * p.r_on * i * i;
        let p_dc = p_ac + p_cond + p.p_sw;
        let t_shaft = t_ref - p.b_m * w;
        // What is left is rounding of the exact propagator (~1e-12 relative).
        let tol = 1e-9;
        assert!(rel(o.i_q, i, i.abs()) < tol, "{} {}", o.i_q, i);
        assert!(o.i_d.abs() < tol * i.abs());
        assert!(rel(o.v_d, v_d, v_q.abs()) < tol);
        assert!(rel(o.v_q, v_q, v_q.abs()) < tol);
        assert!(rel(o.t_em, t_ref, t_ref.abs()) < tol);
        assert!(rel(o.t_shaft, t_shaft, t_ref.abs()) < tol);
        assert!(rel(o.p_ac, p_ac, p_ac.abs()) < tol);
        assert!(rel(o.p_cond, p_cond, p_cond) < tol);
        assert_eq!(o.p_sw, p.p_sw);
        assert!(rel(o.p_dc, p_dc, p_dc.abs()) < tol);
        assert!(rel(o.i_dc, p_dc / 300.0, p_dc.abs() / 300.0) < tol);
        // Each cumulative energy grows at its closed-form power.
        let rate = |e1: f64, e0: f64| (e1 - e0) / dt;
        let i2 = i * i;
        let checks = [
            (rate(s.e_dc, s0.e_dc), p_dc),
            (rate(s.e_shaft, s0.e_shaft), t_shaft * w),
            (rate(s.e_loss_copper, s0.e_loss_copper), 1.5 * p.r_s * i2),
            (
                rate(s.e_loss_cable, s0.e_loss_cable),
                1.5 * p.cable_resistance_phase() * i2,
            ),
            (rate(s.e_loss_conduction, s0.e_loss_conduction), p_cond),
            (rate(s.e_loss_switching, s0.e_loss_switching), p.p_sw),
            (rate(s.e_loss_friction, s0.e_loss_friction), p.b_m * w * w),
        ];
        for (k, (got, want)) in checks.iter().enumerate() {
            assert!(
                rel(*got, *want, want.abs()) < tol,
                "energy {k}: {got} vs {want}"
            );
        }
    }
}

/// `sw.loss_in_regen = false` restores the original's sign: while regenerating (T_ref < 0)
/// P_sw is subtracted from P_dc and E_loss_switching falls at P_sw; the balance still closes
/// (1e-12, rounding) with that negative "loss". Motoring is unaffected.
#[test]
fn original_switching_sign_on_request() {
    let p = Params {
        sw_loss_in_regen: false,
        ..mamba()
    };
    let inp = inputs(-300.0, 100.0, 300.0);
    let mut s = steady_state(&p, -300.0, 100.0);
    let s0 = s.clone();
    run(&p, &mut s, &inp, 0.01, 10);
    let o = p.outputs(&s, &inp);
    assert_eq!(o.p_sw, -p.p_sw);
    assert!(rel(o.p_dc, o.p_ac + o.p_cond - p.p_sw, o.p_dc.abs()) < 1e-14);
    let dt = s.time - s0.time;
    let rate = (s.e_loss_switching - s0.e_loss_switching) / dt;
    assert!(rel(rate, -p.p_sw, p.p_sw) < 1e-9, "{rate}");
    let (res, scale) = balance(&p, &s0, &s);
    assert!(res.abs() < 1e-12 * scale, "{res} {scale}");
    // The default and motoring keep it a loss.
    assert_eq!(mamba().outputs(&s, &inp).p_sw, p.p_sw);
    let motoring = inputs(150.0, 50.0, 300.0);
    let mut m = steady_state(&p, 150.0, 50.0);
    run(&p, &mut m, &motoring, 0.01, 10);
    assert_eq!(p.outputs(&m, &motoring).p_sw, p.p_sw);
}

#[test]
fn regeneration_draws_negative_dc_current_and_every_loss_is_positive() {
    let p = mamba();
    let inp = inputs(-300.0, 100.0, 300.0);
    let mut s = steady_state(&p, -300.0, 100.0);
    let s0 = s.clone();
    run(&p, &mut s, &inp, 0.01, 10);
    let o = p.outputs(&s, &inp);
    assert!(o.i_dc < 0.0 && o.p_dc < 0.0 && o.p_ac < 0.0);
    assert!(o.t_shaft < 0.0 && s.e_shaft < s0.e_shaft);
    for (e1, e0) in [
        (s.e_loss_copper, s0.e_loss_copper),
        (s.e_loss_friction, s0.e_loss_friction),
        (s.e_loss_conduction, s0.e_loss_conduction),
        (s.e_loss_switching, s0.e_loss_switching),
        (s.e_loss_cable, s0.e_loss_cable),
    ] {
        assert!(e1 > e0);
    }
    // Switching stays a loss while regenerating: P_dc = P_ac + P_cond + P_sw exactly.
    assert_eq!(o.p_sw, p.p_sw);
    assert!(rel(o.p_dc, o.p_ac + o.p_cond + p.p_sw, o.p_dc.abs()) < 1e-14);
    // Recovered DC energy = shaft energy in minus every loss (rounding: 1e-12).
    let (res, scale) = balance(&p, &s0, &s);
    assert!(res.abs() < 1e-12 * scale, "{res} {scale}");
}

#[test]
fn current_reaches_reference_as_the_loop_poles_say() {
    // Standstill (no dq coupling), small torque: v_q* = kp i* = 195 V < v_dc, unclamped.
    let p = mamba();
    let t_ref = 5.0;
    let i = t_ref / p.torque_constant();
    let inp = inputs(t_ref, 0.0, 300.0);
    let (s1, s2) = loop_poles(&p);
    let tau_fast = -1.0 / s1;
    let tau_slow = -1.0 / s2;
    let mut s = State::default();
    let mut cache = StepCache::new();
    let mut t = 0.0;
    for t_next in [0.5 * tau_fast, 5.0 * tau_fast, 1e-3, 0.05, 5.0 * tau_slow] {
        assert!(p.step_cached(&mut cache, &mut s, &inp, t_next - t) == StepOutcome::Continue);
        t = t_next;
        // i(0) = 0, L i'(0) = kp i*: the closed form of the 2nd-order loop. Both sides
        // are exact to rounding; 1e-9 of i* allows for the cancellation in c1 + c2.
        let exact = second_order(&p, i, 0.0, p.kp * i / p.inductance, t);
        assert!(rel(s.i_q, exact, i) < 1e-9, "t = {t}: {} vs {exact}", s.i_q);
        assert_eq!(s.i_d, 0.0);
        let error = (i - s.i_q).abs() / i;
        if t == 0.5 * tau_fast {
            assert!(error > 0.3, "too fast: {error}");
        } else if t == 5.0 * tau_fast {
            // Fast pole L/(kp+R) ~ 1.1 us: within 1 % after 5 of them.
            assert!(error < 0.01, "too slow: {error}");
        } else if t == 5.0 * tau_slow {
            // The PI zero leaves R/(kp+R) = 7e-4 for the slow pole, e^-5 of it remains.
            assert!(error < 1e-5, "integral action too slow: {error}");
        }
    }
}

#[test]
fn seed_clamp_ramp_and_release_follow_the_closed_forms() {
    // Standstill, 300 N m: v_q* = kp i* = 11.7 kV, so v_q = v_dc from the start and
    // L i' = v_dc - R i (z_q frozen by anti-windup) until kp (i* - i) = v_dc.
    let p = mamba();
    let v_dc = 300.0;
    let i_ref = 300.0 / p.torque_constant();
    let r = p.phase_resistance();
    let l = p.inductance;
    let ramp = |t: f64| v_dc / r * (1.0 - (-r * t / l).exp());
    let i_release = i_ref - v_dc / p.kp;
    let t_release = -(l / r) * (1.0 - i_release * r / v_dc).ln();
    let inp = inputs(300.0, 0.0, v_dc);
    let mut s = State::default();
    let mut cache = StepCache::new();
    let t1 = 0.5 * t_release;
    assert!(p.step_cached(&mut cache, &mut s, &inp, t1) == StepOutcome::Continue);
    // Exact exponentials on both sides: rounding only.
    assert!(rel(s.i_q, ramp(t1), i_ref) < 1e-12);
    assert_eq!(s.z_q, 0.0);
    assert_eq!(p.outputs(&s, &inp).v_q, v_dc);
    // After the release the unclamped loop starts from i(t_r) with i' continuous.
    for t2 in [t_release + 3e-6, t_release + 0.1] {
        let mut s2 = s.clone();
        test_stats::take();
        assert!(p.step(&mut s2, &inp, t2 - t1) == StepOutcome::Continue);
        assert_eq!(
            test_stats::take().0,
            vec![Mode::Outside {
                upper: true,
                frozen: true
            }]
        );
        let di0 = (v_dc - r * i_release) / l;
        let exact = second_order(&p, i_ref, i_release, di0, t2 - t_release);
        // The release instant is located to ~1e-16 s; i' ~ 3e6 A/s there.
        assert!(rel(s2.i_q, exact, i_ref) < 1e-9, "{} vs {exact}", s2.i_q);
    }
}

#[test]
fn seed_torque_falls_off_above_base_speed() {
    let p = mamba();
    let v_dc = 300.0;
    let t_ref = 300.0;
    let n = f64::from(p.pole_pairs);
    let r = p.phase_resistance();
    let i_ref = t_ref / p.torque_constant();
    // Back-EMF plus the resistive drop meets the clamp |v_q| <= v_dc at w_base.
    let w_base = (v_dc - r * i_ref) / (n * p.psi_f);
    for factor in [0.995, 1.002, 1.01, 1.03] {
        let w = w_base * factor;
        let inp = inputs(t_ref, w, v_dc);
        let mut s = steady_state(&p, t_ref, w.min(w_base));
        // 3 s: the d-axis disturbance decays with the slow pole (e^-37).
        run(&p, &mut s, &inp, 0.01, 300);
        let o = p.outputs(&s, &inp);
        let i_expected = if factor < 1.0 {
            i_ref
        } else {
            (v_dc - n * w * p.psi_f) / r
        };
        // Exact propagation; the residual slow mode is e^-37 of ~1 A.
        assert!(
            rel(s.i_q, i_expected, i_ref) < 1e-9,
            "w/w_base = {factor}: {} vs {i_expected}",
            s.i_q
        );
        let t_expected = p.torque_constant() * i_expected - p.b_m * w;
        assert!(rel(o.t_shaft, t_expected, t_ref) < 1e-9);
        if factor > 1.0 {
            assert_eq!(o.v_q, v_dc);
            assert!(o.t_shaft < t_ref - p.b_m * w - 1.0);
        }
    }
}

#[test]
fn anti_windup_freezes_the_clamped_integrator_and_its_absence_winds_up() {
    let w = 215.0;
    let inp = inputs(300.0, w, 300.0);
    for anti_windup in [true, false] {
        let p = Params {
            anti_windup,
            ..mamba()
        };
        let mut s = State::default();
        run(&p, &mut s, &inp, 0.01, 300);
        let s0 = s.clone();
        run(&p, &mut s, &inp, 0.01, 100);
        let e_q = 300.0 / p.torque_constant() - s.i_q;
        if anti_windup {
            assert_eq!(s.z_q, s0.z_q);
        } else {
            // Converged currents: z_q grows at exactly e_q (rounding 1e-12).
            let dz = s.z_q - s0.z_q;
            assert!(rel(dz, e_q * 1.0, e_q) < 1e-9, "{dz} vs {e_q}");
        }
        // The clamped currents do not depend on the integrator.
        let n = f64::from(p.pole_pairs);
        let i_expected = (300.0 - n * w * p.psi_f) / p.phase_resistance();
        assert!(rel(s.i_q, i_expected, i_expected) < 1e-9);
    }
}

/// Start inside the clamp, just short of it, and let a small speed step move the
/// equilibrium demand 3.4e-4 V beyond it: the fast loop absorbs kp/(kp+R) of the step
/// and stays inside, the slow integral tail then pushes v* onto the limit while the
/// current rises, which is where conditional integration slides along the limit.
fn sliding_setup(p: &Params, t_ref: f64, w0: f64) -> (State, Inputs) {
    let s = steady_state(p, t_ref, w0);
    let n = f64::from(p.pole_pairs);
    let (vd0, vq0) = v_star(p, &s, t_ref);
    let i = t_ref / p.torque_constant();
    let step_emf = 1.0;
    let w1 = w0 + step_emf / (n * p.psi_f);
    // Steady demand at w1 (unclamped): v_d = -w_e L i, v_q = R i + w_e psi.
    let we1 = n * w1;
    let (vd1, vq1) = (
        -we1 * p.inductance * i,
        p.phase_resistance() * i + we1 * p.psi_f,
    );
    let v_lim = |vd: f64, vq: f64| match p.voltage_limit {
        VoltageLimit::Seed => vq.abs(),
        VoltageLimit::Svpwm => vd.hypot(vq),
    };
    let (start, end) = (v_lim(vd0, vq0), v_lim(vd1, vq1));
    let limit = start + 0.99966 * (end - start);
    let v_dc = match p.voltage_limit {
        VoltageLimit::Seed => limit,
        VoltageLimit::Svpwm => limit * 3f64.sqrt(),
    };
    (s, inputs(t_ref, w1, v_dc))
}

fn assert_inside_then_sliding(events: &[Mode], segments: &[Mode]) {
    assert_eq!(events, [Mode::Inside]);
    let first_sliding = segments
        .iter()
        .position(|m| *m == Mode::Sliding { upper: true })
        .expect("no sliding segment");
    assert!(first_sliding > 0 && first_sliding < segments.len() - 10);
    assert!(segments[..first_sliding].iter().all(|m| *m == Mode::Inside));
    assert!(
        segments[first_sliding..]
            .iter()
            .all(|m| *m == Mode::Sliding { upper: true }),
        "{:?}",
        &segments[first_sliding..]
    );
}

#[test]
fn seed_sliding_holds_v_q_star_on_the_clamp() {
    let p = mamba();
    let (mut s, inp) = sliding_setup(&p, 200.0, 200.0);
    let s0 = s.clone();
    test_stats::take();
    run(&p, &mut s, &inp, 0.01, 300);
    let (events, segments) = test_stats::take();
    // One switch, Inside -> Sliding, then every later step starts sliding.
    assert_inside_then_sliding(&events, &segments);
    let (_, vq) = v_star(&p, &s, inp.t_ref);
    // Sliding keeps v_q* exactly on the clamp (linear invariant of the exact propagator).
    assert!(rel(vq, inp.v_dc, inp.v_dc) < 1e-12, "{vq} vs {}", inp.v_dc);
    let n = f64::from(p.pole_pairs);
    let we = n * inp.w_rotor;
    let i_expected = (inp.v_dc - we * p.psi_f - we * p.inductance * s.i_d) / p.phase_resistance();
    assert!(rel(s.i_q, i_expected, s.i_q) < 1e-9);
    let (res, scale) = balance(&p, &s0, &s);
    assert!(res.abs() < 1e-12 * scale);
}

/// The saturated Svpwm equilibrium with anti-windup, solved independently: currents in
/// steady state under v = v_lim u, and a frozen integrator (e parallel to u).
fn svpwm_equilibrium(p: &Params, t_ref: f64, w: f64, v_dc: f64) -> (f64, f64) {
    let n = f64::from(p.pole_pairs);
    let (we, r, l) = (n * w, p.phase_resistance(), p.inductance);
    let v_lim = v_dc / 3f64.sqrt();
    let i_ref = t_ref / p.torque_constant();
    let currents = |theta: f64| {
        // R i_d - we L i_q = v_d;  we L i_d + R i_q = v_q - we psi.
        let (vd, vq) = (v_lim * theta.cos(), v_lim * theta.sin() - we * p.psi_f);
        let det = r * r + (we * l).powi(2);
        ((r * vd + we * l * vq) / det, (r * vq - we * l * vd) / det)
    };
    let cross = |theta: f64| {
        let (id, iq) = currents(theta);
        (-id) * theta.sin() - (i_ref - iq) * theta.cos()
    };
    let (mut a, mut b) = (1.0, 2.0);
    assert!(cross(a) * cross(b) < 0.0);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if cross(a) * cross(m) <= 0.0 {
            b = m;
        } else {
            a = m;
        }
    }
    currents(0.5 * (a + b))
}

#[test]
fn svpwm_saturated_steady_state_matches_independent_solution() {
    let p = Params {
        voltage_limit: VoltageLimit::Svpwm,
        ..mamba()
    };
    // 400 N m at 120 rad/s needs |v| = 179 V > v_dc/sqrt(3) = 173 V: saturated.
    let (t_ref, w, v_dc) = (400.0, 120.0, 300.0);
    let mut s = State::default();
    let inp = inputs(t_ref, w, v_dc);
    run(&p, &mut s, &inp, 0.01, 200);
    let (id, iq) = svpwm_equilibrium(&p, t_ref, w, v_dc);
    let o = p.outputs(&s, &inp);
    // Radau local tolerance 1e-8; the approach to the equilibrium is exponential.
    assert!(rel(s.i_d, id, iq) < 1e-7, "{} vs {id}", s.i_d);
    assert!(rel(s.i_q, iq, iq) < 1e-7, "{} vs {iq}", s.i_q);
    assert!(rel(o.v_d.hypot(o.v_q), v_dc / 3f64.sqrt(), v_dc) < 1e-12);
    assert!(iq < t_ref / p.torque_constant() - 1.0);
}

#[test]
fn svpwm_sliding_holds_v_star_on_the_limit_circle() {
    let p = Params {
        voltage_limit: VoltageLimit::Svpwm,
        ..mamba()
    };
    let (mut s, inp) = sliding_setup(&p, 200.0, 100.0);
    let s0 = s.clone();
    test_stats::take();
    run(&p, &mut s, &inp, 0.01, 200);
    let (events, segments) = test_stats::take();
    assert_inside_then_sliding(&events, &segments);
    let (vd, vq) = v_star(&p, &s, inp.t_ref);
    let v_lim = inp.v_dc / 3f64.sqrt();
    // Projected back onto the circle after every Radau step: rounding only.
    assert!(rel(vd.hypot(vq), v_lim, v_lim) < 1e-12);
    let (id, iq) = svpwm_equilibrium(&p, inp.t_ref, inp.w_rotor, inp.v_dc);
    // The sliding equilibrium is the same (i' = 0 and e parallel to u); Radau 1e-8.
    assert!(rel(s.i_d, id, iq) < 1e-7 && rel(s.i_q, iq, iq) < 1e-7);
    let (res, scale) = balance(&p, &s0, &s);
    // Radau quadrature under a 1e-8 local tolerance.
    assert!(res.abs() < 1e-9 * scale, "{res} of {scale}");
}

/// Piecewise-constant inputs per 0.1 s over 3 s: torque steps up to the clamp,
/// regeneration, exact zeros (idle inverter), speed up to above base speed, bus ripple.
fn profile(k: usize, speed_scale: f64) -> Inputs {
    let kf = k as f64;
    let t_ref = if k % 9 == 4 {
        0.0
    } else {
        400.0 * (2.0 * std::f64::consts::PI * kf / 7.3).sin()
    };
    let w = speed_scale * 230.0 * (std::f64::consts::PI * kf / 30.0).sin();
    inputs(t_ref, w, 300.0 + 20.0 * kf.cos())
}

fn profile_params() -> Vec<(Params, f64)> {
    let seed = mamba();
    let svpwm = Params {
        voltage_limit: VoltageLimit::Svpwm,
        ..mamba()
    };
    let no_aw = Params {
        anti_windup: false,
        ..mamba()
    };
    let scaled_sw = Params {
        sw_v_rated: 300.0,
        sw_i_rated: 100.0,
        ..mamba()
    };
    vec![(seed, 1.0), (no_aw, 1.0), (scaled_sw, 1.0), (svpwm, 0.6)]
}

#[test]
fn energy_balance_closes_over_a_varied_profile() {
    for (p, speed) in profile_params() {
        let mut s = State::default();
        let s0 = s.clone();
        let mut cache = StepCache::new();
        test_stats::take();
        for k in 0..30 {
            let inp = profile(k, speed);
            for _ in 0..10 {
                assert!(p.step_cached(&mut cache, &mut s, &inp, 0.01) == StepOutcome::Continue);
            }
        }
        let (res, scale) = balance(&p, &s0, &s);
        // Linear modes: exact integrals, rounding (observed 3e-14). Svpwm saturated
        // modes: Radau quadrature under a 1e-8 local tolerance (observed 4e-13).
        let tol = if p.voltage_limit == VoltageLimit::Seed {
            1e-11
        } else {
            1e-9
        };
        assert!(
            res.abs() < tol * scale,
            "{:?}: residual {res} of {scale}",
            p.voltage_limit
        );
        assert!(s.e_loss_switching > 0.0 && s.e_shaft.abs() > 0.0);
    }
}

#[test]
fn communication_step_size_does_not_change_results() {
    for (p, speed) in profile_params() {
        let mut fine = State::default();
        let mut coarse = State::default();
        let mut cache_fine = StepCache::new();
        let mut cache_coarse = StepCache::new();
        let mut worst: f64 = 0.0;
        for k in 0..30 {
            let inp = profile(k, speed);
            for _ in 0..10 {
                assert!(
                    p.step_cached(&mut cache_fine, &mut fine, &inp, 0.01) == StepOutcome::Continue
                );
            }
            assert!(
                p.step_cached(&mut cache_coarse, &mut coarse, &inp, 0.1) == StepOutcome::Continue
            );
            let i_scale = 1.0 + fine.i_d.hypot(fine.i_q);
            let z_scale = 1.0 + fine.z_d.hypot(fine.z_q);
            let e_scale = 1.0 + fine.e_dc.abs() + fine.e_loss_copper;
            worst = worst
                .max(rel(fine.i_d, coarse.i_d, i_scale))
                .max(rel(fine.i_q, coarse.i_q, i_scale))
                .max(rel(fine.z_d, coarse.z_d, z_scale))
                .max(rel(fine.z_q, coarse.z_q, z_scale))
                .max(rel(fine.e_dc, coarse.e_dc, e_scale))
                .max(rel(fine.e_shaft, coarse.e_shaft, e_scale))
                .max(rel(fine.e_loss_switching, coarse.e_loss_switching, e_scale));
        }
        // Required: 1e-4. Observed: 4e-9 (Seed), 6e-10 (Svpwm). Exact propagation differs
        // only by rounding (1e-13); the rest is a 0.16 us dip of |i| below the idle
        // threshold that one sample grid sees and the other does not (P_sw x 0.16 us =
        // 6e-6 J; excursions shorter than a grid interval are not resolved by design),
        // Boole's rule for |i| on different grids, and Radau's local tolerance (1e-8).
        let tol = 1e-7;
        assert!(worst < tol, "{:?}: {worst}", p.voltage_limit);
    }
}

#[test]
fn idle_inverter_stops_switching_when_the_current_dies_out() {
    // From 5 N m at standstill, T_ref = 0: i(t) = c1 e^{s1 t} + c2 e^{s2 t}; the slow
    // residue c2 ~ i R/(kp+R) = 1.7 mA crosses a 1 mA threshold after ~42 ms.
    let p = Params {
        sw_i_threshold: 1e-3,
        ..mamba()
    };
    let i0 = 5.0 / p.torque_constant();
    let mut s = steady_state(&p, 5.0, 0.0);
    let s0 = s.clone();
    let di0 = -p.kp * i0 / p.inductance;
    let current = |t: f64| second_order(&p, 0.0, i0, di0, t);
    // Independent location by bisection on the closed form, inside (1 ms, 0.2 s).
    let (mut a, mut b) = (1e-3, 0.2);
    assert!(current(a) > 1e-3 && current(b) < 1e-3);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if current(m) > 1e-3 {
            a = m;
        } else {
            b = m;
        }
    }
    let t_cross = 0.5 * (a + b);
    run(&p, &mut s, &inputs(0.0, 0.0, 300.0), 0.01, 20);
    let e_sw = s.e_loss_switching - s0.e_loss_switching;
    // Crossing located on the exact solution to ~1e-16 s.
    assert!(
        rel(e_sw, p.p_sw * t_cross, p.p_sw * t_cross) < 1e-9,
        "{e_sw}"
    );
    assert_eq!(p.outputs(&s, &inputs(0.0, 0.0, 300.0)).p_sw, 0.0);
    // A non-zero request always modulates, whatever the current.
    assert_eq!(p.outputs(&s, &inputs(1e-9, 0.0, 300.0)).p_sw, p.p_sw);
}

#[test]
fn scaled_switching_loss_follows_voltage_and_current() {
    let p = Params {
        sw_v_rated: 400.0,
        sw_i_rated: 100.0,
        ..mamba()
    };
    let (t_ref, w, v_dc) = (150.0, 50.0, 300.0);
    let mut s = steady_state(&p, t_ref, w);
    let s0 = s.clone();
    run(&p, &mut s, &inputs(t_ref, w, v_dc), 0.01, 10);
    let i = t_ref / p.torque_constant();
    let expected = p.p_sw * (v_dc / 400.0) * (i / 100.0);
    let rate = (s.e_loss_switching - s0.e_loss_switching) / (s.time - s0.time);
    // Constant |i| at the steady state: Simpson is exact; rounding of the steady state
    // formula and of ten exact steps leaves ~1e-12.
    assert!(
        rel(rate, expected, expected) < 1e-10,
        "{rate} vs {expected}"
    );
    let o = p.outputs(&s, &inputs(t_ref, w, v_dc));
    assert!(
        rel(o.p_sw, expected, expected) < 1e-10,
        "{} vs {expected}",
        o.p_sw
    );
}

#[test]
fn outputs_have_the_documented_direct_feedthrough() {
    let p = mamba();
    let s = steady_state(&p, 150.0, 50.0);
    let base = p.outputs(&s, &inputs(150.0, 50.0, 300.0));
    let more_torque = p.outputs(&s, &inputs(151.0, 50.0, 300.0));
    let faster = p.outputs(&s, &inputs(150.0, 60.0, 300.0));
    let low_bus = p.outputs(&s, &inputs(150.0, 50.0, 50.0));
    // T_ref -> v_q, P_dc, i_dc (the PI is algebraic in i* - i).
    assert!(rel(more_torque.v_q - base.v_q, p.kp / p.torque_constant(), 1.0) < 1e-9);
    assert!(more_torque.p_dc > base.p_dc && more_torque.i_dc > base.i_dc);
    // w_rotor -> T_shaft (friction), not the electrical outputs.
    assert!(rel(base.t_shaft - faster.t_shaft, p.b_m * 10.0, 1.0) < 1e-12);
    assert_eq!(faster.v_q, base.v_q);
    // v_dc -> clamp and i_dc.
    assert_eq!(low_bus.v_q, 50.0);
    assert!(low_bus.i_dc != base.i_dc);
}

#[test]
fn validate_refuses_inconsistent_parameters() {
    // Each parameter's own range is the variable table's, enforced by the runtime at every
    // set (tools/evsim/tests/declared_ranges.rs proves it through the C ABI); validate keeps
    // the rules the table cannot declare.
    assert_eq!(mamba().validate(), Ok(()));
    type Edit = fn(&mut Params);
    let cases: [(Edit, &str); 6] = [
        (
            |p| {
                p.sw_v_rated = 0.5;
                p.sw_i_rated = 200.0;
            },
            "sw.V_rated = 0.5 is out of range: must be 0 (constant P_sw) or >= 1 V",
        ),
        (
            |p| {
                p.sw_v_rated = 300.0;
                p.sw_i_rated = 0.999;
            },
            "sw.I_rated = 0.999 is out of range: must be 0 (constant P_sw) or >= 1 A",
        ),
        (
            |p| p.sw_v_rated = 300.0,
            "sw.V_rated = 300 and sw.I_rated = 0 are inconsistent",
        ),
        (
            |p| p.sw_i_rated = 200.0,
            "sw.V_rated = 0 and sw.I_rated = 200 are inconsistent",
        ),
        (
            |p| {
                p.cable_resistivity = 1.0;
                p.cable_length = 1e3;
                p.cable_area = 5e-324;
            },
            "cable.resistivity * cable.length / cable.area = inf is out of range: must be finite",
        ),
        (
            |p| p.inductance = 1e-20,
            "L = 0.00000000000000000001 is out of range for kp",
        ),
    ];
    for (edit, message) in cases {
        let mut p = mamba();
        edit(&mut p);
        match p.validate() {
            Err(e) => assert!(
                e.to_string().starts_with(message),
                "{e:?} should start with {message:?}"
            ),
            Ok(()) => panic!("accepted: {message}"),
        }
        // A step with invalid parameters fails cleanly and leaves the state alone;
        // outputs of invalid parameters do not panic.
        let mut s = State::default();
        let _ = p.outputs(&s, &inputs(100.0, 10.0, 300.0));
        assert!(matches!(
            p.step(&mut s, &inputs(100.0, 10.0, 300.0), 0.01),
            StepOutcome::Err(_)
        ));
        assert_eq!(s, State::default());
    }
}

#[test]
fn steps_never_panic_and_fail_cleanly() {
    let extreme = [-1e12, -400.0, 0.0, 1e-300, 400.0, 1e12];
    // Up to 3000 rad/s (28 000 rpm): far beyond the machine, affordable in a debug test.
    let speeds = [-3e3, 0.0, 300.0, 3e3];
    let buses = [-1.0, 0.0, 1e-9, 300.0, 1e7];
    for voltage_limit in [VoltageLimit::Seed, VoltageLimit::Svpwm] {
        let p = Params {
            voltage_limit,
            ..mamba()
        };
        for (k, &t_ref) in extreme.iter().enumerate() {
            let w = speeds[k % speeds.len()];
            for &v_dc in &buses {
                for dt in [0.0, 1e-12, 0.01] {
                    let mut s = steady_state(&p, 100.0, 10.0);
                    let before = s.clone();
                    match p.step(&mut s, &inputs(t_ref, w, v_dc), dt) {
                        StepOutcome::Continue => {
                            let o = p.outputs(&s, &inputs(t_ref, w, v_dc));
                            assert!(o.p_dc.is_finite() && s.i_q.is_finite() && s.e_dc.is_finite());
                        }
                        StepOutcome::Err(_) => assert_eq!(s, before),
                    }
                }
            }
        }
        let mut s = State::default();
        for bad in [
            inputs(f64::NAN, 0.0, 300.0),
            inputs(0.0, f64::INFINITY, 300.0),
        ] {
            assert!(matches!(p.step(&mut s, &bad, 0.01), StepOutcome::Err(_)));
            let _ = p.outputs(&s, &bad);
        }
        assert!(matches!(
            p.step(&mut s, &inputs(1.0, 1.0, 300.0), f64::NAN),
            StepOutcome::Err(_)
        ));
        assert!(matches!(
            p.step(&mut s, &inputs(1.0, 1.0, 300.0), -1.0),
            StepOutcome::Err(_)
        ));
    }
}

#[test]
fn cached_and_uncached_steps_are_identical() {
    let p = mamba();
    let mut a = State::default();
    let mut b = State::default();
    let mut cache = StepCache::new();
    for k in 0..10 {
        let inp = profile(k, 1.0);
        for _ in 0..3 {
            assert!(p.step_cached(&mut cache, &mut a, &inp, 0.01) == StepOutcome::Continue);
            assert!(p.step(&mut b, &inp, 0.01) == StepOutcome::Continue);
        }
    }
    assert_eq!(a, b);
}

#[test]
fn random_inputs_never_fail_and_conserve_energy() {
    // Deterministic LCG: torque +-400 N m (20 % exact zeros), speed -40..360 rad/s, bus
    // 20..400 V, steps of 1, 10 or 100 ms, for every limiter, anti-windup and gain variant.
    let mut seed: u64 = 987;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let base = mamba();
    let svpwm = VoltageLimit::Svpwm;
    let configs = [
        base.clone(),
        Params {
            anti_windup: false,
            ..base.clone()
        },
        Params {
            ki: 0.0,
            ..base.clone()
        },
        Params {
            kp: 0.0,
            ..base.clone()
        },
        Params {
            voltage_limit: svpwm,
            ..base.clone()
        },
        Params {
            voltage_limit: svpwm,
            anti_windup: false,
            ..base.clone()
        },
        Params {
            voltage_limit: svpwm,
            kp: 0.0,
            ..base.clone()
        },
        Params {
            voltage_limit: svpwm,
            sw_v_rated: 300.0,
            sw_i_rated: 100.0,
            ..base.clone()
        },
    ];
    for p in configs {
        let mut s = State::default();
        let mut cache = StepCache::new();
        for _ in 0..60 {
            let t_ref = if uniform() < 0.2 {
                0.0
            } else {
                800.0 * (uniform() - 0.5)
            };
            let inp = inputs(t_ref, 400.0 * (uniform() - 0.1), 20.0 + 380.0 * uniform());
            let dt = [0.001, 0.01, 0.1][(uniform() * 3.0) as usize % 3];
            let outcome = p.step_cached(&mut cache, &mut s, &inp, dt);
            assert_eq!(outcome, StepOutcome::Continue, "{p:?} {inp:?}");
        }
        let (res, scale) = balance(&p, &State::default(), &s);
        // Seed: exact integrals (observed 1e-15); Svpwm: Radau, observed 1e-11.
        assert!(res.abs() < 1e-9 * scale, "{res} of {scale}");
    }
}

/// The closed-form path (one step per communication step) against the general matrix
/// exponential path (pieces of 10 ms, guards sampled on their grid): the varied profile
/// and a random sequence, for the Seed variants the closed forms cover.
#[test]
fn closed_form_and_matrix_exponential_paths_agree() {
    let no_aw = Params {
        anti_windup: false,
        ..mamba()
    };
    let mut seed: u64 = 5;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let random: Vec<Inputs> = (0..40)
        .map(|_| {
            let t_ref = if uniform() < 0.2 {
                0.0
            } else {
                800.0 * (uniform() - 0.5)
            };
            inputs(t_ref, 300.0 * uniform(), 100.0 + 250.0 * uniform())
        })
        .collect();
    let varied: Vec<Inputs> = (0..30).map(|k| profile(k, 1.0)).collect();
    for p in [mamba(), no_aw] {
        for seq in [&varied, &random] {
            let run = |general: bool| {
                test_stats::FORCE_GENERAL.with(|f| f.set(general));
                let mut s = State::default();
                let mut cache = StepCache::new();
                let mut trace = Vec::new();
                for inp in seq.iter() {
                    assert_eq!(
                        p.step_cached(&mut cache, &mut s, inp, 0.1),
                        StepOutcome::Continue
                    );
                    trace.push(s.clone());
                }
                test_stats::FORCE_GENERAL.with(|f| f.set(false));
                trace
            };
            let (exact, general) = (run(false), run(true));
            let (mut worst, mut worst_sw): (f64, f64) = (0.0, 0.0);
            for (a, b) in exact.iter().zip(&general) {
                let i_scale = 1.0 + b.i_d.hypot(b.i_q);
                let z_scale = 1.0 + b.z_d.hypot(b.z_q);
                let e_scale = 1.0 + b.e_dc.abs() + b.e_loss_copper;
                worst = worst
                    .max(rel(a.i_d, b.i_d, i_scale))
                    .max(rel(a.i_q, b.i_q, i_scale))
                    .max(rel(a.z_d, b.z_d, z_scale))
                    .max(rel(a.z_q, b.z_q, z_scale))
                    .max(rel(
                        a.e_dc - a.e_loss_switching,
                        b.e_dc - b.e_loss_switching,
                        e_scale,
                    ))
                    .max(rel(a.e_shaft, b.e_shaft, e_scale))
                    .max(rel(a.e_loss_copper, b.e_loss_copper, e_scale));
                worst_sw = worst_sw.max(rel(a.e_loss_switching, b.e_loss_switching, e_scale));
            }
            // Both are exact propagations: states and energies agree to rounding (observed
            // 4e-13). The switching energy also differs by what the sampled grid of the
            // general path does not resolve: in the varied profile |i| dips to 0.0944 A,
            // below the 0.1 A idle threshold, for 0.16 us at t = 0.4 s, which only the
            // closed-form path locates (P_sw x 0.16 us = 6e-6 J; observed 3.7e-9).
            assert!(worst < 1e-11, "anti_windup {}: {worst:.2e}", p.anti_windup);
            assert!(
                worst_sw < 1e-8,
                "anti_windup {}: E_sw {worst_sw:.2e}",
                p.anti_windup
            );
        }
    }
}

/// T_ref = 0 at standstill from i = 0.2 A with the fast mode set to swing the current
/// through zero: |i| falls below the 0.1 A threshold for ~0.7 us and comes back, then the
/// integral tail decays through it after ~88 ms. All three toggles of the switching loss
/// are located on the exact solution, so E_sw = P_sw (t1 + t3 - t2) to 1e-9 (missing the
/// dip would leave 1e-5).
#[test]
fn a_sub_microsecond_dip_of_the_idle_current_is_located() {
    let p = mamba();
    let (s1, s2) = loop_poles(&p);
    let (c1, c2) = (0.5, -0.3);
    let i0 = c1 + c2;
    let di0 = c1 * s1 + c2 * s2;
    let r = p.phase_resistance();
    let mut s = State {
        i_q: i0,
        // L i' = kp (0 - i) + ki z - R i.
        z_q: (p.inductance * di0 + (p.kp + r) * i0) / p.ki,
        ..State::default()
    };
    let current = |t: f64| second_order(&p, 0.0, i0, di0, t);
    let crossing = |mut a: f64, mut b: f64, level: f64| {
        let above = current(a) > level;
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if (current(m) > level) == above {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    };
    let t_zero = crossing(0.0, 1e-4, 0.0);
    let t1 = crossing(0.0, t_zero, 0.1);
    let t2 = crossing(t_zero, 1e-4, -0.1);
    let t3 = crossing(1e-3, 0.2, -0.1);
    assert!(t2 - t1 < 1e-6 && t2 - t1 > 1e-7, "dip of {} s", t2 - t1);
    let inp = inputs(0.0, 0.0, 300.0);
    test_stats::take();
    assert_eq!(p.step(&mut s, &inp, 0.2), StepOutcome::Continue);
    let (events, _) = test_stats::take();
    assert_eq!(events, [Mode::Inside; 3]);
    let expected = p.p_sw * (t1 + t3 - t2);
    assert!(
        rel(s.e_loss_switching, expected, expected) < 1e-9,
        "{} vs {expected}",
        s.e_loss_switching
    );
    assert!(rel(s.i_q, current(0.2), 1.0) < 1e-12);
}

/// Without bus voltage (v_dc <= 0) the inverter is disabled: a drive carrying current at
/// the MTPA point loses it within the step, its stored 0.75 L |i|^2 split over the
/// resistances in series (R_s : R_cable : R_on), draws nothing from the bus, and the shaft
/// carries only the friction, B_m w^2 h exactly. Once the voltage returns the drive starts
/// from rest and follows bitwise the trajectory of a drive that never had an outage.
#[test]
fn no_bus_voltage_disables_the_inverter_and_the_drive_restarts_from_rest() {
    for voltage_limit in [VoltageLimit::Seed, VoltageLimit::Svpwm] {
        let p = Params {
            voltage_limit,
            ..mamba()
        };
        let (t_ref, w, h) = (100.0, 50.0, 0.1);
        for v_dc in [0.0, -5.0] {
            let mut s = steady_state(&p, t_ref, w);
            run(&p, &mut s, &inputs(t_ref, w, 300.0), h, 3);
            let s0 = s.clone();
            let magnetic = s0.magnetic_energy(&p);
            assert!(magnetic > 0.0);
            run(&p, &mut s, &inputs(t_ref, w, v_dc), h, 1);
            let o = p.outputs(&s, &inputs(t_ref, w, v_dc));
            assert_eq!([s.i_d, s.i_q, s.z_d, s.z_q], [0.0; 4]);
            assert_eq!([o.t_em, o.i_dc, o.p_dc, o.p_ac, o.v_d, o.v_q], [0.0; 6]);
            assert_eq!(o.t_shaft, -p.b_m * w);
            assert_eq!(s.e_dc, s0.e_dc, "nothing drawn from the bus");
            assert_eq!(s.e_loss_switching, s0.e_loss_switching);
            let friction = p.b_m * w * w * h;
            assert!(rel(s.e_loss_friction - s0.e_loss_friction, friction, friction) < 1e-12);
            assert!(rel(s0.e_shaft - s.e_shaft, friction, friction) < 1e-12);
            let r_cable = p.cable_resistance_phase();
            let r_total = p.r_s + r_cable + p.r_on;
            for (got, r) in [
                (s.e_loss_copper - s0.e_loss_copper, p.r_s),
                (s.e_loss_cable - s0.e_loss_cable, r_cable),
                (s.e_loss_conduction - s0.e_loss_conduction, p.r_on),
            ] {
                let want = magnetic * r / r_total;
                assert!(rel(got, want, magnetic) < 1e-9, "{got} vs {want}");
            }
            let (residual, scale) = balance(&p, &s0, &s);
            assert!(residual.abs() <= 1e-12 * scale, "{residual} of {scale}");

            // Back on the bus: the same steps as a drive starting from rest.
            let mut fresh = State::default();
            for k in 0..20 {
                let inp = inputs(t_ref, w + (k as f64).min(5.0), 300.0);
                run(&p, &mut s, &inp, h, 1);
                run(&p, &mut fresh, &inp, h, 1);
                assert_eq!(
                    [s.i_d, s.i_q, s.z_d, s.z_q],
                    [fresh.i_d, fresh.i_q, fresh.z_d, fresh.z_q]
                );
            }
            let i_q = t_ref / p.torque_constant();
            assert!(rel(s.i_q, i_q, i_q) < 1e-6, "{} vs MTPA {i_q}", s.i_q);
        }
    }
}
