//! A sweep's worker runs its variants on one set of instances, reset between them
//! (`evsim::runner::Runner`); each run must be the run a new system makes, bit for bit:
//! every summary field (all but the wall time) and every trace row, after runs of other
//! parameter sets, procedures and values, and after variants that failed. Then the same
//! through the command line: `evsim sweep` on two threads writes, for each variant, the
//! fields a separate run of it gives.
//!
//! A module of tests/study.rs (one test binary fewer to build).
//! Run: cargo test --release -p evsim --test study

use crate::common;

use evsim::image::Image;
use evsim::runner::Runner;
use evsim::study::{self, RunOptions, Summary};
use std::path::{Path, PathBuf};
use std::process::Command;

fn ssp() -> PathBuf {
    common::dist_dir().join("Mamba.ssp")
}

fn options(
    set: &str,
    procedure: &str,
    max_time: Option<f64>,
    variant: &[(&str, &str)],
) -> RunOptions {
    let mut opts = RunOptions::new(&ssp(), set);
    opts.procedure = Some(procedure.into());
    if let Some(t) = max_time {
        opts.max_time = t;
    }
    opts.variant = variant
        .iter()
        .map(|(n, v)| (n.to_string(), v.to_string()))
        .collect();
    opts
}

/// summary.json without its wall time (the one field two equal runs do not share).
fn summary_text(s: &Summary) -> String {
    let mut s = s.clone();
    s.wall_time_s = 0.0;
    evsim::output::summary_json(&s)
}

fn bits(rows: &[Vec<f64>]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|r| r.iter().map(|x| x.to_bits()).collect())
        .collect()
}

#[test]
fn a_reset_run_is_a_new_run_bit_for_bit() {
    let image = Image::open(&ssp()).expect("the SSP");
    let mut runner = Runner::new(image);
    let runs = [
        options("mamba-seed", "wltc", None, &[("vehicle.m", "1400")]),
        options("mamba-seed", "wltc", None, &[("vehicle.C_d", "0.30")]),
        // refused: not a number, then out of the FMU's range
        options("mamba-seed", "wltc", None, &[("vehicle.m", "abc")]),
        options("mamba-seed", "wltc", None, &[("vehicle.m", "0.5")]),
        options("mamba-wltp", "city", Some(300.0), &[]),
        options("mamba-seed", "wltc", None, &[("vehicle.m", "1400")]),
    ];
    let mut compared = 0;
    for (k, opts) in runs.iter().enumerate() {
        let fresh = study::run(opts).map_err(String::from);
        let reused = runner.run(opts).map_err(String::from);
        match (fresh, reused) {
            (Ok((a, rows_a)), Ok((b, rows_b))) => {
                assert_eq!(summary_text(&a), summary_text(&b), "run {k}: the summaries");
                assert_eq!(rows_a.len(), rows_b.len(), "run {k}: the trace's length");
                assert_eq!(bits(&rows_a), bits(&rows_b), "run {k}: the trace rows");
                compared += 1;
            }
            (Err(a), Err(b)) => assert_eq!(a, b, "run {k}: the error"),
            (a, b) => panic!(
                "run {k}: a new system gave {:?}, the reset one {:?}",
                a.map(|r| r.0.range_km),
                b.map(|r| r.0.range_km)
            ),
        }
    }
    assert_eq!(compared, 4, "four runs succeed, two are refused");
}

#[test]
fn the_command_line_sweep_writes_what_separate_runs_give() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep.csv");
    let status = Command::new(env!("CARGO_BIN_EXE_evsim"))
        .args(["sweep", "--ssp"])
        .arg(ssp())
        .args([
            "--parameter-set",
            "mamba-seed",
            "--procedure",
            "wltc",
            "--jobs",
            "2",
        ])
        .args([
            "--grid",
            "vehicle.m=900,1200,1500",
            "--grid",
            "vehicle.C_d=0.30,0.35",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .expect("evsim sweep runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let csv = std::fs::read_to_string(&out).unwrap();
    let records = evsim::sweep::records(&csv);
    let header = &records[0];
    let wall = header.iter().position(|c| c == "wall_time_s").unwrap();
    let first_result = evsim::sweep::PROVENANCE_COLUMNS.len() + 2;
    assert_eq!(records.len(), 7, "a header and six variants");
    for rec in &records[1..] {
        let variant = [
            ("vehicle.m", rec[4].as_str()),
            ("vehicle.C_d", rec[5].as_str()),
        ];
        let (summary, _) = study::run(&options("mamba-seed", "wltc", None, &variant))
            .unwrap_or_else(|e| panic!("{variant:?}: {e}"));
        let mut expected = evsim::sweep::result_fields(&summary);
        expected.push(String::new()); // no error
        let mut written = rec[first_result..].to_vec();
        for fields in [&mut expected, &mut written] {
            fields[wall - first_result] = String::new();
        }
        assert_eq!(written, expected, "variant {}", rec[0]);
    }
    assert!(Path::new(&out).is_file());
}
