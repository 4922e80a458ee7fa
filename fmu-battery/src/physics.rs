//! Physics of the battery FMU (safe Rust, no FFI): the pack of model.md section 1, a run-time
//! equivalent circuit with a series resistance and two RC pairs, plus the auxiliary loads and
//! the battery cable on the DC bus.
//!
//! One internal step holds the pack current that the bus solution gives at its start. For a
//! held current everything has a closed form: SOC is linear, each RC voltage is an exponential
//! step response, the OCV (two exponentials of a linear SOC) integrates exactly, and so do the
//! losses. The only approximation is holding the auxiliary current, which depends on the bus
//! voltage, over the step.

pub use crate::params::*;
use crate::thermal::{NodeInputs, ThermalModel};
use serde::{Deserialize, Serialize};

/// Bracket width, s, at which the end-of-discharge bisection stops: near the resolution of a
/// time of a few thousand seconds in f64, so nothing finer would mean anything.
const CROSSING_TOLERANCE: f64 = 1e-12;

/// The load currents at the DC bus (held over a communication step).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// `i_load_1`, A (> 0 while driving, < 0 when regenerating).
    pub i_load_1: f64,
    /// `i_load_2`, A.
    pub i_load_2: f64,
    /// `P_hvac`, W: electric power the thermal system draws at the bus (>= 0).
    pub p_hvac: f64,
    /// `T_amb`, K: ambient air; at initialization also the soak temperature of the pack.
    pub t_amb: f64,
    /// `T_cabin`, K.
    pub t_cabin: f64,
    /// `P_thermal`, W: heat the thermal system puts into the pack (< 0 cools it).
    pub p_thermal: f64,
}

impl Default for Inputs {
    fn default() -> Self {
        Self {
            i_load_1: 0.0,
            i_load_2: 0.0,
            p_hvac: 0.0,
            t_amb: 298.15,
            t_cabin: 298.15,
            p_thermal: 0.0,
        }
    }
}

impl Inputs {
    pub fn i_load(&self) -> f64 {
        self.i_load_1 + self.i_load_2
    }
}

/// Everything that evolves. SOC is not clamped: past the end of discharge (with
/// `stop_on_depletion` off) the OCV fit is simply extrapolated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// s
    pub time: f64,
    /// 1
    pub soc: f64,
    /// Short-time RC voltage, V.
    pub v_ts: f64,
    /// Long-time RC voltage, V.
    pub v_tl: f64,
    /// Latched: the terminal voltage has fallen below N_s V_min.
    pub depleted: bool,
    /// When `depleted` was first set, s (located inside the step).
    pub t_depleted: Option<f64>,
    /// `E_ocv`, J: energy delivered by the OCV source.
    pub e_ocv: f64,
    /// `E_loss_internal`, J: series and both RC resistors.
    pub e_loss_internal: f64,
    /// `E_loss_cable`, J.
    pub e_loss_cable: f64,
    /// `E_aux`, J: drawn by the auxiliaries at the bus (DC/DC loss included).
    pub e_aux: f64,
    /// `E_load`, J: delivered to the loads at the bus.
    pub e_load: f64,
    /// `E_hvac`, J: delivered to the thermal system at the bus.
    pub e_hvac: f64,
    /// `T_batt`, K: the pack's temperature.
    pub t_batt: f64,
    /// The soak temperature the run started from, K (`E_heat_stored` is counted from it).
    pub t_soak: f64,
    /// `E_heat_ambient`, J: heat from the ambient into the pack.
    pub e_heat_ambient: f64,
    /// `E_heat_cabin`, J: heat from the cabin into the pack.
    pub e_heat_cabin: f64,
    /// `E_heat_conditioning`, J: heat from the thermal system into the pack.
    pub e_heat_conditioning: f64,
    /// `Q_cabin`, W: heat from the pack to the cabin, the mean over the last step.
    pub q_cabin: f64,
}

impl State {
    /// The state at `start_time` soaked at `cell.T_ref`: relaxed RC pairs, SOC = soc_0,
    /// nothing integrated yet.
    pub fn initial(params: &Params, start_time: f64) -> Self {
        Self::soaked(params, start_time, params.temperature.t_ref)
    }

