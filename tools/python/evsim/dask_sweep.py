#!/usr/bin/env python3
"""`evsim sweep` on Dask: each dask.distributed task runs one variant with the native runner
(`evsim range ... --out TMPDIR` in a subprocess, then reads TMPDIR/summary.json), and the
rows are written as the same CSV as `evsim sweep` writes (same columns, same order, same
number format: see tools/evsim/src/sweep.rs).

Before a cluster starts, `evsim sweep --dry-run` checks the arguments (SSP, parameter set,
parameter names, --step, --max-time) and gives the table's header (with the parameters'
units) and provenance, and --out is checked here. Each row goes to --out as its variant
finishes, and is flushed; at the end the file is rewritten in variant order. --resume keeps
the rows of the variants that succeeded in an interrupted --out and runs the others. A
task whose worker dies is rescheduled by Dask (up to `distributed.scheduler.allowed-failures`
times, then that variant is reported as failed, with the reason, in its row).

Variants: --grid instance.parameter=v1,v2,... (repeatable; the cartesian product, the first
grid varying slowest) or --list VARIANTS.csv (header = qualified parameter names, one row per
variant). --set instance.parameter=value applies to every variant, before the variant's own.

Cluster: a LocalCluster of --workers processes with one thread each (default: the cores), or
an existing scheduler (--scheduler tcp://host:8786), whose workers must see the same paths.
Run it with the project's Python (.venv/bin/python, which has dask):

    .venv/bin/python -m evsim.dask_sweep --ssp dist/Mamba.ssp --parameter-set mamba-seed \
        --procedure wltc --grid vehicle.m=600,800 --grid vehicle.C_d=0.3,0.337 --out sweep.csv

Exit status as `evsim sweep`: 1 if a variant failed, 2 if one is untrusted (unless
--accept-untrusted).
"""

from __future__ import annotations

import argparse
import csv
import decimal
import io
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

PROVENANCE_COLUMNS = ["variant", "procedure", "parameter_set", "step_s"]

# After the parameter columns; then "error". As RESULT_COLUMNS in sweep.rs.
RESULT_COLUMNS = (
    ["range_km", "distance_km", "driving_time_s", "consumption_wh_per_km", "stop_reason",
     "energy_balance_residual"]
    + [f"{g}_kwh" for g in ENERGY_GROUPS]
    + ["wall_time_s", "verdict", "warnings"]
)

# Stop reasons that end a range test (RANGE_STOPS in sweep.rs).
RANGE_STOPS = ("depleted", "break_off")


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
    stop = summary["stop_reason"]
    warnings = "; ".join(f"{w['check']}: {w['message']}" for w in summary.get("warnings", []))
    return (
        [
            number(summary["range_km"]) if stop in RANGE_STOPS else "",
            number(summary["range_km"]),
            number(summary["driving_time_s"]),
            number(summary["consumption_wh_per_km"]),
            field(stop),
            number(summary["energy_balance_residual"]),
        ]
        + [number(e[g]) for g in ENERGY_GROUPS]
        + [number(summary["wall_time_s"]), summary["verdict"], field(warnings)]
    )


class Table:
    """The header and the provenance `evsim sweep --dry-run` reported."""

    def __init__(self, plan: dict, parameter_set: str):
        self.header = plan["header"]
        self.procedure = plan["procedure"]
        self.step = plan["step_s"]
        self.parameter_set = parameter_set

    def line(self, k: int, row: list[str], result: dict) -> str:
        fields = [str(k + 1), field(result.get("procedure") or self.procedure),
                  field(self.parameter_set), self.step]
        fields += [field(v) for v in row]
        if "error" in result:
            fields += [""] * len(RESULT_COLUMNS) + [field(result["error"])]
        else:
            fields += result["fields"] + [""]
        return ",".join(fields)


def to_csv(table: Table, rows, results) -> str:
    """The CSV in variant order; results: per variant, {"fields": [...], "procedure": ...},
    {"error": "..."} or None (not run: no line)."""
    lines = [table.header]
    lines += [table.line(k, row, r) for k, (row, r) in enumerate(zip(rows, results)) if r is not None]
    return "\n".join(lines) + "\n"


def resume_results(text: str, table: Table, rows, what: str) -> list:
    """The successful rows of an earlier run of this sweep in `text`, by variant (None: to run)."""
    records = list(csv.reader(io.StringIO(text)))
    if not text.endswith("\n") and records:
        records.pop()  # a line cut off by the interruption
    if not records or records[0] != next(csv.reader([table.header])):
        raise ValueError(f"--resume: {what} is not a table of this sweep (its header differs); "
                         "choose another --out")
    p, n = len(PROVENANCE_COLUMNS), len(rows[0]) if rows else 0
    results = [None] * len(rows)
    for rec in records[1:]:
        if len(rec) != len(records[0]):
            continue
        if rec[2] != table.parameter_set or rec[3] != table.step:
            raise ValueError(f"--resume: {what} holds a sweep of parameter set '{rec[2]}' at step "
                             f"{rec[3]} s, not '{table.parameter_set}' at {table.step} s; choose another --out")
        if rec[-1]:
            continue  # a failed variant runs again
        for k, row in enumerate(rows):
            if results[k] is None and row == rec[p:p + n]:
                results[k] = {"fields": [field(f) for f in rec[p + n:-1]], "procedure": rec[1]}
                break
    return results


