"""`evsim check` finds the mapping itself, from what a vendor FMU says and how it behaves.

Thirteen vendor FMUs, three or more per role, none with a single description, each with
its own naming style and its truth table (tests/vendor/catalogue.py): PythonFMU models of
their own make (StackBattery, LagDrive, PointMassVehicle, TraceDriver and second exposures of
them under other names and units; AxleBattery and BareBattery, the supplier battery of issue
24 with and without its nominal energy), the map-based drive, and renamed copies of our four
FMUs (the same binary under another tool's names). `check` must propose every pair of the truth
table and no wrong one; where the FMU truly gives no way to tell (the map drive's one total
loss could be any of the loss kinds) it must report an ambiguity, never pick one.

Then the probes that catch a vendor's unit error (an undeclared percentage, energies in Wh
declared as J), a wrong role, and one problem counted once. The word lists of the matcher
hold no test FMU's name (the tests would prove nothing if they did). Last, what swap makes of
it: the observables of --no-observables read through the SSD's study annotation, and a
nominal energy given with --nominal-energy, in evsim range and the FMPy harness.

About 25 s on the shared 2-core machine (each check 0.1 to 4 s: the PythonFMU models step
in Python).

Run: python -m pytest tests/test_matcher.py -q
"""

import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import REPO, fmu_file, harness_in_child

VENDOR = REPO / "tests" / "vendor"
sys.path.insert(0, str(VENDOR))
import catalogue  # noqa: E402
import renamed  # noqa: E402

ALL = [*catalogue.PYTHONFMU, *catalogue.RENAMED, "UndescribedMapDrive"]


@pytest.fixture(scope="module")
def fmus(dist, tmp_path_factory):
    """name -> the built vendor FMU."""
    out = tmp_path_factory.mktemp("matcher-fmus")
    built = {}
    for name, (files, _, _) in catalogue.PYTHONFMU.items():
        d = out / name
        p = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", *[str(VENDOR / f) for f in files],
                            "-d", str(d)], capture_output=True, text=True, cwd=out)
        assert p.returncode == 0, f"{name}: pythonfmu build failed:\n{p.stdout}\n{p.stderr}"
        [built[name]] = list(d.glob("*.fmu"))
    for name, (source, table) in catalogue.RENAMED.items():
        built[name] = renamed.rename_fmu(Path(fmu_file(dist, source)), out / f"{name}.fmu", table, name)
    # the map drive, from a coarse map of our drive (the matcher needs its behaviour, not
    # the map's accuracy: tests/test_check_swap.py has the fine one)
    from test_check_swap import NOMINAL_BUS_V, tabulate_drive

    table = tabulate_drive(fmu_file(dist, "MotorDrive"), NOMINAL_BUS_V, [float(t) for t in range(-200, 201, 40)],
                           [float(w) for w in range(0, 111, 22)])
    (out / "loss_map.json").write_text(json.dumps(table))
    d = out / "UndescribedMapDrive"
    p = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(VENDOR / "UndescribedMapDrive.py"),
                        str(VENDOR / "MapDrive.py"), str(out / "loss_map.json"), "-d", str(d)],
                       capture_output=True, text=True, cwd=out)
    assert p.returncode == 0, p.stderr
    [built["UndescribedMapDrive"]] = list(d.glob("*.fmu"))
    return built


def check(command, fmu, role, tmp_path, *args):
    out = tmp_path / f"check-{Path(fmu).stem}-{role}.json"
    p = subprocess.run([*command, "check", str(fmu), "--role", role, *map(str, args), "--json", str(out)],
                       capture_output=True, text=True, cwd=REPO)
    return p, (json.loads(out.read_text()) if out.exists() else None)


