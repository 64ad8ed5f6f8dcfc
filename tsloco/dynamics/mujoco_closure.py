"""Cassie's loop closures compiled, for the environment's initial states.

Same equations as :func:`tsloco.dynamics.closure.close_loops` (Gauss–Newton on the
loop residual c(q) = p1 − p2, moving only the loop-dependent dofs) and
:func:`tsloco.dynamics.core.velocity_map` (the dependent velocities from Jc v = 0),
solved per leg (the loops of one leg touch only its dofs): c and Jc from the joint
axes and anchors ``mj_kinematics`` writes (the 2 kHz kernel's point Jacobians,
:mod:`tsloco.dynamics.mujoco_compiled`), the least-squares solve with
:func:`tsloco.dynamics.linalg.dependent_map_into`, the step applied by
``mj_integratePos`` (the achilles rods are ball joints). No Python per Newton step:
a reset costs a few ``mj_kinematics`` calls. tests/test_env.py checks both against the
Python versions.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from tsloco.dynamics.closure import LoopClosureError
from tsloco.dynamics.libmujoco import mj_integratePos, mj_kinematics
from tsloco.dynamics.linalg import DepWork, dep_work, dependent_map_into
from tsloco.dynamics.mujoco_compiled import LOOP_ROWS, LegLayout, leg_dof_frames_into, loop_rows_into
from tsloco.jit import njit

MAX_ITER = 30  # as tsloco.dynamics.closure.close_loops


def check_closed(worst: float, tol: float) -> None:
    """Raise :class:`LoopClosureError` when :func:`close_loops_into` left a residual above
    10³ ``tol`` (the rule of :func:`tsloco.dynamics.closure.close_loops`)."""
    if not worst <= 1e3 * tol:
        raise LoopClosureError(f"loop residual {worst:.3g} m after {MAX_ITER} iterations")


class ClosureWork(NamedTuple):
    """Scratch of :func:`close_loops_into` and :func:`dependent_velocity_into`."""

    axes: np.ndarray  # (n, 3) world axis of each leg dof
    anchors: np.ndarray  # (n, 3)
    p1: np.ndarray
    p2: np.ndarray
    full: np.ndarray  # (n,) 0..n-1
    c: np.ndarray  # (LOOP_ROWS,) one leg's loop residual
    Jc: np.ndarray  # (LOOP_ROWS, n) its Jacobian over the leg's dofs
    rhs: np.ndarray  # (LOOP_ROWS, 1 + nd): the right-hand side, then Jc's dependent columns
    sol: np.ndarray  # (nd, 1)
    dv: np.ndarray  # (nv,) the Newton step in velocity space
    dep: DepWork


@njit
def closure_work(lay, nv):
    """A :class:`ClosureWork` for the layout ``lay`` (:class:`LegLayout`) and nv dofs."""
    n, nd = lay.leg_dofs.shape[1], lay.dep_l.shape[0]
    return ClosureWork(np.empty((n, 3)), np.empty((n, 3)), np.empty(3), np.empty(3), np.arange(n),
                       np.empty(LOOP_ROWS), np.empty((LOOP_ROWS, n)), np.empty((LOOP_ROWS, 1 + nd)),
                       np.empty((nd, 1)), np.zeros(nv), dep_work(nd, 1))


@njit
def _leg_loops(xpos, xmat, xanchor, xaxis, lay, k, w):
    """``w.c`` = p1 − p2 of leg k's two loops and ``w.Jc`` over the leg's dofs
    (kinematics current)."""
    leg_dof_frames_into(lay, k, xmat, xanchor, xaxis, w.axes, w.anchors)
    for s in range(2):
        loop_rows_into(w.Jc, lay, k, s, w.full, xpos, xmat, w.axes, w.anchors, w.p1, w.p2)
        for r in range(3):
            w.c[3 * s + r] = w.p1[r] - w.p2[r]


@njit
def _solve_dependent(lay, w):
    """``w.sol`` = −(AᵀA)⁻¹ Aᵀ ``w.rhs[:, 0]`` with A = Jc's dependent columns (least squares)."""
    for r in range(LOOP_ROWS):
        for i in range(lay.dep_l.shape[0]):
            w.rhs[r, 1 + i] = w.Jc[r, lay.dep_l[i]]
    dependent_map_into(w.rhs, 1, w.sol, w.dep)


