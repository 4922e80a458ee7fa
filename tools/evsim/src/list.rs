//! `evsim list`: what an SSP offers, read from the archive alone (nothing is loaded or
//! run): its parameter sets, the procedures its driver accepts, and each instance's
//! parameters with type, unit (and the other units `--set` accepts), start value, range,
//! description and the value each parameter set gives it.
//!
//! The same catalog checks `--set`/`--grid` names before a sweep runs, with a
//! "did you mean" for a misspelt instance or parameter.

use crate::ssp::{self, Value};
use crate::suggest;
use fmi_import::md::{Causality, Kind, ModelDescription, ScalarVariable};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, Serialize)]
pub struct Catalog {
    pub ssp: String,
    pub parameter_sets: Vec<SetInfo>,
    pub procedures: Vec<Named>,
    pub instances: Vec<InstanceInfo>,
    #[serde(skip)]
    mds: Vec<Arc<ModelDescription>>,
}

#[derive(Debug, Serialize)]
pub struct SetInfo {
    pub name: String,
    pub description: String,
}

#[derive(Debug, Serialize)]
pub struct Named {
    pub name: String,
    pub description: String,
}

#[derive(Debug, Serialize)]
pub struct InstanceInfo {
    pub name: String,
    /// The FMU inside the SSP.
    pub fmu: String,
    pub model: String,
    pub parameters: Vec<ParameterInfo>,
}

#[derive(Debug, Serialize)]
pub struct ParameterInfo {
    pub name: String,
    #[serde(rename = "type")]
    pub kind: String,
    pub unit: Option<String>,
    pub display_unit: Option<String>,
    /// What `--set` accepts after the number: the unit, then its display units.
    pub accepted_units: Vec<String>,
    pub start: Option<String>,
    /// The start in the display unit, with the unit (`100 km/h`), when the FMU declares one.
    pub display_start: Option<String>,
    pub min: Option<String>,
    pub max: Option<String>,
    /// An enumeration's items, in value order.
    pub items: Vec<String>,
    pub description: String,
    /// (parameter set, value) for each set that gives this parameter a value.
    pub set_values: Vec<(String, String)>,
}

/// The procedures of the study definition: (name, description).
pub fn study_procedures() -> Vec<Named> {
    let definition: serde_json::Value =
        serde_json::from_str(&crate::study::definition_json()).unwrap_or_default();
    definition["procedures"]
        .as_array()
        .map(|all| {
            all.iter()
                .map(|p| Named {
                    name: p["name"].as_str().unwrap_or_default().to_string(),
                    description: p["description"].as_str().unwrap_or_default().to_string(),
                })
                .collect()
        })
        .unwrap_or_default()
}

fn value_text(v: &Value) -> String {
    match v {
        Value::Real(x) => format!("{x}"),
        Value::Integer(i) => i.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::String(s) | Value::Enumeration(s) => s.clone(),
    }
}

fn kind_name(k: Kind) -> &'static str {
    match k {
        Kind::Real => "Real",
        Kind::Integer => "Integer",
        Kind::Boolean => "Boolean",
        Kind::String => "String",
        Kind::Enumeration => "Enumeration",
    }
}

/// `evsim list`'s arguments.
#[derive(Debug, clap::Args)]
pub struct ListArgs {
    /// The SSP to describe (e.g. dist/Mamba.ssp)
    #[arg(long, value_name = "FILE.ssp")]
    pub ssp: PathBuf,
    /// Only this instance's parameters
    #[arg(long, value_name = "NAME")]
    pub instance: Option<String>,
    /// JSON instead of text
    #[arg(long)]
    pub json: bool,
}

/// `evsim list`: the catalog of the SSP as text or JSON.
pub fn run(a: &ListArgs) -> Result<String, String> {
    let catalog = Catalog::open(&a.ssp)?;
    let instance = a.instance.as_deref();
    Ok(if a.json {
        catalog.json(instance)? + "\n"
    } else {
        catalog.text(instance)?
    })
}

