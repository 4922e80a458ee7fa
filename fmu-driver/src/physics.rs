//! Physics of the driver FMU (safe Rust, no FFI): the test procedure as a schedule of
//! segments, the speed PID, the torque limiter and the end conditions (model.md section 4).
//!
//! One [`Driver`] holds the parameters and the speed traces (fixed after initialisation);
//! everything that evolves is in [`State`]. The runtime calls [`Driver::step`] for each
//! internal step (inputs held over the communication step) and [`Driver::outputs`] at
//! communication points.
//!
//! PID: `u = Kp e + Ki I + Kd D` with `e = v_ref - v`, `I = integral of e`, and the filtered
//! derivative `D = (e - x) / T_f`, where `x` low-passes `e` with time constant `T_f`
//! (`T_f dx/dt = e - x`). The derivative acts on the error (as the original Simulink PID
//! block did), so it carries `Kd dv_ref/dt` as an acceleration feed-forward. Within a
//! step `v` is held and `v_ref` is piecewise linear; the step is cut at every breakpoint
//! of `v_ref`, so `x` is integrated exactly (exponential solution for a ramp input) and
//! `I` exactly (trapezoid of a linear error), whatever `T_f` is relative to the step.
//! Anti-windup is conditional integration (the "clamping" of Simulink's PID block): over
//! a piece, `I` is frozen when the unsaturated output at the piece's end lies beyond a
//! limit and the increment would push it further out.

use serde::{Deserialize, Serialize};

mod schedule;

use crate::trace::show;
pub use crate::trace::{
    parse_trace, Trace, TraceError, TraceErrorKind, FTP_BAG1_END_S, HWFET_END_S, HWFET_FILE,
    UDDS_END_S, UDDS_FILE, US06_END_S, US06_FILE, WLTC_CLASS3B_FILE, WLTC_EXTRA_HIGH_END_S,
    WLTC_HIGH_END_S, WLTC_LOW_END_S, WLTC_MEDIUM_END_S,
};
pub use schedule::{Cycle, Cycles, Procedure, SegmentKind, KEY_ON_PAUSE_S, SOAK_S};

/// Breakpoints and segment ends closer than this are treated as reached, s. Far above the
/// rounding of times up to ~1e6 s (ulp 1e-10) and far below any physical time scale.
const SNAP: f64 = 1e-9;

/// Upper bound of pieces (breakpoints, crossings, segment changes) within one step; only a
/// pathological trace (points 1e-9 s apart) or a huge max_step can reach it.
const MAX_EVENTS_PER_STEP: usize = 1_000_000;

/// Interface `stop_on`: the end condition that finishes a procedure that has no end of
/// its own. Both events are always detected and reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopOn {
    Depletion,
    BreakOff,
    Either,
}

impl StopOn {
    fn on_depletion(self) -> bool {
        matches!(self, Self::Depletion | Self::Either)
    }
    fn on_break_off(self) -> bool {
        matches!(self, Self::BreakOff | Self::Either)
    }
}

