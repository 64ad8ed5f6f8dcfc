"""Compiled MuJoCo backend for the 2 kHz loop: the controller's leg dynamics from
``mjData`` arrays, with no Python and no MuJoCo call per tick.

Same quantities and formulation as :func:`tsloco.dynamics.core.reduce` restricted to
what the task-space controller needs per leg (J_leg, Λ, gravity term, x, ẋ), but
computed from the kinematics ``mj_step1`` already produced: joint axes and anchors
(``xaxis``, ``xanchor``, ``xmat``), sites, subtree centres of mass and the mass
matrix. Point Jacobians are built column by column (axis × (p − anchor) for each
ancestor dof), gravity as G_j = m_sub g [axis_j × (c_sub − anchor_j)]_z. Tests check
every output against the Python backends.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from tsloco.dynamics.linalg import (DepWork, OpSpaceWork, dep_work, dependent_map_sized,
                                    leg_operational_space3_into, op_space_work)
from tsloco.dynamics.core import Partition
from tsloco.dynamics.mujoco_backend import GRAVITY, loop_equalities
from tsloco.jit import njit
from tsloco.robot.model import SIDES
from tsloco.robot.state import TASK_MOTORS, RobotIndex, check_frame, yaw_wxyz

FREE_LIN, FREE_ROT, BALL, HINGE = 0, 1, 2, 3
# Cassie's leg: 13 tree dofs, 3 task joints, 8 active dofs (the task joints and the 5
# loop-dependent ones). The leg kernel is compiled for these sizes as constants, which
# unrolls its loops: 3.9 → 3.4 µs per call, and 2.2 µs with its helpers inlined (docs/performance.md,
# "Measured levers"); LegLayout.from_model refuses a model whose legs have other sizes.
CASSIE_LEG = (13, 3, 8)
# Rows of one leg's loop-closure residual c = p1 − p2: its two ``connect`` loops
# (LegLayout.loop_body) × 3 coordinates.
LOOP_ROWS = 6


class MjArrays(NamedTuple):
    """The ``mjData`` arrays :func:`leg_task_dynamics` reads, 2-D as in ``mjData``
    (xpos (nbody, 3), xmat (nbody, 9), …), and the mass matrix as MuJoCo stores it
    (``mjData.M``, sparse; :attr:`LegLayout.M_adr` says where each leg entry is)."""

    qpos: np.ndarray
    qvel: np.ndarray
    M: np.ndarray  # mjData.M: the sparse mass matrix
    xpos: np.ndarray
    xmat: np.ndarray
    xanchor: np.ndarray
    xaxis: np.ndarray
    site_xpos: np.ndarray
    subtree_com: np.ndarray

    @classmethod
    def of(cls, d: mujoco.MjData) -> "MjArrays":
        return cls(d.qpos, d.qvel, d.M, d.xpos, d.xmat, d.xanchor, d.xaxis, d.site_xpos, d.subtree_com)


class LegLayout(NamedTuple):
    """Static index arrays of the model for :func:`leg_task_dynamics` (a NamedTuple, so
    compiled code takes it as one argument)."""

    leg_dofs: np.ndarray  # (2, 13) tree dofs of each leg
    dep_l: np.ndarray  # (5,) local indices of the loop-dependent dofs
    task_l: np.ndarray  # (3,) local indices of hip roll, hip pitch, knee
    dof_kind: np.ndarray  # (nv,) FREE_LIN, FREE_ROT, BALL or HINGE
    dof_jnt: np.ndarray  # (nv,) joint of each dof
    dof_body: np.ndarray  # (nv,) body of each dof
    dof_sub: np.ndarray  # (nv,) index within a free or ball joint (0..2)
    moves: np.ndarray  # (nbody, nv) bool: dof j moves body b (j is an ancestor dof of b)
    subtree_mass: np.ndarray
    loop_body: np.ndarray  # (2, 2, 2) leg, loop, end
    loop_anchor: np.ndarray  # (2, 2, 2, 3) local anchor points
    foot_site: np.ndarray  # (2,)
    foot_body: np.ndarray  # (2,)
    M_adr: np.ndarray  # (2, na, na) where M[dof_i, dof_j] of leg active dofs i, j is in M (−1: zero)
    pelvis: int
    pelvis_frame: bool  # task-space frame: pelvis (True) or heading (False)

    @classmethod
    def from_model(cls, m: mujoco.MjModel, frame: str = "heading") -> "LegLayout":
        part, idx = Partition.from_model(m), RobotIndex.from_model(m)
        # each leg's tree dofs: those of the bodies named after its side; the kernel uses
        # one set of local indices (task joints, loop-dependent dofs) for both legs
        side = [m.body(m.dof_bodyid[j]).name.split("-")[0] for j in range(m.nv)]
        leg_dofs = np.array([[j for j in range(m.nv) if side[j] == s] for s in SIDES])
        local = [{int(j): i for i, j in enumerate(dofs)} for dofs in leg_dofs]
        dep = [[local[k][int(j)] for j in part.dep if int(j) in local[k]] for k in range(2)]
        task = [[local[k][int(idx.motor_dof[5 * k + i])] for i in TASK_MOTORS] for k in range(2)]
        if dep[0] != dep[1] or task[0] != task[1] or 2 * leg_dofs.shape[1] + 6 != m.nv:
            raise ValueError("unexpected Cassie dof layout: the legs differ")
        dep_l, task_l = np.array(dep[0]), np.array(task[0])
        if (leg_dofs.shape[1], len(task_l), len(task_l) + len(dep_l)) != CASSIE_LEG:
            raise ValueError(f"the compiled leg kernel is specialized to Cassie's legs (dofs, task joints, "
                             f"active dofs) = {CASSIE_LEG}; this model's are "
                             f"{(leg_dofs.shape[1], len(task_l), len(task_l) + len(dep_l))}")
        kind = np.empty(m.nv, np.int64)
        sub = np.zeros(m.nv, np.int64)
        for j in range(m.nv):
            jt, adr = m.dof_jntid[j], m.jnt_dofadr[m.dof_jntid[j]]
            t = m.jnt_type[jt]
            if t == mujoco.mjtJoint.mjJNT_FREE:
                kind[j] = FREE_LIN if j - adr < 3 else FREE_ROT
                sub[j] = (j - adr) % 3
            elif t == mujoco.mjtJoint.mjJNT_BALL:
                kind[j], sub[j] = BALL, j - adr
            else:
                kind[j] = HINGE
        moves = np.zeros((m.nbody, m.nv), np.bool_)
        for b in range(m.nbody):
            bb = b
            while bb > 0 and m.body_dofnum[bb] == 0:
                bb = m.body_parentid[bb]
            j = m.body_dofadr[bb] + m.body_dofnum[bb] - 1 if bb > 0 else -1
            while j >= 0:
                moves[b, j] = True
                j = m.dof_parentid[j]
        eqs = loop_equalities(m)
        loop_body = np.zeros((2, 2, 2), np.int64)
        loop_anchor = np.zeros((2, 2, 2, 3))
        for e in eqs:
            b1, b2 = m.eq_obj1id[e], m.eq_obj2id[e]
            leg = 0 if m.body(b1).name.startswith("left") else 1
            slot = 0 if "plantar" in m.body(b1).name else 1
            loop_body[leg, slot] = (b1, b2)
            loop_anchor[leg, slot] = (m.eq_data[e, 0:3], m.eq_data[e, 3:6])
        return cls(leg_dofs=leg_dofs, dep_l=dep_l, task_l=task_l, dof_kind=kind,
                   M_adr=_mass_addresses(m, leg_dofs, np.concatenate([task_l, dep_l])),
                   dof_jnt=m.dof_jntid.astype(np.int64), dof_body=m.dof_bodyid.astype(np.int64),
                   dof_sub=sub, moves=moves, subtree_mass=m.body_subtreemass.copy(),
                   loop_body=loop_body, loop_anchor=loop_anchor,
                   foot_site=idx.foot_site.astype(np.int64), foot_body=idx.foot_body.astype(np.int64),
                   pelvis=int(idx.pelvis_body), pelvis_frame=check_frame(frame) == "pelvis")


def _mass_addresses(m: mujoco.MjModel, leg_dofs: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Where each entry M[i, j] of the legs' active dofs lives in MuJoCo's sparse
    ``mjData.M`` (−1: structurally zero), found by filling ``M`` with its own indices and
    expanding it with ``mj_fullM``: no assumption about MuJoCo's storage order."""
    d = mujoco.MjData(m)
    d.M[:] = np.arange(1, d.M.size + 1)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    dofs = leg_dofs[:, active]  # (2, na)
    return full[dofs[:, :, None], dofs[:, None, :]].astype(np.int64) - 1