impl Catalog {
    /// Reads the SSP's SystemStructure.ssd, its parameter sets and each FMU's
    /// modelDescription.xml.
    pub fn open(path: &Path) -> Result<Catalog, String> {
        if path.is_dir() {
            return Err(format!(
                "--ssp {}: is a directory; give the .ssp file (e.g. {})",
                path.display(),
                path.join("Mamba.ssp").display()
            ));
        }
        let what = path.display();
        let archive = std::fs::read(path).map_err(|e| format!("{what}: {e}"))?;
        let text = |name: &str| -> Result<String, String> {
            let bytes = ssp::read_zip_entry(&archive, name).map_err(|e| format!("{what}: {e}"))?;
            String::from_utf8(bytes).map_err(|e| format!("{what}: {name}: {e}"))
        };
        let ssd = ssp::parse_ssd(&text("SystemStructure.ssd")?)?;
        let sets = ssp::named_parameter_sets(&ssd, |source| text(source))?;
        let mut mds = Vec::new();
        for (name, source) in &ssd.components {
            let fmu = ssp::read_zip_entry(&archive, source)
                .map_err(|e| format!("{what}: component {name}: {e}"))?;
            let xml = ssp::read_zip_entry(&fmu, "modelDescription.xml")
                .map_err(|e| format!("{what}: {source}: {e}"))?;
            let md = fmi_import::md::parse(&String::from_utf8_lossy(&xml))
                .map_err(|e| format!("{what}: {source}: {e}"))?;
            mds.push(Arc::new(md));
        }
        Ok(Catalog::build(path, &ssd, &sets, mds))
    }

    /// The catalog of an SSP already loaded (its parsed model descriptions).
    pub fn of(image: &crate::image::Image) -> Catalog {
        let mds = image
            .ssd
            .components
            .iter()
            .map(|(_, source)| image.fmu(source).md.clone())
            .collect();
        Catalog::build(&image.path, &image.ssd, image.parameter_sets(), mds)
    }

    /// `mds[k]` is the description of component `k`.
    fn build(
        path: &Path,
        ssd: &ssp::SystemStructure,
        sets: &[ssp::ParameterSet],
        mds: Vec<Arc<ModelDescription>>,
    ) -> Catalog {
        let instances = ssd
            .components
            .iter()
            .zip(&mds)
            .map(|((name, source), md)| InstanceInfo {
                name: name.clone(),
                fmu: source.clone(),
                model: md.model_name.clone(),
                parameters: md
                    .variables
                    .iter()
                    .filter(|v| v.causality == Causality::Parameter)
                    .map(|v| {
                        let qualified = format!("{name}.{}", v.name);
                        parameter_info(md, v, &qualified, sets)
                    })
                    .collect(),
            })
            .collect();
        // The items the driver's `procedure` accepts, described by the study definition.
        let described = study_procedures();
        let procedures = mds
            .iter()
            .find_map(|md| {
                let t = md.variable("procedure")?.declared_type.as_deref()?;
                md.enumeration_items(t)
            })
            .unwrap_or(&[])
            .iter()
            .map(|item| Named {
                name: item.name.clone(),
                description: described
                    .iter()
                    .find(|p| p.name == item.name)
                    .map(|p| p.description.clone())
                    .unwrap_or_default(),
            })
            .collect();
        Catalog {
            ssp: path.display().to_string(),
            parameter_sets: sets
                .iter()
                .map(|s| SetInfo {
                    name: s.name.clone(),
                    description: s.description.clone(),
                })
                .collect(),
            procedures,
            instances,
            mds,
        }
    }

