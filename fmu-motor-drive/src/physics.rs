//! Physics of the motor-drive FMU (safe Rust, no FFI): model.md section 2.
//!
//! MTPA current references (i_d* = 0, i_q* = T*/(1.5 N psi_f), T* = T_ref clamped to
//! +-T_max), a PI per dq axis, the voltage limit (Seed or Svpwm) with optional
//! conditional-integration anti-windup, an average-value inverter (conduction and
//! switching losses), motor cables, and the non-salient PMSM in the amplitude-invariant
//! dq frame. Inputs are held over a step.
//!
//! Numerics: the closed current loop is ~1 us fast, the steps are milliseconds to
//! seconds, so nothing is integrated explicitly. Two exact propagators:
//! - Closed form (`modal`; the Seed limit with kp, ki > 0 and the constant switching loss,
//!   i.e. the default drive): every Seed mode is linear; its solution, its guards and its
//!   energy integrals are finite sums of exponentials from the eigenvalues (quadratic
//!   formula Inside, a cubic on the clamp). A bound on each guard over the modes proves a
//!   step free of switches (normally at once for the whole step) or isolates the first
//!   switch, located by Newton's method to a few ulps; no excursion is missed, however
//!   short. Steady state and energies are exact to rounding (~1e-13); one internal step per
//!   communication step suffices, whatever its length.
//! - General (everything else, and any segment the closed form leaves undecided), in
//!   pieces of at most GENERAL_STEP: every mode that is linear (Inside, and all Seed
//!   modes) with the matrix exponential of the augmented 5x5 system, energies exactly with
//!   the same doubling (see `expm`; int |i| for the scaled switching loss by Boole's rule
//!   on the graded grid, ~1e-9 relative). Mode switches (clamp engages or releases,
//!   anti-windup freeze changes, sliding on the limit, the idle inverter stops modulating)
//!   are found on a graded sample grid of the exact solution (quarter points of every
//!   octave from ~1e-9 s to the piece) and located with Brent's method; an excursion that
//!   begins and ends between two samples is not seen (its effect is bounded by its
//!   duration, sub-microsecond in practice). The saturated Svpwm modes (nonlinear) use
//!   Radau IIA (order 5, L-stable) with step-doubling error control: local error <= 1e-8
//!   relative on the states and the power integrals. See `drive` for the modes.

use serde::{Deserialize, Serialize};

use crate::drive::{Drive, Mode, N_LINEAR_MODES};
use crate::expm::{expm, Segment};
use crate::modal::{self, CoreEig, Found, Guard, InsideEig, Scratch};
use crate::params::{Inputs, Outputs, Params, State, VoltageLimit};
use crate::radau;
use crate::types::{M5, N_POWERS, V4, V5};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum StepOutcome {
    Continue,
    /// Numerical failure; the state is left unchanged.
    Err(String),
}

/// Work that depends only on (params, inputs), kept between steps; a pure function of
/// those, so it is never part of State and serialises as empty (rebuilt on demand). Holds
/// no result: a step gives bitwise the same result with a fresh cache.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepCache {
    /// The parameters last validated (validation runs only when they change).
    #[serde(skip)]
    validated: Option<Params>,
    /// Inputs (bit patterns) the modal data below belong to.
    #[serde(skip)]
    modal_key: Option<[u64; 3]>,
    #[serde(skip)]
    inside: Option<InsideEig>,
    /// The clamp core's eigen-structure, computed on first use for these inputs.
    #[serde(skip)]
    core: Option<Option<CoreEig>>,
    #[serde(skip)]
    scratch: Scratch,
    /// General propagator: the (inputs, dt) of the full-step segments below.
    #[serde(skip)]
    general_key: Option<([u64; 3], u64)>,
    #[serde(skip)]
    valid: [bool; N_LINEAR_MODES],
    #[serde(skip)]
    linear: [Option<Box<Segment>>; N_LINEAR_MODES],
    #[serde(skip)]
    segment: Option<Box<Segment>>,
}

