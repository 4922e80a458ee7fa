//! A battery-electric car from its datasheet: the format (a TOML file, part of the public
//! interface: [`KEYS`] is its one definition, docs/datasheet.md's table is generated from
//! it), the parser, and the derivation of the FMUs' parameters from it ([`derive`]).
//!
//! Every key is a quantity in the unit of the FMU variable it becomes (a bare number), or a
//! string with a unit that unit accepts, exactly as `--set` takes it ("1950 kg", "4300 lb",
//! "0.3449 lbf/mph"); every key is required or has a documented default; an unknown key or
//! section is an error naming the closest known ones. A new section is rows in [`KEYS`] and a
//! field read in [`Datasheet::from_table`], as `[climate]` is.

pub mod cells;
pub mod climate;
pub mod derive;
pub mod system;

use crate::quantity;
use crate::suggest;
use fmi_schema::Unit;
use std::collections::BTreeMap;
use std::fmt;

/// What a key holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KeyKind {
    /// A number in the given FMU unit, or a string with a unit that unit accepts.
    Quantity(&'static str),
    /// A plain number.
    Number,
    /// A whole number.
    Integer,
    /// One of these words.
    Choice(&'static [&'static str]),
    /// Free text.
    Text,
    /// A list of strings.
    List,
    /// An inline table of quantities: (key, unit) each.
    Table(&'static [(&'static str, &'static str)]),
}

/// One key of the format.
#[derive(Clone, Copy, Debug)]
pub struct Key {
    /// Section (`""` for the top level).
    pub section: &'static str,
    pub name: &'static str,
    pub kind: KeyKind,
    /// What applies when the key is left out: "required", "required unless ...", or the
    /// default with its source.
    pub default: &'static str,
    pub description: &'static str,
}

const fn key(
    section: &'static str,
    name: &'static str,
    kind: KeyKind,
    default: &'static str,
    description: &'static str,
) -> Key {
    Key {
        section,
        name,
        kind,
        default,
        description,
    }
}

use KeyKind::*;

/// Chemistries with a published cell behind them ([`cells`]).
pub const CHEMISTRIES: &[&str] = &["NMC", "LFP", "NCA"];
pub const AXLES: &[&str] = &["front", "rear", "both"];
pub const SEMICONDUCTORS: &[&str] = &["IGBT", "SiC"];
/// The cabin's heat sources (Cabin.fmu's `hvac.heater` items that heat).
pub const CABIN_HEATERS: &[&str] = &["resistive", "heat_pump"];
/// The pack's (Cabin.fmu's `battery.heater` items).
pub const PACK_HEATERS: &[&str] = &["none", "resistive", "heat_pump"];

/// The default charging efficiency, wall to cells: one value for every car (see
/// docs/validation.md: it is the only efficiency the EPA result holds that the model does
/// not compute, and it is not fitted per vehicle).
pub const DEFAULT_CHARGING_EFFICIENCY: f64 = 0.88;

