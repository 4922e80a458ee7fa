//! The procedures as schedules of segments: which segment follows which, how long each
//! lasts and what reference speed it plays. The WLTP procedures (UN GTR No. 15) drive the
//! WLTC; the EPA ones drive the EPA dynamometer schedules (40 CFR 86 Appendix I, 40 CFR
//! 600 Appendix I) as 40 CFR 86.137 (FTP-75) and 40 CFR 600.116 with SAE J1634 (the
//! multi-cycle range test) arrange them.

use super::{bounded, Driver, Params, Reference, SocMark, State, SNAP, STANDSTILL};
use crate::trace::{
    Trace, FTP_BAG1_END_S, HWFET_END_S, UDDS_END_S, US06_END_S, WLTC_EXTRA_HIGH_END_S,
    WLTC_HIGH_END_S, WLTC_MEDIUM_END_S,
};
use serde::{Deserialize, Serialize};

/// The FTP-75's soak between the stabilized phase and the hot start (40 CFR 86.137: 10
/// minutes, 9 to 11 allowed), and J1634's key-off soak after each HWFET of the MCT (40 CFR
/// 600.116-12(a)(2)(ii): 10 minutes), s.
pub const SOAK_S: f64 = 600.0;
/// J1634's key-on pause between a UDDS and the HWFET that follows it in the MCT (40 CFR
/// 600.116-12(a)(2)(i)), s.
pub const KEY_ON_PAUSE_S: f64 = 15.0;

/// Interface `procedure`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Procedure {
    /// One WLTC (four phases, or three without `extra_high`), then finished.
    Wltc,
    /// The city cycle (low + medium, 0..1022 s) repeated until the end condition.
    City,
    /// WLTC followed by a city cycle, repeated.
    Consecutive,
    /// Shortened test procedure: DS1, CSS_M, DS2, CSS_E; each DS = one WLTC + one city.
    Stp,
    /// The custom trace of `cycle_file`, once (then finished) or repeated (`repeat`).
    Custom,
    /// One UDDS (the EPA city schedule, 1369 s), then finished.
    Udds,
    /// One HWFET (the EPA highway schedule, 765 s), then finished.
    Hwfet,
    /// One US06 (the supplemental FTP's aggressive schedule, 600 s), then finished.
    Us06,
    /// FTP-75: bag 1 (UDDS 0-505 s, cold start), bag 2 (505-1369 s, stabilized), the
    /// 10-minute soak, bag 3 (UDDS 0-505 s again, hot start), then finished.
    Ftp75,
    /// SAE J1634's multi-cycle range test: UDDS, pause, HWFET, soak, UDDS, CSC_M, UDDS,
    /// pause, HWFET, soak, UDDS, CSC_E (to the end condition).
    Mct,
}

/// The kind of one segment of a procedure's schedule (also the output `segment_kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SegmentKind {
    /// The WLTC trace from 0 to 1800 s (`extra_high`) or to 1477 s.
    Wltc,
    /// The WLTC trace from 0 to 1022 s.
    City,
    /// The custom trace, first to last point.
    Custom,
    /// Ramp up at `ramp.accel` to the constant speed, hold, ramp down at `ramp.decel` to 0
    /// (STP's CSS_M at `css_speed`, the MCT's CSC_M at `mct.csc_speed`).
    CssM,
    /// Ramp up at `ramp.accel` to the constant speed, hold until the end condition (CSS_E,
    /// CSC_E).
    CssE,
    /// The UDDS, 0 to 1369 s.
    Udds,
    /// The HWFET, 0 to 765 s.
    Hwfet,
    /// The US06, 0 to 600 s.
    Us06,
    /// FTP-75 bag 1: the UDDS from 0 to 505 s (cold-start transient phase).
    FtpBag1,
    /// FTP-75 bag 2: the UDDS from 505 to 1369 s (stabilized phase).
    FtpBag2,
    /// FTP-75 bag 3: the UDDS from 0 to 505 s again (hot-start transient phase).
    FtpBag3,
    /// Standing for [`SOAK_S`] (key-off soak).
    Soak,
    /// Standing for [`KEY_ON_PAUSE_S`] (key-on pause).
    Pause,
}

/// The speed traces a driver plays (SI, as [`Trace`] holds them).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Cycle {
    Wltc,
    Udds,
    Hwfet,
    Us06,
    Custom,
}

