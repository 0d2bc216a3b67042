#!/usr/bin/env python3
"""Fit the neutral measurement bias against head pose and face size (pipeline/face/pose_bias.cpp).

Usage: fit_pose_bias.py [--ref-px R] [--min-gain G] [--force M1,M2] NAME=WEIGHTS.csv,MEAS.csv ...
  WEIGHTS.csv and MEAS.csv come from `facekiosk analyze --no-pose-bias --recording DIR --out WEIGHTS.csv
  --measurements MEAS.csv` over a neutral calibration render (tests/scenarios/calibration/*.json).

Per measurement k the model is  m = c_person + sum_j a_kj * f_j(yaw, pitch, size)  with a free rest c per
recording and person, fitted by least squares on the ESTIMATED pose (what run time has). The features are 0
facing the camera at the reference size, so the table's value is the bias relative to there. A measurement
is corrected only where the model, fitted without a recording, still explains its bias on that recording
(leave-one-recording-out rms gain >= --min-gain). Prints the statistics, then the C++ table.
Standard library only (no numpy on the build host).
"""
import argparse
import csv
import math
import sys

NAMES = ["mouthOpen", "mouthWidth", "lipOffsetX", "browEyeL", "browEyeR", "browInnerL", "browInnerR",
	 "browOuterL", "browOuterR", "eyelidL", "eyelidR", "nostrilL", "nostrilR", "cornerL", "cornerR",
	 "halfWidthL", "halfWidthR", "mouthShiftX", "upperLipL", "upperLipR"]
# Must match pose_bias.cpp: the fitted range and the features.
YAW_MAX, PITCH_MAX = 30.0, 20.0
FX = 525.0
TERMS = ["y", "y2", "p", "p2", "yp", "u", "u2"]
SKIP_FACE_FRAMES = 30  # the stable normaliser's warm-up


def features(yaw, pitch, ied_px, ref_px, px_min, px_max):
	y = max(-YAW_MAX, min(YAW_MAX, yaw)) / YAW_MAX
	p = max(-PITCH_MAX, min(PITCH_MAX, pitch)) / PITCH_MAX
	u = ref_px / max(px_min, min(px_max, ied_px)) - 1.0
	return [y, y * y, p, p * p, y * p, u, u * u]


def solve(a, b):
	"""Solve a x = b (a small dense symmetric system) by Gaussian elimination with partial pivoting."""
	n = len(b)
	m = [row[:] + [b[i]] for i, row in enumerate(a)]
	for c in range(n):
		piv = max(range(c, n), key=lambda r: abs(m[r][c]))
		m[c], m[piv] = m[piv], m[c]
		if abs(m[c][c]) < 1e-12:
			m[c][c] = 1e-12
		for r in range(n):
			if r != c:
				f = m[r][c] / m[c][c]
				if f:
					for k in range(c, n + 1):
						m[r][k] -= f * m[c][k]
	return [m[i][n] / m[i][i] for i in range(n)]


def load(name, wpath, mpath):
	"""Rows (group, yaw, pitch, ied_px, [measurements]) of the frames with a face."""
	pose = {}
	for r in csv.DictReader(open(wpath)):
		pose[(r["frame"], r["person"])] = (float(r["yaw"]), float(r["pitch"]), float(r["tz"]))
	rows, seen, norm = [], {}, {}
	for r in csv.DictReader(open(mpath)):
		key = (r["frame"], r["person"])
		if r["face_found"] != "1" or key not in pose:
			continue
		yaw, pitch, tz = pose[key]
		person = r["person"]
		# The stable normaliser (face_pipeline.cpp): the mean of the first 30 inner eye distances, each
		# clamped to +-5 % of the mean so far.
		ied = math.hypot(float(r["x39"]) - float(r["x42"]), float(r["y39"]) - float(r["y42"])) * 1e-3
		n, mean = norm.get(person, (0, 0.0))
		if 0.01 < ied < 0.08 and n < 30:
			c = ied if n == 0 else max(0.95 * mean, min(1.05 * mean, ied))
			n += 1
			mean += (c - mean) / n
			norm[person] = (n, mean)
		seen[person] = seen.get(person, 0) + 1
		if seen[person] <= SKIP_FACE_FRAMES or tz <= 0.0 or mean <= 0.0:
			continue
		rows.append((f"{name}/{person}", yaw, pitch, mean * FX / tz, [float(r[k]) for k in NAMES], tz))
	return rows


def fit(rows, k, ref_px, px_min, px_max, mask_terms):
	"""Least squares of measurement k: per-group intercepts plus the terms in mask_terms."""
	groups = sorted({r[0] for r in rows})
	gi = {g: i for i, g in enumerate(groups)}
	nt = len(TERMS)
	n = len(groups) + nt
	ata = [[0.0] * n for _ in range(n)]
	atb = [0.0] * n
	for g, yaw, pitch, px, m, _ in rows:
		f = features(yaw, pitch, px, ref_px, px_min, px_max)
		x = [0.0] * n
		x[gi[g]] = 1.0
		for j in range(nt):
			x[len(groups) + j] = f[j] if mask_terms[j] else 0.0
		for i in range(n):
			if x[i]:
				for j in range(n):
					if x[j]:
						ata[i][j] += x[i] * x[j]
				atb[i] += x[i] * m[k]
	for j in range(nt):
		if not mask_terms[j]:
			ata[len(groups) + j][len(groups) + j] = 1.0
	for i in range(n):  # a whisker of ridge keeps an unexcited term at 0
		ata[i][i] += 1e-6
	sol = solve(ata, atb)
	return {g: sol[gi[g]] for g in groups}, sol[len(groups):]


