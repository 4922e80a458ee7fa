"""What the report reads from a run directory and derives from it, without drawing anything:
summary.json, trace.csv (either header form), the energy groups, the Sankey's flows, and
the run cut into drive cycles."""
import csv
import json
import math
import sys
from dataclasses import dataclass

import numpy as np

from .result import split_header

# The trace columns the plots use; a trace without one of them gets NaN there.
TRACE_COLUMNS = ("time", "v", "v_ref", "s", "soc", "v_bus", "v_terminal", "i_batt",
                 "T_ref", "T_brake", "T_shaft_1", "T_shaft_2", "P_wheel", "T_batt", "T_cabin",
                 "P_hvac")
# A flow below this share of the Sankey's source is listed in the table under it, not drawn:
# at 0.5 % a band is under 3 pixels thick in a 110-dpi figure, too thin to see or to label.
SANKEY_MIN_SHARE = 0.005
# A drive cycle starts again wherever the reference speed repeats the run's first CYCLE_SIG_S
# seconds to within CYCLE_TOL_MPS. Not exactly: a segment that follows a constant-speed hold
# (stp's DS2) starts between two 1 Hz rows, which shifts its samples by up to 1 s. Two minutes
# of the WLTC's start (idle, then three micro-trips) recur nowhere else in the cycle.
CYCLE_SIG_S = 120.0
CYCLE_TOL_MPS = 1.0


class RunError(Exception):
    """A run directory the report cannot use (no readable summary.json)."""


def num(x):
    """Return x as a float, or NaN when it is null, non-numeric or missing."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def load_summary(run_dir):
    """RUN_DIR/summary.json as a dict; RunError when it is missing or not JSON."""
    path = run_dir / "summary.json"
    try:
        summary = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise RunError(f"{path}: {err}") from err
    if not isinstance(summary, dict):
        raise RunError(f"{path}: not a JSON object")
    return summary


@dataclass
class Trace:
    """The trace's columns as float arrays (every name of TRACE_COLUMNS present, NaN where the
    file lacks it) and the units its header declares (name -> unit; empty for a plain header)."""
    columns: dict
    units: dict

    def __getitem__(self, name):
        return self.columns[name]

    @property
    def rows(self):
        return self.columns["time"].size


def load_trace(run_dir):
    """RUN_DIR/trace.csv; an empty Trace (with a warning) when it is missing."""
    path = run_dir / "trace.csv"
    try:
        text = path.read_text()
    except OSError as err:
        print(f"warning: {path}: {err}", file=sys.stderr)
        text = ""
    return parse_trace(text)


def parse_trace(text):
    """A Trace from the text of a trace.csv with a `NAME [UNIT]` or a plain header."""
    lines = text.splitlines()
    cells = next(csv.reader(lines[:1]), [])
    header = [split_header(c) for c in cells]
    names = [n for n, _ in header]
    units = {n: u for n, u in header if u is not None}
    try:
        # The runner's own files have a number in every cell: numpy's C parser reads a city
        # run's 56,000 rows in 0.3 s, four times faster than cell by cell.
        body = lines[1:]
        data = np.loadtxt(body, delimiter=",", ndmin=2) if body else np.empty((0, len(names)))
        data = data.reshape(-1, len(names))
        columns = {c: data[:, j] for j, c in enumerate(names)}
    except ValueError:
        # Empty, non-numeric or missing cells: cell by cell, NaN where there is no number.
        rows = list(csv.reader(lines[1:]))
        columns = {c: np.array([num(r[j]) if j < len(r) else math.nan for r in rows], dtype=float)
                   for j, c in enumerate(names)}
    n = len(next(iter(columns.values()))) if columns else 0
    full = {c: columns[c] if c in columns else np.full(n, math.nan) for c in TRACE_COLUMNS}
    return Trace(full, units)


@dataclass
class Group:
    """One energy group of a run: summary.json's key, label and kind, and its value."""
    key: str
    label: str
    kind: str       # "loss", "other", or "–" when the summary does not say
    kwh: float
    drawn_from_source: bool  # part of what the OCV source delivered (false: the unused energy)


def energy_groups(summary):
    """The run's energy groups in summary.json's table order.

    Their metadata come from the summary's `energy_groups` (written from the study definition);
    a summary without it (an older runner) has its `energy_kwh` keys as labels and no kind.
    The source of the Sankey is E_ocv, the energy drawn from the OCV source; the energy left
    in the pack is not part of it. That group is the one with `in_balance` false; where the
    summary does not say, the first group that is not a loss and whose value is E_nom - E_ocv."""
    values = summary.get("energy_kwh") or {}
    meta = summary.get("energy_groups")
    if not isinstance(meta, list):
        meta = [{"key": k, "label": k.replace("_", " ")} for k in values]
    e_nom, e_ocv = num(summary.get("nominal_energy_kwh")), num(summary.get("ocv_energy_kwh"))
    left = e_nom - e_ocv
    says = any("in_balance" in g for g in meta)
    groups, found_left = [], False
    for g in meta:
        key = g.get("key")
        e = num(values.get(key))
        kind = g.get("kind") or "–"
        if says:
            in_balance = bool(g.get("in_balance", True))
        else:
            in_balance = not (not found_left and kind != "loss" and math.isfinite(e)
                              and math.isfinite(left)
                              and abs(e - left) <= 1e-9 * max(abs(e_nom), 1.0))
            found_left = found_left or not in_balance
        groups.append(Group(key, g.get("label") or key, kind, e, in_balance))
    return groups