/// Mode switches allowed in one step before it is declared a numerical failure (a
/// realistic step has at most a handful; this only stops a pathological chatter).
const MAX_EVENTS_PER_STEP: usize = 200;
/// Longest piece the general propagator integrates at once: its last octave's guard
/// samples are then 1.25 ms apart, below the clamped current's L/R = 1.6 ms and far
/// below the slow loop's (kp+R)/ki = 80 ms, so clamp crossings cannot hide between them.
const GENERAL_STEP: f64 = 0.01;
const MAX_RADAU_STEPS: usize = 200_000;
const RADAU_RTOL: f64 = 1e-8;

impl Params {
    /// Outputs at a state for the given inputs (direct feedthrough from the inputs:
    /// v_d, v_q, P_dc, i_dc from T_ref and v_dc; T_shaft from w_rotor).
    /// Without bus voltage the inverter is disabled: no voltage applied, no power drawn.
    pub fn outputs(&self, state: &State, inputs: &Inputs) -> Outputs {
        let x = V4::new(state.i_d, state.i_q, state.z_d, state.z_q);
        let d = Drive::new(self, inputs, &x);
        let enabled = inputs.v_dc > 0.0;
        let v = if enabled {
            d.applied_voltage(&x)
        } else {
            [0.0; 2]
        };
        let i2 = state.i_d * state.i_d + state.i_q * state.i_q;
        let p_ac = 1.5 * (v[0] * state.i_d + v[1] * state.i_q);
        let p_cond = if enabled { 1.5 * self.r_on * i2 } else { 0.0 };
        let p_sw = if enabled && d.modulating(&x) {
            match d.sw_per_amp {
                Some(k) => k * i2.sqrt(),
                None => d.p_sw,
            }
        } else {
            0.0
        };
        let p_dc = p_ac + p_cond + p_sw;
        let t_em = d.k_t * state.i_q;
        Outputs {
            t_shaft: t_em - self.b_m * inputs.w_rotor,
            t_em,
            i_dc: if enabled { p_dc / inputs.v_dc } else { 0.0 },
            p_dc,
            p_ac,
            p_cond,
            p_sw,
            i_d: state.i_d,
            i_q: state.i_q,
            v_d: v[0],
            v_q: v[1],
            e_dc: state.e_dc,
            e_shaft: state.e_shaft,
            e_loss_copper: state.e_loss_copper,
            e_loss_friction: state.e_loss_friction,
            e_loss_conduction: state.e_loss_conduction,
            e_loss_switching: state.e_loss_switching,
            e_loss_cable: state.e_loss_cable,
            e_magnetic: state.magnetic_energy(self),
        }
    }

    /// Advance `state` by `dt` with inputs held (no persistent cache: validates the
    /// parameters and rebuilds the propagators each call; prefer `step_cached` in a loop).
    pub fn step(&self, state: &mut State, inputs: &Inputs, dt: f64) -> StepOutcome {
        let mut cache = StepCache::default();
        self.step_cached(&mut cache, state, inputs, dt)
    }

    /// Advance `state` by `dt` with inputs held, reusing `cache` (parameter validation,
    /// eigen-structures, propagators) while params and inputs stay the same. The result
    /// does not depend on the cache.
    pub fn step_cached(
        &self,
        cache: &mut StepCache,
        state: &mut State,
        inputs: &Inputs,
        dt: f64,
    ) -> StepOutcome {
        match self.try_step(cache, state, inputs, dt) {
            Ok(()) => StepOutcome::Continue,
            Err(msg) => StepOutcome::Err(msg),
        }
    }

