"""Compiled (numba) controller math shared by every path: one home per equation.

Paper, "Task-space controller (2 kHz)" and "Joint-space baseline". These functions
take plain arrays, so the Python controllers (either dynamics backend) and the
whole-loop substep kernel (:mod:`tsloco.sim.batch`) run the very same code.

Per leg (heading frame H, conventions.md "Forces and signs"):

* swing:  ẍ_des = K_P^sw (x_tgt − x) − K_D^sw ẋ;  f_sw = Λ ẍ_des + Λ J M⁻¹ G
* stance: f_st = K_P^st (x_tgt − x) − K_D^st ẋ − F_ref   (F_ref a GRF; τ = Jᵀ f makes
  the foot push the ground with f, so the ground pushes back with −f = F_ref)
* τ_ID = Jᵀ (φ f_st + (1 − φ) f_sw)  (linear in f, so equal to φ τ_st + (1 − φ) τ_sw)
* τ_orient = K_P^j (θ_tgt − θ) − K_D^j θ̇ on hip yaw and foot pitch.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tsloco.robot.state import FOOT, HIP_YAW, TASK_MOTORS


@njit(cache=True)
def task_space_torque(J, Lam, grav, x, xd, x_tgt, F_ref, phi, kp_sw, kd_sw, kp_st, kd_st):
    """τ_ID (10,) for both legs from per-leg J (2, 3, 3) on the task joints
    (hip roll, hip pitch, knee: ``TASK_MOTORS``), Λ (2, 3, 3), gravity term (2, 3),
    feet x, ẋ, targets and F_ref (2, 3) and φ (2,). Hip yaw and foot get 0 here.
    """
    tau = np.zeros(10)
    a, f = np.empty(3), np.empty(3)  # plain loops: no BLAS call for 3 × 3 (its overhead dominates)
    for k in range(2):
        for r in range(3):
            e = x_tgt[k, r] - x[k, r]
            a[r] = kp_sw[r] * e - kd_sw[r] * xd[k, r]  # ẍ_des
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

