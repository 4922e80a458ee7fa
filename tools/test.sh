#!/usr/bin/env bash
# Every test: Rust unit and C-ABI tests (release, against the packaged FMUs), the Python
# suite (FMPy, Ecos, fmi-sim, Dask, the vendor swap), a memory-checked fuzz run, and the benchmark's
# quick run (one WLTC per simulator; the full figures are in docs/performance.md).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
tools/setup.sh
# A third importer for tests/test_fmisim.py (fmi-sim, rust-fmi's fmusim-like CLI); cargo
# builds it once into .tools/ (about 5 minutes on two cores), then this is a no-op.
FMI_SIM_VERSION=0.7.0
if ! .tools/bin/fmi-sim --version 2>&1 | grep -q "fmi-sim $FMI_SIM_VERSION"; then
    echo "test: installing fmi-sim $FMI_SIM_VERSION into .tools"
    cargo install --quiet --locked fmi-sim --version "$FMI_SIM_VERSION" --root "$root/.tools"
fi
export FMI_SIM="$root/.tools/bin/fmi-sim" EVSIM_REQUIRE_FMISIM=1
cargo run --release --quiet -p evsim -- package --out dist
export EVSIM_DIST="$root/dist"
cargo test --release --workspace
# The fuzzer for a fixed number of sequences, well beyond its test's 500: 131,072 per FMU of
# seed 20261217 pass sequences 127,261 and 130,214, where a longer run found a parameter that
# read back wrong (issue 19). One core for about 5 minutes (Battery's 131,072 took 91 s on the
# shared 2-core machine); the whole suite stays far inside CI's 90.
cargo run --release --quiet -p fmi-fuzz --bin evsim-fuzz -- --sequences 131072 --seed 20261217
# The win64 DLLs under Wine: evsim.exe against the Linux runs and the C-ABI tests
# (cross-builds them first; docs/platforms.md has the time).
[ "${EVSIM_PLATFORMS:-}" = linux64 ] || tools/test-wine.sh
.venv/bin/python -m pytest tests -q
MEMCHECK_NO_PACKAGE=1 tools/memcheck.sh
tools/bench.sh --quick
