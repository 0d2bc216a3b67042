#!/usr/bin/env python3
"""How smooth and how late the weights are (docs/ACCURACY.md, "Session 11 result").

usage: smoothness_report.py TRUTH WEIGHTS [TRUTH WEIGHTS ...] [--skip-s 5] [--fps 30]
       smoothness_report.py --no-truth WEIGHTS [WEIGHTS ...]

With truth (a synthetic recording's truth.csv and the `facekiosk analyze` output for it, one person), per
recording: for each key channel the lag in frames (0-7) at which the weights correlate best with the truth,
and over the consecutive neutral frames from --skip-s seconds on (every truth weight 0) the mean over frames
of the sum over all channels of |w(t) - w(t-1)|, the frame-to-frame change an avatar shows on a still face.
--no-truth: per weights file (a real clip), the mean over frames of the sum over channels of |w(t) - w(t-1)|
and of the zigzag |w(t) - (w(t-1) + w(t+1)) / 2|, which a movement hardly adds to and frame noise does.
Plain Python 3 (no numpy), like eval_accuracy.py.
"""

import argparse
import csv
import math
import sys

KEY = ["jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthSmile_L", "mouthSmile_R", "browInnerUp_L", "browInnerUp_R",
       "browDown_L", "browDown_R"]
NOT_WEIGHTS = {"frame", "timestamp_us", "person", "selected", "tx", "ty", "tz", "yaw", "pitch", "roll", "degraded"}
MAX_LAG = 8


def weight_names(row):
    return [c for c in row if c not in NOT_WEIGHTS]


def pearson(a, b):
    n = len(a)
    ma, mb = sum(a) / n, sum(b) / n
    va = sum((x - ma) ** 2 for x in a)
    vb = sum((y - mb) ** 2 for y in b)
    if va == 0 or vb == 0:
        return float("nan")
    return sum((x - ma) * (y - mb) for x, y in zip(a, b)) / math.sqrt(va * vb)


def with_truth(truth_path, weights_path, skip_frames):
    truth = list(csv.DictReader(open(truth_path)))
    rows = list(csv.DictReader(open(weights_path)))
    if not rows:
        sys.exit(f"{weights_path}: no rows")
    if len({r["person"] for r in truth}) != 1:
        sys.exit(f"{truth_path}: one person only (the lag pairs rows by frame)")
    by_frame = {r["frame"]: r for r in rows}
    names = weight_names(rows[0])
    paired = [r for r in truth if r["frame"] in by_frame and int(r["frame"]) >= skip_frames]
    lags = []
    for k in KEY:
        t = [float(r[k]) for r in paired]
        w = [float(by_frame[r["frame"]][k]) for r in paired]
        rs = [pearson(t[:len(t) - lag], w[lag:]) for lag in range(MAX_LAG)]
        best = max(range(MAX_LAG), key=lambda lag: rs[lag] if rs[lag] == rs[lag] else -2.0)
        lags.append(f"{k} {best}")
    neutral = [r for r in paired if all(abs(float(r[n])) < 1e-6 for n in names if n in r)]
    steps = [sum(abs(float(by_frame[b["frame"]][n]) - float(by_frame[a["frame"]][n])) for n in names)
             for a, b in zip(neutral, neutral[1:]) if int(b["frame"]) == int(a["frame"]) + 1]
    change = sum(steps) / len(steps) if steps else float("nan")
    print(f"{weights_path}: lag (frames) {', '.join(lags)}; neutral frame-to-frame change {change:.4f} "
          f"over {len(steps)} frame pairs")


def without_truth(weights_path):
    rows = list(csv.DictReader(open(weights_path)))
    if len(rows) < 3:
        sys.exit(f"{weights_path}: fewer than 3 rows")
    names = weight_names(rows[0])
    w = [[float(r[n]) for n in names] for r in rows]
    change = sum(sum(abs(w[i][j] - w[i - 1][j]) for j in range(len(names))) for i in range(1, len(w))) / (len(w) - 1)
    zigzag = sum(sum(abs(w[i][j] - 0.5 * (w[i - 1][j] + w[i + 1][j])) for j in range(len(names)))
                 for i in range(1, len(w) - 1)) / (len(w) - 2)
    print(f"{weights_path}: frame-to-frame change {change:.4f}, zigzag {zigzag:.4f} over {len(rows)} rows")


def main():
    parser = argparse.ArgumentParser(description="How smooth and how late the weights are.", usage=__doc__)
    parser.add_argument("files", nargs="+")
    parser.add_argument("--skip-s", type=float, default=5.0)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--no-truth", action="store_true")
    args = parser.parse_args()
    if args.no_truth:
        for path in args.files:
            without_truth(path)
        return
    if len(args.files) % 2:
        parser.error("TRUTH WEIGHTS pairs expected")
    for i in range(0, len(args.files), 2):
        with_truth(args.files[i], args.files[i + 1], int(args.skip_s * args.fps))


if __name__ == "__main__":
    main()
