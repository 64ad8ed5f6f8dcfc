"""Compiled (numba) controller math shared by every path: one home per equation.

Paper, "Task-space controller (2 kHz)" and "Joint-space baseline". These functions
take plain arrays, so the Python controllers (either dynamics backend) and the
whole-loop substep kernel (:mod:`tsloco.sim.batch`, through :func:`controller_torque_into`
with a per-simulation workspace) run the very same code.

Per leg, in the task-space frame (``action.frame``: pelvis or heading; conventions.md
"Forces and signs"):

* swing:  ẍ_des = K_P^sw (x_tgt − x) + K_D^sw (w ẋ_ref − ẋ);  f_sw = Λ ẍ_des + Λ J M⁻¹ G
  (w = ``gains.xd_ref_swing``: 0 is the paper's "K_D (0 − ẋ)"; 1 damps toward the
  reference's foot velocity instead of toward rest)
* stance: f_st = K_P^st (x_tgt − x) − K_D^st ẋ − F_ref   (F_ref a GRF; τ = Jᵀ f makes
  the foot push the ground with f, so the ground pushes back with −f = F_ref)
* τ_ID = Jᵀ (φ f_st + (1 − φ) f_sw)  (linear in f, so equal to φ τ_st + (1 − φ) τ_sw)
* τ_orient = K_P^j (θ_tgt − θ) − K_D^j θ̇ on hip yaw and foot pitch, θ_tgt = θ_ref + θ^δ
  with θ_ref the paper's constant neutral angles or (``gains.orient_target: reference``)
  the reference's IK angles of those motors at the current phase.

Three action spaces (``mode``): ``JOINT`` (the baseline: residual joint angles into joint
PD), ``TASK`` (the paper's: residual foot positions into the inverse-dynamics controller
above) and ``TASK_IK``, which isolates the parameterization from the controller: the same
foot residuals x^δ, turned into joint targets by the leg's differential IK each tick and
fed to the baseline's joint PD, q_tgt = q_ref + J(q)⁺ x^δ on hip roll, hip pitch and knee
(J the foot's Jacobian on those motors in the task-space frame, the loops eliminated;
J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹, damped least squares, λ = ``IK_DAMPING``), and q_ref + θ^δ on hip
yaw and foot. With zero residuals it is the joint baseline exactly; no Λ, no F_ref.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import literally, types
from numba.extending import overload

from tsloco.dynamics.mujoco_compiled import LegWork, leg_task_dynamics_into, leg_work
from tsloco.jit import njit
from tsloco.references.table import F_REF, PHI, Q_MOTOR, X_REF, XD_REF
from tsloco.robot.state import FOOT, HIP_YAW, TASK_MOTORS


JOINT, TASK, TASK_IK = 0, 1, 2  # the ``mode`` of controller_torque_into
MODES = {"joint": JOINT, "task": TASK, "task_ik": TASK_IK}
IK_DAMPING = 1e-3  # λ (m) of TASK_IK's damped least squares: negligible against Cassie's J (~0.5 m/rad)


class ControlGains(NamedTuple):
    """The gains as compiled code takes them (one argument): per-axis task-space gains
    (3,), orientation PD on {hip yaw, foot} (2,), joint PD over the 10 motors (10,) and
    the neutral orientation targets θ_neutral (4,: L yaw, L foot, R yaw, R foot), the
    weight w of ẋ_ref in the swing damping (1,) and ``orient_ref`` (1,): 1 takes θ_ref
    from the reference's q_motor instead of θ_neutral (``gains.orient_target``)."""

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
    orient_ref: np.ndarray  # (1,) 1.0: θ_ref = the reference's q_motor (hip yaw, foot); 0.0: θ_neutral

    @classmethod
    def from_gains(cls, g) -> "ControlGains":
        """From a :class:`tsloco.control.gains.Gains`."""
        f = lambda a: np.ascontiguousarray(a, float)  # noqa: E731
        return cls(f(g.kp_swing), f(g.kd_swing), f(g.kp_stance), f(g.kd_stance), f(g.kp_orient),
                   f(g.kd_orient), f(g.kp_joint10), f(g.kd_joint10), f(np.tile(g.orient_neutral, 2)),
                   f(g.xd_ref_swing), f([1.0 if g.orient_target == "reference" else 0.0]))


