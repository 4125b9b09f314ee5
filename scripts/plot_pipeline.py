#!/usr/bin/python3
"""Pipeline figure: microstructure slice (phases with their mineral names), K^d, K^t (one colour
range) and rho on the column's mid-plane for microstructure realization 0, axes in mm, and the
histograms of K^d and K^t over all nodes and realizations.
Usage: plot_pipeline.py OUTPUT_DIR   (Debian's /usr/bin/python3)."""
import glob
import os
import sys

import numpy as np

import periscale
from periscale.figures import (SEQUENTIAL, categorical, legend_for_categories, plt, save_figure)


def main(out):
    files = sorted(glob.glob(os.path.join(out, "fields", "L*_r*.h5")))
    if not files:
        return
    sizes = sorted({os.path.basename(f).split("_r")[0] for f in files})
    first = periscale.read_h5([f for f in files
                               if os.path.basename(f).startswith(sizes[0] + "_r")][0])
    kd, kt, rho = (first[n].values for n in ("bulk_modulus_d", "bulk_modulus_t", "density"))
    phase = first["microstructure_midplane_phase"]
    names = phase.attrs["phase_names"].split(",")
    h = float(first.attrs["spacing_m"]) * 1e3
    voxel = float(first.attrs["voxel_size_m"]) * 1e3
    z = kd.shape[2] // 2
    fig, ax = plt.subplots(2, 3, figsize=(13.5, 7), constrained_layout=True)
    ph = phase.values
    cmap, norm = categorical(len(names))
    ax[0][0].imshow(ph.T, origin="lower", cmap=cmap, norm=norm, interpolation="nearest",
                    extent=[0, ph.shape[0] * voxel, 0, ph.shape[1] * voxel])
    ax[0][0].set_title("microstructure mid-plane (phases)")
    ax[0][0].set_xlabel("x [mm]")
    ax[0][0].set_ylabel("y [mm]")
    legend_for_categories(ax[0][0], names, cmap, loc="upper left", bbox_to_anchor=(1.02, 1),
                          borderaxespad=0, title="phase")
    ext = [0, kd.shape[0] * h, 0, kd.shape[1] * h]
    klo = min(kd[:, :, z].min(), kt[:, :, z].min()) * 1e-9
    khi = max(kd[:, :, z].max(), kt[:, :, z].max()) * 1e-9
    for a, (name, label, v, sc, rng) in zip(
            [ax[0][1], ax[0][2], ax[1][0]],
            [("K^d", "bulk modulus [GPa]", kd, 1e-9, (klo, khi)),
             ("K^t", "bulk modulus [GPa]", kt, 1e-9, (klo, khi)),
             ("rho", "density [kg/m^3]", rho, 1., (None, None))]):
        im = a.imshow(v[:, :, z].T * sc, origin="lower", cmap=SEQUENTIAL, extent=ext,
                      vmin=rng[0], vmax=rng[1], interpolation="nearest")
        a.set_title(f"{name}, window {sizes[0]}, realization 0")
        a.set_xlabel("x [mm]")
        a.set_ylabel("y [mm]")
        fig.colorbar(im, ax=a, shrink=0.8, label=label)
    for s in sizes:
        allkd, allkt = [], []
        for f in files:
            if os.path.basename(f).startswith(s + "_r"):
                d = periscale.read_h5(f)
                allkd.append(d["bulk_modulus_d"].values.ravel())
                allkt.append(d["bulk_modulus_t"].values.ravel())
        ax[1][1].hist(np.concatenate(allkd) * 1e-9, bins=40, alpha=0.5, label=f"K^d {s}")
        ax[1][1].hist(np.concatenate(allkt) * 1e-9, bins=40, alpha=0.5, label=f"K^t {s}")
    ax[1][1].set_xlabel("bulk modulus [GPa]")
    ax[1][1].set_ylabel("nodes [count]")
    ax[1][1].legend()
    ax[1][1].set_title("bound-field histograms\n(all nodes, realizations)")
    ax[1][2].axis("off")
    save_figure(fig, os.path.join(out, "pipeline_fields.png"))


if __name__ == "__main__":
    main(sys.argv[1])
