//! modelDescription.xml from the variable table: the table becomes the typed schema value
//! (fmi-schema), which writes it, in the XSD's element order.

use crate::logging::CATEGORIES;
use crate::model::Model;
use crate::units;
use crate::variables::{value_reference, Access, Causality, Variable};
use fmi_schema as schema;
use fmi_schema::Value;

/// The units the FMU's Real variables use, in first-use order.
fn used_units<M>(vars: &[Variable<M>]) -> Result<Vec<&'static units::UnitDefinition>, String> {
    let mut used: Vec<&'static units::UnitDefinition> = Vec::new();
    for v in vars {
        if let Access::Real {
            unit, display_unit, ..
        } = &v.access
        {
            let def = units::find(unit)
                .ok_or_else(|| format!("{}: unit '{unit}' has no definition", v.name))?;
            if let Some(d) = display_unit {
                if !def.display.iter().any(|du| du.name == *d) {
                    return Err(format!(
                        "{}: display unit '{d}' is not defined for unit '{unit}'",
                        v.name
                    ));
                }
            }
            if !used.iter().any(|u| u.name == def.name) {
                used.push(def);
            }
        }
    }
    Ok(used)
}

/// The description of model `M` as the typed schema: what [`model_description`] writes.
pub fn schema<M: Model>() -> Result<schema::ModelDescription, String> {
    let info = &M::INFO;
    let vars = M::variables();
    let start = M::new();
    check_table(vars)?;
    let unit_definitions = used_units(vars)?
        .into_iter()
        .map(|u| schema::Unit {
            name: u.name.into(),
            base_unit: Some(schema::BaseUnit {
                kg: u.base.kg,
                m: u.base.m,
                s: u.base.s,
                a: u.base.a,
                k: u.base.k,
                mol: u.base.mol,
                rad: u.base.rad,
                ..schema::BaseUnit::default()
            }),
            display_units: u
                .display
                .iter()
                .map(|d| schema::DisplayUnit {
                    name: d.name.into(),
                    factor: d.factor,
                    offset: d.offset,
                })
                .collect(),
        })
        .collect();
    let mut type_definitions: Vec<schema::SimpleType> = Vec::new();
    for v in vars {
        if let Access::Enumeration {
            type_name, items, ..
        } = &v.access
        {
            if type_definitions.iter().any(|t| t.name == *type_name) {
                continue;
            }
            type_definitions.push(schema::SimpleType {
                name: (*type_name).into(),
                description: None,
                kind: schema::SimpleTypeKind::Enumeration {
                    quantity: None,
                    items: items
                        .iter()
                        .zip(1..)
                        .map(|((name, description), value)| schema::Item {
                            name: (*name).into(),
                            value,
                            description: Some((*description).into()),
                        })
                        .collect(),
                },
            });
        }
    }
    let variables = vars
        .iter()
        .enumerate()
        .map(|(i, v)| scalar_variable(v, i, &start))
        .collect();
    Ok(schema::ModelDescription {
        fmi_version: "2.0".into(),
        model_name: info.name.into(),
        guid: info.guid.into(),
        description: Some(info.description.into()),
        author: Some("evsim".into()),
        version: Some(info.version.into()),
        copyright: None,
        license: None,
        generation_tool: Some(concat!("evsim fmi-export ", env!("CARGO_PKG_VERSION")).into()),
        generation_date_and_time: None,
        variable_naming_convention: Some(schema::NamingConvention::Structured),
        number_of_event_indicators: Some(0),
        model_exchange: None,
        co_simulation: Some(schema::CoSimulation {
            model_identifier: info.identifier.into(),
            can_handle_variable_communication_step_size: true,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            ..schema::CoSimulation::default()
        }),
        unit_definitions,
        type_definitions,
        log_categories: CATEGORIES
            .iter()
            .map(|(_, name, description)| schema::LogCategory {
                name: (*name).into(),
                description: Some((*description).into()),
            })
            .collect(),
        default_experiment: Some(schema::DefaultExperiment {
            start_time: Some(0.0),
            stop_time: Some(info.default_stop),
            tolerance: None,
            step_size: Some(info.default_step),
        }),
        variables,
        model_structure: model_structure(vars),
    })
}

/// modelDescription.xml of model `M`.
pub fn model_description<M: Model>() -> Result<String, String> {
    Ok(schema::write(&schema::<M>()?))
}