@njit
def task_space_torque_into(tau, J, Lam, grav, x, xd, x_tgt, F_ref, phi, kp_sw, kd_sw, kp_st, kd_st,
                           xd_ref, w, a, f):
    """τ_ID into ``tau`` (10,) for both legs from per-leg J (2, 3, 3) on the task joints
    (hip roll, hip pitch, knee: ``TASK_MOTORS``), Λ (2, 3, 3), gravity term (2, 3),
    feet x, ẋ, targets, F_ref and ẋ_ref (2, 3), φ (2,) and the weight w of ẋ_ref in
    the swing damping; ``a``, ``f`` (3,) scratch. Hip yaw and foot get 0 here.
    """
    tau[:] = 0.0
    for k in range(2):  # plain loops: no BLAS call for 3 × 3 (its overhead dominates)
        for r in range(3):
            e = x_tgt[k, r] - x[k, r]
            a[r] = kp_sw[r] * e + kd_sw[r] * (w * xd_ref[k, r] - xd[k, r])  # ẍ_des
            f[r] = kp_st[r] * e - kd_st[r] * xd[k, r] - F_ref[k, r]  # f_st
        for r in range(3):
            f_sw = Lam[k, r, 0] * a[0] + Lam[k, r, 1] * a[1] + Lam[k, r, 2] * a[2] + grav[k, r]
            f[r] = phi[k] * f[r] + (1.0 - phi[k]) * f_sw
        for n in range(3):
            tau[5 * k + TASK_MOTORS[n]] = J[k, 0, n] * f[0] + J[k, 1, n] * f[1] + J[k, 2, n] * f[2]


@njit
def task_space_torque(J, Lam, grav, x, xd, x_tgt, F_ref, phi, kp_sw, kd_sw, kp_st, kd_st, xd_ref, w):
    """τ_ID (10,): :func:`task_space_torque_into` into a new array."""
    tau = np.empty(10)
    task_space_torque_into(tau, J, Lam, grav, x, xd, x_tgt, F_ref, phi, kp_sw, kd_sw, kp_st, kd_st,
                           xd_ref, w, np.empty(3), np.empty(3))
    return tau


@njit
def orientation_torque_into(tau, q, qd, theta_tgt, kp_j, kd_j):
    """Joint PD on hip yaw and foot pitch into ``tau`` (10,; 0 elsewhere):
    θ_tgt (4,) = [L yaw, L foot, R yaw, R foot]."""
    tau[:] = 0.0
    for k in range(2):
        for n, i in enumerate((HIP_YAW, FOOT)):
            j = 5 * k + i
            tau[j] = kp_j[n] * (theta_tgt[2 * k + n] - q[j]) - kd_j[n] * qd[j]


@njit
def orientation_torque(q, qd, theta_tgt, kp_j, kd_j):
    """Joint PD on hip yaw and foot pitch (10,): θ_tgt (4,) = [L yaw, L foot, R yaw, R foot]."""
    tau = np.empty(10)
    orientation_torque_into(tau, q, qd, theta_tgt, kp_j, kd_j)
    return tau


@njit
def joint_pd_torque_into(tau, q, qd, q_tgt, kp, kd):
    """Joint-space baseline τ = K_P (q_tgt − q) − K_D q̇ for the 10 motors, into ``tau``."""
    for i in range(tau.shape[0]):
        tau[i] = kp[i] * (q_tgt[i] - q[i]) - kd[i] * qd[i]


@njit
def joint_pd_torque(q, qd, q_tgt, kp, kd):
    """Joint-space baseline τ = K_P (q_tgt − q) − K_D q̇ for the 10 motors."""
    tau = np.empty(q.shape[0])
    joint_pd_torque_into(tau, q, qd, q_tgt, kp, kd)
    return tau