@njit(inline="always")
def heading_into(q, R):
    """R (3, 3) = the heading rotation (yaw only) of the quaternion q (wxyz)."""
    yaw = yaw_wxyz(q[0], q[1], q[2], q[3])
    c, s = np.cos(yaw), np.sin(yaw)
    R[:] = 0.0
    R[0, 0], R[0, 1], R[1, 0], R[1, 1], R[2, 2] = c, -s, s, c, 1.0


@njit
def heading_from_quat(q):
    """Compiled :func:`tsloco.robot.heading_rotation` for one quaternion."""
    R = np.empty((3, 3))
    heading_into(q, R)
    return R


@njit(inline="always")
def _dof_frame(j, kind, jnt, body, sub, xmat, xanchor, xaxis, axis, anchor):
    """World axis and anchor of dof j (written into ``axis``/``anchor``)."""
    for r in range(3):
        if kind[j] == HINGE:
            axis[r] = xaxis[jnt[j], r]
        else:  # ball: the body frame's axes (MuJoCo ball dofs are local angular velocity)
            axis[r] = xmat[body[j], 3 * r + sub[j]]
        anchor[r] = xanchor[jnt[j], r]


@njit(inline="always")
def _point_jac_add(J, row, p, b, dofs, cols, axes, anchors, moves, sign):
    """J[row:row+3, i] += sign · ∂p/∂q for the leg dofs cols[i], p a world point on body b
    (column = axis × (p − anchor) if the dof moves body b)."""
    for i in range(cols.shape[0]):
        c = cols[i]
        if moves[b, dofs[c]]:
            a, o = axes[c], anchors[c]
            r0, r1, r2 = p[0] - o[0], p[1] - o[1], p[2] - o[2]
            J[row, i] += sign * (a[1] * r2 - a[2] * r1)
            J[row + 1, i] += sign * (a[2] * r0 - a[0] * r2)
            J[row + 2, i] += sign * (a[0] * r1 - a[1] * r0)