/// All parameters; the comment gives each interface name and unit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// `procedure`.
    pub procedure: Procedure,
    /// `extra_high`: four-phase WLTC when true, three-phase (0..1477 s) when false.
    pub extra_high: bool,
    /// `css_speed`, m/s: speed of CSS_M and CSS_E.
    pub css_speed: f64,
    /// `css_m_duration`, s: length of the CSS_M hold at `css_speed` (ramps excluded);
    /// 0 = automatic (see [`Driver::step`]).
    pub css_m_duration: f64,
    /// `css_energy_fraction`, 1: share of the battery (as SOC) meant to be left when
    /// CSS_E starts, for the automatic CSS_M.
    pub css_energy_fraction: f64,
    /// `cycle_file`: the custom trace's file name; read by the runtime, not here.
    pub cycle_file: String,
    /// `repeat`: repeat the custom trace until the end condition.
    pub repeat: bool,
    /// `Kp`, N.m/(m/s).
    pub kp: f64,
    /// `Ki`, N.m/m.
    pub ki: f64,
    /// `Kd`, N.m/(m/s^2).
    pub kd: f64,
    /// `T_f`, s: time constant of the derivative filter.
    pub t_f: f64,
    /// `T_max`, N.m: drive torque limit per motor.
    pub t_max: f64,
    /// `T_gen_max`, N.m: regeneration torque limit per motor (> 0, a magnitude).
    pub t_gen_max: f64,
    /// `soc_regen`, 1: regeneration only below this SOC.
    pub soc_regen: f64,
    /// `brake_gain`, 1: wheel brake torque per N.m of negative request (paths x G).
    pub brake_gain: f64,
    /// `break_off.tolerance`, m/s: allowed |v - v_ref|.
    pub break_off_tolerance: f64,
    /// `break_off.duration`, s: how long the tolerance may be exceeded continuously.
    pub break_off_duration: f64,
    /// `stop_on`.
    pub stop_on: StopOn,
    /// `ramp.accel`, m/s^2: ramp into a CSS.
    pub ramp_accel: f64,
    /// `ramp.decel`, m/s^2: ramp out of CSS_M.
    pub ramp_decel: f64,
    /// `stop_on_finish` (an option beyond the interface table): when true, a step ends at
    /// the time the procedure finishes with [`StepOutcome::Stop`]; when false (default)
    /// the driver brakes the car to a stop, holds it and keeps stepping.
    pub stop_on_finish: bool,
    /// `solver.max_step`, s: longest internal step.
    pub max_step: f64,
    /// `mct.csc_speed`, m/s: speed of the MCT's constant-speed cycles (J1634: 65 mph).
    pub csc_speed: f64,
}

impl Default for Params {
    /// The Mamba values of model.md section 4, with the brief's choices for what it leaves
    /// open: city procedure, CSS at 100 km/h, automatic CSS_M leaving 10 %, break-off after
    /// 4 s outside 2 km/h (GTR 15's STP break-off), ramps of 0.5 m/s^2 (gentle: under a third
    /// of the WLTC's 1.67 m/s^2 peak), stop at end of discharge (the original's criterion).
    fn default() -> Self {
        Self {
            procedure: Procedure::City,
            extra_high: true,
            css_speed: 100.0 / 3.6,
            css_m_duration: 0.0,
            css_energy_fraction: 0.1,
            cycle_file: String::new(),
            repeat: false,
            kp: 200.0,
            ki: 100.0,
            kd: 25.0,
            t_f: 0.01,
            t_max: 400.0,
            t_gen_max: 400.0,
            soc_regen: 0.96,
            brake_gain: 2.0,
            break_off_tolerance: 2.0 / 3.6,
            break_off_duration: 4.0,
            stop_on: StopOn::Depletion,
            ramp_accel: 0.5,
            ramp_decel: 0.5,
            stop_on_finish: false,
            max_step: 0.1,
            csc_speed: 65.0 * 0.44704,
        }
    }
}

impl Params {
    /// The rules that relate several parameters; the message names the interface variable,
    /// its value and the rule. Each parameter's own range is declared once, in the variable
    /// table (lib.rs), and the runtime checks it at every set, at initialization and on a
    /// restored FMU state, before this runs.
    pub fn validate(&self) -> Result<(), String> {
        for (name, ramp) in [
            ("ramp.accel", self.ramp_accel),
            ("ramp.decel", self.ramp_decel),
        ] {
            for (speed_name, speed) in [
                ("css_speed", self.css_speed),
                ("mct.csc_speed", self.csc_speed),
            ] {
                if !(speed / ramp).is_finite() {
                    return Err(format!(
                        "{name} = {} is out of range: {speed_name} / {name} must be a finite \
                         ramp time",
                        show(ramp)
                    ));
                }
            }
        }
        if !(self.kd / self.t_f).is_finite() {
            return Err(format!(
                "T_f = {} is out of range: Kd / T_f must be finite",
                show(self.t_f)
            ));
        }
        if self.procedure == Procedure::Custom && self.cycle_file.trim().is_empty() {
            return Err(
                "cycle_file = \"\" is out of range: procedure = custom needs a cycle file"
                    .to_string(),
            );
        }
        Ok(())
    }
}

/// Time and distance at which something happened.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mark {
    /// s.
    pub time: f64,
    /// m, the driver's own distance.
    pub distance: f64,
}

