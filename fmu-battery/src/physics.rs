//! Physics of the battery FMU (safe Rust, no FFI): the pack of model.md section 1, a run-time
//! equivalent circuit with a series resistance and two RC pairs, plus the auxiliary loads and
//! the battery cable on the DC bus.
//!
//! One internal step holds the pack current that the bus solution gives at its start. For a
//! held current everything has a closed form: SOC is linear, each RC voltage is an exponential
//! step response, the OCV (two exponentials of a linear SOC) integrates exactly, and so do the
//! losses. The only approximation is holding the auxiliary current, which depends on the bus
//! voltage, over the step.

use serde::{Deserialize, Serialize};

/// Bracket width, s, at which the end-of-discharge bisection stops: near the resolution of a
/// time of a few thousand seconds in f64, so nothing finer would mean anything.
const CROSSING_TOLERANCE: f64 = 1e-12;

/// Per-cell equivalent-circuit parameters (interface group `cell.`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// `cell.R_series`, ohm.
    pub r_series: f64,
    /// `cell.R_ts`, ohm: short-time RC pair resistance.
    pub r_ts: f64,
    /// `cell.C_ts`, F.
    pub c_ts: f64,
    /// `cell.R_tl`, ohm: long-time RC pair resistance.
    pub r_tl: f64,
    /// `cell.C_tl`, F.
    pub c_tl: f64,
    /// `cell.capacity`, Ah: nominal capacity C_N.
    pub capacity: f64,
    /// `cell.V_nom`, V: enters the nominal pack energy only.
    pub v_nom: f64,
    /// `cell.V_min`, V: end-of-discharge voltage.
    pub v_min: f64,
}

/// Cell open-circuit voltage fit `a0 exp(a1 x) + a2 exp(a3 x)`, `x = (soc - x_mean) / x_scale`
/// (interface group `ocv.`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OcvFit {
    /// `ocv.a0`, V.
    pub a0: f64,
    /// `ocv.a1`, 1.
    pub a1: f64,
    /// `ocv.a2`, V.
    pub a2: f64,
    /// `ocv.a3`, 1.
    pub a3: f64,
    /// `ocv.x_mean`, 1.
    pub x_mean: f64,
    /// `ocv.x_scale`, 1.
    pub x_scale: f64,
}

impl OcvFit {
    /// The published centred and scaled fit (the default).
    pub fn published() -> Self {
        Self {
            a0: 3.672,
            a1: 0.06615,
            a2: -1.907e-11,
            a3: -14.22,
            x_mean: 0.4983,
            x_scale: 0.2503,
        }
    }

    /// The uncentred fit of the original's init script.
    pub fn init_script() -> Self {
        Self {
            a0: 3.278,
            a1: 0.2279,
            a2: -0.7642,
            a3: -49.0,
            x_mean: 0.0,
            x_scale: 1.0,
        }
    }

    /// Cell open-circuit voltage, V.
    pub fn eval(&self, soc: f64) -> f64 {
        let x = (soc - self.x_mean) / self.x_scale;
        self.a0 * (self.a1 * x).exp() + self.a2 * (self.a3 * x).exp()
    }
}

impl Default for OcvFit {
    fn default() -> Self {
        Self::published()
    }
}

/// Auxiliary loads on the DC bus (interface group `aux.`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aux {
    /// `aux.P_LV`, W: low-voltage loads, fed through the DC/DC converter.
    pub p_lv: f64,
    /// `aux.P_HV`, W: high-voltage loads, fed from the bus directly.
    pub p_hv: f64,
    /// `aux.eta_dcdc`, 1: DC/DC efficiency, in (0, 1].
    pub eta_dcdc: f64,
    /// `aux.t_on`, s: the auxiliaries draw nothing while time < t_on.
    pub t_on: f64,
}

/// The HV battery cable between pack and bus (interface group `cable.`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cable {
    /// `cable.length`, m: total conductor length (both poles); 0 removes the cable.
    pub length: f64,
    /// `cable.area`, m^2.
    pub area: f64,
    /// `cable.resistivity`, ohm m.
    pub resistivity: f64,
}

