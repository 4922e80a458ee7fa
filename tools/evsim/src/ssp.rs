//! The system file dist/Mamba.ssp (SSP 1.0): SystemStructure.ssd with the five instances and
//! the connections of interface.md, the FMUs under resources/, and the parameter sets as .ssv
//! files. The SSD is the one description of the wiring: the runners read it back.

use crate::contract::{Conversion, Dimension};
use crate::md::{self, Kind, ModelDescription};
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Instances of the Mamba system: (name, modelIdentifier).
pub const INSTANCES: &[(&str, &str)] = &[
    ("driver", "Driver"),
    ("motor_1", "MotorDrive"),
    ("motor_2", "MotorDrive"),
    ("vehicle", "Vehicle"),
    ("battery", "Battery"),
];

/// Connections of interface.md: (from instance, output, to instance, input).
pub const CONNECTIONS: &[(&str, &str, &str, &str)] = &[
    ("driver", "T_ref", "motor_1", "T_ref"),
    ("driver", "T_ref", "motor_2", "T_ref"),
    ("driver", "T_brake", "vehicle", "T_brake"),
    ("driver", "grade", "vehicle", "grade"),
    ("vehicle", "v", "driver", "v"),
    ("vehicle", "w_motor_1", "motor_1", "w_rotor"),
    ("vehicle", "w_motor_2", "motor_2", "w_rotor"),
    ("motor_1", "T_shaft", "vehicle", "T_motor_1"),
    ("motor_2", "T_shaft", "vehicle", "T_motor_2"),
    ("motor_1", "i_dc", "battery", "i_load_1"),
    ("motor_2", "i_dc", "battery", "i_load_2"),
    ("battery", "v_bus", "motor_1", "v_dc"),
    ("battery", "v_bus", "motor_2", "v_dc"),
    ("battery", "soc", "driver", "soc"),
    ("battery", "depleted", "driver", "depleted"),
];

/// A parameter value as written in an .ssv file.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
    /// An enumeration item, by name.
    Enumeration(String),
}