    /// The same with the pack soaked at `t_soak` (K).
    pub fn soaked(params: &Params, start_time: f64, t_soak: f64) -> Self {
        Self {
            time: start_time,
            soc: params.soc_0,
            v_ts: 0.0,
            v_tl: 0.0,
            depleted: false,
            t_depleted: None,
            e_ocv: 0.0,
            e_loss_internal: 0.0,
            e_loss_cable: 0.0,
            e_aux: 0.0,
            e_load: 0.0,
            e_hvac: 0.0,
            t_batt: t_soak,
            t_soak,
            e_heat_ambient: 0.0,
            e_heat_cabin: 0.0,
            e_heat_conditioning: 0.0,
            q_cabin: 0.0,
        }
    }

    /// `E_heat_stored`, J: `C (T - T_soak)` (0 for an isothermal pack).
    pub fn heat_stored(&self, params: &Params) -> f64 {
        match params.thermal.model {
            ThermalModel::Isothermal => 0.0,
            ThermalModel::Lumped => params.thermal.c * (self.t_batt - self.t_soak),
        }
    }

    fn is_finite(&self) -> bool {
        [
            self.time,
            self.soc,
            self.v_ts,
            self.v_tl,
            self.e_ocv,
            self.e_loss_internal,
            self.e_loss_cable,
            self.e_aux,
            self.e_load,
            self.e_hvac,
            self.t_batt,
            self.e_heat_ambient,
            self.e_heat_cabin,
            self.e_heat_conditioning,
            self.q_cabin,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// The outputs of the battery FMU at one instant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outputs {
    /// `v_bus`, V: at the loads, after the cable.
    pub v_bus: f64,
    /// `v_terminal`, V: pack terminals.
    pub v_terminal: f64,
    /// `v_ocv`, V.
    pub v_ocv: f64,
    /// `soc`, 1.
    pub soc: f64,
    /// `i_batt`, A: pack current (loads + auxiliaries).
    pub i_batt: f64,
    /// `i_aux`, A: auxiliary current at the bus.
    pub i_aux: f64,
    /// `depleted`.
    pub depleted: bool,
    /// `E_ocv`, J.
    pub e_ocv: f64,
    /// `E_loss_internal`, J.
    pub e_loss_internal: f64,
    /// `E_loss_cable`, J.
    pub e_loss_cable: f64,
    /// `E_aux`, J.
    pub e_aux: f64,
    /// `E_load`, J.
    pub e_load: f64,
    /// `E_rc_stored`, J: 0.5 C v^2 of both RC pairs.
    pub e_rc_stored: f64,
    /// `i_hvac`, A: the thermal system's current at the bus.
    pub i_hvac: f64,
    /// `E_hvac`, J.
    pub e_hvac: f64,
    /// `T_batt`, K.
    pub t_batt: f64,
    /// `Q_cabin`, W.
    pub q_cabin: f64,
    /// `E_heat_ambient`, J.
    pub e_heat_ambient: f64,
    /// `E_heat_cabin`, J.
    pub e_heat_cabin: f64,
    /// `E_heat_conditioning`, J.
    pub e_heat_conditioning: f64,
    /// `E_heat_stored`, J.
    pub e_heat_stored: f64,
}

/// The solved DC bus at one instant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bus {
    /// V
    pub v_bus: f64,
    /// A
    pub i_aux: f64,
    /// The thermal system's current, A.
    pub i_hvac: f64,
    /// Pack current i_load + i_aux + i_hvac, A.
    pub i_batt: f64,
    /// V
    pub v_terminal: f64,
}

/// Solves the bus loop `v_bus = e - (i_load + p_aux / v_bus) R`, `R = R_series + R_cable`,
/// `e = OCV - v_ts - v_tl`, i.e. `v_bus^2 - (e - i_load R) v_bus + p_aux R = 0`, on its high
/// (physical) root.
fn solve_bus_at(
    pack: &Pack,
    v_ocv: f64,
    v_ts: f64,
    v_tl: f64,
    (p_base, p_hvac): (f64, f64),
    i_load: f64,
) -> Result<Bus, String> {
    // Both constant-power loads sit in the one quadratic; with p_hvac = 0 the sum is p_base
    // bitwise, and so is everything below.
    let p_aux = p_base + p_hvac;
    let r = pack.r_series + pack.r_cable;
    let e = v_ocv - v_ts - v_tl;
    let b = e - i_load * r;
    let disc = b * b - 4.0 * p_aux * r;
    // With p_aux R >= 0 the roots' sum is b and product p_aux R: b <= 0 leaves no positive root.
    if !(b > 0.0 && disc >= 0.0) {
        // Matched-load power e^2 / 4R is the most any bus current can carry out.
        let max_power = if e <= 0.0 {
            0.0
        } else if r > 0.0 {
            e * e / (4.0 * r)
        } else {
            f64::INFINITY
        };
        return Err(format!(
            "the load is beyond the deliverable power: no positive bus voltage solves \
             v_bus = {e} V - ({i_load} A + {p_aux} W / v_bus) * {r} ohm \
             (at most {max_power} W reach the bus)"
        ));
    }
    // b > 0: adding the root does not cancel.
    let v_bus = 0.5 * (b + disc.sqrt());
    if !v_bus.is_finite() {
        return Err(format!("the bus voltage overflowed (v_bus = {v_bus} V)"));
    }
    let i_batt = i_load + p_aux / v_bus;
    Ok(Bus {
        v_bus,
        i_aux: p_base / v_bus,
        i_hvac: p_hvac / v_bus,
        i_batt,
        v_terminal: e - i_batt * pack.r_series,
    })
}

/// The bus solution for `state` with the given total load current and thermal system power.
pub fn solve_bus(params: &Params, state: &State, i_load: f64, p_hvac: f64) -> Result<Bus, String> {
    let pack = params.pack_at(state.t_batt);
    solve_bus_at(
        &pack,
        params.ocv_pack_in(&pack, state.soc),
        state.v_ts,
        state.v_tl,
        (params.aux_power(state.time), p_hvac),
        i_load,
    )
}

/// The outputs for `state` and `inputs`. v_bus, v_terminal, i_batt and i_aux depend directly on
/// the inputs; the rest are functions of the state alone. Fails where the bus has no solution.
pub fn outputs(params: &Params, state: &State, inputs: &Inputs) -> Result<Outputs, String> {
    let pack = params.pack_at(state.t_batt);
    let v_ocv = params.ocv_pack_in(&pack, state.soc);
    let bus = solve_bus(params, state, inputs.i_load(), inputs.p_hvac)?;
    Ok(Outputs {
        v_bus: bus.v_bus,
        v_terminal: bus.v_terminal,
        v_ocv,
        soc: state.soc,
        i_batt: bus.i_batt,
        i_aux: bus.i_aux,
        depleted: state.depleted,
        e_ocv: state.e_ocv,
        e_loss_internal: state.e_loss_internal,
        e_loss_cable: state.e_loss_cable,
        e_aux: state.e_aux,
        e_load: state.e_load,
        e_rc_stored: pack.ts.stored_energy(state.v_ts) + pack.tl.stored_energy(state.v_tl),
        i_hvac: bus.i_hvac,
        e_hvac: state.e_hvac,
        t_batt: state.t_batt,
        q_cabin: state.q_cabin,
        e_heat_ambient: state.e_heat_ambient,
        e_heat_cabin: state.e_heat_cabin,
        e_heat_conditioning: state.e_heat_conditioning,
        e_heat_stored: state.heat_stored(params),
    })
}

/// What one internal step ended with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum StepOutcome {
    Continue,
    /// The terminal voltage crossed N_s V_min at `time` (s) and `stop_on_depletion` is set: the
    /// state stands at `time`, the runtime reports fmi2Discard / fmi2Terminated.
    Depleted {
        time: f64,
    },
    /// A numerical failure (the state is left unchanged).
    Err(String),
}

