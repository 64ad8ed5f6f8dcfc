"""Per-speed summary of a library (``python -m tsloco.references show``) and the authors' facts.

Keys per speed (paper: "References"): period_s, double_support_fraction, step_length_m,
com_height_min_m, com_height_max_m, grf_peak_bw (peak per-foot force ÷ body weight),
mean_vertical_force_bw (cycle average of the summed vertical force ÷ body weight),
stance_force_profile (the left foot's force magnitude ÷ its peak at 21 evenly spaced
instants from touchdown to lift-off). Computed from the library table itself.
"""

from __future__ import annotations

import numpy as np

KEYS = ("period_s", "double_support_fraction", "step_length_m", "com_height_min_m",
        "com_height_max_m", "grf_peak_bw", "mean_vertical_force_bw", "stance_force_profile")

# The authors' library (../shared/notes/cassie-facts.md), where a number is known.
AUTHORS = {
    "period_s": {0.0: 0.80, 1.0: 0.795, 2.0: 0.764},
    "double_support_fraction": {0.0: 0.26, 2.0: 0.23},
    "step_length_m": {0.5: 0.20, 1.0: 0.40, 1.5: 0.59, 2.0: 0.76},
    "com_height_min_m": {0.0: 0.84, 1.0: 0.82, 2.0: 0.80},
    "com_height_max_m": {0.0: 0.92, 1.0: 0.90, 2.0: 0.85},
    "grf_peak_bw": "1.45–1.55 (433 N at 0 m/s … 462 N at 1.8 m/s, m ≈ 31 kg)",
    "stance_force_profile": "double hump, ≈ 0 at mid single stance up to 1.5 m/s",
}


def summarize(lib, n_fine: int = 2000) -> dict:
    """{speed string: {key: value}} for every library speed."""
    out = {}
    ph = np.arange(n_fine) / n_fine
    bw = lib.robot_mass * lib.gravity
    for i, v in enumerate(lib.speeds):
        ref = lib.evaluate(np.full(n_fine, v), ph)
        com_z = ref.base_z + lib.com_offset[2]
        F = ref.F_ref / bw
        mag = np.linalg.norm(F, axis=-1)
        td, lo = lib.events[i, 0], lib.events[i, 1]
        stance_len = (lo - td) % 1.0
        q = (td + stance_len * np.linspace(0, 1, 21)) % 1.0
        q[-1] = (lo - 1e-9) % 1.0
        prof = np.linalg.norm(lib.evaluate(np.full(21, v), q).F_ref, axis=-1)[:, 0] / bw
        feet = lib.gaits["feet"][i]
        out[f"{v:.1f}"] = dict(
            period_s=float(lib.periods[i]),
            double_support_fraction=float(lib.ds_fractions[i]),
            step_length_m=float(feet[1, 0] - feet[0, 0]),
            com_height_min_m=float(com_z.min()), com_height_max_m=float(com_z.max()),
            grf_peak_bw=float(mag.max()),
            mean_vertical_force_bw=float(F[..., 2].sum(-1).mean()),
            stance_force_profile=[float(x) for x in prof / mag[:, 0].max()])
    return out


def _auth(key, v):
    a = AUTHORS.get(key)
    if isinstance(a, dict) and v in a:
        return a[v]
    return None


def format_table(summary: dict) -> str:
    """Text table: ours | authors' where known."""
    lines = []
    hdr = (f"{'v':>4} | {'period s':>13} | {'DS frac':>11} | {'step m':>11} | "
           f"{'CoM min m':>11} | {'CoM max m':>11} | {'peak BW':>7} | {'mean Fz':>7} | "
           f"stance |F|/peak, TD→LO (every 2nd of 21)")
    lines.append(hdr)
    lines.append("-" * len(hdr))
    for vs, r in summary.items():
        v = float(vs)

        def cell(key, fmt):
            a = _auth(key, v)
            s = format(r[key], fmt)
            return f"{s} ({format(a, fmt)})" if a is not None else s
        prof = " ".join(f"{x:.2f}" for x in r["stance_force_profile"][::2])
        lines.append(f"{v:4.1f} | {cell('period_s', '.3f'):>13} | "
                     f"{cell('double_support_fraction', '.2f'):>11} | "
                     f"{cell('step_length_m', '.2f'):>11} | {cell('com_height_min_m', '.2f'):>11} | "
                     f"{cell('com_height_max_m', '.2f'):>11} | {r['grf_peak_bw']:7.2f} | "
                     f"{r['mean_vertical_force_bw']:7.3f} | {prof}")
    lines.append("")
    lines.append("(in parentheses: the authors' library, cassie-facts.md); authors' peak per-foot "
                 f"force {AUTHORS['grf_peak_bw']}; profile: {AUTHORS['stance_force_profile']}.")
    return "\n".join(lines)
