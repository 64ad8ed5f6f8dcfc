"""Figure of the spring-mass reference library (paper: "References"): feet paths, GRF profiles, φ.

    python analysis/references.py [--library default|bouncing|FILE] [--speeds 0 0.5 1 1.5 2] [--out outputs/figures/]
    python analysis/references.py --compare

Writes ``references.png``: per speed (rows of colour) the feet paths relative to the
pelvis in the sagittal plane (x_ref x vs z), the left foot's F_ref (vertical and
fore-aft, ÷ body weight) over the gait phase, φ of both legs, and the CoM height.
``--compare`` writes ``references_compare.png`` instead: per speed, the left foot's |F_ref|
over its stance and the CoM height over the cycle of both packaged libraries (default,
bouncing) against the authors' numbers (peak 1.45–1.55 body weights; CoM height range at
0, 1 and 2 m/s).
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tsloco.references import load_library  # noqa: E402
from tsloco.references.library import LIBRARIES  # noqa: E402

# the authors' library (cassie-facts.md, "The authors' gait library")
AUTHORS_PEAK_BW = (1.45, 1.55)
AUTHORS_COM_Z = {0.0: (0.84, 0.92), 1.0: (0.82, 0.90), 2.0: (0.80, 0.85)}


def _load(spec: str | None):
    return load_library(library=spec) if spec in LIBRARIES or spec is None else load_library(spec)


def compare(speeds, out: str) -> str:
    """Both packaged libraries and the authors' numbers, per speed."""
    libs = {name: load_library(library=name) for name in LIBRARIES}
    n = 800
    ph = np.arange(n) / n
    fig, ax = plt.subplots(2, len(speeds), figsize=(3.2 * len(speeds), 6), squeeze=False, sharey="row")
    for j, v in enumerate(speeds):
        for (name, lib), color in zip(libs.items(), ("tab:blue", "tab:orange")):
            r = lib.evaluate(np.full(n, v), ph)
            F = np.linalg.norm(r.F_ref[:, 0], axis=-1) / (lib.robot_mass * lib.gravity)
            ax[0, j].plot(ph, np.where(r.phi[:, 0] > 0, F, np.nan), color=color, label=name)
            ax[1, j].plot(ph, r.base_z + lib.com_offset[2], color=color, label=name)
        ax[0, j].axhspan(*AUTHORS_PEAK_BW, color="0.85", label="authors' peak")
        if v in AUTHORS_COM_Z:
            ax[1, j].axhspan(*AUTHORS_COM_Z[v], color="0.85", label="authors' range")
        ax[0, j].set(title=f"{v:.1f} m/s: left foot |F_ref|", xlabel="phase (0 = left lift-off)")
        ax[1, j].set(title=f"{v:.1f} m/s: CoM height", xlabel="phase")
    ax[0, 0].set_ylabel("|F| / mg")
    ax[1, 0].set_ylabel("z (m)")
    for a in ax.flat:
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=7)
    ax[1, 0].legend(fontsize=7)
    fig.suptitle("reference libraries: default (effort-minimal) and bouncing, against the authors'")
    fig.tight_layout()
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, "references_compare.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")
    return path


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--library", default=None,
                    help=f"a packaged library ({', '.join(LIBRARIES)}) or a library .npz (default: default)")
    ap.add_argument("--speeds", type=float, nargs="+", default=[0.0, 0.5, 1.0, 1.5, 2.0])
    ap.add_argument("--compare", action="store_true",
                    help="both packaged libraries against the authors' numbers (references_compare.png)")
    ap.add_argument("--out", default="outputs/figures/", help="output directory")
    args = ap.parse_args(argv)
    if args.compare:
        return compare(args.speeds, args.out)
    lib = _load(args.library)
    bw = lib.robot_mass * lib.gravity
    n = 400
    ph = np.arange(n + 1) / n
    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(args.speeds)))
    for v, c in zip(args.speeds, colors):
        r = lib.evaluate(np.full(n + 1, v), ph)
        ax[0, 0].plot(r.x_ref[:, 0, 0], r.x_ref[:, 0, 2], color=c, label=f"{v:.1f} m/s left")
        ax[0, 0].plot(r.x_ref[:, 1, 0], r.x_ref[:, 1, 2], color=c, ls="--")
        ax[0, 1].plot(ph, r.F_ref[:, 0, 2] / bw, color=c, label=f"{v:.1f} m/s")
        ax[0, 1].plot(ph, r.F_ref[:, 0, 0] / bw, color=c, ls=":")
        ax[1, 0].plot(ph, r.phi[:, 0], color=c, label=f"{v:.1f} m/s left")
        ax[1, 0].plot(ph, r.phi[:, 1], color=c, ls="--")
        ax[1, 1].plot(ph, r.base_z + lib.com_offset[2], color=c, label=f"{v:.1f} m/s")
    ax[0, 0].set(title="feet relative to the pelvis (sagittal; dashed: right)", xlabel="x_ref x (m)",
                 ylabel="x_ref z (m)")
    ax[0, 0].set_aspect("equal", adjustable="datalim")
    ax[0, 1].set(title="left foot F_ref ÷ body weight (solid: vertical, dotted: fore-aft)",
                 xlabel="phase (0 = left lift-off)", ylabel="F / mg")
    ax[1, 0].set(title=f"stance weight φ (ramp {lib.phi_ramp:g} of the cycle; dashed: right)",
                 xlabel="phase", ylabel="φ")
    ax[1, 1].set(title="CoM height", xlabel="phase", ylabel="z (m)")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(f"tsloco spring-mass reference library (hash {lib.hash})")
    fig.tight_layout()
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "references.png")
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")
    return path


if __name__ == "__main__":
    main()