@njit
def dls_step_into(dq, J, dx, lam, A):
    """dq (3,) = Jᵀ (J Jᵀ + λ² I)⁻¹ dx for one leg's J (3, 3): the differential-IK step that
    moves the foot by dx (damped least squares; ``A`` (3, 3) scratch). Plain loops and a
    3 × 3 cofactor inverse (no BLAS call for 3 × 3)."""
    for r in range(3):
        for c in range(3):
            A[r, c] = J[r, 0] * J[c, 0] + J[r, 1] * J[c, 1] + J[r, 2] * J[c, 2] + (lam * lam if r == c else 0.0)
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    y0 = (c00 * dx[0] + (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) * dx[1]
          + (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) * dx[2]) / det
    y1 = (c01 * dx[0] + (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) * dx[1]
          + (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) * dx[2]) / det
    y2 = (c02 * dx[0] + (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) * dx[1]
          + (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) * dx[2]) / det
    for n in range(3):
        dq[n] = J[0, n] * y0 + J[1, n] * y1 + J[2, n] * y2


class ControllerWork(NamedTuple):
    """Preallocated arrays of :func:`controller_torque_into`: the torque τ (10,), the feet's
    targets x_tgt (2, 3), the reference's F_ref and ẋ_ref (2, 3) and φ (2,) of this tick,
    θ_tgt (4,), the orientation torque (10,), scratch (3,) ×2, the joint-space target
    q_tgt (10,), scratch (3, 3), and the leg dynamics' :class:`~tsloco.dynamics.mujoco_compiled.LegWork`
    (whose ``x`` holds the feet)."""

    tau: np.ndarray
    x_tgt: np.ndarray
    F_ref: np.ndarray
    xd_ref: np.ndarray
    phi: np.ndarray
    theta_tgt: np.ndarray
    tau_orient: np.ndarray
    a: np.ndarray
    f: np.ndarray
    q_tgt: np.ndarray
    A: np.ndarray
    leg: LegWork


@njit
def controller_work(lay):
    """A :class:`ControllerWork` for the layout ``lay``."""
    leg = leg_work(lay)
    leg.x[:] = 0.0
    return ControllerWork(np.empty(10), np.zeros((2, 3)), np.empty((2, 3)), np.empty((2, 3)), np.empty(2),
                          np.empty(4), np.empty(10), np.empty(3), np.empty(3), np.empty(10), np.empty((3, 3)), leg)


@njit
def task_ik_torque_into(q, qd, ref, residual, data, lay, gains, work):
    """``TASK_IK`` of :func:`controller_torque_into`: the joint PD with q_tgt = q_ref + J⁺
    residual[0:6] (per leg, on hip roll, hip pitch, knee) and q_ref + residual[6:10] on hip
    yaw and foot."""
    leg = work.leg
    leg_task_dynamics_into(data, lay, leg)  # J (and x, for the logs) in the task-space frame
    x_ref, q_ref = ref[X_REF], ref[Q_MOTOR]
    for i in range(10):
        work.q_tgt[i] = q_ref[i]
    for k in range(2):
        for r in range(3):
            work.x_tgt[k, r] = x_ref[3 * k + r] + residual[3 * k + r]
        dls_step_into(work.a, leg.J[k], residual[3 * k:3 * k + 3], IK_DAMPING, work.A)
        for n in range(3):
            work.q_tgt[5 * k + TASK_MOTORS[n]] += work.a[n]
        work.q_tgt[5 * k + HIP_YAW] += residual[6 + 2 * k]
        work.q_tgt[5 * k + FOOT] += residual[7 + 2 * k]
    joint_pd_torque_into(work.tau, q, qd, work.q_tgt, gains.kp_joint, gains.kd_joint)


@njit
def task_torque_into(q, qd, ref, residual, data, lay, gains, work):
    """``TASK`` of :func:`controller_torque_into`: x_target = x_ref + residual[0:6],
    θ_target = θ_ref + residual[6:10] (θ_ref: θ_neutral, or the reference's hip-yaw and foot
    angles when ``gains.orient_ref`` is 1), τ = τ_ID + τ_orient."""
    tau, leg = work.tau, work.leg
    leg_task_dynamics_into(data, lay, leg)
    x_ref, F_ref, xd_ref, phi = ref[X_REF], ref[F_REF], ref[XD_REF], ref[PHI]
    for k in range(2):
        work.phi[k] = phi[k]
        for r in range(3):
            work.x_tgt[k, r] = x_ref[3 * k + r] + residual[3 * k + r]
            work.F_ref[k, r] = F_ref[3 * k + r]
            work.xd_ref[k, r] = xd_ref[3 * k + r]
    if gains.orient_ref[0] != 0.0:  # the reference's IK angles of hip yaw and foot
        q_ref = ref[Q_MOTOR]
        for k in range(2):
            work.theta_tgt[2 * k] = q_ref[5 * k + HIP_YAW] + residual[6 + 2 * k]
            work.theta_tgt[2 * k + 1] = q_ref[5 * k + FOOT] + residual[7 + 2 * k]
    else:
        for i in range(4):
            work.theta_tgt[i] = gains.theta_neutral[i] + residual[6 + i]
    task_space_torque_into(tau, leg.J, leg.Lam, leg.grav, leg.x, leg.xd, work.x_tgt, work.F_ref,
                           work.phi, gains.kp_swing, gains.kd_swing, gains.kp_stance, gains.kd_stance,
                           work.xd_ref, gains.xd_ref_swing[0], work.a, work.f)
    orientation_torque_into(work.tau_orient, q, qd, work.theta_tgt, gains.kp_orient, gains.kd_orient)
    for i in range(10):
        tau[i] += work.tau_orient[i]


