#!/usr/bin/env bash
# Every test: Rust unit and C-ABI tests (release, against the packaged FMUs), then the
# Python suite (FMPy).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
tools/setup.sh
cargo run --release --quiet -p evsim -- package --out dist
export EVSIM_DIST="$root/dist"
cargo test --release --workspace
.venv/bin/python -m pytest tests -q