    fn try_step(
        &self,
        cache: &mut StepCache,
        state: &mut State,
        inputs: &Inputs,
        dt: f64,
    ) -> Result<(), String> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(format!(
                "motor drive: step size {dt} s is not a finite value >= 0"
            ));
        }
        if !(inputs.t_ref.is_finite() && inputs.w_rotor.is_finite() && inputs.v_dc.is_finite()) {
            return Err("motor drive: non-finite input".to_string());
        }
        if dt == 0.0 {
            return Ok(());
        }
        if inputs.v_dc <= 0.0 {
            self.disabled_step(state, inputs.w_rotor, dt);
            return Ok(());
        }
        cache.check_params(self)?;
        let mut x = V4::new(state.i_d, state.i_q, state.z_d, state.z_q);
        let mut acc = Energies::default();
        // The modal path integrates as far as it can decide (normally the whole step);
        // the general propagator takes whatever is left, in pieces of GENERAL_STEP.
        let done = if self.modal_applies() {
            self.modal_step(cache, &mut x, &mut acc, inputs, dt, state.time)?
        } else {
            0.0
        };
        if done < dt {
            let rest = dt - done;
            let n = (rest / GENERAL_STEP).ceil().max(1.0);
            let h = rest / n;
            for k in 0..n as usize {
                let time = state.time + done + h * k as f64;
                self.general_step(cache, &mut x, &mut acc, inputs, h, time)?;
            }
        }
        if !(x.iter().all(|v| v.is_finite()) && acc.is_finite()) {
            return Err("motor drive: state became non-finite".to_string());
        }
        state.i_d = x[0];
        state.i_q = x[1];
        state.z_d = x[2];
        state.z_q = x[3];
        acc.add_to(state);
        state.time += dt;
        Ok(())
    }

    /// A step without bus voltage (`v_dc <= 0`): the inverter is disabled (all switches
    /// off), so it applies no voltage and draws no current, and the controller is held reset.
    /// The stator currents the step starts with die out within L/R (about 1.6 ms, far
    /// below any step) through the windings, the cables and the switches' freewheeling
    /// path; their stored energy 0.75 L |i|^2 is dissipated there in proportion to
    /// R_s : R_cable : R_on, as in a decaying series R-L circuit (back-EMF is taken as
    /// blocked: the drive does not brake the rotor as a short-circuited machine would).
    /// From then on T_em = 0, and only the viscous friction acts on the shaft: it is
    /// mechanical and does not need the bus, so T_shaft = -B_m w and the friction loss is
    /// paid out of the shaft energy. The balance E_dc = E_shaft + losses + E_magnetic
    /// still closes: E_dc does not move.
    fn disabled_step(&self, state: &mut State, w: f64, dt: f64) {
        let magnetic = state.magnetic_energy(self);
        if magnetic > 0.0 {
            let r_cable = self.cable_resistance_phase();
            let r_total = self.r_s + r_cable + self.r_on;
            state.e_loss_copper += magnetic * (self.r_s / r_total);
            state.e_loss_cable += magnetic * (r_cable / r_total);
            state.e_loss_conduction += magnetic * (self.r_on / r_total);
        }
        state.i_d = 0.0;
        state.i_q = 0.0;
        state.z_d = 0.0;
        state.z_q = 0.0;
        let friction = self.b_m * w * w * dt;
        state.e_loss_friction += friction;
        state.e_shaft -= friction;
        state.time += dt;
    }

    /// Whether the closed-form path covers these parameters: the Seed limit (all its modes
    /// are linear), a proper PI (kp, ki > 0: the loop has an equilibrium and no double
    /// roots at zero), and the constant switching loss (int |i| has no closed form).
    fn modal_applies(&self) -> bool {
        #[cfg(test)]
        if test_stats::FORCE_GENERAL.with(|f| f.get()) {
            return false;
        }
        self.voltage_limit == VoltageLimit::Seed
            && self.kp > 0.0
            && self.ki > 0.0
            && !(self.sw_v_rated > 0.0 && self.sw_i_rated > 0.0)
    }

    /// Integrate from the start of the step in closed form, segment by segment, until the
    /// step ends or a segment cannot be decided. Returns the time reached.
    fn modal_step(
        &self,
        cache: &mut StepCache,
        x: &mut V4,
        acc: &mut Energies,
        inputs: &Inputs,
        dt: f64,
        time: f64,
    ) -> Result<f64, String> {
        let d = Drive::new(self, inputs, x);
        cache.rekey_modal(&d, inputs);
        let mut modulating = d.modulating(x);
        let mut t = 0.0;
        let mut events = 0;
        loop {
            let remaining = dt - t;
            let mode = d.classify(x);
            let traj = match mode {
                Mode::Inside => match &cache.inside {
                    Some(e) => e.traj(&d, x),
                    None => return Ok(t),
                },
                _ => {
                    let core = cache.core.get_or_insert_with(|| CoreEig::new(&d));
                    match core {
                        Some(e) => e.traj(&d, mode, x),
                        None => return Ok(t),
                    }
                }
            };
            let (lin, n_lin) = modal::mode_guards(&d, mode);
            let guards = &mut cache.scratch.guards;
            guards.clear();
            for (f, f0) in lin.iter().take(n_lin) {
                guards.push(Guard::linear(&traj, *f, *f0));
            }
            // The idle inverter's threshold, located at |i| = I_threshold exactly, or at the
            // tolerance while the segment starts within it (just after a toggle; see
            // Guards::offset). In that case the segment also ends where the current leaves
            // the band, so that the next crossing is exact again.
            let mut threshold = None;
            let mut band_exit = None;
            if let Some(g) = d.threshold_guard(modulating, x) {
                let thr = d.i_threshold;
                let offset = if g <= d.eps_i { d.eps_i } else { 0.0 };
                let out = thr + 2.0 * d.eps_i;
                let inn = thr - 2.0 * d.eps_i;
                if !modulating {
                    threshold = Some(guards.len());
                    guards.push(Guard::current_squared(&traj, -1.0, (thr + offset).powi(2)));
                    if offset > 0.0 && inn > 0.0 {
                        band_exit = Some(guards.len());
                        guards.push(Guard::current_squared(&traj, 1.0, inn * inn));
                    }
                } else if thr - offset > 0.0 {
                    threshold = Some(guards.len());
                    guards.push(Guard::current_squared(&traj, 1.0, (thr - offset).powi(2)));
                    if offset > 0.0 {
                        band_exit = Some(guards.len());
                        guards.push(Guard::current_squared(&traj, -1.0, out * out));
                    }
                }
            }
            let p_end = modal::point(&traj.lam, traj.n, remaining);
            let found = modal::search(&traj.lam, traj.n, &p_end, &mut cache.scratch);
            let (tau, event) = match found {
                Found::Undecided => return Ok(t),
                Found::Clear => (remaining, None),
                Found::Event(tau, i) => {
                    let kind = if Some(i) == threshold {
                        Some(Event::Modulation)
                    } else if Some(i) == band_exit {
                        None
                    } else {
                        Some(Event::ModeSwitch)
                    };
                    (tau.min(remaining), Some(kind))
                }
            };
            #[cfg(test)]
            test_stats::record_segment(mode);
            let p = if tau == remaining {
                p_end
            } else {
                modal::point(&traj.lam, traj.n, tau)
            };
            let (i2, vi, iq) = traj.integrals(&p);
            acc.add(&d, modulating, tau, [i2, vi, iq, 0.0]);
            *x = traj.state(&p);
            let Some(event) = event else {
                return Ok(dt);
            };
            if event == Some(Event::Modulation) {
                modulating = !modulating;
            }
            t += tau;
            events += 1;
            #[cfg(test)]
            if event.is_some() {
                test_stats::record_event(mode);
            }
            if events > MAX_EVENTS_PER_STEP {
                return Err(format!(
                    "motor drive: more than {MAX_EVENTS_PER_STEP} mode switches in one step at t = {} s",
                    time + t
                ));
            }
            if t >= dt {
                return Ok(dt);
            }
        }
    }

    /// The general propagator over one piece of at most GENERAL_STEP: matrix exponentials
    /// of the augmented 5x5 system with guards sampled on their graded grid (linear
    /// modes), Radau IIA (saturated Svpwm modes).
    fn general_step(
        &self,
        cache: &mut StepCache,
        x: &mut V4,
        acc: &mut Energies,
        inputs: &Inputs,
        dt: f64,
        time: f64,
    ) -> Result<(), String> {
        cache.rekey_general(inputs, dt);
        let d = Drive::new(self, inputs, x);
        let mut t = 0.0;
        let mut events = 0;
        let mut modulating = d.modulating(x);
        loop {
            let remaining = dt - t;
            let mode = d.classify(x);
            #[cfg(test)]
            test_stats::record_segment(mode);
            let guards = Guards {
                d: &d,
                mode,
                modulating,
            };
            let (elapsed, event) = if d.is_linear(mode) {
                let idx = Drive::linear_index(mode);
                let (m, q_vi) = d.linear_system(mode);
                let seg = if t == 0.0 {
                    cache.full_step_segment(idx, &m, &q_vi, dt)?
                } else {
                    cache.scratch_segment(&m, &q_vi, remaining)?
                };
                match scan_linear(&guards, seg, &m, x)? {
                    None => {
                        apply_linear(&d, modulating, seg, x, acc);
                        (remaining, None)
                    }
                    Some((tau, offset)) => {
                        let seg = cache.scratch_segment(&m, &q_vi, tau)?;
                        apply_linear(&d, modulating, seg, x, acc);
                        (tau, Some(guards.kind(x, offset)))
                    }
                }
            } else {
                radau_segment(&guards, x, acc, remaining)?
            };
            let Some(event) = event else { break };
            if event == Event::Modulation {
                modulating = !modulating;
            }
            t += elapsed;
            events += 1;
            #[cfg(test)]
            test_stats::record_event(mode);
            if events > MAX_EVENTS_PER_STEP {
                return Err(format!(
                    "motor drive: more than {MAX_EVENTS_PER_STEP} mode switches in one step at t = {} s",
                    time + t
                ));
            }
            if t >= dt {
                break;
            }
        }
        Ok(())
    }
}

