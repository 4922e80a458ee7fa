//! A fuzzer of the C ABI of every packaged FMU (<dist>/<Id>.fmu): random sequences of FMI calls
//! with random arguments (NULL pointers, unknown value references, NaN/inf/huge values, calls in
//! every state, FMU states own/foreign/freed/truncated/corrupted/forged, the status functions,
//! SetDebugLogging, unsupported functions, Reset, FreeInstance, several instances at once),
//! checked against the oracle's FMI 2.0 state machine: no crash, no hang (watchdog), refusals
//! return fmi2Error (or fmi2Discard/fmi2Fatal where due) with a log line, allowed calls return
//! fmi2OK, values read back are the values set.
//!
//! The engine is the fmi-fuzz library, the long-run binary's: a failure prints the sequence
//! number, which that binary replays call by call:
//!     cargo run --release -p fmi-fuzz --bin evsim-fuzz -- --fmu ID --replay N --seed S
//! EVSIM_FUZZ_SEQUENCES (per FMU, default 500) and EVSIM_FUZZ_SEED change the run. Every
//! sequence that ever failed is listed in fuzz_failures.txt and replayed here; tools/test.sh
//! also runs the long-run binary for a fixed number of sequences (see there).

use fmi_fuzz::watchdog::start_watchdog;
use fmi_fuzz::{panic_text, run_sequence, sample_blob, Config, Foreign, Stats, Target, FMU_IDS};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

const DEFAULT_SEED: u64 = 0x5eed_f00d;

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn targets() -> Vec<Target> {
    let dist = packaging::dist::test_dist();
    FMU_IDS
        .iter()
        .map(|id| {
            fmi_fuzz::dist::load(&dist, id)
                .unwrap_or_else(|e| panic!("{e}"))
                .target
        })
        .collect()
}

/// For each FMU: the other FMUs' serialized states and live components (to be refused).
fn foreign(targets: &[Target]) -> (Vec<Foreign>, Vec<fmi_import::Instance>) {
    let samples: Vec<(Vec<u8>, fmi_import::Instance)> = targets
        .iter()
        .map(|t| sample_blob(t).unwrap_or_else(|e| panic!("{}: {e}", t.id)))
        .collect();
    let per_fmu = (0..targets.len())
        .map(|i| Foreign {
            blobs: samples
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, s)| s.0.clone())
                .collect(),
            components: samples
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, s)| s.1.raw() as usize)
                .collect(),
        })
        .collect();
    (per_fmu, samples.into_iter().map(|s| s.1).collect())
}

/// Runs sequences `range` of FMU `i`; returns the failures' messages.
fn fuzz(
    t: &Target,
    i: usize,
    foreign: &Foreign,
    seed: u64,
    range: std::ops::Range<u64>,
    stats: &mut Stats,
) -> Vec<String> {
    let cfg = Config::default();
    let mut failures = Vec::new();
    for seq in range {
        let r = catch_unwind(AssertUnwindSafe(|| {
            run_sequence(t, i, foreign, &cfg, seed, seq, stats)
        }));
        if let Err(p) = r {
            failures.push(format!("seed {seed}: {}", panic_text(&*p)));
            if failures.len() >= 5 {
                break;
            }
        }
    }
    failures
}

