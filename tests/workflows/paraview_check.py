"""Opens XDMF files with ParaView's own readers (XDMF3 and legacy) and checks them against the
HDF5 data they reference (issue 14): every attribute is loaded, with one value per node; node
coordinates and values equal the HDF5 datasets node by node (so an axis swap or a dropped array
fails); temporal collections expose their time steps. Optionally checks that two grids overlap
in space (bound fields of the pipeline inside the impact column).

pvpython paraview_check.py FILE.xdmf [...] [--overlap INNER.xdmf OUTER.xdmf]
"""
import os
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
from paraview import servermanager as sm
from paraview.simple import Delete, XDMFReader, Xdmf3ReaderS

failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL:", msg)


def hdf(path, ref):
    f, d = ref.split(":", 1)
    with h5py.File(os.path.join(os.path.dirname(path), f), "r") as h:
        return np.asarray(h[d][...])


def expected(path):
    """(time or None, coordinates N x 3, {attribute: values}) for each uniform grid."""
    root = ET.parse(path).getroot()
    grids = []
    for g in root.iter("Grid"):
        if g.get("GridType") == "Collection":
            continue
        t = g.find("Time")
        geo = g.find("Geometry/DataItem")
        attrs = {a.get("Name"): hdf(path, a.find("DataItem").text.strip())
                 for a in g.findall("Attribute")}
        grids.append((None if t is None else float(t.get("Value")),
                      hdf(path, geo.text.strip()).reshape(-1, 3), attrs))
    return grids


def grid_is_point_set(path):
    return any(t.get("TopologyType") == "Polyvertex" for t in ET.parse(path).getroot().iter("Topology"))


def render(path, out_png):
    """One image of the file's first time step, as a user's first look (Points view coloured by
    its first array); the image must show something besides the background."""
    from paraview.simple import (ColorBy, GetActiveViewOrCreate, Render, ResetCamera,
                                 SaveScreenshot, Show)
    r = Xdmf3ReaderS(FileName=[os.path.abspath(path)])
    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = [480, 360]
    view.Background = [1, 1, 1]
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    d = Show(r, view)
    d.SetRepresentationType("Points")
    d.PointSize = 3
    names = [a.GetName() for a in r.PointData]
    if names:
        ColorBy(d, ("POINTS", names[0]))
    ResetCamera(view)
    Render(view)
    SaveScreenshot(out_png, view, ImageResolution=[480, 360])
    Delete(r)
    import vtk
    png = vtk.vtkPNGReader()
    png.SetFileName(out_png)
    png.Update()
    img = png.GetOutput()
    from vtk.util.numpy_support import vtk_to_numpy
    px = vtk_to_numpy(img.GetPointData().GetScalars())
    drawn = int((px[:, :3].astype(int).sum(axis=1) < 3 * 250).sum())
    if drawn < 50:
        fail(f"{path}: the rendered view {out_png} is empty ({drawn} drawn pixels)")
    else:
        print(f"rendered {os.path.basename(path)} -> {out_png}: {drawn} drawn pixels")


def leaves(d):
    if d is None:
        return []
    if d.IsA("vtkMultiBlockDataSet"):
        out = []
        for b in range(d.GetNumberOfBlocks()):
            out += leaves(d.GetBlock(b))
        return out
    return [d]


def load(reader_name, path, t):
    r = Xdmf3ReaderS(FileName=[path]) if reader_name == "xdmf3" else XDMFReader(FileNames=[path])
    times = list(r.TimestepValues) if hasattr(r, "TimestepValues") else []
    r.UpdatePipeline(t) if t is not None else r.UpdatePipeline()
    # copy out before the reader goes (Fetch may share the reader's arrays)
    d = [(points_and_arrays(b), b.GetBounds(), b.GetNumberOfCells()) for b in leaves(sm.Fetch(r))]
    Delete(r)
    return d, times


def points_and_arrays(ds):
    n = ds.GetNumberOfPoints()
    pts = np.array([ds.GetPoint(i) for i in range(n)])
    arrs = {}
    pd = ds.GetPointData()
    for k in range(pd.GetNumberOfArrays()):
        a = pd.GetArray(k)
        c = a.GetNumberOfComponents()
        arrs[a.GetName()] = np.array([a.GetTuple(i) for i in range(a.GetNumberOfTuples())]
                                     ).reshape(-1) if c > 1 else \
            np.array([a.GetTuple1(i) for i in range(a.GetNumberOfTuples())])
    return pts, arrs


