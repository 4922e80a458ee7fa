//! From a datasheet to the FMUs' parameters: the system (one or two motor drives), and every
//! value with the rule that gave it. The rules are general (no vehicle is named here) and
//! each constant says where it comes from; docs/datasheet.md lists them.

use super::cells::{self, Cell};
use super::climate;
use super::{Datasheet, Resistance};

/// The default auxiliary load on the high-voltage bus, W: a car's low-voltage loads on the
/// dynamometer with the climate control off (FASTSim's calibrated 2022 Model 3 draws 250 W,
/// its Leaf and Bolt 250 W to 300 W; a 12 V system of control units, pumps and fans).
pub const DEFAULT_AUX_POWER: f64 = 300.0;

/// ETRTO's dynamic rolling circumference, 3.05 times the outer diameter: the rolling
/// radius is 3.05 / pi of the unloaded radius (0.971).
pub const ROLLING_RADIUS_FACTOR: f64 = 3.05 / std::f64::consts::PI;

/// EPA's N/V (motor rpm per mph) and the rolling radius r give the gear ratio:
/// G = N/V r 2 pi / (60 * 0.44704) (the motor turns G times the wheel; v = omega_wheel r).
pub fn gear_ratio_from_nv(nv: f64, rolling_radius: f64) -> f64 {
    nv * rolling_radius * 2.0 * std::f64::consts::PI / (60.0 * 0.44704)
}

/// The rolling radius of an ISO metric tyre size `WWW/AARDD` (section width in mm, aspect
/// ratio in %, rim diameter in inches; an optional `ZR` or a load index is ignored), m.
pub fn rolling_radius(code: &str) -> Result<f64, String> {
    let bad = || {
        format!(
            "\"{code}\" is not a tyre size such as 235/45R18 (width mm / aspect % R rim inches)"
        )
    };
    let c = code.trim().to_ascii_uppercase();
    let (width, rest) = c.split_once('/').ok_or_else(bad)?;
    let r_at = rest.find('R').ok_or_else(bad)?;
    let aspect = &rest[..r_at];
    let rim: String = rest[r_at + 1..]
        .chars()
        .take_while(|ch| ch.is_ascii_digit() || *ch == '.')
        .collect();
    let aspect = aspect.trim_end_matches('Z');
    let (w, a, d): (f64, f64, f64) = (
        width.trim().parse().map_err(|_| bad())?,
        aspect.trim().parse().map_err(|_| bad())?,
        rim.parse().map_err(|_| bad())?,
    );
    if !(w > 0.0 && a > 0.0 && d > 0.0) {
        return Err(bad());
    }
    let unloaded = d * 0.0254 / 2.0 + w * a / 100.0 / 1000.0;
    Ok(ROLLING_RADIUS_FACTOR * unloaded)
}

/// A parameter value of the derived set.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    Enumeration(&'static str),
}

/// One derived value: `instance.variable`, the value, and the rule (for `evsim list`).
#[derive(Clone, Debug, PartialEq)]
pub struct Assignment {
    pub name: String,
    pub value: ParamValue,
    pub rule: String,
}

/// The system a datasheet describes and its parameter set.
#[derive(Clone, Debug, PartialEq)]
pub struct Derived {
    /// (instance, modelIdentifier), in stepping order.
    pub instances: Vec<(&'static str, &'static str)>,
    /// (from instance, output, to instance, input).
    pub connections: Vec<(&'static str, &'static str, &'static str, &'static str)>,
    /// The car's parameter set.
    pub values: Vec<Assignment>,
    /// With `[climate]`: the set `<car>-climate`, binding the same parameters as `values`.
    pub climate_values: Option<Vec<Assignment>>,
}

/// The loss rules of the machine and the inverter, as fractions of the peak power at the
/// peak-torque point (docs/datasheet.md has their sources).
#[derive(Clone, Copy, Debug)]
pub struct LossRules {
    /// Stator copper loss at peak torque (docs/motor-drive.md: typically 2-4 %).
    pub copper: f64,
    /// Inverter conduction loss at the peak current.
    pub conduction: f64,
    /// Inverter switching loss at the nominal bus voltage and the peak current (IGBT).
    pub switching: f64,
    /// SiC MOSFETs' switching loss against IGBTs' at the same current and voltage.
    pub sic_switching: f64,
}