fn input_bits(inputs: &Inputs) -> [u64; 3] {
    [
        inputs.t_ref.to_bits(),
        inputs.w_rotor.to_bits(),
        inputs.v_dc.to_bits(),
    ]
}

impl StepCache {
    pub fn new() -> Self {
        Self::default()
    }

    /// Validate the parameters when they differ from the ones validated last (once per
    /// simulation in practice; the FMU also validates at initialization).
    fn check_params(&mut self, params: &Params) -> Result<(), String> {
        if self.validated.as_ref() != Some(params) {
            params.validate()?;
            self.validated = Some(params.clone());
            self.modal_key = None;
            self.general_key = None;
        }
        Ok(())
    }

    fn rekey_modal(&mut self, d: &Drive, inputs: &Inputs) {
        let key = input_bits(inputs);
        if self.modal_key != Some(key) {
            self.modal_key = Some(key);
            self.inside = InsideEig::new(d);
            self.core = None;
        }
    }

    fn rekey_general(&mut self, inputs: &Inputs, dt: f64) {
        let key = (input_bits(inputs), dt.to_bits());
        if self.general_key != Some(key) {
            self.general_key = Some(key);
            self.valid = [false; N_LINEAR_MODES];
        }
    }

    fn full_step_segment(
        &mut self,
        idx: usize,
        m: &M5,
        q_vi: &M5,
        dt: f64,
    ) -> Result<&Segment, String> {
        let slot = self
            .linear
            .get_mut(idx)
            .ok_or_else(|| "motor drive: mode index out of range".to_string())?;
        let seg = slot.get_or_insert_with(|| Box::new(Segment::empty()));
        let valid = self.valid.get_mut(idx).map(|v| std::mem::replace(v, true));
        if valid != Some(true) {
            if let Err(e) = seg.build(m, &q_i2(), q_vi, dt) {
                if let Some(v) = self.valid.get_mut(idx) {
                    *v = false;
                }
                return Err(e);
            }
        }
        Ok(seg)
    }

