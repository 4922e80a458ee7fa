#!/usr/bin/env python3
"""`evsim sweep` on Dask: each dask.distributed task runs one variant with the native runner
(`evsim range ... --out TMPDIR` in a subprocess, then reads TMPDIR/summary.json); the rows
are gathered in variant order and written as the same CSV as `evsim sweep` writes (same
columns, same order, same number format: see tools/evsim/src/sweep.rs).

Variants: --grid instance.parameter=v1,v2,... (repeatable; the cartesian product, the first
grid varying slowest) or --list VARIANTS.csv (header = qualified parameter names, one row per
variant). --set instance.parameter=value applies to every variant, before the variant's own.

Cluster: a LocalCluster of --workers processes with one thread each (default: the cores), or
an existing scheduler (--scheduler tcp://host:8786), whose workers must see the same paths.

    python tools/dask_sweep.py --ssp dist/Mamba.ssp --parameter-set mamba-seed \
        --procedure wltc --grid vehicle.m=600,800 --grid vehicle.C_d=0.3,0.337 --out sweep.csv
"""

from __future__ import annotations

import argparse
import decimal
import itertools
import json
import math
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

ENERGY_GROUPS = [
    "rolling_resistance",
    "aerodynamic_drag",
    "motor",
    "drivetrain",
    "braking",
    "inverter",
    "hv_cable",
    "auxiliary",
    "battery",
    "unused",
    "kinetic_final",
    "grade",
]

# After the parameter columns; then "error". As RESULT_COLUMNS in sweep.rs.
RESULT_COLUMNS = (
    ["range_km", "driving_time_s", "consumption_wh_per_km", "stop_reason", "energy_balance_residual"]
    + [f"{g}_kwh" for g in ENERGY_GROUPS]
    + ["wall_time_s"]
)


def default_evsim() -> list[str]:
    """$EVSIM_BIN, else <repo>/target/release/evsim, else cargo run."""
    env = os.environ.get("EVSIM_BIN")
    if env:
        return [env]
    path = REPO / "target" / "release" / "evsim"
    if path.is_file():
        return [str(path)]
    return ["cargo", "run", "--release", "-q", "-p", "evsim", "--"]


# --- variants (as sweep.rs) ----------------------------------------------------------------


def parse_grid(arg: str) -> tuple[str, list[str]]:
    if "=" not in arg:
        raise ValueError(f"--grid {arg} is not instance.parameter=v1,v2,...")
    name, values = arg.split("=", 1)
    name = name.strip()
    if "." not in name:
        raise ValueError(f"--grid {arg}: '{name}' is not of the form instance.parameter")
    values = [v.strip() for v in values.split(",")]
    if any(not v for v in values):
        raise ValueError(f"--grid {arg}: an empty value")
    return name, values


def _check_names(names):
    for i, n in enumerate(names):
        if "." not in n:
            raise ValueError(f"'{n}' is not of the form instance.parameter")
        if n in names[:i]:
            raise ValueError(f"parameter {n} is given twice")


def grid(grids: list[tuple[str, list[str]]]) -> tuple[list[str], list[list[str]]]:
    """The cartesian product; the first grid varies slowest."""
    names = [n for n, _ in grids]
    _check_names(names)
    rows = [list(r) for r in itertools.product(*[v for _, v in grids])] if grids else []
    return names, rows


def parse_list(text: str, what: str = "list") -> tuple[list[str], list[list[str]]]:
    lines = [
        (i, line)
        for i, line in enumerate(text.splitlines())
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise ValueError(f"{what}: no header line")
    names = [f.strip() for f in lines[0][1].split(",")]
    _check_names(names)
    rows = []
    for i, line in lines[1:]:
        row = [f.strip() for f in line.split(",")]
        if len(row) != len(names):
            raise ValueError(f"{what}:{i + 1}: {len(row)} fields, the header has {len(names)}")
        if any(not f for f in row):
            raise ValueError(f"{what}:{i + 1}: an empty field")
        rows.append(row)
    return names, rows


# --- the CSV format of sweep.rs --------------------------------------------------------------


def number(x) -> str:
    """A float as Rust's `{}` writes it (shortest round-trip digits, never an exponent);
    empty for null and non-finite values."""
    if x is None:
        return ""
    x = float(x)
    if not math.isfinite(x):
        return ""
    text = format(decimal.Decimal(repr(x)), "f")
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return text


def field(text: str) -> str:
    if any(c in text for c in ',"\n\r'):
        return '"' + text.replace('"', '""') + '"'
    return text


def result_fields(summary: dict) -> list[str]:
    """The result columns from a summary.json."""
    e = summary["energy_kwh"]
    return (
        [
            number(summary["range_km"]),
            number(summary["driving_time_s"]),
            number(summary["consumption_wh_per_km"]),
            field(summary["stop_reason"]),
            number(summary["energy_balance_residual"]),
        ]
        + [number(e[g]) for g in ENERGY_GROUPS]
        + [number(summary["wall_time_s"])]
    )


def to_csv(names, rows, results) -> str:
    """results: per variant, {"fields": [...]} or {"error": "..."}."""
    lines = [",".join([field(n) for n in names] + RESULT_COLUMNS + ["error"])]
    for row, result in zip(rows, results):
        fields = [field(v) for v in row]
        if "error" in result:
            fields += [""] * len(RESULT_COLUMNS) + [field(result["error"])]
        else:
            fields += result["fields"] + [""]
        lines.append(",".join(fields))
    return "\n".join(lines) + "\n"


# --- one variant (a Dask task) -----------------------------------------------------------------


def run_variant(evsim: list[str], ssp: str, parameter_set: str, procedure, step, sets) -> dict:
    """Runs `evsim range` for one variant; returns {"fields": [...]} or {"error": "..."}."""
    with tempfile.TemporaryDirectory(prefix="dask-sweep-") as out:
        cmd = list(evsim) + ["range", "--ssp", ssp, "--parameter-set", parameter_set, "--out", out]
        if procedure is not None:
            cmd += ["--procedure", procedure]
        if step is not None:
            cmd += ["--step", str(step)]
        for name, value in sets:
            cmd += ["--set", f"{name}={value}"]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True)
        except OSError as e:
            return {"error": f"cannot run {cmd[0]}: {e}"}
        if proc.returncode != 0:
            message = proc.stderr.strip()
            if message.startswith("evsim: "):
                message = message[len("evsim: "):]
            return {"error": message or f"evsim exited with status {proc.returncode}"}
        try:
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
            return {"fields": result_fields(summary)}
        except (OSError, ValueError, KeyError) as e:
            return {"error": f"summary.json: {e}"}