# --- one variant (a Dask task) -----------------------------------------------------------------


def run_variant(evsim: list[str], ssp: str, parameter_set: str, procedure, step, sets, max_time=None) -> dict:
    """Runs `evsim range` for one variant; returns {"fields": [...], "procedure": ...} or
    {"error": "..."}. An untrusted result is a result (its verdict is in its fields)."""
    with tempfile.TemporaryDirectory(prefix="dask-sweep-") as out:
        cmd = list(evsim) + ["range", "--ssp", ssp, "--parameter-set", parameter_set, "--out", out,
                             "--accept-untrusted"]
        if max_time is not None:
            cmd += ["--max-time", str(max_time)]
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
            message = "\n".join(line for line in proc.stderr.strip().splitlines()
                                 if not line.startswith("\r"))
            if message.startswith("evsim: "):
                message = message[len("evsim: "):]
            return {"error": message or f"evsim exited with status {proc.returncode}"}
        try:
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
            return {"fields": result_fields(summary), "procedure": summary["procedure"]}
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
    max_time=None,
    done=None,
    finished=None,
    progress=False,
):
    """Runs every variant whose `done` entry is None as one Dask task; returns the results in
    variant order. `finished(k, result)` is called as each one finishes (in finishing order).
    Without a client, starts (and closes) a LocalCluster of n_workers one-thread processes."""
    import cloudpickle
    from dask.distributed import Client, LocalCluster, as_completed

    # Workers unpickle run_variant by value: they need not import this file.
    if __name__ != "__main__":
        cloudpickle.register_pickle_by_value(sys.modules[__name__])
    evsim = absolute_evsim(evsim)
    ssp = os.path.abspath(ssp)
    base = [tuple(s) for s in sets]
    results = list(done) if done is not None else [None] * len(rows)
    todo = [k for k, r in enumerate(results) if r is None]
    own = None
    if client is None and todo:
        cluster = LocalCluster(
            n_workers=n_workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
        own = (cluster, Client(cluster))
        client = own[1]
    started = time.perf_counter()
    try:
        futures = {
            client.submit(run_variant, evsim, ssp, parameter_set, procedure, step,
                          base + list(zip(names, rows[k])), max_time, pure=False): k
            for k in todo
        }
        for count, future in enumerate(as_completed(futures), 1):
            k = futures[future]
            try:
                result = future.result()
            except Exception as e:  # noqa: BLE001 - a lost task is this variant's failure
                result = {"error": f"the Dask task failed: {type(e).__name__}: {e}"}
            results[k] = result
            if finished is not None:
                finished(k, result)
            if progress:
                what = (f"error: {result['error'].splitlines()[0] if result['error'] else ''}"
                        if "error" in result else
                        f"{result['fields'][4]} after {float(result['fields'][1]):.2f} km, {result['fields'][-2]}")
                print(f"  [{count}/{len(todo)}, {time.perf_counter() - started:.1f} s] variant {k + 1}: {what}",
                      file=sys.stderr, flush=True)
        return results
    finally:
        if own is not None:
            own[1].close()
            own[0].close()


def absolute_evsim(evsim):
    evsim = [str(a) for a in (evsim or default_evsim())]
    if os.path.sep in evsim[0]:
        evsim[0] = os.path.abspath(evsim[0])
    return evsim


def plan(evsim, argv_for_evsim) -> dict:
    """`evsim sweep --dry-run`: the checks and the table's format, before any cluster starts."""
    cmd = absolute_evsim(evsim) + ["sweep"] + argv_for_evsim + ["--dry-run"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        message = proc.stderr.strip()
        raise ValueError(message[len("evsim: "):] if message.startswith("evsim: ") else message)
    return json.loads(proc.stdout)


def prepare_out(out: Path, resume: bool):
    """Checks --out before anything runs; returns the earlier text when resuming."""
    hint = "choose a writable file with --out"
    if out.is_dir():
        raise ValueError(f"--out {out}: is a directory; {hint}")
    if out.parent.exists() and not out.parent.is_dir():
        raise ValueError(f"--out {out}: {out.parent} is not a directory (Not a directory); {hint}")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"--out {out}: cannot create {out.parent}: {e.strerror}; {hint}") from None
    if out.exists():
        if not resume:
            raise ValueError(f"--out {out} exists: pass --resume to continue that sweep, "
                             "or remove it or choose another file")
        text = out.read_text()
        try:
            open(out, "a").close()
        except OSError as e:
            raise ValueError(f"--out {out}: cannot write it: {e.strerror}; {hint}") from None
        return text
    try:
        open(out, "w").close()
    except OSError as e:
        raise ValueError(f"--out {out}: cannot write it: {e.strerror}; {hint}") from None
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ssp", required=True, help="the system, e.g. dist/Mamba.ssp")
    ap.add_argument("--parameter-set", required=True, help="a parameter set of the SSP, e.g. mamba-seed")
    ap.add_argument("--procedure", help="wltc, city, consecutive, stp or custom (default: the set's)")
    ap.add_argument("--step", help="communication step, s (default: evsim's, 0.1)")
    ap.add_argument("--max-time", help="stop each run after this much simulated time, s")
    ap.add_argument("--grid", action="append", default=[], metavar="INSTANCE.PARAM=V1,V2,...",
                    help="values of one parameter (repeatable: the cartesian product)")
    ap.add_argument("--list", metavar="VARIANTS.csv", help="one variant per row, header = parameter names")
    ap.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE",
                    help="a fixed parameter value for every variant (repeatable)")
    ap.add_argument("--workers", type=int, help="LocalCluster worker processes (default: cores)")
    ap.add_argument("--scheduler", help="address of a running Dask scheduler instead")
    ap.add_argument("--evsim", help="the evsim command (default: $EVSIM_BIN or target/release/evsim)")
    ap.add_argument("--out", required=True, help="the CSV to write (rows appear as variants finish)")
    ap.add_argument("--resume", action="store_true", help="continue an interrupted --out")
    ap.add_argument("--accept-untrusted", action="store_true", help="exit 0 despite untrusted variants")
    args = ap.parse_args(argv)
    evsim = shlex.split(args.evsim) if args.evsim else None
    out = Path(args.out)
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
        passed = ["--ssp", args.ssp, "--parameter-set", args.parameter_set, "--out", str(out)]
        for flag, value in [("--procedure", args.procedure), ("--step", args.step), ("--max-time", args.max_time),
                            ("--list", args.list)]:
            if value is not None:
                passed += [flag, value]
        for g in args.grid:
            passed += ["--grid", g]
        for s in args.set:
            passed += ["--set", s]
        table = Table(plan(evsim, passed), args.parameter_set)
        earlier = prepare_out(out, args.resume)
        done = resume_results(earlier, table, rows, str(out)) if earlier is not None else None
    except (ValueError, OSError) as e:
        sys.exit(f"dask_sweep: {e}")
    kept = sum(r is not None for r in done) if done else 0
    # What is kept replaces the file at once (an interruption now loses nothing); then each
    # variant's line is appended as it finishes.
    sorted_path = out.with_name(out.name + ".sorting")
    sorted_path.write_text(to_csv(table, rows, done or [None] * len(rows)))
    os.replace(sorted_path, out)
    with open(out, "a") as journal:

        def finished(k, result):
            journal.write(table.line(k, rows[k], result) + "\n")
            journal.flush()

        print(f"dask_sweep: {len(rows) - kept} variant(s) of {args.parameter_set}"
              + (f" ({kept} of {len(rows)} kept from {out})" if args.resume else ""), file=sys.stderr, flush=True)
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
            evsim=evsim,
            client=client,
            n_workers=args.workers,
            max_time=args.max_time,
            done=done,
            finished=finished,
            progress=True,
        )
        wall = time.perf_counter() - started
    sorted_path.write_text(to_csv(table, rows, results))
    os.replace(sorted_path, out)
    failed = [k for k, r in enumerate(results) if "error" in r]
    untrusted = [k for k, r in enumerate(results) if "fields" in r and r["fields"][-2] == "untrusted"]
    print(f"wrote {out} ({len(results)} variant(s): {len(results) - kept} ran, {kept} kept, "
          f"{len(failed)} failed, {len(untrusted)} untrusted) in {wall:.2f} s wall")

    def which(ks):
        shown = [f"{k + 1} ({' '.join(f'{n}={v}' for n, v in zip(names, rows[k]))})" for k in ks[:10]]
        return ", ".join(shown) + (f" and {len(ks) - 10} more" if len(ks) > 10 else "")

    if failed:
        print(f"dask_sweep: {len(failed)} of {len(results)} variant(s) failed: {which(failed)}; "
              f"see the error column of {out}", file=sys.stderr)
        sys.exit(1)
    if untrusted and not args.accept_untrusted:
        print(f"dask_sweep: {len(untrusted)} of {len(results)} variant(s) untrusted: {which(untrusted)}; "
              f"see the verdict and warnings columns of {out}, or pass --accept-untrusted", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
