//! A hang is a failure: a thread aborts the process when one FMI call runs too long, naming the
//! sequence that reproduces it.

use crate::FMU_IDS;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Default)]
pub(crate) struct Slot {
    pub(crate) call_started_ms: AtomicU64,
    pub(crate) sequence: AtomicU64,
    pub(crate) fmu: AtomicU64,
    pub(crate) call: AtomicU64,
}

pub(crate) static SLOTS: std::sync::Mutex<Vec<Arc<Slot>>> = std::sync::Mutex::new(Vec::new());
pub(crate) static WATCHDOG: std::sync::Once = std::sync::Once::new();

thread_local! {
    pub(crate) static SLOT: Arc<Slot> = {
        let slot = Arc::new(Slot::default());
        SLOTS.lock().unwrap_or_else(|p| p.into_inner()).push(slot.clone());
        slot
    };
}

pub(crate) fn now_ms() -> u64 {
    pub(crate) static EPOCH: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    EPOCH.get_or_init(Instant::now).elapsed().as_millis() as u64 + 1
}

/// Starts (once per process) a thread that aborts the process when one FMI call takes longer
/// than `limit`: a hang is a failure, reported with the sequence that reproduces it.
pub fn start_watchdog(limit: Duration) {
    now_ms();
    WATCHDOG.call_once(|| {
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(200));
            let slots = SLOTS.lock().unwrap_or_else(|p| p.into_inner()).clone();
            for slot in slots {
                let started = slot.call_started_ms.load(Ordering::SeqCst);
                if started != 0 && now_ms().saturating_sub(started) > limit.as_millis() as u64 {
                    let id = FMU_IDS
                        .get(slot.fmu.load(Ordering::SeqCst) as usize)
                        .unwrap_or(&"?");
                    let seq = slot.sequence.load(Ordering::SeqCst);
                    eprintln!(
                        "evsim-fuzz: HANG: an FMI call ({}) of {id} has run for more than {limit:?} in sequence {seq} \
                         (replay: evsim-fuzz --fmu {id} --replay {seq} --seed <the run's seed>)",
                        FUNCTION_NAMES
                            .get(slot.call.load(Ordering::SeqCst) as usize)
                            .unwrap_or(&"?"),
                    );
                    std::process::abort();
                }
            }
        });
    });
}

pub(crate) const FUNCTION_NAMES: &[&str] = &[
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2Get*",
    "fmi2Set*",
    "fmi2DoStep",
    "fmi2Get*Status",
    "fmi2SetDebugLogging",
    "fmi2*FMUstate",
    "unsupported",
    "other",
];

// ---- the callbacks ---------------------------------------------------------------------------
