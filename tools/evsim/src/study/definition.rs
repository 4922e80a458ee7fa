//! [`DEFINITION`]: the study's trace columns, energy groups, supply and summary fields; [`RUN`]:
//! the variables the run reads beside them; and why a run can end ([`StopReason`]).

use serde::Serialize;

/// One `instance.variable` of an energy sum.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Term {
    pub variable: &'static str,
    /// +1 or -1.
    pub sign: i8,
    /// false: read as 0 when the instance lacks the variable (a vendor FMU's diagnostics).
    pub required: bool,
}

/// Whether the report draws a group as a loss.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GroupKind {
    Loss,
    Other,
}

/// An energy group of summary.json's `energy_kwh` (model.md section 5).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct EnergyGroup {
    pub key: &'static str,
    pub label: &'static str,
    pub kind: GroupKind,
    /// Counted against the OCV energy in the balance residual.
    pub in_balance: bool,
    pub terms: &'static [Term],
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct TraceColumn {
    pub name: &'static str,
    pub unit: &'static str,
    /// None: the row's own simulated time.
    pub variable: Option<&'static str>,
    pub description: &'static str,
}

/// A name and what it means (procedures, stop reasons).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Named {
    pub name: &'static str,
    pub description: &'static str,
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct SummaryField {
    pub name: &'static str,
    pub unit: &'static str,
    pub description: &'static str,
}

/// The battery's energies the balance is taken against.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Supply {
    pub nominal: &'static str,
    pub ocv: &'static str,
    /// The wall energy that would put back what the cells delivered (a battery without it,
    /// such as a vendor's, leaves the wall figures null).
    pub wall: &'static str,
}

/// The whole study definition (serialized as `evsim-study/1`).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Definition {
    pub format: &'static str,
    pub default_step_s: f64,
    pub trace_rate_hz: u32,
    pub procedures: &'static [Named],
    pub stop_reasons: &'static [Named],
    pub finished_variable: &'static str,
    pub supply: Supply,
    pub trace_columns: &'static [TraceColumn],
    pub energy_groups: &'static [EnergyGroup],
    pub stored_terms: &'static [Term],
    pub summary_fields: &'static [SummaryField],
}

/// The default communication step, chosen from the convergence study in the README.
pub const DEFAULT_STEP: f64 = 0.1;

const fn term(variable: &'static str) -> Term {
    Term {
        variable,
        sign: 1,
        required: true,
    }
}

/// A term a vendor FMU may lack (the motors' diagnostics, the stored energies).
const fn optional(variable: &'static str) -> Term {
    Term {
        variable,
        sign: 1,
        required: false,
    }
}

/// A part of another group, outside the balance.
const fn part(key: &'static str, label: &'static str, terms: &'static [Term]) -> EnergyGroup {
    EnergyGroup {
        key,
        label,
        kind: GroupKind::Other,
        in_balance: false,
        terms,
    }
}

const fn group(
    key: &'static str,
    label: &'static str,
    kind: GroupKind,
    terms: &'static [Term],
) -> EnergyGroup {
    EnergyGroup {
        key,
        label,
        kind,
        in_balance: true,
        terms,
    }
}

const fn column(
    name: &'static str,
    unit: &'static str,
    variable: &'static str,
    description: &'static str,
) -> TraceColumn {
    TraceColumn {
        name,
        unit,
        variable: Some(variable),
        description,
    }
}

const fn field(name: &'static str, unit: &'static str, description: &'static str) -> SummaryField {
    SummaryField {
        name,
        unit,
        description,
    }
}

use GroupKind::{Loss, Other};

