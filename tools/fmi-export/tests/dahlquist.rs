//! The runtime tested on a model of its own, with no packaging: Dahlquist's test equation
//! with a held input, x' = -k x + u, through the safe `Instance` layer that the C ABI
//! (ffi.rs) only converts arguments for. Covered: the generated modelDescription.xml (read
//! back by fmi-schema), start values, the state machine, declared ranges (inclusive,
//! exclusive, Integer, Enumeration) and their refusals changing nothing, direct feedthrough,
//! internal steps, a stop inside a step, warnings, logging categories, and FMU states
//! (get/set, serialize, refusal of truncated, corrupted, foreign and out-of-range blobs).
//!
//! The truth is independent of the runtime: the exact solution x(t) = u/k + (x0 - u/k) e^(-k t)
//! and the explicit Euler recursion, computed here in closed form.

use fmi_export::hash::fnv1a;
use fmi_export::instance::{Instance, Phase};
use fmi_export::logging::{Category, LogSink, Status};
use fmi_export::schema::{self, Causality, Initial, Kind, Value};
use fmi_export::{
    model_description, EventLog, InitContext, Model, ModelInfo, StepOutcome, Variable,
};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};

const EXACT: i32 = 1;
const EULER: i32 = 2;

#[derive(Clone, Serialize, Deserialize)]
struct Dahlquist {
    // Parameters first: the FMU-state test below edits `k`, the payload's first 8 bytes.
    k: f64,
    x0: f64,
    threshold: f64,
    method: i32,
    order: i32,
    label: String,
    max_step: f64,
    // Inputs
    u: f64,
    frozen: bool,
    // State
    x: f64,
    steps: i32,
    // Output
    y: f64,
}

type V = Variable<Dahlquist>;

const VARIABLES: &[V] = &[
    V::real("k", "1", "Decay rate (1/s)", |m| m.k)
        .parameter(|m, v| m.k = v)
        .min(0.0)
        .max(100.0),
    V::real("x0", "1", "Initial value", |m| m.x0)
        .parameter(|m, v| m.x0 = v)
        .above(-10.0)
        .below(10.0),
    V::real(
        "threshold",
        "1",
        "Stop when x falls below (0: never)",
        |m| m.threshold,
    )
    .parameter(|m, v| m.threshold = v)
    .min(0.0),
    V::enumeration(
        "method",
        "Method",
        &[("exact", "Exact propagation"), ("euler", "Explicit Euler")],
        "Integration method",
        |m| m.method,
    )
    .parameter_integer(|m, v| m.method = v),
    V::integer("order", "An Integer parameter with a range", |m| m.order)
        .parameter_integer(|m, v| m.order = v)
        .range(1, Some(5)),
    V::string("label", "A String parameter", |m| &m.label)
        .parameter_string(|m, v| m.label = v.to_string()),
    V::real("solver.max_step", "s", "Longest internal step", |m| {
        m.max_step
    })
    .parameter(|m, v| m.max_step = v)
    .above(0.0),
    V::real("u", "1", "Held input", |m| m.u)
        .input(|m, v| m.u = v)
        .min(-1e3)
        .max(1e3),
    V::boolean("frozen", "Hold the state (a warning each step)", |m| {
        m.frozen
    })
    .input_boolean(|m, v| m.frozen = v),
    V::real("x", "1", "The state", |m| m.x).initially_depends_on(&["x0"]),
    V::real("y", "1", "x + u (direct feedthrough)", |m| m.y)
        .depends_on(&["u"])
        .initially_depends_on(&["x0", "u"]),
    V::integer("steps", "Internal steps taken", |m| m.steps),
];

impl Model for Dahlquist {
    const INFO: ModelInfo = ModelInfo {
        identifier: "Dahlquist",
        name: "Dahlquist",
        guid: "{d4b1c0de-0000-4000-8000-000000000017}",
        description: "x' = -k x + u",
        version: "1",
        default_step: 0.5,
        default_stop: 10.0,
        documentation: "<p>Dahlquist's test equation.</p>",
    };

