//! Reading: quick-xml events into a small element tree, then the tree into the typed schema,
//! refusing with the line, element and attribute at fault. Elements the schema does not
//! model (Annotations, VendorAnnotations, tool-specific ones) are skipped.

use crate::error::{Error, ErrorKind};
use crate::model::*;
use crate::types::{Kind, Value};
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;
use std::str::FromStr;

/// One element of the document with its attributes (unescaped) and child elements.
struct Node {
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<Node>,
    line: usize,
}

fn line_at(text: &str, pos: usize) -> usize {
    text.as_bytes()[..pos.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Counts lines as the reader moves forward, so that finding an element's line costs only
/// the text since the previous element (counting from the start each time was quadratic:
/// nine tenths of a modelDescription's parse).
struct LineCounter {
    pos: usize,
    line: usize,
}

impl LineCounter {
    fn at(&mut self, text: &str, pos: usize) -> usize {
        let pos = pos.min(text.len());
        if pos < self.pos {
            return line_at(text, pos);
        }
        self.line += text.as_bytes()[self.pos..pos]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        self.pos = pos;
        self.line
    }
}

fn node(e: &BytesStart, line: usize) -> Result<Node, Error> {
    let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
    let syntax = |m: String| Error {
        line,
        element: name.clone(),
        kind: ErrorKind::Syntax(m),
    };
    let mut attrs = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|e| syntax(e.to_string()))?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a.unescape_value().map_err(|e| syntax(e.to_string()))?;
        attrs.push((key, value.into_owned()));
    }
    Ok(Node {
        name,
        attrs,
        children: Vec::new(),
        line,
    })
}

/// The document's root element.
fn tree(text: &str) -> Result<Node, Error> {
    let mut reader = Reader::from_str(text);
    let mut stack: Vec<Node> = Vec::new();
    let mut lines = LineCounter { pos: 0, line: 1 };
    let syntax = |reader: &Reader<&[u8]>, m: String| Error {
        line: line_at(text, reader.error_position() as usize),
        element: String::new(),
        kind: ErrorKind::Syntax(m),
    };
    loop {
        let pos = reader.buffer_position() as usize;
        let event = reader
            .read_event()
            .map_err(|e| syntax(&reader, e.to_string()))?;
        match event {
            Event::Start(e) => stack.push(node(&e, lines.at(text, pos))?),
            Event::Empty(e) => {
                let n = node(&e, lines.at(text, pos))?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(n),
                    None => return Ok(n),
                }
            }
            Event::End(_) => {
                let n = stack.pop().expect("quick-xml matches end tags");
                match stack.last_mut() {
                    Some(parent) => parent.children.push(n),
                    None => return Ok(n),
                }
            }
            Event::Eof => {
                return Err(Error {
                    line: line_at(text, text.len()),
                    element: stack.last().map(|n| n.name.clone()).unwrap_or_default(),
                    kind: ErrorKind::Syntax(match stack.last() {
                        Some(n) => format!("the document ends inside <{}>", n.name),
                        None => "no root element".into(),
                    }),
                });
            }
            _ => {}
        }
    }
}

impl Node {
    /// How errors name this element: a ScalarVariable, Unit, Item or SimpleType by its name.
    fn label(&self) -> String {
        match self.raw("name") {
            Some(n) if self.name != "fmiModelDescription" => format!("{} '{n}'", self.name),
            _ => self.name.clone(),
        }
    }

    fn error(&self, kind: ErrorKind) -> Error {
        Error {
            line: self.line,
            element: self.label(),
            kind,
        }
    }