pub static DEFINITION: Definition = Definition {
    format: "evsim-study/1",
    default_step_s: DEFAULT_STEP,
    trace_rate_hz: 1,
    procedures: &[
        Named {
            name: "wltc",
            description: "One WLTC (three or four phases, see driver.extra_high), then finished",
        },
        Named {
            name: "city",
            description: "The city cycle (low + medium phases) repeated until the end condition",
        },
        Named {
            name: "consecutive",
            description: "WLTC followed by a city cycle, repeated until the end condition",
        },
        Named {
            name: "stp",
            description: "Shortened test procedure: DS1, CSS_M, DS2, CSS_E (each DS = WLTC + city)",
        },
        Named {
            name: "custom",
            description: "The speed trace of driver.cycle_file, once or repeated",
        },
        Named {
            name: "udds",
            description: "One UDDS (EPA urban schedule, 1369 s), then finished",
        },
        Named {
            name: "hwfet",
            description: "One HWFET (EPA highway schedule, 765 s), then finished",
        },
        Named {
            name: "us06",
            description: "One US06 (EPA supplemental FTP schedule, 600 s), then finished",
        },
        Named {
            name: "ftp75",
            description: "FTP-75: bag 1 (UDDS 0-505 s), bag 2 (505-1369 s), 10 min soak, bag 3",
        },
        Named {
            name: "mct",
            description: "SAE J1634 multi-cycle test: UDDS, HWFET, UDDS, CSC_M, UDDS, HWFET, UDDS, CSC_E to the end condition",
        },
    ],
    stop_reasons: &[
        Named {
            name: "depleted",
            description: StopReason::Depleted.description(),
        },
        Named {
            name: "break_off",
            description: StopReason::BreakOff.description(),
        },
        Named {
            name: "end_of_procedure",
            description: StopReason::EndOfProcedure.description(),
        },
        Named {
            name: "max_time",
            description: StopReason::MaxTime.description(),
        },
    ],
    finished_variable: "driver.finished",
    supply: Supply {
        nominal: "battery.E_nom",
        ocv: "battery.E_ocv",
        wall: "battery.E_wall",
    },
    trace_columns: &[
        TraceColumn {
            name: "time",
            unit: "s",
            variable: None,
            description: "simulated time",
        },
        column("v", "m/s", "vehicle.v", "vehicle speed"),
        column(
            "v_ref",
            "m/s",
            "driver.v_ref",
            "reference speed of the procedure",
        ),
        column("s", "m", "vehicle.s", "distance driven"),
        column("soc", "1", "battery.soc", "state of charge"),
        column("v_bus", "V", "battery.v_bus", "DC bus voltage"),
        column(
            "v_terminal",
            "V",
            "battery.v_terminal",
            "battery terminal voltage",
        ),
        column(
            "i_batt",
            "A",
            "battery.i_batt",
            "battery current (discharge positive)",
        ),
        column(
            "T_ref",
            "N.m",
            "driver.T_ref",
            "torque request to each motor",
        ),
        column(
            "T_brake",
            "N.m",
            "driver.T_brake",
            "friction brake torque request",
        ),
        column(
            "T_shaft_1",
            "N.m",
            "motor_1.T_shaft",
            "shaft torque of motor 1",
        ),
        column(
            "T_shaft_2",
            "N.m",
            "motor_2.T_shaft",
            "shaft torque of motor 2",
        ),
        column("P_wheel", "W", "vehicle.P_wheel", "power at the wheels"),
        // The weather's: 0 in a system without a cabin.
        column("T_batt", "K", "battery.T_batt", "pack temperature"),
        column("T_cabin", "K", "cabin.T_cabin", "cabin air temperature"),
        column(
            "P_hvac",
            "W",
            "cabin.P_hvac",
            "electric power of the HVAC and the pack's conditioning",
        ),
    ],
    // Summation order is part of the definition (see `Terms::sum`): the numbers are
    // reproducible to the last bit.
    energy_groups: &[
        group(
            "rolling_resistance",
            "rolling resistance",
            Loss,
            &[term("vehicle.E_rr")],
        ),
        group(
            "aerodynamic_drag",
            "aerodynamic drag",
            Loss,
            &[term("vehicle.E_aero")],
        ),
        group(
            "motor",
            "motor",
            Loss,
            &[
                optional("motor_1.E_loss_copper"),
                optional("motor_2.E_loss_copper"),
                optional("motor_1.E_loss_friction"),
                optional("motor_2.E_loss_friction"),
                // Last, so that a drive without iron loss (0 J) leaves the sum's bits alone.
                optional("motor_1.E_loss_iron"),
                optional("motor_2.E_loss_iron"),
            ],
        ),
        group(
            "drivetrain",
            "drivetrain",
            Loss,
            &[term("vehicle.E_drivetrain")],
        ),
        group("braking", "braking", Loss, &[term("vehicle.E_brake")]),
        group(
            "inverter",
            "inverter",
            Loss,
            &[
                optional("motor_1.E_loss_conduction"),
                optional("motor_2.E_loss_conduction"),
                optional("motor_1.E_loss_switching"),
                optional("motor_2.E_loss_switching"),
            ],
        ),
        group(
            "hv_cable",
            "HV cable",
            Loss,
            &[
                term("battery.E_loss_cable"),
                optional("motor_1.E_loss_cable"),
                optional("motor_2.E_loss_cable"),
            ],
        ),
        group("auxiliary", "auxiliary", Loss, &[term("battery.E_aux")]),
        group(
            "battery",
            "battery",
            Loss,
            &[term("battery.E_loss_internal")],
        ),
        EnergyGroup {
            key: "unused",
            label: "unused (left in pack)",
            kind: Other,
            in_balance: false,
            terms: &[
                term("battery.E_nom"),
                Term {
                    variable: "battery.E_ocv",
                    sign: -1,
                    required: true,
                },
            ],
        },
        group(
            "kinetic_final",
            "final kinetic energy",
            Other,
            &[term("vehicle.E_kinetic")],
        ),
        group("grade", "grade work", Other, &[term("vehicle.E_grade")]),
        // Last, so that a system without climate control (0 J) leaves the sums' bits alone.
        group(
            "climate",
            "climate control",
            Loss,
            &[optional("battery.E_hvac")],
        ),
        // The cabin's split of it (not in the balance: the battery's E_hvac is).
        part(
            "cabin_heating",
            "cabin heating",
            &[optional("cabin.E_heating")],
        ),
        part(
            "cabin_cooling",
            "cabin cooling",
            &[optional("cabin.E_cooling")],
        ),
        part(
            "battery_conditioning",
            "battery conditioning",
            &[optional("cabin.E_conditioning")],
        ),
    ],
    // Small stored terms: the RC capacitors and the motors' inductors.
    stored_terms: &[
        optional("battery.E_rc_stored"),
        optional("motor_1.E_magnetic"),
        optional("motor_2.E_magnetic"),
    ],
    summary_fields: &[
        field("procedure", "", "the driver's test procedure"),
        field("parameter_set", "", "the SSP's parameter set the run used"),
        field("stop_reason", "", "why the run ended (one of stop_reasons)"),
        field(
            "range_km",
            "km",
            "distance at the end (the range when stopped by depletion or break-off)",
        ),
        field("driving_time_s", "s", "simulated time at the end"),
        field("average_speed_kmh", "km/h", "range_km over driving_time_s"),
        field("consumption_wh_per_km", "Wh/km", "OCV energy over range_km"),
        field(
            "consumption_wall_wh_per_km",
            "Wh/km",
            "supply.wall over range_km: at the wall, through the charging efficiency (null without supply.wall)",
        ),
        field("macro_step_s", "s", "communication step"),
        field("wall_time_s", "s", "wall-clock time of the run"),
        field(
            "simulated_time_s",
            "s",
            "simulated time when the loop stopped",
        ),
        field("nominal_energy_kwh", "kWh", "supply.nominal at the end"),
        field(
            "ocv_energy_kwh",
            "kWh",
            "supply.ocv at the end: the energy drawn from the cells",
        ),
        field(
            "wall_energy_kwh",
            "kWh",
            "supply.wall at the end (null without it)",
        ),
        field(
            "energy_balance_residual",
            "1",
            "(ocv - in-balance groups - stored terms) / ocv",
        ),
        field(
            "break_off",
            "",
            "{time_s, distance_km} of the break-off criterion, or null",
        ),
        field(
            "depleted",
            "",
            "{time_s, distance_km} of the end of discharge, or null",
        ),
        field("energy_kwh", "kWh", "each energy group's value, by key"),
        field(
            "energy_groups",
            "",
            "key, label and kind of each energy group, in table order",
        ),
        field("soc_min", "1", "lowest state of charge seen"),
        field("soc_max", "1", "highest state of charge seen"),
        field(
            "speed_error_rms_mps",
            "m/s",
            "RMS of v - v_ref over the trace rows",
        ),
        field(
            "trace_acceleration_max_mps2",
            "m/s2",
            "largest acceleration of a custom trace, or null",
        ),
        field(
            "given",
            "",
            "values the SSP gives for variables its FMUs lack (the nominal energy of evsim swap --nominal-energy): variable, value, unit, source",
        ),
        field("verdict", "", "trusted, warnings or untrusted"),
        field(
            "warnings",
            "",
            "the checks' findings: check, severity, message",
        ),
    ],
};

