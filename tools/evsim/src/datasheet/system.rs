//! `evsim vehicle`: a datasheet's car as an SSP of the project's FMUs (one or two motor
//! drives as the car has, a cabin with `[climate]`), the car as the parameter set named
//! after it, and `<car>-climate` beside it with `[climate]`.

use super::derive::{self, Derived, ParamValue};
use super::{Datasheet, Units};
use crate::ssp::{SetSpec, SystemSpec, Value};
use std::path::{Path, PathBuf};

/// The parameter set's name: the car's name in lower case, words joined by `-`
/// ("2022 Tesla Model 3 RWD": `2022-tesla-model-3-rwd`); it names files in the archive.
pub fn set_name(car: &str) -> String {
    let words: Vec<String> = car
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_ascii_lowercase)
        .collect();
    words.join("-")
}

fn value(v: &ParamValue) -> Value {
    match v {
        ParamValue::Real(x) => Value::Real(*x),
        ParamValue::Integer(i) => Value::Integer(*i),
        ParamValue::Boolean(b) => Value::Boolean(*b),
        ParamValue::Enumeration(s) => Value::Enumeration(s.to_string()),
    }
}

fn set_values(values: &[super::derive::Assignment]) -> Vec<(String, Value)> {
    values
        .iter()
        .map(|a| (a.name.clone(), value(&a.value)))
        .collect()
}

/// The system of `d` and its derived values.
pub fn system(d: &Datasheet, derived: &Derived) -> SystemSpec {
    let motors = if d.motors == 2 {
        "two motor drives"
    } else {
        "one motor drive"
    };
    let cabin = if derived.climate_values.is_some() {
        ", cabin"
    } else {
        ""
    };
    let car = set_name(&d.name);
    let mut sets = vec![SetSpec {
        name: car.clone(),
        description: if cabin.is_empty() {
            format!("{}, derived from its datasheet", d.name)
        } else {
            format!(
                "{}, derived from its datasheet; climate off, as the dynamometer tests it",
                d.name
            )
        },
        values: set_values(&derived.values),
    }];
    if let Some(warm) = &derived.climate_values {
        sets.push(SetSpec {
            name: super::climate::set_name(&car),
            description: format!(
                "{} with its HVAC and the pack's temperature (the weather: --ambient)",
                d.name
            ),
            values: set_values(warm),
        });
    }
    SystemSpec {
        name: d.name.clone(),
        description: format!(
            "{}: driver, {motors}, vehicle, battery{cabin}",
            d.description
        ),
        instances: derived
            .instances
            .iter()
            .map(|(i, id)| (i.to_string(), id.to_string()))
            .collect(),
        connections: derived
            .connections
            .iter()
            .map(|(a, b, c, e)| (a.to_string(), b.to_string(), c.to_string(), e.to_string()))
            .collect(),
        sets,
        step: crate::study::DEFAULT_STEP,
    }
}

/// The unit definitions of the FMUs in `fmus` (the directory `evsim package` writes).
pub fn units_of(fmus: &Path) -> Result<Units, String> {
    let mut models = Vec::new();
    for id in ["Driver", "MotorDrive", "Vehicle", "Battery", "Cabin"] {
        let path = fmus.join(format!("{id}.fmu"));
        let bytes = std::fs::read(&path)
            .map_err(|e| format!("{}: {e} (the FMUs `evsim package` writes)", path.display()))?;
        let xml = crate::ssp::read_zip_entry(&bytes, "modelDescription.xml")
            .map_err(|e| format!("{}: {e}", path.display()))?;
        models.push(fmi_import::md::parse(&String::from_utf8_lossy(&xml))?.schema);
    }
    Ok(Units::from_models(&models))
}

/// Reads the datasheet at `path` with the units of the FMUs in `fmus`.
pub fn read(path: &Path, fmus: &Path) -> Result<Datasheet, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Datasheet::parse(&text, &units_of(fmus)?).map_err(|e| format!("{}: {e}", path.display()))
}

/// The derived values with their rules, one per line, as `evsim vehicle` prints them.
pub fn explain(d: &Datasheet, derived: &Derived) -> String {
    let w = derived
        .values
        .iter()
        .map(|a| a.name.len())
        .max()
        .unwrap_or(0);
    let line = |a: &super::derive::Assignment| {
        let v = match &a.value {
            ParamValue::Real(x) => format!("{x:.6e}"),
            ParamValue::Integer(i) => i.to_string(),
            ParamValue::Boolean(b) => b.to_string(),
            ParamValue::Enumeration(s) => s.to_string(),
        };
        format!("  {:<w$}  {v:>13}  {}\n", a.name, a.rule)
    };
    let car = set_name(&d.name);
    let mut out = format!("{}: parameter set {car}\n", d.name);
    for a in &derived.values {
        out.push_str(&line(a));
    }
    if let Some(warm) = &derived.climate_values {
        out.push_str(&format!(
            "parameter set {}: the same, except\n",
            super::climate::set_name(&car)
        ));
        for a in warm.iter().filter(|a| !derived.values.contains(a)) {
            out.push_str(&line(a));
        }
    }
    out
}

/// `evsim vehicle`'s arguments.
#[derive(Debug, clap::Args)]
pub struct VehicleArgs {
    /// The datasheet (TOML; vehicles/*.toml are the presets)
    #[arg(long, value_name = "CAR.toml")]
    pub spec: PathBuf,
    /// The SSP to write (without it the derivation is only printed)
    #[arg(long, value_name = "CAR.ssp")]
    pub out: Option<PathBuf>,
    /// The directory of the packaged FMUs (`evsim package --out DIR`)
    #[arg(long, value_name = "DIR", default_value = "dist")]
    pub fmus: PathBuf,
}

/// `evsim vehicle`: reads the datasheet, prints its derivation, and writes the SSP to `out`
/// when given.
pub fn run(spec: &Path, fmus: &Path, out: Option<&Path>) -> Result<String, String> {
    let d = read(spec, fmus)?;
    let derived = derive::derive(&d);
    let mut text = explain(&d, &derived);
    if let Some(out) = out {
        let entries = crate::ssp::write::ssp_entries(&system(&d, &derived), fmus)?;
        if let Some(dir) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        packaging::write_zip(out, &entries)?;
        text.push_str(&format!("wrote {}\n", out.display()));
    }
    Ok(text)
}
