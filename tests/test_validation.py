"""tools/validate.py: the datasheet presets against the EPA's 2022 test cars and FASTSim 3.1.

The whole table runs here (about 45 s: eight native runs and six FASTSim runs for the EPA table,
18 of each for the weather table), so what docs/validation.md shows is what CI computes. The issue's goals (every error within 10 %, mean
absolute error 5 %, HWFET/UDDS ratio within 6 %) do not all hold yet (docs/validation.md says
where the difference comes from); the bounds below are what holds today, with a margin, so that
a regression of the physics or of the data handling fails here.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def validation(dist, evsim_command, tmp_path_factory):
    if len(evsim_command) != 1:
        pytest.skip("needs a built evsim binary (EVSIM_BIN or target/release/evsim)")
    out = tmp_path_factory.mktemp("validation")
    proc = subprocess.run([sys.executable, str(REPO / "tools" / "validate.py"), "--fmus", str(dist),
                           "--evsim", evsim_command[0], "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads((out / "validation.json").read_text()), (out / "validation.md").read_text()


def test_every_preset_runs_trusted_on_both_cycles(validation):
    v, _ = validation
    assert [r["preset"] for r in v["rows"]] == ["leaf-2022-40kwh", "model3-rwd-2022",
                                              "i4-edrive40-2022-18in", "bolt-ev-2022"]
    for r in v["rows"]:
        for cycle, c in r["cycles"].items():
            assert c["verdict"] == "trusted", (r["preset"], cycle)
            # One cycle each, driven to its end: UDDS 11.99 km, HWFET 16.51 km.
            assert abs(c["range_km"] - {"udds": 11.99, "hwfet": 16.51}[cycle]) < 0.05


def test_the_epa_data_is_read_as_docs_validation_md_says(validation):
    v, _ = validation
    # 77 electric test cars with UDDS or HWFET results; of them one label-adjusted car (every
    # value whole and the HWFET efficiency below the fleet's 5th percentile) and one whose
    # cycles are in different units.
    assert v["epa_cars"] == 77
    assert v["label_adjusted"] == ["CHEVROLET BOLT EV 3875"]
    assert v["mixed_units"] == ["Mercedes-Benz EQS 450+ 6000"]
    epa = {r["preset"]: {c: x["epa"] for c, x in r["cycles"].items()} for r in v["rows"]}
    # Model 3 RWD: 185.3 and 170.1 MPGe at 33.705 kWh per gallon, exactly.
    assert math.isclose(epa["model3-rwd-2022"]["udds"], 33705 / 185.3 / 1.609344, rel_tol=1e-12)
    assert math.isclose(epa["model3-rwd-2022"]["hwfet"], 33705 / 170.1 / 1.609344, rel_tol=1e-12)
    # Bolt EV: the mean of 129 and 132, read as 0.7 of the raw result.
    assert math.isclose(epa["bolt-ev-2022"]["udds"], 0.7 * 33705 / 1.609344 / 2 * (1 / 129 + 1 / 132),
                        rel_tol=1e-12)


def test_the_errors_stay_within_what_the_model_achieves(validation):
    v, text = validation
    # Today: -22.1 % at worst (the i4's UDDS: its current-excited rotor is not in the model),
    # mean 8.4 %, ratio +16.4 %. A margin of a few points over that.
    assert v["result"]["max_abs_error_pct"] < 25
    assert v["result"]["mean_abs_error_pct"] < 10
    assert v["result"]["max_ratio_error_pct"] < 20
    # The model reproduces the measured road load, so a car's HWFET (road load dominated) is
    # predicted within 10 % for every preset.
    for r in v["rows"]:
        assert abs(r["cycles"]["hwfet"]["error_pct"]) < 10, r["preset"]
    assert "| model3-rwd-2022 | UDDS |" in text


def test_fastsim_runs_beside_on_the_cars_it_has(validation):
    v, _ = validation
    if v["fastsim"] != "fastsim==3.1.0":
        pytest.skip(f"FASTSim not run: {v['fastsim']}")
    with_fastsim = {r["preset"] for r in v["rows"] if "fastsim" in r["cycles"]["udds"]}
    assert with_fastsim == {"leaf-2022-40kwh", "model3-rwd-2022", "bolt-ev-2022"}
    m3 = next(r for r in v["rows"] if r["preset"] == "model3-rwd-2022")
    # FASTSim's own calibrated Model 3 RWD, chemical energy 94.18 Wh/km on the UDDS (measured
    # with fastsim 3.1.0), over the one charging efficiency.
    assert abs(m3["cycles"]["udds"]["fastsim"] * v["charge_efficiency"] - 94.18) < 0.05


def test_the_weather_table_meets_its_goals_beside_fastsim(validation):
    """The weather table (tools/validate_weather.py): the Leaf, the Model 3 and the Bolt with
    their [climate], soaked at -6.7, 22 and 35 degC, against FASTSim 3.1's thermal vehicles in
    the same run. The issue's goal is 10 % on both the HVAC energy and the consumption; today's
    worst are 8.5 % and 9.7 %, so the goal itself is the bound."""
    v, text = validation
    if v["fastsim"] != "fastsim==3.1.0":
        pytest.skip(f"FASTSim not run: {v['fastsim']}")
    w = json.loads((Path(v["out"]) / "weather.json").read_text())
    assert "## Weather" in text
    assert len(w["rows"]) == 18
    assert {r["preset"] for r in w["rows"]} == {"leaf-2022-40kwh", "model3-rwd-2022", "bolt-ev-2022"}
    for r in w["rows"]:
        assert r["ours"]["verdict"] == "trusted", (r["preset"], r["cycle"], r["ambient_c"])
        assert abs(r["wh_per_km_error_pct"]) < 10, r
        if r["ambient_c"] == 22.0:
            # At the set point the cabin all but idles in both models (below the 20 Wh under
            # which the table compares no ratio).
            assert r["ours"]["hvac_kwh"] < 0.02 and r["fastsim"]["hvac_kwh"] < 0.02
        else:
            assert abs(r["hvac_error_pct"]) < 10, r
        if r["ambient_c"] < 0:
            assert r["ours"]["cabin_heating_kwh"] > 0.5 and r["ours"]["cabin_cooling_kwh"] == 0.0
        if r["ambient_c"] > 30:
            assert r["ours"]["cabin_cooling_kwh"] > 0.05 and r["ours"]["cabin_heating_kwh"] == 0.0
    assert w["failed"] == []
