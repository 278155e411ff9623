#!/usr/bin/env bash
# Mutation fuzzing of every user-file parser at benchmark scale: CASES mutants per parser
# (default 10000) in a release build — no panic, no abort, no hang (2 s per case), every error
# naming its file. The test suite runs the same harness with 500 cases per parser.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cases="${1:-10000}"
start=$(date +%s.%N)
TENDON_FUZZ_CASES="$cases" cargo test --release --quiet --test it fuzz_parsers:: -- --test-threads 2
end=$(date +%s.%N)
echo "fuzz_parsers: $cases cases per parser, $(echo "$end - $start" | bc) s (including the build)"
