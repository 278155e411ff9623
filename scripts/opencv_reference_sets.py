#!/usr/bin/env python3
"""Reference values from OpenCV's Python bindings for tendon-bench's calibration tests.

Run with Debian's python3-opencv (OpenCV 4.6.0, the same library the opencv crate links):

    /usr/bin/python3 scripts/opencv_reference_sets.py

Writes calib/reference/opencv-reference.json (golden values; the tests read it and never call
Python) and the OpenCV-written calibration files under tests/calib_fixtures/opencv-files/.
What it records, each with the detector tendon-bench uses for that target:

- chessboards (calib/opencv-left): findChessboardCornersSB (CALIB_CB_NORMALIZE_IMAGE) refined by
  cornerSubPix with tendon-bench's automatic window (half-width h = floor(s/4 - 1/2) clamped to
  [2, 5], s the smallest distance between grid-adjacent corners; criteria 40 / 0.001), where SB
  fails the classic findChessboardCorners (ADAPTIVE_THRESH | NORMALIZE_IMAGE | FAST_CHECK) with the
  same refinement; calibrateCamera over all views, flags 0.
- ChArUco (calib/opencv-charuco-5x7, 5x7 squares, 40 / 20 mm, DICT_6X6_250): detectMarkers with
  default parameters and interpolateCornersCharuco (no camera, minMarkers 2); every view with at
  least 4 corners; calibrateCameraCharuco, flags 0, over all views and over img_00..img_03 (the
  published set).
- circle grids (calib/opencv-extra-circles 7x7 symmetric, calib/opencv-extra-acircles asymmetric
  7x13 / 5x5 / 3x9): findCirclesGrid with the default blob detector; found or not and the centres.
  The asymmetric 7x13 views acircles1..3 are also calibrated (flags 0; object points
  ((2j + i % 2) s, i s) as in OpenCV's calibration sample, s = 1).
- fisheye: cv2.fisheye.undistortPoints(P = K) of a grid of pixels for one K, D.
- files: one calibration written by cv2.FileStorage as XML, JSON, .yml.gz and base64 YAML; and
  a fisheye calibration as an OpenCV file (fisheye_model: 1) and a ROS `equidistant` file.
"""
import glob
import json
import os

import cv2 as cv
import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
CALIB = os.path.join(ROOT, "calib")
FILES = os.path.join(ROOT, "tests", "calib_fixtures", "opencv-files")


def half_window(c, cols, rows):
    g = c.reshape(rows, cols, 2).astype(np.float64)
    s = min(np.linalg.norm(g[:, 1:] - g[:, :-1], axis=2).min(),
            np.linalg.norm(g[1:, :] - g[:-1, :], axis=2).min())
    return int(min(max(np.floor(s / 4.0 - 0.5), 2), 5))


def chessboard_set(folder, cols, rows, square):
    names = sorted(glob.glob(os.path.join(folder, "*.jpg")) + glob.glob(os.path.join(folder, "*.png")))
    obj = np.zeros((cols * rows, 3), np.float32)
    obj[:, :2] = np.indices((cols, rows)).T.reshape(-1, 2) * square
    term = (cv.TERM_CRITERIA_EPS + cv.TERM_CRITERIA_COUNT, 40, 0.001)
    objs, imgs, used, size = [], [], [], None
    for fn in names:
        g = cv.imread(fn, cv.IMREAD_GRAYSCALE)
        size = g.shape[::-1]
        ok, c = cv.findChessboardCornersSB(g, (cols, rows), flags=cv.CALIB_CB_NORMALIZE_IMAGE)
        if not ok:
            ok, c = cv.findChessboardCorners(g, (cols, rows), flags=cv.CALIB_CB_ADAPTIVE_THRESH
                                             | cv.CALIB_CB_NORMALIZE_IMAGE | cv.CALIB_CB_FAST_CHECK)
        if not ok:
            continue
        h = half_window(c, cols, rows)
        cv.cornerSubPix(g, c, (h, h), (-1, -1), term)
        objs.append(obj)
        imgs.append(c)
        used.append(os.path.basename(fn))
    rms, k, d, _, _ = cv.calibrateCamera(objs, imgs, size, None, None)
    return {"views": used, "rms_px": rms, "fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2],
            "distortion": d.ravel().tolist()}


