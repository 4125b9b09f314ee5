"""Snapshots of an impact run on P ranks (written collectively, each rank its own nodes) against
the one-rank run's (written by one process): every dataset bit-identical, the same shapes, and
the attributes time_s and step equal.  usage: compare_snapshots.py ONE_DIR OTHER_DIR [file...]"""
import glob
import os
import sys

import h5py
import numpy as np

one, other = sys.argv[1], sys.argv[2]
names = sys.argv[3:] or sorted(os.path.basename(p) for p in glob.glob(os.path.join(one, "snapshot_*.h5")))
if not names:
    sys.exit(f"no snapshots in {one}")
for name in names:
    with h5py.File(os.path.join(one, name), "r") as a, h5py.File(os.path.join(other, name), "r") as b:
        keys_a = sorted(a.keys())
        if keys_a != sorted(b.keys()):
            sys.exit(f"{name}: datasets {sorted(b.keys())} vs {keys_a}")
        for k in keys_a:
            x, y = a[k][()], b[k][()]
            if x.shape != y.shape or x.dtype != y.dtype:
                sys.exit(f"{name} {k}: shape/type {y.shape} {y.dtype} vs {x.shape} {x.dtype}")
            # bitwise (NaN-safe): the same bytes
            if x.tobytes() != y.tobytes():
                bad = np.flatnonzero(x.reshape(-1) != y.reshape(-1))
                sys.exit(f"{name} {k}: {bad.size} values differ, first at {bad[:5]}")
        for att in ("time_s", "step"):
            if a.attrs[att] != b.attrs[att]:
                sys.exit(f"{name}: attribute {att} {b.attrs[att]} vs {a.attrs[att]}")
print(f"{len(names)} snapshots equal: {other} = {one}")
