//! Cabin.fmu: the cabin, its solar and occupant loads, the HVAC (heating by resistance or heat
//! pump, air conditioning) and the pack's thermal conditioning, with the run's weather as its
//! parameters. The physics is in [`physics`], [`hvac`] and [`state`]; this file is the variable
//! table and the mapping onto the FMI runtime.

pub mod hvac;
pub mod physics;
pub mod state;

use fmi_export::{EventLog, InitContext, Model, ModelInfo, StepOutcome, Variable};
use hvac::{Heater, HvacMode};
use serde::{Deserialize, Serialize};
use state::{Inputs, Params, State};

/// The whole FMU value.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Cabin {
    p: Params,
    u: Inputs,
    s: State,
    /// The end of the current communication step: the HVAC decides there.
    comm_end: f64,
}

type V = Variable<Cabin>;

fn heater_index(h: Heater) -> i32 {
    h as i32
}

const VARIABLES: &[V] = &[
    // Inputs
    V::real("v", "m/s", "Vehicle speed (the shell's outer heat transfer)", |m| m.u.v)
        .input(|m, v| m.u.v = v)
        .min(0.0)
        .max(200.0)
        .display("km/h"),
    V::real("T_batt", "K", "Pack temperature (for its conditioning)", |m| m.u.t_batt)
        .input(|m, v| m.u.t_batt = v)
        .min(150.0)
        .max(400.0)
        .display("degC"),
    V::real(
        "Q_battery",
        "W",
        "Heat from the pack into the cabin (the battery's Q_cabin)",
        |m| m.u.q_battery,
    )
    .input(|m, v| m.u.q_battery = v)
    .min(-1e6)
    .max(1e6),
    // Outputs: all functions of the state (the HVAC's powers are decided at the communication
    // points and held over the coming step), so none depends directly on an input.
    V::real(
        "T_amb",
        "K",
        "Ambient air temperature (weather.T_amb, for the other FMUs)",
        |m| m.p.weather.t_amb,
    )
    .discrete()
    .initially_depends_on(&["weather.T_amb"])
    .display("degC"),
    V::real("T_cabin", "K", "Cabin air temperature", |m| m.s.t_cabin)
        .initially_depends_on(&["weather.T_amb"])
        .display("degC"),
    V::real(
        "P_hvac",
        "W",
        "Electric power drawn at the bus over the coming step (heating, cooling, pack conditioning)",
        |m| m.s.electric_power(),
    )
    .discrete()
    .display("kW"),
    V::real(
        "P_battery_thermal",
        "W",
        "Heat put into the pack over the coming step (< 0 cools it)",
        |m| m.s.battery_demand.thermal,
    )
    .discrete()
    .display("kW"),
    V::real(
        "P_cabin_thermal",
        "W",
        "Heat put into the cabin over the coming step (< 0 cools it)",
        |m| m.s.cabin_demand.thermal,
    )
    .discrete()
    .display("kW"),
    V::real(
        "P_heating",
        "W",
        "Electric power for cabin heating over the coming step",
        |m| m.s.cabin_demand.electric_heating,
    )
    .discrete()
    .display("kW"),
    V::real(
        "P_cooling",
        "W",
        "Electric power for cabin cooling over the coming step",
        |m| m.s.cabin_demand.electric_cooling,
    )
    .discrete()
    .display("kW"),
    V::real(
        "P_conditioning",
        "W",
        "Electric power for the pack's heating or cooling over the coming step",
        |m| m.s.battery_demand.electric_heating + m.s.battery_demand.electric_cooling,
    )
    .discrete()
    .display("kW"),
    V::real(
        "COP",
        "1",
        "Coefficient of performance of the cabin loop over the coming step (0 when idle)",
        |m| m.s.cabin_demand.cop,
    )
    .discrete(),
    V::real(
        "E_heating",
        "J",
        "Electric energy for cabin heating",
        |m| m.s.e_heating,
    )
    .display("kWh"),
    V::real(
        "E_cooling",
        "J",
        "Electric energy for cabin cooling",
        |m| m.s.e_cooling,
    )
    .display("kWh"),
    V::real(
        "E_conditioning",
        "J",
        "Electric energy for the pack's heating and cooling",
        |m| m.s.e_conditioning,
    )
    .display("kWh"),
    V::real(
        "E_heat_hvac",
        "J",
        "Heat the HVAC put into the cabin (< 0: taken out)",
        |m| m.s.e_heat_hvac,
    )
    .display("kWh"),
    V::real(
        "E_heat_ambient",
        "J",
        "Heat from the ambient through the shell into the cabin",
        |m| m.s.e_heat_ambient,
    )
    .display("kWh"),
    V::real(
        "E_heat_solar",
        "J",
        "Solar heat through the glazing",
        |m| m.s.e_heat_solar,
    )
    .display("kWh"),
    V::real(
        "E_heat_occupants",
        "J",
        "Sensible heat of the occupants",
        |m| m.s.e_heat_occupants,
    )
    .display("kWh"),
    V::real(
        "E_heat_battery",
        "J",
        "Heat from the pack into the cabin",
        |m| m.s.e_heat_battery,
    )
    .display("kWh"),
    V::real(
        "E_heat_stored",
        "J",
        "Heat stored in the cabin since the start, C (T_cabin - T_soak)",
        |m| m.s.heat_stored(&m.p),
    )
    .display("kWh"),
    V::real(
        "E_heat_to_battery",
        "J",
        "Heat the conditioning put into the pack (< 0: taken out)",
        |m| m.s.e_heat_to_battery,
    )
    .display("kWh"),
    // Parameters: the weather
    V::real(
        "weather.T_amb",
        "K",
        "Ambient air temperature, also the soak temperature of cabin and pack at the start",
        |m| m.p.weather.t_amb,
    )
    .parameter(|m, v| m.p.weather.t_amb = v)
    .min(200.0)
    .max(350.0)
    .display("degC"),
    V::real(
        "weather.irradiance",
        "W/m2",
        "Solar irradiance on the glazing",
        |m| m.p.weather.irradiance,
    )
    .parameter(|m, v| m.p.weather.irradiance = v)
    .min(0.0)
    .max(1500.0),
    V::real(
        "weather.elevation",
        "m",
        "Elevation, for the air density (standard atmosphere)",
        |m| m.p.weather.elevation,
    )
    .parameter(|m, v| m.p.weather.elevation = v)
    .min(-500.0)
    .max(6000.0),
    // The cabin
    V::real("cabin.C", "J/K", "Heat capacity of the cabin", |m| m.p.shell.c)
        .parameter(|m, v| m.p.shell.c = v)
        .above(0.0)
        .display("kJ/K"),
    V::real(
        "cabin.length",
        "m",
        "Length of the flat plate the shell is modelled as (along the flow)",
        |m| m.p.shell.length,
    )
    .parameter(|m, v| m.p.shell.length = v)
    .above(0.0),
    V::real("cabin.width", "m", "Width of that plate", |m| m.p.shell.width)
        .parameter(|m, v| m.p.shell.width = v)
        .above(0.0),
    V::real(
        "cabin.h_shell",
        "W/(m2.K)",
        "Heat transfer coefficient of the shell itself (in series with the outer film)",
        |m| m.p.shell.h_shell,
    )
    .parameter(|m, v| m.p.shell.h_shell = v)
    .above(0.0),
    V::real(
        "cabin.h_stopped",
        "W/(m2.K)",
        "Outer film coefficient while stopped",
        |m| m.p.shell.h_stopped,
    )
    .parameter(|m, v| m.p.shell.h_stopped = v)
    .above(0.0),
    V::real(
        "cabin.v_stopped",
        "m/s",
        "Speed at or below which the car counts as stopped",
        |m| m.p.shell.v_stopped,
    )
    .parameter(|m, v| m.p.shell.v_stopped = v)
    .min(0.0)
    .display("km/h"),
    V::real(
        "cabin.glazing_area",
        "m2",
        "Glazing area the irradiance falls on",
        |m| m.p.shell.glazing_area,
    )
    .parameter(|m, v| m.p.shell.glazing_area = v)
    .min(0.0),
    V::real(
        "cabin.transmissivity",
        "1",
        "Solar transmittance of the glazing",
        |m| m.p.shell.transmissivity,
    )
    .parameter(|m, v| m.p.shell.transmissivity = v)
    .min(0.0)
    .max(1.0),
    V::integer("cabin.occupants", "People in the car", |m| m.p.shell.occupants)
        .parameter_integer(|m, v| m.p.shell.occupants = v)
        .range(0, Some(9)),
    V::real(
        "cabin.occupant_heat",
        "W",
        "Sensible heat of one occupant",
        |m| m.p.shell.occupant_heat,
    )
    .parameter(|m, v| m.p.shell.occupant_heat = v)
    .min(0.0)
    .max(500.0),
    // The cabin's HVAC
    V::enumeration(
        "hvac.mode",
        "HvacMode",
        HvacMode::ITEMS,
        "What the cabin's HVAC does",
        |m| m.p.hvac.mode as i32,
    )
    .parameter_integer(|m, k| {
        if let Some(mode) = HvacMode::from_index(k) {
            m.p.hvac.mode = mode;
        }
    }),
    V::enumeration(
        "hvac.heater",
        "Heater",
        Heater::ITEMS,
        "The cabin's heat source",
        |m| heater_index(m.p.hvac.heater),
    )
    .parameter_integer(|m, k| {
        if let Some(h) = Heater::from_index(k) {
            m.p.hvac.heater = h;
        }
    }),
    V::real("hvac.T_set", "K", "Cabin set point", |m| m.p.hvac.t_set)
        .parameter(|m, v| m.p.hvac.t_set = v)
        .min(250.0)
        .max(320.0)
        .display("degC"),
    V::real(
        "hvac.deadband",
        "K",
        "Heating starts below T_set - deadband, cooling above T_set + deadband",
        |m| m.p.hvac.deadband,
    )
    .parameter(|m, v| m.p.hvac.deadband = v)
    .min(0.0)
    .max(20.0),
    V::real("hvac.Kp", "W/K", "Proportional gain", |m| m.p.hvac.pid.kp)
        .parameter(|m, v| m.p.hvac.pid.kp = v)
        .min(0.0),
    V::real("hvac.Ki", "W/(K.s)", "Integral gain", |m| m.p.hvac.pid.ki)
        .parameter(|m, v| m.p.hvac.pid.ki = v)
        .min(0.0),
    V::real(
        "hvac.Kd",
        "J/K",
        "Derivative gain (on the cabin temperature's rate)",
        |m| m.p.hvac.pid.kd,
    )
    .parameter(|m, v| m.p.hvac.pid.kd = v)
    .min(0.0),
    V::real(
        "hvac.P_i_max",
        "W",
        "Limit of the integral term",
        |m| m.p.hvac.pid.i_max,
    )
    .parameter(|m, v| m.p.hvac.pid.i_max = v)
    .min(0.0)
    .display("kW"),
    V::real(
        "hvac.P_thermal_max",
        "W",
        "Most heat the HVAC puts into or takes out of the cabin",
        |m| m.p.hvac.p_thermal_max,
    )
    .parameter(|m, v| m.p.hvac.p_thermal_max = v)
    .min(0.0)
    .display("kW"),
    V::real(
        "hvac.P_electric_max",
        "W",
        "Most electric power the cabin's heating or cooling draws",
        |m| m.p.hvac.p_electric_max,
    )
    .parameter(|m, v| m.p.hvac.p_electric_max = v)
    .min(0.0)
    .display("kW"),
    V::real(
        "hvac.cop_fraction",
        "1",
        "COP of the heat pump and the air conditioner as a share of the ideal (Carnot) COP",
        |m| m.p.cycle.cop_fraction,
    )
    .parameter(|m, v| m.p.cycle.cop_fraction = v)
    .above(0.0)
    .max(1.0),
    V::real(
        "hvac.cop_dT_min",
        "K",
        "Smallest temperature lift the ideal COP is computed with",
        |m| m.p.cycle.cop_dt_min,
    )
    .parameter(|m, v| m.p.cycle.cop_dt_min = v)
    // The ideal COP is T / lift: a lift of 0.1 K already gives thousands, and a bound above 0
    // alone let it overflow to infinity (found by tools/evsim/tests/fuzz_findings.rs).
    .min(0.1),
    V::real(
        "hvac.heat_pump_T_min",
        "K",
        "Ambient below which the heat pump hands over to resistance heating",
        |m| m.p.cycle.heat_pump_t_min,
    )
    .parameter(|m, v| m.p.cycle.heat_pump_t_min = v)
    .min(150.0)
    .max(350.0)
    .display("degC"),
    // The pack's conditioning
    V::enumeration(
        "battery.heater",
        "Heater",
        Heater::ITEMS,
        "The pack's heat source",
        |m| heater_index(m.p.battery.heater),
    )
    .parameter_integer(|m, k| {
        if let Some(h) = Heater::from_index(k) {
            m.p.battery.heater = h;
        }
    }),
    V::boolean(
        "battery.cooling",
        "The air conditioner also cools the pack",
        |m| m.p.battery.cooling,
    )
    .parameter_boolean(|m, v| m.p.battery.cooling = v),
    V::real(
        "battery.T_set",
        "K",
        "Centre of the pack's temperature band",
        |m| m.p.battery.t_set,
    )
    .parameter(|m, v| m.p.battery.t_set = v)
    .min(250.0)
    .max(330.0)
    .display("degC"),
    V::real(
        "battery.deadband",
        "K",
        "Half width of the band: heated below T_set - deadband, cooled above T_set + deadband",
        |m| m.p.battery.deadband,
    )
    .parameter(|m, v| m.p.battery.deadband = v)
    .min(0.0)
    .max(50.0),
    V::real("battery.Kp", "W/K", "Proportional gain", |m| m.p.battery.pid.kp)
        .parameter(|m, v| m.p.battery.pid.kp = v)
        .min(0.0),
    V::real("battery.Ki", "W/(K.s)", "Integral gain", |m| m.p.battery.pid.ki)
        .parameter(|m, v| m.p.battery.pid.ki = v)
        .min(0.0),
    V::real("battery.Kd", "J/K", "Derivative gain", |m| m.p.battery.pid.kd)
        .parameter(|m, v| m.p.battery.pid.kd = v)
        .min(0.0),
    V::real(
        "battery.P_i_max",
        "W",
        "Limit of the integral term",
        |m| m.p.battery.pid.i_max,
    )
    .parameter(|m, v| m.p.battery.pid.i_max = v)
    .min(0.0)
    .display("kW"),
    V::real(
        "battery.P_thermal_max",
        "W",
        "Most heat the conditioning puts into or takes out of the pack",
        |m| m.p.battery.p_thermal_max,
    )
    .parameter(|m, v| m.p.battery.p_thermal_max = v)
    .min(0.0)
    .display("kW"),
    V::real(
        "battery.P_electric_max",
        "W",
        "Most electric power the pack's conditioning draws",
        |m| m.p.battery.p_electric_max,
    )
    .parameter(|m, v| m.p.battery.p_electric_max = v)
    .min(0.0)
    .display("kW"),
    V::real(
        "solver.max_step",
        "s",
        "Longest internal step (the cabin's update is exact for held loads)",
        |m| m.p.max_step,
    )
    .parameter(|m, v| m.p.max_step = v)
    .above(0.0),
];

