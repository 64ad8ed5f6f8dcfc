"""The authors' actuator model, applied where torques enter the simulation.

From cassie-mujoco-sim (shared facts note): each motor's torque is limited by its
torque–speed curve, ``tlim = 2·τmax·(1 − |ω|/ωmax)`` clipped to ``[0, τmax]``, and
commands reach the joint after a fixed delay (default 6 ticks = 3 ms at 2 kHz).

Order per tick: commanded joint torque → clip to ±τmax (gear × ctrlrange) → delay
line → torque–speed limit at the motor's *current* speed → ``ctrl = τ / gear``.
All quantities are joint-side (N·m, rad/s); ``ωmax`` is the no-load motor speed
(Menagerie's actuator ``user`` field, RPM) divided by the gear ratio.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from tsloco.defaults import conf_values
from tsloco.jit import njit

PAPER = "sim/actuator/paper.yaml"  # the defaults: the authors' actuator model


class ActuatorArrays(NamedTuple):
    """The robot's actuators as compiled code takes them, in motor order (10,):
    ``tau_max`` (N·m), ``omega_max`` (rad/s), ``gear``, ``actuator_id`` (MuJoCo ids)."""

    tau_max: np.ndarray
    omega_max: np.ndarray
    gear: np.ndarray
    actuator_id: np.ndarray
    speed_limit: bool

    @classmethod
    def for_robot(cls, idx, config: "ActuatorConfig") -> "ActuatorArrays":
        """From a :class:`tsloco.robot.state.RobotIndex` and the actuator configuration."""
        return cls(idx.torque_limit, idx.max_speed, idx.gear, idx.actuator.astype(np.int64),
                   bool(config.speed_limit))


@njit
def actuate_into(out, tau_cmd, omega, tau_max, omega_max, buffer, head, speed_limit):
    """The authors' actuator model for one tick: the applied τ into ``out``; returns the
    new head.

    Clip to ±τmax, push into the delay line ``buffer`` (delay = len(buffer) − 1 ticks),
    take the oldest entry, then the torque–speed curve tlim = 2 τmax (1 − |ω|/ωmax)
    clipped to [0, τmax] at the current speed.
    """
    n = buffer.shape[0]
    for i in range(tau_cmd.shape[0]):
        buffer[head, i] = min(max(tau_cmd[i], -tau_max[i]), tau_max[i])
    old = (head + 1) % n
    for i in range(tau_cmd.shape[0]):
        t = buffer[old, i]
        if speed_limit:
            lim = 2.0 * tau_max[i] * (1.0 - abs(omega[i]) / omega_max[i])
            lim = min(max(lim, 0.0), tau_max[i])
            t = min(max(t, -lim), lim)
        out[i] = t
    return old


@njit
def actuate(tau_cmd, omega, tau_max, omega_max, buffer, head, speed_limit):
    """:func:`actuate_into` into a new array; returns (applied τ, new head)."""
    out = np.empty(tau_cmd.shape[0])
    head = actuate_into(out, tau_cmd, omega, tau_max, omega_max, buffer, head, speed_limit)
    return out, head


def torque_speed_limit(tau: np.ndarray, omega: np.ndarray, tau_max: np.ndarray,
                       omega_max: np.ndarray) -> np.ndarray:
    """Clip ``tau`` to ±tlim(ω) with tlim = 2 τmax (1 − |ω|/ωmax), 0 ≤ tlim ≤ τmax.

    The curve alone: the compiled :func:`actuate` with no
    delay (its ±τmax clip is inside ±tlim anyway).
    """
    tau = np.asarray(tau, float)
    out, _ = actuate(tau, np.asarray(omega, float), np.asarray(tau_max, float),
                     np.asarray(omega_max, float), np.zeros((1, tau.shape[0])), 0, True)
    return out


@dataclass
class ActuatorConfig:
    """``delay_ticks``: torque delay in 2 kHz ticks; ``speed_limit``: apply the curve."""

    delay_ticks: int = field(default_factory=lambda: conf_values(PAPER)["delay_ticks"])
    speed_limit: bool = field(default_factory=lambda: conf_values(PAPER)["speed_limit"])

    def __post_init__(self):
        if int(self.delay_ticks) != self.delay_ticks or self.delay_ticks < 0:
            raise ValueError(f"actuator.delay_ticks must be a non-negative integer, got {self.delay_ticks!r}")
        self.delay_ticks = int(self.delay_ticks)


class ActuatorModel:
    """Stateful per-simulation actuator: a delay line plus the torque–speed curve."""

    def __init__(self, tau_max: np.ndarray, omega_max: np.ndarray, gear: np.ndarray,
                 config: ActuatorConfig | None = None):
        self.cfg = config or ActuatorConfig()
        self.tau_max = np.asarray(tau_max, float)
        self.omega_max = np.asarray(omega_max, float)
        self.gear = np.asarray(gear, float)
        self.buffer = np.zeros((self.cfg.delay_ticks + 1, len(self.tau_max)))
        self.head = 0

    @classmethod
    def for_robot(cls, idx, config: ActuatorConfig | None = None) -> "ActuatorModel":
        return cls(idx.torque_limit, idx.max_speed, idx.gear, config)

    def reset(self) -> None:
        self.buffer[:] = 0.0
        self.head = 0

    def __call__(self, tau_cmd: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """Joint torque applied this tick, given this tick's command and motor speeds."""
        tau, self.head = actuate(np.asarray(tau_cmd, float), np.asarray(omega, float), self.tau_max,
                                 self.omega_max, self.buffer, self.head, self.cfg.speed_limit)
        return tau

    def ctrl(self, tau_cmd: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """MuJoCo ``ctrl`` (motor-side torque) for this tick."""
        return self(tau_cmd, omega) / self.gear
