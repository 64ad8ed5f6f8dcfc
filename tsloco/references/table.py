"""The reference as the 2 kHz kernel reads it: the library's (speed × phase × channel)
table itself, with the channels the controller and rewards use named here.

Channels (the library's layout, :data:`tsloco.references.library.SLICES`): x_ref (6:
left x, y, z, right x, y, z; m, heading frame, relative to the pelvis origin), F_ref
(6, N once loaded, a GRF: +z up), φ (2), q_motor (10, rad), the pelvis reference
height, forward and vertical velocity (m, m/s), and the library's other channels.
The one interpolation rule is :func:`tsloco.references.library.interpolate`. This
module adds the standing reference used by tests and benchmarks (feet under the hips,
F_ref = half the weight each, φ = 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from tsloco.references.library import N_CHANNELS, SLICES, interpolate

X_REF, F_REF, PHI, Q_MOTOR = SLICES["x_ref"], SLICES["F_ref_bw"], SLICES["phi"], SLICES["q_motor"]
XD_REF = SLICES["xd_ref"]
BASE_Z, BASE_VX, BASE_VZ = SLICES["base_z"].start, SLICES["base_vx"].start, SLICES["base_vz"].start


@dataclass
class RefTable:
    speeds: np.ndarray  # (S,) ascending
    periods: np.ndarray  # (S,) gait period per speed (s)
    table: np.ndarray  # (S, P, N_CHANNELS) on the uniform phase grid k / P
    name: str = "reference"
    source_hash: str | None = None  # the library file's hash, when made from one

    @property
    def hash(self) -> str:
        """The library's hash (the one run manifests record), or for a table not made from
        a library the content hash (sha256 of table, speeds and periods, 16 hex digits)."""
        if self.source_hash is not None:
            return self.source_hash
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
        return interpolate(self.table, self.speeds, float(speed), float(phase))

    @classmethod
    def from_library(cls, lib) -> "RefTable":
        """The kernel's view of a loaded :class:`~tsloco.references.library.ReferenceLibrary`."""
        return cls(lib.speeds, lib.periods, lib.table, name=f"library {lib.hash}", source_hash=lib.hash)

    def period(self, speed):
        """Gait period (s) at ``speed``: a float, or an array for an array of speeds."""
        period = np.interp(speed, self.speeds, self.periods)
        return float(period) if np.ndim(speed) == 0 else period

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