#[test]
fn fuzz_the_c_abi_of_every_fmu() {
    start_watchdog(Duration::from_secs(30));
    let n = env_u64("EVSIM_FUZZ_SEQUENCES", 500);
    let seed = env_u64("EVSIM_FUZZ_SEED", DEFAULT_SEED);
    let targets = targets();
    let (foreign, _live) = foreign(&targets);
    let started = Instant::now();
    let mut failures = Vec::new();
    let mut total = Stats::default();
    for (i, t) in targets.iter().enumerate() {
        let mut stats = Stats::default();
        failures.extend(fuzz(t, i, &foreign[i], seed, 0..n, &mut stats));
        println!("fuzz {}: {}", t.id, stats.summary());
        total.merge(&stats);
    }
    println!(
        "fuzz: {} sequences of up to {} calls on {} FMUs, {} calls in {:.1} s (seed {seed})",
        total.sequences,
        Config::default().max_calls,
        targets.len(),
        total.calls,
        started.elapsed().as_secs_f64()
    );
    // The one warning an FMU gives is MotorDrive's step without bus voltage (v_dc = 0, the
    // first step of an outage: documented, and accepted by the oracle's Want::Step); any
    // other call returning fmi2Warning is a finding.
    let step_warnings = total
        .by_result
        .get("fmi2DoStep Warning")
        .copied()
        .unwrap_or(0);
    assert_eq!(
        total.by_status[1], step_warnings,
        "only fmi2DoStep may return fmi2Warning"
    );
    assert!(
        failures.is_empty(),
        "{} fuzz failure(s):\n{}",
        failures.len(),
        failures.join("\n\n")
    );
    // The sequences went deep enough to mean something.
    for call in [
        "fmi2DoStep OK",
        "fmi2DeSerializeFMUstate OK",
        "fmi2SerializeFMUstate OK",
        "fmi2SetFMUstate OK",
        "fmi2GetRealStatus OK",
        "fmi2Terminate OK",
        "fmi2Reset OK",
    ] {
        let count = total.by_result.get(call).copied().unwrap_or(0);
        assert!(
            count >= 20,
            "only {count} x {call}: the fuzzer stays too shallow"
        );
    }
}

/// Every sequence that ever failed (tests/fuzz_failures.txt: seed, FMU, sequence), replayed.
#[test]
fn replay_every_sequence_that_ever_failed() {
    start_watchdog(Duration::from_secs(30));
    let list = include_str!("fuzz_failures.txt");
    let targets = targets();
    let (foreign, _live) = foreign(&targets);
    let mut failures = Vec::new();
    let mut replayed = 0;
    for line in list.lines().map(str::trim) {
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        let (Some(seed), Some(id), Some(seq)) = (
            fields.first().and_then(|s| s.parse::<u64>().ok()),
            fields.get(1),
            fields.get(2).and_then(|s| s.parse::<u64>().ok()),
        ) else {
            panic!("fuzz_failures.txt: not 'seed FMU sequence ...': {line}");
        };
        let i = FMU_IDS
            .iter()
            .position(|f| f == id)
            .unwrap_or_else(|| panic!("fuzz_failures.txt: unknown FMU {id}"));
        let mut stats = Stats::default();
        failures.extend(fuzz(
            &targets[i],
            i,
            &foreign[i],
            seed,
            seq..seq + 1,
            &mut stats,
        ));
        replayed += 1;
    }
    println!("replayed {replayed} sequences that once failed");
    assert!(replayed > 0);
    assert!(
        failures.is_empty(),
        "{} replayed sequence(s) fail again:\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

/// Two threads fuzz each library at once (distinct instances; the runtime has no global state).
#[test]
fn fuzz_two_threads_per_library() {
    start_watchdog(Duration::from_secs(30));
    let n = env_u64("EVSIM_FUZZ_SEQUENCES", 500) / 5;
    let seed = env_u64("EVSIM_FUZZ_SEED", DEFAULT_SEED) ^ 0x7472_6561_6473;
    let targets = targets();
    let (foreign, _live) = foreign(&targets);
    let mut failures = Vec::new();
    let mut total = Stats::default();
    for (i, t) in targets.iter().enumerate() {
        let results: Vec<(Vec<String>, Stats)> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..2u64)
                .map(|k| {
                    let f = &foreign[i];
                    scope.spawn(move || {
                        let mut stats = Stats::default();
                        let fails = fuzz(t, i, f, seed, k * n..(k + 1) * n, &mut stats);
                        (fails, stats)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("fuzz thread"))
                .collect()
        });
        for (f, s) in results {
            failures.extend(f);
            total.merge(&s);
        }
    }
    println!("fuzz, 2 threads per library: {}", total.summary());
    assert!(
        failures.is_empty(),
        "{} fuzz failure(s):\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}
