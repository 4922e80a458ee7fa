#!/usr/bin/env python3
"""Report generator for `evsim range` runs (model.md section 5, energy accounting).

Usage: python -m evsim.report --out REPORT_DIR [--title TEXT] RUN_DIR [RUN_DIR ...]

Each RUN_DIR holds summary.json and trace.csv (1 Hz) written by the native runner.
Writes REPORT_DIR/report.md, one set of PNG plots and a Sankey diagram per run, and a
copy of each run's summary.json in REPORT_DIR/<run name>/summary.json.
"""
import argparse
import csv
import json
import math
import os
import shutil
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.sankey import Sankey  # noqa: E402

DPI = 110
ZOOM_S = 1800.0           # first-cycle zoom and wheel-power window
CYCLE_S = 1022.0          # city-cycle length for the regeneration comparison
REGEN_SOC = 0.95          # SOC a later cycle must start below to regenerate
SANKEY_MIN_SHARE = 0.0005  # flows below 0.05 % of E_nom are listed but not drawn
TRACE_COLUMNS = ("time", "v", "v_ref", "s", "soc", "v_bus", "v_terminal", "i_batt",
                 "T_ref", "T_brake", "T_shaft_1", "T_shaft_2", "P_wheel")
# (summary key, label); losses first, then the non-loss terms.
LOSS_GROUPS = (("rolling_resistance", "rolling resistance"), ("aerodynamic_drag", "aerodynamic drag"),
               ("motor", "motor"), ("drivetrain", "drivetrain"), ("braking", "braking"),
               ("inverter", "inverter"), ("hv_cable", "HV cable"), ("auxiliary", "auxiliary"),
               ("battery", "battery"))
OTHER_GROUPS = (("unused", "unused (left in pack)"), ("kinetic_final", "final kinetic energy"),
                ("grade", "grade work"))