fn scalar_variable<M>(v: &Variable<M>, i: usize, start: &M) -> schema::ScalarVariable {
    let mut sv = schema::ScalarVariable::new(v.name, value_reference(i), v.kind());
    sv.description = Some(v.description.into());
    sv.causality = v.causality;
    sv.variability = v.variability;
    sv.initial = v.initial();
    match &v.access {
        Access::Real {
            unit,
            display_unit,
            min,
            max,
            ..
        } => {
            sv.unit = Some((*unit).into());
            sv.display_unit = display_unit.map(Into::into);
            // FMI's bounds are inclusive: an exclusive one is written as the same number.
            sv.min = min.value().map(Value::Real);
            sv.max = max.value().map(Value::Real);
        }
        Access::Integer { min, max, .. } => {
            sv.min = min.map(Value::Integer);
            sv.max = max.map(Value::Integer);
        }
        Access::Enumeration { type_name, .. } => sv.declared_type = Some((*type_name).into()),
        Access::Boolean { .. } | Access::String { .. } => {}
    }
    if v.has_start() {
        sv.start = Some(v.value(start));
    }
    sv
}

/// Every Unknown carries its dependencies: a missing attribute would mean "depends on every
/// known", and masters would see algebraic loops that are not there.
fn model_structure<M>(vars: &[Variable<M>]) -> schema::ModelStructure {
    let unknown = |i: usize, names: &[&str]| {
        let mut deps: Vec<u32> = names
            .iter()
            .filter_map(|n| vars.iter().position(|v| v.name == *n).map(|k| k as u32 + 1))
            .collect();
        // FMI 2.0: the indices in ascending order.
        deps.sort_unstable();
        schema::Unknown {
            index: i as u32 + 1,
            dependencies_kind: (!deps.is_empty())
                .then(|| vec![schema::DependencyKind::Dependent; deps.len()]),
            dependencies: Some(deps),
        }
    };
    let unknowns = |pick: fn(Causality) -> bool, deps: fn(&Variable<M>) -> &[&str]| {
        vars.iter()
            .enumerate()
            .filter(|(_, v)| pick(v.causality))
            .map(|(i, v)| unknown(i, deps(v)))
            .collect()
    };
    schema::ModelStructure {
        outputs: unknowns(|c| c == Causality::Output, |v| v.depends_on),
        derivatives: Vec::new(),
        initial_unknowns: unknowns(
            |c| matches!(c, Causality::Output | Causality::CalculatedParameter),
            |v| v.initial_depends_on,
        ),
    }
}

/// The table's own consistency: unique names, dependencies naming inputs, start values in range.
pub fn check_table<M: Model>(vars: &[Variable<M>]) -> Result<(), String> {
    let start = M::new();
    for (i, v) in vars.iter().enumerate() {
        if vars[..i].iter().any(|o| o.name == v.name) {
            return Err(format!("variable '{}' is declared twice", v.name));
        }
        for dep in v.depends_on {
            match vars.iter().find(|o| o.name == *dep) {
                Some(o) if o.causality == Causality::Input => {}
                _ => {
                    return Err(format!(
                        "output '{}' depends on '{dep}', which is not an input",
                        v.name
                    ))
                }
            }
        }
        let initial_unknown = matches!(
            v.causality,
            Causality::Output | Causality::CalculatedParameter
        );
        if !initial_unknown && !v.initial_depends_on.is_empty() {
            return Err(format!(
                "'{}' is no output or calculated parameter and cannot have initial dependencies",
                v.name
            ));
        }
        for dep in v.initial_depends_on {
            match vars.iter().find(|o| o.name == *dep) {
                Some(o) if matches!(o.causality, Causality::Input | Causality::Parameter) => {}
                _ => {
                    return Err(format!(
                        "'{}' depends initially on '{dep}', which is not an input or a parameter",
                        v.name
                    ))
                }
            }
        }
        if v.is_settable() {
            v.check_range(&start)
                .map_err(|e| format!("start value: {e}"))?;
            if matches!(v.access, Access::Real { set: None, .. }) {
                return Err(format!("'{}' is settable but has no setter", v.name));
            }
        }
    }
    Ok(())
}

/// For each FMU crate's tests: the committed modelDescription/<id>.xml (the human-readable
/// contract) must equal what the declarations generate. With UPDATE_MODEL_DESCRIPTIONS set,
/// the file is rewritten first.
pub fn check_committed_model_description<M: Model>(workspace_root: &str) -> Result<(), String> {
    let xml = model_description::<M>()?;
    let path = format!(
        "{workspace_root}/modelDescription/{}.xml",
        M::INFO.identifier
    );
    if std::env::var_os("UPDATE_MODEL_DESCRIPTIONS").is_some() {
        std::fs::write(&path, &xml).map_err(|e| format!("{path}: {e}"))?;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed == xml {
        Ok(())
    } else {
        Err(format!(
            "{path} differs from the variable declarations; regenerate it with UPDATE_MODEL_DESCRIPTIONS=1 cargo test"
        ))
    }
}
