"""Shared fixtures for the FMPy tests of the packaged FMUs.

The FMUs come from `cargo run --release -p evsim -- package --out dist`; set EVSIM_DIST to
test another directory. A missing FMU is a failure, never a skip.
"""

import json
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy.fmi1
import pytest

# FMPy's freeInstance() dlcloses the FMU's library; the test process keeps every library it
# loaded (evsim.harness does the same). This was taken for the cause of the garbage
# collector's crashes at a later test; the cause was PythonFMU's reference counting (see
# harness_in_child), and no PythonFMU runs in this process any more.
fmpy.fmi1.freeLibrary = lambda handle: None

REPO = Path(__file__).resolve().parent.parent


BUILD_HINT = (
    "build and package the FMUs first: "
    "cargo build --release -p fmu-battery && cargo run --release -p evsim -- package --out dist"
)


@pytest.fixture(scope="session")
def dist() -> Path:
    """The directory holding the packaged .fmu files: $EVSIM_DIST or <repo>/dist."""
    env = os.environ.get("EVSIM_DIST")
    path = Path(env) if env else REPO / "dist"
    if not path.is_absolute():
        path = REPO / path
    if not path.is_dir():
        pytest.fail(f"FMU directory {path} does not exist: {BUILD_HINT}", pytrace=False)
    return path


def packaged_fmus() -> list[str]:
    """The model identifiers `evsim package` writes, in order: read from the one list, `FMUS`
    in tools/packaging/src/lib.rs, which the Rust side (packaging, the ABI tests, the fuzzer)
    reads too. A new FMU is added there and nowhere else."""
    source = (REPO / "tools" / "packaging" / "src" / "lib.rs").read_text()
    block = re.search(r"pub const FMUS: &\[FmuCrate\] = &\[(.*?)\n\];", source, re.S)
    assert block, "tools/packaging/src/lib.rs: no `pub const FMUS: &[FmuCrate] = &[ ... ];`"
    ids = re.findall(r'model_identifier: "(\w+)"', block.group(1))
    assert ids, "tools/packaging/src/lib.rs: FMUS names no model_identifier"
    return ids


def fmu_file(dist: Path, model_identifier: str) -> str:
    """dist/<model_identifier>.fmu as a string path; fails the test clearly if it is missing."""
    path = dist / f"{model_identifier}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} does not exist: {BUILD_HINT}", pytrace=False)
    return str(path)


@pytest.fixture(scope="session")
def battery_fmu(dist: Path) -> str:
    return fmu_file(dist, "Battery")


STUDY_ENTRY = "resources/evsim-study.json"


@pytest.fixture(scope="session")
def ssp(dist: Path) -> Path:
    """dist/Mamba.ssp (written by `evsim package` once all four FMUs exist), which carries
    the study definition the Python side reads."""
    path = dist / "Mamba.ssp"
    if not path.is_file():
        pytest.fail(f"{path} does not exist: {BUILD_HINT}", pytrace=False)
    with zipfile.ZipFile(path) as z:
        if STUDY_ENTRY not in z.namelist():
            pytest.fail(f"{path} carries no {STUDY_ENTRY}: {BUILD_HINT}", pytrace=False)
    return path


def harness_in_child(ssp, parameter_set, procedure, step, sets=(), max_time=None, out=None) -> dict:
    """evsim.harness.run in a child process (`python -m evsim.harness`): summary.json's keys;
    with `out`, also out/summary.json and out/trace.csv.

    For every system with a PythonFMU component. PythonFMU 0.7.0's fmi2Instantiate takes one
    reference from the FMU's Python module's namespace that it never held (findClass in
    PySlaveInstance.cpp decrefs the borrowed PyModule_GetDict result); the harness gives it
    back before each instantiation (test_matcher's runs-again-and-again test proves it). The
    children stay: a script's own fault, or another PythonFMU version's, then fails one test
    instead of crashing the session, and no PythonFMU runs in the test process."""
    args = [sys.executable, "-m", "evsim.harness", str(ssp), parameter_set, "--procedure", procedure,
            "--step", repr(step)]
    if max_time is not None:
        args += ["--max-time", repr(max_time)]
    for k, v in sets:
        args += ["--set", f"{k}={v}"]
    if out is not None:
        args += ["--out", str(out)]
    p = subprocess.run(args, capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 0, f"{' '.join(args)} failed ({p.returncode}):\n{p.stderr[-3000:]}"
    return json.loads(p.stdout)


def packaged_study():
    """The study definition of the packaged SSP, for module-level constants (the default
    step); the tests' own `ssp` and `study` fixtures are the same."""
    from evsim import Study

    env = os.environ.get("EVSIM_DIST")
    path = (Path(env) if env else REPO / "dist") / "Mamba.ssp"
    path = path if path.is_absolute() else REPO / path
    if not path.is_file():
        raise RuntimeError(f"{path} does not exist: {BUILD_HINT}")
    return Study.from_ssp(path)


@pytest.fixture(scope="session")
def study(ssp: Path):
    """The study definition the SSP carries (evsim.Study)."""
    from evsim import Study

    return Study.from_ssp(ssp)


@pytest.fixture(scope="session")
def evsim_command() -> list:
    """The native runner: $EVSIM_BIN, else <repo>/target/release/evsim, else cargo run."""
    env = os.environ.get("EVSIM_BIN")
    if env:
        path = Path(env)
        if not path.is_file():
            pytest.fail(f"EVSIM_BIN={env} does not exist", pytrace=False)
        return [str(path)]
    path = REPO / "target" / "release" / "evsim"
    if path.is_file():
        return [str(path)]
    return ["cargo", "run", "--release", "-q", "-p", "evsim", "--"]
