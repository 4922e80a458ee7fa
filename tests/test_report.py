"""evsim.report on synthetic runs: report.md, tables, every referenced PNG, the Sankey's
completeness and label layout, the trace header in both forms, and the drive cycles."""
import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

import pytest

from evsim import report_data, report_plots
from evsim.report import small_flows_table

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
COLUMNS = ["time", "v", "v_ref", "s", "soc", "v_bus", "v_terminal", "i_batt",
           "T_ref", "T_brake", "T_shaft_1", "T_shaft_2", "P_wheel"]
UNITS = ["s", "m/s", "m/s", "m", "1", "V", "V", "A", "N.m", "N.m", "N.m", "N.m", "W"]
# summary.json's energy_groups (key, label, kind), in the study definition's table order.
GROUPS = [("rolling_resistance", "rolling resistance", "loss"),
          ("aerodynamic_drag", "aerodynamic drag", "loss"), ("motor", "motor", "loss"),
          ("drivetrain", "drivetrain", "loss"), ("braking", "braking", "loss"),
          ("inverter", "inverter", "loss"), ("hv_cable", "HV cable", "loss"),
          ("auxiliary", "auxiliary", "loss"), ("battery", "battery", "loss"),
          ("unused", "unused (left in pack)", "other"),
          ("kinetic_final", "final kinetic energy", "other"), ("grade", "grade work", "other")]