def sweep(
    ssp,
    parameter_set,
    names,
    rows,
    procedure=None,
    step=None,
    sets=(),
    evsim=None,
    client=None,
    n_workers=None,
):
    """Runs every variant as one Dask task; returns the results in variant order. Without a
    client, starts (and closes) a LocalCluster of n_workers one-thread processes."""
    import cloudpickle
    from dask.distributed import Client, LocalCluster

    # Workers unpickle run_variant by value: they need not import this file.
    if __name__ != "__main__":
        cloudpickle.register_pickle_by_value(sys.modules[__name__])
    evsim = [str(a) for a in (evsim or default_evsim())]
    if os.path.sep in evsim[0]:
        evsim[0] = os.path.abspath(evsim[0])
    ssp = os.path.abspath(ssp)
    base = [tuple(s) for s in sets]
    tasks = [base + list(zip(names, row)) for row in rows]
    own = None
    if client is None:
        cluster = LocalCluster(
            n_workers=n_workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
        own = (cluster, Client(cluster))
        client = own[1]
    try:
        futures = [
            client.submit(run_variant, evsim, ssp, parameter_set, procedure, step, t, pure=False)
            for t in tasks
        ]
        return client.gather(futures)
    finally:
        if own is not None:
            own[1].close()
            own[0].close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ssp", required=True)
    ap.add_argument("--parameter-set", required=True)
    ap.add_argument("--procedure")
    ap.add_argument("--step")
    ap.add_argument("--grid", action="append", default=[], metavar="INSTANCE.PARAM=V1,V2,...")
    ap.add_argument("--list", metavar="VARIANTS.csv")
    ap.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE")
    ap.add_argument("--workers", type=int, help="LocalCluster worker processes (default: cores)")
    ap.add_argument("--scheduler", help="address of a running Dask scheduler instead")
    ap.add_argument("--evsim", help="the evsim command (default: $EVSIM_BIN or target/release/evsim)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    try:
        if args.list and args.grid:
            raise ValueError("give either --grid or --list, not both")
        if args.list:
            names, rows = parse_list(Path(args.list).read_text(), args.list)
        elif args.grid:
            names, rows = grid([parse_grid(g) for g in args.grid])
        else:
            raise ValueError("no variants (--grid or --list)")
        if not rows:
            raise ValueError("the variant list is empty")
        sets = []
        for s in args.set:
            if "=" not in s:
                raise ValueError(f"--set {s} is not instance.parameter=value")
            sets.append(tuple(s.split("=", 1)))
    except ValueError as e:
        sys.exit(f"dask_sweep: {e}")
    client = None
    if args.scheduler:
        from dask.distributed import Client

        client = Client(args.scheduler)
    started = time.perf_counter()
    results = sweep(
        args.ssp,
        args.parameter_set,
        names,
        rows,
        procedure=args.procedure,
        step=args.step,
        sets=sets,
        evsim=shlex.split(args.evsim) if args.evsim else None,
        client=client,
        n_workers=args.workers,
    )
    wall = time.perf_counter() - started
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(to_csv(names, rows, results))
    failed = sum("error" in r for r in results)
    print(f"wrote {out} ({len(results)} variants, {failed} failed) in {wall:.2f} s wall")
    if failed == len(results):
        sys.exit(f"dask_sweep: every variant failed; first: {results[0]['error']}")


if __name__ == "__main__":
    main()