    fn instance_index(&self, name: &str) -> Result<usize, String> {
        self.instances
            .iter()
            .position(|i| i.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.instances.iter().map(|i| i.name.as_str()).collect();
                format!(
                    "no instance '{name}' (instances: {}){}",
                    names.join(", "),
                    suggest::did_you_mean_name(name, names.iter().copied())
                )
            })
    }

    /// The parameter `instance.parameter`, or an error with the closest names.
    pub fn parameter(
        &self,
        qualified: &str,
    ) -> Result<(&ModelDescription, &ScalarVariable), String> {
        let (inst, var) = qualified
            .split_once('.')
            .ok_or_else(|| format!("'{qualified}' is not of the form instance.parameter"))?;
        let k = self.instance_index(inst)?;
        let md = &self.mds[k];
        let sv = md.variable(var).ok_or_else(|| {
            format!(
                "{inst} ({}.fmu) has no parameter '{var}'{}; `evsim list --ssp {} --instance {inst}` \
                 lists them",
                md.model_identifier,
                suggest::did_you_mean(
                    var,
                    md.variables
                        .iter()
                        .filter(|v| v.causality == Causality::Parameter)
                        .map(|v| (v.name.as_str(), v.description()))
                ),
                self.ssp
            )
        })?;
        if sv.causality != Causality::Parameter {
            return Err(format!(
                "'{var}' is not a parameter (causality {})",
                sv.causality
            ));
        }
        Ok((md, sv))
    }

    /// `text` for `instance.parameter` as a sweep writes it: a Real given with a unit as
    /// the number in the declared unit (Rust's shortest round-trip text), anything else as
    /// given (the run reports what is wrong with it).
    pub fn in_declared_unit(&self, qualified: &str, text: &str) -> Result<String, String> {
        let (md, sv) = self.parameter(qualified)?;
        match crate::quantity::split(text) {
            Some((_, Some(_))) if sv.kind == Kind::Real => {
                crate::quantity::real_in_unit(md, sv, qualified, text).map(|x| format!("{x}"))
            }
            _ => Ok(text.trim().to_string()),
        }
    }

    /// The listing as text; `instance` limits it to one instance.
    pub fn text(&self, instance: Option<&str>) -> Result<String, String> {
        let mut out = String::new();
        let push_table = |out: &mut String, rows: &[Named]| {
            let w = rows.iter().map(|r| r.name.len()).max().unwrap_or(0);
            for r in rows {
                out.push_str(&format!("  {:<w$}  {}\n", r.name, r.description));
            }
        };
        let only = instance.map(|i| self.instance_index(i)).transpose()?;
        if only.is_none() {
            out.push_str(&format!(
                "{}\n\nparameter sets (--parameter-set NAME):\n",
                self.ssp
            ));
            let sets: Vec<Named> = self
                .parameter_sets
                .iter()
                .map(|s| Named {
                    name: s.name.clone(),
                    description: s.description.clone(),
                })
                .collect();
            push_table(&mut out, &sets);
            out.push_str("\nprocedures (--procedure NAME):\n");
            push_table(&mut out, &self.procedures);
            out.push_str(
                "\nparameters (--set instance.parameter=VALUE; a Real may carry one of its units, \
                 e.g. vehicle.m=900kg):\n",
            );
        }
        for (k, inst) in self.instances.iter().enumerate() {
            if only.is_some_and(|o| o != k) {
                continue;
            }
            out.push_str(&format!(
                "\n{} ({}, {} parameters)\n",
                inst.name,
                inst.fmu.rsplit('/').next().unwrap_or(&inst.fmu),
                inst.parameters.len()
            ));
            let rows: Vec<[String; 5]> = inst.parameters.iter().map(parameter_row).collect();
            let header = ["name", "unit", "start", "range", "description"].map(String::from);
            let mut widths = [0usize; 4];
            for r in std::iter::once(&header).chain(&rows) {
                for (w, cell) in widths.iter_mut().zip(r) {
                    *w = (*w).max(cell.chars().count());
                }
            }
            for r in std::iter::once(&header).chain(&rows) {
                let mut line = String::from(" ");
                for (w, cell) in widths.iter().zip(r) {
                    line.push_str(&format!(" {cell:<w$} "));
                }
                line.push_str(&r[4]);
                out.push_str(line.trim_end());
                out.push('\n');
            }
        }
        Ok(out)
    }

    /// The listing as JSON (the whole catalog, or one instance's entry).
    pub fn json(&self, instance: Option<&str>) -> Result<String, String> {
        let text = match instance {
            Some(i) => serde_json::to_string_pretty(&self.instances[self.instance_index(i)?]),
            None => serde_json::to_string_pretty(self),
        };
        text.map_err(|e| e.to_string())
    }
}

