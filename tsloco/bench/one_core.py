"""One-core timings of the benchmark trajectory (:mod:`tsloco.bench`): the compiled 2 kHz
loop against ``mujoco.rollout`` replaying its applied controls from the same state, and
the per-tick Python alternatives (compiled controller, numpy backend, Pinocchio)."""

from __future__ import annotations

import time

import mujoco
import mujoco.rollout
import numpy as np

from tsloco.env.cassie_env import TICKS
from tsloco.sim.batch import BatchLoop

STEPS = 20  # policy steps of the benchmark trajectory (0.5 s)
FRAME = "pelvis"  # the task-space frame training uses by default (action.frame)


def trajectory(loop: BatchLoop) -> tuple[np.ndarray, np.ndarray]:
    """The benchmark trajectory of the loop's one env: its applied controls and final qpos."""
    loop.reset(0)
    log = [loop.run(n_ticks=TICKS, log=True)["tau"][0] for _ in range(STEPS)]
    return np.concatenate(log) / loop.idx.gear, loop.datas[0].qpos.copy()


def time_controlled(loop: BatchLoop, final: np.ndarray) -> float:
    """Seconds for the trajectory by the compiled loop (one env)."""
    loop.reset(0)
    t = time.perf_counter()
    for _ in range(STEPS):
        loop.run(n_ticks=TICKS)
    dt = time.perf_counter() - t
    np.testing.assert_allclose(loop.datas[0].qpos, final, atol=1e-9)  # deterministic
    return dt


def keyframe_state(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """``d`` reset to the keyframe (the benchmark trajectory's start) and its full physics state."""
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, x0, spec)
    return x0


def bare_replay(loop: BatchLoop, ctrl: np.ndarray, final: np.ndarray):
    """A function timing ``mujoco.rollout`` replaying the controls from the same state (s)."""
    m = loop.m
    d = mujoco.MjData(m)
    x0 = keyframe_state(m, d)
    u = np.zeros((1, len(ctrl), m.nu))
    u[0][:, loop.idx.actuator] = ctrl

    def timed() -> float:
        t = time.perf_counter()
        state, _ = mujoco.rollout.rollout(m, d, x0[None], u)
        dt = time.perf_counter() - t
        qpos_end = state[0, -1, 1:1 + m.nq]  # FULLPHYSICS = [time, qpos, qvel, ...]
        if np.max(np.abs(qpos_end - final)) > 1e-6:
            raise RuntimeError("bare replay diverged from the controlled trajectory")
        return dt

    return timed


def controlled_vs_bare(loop: BatchLoop, reps: int) -> dict:
    """Controlled and bare timings of the same trajectory, alternating, ``reps`` pairs:
    best policy steps/s of each, and the ratio as the median over pairs (this machine's
    speed drifts by tens of percent between seconds; a pair shares the drift)."""
    ctrl, final = trajectory(loop)
    bare = bare_replay(loop, ctrl, final)
    pairs = [(time_controlled(loop, final), bare()) for _ in range(reps)]
    return {"controlled": STEPS / min(p[0] for p in pairs), "bare": STEPS / min(p[1] for p in pairs),
            "ratio": float(np.median([b / c for c, b in pairs])), "ctrl": ctrl}


def pinocchio_steps_per_s(seconds_steps: int = 4) -> float:
    """Task-space controller on the Pinocchio backend, Python per tick (hardware path)."""
    from tsloco.control.task_space import TaskSpaceController
    from tsloco.dynamics import PinocchioDynamics
    from tsloco.robot.model import robot_model
    from tsloco.references.table import F_REF, PHI, X_REF, RefTable
    from tsloco.sim.single import CassieSim

    sim = CassieSim("floor")
    dyn = PinocchioDynamics(robot_model())
    ctl = TaskSpaceController()
    ref = RefTable.standing(sim.m).evaluate(0.0, 0.0)
    x_ref, F_ref, phi = ref[X_REF].reshape(2, 3), ref[F_REF].reshape(2, 3), ref[PHI]
    est = sim.state()
    ctl.torque(dyn.compute(est), est, x_ref, F_ref, phi)  # compile outside the timing
    t = time.perf_counter()
    for _ in range(seconds_steps * TICKS):
        est = sim.state()
        sim.step(ctl.torque(dyn.compute(est), est, x_ref, F_ref, phi))
    return seconds_steps / (time.perf_counter() - t)


def python_loop_compiled_controller_steps_per_s(steps: int = 10) -> float:
    """The alternative to the whole-loop kernel: a Python loop per tick calling the same
    compiled controller (``controller_torque_into``, one workspace) between ``mj_step1`` and
    ``mj_step2``."""
    from tsloco.control.gains import Gains
    from tsloco.sim.actuator import actuate
    from tsloco.control.laws import TASK, ControlGains, controller_torque_into, controller_work
    from tsloco.dynamics.mujoco_compiled import LegLayout, MjArrays
    from tsloco.references.table import RefTable
    from tsloco.sim.single import CassieSim

    sim = CassieSim("floor")
    m, d, idx, g = sim.m, sim.d, sim.idx, Gains()
    lay, gains = LegLayout.from_model(m, FRAME), ControlGains.from_gains(g)
    work = controller_work(lay)
    row = RefTable.standing(m).evaluate(0.0, 0.0)
    data = MjArrays.of(d)
    res = np.zeros(10)
    buf, head = np.zeros((sim.actuator.cfg.delay_ticks + 1, 10)), 0

    def tick():
        nonlocal head
        mujoco.mj_step1(m, d)
        q, qd = d.qpos[idx.motor_qpos], d.qvel[idx.motor_dof]
        controller_torque_into(TASK, q, qd, row, res, data, lay, gains, work)
        applied, head = actuate(work.tau, qd, idx.torque_limit, idx.max_speed, buf, head, True)
        d.ctrl[idx.actuator] = applied / idx.gear
        mujoco.mj_step2(m, d)

    tick()
    t = time.perf_counter()
    for _ in range(steps * TICKS):
        tick()
    return steps / (time.perf_counter() - t)


def python_loop_numpy_steps_per_s(steps: int = 4) -> float:
    """Task space with the numpy MuJoCo backend (``MujocoDynamics``) per tick."""
    from tsloco.control.task_space import TaskSpaceController
    from tsloco.dynamics import MujocoDynamics
    from tsloco.references.table import F_REF, PHI, X_REF, RefTable
    from tsloco.sim.single import CassieSim

    sim = CassieSim("floor")
    dyn, ctl = MujocoDynamics(sim.m, sim.d), TaskSpaceController()
    ref = RefTable.standing(sim.m).evaluate(0.0, 0.0)
    x_ref, F_ref, phi = ref[X_REF].reshape(2, 3), ref[F_REF].reshape(2, 3), ref[PHI]
    ctl.torque(dyn.compute(), sim.state(), x_ref, F_ref, phi)
    t = time.perf_counter()
    for _ in range(steps * TICKS):
        mujoco.mj_forward(sim.m, sim.d)
        sim.step(ctl.torque(dyn.compute(), sim.state(), x_ref, F_ref, phi))
    return steps / (time.perf_counter() - t)
