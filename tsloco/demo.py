"""A short simulation demo: Cassie standing on the floor under joint PD (2 s at 2 kHz).

``python -m tsloco.demo [--seconds S] [--variant floor|hung|held]`` prints the pelvis
height and the measured ground reaction forces. (Later issues replace the README's
main command with a short training run.)
"""

from __future__ import annotations

import argparse

import numpy as np
from tqdm import tqdm

from tsloco.model import VARIANTS
from tsloco.sim import CassieSim


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--variant", choices=VARIANTS, default="floor")
    args = ap.parse_args(argv)
    sim = CassieSim(args.variant)
    q0 = sim.m.key_qpos[0][sim.idx.motor_qpos]
    kp = np.array([300, 300, 300, 300, 100] * 2, float)  # stiff joint PD around the home pose
    kd = kp / 10
    ticks = int(round(args.seconds / sim.dt))
    for t in tqdm(range(ticks), desc="simulating", unit="tick", mininterval=0.5):
        s = sim.state()
        sim.step(kp * (q0 - s.motor_pos) - kd * s.motor_vel)
        if (t + 1) % int(0.5 / sim.dt) == 0:
            grf = sim.grf()
            tqdm.write(f"t={(t + 1) * sim.dt:4.2f} s  pelvis z={sim.d.qpos[2]:.3f} m  "
                       f"GRF z L={grf[0, 2]:6.1f} N R={grf[1, 2]:6.1f} N  (m g = {sim.robot_weight:.1f} N)")


if __name__ == "__main__":
    main()
