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

from tsloco.dynamics.core import Partition, ReducedDynamics, reduce, velocity_map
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
        dq[part.ind[16:]] = rng.uniform(-1, 1, 2)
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
    v_known[:6] *= 0.5
    if not rod_spin:
        v_known[np.isin(known, part.ind[16:])] = 0.0
    return q, P @ (scale * v_known)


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
