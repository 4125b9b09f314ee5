"""Readers of periscale's output files (see the package docstring and docs/outputs.md)."""
import csv
import glob
import json
import os
import re

import numpy as np


def _text(v):
    """An HDF5 string attribute as str (periscale writes fixed-length, NUL-padded strings)."""
    if isinstance(v, bytes):
        return v.rstrip(b"\0").decode("utf-8", "replace")
    if isinstance(v, np.ndarray) and v.dtype.kind == "S":
        return _text(v.tobytes())
    return v


class Dataset:
    """One HDF5 dataset: `values` (NumPy array, the file's dtype and shape), `units`
    (UDUNITS-style text, "1" for a pure number, an index or a 0/1 flag), `description` (what it
    holds, and what each axis runs over), `attrs` (every attribute of the dataset)."""

    def __init__(self, name, values, attrs):
        self.name = name
        self.values = values
        self.attrs = attrs
        self.units = attrs.get("units")
        self.description = attrs.get("description")

    @property
    def shape(self):
        return self.values.shape

    def __array__(self, dtype=None, copy=None):
        return self.values if dtype is None else self.values.astype(dtype)

    def __len__(self):
        return len(self.values)

    def __getitem__(self, index):
        return self.values[index]

    def __repr__(self):
        return "Dataset(%s, shape %s, units %r)" % (self.name, self.values.shape, self.units)


class H5Data:
    """Every dataset of one HDF5 file (or one group of it), read into memory: `h["speed"]` is
    a Dataset, `h.attrs` the attributes of the file's root (or of the group)."""

    def __init__(self, path, datasets, attrs):
        self.path = path
        self.datasets = datasets
        self.attrs = attrs

    def __getitem__(self, name):
        try:
            return self.datasets[name.strip("/")]
        except KeyError:
            raise KeyError("%s has no dataset %s (it has: %s)" %
                           (self.path, name, ", ".join(sorted(self.datasets)))) from None

    def __contains__(self, name):
        return name.strip("/") in self.datasets

    def __iter__(self):
        return iter(sorted(self.datasets))

    def group(self, prefix):
        """The datasets under group `prefix` ("a/b"), named relative to it."""
        p = prefix.strip("/") + "/"
        return H5Data(self.path + ":" + p, {k[len(p):]: v for k, v in self.datasets.items()
                                            if k.startswith(p)}, {})


def _attrs(obj):
    return {k: _text(v) for k, v in obj.attrs.items()}


def read_h5(path):
    """Every dataset of the HDF5 file at `path` with its attributes (an H5Data)."""
    import h5py
    datasets = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                datasets[name] = Dataset(name, obj[()], _attrs(obj))
        f.visititems(visit)
        attrs = _attrs(f)
    return H5Data(path, datasets, attrs)


def undescribed_datasets(path):
    """The datasets of an HDF5 file that lack a units or a description attribute (every
    dataset periscale writes has both; h5::File refuses to commit a file otherwise)."""
    import h5py
    bad = []
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                for a in ("units", "description"):
                    if not _text(obj.attrs.get(a, b"")):
                        bad.append("%s: /%s has no %s" % (path, name, a))
        f.visititems(visit)
    return bad


class Table:
    """A periscale CSV table: `columns` (names in file order), `t["name"]` a NumPy array (float
    where every value parses as a number, "nan" included, else str), `comments` the '#' lines
    (they say what the table holds)."""

    def __init__(self, path, columns, data, comments):
        self.path, self.columns, self.data, self.comments = path, columns, data, comments

    def __getitem__(self, name):
        try:
            return self.data[name]
        except KeyError:
            raise KeyError("%s has no column %s (it has: %s)" %
                           (self.path, name, ", ".join(self.columns))) from None

    def __contains__(self, name):
        return name in self.data

    def __len__(self):
        return len(next(iter(self.data.values()))) if self.data else 0

    def rows(self, **where):
        """The row indices whose columns equal the given values (numbers compared as float)."""
        keep = np.ones(len(self), dtype=bool)
        for k, v in where.items():
            col = self[k]
            keep &= (col == (float(v) if col.dtype.kind == "f" else str(v)))
        return np.nonzero(keep)[0]


