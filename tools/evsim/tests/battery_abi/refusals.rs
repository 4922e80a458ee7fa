//! Refusals: instantiation, out-of-range and non-finite values, inconsistent parameters,
//! fmi2DoStep's arguments, the functions a co-simulation FMU does not support, and long
//! Boolean calls: each with fmi2Error (or NULL) and a log line naming what was wrong.

use super::*;

#[test]
fn instantiate_refusals_return_null_with_a_message() {
    let f = battery();
    let lib = &f.lib;
    let guid = CString::new(f.md.guid.clone()).unwrap();
    let name = CString::new("battery").unwrap();
    let res = CString::new(f.resource_uri.clone()).unwrap();
    let cs = fmi2Type_fmi2CoSimulation;

    let (created, _) = raw_instantiate(lib, Some(&name), cs, Some(&guid), Some(&res));
    assert!(created, "the correct arguments instantiate");
    let (created, _) = raw_instantiate(lib, Some(&name), cs, Some(&guid), None);
    assert!(created, "a NULL resource location is allowed");

    let wrong = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    let (created, log) = raw_instantiate(lib, Some(&name), cs, Some(&wrong), Some(&res));
    assert!(!created);
    find_log(
        &log,
        ERROR,
        &[
            "fmi2Instantiate",
            "GUID",
            "{00000000-0000-0000-0000-000000000000}",
            &f.md.guid,
        ],
    );
    assert_eq!(log[0].instance, "battery");

    let (created, log) = raw_instantiate(lib, Some(&name), cs, None, Some(&res));
    assert!(!created);
    find_log(
        &log,
        ERROR,
        &["fmi2Instantiate", "GUID is NULL", &f.md.guid],
    );

    let (created, log) = raw_instantiate(lib, None, cs, Some(&guid), Some(&res));
    assert!(!created);
    find_log(&log, ERROR, &["fmi2Instantiate", "instanceName is NULL"]);

    let empty = CString::new("").unwrap();
    let (created, log) = raw_instantiate(lib, Some(&empty), cs, Some(&guid), Some(&res));
    assert!(!created);
    find_log(&log, ERROR, &["fmi2Instantiate", "instanceName is empty"]);

    let (created, log) = raw_instantiate(
        lib,
        Some(&name),
        fmi2Type_fmi2ModelExchange,
        Some(&guid),
        Some(&res),
    );
    assert!(!created);
    find_log(
        &log,
        ERROR,
        &["fmi2Instantiate", "fmuType = 0", "co-simulation"],
    );

    // NULL callback functions: NULL, no crash (nothing to log to).
    // SAFETY: the FMU must check the pointer before use.
    let c = unsafe {
        (lib.api.instantiate)(
            name.as_ptr(),
            cs,
            guid.as_ptr(),
            res.as_ptr(),
            std::ptr::null(),
            0,
            0,
        )
    };
    assert!(c.is_null());

    // The importer reports the message too.
    let err = Instance::instantiate(lib, "x", "{bad}", None, false, false)
        .err()
        .unwrap();
    assert!(
        matches!(err, fmi_import::Error::Instantiate { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("{bad}"), "{err}");
}

#[test]
fn bad_values_are_refused_with_the_variable_value_and_range() {
    let f = battery();
    let inst = f.instantiate("bad");
    let vr = |n: &str| [f.vr(n)];

    // Out-of-range parameters, in instantiated and in initialization mode.
    for phase in ["instantiated", "initialization mode"] {
        let m = expect_error(
            inst.set_real(&vr("cell.capacity"), &[0.0]),
            &["cell.capacity = 0", "out of range", "> 0"],
        );
        assert!(m.contains("fmi2SetReal"), "{m}");
        expect_error(
            inst.set_real(&vr("aux.eta_dcdc"), &[1.2]),
            &["aux.eta_dcdc = 1.2", "out of range", "<= 1"],
        );
        expect_error(
            inst.set_real(&vr("aux.eta_dcdc"), &[0.0]),
            &["aux.eta_dcdc = 0", "> 0"],
        );
        expect_error(
            inst.set_integer(&vr("N_s"), &[-3]),
            &["N_s = -3", "out of range", ">= 1"],
        );
        expect_error(inst.set_integer(&vr("N_p"), &[0]), &["N_p = 0", ">= 1"]);
        expect_error(
            inst.set_real(&vr("soc_0"), &[1.5]),
            &["soc_0 = 1.5", "<= 1"],
        );
        expect_error(
            inst.set_real(&vr("cable.area"), &[-1e-6]),
            &["cable.area = -1e-6", "> 0"],
        );
        expect_error(
            inst.set_real(&vr("aux.P_LV"), &[f64::NAN]),
            &["aux.P_LV = NaN", "finite"],
        );
        // A refused call changes nothing, even for the valid values before the bad one.
        expect_error(
            inst.set_real(&[f.vr("soc_0"), f.vr("cell.capacity")], &[0.5, 0.0]),
            &["cell.capacity = 0"],
        );
        if phase == "instantiated" {
            assert_status(
                inst.setup_experiment(0.0, None).unwrap(),
                OK,
                "setup after refusals",
            );
            assert_status(
                inst.enter_initialization_mode().unwrap(),
                OK,
                "enter after refusals",
            );
        }
        assert_eq!(f.real(&inst, "soc_0"), 1.0, "{phase}: soc_0 untouched");
        assert_eq!(f.real(&inst, "cell.capacity"), 10440.0, "{phase}");
        assert_eq!(f.real(&inst, "aux.eta_dcdc"), 0.92, "{phase}");
        assert_eq!(f.integer(&inst, "N_s"), 42, "{phase}");
    }
    assert_status(
        inst.exit_initialization_mode().unwrap(),
        OK,
        "exit after refusals",
    );

    // NaN and infinite inputs; the held input keeps its value.
    f.set_real(&inst, "i_load_1", 50.0);
    expect_error(
        inst.set_real(&vr("i_load_1"), &[f64::NAN]),
        &["fmi2SetReal", "i_load_1 = NaN", "not a finite number"],
    );
    expect_error(
        inst.set_real(&vr("i_load_2"), &[f64::INFINITY]),
        &["i_load_2 = inf", "not a finite number"],
    );
    expect_error(
        inst.set_real(&vr("i_load_2"), &[f64::NEG_INFINITY]),
        &["i_load_2 = -inf"],
    );
    // All or nothing after initialization too: the valid input before the refused one stays.
    expect_error(
        inst.set_real(&[f.vr("i_load_1"), f.vr("i_load_2")], &[60.0, f64::NAN]),
        &["i_load_2 = NaN"],
    );
    // An input together with a parameter, which is fixed now: refused as a whole.
    expect_error(
        inst.set_real(&[f.vr("i_load_1"), f.vr("soc_0")], &[60.0, 0.5]),
        &["soc_0", "fixed parameter"],
    );
    assert_eq!(f.real(&inst, "i_load_1"), 50.0);
    assert_eq!(f.real(&inst, "i_load_2"), 0.0);
    inst.do_step(0.0, 1.0).unwrap();
    assert!(f.real(&inst, "v_bus").is_finite());

    // Unknown value references, and those of another base type (unique across types).
    let mut out = [0.0; 2];
    expect_error(
        inst.get_real(&[f.vr("soc"), 9999], &mut out),
        &[
            "fmi2GetReal",
            "unknown value reference 9999",
            "value references are 0..",
        ],
    );
    expect_error(
        inst.set_real(&[9999], &[1.0]),
        &["fmi2SetReal", "unknown value reference 9999"],
    );
    let depleted = f.vr("depleted");
    expect_error(
        inst.get_real(&[f.vr("soc"), depleted], &mut out),
        &[
            "fmi2GetReal",
            &format!("value reference {depleted} is 'depleted', a Boolean variable, not a Real"),
        ],
    );
    let mut b = [false];
    expect_error(
        inst.get_boolean(&[f.vr("soc")], &mut b),
        &["fmi2GetBoolean", "is 'soc', a Real variable, not a Boolean"],
    );
    let mut i = [0];
    expect_error(
        inst.get_integer(&[9999], &mut i),
        &["fmi2GetInteger", "unknown value reference 9999"],
    );
    expect_error(
        inst.get_string(f.vr("soc")),
        &["fmi2GetString", "is 'soc', a Real variable, not a String"],
    );

    // NULL arrays with n > 0 (raw calls), and n = 0 with NULL which is fine.
    let api = &f.lib.api;
    let c = inst.raw();
    let null_vr: *const fmi2ValueReference = std::ptr::null();
    let vrs = [f.vr("soc"), f.vr("v_bus")];
    // SAFETY: the FMU must refuse NULL arrays before touching them.
    unsafe {
        assert_status(
            (api.get_real)(c, null_vr, 2, std::ptr::null_mut()),
            ERROR,
            "GetReal(NULL, 2, NULL)",
        );
        expect_log(&inst, ERROR, &["fmi2GetReal", "NULL array", "2 values"]);
        assert_status(
            (api.get_real)(c, vrs.as_ptr(), 2, std::ptr::null_mut()),
            ERROR,
            "GetReal(vr, 2, NULL)",
        );
        expect_log(&inst, ERROR, &["fmi2GetReal", "NULL array"]);
        assert_status(
            (api.set_real)(c, vrs.as_ptr(), 1, std::ptr::null()),
            ERROR,
            "SetReal(vr, 1, NULL)",
        );
        expect_log(&inst, ERROR, &["fmi2SetReal", "NULL array", "1 values"]);
        assert_status(
            (api.get_integer)(c, null_vr, 3, std::ptr::null_mut()),
            ERROR,
            "GetInteger NULL",
        );
        expect_log(&inst, ERROR, &["fmi2GetInteger", "NULL array"]);
        assert_status(
            (api.set_boolean)(c, null_vr, 1, std::ptr::null()),
            ERROR,
            "SetBoolean NULL",
        );
        expect_log(&inst, ERROR, &["fmi2SetBoolean", "NULL array"]);
        assert_status(
            (api.get_string)(c, null_vr, 1, std::ptr::null_mut()),
            ERROR,
            "GetString NULL",
        );
        expect_log(&inst, ERROR, &["fmi2GetString", "NULL array"]);
        assert_status(
            (api.get_real)(c, null_vr, 0, std::ptr::null_mut()),
            OK,
            "GetReal(NULL, 0, NULL)",
        );
        // Calls on a NULL component.
        assert_status(
            (api.do_step)(std::ptr::null_mut(), 0.0, 1.0, 1),
            ERROR,
            "DoStep(NULL)",
        );
    }
    // Still stepping.
    assert_status(
        inst.do_step(1.0, 1.0).unwrap(),
        OK,
        "fmi2DoStep after refusals",
    );
}

/// Parameters valid one by one but not together: refused when the model initializes; the
/// instance can be corrected in initialization mode, and a failed exit puts it in the error
/// state, from which fmi2Reset recovers.
#[test]
fn inconsistent_parameters_fail_initialization_with_a_message() {
    let f = battery();
    let inst = f.instantiate("inconsistent");
    f.set_real(&inst, "cell.V_min", 4.0);
    inst.enter_initialization_mode().unwrap();
    let mut out = [0.0];
    expect_error(
        inst.get_real(&[f.vr("soc")], &mut out),
        &[
            "initialization failed",
            "cell.V_min = 4",
            "cell.V_nom = 3.6",
        ],
    );
    f.set_real(&inst, "cell.V_min", 2.5);
    assert_eq!(
        f.real(&inst, "soc"),
        1.0,
        "corrected in initialization mode"
    );
    inst.exit_initialization_mode().unwrap();

    let inst = f.instantiate("inconsistent-2");
    f.set_real(&inst, "ocv.x_scale", 0.0);
    inst.enter_initialization_mode().unwrap();
    expect_error(
        inst.exit_initialization_mode(),
        &["fmi2ExitInitializationMode", "ocv.x_scale = 0", "!= 0"],
    );
    expect_error(inst.do_step(0.0, 1.0), &["not allowed in state 'error'"]);
    expect_error(inst.get_real(&[f.vr("soc")], &mut out), &["'error'"]);
    assert_status(inst.reset().unwrap(), OK, "fmi2Reset from the error state");
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    assert_status(inst.do_step(0.0, 1.0).unwrap(), OK, "stepping after reset");
}

#[test]
fn do_step_arguments_are_checked() {
    let f = battery();
    let inst = f.start_instance("args", None, &[("i_load_1", Value::Real(80.0))]);
    inst.do_step(0.0, 0.1).unwrap();
    let soc = f.real(&inst, "soc");
    expect_error(
        inst.do_step(5.0, 0.1),
        &[
            "fmi2DoStep",
            "currentCommunicationPoint = 5",
            "ended at 0.1",
        ],
    );
    expect_error(inst.do_step(0.0, 0.1), &["currentCommunicationPoint = 0 "]);
    expect_error(
        inst.do_step(f64::NAN, 0.1),
        &["currentCommunicationPoint = NaN"],
    );
    expect_error(
        inst.do_step(0.1, 0.0),
        &["fmi2DoStep", "communicationStepSize = 0", "> 0"],
    );
    expect_error(inst.do_step(0.1, -0.1), &["communicationStepSize = -0.1"]);
    expect_error(
        inst.do_step(0.1, f64::NAN),
        &["communicationStepSize = NaN"],
    );
    expect_error(
        inst.do_step(0.1, f64::INFINITY),
        &["communicationStepSize = inf"],
    );
    assert_eq!(f.real(&inst, "soc"), soc, "refused steps changed nothing");
    // Accumulated floating-point time is accepted.
    assert_status(
        inst.do_step(0.1 + 1e-13, 0.1).unwrap(),
        OK,
        "a communication point off by rounding",
    );
    assert!(f.real(&inst, "soc") < soc);

    // The stop time of fmi2SetupExperiment.
    let inst = f.start_instance("stop", Some(1.0), &[]);
    let mut t = 0.0;
    for _ in 0..10 {
        inst.do_step(t, 0.1).unwrap();
        t += 0.1; // 0.9999999999999999 after ten steps: within the tolerance of the stop time
    }
    expect_error(
        inst.do_step(t, 0.1),
        &["fmi2DoStep", "past the stop time 1"],
    );
    assert_status(
        inst.terminate().unwrap(),
        OK,
        "fmi2Terminate after a refused step",
    );
    expect_error(
        f.instantiate("bad-stop").setup_experiment(2.0, Some(1.0)),
        &["fmi2SetupExperiment", "stopTime = 1", "startTime = 2"],
    );
    expect_error(
        f.instantiate("bad-start").setup_experiment(f64::NAN, None),
        &["fmi2SetupExperiment", "startTime = NaN"],
    );

    // A start time other than 0.
    let inst = f.instantiate("start-100");
    inst.setup_experiment(100.0, Some(110.0)).unwrap();
    inst.enter_initialization_mode().unwrap();
    f.set_real(&inst, "i_load_1", 80.0);
    inst.exit_initialization_mode().unwrap();
    expect_error(
        inst.do_step(0.0, 1.0),
        &["currentCommunicationPoint = 0", "ended at 100"],
    );
    for k in 0..10 {
        assert_status(
            inst.do_step(100.0 + k as f64, 1.0).unwrap(),
            OK,
            "fmi2DoStep from t = 100",
        );
    }
    assert_eq!(inst.last_successful_time().unwrap(), 110.0);
    expect_error(inst.do_step(110.0, 1.0), &["past the stop time 110"]);
    let soc_late = f.real(&inst, "soc");
    let early = f.start_instance("start-0", None, &[("i_load_1", Value::Real(80.0))]);
    for k in 0..10 {
        early.do_step(k as f64, 1.0).unwrap();
    }
    assert!(
        close(soc_late, f.real(&early, "soc"), 1e-12, 0.0),
        "the same 10 s from t = 100 and from t = 0"
    );
}

#[test]
fn unsupported_functions_refuse_with_a_message() {
    let f = battery();
    let inst = f.start_instance("unsupported", None, &[]);
    let api = &f.lib.api;
    let c = inst.raw();
    let vr = [f.vr("soc")];
    let order: [fmi2Integer; 1] = [1];
    let mut value = [0.0];
    // SAFETY: valid pointers of the sizes given.
    unsafe {
        assert_status(
            (api.get_directional_derivative)(
                c,
                vr.as_ptr(),
                1,
                vr.as_ptr(),
                1,
                value.as_ptr(),
                value.as_mut_ptr(),
            ),
            ERROR,
            "GetDirectionalDerivative",
        );
        expect_log(
            &inst,
            ERROR,
            &[
                "fmi2GetDirectionalDerivative",
                "providesDirectionalDerivative",
            ],
        );
        assert_status(
            (api.set_real_input_derivatives)(c, vr.as_ptr(), 1, order.as_ptr(), value.as_ptr()),
            ERROR,
            "SetRealInputDerivatives",
        );
        expect_log(&inst, ERROR, &["canInterpolateInputs"]);
        assert_status(
            (api.get_real_output_derivatives)(
                c,
                vr.as_ptr(),
                1,
                order.as_ptr(),
                value.as_mut_ptr(),
            ),
            ERROR,
            "GetRealOutputDerivatives",
        );
        expect_log(&inst, ERROR, &["maxOutputDerivativeOrder"]);
        assert_status((api.cancel_step)(c), ERROR, "CancelStep");
        expect_log(&inst, ERROR, &["canRunAsynchronuously"]);
        let mut status: fmi2Status = 0;
        assert_status(
            (api.get_status)(c, fmi2StatusKind_fmi2DoStepStatus, &mut status),
            DISCARD,
            "GetStatus",
        );
        let mut i: fmi2Integer = 0;
        assert_status(
            (api.get_integer_status)(c, fmi2StatusKind_fmi2DoStepStatus, &mut i),
            DISCARD,
            "GetIntegerStatus",
        );
        let mut s: fmi2String = std::ptr::null();
        assert_status(
            (api.get_string_status)(c, fmi2StatusKind_fmi2PendingStatus, &mut s),
            DISCARD,
            "GetStringStatus",
        );
        let mut r = 0.0;
        assert_status(
            (api.get_real_status)(c, fmi2StatusKind_fmi2LastSuccessfulTime, &mut r),
            OK,
            "GetRealStatus",
        );
    }
    assert_status(inst.do_step(0.0, 1.0).unwrap(), OK, "still stepping");
}

/// A Boolean set of more values than the stack buffers on either side of the ABI hold is
/// still one call that takes all values or none: a refused last value leaves the first 19
/// unapplied. And a long get reads them all.
#[test]
fn long_boolean_calls_are_all_or_nothing() {
    let f = battery();
    let inst = f.instantiate("long booleans");
    inst.setup_experiment(0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    let before = f.boolean(&inst, "stop_on_depletion");
    let mut vrs = vec![f.vr("stop_on_depletion"); 19];
    vrs.push(f.vr("depleted")); // an output: refused
    expect_error(
        inst.set_boolean(&vrs, &[!before; 20]),
        &["depleted", "cannot be set"],
    );
    assert_eq!(
        f.boolean(&inst, "stop_on_depletion"),
        before,
        "nothing applied"
    );
    let vrs = vec![f.vr("stop_on_depletion"); 20];
    inst.set_boolean(&vrs, &[!before; 20]).unwrap();
    let mut out = [before; 20];
    inst.get_boolean(&vrs, &mut out).unwrap();
    assert_eq!(out, [!before; 20]);
}