def num(x):
    """Return x as a float, or NaN when it is null, non-numeric or missing."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def fmt(x, digits=1):
    """Format a number with `digits` decimals; '–' for NaN/None."""
    x = num(x)
    return "–" if not math.isfinite(x) else f"{x:.{digits}f}"


def fmt_hmm(seconds):
    """Format a duration in seconds as h:mm; '–' when unknown."""
    s = num(seconds)
    if not math.isfinite(s):
        return "–"
    minutes = int(round(s / 60.0))
    return f"{minutes // 60}:{minutes % 60:02d}"


def load_summary(run_dir):
    """Read RUN_DIR/summary.json into a dict ({} when missing or unreadable)."""
    try:
        return json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError) as err:
        print(f"warning: {run_dir}: summary.json: {err}", file=sys.stderr)
        return {}


def load_trace(run_dir):
    """Read RUN_DIR/trace.csv into {column: float array}; missing columns/cells are NaN."""
    path = run_dir / "trace.csv"
    try:
        text = path.read_text()
    except OSError as err:
        print(f"warning: {path}: {err}", file=sys.stderr)
        text = ""
    lines = text.splitlines()
    cells = next(csv.reader(lines[:1]), [])
    header = [c.rsplit(" [", 1)[0] for c in cells]  # "NAME [UNIT]"
    try:
        # The runner's own files have a number in every cell: numpy's C parser reads a city
        # run's 56,000 rows in 0.3 s, four times faster than cell by cell.
        body = lines[1:]
        data = np.loadtxt(body, delimiter=",", ndmin=2) if body else np.empty((0, len(header)))
        data = data.reshape(-1, len(header))
        columns = {c: data[:, j] for j, c in enumerate(header)}
    except ValueError:
        # Empty, non-numeric or missing cells: cell by cell, NaN where there is no number.
        rows = list(csv.DictReader(lines))
        columns = {c: np.array([num(r.get(cell)) for r in rows], dtype=float) for c, cell in zip(header, cells)}
    n = len(next(iter(columns.values()))) if columns else 0
    return {c: columns[c] if c in columns else np.full(n, math.nan) for c in TRACE_COLUMNS}


def window(trace, t0, t1):
    """Boolean mask of trace rows with t0 <= time < t1."""
    t = trace["time"]
    return (t >= t0) & (t < t1)


def save(fig, path):
    """Save a figure as PNG at DPI and close it; return the file name."""
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path.name


def plot_speed(trace, name, out, zoom):
    """Reference and actual speed (km/h) versus distance (km); `zoom` limits to ZOOM_S."""
    m = window(trace, -np.inf, ZOOM_S) if zoom else np.ones_like(trace["time"], bool)
    s_km = trace["s"][m] / 1000.0
    fig, ax = plt.subplots(figsize=(11, 4.2))
    ax.plot(s_km, trace["v_ref"][m] * 3.6, lw=1.4, color="0.55", label="reference v_ref")
    ax.plot(s_km, trace["v"][m] * 3.6, lw=0.8, color="tab:blue", label="actual v")
    ax.set_xlabel("distance (km)")
    ax.set_ylabel("speed (km/h)")
    what = f"first {ZOOM_S:.0f} s" if zoom else "whole run"
    ax.set_title(f"{name}: reference and actual speed ({what})")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    return save(fig, out / f"{name}_speed{'_zoom' if zoom else ''}.png")


def plot_battery(trace, name, out):
    """Terminal and bus voltage (V) and SOC (%) over time (h), on twin axes."""
    t_h = trace["time"] / 3600.0
    fig, ax = plt.subplots(figsize=(11, 4.2))
    ax.plot(t_h, trace["v_terminal"], lw=0.8, color="tab:blue", label="terminal voltage")
    ax.plot(t_h, trace["v_bus"], lw=0.8, color="tab:orange", alpha=0.8, label="bus voltage")
    ax.set_xlabel("time (h)")
    ax.set_ylabel("voltage (V)")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(t_h, trace["soc"] * 100.0, lw=1.6, color="tab:green", label="SOC")
    ax2.set_ylabel("SOC (%)")
    ax2.set_ylim(0, 105)
    lines = ax.get_lines() + ax2.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], loc="lower left")
    ax.set_title(f"{name}: battery voltage and state of charge")
    return save(fig, out / f"{name}_battery.png")


def regen_window_start(trace):
    """Start of the first CYCLE_S window at a multiple of CYCLE_S whose start SOC < REGEN_SOC."""
    t, soc = trace["time"], trace["soc"]
    if t.size == 0 or not np.isfinite(t).any():
        return None
    k = 1
    while k * CYCLE_S + CYCLE_S <= np.nanmax(t) + 1.0:
        i = np.searchsorted(t, k * CYCLE_S)
        if i < t.size and soc[i] < REGEN_SOC:
            return k * CYCLE_S
        k += 1
    return None


def plot_regen(trace, name, out, t_later):
    """Torque request, motor-1 shaft torque and battery current over one city cycle:
    the first (no regeneration) and, when t_later is not None, a later regenerating one."""
    starts = [0.0] + ([t_later] if t_later is not None else [])
    fig, axes = plt.subplots(len(starts), 1, figsize=(11, 4.0 * len(starts)), squeeze=False)
    for ax, t0 in zip(axes[:, 0], starts):
        m = window(trace, t0, t0 + CYCLE_S)
        t = trace["time"][m]
        soc0 = trace["soc"][m][0] * 100 if m.any() else math.nan
        ax.plot(t, trace["T_ref"][m], lw=0.9, color="0.5", label="torque request T_ref")
        ax.plot(t, trace["T_shaft_1"][m], lw=0.9, color="tab:blue", label="shaft torque motor 1")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("torque (N·m)")
        ax.grid(alpha=0.3)
        ax2 = ax.twinx()
        ax2.plot(t, trace["i_batt"][m], lw=0.7, color="tab:red", alpha=0.7, label="battery current")
        ax2.set_ylabel("battery current (A)")
        kind = "without regeneration" if t0 == 0.0 else "with regeneration"
        ax.set_title(f"{name}: cycle {t0:.0f}–{t0 + CYCLE_S:.0f} s, {kind} (SOC at start {fmt(soc0)} %)")
        lines = ax.get_lines()[:2] + ax2.get_lines()
        ax.legend(lines, [ln.get_label() for ln in lines], loc="upper right", fontsize=9)
    return save(fig, out / f"{name}_regen.png")


def plot_wheel_power(trace, name, out):
    """Power at the wheels (kW) over the first ZOOM_S seconds."""
    m = window(trace, -np.inf, ZOOM_S)
    fig, ax = plt.subplots(figsize=(11, 4.0))
    ax.plot(trace["time"][m], trace["P_wheel"][m] / 1000.0, lw=0.8, color="tab:purple")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("power at the wheels (kW)")
    ax.set_title(f"{name}: power at the wheels (first {ZOOM_S:.0f} s)")
    ax.grid(alpha=0.3)
    return save(fig, out / f"{name}_wheel_power.png")


def plot_sankey(summary, name, out):
    """Sankey of the energy delivered by the OCV source into losses, kinetic and grade.
    Returns (png name or None, labels of flows too small to draw)."""
    e_nom = num(summary.get("nominal_energy_kwh"))
    groups = summary.get("energy_kwh") or {}
    delivered = e_nom - num(groups.get("unused"))
    if not math.isfinite(delivered) or delivered <= 0 or not math.isfinite(e_nom):
        return None, []
    flows, labels, small = [delivered], [f"OCV source\n{delivered:.2f} kWh"], []
    for key, label in LOSS_GROUPS + OTHER_GROUPS[1:]:
        e = num(groups.get(key))
        if not math.isfinite(e):
            continue
        if abs(e) < SANKEY_MIN_SHARE * e_nom:
            small.append(f"{label} ({e:.4f} kWh)")
            continue
        flows.append(-e)  # outflow; a negative energy (e.g. downhill grade) becomes an inflow
        labels.append(f"{label}\n{e:.2f} kWh")
    outs = sorted(range(1, len(flows)), key=lambda i: flows[i])  # largest outflow first
    orient = [0] * len(flows)
    length = [0.3] * len(flows)
    for rank, i in enumerate(outs[1:]):
        orient[i] = 1 if rank % 2 == 0 else -1
        length[i] = 0.25 + 0.12 * (rank // 2)
    fig = plt.figure(figsize=(11, 7.5))
    ax = fig.add_subplot(1, 1, 1, xticks=[], yticks=[], frameon=False)
    sk = Sankey(ax=ax, scale=1.0 / delivered, unit=None, gap=0.35, margin=0.5, format="%.2f",
                tolerance=0.02 * delivered)
    sk.add(flows=flows, labels=labels, orientations=orient, pathlengths=length,
           facecolor="#9ecae1", edgecolor="#3182bd")
    for text in sk.finish()[0].texts:
        text.set_fontsize(9)
    ax.set_ylim(auto=True)  # Sankey fixes both limits; let the equal aspect adjust them quietly
    ax.set_title(f"{name}: energy flow from the OCV source (E_nom {e_nom:.2f} kWh)")
    return save(fig, out / f"{name}_sankey.png"), small


def table(header, rows):
    """Render a Markdown table from a header list and a list of row lists."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def summary_table(runs):
    """Markdown table of the headline results, one row per run."""
    rows = [[name, s.get("procedure", "–"), s.get("parameter_set", "–"), fmt(s.get("range_km"), 2),
             fmt_hmm(s.get("driving_time_s")), fmt(s.get("average_speed_kmh")),
             fmt(s.get("consumption_wh_per_km")), s.get("stop_reason") or "–",
             s.get("verdict") or "–", fmt(s.get("wall_time_s"), 2)] for name, s, _ in runs]
    return table(["run", "procedure", "parameter set", "range (km)", "driving time (h:mm)",
                  "average speed (km/h)", "consumption (Wh/km)", "stop reason", "verdict",
                  "wall time (s)"], rows)


