"""Building the library file from optimized gaits (paper: "References").

For each commanded speed (0.0–2.0 m/s in 0.1 steps) the spring-mass gait is optimized
(:mod:`tsloco.references.spring_mass`, continuation in speed from 1.0 m/s, with a cold
start as fallback), sampled on the phase grid and turned into references relative to
the pelvis origin:

* pelvis origin = CoM − c, with c the CoM offset from the pelvis origin of the MuJoCo
  model at its standing keyframe ``home`` (heading frame; lateral part set to 0 for
  left/right symmetry): c = (−0.0176, 0, −0.1285) m for Menagerie's Cassie;
* stance feet: the optimized footholds (fixed in the world); swing feet: a smooth
  curve from lift-off to touchdown in the world, horizontal cubic blend 3s² − 2s³
  (zero velocity at both ends) and vertical h · 64 s³ (1 − s)³ (apex h =
  ``swing_height`` at mid-swing, zero velocity and acceleration at both ends), s the
  swing progress. A foot at rest in the world at touchdown must overtake the pelvis
  just before it (relative to the pelvis it swings out and back); the cubic blend
  keeps that overshoot small (≈ 2 cm at 2 m/s; a minimum-jerk blend gave ≈ 6 cm,
  beyond the knee's reach at 1.9–2.0 m/s);
* F_ref: each leg's spring force along the leg (a GRF on the foot, heading frame)
  ÷ the spring-mass model's body weight;
* joint references: IK of the same foot references (:mod:`tsloco.references.ik`).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass

import numpy as np

from tsloco.references.library import (FORMAT_VERSION, N_CHANNELS, SLICES, PACKAGED, library_path,
                                       table_hash)
from tsloco.references.spring_mass import BOUNCING, Gait, GaitOptimizer, SpringMassParams

# the model parameters of each packaged library (``python -m tsloco.references build --library``)
LIBRARY_PARAMS = {"default": SpringMassParams(), "bouncing": BOUNCING}


@dataclass(frozen=True)
class LibraryParams:
    """How the library is sampled (stored in the file with the model parameters)."""

    speeds: tuple[float, ...] = tuple(round(0.1 * i, 1) for i in range(21))
    n_phase: int = 200
    swing_height: float = 0.15  # m, the paper's swing clearance
    phi_ramp: float = 0.075  # default φ ramp width (the loader can override it)
    seed_speed: float = 1.0  # continuation starts here


def standing_com_offset(m=None) -> np.ndarray:
    """CoM − pelvis origin (m, heading frame) at the model's ``home`` keyframe, y := 0."""
    import mujoco

    from tsloco.robot.model import robot_model
    from tsloco.robot.state import RobotIndex

    m = m or robot_model()
    d = mujoco.MjData(m)
    d.qpos[:] = m.key_qpos[0]
    mujoco.mj_forward(m, d)
    idx = RobotIndex.from_model(m)
    c = d.subtree_com[idx.pelvis_body] - d.xpos[idx.pelvis_body]
    c[1] = 0.0
    return c


def optimize_gaits(params: SpringMassParams, speeds, seed_speed: float = 1.0, progress=None):
    """Optimized gaits by speed: continuation from ``seed_speed`` down and up."""
    opt = GaitOptimizer(params)
    speeds = [float(s) for s in speeds]
    seed = min(speeds, key=lambda s: abs(s - seed_speed))
    gaits: dict[float, Gait] = {}

    def solve(v, warm):
        g = opt.solve(v, warm) if warm is not None else None
        if g is None or not g.success:
            cold = opt.solve(v)
            if g is None or (cold.success and (not g.success or cold.cost < g.cost)):
                g = cold
        if progress:
            progress(v, g)
        return g

    gaits[seed] = solve(seed, None)
    i0 = speeds.index(seed)
    for order in (speeds[i0 - 1::-1] if i0 > 0 else [], speeds[i0 + 1:]):
        prev = gaits[seed]
        for v in order:
            gaits[v] = prev = solve(v, prev)
    return [gaits[v] for v in speeds]


def _swing_curve(s, s_rate, p0, p1, h):
    """Foot position and velocity along a swing (world), s ∈ [0, 1] the progress."""
    b = 3 * s**2 - 2 * s**3
    db = (6 * s - 6 * s**2) * s_rate
    bump = 64 * s**3 * (1 - s) ** 3
    dbump = 64 * (3 * s**2 * (1 - s) ** 3 - 3 * s**3 * (1 - s) ** 2) * s_rate
    pos = p0 + (p1 - p0) * b + np.array([0.0, 0.0, h]) * bump
    vel = (p1 - p0) * db + np.array([0.0, 0.0, h]) * dbump
    return pos, vel, bump, dbump


def gait_events(g: Gait) -> np.ndarray:
    """Phases of (left touchdown, left lift-off, right touchdown, right lift-off)."""
    D = g.ds_fraction
    return np.array([0.5 - D / 2, 0.0, 1.0 - D / 2, 0.5])