pub const LOSSES: LossRules = LossRules {
    copper: 0.03,
    conduction: 0.01,
    switching: 0.01,
    sic_switching: 1.0 / 3.0,
};

/// Pole pairs of the derived machine: four, as most current traction PMSMs (eight poles).
pub const POLE_PAIRS: i32 = 4;
/// Rotor inertia per N m of peak torque, kg m^2 (a 320 N m traction rotor: 0.038 kg m^2).
pub const ROTOR_INERTIA_PER_TORQUE: f64 = 1.2e-4;
/// Inertia of one wheel with its tyre, kg m^2 (FASTSim's 2022 Model 3: 0.815).
pub const WHEEL_INERTIA: f64 = 0.9;

/// The Mamba's speed loop (two paths, G = 1, R_wheel 0.3172 m, m_eq 685.4 kg): the gains
/// are scaled so that a car's loop has the same acceleration per m/s of speed error.
const MAMBA_LOOP: f64 = 2.0 / (0.3172 * 685.4);

struct Builder {
    values: Vec<Assignment>,
}

impl Builder {
    fn real(&mut self, name: &str, x: f64, rule: impl Into<String>) {
        self.push(name, ParamValue::Real(x), rule);
    }

    fn push(&mut self, name: &str, value: ParamValue, rule: impl Into<String>) {
        self.values.push(Assignment {
            name: name.to_string(),
            value,
            rule: rule.into(),
        });
    }
}

const BASE_CONNECTIONS: &[(&str, &str, &str, &str)] = &[
    ("driver", "T_ref", "motor_1", "T_ref"),
    ("driver", "T_brake", "vehicle", "T_brake"),
    ("driver", "grade", "vehicle", "grade"),
    ("vehicle", "v", "driver", "v"),
    ("vehicle", "w_motor_1", "motor_1", "w_rotor"),
    ("motor_1", "T_shaft", "vehicle", "T_motor_1"),
    ("motor_1", "i_dc", "battery", "i_load_1"),
    ("battery", "v_bus", "motor_1", "v_dc"),
    ("battery", "soc", "driver", "soc"),
    ("battery", "depleted", "driver", "depleted"),
];

const SECOND_MOTOR: &[(&str, &str, &str, &str)] = &[
    ("driver", "T_ref", "motor_2", "T_ref"),
    ("vehicle", "w_motor_2", "motor_2", "w_rotor"),
    ("motor_2", "T_shaft", "vehicle", "T_motor_2"),
    ("motor_2", "i_dc", "battery", "i_load_2"),
    ("battery", "v_bus", "motor_2", "v_dc"),
];

/// The system and its values for `d`.
pub fn derive(d: &Datasheet) -> Derived {
    let two = d.motors == 2;
    let mut instances = vec![("driver", "Driver"), ("motor_1", "MotorDrive")];
    if two {
        instances.push(("motor_2", "MotorDrive"));
    }
    instances.extend([("vehicle", "Vehicle"), ("battery", "Battery")]);
    let mut connections = BASE_CONNECTIONS.to_vec();
    if two {
        connections.extend_from_slice(SECOND_MOTOR);
    }
    let mut b = Builder { values: Vec::new() };
    let cell = cells::cell(&d.chemistry);
    let pack = Pack::of(d, cell);
    vehicle(&mut b, d);
    let motor_names: &[&str] = if two {
        &["motor_1", "motor_2"]
    } else {
        &["motor_1"]
    };
    for m in motor_names {
        motor(&mut b, d, m);
    }
    driver(&mut b, d);
    battery(&mut b, d, cell, &pack);
    let mut values = b.values;
    let mut climate_values = None;
    if let Some(c) = &d.climate {
        // Last in the stepping order: the HVAC decides on the speed and pack temperature
        // at the end of the step, and its load applies over the next one.
        instances.push(("cabin", "Cabin"));
        connections.extend_from_slice(climate::CONNECTIONS);
        values.extend(climate::common(d, c));
        let mut warm = values.clone();
        warm.extend(climate::climate(c));
        values.extend(climate::room());
        climate_values = Some(warm);
    }
    Derived {
        instances,
        connections,
        values,
        climate_values,
    }
}

