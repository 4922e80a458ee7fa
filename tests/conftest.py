"""Shared fixtures for the FMPy tests of the packaged FMUs.

The FMUs come from `cargo run --release -p evsim -- package --out dist`; set EVSIM_DIST to
test another directory. A missing FMU is a failure, never a skip.
"""

import os
import zipfile
from pathlib import Path

import fmpy.fmi1
import pytest

# FMPy's freeInstance() dlcloses the FMU's library. The vendor FMUs of the swap tests are
# PythonFMU FMUs running Python in this process: the objects they leave behind have their
# code in that library, and the garbage collector then crashes the test process at some
# later test. The test process keeps every library it loaded (evsim.harness does the same).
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
