"""Controller gains as validated configuration (``conf/gains/paper.yaml``).

Paper, "Task-space controller (2 kHz)" and "Joint-space baseline": the defaults
are the paper's, read from ``conf/gains/paper.yaml`` (:mod:`tsloco.defaults`). Axes
of the task-space gains: forward, lateral, vertical of the heading frame.
Orientation gains: {hip yaw, foot pitch}.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from tsloco.defaults import conf_values

PAPER = "gains/paper.yaml"


class GainError(ValueError):
    """A gain is negative, non-finite or of the wrong length."""


def _paper(name: str):
    """A field whose default is ``conf/gains/paper.yaml``'s value of ``name``."""
    return field(default_factory=lambda: conf_values(PAPER)[name])


def _vec(name: str, value, n: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise GainError(f"gains.{name} must be a list of {n} numbers, got {value!r}") from None
    if arr.size != n:
        raise GainError(f"gains.{name} must have {n} entries, got {arr.size}: {arr.tolist()}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise GainError(f"gains.{name} must be finite and non-negative, got {arr.tolist()}")
    return arr


@dataclass
class Gains:
    """All controller gains; every field is validated on construction.

    ``kp_swing`` (s⁻²), ``kd_swing`` (s⁻¹): swing-foot acceleration gains (scaled by Λ);
    ``kp_stance`` (N/m), ``kd_stance`` (N·s/m): stance-foot force gains;
    ``kp_orient``/``kd_orient``: joint PD on {hip yaw, foot pitch} (N·m/rad, N·m·s/rad),
    around ``orient_neutral`` (rad: hip yaw 0, foot at the standing pose's angle);
    ``kp_joint``/``kd_joint``: the joint-space baseline per leg {hip roll, hip yaw,
    hip pitch, knee, foot} (Xie et al. 2019); ``xd_ref_swing``: weight w of the
    reference foot velocity in the swing damping K_D (w ẋ_ref − ẋ) (paper: 0);
    ``orient_target``: what θ_ref of the orientation PD is, ``neutral`` (the paper's
    "constant neutral angle per motor", ``orient_neutral``) or ``reference`` (the
    reference library's IK angles of hip yaw and foot, ``q_motor``, at the current phase:
    the angles the joint-space baseline gets, which keep the sole flat through the stride).
    """

    kp_swing: np.ndarray = _paper("kp_swing")
    kd_swing: np.ndarray = _paper("kd_swing")
    kp_stance: np.ndarray = _paper("kp_stance")
    kd_stance: np.ndarray = _paper("kd_stance")
    kp_orient: np.ndarray = _paper("kp_orient")
    kd_orient: np.ndarray = _paper("kd_orient")
    orient_neutral: np.ndarray = _paper("orient_neutral")
    kp_joint: np.ndarray = _paper("kp_joint")
    kd_joint: np.ndarray = _paper("kd_joint")
    xd_ref_swing: np.ndarray = _paper("xd_ref_swing")
    orient_target: str = field(default_factory=lambda: conf_values(PAPER).get("orient_target", "neutral"))

    _SIZES = {"kp_swing": 3, "kd_swing": 3, "kp_stance": 3, "kd_stance": 3, "kp_orient": 2,
              "kd_orient": 2, "orient_neutral": 2, "kp_joint": 5, "kd_joint": 5, "xd_ref_swing": 1}
    ORIENT_TARGETS = ("neutral", "reference")

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "orient_target":
                if v not in self.ORIENT_TARGETS:
                    raise GainError(f"gains.orient_target must be one of {', '.join(self.ORIENT_TARGETS)}, "
                                    f"got {v!r}")
            elif f.name == "orient_neutral":
                arr = np.asarray(v, float).reshape(-1)
                if arr.size != 2 or not np.all(np.isfinite(arr)):
                    raise GainError(f"gains.orient_neutral must be 2 finite angles, got {v!r}")
                setattr(self, f.name, arr)
            else:
                setattr(self, f.name, _vec(f.name, v, self._SIZES[f.name]))

    @classmethod
    def from_config(cls, cfg) -> "Gains":
        """From a mapping (e.g. the Hydra ``gains`` node); unknown keys are an error."""
        cfg = dict(cfg or {})
        valid = (*cls._SIZES, "orient_target")
        unknown = set(cfg) - set(valid)
        if unknown:
            raise GainError(f"unknown gains {sorted(unknown)}; valid: {', '.join(valid)}")
        return cls(**{k: v if k == "orient_target" else list(v) if hasattr(v, "__len__") else [v]
                      for k, v in cfg.items()})

    @property
    def kp_joint10(self) -> np.ndarray:
        return np.tile(self.kp_joint, 2)

    @property
    def kd_joint10(self) -> np.ndarray:
        return np.tile(self.kd_joint, 2)

    def theta_ref(self, q_motor=None) -> np.ndarray:
        """θ_ref {L yaw, L foot, R yaw, R foot} (4,) of the orientation PD: the neutral
        angles, or with ``orient_target: reference`` the hip-yaw and foot angles of the
        reference's motor angles ``q_motor`` (10,: the library's IK at this phase)."""
        if self.orient_target == "neutral":
            return np.tile(self.orient_neutral, 2)
        if q_motor is None:
            raise ValueError("gains.orient_target 'reference' needs the reference's q_motor")
        from tsloco.robot.state import FOOT, HIP_YAW

        q = np.asarray(q_motor, float)
        return np.array([q[HIP_YAW], q[FOOT], q[5 + HIP_YAW], q[5 + FOOT]])
