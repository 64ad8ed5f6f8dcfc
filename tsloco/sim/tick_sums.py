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

import numpy as np
from numba import njit

STANCE, SWING, PHI = 0, 2, 4  # two entries each (left, right)
DVX, DVZ, DZ, ORIENT, ABS_Y, ABS_VY, FOOT_ORIENT, LIN_ACC, ANG_VEL, VX = range(6, 16)
GRF, FREF = 16, 22  # six entries each: left xyz, right xyz
N_FEATURES = 28


@njit(cache=True)
def quat_w_abs(R, off):
    """|w| of the rotation matrix stored row-major at R[off:off+9]."""
    tr = R[off] + R[off + 4] + R[off + 8]
    return 0.5 * np.sqrt(max(1.0 + tr, 0.0))


@njit(cache=True)
def accumulate_features(acc, qpos, qvel, qacc, site_xpos, site_xmat, site_vel, foot_site, ref_phi,
                        base_z_ref, base_vx_ref, base_vz_ref, swing_height, swing_vel_weight):
    """Add this tick's unscaled features to ``acc`` (N_FEATURES,).

    ``site_vel`` (2, 3): world linear velocities of the sole sites.
    """
    for k in range(2):
        s = foot_site[k]
        z = site_xpos[s, 2]
        v = np.sqrt(site_vel[k, 0] ** 2 + site_vel[k, 1] ** 2 + site_vel[k, 2] ** 2)
        acc[STANCE + k] += z * z + v
        sw = (swing_height - z) ** 2
        acc[SWING + k] += sw * v if swing_vel_weight else sw
        acc[PHI + k] += ref_phi[k]
        acc[FOOT_ORIENT] += 0.5 * (1.0 - quat_w_abs(site_xmat[s], 0))
    acc[DVX] += abs(qvel[0] - base_vx_ref)
    acc[DVZ] += abs(qvel[2] - base_vz_ref)
    acc[DZ] += abs(qpos[2] - base_z_ref)
    acc[ORIENT] += 1.0 - abs(qpos[3])
    acc[ABS_Y] += abs(qpos[1])
    acc[ABS_VY] += abs(qvel[1])
    acc[LIN_ACC] += np.sqrt(qacc[0] ** 2 + qacc[1] ** 2 + qacc[2] ** 2)
    acc[ANG_VEL] += np.sqrt(qvel[3] ** 2 + qvel[4] ** 2 + qvel[5] ** 2)
    acc[VX] += qvel[0]