    fn variables() -> &'static [Variable<Self>] {
        VARIABLES
    }

    fn new() -> Self {
        Dahlquist {
            k: 0.5,
            x0: 1.0,
            threshold: 0.0,
            method: EXACT,
            order: 2,
            label: "test".into(),
            max_step: 0.1,
            u: 0.0,
            frozen: false,
            x: 1.0,
            steps: 0,
            y: 1.0,
        }
    }

    fn initialize(&mut self, _ctx: &InitContext, log: &mut dyn EventLog) -> Result<(), String> {
        // The one rule relating parameters; each one's own range is the table's.
        if self.method == EULER && self.k * self.max_step > 2.0 {
            return Err(format!(
                "k * solver.max_step = {} > 2: explicit Euler is unstable",
                self.k * self.max_step
            ));
        }
        self.x = self.x0;
        self.steps = 0;
        log.event(&format!("initialized at x = {}", self.x));
        Ok(())
    }

    fn max_step(&self) -> f64 {
        self.max_step
    }

    fn step(&mut self, t: f64, dt: f64, log: &mut dyn EventLog) -> StepOutcome {
        if self.frozen {
            log.warning("x is frozen");
            return StepOutcome::Continue;
        }
        self.steps += 1;
        let next = match self.method {
            EXACT => {
                let eq = self.u / self.k;
                eq + (self.x - eq) * (-self.k * dt).exp()
            }
            _ => self.x + dt * (-self.k * self.x + self.u),
        };
        if self.threshold > 0.0 && self.u == 0.0 && self.method == EXACT && next < self.threshold {
            let tau = (self.x / self.threshold).ln() / self.k;
            self.x = self.threshold;
            return StepOutcome::Stop {
                time: t + tau,
                reason: format!("x reached {}", self.threshold),
            };
        }
        self.x = next;
        StepOutcome::Continue
    }

    fn update_outputs(&mut self) -> Result<(), String> {
        self.y = self.x + self.u;
        Ok(())
    }
}

/// Every line the runtime logs, for the assertions.
#[derive(Clone, Default)]
struct Log(Arc<Mutex<Vec<(Status, Category, String)>>>);

impl LogSink for Log {
    fn emit(&self, status: Status, category: Category, message: &str) {
        self.0
            .lock()
            .unwrap()
            .push((status, category, message.to_string()));
    }
}

impl Log {
    fn take(&self) -> Vec<(Status, Category, String)> {
        std::mem::take(&mut *self.0.lock().unwrap())
    }

    /// The last error message (and clears the log).
    fn last_error(&self) -> String {
        self.take()
            .into_iter()
            .rev()
            .find(|(s, _, _)| *s == Status::Error)
            .map(|(_, _, m)| m)
            .unwrap_or_default()
    }
}

fn vr(name: &str) -> u32 {
    VARIABLES.iter().position(|v| v.name == name).unwrap() as u32
}

fn instance(logging_on: bool) -> (Instance<Dahlquist>, Log) {
    let log = Log::default();
    (Instance::new(Box::new(log.clone()), logging_on, None), log)
}

/// Instantiated, parameters set by `setup`, initialized.
fn running(setup: impl FnOnce(&mut Instance<Dahlquist>)) -> (Instance<Dahlquist>, Log) {
    let (mut i, log) = instance(false);
    assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
    assert_eq!(i.enter_initialization_mode(), Status::Ok);
    setup(&mut i);
    assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", log.take());
    (i, log)
}

fn real(i: &mut Instance<Dahlquist>, name: &str) -> f64 {
    let mut out = [f64::NAN];
    assert_eq!(i.get_real(&[vr(name)], &mut out), Status::Ok, "{name}");
    out[0]
}

