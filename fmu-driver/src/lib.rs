//! Driver.fmu: drive cycle, test procedures, speed PID and torque limiter of model.md
//! section 4 behind the Driver interface of interface.md. The physics is in [`physics`], the
//! trace files in [`trace`]; this file is the variable table and the mapping onto the runtime.

pub mod physics;
pub mod trace;

use fmi_export::{EventLog, InitContext, Model, ModelInfo, StepOutcome, Variable};
use physics::{
    Cycle, Cycles, Driver, Inputs, Outputs, Params, Procedure, SegmentKind, State, StopOn,
};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DriverFmu {
    p: Params,
    u: Inputs,
    /// Built at initialization from the parameters and the traces read from the resources.
    driver: Option<Driver>,
    s: State,
    /// The inputs the last communication step held (None before the first step): the
    /// outputs are computed with them, so a Set acts in the next step, not on a read.
    stepped: Option<Inputs>,
    /// Recomputed from the rest before every read, so not part of a serialized state.
    #[serde(skip)]
    y: Outputs,
}

const PROCEDURES: &[(&str, &str)] = &[
    (
        "wltc",
        "One WLTC (three or four phases, see extra_high), then finished",
    ),
    (
        "city",
        "The city cycle (low + medium phases) repeated until the end condition",
    ),
    (
        "consecutive",
        "WLTC followed by a city cycle, repeated until the end condition",
    ),
    (
        "stp",
        "Shortened test procedure: DS1, CSS_M, DS2, CSS_E (each DS = WLTC + city)",
    ),
    ("custom", "The speed trace of cycle_file, once or repeated"),
    (
        "udds",
        "One UDDS (EPA urban schedule, 1369 s), then finished",
    ),
    (
        "hwfet",
        "One HWFET (EPA highway schedule, 765 s), then finished",
    ),
    (
        "us06",
        "One US06 (EPA supplemental FTP schedule, 600 s), then finished",
    ),
    (
        "ftp75",
        "FTP-75: bag 1 (UDDS 0-505 s), bag 2 (505-1369 s), 10 min soak, bag 3 (0-505 s)",
    ),
    (
        "mct",
        "SAE J1634 multi-cycle test: UDDS, HWFET, UDDS, CSC_M, UDDS, HWFET, UDDS, CSC_E",
    ),
];
// Appended in the order of PROCEDURES: the items' values (1-based positions) stay.
const PROCEDURE_VALUES: [Procedure; 10] = [
    Procedure::Wltc,
    Procedure::City,
    Procedure::Consecutive,
    Procedure::Stp,
    Procedure::Custom,
    Procedure::Udds,
    Procedure::Hwfet,
    Procedure::Us06,
    Procedure::Ftp75,
    Procedure::Mct,
];

const SEGMENT_KINDS: &[(&str, &str)] = &[
    ("wltc", "WLTC (three or four phases)"),
    ("city", "WLTC low and medium phases"),
    ("custom", "The custom trace"),
    (
        "css_m",
        "Mid-test constant speed: ramp up, hold, ramp down (STP CSS_M, MCT CSC_M)",
    ),
    (
        "css_e",
        "End-of-test constant speed to the end condition (STP CSS_E, MCT CSC_E)",
    ),
    ("udds", "UDDS"),
    ("hwfet", "HWFET"),
    ("us06", "US06"),
    (
        "ftp_bag1",
        "FTP-75 bag 1: UDDS 0-505 s, cold-start transient",
    ),
    ("ftp_bag2", "FTP-75 bag 2: UDDS 505-1369 s, stabilized"),
    (
        "ftp_bag3",
        "FTP-75 bag 3: UDDS 0-505 s, hot-start transient",
    ),
    ("soak", "Standing 10 min (key-off soak)"),
    ("pause", "Standing 15 s (key-on pause)"),
];
const SEGMENT_KIND_VALUES: [SegmentKind; 13] = [
    SegmentKind::Wltc,
    SegmentKind::City,
    SegmentKind::Custom,
    SegmentKind::CssM,
    SegmentKind::CssE,
    SegmentKind::Udds,
    SegmentKind::Hwfet,
    SegmentKind::Us06,
    SegmentKind::FtpBag1,
    SegmentKind::FtpBag2,
    SegmentKind::FtpBag3,
    SegmentKind::Soak,
    SegmentKind::Pause,
];

