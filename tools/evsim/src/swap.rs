//! `evsim swap`: a copy of an SSP with one component's FMU replaced by a vendor's.
//!
//! The SSD is parsed and rewritten as a generic XML tree (not regenerated), so whatever
//! else it holds stays as it is. For the replaced instance:
//! - its `source` points at the vendor FMU (added under `resources/`), and its
//!   `<ssd:Connectors>` are regenerated from the vendor's modelDescription.xml;
//! - every connection at it uses the vendor's names (the mapping) and, where the vendor's
//!   unit differs from the contract's, carries an `ssc:LinearTransformation` with
//!   `suppressUnitConversion="true"` (the conversion is explicit, so a master that also
//!   converts by units does not convert twice);
//! - the study's observables of the role (the contract's outputs: energies, trace columns)
//!   become connectors of the system, `instance.name` in the contract's unit, fed by a
//!   connection from the vendor's variable with the same transformation, so that every
//!   master reads the same observables whatever FMU sits inside;
//! - each parameter-set entry for it is kept, mapped (renamed, Real values converted) or
//!   dropped, and reported.

use crate::check::{self, NameMap, Severity, Vendor};
use crate::contract::{self, Conversion};
use fmi_import::md::{Causality, Kind, ModelDescription};
use fmi_schema::escape;
use quick_xml::events::Event;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod annotation;

// ---------------------------------------------------------------------------------------
// A small XML tree: enough to read and rewrite SSD and SSV files faithfully.

#[derive(Clone, Debug)]
pub enum Node {
    Element(Element),
    Text(String),
    Comment(String),
}

#[derive(Clone, Debug)]
pub struct Element {
    /// The qualified name, as written (`ssd:Connection`).
    pub name: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Node>,
}

impl Element {
    pub fn new(name: &str, attrs: &[(&str, &str)]) -> Element {
        Element {
            name: name.into(),
            attrs: attrs
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            children: Vec::new(),
        }
    }

    pub fn local(&self) -> &str {
        self.name.rsplit(':').next().unwrap_or(&self.name)
    }

    pub fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    pub fn set_attr(&mut self, key: &str, value: &str) {
        match self.attrs.iter_mut().find(|(k, _)| k == key) {
            Some(a) => a.1 = value.to_string(),
            None => self.attrs.push((key.to_string(), value.to_string())),
        }
    }

    pub fn elements(&self) -> impl Iterator<Item = &Element> {
        self.children.iter().filter_map(|n| match n {
            Node::Element(e) => Some(e),
            _ => None,
        })
    }

    pub fn elements_mut(&mut self) -> impl Iterator<Item = &mut Element> {
        self.children.iter_mut().filter_map(|n| match n {
            Node::Element(e) => Some(e),
            _ => None,
        })
    }

    pub fn child(&self, local: &str) -> Option<&Element> {
        self.elements().find(|e| e.local() == local)
    }

    pub fn child_mut(&mut self, local: &str) -> Option<&mut Element> {
        self.elements_mut().find(|e| e.local() == local)
    }

    pub fn push(&mut self, e: Element) {
        self.children.push(Node::Element(e));
    }

    fn write(&self, out: &mut String, depth: usize) {
        let pad = "  ".repeat(depth);
        out.push_str(&format!("{pad}<{}", self.name));
        for (k, v) in &self.attrs {
            out.push_str(&format!(" {k}=\"{}\"", escape(v)));
        }
        if self.children.is_empty() {
            out.push_str("/>\n");
            return;
        }
        let only_text = self.children.iter().all(|n| matches!(n, Node::Text(_)));
        if only_text {
            out.push('>');
            for n in &self.children {
                if let Node::Text(t) = n {
                    out.push_str(&escape(t));
                }
            }
            out.push_str(&format!("</{}>\n", self.name));
            return;
        }
        out.push_str(">\n");
        for n in &self.children {
            match n {
                Node::Element(e) => e.write(out, depth + 1),
                Node::Text(t) => out.push_str(&format!("{pad}  {}\n", escape(t.trim()))),
                Node::Comment(c) => out.push_str(&format!("{pad}  <!--{c}-->\n")),
            }
        }
        out.push_str(&format!("{pad}</{}>\n", self.name));
    }

    pub fn to_document(&self) -> String {
        let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        self.write(&mut out, 0);
        out
    }
}

