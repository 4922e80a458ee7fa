#!/usr/bin/env bash
# Every test: Rust unit and C-ABI tests (release, against the packaged FMUs), the Python
# suite (FMPy, Ecos, Dask, the vendor swap), a memory-checked fuzz run, and the benchmark's
# quick run (one WLTC per simulator; the full figures are in docs/performance.md).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
tools/setup.sh
cargo run --release --quiet -p evsim -- package --out dist
export EVSIM_DIST="$root/dist"
cargo test --release --workspace
.venv/bin/python -m pytest tests -q
MEMCHECK_NO_PACKAGE=1 tools/memcheck.sh
tools/bench.sh --quick