    fn scratch_segment(&mut self, m: &M5, q_vi: &M5, duration: f64) -> Result<&Segment, String> {
        let seg = self
            .segment
            .get_or_insert_with(|| Box::new(Segment::empty()));
        seg.build(m, &q_i2(), q_vi, duration)?;
        Ok(seg)
    }
}

#[cfg(test)]
pub(crate) mod test_stats {
    use crate::drive::Mode;
    use std::cell::{Cell, RefCell};
    thread_local! {
        /// Integrate every step with the general propagator (to compare the two).
        pub static FORCE_GENERAL: Cell<bool> = const { Cell::new(false) };
        /// Modes that ended in an event, in order (test diagnostics only).
        pub static EVENTS: RefCell<Vec<Mode>> = const { RefCell::new(Vec::new()) };
        /// Mode of every segment integrated, in order.
        pub static SEGMENTS: RefCell<Vec<Mode>> = const { RefCell::new(Vec::new()) };
    }
    pub fn record_event(mode: Mode) {
        EVENTS.with(|e| e.borrow_mut().push(mode));
    }
    pub fn record_segment(mode: Mode) {
        SEGMENTS.with(|e| e.borrow_mut().push(mode));
    }
    /// (modes that ended in an event, modes of all segments) since the last call.
    pub fn take() -> (Vec<Mode>, Vec<Mode>) {
        (
            EVENTS.with(|e| std::mem::take(&mut *e.borrow_mut())),
            SEGMENTS.with(|e| std::mem::take(&mut *e.borrow_mut())),
        )
    }
}

