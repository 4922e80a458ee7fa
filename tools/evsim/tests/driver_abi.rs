//! Driver.fmu through the C ABI of the packaged archive (dist/Driver.fmu): life cycle, the WLTC
//! read from the packaged resources/, custom traces good and bad, the resource location,
//! independent instances, wrong-state calls, refusals with their log lines, reset, FMU states
//! over a scripted WLTC, and the torque limiter's regeneration/brake switch.

mod common;

use common::*;
use fmi_import::md::Kind;
use fmi_import::{Instance, OK};
use std::path::{Path, PathBuf};

fn driver() -> &'static Fmu {
    fmu("Driver")
}

/// Enumeration values of `procedure` (1-based, interface.md order).
const WLTC: i32 = 1;
const CITY: i32 = 2;
const CUSTOM: i32 = 5;

/// The shipped trace as the test reads it from the extracted archive: (time s, speed km/h).
fn packaged_wltc() -> Vec<(f64, f64)> {
    let path = driver().dir.join("resources/wltc_class3b.csv");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (Driver.fmu must ship it)", path.display()));
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time_s,speed_kmh"), "{}", path.display());
    lines
        .map(|l| {
            let (t, v) = l.split_once(',').expect("two columns");
            (t.parse().unwrap(), v.parse().unwrap())
        })
        .collect()
}