const STOP_ON: &[(&str, &str)] = &[
    ("depletion", "The battery's end-of-discharge flag"),
    ("break_off", "The WLTP break-off criterion"),
    ("either", "Whichever comes first"),
];
const STOP_ON_VALUES: [StopOn; 3] = [StopOn::Depletion, StopOn::BreakOff, StopOn::Either];

fn index_of<T: PartialEq>(values: &[T], v: &T) -> i32 {
    values
        .iter()
        .position(|x| x == v)
        .map_or(1, |i| i as i32 + 1)
}

/// Enumeration values are 1-based and range-checked by the runtime before the setter runs.
fn item<T: Copy>(values: &[T], k: i32) -> T {
    values[(k.clamp(1, values.len() as i32) - 1) as usize]
}

type V = Variable<DriverFmu>;

macro_rules! param {
    ($name:literal, $unit:literal, $desc:literal, $field:ident) => {
        V::real($name, $unit, $desc, |m| m.p.$field).parameter(|m, v| m.p.$field = v)
    };
}

const VARIABLES: &[V] = &[
    V::real("v", "m/s", "Vehicle speed", |m| m.u.v)
        .input(|m, v| m.u.v = v)
        // Plausibility bounds: beyond them a finite input still overflows the physics.
        .min(-1e3)
        .max(1e3)
        .display("km/h"),
    V::real("soc", "1", "Battery state of charge", |m| m.u.soc)
        .input(|m, v| m.u.soc = v)
        // Plausibility bounds: beyond them a finite input still overflows the physics.
        .min(-1.0)
        .max(2.0)
        .display("%"),
    V::boolean("depleted", "Battery end-of-discharge flag", |m| {
        m.u.depleted
    })
    .input_boolean(|m, v| m.u.depleted = v),
    V::real("v_ref", "m/s", "Reference speed of the procedure", |m| {
        m.y.v_ref
    })
    .display("km/h"),
    V::real(
        "T_ref",
        "N.m",
        "Torque request to every motor drive (after the torque limiter) for the next step: computed at the end of the last step from the speed and SOC that step held",
        |m| m.y.t_ref,
    )
    .initially_depends_on(&["v", "soc", "Kd", "T_f", "T_gen_max", "soc_regen"]),
    V::real(
        "T_brake",
        "N.m",
        "Friction brake torque at the wheels (>= 0) for the next step, as T_ref",
        |m| m.y.t_brake,
    )
    .initially_depends_on(&[
        "v",
        "soc",
        "Kp",
        "Kd",
        "T_f",
        "T_gen_max",
        "soc_regen",
        "brake_gain",
    ]),
    V::real(
        "T_request",
        "N.m",
        "Saturated PID output before the torque limiter, as T_ref",
        |m| m.y.t_request,
    )
    .initially_depends_on(&["v", "Kp", "Kd", "T_f", "T_gen_max"]),
    V::real(
        "grade",
        "rad",
        "Road grade of the trace (0 for WLTC)",
        |m| m.y.grade,
    )
    .display("deg"),
    V::integer(
        "segment",
        "Index of the running segment of the procedure",
        |m| m.y.segment,
    ),
    V::boolean(
        "finished",
        "The procedure has reached its end condition",
        |m| m.y.finished,
    ),
    V::boolean(
        "break_off",
        "The break-off criterion has been met at least once",
        |m| m.y.break_off,
    ),
    V::real(
        "distance",
        "m",
        "Distance driven (integral of the speed input)",
        |m| m.y.distance,
    )
    .display("km"),
    V::real(
        "t_depleted",
        "s",
        "Time the depleted flag first arrived (-1: never)",
        |m| m.y.t_depleted,
    )
    .discrete(),
    V::real(
        "s_depleted",
        "m",
        "Distance when the depleted flag first arrived (-1: never)",
        |m| m.y.s_depleted,
    )
    .discrete()
    .display("km"),
    V::real(
        "t_break_off",
        "s",
        "Time the break-off criterion was first met (-1: never)",
        |m| m.y.t_break_off,
    )
    .discrete(),
    V::real(
        "s_break_off",
        "m",
        "Distance when the break-off criterion was first met (-1: never)",
        |m| m.y.s_break_off,
    )
    .discrete()
    .display("km"),
    V::real(
        "t_finished",
        "s",
        "Time the procedure finished (-1: not yet)",
        |m| m.y.t_finished,
    )
    .discrete(),
    V::real(
        "s_finished",
        "m",
        "Distance when the procedure finished (-1: not yet)",
        |m| m.y.s_finished,
    )
    .discrete()
    .display("km"),
    V::enumeration(
        "procedure",
        "Procedure",
        PROCEDURES,
        "Test procedure",
        |m| index_of(&PROCEDURE_VALUES, &m.p.procedure),
    )
    .parameter_integer(|m, k| m.p.procedure = item(&PROCEDURE_VALUES, k)),
    V::boolean(
        "extra_high",
        "Four-phase WLTC (true) or three phases without extra high (false)",
        |m| m.p.extra_high,
    )
    .parameter_boolean(|m, v| m.p.extra_high = v),
    param!(
        "css_speed",
        "m/s",
        "Constant speed of the CSS segments",
        css_speed
    )
    .above(0.0)
    .display("km/h"),
    param!(
        "css_m_duration",
        "s",
        "Hold time of CSS_M at css_speed (0 = automatic)",
        css_m_duration
    )
    .min(0.0),
    param!(
        "css_energy_fraction",
        "1",
        "Automatic CSS_M: energy fraction left at the start of CSS_E",
        css_energy_fraction
    )
    .min(0.0)
    .below(1.0),
    V::string(
        "cycle_file",
        "Custom trace: CSV file (time_s and speed_kmh, speed_mps or speed_mph columns)",
        |m| &m.p.cycle_file,
    )
    .parameter_string(|m, v| m.p.cycle_file = v.to_string()),
    V::boolean(
        "repeat",
        "Custom trace: repeat until the end condition (true) or run once",
        |m| m.p.repeat,
    )
    .parameter_boolean(|m, v| m.p.repeat = v),
    // The upper bounds keep the PID's products and the brake torque finite (issue 19: a
    // brake_gain of f64::MAX made T_brake infinite); no controller of a car comes near.
    param!("Kp", "N.s", "Speed PID proportional gain (N m per m/s)", kp)
        .min(0.0)
        .max(1e6),
    param!("Ki", "N", "Speed PID integral gain (N m per m)", ki)
        .min(0.0)
        .max(1e6),
    param!(
        "Kd",
        "N.s2",
        "Speed PID derivative gain (N m per m/s^2)",
        kd
    )
    .min(0.0)
    .max(1e6),
    param!("T_f", "s", "Time constant of the derivative filter", t_f).above(0.0),
    // At most what the motor drive's T_ref input accepts.
    param!("T_max", "N.m", "Drive torque limit per motor", t_max)
        .above(0.0)
        .max(1e5),
    param!(
        "T_gen_max",
        "N.m",
        "Regeneration torque limit per motor",
        t_gen_max
    )
    .above(0.0)
    .max(1e5),
    param!(
        "soc_regen",
        "1",
        "Regeneration allowed only below this state of charge",
        soc_regen
    )
    .min(0.0)
    .max(1.0),
    param!(
        "brake_gain",
        "1",
        "Wheel brake torque per N m of negative request (paths x G)",
        brake_gain
    )
    .min(0.0)
    .max(1e3),
    param!(
        "break_off.tolerance",
        "m/s",
        "Speed tolerance of the break-off criterion",
        break_off_tolerance
    )
    .above(0.0)
    .display("km/h"),
    param!(
        "break_off.duration",
        "s",
        "Time outside the tolerance that meets the break-off criterion",
        break_off_duration
    )
    .min(0.0),
    V::enumeration(
        "stop_on",
        "StopOn",
        STOP_ON,
        "End condition of procedures without an end of their own",
        |m| index_of(&STOP_ON_VALUES, &m.p.stop_on),
    )
    .parameter_integer(|m, k| m.p.stop_on = item(&STOP_ON_VALUES, k)),
    param!(
        "ramp.accel",
        "m/s2",
        "Acceleration of the ramp into a CSS",
        ramp_accel
    )
    .above(0.0),
    param!(
        "ramp.decel",
        "m/s2",
        "Deceleration of the ramp out of CSS_M",
        ramp_decel
    )
    .above(0.0),
    V::boolean(
        "stop_on_finish",
        "Return fmi2Discard with fmi2Terminated when the procedure finishes",
        |m| m.p.stop_on_finish,
    )
    .parameter_boolean(|m, v| m.p.stop_on_finish = v),
    param!("solver.max_step", "s", "Longest internal step", max_step).above(0.0),
    // Last: the value references of the others stay what they were.
    V::real(
        "a_trace_max",
        "m/s2",
        "Largest acceleration between the points of the trace the procedure plays (0 before initialization)",
        |m| m.driver.as_ref().map_or(0.0, |d| d.trace_acceleration_max()),
    )
    .calculated_parameter()
    .initially_depends_on(&["procedure"]),
    V::enumeration(
        "segment_kind",
        "SegmentKind",
        SEGMENT_KINDS,
        "Kind of the running segment (what segment plays: a cycle, a bag, a soak, ...)",
        |m| {
            m.p.segment_kind(m.s.segment)
                .map_or(1, |k| index_of(&SEGMENT_KIND_VALUES, &k))
        },
    )
    .output_discrete()
    .initially_depends_on(&["procedure"]),
    param!(
        "mct.csc_speed",
        "m/s",
        "Speed of the MCT's constant-speed cycles CSC_M and CSC_E (SAE J1634: 65 mph)",
        csc_speed
    )
    .above(0.0)
    .display("mph"),
];

