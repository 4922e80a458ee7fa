"""A vendor swap: Battery.fmu replaced in a copy of dist/Mamba.ssp by a PythonFMU battery
(tests/vendor/Battery.py: fixed internal resistance, linear OCV) and run by both masters.

The vendor FMU is built here (`python -m pythonfmu build -f tests/vendor/Battery.py`; pin
pythonfmu==0.7.0 in tests/requirements.txt). Its modelIdentifier is VendorBattery; the SSP
keeps the file name resources/Battery.fmu, so the SSD is unchanged. docs/swapping.md walks
through the same steps.

A PythonFMU binary does not link libpython: it expects the Python C API in the process. FMPy
(a Python process) provides it; `evsim range` loads a shared libpython itself (RTLD_GLOBAL)
when a binary lacks it (fmi-import's `LibPython`, set in evsim's importer.rs:
$EVSIM_LIBPYTHON, else the python3 on PATH, else ldconfig), checked below without and with
LD_PRELOAD.

This is the manual route of docs/swapping.md (the vendor file under our file name, the SSD
unchanged); tests/test_check_swap.py does the same with `evsim check` and `evsim swap`.

Run: python -m pytest tests/test_vendor_swap.py -q   (EVSIM_LONG=1 adds the run to depletion)
"""

import csv
import json
import os
import subprocess
import sys
import sysconfig
import time
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from evsim import harness  # noqa: E402
from conftest import REPO, harness_in_child  # noqa: E402

SEED = "mamba-seed"
H = 0.1
CITY_CYCLE_S = 1022.0
VENDOR_SCRIPT = REPO / "tests" / "vendor" / "Battery.py"
ENTRY = "resources/Battery.fmu"


def rel(a, b):
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def libpython() -> str:
    """The shared libpython of this interpreter (what the PythonFMU binary calls into)."""
    libdir, name = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    path = Path(libdir or "", name or "")
    if not (name and path.is_file()):
        pytest.fail(f"this Python has no shared libpython ({path}); the native runner cannot host a PythonFMU",
                    pytrace=False)
    return str(path)


def swap_fmu(ssp: Path, fmu: Path, out: Path, entry: str = ENTRY) -> Path:
    """A copy of the SSP with `entry` replaced by the bytes of `fmu` (other entries as they are)."""
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        names = src.namelist()
        assert entry in names, f"{ssp} has no {entry}"
        for info in src.infolist():
            dst.writestr(info, fmu.read_bytes() if info.filename == entry else src.read(info.filename))
    return out


@pytest.fixture(scope="module")
def vendor_fmu(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("vendor-build")
    p = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(VENDOR_SCRIPT), "-d", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, f"pythonfmu build failed:\n{p.stdout}\n{p.stderr}"
    fmus = list(out.glob("*.fmu"))
    assert len(fmus) == 1, fmus
    return fmus[0]


@pytest.fixture(scope="module")
def vendor_ssp(ssp, vendor_fmu, tmp_path_factory) -> Path:
    return swap_fmu(ssp, vendor_fmu, tmp_path_factory.mktemp("vendor-ssp") / "Mamba-vendor-battery.ssp")


def run_native(command, ssp_path: Path, out: Path, procedure="city", max_time=None, preload=False, sets=(),
               env_extra=()):
    args = [*command, "range", "--ssp", str(ssp_path), "--parameter-set", SEED, "--procedure", procedure,
            "--out", str(out), "--step", repr(H)]
    if max_time is not None:
        args += ["--max-time", repr(max_time)]
    for k, v in sets:
        args += ["--set", f"{k}={v}"]
    env = dict(os.environ)
    env.pop("LD_PRELOAD", None)
    if preload:
        env["LD_PRELOAD"] = libpython()
    env.update(env_extra)
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env)


def finish(proc, out: Path):
    stdout, stderr = proc.communicate()
    assert proc.returncode == 0, f"{' '.join(proc.args)} failed ({proc.returncode}):\n{stderr[-3000:]}"
    return read_run(out)


def read_run(out: Path):
    """OUT/summary.json and OUT/trace.csv's columns by name (as evsim range --out writes them)."""
    summary = json.loads((out / "summary.json").read_text())
    with (out / "trace.csv").open() as f:
        rows = list(csv.reader(f))
    trace = {cell.rsplit(" [", 1)[0]: [float(r[j]) for r in rows[1:]] for j, cell in enumerate(rows[0])}
    return summary, trace