/// The datasheet format, key by key.
pub const KEYS: &[Key] = &[
    key(
        "",
        "name",
        Text,
        "required",
        "The car's name; the SSP's parameter set is named after it",
    ),
    key(
        "",
        "description",
        Text,
        "the name",
        "One line on what the file describes",
    ),
    key(
        "",
        "sources",
        List,
        "none",
        "Where each value comes from (published documents)",
    ),
    key(
        "vehicle",
        "test_mass",
        Quantity("kg"),
        "required",
        "Mass as tested: EPA's equivalent test weight, or the WLTP test mass",
    ),
    key(
        "vehicle",
        "road_load",
        Table(&[("A", "N"), ("B", "N.s/m"), ("C", "N.s2/m2")]),
        "required unless drag_area and rolling_resistance are given",
        "Measured road load F = A + B v + C v^2 (a dynamometer target), at test_mass",
    ),
    key(
        "vehicle",
        "drag_area",
        Quantity("m2"),
        "required without road_load",
        "C_d A, with rolling_resistance in place of a measured road load",
    ),
    key(
        "vehicle",
        "rolling_resistance",
        Number,
        "required without road_load",
        "Rolling resistance coefficient C_rr (ISO 28580), with drag_area",
    ),
    key(
        "vehicle",
        "driven_axle",
        Choice(AXLES),
        "required",
        "The axle the motors drive; both puts one motor on each axle",
    ),
    key(
        "vehicle",
        "tyre",
        Text,
        "required unless tyre_radius is given",
        "Tyre size (ISO metric, e.g. 235/45R18); the rolling radius follows from it",
    ),
    key(
        "vehicle",
        "tyre_radius",
        Quantity("m"),
        "from tyre",
        "Effective rolling radius (overrides tyre)",
    ),
    key(
        "drivetrain",
        "gear_ratio",
        Number,
        "required unless nv_ratio is given",
        "Motor speed over wheel speed (the whole reduction)",
    ),
    key(
        "drivetrain",
        "nv_ratio",
        Number,
        "from gear_ratio",
        "EPA's N/V: motor rpm per mph (gives the gear ratio with the rolling radius)",
    ),
    key(
        "drivetrain",
        "efficiency",
        Number,
        "0.98: two spur or helical meshes at 99 % each, the load-dependent loss only",
        "Reduction gear efficiency under load (its spin loss is in a measured road load)",
    ),
    key(
        "motor",
        "count",
        Integer,
        "1, or 2 for driven_axle = both",
        "Motors: 1, or 2 (one per axle, driven_axle = both)",
    ),
    key(
        "motor",
        "peak_power",
        Quantity("W"),
        "required",
        "Peak power of each motor",
    ),
    key(
        "motor",
        "peak_torque",
        Quantity("N.m"),
        "required",
        "Peak torque of each motor",
    ),
    key(
        "motor",
        "max_speed",
        Quantity("rad/s"),
        "required",
        "Highest motor speed",
    ),
    key(
        "inverter",
        "semiconductor",
        Choice(SEMICONDUCTORS),
        "IGBT",
        "Switch technology: IGBT or SiC (a third of the switching loss)",
    ),
    key(
        "battery",
        "energy",
        Quantity("J"),
        "required",
        "Usable energy",
    ),
    key(
        "battery",
        "nominal_voltage",
        Quantity("V"),
        "required",
        "Nominal pack voltage",
    ),
    key(
        "battery",
        "chemistry",
        Choice(CHEMISTRIES),
        "required",
        "Cell chemistry: the pack is built from a published cell of the class",
    ),
    key(
        "auxiliary",
        "power",
        Quantity("W"),
        "300 W: the low-voltage loads of a car on the dynamometer, climate off",
        "Auxiliary power drawn from the high-voltage bus",
    ),
    key(
        "charging",
        "efficiency",
        Number,
        "0.88 (DEFAULT_CHARGING_EFFICIENCY)",
        "Wall to cells: the wall energy is the cells' energy over this",
    ),
    key(
        "climate",
        "hvac",
        Choice(CABIN_HEATERS),
        "required in [climate]; without the section the car has no cabin",
        "The cabin heater (air conditioning is always there); the section adds Cabin.fmu and the parameter set <car>-climate",
    ),
    key(
        "climate",
        "heater_power",
        Quantity("W"),
        "5 kW: FASTSim 3.1's Bolt and Leaf",
        "Most electric power the cabin's heating or cooling draws",
    ),
    key(
        "climate",
        "set_point",
        Quantity("K"),
        "22 degC: FASTSim 3.1's Bolt and Leaf",
        "Cabin temperature the HVAC holds",
    ),
    key(
        "climate",
        "wheelbase",
        Quantity("m"),
        "2.60096 m: the Bolt's, FASTSim 3.1's reference cabin",
        "Wheelbase: the cabin's shell scales with wheelbase x width, as FASTSim scales its cabins",
    ),
    key(
        "climate",
        "width",
        Quantity("m"),
        "1.765 m: the Bolt's",
        "Body width (the cabin's width and, with the wheelbase, its shell)",
    ),
    key(
        "climate",
        "battery_heater",
        Choice(PACK_HEATERS),
        "resistive: FASTSim 3.1's Bolt",
        "The pack's heat source when it is below its set point",
    ),
];

/// The `[climate]` section: the cabin and its HVAC. The rest of the cabin, the HVAC's
/// controllers and the pack's thermal node are Cabin.fmu's and Battery.fmu's start values
/// (FASTSim 3.1's 2020 Bolt), the pack's scaled by its energy (docs/datasheet.md).
#[derive(Clone, Debug, PartialEq)]
pub struct Climate {
    /// `resistive` or `heat_pump`.
    pub hvac: String,
    pub heater_power: f64,
    pub set_point: f64,
    pub wheelbase: f64,
    pub width: f64,
    /// `none`, `resistive` or `heat_pump`.
    pub battery_heater: String,
}

