//! The cabin FMU's parameters, inputs and state, and its step (safe Rust, no FFI).

use crate::hvac::{
    decide, CabinHvac, Cycle, Demand, Heater, HvacMode, LoopState, PackConditioning, Pid, Plant,
    Targets,
};
use crate::physics::{advance_cabin, CabinLoads, Shell, Weather};
use serde::{Deserialize, Serialize};

/// Every parameter. `Default` is FASTSim 3.1's 2020 Bolt (cabin, HVAC and pack conditioning)
/// at the Mamba's 25 degC, with the controllers' gains tuned for the continuous PI used here.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    pub weather: Weather,
    pub shell: Shell,
    pub hvac: CabinHvac,
    pub battery: PackConditioning,
    pub cycle: Cycle,
    /// `solver.max_step`, s.
    pub max_step: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            weather: Weather {
                t_amb: 298.15,
                irradiance: 0.0,
                elevation: 0.0,
            },
            shell: Shell::default(),
            hvac: CabinHvac {
                mode: HvacMode::Auto,
                heater: Heater::Resistive,
                t_set: 295.15,
                deadband: 0.5,
                // FASTSim's proportional and derivative gains; the integral gain for a critically
                // damped loop on this cabin (docs/cabin.md): FASTSim's 34 W/(K s) belongs to its
                // on/off-like law and would overshoot by a third here.
                pid: Pid {
                    kp: 881.632_131_701_463_1,
                    ki: 3.2,
                    kd: 10.0,
                    i_max: 15_000.0,
                },
                p_thermal_max: 15_000.0,
                p_electric_max: 5_000.0,
            },
            battery: PackConditioning {
                heater: Heater::Resistive,
                cooling: true,
                t_set: 295.15,
                deadband: 15.0,
                // Tuned for this pack (docs/cabin.md): at its limit 5 K below the band's edge,
                // critically damped there.
                pid: Pid {
                    kp: 1000.0,
                    ki: 1.45,
                    kd: 10.0,
                    i_max: 15_000.0,
                },
                p_thermal_max: 15_000.0,
                p_electric_max: 5_000.0,
            },
            cycle: Cycle {
                cop_fraction: 0.167_294_827_476_839_3,
                cop_dt_min: 5.0,
                heat_pump_t_min: 263.15,
            },
            max_step: 1.0,
        }
    }
}

impl Params {
    /// The rules between parameters (each one's own range is the variable table's).
    pub fn validate(&self) -> Result<(), String> {
        let b = &self.battery;
        if b.t_set - b.deadband <= 0.0 {
            return Err(format!(
                "battery.T_set - battery.deadband = {} K: the heating threshold must be above 0 K",
                b.t_set - b.deadband
            ));
        }
        if self.shell.area() <= 0.0 || !self.shell.area().is_finite() {
            return Err(format!(
                "cabin.length * cabin.width = {} m2 must be finite and > 0",
                self.shell.area()
            ));
        }
        Ok(())
    }

    fn cabin_targets(&self) -> Targets {
        let h = &self.hvac;
        let on = h.mode == HvacMode::Auto;
        // The deadband is the comfort band: the cabin is held at its edge nearest the
        // ambient, where FASTSim's controller also settles on average, at the least energy.
        Targets {
            heat_below: h.t_set - h.deadband,
            heat_to: h.t_set - h.deadband,
            cool_above: h.t_set + h.deadband,
            cool_to: h.t_set + h.deadband,
            can_heat: on && h.heater != Heater::None,
            can_cool: on,
        }
    }

    /// The pack is held at the edges of its band: heated up to `T_set - deadband`, cooled
    /// down to `T_set + deadband`.
    fn battery_targets(&self) -> Targets {
        let b = &self.battery;
        Targets {
            heat_below: b.t_set - b.deadband,
            heat_to: b.t_set - b.deadband,
            cool_above: b.t_set + b.deadband,
            cool_to: b.t_set + b.deadband,
            can_heat: b.heater != Heater::None,
            can_cool: b.cooling,
        }
    }
}

/// The inputs, held over a communication step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// `v`, m/s: vehicle speed (for the shell's film coefficient).
    pub v: f64,
    /// `T_batt`, K: the pack's temperature.
    pub t_batt: f64,
    /// `Q_battery`, W: heat from the pack into the cabin.
    pub q_battery: f64,
}

impl Default for Inputs {
    fn default() -> Self {
        Self {
            v: 0.0,
            t_batt: 298.15,
            q_battery: 0.0,
        }
    }
}

/// Everything that evolves, with the HVAC's decisions for the coming step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub time: f64,
    /// K
    pub t_cabin: f64,
    /// The soak temperature the run started from, K.
    pub t_soak: f64,
    pub cabin_loop: LoopState,
    pub battery_loop: LoopState,
    /// Held over the coming step.
    pub cabin_demand: Demand,
    pub battery_demand: Demand,
    /// When the last decision was taken, s.
    pub decided_at: f64,
    /// Electric energies, J: cabin heating, cabin cooling, pack conditioning.
    pub e_heating: f64,
    pub e_cooling: f64,
    pub e_conditioning: f64,
    /// Heats into the cabin, J.
    pub e_heat_hvac: f64,
    pub e_heat_ambient: f64,
    pub e_heat_solar: f64,
    pub e_heat_occupants: f64,
    pub e_heat_battery: f64,
    /// Heat the HVAC put into the pack, J.
    pub e_heat_to_battery: f64,
}

