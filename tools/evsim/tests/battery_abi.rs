//! Battery.fmu through the C ABI of the packaged archive (dist/Battery.fmu): life cycle, the
//! closed-form reference, independent instances, refusals with their log lines, reset, FMU
//! states, end of discharge, step arguments, and a timing print (`-- --nocapture`).

mod common;

use common::*;
use fmi_import::md::Kind;
use fmi_import::{Instance, DISCARD, ERROR, OK};
use fmi_sys::fmi2::*;
use std::ffi::CString;
use std::time::Instant;

fn battery() -> &'static Fmu {
    fmu("Battery")
}

// ---- the closed-form reference (model.md section 1), from the modelDescription start values ----

/// Pack-level parameters computed from the per-cell start values of the modelDescription.
#[derive(Clone, Debug)]
struct Pack {
    n_s: f64,
    soc_0: f64,
    /// Q, C
    q: f64,
    r_series: f64,
    r_ts: f64,
    c_ts: f64,
    r_tl: f64,
    c_tl: f64,
    r_cable: f64,
    /// P_LV / eta_dcdc + P_HV, W (aux.t_on = 0)
    p_aux: f64,
    a: [f64; 4],
    x_mean: f64,
    x_scale: f64,
}

impl Pack {
    /// From the start values, with some of them replaced.
    fn from_start_values(f: &Fmu, overrides: &[(&str, f64)]) -> Pack {
        let p = |name: &str| {
            overrides
                .iter()
                .find(|(n, _)| *n == name)
                .map_or_else(|| f.start_real(name), |(_, v)| *v)
        };
        assert_eq!(
            p("aux.t_on"),
            0.0,
            "the reference assumes the auxiliaries on from t = 0"
        );
        let (n_s, n_p) = (p("N_s"), p("N_p"));
        let ratio = n_s / n_p;
        Pack {
            n_s,
            soc_0: p("soc_0"),
            // cell.capacity is declared in C (displayUnit A.h).
            q: n_p * p("cell.capacity"),
            r_series: ratio * p("cell.R_series"),
            r_ts: ratio * p("cell.R_ts"),
            c_ts: p("cell.C_ts") / ratio,
            r_tl: ratio * p("cell.R_tl"),
            c_tl: p("cell.C_tl") / ratio,
            r_cable: p("cable.resistivity") * p("cable.length") / p("cable.area"),
            p_aux: p("aux.P_LV") / p("aux.eta_dcdc") + p("aux.P_HV"),
            a: [p("ocv.a0"), p("ocv.a1"), p("ocv.a2"), p("ocv.a3")],
            x_mean: p("ocv.x_mean"),
            x_scale: p("ocv.x_scale"),
        }
    }

    fn ocv(&self, soc: f64) -> f64 {
        let x = (soc - self.x_mean) / self.x_scale;
        self.n_s * (self.a[0] * (self.a[1] * x).exp() + self.a[2] * (self.a[3] * x).exp())
    }

    /// The bus loop v_bus = v_term - i R_cable with i = i_load + p_aux / v_bus: the high root of
    /// v^2 - (e - i_load R) v + p_aux R = 0, R = R_series + R_cable, e = OCV - v_ts - v_tl.
    /// Returns (v_bus, i_aux, i, v_terminal).
    fn bus(&self, soc: f64, v_ts: f64, v_tl: f64, i_load: f64) -> (f64, f64, f64, f64) {
        let r = self.r_series + self.r_cable;
        let e = self.ocv(soc) - v_ts - v_tl;
        let b = e - i_load * r;
        let v_bus = 0.5 * (b + (b * b - 4.0 * self.p_aux * r).sqrt());
        let i_aux = self.p_aux / v_bus;
        let i = i_load + i_aux;
        (v_bus, i_aux, i, e - i * self.r_series)
    }
}

/// Names of the outputs the reference gives, in the order of `Ref::point`.
const REF_NAMES: [&str; 12] = [
    "soc",
    "v_ocv",
    "v_terminal",
    "v_bus",
    "i_batt",
    "i_aux",
    "E_ocv",
    "E_loss_internal",
    "E_loss_cable",
    "E_aux",
    "E_load",
    "E_rc_stored",
];

