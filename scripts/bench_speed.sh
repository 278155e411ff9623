#!/usr/bin/env bash
# Measurement speed and memory: `measure` on a folder of 1920×1080 JPEG frames against the time to
# only read and decode the same frames with the same library (OpenCV imdecode) and the same
# parallelism (`measure --decode-only`), and peak RSS (GNU time) on a 1000-frame folder.
# The 1000 frames are 40 rendered frames (1 joint, or JOINTS joints of 3 mm fitted as one
# vertebra chain; moderate preset, JPEG 90) each written 25 times with a distinct JPEG comment
# segment, so no two files are byte-identical.
# usage: scripts/bench_speed.sh [FRAMES] [JOINTS]   (defaults 1000, 1)
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-1000}
J=${2:-1}
cargo build --release --quiet
B=target/release/tendon-bench
W=target/bench/speed
[[ $J == 1 ]] || W=target/bench/speed-j$J
mkdir -p "$W"
if [[ ! -f "$W/base/manifest.csv" ]]; then
  rm -rf "$W/base"
  if [[ $J == 1 ]]; then
    $B synth --out "$W/base" --angles-deg 4:40@20 --cases 2 --length-mm 6 --seed 11 2>/dev/null
  else
    $B synth --out "$W/base" --angles-deg 4:40@20 --cases 2 --length-mm 3 --joints "$J" \
      --seed 11 2>/dev/null
  fi
fi
rm -rf "$W/ds" "$W"/out*
python3 - "$W/base" "$W/ds" "$N" <<'PY'
import csv, os, shutil, sys
base, ds, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
os.makedirs(ds + "/frames")
for f in ("rig.toml", "camera.yml"):
    shutil.copy(base + "/" + f, ds + "/" + f)
rows = list(csv.DictReader(open(base + "/manifest.csv")))
with open(ds + "/manifest.csv", "w") as m:
    m.write("frame,tension_n,case\n")
    for i in range(n):
        r = rows[i % len(rows)]
        b = open(base + "/" + r["frame"], "rb").read()
        c = f"copy {i}".encode()
        b = b[:2] + b"\xff\xfe" + (len(c) + 2).to_bytes(2, "big") + c + b[2:]
        name = f"frames/g{i:05d}.jpg"
        open(ds + "/" + name, "wb").write(b)
        m.write(f"{name},{r['tension_n']},{r['case']}\n")
PY
sync
# Warm the page cache the same way for both runs, then time each three times, alternating
# (decode-only, measure, decode-only, …: the machine's speed drifts between minutes on a shared
# host), and keep the fastest of each.
cat "$W"/ds/frames/*.jpg > /dev/null
best() { sort -n | head -1; }
decs=(); meas=()
for i in 1 2 3; do
  decs+=("$($B measure "$W/ds" --decode-only 2>&1 | sed -n 's/.* \([0-9.]*\) ms\/frame.*/\1/p')")
  rm -rf "$W/out$i"
  if [[ $i == 1 ]]; then
    /usr/bin/time -f "%M" -o "$W/rss.txt" $B measure "$W/ds" --out "$W/out1" 2> "$W/measure1.log" || true
  else
    $B measure "$W/ds" --out "$W/out$i" 2> "$W/measure$i.log" || true
  fi
  meas+=("$(sed -n 's/^measured.* \([0-9.]*\) ms\/frame.*/\1/p' "$W/measure$i.log")")
done
dec=$(printf "%s\n" "${decs[@]}" | best)
meas=$(printf "%s\n" "${meas[@]}" | best)
echo "runs (ms/frame): decode-only ${decs[*]}; measure ${meas[*]}" >&2
rss_kb=$(tail -1 "$W/rss.txt")
python3 - "$N" "$dec" "$meas" "$rss_kb" "$W/out1/angles.csv" <<'PY'
import csv, sys
n, dec, meas, rss = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
rows = list(csv.DictReader(open(sys.argv[5])))
failed = sum(r["status"] == "failed" for r in rows)
joints = max(int(r["joint"]) for r in rows)
chain = sum(r.get("fit", "").startswith("chain") for r in rows)
print(f"frames: {n} (1920x1080 JPEG q90, {joints} joint(s), {chain} joint rows fitted on the chain), machine: {open('/proc/cpuinfo').read().count('processor')} cores")
print(f"decode only : {dec:.2f} ms/frame ({1000/dec:.1f} frames/s)")
print(f"measure     : {meas:.2f} ms/frame ({1000/meas:.1f} frames/s), {failed} failed joint rows")
print(f"ratio measure/decode: {meas/dec:.2f}  (target ≤ 1.5)")
print(f"peak RSS: {rss/1024:.0f} MB  (target ≤ 300 MB)")
PY