impl State {
    /// Soaked at the ambient, the HVAC idle until its first decision at the end of the first
    /// step.
    pub fn initial(p: &Params, start_time: f64, inputs: &Inputs) -> Self {
        let t = p.weather.t_amb;
        Self {
            time: start_time,
            t_cabin: t,
            t_soak: t,
            cabin_loop: LoopState::new(t),
            battery_loop: LoopState::new(inputs.t_batt),
            cabin_demand: Demand::default(),
            battery_demand: Demand::default(),
            decided_at: start_time,
            e_heating: 0.0,
            e_cooling: 0.0,
            e_conditioning: 0.0,
            e_heat_hvac: 0.0,
            e_heat_ambient: 0.0,
            e_heat_solar: 0.0,
            e_heat_occupants: 0.0,
            e_heat_battery: 0.0,
            e_heat_to_battery: 0.0,
        }
    }

    /// `E_heat_stored`, J: `C (T_cabin - T_soak)`.
    pub fn heat_stored(&self, p: &Params) -> f64 {
        p.shell.c * (self.t_cabin - self.t_soak)
    }

    /// The electric power drawn at the bus over the coming step, W.
    pub fn electric_power(&self) -> f64 {
        let c = &self.cabin_demand;
        let b = &self.battery_demand;
        c.electric_heating + c.electric_cooling + (b.electric_heating + b.electric_cooling)
    }

    pub fn is_finite(&self) -> bool {
        [
            self.time,
            self.t_cabin,
            self.cabin_loop.integral,
            self.battery_loop.integral,
            self.cabin_demand.thermal,
            self.battery_demand.thermal,
            self.e_heating,
            self.e_cooling,
            self.e_conditioning,
            self.e_heat_hvac,
            self.e_heat_ambient,
            self.e_heat_solar,
            self.e_heat_occupants,
            self.e_heat_battery,
            self.e_heat_to_battery,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// Advances the cabin by `dt` with the inputs and the HVAC's demands held; the energies by
/// the same held powers. Leaves `state` unchanged on a non-finite result.
pub fn step(p: &Params, state: &mut State, u: &Inputs, dt: f64) -> Result<(), String> {
    if !(dt.is_finite() && dt >= 0.0) {
        return Err(format!(
            "internal step dt = {dt} s: must be finite and >= 0"
        ));
    }
    let mut next = state.clone();
    let t_amb = p.weather.t_amb;
    let loads = CabinLoads {
        g: p.shell
            .conductance(u.v, state.t_cabin, t_amb, p.weather.elevation),
        t_amb,
        hvac: state.cabin_demand.thermal,
        solar: p.shell.solar(p.weather.irradiance),
        occupants: p.shell.occupants_heat(),
        battery: u.q_battery,
    };
    let s = advance_cabin(p.shell.c, state.t_cabin, &loads, dt);
    next.t_cabin = s.t;
    next.e_heat_ambient += s.ambient;
    next.e_heat_hvac += s.hvac;
    next.e_heat_solar += s.solar;
    next.e_heat_occupants += s.occupants;
    next.e_heat_battery += s.battery;
    let c = &state.cabin_demand;
    let b = &state.battery_demand;
    next.e_heating += c.electric_heating * dt;
    next.e_cooling += c.electric_cooling * dt;
    next.e_conditioning += (b.electric_heating + b.electric_cooling) * dt;
    next.e_heat_to_battery += b.thermal * dt;
    next.time = state.time + dt;
    if !next.is_finite() {
        return Err(format!(
            "the cabin state overflowed in the step from t = {} s: {next:?}",
            state.time
        ));
    }
    *state = next;
    Ok(())
}

/// The HVAC's decisions for the coming step, at the communication point `time`: both loops
/// sample their temperatures (the cabin's, the pack's input) and hold their demands.
pub fn decide_all(p: &Params, state: &mut State, u: &Inputs, time: f64) {
    let dt = (time - state.decided_at).max(0.0);
    let t_amb = p.weather.t_amb;
    let cabin_plant = Plant {
        pid: &p.hvac.pid,
        heater: p.hvac.heater,
        cycle: &p.cycle,
        p_thermal_max: p.hvac.p_thermal_max,
        p_electric_max: p.hvac.p_electric_max,
        t_delivery_min: f64::NEG_INFINITY,
    };
    state.cabin_demand = decide(
        &mut state.cabin_loop,
        &p.cabin_targets(),
        &cabin_plant,
        state.t_cabin,
        t_amb,
        dt,
    );
    let pack_plant = Plant {
        pid: &p.battery.pid,
        heater: p.battery.heater,
        cycle: &p.cycle,
        p_thermal_max: p.battery.p_thermal_max,
        p_electric_max: p.battery.p_electric_max,
        // The pack's heat pump is the cabin's circuit: while it heats the cabin as well, the
        // pack's heat is delivered at the cabin's temperature.
        t_delivery_min: if p.hvac.heater == Heater::HeatPump && state.cabin_demand.thermal > 0.0 {
            state.t_cabin
        } else {
            f64::NEG_INFINITY
        },
    };
    state.battery_demand = decide(
        &mut state.battery_loop,
        &p.battery_targets(),
        &pack_plant,
        u.t_batt,
        t_amb,
        dt,
    );
    state.decided_at = time;
}