const DOCUMENTATION: &str = r#"<h2>Drive cycle</h2>
<p>The WLTC class 3b speed trace of UN GTR No. 15 (Worldwide harmonized Light vehicles Test
Procedure), 1 Hz, 1801 points from 0 to 1800 s, ships in <code>resources/wltc_class3b.csv</code>
and is read through the resource location at initialization. Checksum (sum of the speeds)
83758.6 km/h; phases low 0-589 s, medium 589-1022 s, high 1022-1477 s, extra high 1477-1800 s
(3.095, 4.756, 7.162 and 8.254 km). The city cycle is low + medium.</p>
<p>The EPA dynamometer driving schedules ship in <code>resources/udds.csv</code> (UDDS, 1369 s,
7.45 mi), <code>resources/hwfet.csv</code> (HWFET, 765 s, 10.26 mi) and
<code>resources/us06.csv</code> (US06, 600 s, 8.01 mi), in mph as 40 CFR 86 and 600 tabulate
them; a procedure reads only those it plays.</p>
<h2>Procedures</h2>
<p>wltc, city (repeated), consecutive (WLTC + city, repeated), stp (DS1, CSS_M, DS2, CSS_E with
ramps; CSS_M fixed or ended automatically when the estimate says css_energy_fraction of the
energy will remain at the start of CSS_E) and custom CSV traces (header <code>time_s,speed_kmh</code>
or <code>time_s,speed_mps</code> or <code>time_s,speed_mph</code>, optional third column <code>grade_percent</code> or
<code>grade_rad</code>). A custom trace that cannot be read is refused at initialization with a
message naming the file, the line and the problem. EPA procedures: udds, hwfet and us06 (one
cycle each), ftp75 (bag 1: UDDS 0-505 s, bag 2: 505-1369 s, a 10-minute soak, bag 3: 0-505 s
again; 40 CFR 86.137) and mct (SAE J1634's multi-cycle test: UDDS, 15 s pause, HWFET, 10-minute
soak, UDDS, CSC_M at mct.csc_speed, UDDS, pause, HWFET, soak, UDDS, CSC_E to the end
condition). The output segment_kind names what the running segment plays.</p>
<h2>Controller</h2>
<pre>
e = v_ref - v
request = sat(Kp e + Ki integral(e) + Kd D),  D = derivative of e through 1 / (T_f s + 1)
request > 0                          -> T_ref = request, T_brake = 0
request < 0, soc <  soc_regen        -> T_ref = request (regeneration), T_brake = 0
request < 0, soc >= soc_regen        -> T_ref = 0, T_brake = -request brake_gain
</pre>
<p>Saturation to [-T_gen_max, T_max] with clamping anti-windup. End conditions (stop_on): the
battery's depleted flag, the break-off criterion (|v - v_ref| above break_off.tolerance for longer
than break_off.duration) or either; time and distance of each are reported. After the finish the
driver brings the car to a stop and holds it.</p>
"#;

