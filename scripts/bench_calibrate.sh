#!/usr/bin/env bash
# Speed of `tendon-bench calibrate` against the same recipe in OpenCV's Python bindings
# (scripts/opencv_calibrate_reference.py), both timed in this one run on the 13-view sample
# calib/opencv-left (9x6, 25 mm). Prints a table of medians and the ratios.
#
#   scripts/bench_calibrate.sh [repetitions]      (default 9)
#
# Like for like (the acceptance ratio, bound 1.2): the recipe's own work measured inside each
# process -- listing and reading the files, findChessboardCorners, cornerSubPix 11x11 (30 / 0.1)
# and calibrateCameraExtended (flags 0) -- from tendon-bench's `--timings` ("recipe total") and
# the Python script's time after `import cv2`. tendon-bench detects the views in parallel
# (rayon, one task per view); it is also timed with one thread (RAYON_NUM_THREADS=1), where both
# sides make exactly the same OpenCV calls one after another. The extra work of tendon-bench's
# default recipe (outlier rejection, the hold-out check's two half-calibrations, report, charts
# and files) is timed separately, and so are both whole processes (start-up: loading OpenCV's
# shared libraries for tendon-bench, interpreter + `import cv2` for Python).
#
# Runs alternate between the two sides so that load from other jobs hits both alike; still, the
# numbers are only meaningful on an otherwise idle machine (the load average is printed).
# Installs Debian's python3-opencv (the same OpenCV 4.6 the crate links) when cv2 is missing,
# falling back to pip's opencv-python-headless. Builds tendon-bench in release mode once.
# Needs GNU time (/usr/bin/time) for the CPU times.
set -euo pipefail
cd "$(dirname "$0")/.."
reps="${1:-9}"
data=calib/opencv-left

py=""
for p in /usr/bin/python3 python3; do
  if command -v "$p" >/dev/null 2>&1 && "$p" -c "import cv2" 2>/dev/null; then py="$p"; break; fi
done
if [ -z "$py" ]; then
  echo "bench: installing python3-opencv (Debian)" >&2
  SUDO=""; [ "$(id -u)" != 0 ] && SUDO="sudo"
  if $SUDO apt-get install -y -qq --no-install-recommends python3-opencv >/dev/null 2>&1 || \
     { $SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends python3-opencv >/dev/null; }; then
    py=/usr/bin/python3
  else
    echo "bench: apt failed, trying pip opencv-python-headless" >&2
    python3 -m pip install --quiet opencv-python-headless numpy
    py=python3
  fi
fi
"$py" -c "import cv2" || { echo "bench: no cv2 for $py" >&2; exit 1; }

cargo build --release --quiet --bin tendon-bench
bin=target/release/tendon-bench
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

now() { date +%s.%N; }
# record <file> <value>
record() { echo "$2" >> "$tmp/$1"; }
median() { sort -g "$tmp/$1" | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
# field <stderr file> <label>: the number after "<label> " in tendon-bench's timings line
field() { grep '^timings' "$1" | sed -E "s/.*$2 ([0-9.]+).*/\1/"; }

test_recipe=(--detector classic --subpix-window 5 --subpix-eps-px 0.1 --subpix-max-iter 30 --no-reject --no-holdout)
tb() { # tb <label> [env...] -- args: whole-process wall time + the in-process stage times
  local label="$1"; shift
  /usr/bin/time -o "$tmp/time" -f "%e %U %S" env "$@" >/dev/null 2>"$tmp/err"
  record "${label}_whole" "$(awk '{ print $1 }' "$tmp/time")"
  record "${label}_cpu" "$(awk '{ printf "%.3f", $2 + $3 }' "$tmp/time")"
  record "${label}_recipe" "$(field "$tmp/err" "recipe total")"
  record "${label}_detect" "$(field "$tmp/err" "read\\+detect\\+refine")"
  record "${label}_calib" "$(field "$tmp/err" "calibrate")"
  record "${label}_reject" "$(field "$tmp/err" "rejection")"
  record "${label}_holdout" "$(field "$tmp/err" "hold-out")"
  record "${label}_report" "$(field "$tmp/err" "report\\+files")"
}
pyrun() {
  local t0 t1
  /usr/bin/time -o "$tmp/time" -f "%e %U %S" "$py" scripts/opencv_calibrate_reference.py "$data" 9x6 25 opencv-test > "$tmp/py.json"
  record py_whole "$(awk '{ print $1 }' "$tmp/time")"
  record py_cpu "$(awk '{ printf "%.3f", $2 + $3 }' "$tmp/time")"
  "$py" - "$tmp" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1] + "/py.json"))
for k, f in (("seconds_after_import", "py_recipe"), ("seconds_detect", "py_detect"), ("seconds_calibrate", "py_calib")):
    open(sys.argv[1] + "/" + f, "a").write("%.6f\n" % d[k])
EOF
  t0=$(now); "$py" scripts/opencv_calibrate_reference.py "$data" 9x6 25 sb > "$tmp/py.json"; t1=$(now)
  record pysb_whole "$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.6f", b - a }')"
  "$py" - "$tmp" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1] + "/py.json"))
