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
# Unit tests of the library, the integration tests (tests/it: one binary, it runs the real
# `tendon-bench`) and the benchmarks run once each in test mode. (The binary has no unit tests of
# its own: `test = false` in Cargo.toml.)
cargo test --tests --benches --quiet "$@"
cargo test --doc --quiet
