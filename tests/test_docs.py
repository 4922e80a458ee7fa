"""The documentation's promises: every `instance.variable` the README and docs/ mention (the
parameters departures.md tells a user to set among them) exists in the packaged FMU of that
instance, departures.md's "reproduce the original" command runs, every relative link of the
README, ARCHITECTURE.md and docs/ resolves (file and #anchor), no page sends the reader outside
the repository, and the README starts with the two commands. (The variable tables of
docs/<fmu>.md are generated from the declarations and checked by each FMU crate's
`committed_docs_tables_are_current`.)
"""

import json
import os
import re
import shlex
import subprocess
import zipfile
from pathlib import Path

from fmpy import read_model_description

from conftest import REPO, fmu_file

DEPARTURES = REPO / "docs" / "departures.md"
PAGES = [REPO / "README.md", REPO / "ARCHITECTURE.md", *sorted((REPO / "docs").glob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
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
    """docs/*.md, the README and ARCHITECTURE.md name variables as instance.name (for --set and
    in tables). swapping.md is left out: it sets the vendor battery's own parameters; so is
    cabin.md: Cabin.fmu is not in the system yet, and its own `battery.*` parameters are its
    pack-conditioning loop, not the battery instance's; and datasheet.md, whose `vehicle.*` and
    `battery.*` are the datasheet's sections and keys (a Rust test, datasheet::tests, checks that
    every value they derive is a parameter of its FMU)."""
    pages = [p for p in sorted((REPO / "docs").glob("*.md"))
             if p.name not in ("swapping.md", "cabin.md", "datasheet.md")]
    text = "\n".join(p.read_text() for p in [REPO / "README.md", REPO / "ARCHITECTURE.md", *pages])
    names = {identifier: variable_names(dist, identifier) for identifier in set(INSTANCE_FMU.values())}
    pattern = re.compile(r"\b(battery|motor_1|motor_2|motor_\*|vehicle|driver)\.([A-Za-z_][\w.]*\w)")
    # (driver.md and the like are links to the pages, mamba-seed.battery.ssv a set's file: not
    # parameters)
    found = [(m.group(1), m.group(2)) for m in pattern.finditer(text) if m.group(2) not in ("md", "ssv")]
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


def anchors(page: Path) -> set:
    """The #anchors of a page's headings, as GitHub makes them (lower case, punctuation other than
    '-' and '_' dropped, spaces to '-'; a repeated heading gets -1, -2, ...)."""
    seen, out = {}, set()
    in_code = False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            in_code = not in_code
        if in_code or not line.startswith("#"):
            continue
        text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", line.lstrip("#").strip()).lower()
        slug = re.sub(r"[^\w\- ]", "", text).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def test_every_relative_link_resolves():
    """[text](path#anchor) in the README, ARCHITECTURE.md and docs/*.md: the file exists in the
    repository and, with an anchor, has that heading."""
    broken = []
    for page in PAGES:
        text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
        for target in LINK.findall(text):
            if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            where = f"{page.relative_to(REPO)}: ({target})"
            if REPO not in file.parents and file != REPO:
                broken.append(f"{where} leaves the repository")
            elif not file.exists():
                broken.append(f"{where}: no {path}")
            elif anchor and file.suffix == ".md" and anchor not in anchors(file):
                broken.append(f"{where}: no heading #{anchor} in {file.relative_to(REPO)}")
    assert len(PAGES) > 10
    assert not broken, "\n".join(broken)


def test_no_page_sends_the_reader_outside_the_repository():
    """The docs stand alone: nothing points to the spec or reviews the project was built from."""
    outside = [f"{p.relative_to(REPO)}:{n}: {line.strip()}"
               for p in PAGES for n, line in enumerate(p.read_text().splitlines(), 1)
               if "../shared" in line or "/work/" in line]
    assert not outside, "\n".join(outside)


def test_readme_starts_with_the_two_commands():
    """A new user's first two lines: the main job and every test."""
    readme = (REPO / "README.md").read_text()
    block = readme.split("```sh\n", 1)[1].split("```", 1)[0].splitlines()
    assert [line.split()[0] for line in block[:2]] == ["tools/main.sh", "tools/test.sh"], block


def test_the_code_map_names_files_that_exist():
    """ARCHITECTURE.md stays true: every file or folder it names in backticks exists (a path
    from the repository root, or a file such as `system.rs` or `src/lib.rs` somewhere in the
    tree)."""
    text = (REPO / "ARCHITECTURE.md").read_text()
    path = r"[\w./<>-]+\.(?:rs|py|sh|toml)|(?:tools|fmu-[\w-]+|tests|docs)/[\w./-]*"
    names = set(re.findall(f"`({path})`", text))
    files = []
    for top, dirs, names_here in os.walk(REPO):
        dirs[:] = [d for d in dirs if d not in {"target", ".git", ".venv", ".bench", ".tools", "dist"}]
        files += [Path(top, n) for n in dirs + names_here]
    missing = []
    for name in sorted(names):
        if "<" in name:  # a pattern such as fmu-<name>/
            continue
        if (REPO / name.split("/")[0]).is_dir():
            if not (REPO / name).exists():
                missing.append(name)
        elif not any(p.as_posix().endswith("/" + name) for p in files):  # src/lib.rs, system.rs
            missing.append(name)
    assert len(names) > 20, names
    assert not missing, f"ARCHITECTURE.md names files the repository lacks: {missing}"


def test_the_code_map_names_every_crate_of_the_workspace():
    """Every member of the workspace (Cargo.toml) appears in ARCHITECTURE.md, so that a new
    crate cannot go undocumented."""
    import tomllib

    members = tomllib.loads((REPO / "Cargo.toml").read_text())["workspace"]["members"]
    text = (REPO / "ARCHITECTURE.md").read_text()
    assert len(members) >= 9, members
    missing = [m for m in members if m not in text]
    assert not missing, f"ARCHITECTURE.md does not name the workspace's {missing}"


def test_no_source_file_is_over_1000_lines():
    """The team's rule: a file the next engineer reads in one pass. Every tracked Rust, Python
    and shell file (generated ones are not tracked)."""
    files = subprocess.run(["git", "ls-files", "*.rs", "*.py", "*.sh"], cwd=REPO, check=True,
                           capture_output=True, text=True).stdout.split()
    assert len(files) > 100, "git ls-files found the sources"
    long = {f: n for f in files
            if (n := len((REPO / f).read_text(encoding="utf-8").splitlines())) > 1000}
    assert not long, f"over 1,000 lines: {long}"
