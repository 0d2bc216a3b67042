#!/usr/bin/env python3
"""A neutral face's readings by pose (docs/ACCURACY.md, "Session 12 result").

usage: neutral_by_pose.py rest TRUTH MEAS [TRUTH MEAS ...] [--skip-s 5] [--fps 30]
       neutral_by_pose.py weights TRUTH WEIGHTS [--skip-s 5] [--fps 30] [--channels A,B,...]

Only the frames from --skip-s seconds on where every truth weight is 0 count (one person per recording).
rest: per measurement of `facekiosk analyze --measurements MEAS`, its median at yaw +25 and -25 deg (|truth
yaw| within 1 deg of 25) less its median facing the camera (within 1 deg of 0), in inner eye distances, one
column pair per recording; with several recordings also the spread, the population standard deviation over
the recordings at +25 plus the one at -25, and its sum over the measurements.
weights: per channel of the `facekiosk analyze` output, the largest weight (and its frame); then the largest
mouth or jaw weight (the channels named mouth* or jaw*) and on how many frames one is over 0.1. --channels
lists only those channels.
Plain Python 3 (no numpy), like eval_accuracy.py.
"""

import argparse
import csv
import statistics

NOT_WEIGHTS = {"frame", "timestamp_us", "person", "selected", "tx", "ty", "tz", "yaw", "pitch", "roll", "degraded"}
NOT_MEASUREMENTS = {"frame", "person", "face_found"}


def neutral_truth(path, skip_frames):
    """frame -> truth row, for the neutral frames after the skip."""
    rows = list(csv.DictReader(open(path)))
    channels = [c for c in rows[0] if c not in NOT_WEIGHTS]
    return {int(r["frame"]): r for r in rows
            if int(r["frame"]) >= skip_frames and all(abs(float(r[c])) <= 1e-6 for c in channels)}


def is_landmark(name):
    return name[:1] in "xy" and name[1:].isdigit()


def rest(pairs, skip_frames):
    tables = []
    for truth_path, meas_path in pairs:
        truth = neutral_truth(truth_path, skip_frames)
        rows = list(csv.DictReader(open(meas_path)))
        names = [k for k in rows[0] if k not in NOT_MEASUREMENTS and not is_landmark(k)]
        bins = {"0": {}, "+25": {}, "-25": {}}
        for r in rows:
            t = truth.get(int(r["frame"]))
            if t is None or r.get("face_found", "1") == "0":
                continue
            yaw = float(t["yaw"])
            b = "0" if abs(yaw) <= 1 else "+25" if abs(yaw - 25) <= 1 else "-25" if abs(yaw + 25) <= 1 else None
            if b:
                for k in names:
                    bins[b].setdefault(k, []).append(float(r[k]))
        table = {}
        for k in names:
            facing = statistics.median(bins["0"][k])
            table[k] = (statistics.median(bins["+25"][k]) - facing, statistics.median(bins["-25"][k]) - facing)
        tables.append(table)
    print("measurement   " + "  ".join(f"{'+25 / -25 #' + str(i + 1):>15s}" for i in range(len(tables))) +
          ("   spread" if len(tables) > 1 else ""))
    total = 0.0
    for k in tables[0]:
        line = f"{k:12s}  " + "  ".join(f"{t[k][0]:+.3f} / {t[k][1]:+.3f}" for t in tables)
        if len(tables) > 1:
            spread = statistics.pstdev([t[k][0] for t in tables]) + statistics.pstdev([t[k][1] for t in tables])
            total += spread
            line += f"   {spread:.3f}"
        print(line)
    if len(tables) > 1:
        print(f"total spread {total:.3f}")


def weights(truth_path, weights_path, skip_frames, only):
    truth = neutral_truth(truth_path, skip_frames)
    most, mouth_most, mouth_over, frames = {}, (0.0, ""), 0, 0
    for r in csv.DictReader(open(weights_path)):
        f = int(r["frame"])
        if f not in truth:
            continue
        frames += 1
        mouth = (0.0, "")
        for c in r:
            if c in NOT_WEIGHTS:
                continue
            w = float(r[c])
            if w > most.get(c, (-1.0, 0))[0]:
                most[c] = (w, f)
            if c.startswith(("mouth", "jaw")):
                mouth = max(mouth, (w, c))
        mouth_most = max(mouth_most, mouth)
        mouth_over += mouth[0] > 0.1
    for c in (only or sorted(most, key=lambda c: -most[c][0])):
        print(f"{c:18s} max {most[c][0]:.2f} (frame {most[c][1]})")
    print(f"mouth/jaw neutral max {mouth_most[0]:.2f} {mouth_most[1]}, frames over 0.1: {mouth_over} of {frames}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["rest", "weights"])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--skip-s", type=float, default=5.0)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--channels", default="")
    a = ap.parse_args()
    if len(a.files) % 2:
        ap.error("files come in pairs: TRUTH and MEAS (rest) or TRUTH and WEIGHTS (weights)")
    skip = int(round(a.skip_s * a.fps))
    if a.mode == "rest":
        rest(list(zip(a.files[::2], a.files[1::2])), skip)
    else:
        if len(a.files) != 2:
            ap.error("weights takes one TRUTH and one WEIGHTS")
        weights(a.files[0], a.files[1], skip, [c for c in a.channels.split(",") if c])


if __name__ == "__main__":
    main()