def charuco_set():
    folder = os.path.join(CALIB, "opencv-charuco-5x7")
    dictionary = cv.aruco.getPredefinedDictionary(cv.aruco.DICT_6X6_250)
    board = cv.aruco.CharucoBoard_create(5, 7, 40.0, 20.0, dictionary)
    params = cv.aruco.DetectorParameters_create()
    views = {}
    size = None
    for fn in sorted(glob.glob(os.path.join(folder, "*.jpg"))):
        g = cv.imread(fn, cv.IMREAD_GRAYSCALE)
        size = g.shape[::-1]
        corners, ids, _ = cv.aruco.detectMarkers(g, dictionary, parameters=params)
        n = 0
        if ids is not None and len(ids) > 0:
            n, cc, ci = cv.aruco.interpolateCornersCharuco(corners, ids, g, board)
        views[os.path.basename(fn)] = {
            "markers": 0 if ids is None else len(ids),
            "ids": [] if not n else ci.ravel().tolist(),
            "corners_px": [] if not n else cc.reshape(-1, 2).tolist(),
        }

    def calib(names):
        cs = [np.array(views[n]["corners_px"], np.float32).reshape(-1, 1, 2) for n in names]
        ids = [np.array(views[n]["ids"], np.int32).reshape(-1, 1) for n in names]
        rms, k, d, _, _ = cv.aruco.calibrateCameraCharuco(cs, ids, board, size, None, None)
        return {"views": names, "rms_px": rms, "fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2],
                "cy": k[1, 2], "distortion": d.ravel().tolist()}

    usable = [n for n in sorted(views) if len(views[n]["ids"]) >= 4]
    published = [n for n in usable if n.startswith("img_")]
    return {"detections": views, "all_views": calib(usable), "published_views": calib(published)}


