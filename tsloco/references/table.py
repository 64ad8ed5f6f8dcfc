"""The reference as the 2 kHz kernel reads it: a (speed × phase × channel) grid.

Channels: x_ref (6: left x, y, z, right x, y, z; m, heading frame, relative to the
pelvis origin), F_ref (6, N, a GRF: +z up), φ (2), q_motor (10, rad), the pelvis
reference height, forward and vertical velocity (3: m, m/s). Bilinear
interpolation, speed clamped to the grid, phase wrapping around [0, 1). The
reference library (:mod:`tsloco.references`) owns the content; this module only
lays it out for compiled code, and provides the standing reference used by tests
and benchmarks (feet under the hips, F_ref = half the weight each, φ = 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numba import njit

X_REF, F_REF, PHI, Q_MOTOR = slice(0, 6), slice(6, 12), slice(12, 14), slice(14, 24)
BASE_Z, BASE_VX, BASE_VZ = 24, 25, 26
N_CHANNELS = 27


@dataclass
class RefTable:
    speeds: np.ndarray  # (S,) ascending
    periods: np.ndarray  # (S,) gait period per speed (s)
    table: np.ndarray  # (S, P, 24) on the uniform phase grid k / P
    name: str = "reference"

    @property
    def hash(self) -> str:
        """Content hash (sha256 of the table, speeds and periods), first 16 hex digits."""
        import hashlib

        h = hashlib.sha256()
        for a in (self.speeds, self.periods, self.table):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()[:16]

    def __post_init__(self):
        self.speeds = np.ascontiguousarray(self.speeds, float)
        self.periods = np.ascontiguousarray(self.periods, float)
        self.table = np.ascontiguousarray(self.table, float)
        if self.table.ndim != 3 or self.table.shape[2] != N_CHANNELS:
            raise ValueError(f"reference table must be (speeds, phases, {N_CHANNELS})")
        if self.table.shape[0] != len(self.speeds) or len(self.periods) != len(self.speeds):
            raise ValueError("reference table, speeds and periods disagree in length")

    def evaluate(self, speed: float, phase: float) -> np.ndarray:
        return interp_ref(self.table, self.speeds, float(speed), float(phase))

    @classmethod
    def from_library(cls, lib, n_phase: int = 200) -> "RefTable":
        """Lay out a :mod:`tsloco.references` library on a uniform phase grid."""
        speeds = np.asarray(lib.speeds, float)
        phase = np.arange(n_phase) / n_phase
        V, P = np.meshgrid(speeds, phase, indexing="ij")
        ref = lib.evaluate(V, P)
        table = np.zeros((len(speeds), n_phase, N_CHANNELS))
        table[..., X_REF] = np.asarray(ref.x_ref).reshape(len(speeds), n_phase, 6)
        table[..., F_REF] = np.asarray(ref.F_ref).reshape(len(speeds), n_phase, 6)
        table[..., PHI] = np.asarray(ref.phi)
        table[..., Q_MOTOR] = np.asarray(ref.q_motor)
        table[..., BASE_Z] = np.asarray(ref.base_z)
        table[..., BASE_VX] = np.asarray(ref.base_vx)
        table[..., BASE_VZ] = np.asarray(ref.base_vz)
        periods = np.array([lib.period(v) for v in speeds])
        return cls(speeds, periods, table, name=f"library {getattr(lib, 'hash', '')}")

    def period(self, speed: float) -> float:
        return float(np.interp(speed, self.speeds, self.periods))

    @classmethod
    def standing(cls, m: mujoco.MjModel, period: float = 0.8) -> "RefTable":
        """Stand still at the ``home`` pose: feet where home puts them, F_ref = m g / 2."""
        from tsloco.robot.state import RobotIndex, read_state

        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        mujoco.mj_forward(m, d)
        idx = RobotIndex.from_model(m)
        s = read_state(m, d, idx)
        row = np.zeros(N_CHANNELS)
        row[X_REF] = s.foot_pos.ravel()
        weight = m.body_subtreemass[idx.pelvis_body] * -m.opt.gravity[2]
        row[F_REF] = [0, 0, weight / 2, 0, 0, weight / 2]
        row[PHI] = 1.0
        row[Q_MOTOR] = s.motor_pos
        row[BASE_Z] = d.qpos[2]
        return cls(np.zeros(1), np.array([period]), np.tile(row, (1, 2, 1)), name="standing")


@njit(cache=True)
def interp_ref(table, speeds, speed, phase):
    """Bilinear in (speed, phase); speed clamped, phase wraps. Returns (24,)."""
    S, P = table.shape[0], table.shape[1]
    if S == 1 or speed <= speeds[0]:
        i0, i1, ws = 0, 0, 0.0
    elif speed >= speeds[S - 1]:
        i0, i1, ws = S - 1, S - 1, 0.0
    else:
        i1 = np.searchsorted(speeds, speed)
        i0 = i1 - 1
        ws = (speed - speeds[i0]) / (speeds[i1] - speeds[i0])
    u = (phase % 1.0) * P
    j0 = int(np.floor(u)) % P
    j1 = (j0 + 1) % P
    wp = u - np.floor(u)
    out = np.empty(table.shape[2])
    for c in range(table.shape[2]):
        a = (1 - wp) * table[i0, j0, c] + wp * table[i0, j1, c]
        b = (1 - wp) * table[i1, j0, c] + wp * table[i1, j1, c]
        out[c] = (1 - ws) * a + ws * b
    return out