/// Advances `state` by `dt` seconds with `inputs` held, exactly for the pack current solved at
/// the start of the step (and again at `aux.t_on` if it falls inside). Never panics; on `Err`
/// the state is untouched. Once depleted with `stop_on_depletion`, it stays at the stop time.
pub fn step(params: &Params, state: &mut State, inputs: &Inputs, dt: f64) -> StepOutcome {
    if !(dt.is_finite() && dt >= 0.0) {
        return StepOutcome::Err(format!(
            "internal step dt = {dt} s: must be finite and >= 0"
        ));
    }
    if state.depleted && params.stop_on_depletion {
        return StepOutcome::Depleted { time: state.time };
    }
    let mut next = state.clone();
    let t_end = state.time + dt;
    let e_cabin_before = state.e_heat_cabin;
    let t_on = params.aux.t_on;
    // The auxiliaries switch on at t_on exactly: split the step there so that each part holds
    // the right current.
    let mut boundaries = [t_end, t_end];
    if next.time < t_on && t_on < t_end {
        boundaries[0] = t_on;
    }
    for t_stop in boundaries {
        let h = t_stop - next.time;
        if h <= 0.0 {
            continue;
        }
        match advance(params, &mut next, inputs, h) {
            Ok(None) => next.time = t_stop,
            Ok(Some(time)) => {
                next.time = time;
                next.q_cabin = mean_heat_to_cabin(&next, e_cabin_before, time - state.time);
                return commit(state, next, StepOutcome::Depleted { time });
            }
            Err(message) => return StepOutcome::Err(message),
        }
    }
    next.q_cabin = mean_heat_to_cabin(&next, e_cabin_before, dt);
    commit(state, next, StepOutcome::Continue)
}