/// The variables the run reads beside the definition's groups and columns (our Driver's and
/// Vehicle's; a vendor FMU without the optional ones still runs). Not in the SSP's JSON: the
/// Python side reads the summary fields instead.
pub struct RunVariables {
    /// The driver's (time s, distance m) marks of how a run ended; -1 while unset.
    pub depleted: (&'static str, &'static str),
    pub break_off: (&'static str, &'static str),
    pub finished: (&'static str, &'static str),
    /// The odometer and the speed, with which an FMU's stop inside a step is taken back.
    pub distance: &'static str,
    pub speed: &'static str,
    pub soc: &'static str,
    /// The driver's steepest acceleration of the trace it follows (for the checks).
    pub trace_acceleration_max: &'static str,
    /// The Enumeration whose item names the summary's procedure.
    pub procedure: &'static str,
    /// The parameter `--ambient` sets: the weather's air temperature.
    pub ambient: &'static str,
}

pub const RUN: RunVariables = RunVariables {
    depleted: ("driver.t_depleted", "driver.s_depleted"),
    break_off: ("driver.t_break_off", "driver.s_break_off"),
    finished: ("driver.t_finished", "driver.s_finished"),
    distance: "vehicle.s",
    speed: "vehicle.v",
    soc: "battery.soc",
    trace_acceleration_max: "driver.a_trace_max",
    procedure: "driver.procedure",
    ambient: "cabin.weather.T_amb",
};

