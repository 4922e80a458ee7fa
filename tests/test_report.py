"""evsim.report on synthetic runs: report.md, tables, and every referenced PNG."""
import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
COLUMNS = ["time", "v", "v_ref", "s", "soc", "v_bus", "v_terminal", "i_batt",
           "T_ref", "T_brake", "T_shaft_1", "T_shaft_2", "P_wheel"]


def make_run(run_dir, duration_s=55000, e_nom=60.0, nan_cells=False):
    """Write a plausible fake summary.json and trace.csv: repeated sawtooth speed,
    SOC falling linearly from 1 to 0.08, energies summing to E_nom."""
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
        w.writerow(COLUMNS)
        for k, row in enumerate(zip(*cols)):
            cells = [f"{x:.6g}" for x in row]
            if nan_cells and k % 97 == 5:
                cells[1], cells[5] = "NaN", ""
            w.writerow(cells)
    shares = {"rolling_resistance": 0.16, "aerodynamic_drag": 0.36, "motor": 0.08,
              "drivetrain": 0.04, "braking": 0.05, "inverter": 0.03, "hv_cable": 0.0002,
              "auxiliary": 0.12, "battery": 0.07, "unused": 0.08, "kinetic_final": 0.0, "grade": 0.0098}
    energy = {k: e_nom * x for k, x in shares.items()}
    range_km = float(s[-1] / 1000.0)
    summary = {
        "procedure": "wltp_city_repeated", "parameter_set": "reference", "stop_reason": "depleted",
        "range_km": range_km, "driving_time_s": float(duration_s),
        "average_speed_kmh": range_km / (duration_s / 3600.0),
        "consumption_wh_per_km": 1000.0 * e_nom * 0.92 / range_km, "macro_step_s": 0.01,
        "wall_time_s": 12.5, "simulated_time_s": float(duration_s), "nominal_energy_kwh": e_nom,
        "ocv_energy_kwh": e_nom * 0.92, "energy_balance_residual": 1e-6,
        "break_off": None, "depleted": {"time_s": float(duration_s), "distance_km": range_km},
        "energy_kwh": energy,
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
    runs = [make_run(tmp_path / "run_a"), make_run(tmp_path / "run_b", 40000, 75.0, nan_cells=True)]
    out = tmp_path / "report"
    run_report(out, runs, "--title", "Synthetic range study")
    md = (out / "report.md").read_text()
    assert md.startswith("# Synthetic range study")
    for name in ("run_a", "run_b"):
        assert name in md
        assert json.loads((out / name / "summary.json").read_text())["stop_reason"] == "depleted"
    assert "| range (km) |" in md and "consumption (Wh/km)" in md and "wall time (s)" in md
    # the runner's verdict reaches the report, with the untrusted run's warning
    assert "| verdict |" in md and "| trusted |" in md and "| untrusted |" in md
    assert "- **run_b** (untrusted): soc_range: the state of charge left [0, 1]" in md
    assert "**run_a**" not in md
    assert "| rolling resistance |" in md and "| balance residual |" in md
    assert "run_a (% E_nom)" in md and "run_b (kWh)" in md
    assert "| 60.000 | 100.00 |" in md  # E_nom row of run_a
    assert "HV cable (0.0120 kWh)" in md  # below 0.05 %: listed, not drawn
    pngs = check_pngs(out, md)
    assert len(pngs) == 12  # 6 plots per run
    assert "Regenerating cycle: 3066–4088 s." in md  # first multiple of 1022 s with soc < 0.95


def test_single_short_run(tmp_path):
    run = make_run(tmp_path / "short", duration_s=600)
    out = tmp_path / "report"
    run_report(out, [run])
    md = (out / "report.md").read_text()
    assert "short" in md and "| balance residual |" in md
    assert "the regeneration panel shows only the first cycle" in md
    check_pngs(out, md)


def test_missing_trace(tmp_path):
    run = make_run(tmp_path / "notrace", duration_s=100)
    (run / "trace.csv").unlink()
    out = tmp_path / "report"
    run_report(out, [run])
    md = (out / "report.md").read_text()
    assert "time plots skipped" in md
    check_pngs(out, md)  # the Sankey is still drawn
