"""`evsim check` and `evsim swap` on vendor FMUs built here with PythonFMU 0.7.0 (the
vendor's exporter), into a temporary directory:

- VendorBattery (tests/vendor/Battery.py): our names and SI units;
- SupplierBattery (tests/vendor/SupplierBattery.py): the same model with a supplier's
  names and units (SOC in %, energies in Wh, E_nom in kWh, aux power in kW), declared in
  its UnitDefinitions.

`check` must propose the mapping and the conversions; `swap` writes them into a new SSP
(ssc:LinearTransformation on the connections, the study's observables as system
connectors); the two batteries must then give the same range and energy groups to 1e-9
relative in the native runner, the FMPy harness, Ecos and libcosim. The comparison runs the city
procedure from SOC 2 % to the end of discharge (772 s simulated, about 3 s per run): the
same code paths as a run from full charge (the depletion flag, the driver's stop, every
energy group) at 1/70 of the time; EVSIM_LONG=1 adds the run from full charge (416 km; both
batteries natively took 4.7 min on the shared 2-core machine, too long for CI). Then `check`
must refuse a dimension error, a wrong causality and a Model-Exchange-only FMU, naming the variable and what was expected.

Run: python -m pytest tests/test_check_swap.py -q
"""

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import REPO, fmu_file, harness_in_child  # noqa: E402

SEED = "mamba-seed"
H = 0.1
VENDOR = REPO / "tests" / "vendor"

# What check must propose for the supplier battery: contract name -> supplier name.
SUPPLIER_MAPPING = {
    "i_load_1": "I_dc_in_1", "i_load_2": "I_dc_in_2", "v_bus": "U_bus", "soc": "SOC", "depleted": "EOD",
    "E_nom": "W_nominal", "E_ocv": "W_chem", "E_loss_internal": "W_loss_pack", "E_loss_cable": "W_loss_cable",
    "E_aux": "W_aux", "v_terminal": "U_term", "i_batt": "I_pack", "v_ocv": "U_ocv", "stop_on_depletion": "stopAtEOD",
}
# and the conversions it must find (value in the contract's unit = factor * vendor value)
SUPPLIER_FACTORS = {"soc": 0.01, "E_nom": 3.6e6, "E_ocv": 3600.0, "E_loss_internal": 3600.0,
                    "E_loss_cable": 3600.0, "E_aux": 3600.0}


def rel(a, b):
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


@pytest.fixture(scope="module")
def vendors(tmp_path_factory):
    """{"vendor": VendorBattery.fmu, "supplier": SupplierBattery.fmu}, built by PythonFMU."""
    out = tmp_path_factory.mktemp("vendor-build")
    builds = {
        "vendor": [str(VENDOR / "Battery.py")],
        "supplier": [str(VENDOR / "SupplierBattery.py"), str(VENDOR / "Battery.py")],
    }
    fmus = {}
    for key, files in builds.items():
        d = out / key
        p = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", *files, "-d", str(d)],
                           capture_output=True, text=True, cwd=out)
        assert p.returncode == 0, f"pythonfmu build failed:\n{p.stdout}\n{p.stderr}"
        [fmus[key]] = list(d.glob("*.fmu"))
    return fmus


def evsim(command, *args, env=None):
    return subprocess.run([*command, *map(str, args)], capture_output=True, text=True, cwd=REPO, env=env)


def check(command, fmu, role, tmp_path, *maps):
    out = tmp_path / f"check-{Path(fmu).stem}-{role}.json"
    p = evsim(command, "check", fmu, "--role", role, *[a for m in maps for a in ("--map", m)], "--json", out)
    report = json.loads(out.read_text()) if out.exists() else None
    return p, report


