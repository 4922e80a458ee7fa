"""Vehicle.fmu, Driver.fmu, MotorDrive.fmu and Cabin.fmu through FMPy: validation, a
stand-alone run of each over its default experiment, and the WLTC trace packaged inside
Driver.fmu against an independent source, the `wltp` package (JRC; the tables of UN GTR
No. 15). Every FMU, the Battery too: FMU state get / set / serialize called by FMPy.

Every FMU is packaged in CI: a missing one fails its tests, naming the file.
The C-ABI counterparts are tools/evsim/tests/*_abi.rs and abi_conformance.rs.
"""

import csv
import io
import math
import os
import zipfile

import pytest
from fmpy import read_model_description, simulate_fmu, supported_platforms
from fmpy.validation import validate_fmu

from conftest import fmu_file, packaged_fmus

MODELS = ["Vehicle", "Driver", "MotorDrive", "Cabin"]

WLTC_ENTRY = "resources/wltc_class3b.csv"
# UN GTR No. 15, WLTC class 3b: phase ends (s), sum of the 1801 speeds (km/h), phase
# distances (km, printed to 1 m).
PHASE_ENDS = [589, 1022, 1477, 1800]
CHECKSUM_KMH = 83758.6
PHASE_KM = [3.095, 4.756, 7.162, 8.254]


@pytest.fixture(params=MODELS)
def model_fmu(request, dist):
    return request.param, fmu_file(dist, request.param)


def test_validate_fmu(model_fmu):
    model, path = model_fmu
    problems = validate_fmu(path)
    assert problems == [], f"{model}.fmu: {problems}"
    md = read_model_description(path, validate=True)
    assert md.coSimulation is not None and md.coSimulation.modelIdentifier == model
    assert md.defaultExperiment is not None and md.defaultExperiment.stepSize is not None
    # FMPy sees both binaries (unless packaged with EVSIM_PLATFORMS=linux64).
    linux_only = os.environ.get("EVSIM_PLATFORMS", "").strip() == "linux64"
    want = ["linux64"] if linux_only else ["linux64", "win64"]
    assert sorted(supported_platforms(path)) == want, f"{model}.fmu: {supported_platforms(path)}"


def test_simulates_alone_with_finite_outputs(model_fmu):
    """The default experiment, every input at its start value: FMPy runs it to the end and
    every output stays finite."""
    model, path = model_fmu
    md = read_model_description(path)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs, f"{model}.fmu has no outputs"
    result = simulate_fmu(path, output=outputs)
    experiment = md.defaultExperiment
    assert len(result) > 1
    assert float(result["time"][-1]) == pytest.approx(float(experiment.stopTime))
    for name in outputs:
        column = result[name]
        bad = [
            (float(t), float(x))
            for t, x in zip(result["time"], column)
            if not math.isfinite(float(x))
        ]
        assert not bad, f"{model}.fmu: {name} not finite at (t, value) {bad[:5]}"


# ---- the WLTC: the Driver.fmu resource against the wltp package --------------------------


@pytest.fixture(scope="module")
def wltp_class3b():
    """wltp's class 3b data: a dict with 'cycle' (the 1 Hz speeds, km/h), 'checksum' and
    'parts' (inclusive [first, last] second of each phase; each phase after the first starts
    one second after the previous end)."""
    from wltp.cycles.class3 import class_data_b

    data = class_data_b()
    assert set(data) >= {"cycle", "checksum", "parts"}, sorted(data)
    return data


@pytest.fixture(scope="module")
def packaged_wltc(dist):
    """(time s, speed km/h) rows of resources/wltc_class3b.csv inside Driver.fmu."""
    with zipfile.ZipFile(fmu_file(dist, "Driver")) as z:
        assert WLTC_ENTRY in z.namelist(), f"Driver.fmu has no {WLTC_ENTRY}"
        text = z.read(WLTC_ENTRY).decode("utf-8")
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["time_s", "speed_kmh"], rows[0]
    return [(float(t), float(v)) for t, v in rows[1:]]


def trapezoid_km(speeds_kmh, first, last):
    """Distance between whole seconds first and last of a 1 Hz trace, trapezoid rule, km."""
    metres = sum(
        0.5 * (speeds_kmh[i - 1] + speeds_kmh[i]) / 3.6 for i in range(first + 1, last + 1)
    )
    return metres / 1000.0


def phase_bounds(parts):
    """[0, end_1, ..., end_4] from wltp's inclusive parts."""
    ends = [last for _, last in parts]
    for (_, previous_end), (start, _) in zip(parts, parts[1:]):
        assert start == previous_end + 1, parts
    return [parts[0][0]] + ends


def test_wltp_reference_itself(wltp_class3b):
    """The independent source agrees with GTR 15 (computed from its cycle, not from our file)."""
    cycle = [float(x) for x in wltp_class3b["cycle"]]
    assert len(cycle) == 1801
    assert sum(cycle) == pytest.approx(CHECKSUM_KMH, abs=0.05)
    assert float(wltp_class3b["checksum"]) == pytest.approx(CHECKSUM_KMH, abs=1e-9)
    bounds = phase_bounds(wltp_class3b["parts"])
    assert bounds == [0] + PHASE_ENDS
    for k, want in enumerate(PHASE_KM):
        km = trapezoid_km(cycle, bounds[k], bounds[k + 1])
        assert km == pytest.approx(want, abs=0.001), f"phase {k + 1}: {km} km"


