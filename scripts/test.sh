#!/usr/bin/env bash
# The whole test suite: installs what is missing, checks formatting and lints, then runs every
# unit, integration and doc test.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh --test
# Gates formatting: fails on any file `cargo fmt` would change.
cargo fmt --check
# Gates lints: fails on any clippy warning in the library, binary, tests, examples or benches.
cargo clippy --all-targets --quiet -- -D warnings
cargo test --all-targets --quiet "$@"
cargo test --doc --quiet