/// The pack's heat to the cabin over a step of length `h` (0 for an empty step).
fn mean_heat_to_cabin(next: &State, e_cabin_before: f64, h: f64) -> f64 {
    if h > 0.0 {
        -(next.e_heat_cabin - e_cabin_before) / h
    } else {
        next.q_cabin
    }
}

fn commit(state: &mut State, next: State, outcome: StepOutcome) -> StepOutcome {
    if !next.is_finite() {
        return StepOutcome::Err(format!(
            "the battery state overflowed in the step from t = {} s: {next:?}",
            state.time
        ));
    }
    *state = next;
    outcome
}

/// Integrates one segment of length `h` with the current held; returns the stop time if the
/// run ends inside it. Does not update `state.time` unless it stops.
fn advance(
    params: &Params,
    state: &mut State,
    inputs: &Inputs,
    h: f64,
) -> Result<Option<f64>, String> {
    // The resistances at the segment's starting temperature, held over it (the node's time
    // constant is of the order of an hour).
    let pack = params.pack_at(state.t_batt);
    let i_load = inputs.i_load();
    let ocv_start = params.ocv_pack_in(&pack, state.soc);
    let bus = solve_bus_at(
        &pack,
        ocv_start,
        state.v_ts,
        state.v_tl,
        (params.aux_power(state.time), inputs.p_hvac),
        i_load,
    )
    .map_err(|e| format!("at t = {} s: {e}", state.time))?;
    let held = HeldCurrent::new(params, &pack, state, &bus, i_load, ocv_start);
    let decays = held.decays(h);
    if !state.depleted {
        if let Some(t_cross) = held.crossing_time(h, &decays) {
            let time = state.time + t_cross;
            state.depleted = true;
            state.t_depleted = Some(time);
            if params.stop_on_depletion {
                integrate_segment(params, &held, state, inputs, t_cross, &held.decays(t_cross));
                return Ok(Some(time));
            }
        }
    }
    integrate_segment(params, &held, state, inputs, h, &decays);
    Ok(None)
}

/// The electrical integrals of a segment, then the thermal node over it with the segment's
/// mean loss power.
fn integrate_segment(
    params: &Params,
    held: &HeldCurrent,
    state: &mut State,
    inputs: &Inputs,
    h: f64,
    decays: &StepDecays,
) {
    let loss_before = state.e_loss_internal;
    held.integrate(state, h, decays);
    if params.thermal.model == ThermalModel::Isothermal || h <= 0.0 {
        return;
    }
    let node = params.thermal.advance(
        state.t_batt,
        &NodeInputs {
            loss_power: (state.e_loss_internal - loss_before) / h,
            p_thermal: inputs.p_thermal,
            t_ambient: inputs.t_amb,
            t_cabin: inputs.t_cabin,
        },
        h,
    );
    state.t_batt = node.t;
    state.e_heat_ambient += node.e_ambient;
    state.e_heat_cabin += node.e_cabin;
    state.e_heat_conditioning += node.e_conditioning;
}

/// One exponential decay over a step, `exp(-z) - 1` for `z = h / tau`: the end value, the
/// integral and the loss of a piece all come from this one `exp_m1` (a battery step needed
/// ten of them before).
#[derive(Clone, Copy)]
struct Decay {
    z: f64,
    em1: f64,
}

impl Decay {
    fn new(z: f64) -> Decay {
        Decay {
            z,
            em1: (-z).exp_m1(),
        }
    }

    /// `(1 - exp(-z)) / z`, the mean of `exp(-s)` over `[0, z]`: exact at 0 and free of
    /// cancellation for tiny `|z|` thanks to `exp_m1`.
    fn mean(&self) -> f64 {
        if self.z == 0.0 {
            1.0
        } else {
            -self.em1 / self.z
        }
    }

