"""Small dense linear algebra for the compiled controller, and the operational-space
inertia of one leg (paper, "Robot model for control": Λ = (J M⁻¹ Jᵀ)⁻¹).

Plain loops, no LAPACK/BLAS calls: the matrices are 3 × 3 to 13 × 13 and the call
overhead would dominate. Used by :mod:`tsloco.dynamics.core` (Python backends) and
:mod:`tsloco.dynamics.mujoco_compiled` (the 2 kHz loop), so both run the same code.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from tsloco.jit import njit


@njit(inline="always")
def spd_solve_sized(A, B, L, X, n, m):
    """:func:`spd_solve_into` for an n × n A and m right-hand sides given as arguments:
    inlined, so that a caller passing sizes known when compiling gets its loops unrolled."""
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            raise ValueError("matrix is not positive definite")
        inv = 1.0 / np.sqrt(s)  # one division per column, then products
        L[j, j] = inv
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s * inv
    for i in range(n):  # L Y = B, all right-hand sides together
        for c in range(m):
            s = B[i, c]
            for k in range(i):
                s -= L[i, k] * X[k, c]
            X[i, c] = s * L[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ X = Y
        for c in range(m):
            s = X[i, c]
            for k in range(i + 1, n):
                s -= L[k, i] * X[k, c]
            X[i, c] = s * L[i, i]


@njit
def spd_solve_into(A, B, L, X):
    """X = A⁻¹ B for a small symmetric positive definite A (Cholesky; only A's lower
    triangle is read), into the given L (n × n, the factor; its diagonal holds the
    reciprocals 1 / L_jj) and X (n × m): no allocation, for the 2 kHz loop."""
    spd_solve_sized(A, B, L, X, A.shape[0], B.shape[1])


@njit
def spd_solve(A, B):
    """X = A⁻¹ B for a small symmetric positive definite A (Cholesky)."""
    X = np.empty((A.shape[0], B.shape[1]))
    spd_solve_into(A, B, np.empty((A.shape[0], A.shape[0])), X)
    return X


@njit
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


@njit
def dependent_map(A, B):
    """−(AᵀA)⁻¹ Aᵀ B: dependent velocities per unit independent velocity (least squares)."""
    return -spd_solve(matmul(A, A, True), matmul(A, B, True))


class DepWork(NamedTuple):
    """Scratch of :func:`dependent_map_into` for nd dependent and nt independent dofs:
    AᵀA (nd, nd), AᵀB (nd, nt), the Cholesky factor (nd, nd) and the solution (nd, nt)."""

    AtA: np.ndarray
    AtB: np.ndarray
    L: np.ndarray
    X: np.ndarray


@njit
def dep_work(nd, nt):
    """A :class:`DepWork` for nd dependent and nt independent dofs."""
    return DepWork(np.empty((nd, nd)), np.empty((nd, nt)), np.empty((nd, nd)), np.empty((nd, nt)))


@njit(inline="always")
def dependent_map_sized(Jc, nr, nd, nt, out, work):
    """:func:`dependent_map_into` for nr loop rows, nd dependent and nt independent dofs
    given as arguments: inlined, so that sizes known when compiling unroll its loops
    (the same operations in the same order)."""
    AtA, AtB, L, X = work
    AtA[:] = 0.0
    AtB[:] = 0.0
    for r in range(nr):
        for i in range(nd):
            a = Jc[r, nt + i]
            for j in range(i + 1):  # the lower triangle: all spd_solve_into reads
                AtA[i, j] += a * Jc[r, nt + j]
            for j in range(nt):
                AtB[i, j] += a * Jc[r, j]
    spd_solve_sized(AtA, AtB, L, X, nd, nt)
    for i in range(nd):
        for j in range(nt):
            out[i, j] = -X[i, j]


@njit
def dependent_map_into(Jc, nt, out, work):
    """``out`` (nd × nt) = −(AᵀA)⁻¹ Aᵀ B with B = Jc[:, :nt], A = Jc[:, nt:] (no copies of
    A, B; ``work``: a :class:`DepWork`)."""
    dependent_map_sized(Jc, Jc.shape[0], Jc.shape[1] - nt, nt, out, work)


@njit(inline="always")
def inv3_into(A, R):
    """R = A⁻¹ for a 3 × 3 matrix, by cofactors (R must not be A)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    if det == 0.0:
        raise ValueError("singular 3 x 3 matrix")
    inv = 1.0 / det
    R[0, 0], R[1, 0], R[2, 0] = c00 * inv, c01 * inv, c02 * inv
    R[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) * inv
    R[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) * inv
    R[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) * inv
    R[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) * inv
    R[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) * inv
    R[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) * inv


@njit
def inv3(A):
    """Inverse of a 3 × 3 matrix by cofactors."""
    R = np.empty((3, 3))
    inv3_into(A, R)
    return R


class OpSpaceWork(NamedTuple):
    """Scratch of :func:`leg_operational_space3_into`: M⁻¹, J M⁻¹, J M⁻¹ Jᵀ (3, 3), J M⁻¹ G (3,)."""

    Minv: np.ndarray
    JMinv: np.ndarray
    JMJt: np.ndarray
    a: np.ndarray


@njit
def op_space_work():
    """An :class:`OpSpaceWork`."""
    return OpSpaceWork(np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3))


@njit(inline="always")
def leg_operational_space3_into(J, M, G, Lam, g, work):
    """Λ = (J M⁻¹ Jᵀ)⁻¹ and the gravity term g = Λ J M⁻¹ G of one leg with three task
    joints (fixed-pelvis model), into ``Lam`` (3, 3) and ``g`` (3,); ``work``: an
    :class:`OpSpaceWork`."""
    Minv, JMinv, JMJt, a = work
    inv3_into(M, Minv)
    JMinv[:] = 0.0
    JMJt[:] = 0.0
    a[:] = 0.0
    g[:] = 0.0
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
    inv3_into(JMJt, Lam)
    for i in range(3):
        for k in range(3):
            g[i] += Lam[i, k] * a[k]


@njit
def leg_operational_space(J, M, G):
    """Λ = (J M⁻¹ Jᵀ)⁻¹ and the gravity term Λ J M⁻¹ G of one leg (fixed-pelvis model)."""
    if J.shape[0] == 3 and J.shape[1] == 3:
        Lam, g = np.empty((3, 3)), np.empty(3)
        leg_operational_space3_into(J, M, G, Lam, g, op_space_work())
        return Lam, g
    MinvJt = spd_solve(M, np.ascontiguousarray(J.T))
    Lam = spd_solve(matmul(J, MinvJt), np.eye(J.shape[0]))
    a = matmul(MinvJt, G.reshape(-1, 1), True)  # J M⁻¹ G
    return Lam, matmul(Lam, a)[:, 0]
