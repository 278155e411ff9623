#!/usr/bin/env python3
"""Scores a `tendon-bench measure` output against a synthetic dataset's truth.csv.

usage: score_truth.py DATASET MEASURE_OUT [LABEL]   -> one CSV line:
label,joints,length_mm,frames,joint_rows,failed,flagged,rms_deg,bias_deg,max_deg,kasa_rms_deg,kasa_bias_deg
Errors are measured − truth per joint and frame (degrees). Python standard library only.
"""
import csv, math, sys

def score(ds, out):
    truth = {(r["frame"], r["joint"]): r for r in csv.DictReader(open(ds + "/truth.csv"))}
    e, k, failed, flagged, frames = [], [], 0, 0, set()
    for r in csv.DictReader(open(out + "/angles.csv")):
        frames.add(r["frame"])
        t = truth[(r["frame"], r["joint"])]
        if r["status"] == "failed" or r["bend_deg"] == "":
            failed += 1
            continue
        if r["status"] == "warning":
            flagged += 1
        tv = float(t["bend_deg"])
        e.append(float(r["bend_deg"]) - tv)
        if r["kasa_bend_deg"]:
            k.append(float(r["kasa_bend_deg"]) - tv)
    rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")
    mean = lambda v: sum(v) / len(v) if v else float("nan")
    joints = max(int(j) for (_, j) in truth)
    length = next(iter(truth.values()))["length_mm"]
    return dict(joints=joints, length_mm=length, frames=len(frames), rows=len(e) + failed, failed=failed,
                flagged=flagged, rms=rms(e), bias=mean(e), max=max((abs(x) for x in e), default=float("nan")),
                kasa_rms=rms(k), kasa_bias=mean(k), errors=e, kasa=k)

if __name__ == "__main__":
    s = score(sys.argv[1], sys.argv[2])
    label = sys.argv[3] if len(sys.argv) > 3 else sys.argv[1]
    print(f"{label},{s['joints']},{s['length_mm']},{s['frames']},{s['rows']},{s['failed']},{s['flagged']},"
          f"{s['rms']:.4f},{s['bias']:+.4f},{s['max']:.4f},{s['kasa_rms']:.4f},{s['kasa_bias']:+.4f}")