/// The pack built from the class cell: cells in series from the nominal voltage, one
/// "cell" of the pack's whole capacity in parallel (the class cell's resistances scaled by
/// the capacity ratio: the same C-rate gives the same voltage drop).
pub struct Pack {
    pub n_series: i32,
    /// Capacity, C.
    pub capacity: f64,
    /// Scale of the class cell's resistances (its capacity over the pack's).
    pub resistance_scale: f64,
}

impl Pack {
    pub fn of(d: &Datasheet, cell: &Cell) -> Pack {
        let n_series = (d.nominal_voltage / cell.v_nom).round().max(1.0) as i32;
        let capacity = d.energy / (f64::from(n_series) * cell.v_nom);
        Pack {
            n_series,
            capacity,
            resistance_scale: cell.capacity / capacity,
        }
    }
}

fn vehicle(b: &mut Builder, d: &Datasheet) {
    b.real("vehicle.m", d.test_mass, "test_mass");
    match d.resistance {
        Resistance::Measured(rl) => {
            b.push(
                "vehicle.road_load",
                ParamValue::Enumeration("coastdown"),
                "road_load given",
            );
            b.real("vehicle.coastdown.A", rl.a, "road_load.A");
            b.real("vehicle.coastdown.B", rl.b, "road_load.B");
            b.real("vehicle.coastdown.C", rl.c, "road_load.C");
            b.real(
                "vehicle.rho_air",
                1.1671,
                "the density the coefficients refer to (SAE J2263: 20 degC, 98.21 kPa)",
            );
        }
        Resistance::Physical {
            drag_area,
            rolling_resistance,
        } => {
            b.real("vehicle.C_d", drag_area, "drag_area, over A_front = 1 m2");
            b.real("vehicle.A_front", 1.0, "1 m2 (C_d carries the drag area)");
            b.real(
                "vehicle.rr.a",
                rolling_resistance,
                "rolling_resistance (ISO 28580 C_rr)",
            );
            for (name, x) in [
                ("vehicle.rr.b", 0.0),
                ("vehicle.rr.c", 0.0),
                ("vehicle.rr.alpha", 0.0),
            ] {
                b.real(name, x, "a constant C_rr");
            }
            b.real("vehicle.rr.beta", 1.0, "a constant C_rr");
        }
    }
    b.push(
        "vehicle.n_paths",
        ParamValue::Integer(d.motors),
        "one path per motor",
    );
    b.real(
        "vehicle.R_wheel",
        d.rolling_radius,
        match &d.tyre {
            Some(t) => format!("tyre {t}: ETRTO rolling radius, 3.05 / pi of the unloaded radius"),
            None => "tyre_radius".into(),
        },
    );
    b.real("vehicle.dt.G_gearbox", d.gear_ratio, "gear_ratio");
    b.real(
        "vehicle.dt.G_diff",
        1.0,
        "the whole reduction is in G_gearbox",
    );
    b.real(
        "vehicle.dt.eta_gearbox",
        d.gear_efficiency,
        "drivetrain.efficiency",
    );
    b.real(
        "vehicle.dt.eta_axle",
        1.0,
        "in the road load (a coast-down turns the axles)",
    );
    b.real(
        "vehicle.dt.J_rotor",
        ROTOR_INERTIA_PER_TORQUE * d.peak_torque,
        "1.2e-4 kg m2 per N m of peak torque",
    );
    b.real("vehicle.dt.J_axle", 0.0, "in J_wheel");
    b.real(
        "vehicle.dt.J_wheel",
        2.0 * WHEEL_INERTIA,
        "two driven wheels of 0.9 kg m2",
    );
}

