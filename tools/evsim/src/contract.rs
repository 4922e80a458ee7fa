//! The contract a subsystem FMU must meet to take a role in the Mamba system: one table per
//! role, declared here once. `evsim check` tests a vendor FMU against it, `evsim swap` maps
//! the SSP onto it, and docs/swapping.md's tables are generated from it (a test compares).
//!
//! Units are the contract's SI units; a vendor unit of the same dimension converts with
//! its UnitDefinitions' factor and offset (FMI: value in base units = factor * value + offset).

use fmi_import::md::Kind;
use quick_xml::events::Event;
use std::collections::BTreeMap;

/// What the system does with a contract variable, and so what a vendor FMU without it costs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Need {
    /// An end of a connection of the SSD: the system cannot be wired without it.
    Connection,
    /// Read by `evsim range` for the summary: the run fails without it.
    Report,
    /// Read when present; the text says what the study loses without it.
    Optional(&'static str),
    /// Read by `evsim range` for the summary; an FMU without it can be swapped in with the
    /// value given on `evsim swap` by this option (a datasheet figure the user knows).
    Given(&'static str),
}

/// One variable of a role's contract.
#[derive(Clone, Copy, Debug)]
pub struct Entry {
    pub name: &'static str,
    /// `input`, `output`, `parameter`, or `calculatedParameter` (which also accepts a parameter).
    pub causality: &'static str,
    pub kind: Kind,
    /// The contract's unit (a key of [`SI_UNITS`]); "" for non-Real variables.
    pub unit: &'static str,
    pub need: Need,
    pub description: &'static str,
}

/// A role of the system: its instance names in Mamba.ssp and its contract.
#[derive(Debug)]
pub struct Role {
    /// The role's name on the command line (`--role`).
    pub name: &'static str,
    /// The reference FMU (modelIdentifier).
    pub reference: &'static str,
    pub instances: &'static [&'static str],
    pub entries: &'static [Entry],
    /// What `check` runs on a vendor FMU and the relations it then tests (behaviour.rs).
    pub behaviour: &'static crate::behaviour::Behaviour,
}

const fn e(
    name: &'static str,
    causality: &'static str,
    kind: Kind,
    unit: &'static str,
    need: Need,
    description: &'static str,
) -> Entry {
    Entry {
        name,
        causality,
        kind,
        unit,
        need,
        description,
    }
}

use Kind::{Boolean, Enumeration, Real};
use Need::{Connection, Given, Optional, Report};

const RESIDUAL_MOTOR: &str =
    "counted 0 in the motor group: that loss is unaccounted and lands in the residual";
const RESIDUAL_INVERTER: &str =
    "counted 0 in the inverter group: that loss is unaccounted and lands in the residual";
const SSV_DROPPED: &str =
    "the shipped parameter sets' entry for it is dropped: the vendor's own default applies";

pub const BATTERY: &[Entry] = &[
    e("i_load_1", "input", Real, "A", Connection, "current drawn at the DC bus by load 1 (positive while driving)"),
    e("i_load_2", "input", Real, "A", Connection, "current drawn at the DC bus by load 2 (positive while driving)"),
    e("v_bus", "output", Real, "V", Connection, "DC bus voltage at the loads (after the battery cable)"),
    e("soc", "output", Real, "1", Connection, "state of charge"),
    e("depleted", "output", Boolean, "", Connection, "terminal voltage has reached the end-of-discharge voltage"),
    e("E_nom", "calculatedParameter", Real, "J", Given("--nominal-energy"), "nominal pack energy"),
    e("E_ocv", "output", Real, "J", Report, "energy delivered by the OCV source"),
    e("E_loss_internal", "output", Real, "J", Report, "ohmic and RC losses in the pack"),
    e("E_loss_cable", "output", Real, "J", Report, "battery cable loss"),
    e("E_aux", "output", Real, "J", Report, "energy drawn by the auxiliaries (DC/DC loss included)"),
    e("E_rc_stored", "output", Real, "J", Optional("counted 0 in the balance: a stored term of hundreds of J, the residual changes negligibly"), "energy stored in the RC pairs"),
    e("v_terminal", "output", Real, "V", Optional("trace column v_terminal reads 0"), "pack terminal voltage"),
    e("i_batt", "output", Real, "A", Optional("trace column i_batt reads 0"), "pack current (loads + auxiliaries), positive discharging"),
    e("v_ocv", "output", Real, "V", Optional("nothing: the study does not read it"), "pack open-circuit voltage"),
    e("stop_on_depletion", "parameter", Boolean, "", Optional(SSV_DROPPED), "stop (fmi2Discard + fmi2Terminated) at the end of discharge"),
];

