//! A datasheet's `[climate]`: Cabin.fmu in the system, wired to the vehicle and the battery,
//! and two parameter sets over the same parameters. The car's own set keeps the dynamometer's
//! conditions of the EPA results the presets are checked against (climate off, the pack held
//! at its soak temperature); `<car>-climate` turns the HVAC and the pack's thermal node on,
//! for a run at any `--ambient`.

use super::derive::{Assignment, ParamValue};
use super::{Climate, Datasheet, CABIN_HEATERS, PACK_HEATERS};

/// The cabin's connections: speed and pack temperature in; ambient, cabin temperature, the
/// HVAC's electric load on the bus and its heat into the pack out.
pub const CONNECTIONS: &[(&str, &str, &str, &str)] = &[
    ("vehicle", "v", "cabin", "v"),
    ("battery", "T_batt", "cabin", "T_batt"),
    ("battery", "Q_cabin", "cabin", "Q_battery"),
    ("cabin", "T_amb", "battery", "T_amb"),
    ("cabin", "T_cabin", "battery", "T_cabin"),
    ("cabin", "P_hvac", "battery", "P_hvac"),
    ("cabin", "P_battery_thermal", "battery", "P_thermal"),
];

/// FASTSim 3.1's 2020 Bolt pack (`2020 Chevrolet Bolt EV thrml.yaml`, calibrated on Argonne's
/// dynamometer tests at -6.7, 22 and 35 degC): heat capacity J/K, conductances to the ambient
/// and to the cabin W/K, at its energy capacity J. FASTSim scales them by energy for its Leaf
/// and Model 3; so do we.
const BOLT_PACK: (f64, f64, f64) = (
    193_522.101_650_110_4,
    58.284_846_471_882_46,
    1.207_949_509_041_266_9,
);
const BOLT_PACK_ENERGY: f64 = 237.6e6;

/// FASTSim 3.1's 2020 Bolt cabin (`2020 Chevrolet Bolt EV thrml.yaml`), which Cabin.fmu's start
/// values are (a test holds them equal), and the car's size and test mass it is scaled from.
pub struct ReferenceCabin {
    pub wheelbase: f64,
    pub width: f64,
    /// The 2022 Bolt EV's EPA equivalent test weight, 3875 lb.
    pub test_mass: f64,
    pub length: f64,
    pub h_shell: f64,
    pub h_stopped: f64,
    pub heat_capacity: f64,
    /// Cabin.fmu's controller gains at that heat capacity.
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
}

pub const BOLT: ReferenceCabin = ReferenceCabin {
    wheelbase: 2.60096,
    width: 1.765,
    test_mass: 3875.0 * 0.453_592_37,
    length: 5.703_381_446_317_97,
    h_shell: 15.029_023_813_975_158,
    h_stopped: 234.798_497_836_989_5,
    heat_capacity: 74_366.532_013_512_84,
    kp: 881.632_131_701_463_1,
    ki: 3.2,
    kd: 10.0,
};

/// The cabin of a car of this size and mass, by FASTSim's rule for its Leaf and Model 3: the
/// shell's heat transfer coefficients and the cabin's length with wheelbase x width, the heat
/// capacity and the controller's gains with the mass (here the test mass).
fn cabin(d: &Datasheet, c: &Climate) -> Vec<Assignment> {
    let area = c.wheelbase * c.width / (BOLT.wheelbase * BOLT.width);
    let mass = d.test_mass / BOLT.test_mass;
    let by_area = format!("FASTSim's Bolt cabin x wheelbase x width ({area:.4})");
    let by_mass = format!("FASTSim's Bolt cabin x test mass ({mass:.4})");
    vec![
        real("cabin.cabin.length", BOLT.length * area, by_area.clone()),
        real("cabin.cabin.width", c.width, "climate.width"),
        real("cabin.cabin.h_shell", BOLT.h_shell * area, by_area.clone()),
        real("cabin.cabin.h_stopped", BOLT.h_stopped * area, by_area),
        real("cabin.cabin.C", BOLT.heat_capacity * mass, by_mass.clone()),
        real("cabin.hvac.Kp", BOLT.kp * mass, by_mass.clone()),
        real("cabin.hvac.Ki", BOLT.ki * mass, by_mass.clone()),
        real("cabin.hvac.Kd", BOLT.kd * mass, by_mass),
    ]
}