@pytest.mark.parametrize("name", ALL)
def test_check_proposes_the_whole_mapping(evsim_command, fmus, tmp_path, name):
    role, truth = catalogue.truth(name)
    p, report = check(evsim_command, fmus[name], role, tmp_path)
    print("\n" + p.stdout)
    assert report is not None, p.stderr
    assert p.returncode == 2, p.stdout + p.stderr  # compatible once the proposal is confirmed
    assert report["errors"] == 0
    assert all(x["passed"] for x in report["probes"]), report["probes"]
    wrong, missed = [], []
    tally = {"right": 0, "ambiguous": 0, "open": 0}
    for v in report["variables"]:
        want = truth.get(v["name"], "(not in the truth table)")
        if want == "?":
            # no way to tell: an ambiguity naming the one candidate, never a choice
            why = catalogue.AMBIGUOUS[(name, v["name"])]
            assert v["found"] in ("ambiguous", "missing") and v["vendor"] is None, (v, why)
            assert v["found"] == "missing" or any(c.startswith(why[0] + " ") for c in v["candidates"]), v
            tally["ambiguous" if v["found"] == "ambiguous" else "open"] += 1
        elif want is None:
            if v["vendor"] is not None:
                wrong.append((v["name"], v["vendor"], "nothing"))
            tally["open"] += 1
        elif v["vendor"] == want and v["found"] in ("proposed", "byname"):
            tally["right"] += 1
        elif v["vendor"] is None:
            missed.append((v["name"], want, v["message"], v["candidates"]))
        else:
            wrong.append((v["name"], v["vendor"], want))
    print(f"{name} ({role}): {tally}")
    assert not wrong, f"wrong pairs (contract, proposed, truth): {wrong}"
    assert not missed, f"not proposed (contract, truth, message, candidates): {missed}"
    # every vendor variable left over is listed with its causality, type and unit
    used = {v["vendor"] for v in report["variables"] if v["vendor"]}
    listed = {u["name"] for u in report["unmapped"]}
    assert not used & listed
    assert all({"name", "causality", "type", "unit"} <= set(u) for u in report["unmapped"])


def vocabulary_words():
    """Every string literal of the matcher's vocabulary (wherever the module lives)."""
    [path] = [p for p in (REPO / "tools").rglob("vocabulary.rs") if "matcher" in p.parts]
    words = path.read_text().split("#[cfg(test)]")[0]  # not the module's own tests' names
    return {w.lower() for w in re.findall(r'"([^"\n]+)"', words)}


def squash(name):
    return re.sub(r"[^a-z0-9]", "", name.lower())


def test_no_test_fmu_name_is_in_the_vocabulary():
    """A vendor name the word lists held verbatim would match by construction: none does."""
    words = {squash(w) for w in vocabulary_words()}
    names = set()
    for name in ALL:
        _, truth = catalogue.truth(name)
        names |= {v for v in truth.values() if v and v != "?"}
    for _, table in catalogue.RENAMED.values():
        names |= set(table.values())
    verbatim = sorted(n for n in names if squash(n) in words)
    assert not verbatim, f"test FMU names that are vocabulary words: {verbatim}"


# A copy of the FMU with its modelDescription.xml edited (the vendor's mistake).
from test_check_swap import patched as edited  # noqa: E402


def variable(xml, name):
    start = xml.index(f'<ScalarVariable name="{name}"')
    return start, xml.index("</ScalarVariable>", start) + len("</ScalarVariable>")


def drop_unit(xml, name):
    a, b = variable(xml, name)
    return xml[:a] + re.sub(r' unit="[^"]*"', "", xml[a:b], count=1) + xml[b:]


def test_an_undeclared_percentage_is_caught(evsim_command, fmus, tmp_path):
    """The axle battery with its SOC (in %) declaring no unit: check names the likely unit
    error (its values run from 100 down) instead of passing it."""
    bad = edited(fmus["AxleBattery"], tmp_path / "NoPercent.fmu", lambda x: drop_unit(x, "SOC_Pct"))
    p, report = check(evsim_command, bad, "battery", tmp_path)
    print("\n" + p.stdout)
    assert p.returncode == 1 and report["verdict"] == "refused"
    [soc] = [v for v in report["variables"] if v["name"] == "soc"]
    assert soc["vendor"] == "SOC_Pct" and soc["severity"] == "error", soc
    assert "likely a unit error" in soc["message"] and "percentage" in soc["message"], soc
    assert "declares no unit" in soc["message"]
    assert report["errors"] == 1, [v["message"] for v in report["variables"] if v["severity"] == "error"]


