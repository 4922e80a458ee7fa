//! The study definition as the SSP ships it and as a run uses it: Mamba.ssp carries
//! `resources/evsim-study.json` equal to `evsim::study::definition_json()`, and one WLTC's
//! summary.json holds exactly the definition's energy groups, in its order, and a trace
//! whose header is the definition's `NAME [UNIT]` cells.
//!
//! Run: cargo test --release -p evsim --test study (after `evsim package`)

mod common;
/// A sweep worker's reset runs against new systems'.
#[path = "study/sweep_reuse.rs"]
mod sweep_reuse;

use evsim::study::{self, RunOptions, DEFINITION};

#[test]
fn the_ssp_ships_the_definition() {
    let ssp = std::fs::read(common::dist_dir().join("Mamba.ssp")).expect("dist/Mamba.ssp");
    let shipped = evsim::ssp::read_zip_entry(&ssp, study::SSP_ENTRY).expect("the study entry");
    assert_eq!(
        String::from_utf8(shipped).unwrap(),
        study::definition_json()
    );
}

#[test]
fn a_run_reports_the_definitions_groups_and_columns() {
    let mut opts = RunOptions::new(&common::dist_dir().join("Mamba.ssp"), "mamba-seed");
    opts.procedure = Some("wltc".into());
    let (summary, rows) = study::run(&opts).expect("a WLTC");
    let json: serde_json::Value =
        serde_json::from_str(&evsim::output::summary_json(&summary)).unwrap();
    let keys: Vec<&str> = DEFINITION.energy_groups.iter().map(|g| g.key).collect();
    let mut energy: Vec<&str> = json["energy_kwh"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    let mut sorted = keys.clone();
    sorted.sort();
    // serde_json's Value sorts its keys: the order is checked on energy_groups and the Summary.
    energy.sort();
    assert_eq!(energy, sorted);
    let meta: Vec<&str> = json["energy_groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["key"].as_str().unwrap())
        .collect();
    assert_eq!(meta, keys);
    let run_keys: Vec<&str> = summary.energies.groups().iter().map(|g| g.0).collect();
    assert_eq!(run_keys, keys);
    assert_eq!(json["stop_reason"], summary.stop_reason.as_str());
    for f in DEFINITION.summary_fields {
        assert!(json.get(f.name).is_some(), "summary.json lacks {}", f.name);
    }
    assert_eq!(
        json.as_object().unwrap().len(),
        DEFINITION.summary_fields.len()
    );
    let csv = evsim::output::trace_csv(&rows).unwrap();
    let header = String::from_utf8(csv).unwrap();
    let header = header.lines().next().unwrap();
    let cells: Vec<String> = DEFINITION
        .trace_columns
        .iter()
        .map(|c| format!("{} [{}]", c.name, c.unit))
        .collect();
    assert_eq!(header, cells.join(","));
    assert!(rows
        .iter()
        .all(|r| r.len() == DEFINITION.trace_columns.len()));
}

#[test]
fn refusals_come_by_kind() {
    let ssp = common::dist_dir().join("Mamba.ssp");
    let mut opts = RunOptions::new(&ssp, "mamba-seed");
    opts.step = 0.0;
    assert!(matches!(study::run(&opts), Err(evsim::Error::Options(_))));
    let opts = RunOptions::new(&ssp, "no-such-set");
    match evsim::system::System::load(&opts) {
        Err(evsim::Error::Load(m)) => assert!(m.contains("mamba-seed"), "{m}"),
        Err(e) => panic!("{e:?}"),
        Ok(_) => panic!("loaded a parameter set that does not exist"),
    }
}