def assert_same_summary(f, n):
    """The FMPy harness and the native runner agree as they do for our own battery."""
    assert (f["stop_reason"], f["procedure"], f["parameter_set"]) == (n["stop_reason"], n["procedure"], n["parameter_set"])
    for key in ["range_km", "driving_time_s", "simulated_time_s", "nominal_energy_kwh", "ocv_energy_kwh"]:
        assert rel(f[key], n[key]) <= 1e-6, (key, f[key], n[key])
    assert abs(f["energy_balance_residual"] - n["energy_balance_residual"]) <= 1e-6
    for group, value in n["energy_kwh"].items():
        assert abs(f["energy_kwh"][group] - value) <= 1e-6 * abs(value) + 1e-9, (group, f["energy_kwh"][group], value)


# ---------------------------------------------------------------------------------------


def test_vendor_fmu_implements_the_battery_interface(vendor_fmu, vendor_ssp):
    md = read_model_description(str(vendor_fmu), validate=False)
    assert md.coSimulation.modelIdentifier == "VendorBattery"  # any identifier: the masters read it
    v = {x.name: x for x in md.modelVariables}
    for name in ["i_load_1", "i_load_2"]:
        assert (v[name].causality, v[name].type) == ("input", "Real"), name
    for name in ["v_bus", "v_terminal", "v_ocv", "soc", "i_batt", "E_ocv", "E_loss_internal", "E_loss_cable", "E_aux"]:
        assert (v[name].causality, v[name].type) == ("output", "Real"), name
    assert (v["depleted"].causality, v["depleted"].type) == ("output", "Boolean")
    assert v["E_nom"].causality in ("calculatedParameter", "parameter")
    # every battery entry of the shipped parameter sets, with its type
    ssd = harness.read_ssp(str(vendor_ssp))
    for set_name, values in ssd.parameter_sets.items():
        for q, typ, _ in values:
            if q.startswith("battery."):
                var = v.get(q.split(".", 1)[1])
                assert var is not None and var.causality == "parameter" and var.type == typ, (set_name, q)
    # every connection end at the battery
    for (fi, fo, ti, tin) in ssd.connections:
        for inst, name, causality in [(fi, fo, "output"), (ti, tin, "input")]:
            if inst == "battery":
                assert v[name].causality == causality, name
    # PythonFMU 0.7.0 writes no <InitialUnknowns>: the only complaint of FMPy's validation
    problems = validate_fmu(str(vendor_fmu))
    assert all("InitialUnknowns" in p for p in problems), problems


def test_native_runner_loads_libpython_itself(evsim_command, vendor_ssp, tmp_path):
    """Without LD_PRELOAD the runner finds and loads a libpython for the PythonFMU; with it
    (the old manual route) nothing changes; a wrong EVSIM_LIBPYTHON is a clear error."""
    for preload in (False, True):
        finish(run_native(evsim_command, vendor_ssp, tmp_path / f"out-{preload}", max_time=1.0, preload=preload),
               tmp_path / f"out-{preload}")
    p = run_native(evsim_command, vendor_ssp, tmp_path / "out", max_time=1.0,
                   env_extra={"EVSIM_LIBPYTHON": str(tmp_path / "no-libpython.so")})
    _, stderr = p.communicate()
    assert p.returncode == 1, stderr
    assert "component battery: cannot load" in stderr and "undefined symbol" in stderr, stderr
    assert "it needs libpython in the process" in stderr and "no-libpython.so" in stderr, stderr


