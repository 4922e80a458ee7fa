//! The committed modelDescription/*.xml (every file there) read and written back byte for byte,
//! and malformed documents refused with the element and attribute named.

use fmi_schema::{parse, write, Causality, ErrorKind, Kind, Value, Variability};

/// The model identifiers of the committed descriptions, sorted.
fn models() -> Vec<String> {
    let dir = format!("{}/../../modelDescription", env!("CARGO_MANIFEST_DIR"));
    let mut ids: Vec<String> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .filter_map(|entry| {
            let name = entry.ok()?.file_name().into_string().ok()?;
            name.strip_suffix(".xml").map(str::to_string)
        })
        .collect();
    ids.sort();
    assert!(ids.len() >= 5, "{dir} holds {ids:?}");
    ids
}

fn committed(id: &str) -> String {
    let path = format!(
        "{}/../../modelDescription/{id}.xml",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn committed_descriptions_round_trip_byte_for_byte() {
    for id in &models() {
        let xml = committed(id);
        let md = parse(&xml).unwrap_or_else(|e| panic!("{id}: {e}"));
        assert_eq!(md.model_identifier(), id);
        assert!(!md.variables.is_empty());
        assert_eq!(write(&md), xml, "{id}: written back differently");
    }
}

#[test]
fn typed_fields_carry_the_values() {
    let md = parse(&committed("Driver")).unwrap();
    let procedure = md
        .variables
        .iter()
        .find(|v| v.kind == Kind::Enumeration)
        .expect("the driver has an Enumeration parameter");
    assert_eq!(procedure.causality, Causality::Parameter);
    assert_eq!(procedure.variability, Variability::Fixed);
    let items = md
        .enumeration_items(procedure.declared_type.as_deref().unwrap())
        .unwrap();
    assert_eq!(items[0].value, 1);
    assert!(matches!(procedure.start, Some(Value::Enumeration(_))));
    // Every Real with a bound has it as a Real.
    for v in &md.variables {
        for b in [&v.min, &v.max, &v.start].into_iter().flatten() {
            assert_eq!(b.kind(), v.kind, "{}", v.name);
        }
    }
    assert_eq!(md.default_step(), Some(0.1));
}

const MINIMAL: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{0}">
  <CoSimulation modelIdentifier="M"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output">
      <Real/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
"#;

fn refusal(xml: &str) -> fmi_schema::Error {
    parse(xml).expect_err("malformed input must be refused")
}

#[test]
fn a_minimal_document_reads_with_the_xsd_defaults() {
    let md = parse(MINIMAL).unwrap();
    let x = &md.variables[0];
    assert_eq!(x.variability, Variability::Continuous);
    assert_eq!(md.model_structure.outputs[0].dependencies, None);
    assert_eq!(parse(&write(&md)).unwrap(), md);
}

#[test]
fn malformed_documents_are_refused_naming_what_is_wrong() {
    let e = refusal(&MINIMAL.replace("</ModelVariables>", ""));
    assert!(matches!(e.kind, ErrorKind::Syntax(_)), "{e}");

    let e = refusal(&MINIMAL.replace("fmiVersion=\"2.0\"", "fmiVersion=\"3.0\""));
    assert!(
        matches!(e.kind, ErrorKind::UnsupportedVersion { .. }),
        "{e}"
    );

    let e = refusal(&MINIMAL.replace(" guid=\"{0}\"", ""));
    assert_eq!(e.kind, ErrorKind::MissingAttribute { name: "guid" });

    let e = refusal(&MINIMAL.replace("valueReference=\"0\"", "valueReference=\"-1\""));
    assert!(
        matches!(&e.kind, ErrorKind::InvalidAttribute { name: "valueReference", value, .. } if value == "-1"),
        "{e}"
    );
    assert_eq!(e.element, "ScalarVariable 'x'");
    assert_eq!(e.line, 5);
    assert!(e.to_string().contains("line 5"), "{e}");

    let e = refusal(&MINIMAL.replace("causality=\"output\"", "causality=\"Output\""));
    assert!(
        matches!(&e.kind, ErrorKind::InvalidAttribute { name: "causality", reason, .. } if reason.contains("output")),
        "{e}"
    );

    let e = refusal(&MINIMAL.replace("<Real/>", "<Real start=\"fast\"/>"));
    assert!(
        matches!(&e.kind, ErrorKind::InvalidAttribute { name: "start", .. }),
        "{e}"
    );

    let e = refusal(&MINIMAL.replace("<Real/>", ""));
    assert_eq!(e.kind, ErrorKind::MissingTypeElement);

    let e = refusal(&MINIMAL.replace("<Real/>", "<Real/><Integer/>"));
    assert!(matches!(e.kind, ErrorKind::DuplicateElement { .. }), "{e}");

    let e = refusal(&MINIMAL.replace("<Real/>", "<Enumeration start=\"1\"/>"));
    assert_eq!(e.kind, ErrorKind::MissingDeclaredType);

    let e = refusal(&MINIMAL.replace("index=\"1\"", "index=\"2\""));
    assert!(
        matches!(&e.kind, ErrorKind::InvalidAttribute { name: "index", .. }),
        "{e}"
    );

    let e = refusal(&MINIMAL.replace(
        "<Unknown index=\"1\"/>",
        "<Unknown index=\"1\" dependencies=\"1\" dependenciesKind=\"dependent fixed\"/>",
    ));
    assert!(
        matches!(
            &e.kind,
            ErrorKind::InvalidAttribute {
                name: "dependenciesKind",
                ..
            }
        ),
        "{e}"
    );

    let e = refusal(&MINIMAL.replace("fmiModelDescription", "fmiModelDescriptio"));
    assert!(
        matches!(e.kind, ErrorKind::NotAModelDescription { .. }),
        "{e}"
    );

    let e = refusal(&MINIMAL.replace(
        "  <ModelStructure>",
        "  <ModelVariables/>\n  <ModelStructure>",
    ));
    assert!(matches!(e.kind, ErrorKind::DuplicateElement { .. }), "{e}");

    let e = refusal("");
    assert!(matches!(e.kind, ErrorKind::Syntax(_)), "{e}");
}