/// (1 - exp(-z)) / z
fn mean_decay(z: f64) -> f64 {
    if z == 0.0 {
        1.0
    } else {
        -(-z).exp_m1() / z
    }
}

/// The pack state of the reference.
#[derive(Clone, Debug)]
struct Ref {
    pack: Pack,
    soc: f64,
    v_ts: f64,
    v_tl: f64,
    e_ocv: f64,
    e_loss_internal: f64,
    e_loss_cable: f64,
    e_aux: f64,
    e_load: f64,
}

impl Ref {
    fn new(pack: Pack) -> Ref {
        Ref {
            soc: pack.soc_0,
            pack,
            v_ts: 0.0,
            v_tl: 0.0,
            e_ocv: 0.0,
            e_loss_internal: 0.0,
            e_loss_cable: 0.0,
            e_aux: 0.0,
            e_load: 0.0,
        }
    }

    /// Outputs at this instant with the load current `i_load`.
    fn point(&self, i_load: f64) -> [f64; 12] {
        let p = &self.pack;
        let (v_bus, i_aux, i, v_terminal) = p.bus(self.soc, self.v_ts, self.v_tl, i_load);
        let e_rc = 0.5 * p.c_ts * self.v_ts * self.v_ts + 0.5 * p.c_tl * self.v_tl * self.v_tl;
        [
            self.soc,
            p.ocv(self.soc),
            v_terminal,
            v_bus,
            i,
            i_aux,
            self.e_ocv,
            self.e_loss_internal,
            self.e_loss_cable,
            self.e_aux,
            self.e_load,
            e_rc,
        ]
    }

    /// Advances by `h` with the pack current of the bus solution at the start held (the FMU's
    /// documented scheme for one internal step): SOC linear, each RC voltage an exponential step
    /// response, every energy its exact integral. With p_aux = 0 the current is the load current
    /// and one call over [0, t] is the exact solution at t.
    fn advance(&mut self, i_load: f64, h: f64) {
        let p = self.pack.clone();
        let (_, i_aux, i, _) = p.bus(self.soc, self.v_ts, self.v_tl, i_load);
        // OCV along the linear SOC: sum of a_k exp(b_k x0) exp(-rate_k t).
        let x0 = (self.soc - p.x_mean) / p.x_scale;
        let dx_dt = -i / (p.q * p.x_scale);
        let ocv_integral: f64 = [(p.a[0], p.a[1]), (p.a[2], p.a[3])]
            .iter()
            .map(|&(amp, k)| p.n_s * amp * (k * x0).exp() * h * mean_decay(-k * dx_dt * h))
            .sum();
        // RC pair: v(t) = v_inf + d exp(-t / tau).
        let rc = |v0: f64, r: f64, c: f64| {
            let (tau, v_inf) = (r * c, i * r);
            let d = v0 - v_inf;
            let z = h / tau;
            let v_end = v_inf + d * (-z).exp();
            let integral = h * (v_inf + d * mean_decay(z));
            let loss = h
                * (v_inf * v_inf + 2.0 * v_inf * d * mean_decay(z) + d * d * mean_decay(2.0 * z))
                / r;
            (v_end, integral, loss)
        };
        let (ts_end, ts_int, ts_loss) = rc(self.v_ts, p.r_ts, p.c_ts);
        let (tl_end, tl_int, tl_loss) = rc(self.v_tl, p.r_tl, p.c_tl);
        let v_bus_integral = ocv_integral - i * (p.r_series + p.r_cable) * h - ts_int - tl_int;
        self.e_ocv += i * ocv_integral;
        self.e_loss_internal += i * i * p.r_series * h + ts_loss + tl_loss;
        self.e_loss_cable += i * i * p.r_cable * h;
        self.e_aux += i_aux * v_bus_integral;
        self.e_load += i_load * v_bus_integral;
        self.soc -= i * h / p.q;
        self.v_ts = ts_end;
        self.v_tl = tl_end;
    }
}

/// Communication points as FMPy computes them: t_k = start + k h.
fn grid(h: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|k| k as f64 * h).collect()
}

