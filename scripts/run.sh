#!/usr/bin/env bash
# The main job on the bundled default data: installs what is missing, builds in release mode and
# runs `tendon-bench run` on the default session (rendered by synth on the fly, deterministic):
# calibrate → measure every dataset → fit-modulus → validate → reproduce, then report.html and
# report.md in ./out (or the folder given). A re-run skips every unchanged stage.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
out="${1:-out}"
cargo build --release --quiet --bin tendon-bench
exec ./target/release/tendon-bench run --out "$out"
