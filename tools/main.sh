#!/usr/bin/env bash
# The main job: build and package the FMUs and the system (dist/), run the WLTP study of the
# Mamba with the mamba-seed parameter set, and write the report (report/).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
tools/setup.sh
cargo run --release --quiet -p evsim -- package --out dist

runs="report/runs"
rm -rf "$runs"
mkdir -p "$runs"
mass=$(python3 -c "print(657 * 1.5)")
study() {  # name, procedure, extra arguments
    local name=$1 procedure=$2
    shift 2
    echo "== $name"
    target/release/evsim range --ssp dist/Mamba.ssp --parameter-set mamba-seed \
        --procedure "$procedure" --out "$runs/$name" "$@"
}
study city city
study consecutive consecutive
study stp stp
study stp-mass-150 stp --set "vehicle.m=$mass"
.venv/bin/python -m evsim.report --out report --title "Mamba over WLTP (mamba-seed)" \
    "$runs/city" "$runs/consecutive" "$runs/stp" "$runs/stp-mass-150"
echo "report written to report/report.md and report/report.html"
