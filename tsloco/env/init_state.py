"""Initial states consistent with the reference (paper: "RL problem": the reference
phase and the base velocities are randomized each episode).

At a commanded speed v and phase: the motors at the reference joint angles
q_ref(v, phase) (the library's IK), the loop coordinates solved from the loop
closures (springs at rest), the pelvis level and heading forward, lowered so the
lower sole touches the floor, and the base velocity the reference's (ẋ_ref, 0, ż_ref)
plus a random disturbance.
"""

from __future__ import annotations

import mujoco
import numpy as np

from tsloco.dynamics.core import Partition
from tsloco.dynamics.mujoco_backend import close_loops_mujoco
from tsloco.references.table import BASE_VX, BASE_VZ, Q_MOTOR, RefTable
from tsloco.robot.state import RobotIndex


class InitialStates:
    def __init__(self, m: mujoco.MjModel, reference: RefTable, base_vel_std, on_floor: bool = True):
        self.m, self.ref = m, reference
        self.d = mujoco.MjData(m)
        self.idx = RobotIndex.from_model(m)
        self.part = Partition.from_model(m)
        self.vel_std = np.asarray(base_vel_std, float)
        if self.vel_std.shape != (6,) or np.any(self.vel_std < 0):
            raise ValueError("env.init_base_vel_std must be 6 non-negative numbers (vx vy vz wx wy wz)")
        self.on_floor = on_floor
        self.q_home = m.key_qpos[0].copy()

    def sample(self, speed: float, phase: float, rng: np.random.Generator):
        """(qpos, qvel) for an episode starting at ``phase`` with command ``speed``."""
        row = self.ref.evaluate(speed, phase)
        q = self.q_home.copy()
        q[self.idx.motor_qpos] = row[Q_MOTOR]
        q = close_loops_mujoco(self.m, q, self.part.dep, tol=1e-10, data=self.d)
        if self.on_floor:
            d = self.d
            d.qpos[:] = q
            mujoco.mj_kinematics(self.m, d)
            q[2] -= d.site_xpos[self.idx.foot_site, 2].min()
        v = np.zeros(self.m.nv)
        if self.on_floor:
            v[:6] = [row[BASE_VX], 0.0, row[BASE_VZ], 0.0, 0.0, 0.0]
            v[:6] += self.vel_std * rng.standard_normal(6)
        return q, v