def test_energies_3600_off_are_named(evsim_command, fmus, tmp_path):
    """The axle battery's Wh energies declared as J: each is named as 3600 off its quantity."""
    def as_joule(xml):
        for name in ("W_Chem", "W_LossTotal", "W_LossCable", "W_Aux", "W_Load"):
            a, b = variable(xml, name)
            xml = xml[:a] + xml[a:b].replace('unit="Wh"', 'unit="J"') + xml[b:]
        if '<Unit name="J">' not in xml:
            xml = xml.replace("<UnitDefinitions>", '<UnitDefinitions><Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>', 1)
        return xml
    bad = edited(fmus["AxleBattery"], tmp_path / "WhAsJ.fmu", as_joule)
    p, report = check(evsim_command, bad, "battery", tmp_path)
    print("\n" + p.stdout)
    assert p.returncode == 1
    by = {v["name"]: v for v in report["variables"]}
    for ours, theirs in (("E_ocv", "W_Chem"), ("E_loss_internal", "W_LossTotal"), ("E_loss_cable", "W_LossCable"),
                         ("E_aux", "W_Aux")):
        v = by[ours]
        assert v["vendor"] == theirs and v["severity"] == "error", v
        assert "likely a unit error" in v["message"] and "3600" in v["message"] and "declares J" in v["message"], v
    assert report["errors"] == 4 and report["probes"] == []  # each once; the probes would fail on the same cause


def test_a_wrong_role_says_which_role_fits(evsim_command, fmus, tmp_path):
    p, report = check(evsim_command, fmus["AxleBattery"], "motor-drive", tmp_path)
    print("\n" + p.stdout)
    assert p.returncode == 1
    hints = [n["message"] for n in report["notes"] if "looks like" in n["message"]]
    assert hints and "--role battery" in hints[0], report["notes"]
    # the battery's mapping given with the wrong role: one problem, said once (E_loss_cable
    # is a motor-drive variable too)
    _, truth = catalogue.truth("AxleBattery")
    maps = [a for k, v in truth.items() if v for a in ("--map", f"{k}={v}")]
    p, report = check(evsim_command, fmus["AxleBattery"], "motor-drive", tmp_path, *maps)
    notes = [n["message"] for n in report["notes"] if n["severity"] == "error"]
    assert len(notes) == 1 and notes[0].startswith("--map names 13 variables the motor-drive contract does not have"), notes


def test_a_missing_variable_is_one_error(evsim_command, fmus, tmp_path):
    """The FMU without the variable the mapping names (here renamed, which keeps the
    ModelStructure's indices), the full mapping given: one error, not two."""
    bad = edited(fmus["AxleBattery"], tmp_path / "NoAux.fmu",
                 lambda x: x.replace('name="W_Aux"', 'name="W_AuxLoads"', 1))
    _, truth = catalogue.truth("AxleBattery")
    maps = [a for k, v in truth.items() if v for a in ("--map", f"{k}={v}")]
    p, report = check(evsim_command, bad, "battery", tmp_path, *maps)
    print("\n" + p.stdout)
    assert p.returncode == 1 and report["errors"] == 1, p.stdout
    [line] = [v for v in report["variables"] if v["severity"] == "error"]
    assert line["name"] == "E_aux" and line["message"] == "mapped to 'W_Aux', which the FMU does not have"


def full_map(name):
    _, truth = catalogue.truth(name)
    return [a for k, v in truth.items() if v for a in ("--map", f"{k}={v}")]


def swap(command, ssp, fmu, out, *args):
    return subprocess.run([*command, "swap", "--ssp", str(ssp), "--replace", f"battery={fmu}", *map(str, args),
                           "--out", str(out)], capture_output=True, text=True, cwd=REPO)


