"""The notebook API: run a study, sweep parameters, write the report (write_report: the
name `report` is the report module's).

    import evsim
    r = evsim.run("dist/Mamba.ssp", procedure="wltc")
    r.summary["consumption_wh_per_km"], r.trace["v"], r.units["v"]

`master="native"` runs `evsim range` (the Rust master) in a subprocess; `master="fmpy"` runs
the FMPy master of evsim.harness in this process. Both return a Result whose summary has
the keys of summary.json and whose trace is a pandas DataFrame (plain column names, the
units in `Result.units` and `trace.attrs["units"]`). docs/python.md has the reference.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from .errors import EvsimError, FmuError
from .result import Result, with_units
from .study import Study

# <checkout>/tools/python/evsim/api.py -> <checkout>
CHECKOUT = Path(__file__).resolve().parents[3]
MASTERS = ("native", "fmpy")


def find_evsim(evsim=None) -> list:
    """The `evsim` command: the argument (a path or a command list), else $EVSIM_BIN, else
    target/release/evsim of this checkout, else `evsim` on the PATH."""
    if evsim is not None:
        command = [str(evsim)] if isinstance(evsim, (str, os.PathLike)) else [str(a) for a in evsim]
    elif os.environ.get("EVSIM_BIN"):
        command = [os.environ["EVSIM_BIN"]]
    elif (CHECKOUT / "target" / "release" / "evsim").is_file():
        command = [str(CHECKOUT / "target" / "release" / "evsim")]
    elif shutil.which("evsim"):
        command = [shutil.which("evsim")]
    else:
        raise EvsimError("no evsim binary: build it (cargo build --release -p evsim), or pass "
                         "evsim=PATH, or set EVSIM_BIN")
    if os.path.sep in command[0]:
        command[0] = os.path.abspath(command[0])
        if not os.path.isfile(command[0]):
            raise EvsimError(f"evsim binary {command[0]} does not exist")
    return command


def _evsim_failure(stderr: str, returncode: int) -> EvsimError:
    """One exception from a failed `evsim` run: FmuError when an FMU refused or failed (the
    runner quotes the FMU's message after 'returned fmi2Error:'), else EvsimError."""
    lines = [ln for ln in stderr.replace("\r", "\n").splitlines()
             if ln.strip() and not ln.lstrip().startswith("t = ")]
    message = "\n".join(lines) or f"evsim exited with status {returncode}"
    if message.startswith("evsim: "):
        message = message[len("evsim: "):]
    m = re.search(r"returned (fmi2Error|fmi2Fatal|fmi2Discard)", message)
    if m:
        instance = message.split(".", 1)[0].split(":", 1)[0].split(" ", 1)[0]
        return FmuError(message, instance=instance, status=m.group(1), messages=[message])
    return EvsimError(message)


def run(
    ssp,
    parameter_set="mamba-seed",
    procedure=None,
    master="native",
    step=None,
    max_time=None,
    sets=None,
    trace=True,
    out=None,
    evsim=None,
    name=None,
) -> Result:
    """Runs the study on the SSP's system; returns a Result.

    parameter_set: one of the SSP's parameter sets. procedure: wltc, city, consecutive, stp
    or custom (None: the parameter set's own). master: "native" (`evsim range`) or "fmpy"
    (evsim.harness). step: communication step in s (None: the study's default). max_time:
    stop after this much simulated time, s. sets: {"instance.parameter": value} applied
    after the parameter set (native: values may carry units where evsim accepts them).
    trace: read the trace (False: summary only). out: keep the run's files in this
    directory (native: evsim's own summary.json and trace.csv). evsim: the evsim binary.
    An FMU's refusal or failure raises FmuError with the FMU's message; any other failure
    EvsimError.
    """
    if master not in MASTERS:
        raise EvsimError(f"master {master!r} is not one of {', '.join(MASTERS)}")
    pairs = list(sets.items()) if isinstance(sets, dict) else list(sets or [])
    if master == "fmpy":
        from . import harness

        result = Result.from_harness(harness.run(ssp, parameter_set, procedure, step, pairs, max_time,
                                                 trace=trace), name)
        if out is not None:
            result.save(out)
        return result

    command = find_evsim(evsim) + ["range", "--ssp", str(ssp), "--parameter-set", parameter_set]
    if procedure is not None:
        command += ["--procedure", procedure]
    if step is not None:
        command += ["--step", repr(float(step))]
    if max_time is not None:
        command += ["--max-time", repr(float(max_time))]
    for key, value in pairs:
        if isinstance(value, bool):
            value = "true" if value else "false"
        command += ["--set", f"{key}={value}"]
    keep = out is not None
    directory = Path(out) if keep else Path(tempfile.mkdtemp(prefix="evsim-run-"))
    try:
        proc = subprocess.run(command + ["--out", str(directory), "--accept-untrusted"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise _evsim_failure(proc.stderr, proc.returncode)
        units = Study.from_ssp(ssp).units if _has_study(ssp) else None
        result = Result.from_dir(directory, "native", name or (directory.name if keep else None), units)
        result.name = result.name if (keep or name) else f"{result.summary.get('procedure', 'run')}-native"
        if trace is False:
            result.trace = None
        if not keep:
            result.out = None
        return result
    finally:
        if not keep:
            shutil.rmtree(directory, ignore_errors=True)


def _has_study(ssp) -> bool:
    import zipfile

    try:
        with zipfile.ZipFile(ssp) as z:
            return "resources/evsim-study.json" in z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False


def _grid_argument(name, values) -> str:
    if isinstance(values, str):
        return f"{name}={values}"
    return f"{name}=" + ",".join(str(v) for v in values)


def sweep(
    ssp,
    parameter_set="mamba-seed",
    grid=None,
    variants=None,
    procedure=None,
    step=None,
    max_time=None,
    sets=None,
    jobs=None,
    out=None,
    evsim=None,
):
    """Runs `evsim sweep`; returns its table as a DataFrame (one row per variant; plain
    column names, units in `.attrs["units"]`, e.g. "vehicle.m" -> "kg").

    grid: {"instance.parameter": values} (a list, or a string evsim reads, e.g. "600,700");
    the cartesian product, the first parameter varying slowest. variants: instead, a
    DataFrame or list of dicts, one variant per row. sets: fixed values for every variant.
    jobs: threads (default: the cores). out: keep the CSV there. A variant that fails has
    its message in the `error` column; a sweep that cannot start raises EvsimError.
    """
    import pandas as pd

    if (grid is None) == (variants is None):
        raise EvsimError("give either grid or variants")
    work = Path(tempfile.mkdtemp(prefix="evsim-sweep-"))
    try:
        command = find_evsim(evsim) + ["sweep", "--ssp", str(ssp), "--parameter-set", parameter_set]
        if grid is not None:
            for name, values in grid.items():
                command += ["--grid", _grid_argument(name, values)]
        else:
            frame = pd.DataFrame(variants)
            listed = work / "variants.csv"
            frame.to_csv(listed, index=False, lineterminator="\n")
            command += ["--list", str(listed)]
        for flag, value in [("--procedure", procedure), ("--step", step), ("--max-time", max_time),
                            ("--jobs", jobs)]:
            if value is not None:
                command += [flag, str(value)]
        pairs = list(sets.items()) if isinstance(sets, dict) else list(sets or [])
        for key, value in pairs:
            command += ["--set", f"{key}={value}"]
        table = Path(out) if out is not None else work / "sweep.csv"
        proc = subprocess.run(command + ["--out", str(table), "--accept-untrusted"],
                              capture_output=True, text=True)
        # rc 1 with a table: a variant failed (its row says why); without one: no sweep
        if proc.returncode != 0 and not (table.is_file() and table.stat().st_size > 0):
            raise _evsim_failure(proc.stderr, proc.returncode)
        frame = pd.read_csv(table, keep_default_na=False, na_values=[""],
                            dtype={"error": str, "warnings": str, "stop_reason": str})
        frame = with_units(frame)
        for text in ("error", "warnings"):
            if text in frame:
                frame[text] = frame[text].fillna("")
        return frame
    finally:
        shutil.rmtree(work, ignore_errors=True)


def write_report(out_dir, runs, title=None) -> Path:
    """Writes the report of `runs` (Results, run directories, or a list of them) into
    out_dir with evsim.report; returns out_dir/report.md. Results without a directory are
    saved first (in a temporary directory named after each result)."""
    import importlib

    report_module = importlib.import_module("evsim.report")

    runs = [runs] if isinstance(runs, (Result, str, os.PathLike)) else list(runs)
    scratch = Path(tempfile.mkdtemp(prefix="evsim-report-"))
    try:
        dirs = []
        for k, r in enumerate(runs):
            if isinstance(r, Result) and r.out is None:
                copy = scratch / str(k) / r.name  # the report names a run after its directory
                Result(r.summary, r.trace, r.master, r.name).save(copy)
                dirs.append(str(copy))
            elif isinstance(r, Result):
                dirs.append(str(r.out))
            else:
                dirs.append(str(r))
        argv = ["--out", str(out_dir)] + (["--title", title] if title else []) + dirs
        try:
            report_module.main(argv)
        except SystemExit as e:
            if e.code not in (None, 0):
                raise EvsimError(f"report: {e.code}") from None
        return Path(out_dir) / "report.md"
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
