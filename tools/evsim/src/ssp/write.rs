//! Writes a system's SSP 1.0 archive from a [`SystemSpec`]: one SSD per parameter set (the
//! first is SystemStructure.ssd, SSP 1.0's default variant), each with the instances and
//! their connectors, the connections and the bindings; the sets as .ssv files; the FMUs
//! under resources/. Nothing here knows a particular system: dist/Mamba.ssp is
//! `crate::mamba::system()`, a datasheet car's is `crate::datasheet`'s.

use super::Value;
use fmi_import::md::{self, Causality, Kind, ModelDescription};
use fmi_schema::escape;
use std::collections::BTreeMap;
use std::path::Path;

/// A parameter set an SSP ships.
#[derive(Clone, Debug, PartialEq)]
pub struct SetSpec {
    pub name: String,
    pub description: String,
    /// (`instance.variable`, value), in the order they are written.
    pub values: Vec<(String, Value)>,
}

/// What an SSP describes.
#[derive(Clone, Debug, PartialEq)]
pub struct SystemSpec {
    /// The system's name: the SSD's `ssd:System` and the default variant's name.
    pub name: String,
    pub description: String,
    /// (instance, modelIdentifier), in stepping order.
    pub instances: Vec<(String, String)>,
    /// (from instance, output, to instance, input).
    pub connections: Vec<(String, String, String, String)>,
    /// The sets; the first is the default variant's. Every set binds the same parameters.
    pub sets: Vec<SetSpec>,
    /// The fixed communication step the SSD's tool annotations give.
    pub step: f64,
}

const NS_SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";

/// `text` as an identifier `[A-Za-z][A-Za-z0-9_]*` (OMSimulator keys systems and variants by
/// it and accepts nothing else): other characters become `_`, and a leading digit gets `V`.
pub fn identifier(text: &str) -> String {
    let mut x = identifier_chars(text);
    if !x.starts_with(|c: char| c.is_ascii_alphabetic()) {
        x.insert(0, 'V');
    }
    x
}