const DOCUMENTATION: &str = r#"<h2>Model</h2>
<p>A lumped cabin (FASTSim 3.1's LumpedCabin) with solar and occupant loads, and an HVAC with two
PID loops sampled at the communication points: the cabin to its set point (resistance heater, or a
heat pump with COP = cop_fraction T_cabin / max(T_cabin - T_amb, cop_dT_min) that hands over to
resistance below heat_pump_T_min; air conditioning with COP = cop_fraction T_cabin / max(T_amb - T_cabin,
cop_dT_min)), and the pack into its band [T_set - deadband, T_set + deadband].</p>
<pre>
C dT_cabin/dt = Q_hvac + G(v) (T_amb - T_cabin) + E_sol + Q_occ + Q_battery
G(v) = L W / (1/h_film(v) + 1/h_shell),  h_film: flat plate (Incropera 7.30 / 7.38) moving, h_stopped stopped
E_sol = irradiance glazing_area transmissivity,  Q_occ = occupants occupant_heat
</pre>
<p>The deadband separates the modes (heating lasts until the cabin is above T_set + deadband), the
integral term is not reset inside it and does not wind up at a limit: the controller settles on the
set point with a steady power. Every output is a function of the state: the powers are those decided
at the last communication point and held over the coming step. The cabin's heat balance
C (T - T_soak) = E_heat_hvac + E_heat_ambient + E_heat_solar + E_heat_occupants + E_heat_battery closes to
rounding (exact update for held loads).</p>
"#;

impl Model for Cabin {
    const INFO: ModelInfo = ModelInfo {
        identifier: "Cabin",
        name: "Cabin",
        guid: "{5c0e3f7a-9b21-4d8e-a6f3-2e7d1c9b4a60}",
        description: "Cabin with solar and occupant loads, HVAC (resistive or heat pump, air conditioning) and battery thermal conditioning",
        version: env!("CARGO_PKG_VERSION"),
        default_step: 0.1,
        default_stop: 3600.0,
        documentation: DOCUMENTATION,
    };

    fn variables() -> &'static [Variable<Self>] {
        VARIABLES
    }

    fn new() -> Self {
        let p = Params::default();
        let u = Inputs::default();
        let s = State::initial(&p, 0.0, &u);
        Cabin {
            p,
            u,
            s,
            comm_end: 0.0,
        }
    }

    fn initialize(&mut self, ctx: &InitContext, _log: &mut dyn EventLog) -> Result<(), String> {
        self.p.validate()?;
        self.s = State::initial(&self.p, ctx.start_time, &self.u);
        self.comm_end = ctx.start_time;
        Ok(())
    }

    fn max_step(&self) -> f64 {
        self.p.max_step
    }

    fn begin_communication_step(&mut self, t: f64, h: f64) {
        self.comm_end = t + h;
    }

    fn step(&mut self, t: f64, dt: f64, _log: &mut dyn EventLog) -> StepOutcome {
        // The runtime's internal points come from the master's time: start each step there.
        self.s.time = t;
        if let Err(message) = state::step(&self.p, &mut self.s, &self.u, dt) {
            return StepOutcome::Fail(message);
        }
        // The last internal step ends exactly at the communication point: decide there.
        if t + dt == self.comm_end {
            state::decide_all(&self.p, &mut self.s, &self.u, self.comm_end);
        }
        StepOutcome::Continue
    }

    fn update_outputs(&mut self) -> Result<(), String> {
        Ok(())
    }

    fn validate_restored(&self, initialized: bool) -> Result<(), String> {
        if !initialized {
            return Ok(());
        }
        self.p.validate()?;
        let s = &self.s;
        if s.t_cabin <= 0.0 || s.t_soak <= 0.0 {
            return Err(format!(
                "T_cabin = {} K, T_soak = {} K: temperatures must be above 0 K",
                s.t_cabin, s.t_soak
            ));
        }
        for (name, e) in [
            ("E_heating", s.e_heating),
            ("E_cooling", s.e_cooling),
            ("E_conditioning", s.e_conditioning),
        ] {
            if e < 0.0 {
                return Err(format!(
                    "{name} = {e} J: an electric energy drawn cannot be negative"
                ));
            }
        }
        Ok(())
    }
}

fmi_export::export_fmu!(Cabin);

#[cfg(test)]
mod tests {
    #[test]
    fn committed_docs_tables_are_current() {
        fmi_export::check_committed_docs::<super::Cabin>(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../docs/cabin.md"
        ))
        .unwrap();
    }

    #[test]
    fn committed_model_description_is_current() {
        fmi_export::check_committed_model_description::<super::Cabin>(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/.."
        ))
        .unwrap();
    }
}