/// The machine of docs/motor-drive.md's "A real machine from its datasheet", non-salient:
/// MTPA at `I_max` gives the peak torque, reaches the voltage ellipse at the power limit's
/// base speed `P / T`, and the characteristic current `psi_f / L_d` equals `I_max` (an
/// unbounded constant-power range, so the top speed is always reached). Closed form:
/// with `i_d = 0` the flux at the corner is `sqrt(psi_f^2 + (L I_max)^2) = sqrt(2) psi_f`.
pub struct Machine {
    pub psi_f: f64,
    pub inductance: f64,
    pub i_max: f64,
}

impl Machine {
    pub fn of(d: &Datasheet) -> Machine {
        let n = f64::from(POLE_PAIRS);
        let v = (1.0 - VOLTAGE_RESERVE) * d.nominal_voltage / 3f64.sqrt();
        let base_speed = d.peak_power / d.peak_torque;
        let psi_f = v / (std::f64::consts::SQRT_2 * n * base_speed);
        let i_max = d.peak_torque / (1.5 * n * psi_f);
        Machine {
            psi_f,
            inductance: psi_f / i_max,
            i_max,
        }
    }
}

/// `fw.voltage_reserve`, the MotorDrive's default.
const VOLTAGE_RESERVE: f64 = 0.05;

fn motor(b: &mut Builder, d: &Datasheet, m: &str) {
    let machine = Machine::of(d);
    let i = machine.i_max;
    let per_current = |fraction: f64| fraction * d.peak_power / (1.5 * i * i);
    let sic = d.semiconductor == "SiC";
    let name = |v: &str| format!("{m}.{v}");
    b.push(
        &name("pole_pairs"),
        ParamValue::Integer(POLE_PAIRS),
        "four pole pairs",
    );
    b.push(
        &name("current_control"),
        ParamValue::Enumeration("mtpa_fw"),
        "field weakening over the whole envelope",
    );
    b.push(
        &name("voltage_limit"),
        ParamValue::Enumeration("svpwm"),
        "space-vector modulation's linear range",
    );
    b.real(&name("T_max"), d.peak_torque, "peak_torque");
    b.real(&name("P_max"), d.peak_power, "peak_power");
    b.real(
        &name("psi_f"),
        machine.psi_f,
        "MTPA at I_max meets the voltage limit at the base speed peak_power / peak_torque",
    );
    b.real(
        &name("L_d"),
        machine.inductance,
        "psi_f / L_d = I_max (non-salient)",
    );
    b.real(&name("L_q"), machine.inductance, "L_q = L_d (non-salient)");
    b.real(
        &name("I_max"),
        i,
        "peak_torque / (1.5 N psi_f): MTPA at I_max gives the peak torque",
    );
    // The current loop's time constant L / kp near 1 us and ki / kp as the Mamba's.
    b.real(&name("kp"), machine.inductance / 1e-6, "L_d / 1 us");
    b.real(
        &name("ki"),
        12.5 * machine.inductance / 1e-6,
        "12.5 kp per s",
    );
    b.real(
        &name("R_s"),
        per_current(LOSSES.copper),
        "copper loss at peak torque = 3 % of peak power",
    );
    b.real(
        &name("R_on"),
        per_current(LOSSES.conduction),
        "conduction loss at I_max = 1 % of peak power",
    );
    let switching = LOSSES.switching * if sic { LOSSES.sic_switching } else { 1.0 };
    b.real(
        &name("P_sw"),
        switching * d.peak_power,
        if sic {
            "switching loss at nominal voltage and I_max = 1/3 % of peak power (SiC)"
        } else {
            "switching loss at nominal voltage and I_max = 1 % of peak power (IGBT)"
        },
    );
    b.real(&name("sw.V_rated"), d.nominal_voltage, "nominal_voltage");
    b.real(&name("sw.I_rated"), i, "I_max");
    let measured = matches!(d.resistance, Resistance::Measured(_));
    let (friction, iron, rule) = if measured {
        (
            0.0,
            0.0,
            "in the road load (the coast-down spins the motor)",
        )
    } else {
        (
            0.005 * d.peak_power / (d.max_speed * d.max_speed),
            0.01 * d.peak_power,
            "0.5 % (friction at max_speed) and 1 % (iron at the base speed) of peak power",
        )
    };
    b.real(&name("B_m"), friction, rule);
    b.real(&name("iron.P_ref"), iron, rule);
    b.real(
        &name("iron.w_ref"),
        d.peak_power / d.peak_torque,
        "the base speed",
    );
    b.real(&name("cable.length"), 1.0, "1 m per phase");
    b.real(&name("cable.area"), 50e-6, "50 mm2");
}

