#!/usr/bin/python3
"""Pipeline figure: microstructure slice (phase ids), K^d, K^t and rho on the column's
mid-plane for microstructure realization 0, and the histograms of K^d and K^t over all nodes
and realizations. Usage: plot_pipeline.py OUTPUT_DIR   (Debian's /usr/bin/python3)."""
import glob
import os
import sys

import h5py
import numpy as np

from periscale_plot import plt, save_figure


def main(out):
    files = sorted(glob.glob(os.path.join(out, "fields", "L*_r*.h5")))
    if not files:
        return
    sizes = sorted({os.path.basename(f).split("_r")[0] for f in files})
    first = [f for f in files if os.path.basename(f).startswith(sizes[0] + "_r")][0]
    with h5py.File(first, "r") as f:
        kd = f["bulk_modulus_d"][:]
        kt = f["bulk_modulus_t"][:]
        rho = f["density"][:]
        ph = f["microstructure_midplane_phase"][:]
    z = kd.shape[2] // 2
    fig, ax = plt.subplots(2, 3, figsize=(13, 6.5), constrained_layout=True)
    im = ax[0][0].imshow(ph.T, origin="lower", cmap="tab10", vmin=0, vmax=9)
    ax[0][0].set_title("microstructure mid-plane (phase id)\nquartz, plagioclase, K-feldspar, biotite, compliant")
    ax[0][0].set_xlabel("x [voxel index]")
    ax[0][0].set_ylabel("y [voxel index]")
    fig.colorbar(im, ax=ax[0][0], shrink=0.7, label="phase id")
    for a, (name, v, sc) in zip([ax[0][1], ax[0][2], ax[1][0]],
                                [("K^d [GPa]", kd, 1e-9), ("K^t [GPa]", kt, 1e-9),
                                 ("rho [kg/m^3]", rho, 1.)]):
        im = a.imshow(v[:, :, z].T * sc, origin="lower", cmap="viridis")
        a.set_title(f"{name}, {sizes[0]}, realization 0")
        a.set_xlabel("x [PD node index]")
        a.set_ylabel("y [PD node index]")
        fig.colorbar(im, ax=a, shrink=0.7, label=name)
    for s in sizes:
        allkd, allkt = [], []
        for f in files:
            if os.path.basename(f).startswith(s + "_r"):
                with h5py.File(f, "r") as h:
                    allkd.append(h["bulk_modulus_d"][:].ravel())
                    allkt.append(h["bulk_modulus_t"][:].ravel())
        ax[1][1].hist(np.concatenate(allkd) * 1e-9, bins=40, alpha=0.5, label=f"K^d {s}")
        ax[1][1].hist(np.concatenate(allkt) * 1e-9, bins=40, alpha=0.5, label=f"K^t {s}")
    ax[1][1].set_xlabel("bulk modulus [GPa]")
    ax[1][1].set_ylabel("nodes (count)")
    ax[1][1].legend(fontsize=7)
    ax[1][1].set_title("bound-field histograms (all nodes, realizations)")
    ax[1][2].axis("off")
    save_figure(fig, os.path.join(out, "pipeline_fields.png"))


if __name__ == "__main__":
    main(sys.argv[1])