pub const MOTOR_DRIVE: &[Entry] = &[
    e("T_ref", "input", Real, "N.m", Connection, "torque request"),
    e("w_rotor", "input", Real, "rad/s", Connection, "rotor speed"),
    e("v_dc", "input", Real, "V", Connection, "DC bus voltage"),
    e(
        "T_shaft",
        "output",
        Real,
        "N.m",
        Connection,
        "shaft torque to the drivetrain (positive propelling)",
    ),
    e(
        "i_dc",
        "output",
        Real,
        "A",
        Connection,
        "DC current drawn from the bus (positive motoring)",
    ),
    e(
        "E_loss_copper",
        "output",
        Real,
        "J",
        Optional(RESIDUAL_MOTOR),
        "copper loss",
    ),
    e(
        "E_loss_friction",
        "output",
        Real,
        "J",
        Optional(RESIDUAL_MOTOR),
        "friction loss",
    ),
    e(
        "E_loss_iron",
        "output",
        Real,
        "J",
        Optional(RESIDUAL_MOTOR),
        "iron loss",
    ),
    e(
        "E_loss_conduction",
        "output",
        Real,
        "J",
        Optional(RESIDUAL_INVERTER),
        "inverter conduction loss",
    ),
    e(
        "E_loss_switching",
        "output",
        Real,
        "J",
        Optional(RESIDUAL_INVERTER),
        "inverter switching loss",
    ),
    e(
        "E_loss_cable",
        "output",
        Real,
        "J",
        Optional(
            "counted 0 in the hv_cable group: that loss is unaccounted and lands in the residual",
        ),
        "motor cable loss",
    ),
    e(
        "E_magnetic",
        "output",
        Real,
        "J",
        Optional("counted 0 in the balance: a stored term of a few J"),
        "energy stored in the inductances",
    ),
    e(
        "E_dc",
        "output",
        Real,
        "J",
        Optional("nothing in the study; `evsim check` uses it to close the drive's balance"),
        "DC energy in",
    ),
    e(
        "E_shaft",
        "output",
        Real,
        "J",
        Optional("nothing in the study; `evsim check` uses it to close the drive's balance"),
        "shaft energy out",
    ),
    e(
        "voltage_limit",
        "parameter",
        Enumeration,
        "",
        Optional(SSV_DROPPED),
        "voltage limit of the current control (items seed, svpwm)",
    ),
];

pub const VEHICLE: &[Entry] = &[
    e(
        "T_motor_1",
        "input",
        Real,
        "N.m",
        Connection,
        "shaft torque of drivetrain path 1",
    ),
    e(
        "T_motor_2",
        "input",
        Real,
        "N.m",
        Connection,
        "shaft torque of drivetrain path 2",
    ),
    e(
        "T_brake",
        "input",
        Real,
        "N.m",
        Connection,
        "friction brake torque at the wheels, total",
    ),
    e(
        "grade",
        "input",
        Real,
        "rad",
        Connection,
        "road inclination",
    ),
    e("v", "output", Real, "m/s", Connection, "vehicle speed"),
    e(
        "w_motor_1",
        "output",
        Real,
        "rad/s",
        Connection,
        "rotor speed on path 1",
    ),
    e(
        "w_motor_2",
        "output",
        Real,
        "rad/s",
        Connection,
        "rotor speed on path 2",
    ),
    e("s", "output", Real, "m", Report, "distance"),
    e(
        "E_rr",
        "output",
        Real,
        "J",
        Report,
        "rolling resistance energy",
    ),
    e(
        "E_aero",
        "output",
        Real,
        "J",
        Report,
        "aerodynamic drag energy",
    ),
    e(
        "E_drivetrain",
        "output",
        Real,
        "J",
        Report,
        "drivetrain loss",
    ),
    e(
        "E_brake",
        "output",
        Real,
        "J",
        Report,
        "friction brake energy",
    ),
    e(
        "E_kinetic",
        "output",
        Real,
        "J",
        Report,
        "kinetic energy including rotating parts",
    ),
    e(
        "E_grade",
        "output",
        Real,
        "J",
        Report,
        "potential energy from the grade",
    ),
    e(
        "P_wheel",
        "output",
        Real,
        "W",
        Optional("trace column P_wheel reads 0"),
        "power at the wheels",
    ),
    e(
        "E_shaft",
        "output",
        Real,
        "J",
        Optional("nothing in the study; `evsim check` uses it to close the vehicle's balance"),
        "energy delivered by the motors",
    ),
];

