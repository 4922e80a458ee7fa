//! documentation/index.html: the model's own notes plus a table of every variable, from the
//! same declarations as the XML.

use crate::model::Model;
use crate::units::UNITS;
use crate::variables::{value_reference, Access, Bound, Causality, Variable};
use fmi_schema::{escape, format_real};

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
            v.value(&start).to_string()
        } else {
            String::new()
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{kind} {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name),
            value_reference(i),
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
{notes}\n<h2>Variables</h2>\n<p>SI units throughout. Value references are the positions in this table, unique across base types.</p>\n\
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

/// The two variable tables of a docs/*.md page, generated from the declarations so that the
/// pages cannot drift from the XML: `inputs and outputs` (every variable that is not a
/// parameter) and `parameters`.
pub fn markdown_tables<M: Model>() -> (String, String) {
    let start = M::new();
    let mut io = String::from("| name | causality | unit | meaning |\n|---|---|---|---|\n");
    let mut params =
        String::from("| name | unit | start | allowed | meaning |\n|---|---|---|---|---|\n");
    for v in M::variables() {
        let meaning = v.description.replace('|', "\\|");
        if v.causality == Causality::Parameter {
            params.push_str(&format!(
                "| `{}` | {} | {} | {} | {meaning} |\n",
                v.name,
                markdown_kind(&v.access),
                markdown_start(v, &start),
                markdown_allowed(&v.access),
            ));
        } else {
            io.push_str(&format!(
                "| `{}` | {} | {} | {meaning} |\n",
                v.name,
                v.causality.as_str(),
                markdown_kind(&v.access),
            ));
        }
    }
    (io, params)
}

/// The unit of a Real, else the type (an enumeration with its items).
fn markdown_kind<M>(access: &Access<M>) -> String {
    match access {
        Access::Real { unit, .. } => unit.to_string(),
        Access::Integer { .. } => "Integer".into(),
        Access::Boolean { .. } => "Boolean".into(),
        Access::String { .. } => "String".into(),
        Access::Enumeration { items, .. } => {
            let names: Vec<&str> = items.iter().map(|it| it.0).collect();
            format!("enum ({})", names.join(", "))
        }
    }
}

/// Six significant digits, in the XML's number style.
fn short(v: f64) -> String {
    let rounded: f64 = format!("{v:.5e}").parse().unwrap_or(v);
    format_real(rounded)
}

fn markdown_start<M>(var: &Variable<M>, model: &M) -> String {
    match &var.access {
        Access::Real {
            get,
            unit,
            display_unit: Some(display),
            ..
        } => {
            let value = get(model);
            let shown = UNITS
                .iter()
                .find(|u| u.name == *unit)
                .and_then(|u| u.display.iter().find(|d| d.name == *display));
            match shown {
                Some(d) if value != 0.0 => {
                    format!(
                        "{} ({} {display})",
                        short(value),
                        short(d.to_display(value))
                    )
                }
                _ => short(value),
            }
        }
        Access::Real { get, .. } => short(get(model)),
        Access::Enumeration { get, items, .. } => {
            let k = get(model);
            match usize::try_from(k - 1).ok().and_then(|i| items.get(i)) {
                Some(item) => format!("`{}`", item.0),
                None => k.to_string(),
            }
        }
        Access::String { get, .. } => format!("\"{}\"", get(model)),
        _ => var.value(model).to_string(),
    }
}

/// The range the runtime enforces when the value is set: `> 0`, `[0, 1]`, `(0, 1]`, ...
fn markdown_allowed<M>(access: &Access<M>) -> String {
    let (lo, hi) = match access {
        Access::Real { min, max, .. } => (*min, *max),
        Access::Integer { min, max, .. } => (
            min.map_or(Bound::None, |x| Bound::Inclusive(x as f64)),
            max.map_or(Bound::None, |x| Bound::Inclusive(x as f64)),
        ),
        _ => (Bound::None, Bound::None),
    };
    // (operator alone, bracket in an interval, value)
    let lower = match lo {
        Bound::Inclusive(x) => Some((">=", "[", short(x))),
        Bound::Exclusive(x) => Some((">", "(", short(x))),
        Bound::None => None,
    };
    let upper = match hi {
        Bound::Inclusive(x) => Some(("<=", "]", short(x))),
        Bound::Exclusive(x) => Some(("<", ")", short(x))),
        Bound::None => None,
    };
    match (lower, upper) {
        (None, None) => String::new(),
        (Some((op, _, x)), None) | (None, Some((op, _, x))) => format!("{op} {x}"),
        (Some((_, open, x)), Some((_, close, y))) => format!("{open}{x}, {y}{close}"),
    }
}

const GENERATED_IO: (&str, &str) = (
    "<!-- generated: inputs and outputs (UPDATE_DOCS=1 cargo test regenerates) -->",
    "<!-- end of generated inputs and outputs -->",
);
const GENERATED_PARAMETERS: (&str, &str) = (
    "<!-- generated: parameters (UPDATE_DOCS=1 cargo test regenerates) -->",
    "<!-- end of generated parameters -->",
);

/// Checks that the variable tables of `page` (a docs/*.md file, between the generated
/// markers) are the ones the declarations give; with UPDATE_DOCS set, rewrites them first.
pub fn check_committed_docs<M: Model>(page: &str) -> Result<(), String> {
    let committed = std::fs::read_to_string(page).map_err(|e| format!("{page}: {e}"))?;
    let (io, params) = markdown_tables::<M>();
    let mut text = committed.clone();
    for ((begin, end), table) in [(GENERATED_IO, io), (GENERATED_PARAMETERS, params)] {
        let (Some(b), Some(e)) = (text.find(begin), text.find(end)) else {
            return Err(format!("{page}: no '{begin}' ... '{end}' block"));
        };
        let from = b + begin.len();
        if e < from {
            return Err(format!("{page}: '{end}' comes before '{begin}'"));
        }
        text.replace_range(from..e, &format!("\n{table}"));
    }
    if std::env::var_os("UPDATE_DOCS").is_some() {
        std::fs::write(page, &text).map_err(|e| format!("{page}: {e}"))?;
        return Ok(());
    }
    if text == committed {
        Ok(())
    } else {
        Err(format!(
            "{page}: the variable tables differ from the declarations; regenerate them with UPDATE_DOCS=1 cargo test"
        ))
    }
}
