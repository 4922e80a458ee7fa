#!/usr/bin/env bash
# Installs what building and testing need on a fresh Debian machine; cheap when already done.
#   apt: libclang-dev (fmi-sys runs bindgen on the FMI headers), libtbb12 (Ecos), valgrind,
#        chromium (tests/test_report_html.py renders report.html headless);
#        for the win64 binaries (tools/win64-cargo.sh): gcc-mingw-w64-x86-64 (linker),
#        rustc-web, cargo-web, rust-web-src (Debian's Rust 1.96 and its std sources, so that
#        nothing comes from outside the registries) and wine64 (tools/test-wine.sh)
#   .venv: the pinned Python packages of tests/requirements.txt (FMPy, plotting, checkers)
#   .venv-cofmupy: CoFmuPy (tests/requirements-cofmupy.txt), whose pins conflict with .venv's
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

missing=()
packages=(libclang-dev libtbb12 valgrind chromium)
# EVSIM_PLATFORMS=linux64 (packaging for Linux alone, README) needs none of the win64 ones.
[ "${EVSIM_PLATFORMS:-}" = linux64 ] ||
    packages+=(gcc-mingw-w64-x86-64 rustc-web cargo-web rust-web-src wine64)
for pkg in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing ${missing[*]}"
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

venv="$root/.venv"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
stamp="$venv/.requirements.sha256"
# The stamp covers the pins, the package's pyproject and where the package is (an editable
# install points at this checkout).
want=$( (cat "$root/tests/requirements.txt" "$root/tools/python/pyproject.toml"; echo "$root") \
    | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    echo "setup: installing Python requirements and the evsim package into .venv"
    "$venv/bin/pip" install -q --disable-pip-version-check -r "$root/tests/requirements.txt"
    # The package's own dependencies are the pins above.
    "$venv/bin/pip" install -q --disable-pip-version-check --no-deps -e "$root/tools/python"
    echo "$want" >"$stamp"
fi

# CoFmuPy pins FMPy 0.3.20 and PythonFMU 0.6.3 (ours: 0.3.32, 0.7.0), so it gets its own venv.
# EVSIM_COFMUPY_PYTHON points the tests at another one (then nothing is installed here).
if [ -z "${EVSIM_COFMUPY_PYTHON:-}" ]; then
    venv="$root/.venv-cofmupy"
    [ -x "$venv/bin/python" ] || python3 -m venv "$venv"
    stamp="$venv/.requirements.sha256"
    want=$(sha256sum "$root/tests/requirements-cofmupy.txt" | cut -d' ' -f1)
    if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
        echo "setup: installing CoFmuPy into .venv-cofmupy"
        "$venv/bin/pip" install -q --disable-pip-version-check -r "$root/tests/requirements-cofmupy.txt"
        echo "$want" >"$stamp"
    fi
fi
