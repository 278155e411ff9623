#!/usr/bin/env bash
# `tendon-bench calibrate` on a folder of 30 board-less 1920x1080 photos must fail with a clear
# error within 30 s on this machine (2 cores). The photos are made here (Debian's python3-opencv
# and numpy): blurred noise, gradients, and rectangles, lines and discs of random grey levels --
# edges and corners for the detectors to chew on, but no chessboard.
#
#   scripts/bench_calibrate_boardless.sh [count]      (default 30)
#
# Prints the wall time and the error, and exits non-zero when the run takes longer than 30 s or
# does not end with the board-not-found error. Builds tendon-bench in release mode once.
set -euo pipefail
cd "$(dirname "$0")/.."
count="${1:-30}"
py=/usr/bin/python3
"$py" -c "import cv2, numpy" 2>/dev/null || {
  SUDO=""; [ "$(id -u)" != 0 ] && SUDO="sudo"
  $SUDO apt-get install -y -qq --no-install-recommends python3-opencv >/dev/null
}
# TENDON_BENCH_BIN=<binary> times that binary instead of building the release one (a debug
# binary is slower: its time is an upper bound).
bin="${TENDON_BENCH_BIN:-target/release/tendon-bench}"
[ -n "${TENDON_BENCH_BIN:-}" ] || cargo build --release --quiet --bin tendon-bench
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/photos"
"$py" - "$tmp/photos" "$count" <<'PY'
import sys
import cv2 as cv
import numpy as np
out, n = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(5)
for i in range(n):
    img = cv.GaussianBlur(rng.normal(128, 40, (1080, 1920)).astype(np.float32), (0, 0), 6)
    img += np.linspace(-40, 40, 1920)[None, :] * np.cos(i)
    for _ in range(60):
        x, y = int(rng.integers(0, 1900)), int(rng.integers(0, 1060))
        w, h = int(rng.integers(20, 300)), int(rng.integers(20, 300))
        g = float(rng.integers(0, 255))
        k = rng.integers(0, 3)
        if k == 0:
            cv.rectangle(img, (x, y), (x + w, y + h), g, -1)
        elif k == 1:
            cv.line(img, (x, y), (x + w, y + h), g, int(rng.integers(1, 8)))
        else:
            cv.circle(img, (x, y), w // 3, g, -1)
    img = cv.GaussianBlur(np.clip(img, 0, 255).astype(np.uint8), (0, 0), 1.0)
    cv.imwrite("%s/photo%02d.jpg" % (out, i), img, [cv.IMWRITE_JPEG_QUALITY, 90])
PY
t0=$(date +%s.%N)
set +e
"$bin" calibrate "$tmp/photos" --board 9x6 --square-mm 25 --out "$tmp/cam.yml" >/dev/null 2>"$tmp/err"
code=$?
set -e
t1=$(date +%s.%N)
secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')
echo "calibrate on $count board-less 1920x1080 photos: exit $code after $secs s ($(nproc) cores, load $(cut -d' ' -f1 /proc/loadavg))"
tail -n 2 "$tmp/err"
ok=1
[ "$code" = 1 ] || ok=0
grep -q "was not found in any of the" "$tmp/err" || ok=0
awk -v s="$secs" 'BEGIN { exit !(s <= 30) }' || ok=0
if [ "$ok" = 1 ]; then echo "ok: clear error within 30 s"; else echo "FAILED: expected exit 1 with the board-not-found error within 30 s"; exit 1; fi
