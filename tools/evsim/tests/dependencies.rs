//! The ModelStructure's `dependencies` of every packaged FMU against what the FMU does,
//! through the C ABI, both ways: each input and parameter is perturbed on its own and every
//! unknown read back. A declared dependency must move its unknown for some perturbation; an
//! undeclared one must not move it (bitwise) for any.
//!
//! - Outputs (co-simulation, at a communication point): an input set after a few steps and
//!   read back without fmi2DoStep (direct feedthrough); the FMU state is restored after each.
//!   What such a read gives must also mean what it means after a step (get_after_set):
//!   setting the input back restores every output bitwise, and a declared feedthrough's
//!   change is the change the next step delivers, so that a master which solves a loop by
//!   fmi2SetReal/fmi2GetReal (OMSimulator) acts on the value the FMU will really exchange.
//! - InitialUnknowns (initialization mode): every input and parameter set there, and each
//!   initial unknown read back before fmi2ExitInitializationMode; the value is set back after.
//!
//! The operating points below make each FMU do something (the start values leave most of them
//! at rest, where many dependencies are zero). String parameters are not perturbed.

mod common;

use common::*;
use fmi_import::md::{Causality, Kind, ScalarVariable};
use fmi_import::Instance;
use quick_xml::events::Event;
use quick_xml::Reader;
use std::collections::BTreeSet;

type Point = &'static [(&'static str, Value)];