def patched(fmu: Path, out: Path, edit) -> Path:
    """A copy of the FMU with its modelDescription.xml edited (the vendor's mistake)."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == "modelDescription.xml":
                new = edit(data.decode())
                assert new != data.decode(), "the edit changed nothing"
                data = new.encode()
            dst.writestr(info, data)
    return out


def in_variable(xml: str, name: str, old: str, new: str) -> str:
    """`old` replaced by `new` inside the ScalarVariable `name` only."""
    start = xml.index(f'<ScalarVariable name="{name}"')
    end = xml.index("</ScalarVariable>", start)
    assert old in xml[start:end], xml[start:end]
    return xml[:start] + xml[start:end].replace(old, new, 1) + xml[end:]


# ---------------------------------------------------------------------------------------
# check


@pytest.mark.parametrize("role, model", [("battery", "Battery"), ("motor-drive", "MotorDrive"),
                                         ("vehicle", "Vehicle"), ("driver", "Driver")])
def test_check_passes_our_own_fmus(evsim_command, dist, tmp_path, role, model):
    """The reference FMUs meet the contract as declared (names, causalities, units) and pass
    every probe: the contract and the probes are not stricter than the system we ship."""
    p, report = check(evsim_command, fmu_file(dist, model), role, tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert report["verdict"] == "compatible" and report["mapping"] == {}
    assert all(v["severity"] == "ok" for v in report["variables"]), report["variables"]
    assert report["probes"] and all(x["passed"] for x in report["probes"]), report["probes"]


def test_check_vendor_battery_with_our_names(evsim_command, vendors, tmp_path):
    p, report = check(evsim_command, vendors["vendor"], "battery", tmp_path)
    print("\n" + p.stdout)
    assert p.returncode == 0, p.stdout + p.stderr
    by_name = {v["name"]: v for v in report["variables"]}
    # it lacks only the RC pairs' stored energy: a warning that says what the study loses
    assert [n for n, v in by_name.items() if v["severity"] != "ok"] == ["E_rc_stored"]
    assert by_name["E_rc_stored"]["found"] == "missing" and "residual" in by_name["E_rc_stored"]["message"]
    names = {x["name"]: x for x in report["probes"]}
    assert all(x["passed"] for x in names.values()), report["probes"]
    assert {"discharge current positive makes SOC fall", "charging (negative load current) makes SOC rise",
            "own energies close against the power delivered at the bus", "state machine"} <= set(names)


def test_check_proposes_the_supplier_mapping_and_conversions(evsim_command, vendors, tmp_path):
    p, report = check(evsim_command, vendors["supplier"], "battery", tmp_path)
    print("\n" + p.stdout)
    assert p.returncode == 2, p.stdout + p.stderr  # compatible once the mapping is confirmed
    assert report["mapping"] == SUPPLIER_MAPPING
    by_name = {v["name"]: v for v in report["variables"]}
    for name, factor in SUPPLIER_FACTORS.items():
        assert by_name[name]["factor"] == factor and by_name[name]["offset"] == 0.0, by_name[name]
    assert all(v["factor"] == 1.0 for n, v in by_name.items() if n not in SUPPLIER_FACTORS)
    assert all(x["passed"] for x in report["probes"]), report["probes"]
    # confirmed (here from a file), it is compatible
    mapfile = tmp_path / "supplier.map"
    mapfile.write_text("# contract = supplier\n" + "".join(f"{a} = {b}\n" for a, b in SUPPLIER_MAPPING.items()))
    p, report = check(evsim_command, vendors["supplier"], "battery", tmp_path, str(mapfile))
    assert p.returncode == 0, p.stdout
    assert all(v["found"] in ("mapped", "missing") for v in report["variables"])


def test_check_refuses_a_dimension_error(evsim_command, vendors, tmp_path):
    # the supplier declares its chemical energy in kW (a power): not convertible to J
    bad = patched(vendors["supplier"], tmp_path / "Dimension.fmu",
                  lambda x: in_variable(x, "W_chem", 'unit="Wh"', 'unit="kW"'))
    p, report = check(evsim_command, bad, "battery", tmp_path, *(f"{a}={b}" for a, b in SUPPLIER_MAPPING.items()))
    print("\n" + p.stdout)
    assert p.returncode == 1 and report["verdict"] == "refused"
    [line] = [v for v in report["variables"] if v["severity"] == "error"]
    assert line["name"] == "E_ocv" and line["vendor"] == "W_chem"
    assert "unit 'kW' has dimension kg.m2.s-3 where the contract's 'J' has kg.m2.s-2" in line["message"]
    assert "expected output Real in J" in line["message"]
    assert report["probes"] == []  # nothing is run on a refused FMU


def test_check_refuses_a_wrong_causality(evsim_command, vendors, tmp_path):
    # soc declared local (an internal variable) where the driver needs an output
    bad = patched(vendors["vendor"], tmp_path / "Causality.fmu",
                  lambda x: in_variable(x, "soc", 'causality="output"', 'causality="local"'))
    p, report = check(evsim_command, bad, "battery", tmp_path)
    print("\n" + p.stdout)
    assert p.returncode == 1 and report["verdict"] == "refused"
    [line] = [v for v in report["variables"] if v["severity"] == "error"]
    assert line["name"] == "soc"
    assert line["message"] == "soc has causality local: expected output Real in 1", line


def test_check_refuses_model_exchange_only(evsim_command, vendors, tmp_path):
    bad = patched(vendors["vendor"], tmp_path / "ModelExchange.fmu",
                  lambda x: x.replace("<CoSimulation ", "<ModelExchange ", 1))
    p, report = check(evsim_command, bad, "battery", tmp_path)
    assert p.returncode == 1 and report is None
    assert "is a Model Exchange FMU only (no <CoSimulation> element)" in p.stderr, p.stderr
    assert "needs an FMI 2.0 co-simulation FMU" in p.stderr


# ---------------------------------------------------------------------------------------
# swap


def swap(command, ssp, fmu, out, *args):
    p = evsim(command, "swap", "--ssp", ssp, "--replace", f"battery={fmu}", *args, "--out", out)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


@pytest.fixture(scope="module")
def swapped(evsim_command, ssp, vendors, tmp_path_factory):
    """{"vendor": SSP, "supplier": SSP, "vendor-ecos": ..., "supplier-ecos": ...} and the
    supplier swap's report."""
    d = tmp_path_factory.mktemp("swapped")
    maps = [a for x, y in SUPPLIER_MAPPING.items() for a in ("--map", f"battery:{x}={y}")]
    out = {}
    report = swap(evsim_command, ssp, vendors["supplier"], d / "supplier.ssp", *maps)
    swap(evsim_command, ssp, vendors["vendor"], d / "vendor.ssp")
    # Ecos 0.7.2 refuses connections to the system's own connectors ("No element named"), and
    # libcosim 0.0.6 makes no execution of them: for both the observables are read from the
    # components (see test_ecos_... and test_libcosim_...)
    swap(evsim_command, ssp, vendors["supplier"], d / "supplier-ecos.ssp", *maps, "--no-observables")
    swap(evsim_command, ssp, vendors["vendor"], d / "vendor-ecos.ssp", "--no-observables")
    for k in ("vendor", "supplier", "vendor-ecos", "supplier-ecos"):
        out[k] = d / f"{k}.ssp"
    return out, report