/// The traces of one driver: the shipped ones its procedure plays and the custom trace.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Cycles {
    pub wltc: Option<Trace>,
    pub udds: Option<Trace>,
    pub hwfet: Option<Trace>,
    pub us06: Option<Trace>,
    pub custom: Option<Trace>,
}

impl Cycles {
    /// The WLTC and, optionally, a custom trace (what the WLTP procedures play).
    pub fn wltp(wltc: Trace, custom: Option<Trace>) -> Cycles {
        Cycles {
            wltc: Some(wltc),
            custom,
            ..Cycles::default()
        }
    }

    pub fn get(&self, cycle: Cycle) -> Option<&Trace> {
        match cycle {
            Cycle::Wltc => self.wltc.as_ref(),
            Cycle::Udds => self.udds.as_ref(),
            Cycle::Hwfet => self.hwfet.as_ref(),
            Cycle::Us06 => self.us06.as_ref(),
            Cycle::Custom => self.custom.as_ref(),
        }
    }
}

use SegmentKind as K;

const STP: [SegmentKind; 6] = [K::Wltc, K::City, K::CssM, K::Wltc, K::City, K::CssE];
const FTP75: [SegmentKind; 4] = [K::FtpBag1, K::FtpBag2, K::Soak, K::FtpBag3];
/// 40 CFR 600.116-12(a)(2): the pauses and soaks between the cycles; the optional soaks of
/// up to 30 minutes around the constant-speed cycles are left out ("start the next test
/// segment immediately").
const MCT: [SegmentKind; 12] = [
    K::Udds,
    K::Pause,
    K::Hwfet,
    K::Soak,
    K::Udds,
    K::CssM,
    K::Udds,
    K::Pause,
    K::Hwfet,
    K::Soak,
    K::Udds,
    K::CssE,
];

impl Procedure {
    /// The shipped traces the procedure plays (the custom trace is `cycle_file`'s).
    pub fn cycles(self) -> &'static [Cycle] {
        match self {
            Procedure::Wltc | Procedure::City | Procedure::Consecutive | Procedure::Stp => {
                &[Cycle::Wltc]
            }
            Procedure::Custom => &[Cycle::Custom],
            Procedure::Udds | Procedure::Ftp75 => &[Cycle::Udds],
            Procedure::Hwfet => &[Cycle::Hwfet],
            Procedure::Us06 => &[Cycle::Us06],
            Procedure::Mct => &[Cycle::Udds, Cycle::Hwfet],
        }
    }

    /// Whether the procedure has a mid-test constant-speed segment whose length is decided
    /// from the SOC the dynamic segments before it used (STP's DS1, the MCT's first UDDS,
    /// HWFET and UDDS).
    pub fn has_css_m(self) -> bool {
        matches!(self, Procedure::Stp | Procedure::Mct)
    }
}

impl SegmentKind {
    /// The part of a trace the segment plays: (trace, start, length), s; `None` for the
    /// constant-speed and standing segments.
    fn on_trace(self, p: &Params, custom_length: f64) -> Option<(Cycle, f64, f64)> {
        Some(match self {
            K::Wltc => (Cycle::Wltc, 0.0, p.wltc_end()),
            K::City => (Cycle::Wltc, 0.0, WLTC_MEDIUM_END_S),
            K::Custom => (Cycle::Custom, 0.0, custom_length),
            K::Udds => (Cycle::Udds, 0.0, UDDS_END_S),
            K::Hwfet => (Cycle::Hwfet, 0.0, HWFET_END_S),
            K::Us06 => (Cycle::Us06, 0.0, US06_END_S),
            K::FtpBag1 | K::FtpBag3 => (Cycle::Udds, 0.0, FTP_BAG1_END_S),
            K::FtpBag2 => (Cycle::Udds, FTP_BAG1_END_S, UDDS_END_S - FTP_BAG1_END_S),
            K::CssM | K::CssE | K::Soak | K::Pause => return None,
        })
    }

    /// Length of a standing segment, s.
    fn standing(self) -> Option<f64> {
        match self {
            K::Soak => Some(SOAK_S),
            K::Pause => Some(KEY_ON_PAUSE_S),
            _ => None,
        }
    }
}