/// (FMU, the points to operate at: inputs and parameters other than the start values). A
/// dependency counts as real if it shows at one of them; several points, because many
/// dependencies vanish at one operating point (a saturated controller, a current of zero).
const POINTS: &[(&str, &[Point])] = &[
    (
        "Battery",
        &[
            &[
                ("i_load_1", Value::Real(150.0)),
                ("i_load_2", Value::Real(40.0)),
            ],
            // Cold-soaked below cell.T_ref (the Arrhenius factors and the available capacity
            // differ from 1) with the thermal system drawing from the bus.
            &[
                ("i_load_1", Value::Real(150.0)),
                ("i_load_2", Value::Real(40.0)),
                ("P_hvac", Value::Real(2000.0)),
                ("T_amb", Value::Real(263.15)),
                ("cell.capacity_tc", Value::Real(0.002)),
                // Below full, where the capacity lost in the cold shows in the OCV.
                ("soc_0", Value::Real(0.6)),
            ],
            // The same with the lumped thermal node (its temperature follows the losses).
            &[
                ("i_load_1", Value::Real(150.0)),
                ("i_load_2", Value::Real(40.0)),
                ("P_hvac", Value::Real(2000.0)),
                ("T_amb", Value::Real(263.15)),
                ("T_cabin", Value::Real(293.15)),
                ("P_thermal", Value::Real(500.0)),
                ("thermal.model", Value::Integer(2)),
            ],
        ],
    ),
    (
        "MotorDrive",
        &[
            &[
                ("T_ref", Value::Real(120.0)),
                ("w_rotor", Value::Real(300.0)),
                ("v_dc", Value::Real(170.0)),
            ],
            // Unclamped, and regenerating.
            &[
                ("T_ref", Value::Real(0.5)),
                ("w_rotor", Value::Real(30.0)),
                ("v_dc", Value::Real(170.0)),
            ],
            &[
                ("T_ref", Value::Real(-0.5)),
                ("w_rotor", Value::Real(30.0)),
                ("v_dc", Value::Real(170.0)),
            ],
            // A request beyond the torque limit.
            &[
                ("T_ref", Value::Real(0.5)),
                ("w_rotor", Value::Real(30.0)),
                ("v_dc", Value::Real(170.0)),
                ("T_max", Value::Real(0.3)),
            ],
            // Coasting: the idle inverter stops switching once the current has died out.
            &[
                ("T_ref", Value::Real(0.0)),
                ("w_rotor", Value::Real(30.0)),
                ("v_dc", Value::Real(170.0)),
            ],
            // The svpwm limit, saturated: it scales v_d as well.
            &[
                ("T_ref", Value::Real(400.0)),
                ("w_rotor", Value::Real(120.0)),
                ("v_dc", Value::Real(300.0)),
                ("voltage_limit", Value::Integer(2)),
            ],
            // The full law (issue 26) at the current and voltage limits, with saliency, a
            // power limit within reach and iron loss.
            &[
                ("T_ref", Value::Real(400.0)),
                ("w_rotor", Value::Real(60.0)),
                ("v_dc", Value::Real(151.2)),
                ("voltage_limit", Value::Integer(2)),
                ("current_control", Value::Integer(2)),
                ("L_q", Value::Real(1.2e-4)),
                ("P_max", Value::Real(25e3)),
                ("iron.P_ref", Value::Real(300.0)),
            ],
            // The scaled switching loss (both or neither > 0, so each can be perturbed).
            &[
                ("T_ref", Value::Real(120.0)),
                ("w_rotor", Value::Real(300.0)),
                ("v_dc", Value::Real(170.0)),
                ("sw.V_rated", Value::Real(400.0)),
                ("sw.I_rated", Value::Real(100.0)),
            ],
        ],
    ),
    (
        "Vehicle",
        &[
            &[
                ("T_motor_1", Value::Real(80.0)),
                ("T_motor_2", Value::Real(70.0)),
                ("T_brake", Value::Real(30.0)),
                ("grade", Value::Real(0.02)),
            ],
            // At speed (the start values leave the car at rest, where every speed-borne
            // dependency is zero).
            &[
                ("T_motor_1", Value::Real(80.0)),
                ("T_motor_2", Value::Real(70.0)),
                ("T_brake", Value::Real(30.0)),
                ("grade", Value::Real(0.02)),
                ("v_0", Value::Real(20.0)),
            ],
            // The measured road load (road_load = coastdown) at speed.
            &[
                ("T_motor_1", Value::Real(80.0)),
                ("T_motor_2", Value::Real(70.0)),
                ("T_brake", Value::Real(30.0)),
                ("grade", Value::Real(0.02)),
                ("road_load", Value::Integer(2)),
                ("coastdown.A", Value::Real(130.0)),
                ("coastdown.B", Value::Real(1.5)),
                ("coastdown.C", Value::Real(0.45)),
                ("v_0", Value::Real(20.0)),
            ],
            // Held at standstill on a slope by the brake.
            &[
                ("T_motor_1", Value::Real(5.0)),
                ("T_motor_2", Value::Real(5.0)),
                ("T_brake", Value::Real(3000.0)),
                ("grade", Value::Real(0.05)),
            ],
        ],
    ),
    (
        "Driver",
        &[
            &[
                ("v", Value::Real(3.0)),
                ("soc", Value::Real(0.9)),
                ("depleted", Value::Boolean(false)),
            ],
            &[
                ("v", Value::Real(0.3)),
                ("soc", Value::Real(0.5)),
                ("depleted", Value::Boolean(false)),
            ],
            // Rolling back: a positive request.
            &[
                ("v", Value::Real(-0.5)),
                ("soc", Value::Real(0.9)),
                ("depleted", Value::Boolean(false)),
            ],
            &[
                ("v", Value::Real(0.02)),
                ("soc", Value::Real(0.97)),
                ("depleted", Value::Boolean(false)),
            ],
        ],
    ),
];

/// An unknown of the ModelStructure: its 1-based variable index and declared dependencies
/// (None: the attribute is missing, i.e. it depends on every known).
struct Unknown {
    index: usize,
    dependencies: Option<Vec<usize>>,
}