def verdict_notes(runs):
    """The runner's warnings (docs/trust.md), as Markdown lines; a run whose summary.json has
    no verdict (an older runner) is said to be unchecked."""
    lines = []
    for name, s, _ in runs:
        if not s:
            continue
        verdict = s.get("verdict")
        if verdict is None:
            lines.append(f"- **{name}**: not checked (its summary.json has no verdict)")
        for w in s.get("warnings") or []:
            lines.append(f"- **{name}** ({w.get('severity', '?')}): {w.get('check', '?')}: {w.get('message', '')}")
    if not lines:
        return []
    return ["Warnings of the runner's checks (docs/trust.md); an untrusted result's numbers should "
            "not be used:", ""] + lines + [""]


def energy_table(runs):
    """Markdown table of the energy groups (kWh and % of E_nom); rows = groups, columns = runs."""
    header = ["group"] + [f"{name} {u}" for name, _, _ in runs for u in ("(kWh)", "(% E_nom)")]
    rows, totals = [], [0.0] * len(runs)
    for key, label in LOSS_GROUPS + OTHER_GROUPS:
        row = [label]
        for j, (_, s, _) in enumerate(runs):
            e, e_nom = num((s.get("energy_kwh") or {}).get(key)), num(s.get("nominal_energy_kwh"))
            totals[j] += e if math.isfinite(e) else 0.0
            row += [fmt(e, 3), fmt(100.0 * e / e_nom if e_nom else math.nan, 2)]
        rows.append(row)
    tail = {"sum of groups": [], "nominal energy E_nom": [], "balance residual": []}
    for j, (_, s, _) in enumerate(runs):
        e_nom, e_ocv = num(s.get("nominal_energy_kwh")), num(s.get("ocv_energy_kwh"))
        res = num(s.get("energy_balance_residual")) * e_ocv  # residual is relative to E_ocv
        for k, e in (("sum of groups", totals[j]), ("nominal energy E_nom", e_nom), ("balance residual", res)):
            tail[k] += [fmt(e, 3 if k != "balance residual" else 6),
                        fmt(100.0 * e / e_nom if e_nom else math.nan, 2 if k != "balance residual" else 5)]
    rows += [[k] + v for k, v in tail.items()]
    return table(header, rows)


