//! Writing: the typed schema as modelDescription.xml through quick-xml, two-space indented,
//! attributes in the XSD's order, optional ones only when present.

use crate::model::*;
use crate::types::format_real;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;
use std::io::Cursor;

/// An element to write: attributes in order, then children.
struct El {
    name: &'static str,
    attrs: Vec<(&'static str, String)>,
    children: Vec<El>,
}

impl El {
    fn new(name: &'static str) -> Self {
        El {
            name,
            attrs: Vec::new(),
            children: Vec::new(),
        }
    }

    fn attr(mut self, key: &'static str, value: impl ToString) -> Self {
        self.attrs.push((key, value.to_string()));
        self
    }

    fn opt(self, key: &'static str, value: Option<impl ToString>) -> Self {
        match value {
            Some(v) => self.attr(key, v),
            None => self,
        }
    }

    fn real(self, key: &'static str, value: Option<f64>) -> Self {
        self.opt(key, value.map(format_real))
    }

    fn child(mut self, child: El) -> Self {
        self.children.push(child);
        self
    }

    /// A container written only when it has children.
    fn list(self, name: &'static str, children: Vec<El>) -> Self {
        if children.is_empty() {
            self
        } else {
            self.child(El {
                children,
                ..El::new(name)
            })
        }
    }

