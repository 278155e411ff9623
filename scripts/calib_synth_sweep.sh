#!/usr/bin/env bash
# Synthetic-truth sweep of `tendon-bench calibrate`: 16 designed views rendered through a known
# camera (tests/it/calibrate_synthetic.rs documents the set-up) for pose seeds 1–10, calibrated
# with the default recipe (SB + cornerSubPix) and with --refine saddle; prints fx, fy, cx, cy,
# the reprojection RMS and the projection difference to the truth (RMS and max over the image)
# per seed, and fails if any result misses the calibration targets (fx, fy 0.5 %, cx, cy 2 px,
# projection 0.1 px RMS). The test suite runs seeds 1–3 of the same set-up.
#
#   scripts/calib_synth_sweep.sh            (dev profile, about 2 minutes on 2 idle cores)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --test it calibrate_synthetic::synthetic_sweep_over_ten_seeds -- --ignored --nocapture 2>&1 \
  | grep -E '^(seed|cornersubpix|saddle|test result|thread|---- )|panicked'
