//! End of discharge: the step stops with fmi2Discard at the crossing, and the model's events
//! follow the log categories.

use super::*;

#[test]
fn end_of_discharge_stops_with_discard_at_the_crossing() {
    let f = battery();
    let inst = f.start_instance("eod", None, &depletion_params(true));
    let v_min_pack = 42.0 * 2.5;
    let h = 1.0;
    let mut t = 0.0;
    let mut before = inst.get_fmu_state().unwrap();
    let status = loop {
        assert!(t < 1000.0, "no end of discharge within 1000 s");
        assert!(!f.boolean(&inst, "depleted"));
        assert!(f.real(&inst, "v_terminal") > v_min_pack);
        inst.free_fmu_state(before).unwrap();
        before = inst.get_fmu_state().unwrap();
        let s = inst.do_step(t, h).unwrap_or_else(|e| panic!("{e}"));
        if s != OK {
            break s;
        }
        t += h;
    };
    assert_status(status, DISCARD, "fmi2DoStep at the end of discharge");
    let line = expect_log(
        &inst,
        DISCARD,
        &["fmi2DoStep", "stopped at t =", "end of discharge"],
    );
    assert_eq!(line.category, "logStatusDiscard");
    assert!(
        inst.terminated().unwrap(),
        "fmi2GetBooleanStatus(fmi2Terminated)"
    );
    let t_stop = inst.last_successful_time().unwrap();
    assert!(
        t < t_stop && t_stop <= t + h,
        "crossing at {t_stop} not inside the step [{t}, {}]",
        t + h
    );
    // Outputs readable; they stand at the crossing.
    assert_eq!(f.real(&inst, "t_depleted"), t_stop);
    assert!(f.boolean(&inst, "depleted"));
    let v_term = f.real(&inst, "v_terminal");
    assert!(
        (v_term - v_min_pack).abs() < 1e-3,
        "v_terminal = {v_term} at the crossing, N_s V_min = {v_min_pack}"
    );
    assert!(f.real(&inst, "soc") > 0.0);
    // Step failed: no more steps, no inputs, but status and get.
    expect_error(inst.do_step(t_stop, h), &["fmi2DoStep", "'step failed'"]);
    expect_error(
        inst.set_real(&[f.vr("i_load_1")], &[0.0]),
        &["'step failed'"],
    );
    // A master may roll back to the state before the step and approach the crossing in
    // smaller steps: the crossing comes out at (nearly) the same time.
    assert_status(
        inst.set_fmu_state(&before).unwrap(),
        OK,
        "fmi2SetFMUstate from step failed",
    );
    assert!(!inst.terminated().unwrap(), "rolled back before the stop");
    let mut t_small = t;
    let status = loop {
        assert!(t_small < t + h, "the crossing moved");
        let s = inst.do_step(t_small, h / 8.0).unwrap();
        if s != OK {
            break s;
        }
        t_small += h / 8.0;
    };
    assert_status(
        status,
        DISCARD,
        "fmi2DoStep at the end of discharge, smaller steps",
    );
    let t_again = inst.last_successful_time().unwrap();
    // Not bitwise: the auxiliary current is held over each internal step, so eighth steps follow
    // the falling bus a little more closely (a difference of ~1e-4 s here).
    assert!(
        (t_again - t_stop).abs() < 1e-3,
        "crossing at {t_again} in small steps, {t_stop} in one step"
    );
    inst.free_fmu_state(before).unwrap();
    inst.take_log();
    assert_status(
        inst.terminate().unwrap(),
        OK,
        "fmi2Terminate after the early stop",
    );
    assert!(inst.terminated().unwrap());
    assert_eq!(inst.last_successful_time().unwrap(), t_again);
    assert_eq!(f.real(&inst, "t_depleted"), t_again);
    // Reset after the early stop: a new run from the start values.
    inst.reset().unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    assert!(!inst.terminated().unwrap() && !f.boolean(&inst, "depleted"));
    assert_status(inst.do_step(0.0, h).unwrap(), OK, "stepping after reset");

    // Without stop_on_depletion: flagged at the same instant, and the run goes on.
    let go_on = f.instantiate_with("eod-go-on", true);
    go_on.setup_experiment(0.0, None).unwrap();
    for (n, v) in depletion_params(false) {
        f.set(&go_on, n, v);
    }
    go_on.enter_initialization_mode().unwrap();
    go_on.exit_initialization_mode().unwrap();
    let mut t = 0.0;
    let mut soc_at_flag = None;
    for _ in 0..(t_stop / h) as usize + 4 {
        assert_status(
            go_on.do_step(t, h).unwrap_or_else(|e| panic!("{e}")),
            OK,
            "fmi2DoStep without stop_on_depletion",
        );
        t += h;
        if f.boolean(&go_on, "depleted") && soc_at_flag.is_none() {
            soc_at_flag = Some(f.real(&go_on, "soc"));
        }
    }
    assert!(f.boolean(&go_on, "depleted"));
    assert_eq!(
        f.real(&go_on, "t_depleted"),
        t_stop,
        "the same crossing time with and without the stop"
    );
    assert!(
        f.real(&go_on, "soc") < soc_at_flag.unwrap(),
        "SOC keeps falling after the flag"
    );
    assert!(!go_on.terminated().unwrap());
    let event = go_on
        .take_log()
        .into_iter()
        .find(|l| l.category == "logEvents")
        .expect("an end-of-discharge event under logEvents");
    assert!(
        event.message.contains("end of discharge") && event.message.contains("105"),
        "{}",
        event.message
    );
}