/// The measured road load, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoadLoad {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

/// How the car meets the road.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Resistance {
    Measured(RoadLoad),
    Physical {
        drag_area: f64,
        rolling_resistance: f64,
    },
}

/// A datasheet, parsed and checked; SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct Datasheet {
    pub name: String,
    pub description: String,
    pub sources: Vec<String>,
    pub test_mass: f64,
    pub resistance: Resistance,
    pub driven_axle: String,
    pub tyre: Option<String>,
    pub rolling_radius: f64,
    pub gear_ratio: f64,
    pub gear_efficiency: f64,
    pub motors: i32,
    pub peak_power: f64,
    pub peak_torque: f64,
    pub max_speed: f64,
    pub semiconductor: String,
    pub energy: f64,
    pub nominal_voltage: f64,
    pub chemistry: String,
    pub aux_power: f64,
    pub charging_efficiency: f64,
    pub climate: Option<Climate>,
}

/// A refused datasheet: where (the key) and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasheetError {
    pub key: String,
    pub message: String,
}

impl fmt::Display for DatasheetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for DatasheetError {}

fn error(key: &str, message: impl Into<String>) -> DatasheetError {
    DatasheetError {
        key: key.to_string(),
        message: message.into(),
    }
}

/// The unit definitions a datasheet's values are read with: the FMUs' own (their
/// modelDescription.xml), so a value takes exactly the units `--set` takes.
#[derive(Clone, Debug, Default)]
pub struct Units(BTreeMap<String, Unit>);

impl Units {
    /// The unit definitions of the given model descriptions (the first of each name).
    pub fn from_models<'a>(
        models: impl IntoIterator<Item = &'a fmi_schema::ModelDescription>,
    ) -> Units {
        let mut map = BTreeMap::new();
        for md in models {
            for u in &md.unit_definitions {
                map.entry(u.name.clone()).or_insert_with(|| u.clone());
            }
        }
        Units(map)
    }

    fn get(&self, name: &str) -> Option<&Unit> {
        self.0.get(name)
    }
}

/// `section.name` (or `name` at the top level).
fn qualified(section: &str, name: &str) -> String {
    if section.is_empty() {
        name.to_string()
    } else {
        format!("{section}.{name}")
    }
}

/// The value of one key, checked against its kind.
#[derive(Clone, Debug, PartialEq)]
enum Given {
    Number(f64),
    Integer(i64),
    Text(String),
    List(Vec<String>),
    Table(BTreeMap<String, f64>),
}

fn read_quantity(
    units: &Units,
    unit: &str,
    name: &str,
    value: &toml::Value,
) -> Result<f64, DatasheetError> {
    let x = match value {
        toml::Value::Float(x) => *x,
        toml::Value::Integer(i) => *i as f64,
        toml::Value::String(s) => {
            quantity::in_unit(Some(unit), units.get(unit), name, s).map_err(|m| {
                // quantity's message starts with the name; keep it once.
                let m = m
                    .strip_prefix(name)
                    .map(|r| r.trim_start_matches([' ', '=', ':']).to_string())
                    .unwrap_or(m);
                error(name, m)
            })?
        }
        other => {
            return Err(error(
                name,
                format!(
                    "{} is not a quantity (a number in {unit}, or a string such as \"12 {unit}\")",
                    other.type_str()
                ),
            ))
        }
    };
    if !x.is_finite() {
        return Err(error(name, format!("{x} is not finite")));
    }
    Ok(x)
}

