"""The weather table of tools/validate.py (docs/validation.md): the presets FASTSim 3.1 has a
thermal vehicle for, with their [climate] section, soaked at -6.7, 22 and 35 degC and driven
over one UDDS and one HWFET, beside FASTSim's own vehicle soaked and driven the same way.

Compared: the energy out of the cells per km (ours: the OCV energy; FASTSim's: its chemical
energy) and the HVAC's electric energy (cabin and pack together: ours the battery's E_hvac,
FASTSim's the sum of its HVAC energies).
"""

import json
import subprocess
from pathlib import Path

# AAA's 2019 dynamometer study (five cars, the Bolt and the Leaf among them, SAE J1634
# multi-cycle test to depletion, soaked at each temperature): the range at 20 degF with the
# heater on against 75 degF, on average -41 %; -12 % with the HVAC off. Goal: within 8 points.
AAA = {"cold_c": (20 - 32) / 1.8, "room_c": (75 - 32) / 1.8, "range_change_pct": -41.0,
       "range_change_hvac_off_pct": -12.0, "goal_points": 8.0}
# The presets of cars AAA tested (resistance heaters, as most of AAA's five).
AAA_PRESETS = ["leaf-2022-40kwh", "bolt-ev-2022"]

AMBIENTS_C = [-6.7, 22.0, 35.0]
CYCLES = [("udds", "udds.csv"), ("hwfet", "hwfet.csv")]
GOAL_PCT = 10.0
# preset -> (FASTSim's thermal vehicle, what our run sets to be the same car, why).
PRESETS = {
    "leaf-2022-40kwh": (
        "2016 Nissan Leaf 30 kWh thrml.yaml",
        ["--set", "cabin.hvac.P_electric_max=15kW",
         # FASTSim's Leaf cabin, scaled from its Bolt's with a 2.60 m wheelbase and 1.77 m width.
         "--set", "cabin.cabin.C=74819.326984555", "--set", "cabin.cabin.length=5.71865475445812",
         "--set", "cabin.cabin.width=1.77", "--set", "cabin.cabin.h_shell=15.06927062438351",
         "--set", "cabin.cabin.h_stopped=235.4272739134386"],
        "FASTSim's LumpedCabin HVAC limits a resistance heater only by its 15 kW thermal limit "
        "(its 5 kW electric limit is not applied to it), so ours gets 15 kW for the comparison; "
        "and FASTSim's Leaf cabin is its Bolt's scaled to a 2.60 m wheelbase and 1.77 m width "
        "(the Leaf's are 2.70 and 1.79 m), so ours gets that cabin",
    ),
    "model3-rwd-2022": ("2022 Tesla Model 3 RWD thrml.yaml", [], ""),
    "bolt-ev-2022": ("2020 Chevrolet Bolt EV thrml.yaml", [], ""),
}


def run_ours(evsim: list[str], ssp: Path, parameter_set: str, preset: str, cycle: str,
             ambient_c: float, soc_0: float, out: Path) -> dict:
    run_dir = out / f"{preset}-{cycle}-{ambient_c:g}C"
    subprocess.run(evsim + ["range", "--ssp", str(ssp), "--parameter-set", f"{parameter_set}-climate",
                            "--procedure", cycle, "--ambient", f"{ambient_c}degC",
                            "--set", f"battery.soc_0={soc_0}", *PRESETS[preset][1],
                            "--out", str(run_dir)],
                   check=True, stdout=subprocess.DEVNULL)
    s = json.loads((run_dir / "summary.json").read_text())
    return {"wh_per_km": s["consumption_wh_per_km"], "hvac_kwh": s["energy_kwh"]["climate"],
            "cabin_heating_kwh": s["energy_kwh"]["cabin_heating"],
            "cabin_cooling_kwh": s["energy_kwh"]["cabin_cooling"],
            "battery_conditioning_kwh": s["energy_kwh"]["battery_conditioning"],
            "verdict": s["verdict"]}


def run_fastsim(vehicle: str, cycle_file: str, ambient_k: float) -> dict:
    """FASTSim 3.1's thermal vehicle with cabin and pack soaked at the ambient, over the cycle
    at that ambient."""
    import fastsim as fsim
    d = fsim.Vehicle.from_resource(vehicle).to_dict()
    cabin = d["cabin"]["LumpedCabin"]["state"]
    pack = d["pt_type"]["BEV"]["res"]["thrml"]["RESLumpedThermal"]["state"]
    for state in (cabin, pack):
        state["temperature_kelvin"] = ambient_k
        state["temp_prev_kelvin"] = ambient_k
    c = fsim.Cycle.from_resource(cycle_file).to_dict()
    c["temp_amb_air_kelvin"] = [ambient_k] * len(c["time_seconds"])
    sd = fsim.SimDrive(fsim.Vehicle.from_dict(d), fsim.Cycle.from_dict(c))
    sd.walk()
    v = sd.to_dict()["veh"]
    chemical = v["pt_type"]["BEV"]["res"]["state"]["energy_out_chemical_joules"]
    hvac = next(iter(v["hvac"].values()))["state"]
    electric = sum(hvac.get(k, 0.0) for k in ("energy_aux_for_hvac_joules",
                                              "energy_aux_for_cab_hvac_joules",
                                              "energy_aux_for_res_hvac_joules"))
    return {"wh_per_km": chemical / 3.6 / v["state"]["dist_meters"], "hvac_kwh": electric / 3.6e6}


def pct(model: float, truth: float) -> float | None:
    return None if truth == 0 else 100 * (model / truth - 1)