def make_run(run_dir, duration_s=55000, e_nom=60.0, nan_cells=False, units=True, shares=None):
    """Write a plausible fake summary.json and trace.csv: repeated sawtooth speed (a 500-s
    cycle), SOC falling linearly from 1 to 0.08, energies summing to E_nom. `units`: the
    trace header as `NAME [UNIT]` (the runner's) or plain (older runs)."""
    run_dir.mkdir(parents=True)
    t = np.arange(0.0, duration_s + 1.0)
    phase = t % 500.0
    v_ref = 25.0 * np.where(phase < 400.0, phase / 400.0, (500.0 - phase) / 100.0)  # 0..90 km/h sawtooth
    v = np.maximum(v_ref - 0.3 * np.sin(t / 7.0), 0.0)
    s = np.cumsum(v)
    soc = 1.0 - 0.92 * t / duration_s
    accel = np.gradient(v)
    p_wheel = 1500.0 * accel * v + 150.0 * v + 0.4 * v ** 3
    regen = soc < 0.96
    t_ref = p_wheel / np.maximum(v, 1.0) * 0.33 / 2.0
    t_shaft = np.where((t_ref < 0) & ~regen, 0.0, t_ref / 9.0)
    t_brake = np.where((t_ref < 0) & ~regen, -t_ref * 2.0, 0.0)
    ocv = 340.0 + 60.0 * soc
    i_batt = (np.maximum(p_wheel, 0.0) + np.where(regen, np.minimum(p_wheel, 0.0), 0.0) + 500.0) / ocv
    v_term = ocv - 0.1 * i_batt
    cols = [t, v, v_ref, s, soc, v_term - 0.01 * i_batt, v_term, i_batt,
            t_ref, t_brake, t_shaft, t_shaft, p_wheel]
    with (run_dir / "trace.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow([f"{c} [{u}]" for c, u in zip(COLUMNS, UNITS)] if units else COLUMNS)
        for k, row in enumerate(zip(*cols)):
            cells = [f"{x:.6g}" for x in row]
            if nan_cells and k % 97 == 5:
                cells[1], cells[5] = "NaN", ""
            w.writerow(cells)
    shares = shares or {"rolling_resistance": 0.16, "aerodynamic_drag": 0.36, "motor": 0.08,
                        "drivetrain": 0.04, "braking": 0.05, "inverter": 0.03, "hv_cable": 0.0002,
                        "auxiliary": 0.12, "battery": 0.07, "unused": 0.08, "kinetic_final": 0.0,
                        "grade": 0.0098}
    energy = {k: e_nom * x for k, x in shares.items()}
    range_km = float(s[-1] / 1000.0)
    summary = {
        "procedure": "wltp_city_repeated", "parameter_set": "reference", "stop_reason": "depleted",
        "range_km": range_km, "driving_time_s": float(duration_s),
        "average_speed_kmh": range_km / (duration_s / 3600.0),
        "consumption_wh_per_km": 1000.0 * e_nom * 0.92 / range_km, "macro_step_s": 0.01,
        "wall_time_s": 12.5, "simulated_time_s": float(duration_s), "nominal_energy_kwh": e_nom,
        "ocv_energy_kwh": e_nom * (1.0 - shares["unused"]), "energy_balance_residual": 1e-6,
        "break_off": None, "depleted": {"time_s": float(duration_s), "distance_km": range_km},
        "energy_kwh": energy,
        "energy_groups": [{"key": k, "label": label, "kind": kind} for k, label, kind in GROUPS],
    }
    if nan_cells:
        summary["wall_time_s"] = None
        summary["energy_kwh"]["grade"] = None
        summary["verdict"] = "untrusted"
        summary["warnings"] = [{"check": "soc_range", "severity": "untrusted",
                                "message": "the state of charge left [0, 1]"}]
    else:
        summary["verdict"], summary["warnings"] = "trusted", []
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return run_dir


def run_report(out, run_dirs, *extra):
    """Run evsim.report with this interpreter; return the completed process."""
    cmd = [sys.executable, "-m", "evsim.report", "--out", str(out), *extra, *map(str, run_dirs)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc


def check_pngs(out, md):
    """Every PNG referenced from report.md exists, is a PNG and is not trivially small."""
    pngs = re.findall(r"\]\(([^)]+\.png)\)", md)
    assert pngs
    for name in pngs:
        data = (out / name).read_bytes()
        assert data[:8] == PNG_SIGNATURE, name
        assert len(data) > 10_000, (name, len(data))
    return pngs


def test_two_runs(tmp_path):
    runs = [make_run(tmp_path / "run_a", 10000),
            make_run(tmp_path / "run_b", 8000, 75.0, nan_cells=True, units=False)]
    out = tmp_path / "report"
    run_report(out, runs, "--title", "Synthetic range study")
    md = (out / "report.md").read_text()
    assert md.startswith("# Synthetic range study")
    for name in ("run_a", "run_b"):
        assert f"## {name}" in md
        assert json.loads((out / name / "summary.json").read_text())["stop_reason"] == "depleted"
    assert "| range (km) |" in md and "consumption (Wh/km)" in md and "wall time (s)" in md
    # the runner's verdict reaches the report, with the untrusted run's warning
    assert "| verdict |" in md and "| trusted |" in md and "| untrusted |" in md
    assert "- **run_b** (untrusted): soc_range: the state of charge left [0, 1]" in md
    assert "**run_a**" not in md
    # the energy table: every group with its kind, kWh and share of E_nom in one cell
    assert "| HV cable | loss |" in md and "| unused (left in pack) | other |" in md
    assert "| run_a: kWh (% of E_nom) | run_b: kWh (% of E_nom) |" in md
    assert "| nominal energy E_nom |  | 60.000 (100.00 %) | 75.000 (100.00 %) |" in md
    assert "| balance residual (share of E_ocv) |  | 1e-06 (0.000055 kWh) |" in md
    # HV cable, 0.02 % of E_ocv, is under the Sankey in its table; grade work (null) too
    assert "| HV cable | loss | 0.0120 | 0.022 |" in md
    assert "| grade work | other | – | – |" in md
    pngs = check_pngs(out, md)
    assert len(pngs) == 2 * 7  # 7 figures per run
    # 500-s cycles; SOC falls below 95 % at 543 s: the cycle from 1000 s is the first to regenerate
    assert "cycle 3 (1000–1500 s) is the first that starts below 95 % and regenerates" in md
    assert "20 drive cycles" in md and "16 drive cycles" in md
    assert (out / "report.html").stat().st_size > 3_000_000  # plotly.js inlined


def test_single_short_run(tmp_path):
    run = make_run(tmp_path / "short", duration_s=600)
    out = tmp_path / "report"
    run_report(out, [run])
    md = (out / "report.md").read_text()
    assert "## short" in md and "| balance residual (share of E_ocv) |" in md
    assert "only the first cycle is shown" in md
    check_pngs(out, md)


def test_missing_trace(tmp_path):
    run = make_run(tmp_path / "notrace", duration_s=100)
    (run / "trace.csv").unlink()
    out = tmp_path / "report"
    run_report(out, [run])
    md = (out / "report.md").read_text()
    assert "time plots skipped" in md
    check_pngs(out, md)  # the Sankey is still drawn


def test_missing_run_fails(tmp_path):
    """A run directory without summary.json is an error, not a report full of dashes."""
    cmd = [sys.executable, "-m", "evsim.report", "--out", str(tmp_path / "r"),
           str(tmp_path / "nope")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "summary.json" in proc.stderr
    assert not (tmp_path / "r" / "report.md").exists()


# Energies of a short trip (evsim range --procedure city --max-time 300, kWh): almost all of
# the pack is unused, and four groups are under 0.5 % of the 0.155 kWh drawn.
SHORT_TRIP = {"rolling_resistance": 0.0320, "aerodynamic_drag": 0.0204, "motor": 0.00944,
              "drivetrain": 0.000652, "braking": 0.0606, "inverter": 0.00526, "hv_cable": 0.000173,
              "auxiliary": 0.00909, "battery": 0.000624, "unused": 20.892, "kinetic_final": 0.0164,
              "grade": 0.0}


def summary_of(energy, groups=GROUPS, in_balance=False):
    """A summary.json dict with these energies (E_ocv = their sum without unused)."""
    e_ocv = sum(v for k, v in energy.items() if k != "unused")
    meta = [{"key": k, "label": label, "kind": kind} for k, label, kind in groups]
    if in_balance:
        for g in meta:
            g["in_balance"] = g["key"] != "unused"
    return {"nominal_energy_kwh": e_ocv + energy["unused"], "ocv_energy_kwh": e_ocv,
            "energy_kwh": energy, "energy_groups": meta}


@pytest.mark.parametrize("in_balance", [False, True])
def test_every_group_in_sankey_or_its_table(in_balance):
    """Each energy group of summary.json is a band of the Sankey (its label drawn) or a row of
    the table under it, except the unused energy, which is not part of the flow; tiny, zero and
    negative flows included."""
    energy = dict(SHORT_TRIP, grade=-0.004, hv_cable=1e-9)
    summary = summary_of(energy, in_balance=in_balance)
    flows = report_data.sankey_flows(summary)
    drawn, small = {g.key for g in flows.drawn}, {g.key for g in flows.small}
    assert drawn | small == set(energy) - {"unused"} and not drawn & small
    assert small == {"drivetrain", "hv_cable", "battery"}  # each under 0.5 % of E_ocv
    assert "grade" in drawn  # -0.004 kWh, 2.6 %: an inflow on the left
    fig, texts = report_plots.sankey_figure(flows, "short")
    words = " ".join(t.get_text() for t in texts)
    for g in flows.drawn:
        assert g.label in words, g.label
    header, rows = small_flows_table(flows)
    assert [r[0] for r in rows] == ["drivetrain", "HV cable", "battery"]
    assert rows[1][2:] == ["0.0000", "0.000"]
    report_plots.plt.close(fig)


def test_unused_energy_told_apart_from_an_equal_loss():
    """Without `in_balance` in summary.json, the energy left in the pack is the group that is
    not a loss and equals E_nom - E_ocv: a loss of the same value is still drawn."""
    energy = dict(SHORT_TRIP, motor=SHORT_TRIP["unused"], rolling_resistance=SHORT_TRIP["unused"])
    summary = summary_of(energy)
    groups = {g.key: g for g in report_data.energy_groups(summary)}
    assert [k for k, g in groups.items() if not g.drawn_from_source] == ["unused"]
    flows = report_data.sankey_flows(summary)
    assert {"motor", "rolling_resistance"} <= {g.key for g in flows.drawn}


def overlaps(texts, fig):
    """Pairs of text artists whose drawn boxes intersect."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in texts if t.get_text()]
    return [(a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[i + 1:] if ba.overlaps(bb)]


@pytest.mark.parametrize("case", ["short_trip", "crowded", "city"])
def test_sankey_labels_do_not_overlap(case):
    """No two labels of the Sankey, nor a label and the title, overlap: the short trip (where
    the old diagram's title hit a label), a run with many flows just above the threshold, and
    a city run."""
    if case == "short_trip":
        energy = SHORT_TRIP
    elif case == "crowded":  # ten flows of 0.6 % below two large ones
        energy = {k: 0.006 for k, _, _ in GROUPS}
        energy.update(rolling_resistance=0.5, aerodynamic_drag=0.4, unused=1.0)
    else:
        energy = {"rolling_resistance": 6.90, "aerodynamic_drag": 6.60, "motor": 2.62,
                  "drivetrain": 0.189, "braking": 0.398, "inverter": 1.45, "hv_cable": 0.0518,
                  "auxiliary": 1.69, "battery": 0.213, "unused": 0.904, "kinetic_final": 0.0336,
                  "grade": 0.0}
    flows = report_data.sankey_flows(summary_of(energy))
    fig, texts = report_plots.sankey_figure(flows, case)
    assert len(texts) == len(flows.drawn) + 2  # the source, each drawn flow, the title
    assert overlaps(texts, fig) == []
    title = texts[-1].get_window_extent()
    for t in texts[:-1]:  # every label inside the figure, below the title
        box = t.get_window_extent()
        assert box.y1 < title.y0 and box.x0 >= 0 and box.x1 <= fig.bbox.width, t.get_text()
    report_plots.plt.close(fig)


def test_trace_header_both_forms():
    """trace.csv's header as `NAME [UNIT]` (the runner's) or plain (older runs) reads the same."""
    body = "0,0,0\n1,1.5,2\n"
    new = report_data.parse_trace("time [s],v [m/s],soc [1]\n" + body)
    old = report_data.parse_trace("time,v,soc\n" + body)
    assert new.units == {"time": "s", "v": "m/s", "soc": "1"} and old.units == {}
    for trace in (new, old):
        assert list(trace["v"]) == [0.0, 1.5] and list(trace["soc"]) == [0.0, 2.0]
        assert np.isnan(trace["v_ref"]).all()  # absent columns are NaN
    assert report_data.split_header("T_ref [N.m]") == ("T_ref", "N.m")
    assert report_data.split_header("odd [x] [V]") == ("odd [x]", "V")


def test_cycles_found_where_the_reference_restarts(tmp_path):
    """The 500-s sawtooth cycles of make_run, with the last cut short; E_ocv split over them in
    proportion to SOC drop times mean terminal voltage."""
    run = make_run(tmp_path / "cyc", duration_s=2300)
    trace = report_data.load_trace(run)
    cyc = report_data.cycles(trace, 10.0)
    assert [c.t0_s for c in cyc] == [0, 500, 1000, 1500, 2000]
    assert [c.duration_s for c in cyc] == [500, 500, 500, 500, 301]
    assert sum(c.ocv_kwh for c in cyc) == pytest.approx(10.0, rel=1e-12)
    soc, v = trace["soc"], trace["v_terminal"]
    w1, w4 = (soc[500] - soc[1000]) * v[500:1000].mean(), (soc[2000] - soc[-1]) * v[2000:].mean()
    assert cyc[1].ocv_kwh / cyc[4].ocv_kwh == pytest.approx(w1 / w4, rel=1e-12)
    assert sum(c.distance_km for c in cyc) == pytest.approx(trace["s"][-1] / 1000, rel=1e-12)
    # a reference that never repeats is one cycle
    trace.columns["v_ref"] = np.linspace(0, 30, trace.rows)
    assert report_data.cycle_starts(trace) == [0]