/// Checks one communication point; returns the largest relative deviation.
#[track_caller]
fn assert_point(got: &[f64], want: &[f64; 12], t: f64, what: &str) -> f64 {
    let mut worst = 0.0f64;
    for (k, name) in REF_NAMES.iter().enumerate() {
        if want[k] != 0.0 {
            worst = worst.max((got[k] - want[k]).abs() / want[k].abs());
        }
        assert!(
            close(got[k], want[k], 1e-9, 1e-12),
            "{what}: {name} at t = {t}: FMU {} vs closed form {} (rel {:.3e})",
            got[k],
            want[k],
            (got[k] - want[k]).abs() / want[k].abs().max(1e-300)
        );
    }
    worst
}

/// Runs `i_load_1 = i_load` with the given parameters through the ABI on `grid`, comparing with
/// the reference at every communication point. Returns the last outputs.
fn run_against_reference(
    inst: &Instance,
    reference: &mut Ref,
    i_load: f64,
    points: &[f64],
    what: &str,
) -> Vec<f64> {
    let f = battery();
    let vrs = f.vrs(&REF_NAMES);
    let mut got = f.reals(inst, &vrs);
    let mut worst = assert_point(&got, &reference.point(i_load), 0.0, what);
    for w in points.windows(2) {
        let (t, h) = (w[0], w[1] - w[0]);
        assert!(
            h <= f.start_real("solver.max_step"),
            "one internal step per communication step"
        );
        assert_status(
            inst.do_step(t, h).unwrap_or_else(|e| panic!("{e}")),
            OK,
            "fmi2DoStep",
        );
        reference.advance(i_load, h);
        got = f.reals(inst, &vrs);
        worst = worst.max(assert_point(&got, &reference.point(i_load), w[1], what));
    }
    println!(
        "{what}: largest relative deviation from the closed form {worst:.2e} (tolerance 1e-9)"
    );
    got
}

// ---- tests -------------------------------------------------------------------------------

#[test]
fn exports_types_platform_and_version() {
    let f = battery();
    assert_eq!(fmi_import::FUNCTION_NAMES.len(), 34);
    // SAFETY: only symbol lookups, no calls.
    let raw = unsafe { libloading::Library::new(&f.so) }.unwrap();
    for name in fmi_import::FUNCTION_NAMES {
        let symbol = unsafe { raw.get::<*const ()>(format!("{name}\0").as_bytes()) };
        assert!(
            symbol.is_ok(),
            "{name} is not exported by {}",
            f.so.display()
        );
    }
    // SAFETY: both return static NUL-terminated strings.
    let platform = unsafe { std::ffi::CStr::from_ptr((f.lib.api.get_types_platform)()) };
    let version = unsafe { std::ffi::CStr::from_ptr((f.lib.api.get_version)()) };
    assert_eq!(platform.to_str().unwrap(), "default");
    assert_eq!(version.to_str().unwrap(), "2.0");
    assert_eq!(f.md.guid, "{a8e94e2f-e0d6-4d10-b536-3060ffb2d996}");
}

/// The whole life cycle with i_load_1 = 120 A for 600 s at 0.1 s, against the closed form
/// (the same scenario as tests/test_battery.py through FMPy).
#[test]
fn life_cycle_constant_load_matches_closed_form() {
    let f = battery();
    let inst = f.instantiate("battery");
    assert_status(
        inst.setup_experiment(0.0, Some(600.0)).unwrap(),
        OK,
        "fmi2SetupExperiment",
    );
    assert_status(
        inst.enter_initialization_mode().unwrap(),
        OK,
        "fmi2EnterInitializationMode",
    );
    f.set_real(&inst, "i_load_1", 120.0);
    // Calculated parameters in initialization mode.
    let e_nom = 42.0 * 48.0 * 2.9 * 3600.0 * 3.6;
    assert!(
        close(f.real(&inst, "E_nom"), e_nom, 1e-12, 0.0),
        "E_nom = {}",
        f.real(&inst, "E_nom")
    );
    assert!(close(
        f.real(&inst, "cable.resistance"),
        1.68e-8 * 8.0 / 95e-6,
        1e-12,
        0.0
    ));
    assert_status(
        inst.exit_initialization_mode().unwrap(),
        OK,
        "fmi2ExitInitializationMode",
    );

    let mut reference = Ref::new(Pack::from_start_values(f, &[]));
    let last = run_against_reference(
        &inst,
        &mut reference,
        120.0,
        &grid(0.1, 6000),
        "120 A, aux on",
    );
    // After 600 s at ~120.6 A: SOC down by ~0.144.
    assert!((0.85..0.86).contains(&last[0]), "soc = {}", last[0]);
    assert!(!f.boolean(&inst, "depleted"));
    assert_eq!(f.real(&inst, "t_depleted"), -1.0);
    // The energy balance closes.
    let e = |n: &str| f.real(&inst, n);
    let balance =
        e("E_loss_internal") + e("E_loss_cable") + e("E_aux") + e("E_load") + e("E_rc_stored");
    assert!(
        close(e("E_ocv"), balance, 1e-9, 0.0),
        "E_ocv {} vs sum {balance}",
        e("E_ocv")
    );
    assert_status(inst.terminate().unwrap(), OK, "fmi2Terminate");
    let soc = f.real(&inst, "soc");
    assert_eq!(soc, last[0], "outputs readable after fmi2Terminate");
    assert!(
        inst.take_log().is_empty(),
        "nothing logged on a clean run with loggingOn = false"
    );
    drop(inst); // fmi2FreeInstance
}

