"""Figure of the spring-mass reference library (paper: "References"): feet paths, GRF profiles, φ.

    python analysis/references.py [--library FILE] [--speeds 0 0.5 1 1.5 2] [--out outputs/figures/]

Writes ``references.png``: per speed (rows of colour) the feet paths relative to the
pelvis in the sagittal plane (x_ref x vs z), the left foot's F_ref (vertical and
fore-aft, ÷ body weight) over the gait phase, φ of both legs, and the CoM height.
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tsloco.references import load_library  # noqa: E402


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--library", default=None, help="library .npz (default: packaged)")
    ap.add_argument("--speeds", type=float, nargs="+", default=[0.0, 0.5, 1.0, 1.5, 2.0])
    ap.add_argument("--out", default="outputs/figures/", help="output directory")
    args = ap.parse_args(argv)
    lib = load_library(args.library)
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
