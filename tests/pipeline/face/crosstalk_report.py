#!/usr/bin/env python3
"""How much the channels whose truth is always 0 read during the key expressions (docs/ACCURACY.md,
"Session 9 result").

usage: crosstalk_report.py TRUTH WEIGHTS [TRUTH WEIGHTS ...] [--skip-s 5] [--fps 30] [--also CHANNEL ...]
       crosstalk_report.py --early TRUTH WEIGHTS [TRUTH WEIGHTS ...]
       crosstalk_report.py --no-truth WEIGHTS [WEIGHTS ...]

Each pair is a synthetic recording's truth.csv and the `facekiosk analyze` output for it. Prints, for every
driven channel that the truth never moves: its mean and 99th percentile over the rows from --skip-s seconds
after each person first appears, per recording; then the median of each such channel over the rows where
one key channel is alone at >= 0.9 (every other key channel below 0.01), pooled over the recordings.
--also CHANNEL adds a channel the truth does move (a key one) to that second table, over the rows where
another key channel is alone.
--early: per recording, over each person's neutral rows 0.5 s to --skip-s after it appears (the prior's
ranges), the mean and the maximum of the row's largest weight.
--no-truth: per weights file (a real clip), the mean over the rows of each non-key channel and their sum.
Rows are matched to the truth by frame and person id (the synthetic scenarios keep their ids).
Plain Python 3 (no numpy), like eval_accuracy.py.
"""
import csv
import statistics
import sys

KEY = ["jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthSmile_L", "mouthSmile_R", "browInnerUp_L", "browInnerUp_R",
       "browDown_L", "browDown_R"]
NOT_WEIGHTS = {"frame", "timestamp_us", "person", "selected", "tx", "ty", "tz", "yaw", "pitch", "roll", "degraded"}


def main():
    args = sys.argv[1:]
    opts = {"--skip-s": 5.0, "--fps": 30.0}
    for k in list(opts):
        if k in args:
            i = args.index(k)
            opts[k] = float(args[i + 1])
            del args[i:i + 2]
    also = []
    while "--also" in args:
        i = args.index("--also")
        also.append(args[i + 1])
        del args[i:i + 2]
    if "--no-truth" in args:
        args.remove("--no-truth")
        for path in args:
            rows = list(csv.DictReader(open(path)))
            names = [c for c in rows[0] if c not in NOT_WEIGHTS and c not in KEY]
            means = {n: sum(float(r[n]) for r in rows) / len(rows) for n in names}
            top = sorted(means.items(), key=lambda x: -x[1])[:4]
            print(f"{path}: {len(rows)} rows, sum of the other channels' means {sum(means.values()):.2f}; top "
                  + ", ".join(f"{n} {v:.2f}" for n, v in top))
        return
    early = "--early" in args
    if early:
        args.remove("--early")
    if not args or len(args) % 2:
        raise SystemExit(__doc__)
    if early:
        for j in range(0, len(args), 2):
            truth = {(r["frame"], r["person"]): r for r in csv.DictReader(open(args[j]))}
            rows = list(csv.DictReader(open(args[j + 1])))
            names = [c for c in rows[0] if c not in NOT_WEIGHTS]
            first, top = {}, []
            for r in rows:
                first.setdefault(r["person"], int(r["frame"]))
            for r in rows:
                k = int(r["frame"]) - first[r["person"]]
                t = truth.get((r["frame"], r["person"]))
                if t is None or not 0.5 * opts["--fps"] <= k < opts["--skip-s"] * opts["--fps"]:
                    continue
                if any(abs(float(t[c])) > 1e-6 for c in names if c in t):
                    continue
                top.append(max(float(r[c]) for c in names))
            if top:
                print(f"{args[j + 1]}: {len(top)} neutral rows, largest weight mean {sum(top) / len(top):.2f} "
                      f"max {max(top):.2f}")
        return
    alone = {}
    names_seen = []
    print(f"{'recording':40s} {'channel':16s} {'mean':>6s} {'p99':>6s}")
    for j in range(0, len(args), 2):
        truth = {(r["frame"], r["person"]): r for r in csv.DictReader(open(args[j]))}
        moved = {c for r in truth.values() for c in r if c not in NOT_WEIGHTS and abs(float(r[c])) > 1e-6}
        rows = list(csv.DictReader(open(args[j + 1])))
        if not rows:
            continue
        names = [c for c in rows[0] if c not in NOT_WEIGHTS and c not in moved]
        first = {}
        for r in rows:
            first.setdefault(r["person"], int(r["frame"]))
        scored = [r for r in rows if int(r["frame"]) - first[r["person"]] >= opts["--skip-s"] * opts["--fps"]]
        for n in names:
            v = sorted(float(r[n]) for r in scored)
            if v and v[-1] > 0.0:
                print(f"{args[j + 1][-40:]:40s} {n:16s} {sum(v) / len(v):6.3f} {v[int(0.99 * (len(v) - 1))]:6.2f}")
        for r in scored:
            t = truth.get((r["frame"], r["person"]))
            if t is None:
                continue
            on = [k for k in KEY if float(t[k]) >= 0.9]
            if len(on) != 1 or any(float(t[k]) >= 0.01 for k in KEY if k != on[0]):
                continue
            for n in names + [a for a in also if a != on[0]]:
                alone.setdefault((on[0], n), []).append(float(r[n]))
                if n not in names_seen:
                    names_seen.append(n)
    print("\nmedian while one key channel is alone at >= 0.9 (rows: other channels with a median >= 0.05)")
    print(f"{'':16s}" + "".join(f"{k[:12]:>13s}" for k in KEY))
    for n in names_seen:
        med = [statistics.median(alone[(k, n)]) if (k, n) in alone else float("nan") for k in KEY]
        if n in also or max((m for m in med if m == m), default=0.0) >= 0.05:
            print(f"{n:16s}" + "".join(f"{m:13.2f}" for m in med))


if __name__ == "__main__":
    main()