    /// The same for `2 z`, from the same exponential: `1 - exp(-2z) = -em1 (2 + em1)`.
    fn mean_of_double(&self) -> f64 {
        if self.z == 0.0 {
            1.0
        } else {
            -self.em1 * (2.0 + self.em1) / (2.0 * self.z)
        }
    }
}

/// The decays of every piece of the pack over one step length.
struct StepDecays {
    ts: Decay,
    tl: Decay,
    ocv: [Decay; 2],
}

/// One RC voltage under a held current: `v(t) = v_inf + d exp(-t / tau)`, `d = v0 - v_inf`.
struct RcResponse {
    r: f64,
    tau: f64,
    v0: f64,
    v_inf: f64,
    d: f64,
}

impl RcResponse {
    fn new(pair: &RcPair, v0: f64, i: f64) -> Self {
        let v_inf = i * pair.r;
        Self {
            r: pair.r,
            tau: pair.tau(),
            v0,
            v_inf,
            d: v0 - v_inf,
        }
    }

    /// Written as v0 plus the change so that short steps do not cancel (v0 = 0, v_inf != 0).
    fn at(&self, t: f64) -> f64 {
        self.at_end(&self.decay(t))
    }

    fn decay(&self, h: f64) -> Decay {
        Decay::new(h / self.tau)
    }

    /// v at the end of the step of `decay`.
    fn at_end(&self, decay: &Decay) -> f64 {
        self.v0 + self.d * decay.em1
    }

    /// Integral of v over [0, h].
    fn integral(&self, h: f64, decay: &Decay) -> f64 {
        h * (self.v_inf + self.d * decay.mean())
    }

    /// Integral of v^2 / R over [0, h]: the resistor's loss.
    fn loss(&self, h: f64, decay: &Decay) -> f64 {
        let mean_sq = self.v_inf * self.v_inf
            + 2.0 * self.v_inf * self.d * decay.mean()
            + self.d * self.d * decay.mean_of_double();
        h * mean_sq / self.r
    }
}

/// The pack over a segment with the pack current `i` held.
struct HeldCurrent<'a> {
    params: &'a Params,
    pack: &'a Pack,
    i: f64,
    i_load: f64,
    i_aux: f64,
    i_hvac: f64,
    soc0: f64,
    /// OCV_pack at the start (the value the bus was solved with).
    ocv_start: f64,
    ts: RcResponse,
    tl: RcResponse,
    /// OCV_pack(SOC(t)) = sum of amplitude * exp(-rate t) along the linear SOC.
    ocv_terms: [(f64, f64); 2],
}

impl<'a> HeldCurrent<'a> {
    fn new(
        params: &'a Params,
        pack: &'a Pack,
        state: &State,
        bus: &Bus,
        i_load: f64,
        ocv_start: f64,
    ) -> Self {
        let i = bus.i_batt;
        let o = &params.ocv;
        let x0 = (pack.ocv_soc(state.soc) - o.x_mean) / o.x_scale;
        // x(t) = x0 - (i / (Q_ocv x_scale)) t, Q_ocv the charge available at this temperature
        let dx_dt = -i / (pack.ocv_charge * o.x_scale);
        let term = |amp: f64, k: f64| (pack.n_s * amp * (k * x0).exp(), -k * dx_dt);
        Self {
            params,
            pack,
            i,
            i_load,
            i_aux: bus.i_aux,
            i_hvac: bus.i_hvac,
            soc0: state.soc,
            ocv_start,
            ts: RcResponse::new(&pack.ts, state.v_ts, i),
            tl: RcResponse::new(&pack.tl, state.v_tl, i),
            ocv_terms: [term(o.a0, o.a1), term(o.a2, o.a3)],
        }
    }

    fn soc(&self, t: f64) -> f64 {
        self.soc0 - self.i * t / self.pack.charge
    }

    fn v_terminal(&self, t: f64) -> f64 {
        self.terminal_from(
            self.params.ocv_pack_in(self.pack, self.soc(t)),
            self.ts.at(t),
            self.tl.at(t),
        )
    }

    /// The terminal voltage from the OCV and the two RC voltages.
    fn terminal_from(&self, ocv: f64, v_ts: f64, v_tl: f64) -> f64 {
        ocv - self.i * self.pack.r_series - v_ts - v_tl
    }