def test_native_and_fmpy_agree_on_one_city_cycle(evsim_command, ssp, vendor_ssp, tmp_path):
    started = time.perf_counter()
    native = run_native(evsim_command, vendor_ssp, tmp_path / "vendor", max_time=CITY_CYCLE_S)
    reference = run_native(evsim_command, ssp, tmp_path / "reference", max_time=CITY_CYCLE_S, preload=False)
    harness_in_child(vendor_ssp, SEED, "city", H, max_time=CITY_CYCLE_S, out=tmp_path / "fmpy")
    fmpy_wall = time.perf_counter() - started
    f, f_trace = read_run(tmp_path / "fmpy")
    n, n_trace = finish(native, tmp_path / "vendor")
    r, _ = finish(reference, tmp_path / "reference")
    print(f"\nvendor battery, one city cycle: native {n['wall_time_s']:.1f} s wall, FMPy harness {fmpy_wall:.1f} s wall;"
          f" E_ocv {n['ocv_energy_kwh']:.5f} kWh (reference battery {r['ocv_energy_kwh']:.5f}),"
          f" residual {n['energy_balance_residual']:.2e}")

    assert n["stop_reason"] == "max_time" and n["simulated_time_s"] == pytest.approx(CITY_CYCLE_S)
    assert_same_summary(f, n)
    # the 1 Hz traces too (the battery columns come from the vendor FMU)
    assert len(f_trace["time"]) == len(n_trace["time"])
    for column in ["soc", "v_bus", "v_terminal", "i_batt", "v", "s"]:
        for a, b in zip(f_trace[column], n_trace[column]):
            assert abs(a - b) <= 1e-6 * max(abs(a), abs(b)) + 1e-9, column

    # a plausible battery: the same pack energy, close to our battery's consumption, balance closed
    assert rel(n["nominal_energy_kwh"], r["nominal_energy_kwh"]) <= 1e-12
    assert rel(n["range_km"], r["range_km"]) <= 1e-6  # the driver follows the same trace
    assert rel(n["ocv_energy_kwh"], r["ocv_energy_kwh"]) <= 0.02
    assert abs(n["energy_balance_residual"]) <= 1e-4
    soc = n_trace["soc"]
    assert soc[0] == 1.0 and 0.9 < soc[-1] < 1.0
    assert n["energy_kwh"]["battery"] > 0 and n["energy_kwh"]["auxiliary"] > 0


@pytest.mark.parametrize("stop_on_depletion", ["true", "false"])
def test_native_and_fmpy_agree_on_depletion_from_low_soc(evsim_command, vendor_ssp, tmp_path, stop_on_depletion):
    """From SOC 0.02 the vendor pack reaches its end of discharge in the first city cycle. With
    stop_on_depletion = true it stops itself (do_step False: PythonFMU's fmi2Discard +
    fmi2Terminated, at the start of that step); with false the driver ends the run on
    battery.depleted one step later. Both masters agree either way."""
    sets = (("battery.soc_0", "0.02"), ("battery.stop_on_depletion", stop_on_depletion))
    native = run_native(evsim_command, vendor_ssp, tmp_path / "vendor", max_time=CITY_CYCLE_S, sets=sets)
    f = harness_in_child(vendor_ssp, SEED, "city", H, sets=sets, max_time=CITY_CYCLE_S)
    n, _ = finish(native, tmp_path / "vendor")
    print(f"\nvendor battery from SOC 0.02, stop_on_depletion={stop_on_depletion}: {n['stop_reason']} after"
          f" {n['range_km']:.3f} km at {n['driving_time_s']:.1f} s")
    assert n["stop_reason"] == "depleted"
    assert 100.0 < n["driving_time_s"] < CITY_CYCLE_S
    if stop_on_depletion == "true":
        assert n["depleted"] is None  # the battery stopped the run before the driver saw the flag
        assert n["simulated_time_s"] == pytest.approx(n["driving_time_s"] + H)
    else:
        assert n["depleted"]["time_s"] == n["driving_time_s"]
    assert_same_summary(f, n)
    assert f["depleted"] == n["depleted"] or rel(f["depleted"]["distance_km"], n["depleted"]["distance_km"]) <= 1e-6


@pytest.mark.skipif(not os.environ.get("EVSIM_LONG"), reason="long (both masters at once: about 4.5 min on 2 cores): set EVSIM_LONG=1")
def test_native_and_fmpy_agree_city_to_depletion(evsim_command, vendor_ssp, tmp_path):
    native = run_native(evsim_command, vendor_ssp, tmp_path / "vendor")
    f = harness_in_child(vendor_ssp, SEED, "city", H)
    n, _ = finish(native, tmp_path / "vendor")
    print(f"\nvendor battery, city to depletion: {n['range_km']:.2f} km; native {n['wall_time_s']:.1f} s wall,"
          f" FMPy harness {f['wall_time_s']:.1f} s wall")
    assert n["stop_reason"] == "depleted"
    assert_same_summary(f, n)