const MARK: &str = "stop_reason and the marks in summary.json fall back to the end of the run";

pub const DRIVER: &[Entry] = &[
    e("v", "input", Real, "m/s", Connection, "vehicle speed"),
    e(
        "soc",
        "input",
        Real,
        "1",
        Connection,
        "battery state of charge",
    ),
    e(
        "depleted",
        "input",
        Boolean,
        "",
        Connection,
        "battery end-of-discharge flag",
    ),
    e(
        "T_ref",
        "output",
        Real,
        "N.m",
        Connection,
        "torque request to every motor drive",
    ),
    e(
        "T_brake",
        "output",
        Real,
        "N.m",
        Connection,
        "friction brake torque at the wheels",
    ),
    e(
        "grade",
        "output",
        Real,
        "rad",
        Connection,
        "road grade of the trace",
    ),
    e(
        "finished",
        "output",
        Boolean,
        "",
        Report,
        "the procedure has reached its end condition",
    ),
    e(
        "v_ref",
        "output",
        Real,
        "m/s",
        Optional("trace column v_ref reads 0"),
        "reference speed",
    ),
    e(
        "t_depleted",
        "output",
        Real,
        "s",
        Optional(MARK),
        "time of the end of discharge (-1 before)",
    ),
    e(
        "s_depleted",
        "output",
        Real,
        "m",
        Optional(MARK),
        "distance at the end of discharge (-1 before)",
    ),
    e(
        "t_finished",
        "output",
        Real,
        "s",
        Optional(MARK),
        "time the procedure ended (-1 before)",
    ),
    e(
        "s_finished",
        "output",
        Real,
        "m",
        Optional(MARK),
        "distance at the end of the procedure (-1 before)",
    ),
    e(
        "procedure",
        "parameter",
        Enumeration,
        "",
        Optional("summary.json's procedure reads \"unknown\" and --procedure is refused"),
        "test procedure (items wltc, city, consecutive, stp, custom)",
    ),
    e(
        "extra_high",
        "parameter",
        Boolean,
        "",
        Optional(SSV_DROPPED),
        "four-phase WLTC (class 3b)",
    ),
    e(
        "css_speed",
        "parameter",
        Real,
        "m/s",
        Optional(SSV_DROPPED),
        "constant-speed segment speed",
    ),
    e(
        "stop_on",
        "parameter",
        Enumeration,
        "",
        Optional(SSV_DROPPED),
        "end condition (items depletion, break_off, either)",
    ),
];

pub const ROLES: &[Role] = &[
    Role {
        name: "battery",
        reference: "Battery",
        instances: &["battery"],
        entries: BATTERY,
        behaviour: &crate::behaviour::BATTERY,
    },
    Role {
        name: "motor-drive",
        reference: "MotorDrive",
        instances: &["motor_1", "motor_2"],
        entries: MOTOR_DRIVE,
        behaviour: &crate::behaviour::MOTOR_DRIVE,
    },
    Role {
        name: "vehicle",
        reference: "Vehicle",
        instances: &["vehicle"],
        entries: VEHICLE,
        behaviour: &crate::behaviour::VEHICLE,
    },
    Role {
        name: "driver",
        reference: "Driver",
        instances: &["driver"],
        entries: DRIVER,
        behaviour: &crate::behaviour::DRIVER,
    },
];

pub fn role(name: &str) -> Result<&'static Role, String> {
    ROLES.iter().find(|r| r.name == name).ok_or_else(|| {
        let names: Vec<&str> = ROLES.iter().map(|r| r.name).collect();
        format!("no role '{name}' (roles: {})", names.join(", "))
    })
}

/// The role an instance of Mamba.ssp plays.
pub fn role_of_instance(instance: &str) -> Result<&'static Role, String> {
    ROLES
        .iter()
        .find(|r| r.instances.contains(&instance))
        .ok_or_else(|| format!("no role has an instance '{instance}'"))
}

/// Exponents of FMI's BaseUnit: kg, m, s, A, K, mol, cd, rad.
pub type Dimension = [i32; 8];