impl Params {
    /// The kind of segment `index` of the schedule; `None` past the end of a procedure
    /// that ends by itself. STP: 0 DS1 WLTC, 1 DS1 city, 2 CSS_M, 3 DS2 WLTC, 4 DS2 city,
    /// 5 CSS_E. Repeated procedures count on (consecutive: even WLTC, odd city).
    pub fn segment_kind(&self, index: i32) -> Option<SegmentKind> {
        if index < 0 {
            return None;
        }
        let at = |list: &[SegmentKind]| list.get(usize::try_from(index).ok()?).copied();
        match self.procedure {
            Procedure::Wltc => (index == 0).then_some(K::Wltc),
            Procedure::City => Some(K::City),
            Procedure::Consecutive => Some(if index % 2 == 0 { K::Wltc } else { K::City }),
            Procedure::Stp => at(&STP),
            Procedure::Custom => (self.repeat || index == 0).then_some(K::Custom),
            Procedure::Udds => (index == 0).then_some(K::Udds),
            Procedure::Hwfet => (index == 0).then_some(K::Hwfet),
            Procedure::Us06 => (index == 0).then_some(K::Us06),
            Procedure::Ftp75 => at(&FTP75),
            Procedure::Mct => at(&MCT),
        }
    }

    pub(super) fn wltc_end(&self) -> f64 {
        if self.extra_high {
            WLTC_EXTRA_HIGH_END_S
        } else {
            WLTC_HIGH_END_S
        }
    }

    /// The speed of the constant-speed segments: `mct.csc_speed` in the MCT (J1634's 65
    /// mph), `css_speed` in the STP.
    pub(super) fn constant_speed(&self) -> f64 {
        if self.procedure == Procedure::Mct {
            self.csc_speed
        } else {
            self.css_speed
        }
    }

    pub(super) fn ramp_up_time(&self) -> f64 {
        self.constant_speed() / self.ramp_accel
    }

    pub(super) fn ramp_down_time(&self) -> f64 {
        self.constant_speed() / self.ramp_decel
    }
}

impl Driver {
    /// The largest acceleration of the traces the procedure plays, m/s^2 (for the master's
    /// check that the step can resolve it).
    pub fn trace_acceleration_max(&self) -> f64 {
        self.params
            .procedure
            .cycles()
            .iter()
            .filter_map(|&c| self.cycles.get(c))
            .map(Trace::max_acceleration)
            .fold(0.0, f64::max)
    }

    /// The trace lengths the procedure needs, checked against the traces given.
    pub(super) fn check_cycles(params: &Params, cycles: &Cycles) -> Result<(), String> {
        for &cycle in params.procedure.cycles() {
            let (file, needed) = match cycle {
                Cycle::Wltc if params.procedure == Procedure::City => {
                    (crate::trace::WLTC_CLASS3B_FILE, WLTC_MEDIUM_END_S)
                }
                Cycle::Wltc => (crate::trace::WLTC_CLASS3B_FILE, params.wltc_end()),
                Cycle::Udds => (crate::trace::UDDS_FILE, UDDS_END_S),
                Cycle::Hwfet => (crate::trace::HWFET_FILE, HWFET_END_S),
                Cycle::Us06 => (crate::trace::US06_FILE, US06_END_S),
                Cycle::Custom => {
                    if cycles.custom.is_none() {
                        return Err(format!(
                            "cycle_file = \"{}\": procedure = custom needs its trace",
                            params.cycle_file
                        ));
                    }
                    continue;
                }
            };
            let Some(trace) = cycles.get(cycle) else {
                return Err(format!("{file}: the procedure needs this trace"));
            };
            if trace.duration() < needed {
                return Err(format!(
                    "{file}: the trace lasts {} s, the procedure needs {needed} s",
                    trace.duration()
                ));
            }
        }
        Ok(())
    }

    /// Starts every segment whose predecessor has ended by `state.time` (several when
    /// segments are very short). Returns false when the event budget is exhausted.
    pub(super) fn advance_segments(
        &self,
        state: &mut State,
        inputs: &super::Inputs,
        budget: &mut usize,
    ) -> bool {
        while state.finished.is_none() {
            let Some(length) = self.segment_length(state) else {
                return true;
            };
            if state.time - state.segment_start < length - SNAP {
                return true;
            }
            *budget = match budget.checked_sub(1) {
                Some(b) => b,
                None => return false,
            };
            let end = state.segment_start + length;
            let next = state.segment.saturating_add(1);
            match self.params.segment_kind(next) {
                None => {
                    state.finished = Some(super::Mark {
                        time: end,
                        distance: state.distance,
                    });
                    self.finish_controller(state, inputs.v);
                }
                Some(kind) => {
                    state.segment = next;
                    state.segment_start = end;
                    state.css_hold_ref = None;
                    state.css_hold_end = None;
                    if kind == SegmentKind::CssM {
                        state.ds1_soc_end = Some(inputs.soc);
                        if self.params.css_m_duration > 0.0 {
                            state.css_hold_end =
                                Some(self.params.ramp_up_time() + self.params.css_m_duration);
                        }
                    }
                }
            }
        }
        true
    }

