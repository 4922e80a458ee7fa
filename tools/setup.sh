#!/usr/bin/env bash
# Installs what building and testing need on a fresh Debian machine; cheap when already done.
#   apt: libclang-dev (fmi-sys runs bindgen on the FMI headers), libtbb12 (Ecos), valgrind
#   .venv: the pinned Python packages of tests/requirements.txt (FMPy, plotting, checkers)
#   .venv-cofmupy: CoFmuPy (tests/requirements-cofmupy.txt), whose pins conflict with .venv's
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

missing=()
for pkg in libclang-dev libtbb12 valgrind; do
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
want=$(sha256sum "$root/tests/requirements.txt" | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    echo "setup: installing Python requirements into .venv"
    "$venv/bin/pip" install -q --disable-pip-version-check -r "$root/tests/requirements.txt"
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
