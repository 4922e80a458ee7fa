//! The cabin against independent truth: air properties against tabulated values, the flat
//! plate correlations' continuity at the transition, the cabin node's closed-form response, its
//! heat balance, and a controller that settles on its set point without hunting.

#![allow(clippy::field_reassign_with_default)]

use fmu_cabin::hvac::{Cycle, Heater, HvacMode, LoopMode};
use fmu_cabin::physics::{conductivity, density, nusselt, prandtl, viscosity};
use fmu_cabin::state::{decide_all, step, Inputs, Params, State};

/// A communication step as the runtime and the FMU do it: the node over `h`, then the
/// decision at the communication point.
fn comm_step(p: &Params, s: &mut State, u: &Inputs, h: f64) {
    step(p, s, u, h).unwrap();
    let t = s.time;
    decide_all(p, s, u, t);
}

fn balance(p: &Params, s: &State) -> (f64, f64) {
    let flows = [
        s.e_heat_hvac,
        s.e_heat_ambient,
        s.e_heat_solar,
        s.e_heat_occupants,
        s.e_heat_battery,
    ];
    let scale = flows.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (s.heat_stored(p) - flows.iter().sum::<f64>(), scale)
}

/// Dry air at 300 K and 1 atm, Incropera & DeWitt table A.4: mu = 184.6e-7 Pa s, k = 26.3e-3
/// W/(m K), Pr = 0.707; the ISA density at sea level and 15 degC, 1.225 kg/m3. Sutherland's
/// laws are fits: 1 % is their accuracy here; the density 0.5 % (FASTSim's atmosphere).
#[test]
fn air_properties_match_the_tables() {
    let close = |a: f64, b: f64, tol: f64| (a / b - 1.0).abs() < tol;
    assert!(close(viscosity(300.0), 184.6e-7, 0.01));
    assert!(close(conductivity(300.0), 26.3e-3, 0.01));
    assert!(close(prandtl(300.0), 0.707, 0.01));
    assert!(close(density(288.15, 0.0), 1.225, 0.005));
    // Colder air is denser and more viscous-free: rho rises, mu and k fall.
    assert!(density(266.45, 0.0) > density(298.15, 0.0));
    assert!(viscosity(266.45) < viscosity(298.15));
}

/// Below the transition the laminar flat plate (Incropera 7.30); above it FASTSim's form of the
/// mixed boundary layer, `(0.037 Re^0.8 - 871) Pr` (its cabin.rs): with Incropera's 871 (eq.
/// 7.39) the bracket meets the laminar `0.664 Re^0.5` at Re = 5e5 (0.1 %), so the step there is
/// exactly the ratio Pr / Pr^(1/3) of the two forms.
#[test]
fn flat_plate_correlations_on_either_side_of_the_transition() {
    let pr: f64 = 0.71;
    let lam = nusselt(4.999_999e5, pr);
    assert!((lam / (0.664 * 4.999_999e5f64.sqrt() * pr.cbrt()) - 1.0).abs() < 1e-12);
    let turb = nusselt(5e5, pr);
    let bracket = 0.037 * 5e5f64.powf(0.8) - 871.0;
    assert!((bracket / (0.664 * 5e5f64.sqrt()) - 1.0).abs() < 1e-3);
    assert!((turb / lam - pr / pr.cbrt()).abs() < 1e-3);
    assert!(nusselt(1e6, pr) > turb);
}

/// HVAC off, stopped (a constant conductance), sun and two occupants on a cabin soaked at the
/// ambient: T(t) = T_inf + (T_amb - T_inf) exp(-G t / C), T_inf = T_amb + Q / G (1e-9 K: the
/// update is this closed form), for steps of 0.1 s and 1 s.
#[test]
fn cabin_heats_up_in_the_sun_as_the_closed_form() {
    let mut p = Params::default();
    p.hvac.mode = HvacMode::Off;
    p.battery.heater = Heater::None;
    p.battery.cooling = false;
    p.weather.t_amb = 303.15;
    p.weather.irradiance = 850.0;
    p.shell.occupants = 2;
    let u = Inputs::default();
    let g = p.shell.area() / (1.0 / p.shell.h_stopped + 1.0 / p.shell.h_shell);
    let q = 850.0 * p.shell.glazing_area * p.shell.transmissivity + 2.0 * p.shell.occupant_heat;
    let t_inf = 303.15 + q / g;
    for h in [0.1, 1.0] {
        let mut s = State::initial(&p, 0.0, &u);
        let n = (1800.0 / h) as usize;
        for _ in 0..n {
            comm_step(&p, &mut s, &u, h);
        }
        let t = n as f64 * h;
        let want = t_inf + (303.15 - t_inf) * (-g * t / p.shell.c).exp();
        assert!(
            (s.t_cabin - want).abs() < 1e-9,
            "h {h}: {} vs {want}",
            s.t_cabin
        );
        let (r, scale) = balance(&p, &s);
        assert!(r.abs() < 1e-10 * scale);
        assert_eq!(s.e_heating + s.e_cooling + s.e_conditioning, 0.0);
    }
}

