#!/usr/bin/env bash
# Spread of the bend-angle error over rendering seeds: the single-joint 3 mm module at 18 px/mm
# (the acceptance's hardest realism case) rendered with each of SEEDS (camera tilt direction,
# sensor noise, paint) under each of PRESETS, 7 angles × 2 cases, measured and scored against
# truth.csv like scripts/bench_accuracy.sh. One seed per dataset, as in the accuracy table, shows
# one draw of this spread.
# Writes target/bench/seeds/table.csv (columns of scripts/score_truth.py).
# usage: scripts/bench_seeds.sh [PRESETS] [SEEDS]   (defaults "sensor painted", "201 202 203 204 205 206")
set -euo pipefail
cd "$(dirname "$0")/.."
PRESETS=${1:-"sensor painted"}
SEEDS=${2:-"201 202 203 204 205 206"}
cargo build --release --quiet
B=target/release/tendon-bench
W=target/bench/seeds
mkdir -p "$W"
echo "label,joints,length_mm,px_per_mm,frames,joint_rows,failed,flagged,rms_deg,bias_deg,max_deg,kasa_rms_deg,kasa_bias_deg,rms_all_deg,max_all_deg,median_sigma_deg,unc_only,rms_ok_unc_deg,ok_rows,over_3sigma,gap_rows,gap_found" > "$W/table.csv"
for p in $PRESETS; do
  for s in $SEEDS; do
    ds="$W/$p-j1-L3-seed$s"
    rm -rf "$ds" "$ds-measure"
    $B synth --out "$ds" --preset "$p" --joints 1 --length-mm 3 --angles-deg 2.86,8,14,20,26,32,40 \
      --cases 2 --px-per-mm 18 --seed "$s" 2>/dev/null
    code=0
    $B measure "$ds" --out "$ds-measure" 2> "$ds-measure.log" || code=$?
    [[ $code == 0 || $code == 3 ]] || { echo "measure failed on $ds (exit $code)"; cat "$ds-measure.log"; exit 1; }
    python3 scripts/score_truth.py "$ds" "$ds-measure" "$p-j1-L3-seed$s" | tee -a "$W/table.csv"
  done
done
