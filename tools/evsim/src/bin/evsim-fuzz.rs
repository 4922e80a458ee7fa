//! evsim-fuzz: a fuzzer of the FMI 2.0 C ABI of the packaged FMUs, and a load/unload loop.
//!
//! Random sequences of FMI calls with random arguments go through the raw function pointers
//! (`Library::api`): NULL pointers, unknown value references, n = 0 and n > 0 with NULL arrays,
//! NaN/inf/huge values, calls in every state, FMU states (own, foreign, freed, serialized,
//! truncated, corrupted, forged), the status functions, SetDebugLogging, the unsupported
//! functions, Reset, FreeInstance and several instances at once. A model of the FMI 2.0
//! co-simulation state machine as tools/fmi-export/src/instance.rs implements it predicts every
//! result; the fuzzer asserts: no crash, no hang (a watchdog bounds every call), a refused call
//! returns fmi2Error (fmi2Discard for the status kinds that do not exist, fmi2Fatal in the fatal
//! state) and logs at least one line when its category is on, a call that should succeed
//! returns fmi2OK, and every value read back is the value set.
//!
//! Never passed: freed components, random addresses (undefined behaviour the standard does not
//! ask an FMU to survive). FMU state handles of other instances and handles freed by us are
//! passed: the runtime keeps states in a per-instance map and only looks handles up.
//!
//! tools/evsim/tests/fuzz_abi.rs runs this engine (it includes this file as a module).
//!
//! usage: evsim-fuzz [--seconds N | --sequences N] [--seed S] [--fmu ID]... [--dist DIR]
//!                   [--max-calls N] [--call-timeout SECONDS] [--load-cycles N]
//!                   [--replay SEQUENCE --fmu ID]   (prints every call of that sequence)

use evsim::fmu::{Library, LogCapture, LogLine};
use evsim::md::{self, Causality, Kind, Value};
use fmi_sys::fmi2::*;
use std::collections::BTreeMap;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

pub const FMU_IDS: &[&str] = &["Battery", "Vehicle", "Driver", "MotorDrive"];

const OK: u32 = fmi2Status_fmi2OK;
const WARNING: u32 = fmi2Status_fmi2Warning;
const DISCARD: u32 = fmi2Status_fmi2Discard;
const ERROR: u32 = fmi2Status_fmi2Error;
const FATAL: u32 = fmi2Status_fmi2Fatal;

fn status_name(s: u32) -> &'static str {
    match s {
        OK => "OK",
        WARNING => "Warning",
        DISCARD => "Discard",
        ERROR => "Error",
        FATAL => "Fatal",
        _ => "Pending/unknown",
    }
}

// ---- deterministic PRNG (splitmix64) ----------------------------------------------------------

pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }
}

/// The seed of sequence `seq` of FMU number `fmu` in a run with `seed`.
pub fn sequence_seed(seed: u64, fmu: usize, seq: u64) -> u64 {
    let mut r = Rng::new(seed ^ ((fmu as u64) << 56) ^ seq.wrapping_mul(0x2545_f491_4f6c_dd1d));
    r.next_u64()
}

// ---- what the modelDescription says --------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Base {
    Real,
    Integer,
    Boolean,
    String,
}

const BASES: [Base; 4] = [Base::Real, Base::Integer, Base::Boolean, Base::String];

