//! The closed-form reference of model.md section 1 (from the modelDescription's start
//! values) and the life-cycle runs checked against it.

use super::*;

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
