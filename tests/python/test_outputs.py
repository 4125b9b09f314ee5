#!/usr/bin/python3
"""The outputs describe themselves and the Python reader reads them right (issue 38), on the
small runs of every workflow that tests/workflows/check_figures.sh makes:

- every dataset of every HDF5 file has a units and a description attribute;
- every dataset, and every CSV column, is documented in docs/outputs.md;
- the reader's arrays agree with independent ways to the same numbers: the snapshots' vectors
  with each other (displacement = position - reference position, speed = |velocity|), their
  count and times with snapshots.xdmf, the ensemble's per-realization arrays with table.csv and
  tracer_velocity_ensemble.csv (written by other code from the realization files), the bounds
  windows with the bounds table, the random-field stack with its per-realization datasets.
Usage: test_outputs.py WORK_DIR DOCS_OUTPUTS_MD   (PYTHONPATH: the scripts folder)."""
import glob
import os
import re
import sys
import unittest
import xml.etree.ElementTree as ET

import numpy as np

import periscale

WORK = DOCS = None


def pattern(text):
    """A file or dataset pattern of docs/outputs.md as a regex: NNN and <...> stand for a
    name part; a leading '/' is optional."""
    out = ""
    for part in re.split(r"(<[^>]+>|NNN)", text.strip().lstrip("/")):
        out += "[^/]+?" if part.startswith("<") or part == "NNN" else re.escape(part)
    return re.compile(out + r"\Z")


def documented_tables():
    """Every dataset table of docs/outputs.md: (file regexes, workflow or None, dataset
    regexes). A table's header row names its files (`...`), optionally a group prefix
    (a `.../` token) and a workflow (' of NAME' at the end)."""
    tables = []
    with open(DOCS) as f:
        lines = f.read().split("\n")
    for i, line in enumerate(lines):
        if not line.startswith("| dataset of "):
            continue
        head = line.split("|")[1]
        tokens = re.findall(r"`([^`]+)`", head)
        prefix = next((t for t in tokens if t.endswith("/")), "")
        files = [pattern(t) for t in tokens if not t.endswith("/")]
        m = re.search(r"` of (\w+)\s*$", head)
        names = []
        for row in lines[i + 2:]:
            if not row.startswith("|"):
                break
            for tok in re.findall(r"`([^`]+)`", row.split("|")[1]):
                names.append(pattern(prefix.lstrip("/") + tok.lstrip("/")))
        tables.append((files, m.group(1) if m else None, names))
    return tables


def documented_columns():
    """Every `...` token of docs/outputs.md outside code blocks (CSV columns are listed so)."""
    with open(DOCS) as f:
        text = re.sub(r"```.*?```", "", f.read(), flags=re.S)
    return set(re.findall(r"`([^`]+)`", text))