fn read_key(units: &Units, k: &Key, value: &toml::Value) -> Result<Given, DatasheetError> {
    let name = qualified(k.section, k.name);
    let wrong = |what: &str| error(&name, format!("{} is not {what}", value.type_str()));
    Ok(match k.kind {
        Quantity(unit) => Given::Number(read_quantity(units, unit, &name, value)?),
        Number => match value {
            toml::Value::Float(x) if x.is_finite() => Given::Number(*x),
            toml::Value::Integer(i) => Given::Number(*i as f64),
            _ => return Err(wrong("a number")),
        },
        Integer => match value {
            toml::Value::Integer(i) => Given::Integer(*i),
            _ => return Err(wrong("a whole number")),
        },
        Choice(items) => match value {
            toml::Value::String(s) if items.contains(&s.as_str()) => Given::Text(s.clone()),
            toml::Value::String(s) => {
                return Err(error(
                    &name,
                    format!(
                        "\"{s}\" is not one of {}{}",
                        items.join(", "),
                        suggest::did_you_mean_name(s, items.iter().copied())
                    ),
                ))
            }
            _ => return Err(wrong("a string")),
        },
        Text => match value {
            toml::Value::String(s) => Given::Text(s.clone()),
            _ => return Err(wrong("a string")),
        },
        List => match value {
            toml::Value::Array(items) => Given::List(
                items
                    .iter()
                    .map(|v| {
                        v.as_str()
                            .map(str::to_string)
                            .ok_or_else(|| wrong("a list of strings"))
                    })
                    .collect::<Result<_, _>>()?,
            ),
            _ => return Err(wrong("a list of strings")),
        },
        Table(fields) => {
            let toml::Value::Table(t) = value else {
                return Err(wrong("a table such as { A = \"140 N\", ... }"));
            };
            let mut out = BTreeMap::new();
            for (field, v) in t {
                let Some((_, unit)) = fields.iter().find(|(f, _)| f == field) else {
                    return Err(unknown(&name, field, fields.iter().map(|(f, _)| (*f, ""))));
                };
                let full = format!("{name}.{field}");
                out.insert(field.clone(), read_quantity(units, unit, &full, v)?);
            }
            for (field, _) in fields.iter() {
                if !out.contains_key(*field) {
                    return Err(error(&name, format!("{field} is missing")));
                }
            }
            Given::Table(out)
        }
    })
}

fn unknown<'a>(
    section: &str,
    name: &str,
    known: impl IntoIterator<Item = (&'a str, &'a str)>,
) -> DatasheetError {
    let what = if section.is_empty() {
        format!("unknown key '{name}'")
    } else {
        format!("unknown key '{name}' in [{section}]")
    };
    error("", format!("{what}{}", did_you_mean(name, known)))
}

fn did_you_mean<'a>(wrong: &str, known: impl IntoIterator<Item = (&'a str, &'a str)>) -> String {
    let names = suggest::closest(wrong, known);
    match names.len() {
        0 => String::new(),
        1 => format!("; did you mean '{}'?", names[0]),
        _ => format!(
            "; did you mean {}?",
            names
                .iter()
                .map(|n| format!("'{n}'"))
                .collect::<Vec<_>>()
                .join(" or ")
        ),
    }
}

/// The sections of the format, in order.
fn sections() -> Vec<&'static str> {
    let mut out: Vec<&str> = Vec::new();
    for k in KEYS {
        if !k.section.is_empty() && !out.contains(&k.section) {
            out.push(k.section);
        }
    }
    out
}

impl Datasheet {
    /// Parses a datasheet's text; `units` are the FMUs' unit definitions.
    pub fn parse(text: &str, units: &Units) -> Result<Datasheet, DatasheetError> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| error("", format!("not a valid TOML file: {e}")))?;
        Self::from_table(&table, units)
    }

    fn from_table(table: &toml::Table, units: &Units) -> Result<Datasheet, DatasheetError> {
        let mut given: BTreeMap<String, Given> = BTreeMap::new();
        let known_sections = sections();
        for (name, value) in table {
            if let (toml::Value::Table(inner), true) =
                (value, known_sections.contains(&name.as_str()))
            {
                for (key_name, v) in inner {
                    let Some(k) = KEYS
                        .iter()
                        .find(|k| k.section == name && k.name == key_name)
                    else {
                        let here = KEYS
                            .iter()
                            .filter(|k| k.section == name)
                            .map(|k| (k.name, k.description));
                        return Err(unknown(name, key_name, here));
                    };
                    given.insert(qualified(name, key_name), read_key(units, k, v)?);
                }
            } else if let Some(k) = KEYS.iter().find(|k| k.section.is_empty() && k.name == name) {
                given.insert(name.clone(), read_key(units, k, value)?);
            } else if matches!(value, toml::Value::Table(_)) {
                return Err(error(
                    "",
                    format!(
                        "unknown section [{name}]{}",
                        did_you_mean(name, known_sections.iter().map(|s| (*s, "")))
                    ),
                ));
            } else {
                let top = KEYS
                    .iter()
                    .filter(|k| k.section.is_empty())
                    .map(|k| (k.name, k.description));
                let mut m = unknown("", name, top);
                // A key written above its section's header is a common slip: say where it goes.
                if let Some(k) = KEYS.iter().find(|k| k.name == name) {
                    m.message = format!("{}; it belongs in [{}]", m.message, k.section);
                }
                return Err(m);
            }
        }
        Sheet { given: &given }.build()
    }
}

