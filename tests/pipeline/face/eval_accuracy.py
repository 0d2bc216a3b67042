#!/usr/bin/env python3
"""Compare `facekiosk analyze` output with a synthetic recording's truth.csv (docs/pipeline.md, Accuracy).

usage: eval_accuracy.py truth.csv weights.csv [--skip-s 5] [--fps 30]

Each truth person is matched per frame to the analysed person nearest in (tx, ty, tz). Scored from --skip-s
seconds after the person first appears in truth.csv. Prints Pearson r and MAE per key channel, the maximum
weight over every channel on frames where the truth is neutral, and the pose error (median and p95).
Plain Python 3 (no numpy), so that anyone can rerun it.
"""
import csv
import math
import sys

KEY = ["jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthSmile_L", "mouthSmile_R", "browInnerUp_L", "browInnerUp_R",
       "browDown_L", "browDown_R"]


def load(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return rows


def pearson(a, b):
    n = len(a)
    if n < 3:
        return float("nan")
    ma, mb = sum(a) / n, sum(b) / n
    va = sum((x - ma) ** 2 for x in a)
    vb = sum((y - mb) ** 2 for y in b)
    if va <= 0 or vb <= 0:
        return float("nan")
    return sum((x - ma) * (y - mb) for x, y in zip(a, b)) / math.sqrt(va * vb)


def pct(v, q):
    if not v:
        return float("nan")
    v = sorted(v)
    return v[min(len(v) - 1, int(q * len(v)))]


def main():
    args = sys.argv[1:]
    skip = 5.0
    fps = 30.0
    if "--skip-s" in args:
        i = args.index("--skip-s")
        skip = float(args[i + 1])
        del args[i:i + 2]
    if "--fps" in args:
        i = args.index("--fps")
        fps = float(args[i + 1])
        del args[i:i + 2]
    truth, est = load(args[0]), load(args[1])
    byframe = {}
    for r in est:
        byframe.setdefault(int(r["frame"]), []).append(r)
    first = {}
    for r in truth:
        first.setdefault(r["person"], int(r["frame"]))
    pairs = {k: ([], []) for k in KEY}
    neutral_max = 0.0
    neutral_frames = 0
    rot_err, pos_err = [], []
    missing = 0
    scored = 0
    names = [c for c in truth[0].keys() if c not in ("frame", "timestamp_us", "person", "selected", "tx", "ty", "tz",
                                                     "yaw", "pitch", "roll", "degraded")]
    for t in truth:
        f = int(t["frame"])
        if f < first[t["person"]] + skip * fps:
            continue
        scored += 1
        cands = byframe.get(f, [])
        if not cands:
            missing += 1
            continue
        tp = [float(t[c]) for c in ("tx", "ty", "tz")]
        e = min(cands, key=lambda r: sum((float(r[c]) - v) ** 2 for c, v in zip(("tx", "ty", "tz"), tp)))
        d = math.sqrt(sum((float(e[c]) - v) ** 2 for c, v in zip(("tx", "ty", "tz"), tp)))
        if d > 0.15:
            missing += 1
            continue
        pos_err.append(d * 1000.0)
        rot_err.append(max(abs(float(e[c]) - float(t[c])) for c in ("yaw", "pitch", "roll")))
        for k in KEY:
            if k in t and k in e:
                pairs[k][0].append(float(t[k]))
                pairs[k][1].append(float(e[k]))
        if all(abs(float(t[c])) < 1e-6 for c in names if c in t):
            neutral_frames += 1
            neutral_max = max(neutral_max, max(float(e[c]) for c in names if c in e))
    print(f"scored truth rows {scored}, unmatched {missing}")
    print(f"{'channel':14s} {'r':>7s} {'MAE':>7s} {'truth max':>9s}")
    for k in KEY:
        a, b = pairs[k]
        mae = sum(abs(x - y) for x, y in zip(a, b)) / len(a) if a else float("nan")
        print(f"{k:14s} {pearson(a, b):7.3f} {mae:7.3f} {max(a) if a else float('nan'):9.2f}")
    print(f"neutral frames {neutral_frames}, max weight on them {neutral_max:.3f}")
    print(f"position error mm: median {pct(pos_err, 0.5):.1f} p95 {pct(pos_err, 0.95):.1f}")
    print(f"angle error deg (max of yaw/pitch/roll): median {pct(rot_err, 0.5):.2f} p95 {pct(rot_err, 0.95):.2f}")


if __name__ == "__main__":
    main()
