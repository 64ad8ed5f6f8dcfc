"""Random loop-consistent Cassie states for the tests (docs/model-and-control.md, "Robot model for control").

:func:`random_state` draws a state around the ``home`` pose that satisfies the four
loop closures exactly, in position (Newton on the loop residual) and in velocity
(Jc · qvel = 0): what the dynamics backends, the controllers and the estimator
read-out are compared at.
"""

from __future__ import annotations

import mujoco
import numpy as np

from tsloco.dynamics.core import Partition, velocity_map
from tsloco.dynamics.mujoco_backend import close_loops_mujoco, loop_equalities, loop_residual
from tsloco.robot.state import RobotIndex

BASE = 6  # free-joint dofs at the start of the reduced order: base 6, motors 10, rod spins 2
ROD_SPINS = slice(BASE + 10, None)  # the achilles rods' spins, last in the reduced order (Partition.ind)


def random_state(m: mujoco.MjModel, rng: np.random.Generator, scale: float = 1.0,
                 spring_deflection: float = 0.05, rod_spin: bool = True):
    """A random loop-consistent (qpos, qvel) around the ``home`` pose.

    Base pose, motors, rod spins, shin and heel springs are drawn at random; the
    rod's other rotations, tarsus, crank and plantar rod are solved from the loops
    (MuJoCo kinematics). Velocities: random independent velocities and spring rates,
    dependent ones from the loop Jacobian, so Jc · qvel = 0. ``rod_spin=False``
    leaves the (unobservable) achilles-rod spin and its rate at zero.
    """
    part = Partition.from_model(m)
    idx = RobotIndex.from_model(m)
    q = m.key_qpos[0].copy()
    q[0:3] += scale * rng.uniform([-0.5, -0.5, -0.1], [0.5, 0.5, 0.1])
    axis = rng.normal(size=3)
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, axis / np.linalg.norm(axis), scale * rng.uniform(-0.3, 0.3))
    q[3:7] = quat
    lo, hi = m.jnt_range[[m.dof_jntid[dof] for dof in idx.motor_dof]].T
    half = (hi - lo) / 2
    q[idx.motor_qpos] = np.clip(q[idx.motor_qpos] + scale * rng.uniform(-0.3, 0.3, 10) * half,
                                lo + 0.05, hi - 0.05)
    dq = np.zeros(m.nv)
    if rod_spin:
        dq[part.ind[ROD_SPINS]] = rng.uniform(-1, 1, 2)
    dq[part.spring] = rng.uniform(-spring_deflection, spring_deflection, len(part.spring))
    mujoco.mj_integratePos(m, q, dq, 1.0)
    q = close_loops_mujoco(m, q, part.dep)
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    _, Jc = loop_residual(m, d, loop_equalities(m))
    known = np.sort(np.concatenate([part.ind, part.spring]))
    P = velocity_map(Jc, known, part.dep, m.nv)
    v_known = rng.normal(size=len(known))
    v_known[:BASE] *= 0.5
    if not rod_spin:
        v_known[np.isin(known, part.ind[ROD_SPINS])] = 0.0
    return q, P @ (scale * v_known)