fn display_start(md: &ModelDescription, v: &ScalarVariable) -> Option<String> {
    let name = v.display_unit.as_deref()?;
    let d = md
        .unit(v.unit.as_deref()?)?
        .display_units
        .iter()
        .find(|d| d.name == name)?;
    let x = v.start.as_ref()?.as_f64()? * d.factor + d.offset;
    // twelve significant digits: 27.77777777777778 m/s reads as 100 km/h
    let shown: f64 = format!("{x:.11e}").parse().ok()?;
    Some(format!("{shown} {name}"))
}

fn parameter_info(
    md: &ModelDescription,
    v: &ScalarVariable,
    qualified: &str,
    sets: &[ssp::ParameterSet],
) -> ParameterInfo {
    ParameterInfo {
        name: v.name.clone(),
        kind: kind_name(v.kind).into(),
        unit: v.unit.clone(),
        display_unit: v.display_unit.clone(),
        accepted_units: crate::quantity::accepted_units(md, v)
            .into_iter()
            .map(String::from)
            .collect(),
        start: v.start.as_ref().map(|s| match v.kind {
            // an enumeration's start by item name
            Kind::Enumeration => v
                .declared_type
                .as_deref()
                .and_then(|t| md.enumeration_items(t))
                .and_then(|items| items.iter().find(|i| Some(i.value) == s.as_i32()))
                .map_or_else(|| s.to_string(), |i| i.name.clone()),
            _ => s.to_string(),
        }),
        display_start: display_start(md, v),
        min: v.min.as_ref().map(ToString::to_string),
        max: v.max.as_ref().map(ToString::to_string),
        items: v
            .declared_type
            .as_deref()
            .and_then(|t| md.enumeration_items(t))
            .map(|items| items.iter().map(|i| i.name.clone()).collect())
            .unwrap_or_default(),
        description: v.description().to_string(),
        set_values: sets
            .iter()
            .filter_map(|s| {
                let (_, value) = s.values.iter().find(|(q, _)| q == qualified)?;
                Some((s.name.clone(), value_text(value)))
            })
            .collect(),
    }
}

/// name, unit (its other accepted units in parentheses), start, range, description (with
/// the parameter sets' values).
fn parameter_row(p: &ParameterInfo) -> [String; 5] {
    let unit = match p.accepted_units.split_first() {
        Some((u, [])) => u.clone(),
        Some((u, others)) => format!("{u} ({})", others.join(", ")),
        None if !p.items.is_empty() => p.items.join("|"),
        None if p.kind == "Boolean" => "true|false".into(),
        None if p.kind == "String" => "text".into(),
        None => String::new(),
    };
    // a start with a display unit also in that unit: 27.77777777777778 (100 km/h)
    let start = match (&p.start, &p.display_start) {
        (Some(s), Some(d)) => format!("{s} ({d})"),
        (s, _) => s.clone().unwrap_or_default(),
    };
    let range = match (&p.min, &p.max) {
        (None, None) => String::new(),
        (min, max) => format!(
            "[{}, {}]",
            min.as_deref().unwrap_or("-inf"),
            max.as_deref().unwrap_or("inf")
        ),
    };
    let mut description = p.description.clone();
    if !p.set_values.is_empty() {
        let sets: Vec<String> = p
            .set_values
            .iter()
            .map(|(s, v)| format!("{s}: {v}"))
            .collect();
        description.push_str(&format!(" [{}]", sets.join(", ")));
    }
    [p.name.clone(), unit, start, range, description]
}
