"""Joint references by offline inverse kinematics (paper: "References").

Paper: "Joint-space baseline" — joint references are derived offline by inverse
kinematics of the same reference motions. The IK runs on Pinocchio's Cassie model
(``tsloco.dynamics.pinocchio_backend``) and respects the closed loops: at every
Gauss–Newton iterate the loop-dependent coordinates (achilles-rod orientation,
tarsus, foot crank, plantar rod) are solved from the loop-closure constraints with
the springs (shin, heel spring) at rest, and the task Jacobian is projected onto the
independent coordinates with Γ (``tsloco.dynamics.core.velocity_map``).

Per leg, 4 unknown motors (hip roll, hip pitch, knee, foot) meet 4 conditions: the
sole site at the reference position relative to the pelvis origin (3) and the sole
flat in pitch (its x axis horizontal, 1); hip yaw is 0 (feet face ahead). The pelvis
is upright at the origin (the reference's heading frame). The result is checked
against MuJoCo forward kinematics in the tests (sole sites within 2 mm).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from tsloco.dynamics.core import Partition, velocity_map
from tsloco.dynamics.closure import close_loops
from tsloco.dynamics.pinocchio_backend import LWA, PinocchioDynamics
from tsloco.robot.state import RobotIndex


class IKError(RuntimeError):
    """The IK did not reach the foot references."""


class CassieIK:
    """Foot positions (pelvis-relative, 2 × 3) → the 10 motor angles, loops closed."""

    def __init__(self, robot: mujoco.MjModel):
        self.mj = robot
        self.pd = PinocchioDynamics(robot)
        self.model, self.data = self.pd.model, self.pd.data
        self.part = Partition.from_model(robot)
        self.idx = RobotIndex.from_model(robot)
        q = robot.key_qpos[0].copy()
        q[0:3], q[3:7] = 0.0, (1.0, 0.0, 0.0, 0.0)
        for dof in self.part.spring:  # springs at their rest position
            a = robot.jnt_qposadr[robot.dof_jntid[dof]]
            q[a] = robot.qpos_spring[a]
        self.q0_mj = q
        self.q = self.pd.to_pin_q(q)
        # unknown motors per leg: roll, pitch, knee, foot (hip yaw held at 0)
        self.unknown = np.array([self.idx.motor_dof[i] for i in (0, 2, 3, 4, 5, 7, 8, 9)])
        self.cols = np.array([int(np.flatnonzero(self.part.ind == u)[0]) for u in self.unknown])
        self.yaw_qpos = self.idx.motor_qpos[[1, 6]]
        self.motor_q = self.idx.motor_qpos
        lo, hi = robot.jnt_range[robot.dof_jntid[self.idx.motor_dof]].T
        self.motor_range = (lo, hi)

    def reset(self):
        """Warm start from the standing pose again."""
        self.q = self.pd.to_pin_q(self.q0_mj)

    def _close(self, q):
        integ = lambda q, dv: pin.integrate(self.model, q, dv)
        return close_loops(q, self.part.dep, self.pd._loops, integ, self.model.nv, tol=1e-12)

    def _residual(self, q, target):
        """(r (8,), J (8 × 8)) at loop-consistent q: position and sole-pitch errors."""
        _, Jc = self.pd._loops(q)  # also runs kinematics + joint Jacobians at q
        G = velocity_map(Jc, self.part.ind, self.part.dep, self.model.nv)  # springs: zero rows
        cols = self.cols
        r, J = np.empty(8), np.empty((8, 8))
        for k, f in enumerate(self.pd.foot_frames):
            oMf = self.data.oMf[f]
            Jf = pin.getFrameJacobian(self.model, self.data, f, LWA) @ G[:, cols]
            r[4 * k:4 * k + 3] = oMf.translation - target[k]
            J[4 * k:4 * k + 3] = Jf[:3]
            a = oMf.rotation[:, 0]  # sole x axis in the world
            r[4 * k + 3] = a[2]
            J[4 * k + 3] = a[1] * Jf[3] - a[0] * Jf[4]  # d(a_z) = (ω × a)_z
        return r, J

    def solve(self, target: np.ndarray, tol: float = 1e-9, max_iter: int = 30) -> np.ndarray:
        """Motor angles (10,) placing the sole sites at ``target`` (2 × 3, pelvis frame).

        Warm-starts from the previous solution (call along a trajectory).
        """
        q = self.q.copy()
        q[self.yaw_qpos] = 0.0
        q = self._close(q)
        for _ in range(max_iter):
            r, J = self._residual(q, target)
            if np.max(np.abs(r)) < tol:
                break
            step = np.linalg.solve(J, -r)
            dv = np.zeros(self.model.nv)
            dv[self.unknown] = np.clip(step, -0.3, 0.3)
            q = self._close(pin.integrate(self.model, q, dv))
        else:
            r, _ = self._residual(q, target)
            if np.max(np.abs(r)) > 1e-6:
                raise IKError(f"IK residual {np.max(np.abs(r)):.3g} after {max_iter} iterations "
                              f"(target {np.round(target, 4).tolist()})")
        self.q = q
        return self.pd.to_mj_q(q)[self.motor_q]

    def full_qpos(self, motors: np.ndarray) -> np.ndarray:
        """MuJoCo qpos (pelvis at the origin) of the last solution (after :meth:`solve`)."""
        q = self.pd.to_mj_q(self.q)
        q[self.motor_q] = motors
        return q


def mujoco_feet(m: mujoco.MjModel, motors: np.ndarray, d: mujoco.MjData | None = None) -> np.ndarray:
    """Sole sites relative to the pelvis (2 × 3) by MuJoCo FK of the 10 motor angles.

    The pelvis is upright at the origin, springs at rest, and the loop coordinates are
    solved with MuJoCo's own kinematics (independent of the Pinocchio IK).
    """
    from tsloco.dynamics.mujoco_backend import close_loops_mujoco

    idx, part = RobotIndex.from_model(m), Partition.from_model(m)
    q = m.key_qpos[0].copy()
    q[0:3], q[3:7] = 0.0, (1.0, 0.0, 0.0, 0.0)
    for dof in part.spring:
        a = m.jnt_qposadr[m.dof_jntid[dof]]
        q[a] = m.qpos_spring[a]
    q[idx.motor_qpos] = motors
    q = close_loops_mujoco(m, q, part.dep)
    d = d or mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    return d.site_xpos[idx.foot_site] - d.xpos[idx.pelvis_body]