/// SOC and distance at one instant (for the automatic CSS_M).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SocMark {
    pub soc: f64,
    /// m.
    pub distance: f64,
}

/// Everything that evolves.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// s.
    pub time: f64,
    /// Index of the running segment (output `segment`); kept when the procedure finishes.
    pub segment: i32,
    /// Time at which the running segment started, s.
    pub segment_start: f64,
    /// CSS_M: time from the segment start at which the hold ends (ramp down starts), s;
    /// `None` while not yet decided (automatic) and for CSS_E.
    pub css_hold_end: Option<f64>,
    /// CSS_M: SOC and distance at the first communication point of the hold.
    pub css_hold_ref: Option<SocMark>,
    /// STP: SOC input at the start and at the end of DS1.
    pub ds1_soc_start: Option<f64>,
    pub ds1_soc_end: Option<f64>,
    /// PID: integral of the speed error, m.
    pub integral: f64,
    /// PID: low-passed speed error (derivative filter state), m/s.
    pub filter: f64,
    /// The speed input and the time of the previous communication point (see
    /// [`Driver::begin_communication_step`]); `None` before the first.
    pub v_sample: Option<(f64, f64)>,
    /// Integral of the input v, m (output `distance`).
    pub distance: f64,
    /// How long |v - v_ref| has exceeded the tolerance without interruption, s.
    pub deviation_time: f64,
    /// When the procedure finished.
    pub finished: Option<Mark>,
    /// When the depleted input was first seen true.
    pub depleted: Option<Mark>,
    /// When the break-off criterion was first met.
    pub break_off: Option<Mark>,
}

/// Inputs, held over a communication step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// `v`, m/s.
    pub v: f64,
    /// `soc`, 1.
    pub soc: f64,
    /// `depleted`.
    pub depleted: bool,
}

/// Outputs at a communication point. Times and distances of events are -1 when the event
/// has not happened.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Outputs {
    /// `v_ref`, m/s.
    pub v_ref: f64,
    /// `T_ref`, N.m: motor torque request to every drive (after the limiter).
    pub t_ref: f64,
    /// `T_brake`, N.m: friction brake torque at the wheels, >= 0.
    pub t_brake: f64,
    /// `T_request`, N.m: saturated PID output before the limiter (diagnostic).
    pub t_request: f64,
    /// `grade`, rad.
    pub grade: f64,
    /// `segment`.
    pub segment: i32,
    /// `finished`.
    pub finished: bool,
    /// `break_off` (latched).
    pub break_off: bool,
    /// `distance`, m.
    pub distance: f64,
    /// `t_depleted`, s; `s_depleted`, m.
    pub t_depleted: f64,
    pub s_depleted: f64,
    /// `t_break_off`, s; `s_break_off`, m.
    pub t_break_off: f64,
    pub s_break_off: f64,
    /// `t_finished`, s; `s_finished`, m (the range when an end condition finished it).
    pub t_finished: f64,
    pub s_finished: f64,
}

/// Result of one internal step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum StepOutcome {
    /// The whole step was integrated.
    Continue,
    /// Only with `stop_on_finish`: the procedure finished at `time` (inside the step or at
    /// its start); the state is at that time.
    Stop { time: f64 },
    /// A numerical failure; the state is unusable.
    Err(String),
}

/// The torque limiter of model.md: `(motor torque, wheel brake torque)` for a request.
/// Exactly the table: drive when the request is positive; regenerate below `soc_regen`,
/// friction-brake at or above it, while `v >= 0`; nothing otherwise (also for a NaN
/// request).
pub fn limit_torque(request: f64, v: f64, soc: f64, soc_regen: f64, brake_gain: f64) -> (f64, f64) {
    if request > 0.0 {
        (request, 0.0)
    } else if request < 0.0 && v >= 0.0 {
        if soc < soc_regen {
            (request, 0.0)
        } else {
            (0.0, -request * brake_gain)
        }
    } else {
        (0.0, 0.0)
    }
}

