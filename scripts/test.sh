#!/usr/bin/env bash
# The whole test suite: installs what is missing, then runs every unit, integration and doc test.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh --test
cargo test --all-targets --quiet "$@"
cargo test --doc --quiet
