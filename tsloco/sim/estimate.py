"""The state estimator's error: what the controller and the policy read instead of the truth.

On the robot the policy and the 2 kHz controller read one state estimator (paper, "RL
problem": what is measurable). With ``randomize.obs_noise`` (:mod:`tsloco.env.sensors`)
that estimate is the simulator's state plus an error drawn every policy step and held
over its 50 ticks:

- added to the motor and passive-joint positions (``dq``, (N, nq); zero elsewhere),
- added to the base linear and angular velocities and the joint velocities (``dv``, (N, nv)),
- the orientation error as a small rotation in the pelvis frame (``rot``, (N, 4), w x y z):
  q̂ = q ⊗ rot.

Every tick the compiled loop writes the estimate into the controller's own ``mjData``
(:attr:`tsloco.sim.batch.SimPointers.ctrl_data`, of the nominal model) and computes its
kinematics, centres of mass and mass matrix from it; the policy's observation is read from
the same ``mjData`` (:meth:`tsloco.sim.batch.BatchLoop.write_estimates` at the end of a step),
with ``randomize.obs_delay`` of the state some ticks before the step's end. A zero error and
``rot = (1, 0, 0, 0)`` give the true state bit for bit.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from tsloco.jit import njit


class Estimate(NamedTuple):
    """The estimator's error per simulation, held over a policy step (module docstring), and
    the observation's latency: ``late`` (N,) ticks before a step's end the loop keeps the true
    state in ``seen_q``, ``seen_v`` (N, nq), (N, nv), which the observation then reads (0: the
    state at the step's end). ``on``: whether the loop reads any of it (then the controller
    has its own ``mjData``)."""

    on: bool
    dq: np.ndarray
    dv: np.ndarray
    rot: np.ndarray
    late: np.ndarray
    seen_q: np.ndarray
    seen_v: np.ndarray

    @classmethod
    def zeros(cls, n: int, nq: int, nv: int, on: bool = False) -> "Estimate":
        rot = np.zeros((n, 4))
        rot[:, 0] = 1.0
        return cls(on, np.zeros((n, nq)), np.zeros((n, nv)), rot, np.zeros(n, np.int64), np.zeros((n, nq)),
                   np.zeros((n, nv)))


@njit(inline="always")
def estimate_into(c_qpos, c_qvel, qpos, qvel, dq, dv, rot):
    """The estimated state ``c_qpos``, ``c_qvel`` of the true ``qpos``, ``qvel`` and one
    simulation's error ``dq``, ``dv``, ``rot`` (:class:`Estimate`)."""
    for i in range(qpos.shape[0]):
        c_qpos[i] = qpos[i] + dq[i]
    w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
    a, b, c, d = rot[0], rot[1], rot[2], rot[3]
    c_qpos[3] = w * a - x * b - y * c - z * d
    c_qpos[4] = w * b + x * a + y * d - z * c
    c_qpos[5] = w * c - x * d + y * a + z * b
    c_qpos[6] = w * d + x * c - y * b + z * a
    for i in range(qvel.shape[0]):
        c_qvel[i] = qvel[i] + dv[i]

