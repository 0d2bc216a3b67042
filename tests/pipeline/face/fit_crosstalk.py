#!/usr/bin/env python3
"""Fit the key shapes' cross-talk into the other measurements (pipeline/face/crosstalk.h, docs/ACCURACY.md
"Session 9 result").

usage: fit_crosstalk.py --out pipeline/face/crosstalk_model.inc  TRUTH MEAS WEIGHTS [TRUTH MEAS WEIGHTS ...]

Each triple is one calibration render (tests/scenarios/calibration/cal_crosstalk_*.json: the turned ones
cal_crosstalk_{a,b,c,d}, the pitched ones cal_crosstalk_pitch_{a,b,c,d}): its truth.csv,
`facekiosk analyze --measurements` (the raw measurements after the pose-bias correction, which is what the
expression estimator sees) and the analysed weights CSV (for the estimated yaw). For each measurement that no
key shape drives, for the mouth corners (the frown) and the eyelids (eyeWide), and for the brows' distance
(the second stage), in each of five pose bins of the estimated yaw and the scenario's pitch (facing: |yaw| < 8
deg and |pitch| < 1; left far: yaw > 18; right far: yaw < -18; up: pitch > 9 and down: pitch < -9, both with
|yaw| < 8), a least-squares fit of

    measurement = intercept(recording) + sum_k c_k * truth_k + sum_j d_j * truth_j

over the frames from 1 s on, with k the nine key shapes and j the other shapes the render moves (so that a
real sneer is not taken for a blink's cross-talk). The c_k are written as C++ (the d_j are not used; a
corner's row keeps only the jaw's and the other corner's smile's c_k, an eyelid's only the jaw's, a brow's
only the jaw's, blinks' and smiles', and only for the near brow of a turned face).
Plain Python 3 (no numpy), like eval_accuracy.py.
"""
import csv
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fit_pose_bias import solve  # noqa: E402 (the same small dense solver)

KEY = ["jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthSmile_L", "mouthSmile_R", "browInnerUp_L", "browInnerUp_R",
       "browDown_L", "browDown_R"]
MEASUREMENTS = ["mouthOpen", "mouthWidth", "lipOffsetX", "browEyeL", "browEyeR", "browInnerL", "browInnerR",
                "browOuterL", "browOuterR", "eyelidL", "eyelidR", "nostrilL", "nostrilR", "cornerL", "cornerR",
                "halfWidthL", "halfWidthR", "mouthShiftX", "upperLipL", "upperLipR"]
# The measurements that drive the key shapes are not fitted, but for the mouth corners and the eyelids:
# their rows correct the measurement's other side alone (the frown, eyeWide; crosstalk.h), and only by the
# sources listed here.
SOURCES = {"mouthOpen", "browInnerL", "browInnerR"}
OTHER_SIDE = {"cornerL": {"jawOpen", "mouthSmile_R"}, "cornerR": {"jawOpen", "mouthSmile_L"},
              "eyelidL": {"jawOpen"}, "eyelidR": {"jawOpen"}}
# The brows' distance is corrected itself, by the sources weighed before it (crosstalk.h, the second stage).
SECOND_STAGE = {"browEyeL", "browEyeR"}
FIRST_STAGE_SHAPES = {"jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthSmile_L", "mouthSmile_R"}  # not browInnerUp

NOT_SHAPES = {"frame", "timestamp_us", "person", "selected", "tx", "ty", "tz", "yaw", "pitch", "roll", "degraded"}
# Pose bins in crosstalk.h's CrosstalkModel order (its rows blend between them): of the estimated yaw, and of
# the scenario's pitch (the estimated pitch of a face carries the pose anchor's bias for its shape, up to 5 deg
# on these faces, and would move a face's frames between the bins).
BINS = {"facing": lambda y, p: abs(y) < 8.0 and abs(p) < 1.0,
        "leftFar": lambda y, p: y > 18.0,
        "rightFar": lambda y, p: y < -18.0,
        "up": lambda y, p: abs(y) < 8.0 and p > 9.0,
        "down": lambda y, p: abs(y) < 8.0 and p < -9.0}


