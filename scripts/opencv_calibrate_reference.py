#!/usr/bin/env python3
"""OpenCV's own calibration recipe in its Python bindings: the reference for tendon-bench calibrate.

Recipe "opencv-test" is modules/calib3d/misc/python/test/test_calibration.py: every view read as
grey (imread flag 0), findChessboardCorners with default flags, cornerSubPix window (5, 5),
zero zone (-1, -1), criteria EPS + COUNT 30 / 0.1, calibration flags 0. The test calls
calibrateCamera; this script calls calibrateCameraExtended, which runs the same optimisation
(same result) and also returns the parameter standard deviations and per-view errors that
tendon-bench reports, so both sides do the same work.
Recipe "sb" is findChessboardCornersSB (NORMALIZE_IMAGE) + cornerSubPix (5, 5), 40 / 0.001,
calibrateCameraExtended flags 0 -- the work tendon-bench's default recipe does per view.

Prints one line of JSON: the result, the time spent after the imports (seconds), and its two
stages: reading + detection + cornerSubPix, and the calibration.
Usage: opencv_calibrate_reference.py <images-dir> <cols>x<rows> <square> [opencv-test|sb]
"""
import glob
import json
import os
import sys
import time

import cv2 as cv
import numpy as np


def main():
    folder, board, square = sys.argv[1], sys.argv[2], float(sys.argv[3])
    recipe = sys.argv[4] if len(sys.argv) > 4 else "opencv-test"
    cols, rows = (int(v) for v in board.lower().split("x"))
    t0 = time.perf_counter()
    pattern = (cols, rows)
    obj = np.zeros((cols * rows, 3), np.float32)
    obj[:, :2] = np.indices(pattern).T.reshape(-1, 2)
    obj *= square
    names = sorted(f for f in glob.glob(os.path.join(folder, "*"))
                   if f.lower().endswith((".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff")))
    obj_points, img_points, used = [], [], []
    h = w = 0
    for fn in names:
        img = cv.imread(fn, 0)
        if img is None:
            continue
        h, w = img.shape[:2]
        if recipe == "sb":
            found, corners = cv.findChessboardCornersSB(img, pattern, flags=cv.CALIB_CB_NORMALIZE_IMAGE)
            term = (cv.TERM_CRITERIA_EPS + cv.TERM_CRITERIA_COUNT, 40, 0.001)
        else:
            found, corners = cv.findChessboardCorners(img, pattern)
            term = (cv.TERM_CRITERIA_EPS + cv.TERM_CRITERIA_COUNT, 30, 0.1)
        if not found:
            continue
        cv.cornerSubPix(img, corners, (5, 5), (-1, -1), term)
        img_points.append(corners.reshape(-1, 2))
        obj_points.append(obj)
        used.append(os.path.basename(fn))
    t1 = time.perf_counter()
    rms, k, d, _r, _t, _si, _se, _pv = cv.calibrateCameraExtended(obj_points, img_points, (w, h), None, None)
    t2 = time.perf_counter()
    elapsed = t2 - t0
    print(json.dumps({
        "opencv": cv.__version__, "recipe": recipe, "views": len(used), "rms_px": rms,
        "fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2],
        "distortion": d.ravel().tolist(), "seconds_after_import": elapsed,
        "seconds_detect": t1 - t0, "seconds_calibrate": t2 - t1,
    }))


if __name__ == "__main__":
    main()
