#!/usr/bin/env bash
# The win64 binaries under Wine (Debian's wine64, Wine 8): evsim and the C-ABI tests that
# matter most to a foreign importer, cross-built as Windows programs, run on the DLLs of
# dist/*.fmu (package first: evsim package writes binaries/win64 by default).
#   1. platforms (both binaries, the 34 functions, the DLL's own modelDescription.xml and
#      documentation against the archive's), the life cycles, state-machine refusals, FMU
#      state get/set and serialization, two instances and the resource-location spellings
#      of Windows importers (driver_abi), for each FMU; and the vehicle's physics tests;
#   2. evsim.exe on dist/Mamba.ssp: one WLTC and the city range to depletion, whose
#      summaries must match the Linux runs' within 1e-12 relative (tools/wine/compare_summaries.py).
# Wine lacks bcryptprimitives.dll (Rust's std imports ProcessPrng from it): a stub
# (tools/wine/bcryptprimitives.c) goes beside the test programs. Wine is not Windows: see
# docs/platforms.md for what this leaves untested.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
wine=/usr/lib/wine/wine64
[ -x "$wine" ] || { echo "test-wine: no $wine (tools/setup.sh installs wine64)" >&2; exit 1; }
python3 -c '
import pathlib, sys, zipfile
for fmu in sorted(pathlib.Path("dist").glob("*.fmu")):
    if f"binaries/win64/{fmu.stem}.dll" not in zipfile.ZipFile(fmu).namelist():
        sys.exit(f"test-wine: {fmu} has no binaries/win64/{fmu.stem}.dll: package first")
'

win=target/win64
bin=$win/x86_64-pc-windows-gnu/release
tests=(platforms battery_abi driver_abi motor_drive_abi vehicle_abi)
test_args=()
for t in "${tests[@]}"; do test_args+=(--test "$t"); done
echo "test-wine: cross-building evsim and the C-ABI tests for win64"
tools/win64-cargo.sh build --release --quiet -p evsim --bin evsim
tools/win64-cargo.sh test --release --quiet -p evsim --no-run --message-format=json "${test_args[@]}" \
    >"$win/tests.json"
# And the vehicle's physics (its load-term reference must not depend on msvcrt's pow).
tools/win64-cargo.sh test --release --quiet -p fmu-vehicle --no-run --message-format=json --test physics \
    >>"$win/tests.json"
tests+=(physics)
mapfile -t executables < <(python3 -c '
import json, sys
for line in open(sys.argv[1]):
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["kind"] == ["test"]:
        print(m["target"]["name"], m["executable"])
' "$win/tests.json")
[ ${#executables[@]} -eq ${#tests[@]} ] || { echo "test-wine: expected ${#tests[@]} test programs, got ${#executables[@]}" >&2; exit 1; }

x86_64-w64-mingw32-gcc -O2 -Wall -shared -o "$win/bcryptprimitives.dll" tools/wine/bcryptprimitives.c -ladvapi32
cp "$win/bcryptprimitives.dll" "$bin/"
cp "$win/bcryptprimitives.dll" "$bin/deps/"

# A Wine prefix of our own, quiet, without the Mono/Gecko installers.
export WINEPREFIX="$root/$win/wine-prefix" WINEDEBUG=-all WINEDLLOVERRIDES="mscoree,mshtml="
export WINEARCH=win64
[ -d "$WINEPREFIX" ] || { echo "test-wine: creating the Wine prefix"; "$wine" wineboot -i >/dev/null 2>&1 || true; }
winpath() { "$wine" winepath -w "$1" 2>/dev/null | tr -d '\r'; }
EVSIM_DIST=$(winpath "$root/dist")
export EVSIM_DIST

status=0
for entry in "${executables[@]}"; do
    name=${entry%% *}
    exe=${entry#* }
    echo "== wine: $name"
    "$wine" "$exe" --test-threads=2 -q || { echo "test-wine: $name failed under Wine" >&2; status=1; }
done

echo "== wine: evsim.exe range (wltc, city) against the Linux runs"
cmp=$win/compare
rm -rf "$cmp"
mkdir -p "$cmp"
ssp=$(winpath "$root/dist/Mamba.ssp")
for procedure in wltc city; do
    target/release/evsim range --ssp dist/Mamba.ssp --parameter-set mamba-seed \
        --procedure "$procedure" --out "$cmp/linux/$procedure" >/dev/null
    start=$(date +%s.%N)
    "$wine" "$bin/evsim.exe" range --ssp "$ssp" --parameter-set mamba-seed \
        --procedure "$procedure" --out "$(winpath "$root/$cmp")\\wine\\$procedure" >/dev/null
    echo "$procedure under Wine: $(python3 -c "print(f'{$(date +%s.%N) - $start:.1f}')") s wall"
done
python3 tools/wine/compare_summaries.py "$cmp/linux/wltc" "$cmp/wine/wltc" \
    "$cmp/linux/city" "$cmp/wine/city" || status=1
exit $status
