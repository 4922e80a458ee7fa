//! The command line of `evsim-fuzz`: fuzz every packaged FMU for a number of sequences or
//! seconds, replay one sequence call by call, or run load/unload cycles.

use crate::cycles::{is_mapped, load_cycles};
use crate::dist::{self, Loaded};
use crate::seq::{panic_text, run_sequence, sample_blob, Config, Foreign};
use crate::stats::Stats;
use crate::watchdog::start_watchdog;
use crate::FMU_IDS;
use clap::Parser;
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// A fuzzer of the FMI 2.0 C ABI of the packaged FMUs, and a load/unload loop. A failure
/// names its sequence, which `--replay` prints call by call.
#[derive(Parser, Debug)]
#[command(name = "evsim-fuzz", version)]
pub struct Args {
    /// Fuzz for this long (seconds, all FMUs in turn).
    #[arg(long, value_name = "N", required_unless_present_any = ["sequences", "replay"])]
    pub seconds: Option<f64>,
    /// Sequences per FMU.
    #[arg(long, value_name = "N")]
    pub sequences: Option<u64>,
    /// The run's seed: with the sequence number it fixes every call.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Fuzz only this FMU (repeatable; default: all).
    #[arg(long = "fmu", value_name = "ID", value_parser = known_fmu)]
    pub fmus: Vec<String>,
    /// Where the .fmu archives are (default: $EVSIM_DIST, else <workspace>/dist).
    #[arg(long, value_name = "DIR")]
    pub dist: Option<PathBuf>,
    /// Upper bound of calls per sequence.
    #[arg(long, value_name = "N", default_value_t = 60)]
    pub max_calls: usize,
    /// A call running longer than this is a hang: the process aborts, naming the sequence.
    #[arg(long, value_name = "SECONDS", default_value_t = 20.0)]
    pub call_timeout: f64,
    /// Then, per FMU, this many load/instantiate/step/free/unload cycles (RSS printed).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub load_cycles: usize,
    /// Print every call of this sequence of the (first) --fmu, and its verdict.
    #[arg(long, value_name = "SEQUENCE")]
    pub replay: Option<u64>,
    /// Do not pass other FMUs' live components (only their serialized states).
    #[arg(long)]
    pub no_foreign_components: bool,
    /// Upper bound of internal steps of the valid fmi2DoStep calls the fuzzer makes.
    #[arg(long, value_name = "N", default_value_t = 20_000.0)]
    pub max_substeps: f64,
}

fn known_fmu(id: &str) -> Result<String, String> {
    if FMU_IDS.contains(&id) {
        Ok(id.to_string())
    } else {
        Err(format!("unknown FMU {id}; known: {FMU_IDS:?}"))
    }
}

/// Failures by kind (the first line without its digits): count, first text, and the
/// (FMU, sequence) of the first few.
type Failures = BTreeMap<String, (usize, String, Vec<(String, u64)>)>;

/// The FMUs loaded, with what the others give each of them to refuse.
struct Fleet {
    all: Vec<Loaded>,
    blobs: Vec<(String, Vec<u8>)>,
    live: Vec<(String, fmi_import::Instance)>,
    no_foreign_components: bool,
}

impl Fleet {
    fn load(args: &Args) -> Result<Fleet, String> {
        let dist = dist::dist_dir(args.dist.as_deref());
        let all: Vec<Loaded> = FMU_IDS
            .iter()
            .map(|id| dist::load(&dist, id))
            .collect::<Result<_, _>>()?;
        let mut blobs = Vec::new();
        let mut live = Vec::new();
        for l in &all {
            let (b, inst) = sample_blob(&l.target)?;
            blobs.push((l.target.id.clone(), b));
            live.push((l.target.id.clone(), inst));
        }
        Ok(Fleet {
            all,
            blobs,
            live,
            no_foreign_components: args.no_foreign_components,
        })
    }

    fn foreign_for(&self, id: &str) -> Foreign {
        Foreign {
            blobs: self
                .blobs
                .iter()
                .filter(|b| b.0 != id)
                .map(|b| b.1.clone())
                .collect(),
            components: if self.no_foreign_components {
                Vec::new()
            } else {
                self.live
                    .iter()
                    .filter(|l| l.0 != id)
                    .map(|l| l.1.raw() as usize)
                    .collect()
            },
        }
    }
}

fn fmu_index(id: &str) -> usize {
    FMU_IDS.iter().position(|f| *f == id).unwrap_or(0)
}

/// Parses the command line and runs; returns the number of failures found.
pub fn main_with(args: Args) -> Result<usize, String> {
    let ids: Vec<&str> = if args.fmus.is_empty() {
        FMU_IDS.to_vec()
    } else {
        args.fmus.iter().map(String::as_str).collect()
    };
    start_watchdog(Duration::from_secs_f64(args.call_timeout));
    // Silence the default panic output: failures are reported below.
    std::panic::set_hook(Box::new(|_| {}));
    let mut fleet = Fleet::load(&args)?;
    let cfg = Config {
        max_calls: args.max_calls,
        max_substeps: args.max_substeps,
        echo: args.replay.is_some(),
    };
    if let Some(seq) = args.replay {
        return Ok(replay(&fleet, &cfg, ids[0], args.seed, seq));
    }
    let started = Instant::now();
    let (total, failures) = fuzz(&fleet, &cfg, &ids, &args, started);
    fleet.live.clear();
    print_summary(&total, &ids, args.seed, started);
    if args.load_cycles > 0 {
        run_load_cycles(&fleet, args.load_cycles)?;
    }
    print_failures(&failures);
    Ok(failures.values().map(|v| v.0).sum())
}