/// Cold-soaked at -6.7 degC at a steady 15 m/s with the resistance heater: first the heater at
/// its 5 kW electric limit, then the cabin settles on the comfort band's lower edge
/// (T_set - deadband) and stays there. Over the last 10 minutes the cabin is within 0.02 K of
/// it, the power moves by less than 0.5 %, the loop never leaves heating, and the mean power is
/// the steady loss G (T_edge - T_amb) - Q_occ (0.5 %: the residual error of the PI in 10
/// minutes). No hunting.
#[test]
fn the_controller_settles_without_hunting() {
    let mut p = Params::default();
    p.weather.t_amb = 266.45;
    p.battery.heater = Heater::None;
    p.battery.cooling = false;
    let u = Inputs {
        v: 15.0,
        ..Inputs::default()
    };
    let mut s = State::initial(&p, 0.0, &u);
    let h = 0.1;
    let mut warmup_at_limit = false;
    let mut late: Vec<(f64, f64)> = Vec::new();
    for k in 0..36_000 {
        comm_step(&p, &mut s, &u, h);
        if k == 100 {
            warmup_at_limit = (s.cabin_demand.electric_heating - 5000.0).abs() < 1e-9;
        }
        if k >= 30_000 {
            assert_eq!(s.cabin_loop.mode, LoopMode::Heating);
            late.push((s.t_cabin, s.cabin_demand.electric_heating));
        }
    }
    assert!(
        warmup_at_limit,
        "the cold start runs the heater at its electric limit"
    );
    let (tmin, tmax) = late
        .iter()
        .fold((f64::MAX, f64::MIN), |a, v| (a.0.min(v.0), a.1.max(v.0)));
    let edge = 295.15 - 0.5;
    assert!(tmin > edge - 0.02 && tmax < edge + 0.02, "{tmin} .. {tmax}");
    let (pmin, pmax) = late
        .iter()
        .fold((f64::MAX, f64::MIN), |a, v| (a.0.min(v.1), a.1.max(v.1)));
    let mean = late.iter().map(|v| v.1).sum::<f64>() / late.len() as f64;
    assert!((pmax - pmin) < 0.005 * mean, "{pmin} .. {pmax}");
    let g = p.shell.conductance(15.0, edge, 266.45, 0.0);
    let steady = g * (edge - 266.45) - p.shell.occupants_heat();
    assert!((mean / steady - 1.0).abs() < 0.005, "{mean} vs {steady}");
    let (r, scale) = balance(&p, &s);
    assert!(r.abs() < 1e-10 * scale);
    // The electric energy is the sum of the held powers; resistive heat equals it.
    assert!((s.e_heat_hvac - s.e_heating).abs() < 1e-9 * s.e_heating);
}

/// At 35 degC in the sun the air conditioner cools the cabin to the band's upper edge; its
/// electric power is the heat removed over COP = f T_cabin / max(T_amb - T_cabin, 5 K).
#[test]
fn air_conditioning_cools_to_the_set_point() {
    let mut p = Params::default();
    p.weather.t_amb = 308.15;
    p.weather.irradiance = 850.0;
    p.battery.heater = Heater::None;
    p.battery.cooling = false;
    let u = Inputs {
        v: 10.0,
        ..Inputs::default()
    };
    let mut s = State::initial(&p, 0.0, &u);
    for _ in 0..24_000 {
        comm_step(&p, &mut s, &u, 0.1);
    }
    assert_eq!(s.cabin_loop.mode, LoopMode::Cooling);
    assert!((s.t_cabin - 295.65).abs() < 0.05, "{}", s.t_cabin);
    let d = s.cabin_demand;
    let cop = p.cycle.cop_fraction * s.t_cabin / (308.15 - s.t_cabin).max(5.0);
    assert!((d.cop - cop).abs() < 1e-12);
    assert!((d.electric_cooling - (-d.thermal) / cop).abs() < 1e-9);
    assert!(s.e_cooling > 0.0 && s.e_heating == 0.0);
}

