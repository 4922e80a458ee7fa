"""The Python API (`import evsim`): a study run from Python agrees with `evsim range`, the
trace is a DataFrame with units, an FMU's failure is one FmuError with the FMU's message,
sweeps and the report.

The runs are one WLTC (0.15 s native, about 1 s with the FMPy master) or shorter."""

import csv
import io
import json
import logging
import math
import subprocess
import sys

import numpy as np
import pytest

import evsim

SEED = "mamba-seed"
# fmi2SetReal's refusal, as Vehicle.fmu words it (the declared range of vehicle.m)
NEGATIVE_MASS = "fmi2SetReal: m = -5 kg is out of range"


@pytest.fixture(scope="module")
def native_wltc(evsim_command, ssp, tmp_path_factory):
    """`evsim range` itself, one WLTC."""
    out = tmp_path_factory.mktemp("range") / "wltc"
    p = subprocess.run([*evsim_command, "range", "--ssp", str(ssp), "--parameter-set", SEED,
                        "--procedure", "wltc", "--out", str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return out


def numbers(summary: dict, prefix="") -> dict:
    """Every numeric field of a summary, flattened (energy_kwh.motor, depleted.time_s, ...)."""
    out = {}
    for key, value in summary.items():
        if isinstance(value, dict):
            out.update(numbers(value, f"{prefix}{key}."))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out[prefix + key] = float(value)
    return out


def test_native_run_is_evsim_range(evsim_command, ssp, study, native_wltc, tmp_path):
    r = evsim.run(ssp, SEED, procedure="wltc", master="native", evsim=evsim_command, out=tmp_path / "run")
    direct = json.loads((native_wltc / "summary.json").read_text())
    assert set(r.summary) == set(direct)
    got, want = numbers(r.summary), numbers(direct)
    for key in want:
        if key != "wall_time_s":  # each run's own
            assert got[key] == want[key], (key, got[key], want[key])  # the same binary: bitwise
    assert r.summary["stop_reason"] == "end_of_procedure" and r.summary["procedure"] == "wltc"
    # the trace: the study's columns, plain names, the numbers of trace.csv exactly
    assert list(r.trace.columns) == [c.name for c in study.trace_columns]
    with (native_wltc / "trace.csv").open() as f:
        rows = list(csv.reader(f))
    assert len(r.trace) == len(rows) - 1 == 1478
    assert np.array_equal(r.trace.to_numpy(), np.array([[float(x) for x in row] for row in rows[1:]]))
    assert r.out == tmp_path / "run" and (r.out / "summary.json").is_file()


def test_fmpy_run_agrees_with_evsim_range(ssp, study, native_wltc):
    """The FMPy master runs the same algorithm on the same FMUs: within test_system's 1e-6
    relative (measured: bitwise equal on this WLTC, summary and trace)."""
    f = evsim.run(ssp, SEED, procedure="wltc", master="fmpy")
    n = json.loads((native_wltc / "summary.json").read_text())
    assert (f.summary["stop_reason"], f.summary["procedure"]) == (n["stop_reason"], n["procedure"])
    assert list(f.summary["energy_kwh"]) == list(n["energy_kwh"]) == study.group_keys
    assert [g["key"] for g in f.summary["energy_groups"]] == study.group_keys
    worst = 0.0
    for key in ["range_km", "driving_time_s", "simulated_time_s", "nominal_energy_kwh", "ocv_energy_kwh",
                "consumption_wh_per_km", "average_speed_kmh"]:
        assert math.isclose(f.summary[key], n[key], rel_tol=1e-6), (key, f.summary[key], n[key])
        worst = max(worst, abs(f.summary[key] - n[key]) / abs(n[key]))
    assert abs(f.summary["energy_balance_residual"] - n["energy_balance_residual"]) <= 1e-6
    for group, value in n["energy_kwh"].items():
        # 1e-6 relative; a floor of 1e-9 kWh (3.6 mJ) for the groups that end at zero
        assert abs(f.summary["energy_kwh"][group] - value) <= 1e-6 * abs(value) + 1e-9, group
    native_trace = evsim.read_trace(native_wltc / "trace.csv")
    assert list(f.trace.columns) == list(native_trace.columns)
    difference = float(np.max(np.abs(f.trace.to_numpy() - native_trace.to_numpy())))
    print(f"\nFMPy master against evsim range, one WLTC: summary worst relative difference {worst:.1e}, "
          f"trace worst absolute difference {difference:.1e}")
    assert np.allclose(f.trace.to_numpy(), native_trace.to_numpy(), rtol=1e-6, atol=1e-9)


def test_trace_units(ssp, study, tmp_path):
    r = evsim.run(ssp, SEED, procedure="wltc", master="fmpy", max_time=30)
    units = {"time": "s", "v": "m/s", "v_ref": "m/s", "s": "m", "soc": "1", "v_bus": "V", "i_batt": "A",
             "T_ref": "N.m", "P_wheel": "W"}
    assert r.units == r.trace.attrs["units"] == study.units
    assert {k: r.units[k] for k in units} == units
    # saved as evsim range writes it (header NAME [UNIT]) and read back: the same numbers
    r.save(tmp_path / "run")
    header = (tmp_path / "run" / "trace.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],v [m/s],v_ref [m/s],s [m],soc [1],")
    back = evsim.Result.from_dir(tmp_path / "run", master="fmpy")
    assert back.units == r.units and np.array_equal(back.trace.to_numpy(), r.trace.to_numpy())
    assert back.summary == json.loads(json.dumps(r.summary))
    # a plain header (trace.csv before units): the units come from the study
    plain = tmp_path / "plain.csv"
    plain.write_text("time,v\n0,0\n1,0.5\n")
    t = evsim.read_trace(plain, study.units)
    assert list(t.columns) == ["time", "v"] and t.attrs["units"] == {"time": "s", "v": "m/s"}


def fmu_log_text(caplog, capfd) -> str:
    out, err = capfd.readouterr()
    return out + err + "\n".join(r.getMessage() for r in caplog.records)


@pytest.mark.parametrize("master", ["fmpy", "native"])
def test_negative_mass_is_one_fmu_error(ssp, evsim_command, master, caplog, capfd):
    caplog.set_level(logging.DEBUG, logger="evsim")
    with pytest.raises(evsim.FmuError) as raised:
        evsim.run(ssp, SEED, procedure="wltc", master=master, sets={"vehicle.m": -5}, evsim=evsim_command)
    e = raised.value
    assert NEGATIVE_MASS in str(e) and "must be >= 1 kg and <= 100000 kg" in str(e), str(e)
    assert e.instance == "vehicle" and e.status == "fmi2Error"
    assert isinstance(e, evsim.EvsimError)
    # one exception: nothing chained to it
    assert e.__cause__ is None and (e.__context__ is None or e.__suppress_context__)
    log = fmu_log_text(caplog, capfd)
    assert "fmi2Terminate" not in log and "Traceback" not in log, log
    if master == "fmpy":
        assert e.call == "fmi2SetReal" and e.messages == [str(e).split(": ", 1)[1]]


def test_harness_command_line_says_one_line(ssp):
    p = subprocess.run([sys.executable, "-m", "evsim.harness", str(ssp), SEED, "--procedure", "wltc",
                        "--set", "vehicle.m=-5"], capture_output=True, text=True)
    assert p.returncode == 1 and p.stdout == ""
    assert p.stderr.strip().splitlines() == [f"harness: vehicle: {NEGATIVE_MASS}: must be >= 1 kg and <= 100000 kg"]


def test_a_wrong_name_is_an_evsim_error_not_an_fmu_error(ssp, evsim_command):
    for master in ("fmpy", "native"):
        with pytest.raises(evsim.EvsimError, match="mass") as raised:
            evsim.run(ssp, SEED, procedure="wltc", master=master, sets={"vehicle.mass": 900}, evsim=evsim_command)
        assert not isinstance(raised.value, evsim.FmuError)


def test_sweep(ssp, evsim_command, tmp_path):
    s = evsim.sweep(ssp, SEED, grid={"vehicle.m": [600, 800], "vehicle.C_d": "0.3,0.337"}, procedure="wltc",
                    jobs=2, evsim=evsim_command, out=tmp_path / "sweep.csv")
    assert list(s["vehicle.m"]) == [600, 600, 800, 800] and list(s["vehicle.C_d"]) == [0.3, 0.337, 0.3, 0.337]
    assert s.attrs["units"]["vehicle.m"] == "kg" and s.attrs["units"]["vehicle.C_d"] == "1"
    assert list(s["error"]) == [""] * 4 and list(s["verdict"]) == ["trusted"] * 4
    c = list(s["consumption_wh_per_km"])
    assert c[0] < c[1] < c[3] and c[0] < c[2] < c[3]  # heavier and draggier cost more
    # the DataFrame is evsim's CSV, number for number
    rows = list(csv.DictReader(io.StringIO((tmp_path / "sweep.csv").read_text())))
    assert [float(r["consumption_wh_per_km"]) for r in rows] == c
    # variants as rows; a failing one has its message in `error`, the others run
    v = evsim.sweep(ssp, SEED, variants=[{"vehicle.m": 700}, {"vehicle.m": "heavy"}], procedure="wltc",
                    evsim=evsim_command)
    assert v["error"][0] == "" and "heavy" in v["error"][1] and "not a number" in v["error"][1]
    # a sweep that cannot start raises
    with pytest.raises(evsim.EvsimError, match="mass"):
        evsim.sweep(ssp, SEED, grid={"vehicle.mass": [600]}, evsim=evsim_command)


def test_report_of_results(ssp, evsim_command, tmp_path):
    runs = [evsim.run(ssp, SEED, procedure="city", master=m, max_time=120, evsim=evsim_command, name=f"city-{m}")
            for m in ("native", "fmpy")]
    md = evsim.write_report(tmp_path / "report", runs, title="API report")
    text = md.read_text()
    assert md == tmp_path / "report" / "report.md" and "API report" in text
    assert "city-native" in text and "city-fmpy" in text
    assert all(r.out is None for r in runs)  # the temporary copies went; the Results stay as they were


def test_balance_sums_as_the_native_runner():
    """Study.balance keeps the Rust study's association: each group per FMU and variable first
    ((m1 + m2) copper + (m1 + m2) friction; battery cable + (m1 + m2) cable), then the groups
    in table order, the stored terms last. Values chosen so that another order differs."""
    from conftest import packaged_study

    study = packaged_study()
    values = {}
    for k, name in enumerate(sorted({t.variable for g in study.energy_groups for t in g.terms}
                                    | {t.variable for t in study.stored_terms})):
        values[name] = (1.0 + k / 7.0) * 10.0 ** (k % 5 - 2) / 3.0
    values["battery.E_ocv"] = 2.0e6 / 3.0
    # a large first term and two below its half ulp: summed together first they count
    for big, small in [("motor_1.E_loss_copper", ("motor_1.E_loss_friction", "motor_2.E_loss_friction")),
                       ("motor_1.E_loss_conduction", ("motor_1.E_loss_switching", "motor_2.E_loss_switching")),
                       ("battery.E_loss_cable", ("motor_1.E_loss_cable", "motor_2.E_loss_cable"))]:
        values[big] = 1.0
        for name in small:
            values[name] = 1.1e-16
    values["motor_2.E_loss_copper"] = values["motor_2.E_loss_conduction"] = 0.0
    sources = {"motor_1": "MotorDrive.fmu", "motor_2": "MotorDrive.fmu"}
    b = study.balance(lambda q, required: values[q], lambda i: sources.get(i, i))
    v = values
    motor = ((v["motor_1.E_loss_copper"] + v["motor_2.E_loss_copper"]) + (
        v["motor_1.E_loss_friction"] + v["motor_2.E_loss_friction"])) + (
        v["motor_1.E_loss_iron"] + v["motor_2.E_loss_iron"])
    inverter = (v["motor_1.E_loss_conduction"] + v["motor_2.E_loss_conduction"]) + (
        v["motor_1.E_loss_switching"] + v["motor_2.E_loss_switching"])
    hv_cable = v["battery.E_loss_cable"] + (v["motor_1.E_loss_cable"] + v["motor_2.E_loss_cable"])
    stored = v["battery.E_rc_stored"] + (v["motor_1.E_magnetic"] + v["motor_2.E_magnetic"])
    assert b.groups["motor"] == motor and b.groups["inverter"] == inverter and b.groups["hv_cable"] == hv_cable
    assert b.groups["unused"] == v["battery.E_nom"] - v["battery.E_ocv"]
    accounted = (v["vehicle.E_rr"] + v["vehicle.E_aero"] + motor + v["vehicle.E_drivetrain"] + v["vehicle.E_brake"]
                 + inverter + hv_cable + v["battery.E_aux"] + v["battery.E_loss_internal"] + v["vehicle.E_kinetic"]
                 + v["vehicle.E_grade"] + v["battery.E_hvac"] + stored)
    assert b.residual == (v["battery.E_ocv"] - accounted) / v["battery.E_ocv"]
    # the values tell the orders apart: a plain left fold gives other bits
    naive = {g.key: sum(t.sign * v[t.variable] for t in g.terms) for g in study.energy_groups}
    assert any(naive[k] != b.groups[k] for k in ("motor", "inverter", "hv_cable"))
