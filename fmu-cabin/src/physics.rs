//! Physics of the cabin FMU (safe Rust, no FFI): air properties, the shell's heat transfer,
//! the solar and occupant loads, and the lumped cabin node.
//!
//! The node is FASTSim 3.1's `LumpedCabin`, `C dT/dt = Q_hvac + G(v) (T_amb - T) + Q_battery`,
//! with two loads FASTSim does not have (solar through the glazing, the occupants). The
//! shell's conductance is a flat plate `L x W` whose outer film coefficient, moving, is the
//! flat-plate correlation of Incropera and DeWitt (Fundamentals of Heat and Mass Transfer, 7th
//! ed., eqs. 7.30 and 7.38, in FASTSim's form: see [`nusselt`]) in series with the shell's own
//! coefficient; stopped, a fixed one.
//! Over one internal step every term is held (the HVAC's powers are decided at the
//! communication points, the film coefficient at the step's start), so the node is linear and
//! is advanced by its exact solution: the heat balance closes to rounding.

use serde::{Deserialize, Serialize};

/// Gas constant of dry air, J/(kg K) (the value FASTSim uses).
pub const R_AIR: f64 = 287.0;
/// Specific heat of air at constant pressure near room temperature, J/(kg K).
pub const CP_AIR: f64 = 1006.0;
/// Reynolds number of the laminar-turbulent transition on a flat plate (Incropera 7.30).
pub const RE_CRITICAL: f64 = 5e5;

/// Standard-atmosphere pressure at elevation `h` (m), Pa: the troposphere model FASTSim uses,
/// `101.29 kPa (T(h) / 288.08 K)^5.256`, `T(h) = 288.19 K - 0.00649 K/m h`.
pub fn pressure_at(h: f64) -> f64 {
    let t = 15.04 - 0.00649 * h + 273.15;
    101.29e3 * (t / 288.08).powf(5.256)
}

/// Dry-air density at temperature `t` (K) and elevation `h` (m), kg/m3 (ideal gas).
pub fn density(t: f64, h: f64) -> f64 {
    pressure_at(h) / (R_AIR * t)
}

/// Dynamic viscosity of air, Pa s: Sutherland's law (mu0 = 1.716e-5 Pa s at 273.15 K,
/// S = 110.4 K; White, Viscous Fluid Flow, table 1-2).
pub fn viscosity(t: f64) -> f64 {
    1.716e-5 * (t / 273.15).powf(1.5) * (273.15 + 110.4) / (t + 110.4)
}

/// Thermal conductivity of air, W/(m K): Sutherland's law (k0 = 0.0241 W/(m K) at 273.15 K,
/// S = 194 K; White, table 1-3).
pub fn conductivity(t: f64) -> f64 {
    0.0241 * (t / 273.15).powf(1.5) * (273.15 + 194.0) / (t + 194.0)
}

/// Prandtl number `cp mu / k`.
pub fn prandtl(t: f64) -> f64 {
    CP_AIR * viscosity(t) / conductivity(t)
}

/// Mean Nusselt number of a flat plate of Reynolds number `re`, as FASTSim 3.1 computes it
/// (`cabin.rs`): laminar `0.664 Re^0.5 Pr^(1/3)` below the transition (Incropera 7.30), and
/// above it `(0.037 Re^0.8 - 871) Pr`, where Incropera's mixed-boundary-layer form (7.38) has
/// `Pr^(1/3)`. We keep FASTSim's form because its cabin parameters (`h_shell`, `h_stopped`)
/// were calibrated with it on Argonne's tests: with the textbook exponent the same parameters
/// would give a shell conductance about 9 % higher at highway speed than the one calibrated.
pub fn nusselt(re: f64, pr: f64) -> f64 {
    if re < RE_CRITICAL {
        0.664 * re.sqrt() * pr.cbrt()
    } else {
        (0.037 * re.powf(0.8) - 871.0) * pr
    }
}

/// The ambient conditions (interface group `weather.`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Weather {
    /// `weather.T_amb`, K: ambient air, also the soak temperature of cabin and pack.
    pub t_amb: f64,
    /// `weather.irradiance`, W/m2: solar irradiance on the glazing.
    pub irradiance: f64,
    /// `weather.elevation`, m: for the air density.
    pub elevation: f64,
}

