#!/usr/bin/env python3
"""How each raw measurement responds to each key expression (diagnosis; docs/ACCURACY.md, session 4).

usage: response_matrix.py truth.csv meas.csv [--skip-s 5] [--fps 30] [--window T0 T1 [--window ...]]
                          [--landmarks 19,24,27] [--candidates] [--r]

meas.csv is `facekiosk analyze --measurements` output (the raw measurements, then the frontalised landmarks
x0,y0..x67,y67 in mm). For every measurement it prints the median change on the frames where one key channel
is at >= 0.95 and every other key channel below 0.01 ("alone"), against the median over the neutral frames,
and the standard deviation over the neutral frames (a fit that changes state shows up there). --window prints
the mean of every measurement, and of the y of the --landmarks, over frames in [T0, T1) seconds.
--candidates adds measurements computed here from the frontalised landmarks (the mouth corners' and the brow
centroids' heights against other references, divided by the median inner eye distance); --r also prints
each one's Pearson r against each key channel over the scored frames.
Plain Python 3 (no numpy), like eval_accuracy.py.
"""
import csv
import statistics
import sys

KEY = ["jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthSmile_L", "mouthSmile_R", "browInnerUp_L", "browInnerUp_R",
       "browDown_L", "browDown_R"]
NOT_WEIGHTS = ("frame", "timestamp_us", "person", "selected", "tx", "ty", "tz", "yaw", "pitch", "roll", "degraded")


def take(args, flag, n):
    out = []
    while flag in args:
        i = args.index(flag)
        out.append(args[i + 1:i + 1 + n])
        del args[i:i + 1 + n]
    return out


def candidates(r, ied):
    """Alternative corner and brow measurements from one row's frontalised landmarks (mm), / ied."""
    y = lambda i: float(r[f"y{i}"])
    x = lambda i: float(r[f"x{i}"])
    mean_y = lambda a, b: sum(y(i) for i in range(a, b + 1)) / (b - a + 1)
    out = {}
    for side, c in (("L", 54), ("R", 48)):
        out[f"cY33{side}"] = (y(c) - y(33)) / ied
        out[f"cYnose{side}"] = (y(c) - mean_y(27, 35)) / ied
        out[f"cYlipU{side}"] = (y(c) - mean_y(50, 52)) / ied
        out[f"cYhead{side}"] = y(c) / ied
        out[f"cD33{side}"] = ((x(c) - x(33)) ** 2 + (y(c) - y(33)) ** 2) ** 0.5 / ied
    for side, (a, b) in (("L", (22, 26)), ("R", (17, 21))):
        for ref, v in (("p30", y(30)), ("p33", y(33)), ("nose", mean_y(30, 35)), ("head", 0.0)):
            out[f"bD{side}_{ref}"] = (mean_y(a, b) - v) / ied
    # session 5: single brow points against references that do not move with the eyes, and the inner ends' gap
    for side, (inner, outer) in (("L", (22, 26)), ("R", (21, 17))):
        for ref, v in (("p27", y(27)), ("eyeC", 0.5 * (y(39) + y(42))), ("head", 0.0)):
            out[f"bI{side}_{ref}"] = (y(inner) - v) / ied
            out[f"bO{side}_{ref}"] = (y(outer) - v) / ied
    out["bGap"] = (x(22) - x(21)) / ied
    return out


def pearson(a, b):
    n = len(a)
    ma, mb = sum(a) / n, sum(b) / n
    va, vb = sum((p - ma) ** 2 for p in a), sum((q - mb) ** 2 for q in b)
    return sum((p - ma) * (q - mb) for p, q in zip(a, b)) / (va * vb) ** 0.5 if va > 0 and vb > 0 else float("nan")


def main():
    args = sys.argv[1:]
    skip = float((take(args, "--skip-s", 1) or [["5"]])[-1][0])
    fps = float((take(args, "--fps", 1) or [["30"]])[-1][0])
    windows = [(float(a), float(b)) for a, b in take(args, "--window", 2)]
    landmarks = [int(i) for i in (take(args, "--landmarks", 1) or [[""]])[-1][0].split(",") if i]
    with_candidates = bool(take(args, "--candidates", 0))
    with_r = bool(take(args, "--r", 0))
    truth = {}
    for r in csv.DictReader(open(args[0])):
        truth.setdefault(int(r["frame"]), r)  # the first person: single-person scenarios
    meas = {}
    reader = csv.DictReader(open(args[1]))
    names = [c for c in reader.fieldnames if c not in ("frame", "person", "face_found") and
             not (c[0] in "xy" and c[1:].isdigit())]
    for r in reader:
        if r["face_found"] == "1":
            meas.setdefault(int(r["frame"]), r)
    weights = [c for c in next(iter(truth.values())).keys() if c not in NOT_WEIGHTS]
    if with_candidates:
        ied = statistics.median(((float(r["x39"]) - float(r["x42"])) ** 2 + (float(r["y39"]) - float(r["y42"])) ** 2)
                                ** 0.5 for r in meas.values())
        for r in meas.values():
            r.update({k: str(v) for k, v in candidates(r, ied).items()})
        names += list(candidates(next(iter(meas.values())), ied))
    frames = sorted(f for f in meas if f in truth and f >= skip * fps)
    neutral = [f for f in frames if all(abs(float(truth[f][c])) < 1e-6 for c in weights)]
    alone = {k: [f for f in frames if float(truth[f][k]) >= 0.95 and
                 all(float(truth[f][o]) < 0.01 for o in KEY if o != k)] for k in KEY}
    print(f"{'measurement':12s} " + " ".join(f"{k[:10]:>10s}" for k in KEY) + "  neutral sd")
    for n in names:
        base = statistics.median(float(meas[f][n]) for f in neutral) if neutral else float("nan")
        cells = []
        for k in KEY:
            v = [float(meas[f][n]) for f in alone[k]]
            cells.append(f"{statistics.median(v) - base:10.3f}" if v else f"{'nan':>10s}")
        sd = statistics.pstdev(float(meas[f][n]) for f in neutral) if len(neutral) > 1 else float("nan")
        print(f"{n:12s} " + " ".join(cells) + f"  {sd:10.3f}")
    if with_r:
        print(f"{'r':12s} " + " ".join(f"{k[:10]:>10s}" for k in KEY))
        for n in names:
            v = [float(meas[f][n]) for f in frames]
            print(f"{n:12s} " + " ".join(f"{pearson(v, [float(truth[f][k]) for f in frames]):10.2f}" for k in KEY))
    cols = names + [f"y{i}" for i in landmarks]
    if windows:
        print(f"{'window (s)':12s} " + " ".join(f"{c[:10]:>10s}" for c in cols))
    for a, b in windows:
        fs = [f for f in meas if a * fps <= f < b * fps]
        print(f"{a:5.1f}-{b:<6.1f} " + " ".join(f"{statistics.fmean(float(meas[f][c]) for f in fs):10.3f}"
                                           for c in cols))


if __name__ == "__main__":
    main()
