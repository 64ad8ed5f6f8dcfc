"""Compiled (numba) controller math shared by every path: one home per equation.

Paper, "Task-space controller (2 kHz)" and "Joint-space baseline". These functions
take plain arrays, so the Python controllers (either dynamics backend) and the
whole-loop substep kernel (:mod:`tsloco.loop`) run the very same code.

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

# motor order within a leg: hip roll, hip yaw, hip pitch, knee, foot
HIP_YAW, FOOT = 1, 4
# the task-space joints of a leg (they place the foot point; see dynamics/core.py)
TASK_MOTORS = (0, 2, 3)


@njit(cache=True)
def spd_solve(A, B):
    """X = A⁻¹ B for a small symmetric positive definite A (Cholesky, no LAPACK call:
    these matrices are 3 × 3 to 10 × 10 and the call overhead would dominate)."""
    n, m = A.shape[0], B.shape[1]
    L = np.zeros((n, n))
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            raise ValueError("matrix is not positive definite")
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    X = np.empty((n, m))
    for c in range(m):
        for i in range(n):  # L y = b
            s = B[i, c]
            for k in range(i):
                s -= L[i, k] * X[k, c]
            X[i, c] = s / L[i, i]
        for i in range(n - 1, -1, -1):  # Lᵀ x = y
            s = X[i, c]
            for k in range(i + 1, n):
                s -= L[k, i] * X[k, c]
            X[i, c] = s / L[i, i]
    return X


@njit(cache=True)
def matmul(A, B, transpose_a=False):
    """A B (or Aᵀ B) with plain loops: faster than a BLAS call for these tiny sizes."""
    n = A.shape[1] if transpose_a else A.shape[0]
    kk = A.shape[0] if transpose_a else A.shape[1]
    C = np.zeros((n, B.shape[1]))
    for i in range(n):
        for k in range(kk):
            a = A[k, i] if transpose_a else A[i, k]
            if a != 0.0:
                for j in range(B.shape[1]):
                    C[i, j] += a * B[k, j]
    return C


@njit(cache=True)
def dependent_map(A, B):
    """−(AᵀA)⁻¹ Aᵀ B: dependent velocities per unit independent velocity (least squares)."""
    return -spd_solve(matmul(A, A, True), matmul(A, B, True))


@njit(cache=True)
def dependent_map_into(Jc, nt, out):
    """``out`` (nd × nt) = −(AᵀA)⁻¹ Aᵀ B with B = Jc[:, :nt], A = Jc[:, nt:] (no copies of A, B)."""
    nr, nd = Jc.shape[0], Jc.shape[1] - nt
    AtA, AtB = np.zeros((nd, nd)), np.zeros((nd, nt))
    for r in range(nr):
        for i in range(nd):
            a = Jc[r, nt + i]
            if a != 0.0:
                for j in range(nd):
                    AtA[i, j] += a * Jc[r, nt + j]
                for j in range(nt):
                    AtB[i, j] += a * Jc[r, j]
    X = spd_solve(AtA, AtB)
    for i in range(nd):
        for j in range(nt):
            out[i, j] = -X[i, j]


@njit(cache=True)
def inv3(A):
    """Inverse of a 3 × 3 matrix by cofactors."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    if det == 0.0:
        raise ValueError("singular 3 x 3 matrix")
    R = np.empty((3, 3))
    R[0, 0], R[1, 0], R[2, 0] = c00 / det, c01 / det, c02 / det
    R[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) / det
    R[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) / det
    R[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) / det
    R[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) / det
    R[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) / det
    R[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) / det
    return R


@njit(cache=True)
def leg_operational_space(J, M, G):
    """Λ = (J M⁻¹ Jᵀ)⁻¹ and the gravity term Λ J M⁻¹ G of one leg (fixed-pelvis model)."""
    if J.shape[0] == 3 and J.shape[1] == 3:
        Minv = inv3(M)
        JMinv, JMJt, a, g = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3), np.zeros(3)
        for i in range(3):
            for j in range(3):
                for k in range(3):
                    JMinv[i, j] += J[i, k] * Minv[k, j]
        for i in range(3):
            for j in range(3):
                for k in range(3):
                    JMJt[i, j] += JMinv[i, k] * J[j, k]
            for k in range(3):
                a[i] += JMinv[i, k] * G[k]  # J M⁻¹ G
        Lam = inv3(JMJt)
        for i in range(3):
            for k in range(3):
                g[i] += Lam[i, k] * a[k]
        return Lam, g
    MinvJt = spd_solve(M, np.ascontiguousarray(J.T))
    Lam = spd_solve(matmul(J, MinvJt), np.eye(J.shape[0]))
    a = matmul(MinvJt, G.reshape(-1, 1), True)  # J M⁻¹ G
    return Lam, matmul(Lam, a)[:, 0]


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


@njit(cache=True)
def actuate(tau_cmd, omega, tau_max, omega_max, buffer, head, speed_limit):
    """The authors' actuator model for one tick; returns (applied τ, new head).

    Clip to ±τmax, push into the delay line ``buffer`` (delay = len(buffer) − 1 ticks),
    take the oldest entry, then the torque–speed curve tlim = 2 τmax (1 − |ω|/ωmax)
    clipped to [0, τmax] at the current speed.
    """
    n = buffer.shape[0]
    out = np.empty(tau_cmd.shape[0])
    for i in range(tau_cmd.shape[0]):
        buffer[head, i] = min(max(tau_cmd[i], -tau_max[i]), tau_max[i])
    old = (head + 1) % n
    for i in range(tau_cmd.shape[0]):
        t = buffer[old, i]
        if speed_limit:
            lim = 2.0 * tau_max[i] * (1.0 - abs(omega[i]) / omega_max[i])
            lim = min(max(lim, 0.0), tau_max[i])
            t = min(max(t, -lim), lim)
        out[i] = t
    return out, old