/// The definition as JSON (what `evsim package` writes to `resources/evsim-study.json`).
pub fn definition_json() -> String {
    let mut text = serde_json::to_string_pretty(&DEFINITION).expect("the definition serializes");
    text.push('\n');
    text
}

/// The path of the definition inside the SSP.
pub const SSP_ENTRY: &str = "resources/evsim-study.json";

/// Why a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Depleted,
    BreakOff,
    EndOfProcedure,
    MaxTime,
}

impl StopReason {
    pub const fn as_str(self) -> &'static str {
        match self {
            StopReason::Depleted => "depleted",
            StopReason::BreakOff => "break_off",
            StopReason::EndOfProcedure => "end_of_procedure",
            StopReason::MaxTime => "max_time",
        }
    }

    pub const fn description(self) -> &'static str {
        match self {
            StopReason::Depleted => "the battery reached its end of discharge (a range test's end)",
            StopReason::BreakOff => "the WLTP break-off criterion: the car could not follow the trace (a range test's end)",
            StopReason::EndOfProcedure => "the procedure ended by itself",
            StopReason::MaxTime => "the --max-time safety net",
        }
    }

    /// Only these end a range test: the distance is then a range.
    pub const fn ends_range_test(self) -> bool {
        matches!(self, StopReason::Depleted | StopReason::BreakOff)
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