impl Base {
    fn index(self) -> usize {
        self as usize
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Val {
    R(f64),
    I(i32),
    B(bool),
    S(String),
}

impl Val {
    fn same(&self, other: &Val) -> bool {
        match (self, other) {
            // Bit for bit: a master compares what it set with what it reads (NaN is never
            // stored, and -0.0 set must read back as -0.0).
            (Val::R(a), Val::R(b)) => a.to_bits() == b.to_bits(),
            (a, b) => a == b,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Var {
    pub name: String,
    pub base: Base,
    pub vr: u32,
    pub causality: Causality,
    pub start: Option<Val>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// Items of an enumeration (values 1..=n), accessed as Integer.
    pub enum_items: Option<usize>,
}

impl Var {
    fn is_input(&self) -> bool {
        self.causality == Causality::Input
    }
    fn is_parameter(&self) -> bool {
        self.causality == Causality::Parameter
    }
    /// Whether instance.rs lets fmi2Set* write this variable in `phase`.
    fn settable_in(&self, phase: Phase) -> bool {
        match phase {
            Phase::Instantiated | Phase::Init => self.is_input() || self.is_parameter(),
            Phase::StepComplete => self.is_input(),
            _ => false,
        }
    }
    fn tracked(&self) -> bool {
        self.is_input() || self.is_parameter()
    }
}

/// One packaged FMU, loaded.
pub struct Target {
    pub id: String,
    pub lib: Arc<Library>,
    pub guid: String,
    pub resource_uri: String,
    pub vars: Vec<Var>,
    /// One past the largest value reference of each base type: a reference at or above it is
    /// another type's or unknown, and that type's get and set refuse it either way.
    pub table_len: [u32; 4],
    pub max_step_var: Option<usize>,
    pub default_step: f64,
}

/// A start value as the fuzzer's model of an instance keeps it.
fn start_value(v: &Value) -> Val {
    match v {
        Value::Real(x) => Val::R(*x),
        Value::Integer(i) | Value::Enumeration(i) => Val::I(*i),
        Value::Boolean(b) => Val::B(*b),
        Value::String(t) => Val::S(t.clone()),
    }
}

impl Target {
    /// `xml` is the archive's modelDescription.xml; `resource_uri` the file: URI of resources/.
    pub fn new(lib: Arc<Library>, xml: &str, resource_uri: &str) -> Result<Target, String> {
        let md = md::parse(xml)?;
        let mut vars = Vec::new();
        let mut table_len = [0u32; 4];
        for v in &md.variables {
            let base = match v.kind {
                Kind::Real => Base::Real,
                Kind::Integer | Kind::Enumeration => Base::Integer,
                Kind::Boolean => Base::Boolean,
                Kind::String => Base::String,
            };
            let enum_items = if v.kind == Kind::Enumeration {
                let t = v.declared_type.as_deref().unwrap_or_default();
                Some(md.enumeration_items(t).map_or(0, |i| i.len()))
            } else {
                None
            };
            let slot = &mut table_len[base.index()];
            *slot = (*slot).max(v.value_reference + 1);
            vars.push(Var {
                name: v.name.clone(),
                base,
                vr: v.value_reference,
                causality: v.causality,
                start: v.start.as_ref().map(start_value),
                min: v.min_f64(),
                max: v.max_f64(),
                enum_items,
            });
        }
        let max_step_var = vars
            .iter()
            .position(|v| v.name == "solver.max_step" && v.base == Base::Real);
        Ok(Target {
            id: md.model_identifier.clone(),
            lib,
            guid: md.guid.clone(),
            resource_uri: resource_uri.to_string(),
            vars,
            table_len,
            max_step_var,
            default_step: md.default_step.unwrap_or(0.1),
        })
    }

    fn vars_of(&self, base: Base) -> Vec<usize> {
        (0..self.vars.len())
            .filter(|&i| self.vars[i].base == base)
            .collect()
    }

    fn start_values(&self) -> Vec<Option<Val>> {
        self.vars
            .iter()
            .map(|v| if v.tracked() { v.start.clone() } else { None })
            .collect()
    }
}

// ---- the model of one instance -------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    Init,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    Fatal,
    /// After a forged FMU state was restored: anything may happen until fmi2Reset.
    Unknown,
}

use Phase as P;

const SETUP: &[Phase] = &[P::Instantiated];
const ENTER: &[Phase] = &[P::Instantiated];
const EXIT: &[Phase] = &[P::Init];
const TERMINATE: &[Phase] = &[P::StepComplete, P::StepFailed];
const GET: &[Phase] = &[P::Init, P::StepComplete, P::StepFailed, P::Terminated];
const SET: &[Phase] = &[P::Instantiated, P::Init, P::StepComplete];
const DO_STEP: &[Phase] = &[P::StepComplete];
const STATUS: &[Phase] = &[P::StepComplete, P::StepFailed, P::Terminated];
const GET_STATE: &[Phase] = &[
    P::Instantiated,
    P::Init,
    P::StepComplete,
    P::StepFailed,
    P::Terminated,
];

/// The runtime's part of an FMU state, as far as the fuzzer knows it.
#[derive(Clone, Debug)]
struct Snap {
    phase: Phase,
    time: f64,
    stop: Option<f64>,
    start_time: f64,
    last_ok: f64,
    terminated: bool,
    /// The value of each input and parameter (None: not tracked or unknown).
    values: Vec<Option<Val>>,
}

impl Snap {
    fn fresh(t: &Target) -> Snap {
        Snap {
            phase: P::Instantiated,
            time: 0.0,
            stop: None,
            start_time: 0.0,
            last_ok: 0.0,
            terminated: false,
            values: t.start_values(),
        }
    }
    fn unknown(t: &Target) -> Snap {
        Snap {
            phase: P::Unknown,
            values: vec![None; t.vars.len()],
            ..Snap::fresh(t)
        }
    }
}

struct StateEntry {
    handle: usize,
    snap: Snap,
    generation: u64,
}

const CATEGORIES: [&str; 6] = [
    "logEvents",
    "logStatusWarning",
    "logStatusDiscard",
    "logStatusError",
    "logStatusFatal",
    "logAll",
];
const CAT_DISCARD: usize = 2;
const CAT_ERROR: usize = 3;
const CAT_FATAL: usize = 4;

struct Inst {
    comp: fmi2Component,
    log: Box<LogCapture>,
    _callbacks: Box<fmi2CallbackFunctions>,
    has_logger: bool,
    /// Instantiated with the FMU's resources/ location (the Driver reads its cycle there).
    resources_ok: bool,
    /// The instance name the FMU reports in its log lines.
    name: String,
    logging_on: bool,
    disabled: u8,
    enabled: u8,
    s: Snap,
    states: Vec<StateEntry>,
    /// The last fmi2SerializedFMUstateSize: (handle, generation of that state, size).
    last_size: Option<(usize, u64, usize)>,
}

impl Inst {
    fn category_on(&self, cat: usize) -> bool {
        let bit = 1u8 << cat;
        if self.disabled & bit != 0 {
            return false;
        }
        let debug = cat == 0 || cat == 5;
        !debug || self.logging_on || self.enabled & bit != 0
    }
    fn state(&self, handle: usize) -> Option<&StateEntry> {
        self.states.iter().find(|s| s.handle == handle)
    }
    fn in_phase(&self, allowed: &[Phase]) -> bool {
        allowed.contains(&self.s.phase)
    }
    fn known(&self) -> bool {
        !matches!(self.s.phase, P::Unknown)
    }
}

// ---- statistics -----------------------------------------------------------------------------

#[derive(Default)]
pub struct Stats {
    pub sequences: u64,
    pub calls: u64,
    pub by_status: [u64; 5],
    pub by_function: BTreeMap<&'static str, u64>,
    /// Results by function and status ("fmi2DoStep OK").
    pub by_result: BTreeMap<String, u64>,
    /// Observations that are not failures (counted by kind).
    pub notes: BTreeMap<String, u64>,
}

impl Stats {
    pub fn merge(&mut self, other: &Stats) {
        self.sequences += other.sequences;
        self.calls += other.calls;
        for i in 0..5 {
            self.by_status[i] += other.by_status[i];
        }
        for (k, v) in &other.by_function {
            *self.by_function.entry(k).or_default() += v;
        }
        for (k, v) in &other.by_result {
            *self.by_result.entry(k.clone()).or_default() += v;
        }
        for (k, v) in &other.notes {
            *self.notes.entry(k.clone()).or_default() += v;
        }
    }
    pub fn summary(&self) -> String {
        let mut s = format!(
            "{} sequences, {} calls; results: OK {}, Warning {}, Discard {}, Error {}, Fatal {}",
            self.sequences,
            self.calls,
            self.by_status[0],
            self.by_status[1],
            self.by_status[2],
            self.by_status[3],
            self.by_status[4]
        );
        if !self.notes.is_empty() {
            s.push_str("\n  notes:");
            for (k, v) in &self.notes {
                s.push_str(&format!("\n    {v} x {k}"));
            }
        }
        s
    }
}

// ---- watchdog ----------------------------------------------------------------------------------

/// What one fuzzing thread is doing, for the watchdog.
#[derive(Default)]
struct Slot {
    call_started_ms: AtomicU64,
    sequence: AtomicU64,
    fmu: AtomicU64,
    call: AtomicU64,
}

static SLOTS: std::sync::Mutex<Vec<Arc<Slot>>> = std::sync::Mutex::new(Vec::new());
static WATCHDOG: std::sync::Once = std::sync::Once::new();

thread_local! {
    static SLOT: Arc<Slot> = {
        let slot = Arc::new(Slot::default());
        SLOTS.lock().unwrap_or_else(|p| p.into_inner()).push(slot.clone());
        slot
    };
}

fn now_ms() -> u64 {
    static EPOCH: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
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

const FUNCTION_NAMES: &[&str] = &[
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

extern "C" {
    // The importer's C logger (tools/evsim/csrc/logger.c): vsnprintf, then the LogCapture.
    fn evsim_fmi2_logger(
        env: *mut c_void,
        instance: *const c_char,
        status: fmi2Status,
        category: *const c_char,
        format: *const c_char,
        ...
    );
}

/// Calls of the memory and stepFinished callbacks: the FMUs declare
/// canNotUseMemoryManagementFunctions and canRunAsynchronuously="false", so these stay 0.
pub static CALLBACK_CALLS: AtomicU64 = AtomicU64::new(0);

unsafe extern "C" fn alloc_callback(_n: usize, _size: usize) -> *mut c_void {
    CALLBACK_CALLS.fetch_add(1, Ordering::SeqCst);
    std::ptr::null_mut()
}

unsafe extern "C" fn free_callback(_p: *mut c_void) {
    CALLBACK_CALLS.fetch_add(1, Ordering::SeqCst);
}

unsafe extern "C" fn step_finished_callback(_env: *mut c_void, _status: fmi2Status) {
    CALLBACK_CALLS.fetch_add(1, Ordering::SeqCst);
}

// ---- serialized states ---------------------------------------------------------------------------

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

/// A blob with one payload byte changed and the checksum recomputed (layout of
/// tools/fmi-export/src/blob.rs): it passes every integrity check and reaches the decoder.
fn forge(blob: &[u8], rng: &mut Rng) -> Option<Vec<u8>> {
    let guid_len = u16::from_le_bytes(blob.get(12..14)?.try_into().ok()?) as usize;
    let payload_start = 14 + guid_len + 8;
    let payload_len = blob.len().checked_sub(payload_start + 8)?;
    if payload_len == 0 {
        return None;
    }
    let mut out = blob.to_vec();
    let at = payload_start + rng.below(payload_len);
    out[at] = match rng.below(4) {
        0 => out[at] ^ (1 << rng.below(8)),
        1 => 0xff,
        2 => 0,
        _ => rng.next_u64() as u8,
    };
    let body = out.len() - 8;
    let sum = fnv1a(&out[..body]);
    out[body..].copy_from_slice(&sum.to_le_bytes());
    Some(out)
}

struct Blob {
    bytes: Vec<u8>,
    snap: Snap,
}

// ---- what a result must be -------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
enum Want {
    Ok,
    Error,
    Discard,
    OkOrError,
    /// Unknown phase: anything but a crash (logs are still checked).
    Any,
    /// A step that can run: OK, Warning (the model reported something and went on, e.g. a
    /// motor drive without bus voltage), Discard (stopped early) or Error (integration failed).
    Step,
}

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

const MAX_INSTANCES: usize = 4;

/// One random sequence of calls against one FMU.
struct Seq<'a> {
    t: &'a Target,
    foreign: &'a Foreign,
    cfg: &'a Config,
    rng: Rng,
    insts: Vec<Inst>,
    /// Handles freed by us (or by FreeInstance): lookups only, never dereferenced.
    dead_handles: Vec<usize>,
    blobs: Vec<Blob>,
    trace: Vec<String>,
    stats: &'a mut Stats,
    generation: u64,
    calls: usize,
    fmu_index: usize,
    seq: u64,
}

impl Drop for Seq<'_> {
    fn drop(&mut self) {
        let free = self.t.lib.api.free_instance.expect("resolved");
        for inst in self.insts.drain(..) {
            // SAFETY: a live component of this library, freed once.
            unsafe { free(inst.comp) };
        }
    }
}

fn fmt_f(v: f64) -> String {
    format!("{v:e}")
}

impl<'a> Seq<'a> {
    fn fail(&self, what: String) -> ! {
        let tail: Vec<&String> = self.trace.iter().rev().take(25).collect();
        let mut msg = format!(
            "{}: {what}\n  sequence {} (replay: cargo run --release -p evsim --bin evsim-fuzz -- --fmu {} --replay {} --seed <seed>)\n  last calls, newest first:",
            self.t.id, self.seq, self.t.id, self.seq
        );
        for l in tail {
            msg.push_str("\n    ");
            msg.push_str(l);
        }
        panic!("{msg}");
    }

    fn note(&mut self, what: &str) {
        *self
            .stats
            .notes
            .entry(format!("{}: {what}", self.t.id))
            .or_default() += 1;
    }

    fn record(&mut self, text: String) {
        if self.cfg.echo {
            println!("  {text}");
        }
        if self.trace.len() > 200 {
            self.trace.drain(..100);
        }
        self.trace.push(text);
    }

    /// Brackets one FMI call for the watchdog and the statistics.
    fn call<R>(&mut self, kind: usize, name: &'static str, f: impl FnOnce() -> R) -> R {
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

    /// Checks the status and the log lines of one call on instance `k`.
    fn check(&mut self, k: usize, call: &str, got: u32, want: Want) {
        if got <= FATAL {
            self.stats.by_status[got as usize] += 1;
        }
        let function = call.split(['(', ' ']).next().unwrap_or(call);
        *self
            .stats
            .by_result
            .entry(format!("{function} {}", status_name(got)))
            .or_default() += 1;
        let lines: Vec<LogLine> = self.insts[k]
            .log
            .lines
            .lock()
            .map(|mut l| std::mem::take(&mut *l))
            .unwrap_or_default();
        self.record(format!(
            "[{k}] {call} -> {}{}",
            status_name(got),
            lines
                .iter()
                .map(|l| format!(" | {} {}: {}", status_name(l.status), l.category, l.message))
                .collect::<String>()
        ));
        let inst = &self.insts[k];
        let phase = inst.s.phase;
        let want = if phase == P::Unknown { Want::Any } else { want };
        if inst.s.phase == P::Fatal {
            if got != FATAL {
                self.fail(format!(
                    "{call} in the fatal state returned {}, expected Fatal",
                    status_name(got)
                ));
            }
        } else {
            let ok = match want {
                Want::Ok => got == OK,
                Want::Error => got == ERROR,
                Want::Discard => got == DISCARD,
                Want::OkOrError => got == OK || got == ERROR,
                Want::Any => got <= FATAL && got != WARNING,
                Want::Step => got <= ERROR,
            };
            if got == FATAL && want != Want::Any {
                self.fail(format!(
                    "{call} returned Fatal (a panic inside the FMU) in state {phase:?}"
                ));
            }
            if !ok {
                self.fail(format!(
                    "{call} in state {phase:?} returned {}, expected {want:?}",
                    status_name(got)
                ));
            }
        }
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
        }
        let inst = &self.insts[k];
        if !inst.has_logger {
            return;
        }
        for l in &lines {
            let Some(cat) = CATEGORIES.iter().position(|c| *c == l.category) else {
                self.fail(format!(
                    "{call}: log line under an undeclared category: {l:?}"
                ));
            };
            if !inst.category_on(cat) {
                self.fail(format!(
                    "{call}: logged under {} although that category is off: {l:?}",
                    l.category
                ));
            }
            let status_ok = match cat {
                1 => l.status == WARNING,
                CAT_DISCARD => l.status == DISCARD,
                CAT_ERROR => l.status == ERROR,
                CAT_FATAL => l.status == FATAL,
                _ => l.status == OK,
            };
            if !status_ok {
                self.fail(format!("{call}: status and category disagree: {l:?}"));
            }
            if l.instance != inst.name {
                self.fail(format!(
                    "{call}: log line names instance {:?}, expected {:?}",
                    l.instance, inst.name
                ));
            }
            if l.message.is_empty() {
                self.fail(format!("{call}: empty log message"));
            }
        }
        let has = |status: u32| lines.iter().any(|l| l.status == status);
        let need = |cat: usize, status: u32| inst.category_on(cat) && !has(status);
        let missing = match got {
            ERROR => need(CAT_ERROR, ERROR),
            DISCARD => need(CAT_DISCARD, DISCARD),
            FATAL => need(CAT_FATAL, FATAL),
            _ => false,
        };
        if missing {
            self.fail(format!(
                "{call} returned {} without a log line saying why",
                status_name(got)
            ));
        }
        if got == OK && (has(ERROR) || has(FATAL)) {
            self.fail(format!("{call} returned OK but logged an error"));
        }
    }

    /// Whether the last call was refused by the runtime's non-finite check (its message,
    /// tools/fmi-export/src/instance.rs `refuse_non_finite`).
    fn refused_non_finite(&self) -> bool {
        self.trace
            .last()
            .is_some_and(|l| l.contains("not a finite number, refused"))
    }

    /// Inputs and parameters all at their start values (and a sane time axis): every call that
    /// the state machine allows must then succeed.
    fn strict(&self, k: usize) -> bool {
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

    fn pick_inst(&mut self) -> Option<usize> {
        if self.insts.is_empty() {
            None
        } else {
            Some(self.rng.below(self.insts.len()))
        }
    }

    fn new_generation(&mut self) -> u64 {
        self.generation += 1;
        self.generation
    }

    // ---- instantiate / free ----------------------------------------------------------------

    fn op_instantiate(&mut self) {
        let valid = self.rng.chance(0.8);
        let mut name_bytes: Vec<u8> = match self.rng.below(6) {
            0 => b"fuzz%s%n%x".to_vec(),
            1 => format!("inst{}", self.rng.below(1000)).into_bytes(),
            2 => vec![b'n'; 3000],
            3 => b"caf\xc3\xa9 \xff\xfe".to_vec(),
            _ => format!("{}_{}", self.t.id, self.insts.len()).into_bytes(),
        };
        let mut guid = self.t.guid.clone();
        let mut fmu_type = fmi2Type_fmi2CoSimulation;
        let mut null_name = false;
        let mut null_guid = false;
        let mut null_functions = false;
        if !valid {
            match self.rng.below(7) {
                0 => null_name = true,
                1 => name_bytes.clear(),
                2 => name_bytes = b"  \t ".to_vec(),
                3 => {
                    fmu_type = self
                        .rng
                        .pick(&[fmi2Type_fmi2ModelExchange, 2, 77, u32::MAX])
                }
                4 => guid = "{00000000-0000-0000-0000-000000000000}".into(),
                5 => null_guid = true,
                _ => null_functions = true,
            }
        }
        let resource = match self.rng.below(8) {
            0 => None,
            1 => Some(String::new()),
            2 => Some("file:///nonexistent/dir%20x".to_string()),
            3 => Some("http://example.com/resources".to_string()),
            4 => Some("file://%ZZ%".to_string()),
            _ => Some(self.t.resource_uri.clone()),
        };
        let resources_ok = resource.as_deref() == Some(self.t.resource_uri.as_str());
        let has_logger = self.rng.chance(0.95);
        let with_memory = self.rng.chance(0.2);
        let logging_on = self.rng.chance(0.3);
        let log = Box::new(LogCapture::default());
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: if has_logger {
                Some(evsim_fmi2_logger)
            } else {
                None
            },
            allocateMemory: if with_memory {
                Some(alloc_callback)
            } else {
                None
            },
            freeMemory: if with_memory {
                Some(free_callback)
            } else {
                None
            },
            stepFinished: if with_memory {
                Some(step_finished_callback)
            } else {
                None
            },
            componentEnvironment: &*log as *const LogCapture as *mut c_void,
        });
        let c_name = CString::new(name_bytes.clone()).expect("no NUL");
        let c_guid = CString::new(guid.clone()).expect("no NUL");
        let c_res = resource
            .as_ref()
            .map(|r| CString::new(r.clone()).expect("no NUL"));
        let api = &self.t.lib.api;
        let instantiate = api.instantiate.expect("resolved");
        let visible = self.rng.pick(&[0, 1, -3]);
        let comp = self.call(0, "fmi2Instantiate", || unsafe {
            instantiate(
                if null_name {
                    std::ptr::null()
                } else {
                    c_name.as_ptr()
                },
                fmu_type,
                if null_guid {
                    std::ptr::null()
                } else {
                    c_guid.as_ptr()
                },
                c_res.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                if null_functions {
                    std::ptr::null()
                } else {
                    &*callbacks
                },
                visible,
                logging_on as c_int,
            )
        });
        let lossy = String::from_utf8_lossy(&name_bytes).into_owned();
        let reported = if null_name || lossy.is_empty() {
            self.t.id.clone()
        } else {
            lossy.clone()
        };
        let lines: Vec<LogLine> = log.lines.lock().map(|l| l.clone()).unwrap_or_default();
        self.record(format!(
            "fmi2Instantiate(name {:?}{}, type {fmu_type}, guid {}, resources {:?}, logger {has_logger}, loggingOn {logging_on}, functions {}) -> {}{}",
            if lossy.len() > 40 { format!("{}...", &lossy[..20]) } else { lossy.clone() },
            if null_name { " NULL" } else { "" },
            if null_guid { "NULL".to_string() } else { guid.clone() },
            resource,
            if null_functions { "NULL" } else { "given" },
            if comp.is_null() { "NULL" } else { "component" },
            lines.iter().map(|l| format!(" | {}: {}", l.category, l.message)).collect::<String>()
        ));
        if valid && comp.is_null() {
            self.fail("a valid fmi2Instantiate returned NULL".into());
        }
        if !valid && !comp.is_null() {
            self.fail("an invalid fmi2Instantiate returned a component".into());
        }
        if comp.is_null() {
            if has_logger && !null_functions {
                let named = lines
                    .iter()
                    .any(|l| l.status == ERROR && l.category == "logStatusError");
                if !named {
                    self.fail("a refused fmi2Instantiate logged nothing".into());
                }
                if let Some(l) = lines.iter().find(|l| l.instance != reported) {
                    self.fail(format!(
                        "fmi2Instantiate refusal names instance {:?}, expected {reported:?}",
                        l.instance
                    ));
                }
            }
            return;
        }
        if lines.iter().any(|l| l.status >= ERROR) {
            self.fail(format!(
                "a successful fmi2Instantiate logged an error: {lines:?}"
            ));
        }
        log.lines.lock().map(|mut l| l.clear()).ok();
        self.insts.push(Inst {
            comp,
            log,
            _callbacks: callbacks,
            has_logger,
            resources_ok,
            name: reported,
            logging_on,
            disabled: 0,
            enabled: 0,
            s: Snap::fresh(self.t),
            states: Vec::new(),
            last_size: None,
        });
    }

    fn op_free_instance(&mut self, k: usize) {
        let inst = self.insts.remove(k);
        let free = self.t.lib.api.free_instance.expect("resolved");
        self.call(1, "fmi2FreeInstance", || unsafe { free(inst.comp) });
        self.record(format!("[{k}] fmi2FreeInstance"));
        // The freed instance's handles: never dereferenced by the runtime, only looked up.
        self.dead_handles
            .extend(inst.states.iter().map(|s| s.handle));
    }

    // ---- life cycle ------------------------------------------------------------------------

    fn op_setup(&mut self, k: usize) {
        let start = if self.rng.chance(0.6) {
            0.0
        } else {
            self.rng.pick(&[
                1.5,
                -10.0,
                1e6,
                1e300,
                -1e300,
                5e-324,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ])
        };
        let stop_defined = self.rng.chance(0.5);
        let stop = match self.rng.below(8) {
            0 => start,
            1 => start - 1.0,
            2 => f64::NAN,
            3 => f64::INFINITY,
            4 => start + 10.0,
            5 => start + 3600.0,
            6 => 1e300,
            _ => start + 100.0,
        };
        let tolerance = self.rng.pick(&[1e-6, f64::NAN, -1.0, 0.0]);
        let inst = &self.insts[k];
        let want = if !inst.known() {
            Want::Any
        } else if !inst.in_phase(SETUP)
            || !start.is_finite()
            || (stop_defined && (stop.is_nan() || stop < start))
        {
            Want::Error
        } else {
            Want::Ok
        };
        let f = self.t.lib.api.setup_experiment.expect("resolved");
        let c = inst.comp;
        let tol_def = self.rng.pick(&[0, 1, 5]);
        let got = self.call(2, "fmi2SetupExperiment", || unsafe {
            f(c, tol_def, tolerance, start, stop_defined as c_int, stop)
        });
        self.check(
            k,
            &format!(
                "fmi2SetupExperiment(start {}, stop {} defined {stop_defined})",
                fmt_f(start),
                fmt_f(stop)
            ),
            got,
            want,
        );
        if got == OK && self.insts[k].known() {
            let s = &mut self.insts[k].s;
            s.start_time = start;
            s.time = start;
            s.last_ok = start;
            s.stop = stop_defined.then_some(stop);
        }
    }

    fn simple_call(&mut self, k: usize, which: usize) {
        let api = &self.t.lib.api;
        let (name, f, allowed): (&'static str, fmi2EnterInitializationModeTYPE, &[Phase]) =
            match which {
                0 => (
                    "fmi2EnterInitializationMode",
                    api.enter_initialization_mode,
                    ENTER,
                ),
                1 => (
                    "fmi2ExitInitializationMode",
                    api.exit_initialization_mode,
                    EXIT,
                ),
                2 => ("fmi2Terminate", api.terminate, TERMINATE),
                _ => ("fmi2Reset", api.reset, &[]),
            };
        let f = f.expect("resolved");
        let inst = &self.insts[k];
        let c = inst.comp;
        let is_reset = which == 3;
        let want = if !inst.known() {
            Want::Any
        } else if is_reset {
            Want::Ok
        } else if !inst.in_phase(allowed) {
            Want::Error
        } else if which == 1 && !self.strict(k) {
            Want::OkOrError
        } else {
            Want::Ok
        };
        let kind = [3, 4, 5, 6][which.min(3)];
        let got = self.call(kind, name, || unsafe { f(c) });
        self.check(k, name, got, want);
        let t = self.t;
        let inst = &mut self.insts[k];
        if inst.s.phase == P::Fatal {
            return;
        }
        if got == FATAL {
            inst.s.phase = P::Fatal;
            return;
        }
        if got == OK {
            match which {
                0 if inst.known() => inst.s.phase = P::Init,
                1 if inst.known() => inst.s.phase = P::StepComplete,
                2 if inst.known() => inst.s.phase = P::Terminated,
                3 => {
                    inst.s = Snap::fresh(t);
                    inst.last_size = None;
                }
                _ => {}
            }
        } else if got == ERROR && which == 1 && inst.known() && allowed.contains(&inst.s.phase) {
            // Initialization failed: the instance is in the error state.
            inst.s.phase = P::Error;
        }
    }

    // ---- values ------------------------------------------------------------------------------

    /// Value references for a get or set of `base`: mostly declared ones, some unknown.
    fn pick_vrs(
        &mut self,
        base: Base,
        n: usize,
        settable_for: Option<Phase>,
    ) -> Vec<(u32, Option<usize>)> {
        let all = self.t.vars_of(base);
        let settable: Vec<usize> = match settable_for {
            Some(p) => all
                .iter()
                .copied()
                .filter(|&i| self.t.vars[i].settable_in(p))
                .collect(),
            None => Vec::new(),
        };
        let len = self.t.table_len[base.index()];
        (0..n)
            .map(|_| {
                if all.is_empty() || self.rng.chance(0.06) {
                    let vr = self.rng.pick(&[len, len + 1, len + 1000, u32::MAX]);
                    (vr, None)
                } else if !settable.is_empty() && self.rng.chance(0.8) {
                    let i = self.rng.pick(&settable);
                    (self.t.vars[i].vr, Some(i))
                } else {
                    let i = self.rng.pick(&all);
                    (self.t.vars[i].vr, Some(i))
                }
            })
            .collect()
    }

    fn op_get(&mut self, k: usize, base: Base) {
        let n = self.rng.pick(&[0, 1, 1, 2, 3, 5, 8]);
        let null_vr = n > 0 && self.rng.chance(0.05);
        let null_values = n > 0 && self.rng.chance(0.05);
        let null_at_zero = n == 0 && self.rng.chance(0.5);
        let picks = self.pick_vrs(base, n, None);
        let vrs: Vec<u32> = picks.iter().map(|p| p.0).collect();
        let inst = &self.insts[k];
        let c = inst.comp;
        let unknown_vr = picks.iter().any(|p| p.1.is_none());
        let want = if !inst.known() {
            Want::Any
        } else if null_vr || null_values || !inst.in_phase(GET) || unknown_vr {
            Want::Error
        } else if self.strict(k) {
            Want::Ok
        } else {
            Want::OkOrError
        };
        let vr_ptr = if null_vr || null_at_zero {
            std::ptr::null()
        } else {
            vrs.as_ptr()
        };
        let api = &self.t.lib.api;
        let mut reals = vec![f64::from_bits(0x7ff4_dead_beef_0000); n];
        let mut ints = vec![0x5a5a_5a5a as c_int; n];
        let mut strs: Vec<fmi2String> = vec![std::ptr::null(); n];
        let (name, got) = match base {
            Base::Real => {
                let f = api.get_real.expect("resolved");
                let out = if null_values || null_at_zero {
                    std::ptr::null_mut()
                } else {
                    reals.as_mut_ptr()
                };
                (
                    "fmi2GetReal",
                    self.call(7, "fmi2GetReal", || unsafe { f(c, vr_ptr, n, out) }),
                )
            }
            Base::Integer | Base::Boolean => {
                let out = if null_values || null_at_zero {
                    std::ptr::null_mut()
                } else {
                    ints.as_mut_ptr()
                };
                if base == Base::Integer {
                    let f = api.get_integer.expect("resolved");
                    (
                        "fmi2GetInteger",
                        self.call(7, "fmi2GetInteger", || unsafe { f(c, vr_ptr, n, out) }),
                    )
                } else {
                    let f = api.get_boolean.expect("resolved");
                    (
                        "fmi2GetBoolean",
                        self.call(7, "fmi2GetBoolean", || unsafe { f(c, vr_ptr, n, out) }),
                    )
                }
            }
            Base::String => {
                let f = api.get_string.expect("resolved");
                let out = if null_values || null_at_zero {
                    std::ptr::null_mut()
                } else {
                    strs.as_mut_ptr()
                };
                (
                    "fmi2GetString",
                    self.call(7, "fmi2GetString", || unsafe { f(c, vr_ptr, n, out) }),
                )
            }
        };
        // Strings are valid until the next call into the instance: read them now.
        let texts: Vec<Option<String>> = strs
            .iter()
            .map(|&p| {
                (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
            })
            .collect();
        self.check(
            k,
            &format!(
                "{name}(vr {vrs:?}{}{})",
                if null_vr { ", vr NULL" } else { "" },
                if null_values { ", values NULL" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
        }
        if got == ERROR && base == Base::Real && self.refused_non_finite() {
            // The model let a non-finite output through to the runtime's last check: a
            // cause not refused up front (counted; the read itself was correct).
            self.note("a non-finite output refused by the runtime's check (fmi2GetReal Error)");
        }
        if got != OK || !self.insts[k].known() || n == 0 {
            return;
        }
        let strict = self.strict(k);
        for (j, (vr, idx)) in picks.iter().enumerate() {
            let Some(i) = *idx else { continue };
            let var = &self.t.vars[i];
            let got_val = match base {
                Base::Real => Val::R(reals[j]),
                Base::Integer => Val::I(ints[j]),
                Base::Boolean => {
                    if ints[j] != 0 && ints[j] != 1 {
                        self.fail(format!(
                            "fmi2GetBoolean of {} (vr {vr}) returned {}, not fmi2True/fmi2False",
                            var.name, ints[j]
                        ));
                    }
                    Val::B(ints[j] != 0)
                }
                Base::String => match &texts[j] {
                    Some(s) => Val::S(s.clone()),
                    None => self.fail(format!(
                        "fmi2GetString of {} (vr {vr}) returned OK with a NULL string",
                        var.name
                    )),
                },
            };
            if let Some(expected) = &self.insts[k].s.values[i] {
                if !expected.same(&got_val) {
                    self.fail(format!(
                        "{name} of {} (vr {vr}) returned {got_val:?}, expected {expected:?} (the value set or the start value)",
                        var.name
                    ));
                }
            }
            // A master propagates a NaN into every other FMU: an FMU must refuse the read
            // (fmi2Error) rather than hand out a non-finite number, in any state.
            if let Val::R(x) = got_val {
                if !x.is_finite() {
                    let after = if strict {
                        "with every input and parameter at its start value"
                    } else {
                        "after random inputs/parameters"
                    };
                    self.fail(format!(
                        "{name} of {} (vr {vr}) returned OK with the non-finite value {x} ({after})",
                        var.name
                    ));
                }
            }
        }
    }

    /// A random value for `var`, and whether the runtime must accept it (Some(true)), refuse it
    /// (Some(false)), or may do either (None: a value on a bound that may be exclusive).
    fn gen_value(&mut self, var: &Var, current: Option<&Val>) -> (Val, Option<bool>) {
        match var.base {
            Base::Real => {
                let start = match (current, &var.start) {
                    (Some(Val::R(v)), _) if self.rng.chance(0.5) => *v,
                    (_, Some(Val::R(v))) => *v,
                    _ => 0.0,
                };
                let v = match self.rng.below(11) {
                    0..=2 => start,
                    10 => {
                        let sign = if self.rng.chance(0.7) { 1.0 } else { -1.0 };
                        start + sign * 10f64.powf(self.rng.unit() * 4.0)
                    }
                    3..=4 => {
                        let f = 2f64.powf(self.rng.unit() * 2.0 - 1.0);
                        if start == 0.0 {
                            self.rng.unit() * 10.0 - 2.0
                        } else {
                            start * f
                        }
                    }
                    5 => match (var.min, var.max) {
                        (Some(lo), Some(hi)) => lo + (hi - lo) * self.rng.unit(),
                        (Some(lo), None) => lo + self.rng.unit() * 100.0,
                        _ => self.rng.unit() * 200.0 - 100.0,
                    },
                    6 => {
                        let bounds: Vec<f64> = [var.min, var.max].into_iter().flatten().collect();
                        if bounds.is_empty() {
                            -start - 1.0
                        } else {
                            let b = self.rng.pick(&bounds);
                            match self.rng.below(3) {
                                0 => b,
                                1 => b - 1e-3 * b.abs().max(1.0),
                                _ => b + 1e-3 * b.abs().max(1.0),
                            }
                        }
                    }
                    7 => self.rng.pick(&[
                        f64::NAN,
                        f64::INFINITY,
                        f64::NEG_INFINITY,
                        f64::from_bits(0x7ff0_0000_0000_0001),
                        -f64::NAN,
                    ]),
                    _ => self.rng.pick(&[
                        1e300,
                        -1e300,
                        f64::MAX,
                        -f64::MAX,
                        f64::MIN_POSITIVE,
                        5e-324,
                        -0.0,
                        1e30,
                        -1e30,
                        1e-30,
                    ]),
                };
                let verdict = if !v.is_finite()
                    || var.min.is_some_and(|lo| v < lo)
                    || var.max.is_some_and(|hi| v > hi)
                {
                    Some(false)
                } else if Some(v) == var.min || Some(v) == var.max {
                    None
                } else {
                    Some(true)
                };
                (Val::R(v), verdict)
            }
            Base::Integer => {
                if let Some(items) = var.enum_items {
                    let v = if self.rng.chance(0.7) && items > 0 {
                        1 + self.rng.below(items) as i32
                    } else {
                        self.rng
                            .pick(&[0, items as i32 + 1, -1, i32::MIN, i32::MAX])
                    };
                    return (Val::I(v), Some(v >= 1 && (v as usize) <= items));
                }
                let start = match (current, &var.start) {
                    (Some(Val::I(v)), _) if self.rng.chance(0.5) => *v,
                    (_, Some(Val::I(v))) => *v,
                    _ => 0,
                };
                let lo = var.min.map(|m| m as i32);
                let hi = var.max.map(|m| m as i32);
                let v = match self.rng.below(8) {
                    0..=2 => start,
                    3..=4 => lo.unwrap_or(0).saturating_add(self.rng.below(100) as i32),
                    5 => lo.map_or(-1, |l| l.saturating_sub(1)),
                    6 => hi.map_or(1000, |h| h.saturating_add(1)),
                    _ => self.rng.pick(&[i32::MIN, i32::MAX, 0, -1]),
                };
                let ok = lo.is_none_or(|l| v >= l) && hi.is_none_or(|h| v <= h);
                (Val::I(v), Some(ok))
            }
            Base::Boolean => (Val::B(self.rng.chance(0.5)), Some(true)),
            Base::String => {
                let s = match self.rng.below(7) {
                    0 => String::new(),
                    1 => "%s%n%s%n%x".to_string(),
                    2 => "nonexistent_cycle.csv".to_string(),
                    3 => "r\u{e9}sum\u{e9} \u{2206}".to_string(),
                    4 => "x".repeat(5000),
                    5 => "/".to_string(),
                    _ => match &var.start {
                        Some(Val::S(s)) => s.clone(),
                        _ => String::new(),
                    },
                };
                (Val::S(s), Some(true))
            }
        }
    }

    fn op_set(&mut self, k: usize, base: Base) {
        let n = self.rng.pick(&[0, 1, 1, 1, 2, 3]);
        let null_vr = n > 0 && self.rng.chance(0.04);
        let null_values = n > 0 && self.rng.chance(0.04);
        let null_element = base == Base::String && n > 0 && self.rng.chance(0.05);
        let null_at_zero = n == 0 && self.rng.chance(0.5);
        let phase = self.insts[k].s.phase;
        let picks = self.pick_vrs(base, n, Some(phase));
        let mut vals = Vec::with_capacity(n);
        // None: accepted; Some(false): refused; ambiguous otherwise.
        let mut verdict = Some(true);
        let mut merge = |v: Option<bool>| {
            verdict = match (verdict, v) {
                (Some(false), _) | (_, Some(false)) => Some(false),
                (None, _) | (_, None) => None,
                _ => Some(true),
            }
        };
        for &(_, idx) in &picks {
            match idx {
                None => {
                    merge(Some(false));
                    vals.push(match base {
                        Base::Real => Val::R(1.0),
                        Base::Integer => Val::I(1),
                        Base::Boolean => Val::B(true),
                        Base::String => Val::S(String::new()),
                    });
                }
                Some(i) => {
                    let var = self.t.vars[i].clone();
                    let current = self.insts[k].s.values[i].clone();
                    let (v, ok) = self.gen_value(&var, current.as_ref());
                    if !var.settable_in(phase) {
                        merge(Some(false));
                    } else {
                        merge(ok);
                    }
                    vals.push(v);
                }
            }
        }
        if null_vr || null_values || null_element {
            merge(Some(false));
        }
        let inst = &self.insts[k];
        let want = if !inst.known() {
            Want::Any
        } else if null_vr || null_values || null_element || !inst.in_phase(SET) {
            Want::Error
        } else {
            match verdict {
                Some(true) => Want::Ok,
                Some(false) => Want::Error,
                None => Want::OkOrError,
            }
        };
        let c = inst.comp;
        let vrs: Vec<u32> = picks.iter().map(|p| p.0).collect();
        let vr_ptr = if null_vr || null_at_zero {
            std::ptr::null()
        } else {
            vrs.as_ptr()
        };
        let api = &self.t.lib.api;
        let got = match base {
            Base::Real => {
                let raw: Vec<f64> = vals
                    .iter()
                    .map(|v| if let Val::R(x) = v { *x } else { 0.0 })
                    .collect();
                let p = if null_values || null_at_zero {
                    std::ptr::null()
                } else {
                    raw.as_ptr()
                };
                let f = api.set_real.expect("resolved");
                self.call(8, "fmi2SetReal", || unsafe { f(c, vr_ptr, n, p) })
            }
            Base::Integer | Base::Boolean => {
                let raw: Vec<c_int> = vals
                    .iter()
                    .map(|v| match v {
                        Val::I(x) => *x,
                        // fmi2True is 1, but any non-zero value is true.
                        Val::B(true) => self.rng.pick(&[1, 1, 2, -1]),
                        Val::B(false) => 0,
                        _ => 0,
                    })
                    .collect();
                let p = if null_values || null_at_zero {
                    std::ptr::null()
                } else {
                    raw.as_ptr()
                };
                if base == Base::Integer {
                    let f = api.set_integer.expect("resolved");
                    self.call(8, "fmi2SetInteger", || unsafe { f(c, vr_ptr, n, p) })
                } else {
                    let f = api.set_boolean.expect("resolved");
                    self.call(8, "fmi2SetBoolean", || unsafe { f(c, vr_ptr, n, p) })
                }
            }
            Base::String => {
                let owned: Vec<CString> = vals
                    .iter()
                    .map(|v| match v {
                        Val::S(s) => CString::new(s.clone()).expect("no NUL"),
                        _ => CString::default(),
                    })
                    .collect();
                let mut ptrs: Vec<fmi2String> = owned.iter().map(|s| s.as_ptr()).collect();
                if null_element {
                    let j = self.rng.below(n);
                    ptrs[j] = std::ptr::null();
                }
                let p = if null_values || null_at_zero {
                    std::ptr::null()
                } else {
                    ptrs.as_ptr()
                };
                let f = api.set_string.expect("resolved");
                let got = self.call(8, "fmi2SetString", || unsafe { f(c, vr_ptr, n, p) });
                // The FMU copied the strings: overwrite ours before anything reads them back.
                drop(owned);
                got
            }
        };
        let shown: Vec<String> = vals
            .iter()
            .map(|v| match v {
                Val::R(x) => fmt_f(*x),
                Val::S(s) if s.len() > 20 => format!("{:?}...", &s[..10]),
                v => format!("{v:?}"),
            })
            .collect();
        let name = [
            "fmi2SetReal",
            "fmi2SetInteger",
            "fmi2SetBoolean",
            "fmi2SetString",
        ][base.index()];
        self.check(
            k,
            &format!(
                "{name}(vr {vrs:?} = {shown:?}{}{}{})",
                if null_vr { ", vr NULL" } else { "" },
                if null_values { ", values NULL" } else { "" },
                if null_element { ", a NULL string" } else { "" }
            ),
            got,
            want,
        );
        let inst = &mut self.insts[k];
        if got == FATAL {
            inst.s.phase = P::Fatal;
        }
        if got == OK && inst.known() {
            for ((_, idx), v) in picks.iter().zip(vals) {
                if let Some(i) = *idx {
                    inst.s.values[i] = Some(v);
                }
            }
        }
    }

    // ---- stepping ------------------------------------------------------------------------------

    fn max_step(&self, k: usize) -> Option<f64> {
        let i = self.t.max_step_var?;
        match &self.insts[k].s.values[i] {
            Some(Val::R(v)) => Some(*v),
            _ => None,
        }
    }

    fn op_do_step(&mut self, k: usize) {
        let inst = &self.insts[k];
        let time = inst.s.time;
        let known = inst.known();
        let max_step = self.max_step(k);
        let mut h = self.rng.pick(&[
            1e-3,
            0.01,
            0.05,
            0.1,
            0.25,
            1.0,
            2.5,
            10.0,
            self.t.default_step,
        ]);
        if let Some(ms) = max_step {
            if ms > 0.0 && h / ms > self.cfg.max_substeps {
                h = ms * self.cfg.max_substeps * self.rng.unit().max(0.01);
            }
        }
        let mut t = time;
        if self.rng.chance(0.1) {
            t = time + 1e-12 * time.abs().max(1.0) * self.rng.pick(&[1.0, -1.0]);
        }
        if let Some(stop) = inst.s.stop {
            if t + h > stop && self.rng.chance(0.8) && stop - t > 0.0 {
                h = stop - t;
            }
        }
        if self.rng.chance(0.15) {
            match self.rng.below(10) {
                0 => h = 0.0,
                1 => h = -1.0,
                2 => h = f64::NAN,
                3 => h = f64::INFINITY,
                4 => h = 1e300,
                5 => t = time - 1.0 - 1e-6 * time.abs(),
                6 => t = f64::NAN,
                7 => t = time + 1e-6 * time.abs().max(1.0) + 0.5,
                8 => h = -0.0,
                _ => t = f64::INFINITY,
            }
        }
        let tol = |t: f64, h: f64| 1e-9 * t.abs().max(h.abs()).max(1.0);
        let args_ok = (h > 0.0 && h.is_finite())
            && t.is_finite()
            && (t - time).abs() <= tol(time, h)
            && !inst.s.stop.is_some_and(|stop| t + h > stop + tol(stop, h))
            && max_step.is_none_or(|ms| {
                let n = (h / ms).ceil().max(1.0);
                !n.is_nan() && n <= 1e9
            });
        if args_ok && max_step.is_some_and(|ms| (h / ms).ceil() > self.cfg.max_substeps * 1.01) {
            // Would be a correct but long call: not this time.
            self.note("skipped a long fmi2DoStep");
            return;
        }
        let strict = self.strict(k);
        let want = if !known {
            Want::Any
        } else if !inst.in_phase(DO_STEP) || !args_ok {
            Want::Error
        } else {
            // Checked below.
            Want::Step
        };
        let c = inst.comp;
        let f = self.t.lib.api.do_step.expect("resolved");
        let no_prior = self.rng.pick(&[0, 1, 7]);
        let got = self.call(9, "fmi2DoStep", || unsafe { f(c, t, h, no_prior) });
        let call = format!("fmi2DoStep(t {}, h {})", fmt_f(t), fmt_f(h));
        self.check(k, &call, got, want);
        if self.insts[k].s.phase == P::Fatal {
            return;
        }
        if got == FATAL {
            if want != Want::Any || known {
                self.fail(format!("{call} returned Fatal"));
            }
            self.insts[k].s.phase = P::Fatal;
            return;
        }
        if !known || want == Want::Error {
            return;
        }
        match got {
            OK | WARNING => {
                let s = &mut self.insts[k].s;
                s.time = t + h;
                s.last_ok = t + h;
            }
            DISCARD => {
                self.insts[k].s.phase = P::StepFailed;
                self.insts[k].s.terminated = true;
                // The crossing time, through fmi2GetRealStatus, and fmi2Terminated = true.
                let (st, v) = self.real_status(k, fmi2StatusKind_fmi2LastSuccessfulTime);
                self.check(
                    k,
                    "fmi2GetRealStatus(fmi2LastSuccessfulTime) after Discard",
                    st,
                    Want::Ok,
                );
                if !(v >= t - tol(t, h) && v <= t + h + tol(t, h)) {
                    self.fail(format!(
                        "after a Discard of {call}, fmi2LastSuccessfulTime = {v} is outside the step"
                    ));
                }
                let (st, b) = self.boolean_status(k, fmi2StatusKind_fmi2Terminated);
                self.check(
                    k,
                    "fmi2GetBooleanStatus(fmi2Terminated) after Discard",
                    st,
                    Want::Ok,
                );
                if b != 1 {
                    self.fail(format!(
                        "after a Discard, fmi2Terminated = {b}, expected fmi2True"
                    ));
                }
                let s = &mut self.insts[k].s;
                s.time = v;
                s.last_ok = v;
                let note = "fmi2DoStep stopped early (Discard)".to_string();
                self.note(&note);
            }
            ERROR => {
                if strict {
                    self.fail(format!(
                        "{call} failed with every input and parameter at its start value"
                    ));
                }
                self.insts[k].s.phase = P::Error;
                self.note("fmi2DoStep failed (Error state) after random inputs/parameters");
            }
            _ => self.fail(format!("{call} returned {}", status_name(got))),
        }
    }

    // ---- status functions --------------------------------------------------------------------

    fn real_status(&mut self, k: usize, kind: fmi2StatusKind) -> (u32, f64) {
        let c = self.insts[k].comp;
        let f = self.t.lib.api.get_real_status.expect("resolved");
        let mut v = f64::NAN;
        let st = self.call(10, "fmi2GetRealStatus", || unsafe { f(c, kind, &mut v) });
        (st, v)
    }

    fn boolean_status(&mut self, k: usize, kind: fmi2StatusKind) -> (u32, c_int) {
        let c = self.insts[k].comp;
        let f = self.t.lib.api.get_boolean_status.expect("resolved");
        let mut v: c_int = -7;
        let st = self.call(10, "fmi2GetBooleanStatus", || unsafe { f(c, kind, &mut v) });
        (st, v)
    }

    fn op_status(&mut self, k: usize) {
        let which = self.rng.below(5);
        let kind: fmi2StatusKind = self.rng.pick(&[0, 1, 2, 2, 3, 3, 4, 99, u32::MAX]);
        let null = self.rng.chance(0.08);
        let inst = &self.insts[k];
        let c = inst.comp;
        let defined = (which == 1 && kind == fmi2StatusKind_fmi2LastSuccessfulTime)
            || (which == 3 && kind == fmi2StatusKind_fmi2Terminated);
        let want = if !inst.known() {
            Want::Any
        } else if null || !inst.in_phase(STATUS) {
            Want::Error
        } else if defined {
            Want::Ok
        } else {
            Want::Discard
        };
        let api = &self.t.lib.api;
        let mut status_out: fmi2Status = 77;
        let mut real_out = f64::NAN;
        let mut int_out: c_int = -7;
        let mut str_out: fmi2String = std::ptr::null();
        let (name, got) = match which {
            0 => {
                let f = api.get_status.expect("resolved");
                let p = if null {
                    std::ptr::null_mut()
                } else {
                    &mut status_out as *mut _
                };
                (
                    "fmi2GetStatus",
                    self.call(10, "fmi2GetStatus", || unsafe { f(c, kind, p) }),
                )
            }
            1 => {
                let f = api.get_real_status.expect("resolved");
                let p = if null {
                    std::ptr::null_mut()
                } else {
                    &mut real_out as *mut _
                };
                (
                    "fmi2GetRealStatus",
                    self.call(10, "fmi2GetRealStatus", || unsafe { f(c, kind, p) }),
                )
            }
            2 => {
                let f = api.get_integer_status.expect("resolved");
                let p = if null {
                    std::ptr::null_mut()
                } else {
                    &mut int_out as *mut _
                };
                (
                    "fmi2GetIntegerStatus",
                    self.call(10, "fmi2GetIntegerStatus", || unsafe { f(c, kind, p) }),
                )
            }
            3 => {
                let f = api.get_boolean_status.expect("resolved");
                let p = if null {
                    std::ptr::null_mut()
                } else {
                    &mut int_out as *mut _
                };
                (
                    "fmi2GetBooleanStatus",
                    self.call(10, "fmi2GetBooleanStatus", || unsafe { f(c, kind, p) }),
                )
            }
            _ => {
                let f = api.get_string_status.expect("resolved");
                let p = if null {
                    std::ptr::null_mut()
                } else {
                    &mut str_out as *mut _
                };
                (
                    "fmi2GetStringStatus",
                    self.call(10, "fmi2GetStringStatus", || unsafe { f(c, kind, p) }),
                )
            }
        };
        self.check(
            k,
            &format!(
                "{name}(kind {kind}{})",
                if null { ", value NULL" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
        }
        if got == OK && self.insts[k].known() {
            let s = &self.insts[k].s;
            if which == 1 && real_out != s.last_ok {
                self.fail(format!(
                    "fmi2GetRealStatus(fmi2LastSuccessfulTime) = {real_out}, expected {}",
                    s.last_ok
                ));
            }
            if which == 3 && int_out != s.terminated as c_int {
                self.fail(format!(
                    "fmi2GetBooleanStatus(fmi2Terminated) = {int_out}, expected {}",
                    s.terminated as c_int
                ));
            }
        }
    }

    fn op_debug_logging(&mut self, k: usize) {
        let n = self.rng.pick(&[0, 0, 1, 1, 2, 3]);
        let null_array = n > 0 && self.rng.chance(0.05);
        let mut names: Vec<Option<&str>> = Vec::new();
        for _ in 0..n {
            names.push(match self.rng.below(12) {
                0 => Some("logFoo"),
                1 => Some(""),
                2 => Some("LOGALL"),
                3 => Some("%s%n"),
                4 if self.rng.chance(0.5) => None,
                // Switching logStatusError off is rare: refusals are then silent.
                5 if self.rng.chance(0.3) => Some("logStatusError"),
                _ => Some(self.rng.pick(&[
                    "logEvents",
                    "logStatusWarning",
                    "logStatusDiscard",
                    "logStatusFatal",
                    "logAll",
                    "logAll",
                ])),
            });
        }
        let on = self.rng.chance(0.6);
        let owned: Vec<Option<CString>> = names
            .iter()
            .map(|n| n.map(|s| CString::new(s).expect("no NUL")))
            .collect();
        let ptrs: Vec<fmi2String> = owned
            .iter()
            .map(|o| o.as_ref().map_or(std::ptr::null(), |s| s.as_ptr()))
            .collect();
        let any_null = names.iter().any(|n| n.is_none());
        let any_unknown = names.iter().flatten().any(|n| !CATEGORIES.contains(n));
        let inst = &self.insts[k];
        let want = if null_array || any_null || any_unknown {
            Want::Error
        } else {
            Want::Ok
        };
        let want = if inst.known() { want } else { Want::Any };
        let c = inst.comp;
        let f = self.t.lib.api.set_debug_logging.expect("resolved");
        let p = if null_array || (n == 0 && self.rng.chance(0.5)) {
            std::ptr::null()
        } else {
            ptrs.as_ptr()
        };
        let got = self.call(11, "fmi2SetDebugLogging", || unsafe {
            f(c, on as c_int, n, p)
        });
        self.check(
            k,
            &format!(
                "fmi2SetDebugLogging(on {on}, {names:?}{})",
                if null_array { ", array NULL" } else { "" }
            ),
            got,
            want,
        );
        let inst = &mut self.insts[k];
        if got == FATAL {
            inst.s.phase = P::Fatal;
        }
        if got != OK {
            return;
        }
        if n == 0 {
            inst.logging_on = on;
            inst.disabled = 0;
            inst.enabled = 0;
            return;
        }
        let mut bits = 0u8;
        for name in names.iter().flatten() {
            if let Some(i) = CATEGORIES.iter().position(|c| c == name) {
                bits |= 1 << i;
            }
        }
        if on {
            inst.enabled |= bits;
            inst.disabled &= !bits;
        } else {
            inst.disabled |= bits;
            inst.enabled &= !bits;
        }
    }

    fn op_unsupported(&mut self, k: usize) {
        let c = self.insts[k].comp;
        let want = if self.insts[k].known() {
            Want::Error
        } else {
            Want::Any
        };
        let api = &self.t.lib.api;
        let which = self.rng.below(4);
        let vr = [0u32; 2];
        let mut out = [0.0f64; 2];
        let order = [1 as c_int; 2];
        let n = self.rng.pick(&[0usize, 2]);
        let (name, got) = match which {
            0 => {
                let f = api.get_directional_derivative.expect("resolved");
                (
                    "fmi2GetDirectionalDerivative",
                    self.call(13, "fmi2GetDirectionalDerivative", || unsafe {
                        f(
                            c,
                            vr.as_ptr(),
                            n,
                            std::ptr::null(),
                            n,
                            out.as_ptr(),
                            out.as_mut_ptr(),
                        )
                    }),
                )
            }
            1 => {
                let f = api.set_real_input_derivatives.expect("resolved");
                (
                    "fmi2SetRealInputDerivatives",
                    self.call(13, "fmi2SetRealInputDerivatives", || unsafe {
                        f(c, vr.as_ptr(), n, order.as_ptr(), out.as_ptr())
                    }),
                )
            }
            2 => {
                let f = api.get_real_output_derivatives.expect("resolved");
                (
                    "fmi2GetRealOutputDerivatives",
                    self.call(13, "fmi2GetRealOutputDerivatives", || unsafe {
                        f(c, std::ptr::null(), n, order.as_ptr(), out.as_mut_ptr())
                    }),
                )
            }
            _ => {
                let f = api.cancel_step.expect("resolved");
                (
                    "fmi2CancelStep",
                    self.call(13, "fmi2CancelStep", || unsafe { f(c) }),
                )
            }
        };
        self.check(k, name, got, want);
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
        }
    }

    // ---- FMU states ------------------------------------------------------------------------------

    /// A handle to pass: own live ones mostly, sometimes another instance's, a freed one or NULL.
    fn pick_handle(&mut self, k: usize) -> usize {
        if self.insts[k].states.is_empty() && self.rng.chance(0.75) {
            // Most state calls need a state: take one first.
            self.op_get_state(k, true);
        }
        let own: Vec<usize> = self.insts[k].states.iter().map(|s| s.handle).collect();
        let others: Vec<usize> = self
            .insts
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != k)
            .flat_map(|(_, i)| i.states.iter().map(|s| s.handle))
            .collect();
        let r = self.rng.below(20);
        if r < 14 && !own.is_empty() {
            self.rng.pick(&own)
        } else if r < 16 && !others.is_empty() {
            self.rng.pick(&others)
        } else if r < 18 && !self.dead_handles.is_empty() {
            self.rng.pick(&self.dead_handles)
        } else if !own.is_empty() && r < 19 {
            self.rng.pick(&own)
        } else {
            0
        }
    }

    fn op_get_state(&mut self, k: usize, new: bool) {
        let into = if new || self.rng.chance(0.7) {
            0
        } else {
            self.pick_handle(k)
        };
        let null_ptr = !new && self.rng.chance(0.04);
        let inst = &self.insts[k];
        let live = into != 0 && inst.state(into).is_some();
        let want = if !inst.known() {
            if into != 0 && !live {
                Want::Error
            } else {
                Want::Any
            }
        } else if null_ptr || !inst.in_phase(GET_STATE) || (into != 0 && !live) {
            Want::Error
        } else {
            Want::Ok
        };
        let c = inst.comp;
        let f = self.t.lib.api.get_fmu_state.expect("resolved");
        let mut handle = into as fmi2FMUstate;
        let p = if null_ptr {
            std::ptr::null_mut()
        } else {
            &mut handle as *mut _
        };
        let got = self.call(12, "fmi2GetFMUstate", || unsafe { f(c, p) });
        self.check(
            k,
            &format!(
                "fmi2GetFMUstate(into {into:#x}{})",
                if null_ptr { ", NULL" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
            return;
        }
        if got != OK {
            if handle as usize != into {
                self.fail("a refused fmi2GetFMUstate changed *FMUstate".into());
            }
            return;
        }
        let h = handle as usize;
        if h == 0 {
            self.fail("fmi2GetFMUstate returned OK and a NULL state".into());
        }
        if into != 0 && h != into {
            self.fail(format!(
                "fmi2GetFMUstate into {into:#x} returned another handle {h:#x}"
            ));
        }
        let generation = self.new_generation();
        let inst = &mut self.insts[k];
        let snap = if inst.known() {
            inst.s.clone()
        } else {
            Snap::unknown(self.t)
        };
        if let Some(e) = inst.states.iter_mut().find(|s| s.handle == h) {
            e.snap = snap;
            e.generation = generation;
        } else {
            inst.states.push(StateEntry {
                handle: h,
                snap,
                generation,
            });
            self.dead_handles.retain(|&d| d != h);
        }
    }

    fn op_set_state(&mut self, k: usize) {
        let h = self.pick_handle(k);
        let inst = &self.insts[k];
        let live = inst.state(h).map(|e| e.snap.clone());
        let want = if h == 0 || live.is_none() {
            Want::Error
        } else if !inst.known() {
            Want::Any
        } else {
            Want::Ok
        };
        let c = inst.comp;
        let f = self.t.lib.api.set_fmu_state.expect("resolved");
        let got = self.call(12, "fmi2SetFMUstate", || unsafe { f(c, h as fmi2FMUstate) });
        self.check(k, &format!("fmi2SetFMUstate({h:#x})"), got, want);
        let inst = &mut self.insts[k];
        if got == FATAL {
            inst.s.phase = P::Fatal;
        }
        if got == OK {
            if let Some(snap) = live {
                inst.s = snap;
            }
        }
    }

    fn op_free_state(&mut self, k: usize) {
        let null_ptr = self.rng.chance(0.05);
        let h = self.pick_handle(k);
        let inst = &self.insts[k];
        let live = inst.state(h).is_some();
        let want = if null_ptr || h == 0 || live {
            Want::Ok
        } else {
            Want::Error
        };
        let want = if inst.known() || want == Want::Error {
            want
        } else {
            Want::Any
        };
        let c = inst.comp;
        let f = self.t.lib.api.free_fmu_state.expect("resolved");
        let mut handle = h as fmi2FMUstate;
        let p = if null_ptr {
            std::ptr::null_mut()
        } else {
            &mut handle as *mut _
        };
        let got = self.call(12, "fmi2FreeFMUstate", || unsafe { f(c, p) });
        self.check(
            k,
            &format!(
                "fmi2FreeFMUstate({h:#x}{})",
                if null_ptr { ", NULL pointer" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
            return;
        }
        if got == OK && !null_ptr && h != 0 {
            if !handle.is_null() {
                self.fail("fmi2FreeFMUstate returned OK but left *FMUstate non-NULL".into());
            }
            let inst = &mut self.insts[k];
            inst.states.retain(|s| s.handle != h);
            self.dead_handles.push(h);
        } else if got != OK && handle as usize != h {
            self.fail("a refused fmi2FreeFMUstate changed *FMUstate".into());
        }
    }

    fn size_call(&mut self, k: usize, h: usize, null_size: bool) -> (u32, usize) {
        let c = self.insts[k].comp;
        let f = self.t.lib.api.serialized_fmu_state_size.expect("resolved");
        let mut size = 0usize;
        let p = if null_size {
            std::ptr::null_mut()
        } else {
            &mut size as *mut usize
        };
        let got = self.call(12, "fmi2SerializedFMUstateSize", || unsafe {
            f(c, h as fmi2FMUstate, p)
        });
        (got, size)
    }

    fn op_serialize(&mut self, k: usize) {
        let h = self.pick_handle(k);
        let inst = &self.insts[k];
        let entry = inst.state(h).map(|e| (e.snap.clone(), e.generation));
        let allowed = inst.in_phase(GET_STATE);
        let known = inst.known();
        let base_want = |null: bool| -> Want {
            if null || h == 0 || entry.is_none() || (known && !allowed) {
                Want::Error
            } else if !known {
                Want::Any
            } else {
                Want::Ok
            }
        };
        // Either a fresh size query, or the size of an earlier one (perhaps of another state).
        let fresh = self.rng.chance(0.75) || self.insts[k].last_size.is_none();
        let mut size_ok = true;
        let mut size = 0usize;
        if fresh {
            let null_size = self.rng.chance(0.05);
            let want = base_want(null_size);
            let (got, s) = self.size_call(k, h, null_size);
            self.check(k, &format!("fmi2SerializedFMUstateSize({h:#x})"), got, want);
            if got == FATAL {
                self.insts[k].s.phase = P::Fatal;
                return;
            }
            if got != OK {
                return;
            }
            if s == 0 || s > 64 << 20 {
                self.fail(format!("fmi2SerializedFMUstateSize = {s}"));
            }
            size = s;
            if let Some((_, generation)) = &entry {
                self.insts[k].last_size = Some((h, *generation, s));
            }
            if self.rng.chance(0.2) {
                // Only the size, this time (fmi2SerializeFMUstate may come much later).
                return;
            }
        } else if let Some((lh, lg, ls)) = self.insts[k].last_size {
            size = ls;
            size_ok = entry.as_ref().is_some_and(|(_, g)| lh == h && *g == lg);
        }
        // Sometimes a wrong size or a NULL buffer.
        let mut wrong = false;
        let mut null_buffer = false;
        match self.rng.below(12) {
            0 => {
                size = size.saturating_sub(1 + self.rng.below(8));
                wrong = true;
            }
            1 => {
                size += 1 + self.rng.below(8);
                wrong = true;
            }
            2 => null_buffer = true,
            _ => {}
        }
        let mut buffer = vec![0xa5u8; size];
        // size_ok: `size` (before any change) is known to be this state's size.
        let want = match base_want(null_buffer && size > 0) {
            Want::Ok if !size_ok => Want::OkOrError,
            Want::Ok if wrong || (null_buffer && size == 0) => Want::Error,
            w => w,
        };
        let c = self.insts[k].comp;
        let f = self.t.lib.api.serialize_fmu_state.expect("resolved");
        let p = if null_buffer {
            std::ptr::null_mut()
        } else {
            buffer.as_mut_ptr() as *mut fmi2Byte
        };
        let got = self.call(12, "fmi2SerializeFMUstate", || unsafe {
            f(c, h as fmi2FMUstate, p, size)
        });
        self.check(
            k,
            &format!(
                "fmi2SerializeFMUstate({h:#x}, size {size}{}{})",
                if wrong { " (wrong)" } else { "" },
                if null_buffer { ", NULL buffer" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
            return;
        }
        if got != OK {
            return;
        }
        if !buffer.starts_with(b"EVSIMFMU") {
            self.fail("a serialized FMU state does not start with its header".into());
        }
        if let Some((snap, _)) = entry {
            if self.blobs.len() > 12 {
                self.blobs.remove(0);
            }
            self.blobs.push(Blob {
                bytes: buffer,
                snap,
            });
        }
    }

    fn op_deserialize(&mut self, k: usize) {
        if self.blobs.is_empty() && self.rng.chance(0.7) {
            self.op_serialize(k);
        }
        // What to decode, and the state it must restore (None: must be refused; Unknown: forged).
        let mut expect: Option<Snap> = None;
        let mut ambiguous = false;
        let mut null_bytes = false;
        let (bytes, what): (Vec<u8>, String) = match self.rng.below(10) {
            0..=3 if !self.blobs.is_empty() => {
                let j = self.rng.below(self.blobs.len());
                expect = Some(self.blobs[j].snap.clone());
                (self.blobs[j].bytes.clone(), "valid".into())
            }
            4 if !self.blobs.is_empty() => {
                let j = self.rng.below(self.blobs.len());
                let b = &self.blobs[j].bytes;
                let cut = self.rng.below(b.len());
                (b[..cut].to_vec(), format!("truncated to {cut}"))
            }
            5 if !self.blobs.is_empty() => {
                let j = self.rng.below(self.blobs.len());
                let mut b = self.blobs[j].bytes.clone();
                let at = self.rng.below(b.len());
                b[at] ^= 1 << self.rng.below(8);
                (b, format!("bit flipped at {at}"))
            }
            6 if !self.blobs.is_empty() => {
                let j = self.rng.below(self.blobs.len());
                let mut b = self.blobs[j].bytes.clone();
                b.extend_from_slice(&[0, 1, 2]);
                (b, "3 trailing bytes".into())
            }
            7 if !self.blobs.is_empty() => {
                let j = self.rng.below(self.blobs.len());
                let b = self.blobs[j].bytes.clone();
                match forge(&b, &mut self.rng) {
                    Some(f) => {
                        ambiguous = true;
                        expect = Some(Snap::unknown(self.t));
                        (f, "forged payload, checksum fixed".into())
                    }
                    None => (b[..1].to_vec(), "truncated to 1".into()),
                }
            }
            8 if !self.foreign.blobs.is_empty() => {
                let j = self.rng.below(self.foreign.blobs.len());
                (self.foreign.blobs[j].clone(), "another FMU's state".into())
            }
            _ => match self.rng.below(4) {
                0 => {
                    null_bytes = self.rng.chance(0.5);
                    (Vec::new(), "empty".into())
                }
                1 => (b"EVSIMFMU".to_vec(), "header only".into()),
                2 => {
                    let n = 1 + self.rng.below(300);
                    (
                        (0..n).map(|_| self.rng.next_u64() as u8).collect(),
                        format!("{n} random bytes"),
                    )
                }
                _ => {
                    // A header claiming a huge payload.
                    let mut b = b"EVSIMFMU".to_vec();
                    b.extend_from_slice(&1u32.to_le_bytes());
                    b.extend_from_slice(&(self.t.guid.len() as u16).to_le_bytes());
                    b.extend_from_slice(self.t.guid.as_bytes());
                    b.extend_from_slice(&u64::MAX.to_le_bytes());
                    (b, "payload length u64::MAX".into())
                }
            },
        };
        let into = if self.rng.chance(0.6) {
            0
        } else {
            self.pick_handle(k)
        };
        let null_ptr = self.rng.chance(0.04);
        let null_with_size = !null_bytes && !bytes.is_empty() && self.rng.chance(0.03);
        let inst = &self.insts[k];
        let want = if null_ptr || null_with_size || (inst.known() && inst.s.phase == P::Fatal) {
            Want::Error
        } else if !inst.known() {
            Want::Any
        } else if expect.is_none() {
            Want::Error
        } else if ambiguous {
            Want::OkOrError
        } else {
            Want::Ok
        };
        let c = inst.comp;
        let f = self.t.lib.api.deserialize_fmu_state.expect("resolved");
        let mut handle = into as fmi2FMUstate;
        let p = if null_ptr {
            std::ptr::null_mut()
        } else {
            &mut handle as *mut _
        };
        let b = if null_bytes || null_with_size {
            std::ptr::null()
        } else {
            bytes.as_ptr() as *const fmi2Byte
        };
        let size = bytes.len();
        let got = self.call(12, "fmi2DeSerializeFMUstate", || unsafe {
            f(c, b, size, p)
        });
        self.check(
            k,
            &format!(
                "fmi2DeSerializeFMUstate({what}, {size} bytes{}, into {into:#x}{})",
                if null_bytes || null_with_size {
                    ", NULL bytes"
                } else {
                    ""
                },
                if null_ptr { ", NULL pointer" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
            return;
        }
        if got != OK {
            if handle as usize != into {
                self.fail("a refused fmi2DeSerializeFMUstate changed *FMUstate".into());
            }
            return;
        }
        if ambiguous {
            self.note("a forged FMU state (checksum fixed) was accepted");
        }
        let h = handle as usize;
        let inst = &self.insts[k];
        let live_into = into != 0 && inst.state(into).is_some();
        if h == 0 || (live_into && h != into) {
            self.fail(format!(
                "fmi2DeSerializeFMUstate into {into:#x} returned handle {h:#x}"
            ));
        }
        if !live_into && inst.state(h).is_some() {
            self.fail(format!(
                "fmi2DeSerializeFMUstate returned {h:#x}, a handle already in use"
            ));
        }
        let generation = self.new_generation();
        let snap = expect.unwrap_or_else(|| Snap::unknown(self.t));
        let inst = &mut self.insts[k];
        if let Some(e) = inst.states.iter_mut().find(|s| s.handle == h) {
            e.snap = snap;
            e.generation = generation;
        } else {
            inst.states.push(StateEntry {
                handle: h,
                snap,
                generation,
            });
            self.dead_handles.retain(|&d| d != h);
        }
    }

    // ---- calls with NULL or foreign components ---------------------------------------------------

    fn op_bad_component(&mut self) {
        let foreign = !self.foreign.components.is_empty() && self.rng.chance(0.5);
        let c = if foreign {
            self.rng.pick(&self.foreign.components) as fmi2Component
        } else {
            std::ptr::null_mut()
        };
        let api = &self.t.lib.api;
        let which = self.rng.below(12);
        let mut r = [0.0f64; 1];
        let vr = [0u32; 1];
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        let got = self.call(14, "bad component", || unsafe {
            match which {
                0 => api.setup_experiment.unwrap()(c, 0, 0.0, 0.0, 0, 0.0),
                1 => api.enter_initialization_mode.unwrap()(c),
                2 => api.do_step.unwrap()(c, 0.0, 0.1, 1),
                3 => api.get_real.unwrap()(c, vr.as_ptr(), 1, r.as_mut_ptr()),
                4 => api.set_real.unwrap()(c, vr.as_ptr(), 1, r.as_ptr()),
                5 => api.reset.unwrap()(c),
                6 => api.get_fmu_state.unwrap()(c, &mut state),
                7 => api.set_debug_logging.unwrap()(c, 1, 0, std::ptr::null()),
                8 => api.get_real_status.unwrap()(c, 2, r.as_mut_ptr()),
                9 => api.terminate.unwrap()(c),
                10 => api.cancel_step.unwrap()(c),
                _ => {
                    if !foreign {
                        // fmi2FreeInstance(NULL) is a no-op.
                        api.free_instance.unwrap()(c);
                    }
                    ERROR
                }
            }
        });
        self.record(format!(
            "call {which} with a {} component -> {}",
            if foreign { "foreign FMU's" } else { "NULL" },
            status_name(got)
        ));
        if got != ERROR {
            self.fail(format!(
                "a call ({which}) with a {} component returned {}, expected Error",
                if foreign { "foreign FMU's" } else { "NULL" },
                status_name(got)
            ));
        }
        if !state.is_null() {
            self.fail("a refused fmi2GetFMUstate wrote a state".into());
        }
    }

    fn op_platform(&mut self) {
        let api = &self.t.lib.api;
        let (p, v) = self.call(14, "fmi2GetTypesPlatform/Version", || unsafe {
            (
                api.get_types_platform.unwrap()(),
                api.get_version.unwrap()(),
            )
        });
        let p = unsafe { CStr::from_ptr(p) }.to_bytes();
        let v = unsafe { CStr::from_ptr(v) }.to_bytes();
        if p != b"default" || v != b"2.0" {
            self.fail(format!("fmi2GetTypesPlatform/Version returned {p:?}/{v:?}"));
        }
    }

    // ---- one step of the sequence -------------------------------------------------------------------

    fn step(&mut self) {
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
            let f = s.t.lib.api.free_fmu_state.expect("resolved");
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
pub fn sample_blob(t: &Target) -> Result<(Vec<u8>, evsim::fmu::Instance), String> {
    let inst = evsim::fmu::Instance::instantiate(
        &t.lib,
        "foreign",
        &t.guid,
        Some(&t.resource_uri),
        false,
        false,
    )?;
    let e = |e: evsim::fmu::CallError| e.to_string();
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

// ---- load / unload cycles -------------------------------------------------------------------------

/// Resident set size of this process, bytes (/proc/self/statm, 4 KiB pages).
pub fn rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .nth(1)
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map_or(0, |pages| pages * 4096)
}

/// Whether `path` is mapped into this process.
pub fn is_mapped(path: &Path) -> bool {
    let maps = std::fs::read_to_string("/proc/self/maps").unwrap_or_default();
    let p = path.to_string_lossy();
    maps.lines().any(|l| l.ends_with(&*p))
}

/// `cycles` times: load the .so, instantiate, step once, free, unload. Returns the RSS after
/// `warmup` cycles and after all of them.
pub fn load_cycles(
    so: &Path,
    guid: &str,
    resource_uri: &str,
    cycles: usize,
    warmup: usize,
) -> Result<(u64, u64), String> {
    let mut after_warmup = rss_bytes();
    for i in 0..cycles {
        let lib = Library::load(so)?;
        let inst = evsim::fmu::Instance::instantiate(
            &lib,
            "cycle",
            guid,
            Some(resource_uri),
            false,
            false,
        )?;
        inst.setup_experiment(0.0, None)
            .map_err(|e| e.to_string())?;
        inst.enter_initialization_mode()
            .map_err(|e| e.to_string())?;
        inst.exit_initialization_mode().map_err(|e| e.to_string())?;
        inst.do_step(0.0, 0.01).map_err(|e| e.to_string())?;
        drop(inst);
        drop(lib);
        if i + 1 == warmup.min(cycles) {
            after_warmup = rss_bytes();
        }
    }
    Ok((after_warmup, rss_bytes()))
}

// ---- the command line ---------------------------------------------------------------------------

fn dist_dir(arg: Option<&str>) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let d = arg
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("EVSIM_DIST")
                .filter(|d| !d.is_empty())
                .map(PathBuf::from)
        })
        .unwrap_or_else(|| root.join("dist"));
    if d.is_absolute() {
        d
    } else {
        root.join(d)
    }
}

/// Extracts dist/<id>.fmu into a temp directory named by its content hash.
fn extract(dist: &Path, id: &str) -> Result<PathBuf, String> {
    let fmu = dist.join(format!("{id}.fmu"));
    let bytes = std::fs::read(&fmu).map_err(|e| {
        format!(
            "{}: {e} (build with: cargo run --release -p evsim -- package --out dist)",
            fmu.display()
        )
    })?;
    let dir = std::env::temp_dir()
        .join("evsim-fuzz")
        .join(format!("{id}-{:016x}", fnv1a(&bytes)));
    if dir.join(".complete").is_file() {
        return Ok(dir);
    }
    let tmp = dir.with_extension(format!("tmp{}", std::process::id()));
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| format!("{}: {e}", fmu.display()))?;
    std::fs::create_dir_all(&tmp).map_err(|e| e.to_string())?;
    archive.extract(&tmp).map_err(|e| e.to_string())?;
    std::fs::write(tmp.join(".complete"), b"").map_err(|e| e.to_string())?;
    if std::fs::rename(&tmp, &dir).is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    Ok(dir)
}

struct Loaded {
    target: Target,
    dir: PathBuf,
}

fn load(dist: &Path, id: &str) -> Result<Loaded, String> {
    let dir = extract(dist, id)?;
    let xml =
        std::fs::read_to_string(dir.join("modelDescription.xml")).map_err(|e| e.to_string())?;
    let so = dir.join("binaries/linux64").join(format!("{id}.so"));
    let lib = Library::load(&so)?;
    let uri = evsim::fmu::file_uri(&dir.join("resources"));
    Ok(Loaded {
        target: Target::new(lib, &xml, &uri)?,
        dir,
    })
}

fn arg<'a>(args: &'a [String], flag: &str) -> Option<&'a str> {
    args.iter()
        .position(|a| a == flag)
        .and_then(|i| args.get(i + 1))
        .map(String::as_str)
}

fn parse<T: std::str::FromStr>(args: &[String], flag: &str) -> Result<Option<T>, String> {
    arg(args, flag)
        .map(|v| {
            v.parse::<T>()
                .map_err(|_| format!("{flag}: bad value '{v}'"))
        })
        .transpose()
}

#[allow(dead_code)]
fn main() -> std::process::ExitCode {
    match cli() {
        Ok(0) => std::process::ExitCode::SUCCESS,
        Ok(_) => std::process::ExitCode::from(1),
        Err(e) => {
            eprintln!("evsim-fuzz: {e}");
            std::process::ExitCode::from(2)
        }
    }
}

/// Failures by kind (the first line without its digits): count, first text, and the
/// (FMU, sequence) of the first few, for tests/fuzz_failures.txt.
type Failures = BTreeMap<String, (usize, String, Vec<(String, u64)>)>;

/// Returns the number of failures found.
fn cli() -> Result<usize, String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "-h" || a == "--help") {
        println!("usage: evsim-fuzz [--seconds N | --sequences N (per FMU)] [--seed S] [--fmu ID]... [--dist DIR] [--max-calls N] [--call-timeout SECONDS] [--load-cycles N] [--replay SEQUENCE]");
        return Ok(0);
    }
    let seconds: Option<f64> = parse(&args, "--seconds")?;
    let sequences: Option<u64> = parse(&args, "--sequences")?;
    let seed: u64 = parse(&args, "--seed")?.unwrap_or(1);
    let max_calls: usize = parse(&args, "--max-calls")?.unwrap_or(60);
    let timeout: f64 = parse(&args, "--call-timeout")?.unwrap_or(20.0);
    let load_cycles_n: usize = parse(&args, "--load-cycles")?.unwrap_or(0);
    let replay: Option<u64> = parse(&args, "--replay")?;
    let no_foreign_components = args.iter().any(|a| a == "--no-foreign-components");
    let max_substeps: f64 = parse(&args, "--max-substeps")?.unwrap_or(20_000.0);
    let mut ids: Vec<&str> = args
        .iter()
        .enumerate()
        .filter(|(_, a)| *a == "--fmu")
        .filter_map(|(i, _)| args.get(i + 1).map(String::as_str))
        .collect();
    if ids.is_empty() {
        ids = FMU_IDS.to_vec();
    }
    for id in &ids {
        if !FMU_IDS.contains(id) {
            return Err(format!("unknown FMU {id}; known: {FMU_IDS:?}"));
        }
    }
    let dist = dist_dir(arg(&args, "--dist"));
    start_watchdog(Duration::from_secs_f64(timeout));
    // Silence the default panic output: failures are reported below.
    std::panic::set_hook(Box::new(|_| {}));

    let all: Vec<Loaded> = FMU_IDS
        .iter()
        .map(|id| load(&dist, id))
        .collect::<Result<_, _>>()?;
    let mut blobs = Vec::new();
    let mut live = Vec::new();
    for l in &all {
        let (b, inst) = sample_blob(&l.target)?;
        blobs.push((l.target.id.clone(), b));
        live.push((l.target.id.clone(), inst));
    }
    let foreign_for = |id: &str| Foreign {
        blobs: blobs
            .iter()
            .filter(|b| b.0 != id)
            .map(|b| b.1.clone())
            .collect(),
        components: if no_foreign_components {
            Vec::new()
        } else {
            live.iter()
                .filter(|l| l.0 != id)
                .map(|l| l.1.raw() as usize)
                .collect()
        },
    };
    let cfg = Config {
        max_calls,
        max_substeps,
        echo: replay.is_some(),
    };
    let mut failures = Failures::new();
    let mut total = Stats::default();
    let started = Instant::now();

    if let Some(seq) = replay {
        let id = ids[0];
        let fi = FMU_IDS.iter().position(|f| *f == id).unwrap_or(0);
        let l = &all[fi];
        let foreign = foreign_for(id);
        println!("replaying sequence {seq} of {id} (seed {seed}):");
        let mut stats = Stats::default();
        let r = catch_unwind(AssertUnwindSafe(|| {
            run_sequence(&l.target, fi, &foreign, &cfg, seed, seq, &mut stats)
        }));
        return match r {
            Ok(()) => {
                println!("no failure; {}", stats.summary());
                Ok(0)
            }
            Err(p) => {
                println!("FAILURE: {}", panic_text(&*p));
                Ok(1)
            }
        };
    }

    let per_fmu_limit = sequences.unwrap_or(u64::MAX);
    let deadline = seconds.map(|s| started + Duration::from_secs_f64(s));
    if seconds.is_none() && sequences.is_none() {
        return Err("give --seconds N or --sequences N".into());
    }
    let mut seq = 0u64;
    'outer: loop {
        for id in &ids {
            if seq >= per_fmu_limit || deadline.is_some_and(|d| Instant::now() >= d) {
                break 'outer;
            }
            let fi = FMU_IDS.iter().position(|f| f == id).unwrap_or(0);
            let l = &all[fi];
            let foreign = foreign_for(id);
            let mut stats = Stats::default();
            let r = catch_unwind(AssertUnwindSafe(|| {
                run_sequence(&l.target, fi, &foreign, &cfg, seed, seq, &mut stats)
            }));
            if let Err(p) = r {
                let text = panic_text(&*p);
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
                stats.sequences += 1;
            }
            total.merge(&stats);
        }
        seq += 1;
    }
    drop(live);
    println!(
        "evsim-fuzz: seed {seed}, FMUs {ids:?}, {:.1} s: {}",
        started.elapsed().as_secs_f64(),
        total.summary()
    );
    let mut by_fn = String::new();
    for (k, v) in &total.by_function {
        by_fn.push_str(&format!(" {k} {v};"));
    }
    println!("  calls by function:{by_fn}");
    let mut by_result = String::new();
    for (k, v) in &total.by_result {
        by_result.push_str(&format!(" {k} {v};"));
    }
    println!("  results:{by_result}");

    if load_cycles_n > 0 {
        for l in &all {
            let so = l
                .dir
                .join("binaries/linux64")
                .join(format!("{}.so", l.target.id));
            // A private copy, so that the cycles really load and unload it (the fuzzed library
            // stays loaded from its own path).
            let copy = l.dir.join(format!("cycle-{}.so", std::process::id()));
            std::fs::copy(&so, &copy).map_err(|e| e.to_string())?;
            let r = load_cycles(
                &copy,
                &l.target.guid,
                &l.target.resource_uri,
                load_cycles_n,
                (load_cycles_n / 20).max(1),
            );
            let mapped = is_mapped(&copy);
            let _ = std::fs::remove_file(&copy);
            let (a, b) = r?;
            println!(
                "  load cycles {}: {load_cycles_n} x load/instantiate/step/free/unload; RSS {:.1} MB -> {:.1} MB; still mapped after the last unload: {mapped}",
                l.target.id,
                a as f64 / 1e6,
                b as f64 / 1e6
            );
        }
    }
    if failures.is_empty() {
        println!("  no failures");
    } else {
        println!("  {} kinds of failure:", failures.len());
        for (n, text, seqs) in failures.values() {
            let list: Vec<String> = seqs.iter().map(|(id, q)| format!("{id} {q}")).collect();
            println!("  --- {n} x (first: {}) ---\n{text}", list.join(", "));
        }
    }
    Ok(failures.values().map(|v| v.0).sum())
}