/// Runs the depletion scenario without the stop on `inst` (instantiated) and returns the
/// logEvents lines.
fn depletion_events(inst: &Instance) -> Vec<fmi_import::LogLine> {
    let f = battery();
    for (n, v) in depletion_params(false) {
        f.set(inst, n, v);
    }
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    for k in 0..120 {
        inst.do_step(k as f64, 1.0).unwrap();
    }
    assert!(f.boolean(inst, "depleted"));
    inst.take_log()
        .into_iter()
        .filter(|l| l.category == "logEvents")
        .collect()
}

/// Model events go out under logEvents exactly when that category is on: loggingOn, or switched
/// on by name with fmi2SetDebugLogging, and not when switched off by name.
#[test]
fn model_events_follow_the_log_categories() {
    let f = battery();
    let set = |inst: &Instance, on: bool, name: &str| {
        let c = CString::new(name).unwrap();
        let cats = [c.as_ptr()];
        // SAFETY: one valid category string.
        let s = unsafe {
            (f.lib.api.set_debug_logging)(inst.raw(), on as fmi2Boolean, 1, cats.as_ptr())
        };
        assert_status(s, OK, "fmi2SetDebugLogging");
    };
    assert!(
        depletion_events(&f.instantiate_with("events-default-off", false)).is_empty(),
        "loggingOn = false: no events"
    );
    assert_eq!(
        depletion_events(&f.instantiate_with("events-on", true)).len(),
        1,
        "loggingOn = true: one end-of-discharge event"
    );

    let on_by_name = f.instantiate_with("events-on-by-name", false);
    set(&on_by_name, true, "logEvents");
    let enabled = depletion_events(&on_by_name);
    let off_by_name = f.instantiate_with("events-off-by-name", true);
    set(&off_by_name, false, "logEvents");
    let silenced = depletion_events(&off_by_name);
    let mut wrong = Vec::new();
    if enabled.len() != 1 {
        wrong.push(format!("fmi2SetDebugLogging(fmi2True, [logEvents]) with loggingOn = false gave {} events, expected 1", enabled.len()));
    }
    if !silenced.is_empty() {
        wrong.push(format!("fmi2SetDebugLogging(fmi2False, [logEvents]) with loggingOn = true still gave {} events", silenced.len()));
    }
    assert!(wrong.is_empty(), "{}", wrong.join("; "));
}