/// The cabin's shell and loads (interface group `cabin.`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shell {
    /// `cabin.C`, J/K: heat capacity of the cabin (air, trim, seats).
    pub c: f64,
    /// `cabin.length`, m: the flat plate's length along the flow.
    pub length: f64,
    /// `cabin.width`, m.
    pub width: f64,
    /// `cabin.h_shell`, W/(m2 K): the shell's own coefficient (inverse of its resistance).
    pub h_shell: f64,
    /// `cabin.h_stopped`, W/(m2 K): outer film coefficient while stopped.
    pub h_stopped: f64,
    /// `cabin.v_stopped`, m/s: below it the car counts as stopped (FASTSim: 2 mph).
    pub v_stopped: f64,
    /// `cabin.glazing_area`, m2: glazing area the irradiance falls on.
    pub glazing_area: f64,
    /// `cabin.transmissivity`, 1: the glazing's solar transmittance.
    pub transmissivity: f64,
    /// `cabin.occupants`: people in the car.
    pub occupants: i32,
    /// `cabin.occupant_heat`, W: sensible heat of one occupant.
    pub occupant_heat: f64,
}

impl Default for Shell {
    /// FASTSim 3.1's 2020 Bolt cabin (calibrated on Argonne's dynamometer tests); the solar and
    /// occupant loads, which FASTSim does not have, from the sources in docs/cabin.md.
    fn default() -> Self {
        Self {
            c: 74_366.532_013_512_84,
            length: 5.703_381_446_317_97,
            width: 1.765,
            h_shell: 15.029_023_813_975_158,
            h_stopped: 234.798_497_836_989_5,
            v_stopped: 0.894_08,
            glazing_area: 1.5,
            transmissivity: 0.5,
            occupants: 1,
            occupant_heat: 70.0,
        }
    }
}

impl Shell {
    /// The plate's area, m2.
    pub fn area(&self) -> f64 {
        self.length * self.width
    }

    /// Outer film coefficient at speed `v` (m/s) with film temperature `t_film` (K) and
    /// elevation `h` (m), W/(m2 K); `h_stopped` at or below `v_stopped`.
    pub fn film_coefficient(&self, v: f64, t_film: f64, h: f64) -> f64 {
        if v <= self.v_stopped {
            return self.h_stopped;
        }
        let re = density(t_film, h) * v * self.length / viscosity(t_film);
        nusselt(re, prandtl(t_film)) * conductivity(t_film) / self.length
    }

    /// Conductance from the cabin to the ambient, W/K: the film in series with the shell.
    pub fn conductance(&self, v: f64, t_cabin: f64, t_amb: f64, h: f64) -> f64 {
        let film = self.film_coefficient(v, 0.5 * (t_cabin + t_amb), h);
        self.area() / (1.0 / film + 1.0 / self.h_shell)
    }

    /// Solar heat through the glazing, W.
    pub fn solar(&self, irradiance: f64) -> f64 {
        irradiance * self.glazing_area * self.transmissivity
    }

    /// Sensible heat of the occupants, W.
    pub fn occupants_heat(&self) -> f64 {
        f64::from(self.occupants) * self.occupant_heat
    }
}

/// The loads on the cabin held over one internal step, W (G in W/K).
#[derive(Clone, Copy, Debug)]
pub struct CabinLoads {
    pub g: f64,
    pub t_amb: f64,
    pub hvac: f64,
    pub solar: f64,
    pub occupants: f64,
    pub battery: f64,
}

/// One exact step of the cabin node: the end temperature and the heat each path brought, J.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CabinStep {
    pub t: f64,
    pub ambient: f64,
    pub hvac: f64,
    pub solar: f64,
    pub occupants: f64,
    pub battery: f64,
}

/// Advances the cabin from `t0` by `h` with `l` held: `T_inf = T_amb + Q / G`,
/// `T(h) = T_inf + (T0 - T_inf) exp(-G h / C)`; the ambient's heat is `G` times the exact
/// integral of `T_amb - T`.
pub fn advance_cabin(c: f64, t0: f64, l: &CabinLoads, h: f64) -> CabinStep {
    let q = l.hvac + l.solar + l.occupants + l.battery;
    let (t, ambient) = if l.g > 0.0 {
        let t_inf = l.t_amb + q / l.g;
        let z = h * l.g / c;
        let em1 = (-z).exp_m1();
        let t = t0 + (t0 - t_inf) * em1;
        let mean = if z == 0.0 {
            t0
        } else {
            t_inf - (t0 - t_inf) * em1 / z
        };
        (t, l.g * (l.t_amb - mean) * h)
    } else {
        (t0 + q * h / c, 0.0)
    };
    CabinStep {
        t,
        ambient,
        hvac: l.hvac * h,
        solar: l.solar * h,
        occupants: l.occupants * h,
        battery: l.battery * h,
    }
}
