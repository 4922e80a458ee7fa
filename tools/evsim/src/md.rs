//! Reads the parts of modelDescription.xml an importer needs: identity and the variables.

use quick_xml::events::Event;
use quick_xml::Reader;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Real,
    Integer,
    Boolean,
    String,
    Enumeration,
}

#[derive(Clone, Debug)]
pub struct ScalarVariable {
    pub name: String,
    pub value_reference: u32,
    pub causality: String,
    pub variability: String,
    pub kind: Kind,
    pub declared_type: Option<String>,
    pub unit: Option<String>,
    /// The unit the model suggests showing the value in (one of the unit's DisplayUnits).
    pub display_unit: Option<String>,
    pub start: Option<String>,
    /// The type element's `min` and `max` (inclusive, as FMI defines them).
    pub min: Option<String>,
    pub max: Option<String>,
    pub description: String,
}

#[derive(Clone, Debug)]
pub struct ModelDescription {
    pub model_name: String,
    pub guid: String,
    pub model_identifier: String,
    pub default_step: Option<f64>,
    pub variables: Vec<ScalarVariable>,
    /// Enumeration types: name -> item names in value order (values 1..).
    pub enumerations: Vec<(String, Vec<String>)>,
    /// UnitDefinitions: name -> the BaseUnit's attributes (exponents, factor, offset).
    pub units: Vec<(String, Vec<(String, String)>)>,
    /// DisplayUnits, in document order: each unit's other names for its values.
    pub display_units: Vec<DisplayUnit>,
}

/// A `<DisplayUnit>` of a `<Unit>`: value in it = factor * value in the unit + offset.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplayUnit {
    pub unit: String,
    pub name: String,
    pub factor: f64,
    pub offset: f64,
}

impl ModelDescription {
    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The value reference of `name`, or an error naming the FMU and the variable.
    pub fn vr(&self, name: &str) -> Result<u32, String> {
        self.variable(name)
            .map(|v| v.value_reference)
            .ok_or_else(|| format!("{} has no variable '{name}'", self.model_identifier))
    }

    pub fn enumeration_items(&self, type_name: &str) -> Option<&[String]> {
        self.enumerations
            .iter()
            .find(|(n, _)| n == type_name)
            .map(|(_, items)| items.as_slice())
    }
}

fn attrs(e: &quick_xml::events::BytesStart) -> Result<Vec<(String, String)>, String> {
    e.attributes()
        .map(|a| {
            let a = a.map_err(|e| e.to_string())?;
            let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
            let value = a.unescape_value().map_err(|e| e.to_string())?.into_owned();
            Ok((key, value))
        })
        .collect()
}

fn get(attrs: &[(String, String)], key: &str) -> Option<String> {
    attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone())
}

pub fn parse(xml: &str) -> Result<ModelDescription, String> {
    let mut reader = Reader::from_str(xml);
    let mut md = ModelDescription {
        model_name: String::new(),
        guid: String::new(),
        model_identifier: String::new(),
        default_step: None,
        variables: Vec::new(),
        enumerations: Vec::new(),
        units: Vec::new(),
        display_units: Vec::new(),
    };
    let mut current: Option<ScalarVariable> = None;
    let mut current_enum: Option<(String, Vec<String>)> = None;
    loop {
        let event = reader
            .read_event()
            .map_err(|e| format!("modelDescription.xml: {e}"))?;
        let (e, is_empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(end) => {
                match end.name().as_ref() {
                    b"ScalarVariable" => md.variables.extend(current.take()),
                    b"SimpleType" => md.enumerations.extend(current_enum.take()),
                    _ => {}
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let a = attrs(e)?;
        match e.name().as_ref() {
            b"fmiModelDescription" => {
                md.model_name = get(&a, "modelName").unwrap_or_default();
                md.guid = get(&a, "guid").unwrap_or_default();
            }
            b"CoSimulation" => md.model_identifier = get(&a, "modelIdentifier").unwrap_or_default(),
            b"DefaultExperiment" => {
                md.default_step = get(&a, "stepSize").and_then(|s| s.parse().ok())
            }
            // Unit directly under UnitDefinitions (DisplayUnit is another element).
            b"Unit" if current.is_none() => md
                .units
                .push((get(&a, "name").unwrap_or_default(), Vec::new())),
            b"DisplayUnit" => {
                let number = |key: &str, default: f64| match get(&a, key) {
                    None => Ok(default),
                    Some(t) => t.trim().parse::<f64>().map_err(|_| {
                        format!(
                            "DisplayUnit {:?}: {key} {t:?} is not a number",
                            get(&a, "name")
                        )
                    }),
                };
                if let Some((unit, _)) = md.units.last() {
                    md.display_units.push(DisplayUnit {
                        unit: unit.clone(),
                        name: get(&a, "name").unwrap_or_default(),
                        factor: number("factor", 1.0)?,
                        offset: number("offset", 0.0)?,
                    });
                }
            }
            b"BaseUnit" => {
                if let Some((_, base)) = md.units.last_mut() {
                    *base = a.clone();
                }
            }
            b"SimpleType" => current_enum = Some((get(&a, "name").unwrap_or_default(), Vec::new())),
            b"Item" => {
                if let Some((_, items)) = current_enum.as_mut() {
                    items.push(get(&a, "name").unwrap_or_default());
                }
            }
            b"ScalarVariable" => {
                let vr = get(&a, "valueReference")
                    .and_then(|v| v.parse().ok())
                    .ok_or_else(|| {
                        format!("variable {:?} has no valid valueReference", get(&a, "name"))
                    })?;
                let sv = ScalarVariable {
                    name: get(&a, "name").unwrap_or_default(),
                    value_reference: vr,
                    causality: get(&a, "causality").unwrap_or_else(|| "local".into()),
                    variability: get(&a, "variability").unwrap_or_else(|| "continuous".into()),
                    kind: Kind::Real,
                    declared_type: None,
                    unit: None,
                    display_unit: None,
                    start: None,
                    min: None,
                    max: None,
                    description: get(&a, "description").unwrap_or_default(),
                };
                if is_empty {
                    md.variables.push(sv);
                } else {
                    current = Some(sv);
                }
            }
            name @ (b"Real" | b"Integer" | b"Boolean" | b"String" | b"Enumeration") => {
                if let Some(sv) = current.as_mut() {
                    sv.kind = match name {
                        b"Real" => Kind::Real,
                        b"Integer" => Kind::Integer,
                        b"Boolean" => Kind::Boolean,
                        b"String" => Kind::String,
                        _ => Kind::Enumeration,
                    };
                    sv.unit = get(&a, "unit");
                    sv.display_unit = get(&a, "displayUnit");
                    sv.start = get(&a, "start");
                    sv.min = get(&a, "min");
                    sv.max = get(&a, "max");
                    sv.declared_type = get(&a, "declaredType");
                }
            }
            _ => {}
        }
    }
    if md.guid.is_empty() || md.model_identifier.is_empty() {
        return Err("modelDescription.xml lacks a guid or a CoSimulation modelIdentifier".into());
    }
    Ok(md)
}