/// Sequence `seq` of FMU `id`, a panic (a failed expectation) caught as its payload.
fn run_one(
    fleet: &Fleet,
    cfg: &Config,
    id: &str,
    seed: u64,
    seq: u64,
    stats: &mut Stats,
) -> Result<(), Box<dyn std::any::Any + Send>> {
    let fi = fmu_index(id);
    let foreign = fleet.foreign_for(id);
    catch_unwind(AssertUnwindSafe(|| {
        run_sequence(&fleet.all[fi].target, fi, &foreign, cfg, seed, seq, stats)
    }))
}

/// Replays one sequence, printing every call; 1 if it fails.
fn replay(fleet: &Fleet, cfg: &Config, id: &str, seed: u64, seq: u64) -> usize {
    println!("replaying sequence {seq} of {id} (seed {seed}):");
    let mut stats = Stats::default();
    match run_one(fleet, cfg, id, seed, seq, &mut stats) {
        Ok(()) => {
            println!("no failure; {}", stats.summary());
            0
        }
        Err(p) => {
            println!("FAILURE: {}", panic_text(&*p));
            1
        }
    }
}

/// Sequence 0 of every FMU, then sequence 1, ... until the count or the time is reached.
fn fuzz(
    fleet: &Fleet,
    cfg: &Config,
    ids: &[&str],
    args: &Args,
    started: Instant,
) -> (Stats, Failures) {
    let per_fmu_limit = args.sequences.unwrap_or(u64::MAX);
    let deadline = args.seconds.map(|s| started + Duration::from_secs_f64(s));
    let mut failures = Failures::new();
    let mut total = Stats::default();
    let mut seq = 0u64;
    'outer: loop {
        for id in ids {
            if seq >= per_fmu_limit || deadline.is_some_and(|d| Instant::now() >= d) {
                break 'outer;
            }
            let mut stats = Stats::default();
            if let Err(p) = run_one(fleet, cfg, id, args.seed, seq, &mut stats) {
                record_failure(&mut failures, panic_text(&*p), id, seq);
                stats.sequences += 1;
            }
            total.merge(&stats);
        }
        seq += 1;
    }
    (total, failures)
}

fn record_failure(failures: &mut Failures, text: String, id: &str, seq: u64) {
    let kind: String = text
        .lines()
        .next()
        .unwrap_or("")
        .chars()
        .filter(|c| !c.is_ascii_digit())
        .collect();
    let e = failures.entry(kind).or_insert((0, text, Vec::new()));
    e.0 += 1;
    if e.2.len() < 20 {
        e.2.push((id.to_string(), seq));
    }
}

fn print_summary(total: &Stats, ids: &[&str], seed: u64, started: Instant) {
    println!(
        "evsim-fuzz: seed {seed}, FMUs {ids:?}, {:.1} s: {}",
        started.elapsed().as_secs_f64(),
        total.summary()
    );
    let by_fn: String = total
        .by_function
        .iter()
        .map(|(k, v)| format!(" {k} {v};"))
        .collect();
    println!("  calls by function:{by_fn}");
    let by_result: String = total
        .by_result
        .iter()
        .map(|(k, v)| format!(" {k} {v};"))
        .collect();
    println!("  results:{by_result}");
}

fn run_load_cycles(fleet: &Fleet, cycles: usize) -> Result<(), String> {
    for l in &fleet.all {
        let so = fmi_import::binary_path(&l.dir, &l.target.id);
        // A private copy, so that the cycles really load and unload it (the fuzzed library
        // stays loaded from its own path).
        let copy = l.dir.join(format!("cycle-{}.so", std::process::id()));
        std::fs::copy(&so, &copy).map_err(|e| e.to_string())?;
        let r = load_cycles(
            &copy,
            &l.target.guid,
            &l.target.resource_uri,
            cycles,
            (cycles / 20).max(1),
        );
        let mapped = is_mapped(&copy);
        let _ = std::fs::remove_file(&copy);
        let (a, b) = r?;
        println!(
            "  load cycles {}: {cycles} x load/instantiate/step/free/unload; RSS {:.1} MB -> {:.1} MB; still mapped after the last unload: {mapped}",
            l.target.id,
            a as f64 / 1e6,
            b as f64 / 1e6
        );
    }
    Ok(())
}

fn print_failures(failures: &Failures) {
    if failures.is_empty() {
        println!("  no failures");
    } else {
        println!("  {} kinds of failure:", failures.len());
        for (n, text, seqs) in failures.values() {
            let list: Vec<String> = seqs.iter().map(|(id, q)| format!("{id} {q}")).collect();
            println!("  --- {n} x (first: {}) ---\n{text}", list.join(", "));
        }
    }
}