/// The contract's units, by name, with their dimension (all SI: factor 1, offset 0).
pub const SI_UNITS: &[(&str, Dimension)] = &[
    ("1", [0, 0, 0, 0, 0, 0, 0, 0]),
    ("A", [0, 0, 0, 1, 0, 0, 0, 0]),
    ("V", [1, 2, -3, -1, 0, 0, 0, 0]),
    ("J", [1, 2, -2, 0, 0, 0, 0, 0]),
    ("W", [1, 2, -3, 0, 0, 0, 0, 0]),
    ("N.m", [1, 2, -2, 0, 0, 0, 0, 0]),
    ("rad/s", [0, 0, -1, 0, 0, 0, 0, 1]),
    ("rad", [0, 0, 0, 0, 0, 0, 0, 1]),
    ("m/s", [0, 1, -1, 0, 0, 0, 0, 0]),
    ("m", [0, 1, 0, 0, 0, 0, 0, 0]),
    ("s", [0, 0, 1, 0, 0, 0, 0, 0]),
];

pub fn si_dimension(unit: &str) -> Dimension {
    SI_UNITS
        .iter()
        .find(|(n, _)| *n == unit)
        .map(|(_, d)| *d)
        .unwrap_or_else(|| panic!("the contract uses unit '{unit}' that SI_UNITS lacks"))
}

/// A unit as an FMU defines it.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitDef {
    pub name: String,
    pub dimension: Dimension,
    pub factor: f64,
    pub offset: f64,
}

/// The units of a modelDescription.xml: its UnitDefinitions and, for Real variables, the
/// unit of each (its own `unit`, else its declaredType's).
#[derive(Clone, Debug, Default)]
pub struct FmuUnits {
    pub definitions: BTreeMap<String, UnitDef>,
    pub variable_units: BTreeMap<String, String>,
    /// `<CoSimulation>` and `<ModelExchange>` present.
    pub co_simulation: bool,
    pub model_exchange: bool,
}

