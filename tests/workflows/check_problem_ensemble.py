#!/usr/bin/env python3
"""An ensemble of a problem of one's own (check_problem_files.sh ensemble) against its own rows:
ensemble_summary.csv's mean, SD, standard error and 95 % half-width of every measure are those of
ensemble.csv's realization rows, and its naive column is the naive row, to 1e-7 of the measure
(the rows carry 10 digits; the Student t quantile t(0.975, n - 1) from the published table,
e.g. Abramowitz & Stegun Table 26.10: 3.182446 for n = 4); the realizations differ (the random
field is redrawn: the plate's broken bonds have SD > 0); each realization file holds its row;
the mean load-time curve is the mean of the files' reaction histories.
Usage: check_problem_ensemble.py OUTPUT_DIR
"""
import csv
import math
import sys

import h5py
import numpy as np

out = sys.argv[1]
failures = []
T975 = {2: 12.706205, 3: 4.302653, 4: 3.182446, 5: 2.776445, 8: 2.364624}  # t(0.975, n - 1) by n


def check(ok, what):
    print(("ok: " if ok else "FAIL: ") + what)
    if not ok:
        failures.append(what)


def rows(path):
    r = [x for x in csv.reader(open(path)) if x and not x[0].startswith("#")]
    return r[0], r[1:]


def close(a, b, scale, tol=1e-7):
    """a == b to tol of the measure's scale (the rows carry 10 significant digits)"""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= tol * scale


head, body = rows(f"{out}/ensemble.csv")
real = [[float(x) for x in r] for r in body if int(r[0]) >= 0]
naive = [[float(x) for x in r] for r in body if int(r[0]) == -1]
check(len(real) == 4 and len(naive) == 1, f"ensemble.csv: {len(real)} realizations and "
                                          f"{len(naive)} naive row")
shead, sbody = rows(f"{out}/ensemble_summary.csv")
col = {h: k for k, h in enumerate(shead)}
for k, name in enumerate(head[1:], start=1):
    x = np.array([r[k] for r in real if math.isfinite(r[k])])
    s = next(r for r in sbody if r[0] == name)
    n = len(x)
    mean, sd = float(np.mean(x)), float(np.std(x, ddof=1))
    se = sd / math.sqrt(n)
    sc = max(1e-300, float(np.max(np.abs(x))))
    ok = (int(s[col["n"]]) == n and close(float(s[col["mean"]]), mean, sc) and
          close(float(s[col["sd"]]), sd, sc) and close(float(s[col["stderr"]]), se, sc) and
          close(float(s[col["ci95_half_width"]]), T975[n] * se, sc, 1e-6) and
          close(float(s[col["naive"]]), naive[0][k], sc))
    check(ok, f"{name}: mean {mean:.6g}, SD {sd:.3g}, 95 % half-width {T975[n] * se:.3g}, naive "
              f"{naive[0][k]:.6g} as in the summary")
bb = head.index("plate_broken_bonds")
check(np.std([r[bb] for r in real]) > 0, "the realizations differ (plate_broken_bonds)")
hist = []
for r in real:
    with h5py.File(f"{out}/realizations/r{int(r[0]):05d}.h5", "r") as f:
        check(np.allclose(f["measures"][:], r[1:], rtol=1e-9, equal_nan=True),
              f"realization {int(r[0])}: its file holds its row")
        hist.append(f["reaction_magnitude"][:, 0])
lhead, lbody = rows(f"{out}/ensemble_load_time.csv")
m = np.array([float(r[lhead.index("hold_mean_N")]) for r in lbody])
check(np.allclose(m, np.mean(hist, axis=0), rtol=1e-9), "the mean load-time curve is the files' mean")
check(np.max(m) > 0, f"the held face carries the impact (peak mean |reaction| {np.max(m):.4g} N)")
sys.exit(1 if failures else 0)
