//! documentation/index.html: the model's own notes plus a table of every variable, from the
//! same declarations as the XML.

use crate::model::Model;
use crate::variables::{value_reference, Access};
use crate::xml::{format_real, start_value};

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

pub fn documentation<M: Model>() -> String {
    let info = &M::INFO;
    let start = M::new();
    let mut rows = String::new();
    for (i, v) in M::variables().iter().enumerate() {
        let (kind, unit, range) = match &v.access {
            Access::Real {
                unit,
                display_unit,
                min,
                max,
                ..
            } => {
                let unit = match display_unit {
                    Some(d) => format!("{unit} (shown in {d})"),
                    None => unit.to_string(),
                };
                let range = match (min.value(), max.value()) {
                    (None, None) => String::new(),
                    (lo, hi) => format!(
                        "{} .. {}",
                        lo.map(format_real).unwrap_or_default(),
                        hi.map(format_real).unwrap_or_default()
                    ),
                };
                ("Real", unit, range)
            }
            Access::Integer { min, max, .. } => (
                "Integer",
                String::new(),
                match (min, max) {
                    (None, None) => String::new(),
                    (lo, hi) => format!(
                        "{} .. {}",
                        lo.map(|x| x.to_string()).unwrap_or_default(),
                        hi.map(|x| x.to_string()).unwrap_or_default()
                    ),
                },
            ),
            Access::Boolean { .. } => ("Boolean", String::new(), String::new()),
            Access::String { .. } => ("String", String::new(), String::new()),
            Access::Enumeration {
                type_name, items, ..
            } => (
                "Enumeration",
                String::new(),
                format!(
                    "{type_name}: {}",
                    items
                        .iter()
                        .enumerate()
                        .map(|(k, it)| format!("{} = {}", k + 1, it.0))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ),
        };
        let start_text = if v.has_start() {
            start_value(v, &start)
        } else {
            String::new()
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{kind} {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name),
            value_reference(M::variables(), i),
            v.causality.as_str(),
            v.variability.as_str(),
            escape(&unit),
            escape(&start_text),
            escape(&range),
            escape(v.description),
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{name}</title>\n\
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto;line-height:1.4}}table{{border-collapse:collapse}}\
td,th{{border:1px solid #ccc;padding:0.2em 0.5em;vertical-align:top}}th{{background:#eee}}code{{white-space:nowrap}}</style>\n\
</head>\n<body>\n<h1>{name} ({id}.fmu)</h1>\n<p>{description}</p>\n<p>FMI 2.0 co-simulation, GUID <code>{guid}</code>, version {version}.</p>\n\
{notes}\n<h2>Variables</h2>\n<p>SI units throughout. Value references are numbered per base type.</p>\n\
<table>\n<tr><th>name</th><th>type / vr</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>range</th><th>description</th></tr>\n\
{rows}</table>\n</body>\n</html>\n",
        name = escape(info.name),
        id = escape(info.identifier),
        description = escape(info.description),
        guid = escape(info.guid),
        version = escape(info.version),
        notes = info.documentation,
    )
}