    /// Length of the running segment, s; `None` while unknown or unbounded.
    fn segment_length(&self, state: &State) -> Option<f64> {
        let p = &self.params;
        let kind = p.segment_kind(state.segment)?;
        if let Some((cycle, _, length)) = kind.on_trace(p, self.custom_length()) {
            return self.cycles.get(cycle).map(|_| length);
        }
        match kind {
            SegmentKind::CssM => state.css_hold_end.map(|h| h + p.ramp_down_time()),
            SegmentKind::CssE => None,
            other => other.standing(),
        }
    }

    fn custom_length(&self) -> f64 {
        self.cycles.custom.as_ref().map_or(0.0, Trace::duration)
    }

    /// The reference speed at `state.time` and how long it stays linear.
    pub(super) fn reference(&self, state: &State) -> Reference {
        let p = &self.params;
        if state.finished.is_some() {
            return STANDSTILL;
        }
        let Some(kind) = p.segment_kind(state.segment) else {
            return STANDSTILL;
        };
        // A new segment may start up to SNAP after the located end: never look before it.
        let elapsed = (state.time - state.segment_start).max(0.0);
        if let Some((cycle, start, length)) = kind.on_trace(p, self.custom_length()) {
            let Some(trace) = self.cycles.get(cycle) else {
                return STANDSTILL;
            };
            let s = trace.sample(start + elapsed, SNAP);
            return Reference {
                speed: s.speed,
                slope: s.slope,
                grade: s.grade,
                to_breakpoint: s.to_breakpoint.min(length - elapsed),
            };
        }
        if let Some(length) = kind.standing() {
            return Reference {
                to_breakpoint: length - elapsed,
                ..STANDSTILL
            };
        }
        let speed = p.constant_speed();
        let ramp_up = p.ramp_up_time();
        if elapsed < ramp_up - SNAP {
            return Reference {
                speed: bounded(p.ramp_accel * elapsed, 0.0, speed),
                slope: p.ramp_accel,
                grade: 0.0,
                to_breakpoint: ramp_up - elapsed,
            };
        }
        match state.css_hold_end {
            Some(hold_end) if elapsed >= hold_end - SNAP => {
                let down = elapsed - hold_end;
                Reference {
                    speed: bounded(speed - p.ramp_decel * down, 0.0, speed),
                    slope: -p.ramp_decel,
                    grade: 0.0,
                    to_breakpoint: p.ramp_down_time() - down,
                }
            }
            hold_end => Reference {
                speed,
                slope: 0.0,
                grade: 0.0,
                to_breakpoint: hold_end.map_or(f64::INFINITY, |h| h - elapsed),
            },
        }
    }

    /// The automatic end of the CSS_M hold (see [`Driver::step`]).
    pub(super) fn decide_css_m_end(&self, state: &mut State, soc: f64) {
        let p = &self.params;
        let in_auto_hold = state.finished.is_none()
            && p.segment_kind(state.segment) == Some(SegmentKind::CssM)
            && state.css_hold_end.is_none()
            && state.time - state.segment_start >= p.ramp_up_time() - SNAP;
        if !in_auto_hold {
            return;
        }
        let start = *state.css_hold_ref.get_or_insert(SocMark {
            soc,
            distance: state.distance,
        });
        let ds1_drop = match (state.ds1_soc_start, state.ds1_soc_end) {
            (Some(a), Some(b)) => a - b,
            _ => 0.0,
        };
        let held = state.distance - start.distance;
        let soc_per_metre = if held > 0.0 {
            ((start.soc - soc) / held).max(0.0)
        } else {
            0.0
        };
        let ramp_down_distance = 0.5 * p.constant_speed() * p.ramp_down_time();
        let left_at_css_e = soc - (ds1_drop + soc_per_metre * ramp_down_distance);
        if left_at_css_e <= p.css_energy_fraction {
            let elapsed = state.time - state.segment_start;
            state.css_hold_end = Some(elapsed.max(p.ramp_up_time()));
        }
    }
}
