#!/usr/bin/env bash
# The main job: build and package the FMUs into dist/.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
tools/setup.sh
cargo run --release --quiet -p evsim -- package --out dist