@njit(inline="always")
def _point_jac_into(J, row, p, b, dofs, cols, axes, anchors, moves, sign):
    J[row:row + 3] = 0.0
    _point_jac_add(J, row, p, b, dofs, cols, axes, anchors, moves, sign)


@njit(inline="always")
def _world_point(xpos, xmat, b, local, p):
    for r in range(3):
        p[r] = xpos[b, r] + xmat[b, 3 * r] * local[0] + xmat[b, 3 * r + 1] * local[1] + xmat[b, 3 * r + 2] * local[2]
    return p


@njit(inline="always")
def leg_dof_frames_into(lay, k, xmat, xanchor, xaxis, axes, anchors):
    """World axis and anchor of each of leg k's dofs into ``axes``, ``anchors`` (n, 3)."""
    dofs = lay.leg_dofs[k]
    for c in range(dofs.shape[0]):
        _dof_frame(dofs[c], lay.dof_kind, lay.dof_jnt, lay.dof_body, lay.dof_sub, xmat, xanchor, xaxis, axes[c],
                   anchors[c])


@njit(inline="always")
def loop_rows_into(Jc, lay, k, s, cols, xpos, xmat, axes, anchors, p1, p2):
    """Leg k's loop s: its two anchor points p1, p2 (world) and the rows 3s … 3s + 2 of the
    loop-closure Jacobian J(p1) − J(p2) over the leg dofs ``cols`` (local indices)."""
    b1, b2 = lay.loop_body[k, s, 0], lay.loop_body[k, s, 1]
    dofs = lay.leg_dofs[k]
    _world_point(xpos, xmat, b1, lay.loop_anchor[k, s, 0], p1)
    _world_point(xpos, xmat, b2, lay.loop_anchor[k, s, 1], p2)
    _point_jac_into(Jc, 3 * s, p1, b1, dofs, cols, axes, anchors, lay.moves, 1.0)
    _point_jac_add(Jc, 3 * s, p2, b2, dofs, cols, axes, anchors, lay.moves, -1.0)


