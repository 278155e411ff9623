#!/usr/bin/env bash
# Issue 7 accuracy table: bend-angle error of `measure` (geometric fit, and the dissertation's
# Kåsa fit beside it) on synthetic bench datasets rendered by `synth`:
#   moderate: 1920×1080, 20 px/mm at the centre (18–25 over the tilted field is not reached:
#             the camera is tilted 6°, so ≈ 19.4–20.6), noise σ 2 levels, blur 0.5 px,
#             mild gradient and cast, JPEG 90 (libjpeg 4:2:0); 1/2/3 joints × L = 3/6/9/12 mm,
#             angles 2…40° (joint ratios 1 / 0.85 / 0.7 base → tip), two loading cases.
#   hard:     low light, strong cast, defocus blur 1.2–2 px, JPEG 35–55, rig rotated 30–60°.
# Writes target/bench/accuracy/{table.csv,table.md}. Takes ≈ 30–60 min on 2 cores (rendering).
# usage: scripts/bench_accuracy.sh [--quick]   (--quick: 3 angles, one case)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
B=target/release/tendon-bench
W=target/bench/accuracy
mkdir -p "$W"
ANGLES="2.86,8,14,20,26,32,40"
CASES=2
if [[ "${1:-}" == "--quick" ]]; then ANGLES="2.86,20,40"; CASES=1; fi
echo "label,joints,length_mm,frames,joint_rows,failed,flagged,rms_deg,bias_deg,max_deg,kasa_rms_deg,kasa_bias_deg" > "$W/table.csv"
seed=100
run_one() { # label preset joints length extra...
  local label=$1 preset=$2 joints=$3 len=$4; shift 4
  local ds="$W/$label" out="$W/$label-measure"
  rm -rf "$ds" "$out"
  local ratio="1"; [[ $joints == 2 ]] && ratio="1,0.85"; [[ $joints == 3 ]] && ratio="1,0.85,0.7"
  seed=$((seed + 1))
  $B synth --out "$ds" --preset "$preset" --joints "$joints" --length-mm "$len" --angles-deg "$ANGLES" \
     --joint-ratio "$ratio" --cases "$CASES" --seed "$seed" "$@" 2>/dev/null
  local code=0
  $B measure "$ds" --out "$out" 2> "$out.log" || code=$?
  python3 scripts/score_truth.py "$ds" "$out" "$label" | tee -a "$W/table.csv"
  [[ $code == 0 || $code == 3 ]] || { echo "measure failed on $label (exit $code)"; cat "$out.log"; exit 1; }
}
for j in 1 2 3; do
  for L in 3 6 9 12; do
    run_one "moderate-j${j}-L${L}" moderate "$j" "$L"
  done
done
run_one "hard-j1-L6" hard 1 6
run_one "hard-j2-L6" hard 2 6
run_one "hard-j3-L3" hard 3 3
run_one "hard-j1-L12" hard 1 12
python3 - "$W" <<'PY'
import csv, math, sys
w = sys.argv[1]
rows = list(csv.DictReader(open(w + "/table.csv")))
sys.path.insert(0, "scripts")
from score_truth import score
out = ["| dataset | joints | L (mm) | frames | failed | flagged | RMS (°) | bias (°) | max (°) | Kåsa RMS (°) | Kåsa bias (°) |",
       "|---|---|---|---|---|---|---|---|---|---|---|"]
for r in rows:
    out.append(f"| {r['label']} | {r['joints']} | {r['length_mm']} | {r['frames']} | {r['failed']} | {r['flagged']} | "
               f"{float(r['rms_deg']):.3f} | {float(r['bias_deg']):+.3f} | {float(r['max_deg']):.3f} | "
               f"{float(r['kasa_rms_deg']):.3f} | {float(r['kasa_bias_deg']):+.3f} |")
for group in ("moderate", "hard"):
    e, k = [], []
    for r in rows:
        if r["label"].startswith(group):
            s = score(w + "/" + r["label"], w + "/" + r["label"] + "-measure")
            e += s["errors"]; k += s["kasa"]
    if e:
        rms = math.sqrt(sum(x * x for x in e) / len(e)); bias = sum(e) / len(e)
        krms = math.sqrt(sum(x * x for x in k) / len(k)); kbias = sum(k) / len(k)
        out.append(f"| **all {group}** | | | | | | **{rms:.3f}** | **{bias:+.3f}** | {max(abs(x) for x in e):.3f} | {krms:.3f} | {kbias:+.3f} |")
open(w + "/table.md", "w").write("\n".join(out) + "\n")
print("\n".join(out))
PY
