#!/usr/bin/env bash
# A memory-checked short fuzz for CI: the optimised C-ABI fuzzer (tools/fmi-fuzz, binary
# evsim-fuzz) runs MEMCHECK_SEQUENCES random call sequences per FMU (default 200) and
# MEMCHECK_LOAD_CYCLES load/instantiate/step/free/unload cycles per FMU (default 50) under
# valgrind memcheck. Exits non-zero on any invalid access, use of uninitialised memory, definite
# leak, fuzz failure or crash; prints valgrind's summary either way. ("still reachable" from
# Rust's runtime and dlopen at exit is expected; "definitely lost" must be 0.)
#   EVSIM_DIST: where the packaged FMUs go (default <repo>/dist); MEMCHECK_NO_PACKAGE=1 uses
#   what is there instead of packaging the current sources; MEMCHECK_SEED picks the sequences;
#   MEMCHECK_PROFILE is the cargo profile the fuzzer is built in (default release; tools/test.sh
#   uses ci, whose build it already has).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

sequences=${MEMCHECK_SEQUENCES:-200}
cycles=${MEMCHECK_LOAD_CYCLES:-50}
seed=${MEMCHECK_SEED:-1}
dist=${EVSIM_DIST:-$root/dist}

if ! command -v valgrind >/dev/null; then
    echo "memcheck: valgrind is not installed (tools/setup.sh installs it)" >&2
    exit 2
fi
if [ "${MEMCHECK_NO_PACKAGE:-0}" != 1 ] || [ ! -f "$dist/Battery.fmu" ]; then
    cargo run --release --quiet -p evsim -- package --out "$dist" >/dev/null
fi
profile=${MEMCHECK_PROFILE:-release}
cargo build --profile "$profile" --quiet -p fmi-fuzz --bin evsim-fuzz
target=${CARGO_TARGET_DIR:-$root/target}
fuzz="$target/$profile/evsim-fuzz"

log=$(mktemp "${TMPDIR:-/tmp}/memcheck.XXXXXX.log")
out=$(mktemp "${TMPDIR:-/tmp}/memcheck.XXXXXX.out")
trap 'rm -f "$log" "$out"' EXIT

echo "memcheck: $sequences sequences per FMU (seed $seed) and $cycles load cycles per FMU under valgrind"
start=$(date +%s)
status=0
valgrind --tool=memcheck --leak-check=full --errors-for-leak-kinds=definite \
    --error-exitcode=1 --track-origins=no --num-callers=30 --log-file="$log" \
    "$fuzz" --dist "$dist" --sequences "$sequences" --seed "$seed" \
    --load-cycles "$cycles" --call-timeout 300 >"$out" 2>&1 || status=$?
elapsed=$(( $(date +%s) - start ))

# The fuzzer's own report: counts, failures, load-cycle RSS.
{ grep -v '^  calls by function:\|^  results:' "$out" | sed 's/^/  /' | head -60; } || true
echo "  (under valgrind the RSS also holds valgrind's translations of each reloaded library;"
echo "   tools/evsim/tests/load_cycles.rs checks the native RSS over 1000 cycles)"
echo "memcheck: valgrind summary ($elapsed s):"
{ grep -E 'ERROR SUMMARY|definitely lost|indirectly lost|possibly lost|still reachable|All heap blocks' "$log" | sed 's/^==[0-9]*== */  /'; } || true

definite=$(sed -n 's/.*definitely lost: \([0-9,]*\) bytes.*/\1/p' "$log" | tr -d , | tail -1)
errors=$(sed -n 's/.*ERROR SUMMARY: \([0-9,]*\) errors.*/\1/p' "$log" | tr -d , | tail -1)
if [ "$status" -ne 0 ] || [ "${errors:-1}" != 0 ] || [ "${definite:-0}" != 0 ]; then
    echo "memcheck: FAILED (exit status $status, $errors errors, ${definite:-0} bytes definitely lost); valgrind's report:"
    { grep -v '^==[0-9]*== *$' "$log" | head -300; } || true
    exit 1
fi
echo "memcheck: OK"