/// The checked values, read out into a [`Datasheet`] with the defaults and the rules
/// between keys.
struct Sheet<'a> {
    given: &'a BTreeMap<String, Given>,
}

impl Sheet<'_> {
    fn number(&self, key: &str) -> Option<f64> {
        match self.given.get(key) {
            Some(Given::Number(x)) => Some(*x),
            _ => None,
        }
    }

    fn text(&self, key: &str) -> Option<String> {
        match self.given.get(key) {
            Some(Given::Text(s)) => Some(s.clone()),
            _ => None,
        }
    }

    fn required_number(&self, key: &str) -> Result<f64, DatasheetError> {
        self.number(key).ok_or_else(|| error(key, "is required"))
    }

    fn required_text(&self, key: &str) -> Result<String, DatasheetError> {
        self.text(key).ok_or_else(|| error(key, "is required"))
    }

    fn positive(&self, key: &str, x: f64) -> Result<f64, DatasheetError> {
        if x > 0.0 {
            Ok(x)
        } else {
            Err(error(key, format!("{x} must be > 0")))
        }
    }

    fn build(&self) -> Result<Datasheet, DatasheetError> {
        let name = self.required_text("name")?;
        let description = self.text("description").unwrap_or_else(|| name.clone());
        let sources = match self.given.get("sources") {
            Some(Given::List(l)) => l.clone(),
            _ => Vec::new(),
        };
        let test_mass = self.positive(
            "vehicle.test_mass",
            self.required_number("vehicle.test_mass")?,
        )?;
        let resistance = self.resistance()?;
        let driven_axle = self.required_text("vehicle.driven_axle")?;
        let tyre = self.text("vehicle.tyre");
        let rolling_radius = match (self.number("vehicle.tyre_radius"), &tyre) {
            (Some(r), _) => self.positive("vehicle.tyre_radius", r)?,
            (None, Some(code)) => {
                derive::rolling_radius(code).map_err(|m| error("vehicle.tyre", m))?
            }
            (None, None) => {
                return Err(error(
                    "vehicle.tyre",
                    "is required (or vehicle.tyre_radius)",
                ))
            }
        };
        let gear_ratio = match (
            self.number("drivetrain.gear_ratio"),
            self.number("drivetrain.nv_ratio"),
        ) {
            (Some(_), Some(_)) => {
                return Err(error(
                    "drivetrain.nv_ratio",
                    "give gear_ratio or nv_ratio, not both",
                ))
            }
            (Some(g), None) => self.positive("drivetrain.gear_ratio", g)?,
            (None, Some(nv)) => derive::gear_ratio_from_nv(
                self.positive("drivetrain.nv_ratio", nv)?,
                rolling_radius,
            ),
            (None, None) => {
                return Err(error(
                    "drivetrain.gear_ratio",
                    "is required (or drivetrain.nv_ratio)",
                ))
            }
        };
        let gear_efficiency = self.number("drivetrain.efficiency").unwrap_or(0.98);
        if !(gear_efficiency > 0.0 && gear_efficiency <= 1.0) {
            return Err(error(
                "drivetrain.efficiency",
                format!("{gear_efficiency} must be in (0, 1]"),
            ));
        }
        let default_count = if driven_axle == "both" { 2 } else { 1 };
        let motors = match self.given.get("motor.count") {
            Some(Given::Integer(n)) => *n,
            _ => default_count,
        };
        if motors != default_count {
            return Err(error(
                "motor.count",
                format!(
                    "{motors} motors with driven_axle = {driven_axle}: one motor drives one axle \
                     (count = 1 for front or rear, 2 for both)"
                ),
            ));
        }
        let peak_power = self.positive(
            "motor.peak_power",
            self.required_number("motor.peak_power")?,
        )?;
        let peak_torque = self.positive(
            "motor.peak_torque",
            self.required_number("motor.peak_torque")?,
        )?;
        let max_speed =
            self.positive("motor.max_speed", self.required_number("motor.max_speed")?)?;
        if peak_power / peak_torque >= max_speed {
            return Err(error(
                "motor.max_speed",
                format!(
                    "{max_speed} rad/s is not above the base speed peak_power / peak_torque = {} \
                     rad/s",
                    peak_power / peak_torque
                ),
            ));
        }
        let energy = self.positive("battery.energy", self.required_number("battery.energy")?)?;
        let nominal_voltage = self.positive(
            "battery.nominal_voltage",
            self.required_number("battery.nominal_voltage")?,
        )?;
        let charging_efficiency = self
            .number("charging.efficiency")
            .unwrap_or(DEFAULT_CHARGING_EFFICIENCY);
        if !(charging_efficiency > 0.0 && charging_efficiency <= 1.0) {
            return Err(error(
                "charging.efficiency",
                format!("{charging_efficiency} must be in (0, 1]"),
            ));
        }
        let aux_power = self
            .number("auxiliary.power")
            .unwrap_or(derive::DEFAULT_AUX_POWER);
        if aux_power < 0.0 {
            return Err(error(
                "auxiliary.power",
                format!("{aux_power} must be >= 0"),
            ));
        }
        Ok(Datasheet {
            name,
            description,
            sources,
            test_mass,
            resistance,
            driven_axle,
            tyre,
            rolling_radius,
            gear_ratio,
            gear_efficiency,
            motors: motors as i32,
            peak_power,
            peak_torque,
            max_speed,
            semiconductor: self
                .text("inverter.semiconductor")
                .unwrap_or_else(|| "IGBT".into()),
            energy,
            nominal_voltage,
            chemistry: self.required_text("battery.chemistry")?,
            aux_power,
            charging_efficiency,
            climate: self.climate()?,
        })
    }

    fn climate(&self) -> Result<Option<Climate>, DatasheetError> {
        let any = KEYS
            .iter()
            .filter(|k| k.section == "climate")
            .any(|k| self.given.contains_key(&qualified(k.section, k.name)));
        if !any {
            return Ok(None);
        }
        let heater_power = self.number("climate.heater_power").unwrap_or(5000.0);
        let heater_power = self.positive("climate.heater_power", heater_power)?;
        let set_point = self.number("climate.set_point").unwrap_or(295.15);
        // Cabin.fmu's declared range of hvac.T_set, said here in the datasheet's terms.
        if !(250.0..=320.0).contains(&set_point) {
            return Err(error(
                "climate.set_point",
                format!("{set_point} K is outside 250 to 320 K (-23 to 47 degC)"),
            ));
        }
        let wheelbase = self
            .number("climate.wheelbase")
            .unwrap_or(climate::BOLT.wheelbase);
        let width = self.number("climate.width").unwrap_or(climate::BOLT.width);
        Ok(Some(Climate {
            hvac: self.required_text("climate.hvac")?,
            heater_power,
            set_point,
            wheelbase: self.positive("climate.wheelbase", wheelbase)?,
            width: self.positive("climate.width", width)?,
            battery_heater: self
                .text("climate.battery_heater")
                .unwrap_or_else(|| "resistive".into()),
        }))
    }

    fn resistance(&self) -> Result<Resistance, DatasheetError> {
        let measured = match self.given.get("vehicle.road_load") {
            Some(Given::Table(t)) => Some(RoadLoad {
                a: t["A"],
                b: t["B"],
                c: t["C"],
            }),
            _ => None,
        };
        let drag = self.number("vehicle.drag_area");
        let rolling = self.number("vehicle.rolling_resistance");
        match (measured, drag, rolling) {
            (Some(rl), None, None) => {
                if rl.a < 0.0 || rl.c < 0.0 {
                    return Err(error(
                        "vehicle.road_load",
                        "A and C must be >= 0 (B may be negative)",
                    ));
                }
                Ok(Resistance::Measured(rl))
            }
            (Some(_), _, _) => Err(error(
                "vehicle.road_load",
                "give road_load or drag_area and rolling_resistance, not both",
            )),
            (None, Some(d), Some(r)) if d >= 0.0 && r >= 0.0 => Ok(Resistance::Physical {
                drag_area: d,
                rolling_resistance: r,
            }),
            (None, Some(_), Some(_)) => Err(error(
                "vehicle.drag_area",
                "drag_area and rolling_resistance must be >= 0",
            )),
            (None, _, _) => Err(error(
                "vehicle.road_load",
                "is required (or drag_area and rolling_resistance)",
            )),
        }
    }
}

#[cfg(test)]
mod tests;