/// Without auxiliaries the pack current is the load current and the closed form at t is exact
/// over [0, t], independent of the stepping.
#[test]
fn closed_form_without_auxiliaries_is_exact() {
    let f = battery();
    let inst = f.start_instance(
        "no-aux",
        None,
        &[
            ("aux.P_LV", Value::Real(0.0)),
            ("i_load_1", Value::Real(70.0)),
            ("i_load_2", Value::Real(50.0)),
        ],
    );
    let pack = Pack::from_start_values(f, &[("aux.P_LV", 0.0)]);
    let vrs = f.vrs(&REF_NAMES);
    let points = grid(0.1, 6000);
    let mut worst = 0.0f64;
    for w in points.windows(2) {
        inst.do_step(w[0], w[1] - w[0]).unwrap();
        let mut exact = Ref::new(pack.clone());
        exact.advance(120.0, w[1]);
        worst = worst.max(assert_point(
            &f.reals(&inst, &vrs),
            &exact.point(120.0),
            w[1],
            "no aux, exact",
        ));
    }
    println!("120 A, no aux: largest relative deviation from the exact solution {worst:.2e} (tolerance 1e-9)");
    assert_eq!(f.real(&inst, "E_aux"), 0.0);
}

/// Inputs of the multi-step scenarios: a deterministic load profile.
fn load_at(t: f64) -> f64 {
    90.0 + 60.0 * (0.05 * t).sin() - 30.0 * (0.013 * t).cos()
}

fn output_vrs() -> Vec<u32> {
    let f = battery();
    f.vrs(&f.names(Causality::Output, Some(Kind::Real)))
}

/// Steps `inst` from communication point k0 h over n steps of h (t_k = k h, as FMPy computes
/// them) with the load profile; returns the bits of every Real output (and `depleted`) after
/// each step.
fn run_profile(inst: &Instance, k0: usize, h: f64, n: usize) -> Vec<Vec<u64>> {
    let f = battery();
    let vrs = output_vrs();
    let i1 = [f.vr("i_load_1"), f.vr("i_load_2")];
    let mut trace = Vec::with_capacity(n);
    for k in k0..k0 + n {
        let t = k as f64 * h;
        inst.set_real(&i1, &[load_at(t), 0.25 * load_at(t + 7.0)])
            .unwrap();
        assert_status(
            inst.do_step(t, h).unwrap_or_else(|e| panic!("{e}")),
            OK,
            "fmi2DoStep",
        );
        let mut row: Vec<u64> = f.reals(inst, &vrs).iter().map(|v| v.to_bits()).collect();
        row.push(u64::from(f.boolean(inst, "depleted")));
        trace.push(row);
    }
    trace
}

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

