//! What the driver's integration tests share: the shipped traces, a driver stepped the way
//! the runtime steps it (communication steps of h with the inputs held, split into
//! ceil(h / max_step) equal internal steps) and what such a run saw.

#![allow(dead_code)] // each test file uses its own part

use fmu_driver::physics::*;

pub fn wltc() -> Trace {
    parse_trace(
        include_str!("../../resources/wltc_class3b.csv"),
        WLTC_CLASS3B_FILE,
    )
    .expect("shipped trace parses")
}

pub fn custom(text: &str) -> Option<Trace> {
    Some(parse_trace(text, "custom.csv").expect("test trace parses"))
}

/// One communication step as the runtime does it.
pub fn comm_step(driver: &Driver, state: &mut State, inputs: &Inputs, h: f64) -> StepOutcome {
    let n = (h / driver.params().max_step).ceil().max(1.0) as usize;
    for _ in 0..n {
        match driver.step(state, inputs, h / n as f64) {
            StepOutcome::Continue => {}
            other => return other,
        }
    }
    StepOutcome::Continue
}

/// What a run saw at each communication point (after reading the outputs).
pub struct Sample {
    pub time: f64,
    pub inputs: Inputs,
    pub out: Outputs,
    pub state: State,
}

/// Runs from 0 to `until` with steps of `h`; `script(time, v_ref, distance)` gives the
/// inputs at each communication point.
pub fn run(
    driver: &Driver,
    h: f64,
    until: f64,
    mut script: impl FnMut(f64, f64, f64) -> Inputs,
) -> Vec<Sample> {
    let mut state = driver.initial_state(0.0);
    let mut samples = Vec::new();
    let steps = (until / h).round() as usize;
    for _ in 0..=steps {
        let probe = Inputs {
            v: 0.0,
            soc: 0.5,
            depleted: false,
        };
        // v_ref, distance and time are state-only outputs: reading them first is legal.
        let before = driver.outputs(&state, &probe);
        let inputs = script(state.time, before.v_ref, before.distance);
        let out = driver.outputs(&state, &inputs);
        samples.push(Sample {
            time: state.time,
            inputs,
            out,
            state: state.clone(),
        });
        match comm_step(driver, &mut state, &inputs, h) {
            StepOutcome::Continue => {}
            StepOutcome::Stop { .. } => break,
            StepOutcome::Err(e) => panic!("step failed: {e}"),
        }
    }
    samples
}

pub fn follow(soc: f64) -> impl FnMut(f64, f64, f64) -> Inputs {
    move |_, v_ref, _| Inputs {
        v: v_ref,
        soc,
        depleted: false,
    }
}

/// Starts (segment index, start time) in order of appearance.
pub fn segment_starts(samples: &[Sample]) -> Vec<(i32, f64)> {
    let mut starts: Vec<(i32, f64)> = Vec::new();
    for s in samples {
        if starts.last().map(|l| l.0) != Some(s.state.segment) {
            starts.push((s.state.segment, s.state.segment_start));
        }
    }
    starts
}

/// Exact integral of the piecewise-linear trace between two of its points, m.
pub fn trapezoid(trace: &Trace, from: f64, to: f64) -> f64 {
    let (t, v) = (trace.times(), trace.speeds());
    (1..t.len())
        .filter(|&i| t[i - 1] >= from && t[i] <= to)
        .map(|i| 0.5 * (v[i - 1] + v[i]) * (t[i] - t[i - 1]))
        .sum()
}

/// Internal steps of 0.125 s (binary-exact) keep the communication points on an exact
/// grid, so times can be compared with the trace's whole seconds.
pub fn driver(params: Params, custom_trace: Option<Trace>) -> Driver {
    let params = Params {
        max_step: 0.125,
        ..params
    };
    Driver::new(params, Cycles::wltp(wltc(), custom_trace)).expect("valid driver")
}

/// Tolerance for located times and segment starts: sums of exactly representable segment
/// lengths, or of ~1e5 internal steps of 0.05 s accumulated in floating point (~1e-11).
pub const T_TOL: f64 = 1e-9;
/// Distances: sums of ~1e5 products of size ~1 m, rounding ~1e-9 m.
pub const S_TOL: f64 = 1e-6;

/// A shipped EPA schedule (`udds.csv`, `hwfet.csv`, `us06.csv`).
pub fn shipped(file: &str) -> Trace {
    let text = match file {
        UDDS_FILE => include_str!("../../resources/udds.csv"),
        HWFET_FILE => include_str!("../../resources/hwfet.csv"),
        US06_FILE => include_str!("../../resources/us06.csv"),
        other => panic!("no shipped trace {other}"),
    };
    parse_trace(text, file).expect("shipped trace parses")
}

/// Every shipped trace, as the FMU reads them for any procedure.
pub fn all_cycles() -> Cycles {
    Cycles {
        wltc: Some(wltc()),
        udds: Some(shipped(UDDS_FILE)),
        hwfet: Some(shipped(HWFET_FILE)),
        us06: Some(shipped(US06_FILE)),
        custom: None,
    }
}

/// As [`driver`], with every shipped trace.
pub fn epa_driver(params: Params) -> Driver {
    let params = Params {
        max_step: 0.125,
        ..params
    };
    Driver::new(params, all_cycles()).expect("valid driver")
}