impl DriverFmu {
    fn read_traces(&self, ctx: &InitContext) -> Result<Driver, String> {
        // Parameter messages first: they say what is wrong better than a failed file read.
        self.p.validate()?;
        let mut cycles = Cycles::default();
        for &cycle in self.p.procedure.cycles() {
            let (file, slot) = match cycle {
                Cycle::Wltc => (trace::WLTC_CLASS3B_FILE, &mut cycles.wltc),
                Cycle::Udds => (trace::UDDS_FILE, &mut cycles.udds),
                Cycle::Hwfet => (trace::HWFET_FILE, &mut cycles.hwfet),
                Cycle::Us06 => (trace::US06_FILE, &mut cycles.us06),
                Cycle::Custom => {
                    let file = &self.p.cycle_file;
                    let text = std::fs::read_to_string(file)
                        .map_err(|e| format!("cycle_file {file}: cannot read it: {e}"))?;
                    cycles.custom =
                        Some(trace::parse_trace(&text, file).map_err(|e| e.to_string())?);
                    continue;
                }
            };
            let dir = ctx.resource_dir.ok_or_else(|| {
                format!("no resource location was given: the trace resources/{file} cannot be read")
            })?;
            let path = dir.join(file);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            *slot = Some(
                trace::parse_trace(&text, &path.display().to_string())
                    .map_err(|e| e.to_string())?,
            );
        }
        Driver::new(self.p.clone(), cycles)
    }
}