/// The `Outputs` and `InitialUnknowns` lists of a modelDescription.xml.
fn model_structure(xml: &str) -> (Vec<Unknown>, Vec<Unknown>) {
    let mut reader = Reader::from_str(xml);
    let (mut outputs, mut initial) = (Vec::new(), Vec::new());
    let mut section = "";
    loop {
        match reader.read_event().expect("modelDescription.xml parses") {
            Event::Start(e) | Event::Empty(e) => {
                let name = e.name();
                match name.as_ref() {
                    b"Outputs" => section = "Outputs",
                    b"InitialUnknowns" => section = "InitialUnknowns",
                    b"Derivatives" => section = "",
                    b"Unknown" if !section.is_empty() => {
                        let attr = |key: &[u8]| {
                            e.attributes()
                                .flatten()
                                .find(|a| a.key.as_ref() == key)
                                .map(|a| String::from_utf8_lossy(&a.value).into_owned())
                        };
                        let unknown = Unknown {
                            index: attr(b"index").unwrap().parse().unwrap(),
                            dependencies: attr(b"dependencies").map(|d| {
                                d.split_whitespace().map(|k| k.parse().unwrap()).collect()
                            }),
                        };
                        if section == "Outputs" {
                            outputs.push(unknown);
                        } else {
                            initial.push(unknown);
                        }
                    }
                    _ => {}
                }
            }
            Event::End(e) if matches!(e.name().as_ref(), b"Outputs" | b"InitialUnknowns") => {
                section = "";
            }
            Event::Eof => break,
            _ => {}
        }
    }
    (outputs, initial)
}

/// Values to try instead of `v`, inside the declared range (strictly: the XML writes an
/// exclusive bound as the same number as an inclusive one).
fn perturbations(f: &Fmu, var: &ScalarVariable, v: Value) -> Vec<Value> {
    match v {
        Value::Real(x) => {
            let lo = var.min_f64().unwrap_or(f64::NEG_INFINITY);
            let hi = var.max_f64().unwrap_or(f64::INFINITY);
            [
                x * (1.0 + 1e-3) + 1e-3,
                x * (1.0 - 1e-3) - 1e-3,
                x * 1.5 + 0.5,
                x * 0.5,
                x * 0.1,
                0.0,
            ]
            .into_iter()
            .filter(|&y| y > lo && y < hi && y != x)
            .map(Value::Real)
            .collect()
        }
        Value::Integer(k) if var.kind == Kind::Enumeration => {
            let items =
                f.md.enumeration_items(var.declared_type.as_deref().unwrap())
                    .unwrap()
                    .len() as i32;
            (1..=items)
                .filter(|&j| j != k)
                .map(Value::Integer)
                .collect()
        }
        Value::Integer(k) => {
            let lo = var
                .min
                .as_ref()
                .and_then(|b| b.as_i32())
                .unwrap_or(i32::MIN);
            let hi = var
                .max
                .as_ref()
                .and_then(|b| b.as_i32())
                .unwrap_or(i32::MAX);
            [k + 1, k - 1]
                .into_iter()
                .filter(|&j| j >= lo && j <= hi)
                .map(Value::Integer)
                .collect()
        }
        Value::Boolean(b) => vec![Value::Boolean(!b)],
    }
}

/// Reads every variable in `unknowns` (by 1-based index) as bits; Err if the FMU refuses.
fn read_all(f: &Fmu, inst: &Instance, unknowns: &[usize]) -> Result<Vec<u64>, String> {
    unknowns
        .iter()
        .map(|&k| {
            let v = &f.md.variables[k - 1];
            let vr = [v.value_reference];
            match v.kind {
                Kind::Real => {
                    let mut out = [0.0];
                    inst.get_real(&vr, &mut out)
                        .map(|_| out[0].to_bits())
                        .map_err(|e| e.to_string())
                }
                Kind::Integer | Kind::Enumeration => {
                    let mut out = [0];
                    inst.get_integer(&vr, &mut out)
                        .map(|_| out[0] as u32 as u64)
                        .map_err(|e| e.to_string())
                }
                Kind::Boolean => {
                    let mut out = [false];
                    inst.get_boolean(&vr, &mut out)
                        .map(|_| u64::from(out[0]))
                        .map_err(|e| e.to_string())
                }
                Kind::String => inst
                    .get_string(v.value_reference)
                    .map(|s| s.len() as u64)
                    .map_err(|e| e.to_string()),
            }
        })
        .collect()
}