/// Every parameter of the battery FMU. `Default` gives the Mamba values of model.md.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// `N_s`: cells in series, >= 1.
    pub n_s: i32,
    /// `N_p`: cells in parallel, >= 1.
    pub n_p: i32,
    /// `soc_0`, 1: initial state of charge.
    pub soc_0: f64,
    pub cell: Cell,
    pub ocv: OcvFit,
    pub aux: Aux,
    pub cable: Cable,
    /// `stop_on_depletion`: stop stepping at the end-of-discharge crossing (else only flag it).
    pub stop_on_depletion: bool,
    /// `solver.max_step`, s. The update is exact for a held current and the loads are held by
    /// the runtime anyway; only the auxiliary current (P / v_bus) is frozen over a step, and the
    /// bus moves by well under 1 % in a second, so 1 s costs nothing in accuracy.
    pub max_step: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            n_s: 42,
            n_p: 48,
            soc_0: 1.0,
            cell: Cell {
                r_series: 0.019,
                r_ts: 0.012,
                c_ts: 700.0,
                r_tl: 0.012,
                c_tl: 4500.0,
                capacity: 2.9,
                v_nom: 3.6,
                v_min: 2.5,
            },
            ocv: OcvFit::published(),
            aux: Aux {
                p_lv: 100.0,
                p_hv: 0.0,
                eta_dcdc: 0.92,
                t_on: 0.0,
            },
            cable: Cable {
                length: 8.0,
                area: 95e-6,
                resistivity: 1.68e-8,
            },
            stop_on_depletion: true,
            max_step: 1.0,
        }
    }
}

/// One RC pair at pack level.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RcPair {
    /// ohm
    pub r: f64,
    /// F
    pub c: f64,
}

impl RcPair {
    /// Time constant, s (the same for cell and pack).
    pub fn tau(&self) -> f64 {
        self.r * self.c
    }

    /// Energy stored in the capacitor at voltage `v`, J.
    pub fn stored_energy(&self, v: f64) -> f64 {
        0.5 * self.c * v * v
    }
}

/// Pack-level equivalents derived from [`Params`] (identical cells).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pack {
    /// N_s as a real, the OCV multiplier.
    pub n_s: f64,
    /// (N_s/N_p) R_series, ohm.
    pub r_series: f64,
    /// Short-time pair: R (N_s/N_p), C (N_p/N_s).
    pub ts: RcPair,
    /// Long-time pair.
    pub tl: RcPair,
    /// Q = N_p C_N 3600, C.
    pub charge: f64,
    /// N_s V_min, V.
    pub v_min: f64,
    /// rho L / A, ohm.
    pub r_cable: f64,
    /// N_s N_p C_N V_nom 3600, J.
    pub e_nom: f64,
}

impl Params {
    pub fn pack(&self) -> Pack {
        let n_s = f64::from(self.n_s);
        let n_p = f64::from(self.n_p);
        let ratio = n_s / n_p;
        let c = &self.cell;
        Pack {
            n_s,
            r_series: ratio * c.r_series,
            ts: RcPair {
                r: ratio * c.r_ts,
                c: c.c_ts / ratio,
            },
            tl: RcPair {
                r: ratio * c.r_tl,
                c: c.c_tl / ratio,
            },
            charge: n_p * c.capacity * 3600.0,
            v_min: n_s * c.v_min,
            r_cable: self.r_cable(),
            e_nom: n_s * n_p * c.capacity * c.v_nom * 3600.0,
        }
    }

    /// Cell open-circuit voltage at `soc`, V.
    pub fn ocv_cell(&self, soc: f64) -> f64 {
        self.ocv.eval(soc)
    }

    /// Pack open-circuit voltage at `soc`, V.
    pub fn ocv_pack(&self, soc: f64) -> f64 {
        f64::from(self.n_s) * self.ocv.eval(soc)
    }

    /// End-of-discharge pack voltage N_s V_min, V.
    pub fn v_min_pack(&self) -> f64 {
        f64::from(self.n_s) * self.cell.v_min
    }

    /// `E_nom`, J: nominal pack energy, the denominator of every energy share.
    pub fn e_nom(&self) -> f64 {
        self.pack().e_nom
    }

    /// Battery cable resistance, ohm.
    pub fn r_cable(&self) -> f64 {
        self.cable.resistivity * self.cable.length / self.cable.area
    }

    /// Power the auxiliaries draw from the bus at `time`, W (DC/DC loss included).
    pub fn aux_power(&self, time: f64) -> f64 {
        if time < self.aux.t_on {
            0.0
        } else {
            self.aux.p_lv / self.aux.eta_dcdc + self.aux.p_hv
        }
    }

