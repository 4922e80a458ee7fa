//! Eight systems at once: eight threads, each loading its own complete system from the SSP
//! (study::run -> System::load, each with its own temporary directory and its own copies
//! of the FMU binaries) and running one WLTC (mamba-seed) at the same time, must give the
//! serial run's Summary numbers and 1 Hz trace rows bitwise.
//!
//! Run: cargo test --release -p evsim --test threads

mod common;

use evsim::study::{run, RunOptions, Summary};

const THREADS: usize = 8;

/// Every number of the summary except the wall time, as bits; and the text fields.
fn fingerprint(s: &Summary) -> (Vec<String>, Vec<u64>) {
    let marks = |m: Option<(f64, f64)>| match m {
        Some((t, d)) => vec![1, t.to_bits(), d.to_bits()],
        None => vec![0, 0, 0],
    };
    let mut numbers = vec![
        s.range_km.to_bits(),
        s.driving_time_s.to_bits(),
        s.macro_step_s.to_bits(),
        s.nominal_energy_j.to_bits(),
        s.ocv_energy_j.to_bits(),
        s.energy_balance_residual.to_bits(),
        s.simulated_time_s.to_bits(),
    ];
    numbers.extend(marks(s.break_off));
    numbers.extend(marks(s.depleted));
    numbers.extend(s.energies.groups().iter().map(|(_, v)| v.to_bits()));
    let text = vec![
        s.procedure.clone(),
        s.parameter_set.clone(),
        s.stop_reason.to_string(),
    ];
    (text, numbers)
}

fn bits(rows: &[Vec<f64>]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|r| r.iter().map(|v| v.to_bits()).collect())
        .collect()
}

#[test]
fn eight_concurrent_wltc_runs_match_the_serial_run_bitwise() {
    // A private copy of the SSP: a concurrent `evsim package` cannot change it between runs.
    let dir = tempfile::Builder::new()
        .prefix("evsim-threads-")
        .tempdir()
        .expect("temp dir");
    let src = common::dist_dir().join("Mamba.ssp");
    assert!(src.is_file(), "{} does not exist", src.display());
    let ssp = dir.path().join("Mamba.ssp");
    std::fs::copy(&src, &ssp).expect("copy Mamba.ssp");
    let mut opts = RunOptions::new(&ssp, "mamba-seed");
    opts.procedure = Some("wltc".into());

    let started = std::time::Instant::now();
    let (serial, serial_rows) = run(&opts).expect("serial run");
    let serial_wall = started.elapsed().as_secs_f64();
    assert_eq!(serial.procedure, "wltc");
    assert_eq!(serial.stop_reason.as_str(), "end_of_procedure");
    assert!(serial.range_km > 10.0 && serial_rows.len() > 1400);
    let expected = (fingerprint(&serial), bits(&serial_rows));

    let started = std::time::Instant::now();
    let barrier = std::sync::Barrier::new(THREADS);
    let results: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..THREADS)
            .map(|_| {
                scope.spawn(|| {
                    barrier.wait();
                    run(&opts)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("thread panicked"))
            .collect()
    });
    let parallel_wall = started.elapsed().as_secs_f64();
    for (k, result) in results.into_iter().enumerate() {
        let (summary, rows) = result.unwrap_or_else(|e| panic!("thread {k}: {e}"));
        let got = (fingerprint(&summary), bits(&rows));
        assert!(
            got.0 == expected.0,
            "thread {k}: summary differs: {summary:?} vs {serial:?}"
        );
        assert_eq!(got.1.len(), expected.1.len(), "thread {k}: trace length");
        if let Some(i) = (0..got.1.len()).find(|&i| got.1[i] != expected.1[i]) {
            panic!(
                "thread {k}: trace row {i} differs: {:?} vs {:?}",
                rows[i], serial_rows[i]
            );
        }
    }
    eprintln!("serial WLTC {serial_wall:.1} s wall; {THREADS} at once {parallel_wall:.1} s wall");
}