fn identifier_chars(text: &str) -> String {
    text.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// The .ssv of `set`'s values for one instance (bare variable names, component-level binding).
/// Every resource lies directly in `resources/` under a name of its own: OMSimulator keeps
/// only a resource's file name and would look for `resources/SET/x.ssv` at `resources/x.ssv`.
pub fn component_ssv(set: &str, instance: &str) -> String {
    format!("resources/{set}.{instance}.ssv")
}

/// The .ssv of `set`'s Enumeration values (qualified names, system-level binding).
pub fn enumerations_ssv(set: &str) -> String {
    format!("resources/{set}.enumerations.ssv")
}

impl SystemSpec {
    fn set(&self, name: &str) -> Result<&SetSpec, String> {
        self.sets
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| format!("{}: no parameter set {name}", self.name))
    }

    fn is_default(&self, set: &str) -> bool {
        self.sets.first().is_some_and(|s| s.name == set)
    }

    /// The archive's file of the variant that applies `set` (the first set is the default
    /// variant, SystemStructure.ssd; SSP 1.0 treats every other .ssd at the root as a variant).
    pub fn variant_file(&self, set: &str) -> String {
        if self.is_default(set) {
            "SystemStructure.ssd".into()
        } else {
            format!("{set}.ssd")
        }
    }

    /// The name of the variant that applies `set` (the SSD's `name`, which SSP 1.0 gives for
    /// presenting the system structure, as when a variant is chosen): the system's name for
    /// the default, and with the set's own part for another (Mamba's `mamba-wltp`:
    /// `Mamba_wltp`). Distinct identifiers, as OMSimulator keys its variants by them.
    pub fn variant_name(&self, set: &str) -> String {
        let system = identifier(&self.name);
        if self.is_default(set) {
            return system;
        }
        let prefix = format!("{}-", self.name.to_lowercase());
        let own = set.strip_prefix(prefix.as_str()).unwrap_or(set);
        format!("{system}_{}", identifier_chars(own))
    }

    /// The order in which a variant binds the sets: its own first (libcosim takes a
    /// component's first set as the default), the other sets by name (Ecos and evsim choose a
    /// set by name), and its own again last (SSP 1.0 applies every binding in order, later
    /// ones winning, and every set binds the same parameters, so a conforming tool ends with
    /// exactly its own).
    pub fn binding_order<'a>(&'a self, own: &'a str) -> Vec<&'a str> {
        let mut order = vec![own];
        order.extend(
            self.sets
                .iter()
                .map(|s| s.name.as_str())
                .filter(|n| *n != own),
        );
        if order.len() > 1 {
            order.push(own);
        }
        order
    }

    /// Checks that every set binds the same parameters with the same types (the variants rely
    /// on it: a later binding replaces an earlier one only where both name a parameter), and
    /// that every value names an instance of the system.
    pub fn check(&self) -> Result<(), String> {
        let first = self
            .sets
            .first()
            .ok_or_else(|| format!("{}: no parameter set", self.name))?;
        let shape = |values: &[(String, Value)]| -> Vec<(String, std::mem::Discriminant<Value>)> {
            let mut s: Vec<_> = values
                .iter()
                .map(|(q, v)| (q.clone(), std::mem::discriminant(v)))
                .collect();
            s.sort_by(|a, b| a.0.cmp(&b.0));
            s
        };
        for other in &self.sets[1..] {
            if shape(&first.values) != shape(&other.values) {
                return Err(format!(
                    "parameter sets {} and {} do not bind the same parameters with the same types",
                    first.name, other.name
                ));
            }
        }
        for (q, _) in &first.values {
            let (instance, _) = q
                .split_once('.')
                .ok_or_else(|| format!("{q}: not instance.variable"))?;
            self.model_of(instance)
                .ok_or_else(|| format!("{q}: no instance {instance}"))?;
        }
        Ok(())
    }

    fn model_of(&self, instance: &str) -> Option<&str> {
        self.instances
            .iter()
            .find(|(i, _)| i == instance)
            .map(|(_, id)| id.as_str())
    }

    /// The distinct modelIdentifiers, sorted.
    pub fn model_identifiers(&self) -> Vec<&str> {
        let mut ids: Vec<&str> = self.instances.iter().map(|(_, id)| id.as_str()).collect();
        ids.sort();
        ids.dedup();
        ids
    }
}

/// The Enumeration values of a set go to a system-level binding: libcosim aborts on an
/// ssv:Enumeration it reads and Ecos refuses one, and both read only component-level bindings.
fn is_enumeration(value: &Value) -> bool {
    matches!(value, Value::Enumeration(_))
}

/// The set's values bound to one instance (bare names), in the table's order.
fn component_values<'a>(
    values: &'a [(String, Value)],
    instance: &str,
) -> Vec<(&'a str, &'a Value)> {
    values
        .iter()
        .filter(|(_, v)| !is_enumeration(v))
        .filter_map(|(q, v)| {
            let (i, name) = q.split_once('.')?;
            (i == instance).then_some((name, v))
        })
        .collect()
}

/// The connector element for a variable, or None for the variables that get no connector:
/// Enumeration (libcosim aborts on ssc:Enumeration connectors) and String (OMSimulator cannot
/// import String connectors). Those are parameters set only through bindings.
fn connector_type(v: &md::ScalarVariable) -> Option<String> {
    Some(match v.kind {
        Kind::Real => match &v.unit {
            Some(u) => format!("<ssc:Real unit=\"{}\"/>", escape(u)),
            None => "<ssc:Real/>".into(),
        },
        Kind::Integer => "<ssc:Integer/>".into(),
        Kind::Boolean => "<ssc:Boolean/>".into(),
        Kind::String | Kind::Enumeration => return None,
    })
}

/// The variables of an FMU that are connectors of its component.
pub fn connector_variables(
    md: &ModelDescription,
) -> impl Iterator<Item = (&md::ScalarVariable, String)> {
    md.variables.iter().filter_map(|v| {
        match v.causality {
            Causality::Input
            | Causality::Output
            | Causality::Parameter
            | Causality::CalculatedParameter => {}
            _ => return None,
        }
        connector_type(v).map(|t| (v, t))
    })
}

