"""Initial states consistent with the reference (paper: "RL problem": the reference
phase and the base velocities are randomized each episode).

At a commanded speed v and phase: the motors at the reference joint angles
q_ref(v, phase) (the library's IK), the loop coordinates solved from the loop
closures (springs at rest), the pelvis level and heading forward, lowered so the
lower sole touches the floor, and the base velocity the reference's plus a random
disturbance.

Joint velocities (``env.init_joint_vel``; the paper is silent):

* ``reference``: the motors move as the reference does, q̇_ref = ∂q_ref/∂phase / T
  (central difference over the phase), the loop joints follow from the closures'
  velocity constraint, and the base has the reference's (ẋ, ẏ, ż). The stance foot
  then starts at rest on the ground (|v| ≲ 0.1 m/s at every speed).
* ``zero``: joints at rest and no lateral base velocity, so every foot starts moving
  with the pelvis: at 2 m/s the stance foot slides at 2 m/s. Runs saved before this
  option existed were trained this way.

All of it is one compiled function (:func:`initial_state_into`) writing into an
``mjData``: :meth:`InitialStates.sample` runs it on a scratch copy, and
:meth:`InitialStates.reset_envs` on the simulations of a
:class:`~tsloco.sim.batch.BatchLoop` directly, in parallel, followed by ``mj_forward``
(the environment's resets: no Python per simulation but the random draws).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numba
import numpy as np

from tsloco.dynamics.libmujoco import as_ptr, mj_forward, mj_resetDataKeyframe
from tsloco.dynamics.mujoco_closure import (MAX_ITER, check_closed, close_loops_into, closure_work,
                                            dependent_velocity_into)
from tsloco.dynamics.mujoco_compiled import LegLayout
from tsloco.jit import njit
from tsloco.references.library import SLICES, interpolate_into
from tsloco.references.table import BASE_VX, BASE_VZ, Q_MOTOR, RefTable
from tsloco.robot.state import RobotIndex
from tsloco.sim.batch import NBODY, NJNT, NQ, NSITE, NV, QPOS, QVEL, SITE_XPOS, XANCHOR, XAXIS, XMAT, XPOS, SimPointers

BASE_VY = SLICES["base_vy"].start
Q_MOTOR0 = Q_MOTOR.start  # the motor angles are channels Q_MOTOR0 … Q_MOTOR0 + 9
INIT_JOINT_VEL = ("reference", "zero")
PHASE_STEP = 1e-3  # of a period, for the central difference of q_ref
TOL = 1e-10  # m: loop residual of the closed configuration


class InitArrays(NamedTuple):
    """What :func:`initial_state_into` reads: the reference table (speeds × phases ×
    channels), its grid speeds and periods, the keyframe pose, the motors' qpos and dof
    addresses, the foot sites, the base-velocity disturbance's standard deviations, and
    the two switches."""

    table: np.ndarray
    speeds: np.ndarray
    periods: np.ndarray
    q_home: np.ndarray
    motor_qpos: np.ndarray
    motor_dof: np.ndarray
    foot_site: np.ndarray
    vel_std: np.ndarray
    reference_joint_vel: bool
    on_floor: bool


@njit
def initial_state_into(m_ptr, d_ptr, f, dims, speed, phase, noise, a, lay, w, row):
    """Reset ``mjData`` ``d_ptr`` (field addresses ``f``, model sizes ``dims`` as in
    :class:`~tsloco.sim.batch.SimPointers`) to keyframe 0 and write the initial state at
    ``speed`` and ``phase`` into its qpos and qvel (the module docstring's recipe;
    ``noise``: 6 standard normal draws for the base velocity). ``a``: :class:`InitArrays`;
    ``w``: a :class:`~tsloco.dynamics.mujoco_closure.ClosureWork`; ``row``: scratch
    (n_channels,). Returns the loop residual left (m)."""
    nq, nv, nbody, njnt, nsite = dims[NQ], dims[NV], dims[NBODY], dims[NJNT], dims[NSITE]
    qpos = numba.carray(as_ptr(f[QPOS]), (nq,))
    qvel = numba.carray(as_ptr(f[QVEL]), (nv,))
    xpos = numba.carray(as_ptr(f[XPOS]), (nbody, 3))
    xmat = numba.carray(as_ptr(f[XMAT]), (nbody, 9))
    site_xpos = numba.carray(as_ptr(f[SITE_XPOS]), (nsite, 3))
    xanchor = numba.carray(as_ptr(f[XANCHOR]), (njnt, 3))
    xaxis = numba.carray(as_ptr(f[XAXIS]), (njnt, 3))
    mj_resetDataKeyframe(m_ptr, d_ptr, 0)
    interpolate_into(a.table, a.speeds, speed, phase, row)
    qpos[:] = a.q_home
    for i in range(a.motor_qpos.shape[0]):
        qpos[a.motor_qpos[i]] = row[Q_MOTOR0 + i]
    worst = close_loops_into(m_ptr, d_ptr, qpos, xpos, xmat, xanchor, xaxis, lay, TOL, MAX_ITER, w)
    qvel[:] = 0.0  # the kinematics are now those of the closed qpos
    if a.reference_joint_vel:
        h = PHASE_STEP
        T = np.interp(speed, a.speeds, a.periods)
        after = np.empty(row.shape[0])
        before = np.empty(row.shape[0])
        interpolate_into(a.table, a.speeds, speed, (phase + h) % 1.0, after)
        interpolate_into(a.table, a.speeds, speed, (phase - h) % 1.0, before)
        for i in range(a.motor_dof.shape[0]):
            c = Q_MOTOR0 + i
            qvel[a.motor_dof[i]] = (after[c] - before[c]) / (2.0 * h * T)
        dependent_velocity_into(qvel, xpos, xmat, xanchor, xaxis, lay, w)
    if a.on_floor:
        lowest = np.inf
        for k in range(a.foot_site.shape[0]):
            lowest = min(lowest, site_xpos[a.foot_site[k], 2])
        qpos[2] -= lowest
        qvel[0] = row[BASE_VX]
        qvel[1] = row[BASE_VY] if a.reference_joint_vel else 0.0
        qvel[2] = row[BASE_VZ]
        qvel[3] = qvel[4] = qvel[5] = 0.0
        for i in range(6):
            qvel[i] += a.vel_std[i] * noise[i]
    return worst


@njit(nogil=True)
def reset_envs_into(lo, hi, models, data, fields, dims, envs, speeds, phases, noise, a, lay, worst):
    """:func:`initial_state_into` then ``mj_forward`` for the simulations ``envs[lo:hi]`` (their
    own mjModel ``models[e]``, mjData ``data[e]``, field addresses ``fields[e]``), without the
    GIL; ``speeds``, ``phases`` (len(envs),), ``noise`` (len(envs), 6); the residuals left go
    into ``worst``."""
    w = closure_work(lay, dims[NV])
    row = np.empty(a.table.shape[2])
    for j in range(lo, hi):
        e = envs[j]
        worst[j] = initial_state_into(models[e], data[e], fields[e], dims, speeds[j], phases[j], noise[j], a, lay,
                                      w, row)
        mj_forward(models[e], data[e])


class InitialStates:
    def __init__(self, m: mujoco.MjModel, reference: RefTable, base_vel_std, on_floor: bool = True,
                 joint_vel: str = "reference"):
        self.m, self.ref = m, reference
        self.d = mujoco.MjData(m)
        self.idx = RobotIndex.from_model(m)
        vel_std = np.asarray(base_vel_std, float)
        if vel_std.shape != (6,) or np.any(vel_std < 0):
            raise ValueError("env.init_base_vel_std must be 6 non-negative numbers (vx vy vz wx wy wz)")
        if joint_vel not in INIT_JOINT_VEL:
            raise ValueError(f"unknown env.init_joint_vel {joint_vel!r}; valid: {', '.join(INIT_JOINT_VEL)}")
        self.on_floor, self.joint_vel = on_floor, joint_vel
        self.arrays = InitArrays(np.ascontiguousarray(reference.table), np.asarray(reference.speeds, float),
                                 np.asarray(reference.periods, float), m.key_qpos[0].copy(),
                                 self.idx.motor_qpos.astype(np.int64), self.idx.motor_dof.astype(np.int64),
                                 self.idx.foot_site.astype(np.int64), vel_std, joint_vel == "reference",
                                 bool(on_floor))
        self.layout = LegLayout.from_model(m)
        self.work = closure_work(self.layout, m.nv)
        self._scratch = SimPointers.of(m, [self.d])
        self._row = np.empty(reference.table.shape[2])

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """The 6 standard normal draws of one episode's base-velocity disturbance (none
        off the floor)."""
        return rng.standard_normal(6) if self.on_floor else np.zeros(6)

    def sample(self, speed: float, phase: float, rng: np.random.Generator):
        """(qpos, qvel) for an episode starting at ``phase`` with command ``speed``."""
        sims = self._scratch
        worst = initial_state_into(sims.model, sims.data[0], sims.fields[0], sims.dims, float(speed),
                                   float(phase), self.draw(rng), self.arrays, self.layout, self.work, self._row)
        check_closed(worst, TOL)
        return self.d.qpos.copy(), self.d.qvel.copy()

    def reset_envs(self, loop, envs, speeds, phases, noise) -> None:
        """Put ``loop``'s simulations ``envs`` into their initial states (mjData reset to
        the keyframe, the state written, ``mj_forward``), in parallel on the loop's
        threads; ``noise``: (len(envs), 6) from :meth:`draw`. The loop's own per-episode
        state (delay lines, phase) is the caller's (:meth:`BatchLoop.restart`)."""
        envs = np.asarray(envs, np.int64)
        worst = np.empty(len(envs))
        loop.in_threads(reset_envs_into, len(envs), loop.sims.models, loop.sims.data, loop.sims.fields, loop.sims.dims, envs,
                        np.asarray(speeds, float), np.asarray(phases, float), np.asarray(noise, float).reshape(-1, 6),
                        self.arrays, self.layout, worst)
        check_closed(worst.max(initial=0.0), TOL)
