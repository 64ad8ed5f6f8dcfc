"""Randomization in training (config group ``randomize``): random pushes on the pelvis.

``randomize=none`` (the default, the paper) draws and applies nothing: the environment's
random stream and every trajectory are those without this module. ``randomize=push``
gives every episode of every simulation one push on the pelvis's centre of mass
(MuJoCo's ``xfrc_applied``), drawn when the episode starts from its own seeded stream:
its start uniform over the policy steps in ``push_time`` (s after the episode's start),
its magnitude uniform in [0, ``push_force_max``] N, its direction uniform in the
horizontal plane of the robot's heading frame at the push's start; it lasts
``push_duration`` s (whole 25 ms policy steps). The controller never sees it.

Dynamics randomization (masses, damping, friction, delay per simulation) is not here:
the 2 kHz loop shares one ``MjModel`` between its simulations, and the MuJoCo fast path
of the controller reads its mass matrix and passive forces from the simulation, so a
per-simulation model change would also be known to the controller.

The same pelvis-force helpers serve ``tsloco.eval``'s deterministic pushes
(:mod:`tsloco.eval.perturb`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tsloco.robot.state import heading_rotation

PELVIS = "cassie-pelvis"
RANDOMIZE = ("none", "push")


@dataclass
class RandomizeConfig:
    """The ``randomize`` node of the configuration (``conf/randomize/*.yaml``)."""

    name: str = "none"
    push_force_max: float = 0.0  # N; 0 = no pushes
    push_duration: float = 0.1  # s
    push_time: tuple = (0.5, 3.0)  # s after the episode's start: where a push may begin

    def __post_init__(self):
        if self.name not in RANDOMIZE:
            raise ValueError(f"unknown randomize {self.name!r}; valid: {', '.join(RANDOMIZE)}")
        if not (math.isfinite(float(self.push_force_max)) and self.push_force_max >= 0):
            raise ValueError(f"randomize.push_force_max must be >= 0 (N), got {self.push_force_max}")
        if not float(self.push_duration) > 0:
            raise ValueError(f"randomize.push_duration must be > 0 (s), got {self.push_duration}")
        lo, hi = (float(v) for v in self.push_time)
        if not 0.0 <= lo <= hi:
            raise ValueError(f"randomize.push_time must be [earliest, latest] s with 0 <= earliest <= latest, "
                             f"got {list(self.push_time)}")
        self.push_time = (lo, hi)

    @property
    def pushes(self) -> bool:
        return self.push_force_max > 0


def pelvis_body(loop) -> int:
    return loop.m.body(PELVIS).id


def heading_forces_to_world(loop, force_heading: np.ndarray) -> np.ndarray:
    """(N, 3) forces given in each simulation's heading frame, now, as world-frame forces."""
    from tsloco.env.observation import base_pose

    return np.einsum("nij,nj->ni", heading_rotation(base_pose(loop)[:, 3:7]), force_heading)


def set_pelvis_forces(loop, body: int, forces: np.ndarray) -> None:
    """Every simulation's external force on the pelvis CoM (world frame, (N, 3)); no torque."""
    for e, d in enumerate(loop.datas):
        d.xfrc_applied[body, :3] = forces[e]
        d.xfrc_applied[body, 3:] = 0.0


class EpisodePushes:
    """One random push per episode and simulation (``randomize=push``)."""

    def __init__(self, cfg: RandomizeConfig, loop, seed: int, step_dt: float):
        self.cfg, self.loop, self.body = cfg, loop, pelvis_body(loop)
        self.rng = np.random.default_rng([int(seed), 0x9057])  # its own stream: the episodes' draws are unchanged
        self.n_steps = max(1, round(cfg.push_duration / step_dt))
        self.first = (math.ceil(cfg.push_time[0] / step_dt - 1e-9), math.floor(cfg.push_time[1] / step_dt + 1e-9))
        n = loop.n
        self.start = np.full(n, -1, np.int64)  # policy step of the episode at which it begins
        self.force_heading = np.zeros((n, 3))
        self.force_world = np.zeros((n, 3))

    def draw(self, envs) -> None:
        """New pushes for the episodes starting in the simulations ``envs``."""
        for e in np.asarray(envs, np.int64):
            self.start[e] = self.rng.integers(self.first[0], self.first[1] + 1)
            mag, ang = self.rng.uniform(0.0, self.cfg.push_force_max), self.rng.uniform(0.0, 2 * np.pi)
            self.force_heading[e] = (mag * np.cos(ang), mag * np.sin(ang), 0.0)

    def apply(self, episode_step: np.ndarray) -> int:
        """Set the pelvis forces for the coming policy step; returns how many pushes begin."""
        begin = episode_step == self.start
        if begin.any():
            self.force_world[begin] = heading_forces_to_world(self.loop, self.force_heading)[begin]
        active = (episode_step >= self.start) & (episode_step < self.start + self.n_steps)
        set_pelvis_forces(self.loop, self.body, self.force_world * active[:, None])
        return int(begin.sum())
