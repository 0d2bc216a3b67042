#!/usr/bin/env python3
"""Compare `facekiosk analyze` output with a synthetic recording's truth.csv (docs/pipeline.md, Accuracy).

usage: eval_accuracy.py truth.csv weights.csv [--skip-s 5] [--until-s T] [--fps 30] [--measurements meas.csv]
                        [--json out.json]

Each truth person is matched per frame to the analysed person nearest in (tx, ty, tz). Scored from --skip-s
seconds after the person first appears in truth.csv (with --until-s, only frames before T seconds). Prints
Pearson r and MAE per key channel, the maximum weight over every channel on frames where the truth is neutral
(and which channel reached it), the pose
error (median and p95) and the mean signed error of yaw, pitch and roll (a bias), and with several people the
pose error of each truth person.
--measurements (from `facekiosk analyze --measurements`): also the r of each key channel's raw driving
measurement (signed as it drives the shape) against the truth weight, i.e. before any range estimation.
--json writes the same numbers as JSON.
Plain Python 3 (no numpy), so that anyone can rerun it.
"""
import csv
import math
import sys

KEY = ["jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthSmile_L", "mouthSmile_R", "browInnerUp_L", "browInnerUp_R",
       "browDown_L", "browDown_R"]


# The measurement driving each key channel, and the sign with which it does (pipeline/face/expression.cpp).
DRIVER = {"jawOpen": ("mouthOpen", 1), "eyeBlink_L": ("eyelidL", -1), "eyeBlink_R": ("eyelidR", -1),
          "mouthSmile_L": ("cornerL", -1), "mouthSmile_R": ("cornerR", -1), "browInnerUp_L": ("browInnerL", 1),
          "browInnerUp_R": ("browInnerR", 1), "browDown_L": ("browEyeL", -1), "browDown_R": ("browEyeR", -1)}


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
    until = float("inf")
    if "--until-s" in args:
        i = args.index("--until-s")
        until = float(args[i + 1])
        del args[i:i + 2]
    if "--fps" in args:
        i = args.index("--fps")
        fps = float(args[i + 1])
        del args[i:i + 2]
    meas = {}
    if "--measurements" in args:
        i = args.index("--measurements")
        for r in load(args[i + 1]):
            meas[(int(r["frame"]), r["person"])] = r
        del args[i:i + 2]
    json_path = None
    if "--json" in args:
        i = args.index("--json")
        json_path = args[i + 1]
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
    angle_bias = {c: [] for c in ("yaw", "pitch", "roll")}
    per_person = {}  # truth person -> [(position mm, angle deg, [yaw, pitch, roll error])]
    neutral_channel = ""
    mpairs = {k: ([], []) for k in KEY}
    missing = 0
    scored = 0
    names = [c for c in truth[0].keys() if c not in ("frame", "timestamp_us", "person", "selected", "tx", "ty", "tz",
                                                     "yaw", "pitch", "roll", "degraded")]
    for t in truth:
        f = int(t["frame"])
        if f < first[t["person"]] + skip * fps or f >= until * fps:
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
        per_person.setdefault(t["person"], []).append(
            (d * 1000.0, rot_err[-1], [float(e[c]) - float(t[c]) for c in ("yaw", "pitch", "roll")]))
        for c in angle_bias:
            angle_bias[c].append(float(e[c]) - float(t[c]))
        m = meas.get((f, e["person"]))
        for k in KEY:
            if k in t and k in e:
                pairs[k][0].append(float(t[k]))
                pairs[k][1].append(float(e[k]))
                if m is not None and m.get("face_found") == "1":
                    name, sign = DRIVER[k]
                    mpairs[k][0].append(float(t[k]))
                    mpairs[k][1].append(sign * float(m[name]))
        if all(abs(float(t[c])) < 1e-6 for c in names if c in t):
            neutral_frames += 1
            top = max((c for c in names if c in e), key=lambda c: float(e[c]))
            if float(e[top]) > neutral_max:
                neutral_max, neutral_channel = float(e[top]), top
    out = {"scored": scored, "unmatched": missing, "channels": {}}
    print(f"scored truth rows {scored}, unmatched {missing}")
    print(f"{'channel':14s} {'r':>7s} {'MAE':>7s} {'truth max':>9s}" + (f" {'r(meas)':>8s}" if meas else ""))
    for k in KEY:
        a, b = pairs[k]
        mae = sum(abs(x - y) for x, y in zip(a, b)) / len(a) if a else float("nan")
        r = pearson(a, b)
        line = f"{k:14s} {r:7.3f} {mae:7.3f} {max(a) if a else float('nan'):9.2f}"
        out["channels"][k] = {"r": r, "mae": mae}
        if meas:
            rm = pearson(*mpairs[k])
            out["channels"][k]["r_measurement"] = rm
            line += f" {rm:8.3f}"
        print(line)
    print(f"neutral frames {neutral_frames}, max weight on them {neutral_max:.3f} ({neutral_channel})")
    print(f"position error mm: median {pct(pos_err, 0.5):.1f} p95 {pct(pos_err, 0.95):.1f}")
    print(f"angle error deg (max of yaw/pitch/roll): median {pct(rot_err, 0.5):.2f} p95 {pct(rot_err, 0.95):.2f}")
    bias = {c: (sum(v) / len(v) if v else float("nan")) for c, v in angle_bias.items()}
    print("mean angle error deg: " + ", ".join(f"{c} {bias[c]:+.2f}" for c in bias))
    # Per truth person: a p95 over several people may be one person's constant error.
    out["pose_by_person"] = {}
    for p, v in sorted(per_person.items()):
        pb = [sum(x[2][i] for x in v) / len(v) for i in range(3)]
        pp = {"frames": len(v), "position_mm_median": pct([x[0] for x in v], 0.5),
              "angle_deg_median": pct([x[1] for x in v], 0.5), "angle_bias_deg": dict(zip(("yaw", "pitch", "roll"), pb))}
        out["pose_by_person"][p] = pp
        if len(per_person) > 1:
            print(f"  person {p}: position median {pp['position_mm_median']:.1f} mm, angle median "
                  f"{pp['angle_deg_median']:.2f} deg, mean error yaw {pb[0]:+.2f} pitch {pb[1]:+.2f} roll {pb[2]:+.2f}")
    out.update({"neutral_frames": neutral_frames, "neutral_max": neutral_max, "neutral_channel": neutral_channel,
                "position_mm_median": pct(pos_err, 0.5), "position_mm_p95": pct(pos_err, 0.95),
                "angle_deg_median": pct(rot_err, 0.5), "angle_deg_p95": pct(rot_err, 0.95), "angle_bias_deg": bias})
    if json_path:
        import json
        with open(json_path, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
