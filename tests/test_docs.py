"""The documentation's promises that name variables: every `instance.variable` the README and
docs/ mention (the parameters departures.md tells a user to set among them) exists in the
packaged FMU of that instance, and departures.md's "reproduce the original" command runs. (The variable tables of docs/<fmu>.md are generated
from the declarations and checked by each FMU crate's `committed_docs_tables_are_current`.)
"""

import json
import re
import shlex
import subprocess
import zipfile
from pathlib import Path

from fmpy import read_model_description

from conftest import REPO, fmu_file

DEPARTURES = REPO / "docs" / "departures.md"
INSTANCE_FMU = {
    "battery": "Battery",
    "motor_1": "MotorDrive",
    "motor_2": "MotorDrive",
    "motor_*": "MotorDrive",
    "vehicle": "Vehicle",
    "driver": "Driver",
}


def variable_names(dist: Path, identifier: str) -> set:
    md = read_model_description(fmu_file(dist, identifier))
    return {v.name for v in md.modelVariables}


def test_every_variable_the_docs_name_exists(dist):
    """docs/*.md and the README name variables as instance.name (for --set and in tables).
    swapping.md is left out: it sets the vendor battery's own parameters."""
    pages = [p for p in sorted((REPO / "docs").glob("*.md")) if p.name != "swapping.md"]
    text = "\n".join(p.read_text() for p in [REPO / "README.md", *pages])
    names = {identifier: variable_names(dist, identifier) for identifier in set(INSTANCE_FMU.values())}
    pattern = re.compile(r"\b(battery|motor_1|motor_2|motor_\*|vehicle|driver)\.([A-Za-z_][\w.]*\w)")
    # (driver.md and the like are links to the pages, not parameters)
    found = [(m.group(1), m.group(2)) for m in pattern.finditer(text) if m.group(2) != "md"]
    assert len(found) > 30, f"the docs should name the parameters that restore the original: {found}"
    missing = sorted({f"{inst}.{var}" for inst, var in found if var not in names[INSTANCE_FMU[inst]]})
    assert not missing, f"the docs name variables the FMUs do not have: {missing}"


def test_reproduce_the_original_command_runs(evsim_command, ssp, tmp_path):
    text = DEPARTURES.read_text()
    section = text.split("## Reproducing the original as closely as the parameters allow", 1)[1]
    lines = []
    for line in section.splitlines():
        if line.startswith("    "):
            lines.append(line.strip())
        elif lines:
            break
    command = " ".join(lines).replace("\\ ", " ")
    args = shlex.split(command)
    assert args[:2] == ["evsim", "range"], command
    out = tmp_path / "original"
    args = [str(ssp) if a == "dist/Mamba.ssp" else (str(out) if a == "OUT" else a) for a in args[1:]]
    done = subprocess.run(evsim_command + args, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "depleted"
    assert abs(summary["energy_balance_residual"]) < 1e-3