fn q_i2() -> M5 {
    let mut q = M5::zeros();
    q[(0, 0)] = 1.0;
    q[(1, 1)] = 1.0;
    q
}

/// Energy increments of one step, added to the state only if the step succeeds.
#[derive(Clone, Debug, Default)]
struct Energies {
    dc: f64,
    shaft: f64,
    copper: f64,
    friction: f64,
    conduction: f64,
    switching: f64,
    cable: f64,
}

impl Energies {
    /// Add one segment of length tau given int |i|^2, int v.i, int i_q, int |i|.
    fn add(&mut self, d: &Drive, modulating: bool, tau: f64, q: [f64; N_POWERS]) {
        let [i2, vi, iq, iabs] = q;
        let conduction = 1.5 * d.r_on * i2;
        let switching = if modulating {
            match d.sw_per_amp {
                Some(k) => k * iabs,
                None => d.p_sw * tau,
            }
        } else {
            0.0
        };
        self.copper += 1.5 * d.r_s * i2;
        self.cable += 1.5 * d.r_cable * i2;
        self.conduction += conduction;
        self.switching += switching;
        self.friction += d.b_m * d.w_m * d.w_m * tau;
        self.shaft += d.w_m * (d.k_t * iq - d.b_m * d.w_m * tau);
        self.dc += 1.5 * vi + conduction + switching;
    }

    fn is_finite(&self) -> bool {
        [
            self.dc,
            self.shaft,
            self.copper,
            self.friction,
            self.conduction,
            self.switching,
            self.cable,
        ]
        .iter()
        .all(|v| v.is_finite())
    }

    fn add_to(&self, s: &mut State) {
        s.e_dc += self.dc;
        s.e_shaft += self.shaft;
        s.e_loss_copper += self.copper;
        s.e_loss_friction += self.friction;
        s.e_loss_conduction += self.conduction;
        s.e_loss_switching += self.switching;
        s.e_loss_cable += self.cable;
    }
}

fn augmented(x: &V4) -> V5 {
    V5::new(x[0], x[1], x[2], x[3], 1.0)
}

fn state_of(y: &V5) -> V4 {
    V4::new(y[0], y[1], y[2], y[3])
}

fn apply_linear(d: &Drive, modulating: bool, seg: &Segment, x: &mut V4, acc: &mut Energies) {
    let y0 = augmented(x);
    let (i2, vi, iq) = seg.integrals(&y0);
    let iabs = if modulating && d.sw_per_amp.is_some() {
        seg.current_amplitude_integral(&y0)
    } else {
        0.0
    };
    acc.add(d, modulating, seg.duration, [i2, vi, iq, iabs]);
    *x = state_of(&(seg.phi * y0));
}

/// What ended a segment early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Event {
    /// A guard of the voltage-limit mode failed: classify again.
    ModeSwitch,
    /// The idle inverter's current crossed the threshold: toggle `modulating`.
    Modulation,
}

/// The guards of one segment (mode guards with tolerance, the modulation guard exact).
struct Guards<'a> {
    d: &'a Drive,
    mode: Mode,
    modulating: bool,
}