@njit
def joint_torque_into(q, qd, ref, residual, data, lay, gains, work):
    """``JOINT`` of :func:`controller_torque_into`: τ = K_P (q_ref + residual − q) − K_D q̇
    (``data`` and ``lay`` unused: the laws share one signature)."""
    q_ref = ref[Q_MOTOR]
    for i in range(10):
        work.q_tgt[i] = q_ref[i] + residual[i]
    joint_pd_torque_into(work.tau, q, qd, work.q_tgt, gains.kp_joint, gains.kd_joint)


LAWS = {JOINT: joint_torque_into, TASK: task_torque_into, TASK_IK: task_ik_torque_into}  # mode -> law


def controller_torque_into(mode, q, qd, ref, residual, data, lay, gains, work):
    """Commanded motor torques of one tick into ``work.tau`` (10,), with the feet x in
    ``work.leg.x`` and their targets in ``work.x_tgt`` (2, 3; zero in joint space); ``mode``:
    ``JOINT``, ``TASK`` or ``TASK_IK`` (module docstring: :func:`joint_torque_into`,
    :func:`task_torque_into`, :func:`task_ik_torque_into`); ``work``: a
    :class:`ControllerWork`, so nothing is allocated per tick.

    ``q``, ``qd``: motor encoders (10,); ``ref``: the reference row at the current phase
    (:mod:`tsloco.references.table` channels); ``residual``: the policy's (10,) in the
    action order of conventions.md; ``data``/``lay``: :class:`~tsloco.dynamics.mujoco_compiled.MjArrays`
    and :class:`~tsloco.dynamics.mujoco_compiled.LegLayout`; ``gains``: :class:`ControlGains`.
    A Python function: the law is looked up in :data:`LAWS` here, so that only the law a
    caller uses is compiled; the 2 kHz loop (:mod:`tsloco.sim.batch`) calls
    :func:`controller_law`, which looks it up in the same table when it compiles.
    """
    LAWS[mode](q, qd, ref, residual, data, lay, gains, work)


def controller_law(mode, q, qd, ref, residual, data, lay, gains, work):
    """:func:`controller_torque_into` with the choice of law made when compiling: in compiled
    code ``mode`` becomes a compile-time constant (``numba.literally``), so the caller (the
    2 kHz loop) is compiled once per action space with only that space's law in it: no
    compile time spent on the laws a run does not use."""
    controller_torque_into(mode, q, qd, ref, residual, data, lay, gains, work)


@overload(controller_law)
def _controller_law(mode, q, qd, ref, residual, data, lay, gains, work):
    if not isinstance(mode, types.IntegerLiteral):
        return lambda mode, q, qd, ref, residual, data, lay, gains, work: literally(mode)
    law = LAWS[mode.literal_value]
    return lambda mode, q, qd, ref, residual, data, lay, gains, work: law(q, qd, ref, residual, data, lay, gains,
                                                                         work)


def controller_torque(mode, q, qd, ref, residual, data, lay, gains):
    """Commanded motor torques (10,) of one tick, plus feet x and targets (2, 3):
    :func:`controller_torque_into` with a fresh workspace."""
    work = controller_work(lay)
    controller_torque_into(mode, q, qd, ref, residual, data, lay, gains, work)
    return work.tau, work.leg.x, work.x_tgt
