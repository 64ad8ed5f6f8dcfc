"""Compiled (numba) controller math shared by every path: one home per equation.

Paper, "Task-space controller (2 kHz)" and "Joint-space baseline". These functions
take plain arrays, so the Python controllers (either dynamics backend) and the
whole-loop substep kernel (:mod:`tsloco.sim.batch`, through :func:`controller_torque`)
run the very same code.

Per leg, in the task-space frame (``action.frame``: pelvis or heading; conventions.md
"Forces and signs"):

* swing:  ẍ_des = K_P^sw (x_tgt − x) + K_D^sw (w ẋ_ref − ẋ);  f_sw = Λ ẍ_des + Λ J M⁻¹ G
  (w = ``gains.xd_ref_swing``: 0 is the paper's "K_D (0 − ẋ)"; 1 damps toward the
  reference's foot velocity instead of toward rest)
* stance: f_st = K_P^st (x_tgt − x) − K_D^st ẋ − F_ref   (F_ref a GRF; τ = Jᵀ f makes
  the foot push the ground with f, so the ground pushes back with −f = F_ref)
* τ_ID = Jᵀ (φ f_st + (1 − φ) f_sw)  (linear in f, so equal to φ τ_st + (1 − φ) τ_sw)
* τ_orient = K_P^j (θ_tgt − θ) − K_D^j θ̇ on hip yaw and foot pitch.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from tsloco.dynamics.mujoco_compiled import leg_task_dynamics
from tsloco.references.table import F_REF, PHI, Q_MOTOR, X_REF, XD_REF
from tsloco.robot.state import FOOT, HIP_YAW, TASK_MOTORS


class ControlGains(NamedTuple):
    """The gains as compiled code takes them (one argument): per-axis task-space gains
    (3,), orientation PD on {hip yaw, foot} (2,), joint PD over the 10 motors (10,) and
    the neutral orientation targets θ_neutral (4,: L yaw, L foot, R yaw, R foot)."""

    kp_swing: np.ndarray
    kd_swing: np.ndarray
    kp_stance: np.ndarray
    kd_stance: np.ndarray
    kp_orient: np.ndarray
    kd_orient: np.ndarray
    kp_joint: np.ndarray
    kd_joint: np.ndarray
    theta_neutral: np.ndarray
    xd_ref_swing: np.ndarray  # (1,) weight w of ẋ_ref in the swing damping

    @classmethod
    def from_gains(cls, g) -> "ControlGains":
        """From a :class:`tsloco.control.gains.Gains`."""
        f = lambda a: np.ascontiguousarray(a, float)  # noqa: E731
        return cls(f(g.kp_swing), f(g.kd_swing), f(g.kp_stance), f(g.kd_stance), f(g.kp_orient),
                   f(g.kd_orient), f(g.kp_joint10), f(g.kd_joint10), f(g.theta_ref()), f(g.xd_ref_swing))


@njit(cache=True)
def task_space_torque(J, Lam, grav, x, xd, x_tgt, F_ref, phi, kp_sw, kd_sw, kp_st, kd_st, xd_ref, w):
    """τ_ID (10,) for both legs from per-leg J (2, 3, 3) on the task joints
    (hip roll, hip pitch, knee: ``TASK_MOTORS``), Λ (2, 3, 3), gravity term (2, 3),
    feet x, ẋ, targets, F_ref and ẋ_ref (2, 3), φ (2,) and the weight w of ẋ_ref in
    the swing damping. Hip yaw and foot get 0 here.
    """
    tau = np.zeros(10)
    a, f = np.empty(3), np.empty(3)  # plain loops: no BLAS call for 3 × 3 (its overhead dominates)
    for k in range(2):
        for r in range(3):
            e = x_tgt[k, r] - x[k, r]
            a[r] = kp_sw[r] * e + kd_sw[r] * (w * xd_ref[k, r] - xd[k, r])  # ẍ_des
            f[r] = kp_st[r] * e - kd_st[r] * xd[k, r] - F_ref[k, r]  # f_st
        for r in range(3):
            f_sw = Lam[k, r, 0] * a[0] + Lam[k, r, 1] * a[1] + Lam[k, r, 2] * a[2] + grav[k, r]
            f[r] = phi[k] * f[r] + (1.0 - phi[k]) * f_sw
        for n in range(3):
            tau[5 * k + TASK_MOTORS[n]] = J[k, 0, n] * f[0] + J[k, 1, n] * f[1] + J[k, 2, n] * f[2]
    return tau


@njit(cache=True)
def orientation_torque(q, qd, theta_tgt, kp_j, kd_j):
    """Joint PD on hip yaw and foot pitch (10,): θ_tgt (4,) = [L yaw, L foot, R yaw, R foot]."""
    tau = np.zeros(10)
    for k in range(2):
        for n, i in enumerate((HIP_YAW, FOOT)):
            j = 5 * k + i
            tau[j] = kp_j[n] * (theta_tgt[2 * k + n] - q[j]) - kd_j[n] * qd[j]
    return tau


@njit(cache=True)
def joint_pd_torque(q, qd, q_tgt, kp, kd):
    """Joint-space baseline τ = K_P (q_tgt − q) − K_D q̇ for the 10 motors."""
    return kp * (q_tgt - q) - kd * qd



@njit(cache=True)
def controller_torque(task, q, qd, ref, residual, data, lay, gains):
    """Commanded motor torques (10,) of one tick, plus feet x and targets (2, 3).

    ``q``, ``qd``: motor encoders (10,); ``ref``: the reference row at the current phase
    (:mod:`tsloco.references.table` channels); ``residual``: the policy's (10,) in the
    action order of conventions.md; ``data``/``lay``: :class:`~tsloco.dynamics.mujoco_compiled.MjArrays`
    and :class:`~tsloco.dynamics.mujoco_compiled.LegLayout`; ``gains``: :class:`ControlGains`.
    Task space: x_target = x_ref + residual[0:6], θ_target = θ_neutral + residual[6:10],
    τ = τ_ID + τ_orient. Joint space: τ = K_P (q_ref + residual − q) − K_D q̇.
    """
    if task:
        J, Lam, grav, x, xd = leg_task_dynamics(data, lay)
        x_tgt = (ref[X_REF] + residual[0:6]).reshape(2, 3)
        F_ref = ref[F_REF].copy().reshape(2, 3)
        tau = task_space_torque(J, Lam, grav, x, xd, x_tgt, F_ref, ref[PHI].copy(), gains.kp_swing,
                                gains.kd_swing, gains.kp_stance, gains.kd_stance,
                                ref[XD_REF].copy().reshape(2, 3), gains.xd_ref_swing[0])
        tau += orientation_torque(q, qd, gains.theta_neutral + residual[6:10], gains.kp_orient,
                                  gains.kd_orient)
        return tau, x, x_tgt
    tau = joint_pd_torque(q, qd, ref[Q_MOTOR] + residual, gains.kp_joint, gains.kd_joint)
    return tau, np.zeros((2, 3)), np.zeros((2, 3))