def test_packaged_wltc_matches_wltp(packaged_wltc, wltp_class3b):
    cycle = [float(x) for x in wltp_class3b["cycle"]]
    assert len(packaged_wltc) == 1801 == len(cycle)
    assert [t for t, _ in packaged_wltc] == [float(i) for i in range(1801)], "1 Hz from 0 s"
    ours = [v for _, v in packaged_wltc]
    diffs = [(i, a, b) for i, (a, b) in enumerate(zip(ours, cycle)) if abs(a - b) > 0.05]
    assert not diffs, f"(second, ours, wltp) differing by more than 0.05 km/h: {diffs[:10]}"
    exact = sum(a == b for a, b in zip(ours, cycle))
    assert exact == 1801, f"only {exact} of 1801 points equal wltp's exactly"
    assert sum(ours) == pytest.approx(CHECKSUM_KMH, abs=0.05)
    assert sum(ours) == pytest.approx(sum(cycle), abs=1e-6)


def test_packaged_wltc_phases(packaged_wltc, wltp_class3b):
    ours = [v for _, v in packaged_wltc]
    cycle = [float(x) for x in wltp_class3b["cycle"]]
    bounds = phase_bounds(wltp_class3b["parts"])
    assert bounds[1:] == PHASE_ENDS
    for end in bounds:
        assert ours[end] == 0.0, f"the packaged trace is not at rest at {end} s"
    for k, want in enumerate(PHASE_KM):
        a, b = bounds[k], bounds[k + 1]
        km_ours = trapezoid_km(ours, a, b)
        km_wltp = trapezoid_km(cycle, a, b)
        assert km_ours == pytest.approx(want, abs=0.001), f"phase {k + 1}: {km_ours} km"
        assert km_ours == pytest.approx(km_wltp, abs=1e-9), f"phase {k + 1}"


def test_driver_reads_the_packaged_trace_under_fmpy(dist, wltp_class3b):
    """FMPy hands Driver.fmu its extracted resources/: the default procedure (city: the low and
    medium phases) plays the WLTC, so v_ref at whole seconds is wltp's speed."""
    path = fmu_file(dist, "Driver")
    result = simulate_fmu(path, stop_time=60.0, output=["v_ref", "grade"])
    cycle = [float(x) for x in wltp_class3b["cycle"]]
    checked = 0
    for t, v_ref in zip(result["time"], result["v_ref"]):
        t = float(t)
        if abs(t - round(t)) < 1e-9:
            assert float(v_ref) == pytest.approx(
                cycle[round(t)] / 3.6, rel=1e-9, abs=1e-9
            ), f"v_ref at {t} s"
            checked += 1
    assert checked == 61
    k20 = min(range(len(result)), key=lambda k: abs(float(result["time"][k]) - 20.0))
    assert float(result["v_ref"][k20]) == pytest.approx(27.5 / 3.6, rel=1e-12)
    assert all(float(g) == 0.0 for g in result["grade"])


# Inputs that make each FMU do something (the start values leave most of them at rest).
STATE_INPUTS = {
    "Battery": {"i_load_1": 150.0, "i_load_2": 40.0},
    "MotorDrive": {"T_ref": 120.0, "w_rotor": 300.0, "v_dc": 170.0},
    "Vehicle": {"T_motor_1": 80.0, "T_motor_2": 80.0},
    "Driver": {"v": 3.0, "soc": 0.9},
    "Cabin": {"v": 15.0, "T_batt": 300.0, "Q_battery": 40.0},
}


@pytest.mark.parametrize("model", packaged_fmus())
def test_fmu_state_round_trip_through_fmpy(dist, tmp_path, model):
    """fmi2GetFMUstate, fmi2SerializeFMUstate / fmi2DeSerializeFMUstate and fmi2SetFMUstate
    called by FMPy: after stepping on, restoring the state (from the serialized bytes) and
    stepping again gives bitwise the same outputs, in the same instance and in a second one."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    assert model in STATE_INPUTS, f"STATE_INPUTS has no inputs for {model}"
    path = fmu_file(dist, model)
    md = read_model_description(path)
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    refs = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    unzipped = extract(path, unzipdir=str(tmp_path / model))

    def start(name):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        names = list(STATE_INPUTS[model])
        fmu.setReal([refs[n] for n in names], [STATE_INPUTS[model][n] for n in names])
        return fmu

    def run(fmu, t0, n):
        trace = []
        for k in range(n):
            fmu.doStep(currentCommunicationPoint=t0 + k * 0.1, communicationStepSize=0.1)
            trace.append([x.hex() for x in fmu.getReal(outputs)])
        return trace

    a = start("a")
    run(a, 0.0, 50)
    state = a.getFMUState()
    blob = a.serializeFMUState(state)
    first = run(a, 5.0, 50)
    assert first[0] != first[-1], "the outputs must move, or the comparison shows nothing"
    a.setFMUState(state)
    assert run(a, 5.0, 50) == first, "restored in the same instance"
    a.freeFMUState(state)
    b = start("b")
    restored = b.deserializeFMUState(blob)
    b.setFMUState(restored)
    assert run(b, 5.0, 50) == first, "deserialized into a second instance"
    b.freeFMUState(restored)
    for fmu in (a, b):
        fmu.terminate()
        fmu.freeInstance()