def run_section(name, summary, trace, out):
    """Make every plot for one run; return its Markdown section."""
    md = [f"## {name}", ""]
    if trace["time"].size < 2:
        md += ["No usable trace.csv: time plots skipped.", ""]
    else:
        later = regen_window_start(trace)
        plots = [("Speed, whole run", plot_speed(trace, name, out, False)),
                 (f"Speed, first {ZOOM_S:.0f} s", plot_speed(trace, name, out, True)),
                 ("Battery voltage and SOC", plot_battery(trace, name, out)),
                 ("Torque and battery current, with and without regeneration",
                  plot_regen(trace, name, out, later)),
                 (f"Power at the wheels, first {ZOOM_S:.0f} s", plot_wheel_power(trace, name, out))]
        if later is None:
            md += [f"No later {CYCLE_S:.0f}-s cycle starts below SOC {REGEN_SOC * 100:.0f} %: "
                   "the regeneration panel shows only the first cycle.", ""]
        else:
            md += [f"Regenerating cycle: {later:.0f}–{later + CYCLE_S:.0f} s.", ""]
        for caption, png in plots:
            md += [f"### {caption}", "", f"![{caption}]({png})", ""]
    png, small = plot_sankey(summary, name, out)
    md += ["### Energy flow (Sankey)", ""]
    md += [f"![Sankey diagram]({png})", ""] if png else ["Energy data unavailable: Sankey skipped.", ""]
    if small:
        md += ["Not drawn (< 0.05 % of E_nom): " + ", ".join(small) + ".", ""]
    for event in ("break_off", "depleted"):
        ev = summary.get(event)
        if isinstance(ev, dict):
            md += [f"{event.replace('_', '-')}: at {fmt(ev.get('time_s'), 0)} s, "
                   f"{fmt(ev.get('distance_km'), 2)} km.", ""]
    return md


def section_of(job):
    """run_section for (name, summary, run dir, out), reading the run's trace: one process each."""
    name, summary, run_dir, out = job
    return run_section(name, summary, load_trace(run_dir), out)


def main(argv=None):
    """Parse the command line, build the report, return the exit code."""
    ap = argparse.ArgumentParser(description="Write a Markdown report of evsim range runs.")
    ap.add_argument("--out", required=True, type=Path, help="report directory")
    ap.add_argument("--title", default="Battery-electric vehicle range report")
    ap.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    runs = []
    for run_dir in args.runs:
        name = run_dir.resolve().name
        while name in {r[0] for r in runs}:  # two RUN_DIRs with the same basename
            name += "_"
        summary = load_summary(run_dir)
        if (run_dir / "summary.json").is_file():
            (args.out / name).mkdir(exist_ok=True)
            shutil.copyfile(run_dir / "summary.json", args.out / name / "summary.json")
        runs.append((name, summary, run_dir))
    md = [f"# {args.title}", "", "## Results", "", summary_table(runs), ""] + verdict_notes(runs) + [
          "## Energy accounting", "",
          "Shares of the nominal pack energy E_nom. All groups except unused, final kinetic "
          "energy and grade work are losses; the balance residual is E_ocv minus every "
          "accounted term (stored RC/inductor energy included).", "", energy_table(runs), ""]
    # Each run's plots on a core of their own (the plots are most of the report's time).
    jobs = [(name, summary, run_dir, args.out) for name, summary, run_dir in runs]
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    workers = min(len(jobs), cores)
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            sections = list(pool.map(section_of, jobs))
    else:
        sections = [section_of(job) for job in jobs]
    for section in sections:
        md += section
    (args.out / "report.md").write_text("\n".join(md))
    print(f"wrote {args.out / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
