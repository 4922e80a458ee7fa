"""A third importer: fmi-sim (crate `fmi-sim`, the rust-fmi project's fmusim-like CLI) parses
each modelDescription.xml with its own schema code, loads the binary and steps it alone, with
inputs from a CSV file. Each FMU must run there, and the battery must match the closed form
of tests/test_battery.py there too.

tools/test.sh installs fmi-sim into .tools/ (`cargo install --debug fmi-sim --version 0.7.0`,
about 3 minutes on two cores the first time) and sets EVSIM_REQUIRE_FMISIM=1, so in CI a missing
fmi-sim is a failure; run alone without it, these tests are skipped.
"""

import csv
import math
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from fmpy import read_model_description

from conftest import REPO, fmu_file, packaged_fmus
from test_battery import OUTPUTS, Pack, Reference, assert_close, start_values

FMUS = packaged_fmus()


@pytest.fixture(scope="session")
def fmi_sim() -> str:
    for candidate in [os.environ.get("FMI_SIM"), str(REPO / ".tools" / "bin" / "fmi-sim"), shutil.which("fmi-sim")]:
        if candidate and Path(candidate).is_file():
            return candidate
    message = "fmi-sim not found: cargo install fmi-sim --version 0.7.0 --root .tools (tools/test.sh does)"
    if os.environ.get("EVSIM_REQUIRE_FMISIM"):
        pytest.fail(message, pytrace=False)
    pytest.skip(message)


def run_fmi_sim(fmi_sim, fmu, tmp_path, stop, step, inputs=None):
    """Runs one FMU in fmi-sim, output at every step; returns the CSV as a dict of columns."""
    out = tmp_path / f"{Path(fmu).stem}.csv"
    cmd = [fmi_sim, "--model", fmu, "-o", str(out)]
    if inputs:
        names = list(inputs)
        path = tmp_path / "inputs.csv"
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["time", *names])
            w.writerow([0.0, *(inputs[n] for n in names)])
            w.writerow([stop, *(inputs[n] for n in names)])
        cmd += ["-i", str(path)]
    cmd += ["co-simulation", "-s", "0", "-f", str(stop), "--step", str(step), "-n", "0"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"fmi-sim failed on {fmu}:\n{done.stderr[-2000:]}"
    with out.open() as f:
        rows = list(csv.reader(f))
    header, data = rows[0], rows[1:]
    return {name: [r[j] for r in data] for j, name in enumerate(header)}


@pytest.mark.parametrize("identifier", FMUS)
def test_every_fmu_runs_in_fmi_sim(fmi_sim, dist, tmp_path, identifier):
    """10 s at 0.1 s with the start values: every output column present, 101 rows, finite."""
    fmu = fmu_file(dist, identifier)
    columns = run_fmi_sim(fmi_sim, fmu, tmp_path, 10.0, 0.1)
    outputs = [v.name for v in read_model_description(fmu).modelVariables if v.causality == "output"]
    assert set(outputs) <= set(columns), f"missing columns: {set(outputs) - set(columns)}"
    assert len(columns["time"]) == 101 and float(columns["time"][-1]) == pytest.approx(10.0)
    for name in outputs:
        for value in columns[name]:
            if value not in ("true", "false"):
                assert math.isfinite(float(value)), f"{identifier}.{name} = {value}"


def test_battery_in_fmi_sim_matches_the_closed_form(fmi_sim, dist, tmp_path):
    """i_load_1 = 120 A for 600 s at 0.1 s, against the same closed form and tolerance (1e-9
    relative: the FMU's own rounding is ~1e-13) as the FMPy test."""
    fmu = fmu_file(dist, "Battery")
    i_load = 120.0
    columns = run_fmi_sim(fmi_sim, fmu, tmp_path, 600.0, 0.1, {"i_load_1": i_load, "i_load_2": 0.0})
    times = [float(t) for t in columns["time"]]
    assert len(times) == 6001
    reference = Reference(Pack(start_values(fmu)))
    for k, t in enumerate(times):
        if k > 0:
            reference.advance(i_load, t - times[k - 1])
        got = [float(columns[name][k]) for name in OUTPUTS]
        assert_close(got, reference.point(i_load), t, "fmi-sim, 120 A")
