#!/usr/bin/env python3
"""The report of `evsim range` runs: report.md with PNG plots, and report.html beside it.

Usage: python -m evsim.report --out REPORT_DIR [--title TEXT] RUN_DIR [RUN_DIR ...]
From Python: evsim.report.write_report(out_dir, run_dirs, title=...).

Each RUN_DIR holds summary.json and trace.csv (1 Hz) written by the native runner; the energy
groups (key, label, kind) come from summary.json. Writes REPORT_DIR/report.md, its PNGs,
REPORT_DIR/report.html (self-contained: interactive plots, the tables, the Sankey diagrams) and
a copy of each run's summary.json in REPORT_DIR/<run name>/summary.json. docs/report.md says
what each part shows.
"""
import argparse
import math
import os
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from . import report_html as rh
from . import report_plots as rp
from .report_data import (SANKEY_MIN_SHARE, RunError, cycles, energy_groups, load_summary,
                          load_trace, num, sankey_flows)

DEFAULT_TITLE = "Battery-electric vehicle range report"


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


def md_table(header, rows):
    """A Markdown table from a header list and a list of row lists."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def results_table(runs):
    """(header, rows) of the headline results, one row per run."""
    rows = [[name, s.get("procedure", "–"), s.get("parameter_set", "–"), fmt(s.get("range_km"), 2),
             fmt_hmm(s.get("driving_time_s")), fmt(s.get("average_speed_kmh")),
             fmt(s.get("consumption_wh_per_km")), s.get("stop_reason") or "–",
             s.get("verdict") or "–", fmt(s.get("wall_time_s"), 2)] for name, s, _ in runs]
    return (["run", "procedure", "parameter set", "range (km)", "driving time (h:mm)",
             "average speed (km/h)", "consumption (Wh/km)", "stop reason", "verdict",
             "wall time (s)"], rows)


def verdict_notes(runs):
    """The runner's warnings (docs/trust.md) as lines; a run whose summary.json has no verdict
    (an older runner) is said to be unchecked."""
    lines = []
    for name, s, _ in runs:
        if s.get("verdict") is None:
            lines.append(f"**{name}**: not checked (its summary.json has no verdict)")
        for w in s.get("warnings") or []:
            lines.append(f"**{name}** ({w.get('severity', '?')}): {w.get('check', '?')}: "
                         f"{w.get('message', '')}")
    return lines


def energy_table(runs):
    """(header, rows) of the energy groups, one row per group (in summary.json's table order,
    groups of any run), one column per run: kWh and share of E_nom; then the sum of the groups,
    E_nom and the balance residual as summary.json gives it (relative to E_ocv)."""
    order, meta = [], {}
    for _, s, _ in runs:
        for g in energy_groups(s):
            if g.key not in meta:
                order.append(g.key)
                meta[g.key] = g
    header = ["group", "kind"] + [f"{name}: kWh (% of E_nom)" for name, _, _ in runs]
    rows = []
    for key in order:
        row = [meta[key].label, meta[key].kind]
        for _, s, _ in runs:
            e = {g.key: g.kwh for g in energy_groups(s)}.get(key, math.nan)
            row.append(share_cell(e, num(s.get("nominal_energy_kwh"))))
        rows.append(row)
    total, nominal, residual = ["sum of groups", ""], ["nominal energy E_nom", ""], \
        ["balance residual (share of E_ocv)", ""]
    for _, s, _ in runs:
        e_nom = num(s.get("nominal_energy_kwh"))
        groups = [g.kwh for g in energy_groups(s) if math.isfinite(g.kwh)]
        total.append(share_cell(sum(groups) if groups else math.nan, e_nom))
        nominal.append(share_cell(e_nom, e_nom))
        r, e_ocv = num(s.get("energy_balance_residual")), num(s.get("ocv_energy_kwh"))
        residual.append("–" if not math.isfinite(r) else f"{r:.3g} ({r * e_ocv:.6f} kWh)")
    return header, rows + [total, nominal, residual]


def share_cell(e, whole):
    """'6.900 (32.78 %)': a value in kWh and its share of `whole`."""
    if not math.isfinite(e):
        return "–"
    share = 100.0 * e / whole if whole and math.isfinite(whole) else math.nan
    return f"{e:.3f} ({fmt(share, 2)} %)"


def small_flows_table(flows):
    """(header, rows) of the groups the Sankey does not draw, with energy and share."""
    return (["not drawn (too small)", "kind", "kWh", "% of E_ocv"],
            [[g.label, g.kind, fmt(g.kwh, 4), fmt(100 * flows.share(g), 3)] for g in flows.small])


SANKEY_NOTE = ("The source is the energy drawn from the cells' open-circuit voltage (E_ocv); "
               "every energy group it feeds is either a band of the diagram or a row of the "
               f"table under it (a flow under {100 * SANKEY_MIN_SHARE:g} % of E_ocv is too thin "
               "to draw). The energy left in the pack (E_nom - E_ocv) is not part of this flow; "
               "the RC pairs' stored energy and the balance residual are not drawn either.")


def run_parts(name, summary, trace, cyc, out):
    """Make one run's plots; return its parts (report_html.run_section's list, which the
    Markdown is also written from). The "-md" parts are in report.md only, where report.html's
    interactive figures show the same (zoom, energy per cycle); "-html" parts in report.html
    only."""
    parts = []
    if trace.rows < 2:
        parts.append(("p", "No usable trace.csv: time plots skipped."))
    else:
        later = rp.regen_cycle(cyc)
        parts += [("h3-html", "Trace (drag to zoom into any part of the run)"), ("trace", None),
                  ("h3", "Speed in each drive cycle"),
                  ("p", f"{len(cyc)} drive cycles (the reference restarting the way the run "
                        "began), overlaid from the first (dark) to the last (yellow); the "
                        "reference dashed red on top."),
                  ("img", (out / rp.plot_speed_cycles(trace, cyc, name, out), "speed per cycle",
                           f"{name}-speed-cycles")),
                  ("h3-md", f"Speed, first {rp.ZOOM_S:.0f} s"),
                  ("img-md", (out / rp.plot_speed_zoom(trace, name, out), "speed, zoomed",
                           f"{name}-speed-zoom")),
                  ("h3", "Energy per cycle"), ("cycles", None),
                  ("img-md", (out / rp.plot_cycle_energy(cyc, name, out), "energy per cycle",
                           f"{name}-cycle-energy")),
                  ("h3", "Battery: state of charge and voltages"),
                  ("img", (out / rp.plot_battery(trace, name, out), "battery",
                           f"{name}-battery")),
                  ("h3", "Torque and battery current, with and without regeneration")]
        if later is None:
            parts.append(("p", f"No later cycle starts below SOC {rp.REGEN_SOC * 100:.0f} %: "
                               "only the first cycle is shown."))
        else:
            parts.append(("p", "The first cycle starts at a full pack: while the SOC is at or "
                               "above the driver's soc_regen the torque limiter brakes by "
                               "friction alone; cycle "
                               f"{later.index + 1} ({later.t0_s:.0f}–"
                               f"{later.t0_s + later.duration_s:.0f} s) is the first that starts "
                               f"below {rp.REGEN_SOC * 100:.0f} % and regenerates throughout."))
        parts += [("img", (out / rp.plot_regen(trace, cyc, name, out, later), "regeneration",
                           f"{name}-regen")),
                  ("h3-md", f"Power at the wheels, first {rp.ZOOM_S:.0f} s"),
                  ("img-md", (out / rp.plot_wheel_power(trace, name, out), "wheel power",
                           f"{name}-wheel-power"))]
        if rp.has_cabin(trace):
            parts += [("h3", "Climate: cabin and pack temperature, HVAC power"),
                      ("img", (out / rp.plot_climate(trace, name, out), "climate",
                               f"{name}-climate"))]
    parts.append(("h3", "Energy flow (Sankey)"))
    flows = sankey_flows(summary)
    if flows is None:
        parts.append(("p", "Energy data unavailable: Sankey skipped."))
    else:
        parts += [("img", (out / rp.plot_sankey(flows, name, out), "Sankey diagram",
                           f"{name}-sankey"))]
        if flows.small:
            parts.append(("table", (*small_flows_table(flows), f"{name}-sankey-table")))
        parts.append(("p", SANKEY_NOTE))
    for event in ("break_off", "depleted"):
        ev = summary.get(event)
        if isinstance(ev, dict):
            parts.append(("p", f"{event.replace('_', '-')}: at {fmt(ev.get('time_s'), 0)} s, "
                               f"{fmt(ev.get('distance_km'), 2)} km."))
    return parts


def parts_markdown(name, parts):
    """One run's Markdown section from its parts."""
    md = [f"## {name}", ""]
    for kind, value in parts:
        if kind in ("h3", "h3-md"):
            md += [f"### {value}", ""]
        elif kind == "p":
            md += [value, ""]
        elif kind in ("img", "img-md"):
            path, alt, _ = value
            md += [f"![{alt}]({Path(path).name})", ""]
        elif kind == "table":
            md += [md_table(value[0], value[1]), ""]
    return md