    fn raw(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    fn opt_string(&self, name: &str) -> Option<String> {
        self.raw(name).map(str::to_string)
    }

    fn string(&self, name: &'static str) -> Result<String, Error> {
        self.opt_string(name)
            .ok_or_else(|| self.error(ErrorKind::MissingAttribute { name }))
    }

    fn invalid(&self, name: &'static str, value: &str, reason: String) -> Error {
        self.error(ErrorKind::InvalidAttribute {
            name,
            value: value.to_string(),
            reason,
        })
    }

    /// An attribute parsed by `FromStr`, `what` saying what it should be.
    fn opt<T: FromStr>(&self, name: &'static str, what: &str) -> Result<Option<T>, Error>
    where
        T::Err: std::fmt::Display,
    {
        match self.raw(name) {
            None => Ok(None),
            Some(v) => v
                .trim()
                .parse()
                .map(Some)
                .map_err(|e| self.invalid(name, v, format!("not {what} ({e})"))),
        }
    }

    fn req<T: FromStr>(&self, name: &'static str, what: &str) -> Result<T, Error>
    where
        T::Err: std::fmt::Display,
    {
        self.opt(name, what)?
            .ok_or_else(|| self.error(ErrorKind::MissingAttribute { name }))
    }

    /// An xs:boolean attribute (true/false/1/0).
    fn opt_bool(&self, name: &'static str) -> Result<Option<bool>, Error> {
        match self.raw(name) {
            None => Ok(None),
            Some(v) => match Value::parse(Kind::Boolean, v) {
                Ok(Value::Boolean(b)) => Ok(Some(b)),
                _ => Err(self.invalid(name, v, "not a boolean (true or false)".into())),
            },
        }
    }

    fn flag(&self, name: &'static str) -> Result<bool, Error> {
        Ok(self.opt_bool(name)?.unwrap_or(false))
    }

    fn value(&self, name: &'static str, kind: Kind) -> Result<Option<Value>, Error> {
        match self.raw(name) {
            None => Ok(None),
            Some(v) => Value::parse(kind, v)
                .map(Some)
                .map_err(|e| self.invalid(name, v, e)),
        }
    }

    fn children(&self, name: &'static str) -> impl Iterator<Item = &Node> {
        self.children.iter().filter(move |c| c.name == name)
    }

    /// The child `name` that may appear at most once.
    fn child(&self, name: &'static str) -> Result<Option<&Node>, Error> {
        let mut found = self.children(name);
        let first = found.next();
        match found.next() {
            Some(second) => Err(second.error(ErrorKind::DuplicateElement {
                name: name.to_string(),
            })),
            None => Ok(first),
        }
    }
}

const REAL: &str = "a real number";
const UINT: &str = "an unsigned integer";
const INT: &str = "an integer";

/// Reads a modelDescription.xml (FMI 2.0).
pub fn parse(text: &str) -> Result<ModelDescription, Error> {
    let root = tree(text)?;
    if root.name != "fmiModelDescription" {
        return Err(root.error(ErrorKind::NotAModelDescription {
            root: root.name.clone(),
        }));
    }
    let fmi_version = root.string("fmiVersion")?;
    if fmi_version.trim() != "2.0" {
        return Err(root.error(ErrorKind::UnsupportedVersion {
            version: fmi_version,
        }));
    }
    let variables = root
        .child("ModelVariables")?
        .ok_or_else(|| {
            root.error(ErrorKind::MissingElement {
                name: "ModelVariables",
            })
        })?
        .children("ScalarVariable")
        .map(scalar_variable)
        .collect::<Result<Vec<_>, _>>()?;
    Ok(ModelDescription {
        fmi_version,
        model_name: root.string("modelName")?,
        guid: root.string("guid")?,
        description: root.opt_string("description"),
        author: root.opt_string("author"),
        version: root.opt_string("version"),
        copyright: root.opt_string("copyright"),
        license: root.opt_string("license"),
        generation_tool: root.opt_string("generationTool"),
        generation_date_and_time: root.opt_string("generationDateAndTime"),
        variable_naming_convention: root.opt("variableNamingConvention", "a naming convention")?,
        number_of_event_indicators: root.opt("numberOfEventIndicators", UINT)?,
        model_exchange: root
            .child("ModelExchange")?
            .map(|me| me.string("modelIdentifier"))
            .transpose()?,
        co_simulation: root.child("CoSimulation")?.map(co_simulation).transpose()?,
        unit_definitions: match root.child("UnitDefinitions")? {
            Some(u) => u.children("Unit").map(unit).collect::<Result<_, _>>()?,
            None => Vec::new(),
        },
        type_definitions: match root.child("TypeDefinitions")? {
            Some(t) => t
                .children("SimpleType")
                .map(simple_type)
                .collect::<Result<_, _>>()?,
            None => Vec::new(),
        },
        log_categories: match root.child("LogCategories")? {
            Some(l) => l
                .children("Category")
                .map(|c| {
                    Ok(LogCategory {
                        name: c.string("name")?,
                        description: c.opt_string("description"),
                    })
                })
                .collect::<Result<_, Error>>()?,
            None => Vec::new(),
        },
        default_experiment: root
            .child("DefaultExperiment")?
            .map(|d| {
                Ok::<_, Error>(DefaultExperiment {
                    start_time: d.opt("startTime", REAL)?,
                    stop_time: d.opt("stopTime", REAL)?,
                    tolerance: d.opt("tolerance", REAL)?,
                    step_size: d.opt("stepSize", REAL)?,
                })
            })
            .transpose()?,
        model_structure: match root.child("ModelStructure")? {
            Some(s) => model_structure(s, variables.len())?,
            None => ModelStructure::default(),
        },
        variables,
    })
}

fn co_simulation(n: &Node) -> Result<CoSimulation, Error> {
    Ok(CoSimulation {
        model_identifier: n.string("modelIdentifier")?,
        needs_execution_tool: n.flag("needsExecutionTool")?,
        can_handle_variable_communication_step_size: n
            .flag("canHandleVariableCommunicationStepSize")?,
        can_interpolate_inputs: n.flag("canInterpolateInputs")?,
        max_output_derivative_order: n.opt("maxOutputDerivativeOrder", UINT)?.unwrap_or(0),
        can_run_asynchronuously: n.flag("canRunAsynchronuously")?,
        can_be_instantiated_only_once_per_process: n.flag("canBeInstantiatedOnlyOncePerProcess")?,
        can_not_use_memory_management_functions: n.flag("canNotUseMemoryManagementFunctions")?,
        can_get_and_set_fmu_state: n.flag("canGetAndSetFMUstate")?,
        can_serialize_fmu_state: n.flag("canSerializeFMUstate")?,
        provides_directional_derivative: n.flag("providesDirectionalDerivative")?,
    })
}

fn unit(n: &Node) -> Result<Unit, Error> {
    let base_unit = n
        .child("BaseUnit")?
        .map(|b| {
            let exp = |name| Ok::<_, Error>(b.opt(name, INT)?.unwrap_or(0));
            Ok::<_, Error>(BaseUnit {
                kg: exp("kg")?,
                m: exp("m")?,
                s: exp("s")?,
                a: exp("A")?,
                k: exp("K")?,
                mol: exp("mol")?,
                cd: exp("cd")?,
                rad: exp("rad")?,
                factor: b.opt("factor", REAL)?.unwrap_or(1.0),
                offset: b.opt("offset", REAL)?.unwrap_or(0.0),
            })
        })
        .transpose()?;
    let display_units = n
        .children("DisplayUnit")
        .map(|d| {
            Ok(DisplayUnit {
                name: d.string("name")?,
                factor: d.opt("factor", REAL)?.unwrap_or(1.0),
                offset: d.opt("offset", REAL)?.unwrap_or(0.0),
            })
        })
        .collect::<Result<_, Error>>()?;
    Ok(Unit {
        name: n.string("name")?,
        base_unit,
        display_units,
    })
}

/// The one type element of a SimpleType or ScalarVariable.
fn type_element(n: &Node) -> Result<(&Node, Kind), Error> {
    let mut found = n
        .children
        .iter()
        .filter_map(|c| c.name.parse::<Kind>().ok().map(|k| (c, k)));
    let first = found
        .next()
        .ok_or_else(|| n.error(ErrorKind::MissingTypeElement))?;
    if let Some((second, _)) = found.next() {
        return Err(n.error(ErrorKind::DuplicateElement {
            name: second.name.clone(),
        }));
    }
    Ok(first)
}

fn simple_type(n: &Node) -> Result<SimpleType, Error> {
    let (t, kind) = type_element(n)?;
    let kind = match kind {
        Kind::Real => SimpleTypeKind::Real {
            quantity: t.opt_string("quantity"),
            unit: t.opt_string("unit"),
            display_unit: t.opt_string("displayUnit"),
            min: t.opt("min", REAL)?,
            max: t.opt("max", REAL)?,
        },
        Kind::Integer => SimpleTypeKind::Integer {
            quantity: t.opt_string("quantity"),
            min: t.opt("min", INT)?,
            max: t.opt("max", INT)?,
        },
        Kind::Boolean => SimpleTypeKind::Boolean,
        Kind::String => SimpleTypeKind::String,
        Kind::Enumeration => SimpleTypeKind::Enumeration {
            quantity: t.opt_string("quantity"),
            items: t
                .children("Item")
                .map(|i| {
                    Ok(Item {
                        name: i.string("name")?,
                        value: i.req("value", INT)?,
                        description: i.opt_string("description"),
                    })
                })
                .collect::<Result<_, Error>>()?,
        },
    };
    Ok(SimpleType {
        name: n.string("name")?,
        description: n.opt_string("description"),
        kind,
    })
}

fn scalar_variable(n: &Node) -> Result<ScalarVariable, Error> {
    let (t, kind) = type_element(n)?;
    let bound_kind = match kind {
        Kind::Boolean | Kind::String => None,
        k => Some(k),
    };
    let bound = |name| match bound_kind {
        Some(k) => t.value(name, k),
        None => Ok(None),
    };
    let v = ScalarVariable {
        name: n.string("name")?,
        value_reference: n.req("valueReference", UINT)?,
        description: n.opt_string("description"),
        causality: n
            .opt("causality", "a causality")?
            .unwrap_or(crate::Causality::Local),
        variability: n
            .opt("variability", "a variability")?
            .unwrap_or(crate::Variability::Continuous),
        initial: n.opt("initial", "an initial")?,
        can_handle_multiple_set_per_time_instant: n
            .opt_bool("canHandleMultipleSetPerTimeInstant")?,
        kind,
        declared_type: t.opt_string("declaredType"),
        quantity: t.opt_string("quantity"),
        unit: t.opt_string("unit"),
        display_unit: t.opt_string("displayUnit"),
        relative_quantity: t.opt_bool("relativeQuantity")?,
        min: bound("min")?,
        max: bound("max")?,
        nominal: t.opt("nominal", REAL)?,
        unbounded: t.opt_bool("unbounded")?,
        start: t.value("start", kind)?,
        derivative: t.opt("derivative", UINT)?,
        reinit: t.opt_bool("reinit")?,
    };
    if kind == Kind::Enumeration && v.declared_type.is_none() {
        return Err(n.error(ErrorKind::MissingDeclaredType));
    }
    Ok(v)
}

fn model_structure(n: &Node, variables: usize) -> Result<ModelStructure, Error> {
    let list = |name: &'static str| -> Result<Vec<Unknown>, Error> {
        match n.child(name)? {
            Some(l) => l
                .children("Unknown")
                .map(|u| unknown(u, variables))
                .collect(),
            None => Ok(Vec::new()),
        }
    };
    Ok(ModelStructure {
        outputs: list("Outputs")?,
        derivatives: list("Derivatives")?,
        initial_unknowns: list("InitialUnknowns")?,
    })
}

fn unknown(n: &Node, variables: usize) -> Result<Unknown, Error> {
    let in_table = |name: &'static str, text: &str, i: u32| {
        if i == 0 || i as usize > variables {
            Err(n.invalid(
                name,
                text,
                format!("index {i} is not a variable (ModelVariables has 1..{variables})"),
            ))
        } else {
            Ok(i)
        }
    };
    let index: u32 = n.req("index", UINT)?;
    in_table("index", n.raw("index").unwrap_or_default(), index)?;
    let dependencies = match n.raw("dependencies") {
        None => None,
        Some(text) => Some(
            text.split_whitespace()
                .map(|w| {
                    let i = w.parse::<u32>().map_err(|_| {
                        n.invalid("dependencies", text, format!("'{w}' is not {UINT}"))
                    })?;
                    in_table("dependencies", text, i)
                })
                .collect::<Result<Vec<_>, _>>()?,
        ),
    };
    let dependencies_kind = match n.raw("dependenciesKind") {
        None => None,
        Some(text) => Some(
            text.split_whitespace()
                .map(|w| {
                    w.parse()
                        .map_err(|e| n.invalid("dependenciesKind", text, format!("{e}")))
                })
                .collect::<Result<Vec<_>, _>>()?,
        ),
    };
    if let (Some(d), Some(k)) = (&dependencies, &dependencies_kind) {
        if d.len() != k.len() {
            return Err(n.invalid(
                "dependenciesKind",
                n.raw("dependenciesKind").unwrap_or_default(),
                format!("{} kinds for {} dependencies", k.len(), d.len()),
            ));
        }
    }
    Ok(Unknown {
        index,
        dependencies,
        dependencies_kind,
    })
}
