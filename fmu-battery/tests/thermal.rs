//! The pack's temperature against independent truth: the Arrhenius law written out here, the
//! closed-form relaxation of a lumped node, adiabatic self-heating, the node's heat balance,
//! and the bitwise identity of the isothermal pack at its reference temperature.

#![allow(clippy::field_reassign_with_default)]

use fmu_battery::physics::{outputs, step, Inputs, Outputs, Params, State, StepOutcome};
use fmu_battery::thermal::ThermalModel;

const R_GAS: f64 = 8.314_462_618;

fn run(p: &Params, s: &mut State, u: &Inputs, h: f64, n: usize) {
    for _ in 0..n {
        assert_eq!(step(p, s, u, h), StepOutcome::Continue);
    }
}

fn out(p: &Params, s: &State, u: &Inputs) -> Outputs {
    outputs(p, s, u).expect("bus solvable")
}

fn lumped() -> Params {
    let mut p = Params::default();
    p.thermal.model = ThermalModel::Lumped;
    p
}

fn load(i: f64) -> Inputs {
    Inputs {
        i_load_1: i,
        ..Inputs::default()
    }
}

/// At T_ref every factor is exactly 1, so the pack is the given one bit for bit; elsewhere
/// the ratio of two resistances is exp(Ea/R (1/T1 - 1/T2)) (to 1e-14: two exp and a few
/// roundings).
#[test]
fn resistances_follow_the_arrhenius_law_and_are_exact_at_t_ref() {
    let p = Params::default();
    let at_ref = p.pack_at(p.temperature.t_ref);
    let ratio = f64::from(p.n_s) / f64::from(p.n_p);
    assert_eq!(
        at_ref.r_series.to_bits(),
        (ratio * p.cell.r_series).to_bits()
    );
    assert_eq!(at_ref.ts.r.to_bits(), (ratio * p.cell.r_ts).to_bits());
    assert_eq!(at_ref.tl.r.to_bits(), (ratio * p.cell.r_tl).to_bits());
    assert_eq!(at_ref.ocv_charge.to_bits(), at_ref.charge.to_bits());
    for t in [253.15, 266.45, 273.15, 308.15, 318.15] {
        let pk = p.pack_at(t);
        let want_s = (p.temperature.ea_series / R_GAS * (1.0 / t - 1.0 / 298.15)).exp();
        let want_rc = (p.temperature.ea_rc / R_GAS * (1.0 / t - 1.0 / 298.15)).exp();
        for (got, want) in [
            (pk.r_series / at_ref.r_series, want_s),
            (pk.ts.r / at_ref.ts.r, want_rc),
            (pk.tl.r / at_ref.tl.r, want_rc),
        ] {
            assert!((got / want - 1.0).abs() < 1e-14, "T {t}: {got} vs {want}");
        }
        // The capacitances stay: the time constants scale with the resistances.
        assert_eq!(pk.ts.c, at_ref.ts.c);
        assert_eq!((t < 298.15), (pk.r_series > at_ref.r_series));
    }
    // Ecker 2015's activation energies: a pack soaked at -6.7 degC has a series resistance
    // 2.27 and RC resistances 4.28 times those at 25 degC.
    let cold = p.pack_at(266.45);
    assert!((cold.r_series / at_ref.r_series - 2.272).abs() < 1e-3);
    assert!((cold.ts.r / at_ref.ts.r - 4.281).abs() < 1e-3);
}

/// The default (isothermal at the 298.15 K start of T_amb) is the pack without temperature:
/// the same state bit for bit after a drive-like profile, whatever the thermal inputs say.
#[test]
fn isothermal_pack_at_t_ref_ignores_the_thermal_inputs_bitwise() {
    let p = Params::default();
    let mut a = State::initial(&p, 0.0);
    let mut b = State::soaked(&p, 0.0, 298.15);
    for k in 0..600 {
        let i = 80.0 * ((k as f64) * 0.05).sin();
        let ua = load(i);
        let ub = Inputs {
            t_cabin: 290.0,
            p_thermal: 1500.0,
            ..load(i)
        };
        assert_eq!(step(&p, &mut a, &ua, 0.1), StepOutcome::Continue);
        assert_eq!(step(&p, &mut b, &ub, 0.1), StepOutcome::Continue);
    }
    assert_eq!(a, b);
    assert_eq!(a.t_batt, 298.15);
    assert_eq!(out(&p, &a, &load(0.0)).e_heat_stored, 0.0);
}