    fn write(&self, w: &mut Writer<Cursor<Vec<u8>>>) -> std::io::Result<()> {
        let mut start = BytesStart::new(self.name);
        for (k, v) in &self.attrs {
            start.push_attribute((*k, v.as_str()));
        }
        if self.children.is_empty() {
            return w.write_event(Event::Empty(start));
        }
        w.write_event(Event::Start(start))?;
        for c in &self.children {
            c.write(w)?;
        }
        w.write_event(Event::End(BytesEnd::new(self.name)))
    }
}

/// The document, ending in a newline.
pub fn write(md: &ModelDescription) -> String {
    let mut w = Writer::new_with_indent(Cursor::new(Vec::new()), b' ', 2);
    // Writing to a Vec cannot fail.
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
        .and_then(|()| root(md).write(&mut w))
        .expect("writing to memory");
    let mut xml = String::from_utf8(w.into_inner().into_inner()).expect("quick-xml writes UTF-8");
    xml.push('\n');
    xml
}

fn root(md: &ModelDescription) -> El {
    let mut el = El::new("fmiModelDescription")
        .attr("fmiVersion", &md.fmi_version)
        .attr("modelName", &md.model_name)
        .attr("guid", &md.guid)
        .opt("description", md.description.as_ref())
        .opt("author", md.author.as_ref())
        .opt("version", md.version.as_ref())
        .opt("copyright", md.copyright.as_ref())
        .opt("license", md.license.as_ref())
        .opt("generationTool", md.generation_tool.as_ref())
        .opt(
            "generationDateAndTime",
            md.generation_date_and_time.as_ref(),
        )
        .opt("variableNamingConvention", md.variable_naming_convention)
        .opt("numberOfEventIndicators", md.number_of_event_indicators);
    if let Some(id) = &md.model_exchange {
        el = el.child(El::new("ModelExchange").attr("modelIdentifier", id));
    }
    if let Some(cs) = &md.co_simulation {
        el = el.child(co_simulation(cs));
    }
    el = el
        .list(
            "UnitDefinitions",
            md.unit_definitions.iter().map(unit).collect(),
        )
        .list(
            "TypeDefinitions",
            md.type_definitions.iter().map(simple_type).collect(),
        )
        .list(
            "LogCategories",
            md.log_categories
                .iter()
                .map(|c| {
                    El::new("Category")
                        .attr("name", &c.name)
                        .opt("description", c.description.as_ref())
                })
                .collect(),
        );
    if let Some(d) = &md.default_experiment {
        el = el.child(
            El::new("DefaultExperiment")
                .real("startTime", d.start_time)
                .real("stopTime", d.stop_time)
                .real("tolerance", d.tolerance)
                .real("stepSize", d.step_size),
        );
    }
    // ModelVariables and ModelStructure are required, even when empty.
    let mut vars = El::new("ModelVariables");
    vars.children = md.variables.iter().map(scalar_variable).collect();
    let s = &md.model_structure;
    let structure = El::new("ModelStructure")
        .list("Outputs", s.outputs.iter().map(unknown).collect())
        .list("Derivatives", s.derivatives.iter().map(unknown).collect())
        .list(
            "InitialUnknowns",
            s.initial_unknowns.iter().map(unknown).collect(),
        );
    el.child(vars).child(structure)
}

fn co_simulation(cs: &CoSimulation) -> El {
    El::new("CoSimulation")
        .attr("modelIdentifier", &cs.model_identifier)
        .attr("needsExecutionTool", cs.needs_execution_tool)
        .attr(
            "canHandleVariableCommunicationStepSize",
            cs.can_handle_variable_communication_step_size,
        )
        .attr("canInterpolateInputs", cs.can_interpolate_inputs)
        .attr("maxOutputDerivativeOrder", cs.max_output_derivative_order)
        .attr("canRunAsynchronuously", cs.can_run_asynchronuously)
        .attr(
            "canBeInstantiatedOnlyOncePerProcess",
            cs.can_be_instantiated_only_once_per_process,
        )
        .attr(
            "canNotUseMemoryManagementFunctions",
            cs.can_not_use_memory_management_functions,
        )
        .attr("canGetAndSetFMUstate", cs.can_get_and_set_fmu_state)
        .attr("canSerializeFMUstate", cs.can_serialize_fmu_state)
        .attr(
            "providesDirectionalDerivative",
            cs.provides_directional_derivative,
        )
}

fn unit(u: &Unit) -> El {
    let mut el = El::new("Unit").attr("name", &u.name);
    if let Some(b) = &u.base_unit {
        let mut base = El::new("BaseUnit");
        base.attrs = b.attributes();
        el = el.child(base);
    }
    for d in &u.display_units {
        el = el.child(
            El::new("DisplayUnit")
                .attr("name", &d.name)
                .attr("factor", format_real(d.factor))
                .real("offset", Some(d.offset).filter(|o| *o != 0.0)),
        );
    }
    el
}

fn simple_type(t: &SimpleType) -> El {
    let ty = match &t.kind {
        SimpleTypeKind::Real {
            quantity,
            unit,
            display_unit,
            min,
            max,
        } => El::new("Real")
            .opt("quantity", quantity.as_ref())
            .opt("unit", unit.as_ref())
            .opt("displayUnit", display_unit.as_ref())
            .real("min", *min)
            .real("max", *max),
        SimpleTypeKind::Integer { quantity, min, max } => El::new("Integer")
            .opt("quantity", quantity.as_ref())
            .opt("min", *min)
            .opt("max", *max),
        SimpleTypeKind::Boolean => El::new("Boolean"),
        SimpleTypeKind::String => El::new("String"),
        SimpleTypeKind::Enumeration { quantity, items } => {
            let mut e = El::new("Enumeration").opt("quantity", quantity.as_ref());
            e.children = items
                .iter()
                .map(|i| {
                    El::new("Item")
                        .attr("name", &i.name)
                        .attr("value", i.value)
                        .opt("description", i.description.as_ref())
                })
                .collect();
            e
        }
    };
    El::new("SimpleType")
        .attr("name", &t.name)
        .opt("description", t.description.as_ref())
        .child(ty)
}

fn scalar_variable(v: &ScalarVariable) -> El {
    let ty = El::new(v.kind.as_str())
        .opt("declaredType", v.declared_type.as_ref())
        .opt("quantity", v.quantity.as_ref())
        .opt("unit", v.unit.as_ref())
        .opt("displayUnit", v.display_unit.as_ref())
        .opt("relativeQuantity", v.relative_quantity)
        .opt("min", v.min.as_ref())
        .opt("max", v.max.as_ref())
        .real("nominal", v.nominal)
        .opt("unbounded", v.unbounded)
        .opt("start", v.start.as_ref())
        .opt("derivative", v.derivative)
        .opt("reinit", v.reinit);
    El::new("ScalarVariable")
        .attr("name", &v.name)
        .attr("valueReference", v.value_reference)
        .opt("description", v.description.as_ref())
        .attr("causality", v.causality)
        .attr("variability", v.variability)
        .opt("initial", v.initial)
        .opt(
            "canHandleMultipleSetPerTimeInstant",
            v.can_handle_multiple_set_per_time_instant,
        )
        .child(ty)
}

fn unknown(u: &Unknown) -> El {
    let join = |xs: Vec<String>| xs.join(" ");
    El::new("Unknown")
        .attr("index", u.index)
        .opt(
            "dependencies",
            u.dependencies
                .as_ref()
                .map(|d| join(d.iter().map(u32::to_string).collect())),
        )
        .opt(
            "dependenciesKind",
            u.dependencies_kind
                .as_ref()
                .map(|d| join(d.iter().map(|k| k.to_string()).collect())),
        )
}

/// `text` for an XML attribute or text node between double quotes: `&`, `<`, `>` and `"`
/// replaced by their entities (apostrophes stay: every attribute written here is in double
/// quotes). The one escaper of the project's hand-written XML and HTML (the SSP, the swap,
/// the FMUs' documentation).
pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