fn base_unit_element(attributes: &[(String, String)]) -> String {
    let mut x = String::from("<ssc:BaseUnit");
    for (k, v) in attributes {
        x.push_str(&format!(" {k}=\"{}\"", escape(v)));
    }
    x.push_str("/>");
    x
}

/// The ssc:Unit definitions of `names`, from the FMUs' UnitDefinitions.
fn unit_definitions(
    models: &BTreeMap<String, ModelDescription>,
    names: &[String],
    indent: &str,
) -> Result<String, String> {
    let mut x = String::new();
    for name in names {
        let mut found: Option<Vec<(String, String)>> = None;
        for md in models.values() {
            if let Some(base) = md.base_unit_attributes(name) {
                if found.as_ref().is_some_and(|f| *f != base) {
                    return Err(format!("unit {name} is defined differently in two FMUs"));
                }
                found = Some(base);
            }
        }
        let base =
            found.ok_or_else(|| format!("unit {name} is not in any FMU's UnitDefinitions"))?;
        x.push_str(&format!(
            "{indent}<ssc:Unit name=\"{}\">{}</ssc:Unit>\n",
            escape(name),
            base_unit_element(&base)
        ));
    }
    Ok(x)
}

/// The ssc:Enumeration definitions of `names`, items with their declared values.
fn enumeration_definitions(
    models: &BTreeMap<String, ModelDescription>,
    names: &[String],
    indent: &str,
) -> Result<String, String> {
    let mut x = String::new();
    for name in names {
        let items = models
            .values()
            .find_map(|md| md.enumeration_items(name))
            .ok_or_else(|| format!("enumeration type {name} is not in any FMU"))?;
        x.push_str(&format!(
            "{indent}<ssc:Enumeration name=\"{}\">",
            escape(name)
        ));
        for item in items {
            x.push_str(&format!(
                "<ssc:Item name=\"{}\" value=\"{}\"/>",
                escape(&item.name),
                item.value
            ));
        }
        x.push_str("</ssc:Enumeration>\n");
    }
    Ok(x)
}

/// The declared type of each Enumeration value a set binds: (qualified name, type name).
fn enumeration_types(
    spec: &SystemSpec,
    models: &BTreeMap<String, ModelDescription>,
    values: &[(String, Value)],
) -> Result<Vec<(String, String)>, String> {
    let mut out = Vec::new();
    for (qualified, value) in values {
        if !is_enumeration(value) {
            continue;
        }
        let (instance, name) = qualified
            .split_once('.')
            .ok_or_else(|| format!("{qualified}: not instance.variable"))?;
        let id = spec
            .model_of(instance)
            .ok_or_else(|| format!("{qualified}: no instance {instance}"))?;
        let v = models
            .get(id)
            .and_then(|md| md.variable(name))
            .ok_or_else(|| format!("{qualified}: {id} has no variable {name}"))?;
        let ty = v.declared_type.clone().ok_or_else(|| {
            format!("{qualified}: an Enumeration value for a variable without a declared type")
        })?;
        out.push((qualified.clone(), ty));
    }
    Ok(out)
}