pub fn parse_xml(xml: &str, file: &str) -> Result<Element, String> {
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut stack: Vec<Element> = Vec::new();
    let mut root = None;
    let element = |e: &quick_xml::events::BytesStart| -> Result<Element, String> {
        let mut attrs = Vec::new();
        for a in e.attributes() {
            let a = a.map_err(|e| format!("{file}: {e}"))?;
            let v = a.unescape_value().map_err(|e| format!("{file}: {e}"))?;
            attrs.push((
                String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                v.into_owned(),
            ));
        }
        Ok(Element {
            name: String::from_utf8_lossy(e.name().as_ref()).into_owned(),
            attrs,
            children: Vec::new(),
        })
    };
    loop {
        let event = reader.read_event().map_err(|e| format!("{file}: {e}"))?;
        let done = |el: Element, stack: &mut Vec<Element>, root: &mut Option<Element>| match stack
            .last_mut()
        {
            Some(parent) => parent.children.push(Node::Element(el)),
            None => *root = Some(el),
        };
        match event {
            Event::Start(e) => stack.push(element(&e)?),
            Event::Empty(e) => {
                let el = element(&e)?;
                done(el, &mut stack, &mut root);
            }
            Event::End(_) => {
                let el = stack
                    .pop()
                    .ok_or_else(|| format!("{file}: unbalanced end tag"))?;
                done(el, &mut stack, &mut root);
            }
            Event::Text(t) => {
                let text = t.unescape().map_err(|e| format!("{file}: {e}"))?;
                if let (Some(parent), false) = (stack.last_mut(), text.trim().is_empty()) {
                    parent.children.push(Node::Text(text.into_owned()));
                }
            }
            Event::Comment(c) => {
                if let Some(parent) = stack.last_mut() {
                    parent
                        .children
                        .push(Node::Comment(String::from_utf8_lossy(&c).into_owned()));
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    root.ok_or_else(|| format!("{file}: no root element"))
}

// ---------------------------------------------------------------------------------------
// The rewrite

/// One replacement: the instance and the vendor FMU, with its mapping.
pub struct Replacement {
    pub instance: String,
    pub fmu: PathBuf,
    pub map: NameMap,
    /// Write the study's observables as system connectors (`--no-observables`: not; for
    /// masters such as Ecos 0.7.2 that refuse connections to the system's own connectors).
    pub observables: bool,
    /// Values for contract variables the vendor FMU lacks that the user gives (the
    /// contract's `Need::Given`): contract name -> (value in the contract's unit, as given).
    pub given: BTreeMap<String, (f64, String)>,
}

/// What the swap did, line by line, for the user.
#[derive(Default)]
pub struct SwapReport {
    pub lines: Vec<String>,
}

impl SwapReport {
    fn say(&mut self, s: String) {
        self.lines.push(s);
    }
}

/// How the instance's contract names become the vendor's.
struct Translation<'a> {
    instance: &'a str,
    md: &'a ModelDescription,
    /// contract name -> (vendor name, vendor unit -> contract unit).
    names: BTreeMap<String, (String, Conversion)>,
}

impl Translation<'_> {
    /// The vendor name and conversion for a connector name of the SSD (a contract name, or
    /// a name the vendor FMU has as it is).
    fn resolve(&self, name: &str) -> Result<(String, Conversion), String> {
        if let Some(t) = self.names.get(name) {
            return Ok(t.clone());
        }
        if self.md.variable(name).is_some() {
            return Ok((name.to_string(), Conversion::IDENTITY));
        }
        Err(format!(
            "{}.{name}: the vendor FMU {} has no such variable and the mapping does not name one",
            self.instance, self.md.model_identifier
        ))
    }
}

fn transform_of(connection: &Element) -> Result<Conversion, String> {
    let mut t = Conversion::IDENTITY;
    for e in connection.elements() {
        match e.local() {
            "LinearTransformation" => {
                let num = |k: &str, d: f64| -> Result<f64, String> {
                    e.attr(k).map_or(Ok(d), |v| {
                        v.trim().parse().map_err(|_| {
                            format!("LinearTransformation {k}=\"{v}\" is not a number")
                        })
                    })
                };
                t = Conversion {
                    factor: num("factor", 1.0)?,
                    offset: num("offset", 0.0)?,
                };
            }
            other if other.ends_with("Transformation") => {
                return Err(format!(
                    "a connection with an ssc:{other} cannot be rewritten"
                ))
            }
            _ => {}
        }
    }
    Ok(t)
}

fn fmt_number(x: f64) -> String {
    format!("{x:?}")
}

fn set_transform(connection: &mut Element, t: Conversion) {
    connection
        .children
        .retain(|n| !matches!(n, Node::Element(e) if e.local() == "LinearTransformation"));
    if t.is_identity() {
        connection
            .attrs
            .retain(|(k, _)| k != "suppressUnitConversion");
        return;
    }
    connection.set_attr("suppressUnitConversion", "true");
    connection.children.insert(
        0,
        Node::Element(Element::new(
            "ssc:LinearTransformation",
            &[
                ("factor", &fmt_number(t.factor)),
                ("offset", &fmt_number(t.offset)),
            ],
        )),
    );
}

fn type_element(kind: Kind, unit: Option<&str>, declared: Option<&str>) -> Element {
    match kind {
        Kind::Real => match unit {
            Some(u) => Element::new("ssc:Real", &[("unit", u)]),
            None => Element::new("ssc:Real", &[]),
        },
        Kind::Integer => Element::new("ssc:Integer", &[]),
        Kind::Boolean => Element::new("ssc:Boolean", &[]),
        Kind::String => Element::new("ssc:String", &[]),
        Kind::Enumeration => Element::new("ssc:Enumeration", &[("name", declared.unwrap_or(""))]),
    }
}

/// The vendor's connectors: its inputs, outputs and parameters, with their units; none for
/// String and Enumeration variables, as the SSP writer does (ssp::connector_variables:
/// libcosim aborts on ssc:Enumeration connectors, OMSimulator cannot import ssc:String).
fn connectors(vendor: &Vendor) -> Element {
    let mut list = Element::new("ssd:Connectors", &[]);
    for v in &vendor.md.variables {
        if !matches!(
            v.causality,
            Causality::Input
                | Causality::Output
                | Causality::Parameter
                | Causality::CalculatedParameter
        ) || matches!(v.kind, Kind::String | Kind::Enumeration)
        {
            continue;
        }
        let mut c = Element::new(
            "ssd:Connector",
            &[("name", &v.name), ("kind", v.causality.as_str())],
        );
        let unit = vendor.units.variable_units.get(&v.name).map(String::as_str);
        c.push(type_element(v.kind, unit, v.declared_type.as_deref()));
        list.push(c);
    }
    list
}

/// Adds to the SSD's ssd:Units the vendor's definition of every unit its connectors name
/// that the SSD does not define yet, so that the SSD keeps defining every unit it references
/// (the unit conversions of `evsim range` read them). A unit already defined is left alone.
fn add_units(ssd: &mut Element, vendor: &Vendor, report: &mut SwapReport) {
    let mut used: Vec<&str> = Vec::new();
    for v in vendor.md.variables.iter().filter(|v| v.kind == Kind::Real) {
        if let Some(u) = vendor.units.variable_units.get(&v.name) {
            if !used.contains(&u.as_str()) {
                used.push(u);
            }
        }
    }
    let defined: Vec<String> = ssd
        .child("Units")
        .map(|us| {
            us.elements()
                .filter_map(|u| u.attr("name").map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    let mut added = Vec::new();
    for name in used.into_iter().filter(|u| !defined.iter().any(|d| d == u)) {
        let Some(base) = vendor.md.base_unit_attributes(name) else {
            report.say(format!(
                "unit {name}: not in the vendor's UnitDefinitions, so not in ssd:Units"
            ));
            continue;
        };
        let attrs: Vec<(&str, &str)> = base.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
        let mut unit = Element::new("ssc:Unit", &[("name", name)]);
        unit.push(Element::new("ssc:BaseUnit", &attrs));
        added.push(unit);
    }
    if added.is_empty() {
        return;
    }
    report.say(format!(
        "ssd:Units: added {} from the vendor's UnitDefinitions",
        added
            .iter()
            .filter_map(|u| u.attr("name"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    if ssd.child("Units").is_none() {
        // the XSD's order: System, Enumerations, Units, DefaultExperiment, MetaData, ...
        let at = ssd
            .children
            .iter()
            .position(|n| {
                matches!(n, Node::Element(e) if matches!(e.local(),
                    "DefaultExperiment" | "MetaData" | "SignatureReferences" | "Annotations"))
            })
            .unwrap_or(ssd.children.len());
        ssd.children
            .insert(at, Node::Element(Element::new("ssd:Units", &[])));
    }
    let units = ssd.child_mut("Units").expect("just ensured");
    for u in added {
        units.push(u);
    }
}

fn ssv_kind(local: &str) -> Option<Kind> {
    Some(match local {
        "Real" => Kind::Real,
        "Integer" => Kind::Integer,
        "Boolean" => Kind::Boolean,
        "String" => Kind::String,
        "Enumeration" => Kind::Enumeration,
        _ => return None,
    })
}

/// Keeps, maps or drops the `prefix + name` entries of one .ssv for the instance.
fn rewrite_ssv(
    set: &mut Element,
    prefix: &str,
    file: &str,
    tr: &Translation,
    report: &mut SwapReport,
) -> Result<(), String> {
    let inst_prefix = format!("{}.", tr.instance);
    let Some(params) = set.child_mut("Parameters") else {
        return Ok(());
    };
    let mut kept = Vec::new();
    for node in std::mem::take(&mut params.children) {
        let Node::Element(mut p) = node else {
            kept.push(node);
            continue;
        };
        let full = format!("{prefix}{}", p.attr("name").unwrap_or(""));
        let Some(ours) = full.strip_prefix(&inst_prefix).map(str::to_string) else {
            kept.push(Node::Element(p));
            continue;
        };
        let value = p
            .elements()
            .find(|e| ssv_kind(e.local()).is_some())
            .cloned();
        let Some(mut value) = value else {
            kept.push(Node::Element(p));
            continue;
        };
        let kind = ssv_kind(value.local()).expect("checked");
        let target = tr.resolve(&ours).ok().and_then(|(name, c)| {
            let v = tr.md.variable(&name)?;
            (v.causality == Causality::Parameter
                && (v.kind == kind || (v.kind == Kind::Real && kind == Kind::Integer)))
                .then(|| (name, c, v.clone()))
        });
        let Some((theirs, c, var)) = target else {
            report.say(format!(
                "{file}: dropped {full} = {} (the vendor FMU has no {:?} parameter for it)",
                value.attr("value").unwrap_or("?"),
                kind
            ));
            continue;
        };
        if kind == Kind::Enumeration {
            let item = value.attr("value").unwrap_or("");
            let items = var
                .declared_type
                .as_deref()
                .and_then(|t| tr.md.enumeration_items(t))
                .unwrap_or(&[]);
            if !items.iter().any(|i| i.name == item) {
                let names: Vec<&str> = items.iter().map(|i| i.name.as_str()).collect();
                report.say(format!(
                    "{file}: dropped {full} = {item} (the vendor's {theirs} has items {})",
                    names.join(", ")
                ));
                continue;
            }
        }
        if kind == Kind::Real && !c.is_identity() {
            let x: f64 = value
                .attr("value")
                .unwrap_or("")
                .trim()
                .parse()
                .map_err(|_| format!("{file}: {full} is not a number"))?;
            let converted = c.inverse().apply(x);
            value.set_attr("value", &fmt_number(converted));
            *p.elements_mut()
                .find(|e| e.local() == "Real")
                .expect("the value element") = value.clone();
            report.say(format!(
                "{file}: mapped {full} = {x} -> {}.{theirs} = {converted} (unit conversion)",
                tr.instance
            ));
        } else if theirs != ours {
            report.say(format!("{file}: mapped {full} -> {}.{theirs}", tr.instance));
        } else {
            report.say(format!("{file}: kept {full}"));
        }
        let name = format!("{}.{theirs}", tr.instance);
        p.set_attr("name", name.strip_prefix(prefix).unwrap_or(&name));
        kept.push(Node::Element(p));
    }
    params.children = kept;
    Ok(())
}

/// The (source, prefix) of an element's parameter bindings. A binding without a source holds
/// its values inline (ssd:ParameterValues), which swap does not rewrite (nor `evsim range`
/// read): refused rather than left naming the replaced FMU's parameters.
fn bindings_of(element: &Element) -> Result<Vec<(String, String)>, String> {
    let mut out = Vec::new();
    for pb in element
        .child("ParameterBindings")
        .into_iter()
        .flat_map(|b| b.elements())
        .filter(|pb| pb.local() == "ParameterBinding")
    {
        let src = pb.attr("source").filter(|s| !s.is_empty()).ok_or_else(|| {
            format!(
                "a ParameterBinding of {} without a source (inline ParameterValues are not supported)",
                element.attr("name").unwrap_or("the system")
            )
        })?;
        out.push((src.to_string(), pb.attr("prefix").unwrap_or("").to_string()));
    }
    Ok(out)
}

/// Applies one replacement to the SSD tree and the .ssv files; returns the FMU entry name.
fn replace(
    ssd: &mut Element,
    ssvs: &mut BTreeMap<String, (Element, bool)>,
    r: &Replacement,
    vendor: &Vendor,
    entry: &str,
    report: &mut SwapReport,
) -> Result<(), String> {
    let role = contract::role_of_instance(&r.instance)?;
    let (lines, notes) = check::compare(vendor, role, &r.map);
    let mut problems: Vec<String> = notes
        .iter()
        .filter(|(s, _)| *s == Severity::Error)
        .map(|(_, n)| n.clone())
        .collect();
    for l in &lines {
        match (l.severity, l.found) {
            (Severity::Error, _) => problems.push(format!("{}: {}", l.entry.name, l.message)),
            (_, check::Found::Ambiguous) => {
                problems.push(format!("{}: {}", l.entry.name, l.message))
            }
            (_, check::Found::Missing) => {
                if let contract::Need::Given(option) = l.entry.need {
                    if !r.given.contains_key(l.entry.name) {
                        problems.push(format!(
                            "{}: the FMU has none; give it with {option} VALUE (with its unit, e.g. 55.4kWh)",
                            l.entry.name
                        ));
                    }
                }
            }
            (_, check::Found::Proposed) => problems.push(format!(
                "{}: not confirmed; the name differs and check proposes {} (add --map {}:{}={})",
                l.entry.name,
                l.vendor.as_deref().unwrap_or("?"),
                r.instance,
                l.entry.name,
                l.vendor.as_deref().unwrap_or("?")
            )),
            _ => {}
        }
    }
    for name in r.given.keys() {
        match lines.iter().find(|l| l.entry.name == name) {
            Some(l) if l.vendor.is_some() => problems.push(format!(
                "{name}: given on the command line, but the FMU has it ({}): the FMU's is read, leave the option out",
                l.vendor.as_deref().unwrap_or("?")
            )),
            Some(l) if matches!(l.entry.need, contract::Need::Given(_)) => {}
            _ => problems.push(format!(
                "{name}: not a value the {} contract lets the user give",
                role.name
            )),
        }
    }
    if !problems.is_empty() {
        return Err(format!(
            "{} as {} ({}):\n  {}",
            r.fmu.display(),
            r.instance,
            role.name,
            problems.join("\n  ")
        ));
    }
    let tr = Translation {
        instance: &r.instance,
        md: &vendor.md,
        names: lines
            .iter()
            .filter_map(|l| Some((l.entry.name.to_string(), (l.vendor.clone()?, l.conversion))))
            .collect(),
    };
    for l in &lines {
        if let check::Found::Missing = l.found {
            match r.given.get(l.entry.name) {
                Some((_, text)) => report.say(format!(
                    "{}.{}: the FMU has none; {text} given in the SSP's {} annotation, which the summary reads and names",
                    r.instance,
                    l.entry.name,
                    crate::ssp::STUDY_ANNOTATION
                )),
                None => report.say(format!("{}.{}: {}", r.instance, l.entry.name, l.message)),
            }
        }
    }

    add_units(ssd, vendor, report);
    let system = ssd
        .child_mut("System")
        .ok_or_else(|| "SystemStructure.ssd has no ssd:System".to_string())?;
    // the component
    let component = system
        .child_mut("Elements")
        .and_then(|els| {
            els.elements_mut()
                .find(|c| c.local() == "Component" && c.attr("name") == Some(r.instance.as_str()))
        })
        .ok_or_else(|| format!("the SSD has no component '{}'", r.instance))?;
    let old_source = component.attr("source").unwrap_or("").to_string();
    component.set_attr("source", entry);
    component
        .children
        .retain(|n| !matches!(n, Node::Element(e) if e.local() == "Connectors"));
    component
        .children
        .insert(0, Node::Element(connectors(vendor)));
    report.say(format!(
        "{}: {old_source} -> {entry} ({}), connectors from its modelDescription.xml",
        r.instance, vendor.md.model_identifier
    ));
    let component_bindings = bindings_of(component)?;

    // connections at it
    let mut system_observables = Vec::new();
    // the observables left out of the system connectors (--no-observables), for the annotation
    let mut annotated: Vec<(String, String, Conversion)> = Vec::new();
    if let Some(connections) = system.child_mut("Connections") {
        // the observables a previous swap made for this instance are rebuilt below
        connections.children.retain(|n| {
            !matches!(n, Node::Element(c) if c.local() == "Connection"
                && c.attr("endElement").is_none()
                && c.attr("startElement") == Some(r.instance.as_str()))
        });
        for c in connections
            .elements_mut()
            .filter(|c| c.local() == "Connection")
        {
            let mut t = transform_of(c)?;
            let mut touched = false;
            if c.attr("startElement") == Some(r.instance.as_str()) {
                let ours = c.attr("startConnector").unwrap_or("").to_string();
                let (theirs, conv) = tr.resolve(&ours)?;
                c.set_attr("startConnector", &theirs);
                t = t.after(conv);
                touched = true;
            }
            if c.attr("endElement") == Some(r.instance.as_str()) {
                let ours = c.attr("endConnector").unwrap_or("").to_string();
                let (theirs, conv) = tr.resolve(&ours)?;
                c.set_attr("endConnector", &theirs);
                t = conv.inverse().after(t);
                touched = true;
            }
            if touched {
                set_transform(c, t);
                report.say(format!(
                    "connection {}.{} -> {}.{}{}",
                    c.attr("startElement").unwrap_or("?"),
                    c.attr("startConnector").unwrap_or("?"),
                    c.attr("endElement").unwrap_or("?"),
                    c.attr("endConnector").unwrap_or("?"),
                    if t.is_identity() {
                        String::new()
                    } else {
                        format!(
                            " with LinearTransformation factor {} offset {}",
                            t.factor, t.offset
                        )
                    }
                ));
            }
        }
        // the study's observables: every output of the contract the vendor has
        for l in lines.iter() {
            let e = l.entry;
            let Some(theirs) = &l.vendor else { continue };
            if !matches!(e.causality, "output" | "calculatedParameter")
                || !matches!(e.kind, Kind::Real | Kind::Boolean)
            {
                continue;
            }
            let name = format!("{}.{}", r.instance, e.name);
            if !r.observables {
                annotated.push((name, theirs.clone(), l.conversion));
                continue;
            }
            let mut c = Element::new(
                "ssd:Connection",
                &[
                    ("startElement", &r.instance),
                    ("startConnector", theirs),
                    ("endConnector", &name),
                ],
            );
            set_transform(&mut c, l.conversion);
            connections.push(c);
            system_observables.push((name, e.kind, e.unit));
        }
    }
    // the system's connectors: the observables, in the contract's units
    if !system.elements().any(|e| e.local() == "Connectors") && r.observables {
        system
            .children
            .insert(0, Node::Element(Element::new("ssd:Connectors", &[])));
    }
    if let Some(list) = system.child_mut("Connectors") {
        let prefix = format!("{}.", r.instance);
        list.children.retain(|n| {
            !matches!(n, Node::Element(c) if c.attr("name").is_some_and(|x| x.starts_with(&prefix)))
        });
        for (name, kind, unit) in &system_observables {
            let mut c = Element::new("ssd:Connector", &[("name", name), ("kind", "output")]);
            c.push(type_element(
                *kind,
                (!unit.is_empty()).then_some(*unit),
                None,
            ));
            list.push(c);
        }
    }
    if r.observables {
        report.say(format!(
            "{}: {} observables as system connectors ({}.*)",
            r.instance,
            system_observables.len(),
            r.instance
        ));
    } else {
        report.say(format!(
            "{}: {} observables left out of the system connectors (--no-observables), listed in the SSD's {} annotation: evsim range and the FMPy harness read them through it, other masters ignore it",
            r.instance,
            annotated.len(),
            crate::ssp::STUDY_ANNOTATION
        ));
    }
    let observed: Vec<annotation::Observed> = annotated
        .iter()
        .map(|(name, connector, conversion)| annotation::Observed {
            name,
            element: &r.instance,
            connector,
            conversion: *conversion,
        })
        .collect();
    let given: Vec<crate::ssp::Given> = r
        .given
        .iter()
        .map(|(name, (value, text))| {
            let unit = role
                .entries
                .iter()
                .find(|e| e.name == name)
                .map_or("", |e| e.unit);
            crate::ssp::Given {
                name: format!("{}.{name}", r.instance),
                value: *value,
                unit: unit.to_string(),
                source: format!("{text}, given on evsim swap (the FMU has no {name})"),
            }
        })
        .collect();
    annotation::rewrite(system, &r.instance, &observed, &given);

    // parameter sets: the system's bindings (names qualified by instance), the component's
    let mut bindings = bindings_of(system)?;
    for (src, prefix) in component_bindings {
        bindings.push((src, format!("{}.{prefix}", r.instance)));
    }
    for (src, prefix) in bindings {
        let (set, done) = ssvs
            .get_mut(&src)
            .ok_or_else(|| format!("parameter binding {src} is not in the SSP"))?;
        // an .ssv bound from several .ssd files (variants) is rewritten once
        if !*done {
            rewrite_ssv(set, &prefix, &src, &tr, report)?;
            *done = true;
        }
    }
    Ok(())
}

/// Writes `out` from `ssp` with the replacements; returns what was done.
pub fn swap(ssp: &Path, replacements: &[Replacement], out: &Path) -> Result<SwapReport, String> {
    let mut entries = crate::ssp::read_entries(ssp)?;
    let text = |name: &str, entries: &[(String, Vec<u8>)]| -> Result<String, String> {
        let (_, b) = entries
            .iter()
            .find(|(n, _)| n == name)
            .ok_or_else(|| format!("{}: no {name}", ssp.display()))?;
        String::from_utf8(b.clone()).map_err(|_| format!("{name}: not UTF-8"))
    };
    // SystemStructure.ssd first, then any other .ssd (variants of the system): each gets the
    // same replacement, and the report is of the first
    let mut ssd_names: Vec<String> = entries
        .iter()
        .map(|(n, _)| n.clone())
        .filter(|n| n.ends_with(".ssd") && n != "SystemStructure.ssd")
        .collect();
    ssd_names.insert(0, "SystemStructure.ssd".into());
    let mut ssds = Vec::new();
    for name in &ssd_names {
        ssds.push(parse_xml(&text(name, &entries)?, name)?);
    }
    let mut ssvs = BTreeMap::new();
    for (name, _) in entries.iter().filter(|(n, _)| n.ends_with(".ssv")) {
        ssvs.insert(
            name.clone(),
            (parse_xml(&text(name, &entries)?, name)?, false),
        );
    }
    let mut report = SwapReport::default();
    for r in replacements {
        let vendor = Vendor::open(&r.fmu)?;
        let bytes = std::fs::read(&r.fmu).map_err(|e| format!("{}: {e}", r.fmu.display()))?;
        let file = r
            .fmu
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .ok_or_else(|| format!("{}: not a file", r.fmu.display()))?;
        let entry = format!("resources/{file}");
        match entries.iter().find(|(n, _)| *n == entry) {
            Some((_, old)) if *old != bytes => {
                return Err(format!(
                    "{}: the SSP already has a different {entry}: rename the vendor file",
                    r.fmu.display()
                ))
            }
            Some(_) => {}
            None => entries.push((entry.clone(), bytes)),
        }
        for (k, ssd) in ssds.iter_mut().enumerate() {
            let mut scratch = SwapReport::default();
            let said = if k == 0 { &mut report } else { &mut scratch };
            replace(ssd, &mut ssvs, r, &vendor, &entry, said)
                .map_err(|e| format!("{}: {e}", ssd_names[k]))?;
        }
        for (_, done) in ssvs.values_mut() {
            *done = false;
        }
    }
    // FMUs no component of any .ssd refers to any more
    let mut sources = Vec::new();
    for ssd in &ssds {
        if let Some(els) = ssd.child("System").and_then(|s| s.child("Elements")) {
            sources.extend(
                els.elements()
                    .filter_map(|c| c.attr("source").map(str::to_string)),
            );
        }
    }
    entries.retain(|(n, _)| {
        let unused = n.ends_with(".fmu") && !sources.contains(n);
        if unused {
            report
                .lines
                .push(format!("{n}: removed (no component uses it)"));
        }
        !unused
    });
    for (name, bytes) in entries.iter_mut() {
        if let Some(k) = ssd_names.iter().position(|n| n == name) {
            *bytes = ssds[k].to_document().into_bytes();
        } else if let Some((set, _)) = ssvs.get(name) {
            *bytes = set.to_document().into_bytes();
        }
    }
    packaging::write_zip(out, &entries)?;
    Ok(report)
}