def _column(values):
    try:
        return np.array([float(v) if v != "" else np.nan for v in values], dtype=float)
    except ValueError:
        return np.array(values, dtype=str)


def read_table(path):
    """A CSV table written by periscale (a Table)."""
    comments, lines = [], []
    with open(path, newline="") as f:
        for line in f:
            (comments if line.startswith("#") else lines).append(line)
    reader = csv.reader(lines)
    header = next(reader, [])
    rows = [r for r in reader if r]
    data = {}
    for k, name in enumerate(header):
        data[name] = _column([r[k] if k < len(r) else "" for r in rows])
    return Table(path, header, data, [c[1:].strip() for c in comments])


class Snapshot(H5Data):
    """One impact snapshot (snapshot_NNN.h5): `time_s`, every node's position, velocity,
    displacement, reference position (N, 3), speed, damage, volume, body id (N,)."""

    @property
    def time_s(self):
        return float(self.attrs["time_s"])


class Ensemble:
    """ensemble.h5 of a Monte Carlo study: one group per case and impact speed. `keys()` lists
    (case, impact speed [m/s]); `e[case, speed]` is that group's H5Data (wave_speed_m_s,
    history_vx_m_s (realization, sample, probe), midplane_speed_mean_m_s, naive/..., ...)."""

    def __init__(self, path):
        self.data = read_h5(path)
        self.path = path
        groups = set()
        for name in self.data.datasets:
            parts = name.split("/")
            if len(parts) >= 3 and re.fullmatch(r"v[0-9.e+-]+", parts[1]):
                groups.add((parts[0], parts[1]))
        self._groups = sorted(groups)

    @staticmethod
    def _speed(key):
        return float(key[1:])

    def keys(self):
        return [(c, self._speed(v)) for c, v in self._groups]

    def cases(self):
        return sorted({c for c, _ in self._groups})

    def __getitem__(self, key):
        case, speed = key
        for c, v in self._groups:
            if c == case and abs(self._speed(v) - float(speed)) <= 1e-9 * max(1., abs(float(speed))):
                return self.data.group(c + "/" + v)
        raise KeyError("%s has no case %r at %s m/s (it has: %s)" %
                       (self.path, case, speed, self.keys()))


class Run:
    """The output folder of one periscale workflow run."""

    def __init__(self, folder):
        if not os.path.isdir(folder):
            raise FileNotFoundError("%s: not a folder (a workflow's --output)" % folder)
        self.folder = folder

    def path(self, name):
        return os.path.join(self.folder, name)

    @property
    def summary(self):
        """summary.json as a dict (JSON null -> None)."""
        with open(self.path("summary.json")) as f:
            return json.load(f)

    @property
    def workflow(self):
        return self.summary.get("workflow")

    def tables(self):
        """The CSV files of the run (names relative to the folder)."""
        return sorted(os.path.relpath(p, self.folder)
                      for p in glob.glob(self.path("**/*.csv"), recursive=True))

    def table(self, name="table.csv"):
        return read_table(self.path(name))

    def tracer_histories(self):
        """x-velocity histories of the centre-line probes (1/4, 1/2, 3/4 of the column, rear
        face): the impact workflow's tracer_velocity.csv, or a study's
        tracer_velocity_ensemble.csv (mean, sd, CI per case, speed, probe)."""
        for name in ("tracer_velocity.csv", "tracer_velocity_ensemble.csv"):
            if os.path.exists(self.path(name)):
                return self.table(name)
        raise FileNotFoundError("%s has no tracer history table" % self.folder)

    def snapshots(self):
        """The impact snapshots in time order (a list of Snapshot)."""
        out = []
        for p in sorted(glob.glob(self.path("snapshot_*.h5"))):
            h = read_h5(p)
            out.append(Snapshot(p, h.datasets, h.attrs))
        return sorted(out, key=lambda s: s.time_s)

    def ensemble(self):
        return Ensemble(self.path("ensemble.h5"))

    def h5_files(self):
        """Every HDF5 file of the run (names relative to the folder)."""
        return sorted(os.path.relpath(p, self.folder)
                      for p in glob.glob(self.path("**/*.h5"), recursive=True))

    def h5(self, name):
        return read_h5(self.path(name))