impl Model for DriverFmu {
    const INFO: ModelInfo = ModelInfo {
        identifier: "Driver",
        name: "Driver",
        guid: "{2b1dae74-0e9b-4600-a96a-7bfaa66e6c9c}",
        description:
            "Driver: WLTC trace and test procedures, speed PID, torque limiter, end conditions",
        version: env!("CARGO_PKG_VERSION"),
        default_step: 0.1,
        default_stop: 1800.0,
        documentation: DOCUMENTATION,
    };

    fn variables() -> &'static [Variable<Self>] {
        VARIABLES
    }

    fn new() -> Self {
        DriverFmu {
            p: Params::default(),
            u: Inputs {
                v: 0.0,
                soc: 1.0,
                depleted: false,
            },
            driver: None,
            s: State::default(),
            stepped: None,
            y: Outputs::default(),
        }
    }

    fn initialize(&mut self, ctx: &InitContext, _log: &mut dyn EventLog) -> Result<(), String> {
        let driver = self.read_traces(ctx)?;
        self.s = driver.initial_state(ctx.start_time);
        self.driver = Some(driver);
        self.stepped = None;
        Ok(())
    }

    fn max_step(&self) -> f64 {
        self.p.max_step
    }

    fn begin_communication_step(&mut self, _t: f64, _h: f64) {
        self.stepped = Some(self.u);
        if let Some(driver) = &self.driver {
            driver.begin_communication_step(&mut self.s, &self.u);
        }
    }

    fn step(&mut self, t: f64, dt: f64, log: &mut dyn EventLog) -> StepOutcome {
        // The runtime's internal points are computed from the master's time, so starting each
        // step there keeps the trace clock from drifting by summed rounding.
        self.s.time = t;
        let Some(driver) = &self.driver else {
            return StepOutcome::Fail("the driver was not initialized".into());
        };
        let segment = self.s.segment;
        let finished = self.s.finished.is_some();
        let outcome = driver.step(&mut self.s, &self.u, dt);
        if self.s.segment != segment {
            log.event(&format!(
                "segment {} starts at t = {} s",
                self.s.segment, self.s.segment_start
            ));
        }
        if !finished {
            if let Some(mark) = self.s.finished {
                log.event(&format!(
                    "procedure finished at t = {} s after {} m",
                    mark.time, mark.distance
                ));
            }
        }
        match outcome {
            physics::StepOutcome::Continue => StepOutcome::Continue,
            physics::StepOutcome::Stop { time } => StepOutcome::Stop {
                time,
                reason: "the procedure finished and stop_on_finish is set".into(),
            },
            physics::StepOutcome::Err(msg) => StepOutcome::Fail(msg),
        }
    }

    fn update_outputs(&mut self) -> Result<(), String> {
        let driver = self
            .driver
            .as_ref()
            .ok_or("the driver was not initialized")?;
        // A sampled controller with one step of computation: the request at a communication
        // point is made of the sample its last step held, so it means the same after a Set of
        // v (a master that solves its exchange by Set/Get: OMSimulator) as after the step.
        // Before the first step (initialization) it follows the inputs as they are.
        self.y = driver.outputs(&self.s, self.stepped.as_ref().unwrap_or(&self.u));
        Ok(())
    }
}

fmi_export::export_fmu!(DriverFmu);

#[cfg(test)]
mod tests {
    #[test]
    fn committed_docs_tables_are_current() {
        fmi_export::check_committed_docs::<super::DriverFmu>(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../docs/driver.md"
        ))
        .unwrap();
    }

    #[test]
    fn committed_model_description_is_current() {
        fmi_export::check_committed_model_description::<super::DriverFmu>(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/.."
        ))
        .unwrap();
    }
}