def sample_gait(g: Gait, lp: LibraryParams, com_offset: np.ndarray) -> np.ndarray:
    """The table rows (n_phase × n_channels) of one gait, without q_motor and φ."""
    S, p = SLICES, g.params
    mg = p.mass * p.gravity
    ev = gait_events(g)
    out = np.zeros((lp.n_phase, N_CHANNELS))
    for j in range(lp.n_phase):
        ph = j / lp.n_phase
        smp = g.sample(ph)
        com, vel = smp["com"], smp["com_vel"]
        pelvis = com - com_offset
        for leg in (0, 1):
            td, lo = ev[2 * leg], ev[2 * leg + 1]
            if smp["stance"][leg]:
                foot, fvel, bump, dbump = smp["foothold"][leg], np.zeros(3), 0.0, 0.0
            else:
                dur = (td - lo) % 1.0
                s = ((ph - lo) % 1.0) / dur
                foot, fvel, bump, dbump = _swing_curve(s, 1.0 / (dur * g.period),
                                                       smp["foothold"][leg],
                                                       smp["next_foothold"][leg], lp.swing_height)
            out[j, S["x_ref"].start + 3 * leg:S["x_ref"].start + 3 * leg + 3] = foot - pelvis
            out[j, S["xd_ref"].start + 3 * leg:S["xd_ref"].start + 3 * leg + 3] = fvel - vel
            # F ≥ 0 holds at the optimizer's nodes; between them a leg near zero force
            # can dip to ≈ −0.1 % mg: a leg cannot pull, so such samples are set to 0
            force = smp["force"][leg] if smp["force"][leg][2] > 0 else np.zeros(3)
            out[j, S["F_ref_bw"].start + 3 * leg:S["F_ref_bw"].start + 3 * leg + 3] = force / mg
            out[j, S["swing_bump"].start + leg] = bump
            out[j, S["swing_bump_rate"].start + leg] = dbump
        out[j, S["base_z"]] = pelvis[2]
        out[j, S["base_vx"]] = vel[0]
        out[j, S["base_vz"]] = vel[2]
        out[j, S["base_y"]] = pelvis[1]
        out[j, S["base_vy"]] = vel[1]
    return out


def build_library(path: str | None = None, params: SpringMassParams = SpringMassParams(),
                  lp: LibraryParams = LibraryParams(), progress=None) -> dict:
    """Optimize, sample, run the IK and write the library; returns a summary dict.

    ``progress(stage, i, n, info)`` is called after each gait and each speed's IK.
    """
    from tsloco.references.ik import CassieIK
    from tsloco.robot.model import robot_mass, robot_model

    t0 = time.time()
    m = robot_model()
    c = standing_com_offset(m)
    n = len(lp.speeds)
    count = {"i": 0}

    def gait_progress(v, g):
        count["i"] += 1
        if progress:
            progress("optimize", count["i"], n, dict(speed=v, cost=g.cost, success=g.success))

    gaits = optimize_gaits(params, lp.speeds, lp.seed_speed, gait_progress)
    t_opt = time.time() - t0
    table = np.stack([sample_gait(g, lp, c) for g in gaits])
    ik = CassieIK(m)
    S = SLICES
    for i in range(n):
        ik.reset()
        for j in range(lp.n_phase):
            table[i, j, S["q_motor"]] = ik.solve(table[i, j, S["x_ref"]].reshape(2, 3))
        if progress:
            progress("ik", i + 1, n, dict(speed=lp.speeds[i]))
    table = table.astype(np.float32)
    meta = {"format_version": FORMAT_VERSION, "spring_mass": params.to_dict(),
            "library": {**asdict(lp), "speeds": list(lp.speeds), "com_offset": c.tolist(),
                        "robot_mass": robot_mass(m)}}
    h = table_hash(table, meta)
    arrays = dict(
        table=table, speeds=np.array(lp.speeds), phase_grid=np.arange(lp.n_phase) / lp.n_phase,
        periods=np.array([g.period for g in gaits]),
        ds_fractions=np.array([g.ds_fraction for g in gaits]),
        events=np.stack([gait_events(g) for g in gaits]),
        gait_t=np.stack([g.t for g in gaits]), gait_state=np.stack([g.state for g in gaits]),
        gait_rate=np.stack([g.rate for g in gaits]), gait_feet=np.stack([g.feet for g in gaits]),
        gait_cost=np.array([g.cost for g in gaits]),
        gait_success=np.array([g.success for g in gaits]),
        meta=np.array(json.dumps(meta, sort_keys=True)), hash=np.array(h),
        format_version=np.array(FORMAT_VERSION))
    path = path or (library_path("bouncing") if params.bounces else PACKAGED)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    np.savez_compressed(path, **arrays)
    return dict(path=path, hash=h, seconds=time.time() - t0, optimize_seconds=t_opt,
                all_success=bool(all(g.success for g in gaits)),
                failed=[g.speed for g in gaits if not g.success])


def gait_from_library(lib, i: int) -> Gait:
    """Rebuild speed i's optimized :class:`Gait` from a loaded library (for checks)."""
    p = SpringMassParams.from_dict(lib.meta["spring_mass"])
    G = lib.gaits
    return Gait(speed=float(lib.speeds[i]), period=float(lib.periods[i]),
                ds_fraction=float(lib.ds_fractions[i]), t=G["t"][i], state=G["state"][i],
                rate=G["rate"][i], feet=G["feet"][i], cost=float(G["cost"][i]),
                success=bool(G["success"][i]), params=p)
