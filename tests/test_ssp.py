"""dist/Mamba.ssp conforms to SSP 1.0 and says what its FMUs are.

- every .ssd and .ssv in the archive is valid against the official SSP 1.0 XSDs (the ones
  FMPy ships in fmpy/ssp/schema/), and fmpy.ssp.ssd.read_ssd reads SystemStructure.ssd with
  its validation on;
- every unit and enumeration type the files reference is defined in the file that references
  it, and defined as the FMUs define it;
- every connector is a variable of its component's FMU with the same name, type, causality
  and unit, and every input and output of the FMUs has its connector;
- the parameter sets are alternatives: each variant, read by SSP 1.0's rule (every binding
  applied in order, system level last), gives exactly the set it is named after; so does
  libcosim's rule (a component's first binding); and SystemStructure.ssd offers every set by
  name (Ecos's and evsim's rule);
- nothing in a binding that libcosim or Ecos reads (component level) is an ssv:Enumeration,
  and no connector is an Enumeration (libcosim aborts on both) or a String (OMSimulator
  cannot import one).
"""

from __future__ import annotations

import os
import tempfile
import zipfile

import pytest
from lxml import etree

from evsim import harness

NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
DEFAULT = "mamba-seed"


@pytest.fixture(scope="module")
def archive(ssp):
    with zipfile.ZipFile(ssp) as z:
        return {n: z.read(n) for n in z.namelist()}


@pytest.fixture(scope="module")
def models(archive):
    """modelDescription of each FMU in the archive, by its path there."""
    from fmpy import read_model_description

    out = {}
    with tempfile.TemporaryDirectory() as d:
        for name, data in archive.items():
            if name.endswith(".fmu"):
                path = os.path.join(d, os.path.basename(name))
                with open(path, "wb") as f:
                    f.write(data)
                out[name] = read_model_description(path, validate=True)
    return out


def variants(archive):
    """The .ssd files at the archive root (SSP 1.0: the variants, SystemStructure.ssd the default)."""
    return sorted(n for n in archive if n.endswith(".ssd") and "/" not in n)


def schema(name):
    import fmpy.ssp

    return etree.XMLSchema(file=os.path.join(os.path.dirname(fmpy.ssp.__file__), "schema", name))


def test_every_file_is_schema_valid(ssp, archive):
    ssd_schema = schema("SystemStructureDescription.xsd")
    ssv_schema = schema("SystemStructureParameterValues.xsd")
    checked = []
    for name, data in archive.items():
        s = {".ssd": ssd_schema, ".ssv": ssv_schema}.get(os.path.splitext(name)[1])
        if s is None:
            continue
        ok = s.validate(etree.fromstring(data))
        assert ok, f"{name}: " + "; ".join(str(e) for e in s.error_log)
        checked.append(name)
    assert variants(archive) == ["SystemStructure.ssd", "mamba-wltp.ssd"]
    assert sum(n.endswith(".ssv") for n in checked) >= 4
    from fmpy.ssp.ssd import read_ssd

    read_ssd(str(ssp), validate=True)  # raises on an invalid SSD


def fmu_variables(models, source):
    return {v.name: v for v in models[source].modelVariables}


def test_connectors_match_the_fmus(archive, models):
    for variant in variants(archive):
        root = etree.fromstring(archive[variant])
        for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
            variables = fmu_variables(models, c.get("source"))
            seen = set()
            for k in c.iterfind("ssd:Connectors/ssd:Connector", NS):
                name = k.get("name")
                where = f"{variant}: {c.get('name')}.{name}"
                assert name in variables, f"{where}: no such variable in {c.get('source')}"
                v = variables[name]
                (t,) = [e for e in k if e.tag.startswith("{%s}" % NS["ssc"])]
                kind = etree.QName(t).localname
                assert kind == v.type, f"{where}: connector {kind}, variable {v.type}"
                assert kind not in ("Enumeration", "String"), where
                assert k.get("kind") == v.causality, f"{where}: kind {k.get('kind')}, causality {v.causality}"
                assert t.get("unit") == (v.unit if v.type == "Real" else None), f"{where}: unit"
                seen.add(name)
            for v in variables.values():
                # (Enumeration and String variables have none, as the parameters: libcosim
                # aborts on an ssc:Enumeration connector; driver.segment_kind is one.)
                if v.causality in ("input", "output") and v.type not in ("Enumeration", "String"):
                    assert v.name in seen, f"{variant}: {c.get('name')}.{v.name} has no connector"
        for k in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", NS):
            assert k.get("startConnector") and k.get("endConnector")