@dataclass
class SankeyFlows:
    """The Sankey of one run: the source (E_ocv), the flows drawn (outflows positive, inflows such
    as downhill grade work negative) and those too small to draw, each as a Group."""
    source_kwh: float
    drawn: list
    small: list

    def share(self, group):
        return group.kwh / self.source_kwh


def sankey_flows(summary, min_share=SANKEY_MIN_SHARE):
    """The Sankey's flows, or None when the summary has no usable energies."""
    source = num(summary.get("ocv_energy_kwh"))
    if not math.isfinite(source) or source <= 0:
        return None
    drawn, small = [], []
    for g in energy_groups(summary):
        if not g.drawn_from_source:
            continue
        if math.isfinite(g.kwh) and abs(g.kwh) >= min_share * source:
            drawn.append(g)
        else:
            small.append(g)
    return SankeyFlows(source, drawn, small)


def time_step(trace):
    """The trace's row spacing in seconds (its median), or NaN with fewer than two rows."""
    t = trace["time"]
    return float(np.median(np.diff(t))) if t.size > 1 else math.nan


def cycle_starts(trace, sig_s=CYCLE_SIG_S):
    """Row indices where the drive cycle starts again: the run's first sig_s seconds of v_ref
    recur there (within CYCLE_TOL_MPS). [0] when the reference never repeats (or the trace is
    too short)."""
    v_ref = trace["v_ref"]
    dt = time_step(trace)
    if not math.isfinite(dt) or dt <= 0:
        return [0] if v_ref.size else []
    n = int(round(sig_s / dt))
    if v_ref.size < 2 * n or not np.nanmax(v_ref[:n]) > 0:  # a standstill start says nothing
        return [0]
    sig = v_ref[:n]
    windows = np.lib.stride_tricks.sliding_window_view(v_ref, n)
    err = np.max(np.abs(windows - sig), axis=1)
    starts = [0]
    for i in np.flatnonzero(err <= CYCLE_TOL_MPS):
        if i < n:
            continue
        if i < starts[-1] + n:  # the same restart, a row or two away: keep the closest match
            if len(starts) > 1 and err[i] < err[starts[-1]]:
                starts[-1] = int(i)
        else:
            starts.append(int(i))
    return starts


@dataclass
class Cycle:
    """One drive cycle of a run: rows [i0, i1), its start time, distance, SOC at its start, and
    its share of the energy drawn from the OCV source (kWh; see cycles)."""
    index: int
    i0: int
    i1: int
    t0_s: float
    duration_s: float
    distance_km: float
    soc0: float
    ocv_kwh: float

    @property
    def wh_per_km(self):
        return 1000.0 * self.ocv_kwh / self.distance_km if self.distance_km > 0 else math.nan


def cycles(trace, e_ocv_kwh=math.nan):
    """The run cut at cycle_starts. Each cycle's energy is summary.json's E_ocv split in
    proportion to the cycle's SOC drop times its mean terminal voltage (charge times a proxy
    of the open-circuit voltage): SOC is a state, exact at every row, whereas a sum of the 1 Hz
    rows' current over-counts (the rows fall on whole seconds, where the WLTC's acceleration
    steps and the current peaks: +4.5 % of charge over the city run)."""
    t, s, soc = trace["time"], trace["s"], trace["soc"]
    if t.size < 2:
        return []
    dt = time_step(trace)
    bounds = cycle_starts(trace) + [t.size]
    spans = list(zip(bounds[:-1], bounds[1:]))
    weights = []
    for i0, i1 in spans:
        end = min(i1, t.size - 1)
        weights.append((soc[i0] - soc[end]) * np.nanmean(trace["v_terminal"][i0:i1]))
    total = float(np.nansum(weights))
    out = []
    for k, ((i0, i1), w) in enumerate(zip(spans, weights)):
        end = min(i1, t.size - 1)
        share = w / total if total > 0 else math.nan
        out.append(Cycle(k, i0, i1, float(t[i0]), float(t[i1 - 1] - t[i0] + dt),
                         float((s[end] - s[i0]) / 1000.0), float(soc[i0]),
                         float(e_ocv_kwh * share)))
    return out