def test_swap_writes_the_mapping_the_ssp_way(evsim_command, ssp, vendors, swapped, tmp_path):
    paths, report = swapped
    print("\n" + report)
    assert "resources/mamba-seed.battery.ssv: mapped battery.stop_on_depletion -> battery.stopAtEOD" in report
    assert "resources/mamba-wltp.battery.ssv: mapped battery.stop_on_depletion -> battery.stopAtEOD" in report
    assert "resources/Battery.fmu: removed (no component uses it)" in report
    import xml.etree.ElementTree as ET
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    with zipfile.ZipFile(paths["supplier"]) as z:
        names = z.namelist()
        root = ET.fromstring(z.read("SystemStructure.ssd"))
        seed = ET.fromstring(z.read("resources/mamba-seed.battery.ssv"))
    assert "resources/SupplierBattery.fmu" in names and "resources/Battery.fmu" not in names
    system = root.find("ssd:System", ns)
    battery = [c for c in system.findall("ssd:Elements/ssd:Component", ns) if c.get("name") == "battery"][0]
    assert battery.get("source") == "resources/SupplierBattery.fmu"
    connectors = {c.get("name"): c for c in battery.findall("ssd:Connectors/ssd:Connector", ns)}
    assert connectors["SOC"].find("ssc:Real", ns).get("unit") == "%" and "soc" not in connectors
    conns = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector")): c
             for c in system.findall("ssd:Connections/ssd:Connection", ns)}
    soc = conns[("battery", "SOC", "driver", "soc")]
    assert soc.get("suppressUnitConversion") == "true"
    assert float(soc.find("ssc:LinearTransformation", ns).get("factor")) == 0.01
    assert ("motor_1", "i_dc", "battery", "I_dc_in_1") in conns
    e_ocv = conns[("battery", "W_chem", None, "battery.E_ocv")]
    assert float(e_ocv.find("ssc:LinearTransformation", ns).get("factor")) == 3600.0
    observables = {c.get("name") for c in system.findall("ssd:Connectors/ssd:Connector", ns)}
    assert {"battery.E_ocv", "battery.E_nom", "battery.soc", "battery.v_bus", "battery.i_batt"} <= observables
    # a component-level binding: bare names
    assert "stopAtEOD" in [p.get("name") for p in seed.findall("ssv:Parameters/ssv:Parameter", ns)]

    # without the mapping confirmed, swap refuses and says what to add
    p = evsim(evsim_command, "swap", "--ssp", ssp, "--replace", f"battery={vendors['supplier']}",
              "--out", tmp_path / "x.ssp")
    assert p.returncode == 1 and not (tmp_path / "x.ssp").exists()
    assert "E_ocv: not confirmed; the name differs and check proposes W_chem (add --map battery:E_ocv=W_chem)" in p.stderr


NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}


def xsd(name):
    import fmpy.ssp
    from lxml import etree

    return etree.XMLSchema(file=os.path.join(os.path.dirname(fmpy.ssp.__file__), "schema", name))


def test_swapped_ssps_stay_valid_against_the_ssp_xsds(ssp, swapped):
    """Every .ssd and .ssv of every swapped SSP validates against the SSP 1.0 XSDs FMPy ships
    (as tests/test_ssp.py checks for the original), and every unit a .ssd names is defined in
    its ssd:Units (swap adds the vendor's units)."""
    from lxml import etree

    schemas = {".ssd": xsd("SystemStructureDescription.xsd"), ".ssv": xsd("SystemStructureParameterValues.xsd")}
    paths, _ = swapped
    for key, path in [("original", ssp), *paths.items()]:
        with zipfile.ZipFile(path) as z:
            files = {n: z.read(n) for n in z.namelist() if os.path.splitext(n)[1] in schemas}
        assert sorted(n for n in files if n.endswith(".ssd")) == ["SystemStructure.ssd", "mamba-wltp.ssd"], key
        for name, data in files.items():
            schema = schemas[os.path.splitext(name)[1]]
            root = etree.fromstring(data)
            assert schema.validate(root), f"{key}: {name}: " + "; ".join(str(e) for e in schema.error_log)
            if name.endswith(".ssd"):
                defined = {u.get("name") for u in root.iterfind("ssd:Units/ssc:Unit", NS)}
                used = {r.get("unit") for r in root.iter(f"{{{NS['ssc']}}}Real") if r.get("unit")}
                assert used <= defined, f"{key}: {name}: units without a definition: {used - defined}"
    with zipfile.ZipFile(paths["supplier"]) as z:
        root = etree.fromstring(z.read("mamba-wltp.ssd"))
    assert {"%", "Wh", "kWh", "kW"} <= {u.get("name") for u in root.iterfind("ssd:Units/ssc:Unit", NS)}


@pytest.mark.parametrize("key", ["original", "vendor", "supplier"])
def test_range_chooses_a_set_by_name_in_original_and_swapped(evsim_command, ssp, swapped, tmp_path, key):
    """`evsim range --parameter-set NAME` assembles the named set from the per-component .ssv
    files of the original and of a swapped SSP: the WLTC of mamba-seed is the three-phase one
    (1477 s), mamba-wltp's (driver.extra_high) the four-phase one (1800 s); an unknown name is
    refused. About 0.2 s per run."""
    path = ssp if key == "original" else swapped[0][key]
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}  # the runner loads libpython itself
    for name, seconds in (("mamba-seed", 1477), ("mamba-wltp", 1800)):
        p = evsim(evsim_command, "range", "--ssp", path, "--parameter-set", name, "--procedure", "wltc",
                  "--out", tmp_path / name, "--step", repr(H), env=env)
        assert p.returncode == 0, p.stderr[-3000:]
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        assert summary["parameter_set"] == name
        assert summary["stop_reason"] == "end_of_procedure"
        assert abs(summary["simulated_time_s"] - seconds) < 1, (name, summary["simulated_time_s"])
    p = evsim(evsim_command, "range", "--ssp", path, "--parameter-set", "no-such-set", "--procedure", "city",
              "--out", tmp_path / "none", "--max-time", "1", env=env)
    assert p.returncode != 0 and "no-such-set" in p.stderr, p.stderr


