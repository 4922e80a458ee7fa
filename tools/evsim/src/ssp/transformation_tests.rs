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
