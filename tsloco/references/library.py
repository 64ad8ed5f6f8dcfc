"""The reference library: data container, loader, interpolation and φ (paper: "References").

Paper: "References" — x_ref (feet relative to the base) and F_ref (feed-forward GRF
per foot) indexed by commanded speed and gait phase; they define contact timing.
Conventions (conventions.md): heading frame H (x forward, y left, z up), phase in
[0, 1) with 0 = left lift-off, advanced by dt / period(v); F_ref is a ground reaction
force (+z up, acting on the foot), stored ÷ body weight and scaled by the robot
model's m·g at load; φ ∈ [0, 1] per leg with linear ramps of width ``phi_ramp``
(fraction of the cycle) centred on each touchdown and lift-off.

Storage: ``table`` (n_speeds × n_phase × n_channels) on a uniform speed grid and the
uniform phase grid ``phase_grid[j] = j / n_phase``. :func:`interpolate_into` (compiled) is
the one interpolation rule, bilinear in speed (clamped to the grid) and in wrap-around
phase: the 2 kHz kernel calls it per tick on the same table (:mod:`tsloco.references.table`),
and :meth:`ReferenceLibrary.evaluate` at many points through :func:`interpolate_many`.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass

import numpy as np

from tsloco.jit import njit

_DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")
# The packaged libraries by name (``reference.library``): the effort-minimal gaits (default) and
# gaits with the authors' CoM bounce and mid-stance unloading (bouncing; spring_mass.BOUNCING).
LIBRARIES = {"default": os.path.join(_DATA, "references.npz"),
             "bouncing": os.path.join(_DATA, "references_bouncing.npz")}
PACKAGED = LIBRARIES["default"]


def library_path(library: str = "default") -> str:
    """The packaged file of a library name (clear error listing the names)."""
    if library not in LIBRARIES:
        raise ValueError(f"unknown reference library {library!r}; valid: {', '.join(LIBRARIES)}")
    return LIBRARIES[library]
FORMAT_VERSION = 1

# channel layout of ``table`` (left foot before right in every per-leg group)
_GROUPS = (("x_ref", 6), ("xd_ref", 6), ("F_ref_bw", 6), ("phi", 2), ("q_motor", 10),
           ("base_z", 1), ("base_vx", 1), ("base_vz", 1), ("base_y", 1), ("base_vy", 1),
           ("swing_bump", 2), ("swing_bump_rate", 2))


def channel_slices() -> dict[str, slice]:
    out, i = {}, 0
    for name, n in _GROUPS:
        out[name] = slice(i, i + n)
        i += n
    return out


SLICES = channel_slices()
N_CHANNELS = sum(n for _, n in _GROUPS)


def channel_names() -> list[str]:
    names = []
    for name, n in _GROUPS:
        if n == 1:
            names.append(name)
        elif n == 2:
            names += [f"{name}_l", f"{name}_r"]
        elif n == 6:
            names += [f"{name}_{s}{a}" for s in "lr" for a in "xyz"]
        else:
            names += [f"{name}_{i}" for i in range(n)]
    return names


# --- interpolation: the one rule, compiled; the 2 kHz kernel calls interpolate_into per tick
@njit
def interpolate(table, speeds, v, phase):
    """Channels (n_channels,) at speed ``v`` and ``phase`` (scalars):
    :func:`interpolate_into` into a new array."""
    out = np.empty(table.shape[2])
    interpolate_into(table, speeds, v, phase, out)
    return out


@njit
def interpolate_into(table, speeds, v, phase, out):
    """Channels at speed ``v`` and ``phase`` (scalars) into ``out`` (n_channels,).

    Bilinear: linear in speed between the neighbouring grid speeds (ascending; ``v``
    clamped to [speeds[0], speeds[-1]]) and linear in phase between neighbouring samples
    of the uniform grid j / n_phase, wrapping around.
    """
    S, P = table.shape[0], table.shape[1]
    if S == 1 or v <= speeds[0]:
        i0, i1, ws = 0, 0, 0.0
    elif v >= speeds[S - 1]:
        i0, i1, ws = S - 1, S - 1, 0.0
    else:
        i1 = np.searchsorted(speeds, v)
        i0 = i1 - 1
        ws = (v - speeds[i0]) / (speeds[i1] - speeds[i0])
    u = (phase % 1.0) * P
    j0 = int(np.floor(u)) % P
    j1 = (j0 + 1) % P
    wp = u - np.floor(u)
    for c in range(table.shape[2]):
        a = (1 - wp) * table[i0, j0, c] + wp * table[i0, j1, c]
        b = (1 - wp) * table[i1, j0, c] + wp * table[i1, j1, c]
        out[c] = (1 - ws) * a + ws * b


@njit
def _interpolate_points(table, speeds, v, phase, out):
    for k in range(v.shape[0]):
        interpolate_into(table, speeds, v[k], phase[k], out[k])


def interpolate_many(table: np.ndarray, speeds: np.ndarray, v, phase) -> np.ndarray:
    """:func:`interpolate` at every point of broadcastable ``v``, ``phase`` → (..., n_channels)."""
    v, phase = np.broadcast_arrays(np.asarray(v, float), np.asarray(phase, float))
    out = np.empty((v.size, table.shape[2]))
    _interpolate_points(np.ascontiguousarray(table, float), np.ascontiguousarray(speeds, float),
                        np.ascontiguousarray(v.ravel()), np.ascontiguousarray(phase.ravel()), out)
    return out.reshape(v.shape + (table.shape[2],))


# --- φ -------------------------------------------------------------------------------
def stance_weight(phase, touchdown, liftoff, ramp: float):
    """φ of one leg: 1 in stance, 0 in swing, linear ramps of width ``ramp`` centred on
    the touchdown and lift-off phases (all in cycle fractions, wrap-around)."""
    phase = np.asarray(phase, float) % 1.0
    S = (liftoff - touchdown) % 1.0  # stance length
    a = (phase - touchdown) % 1.0  # time since touchdown
    e = np.where(a < S, np.minimum(a, S - a), -np.minimum(a - S, 1.0 - a))
    if ramp <= 0:
        return (e >= 0).astype(float)
    return np.clip(0.5 + e / ramp, 0.0, 1.0)


def table_hash(table: np.ndarray, meta: dict) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(table).tobytes())
    h.update(json.dumps(meta, sort_keys=True).encode())
    return h.hexdigest()[:16]


@dataclass
class Reference:
    """The reference at given (speed, phase); leading dims of the query (see :meth:`ReferenceLibrary.evaluate`)."""

    x_ref: np.ndarray  # (..., 2, 3) feet rel. to the pelvis origin, heading frame, m
    xd_ref: np.ndarray  # (..., 2, 3) m/s
    F_ref: np.ndarray  # (..., 2, 3) feed-forward GRF, N (+z up, acting on the foot)
    phi: np.ndarray  # (..., 2) stance weight per leg
    q_motor: np.ndarray  # (..., 10) rad, motor order L roll, yaw, pitch, knee, foot, then R
    base_z: np.ndarray  # (...) pelvis-origin height, m
    base_vx: np.ndarray
    base_vz: np.ndarray
    base_y: np.ndarray  # lateral sway of the pelvis origin (world), m
    base_vy: np.ndarray


class ReferenceLibrary:
    """A loaded library (use :func:`load_library`).

    Attributes: ``speeds`` (n_s,), ``phase_grid`` (n_p,), ``table`` (n_s × n_p × n_c,
    float64; F_ref channels already in newtons, φ filled for ``phi_ramp``),
    ``channels`` (names), ``slices`` (name → channel slice), ``periods``,
    ``ds_fractions``, ``events`` (n_s × 4: left touchdown, left lift-off, right
    touchdown, right lift-off phases), ``hash`` (content hash of the file), ``meta``.
    """

    def __init__(self, data: dict, phi_ramp: float | None, swing_height: float | None,
                 robot_mass: float | None, gravity: float):
        self.meta = json.loads(str(data["meta"]))
        self.hash = str(data["hash"])
        raw = np.asarray(data["table"], dtype=np.float64)
        if table_hash(np.asarray(data["table"]), self.meta) != self.hash:
            raise ValueError("reference library content does not match its hash (file corrupted?)")
        self.speeds = np.asarray(data["speeds"], float)
        self.phase_grid = np.asarray(data["phase_grid"], float)
        if not np.allclose(self.phase_grid, np.arange(len(self.phase_grid)) / len(self.phase_grid)):
            raise ValueError("phase grid must be uniform j / n")
        if not np.allclose(np.diff(self.speeds), self.speeds[1] - self.speeds[0]):
            raise ValueError("speed grid must be uniform")
        self.periods = np.asarray(data["periods"], float)
        self.ds_fractions = np.asarray(data["ds_fractions"], float)
        self.events = np.asarray(data["events"], float)
        self.gaits = {k[5:]: np.asarray(data[k]) for k in data if k.startswith("gait_")}
        self.channels = channel_names()
        self.slices = SLICES
        lib = self.meta["library"]
        self.file_swing_height = float(lib["swing_height"])
        self.com_offset = np.asarray(lib["com_offset"], float)
        self.phi_ramp = float(lib["phi_ramp"] if phi_ramp is None else phi_ramp)
        self.swing_height = self.file_swing_height if swing_height is None else float(swing_height)
        self.robot_mass = float(robot_mass) if robot_mass is not None else None
        self.gravity = gravity
        self.table = self._fill(raw)

    def _fill(self, table: np.ndarray) -> np.ndarray:
        S = self.slices
        t = table.copy()
        if self.robot_mass is None:
            from tsloco.robot.model import robot_mass, robot_model

            m = robot_model()
            self.robot_mass = robot_mass(m)
            self.gravity = float(-m.opt.gravity[2])
        t[..., S["F_ref_bw"]] *= self.robot_mass * self.gravity  # → newtons
        for leg in (0, 1):
            td, lo = self.events[:, 2 * leg], self.events[:, 2 * leg + 1]
            t[..., S["phi"].start + leg] = stance_weight(
                self.phase_grid[None, :], td[:, None], lo[:, None], self.phi_ramp)
        dh = self.swing_height - self.file_swing_height
        if dh != 0.0:
            for leg in (0, 1):
                t[..., S["x_ref"].start + 3 * leg + 2] += dh * t[..., S["swing_bump"].start + leg]
                t[..., S["xd_ref"].start + 3 * leg + 2] += dh * t[..., S["swing_bump_rate"].start + leg]
            from tsloco.references.ik import CassieIK
            from tsloco.robot.model import robot_model

            ik = CassieIK(robot_model())  # joint references for the new swing height
            for i in range(t.shape[0]):
                ik.reset()
                for j in range(t.shape[1]):
                    x = t[i, j, S["x_ref"]].reshape(2, 3)
                    t[i, j, S["q_motor"]] = ik.solve(x)
        return t

    # --- API ---------------------------------------------------------------------------
    def period(self, v):
        """Gait period (s) at speed v, linear between grid speeds, clipped outside [0, 2]."""
        return np.interp(v, self.speeds, self.periods)

    def double_support_fraction(self, v):
        return np.interp(v, self.speeds, self.ds_fractions)

    def evaluate(self, v, phase) -> Reference:
        """References at speed(s) ``v`` and phase(s) ``phase`` (scalars or equal-shape arrays)."""
        c = interpolate_many(self.table, self.speeds, v, phase)
        S, lead = self.slices, c.shape[:-1]
        return Reference(
            x_ref=c[..., S["x_ref"]].reshape(lead + (2, 3)),
            xd_ref=c[..., S["xd_ref"]].reshape(lead + (2, 3)),
            F_ref=c[..., S["F_ref_bw"]].reshape(lead + (2, 3)),
            phi=c[..., S["phi"]],
            q_motor=c[..., S["q_motor"]],
            base_z=c[..., S["base_z"].start], base_vx=c[..., S["base_vx"].start],
            base_vz=c[..., S["base_vz"].start], base_y=c[..., S["base_y"].start],
            base_vy=c[..., S["base_vy"].start])

    def advance(self, phase, v, dt):
        """Phase after ``dt`` seconds at speed ``v`` (wrap-around)."""
        return (np.asarray(phase) + dt / self.period(v)) % 1.0


def load_library(path: str | None = None, phi_ramp: float | None = None,
                 swing_height: float | None = None, robot_mass: float | None = None,
                 gravity: float = 9.81, library: str = "default") -> ReferenceLibrary:
    """Load a reference library: the file ``path``, else the packaged library named
    ``library`` (``default``: ``tsloco/data/references.npz``; ``bouncing``).

    ``phi_ramp``: φ ramp width (cycle fraction; default: the file's, 0.075).
    ``swing_height``: swing-foot apex height (m; default: the file's, 0.15); a
    different value raises the swing-foot curves and recomputes the joint references
    by IK (about 10 s). ``robot_mass``: kg for scaling F_ref (default: the MuJoCo
    model's total mass, 33.3 kg; ``gravity`` is then taken from the model too).
    """
    path = path or library_path(library)
    if not os.path.exists(path):
        raise FileNotFoundError(f"reference library {path!r} not found; build it with "
                                f"`python -m tsloco.references build --library {library}`")
    with np.load(path, allow_pickle=False) as f:
        data = {k: f[k] for k in f.files}
    if int(data.get("format_version", 0)) != FORMAT_VERSION:
        raise ValueError(f"{path}: unsupported library format {data.get('format_version')}")
    return ReferenceLibrary(data, phi_ramp, swing_height, robot_mass, gravity)