/// A variant of the system (SystemStructure.ssd for the default set, `<set>.ssd` for another):
/// the instances with their connectors, the connections, and the parameter bindings in
/// binding_order(set). Element order is the SSP 1.0 XSD's.
pub fn system_structure(
    spec: &SystemSpec,
    models: &BTreeMap<String, ModelDescription>,
    set: &str,
) -> Result<String, String> {
    spec.check()?;
    let own = spec.set(set)?;
    let order = spec.binding_order(set);
    let mut units: Vec<String> = Vec::new();

    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str(&format!(
        "<ssd:SystemStructureDescription xmlns:ssc=\"{NS_SSC}\" xmlns:ssd=\"{NS_SSD}\" xmlns:oms=\"https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd\" xmlns:osp=\"http://opensimulationplatform.com/SSP/OSPAnnotations\" version=\"1.0\" name=\"{}\" description=\"Parameter set {}: {}\">\n",
        escape(&spec.variant_name(set)),
        escape(set),
        escape(&own.description)
    ));
    x.push_str(&format!(
        "  <ssd:System name=\"{}\" description=\"{}\">\n",
        escape(&identifier(&spec.name)),
        escape(&spec.description)
    ));
    x.push_str("    <ssd:ParameterBindings>\n");
    for name in &order {
        x.push_str(&format!(
            "      <ssd:ParameterBinding source=\"{}\"/>\n",
            escape(&enumerations_ssv(name))
        ));
    }
    x.push_str("    </ssd:ParameterBindings>\n    <ssd:Elements>\n");
    for (instance, id) in &spec.instances {
        let md = models
            .get(id)
            .ok_or_else(|| format!("no FMU {id} for instance {instance}"))?;
        x.push_str(&format!(
            "      <ssd:Component name=\"{}\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/{}.fmu\">\n        <ssd:Connectors>\n",
            escape(instance),
            escape(id)
        ));
        for (v, ty) in connector_variables(md) {
            if let Some(u) = &v.unit {
                if !units.contains(u) {
                    units.push(u.clone());
                }
            }
            x.push_str(&format!(
                "          <ssd:Connector name=\"{}\" kind=\"{}\">{ty}</ssd:Connector>\n",
                escape(&v.name),
                v.causality
            ));
        }
        x.push_str("        </ssd:Connectors>\n");
        if !component_values(&own.values, instance).is_empty() {
            x.push_str("        <ssd:ParameterBindings>\n");
            for name in &order {
                x.push_str(&format!(
                    "          <ssd:ParameterBinding source=\"{}\"/>\n",
                    escape(&component_ssv(name, instance))
                ));
            }
            x.push_str("        </ssd:ParameterBindings>\n");
        }
        x.push_str("      </ssd:Component>\n");
    }
    x.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    for (from, out, to, inp) in &spec.connections {
        x.push_str(&format!(
            "      <ssd:Connection startElement=\"{}\" startConnector=\"{}\" endElement=\"{}\" endConnector=\"{}\"/>\n",
            escape(from), escape(out), escape(to), escape(inp)
        ));
    }
    let step = spec.step;
    x.push_str("    </ssd:Connections>\n");
    // OMSimulator needs its annotation to choose a system type (weakly coupled, fixed step).
    x.push_str(&format!(
        "    <ssd:Annotations>\n      <ssc:Annotation type=\"org.openmodelica\"><oms:Annotations><oms:SimulationInformation><oms:FixedStepMaster description=\"oms-ma\" stepSize=\"{step}\"/></oms:SimulationInformation></oms:Annotations></ssc:Annotation>\n    </ssd:Annotations>\n"
    ));
    x.push_str("  </ssd:System>\n");
    let mut enums: Vec<String> = enumeration_types(spec, models, &own.values)?
        .into_iter()
        .map(|(_, t)| t)
        .collect();
    enums.sort();
    enums.dedup();
    if !enums.is_empty() {
        x.push_str("  <ssd:Enumerations>\n");
        x.push_str(&enumeration_definitions(models, &enums, "    ")?);
        x.push_str("  </ssd:Enumerations>\n");
    }
    if !units.is_empty() {
        x.push_str("  <ssd:Units>\n");
        x.push_str(&unit_definitions(models, &units, "    ")?);
        x.push_str("  </ssd:Units>\n");
    }
    // libcosim takes its fixed step from this annotation when the user gives none.
    x.push_str(&format!(
        "  <ssd:DefaultExperiment startTime=\"0\">\n    <ssd:Annotations>\n      <ssc:Annotation type=\"com.opensimulationplatform\"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize=\"{step}\"/></osp:Algorithm></ssc:Annotation>\n    </ssd:Annotations>\n  </ssd:DefaultExperiment>\n"
    ));
    x.push_str("</ssd:SystemStructureDescription>\n");
    Ok(x)
}

fn value_element(value: &Value, enumeration: Option<&str>) -> String {
    match value {
        Value::Real(r) => format!("<ssv:Real value=\"{}\"/>", fmt_real(*r)),
        Value::Integer(i) => format!("<ssv:Integer value=\"{i}\"/>"),
        Value::Boolean(b) => format!("<ssv:Boolean value=\"{b}\"/>"),
        Value::String(s) => format!("<ssv:String value=\"{}\"/>", escape(s)),
        Value::Enumeration(s) => match enumeration {
            Some(t) => format!(
                "<ssv:Enumeration value=\"{}\" name=\"{}\"/>",
                escape(s),
                escape(t)
            ),
            None => format!("<ssv:Enumeration value=\"{}\"/>", escape(s)),
        },
    }
}

