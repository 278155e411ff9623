#!/usr/bin/env bash
# The main job on the bundled default data: installs what is missing, builds in release mode
# and runs `tendon-bench reproduce`, writing its tables under ./out (or the folder given).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
out="${1:-out}"
cargo run --release --quiet --bin tendon-bench -- reproduce --out "$out/reproduce"
