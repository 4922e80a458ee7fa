//! The system file dist/Mamba.ssp (SSP 1.0): SystemStructure.ssd with the five instances and
//! the connections of interface.md, the FMUs under resources/, and the parameter sets as .ssv
//! files. The SSD is the one description of the wiring: the runners read it back.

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
    loop {
        let event = reader
            .read_event()
            .map_err(|e| format!("SystemStructure.ssd: {e}"))?;
        let (e, empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(e) => {
                if e.local_name().as_ref() == b"Component" {
                    depth_in_component = depth_in_component.saturating_sub(1);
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
                }
            }
            b"Connection" => ssd.connections.push((
                need("startElement")?,
                need("startConnector")?,
                need("endElement")?,
                need("endConnector")?,
            )),
            b"ParameterBinding" if depth_in_component == 0 => {
                if let Some(source) = a.get("source") {
                    ssd.parameter_bindings.push(source.clone());
                }
            }
            _ => {}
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