/// One .ssv parameter set: (parameter name, value, its enumeration type if any), and the
/// ssv:Enumerations block its Enumeration values refer to.
fn parameter_values(
    name: &str,
    description: &str,
    values: &[(&str, &Value, Option<&str>)],
    enumerations: &str,
) -> String {
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str(&format!(
        "<ssv:ParameterSet xmlns:ssc=\"{NS_SSC}\" xmlns:ssv=\"{NS_SSV}\" version=\"1.0\" name=\"{}\" description=\"{}\">\n  <ssv:Parameters>\n",
        escape(name),
        escape(description)
    ));
    for (pname, value, enumeration) in values {
        x.push_str(&format!(
            "    <ssv:Parameter name=\"{}\">{}</ssv:Parameter>\n",
            escape(pname),
            value_element(value, *enumeration)
        ));
    }
    x.push_str("  </ssv:Parameters>\n");
    if !enumerations.is_empty() {
        x.push_str("  <ssv:Enumerations>\n");
        x.push_str(enumerations);
        x.push_str("  </ssv:Enumerations>\n");
    }
    x.push_str("</ssv:ParameterSet>\n");
    x
}

/// The .ssv files of every set: (path in the archive, text).
fn parameter_files(
    spec: &SystemSpec,
    models: &BTreeMap<String, ModelDescription>,
) -> Result<Vec<(String, String)>, String> {
    let mut files = Vec::new();
    for set in &spec.sets {
        for (instance, _) in &spec.instances {
            let own: Vec<_> = component_values(&set.values, instance)
                .into_iter()
                .map(|(n, v)| (n, v, None))
                .collect();
            if !own.is_empty() {
                let d = format!("{} ({instance})", set.description);
                files.push((
                    component_ssv(&set.name, instance),
                    parameter_values(&set.name, &d, &own, ""),
                ));
            }
        }
        let types = enumeration_types(spec, models, &set.values)?;
        let enums: Vec<_> = set
            .values
            .iter()
            .filter(|(_, v)| is_enumeration(v))
            .zip(&types)
            .map(|((q, v), (_, t))| (q.as_str(), v, Some(t.as_str())))
            .collect();
        let mut type_names: Vec<String> = types.iter().map(|(_, t)| t.clone()).collect();
        type_names.sort();
        type_names.dedup();
        let d = format!(
            "{} (the Enumeration values, bound at system level)",
            set.description
        );
        files.push((
            enumerations_ssv(&set.name),
            parameter_values(
                &set.name,
                &d,
                &enums,
                &enumeration_definitions(models, &type_names, "    ")?,
            ),
        ));
    }
    Ok(files)
}

fn fmt_real(v: f64) -> String {
    format!("{v:?}")
}

/// Entries of the system's SSP from the packaged FMUs in `dist`, sorted by name.
pub fn ssp_entries(spec: &SystemSpec, dist: &Path) -> Result<Vec<(String, Vec<u8>)>, String> {
    spec.check()?;
    let mut models = BTreeMap::new();
    let mut entries = Vec::new();
    for id in spec.model_identifiers() {
        let path = dist.join(format!("{id}.fmu"));
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let xml = super::read_zip_entry(&bytes, "modelDescription.xml")
            .map_err(|e| format!("{}: {e}", path.display()))?;
        models.insert(id.to_string(), md::parse(&String::from_utf8_lossy(&xml))?);
        entries.push((format!("resources/{id}.fmu"), bytes));
    }
    for set in &spec.sets {
        entries.push((
            spec.variant_file(&set.name),
            system_structure(spec, &models, &set.name)?.into_bytes(),
        ));
    }
    for (path, text) in parameter_files(spec, &models)? {
        entries.push((path, text.into_bytes()));
    }
    // The study definition, for the masters and tools that read the SSP (the Python side).
    entries.push((
        crate::study::SSP_ENTRY.to_string(),
        crate::study::definition_json().into_bytes(),
    ));
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(entries)
}