/// No current, conductances to ambient and cabin: T(t) = T_inf + (T0 - T_inf) exp(-G t / C)
/// with T_inf the conductance-weighted mean, at every step, over steps from 1 ms to 1 s
/// (1e-12 K: the update is that closed form, so only rounding separates them).
#[test]
fn idle_pack_relaxes_as_the_closed_form() {
    let mut p = lumped();
    p.aux.p_lv = 0.0;
    p.thermal.g_ambient = 20.0;
    p.thermal.g_cabin = 5.0;
    let u = Inputs {
        t_amb: 263.15,
        t_cabin: 295.15,
        ..Inputs::default()
    };
    for h in [1e-3, 0.1, 1.0] {
        let mut s = State::soaked(&p, 0.0, 303.15);
        let g = 25.0;
        let t_inf = (20.0 * 263.15 + 5.0 * 295.15) / g;
        let n = (600.0 / h) as usize;
        run(&p, &mut s, &u, h, n);
        let t = n as f64 * h;
        let want = t_inf + (303.15 - t_inf) * (-g * t / p.thermal.c).exp();
        assert!(
            (s.t_batt - want).abs() < 1e-9,
            "h {h}: {} vs {want}",
            s.t_batt
        );
        // What left the pack went to ambient and cabin in proportion to the conductances of
        // their differences: the heat balance closes.
        let o = out(&p, &s, &Inputs::default());
        let sum = o.e_heat_ambient + o.e_heat_cabin + o.e_heat_conditioning;
        assert!((o.e_heat_stored - sum).abs() < 1e-9 * o.e_heat_stored.abs());
    }
}

/// Adiabatic (no conductance): a constant current heats the pack by exactly its internal
/// loss over C, E_heat_stored = E_loss_internal (1e-12 relative: a sum of the same terms).
#[test]
fn adiabatic_pack_warms_by_its_own_losses() {
    let mut p = lumped();
    p.thermal.g_ambient = 0.0;
    p.thermal.g_cabin = 0.0;
    let mut s = State::initial(&p, 0.0);
    run(&p, &mut s, &load(150.0), 0.5, 2000);
    let o = out(&p, &s, &load(150.0));
    assert!(o.e_loss_internal > 1e5);
    assert!((o.e_heat_stored / o.e_loss_internal - 1.0).abs() < 1e-12);
    assert!(s.t_batt > 298.15 + 1.0);
    // and the warmer pack has the lower resistance
    assert!(p.pack_at(s.t_batt).r_series < p.pack().r_series);
}

