"""The policy's observation (paper, "RL problem"): its layout and its compiled assembly.

Order (47), :data:`OBS_LAYOUT`: v_cmd (1); base linear velocity (3, world) and angular
velocity (3, pelvis frame); base quaternion w, x, y, z (4); motor positions (10) and
velocities (10) in the motor order; shin and tarsus positions (4) and velocities (4),
left then right; feet relative to the base in the heading frame (6, left then right);
sin and cos of 2π·phase (2). Everything is what the robot's state estimator provides
(:mod:`tsloco.robot.state`), read straight from each simulation's ``mjData``, or with
sensor noise (``randomize.obs_noise``) from the estimate the controller reads
(:mod:`tsloco.sim.estimate`, :mod:`tsloco.env.sensors`).
"""

from __future__ import annotations

import numba
import numpy as np

from tsloco.dynamics.mujoco_compiled import heading_from_quat
from tsloco.jit import njit
from tsloco.sim.batch import NBODY, NQ, NSITE, NV, QPOS, QVEL, SITE_XPOS, XPOS, BatchLoop, as_ptr

OBS_LAYOUT = (("cmd_vx", 1), ("base_linvel", 3), ("base_angvel", 3), ("base_quat", 4), ("motor_pos", 10),
              ("motor_vel", 10), ("passive_pos", 4), ("passive_vel", 4), ("feet_pos", 6), ("phase_sin_cos", 2))
_ENDS = np.cumsum([0] + [n for _, n in OBS_LAYOUT])
OBS_SLICES = {name: slice(int(_ENDS[i]), int(_ENDS[i + 1])) for i, (name, _) in enumerate(OBS_LAYOUT)}
OBS_DIM = int(_ENDS[-1])
(CMD, LINVEL, ANGVEL, QUAT, MOTOR_POS, MOTOR_VEL, PASSIVE_POS, PASSIVE_VEL, FEET,
 PHASE) = (OBS_SLICES[name].start for name, _ in OBS_LAYOUT)


@njit
def _assemble(obs, fields, dims, speed, phase, motor_q, motor_d, passive_q, passive_d, foot_site, pelvis):
    """Write every simulation's observation into ``obs`` (N, OBS_DIM)."""
    nq, nv, nbody, nsite = dims[NQ], dims[NV], dims[NBODY], dims[NSITE]
    for e in range(obs.shape[0]):
        qpos = numba.carray(as_ptr(fields[e, QPOS]), (nq,))
        qvel = numba.carray(as_ptr(fields[e, QVEL]), (nv,))
        xpos = numba.carray(as_ptr(fields[e, XPOS]), (nbody, 3))
        site_xpos = numba.carray(as_ptr(fields[e, SITE_XPOS]), (nsite, 3))
        o = obs[e]
        o[CMD] = speed[e]
        for i in range(3):
            o[LINVEL + i] = qvel[i]
            o[ANGVEL + i] = qvel[3 + i]
        for i in range(4):
            o[QUAT + i] = qpos[3 + i]
        for i in range(10):
            o[MOTOR_POS + i] = qpos[motor_q[i]]
            o[MOTOR_VEL + i] = qvel[motor_d[i]]
        for i in range(4):
            o[PASSIVE_POS + i] = qpos[passive_q[i]]
            o[PASSIVE_VEL + i] = qvel[passive_d[i]]
        R = heading_from_quat(qpos[3:7])
        for k in range(2):
            for r in range(3):
                acc = 0.0
                for c in range(3):
                    acc += (site_xpos[foot_site[k], c] - xpos[pelvis, c]) * R[c, r]
                o[FEET + 3 * k + r] = acc
        ph = 2.0 * np.pi * phase[e]
        o[PHASE], o[PHASE + 1] = np.sin(ph), np.cos(ph)


@njit
def _base_pose(out, fields, dims):
    for e in range(out.shape[0]):
        qpos = numba.carray(as_ptr(fields[e, QPOS]), (dims[NQ],))
        for i in range(7):
            out[e, i] = qpos[i]


def base_pose(loop: BatchLoop, out: np.ndarray | None = None) -> np.ndarray:
    """(N, 7) base position and quaternion (w, x, y, z) of all of ``loop``'s simulations,
    read straight from their ``mjData`` (for the terminations: height and tilt)."""
    out = np.empty((loop.n, 7)) if out is None else out
    _base_pose(out, loop.sims.fields, loop.sims.dims)
    return out


def observe(loop: BatchLoop, out: np.ndarray | None = None, estimated: bool = False) -> np.ndarray:
    """(N, OBS_DIM) observations of all of ``loop``'s simulations at their current state;
    ``estimated``: of the state estimate in the controller's ``mjData`` instead
    (sensor noise, :meth:`~tsloco.sim.batch.BatchLoop.write_estimates` first)."""
    out = np.empty((loop.n, OBS_DIM)) if out is None else out
    idx = loop.idx
    fields = loop.sims.ctrl_fields if estimated else loop.sims.fields
    _assemble(out, fields, loop.sims.dims, loop.speed, loop.phase, idx.motor_qpos, idx.motor_dof,
              idx.passive_qpos, idx.passive_dof, idx.foot_site, int(idx.pelvis_body))
    return out