fn integer(i: &mut Instance<Dahlquist>, name: &str) -> i32 {
    let mut out = [0];
    assert_eq!(i.get_integer(&[vr(name)], &mut out), Status::Ok, "{name}");
    out[0]
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn the_generated_description_reads_back_typed() {
    let xml = model_description::<Dahlquist>().unwrap();
    let md = schema::parse(&xml).unwrap();
    assert_eq!(schema::write(&md), xml, "the schema writes what it read");
    assert_eq!(md.model_identifier(), "Dahlquist");
    assert_eq!(md.guid, Dahlquist::INFO.guid);
    assert_eq!(md.default_step(), Some(0.5));
    assert_eq!(md.variables.len(), VARIABLES.len());
    for (k, v) in md.variables.iter().enumerate() {
        assert_eq!(v.value_reference, k as u32, "{}", v.name);
    }
    let var = |n: &str| md.variable(n).unwrap();
    assert_eq!(var("k").causality, Causality::Parameter);
    assert_eq!(var("k").initial, Some(Initial::Exact));
    assert_eq!(var("k").start, Some(Value::Real(0.5)));
    assert_eq!(var("k").min, Some(Value::Real(0.0)));
    // An exclusive bound is written as the number itself (FMI's bounds are inclusive).
    assert_eq!(var("x0").min, Some(Value::Real(-10.0)));
    assert_eq!(var("x0").max, Some(Value::Real(10.0)));
    assert_eq!(var("order").max, Some(Value::Integer(5)));
    assert_eq!(var("method").kind, Kind::Enumeration);
    assert_eq!(var("method").start, Some(Value::Enumeration(EXACT)));
    assert_eq!(md.enumeration_items("Method").unwrap()[1].name, "euler");
    assert_eq!(var("label").start, Some(Value::String("test".into())));
    assert_eq!(var("u").causality, Causality::Input);
    assert_eq!(var("u").initial, None);
    assert_eq!(var("x").start, None, "outputs carry no start");
    assert_eq!(var("x").initial, Some(Initial::Calculated));
    // y depends on u directly; at initialization x on x0, y on x0 and u.
    let index = |n: &str| vr(n) + 1;
    let outputs = &md.model_structure.outputs;
    assert_eq!(
        outputs.iter().map(|u| u.index).collect::<Vec<_>>(),
        [index("x"), index("y"), index("steps")]
    );
    assert_eq!(outputs[1].dependencies, Some(vec![index("u")]));
    assert_eq!(outputs[0].dependencies, Some(vec![]));
    let initial = &md.model_structure.initial_unknowns;
    assert_eq!(initial[1].dependencies, Some(vec![index("x0"), index("u")]));
    assert_eq!(md.log_categories.len(), 6);
}

#[test]
fn a_fresh_instance_reads_its_declared_start_values() {
    let md = schema::parse(&model_description::<Dahlquist>().unwrap()).unwrap();
    let (mut i, _) = instance(false);
    assert_eq!(i.enter_initialization_mode(), Status::Ok);
    for v in md.variables.iter().filter(|v| v.start.is_some()) {
        let got = match v.kind {
            Kind::Real => Value::Real(real(&mut i, &v.name)),
            Kind::Integer => Value::Integer(integer(&mut i, &v.name)),
            Kind::Enumeration => Value::Enumeration(integer(&mut i, &v.name)),
            Kind::Boolean => {
                let mut b = [true];
                assert_eq!(i.get_boolean(&[v.value_reference], &mut b), Status::Ok);
                Value::Boolean(b[0])
            }
            Kind::String => {
                let s = i.get_string(&[v.value_reference]).unwrap();
                Value::String(s[0].to_str().unwrap().to_string())
            }
        };
        assert_eq!(Some(got), v.start, "{}", v.name);
    }
}

#[test]
fn exact_and_euler_steps_match_their_closed_forms() {
    // k = 0.5, x0 = 1, one communication step of 1 s in ceil(1 / 0.1) = 10 internal steps.
    let (mut exact, _) = running(|_| {});
    assert_eq!(exact.do_step(0.0, 1.0), Status::Ok);
    assert_eq!(integer(&mut exact, "steps"), 10);
    // Ten products of exp(-0.05): a few ulps from exp(-0.5).
    assert!(relative(real(&mut exact, "x"), (-0.5f64).exp()) < 1e-14);

    let (mut euler, _) = running(|i| {
        assert_eq!(i.set_integer(&[vr("method")], &[EULER]), Status::Ok);
    });
    assert_eq!(euler.do_step(0.0, 1.0), Status::Ok);
    // x_n = (1 - k h)^n x0, each step rounded once more than powi: 1e-14 holds ten of them.
    assert!(relative(real(&mut euler, "x"), 0.95f64.powi(10)) < 1e-14);

    // A held input: x -> u/k + (x - u/k) e^(-k t); the equal internal steps divide h exactly.
    let (mut forced, _) = running(|i| {
        assert_eq!(i.set_real(&[vr("u")], &[2.0]), Status::Ok);
    });
    assert_eq!(forced.do_step(0.0, 0.35), Status::Ok);
    assert_eq!(integer(&mut forced, "steps"), 4);
    let want = 4.0 + (1.0 - 4.0) * (-0.5f64 * 0.35).exp();
    assert!(relative(real(&mut forced, "x"), want) < 1e-14);
}

#[test]
fn an_input_shows_in_its_direct_feedthrough_output_without_a_step() {
    let (mut i, _) = running(|_| {});
    assert_eq!(real(&mut i, "y"), 1.0);
    assert_eq!(i.set_real(&[vr("u")], &[0.25]), Status::Ok);
    assert_eq!(real(&mut i, "y"), 1.25);
    assert_eq!(real(&mut i, "x"), 1.0);
}

#[test]
fn calls_in_the_wrong_state_are_refused_and_name_the_allowed_ones() {
    let (mut i, log) = instance(false);
    assert_eq!(i.do_step(0.0, 0.1), Status::Error);
    let msg = log.last_error();
    assert!(
        msg.contains("fmi2DoStep") && msg.contains("'instantiated'"),
        "{msg}"
    );
    assert!(msg.contains("step complete"), "{msg}");
    assert_eq!(i.phase(), Phase::Instantiated, "a refusal changes nothing");
    assert_eq!(i.exit_initialization_mode(), Status::Error);

    let (mut i, log) = running(|_| {});
    assert_eq!(i.enter_initialization_mode(), Status::Error);
    // A fixed parameter cannot change after initialization; an input can.
    assert_eq!(i.set_real(&[vr("k")], &[1.0]), Status::Error);
    assert!(log.last_error().contains("k"));
    assert_eq!(real(&mut i, "k"), 0.5);
    assert_eq!(i.set_real(&[vr("u")], &[1.0]), Status::Ok);
    // Outputs are never set.
    assert_eq!(i.set_real(&[vr("x")], &[1.0]), Status::Error);
    assert!(log.last_error().contains("causality 'output'"));
    // A Real's value reference is not an Integer's.
    let mut n = [0];
    assert_eq!(i.get_integer(&[vr("k")], &mut n), Status::Error);
    assert!(log.last_error().contains("'k', a Real variable"));
    assert_eq!(i.get_real(&[999], &mut [0.0]), Status::Error);
    assert!(log.last_error().contains("unknown value reference 999"));

    assert_eq!(i.terminate(), Status::Ok);
    assert_eq!(i.do_step(0.0, 0.1), Status::Error);
    assert_eq!(real(&mut i, "x"), 1.0, "terminated instances still read");
    assert_eq!(i.reset(), Status::Ok);
    assert_eq!(i.phase(), Phase::Instantiated);
}

#[test]
fn declared_ranges_refuse_by_name_value_and_range_and_change_nothing() {
    let (mut i, log) = instance(false);
    assert_eq!(i.enter_initialization_mode(), Status::Ok);
    let refused = |i: &mut Instance<Dahlquist>, name: &str, value: f64, want: &[&str]| {
        assert_eq!(i.set_real(&[vr(name)], &[value]), Status::Error, "{name}");
        let msg = log.last_error();
        for w in want {
            assert!(msg.contains(w), "{name} = {value}: {msg:?} lacks {w:?}");
        }
    };
    refused(
        &mut i,
        "k",
        -1.0,
        &["k = -1", "out of range", ">= 0", "<= 100"],
    );
    refused(&mut i, "k", f64::NAN, &["k = NaN", "not a finite number"]);
    // Exclusive bounds: the bound itself is refused, a value inside accepted.
    refused(&mut i, "x0", 10.0, &["x0 = 10", "< 10"]);
    refused(&mut i, "x0", -10.0, &["x0 = -10", "> -10"]);
    refused(
        &mut i,
        "solver.max_step",
        0.0,
        &["solver.max_step = 0 s", "> 0 s"],
    );
    assert_eq!(real(&mut i, "k"), 0.5, "refused sets changed nothing");
    assert_eq!(real(&mut i, "x0"), 1.0);
    assert_eq!(i.set_real(&[vr("x0")], &[9.99]), Status::Ok);
    assert_eq!(i.set_real(&[vr("k")], &[100.0]), Status::Ok);
    // All or nothing: one refused value in a call leaves the others unset.
    assert_eq!(
        i.set_real(&[vr("k"), vr("x0")], &[1.0, 20.0]),
        Status::Error
    );
    assert_eq!(real(&mut i, "k"), 100.0);

    assert_eq!(i.set_integer(&[vr("order")], &[6]), Status::Error);
    let msg = log.last_error();
    assert!(
        msg.contains("order = 6") && msg.contains("between 1 and 5"),
        "{msg}"
    );
    assert_eq!(i.set_integer(&[vr("method")], &[3]), Status::Error);
    let msg = log.last_error();
    assert!(
        msg.contains("method = 3") && msg.contains("1 = exact, 2 = euler"),
        "{msg}"
    );
    assert_eq!(integer(&mut i, "method"), EXACT);

    // Inputs take the per-step path after initialization: the same refusal.
    assert_eq!(i.exit_initialization_mode(), Status::Ok);
    refused(&mut i, "u", 1e4, &["u = 10000", "<= 1000"]);
    assert_eq!(real(&mut i, "u"), 0.0);
}

#[test]
fn every_parameter_is_checked_against_its_range_at_initialization() {
    // What initialization checks before the model's own rules, for any value that got in.
    let mut m = Dahlquist::new();
    m.order = 9;
    let order = &VARIABLES[vr("order") as usize];
    assert!(order.check_range(&m).unwrap_err().contains("order = 9"));
    // The model's rule relating two parameters, refused at fmi2ExitInitializationMode.
    let (mut i, log) = instance(false);
    assert_eq!(i.enter_initialization_mode(), Status::Ok);
    assert_eq!(i.set_integer(&[vr("method")], &[EULER]), Status::Ok);
    assert_eq!(i.set_real(&[vr("k")], &[30.0]), Status::Ok);
    assert_eq!(i.exit_initialization_mode(), Status::Error);
    let msg = log.last_error();
    assert!(
        msg.contains("initialization failed") && msg.contains("unstable"),
        "{msg}"
    );
    assert_eq!(i.phase(), Phase::Error);
}

#[test]
fn a_stop_inside_a_step_discards_it_at_the_crossing_time() {
    let (mut i, log) = running(|i| {
        assert_eq!(i.set_real(&[vr("threshold")], &[0.5]), Status::Ok);
    });
    assert_eq!(i.do_step(0.0, 1.0), Status::Ok);
    assert_eq!(i.do_step(1.0, 1.0), Status::Discard);
    assert_eq!(i.terminated(), Ok(true));
    // x = e^(-k t) reaches 0.5 at t = ln 2 / k.
    let t = i.last_successful_time().unwrap();
    assert!(relative(t, 2f64.ln() / 0.5) < 1e-12, "{t}");
    assert!(log
        .take()
        .iter()
        .any(|(s, _, m)| *s == Status::Discard && m.contains("x reached 0.5")));
    assert_eq!(i.do_step(2.0, 1.0), Status::Error, "no step after a stop");
}

#[test]
fn warnings_and_events_reach_the_logger_by_category() {
    // Events need loggingOn; warnings do not.
    let (mut quiet, log) = running(|i| {
        assert_eq!(i.set_boolean(&[vr("frozen")], &[true]), Status::Ok);
    });
    assert!(log.take().iter().all(|(_, c, _)| *c != Category::Events));
    assert_eq!(quiet.do_step(0.0, 0.1), Status::Warning);
    assert!(log
        .take()
        .iter()
        .any(|(s, c, m)| *s == Status::Warning && *c == Category::Warning && m == "x is frozen"));
    assert_eq!(real(&mut quiet, "x"), 1.0);

    let (mut i, log) = instance(true);
    assert_eq!(i.enter_initialization_mode(), Status::Ok);
    assert_eq!(i.exit_initialization_mode(), Status::Ok);
    let lines = log.take();
    assert!(lines
        .iter()
        .any(|(_, c, m)| *c == Category::Events && m == "initialized at x = 1"));
    assert!(lines.iter().any(|(_, c, _)| *c == Category::All));

    // Switched off by name, an error category stays silent; an unknown name is refused.
    assert_eq!(
        i.set_debug_logging(false, &["logStatusError".into()]),
        Status::Ok
    );
    assert_eq!(i.set_real(&[vr("k")], &[1.0]), Status::Error);
    assert!(log.take().iter().all(|(s, _, _)| *s != Status::Error));
    assert_eq!(
        i.set_debug_logging(true, &["logNothing".into()]),
        Status::Error
    );
}

/// Serializes FMU state `handle`.
fn serialize(i: &mut Instance<Dahlquist>, handle: usize) -> Vec<u8> {
    let n = i.serialized_size(handle).unwrap();
    let mut bytes = vec![0; n];
    assert_eq!(i.serialize(handle, &mut bytes), Status::Ok);
    bytes
}

/// The blob's layout (blob.rs): magic 8 | format u32 | GUID length u16 | GUID | payload
/// length u64 | payload | FNV-1a 64 of everything before. Re-signs `body` (all but the sum).
fn signed(mut body: Vec<u8>) -> Vec<u8> {
    let sum = fnv1a(&body);
    body.extend_from_slice(&sum.to_le_bytes());
    body
}

#[test]
fn fmu_states_restore_and_refuse_foreign_truncated_corrupted_and_out_of_range_blobs() {
    let (mut i, log) = running(|_| {});
    assert_eq!(i.do_step(0.0, 0.5), Status::Ok);
    let x_half = real(&mut i, "x");
    let handle = i.get_fmu_state(None).unwrap();
    assert_eq!(i.do_step(0.5, 0.5), Status::Ok);
    assert_ne!(real(&mut i, "x"), x_half);
    assert_eq!(i.set_fmu_state(handle), Status::Ok);
    assert_eq!(real(&mut i, "x"), x_half);

    let bytes = serialize(&mut i, handle);
    let restored = i.deserialize(&bytes, None).unwrap();
    assert_eq!(i.do_step(0.5, 0.5), Status::Ok);
    assert_eq!(i.set_fmu_state(restored), Status::Ok);
    assert_eq!(real(&mut i, "x").to_bits(), x_half.to_bits());
    assert_eq!(
        serialize(&mut i, restored),
        bytes,
        "a state serializes the same"
    );

    let mut refuse = |blob: &[u8], want: &str| {
        assert!(i.deserialize(blob, None).is_err(), "{want}");
        let msg = log.last_error();
        assert!(msg.contains(want), "{msg:?} lacks {want:?}");
    };
    refuse(&bytes[..bytes.len() - 9], "");
    let mut corrupted = bytes.clone();
    corrupted[bytes.len() / 2] ^= 1;
    refuse(&corrupted, "checksum");

    let guid = Dahlquist::INFO.guid.as_bytes();
    let guid_at = 8 + 4 + 2;
    assert_eq!(&bytes[guid_at..guid_at + guid.len()], guid);
    let mut foreign = bytes[..bytes.len() - 8].to_vec();
    foreign[guid_at + 1] = b'e';
    refuse(&signed(foreign), "GUID");

    // A well-formed blob whose k (the payload's first field) is out of its declared range.
    let payload_at = guid_at + guid.len() + 8;
    let mut wild = bytes[..bytes.len() - 8].to_vec();
    assert_eq!(&wild[payload_at..payload_at + 8], &0.5f64.to_le_bytes());
    wild[payload_at..payload_at + 8].copy_from_slice(&(-3.0f64).to_le_bytes());
    refuse(&signed(wild), "k = -3");
    // The same with a non-finite number, named by its path in the model.
    let mut nan = bytes[..bytes.len() - 8].to_vec();
    nan[payload_at..payload_at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    refuse(&signed(nan), "model.k");

    assert_eq!(i.free_fmu_state(handle), Status::Ok);
    assert_eq!(i.set_fmu_state(handle), Status::Error);
}