def table(evsim: list[str], ssps: dict, soc_0: float, out: Path) -> dict:
    """ssps: preset -> (SSP, its parameter set). Runs both models; returns the rows and the
    result against the goal."""
    rows = []
    for preset, (vehicle, _, why) in PRESETS.items():
        ssp, parameter_set = ssps[preset]
        for cycle, cycle_file in CYCLES:
            for ambient_c in AMBIENTS_C:
                ours = run_ours(evsim, ssp, parameter_set, preset, cycle, ambient_c, soc_0, out)
                theirs = run_fastsim(vehicle, cycle_file, ambient_c + 273.15)
                rows.append({"preset": preset, "cycle": cycle, "ambient_c": ambient_c,
                             "ours": ours, "fastsim": theirs, "note": why,
                             "wh_per_km_error_pct": pct(ours["wh_per_km"], theirs["wh_per_km"]),
                             "hvac_error_pct": pct(ours["hvac_kwh"], theirs["hvac_kwh"])})
    # An HVAC energy below 20 Wh (22 degC: the cabin idles in both) is compared as the
    # consumption is, not as a ratio of two near-zero numbers.
    hvac = [abs(r["hvac_error_pct"]) for r in rows
            if r["hvac_error_pct"] is not None and r["fastsim"]["hvac_kwh"] > 0.02]
    consumption = [abs(r["wh_per_km_error_pct"]) for r in rows]
    result = {"max_abs_hvac_error_pct": max(hvac),
              "max_abs_consumption_error_pct": max(consumption)}
    failed = [k for k, x in result.items() if x > GOAL_PCT]
    return {"rows": rows, "result": result, "goal_pct": GOAL_PCT, "failed": failed}


def markdown(w: dict) -> str:
    lines = ["| car | cycle | ambient | ours, cells Wh/km | FASTSim 3.1 | error | ours, HVAC kWh "
             "| FASTSim 3.1 | error |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in w["rows"]:
        o, f = r["ours"], r["fastsim"]
        hvac_error = ("-" if r["hvac_error_pct"] is None or f["hvac_kwh"] <= 0.02
                      else f"{r['hvac_error_pct']:+.1f} %")
        lines.append(f"| {r['preset']} | {r['cycle'].upper()} | {r['ambient_c']:g} degC | "
                     f"{o['wh_per_km']:.1f} | {f['wh_per_km']:.1f} | {r['wh_per_km_error_pct']:+.1f} % | "
                     f"{o['hvac_kwh']:.3f} | {f['hvac_kwh']:.3f} | {hvac_error} |")
    notes = sorted({f"{r['preset']}: {r['note']}" for r in w["rows"] if r["note"]})
    res = w["result"]
    lines += ["", "HVAC: cabin heating and cooling and the pack's conditioning, electric. "
              + " ".join(n + "." for n in notes),
              "", f"Largest HVAC energy error {res['max_abs_hvac_error_pct']:.1f} %, largest "
              f"consumption error {res['max_abs_consumption_error_pct']:.1f} % (goal "
              f"{w['goal_pct']:g} each): "
              + ("both hold." if not w["failed"] else "failed: " + ", ".join(w["failed"]) + "."),
              ""]
    return "\n".join(lines)


def aaa(evsim: list[str], ssps: dict, out: Path) -> dict:
    """The full-depletion multi-cycle test (mct) of each preset at AAA's 20 and 75 degF, with
    the HVAC to its set point, and at 20 degF with it off: the relative range change against
    AAA's averages. About 15 s per run."""
    rows = []
    for preset in AAA_PRESETS:
        ssp, parameter_set = ssps[preset]
        ranges = {}
        for name, ambient_c, extra in [
                ("room", AAA["room_c"], []),
                ("cold", AAA["cold_c"], []),
                ("cold_hvac_off", AAA["cold_c"], ["--set", "cabin.hvac.mode=off",
                                                  "--set", "cabin.battery.heater=none"])]:
            run_dir = out / f"{preset}-mct-{name}"
            subprocess.run(evsim + ["range", "--ssp", str(ssp), "--parameter-set",
                                    f"{parameter_set}-climate", "--procedure", "mct",
                                    "--ambient", f"{ambient_c}degC", *extra, "--out", str(run_dir)],
                           check=True, stdout=subprocess.DEVNULL)
            ranges[name] = json.loads((run_dir / "summary.json").read_text())["range_km"]
        rows.append({"preset": preset, "range_km": ranges,
                     "change_pct": 100 * (ranges["cold"] / ranges["room"] - 1),
                     "change_hvac_off_pct": 100 * (ranges["cold_hvac_off"] / ranges["room"] - 1)})
    worst = max(abs(r["change_pct"] - AAA["range_change_pct"]) for r in rows)
    return {"rows": rows, "aaa": AAA, "worst_points": worst,
            "failed": worst > AAA["goal_points"]}


def aaa_markdown(a: dict) -> str:
    lines = ["| car | range at 75 degF | at 20 degF, heater on | change | AAA | at 20 degF, HVAC off "
             "| change | AAA |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in a["rows"]:
        km = r["range_km"]
        lines.append(f"| {r['preset']} | {km['room']:.1f} km | {km['cold']:.1f} km | "
                     f"{r['change_pct']:+.1f} % | {a['aaa']['range_change_pct']:+.0f} % | "
                     f"{km['cold_hvac_off']:.1f} km | {r['change_hvac_off_pct']:+.1f} % | "
                     f"{a['aaa']['range_change_hvac_off_pct']:+.0f} % |")
    lines += ["", f"Largest distance from AAA's -41 %: {a['worst_points']:.1f} points (goal "
              f"{a['aaa']['goal_points']:g}): " + ("holds." if not a["failed"] else "fails."), ""]
    return "\n".join(lines)