class LegWork(NamedTuple):
    """Preallocated arrays of :func:`leg_task_dynamics_into` (the 2 kHz loop allocates
    nothing per tick): its outputs J (2, 3, 3), Lam (2, 3, 3), grav (2, 3), x (2, 3),
    xd (2, 3), then scratch sized by the layout (:func:`leg_work`)."""

    J: np.ndarray
    Lam: np.ndarray
    grav: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    R_h: np.ndarray  # (3, 3) task-space frame → world
    active: np.ndarray  # (na,) local indices: task joints first, then dependent dofs
    w_pel: np.ndarray  # (3,) pelvis angular velocity in the world
    axes: np.ndarray  # (n, 3) world axis of each leg dof
    anchors: np.ndarray  # (n, 3)
    p1: np.ndarray
    p2: np.ndarray
    full: np.ndarray  # (n,) 0..n-1
    Jc: np.ndarray  # (LOOP_ROWS, na) loop-closure Jacobian on the active dofs
    Gam: np.ndarray  # (na, nt) Γ restricted to the task joints
    MG: np.ndarray  # (na, nt) M Γ
    M_leg: np.ndarray  # (nt, nt)
    G_leg: np.ndarray  # (nt,)
    J_site: np.ndarray  # (3, n) foot point Jacobian, world
    J_w: np.ndarray  # (3, nt)
    v: np.ndarray
    dp: np.ndarray
    dep: DepWork
    op: OpSpaceWork


@njit
def leg_work(lay):
    """A :class:`LegWork` for the layout ``lay`` (:class:`LegLayout`)."""
    n, nd, nt = lay.leg_dofs.shape[1], lay.dep_l.shape[0], lay.task_l.shape[0]
    na = nd + nt
    active = np.empty(na, np.int64)
    active[:nt] = lay.task_l
    active[nt:] = lay.dep_l
    return LegWork(np.empty((2, 3, 3)), np.empty((2, 3, 3)), np.empty((2, 3)), np.empty((2, 3)),
                   np.empty((2, 3)), np.empty((3, 3)), active, np.empty(3), np.empty((n, 3)),
                   np.empty((n, 3)), np.empty(3), np.empty(3), np.arange(n), np.empty((LOOP_ROWS, na)),
                   np.empty((na, nt)), np.empty((na, nt)), np.empty((nt, nt)), np.empty(nt), np.empty((3, n)),
                   np.empty((3, nt)), np.empty(3), np.empty(3), dep_work(nd, nt), op_space_work())


@njit
def leg_task_dynamics_into(data, lay, work):
    """Per-leg J_leg, Λ, gravity term (task joints), x and ẋ in the task-space frame,
    written into ``work`` (:class:`LegWork`: ``work.J``, ``.Lam``, ``.grav``, ``.x``,
    ``.xd``): the heading frame, or with ``pelvis_frame`` the pelvis's own
    (x = Rᵀ(p − p_pelvis), ẋ = Rᵀ J_leg q̇_leg: the pelvis's rotation moves the frame
    with the foot).

    ``data``: :class:`MjArrays`; ``lay``: :class:`LegLayout`. Shapes: J (2, 3, 3),
    Lam (2, 3, 3), grav (2, 3), x (2, 3), xd (2, 3).
    Γ restricted to the task joints is nonzero only on the task and dependent rows
    ("active" dofs), so only those columns of the Jacobians are formed.
    """
    _leg_task_dynamics_sized(data, lay, work, CASSIE_LEG[0], CASSIE_LEG[1], CASSIE_LEG[2])


