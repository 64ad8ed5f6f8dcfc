"""Per-tick reward features, accumulated inside the compiled 2 kHz loop.

Paper, "Reward": every term is r = exp(−(1/T) Σ_t f(s_t, a)) over the T = 50 ticks of
a policy step. The kernel sums the *unscaled* quantities below each tick (the
state at the start of the tick, after ``mj_step1``); :mod:`tsloco.env.rewards`
divides by T, applies the table's scales and the exponential. Choices the paper
leaves open (documented in ``conf/reward/paper.yaml`` too):

* foot height = the sole site's world z (the floor is z = 0); foot velocity = the
  sole site's world linear velocity (a pelvis-relative one would penalize walking);
* base position/velocity in the world frame; base linear acceleration = the free
  joint's world linear acceleration from the last step (gravity excluded);
* quaternion similarity |⟨q, (1, 0, 0, 0)⟩| = |w| (q and −q are one rotation); the
  foot term compares the sole sites' world orientation, mean of both feet.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from tsloco.jit import njit
from tsloco.references.table import BASE_VX, BASE_VZ, BASE_Z, F_REF, PHI as REF_PHI

# the sums, in order: (name, entries); two entries are left, right; six are left xyz, right xyz
SLOTS = (
    ("stance", 2),  # foot height² + speed (stance-foot term)
    ("swing", 2),  # (swing height − foot height)² (× speed with swing_vel_weight)
    ("phi", 2),  # the reference's φ
    ("dvx", 1), ("dvz", 1), ("dz", 1),  # |base − reference|: forward, vertical velocity, height
    ("orient", 1),  # 1 − |w| of the pelvis quaternion
    ("abs_y", 1), ("abs_vy", 1),  # |lateral position|, |lateral velocity|
    ("foot_orient", 1),  # mean over the feet of (1 − |w|)/2 of the sole site's orientation
    ("lin_acc", 1), ("ang_vel", 1),  # |base linear acceleration|, |base angular velocity|
    ("vx", 1),  # forward velocity (for the speed error)
    ("grf", 6),  # measured GRF (world, on the foot)
    ("fref", 6),  # the reference's F_ref
)
_OFFSETS = np.cumsum([0] + [n for _, n in SLOTS])
SLOT = {name: slice(int(_OFFSETS[i]), int(_OFFSETS[i + 1])) for i, (name, _) in enumerate(SLOTS)}
(STANCE, SWING, PHI, DVX, DVZ, DZ, ORIENT, ABS_Y, ABS_VY, FOOT_ORIENT, LIN_ACC, ANG_VEL, VX, GRF,
 FREF) = (SLOT[name].start for name, _ in SLOTS)
N_FEATURES = int(_OFFSETS[-1])


class TickSumOptions(NamedTuple):
    """The reward's open choices that change what is summed (``conf/reward``)."""

    swing_height: float  # m
    swing_vel_weight: bool  # weight the swing term by the foot speed


@njit
def quat_w_abs(R, off):
    """|w| of the rotation matrix stored row-major at R[off:off+9]."""
    tr = R[off] + R[off + 4] + R[off + 8]
    return 0.5 * np.sqrt(max(1.0 + tr, 0.0))


@njit
def accumulate_features(acc, qpos, qvel, qacc, site_xpos, site_xmat, site_vel, foot_site, ref, opts):
    """Add this tick's unscaled features to ``acc`` (N_FEATURES,), all but the GRF
    (:func:`add_grf`, after the step).

    ``site_vel`` (2, 3): world linear velocities of the sole sites; ``ref``: the reference
    row at the current phase; ``opts``: :class:`TickSumOptions`.
    """
    swing_height, ref_phi = opts.swing_height, ref[REF_PHI]
    for k in range(2):
        s = foot_site[k]
        z = site_xpos[s, 2]
        v = np.sqrt(site_vel[k, 0] ** 2 + site_vel[k, 1] ** 2 + site_vel[k, 2] ** 2)
        acc[STANCE + k] += z * z + v
        sw = (swing_height - z) ** 2
        acc[SWING + k] += sw * v if opts.swing_vel_weight else sw
        acc[PHI + k] += ref_phi[k]
        acc[FOOT_ORIENT] += 0.5 * (1.0 - quat_w_abs(site_xmat[s], 0))
    acc[DVX] += abs(qvel[0] - ref[BASE_VX])
    acc[DVZ] += abs(qvel[2] - ref[BASE_VZ])
    acc[DZ] += abs(qpos[2] - ref[BASE_Z])
    acc[ORIENT] += 1.0 - abs(qpos[3])
    acc[ABS_Y] += abs(qpos[1])
    acc[ABS_VY] += abs(qvel[1])
    acc[LIN_ACC] += np.sqrt(qacc[0] ** 2 + qacc[1] ** 2 + qacc[2] ** 2)
    acc[ANG_VEL] += np.sqrt(qvel[3] ** 2 + qvel[4] ** 2 + qvel[5] ** 2)
    acc[VX] += qvel[0]
    for c in range(6):
        acc[FREF + c] += ref[F_REF][c]


@njit
def add_grf(acc, sensordata, grf_adr, out):
    """Add this tick's measured GRF (world, on the foot; the contact sensors at
    ``grf_adr`` (2,)) to ``acc``, and write it to ``out`` (6,)."""
    for k in range(2):
        for c in range(3):
            f = sensordata[grf_adr[k] + c]
            acc[GRF + 3 * k + c] += f
            out[3 * k + c] = f
