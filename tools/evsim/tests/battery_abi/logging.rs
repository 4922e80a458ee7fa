//! Logging (messages verbatim, debug logging honoured), fmi2FreeInstance in every state, and
//! a timing print (`-- --nocapture`).

use super::*;

#[test]
fn log_messages_with_percent_arrive_verbatim() {
    let f = battery();
    let name = CString::new("bat%d%%tery").unwrap();
    let wrong = "{50%d%%-%x-guid}";
    let guid = CString::new(wrong).unwrap();
    let (created, log) = raw_instantiate(
        &f.lib,
        Some(&name),
        fmi2Type_fmi2CoSimulation,
        Some(&guid),
        None,
    );
    assert!(!created);
    let line = find_log(&log, ERROR, &["GUID"]);
    assert!(
        line.message.contains(&format!("GUID '{wrong}'")),
        "'%' in the message altered: {}",
        line.message
    );
    assert_eq!(line.instance, "bat%d%%tery");

    let inst = f.instantiate("pct");
    let cat = CString::new("log%d%%All").unwrap();
    let cats = [cat.as_ptr()];
    // SAFETY: one valid category string.
    let s = unsafe { (f.lib.api.set_debug_logging)(inst.raw(), 1, 1, cats.as_ptr()) };
    assert_status(s, ERROR, "SetDebugLogging with an unknown category");
    expect_log(
        &inst,
        ERROR,
        &["unknown log category 'log%d%%All'", "logAll"],
    );
}

#[test]
fn debug_logging_is_honoured() {
    let f = battery();
    let inst = f.start_instance("dbg", None, &[]);
    inst.do_step(0.0, 1.0).unwrap();
    assert!(
        inst.take_log().is_empty(),
        "loggingOn = false: no debug lines"
    );
    let c = inst.raw();
    // SAFETY: n = 0 with a NULL array means all categories.
    unsafe {
        assert_status(
            (f.lib.api.set_debug_logging)(c, 1, 0, std::ptr::null()),
            OK,
            "SetDebugLogging(on, all)",
        )
    };
    inst.do_step(1.0, 1.0).unwrap();
    let log = inst.take_log();
    find_log(&log, OK, &["fmi2DoStep(t = 1, h = 1)"]);
    assert!(log.iter().all(|l| l.category == "logAll"), "{log:?}");
    let all = CString::new("logAll").unwrap();
    let cats = [all.as_ptr()];
    // SAFETY: one valid category.
    unsafe {
        assert_status(
            (f.lib.api.set_debug_logging)(c, 0, 1, cats.as_ptr()),
            OK,
            "SetDebugLogging(off, logAll)",
        )
    };
    inst.do_step(2.0, 1.0).unwrap();
    assert!(inst.take_log().is_empty());
    // Errors are still logged.
    expect_error(inst.do_step(9.0, 1.0), &["currentCommunicationPoint = 9"]);
}

/// Not asserted: run with `cargo test --release -p evsim --test battery_abi -- --nocapture`.
#[test]
fn timing() {
    let f = battery();
    let size = std::fs::metadata(&f.path).map(|m| m.len()).unwrap_or(0);
    let so_size = std::fs::metadata(&f.so).map(|m| m.len()).unwrap_or(0);

    let t0 = Instant::now();
    let first = f.instantiate("first");
    let first_time = t0.elapsed();
    drop(first);
    let n = 1000;
    let t0 = Instant::now();
    for _ in 0..n {
        drop(f.instantiate("many"));
    }
    let per_instance = t0.elapsed() / n;

    let (h, steps) = (0.1, 36_000usize);
    let inst = f.start_instance("hour", None, &[]);
    let i1 = [f.vr("i_load_1")];
    let out_vrs = output_vrs();
    let mut out = vec![0.0; out_vrs.len()];
    let t0 = Instant::now();
    for k in 0..steps {
        let t = k as f64 * h;
        inst.set_real(&i1, &[60.0 + 40.0 * (0.01 * t).sin()])
            .unwrap();
        inst.do_step(t, h).unwrap();
        inst.get_real(&out_vrs, &mut out).unwrap();
    }
    let hour_master = t0.elapsed();
    let soc_end = f.real(&inst, "soc");

    let inst = f.start_instance("hour-bare", None, &[("i_load_1", Value::Real(60.0))]);
    let t0 = Instant::now();
    for k in 0..steps {
        inst.do_step(k as f64 * h, h).unwrap();
    }
    let hour_bare = t0.elapsed();

    println!("Battery.fmu: {size} bytes (Battery.so {so_size} bytes)");
    println!(
        "fmi2Instantiate: first {:?}, mean of {n} instantiate+free {:?}",
        first_time, per_instance
    );
    println!(
        "1 h simulated at h = 0.1 s ({steps} steps): {:?} with SetReal + DoStep + GetReal({} outputs) per step ({:.2} us/step), {:?} DoStep only ({:.2} us/step); soc at 1 h = {soc_end:.4}",
        hour_master,
        out_vrs.len(),
        hour_master.as_secs_f64() * 1e6 / steps as f64,
        hour_bare,
        hour_bare.as_secs_f64() * 1e6 / steps as f64
    );
}

/// fmi2FreeInstance works in every state (the component is freed on drop).
#[test]
fn free_instance_in_every_state() {
    let f = battery();
    drop(f.instantiate("instantiated"));
    let init = f.instantiate("init");
    init.enter_initialization_mode().unwrap();
    drop(init);
    let done = f.start_instance("step-complete", None, &[]);
    let _kept = done.get_fmu_state().unwrap(); // freed with the instance
    drop(done);
    let failed = f.start_instance("step-failed", None, &depletion_params(true));
    let mut t = 0.0;
    while failed.do_step(t, 1.0).unwrap() == OK {
        t += 1.0;
    }
    drop(failed);
    let terminated = f.start_instance("terminated", None, &[]);
    terminated.terminate().unwrap();
    drop(terminated);
    let error = f.start_instance("error", None, &[]);
    f.set_real(&error, "i_load_1", 1e5);
    expect_error(error.do_step(0.0, 1.0), &["integration failed"]);
    drop(error);
}