def range_run(command, ssp, out):
    p = subprocess.run([*command, "range", "--ssp", str(ssp), "--parameter-set", "mamba-seed", "--procedure", "city",
                        "--max-time", "120", "--out", str(out)], capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    return json.loads((out / "summary.json").read_text())


SAME = ("range_km", "ocv_energy_kwh", "energy_balance_residual", "driving_time_s", "simulated_time_s")


def test_observables_left_out_and_a_nominal_energy_given(evsim_command, ssp, fmus, tmp_path):
    """--no-observables lists the observables in the SSD's study annotation, which evsim
    range and the FMPy harness read: the run is bitwise the one with system connectors. A
    battery without E_nom: check warns and says how to give it, swap refuses without the
    value and takes it with --nominal-energy, and the summary reads it and says so."""
    axle, bare = fmus["AxleBattery"], fmus["BareBattery"]
    p = swap(evsim_command, ssp, axle, tmp_path / "connectors.ssp", *full_map("AxleBattery"))
    assert p.returncode == 0, p.stderr
    p = swap(evsim_command, ssp, axle, tmp_path / "annotated.ssp", *full_map("AxleBattery"), "--no-observables")
    assert p.returncode == 0, p.stderr
    assert "observables left out of the system connectors (--no-observables)" in p.stdout
    with zipfile.ZipFile(tmp_path / "annotated.ssp") as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert 'endConnector="battery.' not in ssd and 'type="org.evsim.study"' in ssd
    with_connectors = range_run(evsim_command, tmp_path / "connectors.ssp", tmp_path / "c")
    annotated = range_run(evsim_command, tmp_path / "annotated.ssp", tmp_path / "a")
    for k in (*SAME, "nominal_energy_kwh", "energy_kwh"):
        assert annotated[k] == with_connectors[k], k  # bitwise: the same values, read another way
    assert annotated["given"] == []

    # the battery without E_nom
    p, report = check(evsim_command, bare, "battery", tmp_path, *full_map("BareBattery"))
    [line] = [v for v in report["variables"] if v["name"] == "E_nom"]
    assert p.returncode == 0 and line["severity"] == "warning" and "--nominal-energy VALUE" in line["message"], line
    p = swap(evsim_command, ssp, bare, tmp_path / "refused.ssp", *full_map("BareBattery"))
    assert p.returncode == 1 and "E_nom: the FMU has none; give it with --nominal-energy" in p.stderr, p.stderr
    e_nom_kwh = with_connectors["nominal_energy_kwh"]
    p = swap(evsim_command, ssp, bare, tmp_path / "given.ssp", *full_map("BareBattery"), "--no-observables",
             "--nominal-energy", f"{e_nom_kwh!r}kWh")
    assert p.returncode == 0, p.stderr
    given = range_run(evsim_command, tmp_path / "given.ssp", tmp_path / "g")
    for k in SAME:
        assert given[k] == with_connectors[k], k
    # 1e-15: the vendor's own E_nom crosses the FMU in kWh, the given one is parsed from text
    assert given["nominal_energy_kwh"] == pytest.approx(e_nom_kwh, rel=1e-15)
    [g] = given["given"]
    assert g["variable"] == "battery.E_nom" and g["unit"] == "J" and "given on evsim swap" in g["source"], g
    # the FMPy harness reads the annotation too (in a child process: a PythonFMU inside)
    fmpy = harness_in_child(tmp_path / "given.ssp", "mamba-seed", "city", 0.1, max_time=120)
    for k in (*SAME, "nominal_energy_kwh", "energy_kwh", "given"):
        assert fmpy[k] == given[k], k


def test_a_pythonfmu_system_runs_again_and_again_in_one_process(evsim_command, ssp, fmus, tmp_path):
    """PythonFMU 0.7.0 releases a reference to its script module's namespace on every
    fmi2Instantiate; the harness gives it back first. Three runs of a system whose battery is
    BareBattery (a script that defines no function, so only its module holds the namespace)
    in one child process, with a garbage collection after each: without the harness's
    compensation the child crashes at the first collection (SIGSEGV), and a leak or a double
    give-back would move the count. The count is read after a collection, so it is exact."""
    p = swap(evsim_command, ssp, fmus["BareBattery"], tmp_path / "bare.ssp", *full_map("BareBattery"),
             "--no-observables", "--nominal-energy", "60kWh")
    assert p.returncode == 0, p.stderr
    child = (
        "import gc, json, sys\n"
        "from evsim import harness\n"
        "counts = []\n"
        "for _ in range(3):\n"
        f"    harness.run({str(tmp_path / 'bare.ssp')!r}, 'mamba-seed', 'city', 0.1, max_time=20)\n"
        "    gc.collect()\n"
        "    counts.append(sys.getrefcount(sys.modules['BareBattery'].__dict__))\n"
        "print(json.dumps(counts))\n"
    )
    r = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0, f"the child ended with {r.returncode}:\n{r.stdout[-1000:]}\n{r.stderr[-3000:]}"
    counts = json.loads(r.stdout.splitlines()[-1])
    assert len(set(counts)) == 1, counts