def load(truth_path, meas_path, weights_path, fps=30.0):
    truth = {(r["frame"], r["person"]): r for r in csv.DictReader(open(truth_path))}
    yaw = {(r["frame"], r["person"]): float(r["yaw"]) for r in csv.DictReader(open(weights_path))}
    rows = []
    for r in csv.DictReader(open(meas_path)):
        key = (r["frame"], r["person"])
        if r["face_found"] != "1" or key not in truth or key not in yaw or int(r["frame"]) < fps:
            continue
        rows.append(((yaw[key], float(truth[key]["pitch"])), truth[key], {m: float(r[m]) for m in MEASUREMENTS}))
    return rows


def main():
    args = sys.argv[1:]
    if "--out" not in args:
        raise SystemExit(__doc__)
    i = args.index("--out")
    out = args[i + 1]
    del args[i:i + 2]
    if not args or len(args) % 3:
        raise SystemExit(__doc__)
    recordings = [load(*args[j:j + 3]) for j in range(0, len(args), 3)]
    others = sorted({c for rec in recordings for _, t, _ in rec for c in t
                     if c not in NOT_SHAPES and c not in KEY and abs(float(t[c])) > 1e-6})
    model = {}
    for name, inside in BINS.items():
        data = [(ri, t, m) for ri, rec in enumerate(recordings) for (y, p), t, m in rec if inside(y, p)]
        if not data:
            raise SystemExit(f"no frames in the {name} pose bin: the renders must hold that pose "
                             "(tests/scenarios/calibration/cal_crosstalk_*.json)")
        # Columns: one intercept per recording in this bin, the key shapes, the other shapes that move in it.
        present = sorted({ri for ri, _, _ in data})
        moving = [c for c in others if any(abs(float(t[c])) > 1e-6 for _, t, _ in data)]
        cols = len(present) + len(KEY) + len(moving)
        x = []
        for ri, t, _ in data:
            row = [1.0 if ri == r else 0.0 for r in present]
            row += [float(t[k]) for k in KEY] + [float(t[c]) for c in moving]
            x.append(row)
        xtx = [[sum(r[a] * r[b] for r in x) + (1e-9 if a == b else 0.0) for b in range(cols)] for a in range(cols)]
        rows = {}
        for meas in MEASUREMENTS:
            if meas in SOURCES:
                continue
            y = [m[meas] for _, _, m in data]
            coef = solve(xtx, [sum(r[a] * v for r, v in zip(x, y)) for a in range(cols)])
            c = coef[len(present):len(present) + len(KEY)]
            if meas in OTHER_SIDE:  # a real frown comes with browDown: only the listed sources
                c = [v if KEY[k] in OTHER_SIDE[meas] else 0.0 for k, v in enumerate(c)]
            if meas in SECOND_STAGE:  # the near brow of a turned face only
                near = (name == "leftFar" and meas == "browEyeR") or (name == "rightFar" and meas == "browEyeL")
                c = [v if KEY[k] in FIRST_STAGE_SHAPES and near else 0.0 for k, v in enumerate(c)]
            rows[meas] = c
        model[name] = rows
        print(f"{name}: {len(data)} frames of {len(present)} recordings, other shapes {', '.join(moving) or 'none'}")
        print(f"  {'':12s}" + "".join(f"{k[:11]:>12s}" for k in KEY))
        for meas, c in rows.items():
            print(f"  {meas:12s}" + "".join(f"{v:12.4f}" for v in c))
    with open(out, "w") as f:
        f.write("/* Generated by tests/pipeline/face/fit_crosstalk.py from the cal_crosstalk renders: do not edit. */\n")
        f.write("constexpr CrosstalkModel kModel{\n")
        for name in BINS:
            f.write(f"\t/* {name} */\n\t{{{{\n")
            for meas in MEASUREMENTS:
                c = model[name].get(meas, [0.0] * len(KEY))
                f.write("\t\t{{" + ", ".join(f"{v:.4f}f" for v in c) + f"}}}}, /* {meas} */\n")
            f.write("\t}},\n")
        f.write("};\n")


if __name__ == "__main__":
    main()
