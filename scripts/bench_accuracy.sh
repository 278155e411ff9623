#!/usr/bin/env bash
# Measurement accuracy table: bend-angle error of `measure` (geometric fit, and the dissertation's
# Kåsa fit on the same rows beside it) on synthetic bench datasets rendered by `synth`
# (1920×1080, supersampling 16, f = 2304 px, k1 = −0.08, camera tilted 6°):
#   moderate: noise σ 2 levels, blur 0.5 px, mild gradient and cast, JPEG 90 (libjpeg 4:2:0);
#             1/2/3 joints × L = 3/6/9/12 mm at 20 px/mm on the pattern plane, plus the two ends
#             of the acceptance range, 18 and 25 px/mm (1- and 3-joint 3 mm modules); angles 2…40° (joint
#             ratios 1 / 0.85 / 0.7 base → tip), two loading cases → 14 frames per dataset.
#   hard:     low light, strong cast, defocus blur 1.2–2 px, noise σ 3, JPEG 35–55, rig rotated
#             30–60°; at 20 px/mm, and 6 mm at 18 px/mm, 3 mm × 3 joints at 25 px/mm.
#   realism:  the physically modelled presets sensor, glossy, painted and real (phone camera:
#             Bayer + demosaicing, shot/read noise, vignetting, lateral colour, tilted focus,
#             sharpening; glossy tube with a clipped highlight; hand-painted markers with gaps)
#             at 18 px/mm: 1 joint × 3 and 6 mm, 3 joints × 3 mm, 2 joints × 6 mm rotated 35°.
#             Their table adds the share of ok rows off by more than 3σ (bend_sigma_deg).
# The marker plane lies 2 mm above the pattern, so its scale is ≈ 1.7 % above the nominal.
# Writes target/bench/accuracy/{table.csv,table.md}. Rendering dominates: ≈ 5 s CPU per frame.
# usage: scripts/bench_accuracy.sh [--quick] [--reuse] [--only PREFIX]
#   --quick: 3 angles, one case.  --reuse: keep datasets already rendered under
#   target/bench/accuracy (same names, same seeds); delete the folder after renderer changes.
#   --only PREFIX: only the datasets whose label starts with PREFIX (e.g. realism, hard).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
B=target/release/tendon-bench
W=target/bench/accuracy
mkdir -p "$W"
ANGLES="2.86,8,14,20,26,32,40"
CASES=2
REUSE=0
ONLY=""
while [[ $# -gt 0 ]]; do
  case $1 in
    --quick) ANGLES="2.86,20,40"; CASES=1 ;;
    --reuse) REUSE=1 ;;
    --only) ONLY=$2; shift ;;
    *) echo "unknown option $1"; exit 2 ;;
  esac
  shift
done
echo "label,joints,length_mm,px_per_mm,frames,joint_rows,failed,flagged,rms_deg,bias_deg,max_deg,kasa_rms_deg,kasa_bias_deg,rms_all_deg,max_all_deg,median_sigma_deg,unc_only,rms_ok_unc_deg,ok_rows,over_3sigma,gap_rows,gap_found" > "$W/table.csv"
: > "$W/render_times.txt"
seed=100
run_one() { # label preset joints length extra...
  local label=$1 preset=$2 joints=$3 len=$4; shift 4
  local ds="$W/$label" out="$W/$label-measure"
  local ratio="1"; [[ $joints == 2 ]] && ratio="1,0.85"; [[ $joints == 3 ]] && ratio="1,0.85,0.7"
  seed=$((seed + 1))
  [[ -n $ONLY && $label != "$ONLY"* ]] && return 0
  if [[ $REUSE == 1 && -f "$ds/truth.csv" ]]; then
    echo "$label: reusing the rendered dataset" >&2
  else
    rm -rf "$ds"
    local t0=$(date +%s.%N)
    $B synth --out "$ds" --preset "$preset" --joints "$joints" --length-mm "$len" --angles-deg "$ANGLES" \
       --joint-ratio "$ratio" --cases "$CASES" --seed "$seed" "$@" 2>/dev/null
    local t1=$(date +%s.%N)
    echo "$label $(ls "$ds/frames" | wc -l) frames $(echo "$t1 - $t0" | bc) s" >> "$W/render_times.txt"
  fi
  rm -rf "$out"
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
# The ends of the acceptance's 18–25 px/mm.
for s in 18 25; do
  run_one "moderate-j1-L3-s$s" moderate 1 3 --px-per-mm $s
  run_one "moderate-j3-L3-s$s" moderate 3 3 --px-per-mm $s
done
run_one "hard-j1-L6-s18" hard 1 6 --px-per-mm 18
run_one "hard-j3-L3-s25" hard 3 3 --px-per-mm 25
# The realism presets at the acceptance's 18 px/mm.
for p in sensor glossy painted real; do
  run_one "realism-$p-j1-L3" "$p" 1 3 --px-per-mm 18
  run_one "realism-$p-j1-L6" "$p" 1 6 --px-per-mm 18
  run_one "realism-$p-j3-L3" "$p" 3 3 --px-per-mm 18
  run_one "realism-$p-j2-L6" "$p" 2 6 --px-per-mm 18 --rotation-deg 35
done
python3 - "$W" <<'PY'
import csv, math, sys
w = sys.argv[1]
rows = list(csv.DictReader(open(w + "/table.csv")))
sys.path.insert(0, "scripts")
from score_truth import score
f = lambda r, k, fmt=".3f": format(float(r[k]), fmt)
out = []
for group in ("moderate", "hard", "realism"):
    out += [f"### {group}", "",
            "| dataset | joints | L (mm) | px/mm | frames | failed | flagged | RMS ok (°) | bias (°) | max (°) | Kåsa RMS (°) | Kåsa bias (°) | median σ̂ (°) | RMS ok + uncertain-only (°) | ok rows > 3σ̂ | gaps found |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    e, k, u, n3, nok = [], [], [], 0, 0
    for r in rows:
        if not r["label"].startswith(group):
            continue
        out.append(f"| {r['label']} | {r['joints']} | {r['length_mm']} | {r['px_per_mm']} | {r['frames']} | {r['failed']} | "
                   f"{r['flagged']} ({r['unc_only']} uncertain only) | {f(r,'rms_deg')} | {f(r,'bias_deg','+.3f')} | {f(r,'max_deg')} | "
                   f"{f(r,'kasa_rms_deg')} | {f(r,'kasa_bias_deg','+.3f')} | {f(r,'median_sigma_deg')} | {f(r,'rms_ok_unc_deg')} | "
                   f"{r['over_3sigma']} of {r['ok_rows']} | {r['gap_found']} of {r['gap_rows']} |")
        s = score(w + "/" + r["label"], w + "/" + r["label"] + "-measure")
        e += s["errors"]; k += s["kasa"]; u += s["ok_unc"]; n3 += s["over3"]; nok += s["ok_rows"]
    rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")
    if e:
        out.append(f"| **all {group} ({len(e)} ok joint rows)** | | | | | | | **{rms(e):.3f}** | **{sum(e)/len(e):+.3f}** | "
                   f"{max(abs(x) for x in e):.3f} | {rms(k):.3f} | {sum(k)/len(k):+.3f} | | {rms(u):.3f} | "
                   f"{n3} of {nok} ({100 * n3 / max(nok, 1):.1f} %) | |")
    out.append("")
open(w + "/table.md", "w").write("\n".join(out) + "\n")
print("\n".join(out))
PY
