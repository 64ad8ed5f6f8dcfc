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
"""

from __future__ import annotations

import mujoco
import numpy as np

from tsloco.dynamics.mujoco_closure import LoopCloser
from tsloco.references.library import SLICES
from tsloco.references.table import BASE_VX, BASE_VZ, Q_MOTOR, RefTable
from tsloco.robot.state import RobotIndex

BASE_VY = SLICES["base_vy"].start
INIT_JOINT_VEL = ("reference", "zero")
PHASE_STEP = 1e-3  # of a period, for the central difference of q_ref


class InitialStates:
    def __init__(self, m: mujoco.MjModel, reference: RefTable, base_vel_std, on_floor: bool = True,
                 joint_vel: str = "reference"):
        self.m, self.ref = m, reference
        self.d = mujoco.MjData(m)
        self.idx = RobotIndex.from_model(m)
        self.vel_std = np.asarray(base_vel_std, float)
        if self.vel_std.shape != (6,) or np.any(self.vel_std < 0):
            raise ValueError("env.init_base_vel_std must be 6 non-negative numbers (vx vy vz wx wy wz)")
        if joint_vel not in INIT_JOINT_VEL:
            raise ValueError(f"unknown env.init_joint_vel {joint_vel!r}; valid: {', '.join(INIT_JOINT_VEL)}")
        self.on_floor, self.joint_vel = on_floor, joint_vel
        self.q_home = m.key_qpos[0].copy()
        self.closer = LoopCloser(m, tol=1e-10, data=self.d)  # compiled: no Python per Newton step

    def sample(self, speed: float, phase: float, rng: np.random.Generator):
        """(qpos, qvel) for an episode starting at ``phase`` with command ``speed``."""
        row = self.ref.evaluate(speed, phase)
        q = self.q_home.copy()
        q[self.idx.motor_qpos] = row[Q_MOTOR]
        q = self.closer.close(q)  # self.d now holds q, kinematics current (the soles' heights)
        d, v = self.d, np.zeros(self.m.nv)
        if self.joint_vel == "reference":
            v[self.idx.motor_dof] = self._motor_velocity(speed, phase)
            v = self.closer.dependent_velocity(v)  # the loop dofs from Jc v = 0
        if self.on_floor:
            q[2] -= d.site_xpos[self.idx.foot_site, 2].min()
            vy = row[BASE_VY] if self.joint_vel == "reference" else 0.0
            v[:6] = [row[BASE_VX], vy, row[BASE_VZ], 0.0, 0.0, 0.0]
            v[:6] += self.vel_std * rng.standard_normal(6)
        return q, v

    def _motor_velocity(self, speed: float, phase: float) -> np.ndarray:
        h = PHASE_STEP
        after = self.ref.evaluate(speed, (phase + h) % 1.0)[Q_MOTOR]
        before = self.ref.evaluate(speed, (phase - h) % 1.0)[Q_MOTOR]
        return (after - before) / (2.0 * h * self.ref.period(speed))
