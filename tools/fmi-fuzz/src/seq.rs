//! One random sequence of calls against one FMU: its instances, the calls it has made, and the
//! choice of the next call (mostly one that fits the instance's state, to get deep).

use crate::callbacks::CALLBACK_CALLS;
use crate::ops::state::Blob;
use crate::oracle::*;
use crate::rng::{sequence_seed, Rng};
use crate::stats::Stats;
use crate::target::{Target, BASES};
use crate::watchdog::{now_ms, SLOT};
use fmi_sys::fmi2::*;
use std::sync::atomic::Ordering;

/// What other FMUs give this one to be refused: their serialized states and live components.
#[derive(Default)]
pub struct Foreign {
    pub blobs: Vec<Vec<u8>>,
    pub components: Vec<usize>,
}

pub struct Config {
    pub max_calls: usize,
    /// Upper bound of internal steps for the valid fmi2DoStep calls the fuzzer makes.
    pub max_substeps: f64,
    pub echo: bool,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            max_calls: 60,
            max_substeps: 20_000.0,
            echo: false,
        }
    }
}

pub(crate) const MAX_INSTANCES: usize = 4;

/// One random sequence of calls against one FMU.
pub(crate) struct Seq<'a> {
    pub(crate) t: &'a Target,
    pub(crate) foreign: &'a Foreign,
    pub(crate) cfg: &'a Config,
    pub(crate) rng: Rng,
    pub(crate) insts: Vec<Inst>,
    /// Handles freed by us (or by FreeInstance): lookups only, never dereferenced.
    pub(crate) dead_handles: Vec<usize>,
    pub(crate) blobs: Vec<Blob>,
    pub(crate) trace: Vec<String>,
    pub(crate) stats: &'a mut Stats,
    pub(crate) generation: u64,
    pub(crate) calls: usize,
    pub(crate) fmu_index: usize,
    pub(crate) seq: u64,
}

impl Drop for Seq<'_> {
    fn drop(&mut self) {
        let free = self.t.lib.api.free_instance;
        for inst in self.insts.drain(..) {
            // SAFETY: a live component of this library, freed once.
            unsafe { free(inst.comp) };
        }
    }
}

pub(crate) fn fmt_f(v: f64) -> String {
    format!("{v:e}")
}

impl<'a> Seq<'a> {
    pub(crate) fn fail(&self, what: String) -> ! {
        let tail: Vec<&String> = self.trace.iter().rev().take(25).collect();
        let mut msg = format!(
            "{}: {what}\n  sequence {} (replay: cargo run --release -p fmi-fuzz --bin evsim-fuzz -- --fmu {} --replay {} --seed <seed>)\n  last calls, newest first:",
            self.t.id, self.seq, self.t.id, self.seq
        );
        for l in tail {
            msg.push_str("\n    ");
            msg.push_str(l);
        }
        panic!("{msg}");
    }

    pub(crate) fn note(&mut self, what: &str) {
        *self
            .stats
            .notes
            .entry(format!("{}: {what}", self.t.id))
            .or_default() += 1;
    }

    pub(crate) fn record(&mut self, text: String) {
        if self.cfg.echo {
            println!("  {text}");
        }
        if self.trace.len() > 200 {
            self.trace.drain(..100);
        }
        self.trace.push(text);
    }

    /// Brackets one FMI call for the watchdog and the statistics.
    pub(crate) fn call<R>(&mut self, kind: usize, name: &'static str, f: impl FnOnce() -> R) -> R {
        SLOT.with(|s| {
            s.call.store(kind as u64, Ordering::SeqCst);
            s.call_started_ms.store(now_ms(), Ordering::SeqCst);
        });
        let r = f();
        SLOT.with(|s| s.call_started_ms.store(0, Ordering::SeqCst));
        self.calls += 1;
        self.stats.calls += 1;
        *self.stats.by_function.entry(name).or_default() += 1;
        r
    }

    /// Whether the last call was refused by the runtime's non-finite check (its message,
    /// tools/fmi-export/src/instance/access.rs `refuse_non_finite`).
    pub(crate) fn refused_non_finite(&self) -> bool {
        self.trace
            .last()
            .is_some_and(|l| l.contains("not a finite number, refused"))
    }

    /// Inputs and parameters all at their start values (and a sane time axis): every call that
    /// the state machine allows must then succeed.
    pub(crate) fn strict(&self, k: usize) -> bool {
        let s = &self.insts[k].s;
        if s.phase == P::Unknown || s.start_time.abs() > 1e6 || !self.insts[k].resources_ok {
            return false;
        }
        self.t.vars.iter().zip(&s.values).all(|(v, val)| {
            !v.tracked()
                || match (&v.start, val) {
                    (Some(a), Some(b)) => a.same(b),
                    (None, _) => true,
                    _ => false,
                }
        })
    }

    pub(crate) fn pick_inst(&mut self) -> Option<usize> {
        if self.insts.is_empty() {
            None
        } else {
            Some(self.rng.below(self.insts.len()))
        }
    }

    pub(crate) fn new_generation(&mut self) -> u64 {
        self.generation += 1;
        self.generation
    }

    // ---- one step of the sequence -------------------------------------------------------------------

