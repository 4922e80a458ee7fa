//! FMU state of the whole system (System::get_state / set_state / serialize_state /
//! deserialize_state): a WLTC (mamba-seed) is run to 900 s, the state taken, and the run
//! continued to 1800 s recording every connection output after every step. Restoring the
//! state, serializing it to bytes and deserializing it (into the same system and into a
//! freshly loaded one) and running again from 900 s must give bitwise the same outputs.
//! (mamba-seed's WLTC ends at 1477 s; the system keeps stepping after the driver's finish.)
//!
//! Run: cargo test --release -p evsim --test system_state

mod common;

use evsim::study::{RunOptions, DEFAULT_STEP};
use evsim::system::System;
use fmi_import::md::Kind;
use std::path::PathBuf;
use tempfile::TempDir;

const T_STATE: f64 = 900.0;
const T_END: f64 = 1800.0;

/// A private copy of dist/Mamba.ssp (a concurrent `evsim package` cannot change it under us).
fn ssp_copy(dir: &TempDir) -> PathBuf {
    let src = common::dist_dir().join("Mamba.ssp");
    assert!(src.is_file(), "{} does not exist", src.display());
    let dst = dir.path().join("Mamba.ssp");
    std::fs::copy(&src, &dst).expect("copy Mamba.ssp");
    dst
}

/// Every connection source `instance.variable` of the SSD, with whether it is Boolean.
fn connection_outputs(ssp: &PathBuf) -> Vec<(String, bool)> {
    let archive = std::fs::read(ssp).expect("read the SSP");
    let ssd = evsim::ssp::read_zip_entry(&archive, "SystemStructure.ssd").expect("SSD");
    let ssd = evsim::ssp::parse_ssd(&String::from_utf8(ssd).expect("UTF-8")).expect("parse SSD");
    let mut out: Vec<(String, bool)> = Vec::new();
    for (from, var, _, _) in &ssd.connections {
        let source = &ssd
            .components
            .iter()
            .find(|(n, _)| n == from)
            .expect("instance")
            .1;
        let fmu = evsim::ssp::read_zip_entry(&archive, source).expect("FMU in the SSP");
        let xml = evsim::ssp::read_zip_entry(&fmu, "modelDescription.xml").expect("md");
        let md = fmi_import::md::parse(&String::from_utf8(xml).expect("UTF-8")).expect("parse md");
        let boolean = md.variable(var).expect("connected variable").kind == Kind::Boolean;
        let name = format!("{from}.{var}");
        if !out.iter().any(|(n, _)| *n == name) {
            out.push((name, boolean));
        }
    }
    assert!(out.len() >= 10, "only {} connection outputs", out.len());
    out
}

/// Steps as `study::run` does (time = k h) until `t_end`; returns the bits of the time and of
/// every connection output after each step.
fn run_to(system: &mut System, outputs: &[(String, bool)], t_end: f64) -> Vec<Vec<u64>> {
    let h = DEFAULT_STEP;
    let mut k = (system.time / h).round() as u64;
    assert_eq!(system.time, k as f64 * h, "time is not on the step grid");
    let mut rows = Vec::new();
    while system.time < t_end - 0.5 * h {
        let stop = system.step(h).expect("step");
        assert_eq!(stop, None, "an FMU stopped at t = {}", system.time);
        k += 1;
        system.time = k as f64 * h;
        let mut row = vec![system.time.to_bits()];
        for (q, boolean) in outputs {
            row.push(if *boolean {
                system.boolean(q).expect(q) as u64
            } else {
                system.real(q).expect(q).to_bits()
            });
        }
        rows.push(row);
    }
    rows
}

fn first_difference(a: &[Vec<u64>], b: &[Vec<u64>], outputs: &[(String, bool)]) -> String {
    assert_eq!(a.len(), b.len(), "different numbers of steps");
    for (ra, rb) in a.iter().zip(b) {
        if let Some(j) = (0..ra.len()).find(|&j| ra[j] != rb[j]) {
            let what = if j == 0 { "time" } else { &outputs[j - 1].0 };
            return format!(
                "first difference at t = {} s in {what}: {:#x} vs {:#x}",
                f64::from_bits(ra[0]),
                ra[j],
                rb[j]
            );
        }
    }
    "none".into()
}

#[test]
fn whole_system_state_restores_and_serializes_bitwise() {
    let dir = tempfile::Builder::new()
        .prefix("evsim-system-state-")
        .tempdir()
        .expect("temp dir");
    let ssp = ssp_copy(&dir);
    let outputs = connection_outputs(&ssp);
    let mut opts = RunOptions::new(&ssp, "mamba-seed");
    opts.procedure = Some("wltc".into());

    let started = std::time::Instant::now();
    let mut system = System::load(&opts).expect("load");
    run_to(&mut system, &outputs, T_STATE);
    assert_eq!(system.time, 9000.0 * DEFAULT_STEP);
    let state = system.get_state().expect("get state");
    assert_eq!(state.time, system.time);
    let reference = run_to(&mut system, &outputs, T_END);
    assert_eq!(
        reference.len(),
        ((T_END - T_STATE) / DEFAULT_STEP).round() as usize
    );
    assert!(
        system.boolean("driver.finished").unwrap(),
        "the WLTC should have finished by 1800 s"
    );

    // Restore (the system is at 1800 s now) and run again.
    system.set_state(&state).expect("set state");
    assert_eq!(system.time, T_STATE);
    let restored = run_to(&mut system, &outputs, T_END);
    assert!(
        restored == reference,
        "restored run differs: {}",
        first_difference(&reference, &restored, &outputs)
    );

    // Serialize, free the live state, deserialize into the same system, run again.
    let bytes = system.serialize_state(&state).expect("serialize");
    system.free_state(state);
    let from_bytes = system.deserialize_state(&bytes).expect("deserialize");
    system
        .set_state(&from_bytes)
        .expect("set deserialized state");
    system.free_state(from_bytes);
    let deserialized = run_to(&mut system, &outputs, T_END);
    assert!(
        deserialized == reference,
        "deserialized run differs: {}",
        first_difference(&reference, &deserialized, &outputs)
    );

    // The same bytes restore a second, freshly loaded system (a checkpoint file).
    let mut fresh = System::load(&opts).expect("load a second system");
    let into_fresh = fresh
        .deserialize_state(&bytes)
        .expect("deserialize into a new system");
    fresh
        .set_state(&into_fresh)
        .expect("set state on the new system");
    fresh.free_state(into_fresh);
    let resumed = run_to(&mut fresh, &outputs, T_END);
    assert!(
        resumed == reference,
        "run resumed in a new system differs: {}",
        first_difference(&reference, &resumed, &outputs)
    );

    // Bytes that do not fit are refused, not misread.
    assert!(system.deserialize_state(&bytes[..bytes.len() - 1]).is_err());
    eprintln!(
        "{} connection outputs x {} steps, 4 passes, state {} bytes: {:.1} s wall",
        outputs.len(),
        reference.len(),
        bytes.len(),
        started.elapsed().as_secs_f64()
    );
}
