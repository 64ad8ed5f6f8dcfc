"""MuJoCo backend: independent-coordinate dynamics from a live ``mjData`` (fast path).

Reads what ``mj_step1``/``mj_forward`` already computed (mass matrix, bias and
passive forces, body poses) and adds the few Jacobians it needs. The quantities are
the robot's own (a weld in the hung/held variants is not part of the robot model).
The Pinocchio backend (:mod:`tsloco.dynamics.pinocchio_backend`) computes the same
from the estimated state alone; tests prove they agree.
"""

from __future__ import annotations

import mujoco
import numpy as np

from tsloco.dynamics.core import Partition, ReducedDynamics, reduce
from tsloco.dynamics.closure import close_loops
from tsloco.robot.state import RobotIndex, task_frame_rotation, task_frame_velocity

GRAVITY = 9.81


def loop_equalities(m: mujoco.MjModel) -> np.ndarray:
    """Ids of the 4 ``connect`` equalities (the loops), in model order."""
    ids = np.array([i for i in range(m.neq) if m.eq_type[i] == mujoco.mjtEq.mjEQ_CONNECT])
    if len(ids) != 4:
        raise ValueError(f"expected 4 loop-closure equalities, found {len(ids)}")
    return ids


def loop_residual(m: mujoco.MjModel, d: mujoco.MjData, eqs: np.ndarray):
    """c = p1 − p2 (12,) and Jc (12 × nv) of the loops; kinematics must be current."""
    c = np.empty(3 * len(eqs))
    Jc = np.empty((3 * len(eqs), m.nv))
    j1, j2 = np.empty((3, m.nv)), np.empty((3, m.nv))
    for k, e in enumerate(eqs):
        b1, b2 = m.eq_obj1id[e], m.eq_obj2id[e]
        p1 = d.xpos[b1] + d.xmat[b1].reshape(3, 3) @ m.eq_data[e, 0:3]
        p2 = d.xpos[b2] + d.xmat[b2].reshape(3, 3) @ m.eq_data[e, 3:6]
        mujoco.mj_jac(m, d, j1, None, p1, b1)
        mujoco.mj_jac(m, d, j2, None, p2, b2)
        c[3 * k:3 * k + 3] = p1 - p2
        Jc[3 * k:3 * k + 3] = j1 - j2
    return c, Jc


def close_loops_mujoco(m: mujoco.MjModel, qpos: np.ndarray, unknown: np.ndarray,
                       tol: float = 1e-12, data: mujoco.MjData | None = None) -> np.ndarray:
    """qpos with the loops closed exactly, moving only the ``unknown`` dofs.

    ``data``: a scratch ``MjData`` to reuse (its state is overwritten).
    """
    d = mujoco.MjData(m) if data is None else data
    eqs = loop_equalities(m)

    def residual(q):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)  # mj_jac needs cdof
        return loop_residual(m, d, eqs)

    def integrate(q, dv):
        q = q.copy()
        mujoco.mj_integratePos(m, q, dv, 1.0)
        return q

    return close_loops(qpos.copy(), unknown, residual, integrate, m.nv, tol)


class MujocoDynamics:
    """Reduced dynamics read from a simulator's ``mjData`` (kinematics current).

    ``compute()`` expects ``mj_step1`` or ``mj_forward`` to have run on ``d`` (it uses
    xpos/xmat, the inertia ``d.M`` and qfrc_bias/qfrc_passive).
    """

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData):
        self.m, self.d = m, d
        self.part = Partition.from_model(m)
        self.idx = RobotIndex.from_model(m)
        self.eqs = loop_equalities(m)
        self.robot_mass = float(m.body_subtreemass[self.idx.pelvis_body])
        self._M = np.zeros((m.nv, m.nv))
        self._jc = np.zeros((3, m.nv))
        self._jf = np.zeros((6, m.nv))
        self._jp = np.zeros((3, m.nv))

    def gravity(self) -> np.ndarray:
        """G(q) = m g ∂z_com/∂q (exact: potential energy is m g z_com)."""
        mujoco.mj_jacSubtreeCom(self.m, self.d, self._jc, self.idx.pelvis_body)
        return self.robot_mass * GRAVITY * self._jc[2].copy()

    def compute(self, state=None, frame: str = "heading") -> ReducedDynamics:
        """``frame``: the task-space frame of x, ẋ, J and Λ (``tsloco.robot.TASK_FRAMES``)."""
        m, d, idx = self.m, self.d, self.idx
        mujoco.mj_fullM(m, d, self._M)
        G = self.gravity()
        _, Jc = loop_residual(m, d, self.eqs)
        pel = d.xpos[idx.pelvis_body]
        for k, s in enumerate(idx.foot_site):
            mujoco.mj_jacSite(m, d, self._jf[3 * k:3 * k + 3], None, s)
        mujoco.mj_jacBody(m, d, self._jp, None, idx.pelvis_body)
        R = task_frame_rotation(d.qpos[3:7], frame)
        x = (d.site_xpos[idx.foot_site] - pel) @ R
        w_world = d.xmat[idx.pelvis_body].reshape(3, 3) @ d.qvel[3:6]
        xd = np.vstack([task_frame_velocity(R, (self._jf[3 * k:3 * k + 3] - self._jp) @ d.qvel,
                                            d.site_xpos[s] - pel, w_world, frame)
                        for k, s in enumerate(idx.foot_site)])
        return reduce(self.part, self._M, d.qfrc_bias.copy(), G, d.qfrc_passive.copy(), Jc,
                      self._jf, self._jp, R, x, xd)
