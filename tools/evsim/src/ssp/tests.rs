use super::*;

const SSD: &str = r#"<ssd:SystemStructureDescription xmlns:ssd="x" version="1.0" name="M">
  <ssd:System name="M">
<ssd:ParameterBindings><ssd:ParameterBinding source="a/enums.ssv"/></ssd:ParameterBindings>
<ssd:Elements>
  <ssd:Component name="driver" source="resources/Driver.fmu">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="a/driver.ssv"/>
      <ssd:ParameterBinding source="b/driver.ssv"/>
      <ssd:ParameterBinding source="a/driver2.ssv" prefix="ramp."/>
    </ssd:ParameterBindings>
  </ssd:Component>
  <ssd:Component name="battery" source="resources/Battery.fmu"/>
</ssd:Elements>
  </ssd:System>
</ssd:SystemStructureDescription>"#;

fn ssv(name: &str, body: &str) -> String {
    format!(
        r#"<ssv:ParameterSet xmlns:ssv="v" xmlns:ssc="c" version="1.0" name="{name}"><ssv:Parameters>{body}</ssv:Parameters>
  <ssv:Enumerations><ssc:Enumeration name="StopOn"><ssc:Item name="depletion" value="1"/></ssc:Enumeration></ssv:Enumerations>
</ssv:ParameterSet>"#
    )
}

#[test]
fn sets_are_read_by_name_from_both_levels_later_bindings_winning() {
    let ssd = parse_ssd(SSD).unwrap();
    assert_eq!(ssd.components.len(), 2);
    assert_eq!(ssd.parameter_bindings[0].component, None);
    assert_eq!(
        ssd.parameter_bindings[1].component.as_deref(),
        Some("driver")
    );
    let files = |path: &str| -> Result<String, String> {
        Ok(match path {
            "a/enums.ssv" => ssv(
                "a",
                r#"<ssv:Parameter name="driver.stop_on"><ssv:Enumeration value="depletion" name="StopOn"/></ssv:Parameter>"#,
            ),
            "a/driver.ssv" => ssv(
                "a",
                r#"<ssv:Parameter name="css_speed"><ssv:Real value="1"/></ssv:Parameter>"#,
            ),
            "b/driver.ssv" => ssv(
                "b",
                r#"<ssv:Parameter name="css_speed"><ssv:Real value="2"/></ssv:Parameter>"#,
            ),
            "a/driver2.ssv" => ssv(
                "a",
                r#"<ssv:Parameter name="accel"><ssv:Real value="3"/></ssv:Parameter><ssv:Parameter name="css_speed"><ssv:Real value="4"/></ssv:Parameter>"#,
            ),
            other => return Err(format!("no {other}")),
        })
    };
    let sets = named_parameter_sets(&ssd, files).unwrap();
    let names: Vec<&str> = sets.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["a", "b"]);
    assert_eq!(
        sets[0].values,
        [
            ("driver.css_speed".to_string(), Value::Real(1.0)),
            ("driver.ramp.accel".to_string(), Value::Real(3.0)),
            ("driver.ramp.css_speed".to_string(), Value::Real(4.0)),
            (
                "driver.stop_on".to_string(),
                Value::Enumeration("depletion".into())
            ),
        ]
    );
    assert_eq!(
        sets[1].values,
        [("driver.css_speed".to_string(), Value::Real(2.0))]
    );
}

#[test]
fn a_binding_without_a_source_is_refused() {
    let ssd = SSD.replace(
        r#"<ssd:ParameterBinding source="a/enums.ssv"/>"#,
        "<ssd:ParameterBinding/>",
    );
    assert!(parse_ssd(&ssd).unwrap_err().contains("without a source"));
}

#[test]
fn binding_order_puts_a_variants_own_set_first_and_last() {
    assert_eq!(
        binding_order("mamba-seed"),
        ["mamba-seed", "mamba-wltp", "mamba-seed"]
    );
    assert_eq!(
        binding_order("mamba-wltp"),
        ["mamba-wltp", "mamba-seed", "mamba-wltp"]
    );
    assert_eq!(variant_file("mamba-seed"), "SystemStructure.ssd");
    assert_eq!(variant_file("mamba-wltp"), "mamba-wltp.ssd");
    check_sets_alike(&parameter_sets()).unwrap();
}