/// A fresh directory for the custom traces of one test.
fn scratch_dir(test: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("driver-abi")
        .join(format!("{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

/// Instantiated and set up for a custom trace, ready for fmi2EnterInitializationMode.
fn custom_instance(name: &str, cycle_file: &str) -> Instance {
    let f = driver();
    let inst = f.instantiate(name);
    inst.setup_experiment(0.0, None).unwrap();
    f.set(&inst, "procedure", Value::Integer(CUSTOM));
    inst.set_string(f.vr("cycle_file"), cycle_file)
        .unwrap_or_else(|e| panic!("{e}"));
    inst
}

fn output_vrs() -> (Vec<u32>, Vec<u32>, Vec<u32>) {
    let f = driver();
    (
        f.vrs(&f.names(Causality::Output, Some(Kind::Real))),
        f.vrs(&f.names(Causality::Output, Some(Kind::Integer))),
        f.vrs(&f.names(Causality::Output, Some(Kind::Boolean))),
    )
}

/// Every output (Real, Integer, Boolean) as bits.
fn output_bits(inst: &Instance) -> Vec<u64> {
    let (r, i, b) = output_vrs();
    let mut bits: Vec<u64> = driver()
        .reals(inst, &r)
        .iter()
        .map(|x| x.to_bits())
        .collect();
    let mut ints = vec![0; i.len()];
    inst.get_integer(&i, &mut ints).unwrap();
    bits.extend(ints.iter().map(|&x| x as u32 as u64));
    let mut bools = vec![false; b.len()];
    inst.get_boolean(&b, &mut bools).unwrap();
    bits.extend(bools.iter().map(|&x| u64::from(x)));
    bits
}

/// Steps from communication point k0 h over n steps with the scripted vehicle: v = the v_ref
/// of the previous communication point (an ideal follower one step late), soc held. Returns
/// the outputs after each step.
fn run_follower(inst: &Instance, k0: usize, h: f64, n: usize) -> Vec<Vec<u64>> {
    let f = driver();
    let (v, v_ref) = ([f.vr("v")], [f.vr("v_ref")]);
    let mut trace = Vec::with_capacity(n);
    for k in k0..k0 + n {
        let previous = f.reals(inst, &v_ref);
        inst.set_real(&v, &previous).unwrap();
        assert_status(
            inst.do_step(k as f64 * h, h)
                .unwrap_or_else(|e| panic!("{e}")),
            OK,
            "fmi2DoStep",
        );
        trace.push(output_bits(inst));
    }
    trace
}

// ---- tests -------------------------------------------------------------------------------

#[test]
fn exports_guid_and_enumerations() {
    let f = driver();
    // SAFETY: both return static NUL-terminated strings.
    let platform = unsafe { std::ffi::CStr::from_ptr((f.lib.api.get_types_platform)()) };
    let version = unsafe { std::ffi::CStr::from_ptr((f.lib.api.get_version)()) };
    assert_eq!(platform.to_str().unwrap(), "default");
    assert_eq!(version.to_str().unwrap(), "2.0");
    assert_eq!(f.md.guid, "{2b1dae74-0e9b-4600-a96a-7bfaa66e6c9c}");
    let procedure = f.var("procedure").declared_type.clone().unwrap();
    assert_eq!(
        f.md.enumeration_names(&procedure).unwrap(),
        [
            "wltc",
            "city",
            "consecutive",
            "stp",
            "custom",
            "udds",
            "hwfet",
            "us06",
            "ftp75",
            "mct"
        ]
    );
    let stop_on = f.var("stop_on").declared_type.clone().unwrap();
    assert_eq!(
        f.md.enumeration_names(&stop_on).unwrap(),
        ["depletion", "break_off", "either"]
    );
    for name in ["v", "soc", "depleted"] {
        assert_eq!(f.var(name).causality, Causality::Input, "{name}");
    }
    for name in [
        "v_ref",
        "T_ref",
        "T_brake",
        "grade",
        "segment",
        "finished",
        "break_off",
    ] {
        assert_eq!(f.var(name).causality, Causality::Output, "{name}");
    }
}

/// The whole life cycle over one WLTC with the scripted follower; v_ref at every whole second
/// is the packaged trace (read here from the archive's resources/), v_ref(20 s) = 27.5 km/h.
#[test]
fn life_cycle_wltc_from_the_packaged_resources() {
    let f = driver();
    let trace = packaged_wltc();
    assert_eq!(trace.len(), 1801);
    assert_eq!(trace[20], (20.0, 27.5), "the GTR 15 value at 20 s");

    let inst = f.instantiate("driver");
    assert_status(
        inst.setup_experiment(0.0, Some(1800.0)).unwrap(),
        OK,
        "fmi2SetupExperiment",
    );
    f.set(&inst, "procedure", Value::Integer(WLTC));
    assert_status(
        inst.enter_initialization_mode().unwrap(),
        OK,
        "fmi2EnterInitializationMode",
    );
    assert_eq!(f.real(&inst, "v_ref"), 0.0);
    assert_status(
        inst.exit_initialization_mode().unwrap(),
        OK,
        "fmi2ExitInitializationMode",
    );
    let h = 0.1;
    let v_ref = f.vr("v_ref");
    let mut worst = 0.0f64;
    for k in 0..18_000usize {
        let t = (k + 1) as f64 * h;
        run_follower(&inst, k, h, 1);
        if (k + 1) % 10 == 0 {
            let (t_csv, kmh) = trace[(k + 1) / 10];
            assert_eq!(t_csv, ((k + 1) / 10) as f64);
            let got = f.reals(&inst, &[v_ref])[0];
            let want = kmh / 3.6;
            worst = worst.max((got - want).abs());
            // The driver keeps its own clock (internal steps summed), which drifts from the
            // master's k h by rounding, ~3e-11 s at 138 s: up to ~1e-11 m/s on the ramps.
            assert!(
                close(got, want, 1e-12, 1e-9),
                "v_ref({t}) = {got} m/s, trace {kmh} km/h = {want} m/s"
            );
            if t_csv == 20.0 {
                assert!(close(got, 27.5 / 3.6, 1e-14, 0.0), "v_ref(20 s) = {got}");
            }
        }
        if k == 5 {
            assert_eq!(f.real(&inst, "grade"), 0.0);
        }
        assert!(!f.boolean(&inst, "break_off"), "follower at t = {t}");
    }
    println!("WLTC: largest |v_ref - trace| at whole seconds {worst:.2e} m/s");
    assert!(f.boolean(&inst, "finished"));
    assert_eq!(f.real(&inst, "t_finished"), 1800.0);
    assert_eq!(f.integer(&inst, "segment"), 0);
    assert_eq!(f.real(&inst, "t_break_off"), -1.0);
    assert_eq!(f.real(&inst, "t_depleted"), -1.0);
    // The driven distance is the trapezoid of v over the steps, near the GTR's 23.27 km.
    let km = f.real(&inst, "distance") / 1000.0;
    assert!((km - 23.266).abs() < 0.05, "distance {km} km");
    expect_error(inst.do_step(1800.0, h), &["past the stop time 1800"]);
    assert_status(inst.terminate().unwrap(), OK, "fmi2Terminate");
    assert!(f.boolean(&inst, "finished"), "outputs after fmi2Terminate");
    assert!(
        inst.take_log().is_empty(),
        "nothing logged on a clean run with loggingOn = false"
    );
}

/// Every spelling of the resource location that importers send reaches the trace: the URI
/// as evsim writes it (`file:///C:/...` on Windows), with `localhost`, with one slash, with
/// the space unencoded, with the drive colon percent-encoded (`C%3A`), and the plain path.
/// The directory has a space and a percent sign in its name, so decoding is exercised too.
#[test]
fn resource_location_spellings_all_reach_the_packaged_trace() {
    let f = driver();
    let dir = scratch_dir("spellings").join("my fmu 100%");
    std::fs::create_dir_all(&dir).unwrap();
    let trace = "wltc_class3b.csv";
    std::fs::copy(f.dir.join("resources").join(trace), dir.join(trace)).unwrap();

    let uri = fmi_import::file_uri(&dir);
    let path = uri
        .strip_prefix("file:///")
        .unwrap_or_else(|| panic!("{uri}: not file:///"));
    assert!(uri.contains("my%20fmu%20100%25"), "{uri}");
    if cfg!(windows) {
        // The drive goes into the URI path, as Windows importers write it.
        assert_eq!(&path[1..2], ":", "{uri}");
    }
    let mut spellings = vec![
        uri.clone(),
        format!("file://localhost/{path}"),
        format!("FILE://LocalHost/{path}"),
        format!("file:/{path}"),
        uri.replace("%20", " "),
        // The plain absolute path (with its drive on Windows).
        std::path::absolute(&dir)
            .unwrap()
            .to_str()
            .unwrap()
            .to_string(),
    ];
    if cfg!(windows) {
        spellings.push(format!("file:///{}%3A{}", &path[..1], &path[2..]));
        spellings.push(format!("file:///{}%3a{}", &path[..1], &path[2..]));
    }
    for location in &spellings {
        let inst =
            Instance::instantiate(&f.lib, "spelling", &f.md.guid, Some(location), false, false)
                .unwrap_or_else(|e| panic!("{location}: {e}"));
        inst.setup_experiment(0.0, None).unwrap();
        f.set(&inst, "procedure", Value::Integer(WLTC));
        inst.enter_initialization_mode().unwrap();
        let status = inst
            .exit_initialization_mode()
            .unwrap_or_else(|e| panic!("resource location {location}: {e}"));
        assert_status(status, OK, location);
        // 20 s in: the trace's 27.5 km/h, so the file read is the one copied.
        run_follower(&inst, 0, 0.1, 200);
        assert!(
            close(f.real(&inst, "v_ref"), 27.5 / 3.6, 1e-12, 0.0),
            "{location}: v_ref(20 s) = {}",
            f.real(&inst, "v_ref")
        );
    }
}

/// No resource location: initialization fails and the message says why; a location without
/// the trace names the file.
#[test]
fn missing_resource_location_fails_initialization() {
    let f = driver();
    let inst = Instance::instantiate(&f.lib, "no-resources", &f.md.guid, None, false, false)
        .expect("a NULL resource location instantiates");
    inst.setup_experiment(0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    let msg = expect_error(
        inst.exit_initialization_mode(),
        &[
            "fmi2ExitInitializationMode",
            "resource location",
            "wltc_class3b.csv",
        ],
    );
    assert!(msg.contains("initialization failed"), "{msg}");
    expect_error(inst.do_step(0.0, 0.1), &["'error'"]);
    assert_status(inst.reset().unwrap(), OK, "fmi2Reset from the error state");

    // A Get in initialization mode initializes too, and fails the same way.
    inst.enter_initialization_mode().unwrap();
    let mut out = [0.0];
    expect_error(
        inst.get_real(&[f.vr("v_ref")], &mut out),
        &["resource location"],
    );

    // A resource location where the trace is not.
    let empty = scratch_dir("empty-resources");
    let uri = fmi_import::file_uri(&empty);
    let inst = Instance::instantiate(
        &f.lib,
        "wrong-resources",
        &f.md.guid,
        Some(&uri),
        false,
        false,
    )
    .unwrap();
    inst.enter_initialization_mode().unwrap();
    // The path as the FMU spells it: on Windows from the URI, with its drive and slashes.
    let dir_name = empty.file_name().unwrap().to_str().unwrap();
    expect_error(
        inst.exit_initialization_mode(),
        &["cannot read", dir_name, "wltc_class3b.csv"],
    );
}

#[test]
fn bad_custom_traces_fail_initialization_naming_file_and_line() {
    let f = driver();
    let dir = scratch_dir("bad-traces");
    let missing = dir.join("no-such-trace.csv").to_str().unwrap().to_string();
    let inst = custom_instance("missing", &missing);
    inst.enter_initialization_mode().unwrap();
    expect_error(
        inst.exit_initialization_mode(),
        &["fmi2ExitInitializationMode", "cycle_file", &missing],
    );

    let cases = [
        (
            "bad-header.csv",
            "# a custom trace\ntime,velocity\n0,0\n10,20\n",
            2,
            "bad header",
        ),
        (
            "not-a-number.csv",
            "time_s,speed_kmh\n0,0\n1,5\n2,fast\n3,0\n",
            4,
            "\"fast\" is not a number",
        ),
        (
            "time-not-increasing.csv",
            "time_s,speed_kmh\n0,0\n5,10\n5,12\n9,0\n",
            4,
            "not greater than the previous time",
        ),
        (
            "negative-speed.csv",
            "time_s,speed_mps\n0,0\n\n# slowing\n1,2\n2,-0.5\n",
            6,
            "speed -0.5 m/s is negative",
        ),
    ];
    for (file, text, line, what) in cases {
        let path = write(&dir, file, text);
        let inst = custom_instance(file, &path);
        inst.enter_initialization_mode().unwrap();
        let msg = expect_error(
            inst.exit_initialization_mode(),
            &[
                "fmi2ExitInitializationMode",
                &format!("{path}:{line}:"),
                what,
            ],
        );
        assert!(msg.contains("initialization failed"), "{msg}");
        expect_error(inst.do_step(0.0, 0.1), &["not allowed in state 'error'"]);
        // Corrected after a reset: the instance is usable again.
        inst.reset().unwrap();
        f.set(&inst, "procedure", Value::Integer(WLTC));
        inst.enter_initialization_mode().unwrap();
        assert_status(
            inst.exit_initialization_mode().unwrap(),
            OK,
            "after reset with the WLTC",
        );
    }
}

/// procedure = custom with the start value cycle_file = "": the parameter check's own message
/// (physics.rs Params::validate), not a failed read of a file named "".
#[test]
fn custom_procedure_without_a_cycle_file_is_refused_by_name() {
    let inst = custom_instance("no-file", "");
    inst.enter_initialization_mode().unwrap();
    expect_error(
        inst.exit_initialization_mode(),
        &["cycle_file = \"\"", "out of range", "custom"],
    );
}

/// A good custom trace with a grade column: v_ref and grade interpolate it, and the procedure
/// finishes at its end (repeat = false), then holds v_ref = 0.
#[test]
fn good_custom_trace_runs() {
    let f = driver();
    let dir = scratch_dir("good-trace");
    let text = "# ramp up, hold, ramp down\ntime_s,speed_kmh,grade_percent\n\
                0,0,0\n10,36,2\n30,36,2\n40,0,0\n";
    let path = write(&dir, "my trace.csv", text);
    let inst = custom_instance("custom", &path);
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    assert_eq!(inst.get_string(f.vr("cycle_file")).unwrap(), path);
    // Rows converted to SI (km/h -> m/s, percent -> rad = atan(percent / 100)), then
    // interpolated linearly (trace.rs: "the speed is linearly interpolated, and so is the grade").
    let want = |t: f64| -> (f64, f64) {
        let rad = |pct: f64| (pct / 100.0f64).atan();
        let pts = [
            (0.0, 0.0, rad(0.0)),
            (10.0, 10.0, rad(2.0)),
            (30.0, 10.0, rad(2.0)),
            (40.0, 0.0, rad(0.0)),
        ];
        if t >= 40.0 {
            return (0.0, 0.0);
        }
        let i = pts.iter().rposition(|p| p.0 <= t).unwrap();
        let (a, b) = (pts[i], pts[i + 1]);
        let x = (t - a.0) / (b.0 - a.0);
        (a.1 + x * (b.1 - a.1), a.2 + x * (b.2 - a.2))
    };
    let h = 0.5;
    for k in 0..100 {
        run_follower(&inst, k, h, 1);
        let t = (k + 1) as f64 * h;
        let (v_want, grade_want) = want(t);
        let v_ref = f.real(&inst, "v_ref");
        assert!(
            close(v_ref, v_want, 1e-12, 1e-12),
            "v_ref({t}) = {v_ref}, want {v_want}"
        );
        let grade = f.real(&inst, "grade");
        if t < 40.0 {
            assert!(
                close(grade, grade_want, 1e-12, 1e-15),
                "grade({t}) = {grade}, want {grade_want}"
            );
        }
        assert_eq!(f.boolean(&inst, "finished"), t >= 40.0, "finished at {t}");
    }
    assert_eq!(f.real(&inst, "t_finished"), 40.0);
    // The follower drove the trapezoid, one step late: 10 m/s x (30 - 10 + 10) s = 300 m.
    let s = f.real(&inst, "distance");
    assert!((s - 300.0).abs() < 1e-9, "distance {s} m");
}

#[test]
fn out_of_range_parameters_are_refused_with_the_variable_value_and_range() {
    let f = driver();
    let inst = f.instantiate("bad");
    let vr = |n: &str| [f.vr(n)];
    for phase in ["instantiated", "initialization mode"] {
        let m = expect_error(
            inst.set_real(&vr("T_f"), &[0.0]),
            &["T_f = 0", "out of range", "> 0"],
        );
        assert!(m.contains("fmi2SetReal"), "{m}");
        expect_error(
            inst.set_real(&vr("soc_regen"), &[2.0]),
            &["soc_regen = 2", "out of range", "<= 1"],
        );
        expect_error(
            inst.set_real(&vr("soc_regen"), &[-0.1]),
            &["soc_regen = -0.1", "out of range", ">= 0"],
        );
        expect_error(
            inst.set_real(&vr("ramp.accel"), &[0.0]),
            &["ramp.accel = 0", "out of range", "> 0"],
        );
        expect_error(
            inst.set_real(&vr("Kp"), &[f64::INFINITY]),
            &["Kp = inf", "finite"],
        );
        expect_error(
            inst.set_integer(&vr("procedure"), &[11]),
            &["procedure = 11", "mct"],
        );
        expect_error(
            inst.set_integer(&vr("stop_on"), &[0]),
            &["stop_on = 0", "depletion"],
        );
        expect_error(
            inst.set_real(&[f.vr("Kp"), f.vr("T_f")], &[10.0, 0.0]),
            &["T_f = 0"],
        );
        if phase == "instantiated" {
            inst.setup_experiment(0.0, None).unwrap();
            inst.enter_initialization_mode().unwrap();
        }
        assert_eq!(f.real(&inst, "T_f"), 0.01, "{phase}");
        assert_eq!(f.real(&inst, "soc_regen"), 0.96, "{phase}");
        assert_eq!(f.real(&inst, "ramp.accel"), 0.5, "{phase}");
        assert_eq!(f.real(&inst, "Kp"), 200.0, "{phase}");
        assert_eq!(f.integer(&inst, "procedure"), CITY, "{phase}");
    }
    assert_status(
        inst.exit_initialization_mode().unwrap(),
        OK,
        "exit after refusals",
    );
}

#[test]
fn nan_and_infinite_inputs_are_refused() {
    let f = driver();
    let inst = f.start_instance("nan", None, &[("procedure", Value::Integer(WLTC))]);
    f.set_real(&inst, "v", 3.0);
    f.set_real(&inst, "soc", 0.7);
    let vr = |n: &str| [f.vr(n)];
    expect_error(
        inst.set_real(&vr("v"), &[f64::NAN]),
        &["fmi2SetReal", "v = NaN", "not a finite number"],
    );
    expect_error(
        inst.set_real(&vr("v"), &[f64::NEG_INFINITY]),
        &["v = -inf", "not a finite number"],
    );
    expect_error(
        inst.set_real(&vr("soc"), &[f64::INFINITY]),
        &["soc = inf", "not a finite number"],
    );
    assert_eq!(f.real(&inst, "v"), 3.0, "the held input is kept");
    assert_eq!(f.real(&inst, "soc"), 0.7);
    inst.do_step(0.0, 1.0).unwrap();
    for name in f.names(Causality::Output, Some(Kind::Real)) {
        assert!(f.real(&inst, name).is_finite(), "{name}");
    }
}

/// fmi2Reset from the error state (the custom procedure with a missing cycle file fails
/// initialization) restores every start value, the String cycle_file too. (Reset from the
/// other states: abi_conformance.rs.)
#[test]
fn reset_from_the_error_state_restores_every_start_value() {
    let f = driver();
    let fresh_values = {
        let fresh = f.instantiate("fresh");
        fresh.enter_initialization_mode().unwrap();
        f.all_values(&fresh)
    };
    let inst = f.instantiate("reset");
    inst.setup_experiment(0.0, Some(500.0)).unwrap();
    f.set(&inst, "Kp", Value::Real(150.0));
    f.set(&inst, "procedure", Value::Integer(CUSTOM));
    inst.set_string(f.vr("cycle_file"), "/no/such/file.csv")
        .unwrap();
    inst.enter_initialization_mode().unwrap();
    expect_error(inst.exit_initialization_mode(), &["/no/such/file.csv"]);
    assert_status(inst.reset().unwrap(), OK, "fmi2Reset");
    expect_error(inst.do_step(0.0, 0.1), &["'instantiated'"]);
    inst.enter_initialization_mode().unwrap();
    for ((name, a), (_, b)) in f.all_values(&inst).iter().zip(&fresh_values) {
        assert_eq!(
            a, b,
            "from error: {name} after fmi2Reset differs from a fresh instance"
        );
    }
    assert_eq!(
        inst.get_string(f.vr("cycle_file")).unwrap(),
        "",
        "from error: cycle_file after fmi2Reset"
    );
    inst.exit_initialization_mode().unwrap();
    let fresh = f.start_instance("fresh", None, &[]);
    assert!(
        run_follower(&inst, 0, 0.5, 1200) == run_follower(&fresh, 0, 0.5, 1200),
        "from error: run after reset (no stop time left over either)"
    );
}

/// 900 s of a WLTC with the scripted follower, the state taken, on to 1800 s; restored, on to
/// 1800 s again: bitwise the same outputs. Likewise through serialization, into this instance
/// and into a fresh one.
#[test]
fn fmu_state_get_set_and_serialization_give_bitwise_equal_continuations() {
    let f = driver();
    let params = [
        ("procedure", Value::Integer(WLTC)),
        ("soc", Value::Real(0.8)),
    ];
    let inst = f.start_instance("state", Some(1800.0), &params);
    let h = 0.1;
    run_follower(&inst, 0, h, 9000);
    let k1 = 9000;
    let state = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&state).unwrap();
    assert_eq!(
        bytes,
        inst.serialize_fmu_state(&state).unwrap(),
        "serialization is deterministic"
    );
    let first = run_follower(&inst, k1, h, 9000);
    assert!(f.boolean(&inst, "finished"));
    assert_status(inst.set_fmu_state(&state).unwrap(), OK, "fmi2SetFMUstate");
    assert!(!f.boolean(&inst, "finished"), "back at 900 s");
    expect_error(
        inst.do_step(1800.0, h),
        &["currentCommunicationPoint = 1800", "ended at 900"],
    );
    let second = run_follower(&inst, k1, h, 9000);
    assert!(
        first == second,
        "continuation after fmi2SetFMUstate differs"
    );

    let back = inst.deserialize_fmu_state(&bytes).unwrap();
    inst.set_fmu_state(&back).unwrap();
    assert!(
        run_follower(&inst, k1, h, 9000) == first,
        "deserialized into the same instance"
    );

    // A fresh instance with other parameters, and no resource location at all: the state
    // carries the parameters, the traces and the stop time.
    let fresh = Instance::instantiate(&f.lib, "fresh", &f.md.guid, None, false, false).unwrap();
    f.set_real(&fresh, "Kp", 1.0);
    let s = fresh.deserialize_fmu_state(&bytes).unwrap();
    assert_status(
        fresh.set_fmu_state(&s).unwrap(),
        OK,
        "fmi2SetFMUstate into a fresh instance",
    );
    assert_eq!(f.real(&fresh, "Kp"), 200.0);
    assert_eq!(f.integer(&fresh, "procedure"), WLTC);
    assert!(
        run_follower(&fresh, k1, h, 9000) == first,
        "deserialized into a fresh instance"
    );
    expect_error(fresh.do_step(1800.0, h), &["past the stop time 1800"]);

    // Foreign blobs are refused.
    let vehicle = fmu("Vehicle");
    let v = vehicle.start_instance("vehicle", None, &[]);
    let v_state = v.get_fmu_state().unwrap();
    let v_bytes = v.serialize_fmu_state(&v_state).unwrap();
    expect_error(
        inst.deserialize_fmu_state(&v_bytes),
        &["fmi2DeSerializeFMUstate", &vehicle.md.guid, &f.md.guid],
    );
    let mut corrupted = bytes.clone();
    corrupted[bytes.len() / 3] ^= 0x21;
    expect_error(inst.deserialize_fmu_state(&corrupted), &["checksum"]);

    inst.free_fmu_state(state).unwrap();
    inst.free_fmu_state(back).unwrap();
    fresh.free_fmu_state(s).unwrap();
    v.free_fmu_state(v_state).unwrap();
}

/// The limiter of model.md section 4 through the outputs (T_ref and T_brake feed through from
/// soc and v): a negative request regenerates below soc_regen and brakes at or above it.
#[test]
fn torque_limiter_switches_regeneration_to_brake_at_soc_regen() {
    let f = driver();
    for (soc_regen, gain) in [(0.96, 2.0), (0.5, 3.5)] {
        let inst = f.start_instance(
            "limiter",
            None,
            &[
                ("procedure", Value::Integer(WLTC)),
                ("soc_regen", Value::Real(soc_regen)),
                ("brake_gain", Value::Real(gain)),
            ],
        );
        // v_ref = 0 for the first 11 s of the WLTC: a moving car gives a negative request.
        f.set_real(&inst, "v", 1.0);
        let request = f.real(&inst, "T_request");
        assert!(
            request < 0.0,
            "request {request} for v = 1 m/s above v_ref = 0"
        );
        let below = soc_regen - 1e-9;
        let cases = [
            (0.0, true),
            (below, true),
            (soc_regen, false),
            (soc_regen + 1e-9, false),
            (1.0, false),
        ];
        for (soc, regenerates) in cases {
            f.set_real(&inst, "soc", soc);
            let (t_ref, t_brake) = (f.real(&inst, "T_ref"), f.real(&inst, "T_brake"));
            assert_eq!(
                f.real(&inst, "T_request"),
                request,
                "soc does not change the request"
            );
            if regenerates {
                assert_eq!(
                    (t_ref, t_brake),
                    (request, 0.0),
                    "soc {soc} < soc_regen {soc_regen}"
                );
            } else {
                assert_eq!(
                    (t_ref, t_brake),
                    (0.0, -request * gain),
                    "soc {soc} >= soc_regen {soc_regen}"
                );
            }
        }
        // Through a step too: brake at full charge, regeneration once the SOC is below.
        f.set_real(&inst, "soc", 1.0);
        inst.do_step(0.0, 1.0).unwrap();
        assert_eq!(f.real(&inst, "T_ref"), 0.0);
        assert!(f.real(&inst, "T_brake") > 0.0);
        f.set_real(&inst, "soc", below);
        inst.do_step(1.0, 1.0).unwrap();
        assert!(f.real(&inst, "T_ref") < 0.0);
        assert_eq!(f.real(&inst, "T_brake"), 0.0);

        // A positive request drives whatever the SOC (a car standing while the trace moves
        // off at 12 s).
        let drive = f.start_instance(
            "drive",
            None,
            &[
                ("procedure", Value::Integer(WLTC)),
                ("soc_regen", Value::Real(soc_regen)),
                ("brake_gain", Value::Real(gain)),
            ],
        );
        let mut t = 0.0;
        while f.real(&drive, "v_ref") == 0.0 {
            drive.do_step(t, 0.5).unwrap();
            t += 0.5;
        }
        let inst = drive;
        for soc in [0.0, soc_regen, 1.0] {
            f.set_real(&inst, "soc", soc);
            let (t_ref, t_brake) = (f.real(&inst, "T_ref"), f.real(&inst, "T_brake"));
            assert!(
                t_ref > 0.0 && t_brake == 0.0,
                "drive at soc {soc}: {t_ref}, {t_brake}"
            );
            assert_eq!(t_ref, f.real(&inst, "T_request"));
        }
    }
}