    pub(crate) fn step(&mut self) {
        let k = match self.pick_inst() {
            Some(k) if !(self.insts.len() < MAX_INSTANCES && self.rng.chance(0.04)) => k,
            _ => {
                if self.insts.len() >= MAX_INSTANCES {
                    let k = self.rng.below(self.insts.len());
                    self.op_free_instance(k);
                }
                self.op_instantiate();
                return;
            }
        };
        let phase = self.insts[k].s.phase;
        // Mostly calls that fit the state (to get deep), the rest anything.
        let fitting: &[(u8, u32)] = match phase {
            P::Instantiated => &[(0, 10), (1, 8), (3, 14), (6, 4), (9, 3)],
            P::Init => &[(2, 10), (3, 10), (4, 10), (6, 3), (9, 2)],
            P::StepComplete => &[
                (5, 20),
                (3, 8),
                (4, 8),
                (6, 5),
                (7, 4),
                (8, 2),
                (9, 2),
                (10, 3),
            ],
            P::StepFailed | P::Terminated => &[(4, 6), (7, 6), (8, 4), (11, 5), (10, 2), (12, 3)],
            P::Error => &[(11, 8), (9, 6), (10, 3), (4, 2), (12, 2)],
            P::Fatal => &[(12, 5), (4, 2), (11, 1)],
            P::Unknown => &[(11, 6), (5, 4), (4, 4), (3, 2)],
        };
        let op = if self.rng.chance(0.7) {
            let total: u32 = fitting.iter().map(|f| f.1).sum();
            let mut r = self.rng.below(total as usize) as u32;
            let mut chosen = fitting[0].0;
            for &(o, w) in fitting {
                if r < w {
                    chosen = o;
                    break;
                }
                r -= w;
            }
            chosen
        } else {
            self.rng.below(19) as u8
        };
        match op {
            0 => self.op_setup(k),
            1 => self.simple_call(k, 0),
            2 => self.simple_call(k, 1),
            3 => {
                let base = self.rng.pick(&BASES);
                self.op_set(k, base)
            }
            4 => {
                let base = self.rng.pick(&BASES);
                self.op_get(k, base)
            }
            5 => self.op_do_step(k),
            6 => match self.rng.below(4) {
                0 => self.op_get_state(k, false),
                1 => self.op_set_state(k),
                2 => self.op_serialize(k),
                _ => self.op_deserialize(k),
            },
            7 => self.op_status(k),
            8 => self.simple_call(k, 2),
            9 => self.op_debug_logging(k),
            10 => match self.rng.below(3) {
                0 => self.op_get_state(k, false),
                1 => self.op_serialize(k),
                _ => self.op_deserialize(k),
            },
            11 => self.simple_call(k, 3),
            12 => {
                if self.rng.chance(0.5) {
                    self.op_free_instance(k);
                } else {
                    self.op_set_state(k);
                }
            }
            13 => self.op_unsupported(k),
            14 => self.op_free_state(k),
            15 => self.op_bad_component(),
            16 => self.op_platform(),
            17 => self.op_free_instance(k),
            _ => self.op_instantiate(),
        }
    }
}

/// Runs sequence `seq` (calls from `seed`) against `t`; panics with the trace on a violation.
#[allow(clippy::too_many_arguments)]
pub fn run_sequence(
    t: &Target,
    fmu_index: usize,
    foreign: &Foreign,
    cfg: &Config,
    seed: u64,
    seq: u64,
    stats: &mut Stats,
) {
    SLOT.with(|s| {
        s.sequence.store(seq, Ordering::SeqCst);
        s.fmu.store(fmu_index as u64, Ordering::SeqCst);
    });
    let callbacks_before = CALLBACK_CALLS.load(Ordering::SeqCst);
    let mut s = Seq {
        t,
        foreign,
        cfg,
        rng: Rng::new(sequence_seed(seed, fmu_index, seq)),
        insts: Vec::new(),
        dead_handles: Vec::new(),
        blobs: Vec::new(),
        trace: Vec::new(),
        stats,
        generation: 0,
        calls: 0,
        fmu_index,
        seq,
    };
    let _ = s.fmu_index;
    let len = 5 + s.rng.below(cfg.max_calls.saturating_sub(4).max(1));
    s.op_instantiate();
    while s.calls < len {
        s.step();
    }
    if CALLBACK_CALLS.load(Ordering::SeqCst) != callbacks_before {
        s.fail("the FMU called allocateMemory/freeMemory/stepFinished".into());
    }
    // Free every state of one instance explicitly, then every instance (Drop).
    if let Some(k) = s.pick_inst() {
        let handles: Vec<usize> = s.insts[k].states.iter().map(|e| e.handle).collect();
        for h in handles {
            let c = s.insts[k].comp;
            let f = s.t.lib.api.free_fmu_state;
            let mut p = h as fmi2FMUstate;
            let got = s.call(12, "fmi2FreeFMUstate", || unsafe { f(c, &mut p) });
            let want = if s.insts[k].s.phase == P::Fatal {
                Want::Any
            } else {
                Want::Ok
            };
            s.check(
                k,
                &format!("fmi2FreeFMUstate({h:#x}) at the end"),
                got,
                want,
            );
        }
    }
    s.stats.sequences += 1;
}

/// A serialized state of `t` (instantiate, initialize, two steps, get, serialize), for the
/// other FMUs to refuse; and a live component for them to refuse.
pub fn sample_blob(t: &Target) -> Result<(Vec<u8>, fmi_import::Instance), String> {
    let inst = fmi_import::Instance::instantiate(
        &t.lib,
        "foreign",
        &t.guid,
        Some(&t.resource_uri),
        false,
        false,
    )?;
    let e = |e: fmi_import::CallError| e.to_string();
    inst.setup_experiment(0.0, None).map_err(e)?;
    inst.enter_initialization_mode().map_err(e)?;
    inst.exit_initialization_mode().map_err(e)?;
    inst.do_step(0.0, t.default_step).map_err(e)?;
    let state = inst.get_fmu_state().map_err(e)?;
    let bytes = inst.serialize_fmu_state(&state).map_err(e)?;
    inst.free_fmu_state(state).map_err(e)?;
    Ok((bytes, inst))
}

/// Message of a caught panic.
pub fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "panic".into())
}
