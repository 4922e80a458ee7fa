//! Values with units on the command line: `vehicle.m=900kg`, `vehicle.tyre.pressure=2.5bar`,
//! `driver.css_speed=100km/h`.
//!
//! A Real parameter takes a number, optionally followed by a unit (with or without a space).
//! The unit must be the variable's declared unit or one of the DisplayUnits the FMU's
//! modelDescription gives that unit (FMI 2.0: value in the display unit = factor * value +
//! offset, so the value is (x - offset) / factor); nothing else is guessed, not even SI
//! prefixes the model does not declare, so that a value means what the model says it means.
//! A bare number is in the declared unit, as before.
//!
//! A converted value is the double within 2 ulps of (x - offset) / factor that has the
//! shortest decimal form: a factor such as bar's 1e-5 or kWh's 2.7777777777777776e-7 has no
//! exact binary form, and the plain quotient gives 2.5 bar = 249999.99999999997 Pa and 1 kWh =
//! 3600000.0000000005 J where 250000 and 3600000 are meant; 100 km/h stays 100 / 3.6 =
//! 27.77777777777778 m/s (no shorter decimal is that close).

use crate::ssp::Value;
use fmi_import::md::{Kind, ModelDescription, ScalarVariable, Unit};

/// The units a Real variable accepts: its declared unit first, then that unit's display units.
pub fn accepted_units<'a>(md: &'a ModelDescription, sv: &'a ScalarVariable) -> Vec<&'a str> {
    let Some(unit) = sv.unit.as_deref() else {
        return Vec::new();
    };
    unit_names(unit, md.unit(unit))
}

/// `unit` and the display units of its definition (if the FMU gives one).
fn unit_names<'a>(unit: &'a str, definition: Option<&'a Unit>) -> Vec<&'a str> {
    let display = definition.map_or(&[][..], |u| &u.display_units[..]);
    std::iter::once(unit)
        .chain(display.iter().map(|d| d.name.as_str()))
        .collect()
}

/// Splits `900kg`, `900 kg` or `900` into the number and the unit (None for a bare number);
/// None if the text does not start with a number.
pub fn split(text: &str) -> Option<(f64, Option<&str>)> {
    let text = text.trim();
    if let Ok(x) = text.parse::<f64>() {
        return Some((x, None));
    }
    // the longest prefix that is a number; the rest is the unit, which starts with a letter
    // or % (so that `1,200` is no number with the unit `,200`)
    (1..text.len())
        .rev()
        .filter(|&i| text.is_char_boundary(i))
        .find_map(|i| {
            let x = text[..i].trim_end().parse::<f64>().ok()?;
            let unit = text[i..].trim();
            let first = unit.chars().next()?;
            (first.is_alphabetic() || first == '%').then_some((x, Some(unit)))
        })
}

/// The double within 2 ulps of `q` with the shortest decimal form (the closest to `q` among
/// equally short ones).
fn shortest_near(q: f64) -> f64 {
    if !q.is_finite() || q == 0.0 {
        return q;
    }
    let bits = q.to_bits() as i64;
    (-2i64..=2)
        .map(|k| f64::from_bits((bits + k) as u64))
        .filter(|c| c.is_finite() && c.signum() == q.signum())
        .min_by_key(|c| {
            (
                format!("{c:e}").len(),
                (c.to_bits() as i64 - bits).unsigned_abs(),
            )
        })
        .unwrap_or(q)
}