impl Guards<'_> {
    fn violated(&self, x: &V4) -> bool {
        self.d.mode_margin(self.mode, x) < 0.0
            || self
                .d
                .threshold_guard(self.modulating, x)
                .is_some_and(|g| g < -self.d.eps_i)
    }

    /// Offset of the modulation guard in `locator`: zero (exact crossing, P_sw jumps
    /// there) when the bracket starts clear of the threshold; the tolerance when it
    /// starts within it (just after a toggle), so that a grazing current cannot toggle
    /// again without moving.
    fn offset(&self, x_a: &V4) -> f64 {
        match self.d.threshold_guard(self.modulating, x_a) {
            Some(g) if g <= self.d.eps_i => self.d.eps_i,
            _ => 0.0,
        }
    }

    /// >= 0 at the bracket start, < 0 where `violated`: the function whose root is located.
    fn locator(&self, x: &V4, offset: f64) -> f64 {
        let m = self.d.mode_margin(self.mode, x);
        match self.d.threshold_guard(self.modulating, x) {
            Some(g) => m.min(g + offset),
            None => m,
        }
    }

    fn kind(&self, x: &V4, offset: f64) -> Event {
        match self.d.threshold_guard(self.modulating, x) {
            Some(g) if g + offset <= self.d.mode_margin(self.mode, x) => Event::Modulation,
            _ => Event::ModeSwitch,
        }
    }
}

/// First instant in (0, duration] where a guard fails, if any: sampled on the segment's
/// geometric grid, then located by Brent's method on the exact solution.
fn scan_linear(
    guards: &Guards,
    seg: &Segment,
    m: &M5,
    x: &V4,
) -> Result<Option<(f64, f64)>, String> {
    let y0 = augmented(x);
    let mut t_a = 0.0;
    let mut y_a = y0;
    for j in 0..seg.n_samples {
        let y = seg.sample_phi[j] * y0;
        let t_b = seg.sample_t[j];
        if guards.violated(&state_of(&y)) {
            let offset = guards.offset(&state_of(&y_a));
            let f_a = guards.locator(&state_of(&y_a), offset);
            let f_b = guards.locator(&state_of(&y), offset);
            let locator = |tau: f64| -> Result<f64, String> {
                let yt = expm(m, tau - t_a)? * y_a;
                Ok(guards.locator(&state_of(&yt), offset))
            };
            let tau = brent(locator, t_a, t_b, f_a.max(0.0), f_b)?;
            return Ok(Some((tau, offset)));
        }
        t_a = t_b;
        y_a = y;
    }
    Ok(None)
}

/// Root of f in [a, b] with f(a) >= 0 > f(b) (Brent's method), to a few ulps of b.
fn brent<F>(mut f: F, a: f64, b: f64, fa: f64, fb: f64) -> Result<f64, String>
where
    F: FnMut(f64) -> Result<f64, String>,
{
    let (mut a, mut b, mut fa, mut fb) = (a, b, fa, fb);
    if fa == 0.0 {
        return Ok(a);
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 1e-300;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return Ok(b);
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b)?;
    }
    Ok(b)
}

/// Typical magnitudes of the state for the nonlinear solver.
fn typical(d: &Drive, duration: f64) -> V4 {
    let z_scale = if d.ki > 0.0 {
        d.v_lim.max(1.0) / d.ki
    } else {
        d.i_scale * duration
    };
    V4::new(d.i_scale, d.i_scale, z_scale, z_scale)
}