    /// The decays of the pieces over a step of length h (shared by the crossing check and
    /// the integration).
    fn decays(&self, h: f64) -> StepDecays {
        let [(_, r0), (_, r1)] = self.ocv_terms;
        StepDecays {
            ts: self.ts.decay(h),
            tl: self.tl.decay(h),
            ocv: [Decay::new(r0 * h), Decay::new(r1 * h)],
        }
    }

    /// A lower bound of the terminal voltage over the step of `decays`: the sum of each
    /// piece's smaller end.
    fn v_terminal_lower_bound(&self, decays: &StepDecays) -> f64 {
        let ocv: f64 = self
            .ocv_terms
            .iter()
            .zip(&decays.ocv)
            .map(|(&(amplitude, _), decay)| amplitude.min(amplitude * (1.0 + decay.em1)))
            .sum();
        let rc_max = |rc: &RcResponse, decay: &Decay| rc.v0.max(rc.at_end(decay));
        self.terminal_from(
            ocv,
            rc_max(&self.ts, &decays.ts),
            rc_max(&self.tl, &decays.tl),
        )
    }

    /// First time in [0, h] at which the terminal voltage is below N_s V_min, located by
    /// bisection to CROSSING_TOLERANCE; 0 if it already is at the start.
    fn crossing_time(&self, h: f64, decays: &StepDecays) -> Option<f64> {
        let below = |t: f64| self.v_terminal(t) < self.pack.v_min;
        // v_terminal(0), bitwise, from the OCV already computed for the bus.
        let v_start = self.terminal_from(self.ocv_start, self.ts.v0, self.tl.v0);
        if v_start < self.pack.v_min {
            return Some(0.0);
        }
        // Far from V_min (all but the last steps of a run) a bound decides at once: every piece
        // of the terminal voltage (each OCV exponential along the linear SOC, each RC voltage)
        // is monotone in t, so each is smallest at an end of the step. The margin covers the
        // rounding between this form and `v_terminal`'s.
        let margin = 1e-9 * self.pack.v_min.abs();
        if self.v_terminal_lower_bound(decays) >= self.pack.v_min + margin {
            return None;
        }
        // Sample the step before bracketing: for a held current the terminal voltage is the sum
        // of monotone pieces, but an RC recovery against a falling OCV can make a brief dip,
        // which a check of the end point alone would miss. A few samples per time constant.
        let tau_min = self.ts.tau.min(self.tl.tau);
        let samples = ((8.0 * h / tau_min).ceil() as usize).clamp(4, 256);
        let mut lo = 0.0;
        for j in 1..=samples {
            let hi = h * j as f64 / samples as f64;
            if below(hi) {
                return Some(bisect(below, lo, hi));
            }
            lo = hi;
        }
        None
    }

    /// Adds the exact integrals over [0, h] (the step of `decays`) to the energies and moves
    /// the states to t = h.
    fn integrate(&self, state: &mut State, h: f64, decays: &StepDecays) {
        let i = self.i;
        let ocv_integral: f64 = self
            .ocv_terms
            .iter()
            .zip(&decays.ocv)
            .map(|(&(amplitude, _), decay)| amplitude * h * decay.mean())
            .sum();
        let (ts, tl) = (&decays.ts, &decays.tl);
        let v_terminal_integral = ocv_integral
            - i * self.pack.r_series * h
            - self.ts.integral(h, ts)
            - self.tl.integral(h, tl);
        let v_bus_integral = v_terminal_integral - i * self.pack.r_cable * h;

        state.e_ocv += i * ocv_integral;
        state.e_loss_internal +=
            i * i * self.pack.r_series * h + self.ts.loss(h, ts) + self.tl.loss(h, tl);
        state.e_loss_cable += i * i * self.pack.r_cable * h;
        state.e_aux += self.i_aux * v_bus_integral;
        state.e_hvac += self.i_hvac * v_bus_integral;
        state.e_load += self.i_load * v_bus_integral;
        state.soc = self.soc(h);
        state.v_ts = self.ts.at_end(ts);
        state.v_tl = self.tl.at_end(tl);
    }
}

/// Bisection of a predicate false at `lo` and true at `hi`; returns the true end, so the state
/// at the returned time is already past the crossing.
fn bisect(below: impl Fn(f64) -> bool, mut lo: f64, mut hi: f64) -> f64 {
    // 200 halvings exhaust any f64 interval; the loop normally ends on the tolerance.
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if hi - lo <= CROSSING_TOLERANCE || mid <= lo || mid >= hi {
            break;
        }
        if below(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[cfg(test)]
#[path = "bound_tests.rs"]
mod bound_tests;
