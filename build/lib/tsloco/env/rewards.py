"""The paper's reward table from the per-tick features (paper: "Reward").

R = Σ_term weight · r_term with every r_term = exp(−mean_t f) ∈ (0, 1] (T = 50 ticks);
per foot r_foot = φ̄ r_foot-stance + (1 − φ̄) r_foot-swing with φ̄ the step's mean φ.

| term              | f                                         |
|-------------------|-------------------------------------------|
| foot-stance       | foot_z² + ‖ẋ_foot‖                        |
| foot-swing        | 40 (h − foot_z)²  (× ‖ẋ_foot‖ if enabled) |
| base-xvel         | 3 |ẋ − ẋ_ref|                             |
| base-zvel         | 3 |ż − ż_ref|                             |
| base-zpos         | 3 |z − z_ref|                             |
| base-orientation  | 50 (1 − |⟨q, q₀⟩|)                        |
| base-straight     | 5 |y| + 3 |ẏ|                             |
| foot-orientation  | 30 (1 − |⟨q_foot, q₀⟩|), mean of feet     |
| base-linear-accel | ‖ẍ_base‖                                  |
| base-angular-vel  | ‖ω_base‖                                  |
| action-smooth     | 3 ‖a_i − a_(i−1)‖                         |
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tsloco.defaults import conf_values
from tsloco.sim import tick_sums

TERMS = ("lfoot", "rfoot", "base_xvel", "base_zvel", "base_zpos", "base_orientation", "base_straight",
         "foot_orientation", "base_linear_accel", "base_angular_vel", "action_smooth")
# the table's scale factors (values: conf/reward/paper.yaml's ``scales``)
SCALES = ("foot_swing", "base_xvel", "base_zvel", "base_zpos", "base_orientation", "base_straight_pos",
          "base_straight_vel", "foot_orientation", "action_smooth")
PAPER = "reward/paper.yaml"


def _paper(name: str):
    """A field whose default is ``conf/reward/paper.yaml``'s value of ``name``."""
    return field(default_factory=lambda: conf_values(PAPER)[name])


@dataclass
class RewardConfig:
    """``conf/reward/paper.yaml``: term weights, the table's scales, swing height (the
    defaults are that file's values, :mod:`tsloco.defaults`)."""

    weights: dict = _paper("weights")
    scales: dict = _paper("scales")
    swing_height: float = _paper("swing_height")
    swing_velocity_weight: bool = _paper("swing_velocity_weight")

    def __post_init__(self):
        self.weights, self.scales = dict(self.weights), dict(self.scales)
        bad = set(self.weights) - set(TERMS)
        if bad:
            raise ValueError(f"unknown reward terms {sorted(bad)}; valid: {', '.join(TERMS)}")
        missing = set(TERMS) - set(self.weights)
        if missing:
            raise ValueError(f"reward.weights is missing {sorted(missing)}")
        bad = set(self.scales) ^ set(SCALES)
        if bad:
            raise ValueError(f"reward.scales must have exactly {', '.join(SCALES)}")
        if any(not np.isfinite(v) for v in list(self.weights.values()) + list(self.scales.values())):
            raise ValueError("reward weights and scales must be finite")

    @classmethod
    def from_config(cls, cfg) -> "RewardConfig":
        return cls(**dict(cfg))


def reward_terms(feat: np.ndarray, n_ticks: int, action: np.ndarray, prev_action: np.ndarray,
                 cfg: RewardConfig) -> dict[str, np.ndarray]:
    """Unweighted r_<term> (N,) from summed features (N, N_FEATURES) and actions (N, 10)."""
    mean = feat / n_ticks  # per-tick means of the summed features

    def pair(name):  # (N, 2): left, right
        return mean[:, tick_sums.SLOT[name]]

    def one(name):  # (N,)
        return mean[:, tick_sums.SLOT[name].start]

    s = cfg.scales
    phi = np.clip(pair("phi"), 0.0, 1.0)
    stance = np.exp(-pair("stance"))
    swing = np.exp(-s["foot_swing"] * pair("swing"))
    foot = phi * stance + (1.0 - phi) * swing
    return {
        "lfoot": foot[:, 0],
        "rfoot": foot[:, 1],
        "base_xvel": np.exp(-s["base_xvel"] * one("dvx")),
        "base_zvel": np.exp(-s["base_zvel"] * one("dvz")),
        "base_zpos": np.exp(-s["base_zpos"] * one("dz")),
        "base_orientation": np.exp(-s["base_orientation"] * one("orient")),
        "base_straight": np.exp(-(s["base_straight_pos"] * one("abs_y") + s["base_straight_vel"] * one("abs_vy"))),
        "foot_orientation": np.exp(-s["foot_orientation"] * one("foot_orient")),
        "base_linear_accel": np.exp(-one("lin_acc")),
        "base_angular_vel": np.exp(-one("ang_vel")),
        "action_smooth": np.exp(-s["action_smooth"] * np.linalg.norm(action - prev_action, axis=1)),
    }


def total_reward(terms: dict[str, np.ndarray], cfg: RewardConfig) -> np.ndarray:
    return sum(cfg.weights[k] * terms[k] for k in TERMS)