def section_of(job):
    """One run's Markdown lines, HTML section and interactive data: a process each."""
    index, name, summary, run_dir, out = job
    trace = load_trace(run_dir)
    cyc = cycles(trace, num(summary.get("ocv_energy_kwh")))
    parts = run_parts(name, summary, trace, cyc, out)
    run_id = f"run{index}"
    payload = rh.run_payload(run_id, trace, cyc)
    print(f"{name}: figures written", flush=True)
    return parts_markdown(name, parts), rh.run_section(run_id, name, parts), payload


def run_names(run_dirs):
    """A unique name per run directory: its basename, or parent-basename when two share one."""
    names = []
    for d in run_dirs:
        d = Path(d).resolve()
        name = d.name
        if name in names or sum(Path(x).resolve().name == name for x in run_dirs) > 1:
            name = f"{d.parent.name}-{d.name}"
        while name in names:
            name += "_"
        names.append(name)
    return names


def write_report(out, run_dirs, title=DEFAULT_TITLE):
    """Write the report of run_dirs into out; return (report.md path, report.html path).
    Raises RunError when a run directory has no readable summary.json."""
    out, run_dirs = Path(out), [Path(d) for d in run_dirs]
    runs = [(name, load_summary(d), d) for name, d in zip(run_names(run_dirs), run_dirs)]
    out.mkdir(parents=True, exist_ok=True)
    for name, _, d in runs:
        (out / name).mkdir(exist_ok=True)
        shutil.copyfile(d / "summary.json", out / name / "summary.json")
    # Each run's plots on a core of their own (the plots are most of the report's time).
    jobs = [(i, name, summary, d, out) for i, (name, summary, d) in enumerate(runs)]
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    workers = min(len(jobs), cores)
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            sections = list(pool.map(section_of, jobs))
    else:
        sections = [section_of(job) for job in jobs]

    results = results_table(runs)
    notes = verdict_notes(runs)
    energy = energy_table(runs)
    energy_note = ("Shares of the nominal pack energy E_nom. The kind says which groups are "
                   "losses; the balance residual is E_ocv minus every accounted term (stored "
                   "RC/inductor energy included), relative to E_ocv as in summary.json and in "
                   "evsim range's last line.")
    md = [f"# {title}", "", "## Results", "", md_table(*results), ""]
    if notes:
        md += ["Warnings of the runner's checks (docs/trust.md); an untrusted result's numbers "
               "should not be used:", ""] + [f"- {line}" for line in notes] + [""]
    md += ["## Energy accounting", "", energy_note, "", md_table(*energy), "",
           "report.html beside this file has the same tables and an interactive, zoomable "
           "trace of each run.", ""]
    for section, _, _ in sections:
        md += section
    md_path = out / "report.md"
    md_path.write_text("\n".join(md))

    blocks = [("Results", rh.html_table(*results))]
    if notes:
        blocks.append(("Warnings of the runner's checks", "<ul>" + "".join(
            f"<li>{rh.html.escape(line.replace('**', ''))}</li>" for line in notes) + "</ul>"))
    blocks.append(("Energy accounting", f'<p class="note">{rh.html.escape(energy_note)}</p>'
                   + rh.html_table(*energy)))
    html_path = out / "report.html"
    html_path.write_text(rh.page(title, blocks, [s for _, s, _ in sections],
                                 [p for _, _, p in sections]))
    return md_path, html_path


def main(argv=None):
    """Parse the command line, build the report, return the exit code."""
    ap = argparse.ArgumentParser(
        description="Write report.md (with PNG plots) and a self-contained report.html of "
                    "evsim range runs.")
    ap.add_argument("--out", required=True, type=Path, help="report directory (created)")
    ap.add_argument("--title", default=DEFAULT_TITLE, help="the report's title")
    ap.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR",
                    help="a directory with summary.json and trace.csv (evsim range --out)")
    args = ap.parse_args(argv)
    start = time.perf_counter()
    try:
        md_path, html_path = write_report(args.out, args.runs, args.title)
    except RunError as err:
        print(f"evsim.report: {err}", file=sys.stderr)
        return 1
    print(f"wrote {md_path} and {html_path} in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
