"""periscale's outputs in Python: a run's summary, tables, tracer histories, snapshots,
ensembles and field files as NumPy arrays, each dataset with the units and description it
carries in its file (docs/outputs.md lists them all).

    import periscale
    run = periscale.Run("out")                  # any workflow's output folder
    run.summary["wave_speed_m_s"]               # summary.json (null -> None)
    t = run.table("tracer_velocity.csv")        # columns as NumPy arrays
    s = run.snapshots()[-1]                     # impact: the last snapshot
    s["speed"].values, s["speed"].units         # (N,) array, "m/s"
    e = run.ensemble()                          # studies: ensemble.h5
    e["homogeneous", 100]["wave_speed_m_s"]     # one case at one impact speed

The package needs NumPy and h5py (Debian: python3-numpy python3-h5py). It is installed with
the project under share/periscale/scripts (the build tree has the same layout under
build/share/periscale/scripts): put that folder on PYTHONPATH.
"""
from .outputs import (Dataset, H5Data, Table, Snapshot, Ensemble, Run, read_h5, read_table,
                      undescribed_datasets)

__all__ = ["Dataset", "H5Data", "Table", "Snapshot", "Ensemble", "Run", "read_h5", "read_table",
           "undescribed_datasets"]