pub fn read_units(xml: &str) -> Result<FmuUnits, String> {
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut out = FmuUnits::default();
    let mut type_units: BTreeMap<String, String> = BTreeMap::new();
    let mut declared: Vec<(String, String)> = Vec::new();
    let mut unit: Option<String> = None;
    let mut simple_type: Option<String> = None;
    let mut variable: Option<String> = None;
    loop {
        let event = reader
            .read_event()
            .map_err(|e| format!("modelDescription.xml: {e}"))?;
        let el = match &event {
            Event::Start(e) | Event::Empty(e) => e,
            Event::End(e) => {
                match e.name().as_ref() {
                    b"Unit" => unit = None,
                    b"SimpleType" => simple_type = None,
                    b"ScalarVariable" => variable = None,
                    _ => {}
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let mut attrs = BTreeMap::new();
        for a in el.attributes() {
            let a = a.map_err(|e| format!("modelDescription.xml: {e}"))?;
            let value = a
                .unescape_value()
                .map_err(|e| format!("modelDescription.xml: {e}"))?;
            attrs.insert(
                String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                value.into_owned(),
            );
        }
        let open = matches!(event, Event::Start(_));
        match el.name().as_ref() {
            b"CoSimulation" => out.co_simulation = true,
            b"ModelExchange" => out.model_exchange = true,
            b"Unit" => {
                let name = attrs.get("name").cloned().unwrap_or_default();
                out.definitions.insert(
                    name.clone(),
                    UnitDef {
                        name: name.clone(),
                        dimension: [0; 8],
                        factor: 1.0,
                        offset: 0.0,
                    },
                );
                if open {
                    unit = Some(name);
                }
            }
            b"BaseUnit" => {
                if let Some(def) = unit.as_ref().and_then(|u| out.definitions.get_mut(u)) {
                    for (k, key) in ["kg", "m", "s", "A", "K", "mol", "cd", "rad"]
                        .iter()
                        .enumerate()
                    {
                        if let Some(v) = attrs.get(*key) {
                            def.dimension[k] = v.trim().parse().map_err(|_| {
                                format!(
                                    "unit {}: BaseUnit {key}=\"{v}\" is not an integer",
                                    def.name
                                )
                            })?;
                        }
                    }
                    let number = |key: &str, default: f64| -> Result<f64, String> {
                        attrs.get(key).map_or(Ok(default), |v| {
                            v.trim().parse().map_err(|_| {
                                format!("unit {}: BaseUnit {key}=\"{v}\" is not a number", def.name)
                            })
                        })
                    };
                    def.factor = number("factor", 1.0)?;
                    def.offset = number("offset", 0.0)?;
                }
            }
            b"SimpleType" => simple_type = attrs.get("name").cloned(),
            b"ScalarVariable" if open => variable = attrs.get("name").cloned(),
            b"Real" => {
                if let Some(v) = &variable {
                    if let Some(u) = attrs.get("unit") {
                        out.variable_units.insert(v.clone(), u.clone());
                    } else if let Some(t) = attrs.get("declaredType") {
                        declared.push((v.clone(), t.clone()));
                    }
                } else if let (Some(t), Some(u)) = (&simple_type, attrs.get("unit")) {
                    type_units.insert(t.clone(), u.clone());
                }
            }
            _ => {}
        }
    }
    for (v, t) in declared {
        if let Some(u) = type_units.get(&t) {
            out.variable_units.insert(v, u.clone());
        }
    }
    Ok(out)
}

/// value in the contract's unit = factor * value in the vendor's unit + offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conversion {
    pub factor: f64,
    pub offset: f64,
}

impl Conversion {
    pub const IDENTITY: Conversion = Conversion {
        factor: 1.0,
        offset: 0.0,
    };

    pub fn is_identity(&self) -> bool {
        *self == Self::IDENTITY
    }

    /// The inverse: contract unit to vendor unit.
    pub fn inverse(&self) -> Conversion {
        Conversion {
            factor: 1.0 / self.factor,
            offset: -self.offset / self.factor,
        }
    }

    /// `self` after `first`: x -> self(first(x)).
    pub fn after(&self, first: Conversion) -> Conversion {
        Conversion {
            factor: self.factor * first.factor,
            offset: self.factor * first.offset + self.offset,
        }
    }

    pub fn apply(&self, x: f64) -> f64 {
        self.factor * x + self.offset
    }
}

/// How a vendor variable's unit relates to the contract's.
#[derive(Clone, Debug, PartialEq)]
pub enum UnitMatch {
    /// The same unit (by name, or by definition with factor 1 and offset 0).
    Same,
    /// Same dimension, another scale or offset.
    Convertible(String, Conversion),
    /// No unit declared: taken as the contract's unit, with a warning.
    Undeclared,
    /// Another dimension, or a unit name without a definition: cannot be converted.
    Incompatible(String),
}

/// Compares the vendor variable's unit (if any) with the contract unit `si`.
pub fn match_unit(units: &FmuUnits, variable: &str, si: &str) -> UnitMatch {
    let Some(name) = units.variable_units.get(variable) else {
        return UnitMatch::Undeclared;
    };
    let want = si_dimension(si);
    match units.definitions.get(name) {
        Some(def) if def.dimension == want => {
            if def.factor == 1.0 && def.offset == 0.0 {
                UnitMatch::Same
            } else {
                UnitMatch::Convertible(
                    name.clone(),
                    Conversion {
                        factor: def.factor,
                        offset: def.offset,
                    },
                )
            }
        }
        Some(def) => UnitMatch::Incompatible(format!(
            "unit '{name}' has dimension {} where the contract's '{si}' has {}",
            dimension_text(&def.dimension),
            dimension_text(&want)
        )),
        None if name == si => UnitMatch::Same,
        None => UnitMatch::Incompatible(format!(
            "unit '{name}' has no definition in the FMU's UnitDefinitions (the contract's unit is '{si}')"
        )),
    }
}

/// `kg.m2.s-2` style, "1" for a dimensionless unit.
pub fn dimension_text(d: &Dimension) -> String {
    let names = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];
    let parts: Vec<String> = names
        .iter()
        .zip(d)
        .filter(|(_, &x)| x != 0)
        .map(|(n, &x)| {
            if x == 1 {
                n.to_string()
            } else {
                format!("{n}{x}")
            }
        })
        .collect();
    if parts.is_empty() {
        "1".into()
    } else {
        parts.join(".")
    }
}

fn need_text(need: Need) -> String {
    match need {
        Need::Connection => "connection".into(),
        Need::Report => "required (the run fails without it)".into(),
        Need::Given(option) => {
            format!("required; an FMU without it needs the value on `evsim swap` ({option} VALUE)")
        }
        Need::Optional(lost) => format!("optional; without it: {lost}"),
    }
}

/// The contract as Markdown tables, one per role (docs/swapping.md embeds this text).
pub fn markdown() -> String {
    let mut s = String::new();
    for role in ROLES {
        s.push_str(&format!(
            "\n**{}** (`--role {}`; instances {}; reference `{}.fmu`)\n\n",
            role.reference,
            role.name,
            role.instances
                .iter()
                .map(|i| format!("`{i}`"))
                .collect::<Vec<_>>()
                .join(", "),
            role.reference
        ));
        s.push_str(
            "| name | causality | type | unit | need | meaning |\n|---|---|---|---|---|---|\n",
        );
        for e in role.entries {
            s.push_str(&format!(
                "| `{}` | {} | {:?} | {} | {} | {} |\n",
                e.name,
                e.causality,
                e.kind,
                if e.unit.is_empty() { "" } else { e.unit },
                need_text(e.need),
                e.description
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const BEGIN: &str = "<!-- BEGIN contract: generated by tools/evsim/src/contract.rs -->\n";
    const END: &str = "<!-- END contract -->";

    /// docs/swapping.md embeds `markdown()`; `UPDATE_DOCS=1 cargo test -p evsim --lib` rewrites it.
    #[test]
    fn docs_tables_are_the_contract() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/swapping.md");
        let text = std::fs::read_to_string(&path).expect("docs/swapping.md");
        let start = text
            .find(BEGIN)
            .expect("docs/swapping.md lacks the contract's BEGIN marker")
            + BEGIN.len();
        let end = start
            + text[start..]
                .find(END)
                .expect("docs/swapping.md lacks the END marker");
        let want = markdown();
        if std::env::var_os("UPDATE_DOCS").is_some() {
            let new = format!("{}{want}\n{}", &text[..start], &text[end..]);
            std::fs::write(&path, new).expect("write docs/swapping.md");
            return;
        }
        assert_eq!(
            text[start..end].trim(),
            want.trim(),
            "docs/swapping.md's contract tables differ from contract.rs: UPDATE_DOCS=1 cargo test -p evsim --lib"
        );
    }

    #[test]
    fn every_contract_unit_is_known_and_roles_have_unique_names() {
        for role in ROLES {
            for (k, e) in role.entries.iter().enumerate() {
                if e.kind == Kind::Real {
                    si_dimension(e.unit);
                } else {
                    assert!(e.unit.is_empty(), "{}: a non-Real with a unit", e.name);
                }
                assert!(
                    role.entries[k + 1..].iter().all(|o| o.name != e.name),
                    "{}.{} twice",
                    role.name,
                    e.name
                );
            }
        }
    }

    #[test]
    fn units_convert_by_dimension() {
        let xml = r#"<fmiModelDescription guid="g"><UnitDefinitions>
            <Unit name="Wh"><BaseUnit kg="1" m="2" s="-2" factor="3600"/></Unit>
            <Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit>
            <Unit name="kW"><BaseUnit kg="1" m="2" s="-3" factor="1000"/></Unit>
            </UnitDefinitions><TypeDefinitions><SimpleType name="Energy"><Real unit="Wh"/></SimpleType></TypeDefinitions>
            <CoSimulation modelIdentifier="x"/><ModelVariables>
            <ScalarVariable name="e" valueReference="0"><Real unit="Wh"/></ScalarVariable>
            <ScalarVariable name="t" valueReference="1"><Real declaredType="Energy"/></ScalarVariable>
            <ScalarVariable name="p" valueReference="2"><Real unit="kW"/></ScalarVariable>
            <ScalarVariable name="n" valueReference="3"><Real/></ScalarVariable>
            <ScalarVariable name="q" valueReference="4"><Real unit="kWh"/></ScalarVariable>
            </ModelVariables></fmiModelDescription>"#;
        let u = read_units(xml).unwrap();
        assert!(u.co_simulation && !u.model_exchange);
        let wh = UnitMatch::Convertible(
            "Wh".into(),
            Conversion {
                factor: 3600.0,
                offset: 0.0,
            },
        );
        assert_eq!(match_unit(&u, "e", "J"), wh);
        assert_eq!(match_unit(&u, "t", "J"), wh);
        assert!(
            matches!(match_unit(&u, "p", "J"), UnitMatch::Incompatible(m) if m.contains("kg.m2.s-3"))
        );
        assert_eq!(match_unit(&u, "n", "J"), UnitMatch::Undeclared);
        assert!(
            matches!(match_unit(&u, "q", "J"), UnitMatch::Incompatible(m) if m.contains("no definition"))
        );
        let c = Conversion {
            factor: 3600.0,
            offset: 5.0,
        };
        assert!((c.inverse().after(c).apply(7.25) - 7.25).abs() < 1e-12);
    }
}