@njit(inline="always")
def _leg_task_dynamics_sized(data, lay, work, n, nt, na):
    """:func:`leg_task_dynamics_into` for n leg dofs, nt task and na active dofs given as
    arguments: inlined, so that Cassie's sizes (:data:`CASSIE_LEG`), known when compiling,
    unroll its loops (the same operations in the same order: bitwise the same)."""
    # every field unpacked once: the inner loops then index plain arrays
    qpos, qvel, M, xpos, xmat, xanchor, xaxis, site_xpos, com = data
    # (the dof frames and loop rows read theirs from ``lay``: leg_dof_frames_into, loop_rows_into)
    (leg_dofs, _, _, _, _, body, _, moves, subtree_mass, _, _, foot_site, foot_body, M_adr, pelvis,
     pelvis_frame) = lay
    (J_out, L_out, g_out, x_out, xd_out, R_h, active, w_pel, axes, anchors, p1, p2, full, Jc, Gam, MG,
     M_leg, G_leg, J_site, J_w, v, dp, dep, op) = work
    if pelvis_frame:
        for r in range(3):
            for c in range(3):
                R_h[r, c] = xmat[pelvis, 3 * r + c]
    else:
        heading_into(qpos[3:7], R_h)
    x_out[:] = 0.0
    xd_out[:] = 0.0
    for r in range(3):
        w_pel[r] = xmat[pelvis, 3 * r] * qvel[3] + xmat[pelvis, 3 * r + 1] * qvel[4] + xmat[pelvis, 3 * r + 2] * qvel[5]
    for k in range(2):
        dofs = leg_dofs[k]
        leg_dof_frames_into(lay, k, xmat, xanchor, xaxis, axes, anchors)
        for s in range(2):
            loop_rows_into(Jc, lay, k, s, active, xpos, xmat, axes, anchors, p1, p2)
        Gam[:] = 0.0
        for i in range(nt):
            Gam[i, i] = 1.0
        dependent_map_sized(Jc, LOOP_ROWS, na - nt, nt, Gam[nt:], dep)
        # M_leg = Γᵀ (M Γ) and G_leg = Γᵀ G over the active dofs (M Γ first: 3 columns)
        G_leg[:] = 0.0
        for i in range(na):
            di = dofs[active[i]]
            a, o = axes[active[i]], anchors[active[i]]
            b = body[di]
            gi = subtree_mass[b] * 9.81 * (a[0] * (com[b, 1] - o[1]) - a[1] * (com[b, 0] - o[0]))
            for u in range(nt):
                G_leg[u] += Gam[i, u] * gi
            for w in range(nt):  # Γ's task rows are the identity
                adr = M_adr[k, i, w]
                MG[i, w] = M[adr] if adr >= 0 else 0.0
            for j in range(nt, na):
                adr = M_adr[k, i, j]
                if adr >= 0:
                    mij = M[adr]
                    for w in range(nt):
                        MG[i, w] += mij * Gam[j, w]
        for u in range(nt):
            for w in range(u, nt):  # symmetric
                m_uw = MG[u, w]
                for i in range(nt, na):
                    m_uw += Gam[i, u] * MG[i, w]
                M_leg[u, w] = m_uw
                M_leg[w, u] = m_uw
        p = site_xpos[foot_site[k]]
        _point_jac_into(J_site, 0, p, foot_body[k], dofs, full, axes, anchors, moves, 1.0)
        J_w[:] = 0.0
        for i in range(na):
            for r in range(3):
                for u in range(nt):
                    J_w[r, u] += J_site[r, active[i]] * Gam[i, u]
        J_leg = J_out[k]  # R_hᵀ J_w
        for r in range(3):
            for u in range(nt):
                J_leg[r, u] = R_h[0, r] * J_w[0, u] + R_h[1, r] * J_w[1, u] + R_h[2, r] * J_w[2, u]
        leg_operational_space3_into(J_leg, M_leg, G_leg, L_out[k], g_out[k], op)
        for r in range(3):
            dp[r] = p[r] - xpos[pelvis, r]
            v[r] = 0.0
        for c in range(n):
            for r in range(3):
                v[r] += J_site[r, c] * qvel[dofs[c]]
        if not pelvis_frame:  # heading frame: the pelvis's rotation moves the foot
            v[0] += w_pel[1] * dp[2] - w_pel[2] * dp[1]
            v[1] += w_pel[2] * dp[0] - w_pel[0] * dp[2]
            v[2] += w_pel[0] * dp[1] - w_pel[1] * dp[0]
        for r in range(3):
            for c in range(3):
                x_out[k, r] += R_h[c, r] * dp[c]
                xd_out[k, r] += R_h[c, r] * v[c]


@njit
def leg_task_dynamics(data, lay):
    """:func:`leg_task_dynamics_into` with a fresh workspace; returns J (2, 3, 3),
    Lam (2, 3, 3), grav (2, 3), x (2, 3), xd (2, 3)."""
    work = leg_work(lay)
    leg_task_dynamics_into(data, lay, work)
    return work.J, work.Lam, work.grav, work.x, work.xd


def leg_task_dynamics_from_data(d: mujoco.MjData, layout: LegLayout):
    """Convenience wrapper for tests/Python callers (kinematics and ``M`` must be current)."""
    return leg_task_dynamics(MjArrays.of(d), layout)


del GRAVITY  # the kernel hard-codes g = 9.81 m/s² like the MuJoCo backend
