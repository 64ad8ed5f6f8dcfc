"""The golden trajectories of ``randomize=none`` (``tests/data/golden_randomize_none.npz``).

Three simulations per action space, the default reference library and recipe, 30 policy
steps of seeded random residuals (episodes end and restart inside them), written from the
code before the per-simulation models of ``randomize=dynamics`` existed. The test
(``tests/test_randomize.py``) replays them: bit for bit on the CPU that wrote them, to
1e-9 elsewhere (numba compiles for the host CPU; its instruction choice may round the
last bits differently).

    python tests/golden.py --write     # only to regenerate, after checking why they differ
"""

from __future__ import annotations

import os
import sys

import numpy as np

PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "golden_randomize_none.npz")
ACTIONS = ("task", "joint", "task_ik")
STEPS, ENVS, SEED = 30, 3, 11


def host_cpu() -> str:
    import llvmlite.binding as llvm

    return llvm.get_host_cpu_name()


def trajectory(action: str, overrides=()) -> dict[str, np.ndarray]:
    """Per policy step: every simulation's qpos and qvel, the observation, reward and done."""
    from tsloco.config import compose, make_env

    env = make_env(compose("train", [f"action={action}", f"env.num_envs={ENVS}", "env.workers=1",
                                     *overrides]), seed=SEED)
    rng = np.random.default_rng(SEED)
    out = {k: [] for k in ("qpos", "qvel", "obs", "reward", "done")}
    for _ in range(STEPS):
        obs, reward, terminated, time_out, _ = env.step_numpy(rng.uniform(-0.5, 0.5, (ENVS, 10)))
        out["qpos"].append([d.qpos.copy() for d in env.loop.datas])
        out["qvel"].append([d.qvel.copy() for d in env.loop.datas])
        out["obs"].append(obs)
        out["reward"].append(reward)
        out["done"].append(terminated | time_out)
    return {k: np.asarray(v) for k, v in out.items()}


def write(path: str = PATH) -> None:
    arrays = {f"{a}/{k}": v for a in ACTIONS for k, v in trajectory(a).items()}
    np.savez_compressed(path, cpu=np.array(host_cpu()), **arrays)


if __name__ == "__main__":
    if "--write" not in sys.argv[1:]:
        sys.exit(__doc__)
    write()
    print("wrote", PATH)