def rms_about_rest(rows, k, coef, rests, ref_px, px_min, px_max):
	"""rms of m - rest (raw) and of m - rest - model (residual); rest: the group's mean when not given."""
	by = {}
	for r in rows:
		by.setdefault(r[0], []).append(r)
	raw = res = 0.0
	cnt = 0
	for g, rs in by.items():
		model = [sum(a * b for a, b in zip(coef, features(r[1], r[2], r[3], ref_px, px_min, px_max))) for r in rs]
		rest_raw = sum(r[4][k] for r in rs) / len(rs)
		rest_res = sum(r[4][k] - mv for r, mv in zip(rs, model)) / len(rs)
		for r, mv in zip(rs, model):
			raw += (r[4][k] - rest_raw) ** 2
			res += (r[4][k] - mv - rest_res) ** 2
			cnt += 1
	return math.sqrt(raw / max(1, cnt)), math.sqrt(res / max(1, cnt))


def main():
	ap = argparse.ArgumentParser()
	ap.add_argument("--ref-px", type=float, default=0.0,
		help="reference inner eye distance, px (0: the median facing the camera at 0.85-0.95 m, where the scenarios stand)")
	ap.add_argument("--min-gain", type=float, default=0.10, help="held-out rms reduction needed to correct (0.25 left browEye out: docs/ACCURACY.md)")
	ap.add_argument("--force", default="",
		help="comma-separated measurements corrected whatever their gain (halfWidthL,halfWidthR: docs/ACCURACY.md, second round)")
	ap.add_argument("--terms", action="append", default=[],
		help="NAME[,NAME...]=TERM[,TERM...]: fit those measurements with these terms only (of " + ",".join(TERMS) + "), "
		"e.g. cornerL,cornerR=p,p2 for a pitch dependence that holds across faces where the yaw one does not")
	ap.add_argument("inputs", nargs="+")
	a = ap.parse_args()
	rows = []
	for spec in a.inputs:
		name, paths = spec.split("=", 1)
		w, m = paths.split(",")
		rows += load(name, w, m)
	if not rows:
		sys.exit("no rows")
	px = sorted(r[3] for r in rows)
	px_min, px_max = px[int(0.01 * len(px))], px[int(0.99 * len(px)) - 1]
	ref = a.ref_px
	if ref <= 0.0:
		near = sorted(r[3] for r in rows if abs(r[1]) < 5 and abs(r[2]) < 5 and abs(r[5] - 0.9) < 0.05)
		ref = near[len(near) // 2]
	all_terms = [True] * len(TERMS)
	terms_of = {}
	for spec in a.terms:
		names_, terms_ = spec.split("=", 1)
		wanted = terms_.split(",")
		unknown = [t for t in wanted if t not in TERMS]
		if unknown:
			sys.exit(f"unknown term(s) {','.join(unknown)}: the terms are {','.join(TERMS)}")
		for nm in names_.split(","):
			if nm not in NAMES:
				sys.exit(f"unknown measurement {nm}")
			terms_of[nm] = [t in wanted for t in TERMS]
	print(f"# {len(rows)} frames, {len({r[0] for r in rows})} people; ied px {px_min:.2f}..{px_max:.2f}, ref {ref:.2f}")
	print("# measurement: rms about the rest raw / fitted residual, held-out (leave one recording out) "
	      "raw / residual, gain")
	names = sorted({r[0].split("/")[0] for r in rows})
	stats = []
	for k, nm in enumerate(NAMES):
		mask = terms_of.get(nm, all_terms)
		rests, coef = fit(rows, k, ref, px_min, px_max, mask)
		raw, res = rms_about_rest(rows, k, coef, rests, ref, px_min, px_max)
		hraw = hres = 0.0
		for held in names:
			train = [r for r in rows if not r[0].startswith(held + "/")]
			test = [r for r in rows if r[0].startswith(held + "/")]
			_, c = fit(train, k, ref, px_min, px_max, mask)
			r0, r1 = rms_about_rest(test, k, c, None, ref, px_min, px_max)
			hraw += r0 * r0 * len(test)
			hres += r1 * r1 * len(test)
		hraw, hres = math.sqrt(hraw / len(rows)), math.sqrt(hres / len(rows))
		stats.append((nm, coef, raw, res, hraw, hres, 1.0 - hres / hraw if hraw > 0 else 0.0))
	table = []
	for nm, coef, raw, res, hraw, hres, gain in stats:
		# A left / right pair is decided together (by its mean gain): the two sides should not differ.
		pair = [g for n, *_, g in stats if n[:-1] == nm[:-1]] if nm[-1] in "LR" else [gain]
		use = sum(pair) / len(pair) >= a.min_gain or nm in a.force.split(",")
		table.append((nm, coef if use else [0.0] * len(TERMS)))
		only = "" if nm not in terms_of else " (terms " + ",".join(t for t, on in zip(TERMS, terms_of[nm]) if on) + ")"
		print(f"# {nm:12s} {raw:.4f} / {res:.4f}   held-out {hraw:.4f} / {hres:.4f}  gain {gain:+.2f} "
		      f"{'corrected' if use else 'left alone'}{only}")
	print(f"constexpr PoseBiasRange kRange = {{{YAW_MAX:.1f}f, {PITCH_MAX:.1f}f, {px_min:.2f}f, {px_max:.2f}f, {ref:.2f}f}};")
	print("/* " + ", ".join(TERMS) + " */")
	print("constexpr std::array<std::array<float, kTermCount>, kMeasurementCount> kTable = {{")
	for nm, c in table:
		print("\t{{" + ", ".join(f"{v:.5f}f" for v in c) + "}}, /* " + nm + " */")
	print("}};")


if __name__ == "__main__":
	main()
