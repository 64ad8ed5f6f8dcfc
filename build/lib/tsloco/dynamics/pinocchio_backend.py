"""Pinocchio backend: the hardware path, from the estimated state alone.

The model is Pinocchio's own, parsed from the same Menagerie MJCF
(``cassie.xml``); tsloco's sole sites and the loop anchors are added as frames.
Every call reconstructs the full configuration from what Cassie's estimator
provides (base pose and velocity, motor and shin/tarsus encoders): the unmeasured
loop coordinates (rod orientation, heel spring, foot crank, plantar rod) are solved
from the loop-closure constraints with Pinocchio kinematics, warm-started from the
previous call. The achilles-rod spin is unobservable and irrelevant (no constraint
or foot position depends on it); it is kept at its last value.

Conventions (shared facts note): Pinocchio's quaternions are x, y, z, w and its
free-flyer linear velocity is in the base frame. Results are converted to MuJoCo's
velocity coordinates (world linear, pelvis-frame angular) with v_pin = T v_mj,
T = diag(Rᵀ, I): M = Tᵀ M_pin T, J = J_pin T, h = Tᵀ rnea(q, v_pin, Ṫ v_mj).
"""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pinocchio as pin

from tsloco.dynamics.core import Partition, ReducedDynamics, reduce, velocity_map
from tsloco.dynamics.closure import close_loops
from tsloco.dynamics.mujoco_backend import loop_equalities
from tsloco.robot.model import ModelNotFoundError, cassie_spec
from tsloco.robot.state import EstimatedState, RobotIndex, task_frame_rotation, task_frame_velocity

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _cassie_xml() -> str:
    cassie_spec()  # raises a clear error (naming MENAGERIE_ROOT) if the model is missing
    import mujoco_menagerie

    path = os.path.join(str(mujoco_menagerie.get("agility_cassie").path()), "cassie.xml")
    if not os.path.exists(path):
        raise ModelNotFoundError(f"{path} not found (check MENAGERIE_ROOT)")
    return path


def _se3(pos, quat_wxyz) -> pin.SE3:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat_wxyz, float))
    return pin.SE3(R.reshape(3, 3), np.asarray(pos, float))


