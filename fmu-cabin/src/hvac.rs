//! The HVAC (safe Rust, no FFI): the cabin's heating and air conditioning and the pack's
//! thermal conditioning, each a PID controller sampled at the communication points.
//!
//! The structure follows FASTSim 3.1's `HVACSystemForLumpedCabinAndRES` (PID gains, thermal and
//! electric power limits, COP as a fraction of the ideal with a 5 K floor on the temperature
//! difference, resistive heating at COP 1), with two changes so that the controller does not
//! hunt: the deadband separates the modes (heating starts below `T_set - deadband` and lasts
//! until the cabin is above `T_set + deadband` with the heating backed off to nothing, and the
//! other way round for cooling) instead of switching the power off inside it, and the integral
//! term is neither reset inside the deadband nor wound up while the output is at a limit. In steady state the integral carries
//! the load and the temperature sits on the set point with a steady power; FASTSim's
//! controller cycles at the deadband's edge with the same mean power.

use serde::{Deserialize, Serialize};

/// What the cabin's HVAC does (`hvac.mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum HvacMode {
    Off = 1,
    /// Heat or cool the cabin to the set point.
    Auto = 2,
}

impl HvacMode {
    pub const ITEMS: &'static [(&'static str, &'static str)] = &[
        ("off", "No cabin heating or cooling"),
        ("auto", "Heat or cool the cabin to hvac.T_set"),
    ];

    pub fn from_index(k: i32) -> Option<Self> {
        match k {
            1 => Some(Self::Off),
            2 => Some(Self::Auto),
            _ => None,
        }
    }
}

/// Where the heat comes from (`hvac.heater`, `battery.heater`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Heater {
    None = 1,
    /// Electric resistance (PTC), COP 1.
    Resistive = 2,
    /// Vapour-compression heat pump, COP a fraction of the ideal; resistive below its
    /// low-ambient limit.
    HeatPump = 3,
}

impl Heater {
    pub const ITEMS: &'static [(&'static str, &'static str)] = &[
        ("none", "No heating"),
        ("resistive", "Electric resistance heater, COP 1"),
        (
            "heat_pump",
            "Heat pump (COP a fraction of the ideal), resistive below hvac.heat_pump_T_min",
        ),
    ];

    pub fn from_index(k: i32) -> Option<Self> {
        match k {
            1 => Some(Self::None),
            2 => Some(Self::Resistive),
            3 => Some(Self::HeatPump),
            _ => None,
        }
    }
}

/// A PID controller's gains and limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pid {
    /// W/K
    pub kp: f64,
    /// W/(K s)
    pub ki: f64,
    /// J/K (on the measured temperature's rate)
    pub kd: f64,
    /// W: the integral term's limit.
    pub i_max: f64,
}

/// The heat pump and air conditioner's refrigerant cycle (shared by cabin and pack).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cycle {
    /// `hvac.cop_fraction`, 1: COP as a share of the ideal (Carnot) COP.
    pub cop_fraction: f64,
    /// `hvac.cop_dT_min`, K: the smallest temperature lift the ideal COP is computed with.
    pub cop_dt_min: f64,
    /// `hvac.heat_pump_T_min`, K: below this ambient the heat pump hands over to resistance.
    pub heat_pump_t_min: f64,
}

impl Cycle {
    /// COP of heating a body at `t_hot` from the ambient `t_amb` with `heater`.
    pub fn heating_cop(&self, heater: Heater, t_hot: f64, t_amb: f64) -> f64 {
        match heater {
            Heater::None => 0.0,
            Heater::Resistive => 1.0,
            Heater::HeatPump => {
                if t_amb < self.heat_pump_t_min {
                    return 1.0;
                }
                let ideal = t_hot / (t_hot - t_amb).max(self.cop_dt_min);
                // Never worse than the resistance heater it carries.
                (self.cop_fraction * ideal).max(1.0)
            }
        }
    }

    /// COP of cooling a body at `t_cold` against the ambient `t_amb`.
    pub fn cooling_cop(&self, t_cold: f64, t_amb: f64) -> f64 {
        self.cop_fraction * t_cold / (t_amb - t_cold).max(self.cop_dt_min)
    }
}

/// The cabin loop's parameters (interface group `hvac.`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CabinHvac {
    pub mode: HvacMode,
    pub heater: Heater,
    /// `hvac.T_set`, K.
    pub t_set: f64,
    /// `hvac.deadband`, K.
    pub deadband: f64,
    pub pid: Pid,
    /// `hvac.P_thermal_max`, W.
    pub p_thermal_max: f64,
    /// `hvac.P_electric_max`, W.
    pub p_electric_max: f64,
}

/// The pack's conditioning loop (interface group `battery.`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PackConditioning {
    pub heater: Heater,
    /// `battery.cooling`: the air conditioner also cools the pack.
    pub cooling: bool,
    /// `battery.T_set`, K.
    pub t_set: f64,
    /// `battery.deadband`, K: heated below `T_set - deadband`, cooled above `T_set + deadband`.
    pub deadband: f64,
    pub pid: Pid,
    /// `battery.P_thermal_max`, W.
    pub p_thermal_max: f64,
    /// `battery.P_electric_max`, W.
    pub p_electric_max: f64,
}

