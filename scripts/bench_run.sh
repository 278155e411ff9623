#!/usr/bin/env bash
# Whole-tool benchmark of the main job: `tendon-bench run` on the full default session from
# scratch (every stage runs), then again (every stage skipped). Prints the time per stage from
# run.json and the peak RSS. Usage: scripts/bench_run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh >/dev/null
cargo build --release --quiet --bin tendon-bench
out="${1:-$(mktemp -d)/bench-run}"
rm -rf "$out"
mkdir -p "$(dirname "$out")"
bin=./target/release/tendon-bench
echo "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
for pass in "first run (all stages)" "re-run (unchanged inputs)"; do
  /usr/bin/time -f "%e %M" -o "$out.time" "$bin" run --out "$out" >/dev/null 2>&1 || true
  read -r secs rss < <(tail -n 1 "$out.time")
  echo "== $pass: ${secs} s wall, peak RSS $((rss / 1024)) MB"
  python3 - "$out/run.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
for s in r["stages"]:
    how = "skipped" if s["skipped"] else f'{s["seconds_this_run"]:7.2f} s'
    print(f'  {s["stage"]:<26} {s["status"]:<8} {how}')
PY
done