/// fmi2Reset from the error state (a load beyond what the pack can deliver) restores every
/// start value; fmi2SetFMUstate brings an instance back from that state. (Reset from the other
/// states: abi_conformance.rs.)
#[test]
fn reset_from_the_error_state_restores_every_start_value() {
    let f = battery();
    let fresh_values = {
        let fresh = f.instantiate("fresh");
        fresh.enter_initialization_mode().unwrap();
        f.all_values(&fresh)
    };
    let changed: Vec<(&str, Value)> = vec![
        ("N_p", Value::Integer(24)),
        ("soc_0", Value::Real(0.6)),
        ("aux.P_LV", Value::Real(400.0)),
        ("i_load_1", Value::Real(150.0)),
    ];
    let inst = f.start_instance("reset", Some(50.0), &changed);
    for j in 0..100 {
        inst.do_step(j as f64 * 0.1, 0.1).unwrap();
    }
    let before = inst.get_fmu_state().unwrap();
    let soc = f.real(&inst, "soc");
    f.set_real(&inst, "i_load_1", 1e5);
    expect_error(
        inst.do_step(100.0 * 0.1, 0.1),
        &[
            "fmi2DoStep",
            "integration failed",
            "beyond the deliverable power",
        ],
    );
    expect_error(
        inst.do_step(100.0 * 0.1, 0.1),
        &["not allowed in state 'error'"],
    );
    expect_error(inst.terminate(), &["'error'"]);
    // fmi2SetFMUstate is allowed in the error state and brings the instance back.
    assert_status(
        inst.set_fmu_state(&before).unwrap(),
        OK,
        "fmi2SetFMUstate in the error state",
    );
    assert_eq!(f.real(&inst, "soc"), soc);
    assert_status(
        inst.do_step(100.0 * 0.1, 0.1).unwrap(),
        OK,
        "stepping after the rollback",
    );
    f.set_real(&inst, "i_load_1", 1e5);
    expect_error(inst.do_step(101.0 * 0.1, 0.1), &["integration failed"]);
    inst.free_fmu_state(before).unwrap();

    assert_status(inst.reset().unwrap(), OK, "fmi2Reset");
    expect_error(inst.do_step(0.0, 0.1), &["'instantiated'"]);
    inst.enter_initialization_mode().unwrap();
    for ((name, a), (_, b)) in f.all_values(&inst).iter().zip(&fresh_values) {
        assert_eq!(
            a, b,
            "from error: {name} after fmi2Reset differs from a fresh instance"
        );
    }
    inst.exit_initialization_mode().unwrap();
    let fresh = f.start_instance("fresh", None, &[]);
    assert!(
        run_profile(&inst, 0, 1.0, 60) == run_profile(&fresh, 0, 1.0, 60),
        "from error: run after reset"
    );
}

/// The outputs after each of `n` steps of 0.1 s from communication point `k1` with the load profile.
fn continue_from(inst: &Instance, k1: usize, n: usize) -> Vec<Vec<u64>> {
    run_profile(inst, k1, 0.1, n)
}

#[test]
fn fmu_state_get_set_gives_bitwise_equal_continuations() {
    let f = battery();
    let inst = f.start_instance("state", None, &[("soc_0", Value::Real(0.9))]);
    run_profile(&inst, 0, 0.1, 300);
    let (k1, k2) = (300, 600);
    let state = inst.get_fmu_state().unwrap();
    let first = continue_from(&inst, k1, 300);
    assert_status(inst.set_fmu_state(&state).unwrap(), OK, "fmi2SetFMUstate");
    // Time went back to t1 = 30 s with the state.
    expect_error(
        inst.do_step(k2 as f64 * 0.1, 0.1),
        &[
            "currentCommunicationPoint = 60",
            "previous step, which ended at 30",
        ],
    );
    let second = continue_from(&inst, k1, 300);
    assert!(
        first == second,
        "continuation after fmi2SetFMUstate differs"
    );
    // Overwriting a state in place (fmi2GetFMUstate with *FMUstate != NULL).
    let mut handle = state.as_raw();
    let c = inst.raw();
    // SAFETY: a handle of this instance.
    unsafe {
        assert_status(
            (f.lib.api.get_fmu_state)(c, &mut handle),
            OK,
            "GetFMUstate into an existing state",
        )
    };
    assert_eq!(handle, state.as_raw(), "the existing state is reused");
    inst.set_fmu_state(&state).unwrap();
    // Accepted at t2 only if the overwritten state is the one at t2.
    let third = continue_from(&inst, k2, 50);
    assert_eq!(third.len(), 50);

    // A state of another instance is refused.
    let other = f.start_instance("other", None, &[]);
    expect_error(
        other.set_fmu_state(&state),
        &["fmi2SetFMUstate", "not created by this instance"],
    );
    assert_status(inst.free_fmu_state(state).unwrap(), OK, "fmi2FreeFMUstate");
    // SAFETY: NULL and a pointer to NULL are no-ops.
    unsafe {
        assert_status(
            (f.lib.api.free_fmu_state)(c, std::ptr::null_mut()),
            OK,
            "FreeFMUstate(NULL)",
        );
        let mut null_state: fmi2FMUstate = std::ptr::null_mut();
        assert_status(
            (f.lib.api.free_fmu_state)(c, &mut null_state),
            OK,
            "FreeFMUstate(&NULL)",
        );
        (f.lib.api.free_instance)(std::ptr::null_mut());
    }
    assert_status(
        inst.do_step((k2 + 50) as f64 * 0.1, 0.1).unwrap(),
        OK,
        "still stepping",
    );
}

