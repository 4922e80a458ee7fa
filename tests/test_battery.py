"""Battery.fmu through FMPy: validation, and simulations against the closed-form solution of the
pack (model.md section 1) computed here from the modelDescription start values.

The same scenario (i_load_1 = 120 A for 600 s at 0.1 s) is checked against the same closed form
through the C ABI in tools/evsim/tests/battery_abi/closed_form.rs.
"""

import math

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

# Outputs compared with the reference, in the order Reference.point returns them.
OUTPUTS = [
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
]

REL = 1e-9
ABS = 1e-12


def start_values(fmu: str) -> dict:
    """Start values of the parameters and inputs, typed."""
    values = {}
    for v in read_model_description(fmu).modelVariables:
        if v.start is None:
            continue
        if v.type == "Real":
            values[v.name] = float(v.start)
        elif v.type in ("Integer", "Enumeration"):
            values[v.name] = int(v.start)
        elif v.type == "Boolean":
            values[v.name] = v.start in (True, "true", "1", 1)
    return values


def mean_decay(z: float) -> float:
    """(1 - exp(-z)) / z"""
    return 1.0 if z == 0.0 else -math.expm1(-z) / z


class Pack:
    """Pack-level equivalents of identical cells (model.md section 1)."""

    def __init__(self, p: dict):
        assert p["aux.t_on"] == 0.0, "the reference assumes the auxiliaries on from t = 0"
        n_s, n_p = float(p["N_s"]), float(p["N_p"])
        ratio = n_s / n_p
        self.n_s = n_s
        self.soc_0 = p["soc_0"]
        self.q = n_p * p["cell.capacity"]  # cell.capacity is declared in C
        self.r_series = ratio * p["cell.R_series"]
        self.r_ts, self.c_ts = ratio * p["cell.R_ts"], p["cell.C_ts"] / ratio
        self.r_tl, self.c_tl = ratio * p["cell.R_tl"], p["cell.C_tl"] / ratio
        self.r_cable = p["cable.resistivity"] * p["cable.length"] / p["cable.area"]
        self.p_aux = p["aux.P_LV"] / p["aux.eta_dcdc"] + p["aux.P_HV"]
        self.a = [p["ocv.a0"], p["ocv.a1"], p["ocv.a2"], p["ocv.a3"]]
        self.x_mean, self.x_scale = p["ocv.x_mean"], p["ocv.x_scale"]

    def ocv(self, soc: float) -> float:
        x = (soc - self.x_mean) / self.x_scale
        a0, a1, a2, a3 = self.a
        return self.n_s * (a0 * math.exp(a1 * x) + a2 * math.exp(a3 * x))

    def bus(self, soc, v_ts, v_tl, i_load):
        """High root of v^2 - (e - i_load R) v + p_aux R = 0: (v_bus, i_aux, i, v_terminal)."""
        r = self.r_series + self.r_cable
        e = self.ocv(soc) - v_ts - v_tl
        b = e - i_load * r
        v_bus = 0.5 * (b + math.sqrt(b * b - 4.0 * self.p_aux * r))
        i_aux = self.p_aux / v_bus
        i = i_load + i_aux
        return v_bus, i_aux, i, e - i * self.r_series