    /// The rules that relate several parameters; the message names the parameters, the
    /// values and the rule. Each parameter's own range is declared once, in the variable
    /// table (lib.rs), and the runtime checks it at every set, at initialization and on a
    /// restored FMU state, before this runs; only `ocv.x_scale != 0`, which no range can
    /// say, is checked here for one parameter.
    pub fn validate(&self) -> Result<(), String> {
        let c = &self.cell;
        require("ocv.x_scale", self.ocv.x_scale, |v| v != 0.0, "!= 0")?;
        if c.v_min >= c.v_nom {
            return Err(format!(
                "cell.V_min = {} is out of range: must be below cell.V_nom = {} V",
                c.v_min, c.v_nom
            ));
        }
        let ocv_0 = self.ocv_cell(self.soc_0);
        if !(ocv_0.is_finite() && ocv_0 > 0.0) {
            return Err(format!(
                "the OCV fit (ocv.a0..ocv.a3, ocv.x_mean, ocv.x_scale) gives {ocv_0} V at \
                 soc_0 = {}: the cell open-circuit voltage must be finite and > 0 V there",
                self.soc_0
            ));
        }
        // Extreme but individually valid values can still overflow or underflow once combined.
        let p = self.pack();
        let derived = [
            (
                "cable.resistivity * cable.length / cable.area (ohm)",
                p.r_cable,
                true,
            ),
            ("(N_s/N_p) * cell.R_series (ohm)", p.r_series, true),
            ("cell.R_ts * cell.C_ts (s)", p.ts.tau(), false),
            ("cell.R_tl * cell.C_tl (s)", p.tl.tau(), false),
            ("pack capacitance (N_p/N_s) * cell.C_ts (F)", p.ts.c, false),
            ("pack capacitance (N_p/N_s) * cell.C_tl (F)", p.tl.c, false),
            (
                "pack charge N_p * cell.capacity * 3600 (C)",
                p.charge,
                false,
            ),
            (
                "E_nom = N_s N_p cell.capacity cell.V_nom 3600 (J)",
                p.e_nom,
                false,
            ),
        ];
        for (name, value, zero_allowed) in derived {
            if !(value.is_finite() && (value > 0.0 || (zero_allowed && value == 0.0))) {
                let range = if zero_allowed {
                    "finite and >= 0"
                } else {
                    "finite and > 0"
                };
                return Err(format!("{name} = {value} is out of range: must be {range}"));
            }
        }
        Ok(())
    }
}

fn require(name: &str, value: f64, ok: impl Fn(f64) -> bool, range: &str) -> Result<(), String> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else if value.is_finite() {
        Err(format!("{name} = {value} is out of range: must be {range}"))
    } else {
        Err(format!(
            "{name} = {value} is out of range: must be finite and {range}"
        ))
    }
}

/// The load currents at the DC bus (held over a communication step).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Inputs {
    /// `i_load_1`, A (> 0 while driving, < 0 when regenerating).
    pub i_load_1: f64,
    /// `i_load_2`, A.
    pub i_load_2: f64,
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
}

impl State {
    /// The state at `start_time`: relaxed RC pairs, SOC = soc_0, nothing integrated yet.
    pub fn initial(params: &Params, start_time: f64) -> Self {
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
}

/// The solved DC bus at one instant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bus {
    /// V
    pub v_bus: f64,
    /// A
    pub i_aux: f64,
    /// Pack current i_load + i_aux, A.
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
    p_aux: f64,
    i_load: f64,
) -> Result<Bus, String> {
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
    let i_aux = p_aux / v_bus;
    let i_batt = i_load + i_aux;
    Ok(Bus {
        v_bus,
        i_aux,
        i_batt,
        v_terminal: e - i_batt * pack.r_series,
    })
}

/// The bus solution for `state` with the given total load current.
pub fn solve_bus(params: &Params, state: &State, i_load: f64) -> Result<Bus, String> {
    solve_bus_at(
        &params.pack(),
        params.ocv_pack(state.soc),
        state.v_ts,
        state.v_tl,
        params.aux_power(state.time),
        i_load,
    )
}