/// The heat pump's COP is f T / max(T - T_amb, 5 K), at least 1, and 1 (the resistance heater)
/// below the hand-over temperature.
#[test]
fn heat_pump_cop_and_its_low_ambient_hand_over() {
    let c = Cycle {
        cop_fraction: 0.1673,
        cop_dt_min: 5.0,
        heat_pump_t_min: 263.15,
    };
    let cop = c.heating_cop(Heater::HeatPump, 290.0, 270.0);
    assert!((cop - 0.1673 * 290.0 / 20.0).abs() < 1e-12);
    assert_eq!(c.heating_cop(Heater::HeatPump, 290.0, 262.0), 1.0);
    assert_eq!(c.heating_cop(Heater::Resistive, 290.0, 270.0), 1.0);
    // a small lift is floored at 5 K
    assert!((c.heating_cop(Heater::HeatPump, 290.0, 289.0) - 0.1673 * 290.0 / 5.0).abs() < 1e-12);
    // a lift that would give COP < 1 (f T / dT < 1 above dT = 49 K) gets the heater it carries
    let c_low = Cycle {
        heat_pump_t_min: 150.0,
        ..c
    };
    assert_eq!(c_low.heating_cop(Heater::HeatPump, 295.0, 240.0), 1.0);
}

/// A cold pack (the battery's input) is heated into its band and held at its lower edge: the
/// demanded heat rises while it is below, the resistive electric power equals it, and a warm
/// pack inside the band is left alone.
#[test]
fn the_pack_is_conditioned_into_its_band() {
    let mut p = Params::default();
    p.hvac.mode = HvacMode::Off;
    let cold = Inputs {
        t_batt: 266.45,
        ..Inputs::default()
    };
    let mut s = State::initial(&p, 0.0, &cold);
    let mut last = 0.0;
    for _ in 0..600 {
        comm_step(&p, &mut s, &cold, 0.5);
        let q = s.battery_demand.thermal;
        assert!(q >= last, "the integral builds while the pack stays cold");
        last = q;
    }
    assert!(last > 0.0 && last <= 5000.0 + 1e-9);
    assert!((s.battery_demand.electric_heating - last).abs() < 1e-12);
    assert!((s.e_heat_to_battery - s.e_conditioning).abs() < 1e-9 * s.e_conditioning);
    let warm = Inputs {
        t_batt: 295.0,
        ..Inputs::default()
    };
    let mut s = State::initial(&p, 0.0, &warm);
    for _ in 0..100 {
        comm_step(&p, &mut s, &warm, 0.5);
    }
    assert_eq!(s.battery_demand.thermal, 0.0);
    assert_eq!(s.e_conditioning, 0.0);
}

/// One refrigerant circuit heats cabin and pack: while the cabin's heat pump runs, the pack's
/// heat is delivered at the cabin's (warmer) temperature, so its COP is the one of that lift,
/// f T_cabin / (T_cabin - T_amb); with the cabin idle, the pack's own lift counts again.
#[test]
fn a_heat_pump_heating_both_delivers_the_packs_heat_at_the_cabins_temperature() {
    let mut p = Params::default();
    p.weather.t_amb = 268.15;
    p.hvac.heater = Heater::HeatPump;
    p.battery.heater = Heater::HeatPump;
    p.cycle.heat_pump_t_min = 250.0;
    let u = Inputs {
        t_batt: 270.0,
        ..Inputs::default()
    };
    let mut s = State::initial(&p, 0.0, &u);
    for _ in 0..200 {
        comm_step(&p, &mut s, &u, 0.5);
    }
    assert!(s.cabin_demand.thermal > 0.0 && s.battery_demand.thermal > 0.0);
    let lift = (s.t_cabin - p.weather.t_amb).max(p.cycle.cop_dt_min);
    let shared = p.cycle.cop_fraction * s.t_cabin / lift;
    let pack_cop = s.battery_demand.thermal / s.battery_demand.electric_heating;
    assert!(
        (pack_cop - shared.max(1.0)).abs() < 1e-9 * shared,
        "{pack_cop} against {shared}"
    );
    // Its own lift (2 K, floored at cop_dT_min) would give several times that.
    let own = p
        .cycle
        .heating_cop(Heater::HeatPump, u.t_batt, p.weather.t_amb);
    assert!(own > 2.0 * pack_cop);

    p.hvac.mode = HvacMode::Off;
    let mut s = State::initial(&p, 0.0, &u);
    for _ in 0..200 {
        comm_step(&p, &mut s, &u, 0.5);
    }
    let pack_cop = s.battery_demand.thermal / s.battery_demand.electric_heating;
    assert!(
        (pack_cop - own).abs() < 1e-9 * own,
        "{pack_cop} against {own}"
    );
}
