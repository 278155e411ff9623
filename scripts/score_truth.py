#!/usr/bin/env python3
"""Scores a `tendon-bench measure` output against a synthetic dataset's truth.csv.

usage: score_truth.py DATASET MEASURE_OUT [LABEL]   -> one CSV line:
label,joints,length_mm,px_per_mm,frames,joint_rows,failed,flagged,rms_deg,bias_deg,max_deg,
kasa_rms_deg,kasa_bias_deg,rms_all_deg,max_all_deg,median_sigma_deg,unc_only,rms_ok_unc_deg,
ok_rows,over_3sigma,gap_rows,gap_found
Errors are measured − truth per joint and frame (degrees). rms/bias/max and the Kåsa columns are
over the joints with status ok (the same rows for both methods); rms_all/max_all over every
joint not failed (flagged ones included); median_sigma over the same, from bend_sigma_deg;
unc_only = joints flagged only as "bend angle uncertain", rms_ok_unc over ok + those (the
error without the uncertainty flag, gross errors flagged for other reasons left out);
ok_rows = joints with status ok, over_3sigma = of them, those with |error| > 3·bend_sigma_deg;
gap_rows = joint rows whose painted marker has a gap (truth.csv gap_mm > 0), gap_found = of them
the rows not failed with gap_mm > 0 in angles.csv (truth.csv and angles.csv without gap_mm:
0, 0).
Python standard library only.
"""
import csv, math, sys

def score(ds, out):
    truth = {(r["frame"], r["joint"]): r for r in csv.DictReader(open(ds + "/truth.csv"))}
    e, k, a, u, sig, failed, flagged, frames = [], [], [], [], [], 0, 0, set()
    over3, gap_rows, gap_found = 0, 0, 0
    for r in csv.DictReader(open(out + "/angles.csv")):
        frames.add(r["frame"])
        t = truth[(r["frame"], r["joint"])]
        has_gap = float(t.get("gap_mm") or 0) > 0
        gap_rows += has_gap
        if r["status"] == "failed" or r["bend_deg"] == "":
            failed += 1
            continue
        gap_found += has_gap and float(r.get("gap_mm") or 0) > 0
        tv = float(t["bend_deg"])
        err = float(r["bend_deg"]) - tv
        a.append(err)
        if r.get("bend_sigma_deg"):
            sig.append(float(r["bend_sigma_deg"]))
        if r["status"] == "warning":
            flagged += 1
            if r["reason"].startswith("bend angle uncertain") and ";" not in r["reason"]:
                u.append(err)
            continue
        e.append(err)
        if r.get("bend_sigma_deg") and abs(err) > 3 * float(r["bend_sigma_deg"]):
            over3 += 1
        if r["kasa_bend_deg"]:
            k.append(float(r["kasa_bend_deg"]) - tv)
    rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")
    mean = lambda v: sum(v) / len(v) if v else float("nan")
    joints = max(int(j) for (_, j) in truth)
    first = next(iter(truth.values()))
    sig.sort()
    return dict(joints=joints, length_mm=first["length_mm"], px_per_mm=first["px_per_mm"],
                frames=len(frames), rows=len(a) + failed, failed=failed, flagged=flagged,
                rms=rms(e), bias=mean(e), max=max((abs(x) for x in e), default=float("nan")),
                kasa_rms=rms(k), kasa_bias=mean(k), rms_all=rms(a),
                max_all=max((abs(x) for x in a), default=float("nan")),
                median_sigma=sig[len(sig) // 2] if sig else float("nan"), unc_only=len(u),
                rms_ok_unc=rms(e + u), errors=e, kasa=k, all=a, ok_unc=e + u,
                ok_rows=len(e), over3=over3, gap_rows=gap_rows, gap_found=gap_found)

if __name__ == "__main__":
    s = score(sys.argv[1], sys.argv[2])
    label = sys.argv[3] if len(sys.argv) > 3 else sys.argv[1]
    print(f"{label},{s['joints']},{s['length_mm']},{s['px_per_mm']},{s['frames']},{s['rows']},{s['failed']},"
          f"{s['flagged']},{s['rms']:.4f},{s['bias']:+.4f},{s['max']:.4f},{s['kasa_rms']:.4f},"
          f"{s['kasa_bias']:+.4f},{s['rms_all']:.4f},{s['max_all']:.4f},{s['median_sigma']:.4f},"
          f"{s['unc_only']},{s['rms_ok_unc']:.4f},{s['ok_rows']},{s['over3']},{s['gap_rows']},"
          f"{s['gap_found']}")