for k, f in (("seconds_after_import", "pysb_recipe"), ("seconds_detect", "pysb_detect"), ("seconds_calibrate", "pysb_calib")):
    open(sys.argv[1] + "/" + f, "a").write("%.6f\n" % d[k])
EOF
  t0=$(now); "$py" -c "import cv2, numpy"; t1=$(now)
  record py_import "$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.6f", b - a }')"
}
start() { local t0 t1; t0=$(now); "$bin" --version >/dev/null; t1=$(now); record tb_start "$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.6f", b - a }')"; }

same=("$bin" calibrate "$data" --board 9x6 --square-mm 25 --out "$tmp/a.yml" --force --timings "${test_recipe[@]}")
sb=("$bin" calibrate "$data" --board 9x6 --square-mm 25 --out "$tmp/s.yml" --force --timings --detector sb --subpix-window 5 --no-reject --no-holdout)
default=("$bin" calibrate "$data" --board 9x6 --square-mm 25 --out "$tmp/d.yml" --force --timings)
# warm-up (page cache, and a check that both sides run)
"${same[@]}" >/dev/null 2>&1 || { echo "bench: tendon-bench failed" >&2; "${same[@]}"; exit 1; }
"$py" scripts/opencv_calibrate_reference.py "$data" 9x6 25 opencv-test >/dev/null
for _ in $(seq "$reps"); do
  pyrun
  tb same "${same[@]}"
  tb one RAYON_NUM_THREADS=1 "${same[@]}"
  tb def "${default[@]}"
  tb sb "${sb[@]}"
  start
done

m() { median "$1"; }
ratio() { awk -v a="$(m "$1")" -v b="$(m "$2")" 'BEGIN { printf "%.3f", a / b }'; }
row() { printf '%-66s %9.4f %7s\n' "$1" "$(m "$2")" "${3:-}"; }
echo
echo "calibrate, 13 views of $data, $reps runs each (medians, wall seconds), $(nproc) cores"
echo "OpenCV $("$py" -c 'import cv2; print(cv2.__version__)') via $py; tendon-bench release build"
printf '%-66s %9s %7s\n' "same recipe (classic + cornerSubPix 11x11, calibrateCameraExtended)" "seconds" "ratio"
echo "-- in-process work of the recipe (the acceptance ratio, bound 1.2) --"
row "python: after import cv2" py_recipe 1
row "tendon-bench: recipe total (parallel detection)" same_recipe "$(ratio same_recipe py_recipe)"
row "tendon-bench: recipe total, RAYON_NUM_THREADS=1" one_recipe "$(ratio one_recipe py_recipe)"
echo "-- stages --"
row "python: read + detect + cornerSubPix" py_detect 1
row "tendon-bench: read + detect + cornerSubPix (parallel)" same_detect "$(ratio same_detect py_detect)"
row "tendon-bench: read + detect + cornerSubPix (1 thread)" one_detect "$(ratio one_detect py_detect)"
row "python: calibrateCameraExtended" py_calib 1
row "tendon-bench: calibrateCameraExtended" same_calib "$(ratio same_calib py_calib)"
echo "-- whole processes --"
row "python: interpreter + import cv2, numpy only" py_import
row "tendon-bench: start-up only (--version)" tb_start
row "python: whole script" py_whole 1
row "tendon-bench: whole process, same recipe" same_whole "$(ratio same_whole py_whole)"
row "python: whole script, CPU time (user + sys)" py_cpu 1
row "tendon-bench: whole process, same recipe, CPU time" same_cpu "$(ratio same_cpu py_cpu)"
row "tendon-bench: same, RAYON_NUM_THREADS=1, CPU time" one_cpu "$(ratio one_cpu py_cpu)"
echo "-- SB recipe: findChessboardCornersSB + cornerSubPix 11x11 (40 / 0.001), calibrateCameraExtended --"
row "python: after import cv2" pysb_recipe 1
row "tendon-bench: recipe total (parallel detection)" sb_recipe "$(ratio sb_recipe pysb_recipe)"
row "python: read + detect + cornerSubPix" pysb_detect 1
row "tendon-bench: read + detect + cornerSubPix (parallel)" sb_detect "$(ratio sb_detect pysb_detect)"
row "python: whole script" pysb_whole 1
row "tendon-bench: whole process" sb_whole "$(ratio sb_whole pysb_whole)"
echo "-- tendon-bench's default recipe (SB + auto window, rejection, hold-out, report) --"
row "read + detect (SB) + cornerSubPix" def_detect
row "calibrateCameraExtended" def_calib
row "outlier rejection (recalibrations)" def_reject
row "hold-out check (two half-calibrations + comparison)" def_holdout
row "report, charts, files" def_report
row "whole process (ratio against the python SB script)" def_whole "$(ratio def_whole pysb_whole)"
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg) (timings are only comparable on an otherwise idle machine)"
echo "ratios are tendon-bench / python; the acceptance bound is 1.2 for the same recipe's in-process work."
