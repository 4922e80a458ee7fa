"""`evsim sweep` (threads in one process) and tools/dask_sweep.py (one Dask task per variant,
each running `evsim range`) write the same CSV for the same variants."""

import csv
import io
import math
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

from evsim import dask_sweep  # noqa: E402

GRIDS = ["vehicle.m=600,800", "vehicle.C_d=0.3,0.337"]
NAMES = ["vehicle.m", "vehicle.C_d"]
# The header names the parameters' units.
NAME_COLUMNS = ["vehicle.m [kg]", "vehicle.C_d [1]"]
TEXT_COLUMNS = {"stop_reason", "error", "procedure", "parameter_set", "verdict", "warnings"}


@pytest.fixture(scope="module")
def client():
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def rows_of(text):
    return list(csv.DictReader(io.StringIO(text)))


def sweep_args(ssp, out, variants_args):
    return ["--ssp", str(ssp), "--parameter-set", "mamba-seed", "--procedure", "wltc",
            "--out", str(out)] + variants_args


def evsim_sweep(evsim_command, ssp, out, variants_args, jobs=2, rc=0):
    cmd = list(evsim_command) + ["sweep", "--jobs", str(jobs)] + sweep_args(ssp, out, variants_args)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == rc, proc.stderr
    return out.read_text()


def dask_csv(evsim_command, ssp, out, variants_args, names, rows, client):
    """What tools/dask_sweep.py writes, through its functions on the test's cluster."""
    table = dask_sweep.Table(dask_sweep.plan(evsim_command, sweep_args(ssp, out, variants_args)), "mamba-seed")
    results = dask_sweep.sweep(ssp, "mamba-seed", names, rows, procedure="wltc",
                               evsim=evsim_command, client=client)
    return dask_sweep.to_csv(table, rows, results)


def assert_same(native_text, dask_text):
    native, other = rows_of(native_text), rows_of(dask_text)
    header = native_text.splitlines()[0]
    assert dask_text.splitlines()[0] == header
    assert len(native) == len(other)
    for k, (a, b) in enumerate(zip(native, other)):
        for column in a:
            if column == "wall_time_s":  # each run's own wall time
                assert (a[column] == "") == (b[column] == ""), (k, column)
                continue
            x, y = a[column], b[column]
            if column in TEXT_COLUMNS or column in NAME_COLUMNS or x == "" or y == "":
                assert x == y, (k, column, x, y)
                continue
            fx, fy = float(x), float(y)
            assert math.isclose(fx, fy, rel_tol=1e-12, abs_tol=0.0) or fx == fy, (k, column, x, y)
            # the same binary and the same number format: the same text
            assert x == y, (k, column, x, y)


def test_number_format_is_rusts_display():
    # the strings Rust's `{}` writes for these (see sweep.rs's unit test)
    assert dask_sweep.number(1.0) == "1"
    assert dask_sweep.number(0.1 + 0.2) == "0.30000000000000004"
    assert dask_sweep.number(1e-20) == "0.00000000000000000001"
    assert dask_sweep.number(-9.849283914461799e-06) == "-0.000009849283914461799"
    assert dask_sweep.number(1e16) == "10000000000000000"
    assert dask_sweep.number(-0.0) == "-0"
    assert dask_sweep.number(float("nan")) == "" and dask_sweep.number(None) == ""
    assert dask_sweep.field('a,b "c"') == '"a,b ""c"""'


def test_grid_order_matches():
    names, rows = dask_sweep.grid([dask_sweep.parse_grid(g) for g in GRIDS])
    assert names == NAMES
    assert rows == [["600", "0.3"], ["600", "0.337"], ["800", "0.3"], ["800", "0.337"]]


def test_sweep_native_and_dask_agree(evsim_command, ssp, tmp_path, client):
    args = [a for g in GRIDS for a in ("--grid", g)]
    native_text = evsim_sweep(evsim_command, ssp, tmp_path / "native.csv", args)
    native = rows_of(native_text)
    assert [[r[n] for n in NAME_COLUMNS] for r in native] == [
        ["600", "0.3"], ["600", "0.337"], ["800", "0.3"], ["800", "0.337"]]
    for k, r in enumerate(native):
        assert r["error"] == "", r["error"]
        # every row says what it is: variant, procedure, parameter set, step, verdict
        assert (r["variant"], r["procedure"], r["parameter_set"], r["step_s"]) == (str(k + 1), "wltc", "mamba-seed", "0.1")
        assert r["verdict"] == "trusted" and r["warnings"] == ""
        assert r["stop_reason"] == "end_of_procedure"
        # the WLTC is no range test: no range, only the distance driven
        assert r["range_km"] == "" and 14.9 < float(r["distance_km"]) < 15.1
        assert abs(float(r["energy_balance_residual"])) < 1e-3
    # heavier and draggier cost more
    c = [float(r["consumption_wh_per_km"]) for r in native]
    assert c[0] < c[1] and c[2] < c[3] and c[0] < c[2] and c[1] < c[3]

    names, rows = dask_sweep.grid([dask_sweep.parse_grid(g) for g in GRIDS])
    assert_same(native_text, dask_csv(evsim_command, ssp, tmp_path / "dask.csv", args, names, rows, client))


def test_a_failing_variant_gets_an_error_and_the_others_run(evsim_command, ssp, tmp_path, client):
    variants = tmp_path / "variants.csv"
    variants.write_text("vehicle.m,vehicle.C_d\nheavy,0.3\n700,0.32\n700,0.32\n")
    args = ["--list", str(variants)]
    # a failed variant makes the sweep fail (exit 1), after the others ran
    native_text = evsim_sweep(evsim_command, ssp, tmp_path / "native.csv", args, rc=1)
    native = rows_of(native_text)
    assert "heavy" in native[0]["error"] and native[0]["distance_km"] == "" and native[0]["verdict"] == ""
    assert native[0]["procedure"] == "wltc" and native[0]["step_s"] == "0.1"
    assert native[1]["error"] == "" and float(native[1]["distance_km"]) > 10
    assert native[1]["distance_km"] == native[2]["distance_km"]

    names, rows = dask_sweep.parse_list(variants.read_text())
    assert_same(native_text, dask_csv(evsim_command, ssp, tmp_path / "dask.csv", args, names, rows, client))