/// The car stands and the reference stays at 0 on this piece: the PID is at rest (integral
/// and filter 0, request 0).
///
/// Why: the vehicle holds a stopped car at exactly v = 0, so the error is 0 and an integral
/// wound negative while braking would stay frozen, asking the motors for a regenerative
/// torque at zero speed for the whole stop: pure copper and switching loss, and a value
/// that depends on the step with which the stop was reached. In the original the car
/// rocks about v = 0 instead (the limiter gives no torque for v < 0) and that sliding
/// motion unwinds the integral to a zero request; resting the PID is that limit.
///
/// "Stands" is a stated resolution, [`V_STOPPED`], not the sign of the speed: the vehicle
/// leaves exactly 0 at a located stop, but a stop that falls on a communication point can
/// leave the rounding of the last RK4 piece (seen: 1.7e-320 m/s), and with `v <= 0` that
/// woke the PID for a step, asking the drives for a torque of that size: the request, and
/// whether the drives switched, then depended on the last bit of a zero.
fn parked(r: &Reference, v: f64) -> bool {
    v <= V_STOPPED && r.speed == 0.0 && r.slope == 0.0
}

/// A car slower than this stands, m/s (1 um/s: 0.3 mm over the longest WLTC stop, and
/// orders of magnitude above the rounding a located stop can leave).
pub const V_STOPPED: f64 = 1e-6;

/// `x` limited to `[lo, hi]`; unlike `f64::clamp` it cannot panic on bad bounds.
fn bounded(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

/// The reference on the current linear piece.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Reference {
    speed: f64,
    slope: f64,
    grade: f64,
    /// Time until the slope changes or the segment ends, s.
    to_breakpoint: f64,
}

const STANDSTILL: Reference = Reference {
    speed: 0.0,
    slope: 0.0,
    grade: 0.0,
    to_breakpoint: f64::INFINITY,
};

/// The parameters and traces of one driver instance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Driver {
    params: Params,
    cycles: Cycles,
}