/// Which of `knowns` move each of the unknowns (by position) at one operating point, and
/// the knowns no perturbation of which was accepted. `perturb(known, value)` sets the
/// value and reads every unknown (None if the FMU refuses the value); `restore(known)`
/// undoes it.
fn moved_by(
    f: &Fmu,
    n_unknowns: usize,
    knowns: &[usize],
    value_of: &dyn Fn(usize) -> Value,
    baseline: &[u64],
    mut perturb: impl FnMut(usize, Value) -> Option<Vec<u64>>,
    mut restore: impl FnMut(usize),
) -> (Vec<BTreeSet<usize>>, BTreeSet<usize>) {
    let mut moved: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n_unknowns];
    let mut refused = BTreeSet::new();
    for &k in knowns {
        let var = &f.md.variables[k - 1];
        let mut tried = 0;
        for p in perturbations(f, var, value_of(k)) {
            if let Some(values) = perturb(k, p) {
                tried += 1;
                for (u, (a, b)) in values.iter().zip(baseline).enumerate() {
                    if a != b {
                        moved[u].insert(k);
                    }
                }
            }
            restore(k);
        }
        if tried == 0 {
            refused.insert(k);
        }
    }
    (moved, refused)
}

/// The mismatches between what `unknowns` declare and what moved them, as readable lines.
fn compare(
    f: &Fmu,
    what: &str,
    unknowns: &[Unknown],
    knowns: &[usize],
    moved: &[BTreeSet<usize>],
) -> Vec<String> {
    let name = |k: usize| f.md.variables[k - 1].name.clone();
    let mut problems = Vec::new();
    for (unknown, moved) in unknowns.iter().zip(moved) {
        let declared: BTreeSet<usize> = match &unknown.dependencies {
            Some(d) => d.iter().copied().collect(),
            None => knowns.iter().copied().collect(),
        };
        if declared != *moved {
            let list = |s: &BTreeSet<usize>| s.iter().map(|&k| name(k)).collect::<Vec<_>>();
            problems.push(format!(
                "{} {what} {}: declared {:?}, moved by {:?}",
                f.id,
                name(unknown.index),
                list(&declared),
                list(moved),
            ));
        }
    }
    problems
}

/// The communication point the output checks stand at (five steps of 0.1 s).
const POINT_TIME: f64 = 0.5;

/// The step after which a feedthrough must still show the change read after a Set: 0.1 % of
/// the study's step. The fastest dynamics any of our FMUs passes through a feedthrough is
/// the driver's derivative filter (T_f = 10 ms), which moves T_ref's sensitivity to v by 1 %
/// in that time; a drive whose power jumped with the PI's proportional term on the old
/// currents (the ~1 us current loop) moved it by more than 100 %.
const SHORT_STEP: f64 = 1e-4;
const SHORT_STEP_TOLERANCE: f64 = 0.05;

