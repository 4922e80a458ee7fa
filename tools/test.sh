#!/usr/bin/env bash
# Every test: Rust unit and C-ABI tests (release, against the packaged FMUs), the Python
# suite (FMPy, Ecos, fmi-sim, Dask, the vendor swap), a memory-checked fuzz run, and the benchmark's
# quick run (one WLTC per simulator; the full figures are in docs/performance.md).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
# Each stage says how long it took, so that a slow CI run shows where its time went.
stage_start=$(date +%s)
stage() {
    local now
    now=$(date +%s)
    echo "test: $1 took $((now - stage_start)) s"
    stage_start=$now
}
tools/setup.sh
stage setup
# A third importer for tests/test_fmisim.py (fmi-sim, rust-fmi's fmusim-like CLI); cargo
# builds it once into .tools/, then this is a no-op. A debug build: it only drives our FMUs
# (their speed is not its), and without optimization its Arrow dependencies build in about
# half the time (a clean-clone CI's largest single cost after our own builds).
FMI_SIM_VERSION=0.7.0
if ! .tools/bin/fmi-sim --version 2>&1 | grep -q "fmi-sim $FMI_SIM_VERSION"; then
    echo "test: installing fmi-sim $FMI_SIM_VERSION into .tools"
    cargo install --quiet --locked --debug fmi-sim --version "$FMI_SIM_VERSION" --root "$root/.tools"
fi
stage "fmi-sim"
export FMI_SIM="$root/.tools/bin/fmi-sim" EVSIM_REQUIRE_FMISIM=1
cargo run --release --quiet -p evsim -- package --out dist
export EVSIM_DIST="$root/dist"
stage package
# The win64 DLLs under Wine: evsim.exe against the Linux runs and the C-ABI tests
# (cross-builds them first; docs/platforms.md has the time). In the background: its
# cross-build (its own target directory) keeps a core busy beside cargo test, then beside the
# fuzzer, pytest and memcheck, which run on one core. Its output is printed when it ends.
wine_pid=""
wine_log="$root/target/test-wine.log"
if [ "${EVSIM_PLATFORMS:-}" != linux64 ]; then
    tools/test-wine.sh >"$wine_log" 2>&1 &
    wine_pid=$!
fi
# If a foreground stage fails, the background one goes too.
trap '[ -z "$wine_pid" ] || kill "$wine_pid" 2>/dev/null || true' EXIT
# The test programs in the ci profile (Cargo.toml: release optimisation without LTO, parallel
# code generation): their build was the largest stage under the release profile, and their
# results are the same (the packaged FMUs they test are release builds either way).
cargo test --profile ci --workspace
stage "cargo test"
# The fuzzer for a fixed number of sequences, well beyond its test's 500: 131,072 per FMU of
# seed 20261217 pass sequences 127,261 and 130,214, where a longer run found a parameter that
# read back wrong (issue 19). One core for about 3 minutes (524,288 sequences took 176 s on
# the shared 2-core machine); the whole suite stays far inside CI's 90.
cargo run --profile ci --quiet -p fmi-fuzz --bin evsim-fuzz -- --sequences 131072 --seed 20261217
stage fuzz
.venv/bin/python -m pytest tests -q
stage pytest
MEMCHECK_NO_PACKAGE=1 MEMCHECK_PROFILE=ci tools/memcheck.sh
stage memcheck
if [ -n "$wine_pid" ]; then
    wine_status=0
    wait "$wine_pid" || wine_status=$?
    wine_pid=""
    cat "$wine_log"
    [ "$wine_status" -eq 0 ] || { echo "test: tools/test-wine.sh failed ($wine_status)" >&2; exit 1; }
    stage "wine (waited for)"
fi
# Last, on an otherwise idle machine: its figures are timings.
tools/bench.sh --quick
stage bench