/// A parameter set shipped in the SSP: name, description, (instance.parameter, value).
pub type ParameterSetSpec = (&'static str, &'static str, Vec<(&'static str, Value)>);

/// The parameter sets shipped in the SSP.
pub fn parameter_sets() -> Vec<ParameterSetSpec> {
    use Value::*;
    // The driver decides when a run ends (its stop_on); the battery keeps integrating and
    // raises its flag, so every end condition is judged in one place.
    let common = || {
        vec![
            ("battery.stop_on_depletion", Boolean(false)),
            ("motor_1.voltage_limit", Enumeration("seed".into())),
            ("motor_2.voltage_limit", Enumeration("seed".into())),
        ]
    };
    let mut seed = common();
    seed.extend([
        ("driver.extra_high", Boolean(false)),
        ("driver.css_speed", Real(80.0 / 3.6)),
        ("driver.stop_on", Enumeration("depletion".into())),
    ]);
    let mut wltp = common();
    wltp.extend([
        ("driver.extra_high", Boolean(true)),
        ("driver.css_speed", Real(100.0 / 3.6)),
        ("driver.stop_on", Enumeration("either".into())),
    ]);
    vec![
        (
            "mamba-seed",
            "The original study: three-phase WLTC in the dynamic segments and the consecutive procedure, CSS at 80 km/h, stop at end of discharge",
            seed,
        ),
        (
            "mamba-wltp",
            "The current regulation: four-phase WLTC class 3b, CSS at 100 km/h, stop at end of discharge or the break-off criterion",
            wltp,
        ),
    ]
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn kind_element(kind: Kind) -> &'static str {
    match kind {
        Kind::Real => "ssc:Real",
        Kind::Integer => "ssc:Integer",
        Kind::Boolean => "ssc:Boolean",
        Kind::String => "ssc:String",
        Kind::Enumeration => "ssc:Enumeration",
    }
}

/// SystemStructure.ssd for the given model descriptions (by modelIdentifier).
pub fn system_structure(models: &BTreeMap<String, ModelDescription>) -> Result<String, String> {
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str("<ssd:SystemStructureDescription xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\" version=\"1.0\" name=\"Mamba\">\n");
    x.push_str("  <ssd:System name=\"Mamba\" description=\"Mamba battery-electric car: driver, two motor drives, vehicle, battery\">\n");
    x.push_str("    <ssd:Elements>\n");
    for (instance, id) in INSTANCES {
        let md = models
            .get(*id)
            .ok_or_else(|| format!("no FMU {id} for instance {instance}"))?;
        x.push_str(&format!(
            "      <ssd:Component name=\"{instance}\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/{id}.fmu\">\n        <ssd:Connectors>\n"
        ));
        for v in &md.variables {
            let kind = match v.causality.as_str() {
                "input" | "output" | "parameter" | "calculatedParameter" => v.causality.as_str(),
                _ => continue,
            };
            let ty = match (&v.kind, &v.declared_type) {
                (Kind::Enumeration, Some(t)) => format!("<ssc:Enumeration name=\"{}\"/>", esc(t)),
                (Kind::Real, _) => match &v.unit {
                    Some(u) => format!("<ssc:Real unit=\"{}\"/>", esc(u)),
                    None => "<ssc:Real/>".into(),
                },
                (k, _) => format!("<{}/>", kind_element(*k)),
            };
            x.push_str(&format!(
                "          <ssd:Connector name=\"{}\" kind=\"{kind}\">{ty}</ssd:Connector>\n",
                esc(&v.name)
            ));
        }
        x.push_str("        </ssd:Connectors>\n      </ssd:Component>\n");
    }
    x.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    for (from, out, to, inp) in CONNECTIONS {
        x.push_str(&format!(
            "      <ssd:Connection startElement=\"{from}\" startConnector=\"{out}\" endElement=\"{to}\" endConnector=\"{inp}\"/>\n"
        ));
    }
    x.push_str("    </ssd:Connections>\n    <ssd:ParameterBindings>\n");
    for (name, _, _) in parameter_sets() {
        x.push_str(&format!(
            "      <ssd:ParameterBinding source=\"resources/{name}.ssv\"/>\n"
        ));
    }
    x.push_str("    </ssd:ParameterBindings>\n  </ssd:System>\n");
    x.push_str("  <ssd:DefaultExperiment startTime=\"0\"/>\n</ssd:SystemStructureDescription>\n");
    Ok(x)
}

/// One .ssv parameter set.
pub fn parameter_values(name: &str, description: &str, values: &[(&str, Value)]) -> String {
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str(&format!(
        "<ssv:ParameterSet xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" version=\"1.0\" name=\"{}\" description=\"{}\">\n  <ssv:Parameters>\n",
        esc(name),
        esc(description)
    ));
    for (pname, value) in values {
        let v = match value {
            Value::Real(r) => format!("<ssv:Real value=\"{}\"/>", fmt_real(*r)),
            Value::Integer(i) => format!("<ssv:Integer value=\"{i}\"/>"),
            Value::Boolean(b) => format!("<ssv:Boolean value=\"{b}\"/>"),
            Value::String(s) => format!("<ssv:String value=\"{}\"/>", esc(s)),
            Value::Enumeration(s) => format!("<ssv:Enumeration value=\"{}\"/>", esc(s)),
        };
        x.push_str(&format!(
            "    <ssv:Parameter name=\"{}\">{v}</ssv:Parameter>\n",
            esc(pname)
        ));
    }
    x.push_str("  </ssv:Parameters>\n</ssv:ParameterSet>\n");
    x
}

fn fmt_real(v: f64) -> String {
    format!("{v:?}")
}

/// Entries of Mamba.ssp from the packaged FMUs in `dist`.
pub fn ssp_entries(dist: &Path) -> Result<Vec<(String, Vec<u8>)>, String> {
    let mut models = BTreeMap::new();
    let mut entries = Vec::new();
    let mut ids: Vec<&str> = INSTANCES.iter().map(|(_, id)| *id).collect();
    ids.sort();
    ids.dedup();
    for id in ids {
        let path = dist.join(format!("{id}.fmu"));
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let xml = read_zip_entry(&bytes, "modelDescription.xml")
            .map_err(|e| format!("{}: {e}", path.display()))?;
        models.insert(id.to_string(), md::parse(&String::from_utf8_lossy(&xml))?);
        entries.push((format!("resources/{id}.fmu"), bytes));
    }
    entries.push((
        "SystemStructure.ssd".into(),
        system_structure(&models)?.into_bytes(),
    ));
    for (name, description, values) in parameter_sets() {
        entries.push((
            format!("resources/{name}.ssv"),
            parameter_values(name, description, &values).into_bytes(),
        ));
    }
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(entries)
}

pub fn read_zip_entry(archive: &[u8], name: &str) -> Result<Vec<u8>, String> {
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(archive))
        .map_err(|e| format!("not a zip archive: {e}"))?;
    let mut file = zip
        .by_name(name)
        .map_err(|_| format!("no {name} in the archive"))?;
    let mut out = Vec::new();
    file.read_to_end(&mut out).map_err(|e| e.to_string())?;
    Ok(out)
}

/// Extracts a zip archive into `dir` (entries with absolute or parent paths are refused).
pub fn extract(archive: &Path, dir: &Path) -> Result<(), String> {
    let file = std::fs::File::open(archive).map_err(|e| format!("{}: {e}", archive.display()))?;
    let mut zip = zip::ZipArchive::new(file)
        .map_err(|e| format!("{}: not a zip archive: {e}", archive.display()))?;
    for i in 0..zip.len() {
        let mut entry = zip
            .by_index(i)
            .map_err(|e| format!("{}: {e}", archive.display()))?;
        let rel: PathBuf = entry
            .enclosed_name()
            .ok_or_else(|| format!("{}: unsafe entry name {}", archive.display(), entry.name()))?;
        let target = dir.join(rel);
        if entry.is_dir() {
            std::fs::create_dir_all(&target).map_err(|e| format!("{}: {e}", target.display()))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        }
        let mut out =
            std::fs::File::create(&target).map_err(|e| format!("{}: {e}", target.display()))?;
        std::io::copy(&mut entry, &mut out).map_err(|e| format!("{}: {e}", target.display()))?;
        out.flush().map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// What a master needs from SystemStructure.ssd.
#[derive(Clone, Debug, Default)]
pub struct SystemStructure {
    /// (instance name, FMU path inside the SSP)
    pub components: Vec<(String, String)>,
    /// (from instance, output, to instance, input)
    pub connections: Vec<(String, String, String, String)>,
    /// .ssv paths inside the SSP
    pub parameter_bindings: Vec<String>,
    /// Per connection, in the order of `connections`: value set at the end = factor *
    /// value read at the start + offset (ssc:LinearTransformation, or the unit conversion
    /// between the connectors' ssd:Units; identity when there is neither).
    pub transforms: Vec<Conversion>,
    /// Connections to the system's own connectors (no endElement): the observables a
    /// master reads by the system connector's name (`instance.variable`) rather than from
    /// the component. (system connector, from instance, output, transform)
    pub observables: Vec<(String, String, String, Conversion)>,
}

/// A connection as written, before it is sorted into links and observables.
#[derive(Default)]
struct RawConnection {
    ends: [Option<String>; 4],
    transform: Option<Conversion>,
    suppress_unit_conversion: bool,
}

fn attributes(e: &quick_xml::events::BytesStart) -> BTreeMap<String, String> {
    e.attributes()
        .filter_map(|a| a.ok())
        .map(|a| {
            let key = String::from_utf8_lossy(a.key.local_name().as_ref()).into_owned();
            let value = a
                .unescape_value()
                .map(|v| v.into_owned())
                .unwrap_or_default();
            (key, value)
        })
        .collect()
}

pub fn parse_ssd(xml: &str) -> Result<SystemStructure, String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut ssd = SystemStructure::default();
    let mut depth_in_component = 0usize;
    let mut element = String::new(); // the component whose connectors are being read ("" = system)
    let mut connector: Option<String> = None;
    let mut units: BTreeMap<(String, String), String> = BTreeMap::new();
    let mut definitions: BTreeMap<String, (Dimension, f64, f64)> = BTreeMap::new();
    let mut unit: Option<String> = None;
    let mut raw: Vec<RawConnection> = Vec::new();
    let mut in_connection = false;
    loop {
        let event = reader
            .read_event()
            .map_err(|e| format!("SystemStructure.ssd: {e}"))?;
        let (e, empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(e) => {
                match e.local_name().as_ref() {
                    b"Component" => {
                        depth_in_component = depth_in_component.saturating_sub(1);
                        element.clear();
                    }
                    b"Connection" => in_connection = false,
                    b"Connector" => connector = None,
                    b"Unit" => unit = None,
                    _ => {}
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let a = attributes(e);
        let need = |key: &str| {
            a.get(key).cloned().ok_or_else(|| {
                format!(
                    "SystemStructure.ssd: <{}> lacks {key}",
                    String::from_utf8_lossy(e.local_name().as_ref())
                )
            })
        };
        match e.local_name().as_ref() {
            b"Component" => {
                ssd.components.push((need("name")?, need("source")?));
                if !empty {
                    depth_in_component += 1;
                    element = need("name")?;
                }
            }
            b"Connector" if !empty => connector = Some(need("name")?),
            b"Real" => {
                if let (Some(c), Some(u)) = (&connector, a.get("unit")) {
                    units.insert((element.clone(), c.clone()), u.clone());
                }
            }
            b"Unit" => {
                let name = need("name")?;
                definitions.insert(name.clone(), ([0; 8], 1.0, 0.0));
                unit = Some(name);
            }
            b"BaseUnit" => {
                if let Some(d) = unit.as_ref().and_then(|u| definitions.get_mut(u)) {
                    for (k, key) in ["kg", "m", "s", "A", "K", "mol", "cd", "rad"]
                        .iter()
                        .enumerate()
                    {
                        if let Some(v) = a.get(*key) {
                            d.0[k] = v.trim().parse().map_err(|_| {
                                format!("SystemStructure.ssd: BaseUnit {key}=\"{v}\"")
                            })?;
                        }
                    }
                    let num = |k: &str, def: f64| {
                        a.get(k).map_or(Ok(def), |v| {
                            v.trim()
                                .parse::<f64>()
                                .map_err(|_| format!("SystemStructure.ssd: BaseUnit {k}=\"{v}\""))
                        })
                    };
                    d.1 = num("factor", 1.0)?;
                    d.2 = num("offset", 0.0)?;
                }
            }
            b"Connection" => {
                raw.push(RawConnection {
                    ends: [
                        a.get("startElement").cloned(),
                        Some(need("startConnector")?),
                        a.get("endElement").cloned(),
                        Some(need("endConnector")?),
                    ],
                    transform: None,
                    suppress_unit_conversion: a
                        .get("suppressUnitConversion")
                        .is_some_and(|v| v == "true" || v == "1"),
                });
                in_connection = !empty;
            }
            b"LinearTransformation" if in_connection => {
                let num = |k: &str, def: f64| {
                    a.get(k).map_or(Ok(def), |v| {
                        v.trim().parse::<f64>().map_err(|_| {
                            format!("SystemStructure.ssd: LinearTransformation {k}=\"{v}\" is not a number")
                        })
                    })
                };
                let t = Conversion {
                    factor: num("factor", 1.0)?,
                    offset: num("offset", 0.0)?,
                };
                raw.last_mut().expect("in a connection").transform = Some(t);
            }
            other if in_connection && other.ends_with(b"Transformation") => {
                let c = raw.last().expect("in a connection");
                return Err(format!(
                    "SystemStructure.ssd: connection {}.{} -> {}.{}: ssc:{} is not supported (only ssc:LinearTransformation on Real connections)",
                    c.ends[0].as_deref().unwrap_or(""),
                    c.ends[1].as_deref().unwrap_or(""),
                    c.ends[2].as_deref().unwrap_or(""),
                    c.ends[3].as_deref().unwrap_or(""),
                    String::from_utf8_lossy(other)
                ));
            }
            b"ParameterBinding" if depth_in_component == 0 => {
                if let Some(source) = a.get("source") {
                    ssd.parameter_bindings.push(source.clone());
                }
            }
            _ => {}
        }
    }
    for c in raw {
        let [from, out, to, inp] = c.ends;
        let (out, inp) = (out.expect("required"), inp.expect("required"));
        let what = format!(
            "connection {}.{out} -> {}.{inp}",
            from.as_deref().unwrap_or("(system)"),
            to.as_deref().unwrap_or("(system)")
        );
        let from = from.ok_or_else(|| {
            format!("SystemStructure.ssd: {what}: connections from the system's own connectors are not supported")
        })?;
        // Units: an explicit transformation, or the conversion between the connectors'
        // declared units, never both (SSP leaves their order to the tool: say so instead).
        let start_unit = units.get(&(from.clone(), out.clone()));
        let end_unit = units.get(&(to.clone().unwrap_or_default(), inp.clone()));
        let mut t = c.transform.unwrap_or(Conversion::IDENTITY);
        if let (Some(u), Some(v), false) = (start_unit, end_unit, c.suppress_unit_conversion) {
            if u != v {
                if c.transform.is_some() {
                    return Err(format!("SystemStructure.ssd: {what}: a LinearTransformation between connectors of different units ({u}, {v}) without suppressUnitConversion=\"true\" is ambiguous; evsim does not guess the order"));
                }
                let (du, dv) = match (definitions.get(u), definitions.get(v)) {
                    (Some(du), Some(dv)) => (du, dv),
                    _ => return Err(format!("SystemStructure.ssd: {what}: connector units {u} and {v} differ and ssd:Units does not define both")),
                };
                if du.0 != dv.0 {
                    return Err(format!("SystemStructure.ssd: {what}: connector units {u} and {v} have different dimensions"));
                }
                let to_base = Conversion {
                    factor: du.1,
                    offset: du.2,
                };
                let from_base = Conversion {
                    factor: dv.1,
                    offset: dv.2,
                }
                .inverse();
                t = from_base.after(to_base);
            }
        }
        match to {
            Some(to) => {
                ssd.connections.push((from, out, to, inp));
                ssd.transforms.push(t);
            }
            None => ssd.observables.push((inp, from, out, t)),
        }
    }
    Ok(ssd)
}

/// A parsed .ssv: its name and (parameter name, value).
#[derive(Clone, Debug)]
pub struct ParameterSet {
    pub name: String,
    pub values: Vec<(String, Value)>,
}

pub fn parse_ssv(xml: &str, file: &str) -> Result<ParameterSet, String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut set = ParameterSet {
        name: String::new(),
        values: Vec::new(),
    };
    let mut current: Option<String> = None;
    loop {
        let event = reader.read_event().map_err(|e| format!("{file}: {e}"))?;
        let e = match &event {
            Event::Start(e) | Event::Empty(e) => e,
            Event::Eof => break,
            _ => continue,
        };
        let a = attributes(e);
        let value = || {
            a.get("value")
                .cloned()
                .ok_or_else(|| format!("{file}: a value element lacks its value attribute"))
        };
        let parsed = match e.local_name().as_ref() {
            b"ParameterSet" => {
                set.name = a.get("name").cloned().unwrap_or_default();
                None
            }
            b"Parameter" => {
                current = a.get("name").cloned();
                None
            }
            b"Real" => {
                Some(Value::Real(value()?.trim().parse().map_err(|_| {
                    format!("{file}: {:?}: not a number", current)
                })?))
            }
            b"Integer" => {
                Some(Value::Integer(value()?.trim().parse().map_err(|_| {
                    format!("{file}: {:?}: not an integer", current)
                })?))
            }
            b"Boolean" => Some(Value::Boolean(matches!(value()?.trim(), "true" | "1"))),
            b"String" => Some(Value::String(value()?)),
            b"Enumeration" => Some(Value::Enumeration(value()?)),
            _ => None,
        };
        if let Some(v) = parsed {
            let name = current
                .take()
                .ok_or_else(|| format!("{file}: a value outside a <Parameter name=...>"))?;
            set.values.push((name, v));
        }
    }
    if set.name.is_empty() {
        return Err(format!("{file}: ParameterSet has no name"));
    }
    Ok(set)
}

#[cfg(test)]
mod transformation_tests {
    use super::*;

    fn ssd(connections: &str) -> String {
        format!(
            r#"<ssd:SystemStructureDescription xmlns:ssd="d" xmlns:ssc="c" version="1.0" name="t"><ssd:System name="t">
            <ssd:Elements>
              <ssd:Component name="a" source="resources/A.fmu"><ssd:Connectors>
                <ssd:Connector name="e_wh" kind="output"><ssc:Real unit="Wh"/></ssd:Connector>
                <ssd:Connector name="t_c" kind="output"><ssc:Real unit="degC"/></ssd:Connector>
                <ssd:Connector name="p_kw" kind="output"><ssc:Real unit="kW"/></ssd:Connector>
              </ssd:Connectors></ssd:Component>
              <ssd:Component name="b" source="resources/B.fmu"><ssd:Connectors>
                <ssd:Connector name="e" kind="input"><ssc:Real unit="J"/></ssd:Connector>
                <ssd:Connector name="t" kind="input"><ssc:Real unit="K"/></ssd:Connector>
              </ssd:Connectors></ssd:Component>
            </ssd:Elements>
            <ssd:Connections>{connections}</ssd:Connections>
            </ssd:System>
            <ssd:Units>
              <ssc:Unit name="Wh"><ssc:BaseUnit kg="1" m="2" s="-2" factor="3600"/></ssc:Unit>
              <ssc:Unit name="J"><ssc:BaseUnit kg="1" m="2" s="-2"/></ssc:Unit>
              <ssc:Unit name="kW"><ssc:BaseUnit kg="1" m="2" s="-3" factor="1000"/></ssc:Unit>
              <ssc:Unit name="degC"><ssc:BaseUnit K="1" offset="273.15"/></ssc:Unit>
              <ssc:Unit name="K"><ssc:BaseUnit K="1"/></ssc:Unit>
            </ssd:Units></ssd:SystemStructureDescription>"#
        )
    }

    #[test]
    fn transformations_unit_conversions_and_observables() {
        let s = parse_ssd(&ssd(r#"
            <ssd:Connection startElement="a" startConnector="e_wh" endElement="b" endConnector="e" suppressUnitConversion="true"><ssc:LinearTransformation factor="2" offset="1"/></ssd:Connection>
            <ssd:Connection startElement="a" startConnector="e_wh" endElement="b" endConnector="e"/>
            <ssd:Connection startElement="a" startConnector="t_c" endElement="b" endConnector="t"/>
            <ssd:Connection startElement="a" startConnector="e_wh" endConnector="a.E"><ssc:LinearTransformation factor="3600"/></ssd:Connection>"#))
        .unwrap();
        assert_eq!(s.connections.len(), 3);
        assert_eq!(
            s.transforms[0],
            Conversion {
                factor: 2.0,
                offset: 1.0
            }
        );
        assert_eq!(
            s.transforms[1],
            Conversion {
                factor: 3600.0,
                offset: 0.0
            }
        ); // by ssd:Units
        assert!((s.transforms[2].apply(20.0) - 293.15).abs() < 1e-12);
        assert_eq!(s.observables.len(), 1);
        let (name, from, out, t) = &s.observables[0];
        assert_eq!(
            (name.as_str(), from.as_str(), out.as_str(), t.factor),
            ("a.E", "a", "e_wh", 3600.0)
        );
    }

    #[test]
    fn what_is_not_supported_is_refused_by_name() {
        let refused = |c: &str| parse_ssd(&ssd(c)).unwrap_err();
        let e = refused(
            r#"<ssd:Connection startElement="a" startConnector="p_kw" endElement="b" endConnector="e"/>"#,
        );
        assert!(
            e.contains("a.p_kw -> b.e") && e.contains("different dimensions"),
            "{e}"
        );
        let e = refused(
            r#"<ssd:Connection startElement="a" startConnector="e_wh" endElement="b" endConnector="e"><ssc:LinearTransformation factor="2"/></ssd:Connection>"#,
        );
        assert!(
            e.contains("ambiguous") && e.contains("suppressUnitConversion"),
            "{e}"
        );
        let e = refused(
            r#"<ssd:Connection startElement="a" startConnector="e_wh" endElement="b" endConnector="e" suppressUnitConversion="true"><ssc:BooleanMappingTransformation/></ssd:Connection>"#,
        );
        assert!(
            e.contains("BooleanMappingTransformation is not supported"),
            "{e}"
        );
        let e = refused(r#"<ssd:Connection startConnector="x" endElement="b" endConnector="e"/>"#);
        assert!(
            e.contains("from the system's own connectors are not supported"),
            "{e}"
        );
    }
}
