#!/usr/bin/env bash
# Whole-tool speed of `tendon-bench calibrate` against the same recipe in OpenCV's Python
# bindings (scripts/opencv_calibrate_reference.py), both timed in this one run on the 13-view
# sample calib/opencv-left (9x6, 25 mm). Prints a table of medians and the ratio.
#
#   scripts/bench_calibrate.sh [repetitions]      (default 7)
#
# Installs Debian's python3-opencv (the same OpenCV 4.6 the crate links) when cv2 is missing,
# falling back to pip's opencv-python-headless. Builds tendon-bench in release mode once.
set -euo pipefail
cd "$(dirname "$0")/.."
reps="${1:-7}"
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
# time_cmd <label> <cmd...>: runs reps times, prints wall seconds per run to $tmp/<label>
time_cmd() {
  local label="$1"; shift
  : > "$tmp/$label"
  "$@" >/dev/null 2>&1 || { echo "bench: $label failed: $*" >&2; "$@"; exit 1; }   # warm-up
  for _ in $(seq "$reps"); do
    local t0 t1
    t0=$(now); "$@" >/dev/null 2>&1; t1=$(now)
    awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.6f\n", b - a }' >> "$tmp/$label"
  done
}
median() { sort -g "$1" | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }

test_recipe=(--detector classic --subpix-window 5 --subpix-eps-px 0.1 --subpix-max-iter 30 --no-reject)
time_cmd py_test   "$py" scripts/opencv_calibrate_reference.py "$data" 9x6 25 opencv-test
time_cmd tb_same   "$bin" calibrate "$data" --board 9x6 --square-mm 25 --out "$tmp/a.yml" --force "${test_recipe[@]}" --no-holdout
time_cmd tb_full   "$bin" calibrate "$data" --board 9x6 --square-mm 25 --out "$tmp/b.yml" --force "${test_recipe[@]}"
time_cmd py_sb     "$py" scripts/opencv_calibrate_reference.py "$data" 9x6 25 sb
time_cmd tb_sb     "$bin" calibrate "$data" --board 9x6 --square-mm 25 --out "$tmp/c.yml" --force --subpix-window 5 --no-reject --no-holdout
time_cmd tb_default "$bin" calibrate "$data" --board 9x6 --square-mm 25 --out "$tmp/d.yml" --force

m() { median "$tmp/$1"; }
ratio() { awk -v a="$(m "$1")" -v b="$(m "$2")" 'BEGIN { printf "%.3f", a / b }'; }
echo
echo "calibrate, 13 views of $data, $reps runs each (median wall time of the whole process), $(nproc) cores"
echo "OpenCV $("$py" -c 'import cv2; print(cv2.__version__)') via $py; tendon-bench release build"
printf '%-62s %9s %7s\n' "run" "seconds" "ratio"
printf '%-62s %9.3f %7s\n' "python: OpenCV test recipe (classic + cornerSubPix 5, flags 0)" "$(m py_test)" "1"
printf '%-62s %9.3f %7s\n' "tendon-bench: same recipe, no hold-out" "$(m tb_same)" "$(ratio tb_same py_test)"
printf '%-62s %9.3f %7s\n' "tendon-bench: same recipe + hold-out check (2 more calibrations)" "$(m tb_full)" "$(ratio tb_full py_test)"
printf '%-62s %9.3f %7s\n' "python: SB + cornerSubPix 5 (40 / 0.001), calibrateCameraExtended" "$(m py_sb)" "1"
printf '%-62s %9.3f %7s\n' "tendon-bench: same SB recipe, no rejection, no hold-out" "$(m tb_sb)" "$(ratio tb_sb py_sb)"
printf '%-62s %9.3f %7s\n' "tendon-bench: default recipe (SB, auto window, rejection, hold-out)" "$(m tb_default)" "$(ratio tb_default py_sb)"
echo
# Python's in-process time (after `import cv2`, which alone takes a large share of its wall
# time): the work OpenCV does, without the interpreter's start-up.
: > "$tmp/py_work"
for _ in $(seq "$reps"); do
  "$py" scripts/opencv_calibrate_reference.py "$data" 9x6 25 opencv-test \
    | "$py" -c 'import json,sys; print(json.load(sys.stdin)["seconds_after_import"])' >> "$tmp/py_work"
done
printf '%-62s %9.3f %7s\n' "python: test recipe, in-process time after import" "$(m py_work)" "1"
printf '%-62s %9.3f %7s\n' "tendon-bench: same recipe, no hold-out (whole process)" "$(m tb_same)" "$(ratio tb_same py_work)"
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg) (timings are only comparable on an otherwise idle machine)"
echo "ratios are tendon-bench / python; the acceptance bound is 1.2 for the same recipe."