impl Driver {
    /// Validates the parameters and checks that the traces cover the procedure: the
    /// shipped ones it plays (`wltc_class3b.csv`, `udds.csv`, ...) and, for the custom
    /// procedure, the trace of `cycle_file`. Traces the procedure does not play may be
    /// missing.
    pub fn new(params: Params, cycles: Cycles) -> Result<Self, String> {
        params.validate()?;
        Self::check_cycles(&params, &cycles)?;
        Ok(Self { params, cycles })
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The state at `start_time`: first segment, PID at rest, nothing happened yet.
    pub fn initial_state(&self, start_time: f64) -> State {
        State {
            time: start_time,
            segment: 0,
            segment_start: start_time,
            css_hold_end: None,
            css_hold_ref: None,
            ds1_soc_start: None,
            ds1_soc_end: None,
            integral: 0.0,
            filter: 0.0,
            v_sample: None,
            distance: 0.0,
            deviation_time: 0.0,
            finished: None,
            depleted: None,
            break_off: None,
        }
    }

    /// Outputs at a communication point. Direct feedthrough: `T_ref`, `T_brake` and
    /// `T_request` depend on the input `v` (PID and limiter) and `T_ref`, `T_brake` on `soc`
    /// (limiter); nothing depends on `depleted` (it acts at the next step). Every other
    /// output is a function of the state only.
    pub fn outputs(&self, state: &State, inputs: &Inputs) -> Outputs {
        let p = &self.params;
        let r = self.reference(state);
        let error = r.speed - inputs.v;
        let unsaturated = if parked(&r, inputs.v) {
            0.0
        } else {
            let derivative = (error - self.sampled_filter(state, inputs.v)) / p.t_f;
            p.kp * error + p.ki * state.integral + p.kd * derivative
        };
        let request = bounded(unsaturated, -p.t_gen_max, p.t_max);
        let (t_ref, t_brake) = if state.finished.is_some() {
            // Done: no traction, stop with the friction brake and hold.
            (0.0, (-request).max(0.0) * p.brake_gain)
        } else {
            limit_torque(request, inputs.v, inputs.soc, p.soc_regen, p.brake_gain)
        };
        let time = |m: Option<Mark>| m.map_or(-1.0, |m| m.time);
        let dist = |m: Option<Mark>| m.map_or(-1.0, |m| m.distance);
        Outputs {
            v_ref: r.speed,
            t_ref,
            t_brake,
            t_request: request,
            grade: r.grade,
            segment: state.segment,
            finished: state.finished.is_some(),
            break_off: state.break_off.is_some(),
            distance: state.distance,
            t_depleted: time(state.depleted),
            s_depleted: dist(state.depleted),
            t_break_off: time(state.break_off),
            s_break_off: dist(state.break_off),
            t_finished: time(state.finished),
            s_finished: dist(state.finished),
        }
    }

    /// The derivative filter's state with the speed input treated as a ramp between the
    /// previous communication point and now, instead of a jump at now.
    ///
    /// Why: the master holds v over each communication step h, and T_ref is held too. Fed a
    /// jump, the filter answers with a spike of height Kd dv / T_f (T_f = 0.01 s) that the
    /// master then holds for all of h = 0.1 s: an effective gain Kd / T_f = 2500 N m per m/s
    /// that makes the speed loop unstable for h above ~0.08 s. A ramp over h, which is what
    /// a sampled speed means, gives the derivative its proper size, Kd dv / h, and the result
    /// tends to the continuous filter as h -> 0. For the input ramp c tau / h, tau in [0, h],
    /// the filter from rest reaches c (1 - (T_f / h)(1 - exp(-h / T_f))).
    pub fn sampled_filter(&self, state: &State, v: f64) -> f64 {
        match state.v_sample {
            Some((v_prev, t_prev)) if state.time > t_prev && v != v_prev => {
                let h = state.time - t_prev;
                let t_f = self.params.t_f;
                let reached = 1.0 - (t_f / h) * (-(-h / t_f).exp_m1());
                state.filter - (v - v_prev) * reached
            }
            _ => state.filter,
        }
    }

    /// Called once at the start of every communication step (before its internal steps):
    /// commits the ramp correction of [`Self::sampled_filter`] and remembers the sample.
    pub fn begin_communication_step(&self, state: &mut State, inputs: &Inputs) {
        state.filter = self.sampled_filter(state, inputs.v);
        state.v_sample = Some((inputs.v, state.time));
    }

    /// Advances `state` by `dt` with the inputs held.
    ///
    /// At the step's start (a communication point) the held inputs are examined: a first
    /// `depleted` is recorded (and finishes the procedure if `stop_on` says so); in an
    /// automatic CSS_M hold the ramp down starts when
    /// `soc - (DS1's SOC drop + SOC per metre of the hold so far x ramp-down distance)
    /// <= css_energy_fraction`, i.e. when the estimate says that fraction will be left at
    /// the start of CSS_E (DS2 is taken to draw what DS1 drew). Inside the step the pieces
    /// end at every breakpoint of `v_ref`, every tolerance-band crossing of `v - v_ref`,
    /// segment ends and the located break-off time.
    pub fn step(&self, state: &mut State, inputs: &Inputs, dt: f64) -> StepOutcome {
        let p = &self.params;
        if !(dt >= 0.0 && dt.is_finite()) {
            return StepOutcome::Err(format!("step size {dt} s is not a finite value >= 0"));
        }
        if !(inputs.v.is_finite() && inputs.soc.is_finite()) {
            return StepOutcome::Err(format!(
                "inputs v = {} m/s, soc = {} must be finite",
                inputs.v, inputs.soc
            ));
        }
        let stop = |state: &State| match state.finished {
            Some(m) if p.stop_on_finish => Some(StepOutcome::Stop { time: m.time }),
            _ => None,
        };
        if let Some(outcome) = stop(state) {
            return outcome;
        }
        if inputs.depleted && state.depleted.is_none() {
            state.depleted = Some(self.mark(state));
            if p.stop_on.on_depletion() {
                self.finish(state, inputs.v);
            }
        }
        if p.procedure.has_css_m() && state.ds1_soc_start.is_none() {
            state.ds1_soc_start = Some(inputs.soc);
        }
        self.decide_css_m_end(state, inputs.soc);

        let t_end = state.time + dt;
        let mut budget = MAX_EVENTS_PER_STEP;
        loop {
            if !self.advance_segments(state, inputs, &mut budget) {
                return too_many_events(dt);
            }
            if let Some(outcome) = stop(state) {
                return outcome;
            }
            let remaining = t_end - state.time;
            if remaining <= 0.0 {
                break;
            }
            budget = match budget.checked_sub(1) {
                Some(b) => b,
                None => return too_many_events(dt),
            };
            self.integrate_piece(state, inputs, remaining, t_end);
        }
        let finite = [state.integral, state.filter, state.distance, state.time];
        if finite.iter().all(|x| x.is_finite()) {
            StepOutcome::Continue
        } else {
            StepOutcome::Err(format!(
                "non-finite driver state at t = {} s (integral {}, filter {})",
                state.time, state.integral, state.filter
            ))
        }
    }

    /// Integrates one piece on which `v_ref` is linear and the break-off status constant.
    fn integrate_piece(&self, state: &mut State, inputs: &Inputs, remaining: f64, t_end: f64) {
        let p = &self.params;
        let r = self.reference(state);
        let mut tau = remaining.min(r.to_breakpoint.max(0.0));

        // Break-off: d(t) = v - v_ref(t) is linear on the piece; cut it where |d| crosses
        // the tolerance, so that the piece is entirely inside or outside the band.
        let monitoring = state.finished.is_none();
        let tol = p.break_off_tolerance;
        let d0 = inputs.v - r.speed;
        if monitoring && r.slope != 0.0 {
            for band_edge in [tol, -tol] {
                let crossing = (band_edge - d0) / -r.slope;
                if crossing > SNAP {
                    tau = tau.min(crossing);
                }
            }
        }
        let outside = monitoring && (d0 - r.slope * 0.5 * tau).abs() > tol;
        let mut latch = false;
        if outside && state.break_off.is_none() {
            let left = (p.break_off_duration - state.deviation_time).max(0.0);
            if left <= tau {
                tau = left;
                latch = true;
            }
        }

        if parked(&r, inputs.v) {
            state.integral = 0.0;
            state.filter = 0.0;
        } else {
            self.integrate_pid(state, inputs.v, r.speed, r.slope, tau);
        }
        state.distance += inputs.v * tau;
        state.time = if tau >= remaining {
            t_end
        } else {
            state.time + tau
        };
        state.deviation_time = if outside {
            state.deviation_time + tau
        } else {
            0.0
        };
        if latch {
            state.break_off = Some(self.mark(state));
            if p.stop_on.on_break_off() {
                self.finish(state, inputs.v);
            }
        }
    }

    /// Exact PID state update over `tau` for `e(t) = e0 + slope t`.
    fn integrate_pid(&self, state: &mut State, v: f64, v_ref: f64, slope: f64, tau: f64) {
        let p = &self.params;
        let e0 = v_ref - v;
        let e1 = e0 + slope * tau;
        // x(t) = e(t) - slope T_f + (x0 - e0 + slope T_f) exp(-t / T_f); keep e - x directly
        // to avoid cancellation.
        let decay = (-tau / p.t_f).exp();
        let lag = slope * p.t_f - (state.filter - e0 + slope * p.t_f) * decay;
        let increment = 0.5 * tau * (e0 + e1);
        let candidate = p.kp * e1 + p.ki * (state.integral + increment) + p.kd * lag / p.t_f;
        let winding_up = (candidate > p.t_max && increment > 0.0)
            || (candidate < -p.t_gen_max && increment < 0.0);
        if !winding_up {
            state.integral += increment;
        }
        state.filter = e1 - lag;
    }

    fn mark(&self, state: &State) -> Mark {
        Mark {
            time: state.time,
            distance: state.distance,
        }
    }

    /// Finishes the procedure now (an end condition).
    fn finish(&self, state: &mut State, v: f64) {
        if state.finished.is_none() {
            state.finished = Some(self.mark(state));
            self.finish_controller(state, v);
        }
    }

    /// From now on v_ref = 0: restart the PID so that neither a wound integral nor the
    /// jump of v_ref kicks the car (the derivative starts at 0).
    fn finish_controller(&self, state: &mut State, v: f64) {
        state.integral = 0.0;
        state.filter = -v;
        state.deviation_time = 0.0;
    }
}

fn too_many_events(dt: f64) -> StepOutcome {
    StepOutcome::Err(format!(
        "more than {MAX_EVENTS_PER_STEP} trace breakpoints or segment changes in one step \
         of {dt} s: reduce solver.max_step or check the trace"
    ))
}

#[cfg(test)]
mod tests;