fn driver(b: &mut Builder, d: &Datasheet) {
    let paths = f64::from(d.motors);
    let gain = d.rolling_radius * d.test_mass / (paths * d.gear_ratio * MAMBA_LOOP.recip());
    let rule = "the Mamba's gain at the same acceleration per m/s";
    b.real("driver.Kp", 200.0 * gain, rule);
    b.real("driver.Ki", 100.0 * gain, rule);
    b.real("driver.Kd", 25.0 * gain, rule);
    b.real("driver.T_max", d.peak_torque, "peak_torque");
    b.real("driver.T_gen_max", d.peak_torque, "peak_torque");
    b.real(
        "driver.brake_gain",
        paths * d.gear_ratio,
        "paths x gear ratio (wheel torque per N m)",
    );
    b.push(
        "driver.stop_on",
        ParamValue::Enumeration("depletion"),
        "a range test ends at depletion",
    );
}

fn battery(b: &mut Builder, d: &Datasheet, cell: &Cell, pack: &Pack) {
    let rule = |what: &str| format!("{what} of {} ({})", cell.name, cell.source);
    let scaled = |what: &str| format!("{}, scaled to the pack's capacity", rule(what));
    b.push(
        "battery.N_s",
        ParamValue::Integer(pack.n_series),
        format!("nominal_voltage / {} V", cell.v_nom),
    );
    b.push(
        "battery.N_p",
        ParamValue::Integer(1),
        "one cell of the pack's capacity",
    );
    b.real(
        "battery.cell.capacity",
        pack.capacity,
        "energy / (N_s V_nom): the usable energy",
    );
    b.real("battery.cell.V_nom", cell.v_nom, rule("nominal voltage"));
    b.real(
        "battery.cell.V_min",
        cell.v_min,
        rule("end-of-discharge voltage"),
    );
    let s = pack.resistance_scale;
    b.real(
        "battery.cell.R_series",
        cell.r_series * s,
        scaled("series resistance"),
    );
    b.real("battery.cell.R_ts", cell.r_ts * s, scaled("short RC pair"));
    b.real("battery.cell.C_ts", cell.c_ts / s, scaled("short RC pair"));
    b.real("battery.cell.R_tl", cell.r_tl * s, scaled("long RC pair"));
    b.real("battery.cell.C_tl", cell.c_tl / s, scaled("long RC pair"));
    let o = &cell.ocv;
    for (name, x) in [
        ("battery.ocv.a0", o.a0),
        ("battery.ocv.a1", o.a1),
        ("battery.ocv.a2", o.a2),
        ("battery.ocv.a3", o.a3),
        ("battery.ocv.x_mean", o.x_mean),
        ("battery.ocv.x_scale", o.x_scale),
    ] {
        b.real(name, x, rule("OCV fit"));
    }
    b.real("battery.aux.P_HV", d.aux_power, "auxiliary.power");
    b.real("battery.aux.P_LV", 0.0, "all auxiliary power in aux.P_HV");
    b.real("battery.cable.length", 4.0, "2 m each way");
    b.real("battery.cable.area", 50e-6, "50 mm2");
    b.push(
        "battery.stop_on_depletion",
        ParamValue::Boolean(false),
        "the driver ends the run",
    );
    b.real(
        "battery.charge.efficiency",
        d.charging_efficiency,
        "charging.efficiency",
    );
}