def test_swap_refuses_inline_parameter_values(evsim_command, ssp, vendors, tmp_path):
    """A binding with its values inline (ssd:ParameterValues, no source) would keep naming our
    battery's parameters: swap refuses it by name and writes nothing."""
    inline = tmp_path / "inline.ssp"
    with zipfile.ZipFile(ssp) as z, zipfile.ZipFile(inline, "w") as out:
        for name in z.namelist():
            data = z.read(name)
            if name == "SystemStructure.ssd":
                text = data.decode()
                old = '<ssd:ParameterBinding source="resources/mamba-seed.battery.ssv"/>'
                assert old in text
                data = text.replace(old, '<ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet '
                                    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
                                    'version="1.0" name="inline"><ssv:Parameters/></ssv:ParameterSet>'
                                    '</ssd:ParameterValues></ssd:ParameterBinding>', 1).encode()
            out.writestr(name, data)
    p = evsim(evsim_command, "swap", "--ssp", inline, "--replace", f"battery={vendors['vendor']}",
              "--out", tmp_path / "x.ssp")
    assert p.returncode == 1 and not (tmp_path / "x.ssp").exists(), p.stdout + p.stderr
    assert "a ParameterBinding of battery without a source (inline ParameterValues are not supported)" in p.stderr, p.stderr