def circles_sets():
    out = {}
    sym = os.path.join(CALIB, "opencv-extra-circles")
    for fn in sorted(glob.glob(os.path.join(sym, "*.png"))):
        g = cv.imread(fn, cv.IMREAD_GRAYSCALE)
        ok, c = cv.findCirclesGrid(g, (7, 7), flags=cv.CALIB_CB_SYMMETRIC_GRID)
        out[os.path.basename(fn)] = {"pattern": [7, 7], "symmetric": True, "found": bool(ok),
                                     "centres_px": c.reshape(-1, 2).tolist() if ok else []}
    asym = os.path.join(CALIB, "opencv-extra-acircles")
    sizes = {1: (7, 13), 2: (7, 13), 3: (7, 13), 4: (5, 5), 5: (5, 5), 6: (5, 5), 7: (3, 9), 8: (3, 9), 9: (3, 9)}
    objs, imgs = [], []
    for i, ps in sizes.items():
        fn = os.path.join(asym, "acircles%d.png" % i)
        g = cv.imread(fn, cv.IMREAD_GRAYSCALE)
        ok, c = cv.findCirclesGrid(g, ps, flags=cv.CALIB_CB_ASYMMETRIC_GRID)
        out[os.path.basename(fn)] = {"pattern": list(ps), "symmetric": False, "found": bool(ok),
                                     "centres_px": c.reshape(-1, 2).tolist() if ok else []}
        if ok and ps == (7, 13):
            obj = np.array([[(2 * j + r % 2), r, 0] for r in range(ps[1]) for j in range(ps[0])], np.float32)
            objs.append(obj)
            imgs.append(c)
    rms, k, d, _, _ = cv.calibrateCamera(objs, imgs, (640, 480), None, None)
    calib = {"views": ["acircles1.png", "acircles2.png", "acircles3.png"], "rms_px": rms, "fx": k[0, 0],
             "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2], "distortion": d.ravel().tolist()}
    return out, calib


FISHEYE_K = np.array([[420.0, 0.0, 655.0], [0.0, 421.5, 482.0], [0.0, 0.0, 1.0]])
FISHEYE_D = np.array([0.061, -0.014, 0.0052, -0.0011])


def fisheye_points():
    pts = np.array([[u, v] for v in np.linspace(10, 950, 7) for u in np.linspace(10, 1270, 9)], np.float64)
    und = cv.fisheye.undistortPoints(pts.reshape(-1, 1, 2), FISHEYE_K, FISHEYE_D, P=FISHEYE_K)
    return {"K": FISHEYE_K.tolist(), "D": FISHEYE_D.tolist(), "width": 1280, "height": 960,
            "pixels_px": pts.tolist(), "undistorted_px": und.reshape(-1, 2).tolist()}


def write_files():
    os.makedirs(FILES, exist_ok=True)
    k = np.array([[532.81, 0.0, 342.5], [0.0, 532.93, 233.89], [0.0, 0.0, 1.0]])
    d = np.array([[-0.281326, 0.029113, 0.00121234, -0.000140825, 0.154866]])
    for name, flags in (("left.xml", cv.FILE_STORAGE_WRITE), ("left.json", cv.FILE_STORAGE_WRITE),
                        ("left.yml.gz", cv.FILE_STORAGE_WRITE),
                        ("left-base64.yml", cv.FILE_STORAGE_WRITE | cv.FILE_STORAGE_BASE64)):
        fs = cv.FileStorage(os.path.join(FILES, name), flags)
        fs.write("image_width", 640)
        fs.write("image_height", 480)
        fs.write("camera_matrix", k)
        fs.write("distortion_coefficients", d)
        fs.write("avg_reprojection_error", 0.196334638034)
        fs.release()
    fs = cv.FileStorage(os.path.join(FILES, "fisheye.yml"), cv.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 960)
    fs.write("fisheye_model", 1)
    fs.write("camera_matrix", FISHEYE_K)
    fs.write("distortion_coefficients", FISHEYE_D.reshape(4, 1))
    fs.release()
    flat = lambda a: ", ".join(repr(float(x)) for x in np.ravel(a))
    p = np.hstack([FISHEYE_K, np.zeros((3, 1))])
    with open(os.path.join(FILES, "fisheye-ros.yaml"), "w") as f:
        f.write("image_width: 1280\nimage_height: 960\ncamera_name: fisheye\n"
                "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [%s]\n"
                "distortion_model: equidistant\n"
                "distortion_coefficients:\n  rows: 1\n  cols: 4\n  data: [%s]\n"
                "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
                "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [%s]\n" % (flat(FISHEYE_K), flat(FISHEYE_D), flat(p)))


def main():
    circles, acircles_calib = circles_sets()
    ref = {
        "opencv": cv.__version__,
        "opencv_left": chessboard_set(os.path.join(CALIB, "opencv-left"), 9, 6, 25.0),
        "charuco_5x7": charuco_set(),
        "circle_grids": circles,
        "acircles_7x13_calibration": acircles_calib,
        "fisheye": fisheye_points(),
    }
    write_files()
    os.makedirs(os.path.join(CALIB, "reference"), exist_ok=True)
    with open(os.path.join(CALIB, "reference", "opencv-reference.json"), "w") as f:
        json.dump(ref, f, indent=1)
        f.write("\n")
    print(json.dumps({k: v for k, v in ref["opencv_left"].items() if k != "views"}))
    print(json.dumps(ref["charuco_5x7"]["all_views"]))
    print(json.dumps(ref["charuco_5x7"]["published_views"]))
    print(json.dumps(acircles_calib))
    print({n: (v["found"], len(v["centres_px"])) for n, v in circles.items()})
    print({n: (v["markers"], len(v["ids"])) for n, v in ref["charuco_5x7"]["detections"].items()})


if __name__ == "__main__":
    main()
