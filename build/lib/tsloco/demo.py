"""A short simulation demo: Cassie on the floor under the paper's controllers with
zero residuals and a standing reference (feet under the hips as in ``home``,
F_ref = half the body weight per foot, φ = 1), until it falls or ``--seconds``.

``python -m tsloco.demo [--seconds S] [--action task|joint]`` prints the pelvis
height every 0.25 s and how long Cassie stayed up (base height ≥ ``env.fall_height``,
0.6 m, the paper's termination). Without a policy nothing balances the robot: this is the
baseline the learned residuals improve on.
"""

from __future__ import annotations

import argparse

from tqdm import tqdm

from tsloco.env.cassie_env import TICK_DT, TICKS, EnvConfig
from tsloco.sim.batch import ACTIONS, BatchLoop

POLICY_HZ = 1.0 / (TICKS * TICK_DT)  # 40 Hz


def fall_height() -> float:
    """The training environment's termination height (m, ``env.fall_height``)."""
    return float(EnvConfig().fall_height)


def stand(action: str, seconds: float, verbose: bool = True) -> float:
    """Seconds Cassie stays up (capped at ``seconds``)."""
    loop = BatchLoop(1, action, "floor", threads=1)
    d = loop.datas[0]
    floor = fall_height()
    steps = int(round(seconds * POLICY_HZ))
    for k in tqdm(range(steps), desc=f"{action} space, standing", unit="step", disable=not verbose):
        loop.run(n_ticks=TICKS)
        t = (k + 1) / POLICY_HZ
        if verbose and (k + 1) % 10 == 0:
            tqdm.write(f"t={t:5.2f} s  pelvis x={d.qpos[0]:+.3f} z={d.qpos[2]:.3f} m")
        if d.qpos[2] < floor or not loop.alive[0]:
            return t
    return seconds


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--action", choices=ACTIONS, default="task")
    args = ap.parse_args(argv)
    up = stand(args.action, args.seconds)
    verdict = "still standing" if up >= args.seconds else f"fell (base height < {fall_height():g} m)"
    print(f"{args.action} space, zero residuals: {verdict} after {up:.3f} s")


if __name__ == "__main__":
    main()