fn units_phrase(units: &[&str]) -> String {
    match units.split_last() {
        None => "no unit".into(),
        Some((last, [])) => last.to_string(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// `text` (a number, optionally with a unit) as a value in the declared unit of the Real
/// variable `sv`; `qualified` names it in errors.
pub fn real_in_unit(
    md: &ModelDescription,
    sv: &ScalarVariable,
    qualified: &str,
    text: &str,
) -> Result<f64, String> {
    let declared = sv.unit.as_deref();
    in_unit(declared, declared.and_then(|u| md.unit(u)), qualified, text)
}

/// `text` as a value in the unit `declared` (None: a plain number), accepting that unit's
/// display units as `definition` gives them: what `--set` accepts for a variable of that
/// unit, also for values that are no FMU variable (a datasheet's).
pub fn in_unit(
    declared: Option<&str>,
    definition: Option<&Unit>,
    qualified: &str,
    text: &str,
) -> Result<f64, String> {
    let units = declared.map_or_else(Vec::new, |u| unit_names(u, definition));
    let (x, unit) = split(text).ok_or_else(|| match units.first() {
        Some(u) => format!(
            "{qualified} = '{}' is not a number (a number in {u}, or with one of its units: {})",
            text.trim(),
            units_phrase(&units)
        ),
        None => format!("{qualified} = '{}' is not a number", text.trim()),
    })?;
    let Some(unit) = unit else {
        return Ok(x);
    };
    if declared == Some(unit) {
        return Ok(x);
    }
    match definition.and_then(|u| u.display_units.iter().find(|d| d.name == unit)) {
        Some(d) if !units.is_empty() => Ok(shortest_near((x - d.offset) / d.factor)),
        _ if units.is_empty() => Err(format!(
            "{qualified} = '{}': {qualified} has no unit; give a bare number",
            text.trim()
        )),
        _ => Err(format!(
            "{qualified} = '{}': the unit '{unit}' is not accepted; {qualified} takes {}{}",
            text.trim(),
            units_phrase(&units),
            crate::suggest::did_you_mean_name(unit, units.iter().copied())
        )),
    }
}

/// The value of `--set qualified=text` for the variable `sv` of `md`, by its type: a Real
/// with an optional unit (see the module), an integer, `true`/`false` (or 1/0), a string,
/// an enumeration item (by name, or its value).
pub fn parse_value(
    md: &ModelDescription,
    sv: &ScalarVariable,
    qualified: &str,
    text: &str,
) -> Result<Value, String> {
    let text = text.trim();
    let bad = |what: &str| format!("{qualified} = '{text}' is not {what}");
    Ok(match sv.kind {
        Kind::Real => Value::Real(real_in_unit(md, sv, qualified, text)?),
        Kind::Integer => Value::Integer(text.parse().map_err(|_| bad("an integer"))?),
        Kind::Boolean => Value::Boolean(match text {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return Err(bad("true or false")),
        }),
        Kind::String => Value::String(text.to_string()),
        Kind::Enumeration => {
            let items = sv
                .declared_type
                .as_deref()
                .and_then(|t| md.enumeration_items(t))
                .unwrap_or(&[]);
            let names: Vec<&str> = items.iter().map(|i| i.name.as_str()).collect();
            if !names.is_empty() && !names.contains(&text) && text.parse::<i32>().is_err() {
                return Err(format!(
                    "{}{}",
                    bad(&format!("one of {}", names.join(", "))),
                    crate::suggest::did_you_mean_name(text, names.iter().copied())
                ));
            }
            Value::Enumeration(text.to_string())
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const XML: &str = r#"<fmiModelDescription fmiVersion="2.0" modelName="V" guid="g">
  <CoSimulation modelIdentifier="V"/>
  <UnitDefinitions>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/><DisplayUnit name="km/h" factor="3.6"/></Unit>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/><DisplayUnit name="bar" factor="1e-5"/><DisplayUnit name="kPa" factor="0.001"/></Unit>
    <Unit name="K"><BaseUnit K="1"/><DisplayUnit name="degC" offset="-273.15"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions><SimpleType name="P"><Enumeration><Item name="wltc" value="1"/><Item name="city" value="2"/></Enumeration></SimpleType></TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="m" valueReference="0" causality="parameter"><Real unit="kg" start="657"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="1" causality="parameter"><Real unit="m/s" displayUnit="km/h"/></ScalarVariable>
    <ScalarVariable name="p" valueReference="2" causality="parameter"><Real unit="Pa"/></ScalarVariable>
    <ScalarVariable name="T" valueReference="3" causality="parameter"><Real unit="K"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="4" causality="parameter"><Real/></ScalarVariable>
    <ScalarVariable name="procedure" valueReference="5" causality="parameter"><Enumeration declaredType="P"/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;

    fn value(name: &str, text: &str) -> Result<f64, String> {
        let md = fmi_import::md::parse(XML).unwrap();
        let sv = md.variable(name).unwrap();
        real_in_unit(&md, sv, &format!("x.{name}"), text)
    }

    #[test]
    fn declared_and_display_units() {
        assert_eq!(value("m", "900").unwrap(), 900.0);
        assert_eq!(value("m", "900kg").unwrap(), 900.0);
        assert_eq!(value("m", " 900 kg ").unwrap(), 900.0);
        assert_eq!(value("m", "9e2kg").unwrap(), 900.0);
        // bitwise the quotient, as the FMU will read it back
        assert_eq!(
            value("v", "100km/h").unwrap().to_bits(),
            (100.0f64 / 3.6).to_bits()
        );
        assert_eq!(value("v", "27.5m/s").unwrap(), 27.5);
        // 2.5 / 1e-5 is 249999.99999999997: the shortest decimal within 2 ulps is meant
        assert_eq!(value("p", "2.5bar").unwrap(), 250000.0);
        assert_eq!(value("p", "250kPa").unwrap(), 250000.0);
        assert_eq!(value("p", "1.013bar").unwrap(), 101300.0);
        assert_eq!(value("T", "20degC").unwrap(), 20.0 + 273.15);
    }

    #[test]
    fn the_shortest_decimal_within_two_ulps() {
        assert_eq!(shortest_near(2.5 / 1e-5), 250000.0);
        assert_eq!(shortest_near(1.0 / 2.7777777777777776e-7), 3600000.0);
        assert_eq!(shortest_near(100.0 / 3.6), 100.0 / 3.6);
        assert_eq!(shortest_near(-2.5 / 1e-5), -250000.0);
        // a value that is its own shortest form is kept
        for x in [0.1, 657.0, 1e-300, 27.77777777777778] {
            assert_eq!(shortest_near(x), x);
        }
    }

    #[test]
    fn wrong_units_and_numbers_are_refused_naming_the_accepted_units() {
        let e = value("m", "900g").unwrap_err();
        assert!(
            e.contains("the unit 'g' is not accepted; x.m takes kg"),
            "{e}"
        );
        let e = value("v", "100kmh").unwrap_err();
        assert!(
            e.contains("x.v takes m/s or km/h; did you mean 'km/h'?"),
            "{e}"
        );
        let e = value("p", "2.5 Bar").unwrap_err();
        assert!(
            e.contains("takes Pa, bar or kPa; did you mean 'bar'?"),
            "{e}"
        );
        // no SI prefix the model does not declare
        assert!(value("p", "2.5MPa").is_err());
        let e = value("m", "1,200").unwrap_err();
        assert!(e.contains("'1,200' is not a number (a number in kg"), "{e}");
        assert!(value("m", "kg").unwrap_err().contains("is not a number"));
        assert!(value("m", "900-kg")
            .unwrap_err()
            .contains("is not a number"));
        let e = value("k", "3kg").unwrap_err();
        assert!(e.contains("has no unit"), "{e}");
        assert_eq!(value("k", "3").unwrap(), 3.0);
    }

    #[test]
    fn enumerations_by_item_with_a_suggestion() {
        let md = fmi_import::md::parse(XML).unwrap();
        let sv = md.variable("procedure").unwrap();
        assert_eq!(
            parse_value(&md, sv, "driver.procedure", "city").unwrap(),
            Value::Enumeration("city".into())
        );
        assert!(parse_value(&md, sv, "driver.procedure", "2").is_ok());
        let e = parse_value(&md, sv, "driver.procedure", "WLTC").unwrap_err();
        assert_eq!(
            e,
            "driver.procedure = 'WLTC' is not one of wltc, city; did you mean 'wltc'?"
        );
    }
}