/// Integrate a nonlinear (saturated Svpwm) mode over at most `duration`, stopping at the
/// first guard failure. Returns (elapsed, event).
fn radau_segment(
    guards: &Guards,
    x: &mut V4,
    acc: &mut Energies,
    duration: f64,
) -> Result<(f64, Option<Event>), String> {
    let (d, mode, modulating) = (guards.d, guards.mode, guards.modulating);
    let typ = typical(d, duration);
    let f = |y: &V4| d.rhs(mode, y);
    let p = |y: &V4| d.powers(mode, y);
    // Scales of the power integrals per second: |i|^2, v.i, i_q, |i|.
    let q_rate = [
        d.i_scale * d.i_scale,
        d.i_scale * d.v_lim.max(1.0),
        d.i_scale,
        d.i_scale,
    ];
    let mut t = 0.0;
    // Initial step from the local rate of change (small in a transient, large at rest).
    let f0 = f(x);
    let mut rate: f64 = 0.0;
    for k in 0..4 {
        rate = rate.max(f0[k].abs() / typ[k]);
    }
    let mut h = if rate > 0.0 {
        (0.01 / rate).min(duration)
    } else {
        duration
    };
    let h_min = duration * 1e-14;
    for _ in 0..MAX_RADAU_STEPS {
        let x0 = *x;
        let last = h >= duration - t;
        if last {
            h = duration - t;
        }
        let full = radau::step(&f, &p, &x0, h, &typ);
        let first = radau::step(&f, &p, &x0, 0.5 * h, &typ);
        let second = first
            .as_ref()
            .and_then(|s| radau::step(&f, &p, &s.y, 0.5 * h, &typ));
        let (full, first, second) = match (full, first, second) {
            (Some(a), Some(b), Some(c)) => (a, b, c),
            _ => {
                h *= 0.25;
                if h < h_min {
                    return Err(format!(
                        "motor drive: Newton iteration fails in the saturated mode at h = {h} s"
                    ));
                }
                continue;
            }
        };
        // Step-doubling estimate of the halves' error; divisor 2^3 - 1 assumes only the
        // stage order 3 (Radau IIA's order under stiffness), i.e. it is conservative.
        let mut err: f64 = 0.0;
        for k in 0..4 {
            let sc = RADAU_RTOL * (x0[k].abs().max(second.y[k].abs()) + typ[k]);
            err = err.max((second.y[k] - full.y[k]).abs() / sc);
        }
        for (j, rate) in q_rate.iter().enumerate() {
            let halves = first.quad[j] + second.quad[j];
            let sc = RADAU_RTOL * (halves.abs() + rate * h);
            err = err.max((halves - full.quad[j]).abs() / sc);
        }
        err /= 7.0;
        if !err.is_finite() || err > 1.0 {
            let factor = if err.is_finite() {
                (0.9 * err.powf(-0.25)).max(0.1)
            } else {
                0.1
            };
            h *= factor;
            if h < h_min {
                return Err(format!(
                    "motor drive: step size underflow in the saturated mode (h = {h} s)"
                ));
            }
            continue;
        }
        // Guard check on the stage values and ends of both halves.
        let mut candidates = [0.0; 6];
        let mut n_cand = 0;
        for (half, start) in [(&first, 0.0), (&second, 0.5 * h)] {
            for (j, stage) in half.stages.iter().enumerate() {
                if guards.violated(stage) {
                    if let Some(c) = candidates.get_mut(n_cand) {
                        *c = start + radau::C[j] * 0.5 * h;
                        n_cand += 1;
                    }
                }
            }
        }
        if n_cand > 0 {
            let single = |tau: f64| -> Result<radau::RadauStep, String> {
                radau::step(&f, &p, &x0, tau, &typ).ok_or_else(|| {
                    "motor drive: Newton iteration fails while locating a mode switch".to_string()
                })
            };
            let mut t_a = 0.0;
            let mut y_a = x0;
            let mut located = None;
            for &tc in candidates.iter().take(n_cand).chain(std::iter::once(&h)) {
                if tc <= t_a {
                    continue;
                }
                let y_c = single(tc)?.y;
                if guards.violated(&y_c) {
                    let offset = guards.offset(&y_a);
                    let f_a = guards.locator(&y_a, offset).max(0.0);
                    let f_c = guards.locator(&y_c, offset);
                    let locator = |s: f64| Ok(guards.locator(&single(s)?.y, offset));
                    located = Some((brent(locator, t_a, tc, f_a, f_c)?, offset));
                    break;
                }
                t_a = tc;
                y_a = y_c;
            }
            if let Some((tau, offset)) = located {
                let s = single(tau)?;
                acc.add(d, modulating, tau, s.quad);
                *x = s.y;
                if matches!(mode, Mode::Sliding { .. }) {
                    d.project_sliding(x);
                }
                return Ok((t + tau, Some(guards.kind(x, offset))));
            }
        }
        let mut quad = [0.0; N_POWERS];
        for (j, q) in quad.iter_mut().enumerate() {
            *q = first.quad[j] + second.quad[j];
        }
        acc.add(d, modulating, h, quad);
        *x = second.y;
        if matches!(mode, Mode::Sliding { .. }) {
            d.project_sliding(x);
        }
        if last {
            return Ok((duration, None));
        }
        t += h;
        h *= if err > 0.0 {
            (0.9 * err.powf(-0.25)).clamp(0.2, 4.0)
        } else {
            4.0
        };
    }
    Err(format!(
        "motor drive: more than {MAX_RADAU_STEPS} internal steps in the saturated mode"
    ))
}