class Reference:
    """The pack with the current held over each step (the FMU's scheme for an internal step):
    SOC linear, RC voltages exponential step responses, energies exact integrals. With
    p_aux = 0 the current is the load current, and one advance over [0, t] is exact at t."""

    def __init__(self, pack: Pack):
        self.p = pack
        self.soc, self.v_ts, self.v_tl = pack.soc_0, 0.0, 0.0
        self.e_ocv = self.e_loss_internal = self.e_loss_cable = self.e_aux = self.e_load = 0.0

    def point(self, i_load: float) -> list:
        p = self.p
        v_bus, i_aux, i, v_terminal = p.bus(self.soc, self.v_ts, self.v_tl, i_load)
        e_rc = 0.5 * p.c_ts * self.v_ts**2 + 0.5 * p.c_tl * self.v_tl**2
        return [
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

    def advance(self, i_load: float, h: float) -> None:
        p = self.p
        _, i_aux, i, _ = p.bus(self.soc, self.v_ts, self.v_tl, i_load)
        x0 = (self.soc - p.x_mean) / p.x_scale
        dx_dt = -i / (p.q * p.x_scale)
        ocv_integral = sum(
            p.n_s * amp * math.exp(k * x0) * h * mean_decay(-k * dx_dt * h)
            for amp, k in ((p.a[0], p.a[1]), (p.a[2], p.a[3]))
        )

        def rc(v0, r, c):
            tau, v_inf = r * c, i * r
            d = v0 - v_inf
            z = h / tau
            v_end = v_inf + d * math.exp(-z)
            integral = h * (v_inf + d * mean_decay(z))
            loss = h * (v_inf**2 + 2.0 * v_inf * d * mean_decay(z) + d * d * mean_decay(2.0 * z)) / r
            return v_end, integral, loss

        ts_end, ts_int, ts_loss = rc(self.v_ts, p.r_ts, p.c_ts)
        tl_end, tl_int, tl_loss = rc(self.v_tl, p.r_tl, p.c_tl)
        v_bus_integral = ocv_integral - i * (p.r_series + p.r_cable) * h - ts_int - tl_int
        self.e_ocv += i * ocv_integral
        self.e_loss_internal += i * i * p.r_series * h + ts_loss + tl_loss
        self.e_loss_cable += i * i * p.r_cable * h
        self.e_aux += i_aux * v_bus_integral
        self.e_load += i_load * v_bus_integral
        self.soc -= i * h / p.q
        self.v_ts, self.v_tl = ts_end, tl_end


def assert_close(got, want, t, what):
    for name, g, w in zip(OUTPUTS, got, want):
        assert abs(g - w) <= REL * max(abs(g), abs(w)) + ABS, (
            f"{what}: {name} at t = {t}: FMPy {g!r} vs closed form {w!r}"
        )


def row(result, k):
    return [float(result[name][k]) for name in OUTPUTS]


def test_validate_fmu(battery_fmu):
    problems = validate_fmu(battery_fmu)
    assert problems == [], "\n".join(problems)


def test_model_description(battery_fmu):
    md = read_model_description(battery_fmu, validate=True)
    assert md.fmiVersion == "2.0"
    assert md.guid == "{a8e94e2f-e0d6-4d10-b536-3060ffb2d996}"
    assert md.coSimulation.modelIdentifier == "Battery"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert float(md.defaultExperiment.stepSize) == 0.1
    names = {v.name: v for v in md.modelVariables}
    for name in ["i_load_1", "i_load_2"]:
        assert names[name].causality == "input"
    for name in ["v_bus", "v_terminal", "v_ocv", "soc", "i_batt", "depleted", "E_ocv", "E_loss_internal", "E_loss_cable", "E_aux"]:
        assert names[name].causality == "output", name
    assert names["E_nom"].causality == "calculatedParameter"


def test_constant_load_matches_closed_form(battery_fmu):
    """i_load_1 = 120 A for 600 s at a 0.1 s communication step."""
    i_load = 120.0
    result = simulate_fmu(
        battery_fmu,
        start_values={"i_load_1": i_load},
        stop_time=600.0,
        output_interval=0.1,
        output=OUTPUTS + ["depleted"],
    )
    times = result["time"]
    assert len(times) == 6001 and times[-1] == pytest.approx(600.0)
    reference = Reference(Pack(start_values(battery_fmu)))
    assert_close(row(result, 0), reference.point(i_load), 0.0, "120 A")
    for k in range(1, len(times)):
        reference.advance(i_load, float(times[k]) - float(times[k - 1]))
        assert_close(row(result, k), reference.point(i_load), float(times[k]), "120 A")
    assert 0.85 < result["soc"][-1] < 0.86
    assert not result["depleted"][-1]
    last = dict(zip(OUTPUTS, row(result, -1)))
    balance = last["E_loss_internal"] + last["E_loss_cable"] + last["E_aux"] + last["E_load"] + last["E_rc_stored"]
    assert last["E_ocv"] == pytest.approx(balance, rel=1e-9)


def test_without_auxiliaries_exact_solution(battery_fmu):
    """With aux.P_LV = 0 the pack current is the load current: the closed form over [0, t] is
    exact, whatever the stepping."""
    i_load = 120.0
    result = simulate_fmu(
        battery_fmu,
        start_values={"i_load_1": 70.0, "i_load_2": 50.0, "aux.P_LV": 0.0},
        stop_time=600.0,
        output_interval=0.1,
        output=OUTPUTS,
    )
    params = start_values(battery_fmu)
    params["aux.P_LV"] = 0.0
    pack = Pack(params)
    for k in range(0, len(result), 7):
        t = float(result["time"][k])
        exact = Reference(pack)
        exact.advance(i_load, t)
        assert_close(row(result, k), exact.point(i_load), t, "no aux, exact")
    assert all(result["E_aux"] == 0.0)


def test_end_of_discharge_stops_the_simulation(battery_fmu):
    """stop_on_depletion (default): fmi2Discard + fmi2Terminated at the crossing; FMPy ends the
    run at fmi2LastSuccessfulTime."""
    result = simulate_fmu(
        battery_fmu,
        start_values={"soc_0": 0.1, "i_load_1": 200.0},
        stop_time=600.0,
        output_interval=1.0,
        output=["v_terminal", "soc", "depleted", "t_depleted"],
    )
    t_end = float(result["time"][-1])
    assert 10.0 < t_end < 600.0
    assert bool(result["depleted"][-1]) and not bool(result["depleted"][-2])
    assert float(result["t_depleted"][-1]) == t_end
    assert float(result["v_terminal"][-1]) == pytest.approx(42 * 2.5, abs=1e-3)

    # Without the stop the run goes to the end (a few seconds past the crossing).
    result = simulate_fmu(
        battery_fmu,
        start_values={"soc_0": 0.1, "i_load_1": 200.0, "stop_on_depletion": False},
        stop_time=math.ceil(t_end) + 3.0,
        output_interval=1.0,
        output=["soc", "depleted", "t_depleted"],
    )
    assert float(result["time"][-1]) == pytest.approx(math.ceil(t_end) + 3.0)
    assert bool(result["depleted"][-1])
    assert float(result["t_depleted"][-1]) == t_end
