#!/usr/bin/env python3
"""How the estimated head pose, and the frontalised landmarks' heights, respond to each key expression
(diagnosis; docs/ACCURACY.md, "Session 7: the jaw in the head pose, the far brow").

usage: pose_response.py truth.csv weights.csv [--measurements meas.csv] [--landmarks 17,18,...] [--skip-s 5]
                        [--fps 30]

For the single truth person "1": the median change of tx, ty, tz (mm) and yaw, pitch, roll (deg) from
`facekiosk analyze` on the frames where one key channel is at >= 0.95 and every other key channel below 0.01
("alone"), against the median over the neutral frames, and the standard deviation over the neutral frames.
With --measurements (`analyze --measurements`), the same for the head-frame height y (mm) of each of
--landmarks (default: the brows 17-26 and the nose 27-30). The truth pose is constant in the scenarios this
is meant for (yaw_left.json, yaw_right.json, expressions.json), so any change is an error.
Plain Python 3 (no numpy), like eval_accuracy.py.
"""
import csv
import statistics
import sys

KEY = ["jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthSmile_L", "mouthSmile_R", "browInnerUp_L", "browInnerUp_R",
       "browDown_L", "browDown_R"]


def option(args, flag, default):
    if flag in args:
        i = args.index(flag)
        value = args[i + 1]
        del args[i:i + 2]
        return value
    return default


def groups(truth, rows, first_frame):
    alone = {k: [] for k in KEY}
    neutral = []
    for r in rows:
        f = int(r["frame"])
        t = truth.get(f)
        if f < first_frame or t is None:
            continue
        w = {k: float(t[k]) for k in KEY}
        if all(v < 0.01 for v in w.values()):
            neutral.append(r)
            continue
        for k in KEY:
            if w[k] >= 0.95 and all(w[j] < 0.01 for j in KEY if j != k):
                alone[k].append(r)
    return alone, neutral


def table(title, columns, scale, alone, neutral):
    print(f"{title:8s} {'neutral sd':>10s} " + " ".join(f"{k[:11]:>11s}" for k in KEY))
    for c in columns:
        base = statistics.median(float(r[c]) for r in neutral)
        sd = statistics.pstdev(float(r[c]) for r in neutral)
        cells = []
        for k in KEY:
            cells.append(f"{(statistics.median(float(r[c]) for r in alone[k]) - base) * scale:11.2f}"
                         if alone[k] else f"{'-':>11s}")
        print(f"{c:8s} {sd * scale:10.2f} " + " ".join(cells))


def main():
    args = sys.argv[1:]
    meas_path = option(args, "--measurements", None)
    landmarks = [int(i) for i in option(args, "--landmarks", ",".join(str(i) for i in range(17, 31))).split(",")]
    skip = float(option(args, "--skip-s", "5"))
    fps = float(option(args, "--fps", "30"))
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    with open(args[0]) as f:
        truth = {int(r["frame"]): r for r in csv.DictReader(f) if r["person"] == "1"}
    first = int(skip * fps)
    with open(args[1]) as f:
        rows = list(csv.DictReader(f))
    alone, neutral = groups(truth, rows, first)
    table("pose", ["tx", "ty", "tz"], 1000.0, alone, neutral)
    table("", ["yaw", "pitch", "roll"], 1.0, alone, neutral)
    if meas_path:
        with open(meas_path) as f:
            mrows = [r for r in csv.DictReader(f) if r["face_found"] == "1"]
        alone, neutral = groups(truth, mrows, first)
        table("height", [f"y{i}" for i in landmarks], 1.0, alone, neutral)
    return 0


if __name__ == "__main__":
    sys.exit(main())