/// What a loop is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LoopMode {
    Idle,
    Heating,
    Cooling,
}

/// A loop's controller state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoopState {
    pub mode: LoopMode,
    /// W
    pub integral: f64,
    /// The measured temperature at the last decision, K.
    pub t_prev: f64,
}

impl LoopState {
    pub fn new(t: f64) -> Self {
        Self {
            mode: LoopMode::Idle,
            integral: 0.0,
            t_prev: t,
        }
    }
}

/// One loop's decision for the coming step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Demand {
    /// Heat into the body, W (< 0 cools it).
    pub thermal: f64,
    /// Electric power for heating, W.
    pub electric_heating: f64,
    /// Electric power for cooling, W.
    pub electric_cooling: f64,
    /// The COP used (0 when idle).
    pub cop: f64,
}

/// What a loop regulates: heated towards `heat_to` when below `heat_below`, cooled towards
/// `cool_to` when above `cool_above`; a mode lasts until the other one's threshold is
/// crossed.
#[derive(Clone, Copy, Debug)]
pub struct Targets {
    pub heat_below: f64,
    pub heat_to: f64,
    pub cool_above: f64,
    pub cool_to: f64,
    pub can_heat: bool,
    pub can_cool: bool,
}

/// The limits and cycle a loop works with.
#[derive(Clone, Copy, Debug)]
pub struct Plant<'a> {
    pub pid: &'a Pid,
    pub heater: Heater,
    pub cycle: &'a Cycle,
    pub p_thermal_max: f64,
    pub p_electric_max: f64,
    /// The lowest temperature a heat pump delivers this loop's heat at: the body's own, or
    /// that of another body the same refrigerant circuit heats at the same time (one circuit
    /// condenses at the warmer load's temperature; FASTSim 3.1 likewise computes one COP at
    /// the load furthest from the ambient).
    pub t_delivery_min: f64,
}

/// The PID decision of one loop at a communication point: `t` the body's temperature now,
/// `dt` the time since the last decision (0 at initialization: no integral, no derivative).
pub fn decide(
    s: &mut LoopState,
    target: &Targets,
    plant: &Plant,
    t: f64,
    t_amb: f64,
    dt: f64,
) -> Demand {
    // A mode hands over to the other only once it has backed off completely (its integral
    // run down to 0): an overshoot past the far edge of the deadband is corrected by the
    // running loop, not by starting the other one.
    let backed_off = s.integral == 0.0;
    let next = match s.mode {
        LoopMode::Idle | LoopMode::Cooling
            if target.can_heat
                && t < target.heat_below
                && (s.mode == LoopMode::Idle || backed_off) =>
        {
            LoopMode::Heating
        }
        LoopMode::Idle | LoopMode::Heating
            if target.can_cool
                && t > target.cool_above
                && (s.mode == LoopMode::Idle || backed_off) =>
        {
            LoopMode::Cooling
        }
        LoopMode::Heating if !target.can_heat => LoopMode::Idle,
        LoopMode::Cooling if !target.can_cool => LoopMode::Idle,
        mode => mode,
    };
    if next != s.mode {
        s.integral = 0.0;
        s.mode = next;
    }
    let rate = if dt > 0.0 { (t - s.t_prev) / dt } else { 0.0 };
    s.t_prev = t;
    let (error, sign) = match s.mode {
        LoopMode::Idle => return Demand::default(),
        LoopMode::Heating => (target.heat_to - t, 1.0),
        LoopMode::Cooling => (t - target.cool_to, -1.0),
    };
    let pid = plant.pid;
    let integral = (s.integral + pid.ki * error * dt).clamp(0.0, pid.i_max);
    // Derivative on the measurement, in the direction that opposes the loop's own action.
    let request = pid.kp * error + integral - sign * pid.kd * rate;
    let cop = if sign > 0.0 {
        plant
            .cycle
            .heating_cop(plant.heater, t.max(plant.t_delivery_min), t_amb)
    } else {
        plant.cycle.cooling_cop(t, t_amb)
    };
    let mut heat = request.clamp(0.0, plant.p_thermal_max);
    let mut electric = heat / cop;
    if electric > plant.p_electric_max {
        electric = plant.p_electric_max;
        heat = electric * cop;
    }
    // Conditional integration: no wind-up while the output is held at a limit.
    let saturated = request > heat;
    if !(saturated && integral > s.integral) {
        s.integral = integral;
    }
    if heat <= 0.0 {
        return Demand {
            cop,
            ..Demand::default()
        };
    }
    if sign > 0.0 {
        Demand {
            thermal: heat,
            electric_heating: electric,
            electric_cooling: 0.0,
            cop,
        }
    } else {
        Demand {
            thermal: -heat,
            electric_heating: 0.0,
            electric_cooling: electric,
            cop,
        }
    }
}