/// The blob with its GUID replaced (and the checksum made valid again), per the layout in
/// fmi-export/src/blob.rs: magic(8) | format u32 | guid len u16 | guid | payload len u64 |
/// payload | FNV-1a 64.
fn with_guid(blob: &[u8], guid: &str) -> Vec<u8> {
    assert_eq!(&blob[..8], b"EVSIMFMU");
    let glen = u16::from_le_bytes([blob[12], blob[13]]) as usize;
    let mut out = blob[..12].to_vec();
    out.extend_from_slice(&(guid.len() as u16).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&blob[14 + glen..blob.len() - 8]);
    let sum = packaging::dist::fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

#[test]
fn serialized_fmu_state_round_trips_and_bad_blobs_are_refused() {
    let f = battery();
    let inst = f.start_instance(
        "ser",
        None,
        &[("soc_0", Value::Real(0.95)), ("N_p", Value::Integer(40))],
    );
    run_profile(&inst, 0, 0.1, 200);
    let k1 = 200;
    let state = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&state).unwrap();
    assert_eq!(
        bytes,
        inst.serialize_fmu_state(&state).unwrap(),
        "serialization is deterministic"
    );
    let reference = continue_from(&inst, k1, 200);

    // Into the same instance.
    let back = inst.deserialize_fmu_state(&bytes).unwrap();
    inst.set_fmu_state(&back).unwrap();
    assert!(
        continue_from(&inst, k1, 200) == reference,
        "deserialized into the same instance"
    );

    // Into a fresh instance (instantiated only, default parameters): the state carries all.
    let fresh = f.instantiate("fresh");
    let s = fresh.deserialize_fmu_state(&bytes).unwrap();
    assert_status(
        fresh.set_fmu_state(&s).unwrap(),
        OK,
        "fmi2SetFMUstate into a fresh instance",
    );
    assert_eq!(f.integer(&fresh, "N_p"), 40);
    assert!(
        continue_from(&fresh, k1, 200) == reference,
        "deserialized into a fresh instance"
    );

    // Bad blobs, refused with a message; the instance stays usable.
    let other = f.start_instance("other", None, &[]);
    expect_error(
        other.deserialize_fmu_state(&bytes[..bytes.len() - 1]),
        &["fmi2DeSerializeFMUstate", "truncated"],
    );
    expect_error(other.deserialize_fmu_state(&bytes[..20]), &["truncated"]);
    expect_error(other.deserialize_fmu_state(&[]), &["truncated"]);
    let mut corrupted = bytes.clone();
    let mid = bytes.len() / 2;
    corrupted[mid] ^= 0x5a;
    expect_error(
        other.deserialize_fmu_state(&corrupted),
        &["fmi2DeSerializeFMUstate", "checksum"],
    );
    expect_error(
        other.deserialize_fmu_state(b"not an FMU state at all, just bytes"),
        &["header"],
    );
    let mut longer = bytes.clone();
    longer.push(0);
    expect_error(other.deserialize_fmu_state(&longer), &["trailing"]);
    let foreign = "{00000000-1111-2222-3333-444444444444}";
    let msg = expect_error(
        other.deserialize_fmu_state(&with_guid(&bytes, foreign)),
        &["fmi2DeSerializeFMUstate", foreign, &f.md.guid],
    );
    assert!(msg.contains("GUID"), "{msg}");
    assert!(
        with_guid(&bytes, &f.md.guid) == bytes,
        "the test's reading of the blob layout"
    );
    assert_status(
        other.do_step(0.0, 0.1).unwrap(),
        OK,
        "usable after refused blobs",
    );

    // Serialize with a wrong size.
    let c = inst.raw();
    let mut small = vec![0u8; 4];
    // SAFETY: a valid state handle and a buffer of the size given.
    unsafe {
        assert_status(
            (f.lib.api.serialize_fmu_state)(
                c,
                state.as_raw(),
                small.as_mut_ptr() as *mut fmi2Byte,
                small.len(),
            ),
            ERROR,
            "Serialize into 4 bytes",
        );
    }
    expect_log(
        &inst,
        ERROR,
        &[
            "fmi2SerializeFMUstate",
            "size = 4",
            &format!("{} bytes", bytes.len()),
        ],
    );
    inst.free_fmu_state(state).unwrap();
    fresh.free_fmu_state(s).unwrap();
}