def run_native(command, ssp_path, out, sets=(), max_time=None):
    args = ["range", "--ssp", ssp_path, "--parameter-set", SEED, "--procedure", "city", "--out", out,
            "--step", repr(H)]
    if max_time is not None:
        args += ["--max-time", repr(max_time)]
    for k, v in sets:
        args += ["--set", f"{k}={v}"]
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}  # the runner loads libpython itself
    p = evsim(command, *args, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads((Path(out) / "summary.json").read_text())


def assert_identical(a, b, tol=1e-9):
    for key in ["range_km", "driving_time_s", "simulated_time_s", "nominal_energy_kwh", "ocv_energy_kwh"]:
        assert rel(a[key], b[key]) <= tol, (key, a[key], b[key])
    assert a["stop_reason"] == b["stop_reason"]
    assert abs(a["energy_balance_residual"] - b["energy_balance_residual"]) <= tol
    for group, value in a["energy_kwh"].items():
        assert abs(b["energy_kwh"][group] - value) <= tol * abs(value) + 1e-15, (group, value, b["energy_kwh"][group])


# the supplier's soc_0 is in % (its own parameter, set in its own unit)
LOW_SOC = {"vendor": [("battery.soc_0", "0.02")], "supplier": [("battery.soc_0", "2")]}


def test_supplier_battery_runs_like_ours_natively_and_in_fmpy(evsim_command, swapped, tmp_path):
    paths, _ = swapped
    native = {k: run_native(evsim_command, paths[k], tmp_path / k, LOW_SOC[k]) for k in ("vendor", "supplier")}
    fmpy = {k: harness_in_child(paths[k], SEED, "city", H, sets=LOW_SOC[k]) for k in ("vendor", "supplier")}
    n = native["supplier"]
    print(f"\nsupplier battery from SOC 2 %, city: {n['stop_reason']} after {n['range_km']:.4f} km,"
          f" E_ocv {n['ocv_energy_kwh']:.6f} kWh, residual {n['energy_balance_residual']:.2e}")
    assert n["stop_reason"] == "depleted" and 4.0 < n["range_km"] < 6.0
    assert_identical(native["vendor"], native["supplier"])
    assert_identical(fmpy["vendor"], fmpy["supplier"])
    # and the two masters agree as they do for our own battery
    assert_identical(native["supplier"], fmpy["supplier"], tol=1e-6)


@pytest.mark.skipif(not os.environ.get("EVSIM_LONG"), reason="long (4.7 min for both batteries natively): EVSIM_LONG=1")
def test_supplier_battery_city_to_depletion_from_full(evsim_command, swapped, tmp_path):
    paths, _ = swapped
    native = {k: run_native(evsim_command, paths[k], tmp_path / k) for k in ("vendor", "supplier")}
    print(f"\nsupplier battery, city to depletion: {native['supplier']['range_km']:.3f} km")
    assert_identical(native["vendor"], native["supplier"])


def ecos_run(paths):
    """Both swapped SSPs in Ecos for the first 300 s of the city procedure: the driver's SOC
    input (after Ecos's LinearTransformation), the distance, and the battery's energies
    (read from the component, converted to J here)."""
    from ecospy import EcosSimulation

    read = {"vendor": [("battery::E_ocv", 1.0), ("battery::E_loss_internal", 1.0), ("battery::E_aux", 1.0)],
            "supplier": [("battery::W_chem", 3600.0), ("battery::W_loss_pack", 3600.0), ("battery::W_aux", 3600.0)]}
    stop = {"vendor": "battery::stop_on_depletion", "supplier": "battery::stopAtEOD"}
    results = {}
    for k in ("vendor", "supplier"):
        sim = EcosSimulation(ssp_path=str(paths[k]), step_size=H)
        try:
            sim.set_bool(stop[k], False)
            sim.set_bool("driver::extra_high", False)
            sim.set_real("driver::css_speed", 80.0 / 3.6)
            assert sim.init() is not False
            sim.step(3000)
            results[k] = [sim.get_real("driver::soc"), sim.get_real("vehicle::s")] + [
                f * sim.get_real(name) for name, f in read[k]]
            sim.terminate()
        finally:
            sim.free()
    return results


def test_ecos_applies_the_transformations(swapped):
    """Ecos (a third-party SSP master) runs both swapped SSPs (ecos_run): the same numbers to
    1e-9. In a process of its own: Ecos crashes loading a PythonFMU into a process where
    FMPy already loaded one."""
    try:
        import ecospy  # noqa: F401
    except OSError as e:
        pytest.fail(f"ecospy does not load ({e}): install libtbb12 (tools/setup.sh)", pytrace=False)
    paths, _ = swapped
    p = subprocess.run([sys.executable, __file__, "ecos", str(paths["vendor-ecos"]), str(paths["supplier-ecos"])],
                       capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 0, p.stderr[-3000:]
    results = json.loads(p.stdout.strip().splitlines()[-1])
    print(f"\nEcos, 300 s of city (soc, s, E_ocv, E_loss_internal, E_aux): vendor {results['vendor']},"
          f" supplier {results['supplier']}")
    assert results["vendor"][0] < 1.0 and results["vendor"][1] > 1000.0
    for a, b in zip(results["vendor"], results["supplier"]):
        assert rel(a, b) <= 1e-9, (results["vendor"], results["supplier"])


if __name__ == "__main__" and sys.argv[1:2] == ["ecos"]:
    print(json.dumps(ecos_run({"vendor": sys.argv[2], "supplier": sys.argv[3]})))


def libcosim_run(paths):
    """Both swapped SSPs in libcosim for the first 300 s (SystemStructure.ssd, mamba-seed: libcosim
    applies each component's first binding, so the battery's rewritten .ssv): the driver's SOC
    input (after libcosim's LinearTransformation), the distance, the battery's energies (read
    from the component, converted to J here) and its stop flag read back (the set's false, the
    FMU's default true)."""
    import tempfile

    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    read = {"vendor": [("E_ocv", 1.0), ("E_loss_internal", 1.0), ("E_aux", 1.0)],
            "supplier": [("W_chem", 3600.0), ("W_loss_pack", 3600.0), ("W_aux", 3600.0)]}
    stop = {"vendor": "stop_on_depletion", "supplier": "stopAtEOD"}
    results = {}
    for k in ("vendor", "supplier"):
        with tempfile.TemporaryDirectory() as d:
            zipfile.ZipFile(paths[k]).extractall(d)
            ex = CosimExecution.from_ssp_file(ssp_path=os.path.join(d, "SystemStructure.ssd"), step_size=round(H * 1e9))
            slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
            refs = {(i, v.name.decode()): v.reference for i in slaves for v in ex.slave_variables(slaves[i])}
            observer = CosimObserver.create_last_value()
            ex.add_observer(observer)
            assert ex.simulate_until(target_time=round(300e9))

            def real(i, n):
                return observer.last_real_values(slaves[i], [refs[(i, n)]])[0]

            results[k] = [real("driver", "soc"), real("vehicle", "s")] + [f * real("battery", n) for n, f in read[k]]
            results[k].append(bool(observer.last_boolean_values(slaves["battery"], [refs[("battery", stop[k])]])[0]))
    return results


def test_libcosim_applies_the_transformations(swapped):
    """libcosim (libcosimpy 0.0.6, a second third-party master) runs both swapped SSPs
    (libcosim_run) with the same numbers to 1e-9. It gets the SSPs without observables, as
    Ecos does: it refuses connections to the system's own connectors (no execution is made).
    In a process of its own: libcosim aborts the process when it refuses a system."""
    paths, _ = swapped
    p = subprocess.run([sys.executable, __file__, "libcosim", str(paths["vendor-ecos"]), str(paths["supplier-ecos"])],
                       capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 0, p.stderr[-3000:]
    results = json.loads(p.stdout.strip().splitlines()[-1])
    print(f"\nlibcosim, 300 s (soc, s, E_ocv, E_loss_internal, E_aux, stop flag): vendor {results['vendor']},"
          f" supplier {results['supplier']}")
    assert results["vendor"][0] < 1.0 and results["vendor"][1] > 1000.0
    assert results["vendor"][-1] is False and results["supplier"][-1] is False
    for a, b in zip(results["vendor"][:-1], results["supplier"][:-1]):
        assert rel(a, b) <= 1e-9, (results["vendor"], results["supplier"])


if __name__ == "__main__" and sys.argv[1:2] == ["libcosim"]:
    print(json.dumps(libcosim_run({"vendor": sys.argv[2], "supplier": sys.argv[3]})))


# ---------------------------------------------------------------------------------------
# a vendor motor drive: quasi-static, from an efficiency map of our own drive

NOMINAL_BUS_V = 42 * 3.6  # N_s V_nom: the pack's nominal voltage
# The map's grid: the drive's torque range, and speeds up to 110 rad/s (the three-phase
# WLTC's 97 km/h is 85 rad/s at the wheel); above about 112 rad/s the back-EMF exceeds the
# nominal bus voltage and our drive cannot hold a steady state.
MAP_TORQUES = [float(t) for t in range(-400, 401, 20)]
MAP_SPEEDS = [float(w) for w in range(0, 111, 5)]
MAP_DRIVE_PROPOSED = {"T_ref": "TorqueDemand", "w_rotor": "Speed", "v_dc": "Udc", "T_shaft": "Torque", "i_dc": "Idc",
                      "E_dc": "E_elec", "E_shaft": "E_mech"}
# its one total loss fits any loss kind: the user maps it to one (the balance closes, the
# motor and inverter groups' shares are then wrong)
MAP_DRIVE_MAPPING = {**MAP_DRIVE_PROPOSED, "E_loss_copper": "E_loss"}


def tabulate_drive(fmu, v_dc, torques, speeds, settle_steps=5, h=H):
    """Our MotorDrive's steady state on the grid: the shaft torque and the DC power for each
    torque request and speed at the bus voltage v_dc (after 0.5 s: the current loop settles
    within milliseconds)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu, validate=False)
    d = extract(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="map")
    s.instantiate()
    table = {"T_ref": torques, "w": speeds, "v_dc": v_dc, "T_shaft": [], "P_dc": []}
    try:
        for t in torques:
            row_t, row_p = [], []
            for w in speeds:
                s.reset()
                s.setupExperiment(startTime=0.0)
                s.enterInitializationMode()
                s.setReal([vr["T_ref"], vr["w_rotor"], vr["v_dc"]], [t, w, v_dc])
                s.exitInitializationMode()
                for k in range(settle_steps):
                    s.doStep(k * h, h)
                torque, p_dc = s.getReal([vr["T_shaft"], vr["P_dc"]])
                assert abs(torque) <= abs(t) + 2.0, f"no steady state at T_ref {t} N.m, {w} rad/s: {torque} N.m"
                row_t.append(torque)
                row_p.append(p_dc)
            table["T_shaft"].append(row_t)
            table["P_dc"].append(row_p)
    finally:
        s.terminate()
        s.freeInstance()
    return table


@pytest.fixture(scope="module")
def map_drive(dist, tmp_path_factory):
    d = tmp_path_factory.mktemp("map-drive")
    table = tabulate_drive(fmu_file(dist, "MotorDrive"), NOMINAL_BUS_V, MAP_TORQUES, MAP_SPEEDS)
    (d / "loss_map.json").write_text(json.dumps(table))
    p = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(VENDOR / "MapDrive.py"),
                        str(d / "loss_map.json"), "-d", str(d / "out")], capture_output=True, text=True, cwd=d)
    assert p.returncode == 0, f"pythonfmu build failed:\n{p.stdout}\n{p.stderr}"
    [fmu] = list((d / "out").glob("*.fmu"))
    return fmu


def test_map_drive_check_and_swap_into_one_and_both_motors(evsim_command, ssp, map_drive, tmp_path):
    """check proposes the map drive's names (its speed in rpm converts to rad/s, its
    energies in kWh to J) and reports its one total loss as ambiguous among the loss kinds
    rather than choosing one; mapped to the copper loss by hand (which keeps the balance
    closed) and swapped into motor_1 and into both, one three-phase WLTC runs. The
    finding: the consumption (and so the range) against our dynamic drive."""
    p, report = check(evsim_command, map_drive, "motor-drive", tmp_path)
    print("\n" + p.stdout)
    assert p.returncode == 2, p.stdout + p.stderr
    assert report["mapping"] == MAP_DRIVE_PROPOSED
    ambiguous = [v for v in report["variables"] if v["found"] == "ambiguous"]
    assert ambiguous and all(v["name"].startswith("E_loss_") and "E_loss fits" in v["message"] for v in ambiguous)
    by_name = {v["name"]: v for v in report["variables"]}
    assert by_name["w_rotor"]["factor"] == pytest.approx(2 * 3.141592653589793 / 60, rel=1e-15)
    assert by_name["E_dc"]["factor"] == 3.6e6
    assert all(x["passed"] for x in report["probes"]), report["probes"]

    maps = [a for x, y in MAP_DRIVE_MAPPING.items() for a in ("--map", f"{x}={y}")]
    one, both = tmp_path / "map-motor_1.ssp", tmp_path / "map-both.ssp"
    for out, instances in ((one, ["motor_1"]), (both, ["motor_1", "motor_2"])):
        args = [a for i in instances for a in ("--replace", f"{i}={map_drive}")]
        q = evsim(evsim_command, "swap", "--ssp", ssp, *args, *maps, "--out", out)
        assert q.returncode == 0, q.stdout + q.stderr
    with zipfile.ZipFile(one) as z:
        assert {"resources/MotorDrive.fmu", "resources/MapDrive.fmu"} <= set(z.namelist())
    with zipfile.ZipFile(both) as z:
        assert "resources/MotorDrive.fmu" not in z.namelist()

    wltc = 1477.0  # one three-phase WLTC (mamba-seed)
    runs = {}
    for k, path in (("ours", ssp), ("motor_1", one), ("both", both)):
        args = ["range", "--ssp", path, "--parameter-set", SEED, "--procedure", "wltc", "--out", tmp_path / k,
                "--max-time", repr(wltc)]
        q = evsim(evsim_command, *args)
        assert q.returncode == 0, q.stderr[-3000:]
        runs[k] = json.loads((tmp_path / k / "summary.json").read_text())
    ours = runs["ours"]
    lines = []
    for k in ("motor_1", "both"):
        r = runs[k]
        # the driver follows the same trace: the distance agrees; the energy decides the range
        assert rel(r["range_km"], ours["range_km"]) <= 1e-3
        # the map drive holds w_rotor over each step (no midpoint extrapolation, as ours does):
        # about 0.15 % of the energy per such motor lands in the residual at 0.1 s
        # (docs/swapping.md, coupling quality); first order in the step
        assert abs(r["energy_balance_residual"]) <= 5e-3, r["energy_balance_residual"]
        change = ours["ocv_energy_kwh"] / r["ocv_energy_kwh"] - 1.0
        lines.append(f"map drive in {k}: E_ocv {r['ocv_energy_kwh']:.5f} kWh over one WLTC (ours"
                     f" {ours['ocv_energy_kwh']:.5f}), consumption {r['consumption_wh_per_km']:.2f} Wh/km (ours"
                     f" {ours['consumption_wh_per_km']:.2f}): range {100 * change:+.2f} %, motor group"
                     f" {r['energy_kwh']['motor']:.5f} kWh (ours {ours['energy_kwh']['motor']:.5f} +"
                     f" inverter {ours['energy_kwh']['inverter']:.5f}), residual {r['energy_balance_residual']:.1e}")
        assert abs(change) <= 0.05  # the map is of the same drive: a few per cent at most
    print("\n" + "\n".join(lines))