/// The outputs for `state` and `inputs`. v_bus, v_terminal, i_batt and i_aux depend directly on
/// the inputs; the rest are functions of the state alone. Fails where the bus has no solution.
pub fn outputs(params: &Params, state: &State, inputs: &Inputs) -> Result<Outputs, String> {
    let pack = params.pack();
    let v_ocv = params.ocv_pack(state.soc);
    let bus = solve_bus(params, state, inputs.i_load())?;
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
    let pack = params.pack();
    let mut next = state.clone();
    let t_end = state.time + dt;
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
        match advance(params, &pack, &mut next, inputs, h) {
            Ok(None) => next.time = t_stop,
            Ok(Some(time)) => {
                next.time = time;
                return commit(state, next, StepOutcome::Depleted { time });
            }
            Err(message) => return StepOutcome::Err(message),
        }
    }
    commit(state, next, StepOutcome::Continue)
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
    pack: &Pack,
    state: &mut State,
    inputs: &Inputs,
    h: f64,
) -> Result<Option<f64>, String> {
    let i_load = inputs.i_load();
    let ocv_start = params.ocv_pack(state.soc);
    let bus = solve_bus_at(
        pack,
        ocv_start,
        state.v_ts,
        state.v_tl,
        params.aux_power(state.time),
        i_load,
    )
    .map_err(|e| format!("at t = {} s: {e}", state.time))?;
    let held = HeldCurrent::new(
        params, pack, state, bus.i_batt, i_load, bus.i_aux, ocv_start,
    );
    let decays = held.decays(h);
    if !state.depleted {
        if let Some(t_cross) = held.crossing_time(h, &decays) {
            let time = state.time + t_cross;
            state.depleted = true;
            state.t_depleted = Some(time);
            if params.stop_on_depletion {
                held.integrate(state, t_cross, &held.decays(t_cross));
                return Ok(Some(time));
            }
        }
    }
    held.integrate(state, h, &decays);
    Ok(None)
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
        i: f64,
        i_load: f64,
        i_aux: f64,
        ocv_start: f64,
    ) -> Self {
        let o = &params.ocv;
        let x0 = (state.soc - o.x_mean) / o.x_scale;
        // x(t) = x0 - (i / (Q x_scale)) t
        let dx_dt = -i / (pack.charge * o.x_scale);
        let term = |amp: f64, k: f64| (pack.n_s * amp * (k * x0).exp(), -k * dx_dt);
        Self {
            params,
            pack,
            i,
            i_load,
            i_aux,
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
            self.params.ocv_pack(self.soc(t)),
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
mod bound_tests {
    use super::*;

    /// The bound that lets a step skip the V_min search is never above the terminal voltage
    /// anywhere in the step (a fine grid of 2001 points), over charge and discharge currents,
    /// relaxed and charged RC pairs (recovery against a falling OCV makes the dips), SOCs
    /// across the fit and steps from 1 ms to 100 s; and far from V_min it is close (within
    /// 1 %), so that it does decide.
    #[test]
    fn terminal_voltage_lower_bound_holds() {
        let params = Params::default();
        let pack = params.pack();
        let mut tight = 0;
        for (k, &i) in [-300.0, -20.0, 0.0, 5.0, 120.0, 400.0].iter().enumerate() {
            for &soc in &[0.02, 0.2, 0.5, 0.9, 1.0] {
                for &(v_ts, v_tl) in &[(0.0, 0.0), (3.0, 6.0), (-2.0, 4.0), (5.0, -5.0)] {
                    for &h in &[1e-3, 0.1, 2.0, 100.0] {
                        let state = State {
                            soc,
                            v_ts,
                            v_tl,
                            ..State::initial(&params, 0.0)
                        };
                        let held = HeldCurrent::new(
                            &params,
                            &pack,
                            &state,
                            i,
                            i,
                            0.0,
                            params.ocv_pack(state.soc),
                        );
                        let bound = held.v_terminal_lower_bound(&held.decays(h));
                        let min = (0..=2000)
                            .map(|j| held.v_terminal(h * j as f64 / 2000.0))
                            .fold(f64::INFINITY, f64::min);
                        assert!(
                            bound <= min + 1e-12 * min.abs(),
                            "case {k}: i {i} soc {soc} rc ({v_ts}, {v_tl}) h {h}: bound {bound} > min {min}"
                        );
                        if h <= 2.0 && (min - bound) <= 0.01 * min.abs() {
                            tight += 1;
                        }
                    }
                }
            }
        }
        assert!(
            tight >= 300,
            "the bound was close in only {tight} of 360 short steps"
        );
    }
}
