//! The pack's temperature (safe Rust, no FFI): the Arrhenius law of the cell resistances,
//! the capacity available below the reference temperature, and the lumped thermal node
//! heated by the pack's own losses.
//!
//! The node is `C dT/dt = Q_loss + P_thermal + G_amb (T_amb - T) + G_cab (T_cab - T)`, the
//! form of FASTSim 3.1's `RESLumpedThermal`. Over one segment the electrical step holds the
//! current, and with it the mean loss power; with every other term held too, the node is
//! linear with constant coefficients and its exact solution is used, so the heat balance
//! `C (T - T_0) = E_loss_internal + E_heat_conditioning + E_heat_ambient + E_heat_cabin`
//! closes to rounding whatever the step.

use serde::{Deserialize, Serialize};

/// Molar gas constant, J/(mol K) (CODATA 2018, exact).
pub const GAS_CONSTANT: f64 = 8.314_462_618;

/// How the pack's temperature is followed (`thermal.model`, an Enumeration: the order is the
/// items' 1-based values).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ThermalModel {
    /// Held at its soak temperature (the input `T_amb` at initialization) by an ideal thermal
    /// system: the original study's assumption. No heat is followed.
    Isothermal = 1,
    /// The lumped node above.
    Lumped = 2,
}

impl ThermalModel {
    pub const ITEMS: &'static [(&'static str, &'static str)] = &[
        (
            "isothermal",
            "Held at the soak temperature (T_amb at initialization); no heat is followed",
        ),
        (
            "lumped",
            "One thermal node heated by the pack's losses, exchanging with ambient, cabin and the thermal system",
        ),
    ];

    pub fn from_index(k: i32) -> Option<Self> {
        match k {
            1 => Some(Self::Isothermal),
            2 => Some(Self::Lumped),
            _ => None,
        }
    }
}

/// The thermal node's parameters (interface group `thermal.`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Thermal {
    pub model: ThermalModel,
    /// `thermal.C`, J/K: heat capacity of the pack.
    pub c: f64,
    /// `thermal.G_ambient`, W/K: conductance to the ambient air.
    pub g_ambient: f64,
    /// `thermal.G_cabin`, W/K: conductance to the cabin.
    pub g_cabin: f64,
}

impl Default for Thermal {
    /// FASTSim 3.1's 2020 Bolt pack (calibrated on Argonne's dynamometer tests) scaled by pack
    /// energy to the Mamba's 75.77 MJ, the rule FASTSim uses for its Leaf and Model 3.
    fn default() -> Self {
        Self {
            model: ThermalModel::Isothermal,
            c: 61_710.0,
            g_ambient: 18.59,
            g_cabin: 0.3852,
        }
    }
}

/// The temperature dependence of one cell (part of interface group `cell.`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellTemperature {
    /// `cell.T_ref`, K: the temperature the cell's resistances and capacity are given at.
    pub t_ref: f64,
    /// `cell.Ea_series`, J/mol: activation energy of the series resistance.
    pub ea_series: f64,
    /// `cell.Ea_rc`, J/mol: activation energy of both RC pairs' resistances (their
    /// capacitances stay, so the time constants follow the resistances).
    pub ea_rc: f64,
    /// `cell.capacity_tc`, 1/K: share of the capacity that is not available per kelvin below
    /// `T_ref` (none is gained above it).
    pub capacity_tc: f64,
}

impl Default for CellTemperature {
    /// Ecker et al. 2015 (J. Electrochem. Soc. 162, A1836), a Kokam 7.5 A h NMC/graphite cell:
    /// the series resistance follows the electrolyte conductivity (17.1 kJ/mol), the RC pairs
    /// the solid diffusion in graphite (30.3 kJ/mol), the process of seconds to a minute that
    /// the two pairs (8.4 s, 54 s) stand for. No capacity factor by default: below T_ref the
    /// usable charge shrinks through the resistances (the end-of-discharge voltage comes
    /// earlier), which is what a drive-cycle test sees.
    fn default() -> Self {
        Self {
            t_ref: 298.15,
            ea_series: 17_100.0,
            ea_rc: 30_300.0,
            capacity_tc: 0.0,
        }
    }
}

impl CellTemperature {
    /// `exp(Ea/R (1/T - 1/T_ref))`: exactly 1 at `T_ref`.
    pub fn arrhenius(&self, ea: f64, t: f64) -> f64 {
        (ea / GAS_CONSTANT * (1.0 / t - 1.0 / self.t_ref)).exp()
    }

    /// Factor of the series resistance at `t`.
    pub fn series_factor(&self, t: f64) -> f64 {
        self.arrhenius(self.ea_series, t)
    }

    /// Factor of the RC pairs' resistances at `t`.
    pub fn rc_factor(&self, t: f64) -> f64 {
        self.arrhenius(self.ea_rc, t)
    }

    /// Share of the nominal capacity available at `t`, in (0, 1]: exactly 1 at or above
    /// `T_ref`.
    pub fn capacity_factor(&self, t: f64) -> f64 {
        if t >= self.t_ref || self.capacity_tc == 0.0 {
            1.0
        } else {
            1.0 - self.capacity_tc * (self.t_ref - t)
        }
    }
}

/// What the node exchanges over one segment, held: mean loss power, thermal system power and
/// the two temperatures it couples to.
#[derive(Clone, Copy, Debug)]
pub struct NodeInputs {
    /// W
    pub loss_power: f64,
    /// W (> 0 heats the pack)
    pub p_thermal: f64,
    /// K
    pub t_ambient: f64,
    /// K
    pub t_cabin: f64,
}

/// The node's exact step: the new temperature and the heat each path brought in, J.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodeStep {
    pub t: f64,
    pub e_ambient: f64,
    pub e_cabin: f64,
    pub e_conditioning: f64,
}

impl Thermal {
    /// Advances the node from `t0` by `h` with `u` held. With `G = G_amb + G_cab > 0` the
    /// temperature relaxes exponentially towards `T_inf = (Q + P + G_amb T_amb + G_cab T_cab) /
    /// G` with `tau = C / G`; with `G = 0` it is a ramp. The exchanged heats are the
    /// conductances times the exact integrals of the differences.
    pub fn advance(&self, t0: f64, u: &NodeInputs, h: f64) -> NodeStep {
        let g = self.g_ambient + self.g_cabin;
        let e_conditioning = u.p_thermal * h;
        if g == 0.0 {
            let t = t0 + (u.loss_power + u.p_thermal) * h / self.c;
            return NodeStep {
                t,
                e_ambient: 0.0,
                e_cabin: 0.0,
                e_conditioning,
            };
        }
        let t_inf =
            (u.loss_power + u.p_thermal + self.g_ambient * u.t_ambient + self.g_cabin * u.t_cabin)
                / g;
        let z = h * g / self.c;
        let em1 = (-z).exp_m1();
        // T(h) and the mean of T over the step, from one exp_m1 (no cancellation for short
        // steps).
        let t = t0 + (t0 - t_inf) * em1;
        let mean = if z == 0.0 {
            t0
        } else {
            t_inf - (t0 - t_inf) * em1 / z
        };
        NodeStep {
            t,
            e_ambient: self.g_ambient * (u.t_ambient - mean) * h,
            e_cabin: self.g_cabin * (u.t_cabin - mean) * h,
            e_conditioning,
        }
    }
}