/// The values both sets bind (the datasheet's choices, the cabin and the pack's thermal node).
pub fn common(d: &Datasheet, c: &Climate) -> Vec<Assignment> {
    let scale = d.energy / BOLT_PACK_ENERGY;
    let pack = |what: &str| {
        format!("FASTSim 3.1's 2020 Bolt pack {what}, scaled by energy (x {scale:.4})")
    };
    let mut values = cabin(d, c);
    values.extend([
        enumeration(
            "cabin.hvac.heater",
            word(CABIN_HEATERS, &c.hvac),
            "climate.hvac",
        ),
        real("cabin.hvac.T_set", c.set_point, "climate.set_point"),
        real("battery.thermal.C", BOLT_PACK.0 * scale, pack("193.5 kJ/K")),
        real(
            "battery.thermal.G_ambient",
            BOLT_PACK.1 * scale,
            pack("58.28 W/K"),
        ),
        real(
            "battery.thermal.G_cabin",
            BOLT_PACK.2 * scale,
            pack("1.208 W/K"),
        ),
    ]);
    values
}

/// The car's own set: as the dynamometer tests it. The power limits at 0 turn the HVAC off
/// in a master that cannot set an Enumeration too (libcosim, Ecos): there `hvac.mode` keeps
/// its start value, `auto`.
pub fn room() -> Vec<Assignment> {
    let rule = "the EPA's room-temperature tests: climate off";
    vec![
        enumeration("cabin.hvac.mode", "off", rule),
        real("cabin.hvac.P_thermal_max", 0.0, rule),
        real("cabin.hvac.P_electric_max", 0.0, rule),
        enumeration("cabin.battery.heater", "none", rule),
        boolean("cabin.battery.cooling", false, rule),
        real("cabin.battery.P_thermal_max", 0.0, rule),
        real("cabin.battery.P_electric_max", 0.0, rule),
        enumeration(
            "battery.thermal.model",
            "isothermal",
            "the pack at its soak temperature, as the room-temperature results are",
        ),
    ]
}

/// `<car>-climate`: the HVAC and the pack's conditioning on, the pack's temperature followed.
pub fn climate(c: &Climate) -> Vec<Assignment> {
    vec![
        enumeration(
            "cabin.hvac.mode",
            "auto",
            "the HVAC holds climate.set_point",
        ),
        real(
            "cabin.hvac.P_thermal_max",
            15e3,
            "FASTSim 3.1's Bolt and Leaf",
        ),
        real(
            "cabin.hvac.P_electric_max",
            c.heater_power,
            "climate.heater_power",
        ),
        enumeration(
            "cabin.battery.heater",
            word(PACK_HEATERS, &c.battery_heater),
            "climate.battery_heater",
        ),
        boolean(
            "cabin.battery.cooling",
            true,
            "the air conditioner cools the pack (FASTSim 3.1's Bolt)",
        ),
        real("cabin.battery.P_thermal_max", 15e3, "FASTSim 3.1's Bolt"),
        real("cabin.battery.P_electric_max", 5e3, "FASTSim 3.1's Bolt"),
        enumeration(
            "battery.thermal.model",
            "lumped",
            "the pack's temperature followed",
        ),
    ]
}

/// The parameter set's name for the climate runs.
pub fn set_name(car_set: &str) -> String {
    format!("{car_set}-climate")
}

/// `text` as the item of `words` it is (the parser admits only those).
fn word(words: &'static [&'static str], text: &str) -> &'static str {
    words
        .iter()
        .copied()
        .find(|w| *w == text)
        .unwrap_or(words[0])
}

fn real(name: &str, x: f64, rule: impl Into<String>) -> Assignment {
    assignment(name, ParamValue::Real(x), rule)
}

fn boolean(name: &str, b: bool, rule: impl Into<String>) -> Assignment {
    assignment(name, ParamValue::Boolean(b), rule)
}

fn enumeration(name: &str, item: &'static str, rule: impl Into<String>) -> Assignment {
    assignment(name, ParamValue::Enumeration(item), rule)
}

fn assignment(name: &str, value: ParamValue, rule: impl Into<String>) -> Assignment {
    Assignment {
        name: name.to_string(),
        value,
        rule: rule.into(),
    }
}