/// The end-of-discharge scenario: from soc_0 = 0.1 at 200 A the pack reaches N_s V_min within
/// a minute or so.
fn depletion_params(stop: bool) -> Vec<(&'static str, Value)> {
    vec![
        ("soc_0", Value::Real(0.1)),
        ("i_load_1", Value::Real(200.0)),
        ("stop_on_depletion", Value::Boolean(stop)),
    ]
}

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

/// fmi2DeSerializeFMUstate with *FMUstate already set: a new state comes back with fmi2OK; a
/// handle that is not this instance's is no reason for an error line.
#[test]
fn deserialize_over_an_existing_handle() {
    let f = battery();
    let inst = f.start_instance("deser", None, &[("soc_0", Value::Real(0.95))]);
    run_profile(&inst, 0, 0.1, 100);
    let k1 = 100;
    let state = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&state).unwrap();
    let reference = continue_from(&inst, k1, 100);
    let c = inst.raw();

    // Over one of this instance's handles: that state is replaced.
    let mut handle = state.as_raw();
    // SAFETY: a valid blob and a pointer to a handle of this instance.
    let status = unsafe {
        (f.lib.api.deserialize_fmu_state)(
            c,
            bytes.as_ptr() as *const fmi2Byte,
            bytes.len(),
            &mut handle,
        )
    };
    assert_status(status, OK, "fmi2DeSerializeFMUstate over an own handle");
    assert!(inst.take_log().is_empty());
    // SAFETY: the handle fmi2DeSerializeFMUstate just wrote for this instance.
    inst.set_fmu_state(&unsafe { fmi_import::FmuState::from_raw(handle) })
        .unwrap();
    assert!(continue_from(&inst, k1, 100) == reference);
    // SAFETY: the handle fmi2DeSerializeFMUstate just wrote for this instance.
    inst.free_fmu_state(unsafe { fmi_import::FmuState::from_raw(handle) })
        .unwrap();

    // Over a handle of another instance.
    let other = f.start_instance("other", None, &[]);
    let foreign_handle = other.get_fmu_state().unwrap();
    let mut handle = foreign_handle.as_raw();
    // SAFETY: a valid blob and a pointer to a (foreign) handle, which must not be touched.
    let status = unsafe {
        (f.lib.api.deserialize_fmu_state)(
            c,
            bytes.as_ptr() as *const fmi2Byte,
            bytes.len(),
            &mut handle,
        )
    };
    assert_status(status, OK, "fmi2DeSerializeFMUstate with *FMUstate != NULL");
    assert_ne!(handle, foreign_handle.as_raw());
    // SAFETY: the handle fmi2DeSerializeFMUstate just wrote for this instance.
    inst.set_fmu_state(&unsafe { fmi_import::FmuState::from_raw(handle) })
        .unwrap();
    assert!(
        continue_from(&inst, k1, 100) == reference,
        "the state deserialized over a foreign handle"
    );
    assert_status(
        other.set_fmu_state(&foreign_handle).unwrap(),
        OK,
        "the other instance's state is intact",
    );
    let spurious: Vec<_> = inst
        .take_log()
        .into_iter()
        .filter(|l| l.status == ERROR)
        .collect();
    assert!(
        spurious.is_empty(),
        "fmi2DeSerializeFMUstate returned fmi2OK but logged errors: {spurious:?}"
    );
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