def unit_table(elements):
    return {u.get("name"): dict(u.find("ssc:BaseUnit", NS).attrib) for u in elements}


def fmu_units(models):
    out = {}
    for md in models.values():
        for u in md.unitDefinitions:
            base = {}
            for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                if getattr(u.baseUnit, k, 0):
                    base[k] = str(getattr(u.baseUnit, k))
            out[u.name] = base
    return out


def fmu_enumerations(models):
    return {t.name: [(i.name, str(i.value)) for i in t.items]
            for md in models.values() for t in md.typeDefinitions if t.type == "Enumeration"}


def test_units_and_enumerations_are_defined(archive, models):
    units, enums = fmu_units(models), fmu_enumerations(models)
    for name, data in archive.items():
        if not name.endswith((".ssd", ".ssv")):
            continue
        root = etree.fromstring(data)
        box = "ssd" if name.endswith(".ssd") else "ssv"
        defined = unit_table(root.iterfind(f"{box}:Units/ssc:Unit", NS))
        for u, base in defined.items():
            # factor/offset are absent for the FMUs' SI units; the exponents must agree
            assert base == units[u], f"{name}: unit {u} is {base}, the FMUs say {units[u]}"
        for e in root.iter():
            if e.get("unit") is not None and etree.QName(e).localname in ("Real",):
                assert e.get("unit") in defined, f"{name}: unit {e.get('unit')} is not defined"
        defined_enums = {e.get("name"): [(i.get("name"), i.get("value")) for i in e.iterfind("ssc:Item", NS)]
                         for e in root.iterfind(f"{box}:Enumerations/ssc:Enumeration", NS)}
        for t, items in defined_enums.items():
            assert items == enums[t], f"{name}: enumeration {t}"
        for e in root.iterfind(".//ssv:Enumeration", NS):
            assert e.get("name") in defined_enums, f"{name}: enumeration {e.get('name')} is not defined"
            assert e.get("value") in [i for i, _ in defined_enums[e.get("name")]], name


def ssv(archive, source):
    root = etree.fromstring(archive[source])
    values = {}
    for p in root.iterfind("ssv:Parameters/ssv:Parameter", NS):
        (v,) = list(p)
        values[p.get("name")] = (etree.QName(v).localname, v.get("value"))
    return root.get("name"), values


def bindings(root):
    """[(component or None, source)] in SSP 1.0's order of application: component level in
    document order, then the system level (which takes precedence)."""
    out = []
    for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        out += [(c.get("name"), b.get("source")) for b in c.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS)]
    out += [(None, b.get("source")) for b in root.iterfind("ssd:System/ssd:ParameterBindings/ssd:ParameterBinding", NS)]
    return out


def qualify(component, values):
    return {(f"{component}.{k}" if component else k): v for k, v in values.items()}


def test_parameter_sets_are_alternatives(ssp, archive):
    by_name = {n: {q: (t, v) for q, t, v in vals}
               for n, vals in harness.read_ssp(str(ssp)).parameter_sets.items()}
    assert sorted(by_name) == ["mamba-seed", "mamba-wltp"]
    for variant in variants(archive):
        own = DEFAULT if variant == "SystemStructure.ssd" else variant[: -len(".ssd")]
        root = etree.fromstring(archive[variant])
        applied, first = {}, {}
        for component, source in bindings(root):
            name, values = ssv(archive, source)
            applied.update(qualify(component, values))  # SSP 1.0: all, in order
            if component is not None and component not in first:
                first[component] = name  # libcosim: the component's first binding
        assert applied == by_name[own], f"{variant} applies another set than {own}"
        assert set(first.values()) == {own}, f"{variant}: libcosim would take {first}"
        for component, source in bindings(root):
            if component is not None:
                assert all(t != "Enumeration" for t, _ in ssv(archive, source)[1].values()), source
    seed, wltp = by_name["mamba-seed"], by_name["mamba-wltp"]
    assert seed.keys() == wltp.keys()
    assert float(seed["driver.css_speed"][1]) == pytest.approx(80 / 3.6)
    assert float(wltp["driver.css_speed"][1]) == pytest.approx(100 / 3.6)