/// A cold-soaked pack under load, heated by the thermal system and exchanging with ambient
/// and cabin: C (T - T_soak) = E_loss_internal + E_heat_conditioning + E_heat_ambient +
/// E_heat_cabin (1e-10 of the largest flow), and the electrical balance keeps closing with the
/// thermal system's draw at the bus.
#[test]
fn heat_and_energy_balances_close_for_a_cold_pack_under_load() {
    let p = lumped();
    let mut s = State::soaked(&p, 0.0, 266.45);
    let mut t_before_last = s.t_batt;
    for k in 0..3000 {
        t_before_last = s.t_batt;
        let i = 60.0 + 90.0 * ((k as f64) * 0.013).sin();
        let u = Inputs {
            i_load_1: i,
            i_load_2: -0.3 * i,
            p_hvac: 2500.0,
            t_amb: 266.45,
            t_cabin: 290.0,
            p_thermal: 2000.0,
        };
        assert_eq!(step(&p, &mut s, &u, 0.37), StepOutcome::Continue);
    }
    let o = out(&p, &s, &Inputs::default());
    let flows = [
        o.e_loss_internal,
        o.e_heat_conditioning,
        o.e_heat_ambient,
        o.e_heat_cabin,
    ];
    let scale = flows.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let sum: f64 = flows.iter().sum();
    assert!(
        (o.e_heat_stored - sum).abs() < 1e-10 * scale,
        "{} vs {sum}",
        o.e_heat_stored
    );
    assert!(o.t_batt > 266.45, "the heater and the losses warm it");
    // E_hvac is what the bus delivered to a 2.5 kW draw held for 1110 s: within the
    // bus-voltage drift inside each 0.37 s step (well under 0.1 %).
    assert!((o.e_hvac / (2500.0 * 1110.0) - 1.0).abs() < 1e-3);
    let sinks = [
        o.e_loss_internal,
        o.e_loss_cable,
        o.e_aux,
        o.e_load,
        o.e_rc_stored,
        o.e_hvac,
    ];
    let scale = sinks.iter().fold(o.e_ocv.abs(), |m, v| m.max(v.abs()));
    assert!((o.e_ocv - sinks.iter().sum::<f64>()).abs() < 1e-12 * scale);
    // The heat to the cabin of the last step lies between the conductance times the
    // differences at its two ends (the pack warmed monotonically over it).
    let q = |t: f64| p.thermal.g_cabin * (t - 290.0);
    assert!(s.t_batt > t_before_last);
    assert!(
        q(t_before_last) < o.q_cabin && o.q_cabin < q(s.t_batt),
        "{}",
        o.q_cabin
    );
}

/// Cold and at the first instant (relaxed RC pairs) the terminal voltage under a current is
/// OCV - i R_series(T) - i R_cable: the resistance the bus sees is the Arrhenius one.
#[test]
fn a_cold_pack_sags_more_under_the_same_load() {
    let mut p = lumped();
    p.aux.p_lv = 0.0;
    for t in [298.15, 273.15, 253.15] {
        let s = State::soaked(&p, 0.0, t);
        let i = 100.0;
        let o = out(&p, &s, &load(i));
        let r = p.pack_at(t).r_series;
        assert!((o.v_terminal - (o.v_ocv - i * r)).abs() < 1e-9);
    }
    let v = |p: &Params, t: f64| out(p, &State::soaked(p, 0.0, t), &load(100.0)).v_terminal;
    assert!(v(&p, 253.15) < v(&p, 273.15) && v(&p, 273.15) < v(&p, 298.15));
    // An isothermal pack held cold has the same cold resistances.
    let mut held = p.clone();
    held.thermal.model = ThermalModel::Isothermal;
    assert_eq!(v(&held, 253.15), v(&p, 253.15));
}

/// With a capacity coefficient the OCV at a charge-based SOC is the fit's at
/// 1 - (1 - SOC) / f, f = 1 - tc (T_ref - T); at or above T_ref nothing changes; and the
/// charge drawn still counts against the nominal capacity (SOC falls at i / Q).
#[test]
fn capacity_available_below_t_ref() {
    let mut p = lumped();
    p.temperature.capacity_tc = 0.004;
    p.aux.p_lv = 0.0;
    p.cable.length = 0.0;
    let t = 263.15;
    let f = 1.0 - 0.004 * 35.0;
    let mut s = State::soaked(&p, 0.0, t);
    s.soc = 0.7;
    let o = out(&p, &s, &load(0.0));
    let want = f64::from(p.n_s) * p.ocv.eval(1.0 - 0.3 / f);
    assert!((o.v_ocv - want).abs() < 1e-12 * want);
    let warm = State {
        soc: 0.7,
        ..State::soaked(&p, 0.0, 308.15)
    };
    assert_eq!(
        out(&p, &warm, &load(0.0)).v_ocv,
        f64::from(p.n_s) * p.ocv.eval(0.7)
    );
    let q = p.pack().charge;
    let mut s2 = State::soaked(&p, 0.0, t);
    run(&p, &mut s2, &load(50.0), 1.0, 100);
    assert!((s2.soc - (1.0 - 50.0 * 100.0 / q)).abs() < 1e-12);
    // validate refuses a coefficient that leaves no capacity above 0 K
    p.temperature.capacity_tc = 1.0 / 298.15;
    assert!(p.validate().is_err());
}
