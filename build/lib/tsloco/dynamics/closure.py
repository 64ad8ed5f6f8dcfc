"""Closing Cassie's kinematic loops (achilles rod, plantar rod) numerically.

Paper: "Robot model for control" (loop-closure constraints). Each ``connect``
equality ties an anchor on one body to an anchor on another; the residual is
c(q) = p1 − p2 (3 per loop, 12 in all) and its Jacobian Jc = J(p1) − J(p2).
:func:`close_loops` solves c(q) = 0 for a chosen set of unknown dofs by
Gauss–Newton (least squares: Jc has rank 10). It takes the kinematics as a
callback, so the MuJoCo and Pinocchio backends each close loops with their own
model.
"""

from __future__ import annotations

from typing import Callable

import numpy as np


class LoopClosureError(RuntimeError):
    """The loops could not be closed (the configuration is far from feasible)."""


def close_loops(q: np.ndarray, unknown: np.ndarray,
                residual: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                integrate: Callable[[np.ndarray, np.ndarray], np.ndarray],
                nv: int, tol: float = 1e-12, max_iter: int = 30) -> np.ndarray:
    """Return q with the loop residual below ``tol`` (m), moving only ``unknown`` dofs.

    ``residual(q) -> (c, Jc)`` with c (12,) and Jc (12 × nv); ``integrate(q, dv)``
    applies a velocity-space step (quaternion-aware).
    """
    for _ in range(max_iter):
        c, Jc = residual(q)
        if np.max(np.abs(c)) < tol:
            return q
        A = Jc[:, unknown]
        step, *_ = np.linalg.lstsq(A, -c, rcond=None)
        dv = np.zeros(nv)
        dv[unknown] = step
        q = integrate(q, dv)
    c, _ = residual(q)
    if np.max(np.abs(c)) > 1e3 * tol:
        raise LoopClosureError(f"loop residual {np.max(np.abs(c)):.3g} m after {max_iter} iterations")
    return q