def check(path):
    path = os.path.abspath(path)  # the XDMF3 reader resolves relative HDF5 names against it
    grids = expected(path)
    times = [g[0] for g in grids if g[0] is not None]
    for reader in ("xdmf3", "legacy"):
        for gi, (t, xyz, attrs) in enumerate(grids):
            blocks, rtimes = load(reader, path, t)
            if times and len(rtimes) != len(set(times)):
                fail(f"{path} [{reader}]: {len(rtimes)} time steps, expected {len(set(times))}")
            if len(blocks) != 1:
                fail(f"{path} [{reader}] grid {gi}: {len(blocks)} blocks at t={t}, expected 1")
                continue
            (pts, arrs), _, cells = blocks[0]
            # cells: what a Points or Surface view draws (a point set without them loads its
            # arrays yet shows nothing); every node is one cell or lies in one
            if cells < 1 or (grid_is_point_set(path) and cells != len(xyz)):
                fail(f"{path} [{reader}] grid {gi}: {cells} cells for {len(xyz)} nodes")
            if pts.shape != xyz.shape or not np.allclose(pts, xyz, rtol=0, atol=1e-9 + 1e-6 * abs(xyz).max()):
                fail(f"{path} [{reader}] grid {gi}: node coordinates differ from the HDF5 geometry")
            for name, vals in attrs.items():
                v = vals.reshape(-1).astype(float)
                if name not in arrs:
                    fail(f"{path} [{reader}] grid {gi}: array {name} missing")
                elif arrs[name].shape != v.shape or not np.allclose(arrs[name], v, rtol=1e-6, atol=1e-12, equal_nan=True):
                    fail(f"{path} [{reader}] grid {gi}: array {name} differs from its HDF5 dataset")
    print(f"checked {os.path.basename(path)}: {len(grids)} grid(s), "
          f"{sum(len(g[2]) for g in grids)} arrays, both readers")


def bounds(path):
    path = os.path.abspath(path)
    blocks, _ = load("xdmf3", path, expected(path)[0][0])  # at its first time step
    return np.array(blocks[0][1])


args = sys.argv[1:]
if "--overlap" in args:
    i = args.index("--overlap")
    inner, outer, h = args[i + 1], args[i + 2], float(args[i + 3])
    args = args[:i] + args[i + 4:]
    bi, bo = bounds(inner), bounds(outer)
    for a, axis in enumerate("xyz"):
        lo, hi = bi[2 * a], bi[2 * a + 1]
        if lo < bo[2 * a] - h or hi > bo[2 * a + 1] + h:
            fail(f"{inner} {axis} range [{lo:.4g}, {hi:.4g}] outside {outer} "
                 f"[{bo[2*a]:.4g}, {bo[2*a+1]:.4g}]")
    # and spans the column along x (the impact axis): an x/z swap would put its 20 mm along z
    col = bo[1] - max(bo[0], 0.0)  # the column starts at x = 0 (the impactor lies at x < 0)
    if bi[1] - bi[0] < 0.5 * col:
        fail(f"{inner} spans {bi[1]-bi[0]:.4g} m along x, the column {col:.4g} m")
    print(f"overlap: {os.path.basename(inner)} lies inside {os.path.basename(outer)} "
          f"and spans {bi[1]-bi[0]:.4g} of {col:.4g} m along x")
render_dir = None
if "--render" in args:
    i = args.index("--render")
    render_dir = args[i + 1]
    args = args[:i] + args[i + 2:]
    os.makedirs(render_dir, exist_ok=True)
rendered = set()
for p in args:
    check(p)
    # one image per kind of file (random fields, bound fields, snapshots, ensemble mid-plane)
    kind = os.path.basename(p).split("_")[0].split(".")[0]
    if render_dir and kind not in rendered:
        rendered.add(kind)
        render(p, os.path.join(render_dir, kind + ".png"))
print("paraview check:", "FAILED" if failures else "ok", f"({len(failures)} failures)")
sys.exit(1 if failures else 0)
