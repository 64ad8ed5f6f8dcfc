"""Test setup: offline machines get the Cassie model from ../shared/menagerie."""

import os
import pathlib

import numpy as np
import pytest

_SHARED = pathlib.Path(__file__).resolve().parents[2] / "shared" / "menagerie"
if "MENAGERIE_ROOT" not in os.environ and _SHARED.is_dir():
    os.environ["MENAGERIE_ROOT"] = str(_SHARED)


@pytest.fixture(scope="session")
def robot():
    from tsloco.robot.model import robot_model

    return robot_model()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def pytest_collection_finish(session):
    """Compile the 2 kHz loop before the first test, once per checkout.

    numba caches the compiled kernels in ``tsloco/**/__pycache__``; a fresh clone compiles
    them in whichever test first steps a simulation, which takes minutes on 2 busy cores and
    counts against that test's timeout (``pyproject.toml``). Compiling here, outside every
    test, keeps the timeouts about the tests. Nothing happens once the cache exists, nor when
    no test will run (``--collect-only``, an empty selection).
    """
    if session.config.option.collectonly or not session.items:
        return
    root = pathlib.Path(__file__).resolve().parents[1] / "tsloco" / "sim" / "__pycache__"
    if any(root.glob("batch._run_sim-*.nbi")) or os.environ.get("NUMBA_DISABLE_JIT") == "1":
        return
    import subprocess
    import sys
    import time

    from tsloco.env.gym_env import CassieGymEnv

    t0 = time.perf_counter()
    print("\ncompiling the 2 kHz loops once (numba, cached in tsloco/**/__pycache__) ...", flush=True)
    # joint space and task residuals through IK in a second process, beside task space here
    # (numba holds the GIL while it compiles): on 2 cores about the longest, not the sum
    other = subprocess.Popen([sys.executable, "-m", "tsloco.env.warmup", "--serial", "joint", "task_ik"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    env = CassieGymEnv(action="task")
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    other.wait()
    print(f"compiled in {time.perf_counter() - t0:.0f} s", flush=True)
