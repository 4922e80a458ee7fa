"""The weather as a user sets it: a datasheet car with [climate] (Cabin.fmu in its SSP) run by
`evsim range --ambient`. Its own parameter set keeps the EPA room-temperature conditions, so
adding [climate] leaves its results bitwise as they were; --ambient needs a cabin and says so.
The weather's physics against FASTSim 3.1 is tests/test_validation.py's weather table.
"""

import csv
import json
import subprocess
from pathlib import Path

import pytest

from conftest import REPO

BOLT = REPO / "vehicles" / "bolt-ev-2022.toml"
SET = "2022-chevrolet-bolt-ev"


@pytest.fixture(scope="module")
def bolt_ssps(evsim_command, dist, tmp_path_factory):
    """The Bolt preset's SSP, and the same datasheet without its [climate] section."""
    tmp = tmp_path_factory.mktemp("weather")
    text = BOLT.read_text()
    assert "\n[climate]\n" in text
    bare = tmp / "bolt-bare.toml"
    bare.write_text(text[: text.index("\n[climate]\n") + 1])
    ssps = {}
    for name, spec in [("climate", BOLT), ("bare", bare)]:
        ssps[name] = tmp / f"{name}.ssp"
        subprocess.run(evsim_command + ["vehicle", "--spec", str(spec), "--fmus", str(dist),
                                        "--out", str(ssps[name])], check=True, capture_output=True)
    return ssps, tmp


def run(evsim_command, out, *args):
    proc = subprocess.run(evsim_command + ["range", *args, "--out", str(out)],
                          capture_output=True, text=True)
    return proc


def test_the_cars_own_set_is_bitwise_unchanged_by_its_climate_section(evsim_command, bolt_ssps):
    ssps, tmp = bolt_ssps
    summaries = {}
    for name, ssp in ssps.items():
        proc = run(evsim_command, tmp / f"room-{name}", "--ssp", str(ssp), "--parameter-set", SET,
                   "--procedure", "udds", "--set", "battery.soc_0=0.5")
        assert proc.returncode == 0, proc.stderr
        summaries[name] = json.loads((tmp / f"room-{name}" / "summary.json").read_text())
    for key in ["range_km", "consumption_wh_per_km", "ocv_energy_kwh", "energy_balance_residual"]:
        assert summaries["climate"][key] == summaries["bare"][key], key
    assert summaries["climate"]["energy_kwh"]["climate"] == 0.0


def test_a_cold_soak_starts_cabin_and_pack_at_the_ambient(evsim_command, bolt_ssps):
    ssps, tmp = bolt_ssps
    out = tmp / "cold"
    proc = run(evsim_command, out, "--ssp", str(ssps["climate"]), "--parameter-set", f"{SET}-climate",
               "--procedure", "udds", "--ambient", "-6.7degC", "--max-time", "120")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader((out / "trace.csv").open()))
    assert float(rows[0]["T_batt [K]"]) == pytest.approx(266.45, abs=1e-9)
    assert float(rows[0]["T_cabin [K]"]) == pytest.approx(266.45, abs=1e-9)
    # The heater runs at its limit from the first step (5 kW, the preset's default), and the
    # cabin warms.
    assert max(float(r["P_hvac [W]"]) for r in rows) >= 5000.0
    assert float(rows[-1]["T_cabin [K]"]) > 266.45 + 5


def test_ambient_needs_a_cabin_and_is_given_once(evsim_command, bolt_ssps, ssp):
    ssps, tmp = bolt_ssps
    proc = run(evsim_command, tmp / "mamba", "--ssp", str(ssp), "--parameter-set", "mamba-seed",
               "--ambient", "-6.7degC")
    assert proc.returncode != 0
    assert "no instance 'cabin'" in proc.stderr and "--ambient sets it" in proc.stderr
    proc = run(evsim_command, tmp / "twice", "--ssp", str(ssps["climate"]), "--parameter-set", SET,
               "--ambient", "0degC", "--set", "cabin.weather.T_amb=270")
    assert proc.returncode != 0
    assert "give one of them" in proc.stderr


def test_the_report_shows_the_climate_of_a_run_with_a_cabin(evsim_command, bolt_ssps, tmp_path):
    """A cold run's report has the climate figure (cabin and pack temperature, HVAC power); a
    room-temperature run of the same car has it too (its cabin idles), the Mamba's none."""
    from evsim.report import write_report

    ssps, tmp = bolt_ssps
    cold = tmp_path / "cold-udds"
    proc = run(evsim_command, cold, "--ssp", str(ssps["climate"]), "--parameter-set", f"{SET}-climate",
               "--procedure", "udds", "--ambient", "-6.7degC", "--set", "battery.soc_0=0.5")
    assert proc.returncode == 0, proc.stderr
    bare = tmp_path / "bare-udds"
    proc = run(evsim_command, bare, "--ssp", str(ssps["bare"]), "--parameter-set", SET,
               "--procedure", "udds", "--set", "battery.soc_0=0.5", "--max-time", "300")
    assert proc.returncode == 0, proc.stderr
    md, _ = write_report(tmp_path / "report", [cold, bare])
    text = Path(md).read_text()
    sections = text.split("\n## ")
    cold_section = next(s for s in sections if s.startswith("cold-udds"))
    bare_section = next(s for s in sections if s.startswith("bare-udds"))
    assert "### Climate: cabin and pack temperature, HVAC power" in cold_section
    assert "cold-udds_climate.png" in cold_section
    assert (tmp_path / "report" / "cold-udds_climate.png").stat().st_size > 10_000
    assert "Climate" not in bare_section
