#!/usr/bin/env bash
# Whole-tool kinematics timings (release build): the 600-point wall grid, the five Table 3.4
# IK solves, pose-error and design-opt, each run through the real binary. Prints a table of wall
# times; the criterion micro-benchmarks are `cargo bench --bench speed -- 'fk_|ik_|jacobian|grid'`.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo build --release --quiet --bin tendon-bench
bin=target/release/tendon-bench
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
printf '%-40s %10s\n' "command" "seconds"
run() {
  local name="$1"; shift
  local t0 t1
  t0=$(date +%s%N)
  "$bin" "$@" >"$out/stdout" 2>"$out/stderr" || { echo "$name failed:"; cat "$out/stderr"; exit 1; }
  t1=$(date +%s%N)
  awk -v n="$name" -v d="$((t1 - t0))" 'BEGIN { printf "%-40s %10.3f\n", n, d / 1e9 }' 
}
run "kinematics grid (25 x 24 = 600 points)" kinematics grid --out "$out/grid" --force --format csv
run "kinematics ik (motions A-E)" kinematics ik --format csv
run "kinematics fk (motions A-E)" kinematics fk --format csv
run "pose-error (Table 3.2)" pose-error --format csv
run "design-opt (Table 2.8)" design-opt --format csv
echo "cores: $(nproc)"