/// Get after Set at a communication point (the FMU standing at `state`, whose outputs read
/// `baseline`): for every input and perturbation, (1) setting the input back without a step
/// gives every output back bitwise, and (2) for each output declared to depend on it, the
/// change read after the Set is, within SHORT_STEP_TOLERANCE, the change that output shows
/// at the start of the step that follows (the value is the one the step starts from, not a
/// transient the step does not deliver). That start is extrapolated from steps of SHORT_STEP
/// and 2 SHORT_STEP (2 d(h) - d(2h)), which removes the change the state makes in the step,
/// of order h: where a declared dependency does not act at the point (the measured road load
/// does not feel the axle loads) the change read is 0 and the steps' is that order-h drift.
#[allow(clippy::too_many_arguments)]
fn get_after_set(
    f: &Fmu,
    inst: &Instance,
    state: &fmi_import::FmuState,
    outputs: &[Unknown],
    inputs: &[usize],
    value_of: &dyn Fn(usize) -> Value,
    baseline: &[u64],
    problems: &mut Vec<String>,
) {
    let index: Vec<usize> = outputs.iter().map(|u| u.index).collect();
    let name = |k: usize| f.md.variables[k - 1].name.clone();
    let short_step = |h: f64| -> Option<Vec<u64>> {
        inst.do_step(POINT_TIME, h).ok()?;
        read_all(f, inst, &index).ok()
    };
    inst.set_fmu_state(state).unwrap();
    let stepped_base = short_step(SHORT_STEP).expect("a short step from the operating point");
    inst.set_fmu_state(state).unwrap();
    let stepped_base_2 = short_step(2.0 * SHORT_STEP).expect("two short steps' length");
    for &k in inputs {
        let var = &f.md.variables[k - 1];
        for p in perturbations(f, var, value_of(k)) {
            inst.set_fmu_state(state).unwrap();
            if !set(f, inst, k, p) {
                continue;
            }
            let Ok(after_set) = read_all(f, inst, &index) else {
                continue;
            };
            assert!(
                set(f, inst, k, value_of(k)),
                "{}: restoring {}",
                f.id,
                name(k)
            );
            let back = read_all(f, inst, &index).unwrap();
            for (u, (a, b)) in back.iter().zip(baseline).enumerate() {
                if a != b {
                    problems.push(format!(
                        "{} Output {}: {} set to {p:?} and back without a step: {} instead of {}",
                        f.id,
                        name(index[u]),
                        name(k),
                        f64::from_bits(*a),
                        f64::from_bits(*b)
                    ));
                }
            }
            let stepped_from_set = |h: f64| {
                inst.set_fmu_state(state).unwrap();
                assert!(set(f, inst, k, p));
                short_step(h)
            };
            let (Some(stepped), Some(stepped_2)) = (
                stepped_from_set(SHORT_STEP),
                stepped_from_set(2.0 * SHORT_STEP),
            ) else {
                continue;
            };
            for (u, unknown) in outputs.iter().enumerate() {
                let declared = unknown.dependencies.as_ref().is_none_or(|d| d.contains(&k));
                if !declared || f.md.variables[unknown.index - 1].kind != Kind::Real {
                    continue;
                }
                let bits = |v: &[u64]| f64::from_bits(v[u]);
                let read = bits(&after_set) - bits(baseline);
                let delivered = bits(&stepped) - bits(&stepped_base);
                let delivered_2 = bits(&stepped_2) - bits(&stepped_base_2);
                let at_start = 2.0 * delivered - delivered_2;
                let scale = read.abs().max(delivered.abs());
                if (at_start - read).abs() > SHORT_STEP_TOLERANCE * scale {
                    problems.push(format!(
                        "{} Output {}: {} set to {p:?} changes it by {read:e} when read at once, \
                         by {at_start:e} at the start of the next step ({delivered:e} after \
                         {SHORT_STEP} s)",
                        f.id,
                        name(unknown.index),
                        name(k),
                    ));
                }
            }
        }
    }
    inst.set_fmu_state(state).unwrap();
}

fn set(f: &Fmu, inst: &Instance, k: usize, v: Value) -> bool {
    f.try_set(inst, &f.md.variables[k - 1].name, v).is_ok()
}

fn indices(f: &Fmu, pick: impl Fn(&ScalarVariable) -> bool) -> Vec<usize> {
    (1..=f.md.variables.len())
        .filter(|&k| pick(&f.md.variables[k - 1]))
        .collect()
}