class PinocchioDynamics:
    """Reduced dynamics of Cassie computed by Pinocchio from an :class:`EstimatedState`.

    ``robot`` is tsloco's compiled MuJoCo robot model (``tsloco.robot.model.robot_model()``):
    it supplies the names, tsloco's sole-site placements, the loop anchors, and the
    passive spring/damper parameters (Pinocchio does not import spring stiffness).
    """

    def __init__(self, robot: mujoco.MjModel):
        self.mj = robot
        self.model = pin.buildModelFromMJCF(_cassie_xml())
        if self.model.nq != robot.nq or self.model.nv != robot.nv:
            raise ValueError("Pinocchio and MuJoCo Cassie models differ in size")
        self.data = self.model.createData()
        self.part = Partition.from_model(robot)
        self.idx = RobotIndex.from_model(robot)
        self.foot_frames = [self._add_frame(robot.site(int(s)).name, robot.site_bodyid[s],
                                            robot.site_pos[s], robot.site_quat[s])
                            for s in self.idx.foot_site]
        self.anchor_frames = []
        for e in loop_equalities(robot):
            for j, b in ((0, robot.eq_obj1id[e]), (1, robot.eq_obj2id[e])):
                self.anchor_frames.append(self._add_frame(
                    f"loop{e}-anchor{j}", b, robot.eq_data[e, 3 * j:3 * j + 3], [1, 0, 0, 0]))
        self.data = self.model.createData()
        self.damping = robot.dof_damping.copy()
        self.stiff_q = np.array([robot.jnt_qposadr[robot.dof_jntid[i]] for i in self.part.spring])
        self.stiffness = robot.jnt_stiffness[robot.dof_jntid[self.part.spring]]
        self.spring_ref = robot.qpos_spring[self.stiff_q]
        self.ball_q = [int(robot.jnt_qposadr[j]) for j in range(robot.njnt)
                       if robot.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL]
        self.q = self.to_pin_q(robot.key_qpos[0])  # warm start: the home pose
        self.q_mj = robot.key_qpos[0].copy()

    def _add_frame(self, name, body_id, pos, quat) -> int:
        body = self.model.getFrameId(self.mj.body(int(body_id)).name, pin.FrameType.BODY)
        parent = self.model.frames[body]
        frame = pin.Frame(name, parent.parentJoint, body, parent.placement * _se3(pos, quat),
                          pin.FrameType.OP_FRAME)
        return self.model.addFrame(frame)

    # --- conventions -------------------------------------------------------------
    def to_pin_q(self, q_mj: np.ndarray) -> np.ndarray:
        q = q_mj.copy()
        for a in [3] + self.ball_q:
            q[a:a + 4] = np.roll(q_mj[a:a + 4], -1)  # w,x,y,z -> x,y,z,w
        return q

    def to_mj_q(self, q_pin: np.ndarray) -> np.ndarray:
        q = q_pin.copy()
        for a in [3] + self.ball_q:
            q[a:a + 4] = np.roll(q_pin[a:a + 4], 1)
        return q

    def _T(self, R: np.ndarray) -> np.ndarray:
        T = np.eye(self.model.nv)
        T[:3, :3] = R.T
        return T

    # --- kinematics ----------------------------------------------------------------
    def _kinematics(self, q):
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pin.computeJointJacobians(self.model, self.data, q)

    def _frame_jac(self, fid):
        return pin.getFrameJacobian(self.model, self.data, fid, LWA)[:3]

    def _loops(self, q):
        """Loop residual and Jacobian (Pinocchio velocity convention)."""
        self._kinematics(q)
        f = self.anchor_frames
        c = np.concatenate([self.data.oMf[f[2 * k]].translation - self.data.oMf[f[2 * k + 1]].translation
                            for k in range(len(f) // 2)])
        Jc = np.vstack([self._frame_jac(f[2 * k]) - self._frame_jac(f[2 * k + 1])
                        for k in range(len(f) // 2)])
        return c, Jc

    def configuration(self, est: EstimatedState) -> np.ndarray:
        """Full MuJoCo-convention qpos consistent with the estimate and the loops."""
        q_mj = self.q_mj.copy()
        q_mj[0:3], q_mj[3:7] = est.base_pos, est.base_quat
        q_mj[self.idx.motor_qpos] = est.motor_pos
        q_mj[self.idx.passive_qpos] = est.passive_pos
        q = close_loops(self.to_pin_q(q_mj), self.part.est_unknown, self._loops,
                        lambda q, dv: pin.integrate(self.model, q, dv), self.model.nv)
        self.q = q
        self.q_mj = self.to_mj_q(q)
        return self.q_mj

    def compute(self, est: EstimatedState, frame: str = "heading") -> ReducedDynamics:
        """``frame``: the task-space frame of x, ẋ, J and Λ (``tsloco.robot.TASK_FRAMES``)."""
        self.configuration(est)
        q, model, data = self.q, self.model, self.data
        _, Jc_pin = self._loops(q)  # kinematics, frames and Jacobians at the solved configuration
        R = data.oMi[1].rotation
        T = self._T(R)
        Jc = Jc_pin @ T
        J_feet = np.vstack([self._frame_jac(f) @ T for f in self.foot_frames])
        J_pel = np.zeros((3, model.nv))
        J_pel[:, :3] = np.eye(3)  # pelvis origin = free-joint origin: world linear velocity
        R_f = task_frame_rotation(est.base_quat, frame)
        p_pel = data.oMi[1].translation.copy()
        dp = [data.oMf[f].translation - p_pel for f in self.foot_frames]
        x = np.vstack([R_f.T @ p for p in dp])
        # velocities: measured ones, the loop-dependent rest solved from Jc v = 0
        part = self.part
        v_mj = np.zeros(model.nv)
        v_mj[0:3], v_mj[3:6] = est.base_linvel, est.base_angvel
        v_mj[self.idx.motor_dof] = est.motor_vel
        v_mj[self.idx.passive_dof] = est.passive_vel
        v_mj = velocity_map(Jc, part.est_known, part.est_unknown, model.nv) @ v_mj[part.est_known]
        v_pin = T @ v_mj
        a_corr = np.zeros(model.nv)
        a_corr[:3] = -np.cross(v_mj[3:6], v_pin[:3])  # Ṫ v_mj: d/dt(Rᵀ) v_world
        h = T.T @ pin.rnea(model, data, q, v_pin, a_corr)
        G = T.T @ pin.computeGeneralizedGravity(model, data, q)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        M = T.T @ M @ T
        tau_passive = -self.damping * v_mj
        tau_passive[part.spring] -= self.stiffness * (self.q_mj[self.stiff_q] - self.spring_ref)
        w_world = R @ v_mj[3:6]
        xd = np.vstack([task_frame_velocity(R_f, (J_feet[3 * k:3 * k + 3] - J_pel) @ v_mj, dp[k], w_world, frame)
                        for k in range(2)])
        return reduce(part, M, h, G, tau_passive, Jc, J_feet, J_pel, R_f, x, xd)
