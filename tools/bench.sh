#!/usr/bin/env bash
# The benchmark in one command (docs/performance.md):
#   tools/bench.sh            city procedure to the end of discharge (several minutes)
#   tools/bench.sh --quick    one WLTC each (for CI)
#   tools/bench.sh --against REV [--quick]   this tree against commit REV (built into .bench/), alternating
# Builds the release binaries and packages dist/, then runs tools/bench.py in .venv (further
# options go to it: --runs N, --fmpy-max-time S, --udds-repeats N, --skip fastsim,
# --sweep-variants N, --no-install, --json FILE). FASTSim is installed into .venv on first
# use. With valgrind it also counts what loading costs (one WLTC and a WLTC sweep, callgrind).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
tools/setup.sh
cargo run --release -q -p evsim -- package --out dist >/dev/null
exec .venv/bin/python tools/bench.py --evsim target/release/evsim --ssp dist/Mamba.ssp "$@"
