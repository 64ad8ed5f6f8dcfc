"""The paper's task-space inverse-dynamics controller and the joint PD baseline
(Python API over either dynamics backend).

Paper, "Task-space controller (2 kHz)": τ_cmd = τ_ID + τ_orient with
τ_ID = φ Jᵀ f_stance + (1 − φ) Jᵀ (Λ ẍ_des + Λ J M⁻¹ G) per leg; see
:mod:`tsloco.control.laws` for the equations and signs. The controller sees
only an :class:`~tsloco.robot.EstimatedState` and a
:class:`~tsloco.dynamics.ReducedDynamics` computed by its own robot model
(MuJoCo or Pinocchio backend). Torque limits and the actuator model are applied
where torques enter the simulation (:class:`tsloco.sim.CassieSim`).
"""

from __future__ import annotations

import numpy as np

from tsloco.control.gains import Gains
from tsloco.control.laws import joint_pd_torque, orientation_torque, task_space_torque
from tsloco.dynamics.core import ReducedDynamics
from tsloco.robot.state import EstimatedState


class TaskSpaceController:
    """τ (10,) from targets x_target (2, 3), F_ref (2, 3), φ (2,), θ_target (4,)."""

    def __init__(self, gains: Gains | None = None):
        self.gains = gains or Gains()

    def torque(self, dyn: ReducedDynamics, est: EstimatedState, x_target, F_ref, phi,
               theta_target=None, xd_ref=None) -> np.ndarray:
        """``xd_ref`` (2, 3): the reference foot velocities, used with weight
        ``gains.xd_ref_swing`` in the swing damping (None: zero)."""
        g = self.gains
        J = np.stack([dyn.leg_jacobian(k) for k in range(2)])
        theta = g.theta_ref() if theta_target is None else np.asarray(theta_target, float)
        tau = task_space_torque(J, dyn.Lambda, dyn.gravity_x, dyn.x, dyn.xd,
                                np.asarray(x_target, float), np.asarray(F_ref, float),
                                np.asarray(phi, float), g.kp_swing, g.kd_swing, g.kp_stance, g.kd_stance,
                                np.zeros((2, 3)) if xd_ref is None else np.asarray(xd_ref, float),
                                float(g.xd_ref_swing[0]))
        return tau + orientation_torque(est.motor_pos, est.motor_vel, theta, g.kp_orient, g.kd_orient)


class JointPDController:
    """Joint-space baseline: τ = K_P (q_target − q) − K_D q̇ on all 10 motors."""

    def __init__(self, gains: Gains | None = None):
        self.gains = gains or Gains()

    def torque(self, est: EstimatedState, q_target) -> np.ndarray:
        g = self.gains
        return joint_pd_torque(est.motor_pos, est.motor_vel, np.asarray(q_target, float),
                               g.kp_joint10, g.kd_joint10)