class Outputs(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.h5 = sorted(glob.glob(os.path.join(WORK, "**", "*.h5"), recursive=True))
        cls.csv = sorted(glob.glob(os.path.join(WORK, "**", "*.csv"), recursive=True))
        assert len(cls.h5) >= 10 and len(cls.csv) >= 10, (cls.h5, cls.csv)

    def test_every_dataset_has_units_and_description(self):
        bad = []
        for f in self.h5:
            bad += periscale.undescribed_datasets(f)
        self.assertEqual(bad, [])

    def test_every_dataset_and_column_is_documented(self):
        tables = documented_tables()
        self.assertGreaterEqual(len(tables), 10)
        missing = set()
        for f in self.h5:
            rel = os.path.relpath(f, WORK)
            folder, inside = rel.split(os.sep, 1)
            workflow = periscale.Run(os.path.join(WORK, folder)).workflow
            mine = [names for files, wf, names in tables
                    if any(p.match(inside) for p in files) and wf in (None, workflow)]
            if not mine:
                missing.add("%s: no table in docs/outputs.md" % rel)
                continue
            for d in periscale.read_h5(f).datasets:
                if not any(p.match(d) for names in mine for p in names):
                    missing.add("%s: %s" % (rel, d))
        columns = documented_columns()
        # a column named by the user's sections: a `<...>` token of the docs (<probe>_tip_m)
        named = [pattern(t) for t in columns if "<" in t and "/" not in t]
        for f in self.csv:
            for c in periscale.read_table(f).columns:
                if c not in columns and not any(p.match(c) for p in named):
                    missing.add("%s: column %s" % (os.path.relpath(f, WORK), c))
        self.assertEqual(sorted(missing), [])

    def test_snapshots(self):
        run = periscale.Run(os.path.join(WORK, "impact"))
        snaps = run.snapshots()
        xdmf = ET.parse(run.path("snapshots.xdmf")).getroot()
        times = [float(t.get("Value")) for t in xdmf.iter("Time")]
        self.assertEqual(len(snaps), len(times))
        np.testing.assert_allclose([s.time_s for s in snaps], times, rtol=1e-6)
        for s in snaps:
            p, r = s["position"].values, s["reference_position"].values
            np.testing.assert_allclose(s["displacement"].values, p - r, atol=1e-15)
            v = s["velocity"].values
            np.testing.assert_allclose(s["speed"].values, np.linalg.norm(v, axis=1),
                                       rtol=1e-12, atol=1e-300)
            np.testing.assert_array_equal(s["velocity_x"].values, v[:, 0])
            np.testing.assert_array_equal(s["reference_position_z"].values, r[:, 2])
            self.assertEqual(s["velocity"].units, "m/s")
            self.assertEqual(s["material"].values.dtype, np.int32)
        # the impact's tables: numbers as floats, "nan" as NaN
        a = run.table("arrival_times.csv")
        self.assertEqual(a["reference_x_m"].dtype.kind, "f")
        self.assertEqual(len(a), len(run.summary["tracer_reference_x_m"])
                         if "tracer_reference_x_m" in run.summary else len(a))
        self.assertIn("vx_rear_m_s", run.tracer_histories().columns)

    def check_study(self, folder):
        run = periscale.Run(os.path.join(WORK, folder))
        ens = run.ensemble()
        table = run.table()
        hist = run.table("tracer_velocity_ensemble.csv")
        self.assertGreaterEqual(len(ens.keys()), 2)
        for case, speed in ens.keys():
            g = ens[case, speed]
            row = table.rows(case=case, impact_speed_m_s=speed)
            self.assertEqual(len(row), 1, (case, speed))
            row = row[0]
            ws = g["wave_speed_m_s"].values
            self.assertEqual(len(ws), table["realizations"][row])
            self.assertEqual(np.isfinite(ws).sum(), table["wave_speed_n"][row])
            if np.isfinite(ws).any():
                np.testing.assert_allclose(np.nanmean(ws), table["wave_speed_mean_m_s"][row],
                                           rtol=1e-7)
            for flags, column in (("spall", "spall_fraction"),
                                  ("spall_damage_plane", "spall_damage_plane_fraction"),
                                  ("rear_ejection", "rear_ejection_fraction")):
                v = g[flags].values
                self.assertEqual(v.dtype, np.uint8)
                self.assertAlmostEqual(v.mean(), table[column][row], places=7)
            h = g["history_vx_m_s"].values
            self.assertEqual(h.shape[0], len(ws))
            self.assertEqual(h.shape[2], 4)
            np.testing.assert_allclose(g["history_vx_mean_m_s"].values, h.mean(axis=0),
                                       rtol=1e-12, atol=1e-12)
            rear = hist.rows(case=case, impact_speed_m_s=speed, probe="rear")
            np.testing.assert_allclose(hist["mean_vx_m_s"][rear], h.mean(axis=0)[:, 3],
                                       rtol=1e-6, atol=1e-9)
            np.testing.assert_allclose(hist["time_s"][rear], g["history_time_s"].values,
                                       rtol=1e-6)

    def test_study_ensemble(self):
        self.check_study("study")

    def test_pipeline_ensemble(self):
        self.check_study("pipeline")

    def test_bounds_windows_against_the_table(self):
        run = periscale.Run(os.path.join(WORK, "bounds"))
        w = run.h5("windows.h5")
        t = run.table()
        for physics in ("scalar", "elasticity"):
            rows = t.rows(physics=physics, bc="d", component="C11")
            self.assertGreater(len(rows), 0)
            for r in rows:
                sel = w["delta"].values == t["delta"][r]
                c11 = w["%s/d/C" % physics].values[sel, 0, 0]
                np.testing.assert_allclose(c11.mean(), t["ensemble_mean"][r], rtol=1e-8)
            self.assertEqual(w["%s/d/C" % physics].units, "Pa" if physics == "elasticity" else "1")

    def test_random_field_stack(self):
        run = periscale.Run(os.path.join(WORK, "rf2"))
        for f in glob.glob(run.path("fields_*.h5")):
            h = periscale.read_h5(f)
            stack = h["realizations"].values
            for k in range(stack.shape[0]):
                np.testing.assert_array_equal(stack[k], h["fields/r%d" % k].values)


if __name__ == "__main__":
    WORK, DOCS = sys.argv[1], sys.argv[2]
    unittest.main(argv=sys.argv[:1], verbosity=2)
