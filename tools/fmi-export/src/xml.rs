//! modelDescription.xml, written with quick-xml from the variable table, in the XSD's element
//! order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, DefaultExperiment,
//! ModelVariables, ModelStructure.

use crate::instance::CATEGORIES;
use crate::model::Model;
use crate::units;
use crate::variables::{value_reference, Access, Causality, Variable};
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;
use std::io::Cursor;

/// A number as FMI tools read it back bit for bit: the shortest round-trip form, in
/// exponent notation where the plain one would be long.
pub fn format_real(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-4..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

type W = Writer<Cursor<Vec<u8>>>;

fn empty(w: &mut W, name: &str, attrs: &[(&str, String)]) -> Result<(), String> {
    let mut e = BytesStart::new(name);
    for (k, v) in attrs {
        e.push_attribute((*k, v.as_str()));
    }
    w.write_event(Event::Empty(e)).map_err(|e| e.to_string())
}

fn open(w: &mut W, name: &str, attrs: &[(&str, String)]) -> Result<(), String> {
    let mut e = BytesStart::new(name);
    for (k, v) in attrs {
        e.push_attribute((*k, v.as_str()));
    }
    w.write_event(Event::Start(e)).map_err(|e| e.to_string())
}

fn close(w: &mut W, name: &str) -> Result<(), String> {
    w.write_event(Event::End(BytesEnd::new(name)))
        .map_err(|e| e.to_string())
}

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

/// The start value of a settable variable, as written in the XML.
pub fn start_value<M>(var: &Variable<M>, model: &M) -> String {
    match &var.access {
        Access::Real { get, .. } => format_real(get(model)),
        Access::Integer { get, .. } | Access::Enumeration { get, .. } => get(model).to_string(),
        Access::Boolean { get, .. } => get(model).to_string(),
        Access::String { get, .. } => get(model).to_string(),
    }
}

pub fn model_description<M: Model>() -> Result<String, String> {
    let info = &M::INFO;
    let vars = M::variables();
    let start = M::new();
    check_table(vars)?;
    let mut w = Writer::new_with_indent(Cursor::new(Vec::new()), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
        .map_err(|e| e.to_string())?;
    open(
        &mut w,
        "fmiModelDescription",
        &[
            ("fmiVersion", "2.0".into()),
            ("modelName", info.name.into()),
            ("guid", info.guid.into()),
            ("description", info.description.into()),
            ("author", "evsim".into()),
            ("version", info.version.into()),
            (
                "generationTool",
                concat!("evsim fmi-export ", env!("CARGO_PKG_VERSION")).into(),
            ),
            ("variableNamingConvention", "structured".into()),
            ("numberOfEventIndicators", "0".into()),
        ],
    )?;
    empty(
        &mut w,
        "CoSimulation",
        &[
            ("modelIdentifier", info.identifier.into()),
            ("needsExecutionTool", "false".into()),
            ("canHandleVariableCommunicationStepSize", "true".into()),
            ("canInterpolateInputs", "false".into()),
            ("maxOutputDerivativeOrder", "0".into()),
            ("canRunAsynchronuously", "false".into()),
            ("canBeInstantiatedOnlyOncePerProcess", "false".into()),
            ("canNotUseMemoryManagementFunctions", "true".into()),
            ("canGetAndSetFMUstate", "true".into()),
            ("canSerializeFMUstate", "true".into()),
            ("providesDirectionalDerivative", "false".into()),
        ],
    )?;

    open(&mut w, "UnitDefinitions", &[])?;
    for u in used_units(vars)? {
        open(&mut w, "Unit", &[("name", u.name.into())])?;
        let b = u.base;
        let attrs: Vec<(&str, String)> = [
            ("kg", b.kg),
            ("m", b.m),
            ("s", b.s),
            ("A", b.a),
            ("rad", b.rad),
        ]
        .into_iter()
        .filter(|(_, e)| *e != 0)
        .map(|(k, e)| (k, e.to_string()))
        .collect();
        empty(&mut w, "BaseUnit", &attrs)?;
        for d in u.display {
            empty(
                &mut w,
                "DisplayUnit",
                &[("name", d.name.into()), ("factor", format_real(d.factor))],
            )?;
        }
        close(&mut w, "Unit")?;
    }
    close(&mut w, "UnitDefinitions")?;

    let enums: Vec<&Variable<M>> = vars
        .iter()
        .filter(|v| matches!(v.access, Access::Enumeration { .. }))
        .collect();
    if !enums.is_empty() {
        open(&mut w, "TypeDefinitions", &[])?;
        let mut written: Vec<&str> = Vec::new();
        for v in enums {
            if let Access::Enumeration {
                type_name, items, ..
            } = &v.access
            {
                if written.contains(type_name) {
                    continue;
                }
                written.push(type_name);
                open(&mut w, "SimpleType", &[("name", (*type_name).into())])?;
                open(&mut w, "Enumeration", &[])?;
                for (k, (name, description)) in items.iter().enumerate() {
                    empty(
                        &mut w,
                        "Item",
                        &[
                            ("name", (*name).into()),
                            ("value", (k + 1).to_string()),
                            ("description", (*description).into()),
                        ],
                    )?;
                }
                close(&mut w, "Enumeration")?;
                close(&mut w, "SimpleType")?;
            }
        }
        close(&mut w, "TypeDefinitions")?;
    }

    open(&mut w, "LogCategories", &[])?;
    for (_, name, description) in CATEGORIES {
        empty(
            &mut w,
            "Category",
            &[
                ("name", (*name).into()),
                ("description", (*description).into()),
            ],
        )?;
    }
    close(&mut w, "LogCategories")?;

    empty(
        &mut w,
        "DefaultExperiment",
        &[
            ("startTime", "0".into()),
            ("stopTime", format_real(info.default_stop)),
            ("stepSize", format_real(info.default_step)),
        ],
    )?;

    open(&mut w, "ModelVariables", &[])?;
    for (i, v) in vars.iter().enumerate() {
        let mut attrs = vec![
            ("name", v.name.to_string()),
            ("valueReference", value_reference(i).to_string()),
            ("description", v.description.to_string()),
            ("causality", v.causality.as_str().to_string()),
            ("variability", v.variability.as_str().to_string()),
        ];
        if let Some(initial) = v.initial() {
            attrs.push(("initial", initial.to_string()));
        }
        open(&mut w, "ScalarVariable", &attrs)?;
        let mut type_attrs: Vec<(&str, String)> = Vec::new();
        let element = match &v.access {
            Access::Real {
                unit,
                display_unit,
                min,
                max,
                ..
            } => {
                type_attrs.push(("unit", (*unit).into()));
                if let Some(d) = display_unit {
                    type_attrs.push(("displayUnit", (*d).into()));
                }
                if let Some(lo) = min.value() {
                    type_attrs.push(("min", format_real(lo)));
                }
                if let Some(hi) = max.value() {
                    type_attrs.push(("max", format_real(hi)));
                }
                "Real"
            }
            Access::Integer { min, max, .. } => {
                if let Some(lo) = min {
                    type_attrs.push(("min", lo.to_string()));
                }
                if let Some(hi) = max {
                    type_attrs.push(("max", hi.to_string()));
                }
                "Integer"
            }
            Access::Enumeration { type_name, .. } => {
                type_attrs.push(("declaredType", (*type_name).into()));
                "Enumeration"
            }
            Access::Boolean { .. } => "Boolean",
            Access::String { .. } => "String",
        };
        if v.has_start() {
            type_attrs.push(("start", start_value(v, &start)));
        }
        empty(&mut w, element, &type_attrs)?;
        close(&mut w, "ScalarVariable")?;
    }
    close(&mut w, "ModelVariables")?;

    open(&mut w, "ModelStructure", &[])?;
    // Every Unknown carries its dependencies: a missing attribute would mean "depends on
    // every known", and masters would see algebraic loops that are not there.
    let unknown = |w: &mut W, i: usize, names: &[&str]| -> Result<(), String> {
        let mut deps: Vec<usize> = names
            .iter()
            .filter_map(|n| vars.iter().position(|v| v.name == *n).map(|k| k + 1))
            .collect();
        // FMI 2.0: the indices in ascending order.
        deps.sort_unstable();
        let mut attrs = vec![
            ("index", (i + 1).to_string()),
            (
                "dependencies",
                deps.iter()
                    .map(|k| k.to_string())
                    .collect::<Vec<_>>()
                    .join(" "),
            ),
        ];
        if !deps.is_empty() {
            attrs.push(("dependenciesKind", vec!["dependent"; deps.len()].join(" ")));
        }
        empty(w, "Unknown", &attrs)
    };
    let outputs: Vec<(usize, &Variable<M>)> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .collect();
    if !outputs.is_empty() {
        open(&mut w, "Outputs", &[])?;
        for (i, v) in &outputs {
            unknown(&mut w, *i, v.depends_on)?;
        }
        close(&mut w, "Outputs")?;
    }
    let initial_unknowns: Vec<(usize, &Variable<M>)> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| {
            matches!(
                v.causality,
                Causality::Output | Causality::CalculatedParameter
            )
        })
        .collect();
    if !initial_unknowns.is_empty() {
        open(&mut w, "InitialUnknowns", &[])?;
        for (i, v) in &initial_unknowns {
            unknown(&mut w, *i, v.initial_depends_on)?;
        }
        close(&mut w, "InitialUnknowns")?;
    }
    close(&mut w, "ModelStructure")?;
    close(&mut w, "fmiModelDescription")?;
    let mut xml = String::from_utf8(w.into_inner().into_inner()).map_err(|e| e.to_string())?;
    xml.push('\n');
    Ok(xml)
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
            match &v.access {
                Access::Real {
                    get,
                    min,
                    max,
                    unit,
                    set,
                    ..
                } => {
                    crate::variables::check_real_range(v.name, get(&start), *min, *max, unit)
                        .map_err(|e| format!("start value: {e}"))?;
                    if set.is_none() {
                        return Err(format!("'{}' is settable but has no setter", v.name));
                    }
                }
                Access::Integer { get, min, max, .. } => {
                    crate::variables::check_integer_range(v.name, get(&start), *min, *max)
                        .map_err(|e| format!("start value: {e}"))?;
                }
                _ => {}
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
