"""Pushes on the pelvis during an evaluation: ``perturb.push_force``, ``perturb.push_time``,
``perturb.push_duration`` (``conf/eval.yaml``).

A push is a constant force on the pelvis body's centre of mass (MuJoCo's
``xfrc_applied``), given in each robot's heading frame H at the moment the push starts
(x forward, y left, z up: ``[0, 200, 0]`` pushes every robot to its left, whatever way it
faces), held fixed in the world while it lasts. It acts on whole 40 Hz policy steps, like
the policy's residuals: from the first step that starts at or after ``push_time`` for
``round(push_duration / 25 ms)`` steps (at least one), so 0.1 s is 4 steps, 200 ticks.
The impulse is ``force × steps × 25 ms``. The robot's controller never sees the force: only
its effect on the state (the controller sees what a robot sees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tsloco.env.cassie_env import TICK_DT, TICKS
from tsloco.env.randomize import first_step_at, heading_forces_to_world, pelvis_body, push_steps, set_pelvis_forces

STEP_DT = TICKS * TICK_DT  # s, one policy step


class PushError(ValueError):
    """Invalid push options (the message names the key)."""


@dataclass(frozen=True)
class Push:
    """A push of ``force`` (N, heading frame at its start) at ``time`` (s) for ``duration`` (s)."""

    force: tuple[float, float, float]
    time: float
    duration: float

    @classmethod
    def from_config(cls, perturb) -> "Push | None":
        """The push of an eval configuration's ``perturb`` node; None when its force is zero."""
        if perturb is None:
            return None
        force = [float(v) for v in perturb.get("push_force") or (0.0, 0.0, 0.0)]
        time, duration = float(perturb.get("push_time", 1.0)), float(perturb.get("push_duration", 0.1))
        if len(force) != 3 or not all(math.isfinite(v) for v in force):
            raise PushError(f"perturb.push_force must be 3 finite numbers (N, heading frame), got {force}")
        if not (math.isfinite(time) and time >= 0.0):
            raise PushError(f"perturb.push_time must be >= 0 (s), got {time}")
        if not (math.isfinite(duration) and duration > 0.0):
            raise PushError(f"perturb.push_duration must be > 0 (s), got {duration}")
        return None if not any(force) else cls(tuple(force), time, duration)

    @property
    def first_step(self) -> int:
        """The first policy step that starts at or after ``time``."""
        return first_step_at(self.time, STEP_DT)

    @property
    def n_steps(self) -> int:
        return push_steps(self.duration, STEP_DT)

    def active(self, step: int) -> bool:
        return self.first_step <= step < self.first_step + self.n_steps

    @property
    def impulse(self) -> float:
        """|force| × the time it acts (N s)."""
        return float(np.linalg.norm(self.force)) * self.n_steps * STEP_DT


class PushApplier:
    """Sets the pelvis force of every simulation of a ``BatchLoop`` before each policy step."""

    def __init__(self, loop, push: Push):
        self.loop, self.push = loop, push
        self.body = pelvis_body(loop)
        self.world_force = np.zeros((loop.n, 3))  # fixed at the push's start, per simulation

    def before_step(self, step: int, alive: np.ndarray) -> np.ndarray:
        """Apply the force of policy step ``step`` to the ``alive`` simulations (zero on the
        others); returns the world-frame force of each simulation during this step (N, 3)."""
        if step == self.push.first_step:  # W <- H at the push's start
            self.world_force = heading_forces_to_world(self.loop, np.tile(self.push.force, (self.loop.n, 1)))
        force = self.world_force * (self.push.active(step) & alive)[:, None]
        set_pelvis_forces(self.loop, self.body, force)
        return force

    def clear(self) -> None:
        set_pelvis_forces(self.loop, self.body, np.zeros((self.loop.n, 3)))