#[test]
fn declared_dependencies_are_what_the_fmus_do() {
    let mut problems = Vec::new();
    for (id, points) in POINTS {
        let f = fmu(id);
        let (outputs, initial) = model_structure(&f.xml);
        let inputs = indices(f, |v| v.causality == Causality::Input);
        let knowns_at_init = indices(f, |v| {
            matches!(v.causality, Causality::Input | Causality::Parameter) && v.kind != Kind::String
        });
        assert_eq!(
            outputs.iter().map(|u| u.index).collect::<Vec<_>>(),
            indices(f, |v| v.causality == Causality::Output),
            "{id}: Outputs lists every output"
        );
        let initial_index: Vec<usize> = initial.iter().map(|u| u.index).collect();
        let output_index: Vec<usize> = outputs.iter().map(|u| u.index).collect();
        let mut initial_moved = vec![BTreeSet::new(); initial.len()];
        let mut output_moved = vec![BTreeSet::new(); outputs.len()];
        let mut refused: Option<BTreeSet<usize>> = None;
        for point in points.iter() {
            let at_point = |k: usize| {
                let name = &f.md.variables[k - 1].name;
                point
                    .iter()
                    .find(|(n, _)| n == name)
                    .map_or_else(|| f.start(name), |(_, v)| *v)
            };

            // InitialUnknowns, in initialization mode.
            let inst = f.instantiate("initial");
            inst.setup_experiment(0.0, None).unwrap();
            inst.enter_initialization_mode().unwrap();
            for (n, v) in point.iter() {
                f.set(&inst, n, *v);
            }
            let baseline = read_all(f, &inst, &initial_index).unwrap();
            let (moved, no_perturbation) = moved_by(
                f,
                initial.len(),
                &knowns_at_init,
                &at_point,
                &baseline,
                |k, v| {
                    if !set(f, &inst, k, v) {
                        return None;
                    }
                    read_all(f, &inst, &initial_index).ok()
                },
                |k| assert!(set(f, &inst, k, at_point(k)), "{id}: restoring {k}"),
            );
            assert_eq!(
                read_all(f, &inst, &initial_index).unwrap(),
                baseline,
                "{id}: restored"
            );
            drop(inst);
            for (all, m) in initial_moved.iter_mut().zip(moved) {
                all.extend(m);
            }
            refused = Some(match refused {
                None => no_perturbation,
                Some(r) => r.intersection(&no_perturbation).copied().collect(),
            });

            // Outputs, at a communication point after a few steps.
            let inst = f.start_instance("outputs", None, point);
            for k in 0..5 {
                inst.do_step(k as f64 * 0.1, 0.1).unwrap();
            }
            let baseline = read_all(f, &inst, &output_index).unwrap();
            let state = inst.get_fmu_state().unwrap();
            let (moved, _) = moved_by(
                f,
                outputs.len(),
                &inputs,
                &at_point,
                &baseline,
                |k, v| {
                    if !set(f, &inst, k, v) {
                        return None;
                    }
                    read_all(f, &inst, &output_index).ok()
                },
                |_| {
                    inst.set_fmu_state(&state).unwrap();
                },
            );
            get_after_set(
                f,
                &inst,
                &state,
                &outputs,
                &inputs,
                &at_point,
                &baseline,
                &mut problems,
            );
            inst.free_fmu_state(state).unwrap();
            for (all, m) in output_moved.iter_mut().zip(moved) {
                all.extend(m);
            }
        }
        for k in refused.unwrap_or_default() {
            problems.push(format!(
                "{id}: no perturbation of {} accepted at any point",
                f.md.variables[k - 1].name
            ));
        }
        problems.extend(compare(
            f,
            "InitialUnknown",
            &initial,
            &knowns_at_init,
            &initial_moved,
        ));
        problems.extend(compare(f, "Output", &outputs, &inputs, &output_moved));
    }
    assert!(
        problems.is_empty(),
        "dependencies that differ from what the FMUs do:\n{}",
        problems.join("\n")
    );
}