@njit
def close_loops_into(m_ptr, d_ptr, qpos, xpos, xmat, xanchor, xaxis, lay, tol, max_iter, w):
    """Close the loops of the state in ``mjData`` ``d_ptr`` in place, moving only the
    loop-dependent dofs; its kinematics are then current. ``qpos`` … ``xaxis``: that
    mjData's arrays. Returns the largest loop residual (m) left, below ``tol`` unless
    ``max_iter`` Gauss–Newton steps did not get there."""
    worst = np.inf
    for it in range(max_iter + 1):
        mj_kinematics(m_ptr, d_ptr)
        worst = 0.0
        w.dv[:] = 0.0
        for k in range(2):
            _leg_loops(xpos, xmat, xanchor, xaxis, lay, k, w)
            for r in range(LOOP_ROWS):
                worst = max(worst, abs(w.c[r]))
                w.rhs[r, 0] = w.c[r]
            _solve_dependent(lay, w)  # −(AᵀA)⁻¹ Aᵀ c: the Gauss–Newton step
            for i in range(lay.dep_l.shape[0]):
                w.dv[lay.leg_dofs[k, lay.dep_l[i]]] = w.sol[i, 0]
        if worst < tol or it == max_iter:
            break
        mj_integratePos(m_ptr, qpos.ctypes.data, w.dv.ctypes.data, 1.0)
    return worst


@njit
def dependent_velocity_into(qvel, xpos, xmat, xanchor, xaxis, lay, w):
    """The loop-dependent entries of ``qvel`` from Jc v = 0, the rest as given
    (kinematics current)."""
    for k in range(2):
        _leg_loops(xpos, xmat, xanchor, xaxis, lay, k, w)
        dofs = lay.leg_dofs[k]
        for r in range(LOOP_ROWS):
            w.rhs[r, 0] = 0.0
        for c in range(dofs.shape[0]):
            dependent = False
            for i in range(lay.dep_l.shape[0]):
                dependent = dependent or lay.dep_l[i] == c
            if not dependent:
                for r in range(LOOP_ROWS):
                    w.rhs[r, 0] += w.Jc[r, c] * qvel[dofs[c]]
        _solve_dependent(lay, w)
        for i in range(lay.dep_l.shape[0]):
            qvel[dofs[lay.dep_l[i]]] = w.sol[i, 0]


class LoopCloser:
    """The compiled closures on one scratch ``mjData`` of model ``m``."""

    def __init__(self, m: mujoco.MjModel, tol: float = 1e-10, data: mujoco.MjData | None = None):
        self.m, self.d, self.tol = m, data or mujoco.MjData(m), float(tol)
        self.layout = LegLayout.from_model(m)
        self.work = closure_work(self.layout, m.nv)

    def close(self, qpos: np.ndarray) -> np.ndarray:
        """qpos with the loops closed (dependent dofs moved); the scratch data then holds
        it with its kinematics current. Raises :class:`LoopClosureError` like
        :func:`tsloco.dynamics.closure.close_loops` when far from feasible."""
        d = self.d
        d.qpos[:] = qpos
        worst = close_loops_into(self.m._address, d._address, d.qpos, d.xpos, d.xmat, d.xanchor, d.xaxis,
                                 self.layout, self.tol, MAX_ITER, self.work)
        check_closed(worst, self.tol)
        return d.qpos.copy()

    def dependent_velocity(self, qvel: np.ndarray) -> np.ndarray:
        """``qvel`` with its loop-dependent entries from Jc v = 0, at the scratch data's
        configuration (kinematics current, e.g. right after :meth:`close`)."""
        d, v = self.d, np.array(qvel, dtype=float)
        dependent_velocity_into(v, d.xpos, d.xmat, d.xanchor, d.xaxis, self.layout, self.work)
        return v
