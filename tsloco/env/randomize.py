"""Randomization in training (config group ``randomize``): random pushes on the pelvis and
per-simulation dynamics.

``randomize=none`` (the default, the paper) draws and applies nothing: the environment's
random stream and every trajectory are those without this module (bit for bit:
``tests/test_randomize.py`` replays golden trajectories).

Pushes (``push``, ``dynamics_push``): every episode of every simulation gets one push on
the pelvis's centre of mass (MuJoCo's ``xfrc_applied``), drawn when the episode starts
from its own seeded stream: its start uniform over the policy steps in ``push_time`` (s
after the episode's start), its magnitude uniform in [0, ``push_force_max``] N, its
direction uniform in the horizontal plane of the robot's heading frame at the push's
start; it lasts ``push_duration`` s (whole 25 ms policy steps). With ``push_interval`` (s)
another push begins every ``push_interval`` s after the first, each drawn anew (legged_gym's
``push_interval_s``). The controller never sees a push.

Dynamics (``dynamics``, ``dynamics_push``): every episode of every simulation draws, from
another seeded stream, a scale per body for its mass and inertia (``mass_scale``), a scale
per joint for its damping (``damping_scale``), the floor's sliding friction
(``floor_friction``; the floor then has contact priority, so its value is the contact's)
and the actuator delay in 2 kHz ticks (``delay_ticks``), each uniform in its range. Each
simulation has its own ``MjModel`` (:meth:`tsloco.sim.batch.BatchLoop.own_models`); after
a mass change ``mj_setConst`` recomputes the model's derived constants (subtree masses,
…). The controller keeps the nominal model: with masses randomized it reads its mass
matrix and centres of mass from a nominal ``mjData`` fed the estimated state, so what it
knows is what a robot's controller knows, the nominal model.

Sensors (``obs_noise``, ``obs_noise_scale``, ``obs_delay``): the state estimate the policy
and the controller read, with noise and the policy's observation late
(:mod:`tsloco.env.sensors`); validated here, before any run directory exists.

The same pelvis-force helpers serve ``tsloco.eval``'s deterministic pushes
(:mod:`tsloco.eval.perturb`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tsloco.robot.state import heading_rotation
from tsloco.sim.batch import TICKS

PELVIS = "cassie-pelvis"
RANDOMIZE = ("none", "push", "dynamics", "dynamics_push", "sensors", "robust")
# sensor-noise groups of randomize.obs_noise (std, unit): the observation's state parts (env/observation.py)
NOISE_GROUPS = {"base_orient": "rad, a rotation of the pelvis frame", "base_angvel": "rad/s", "base_linvel": "m/s",
                "motor_pos": "rad", "motor_vel": "rad/s", "passive_pos": "rad", "passive_vel": "rad/s"}
NOMINAL = {"mass_scale": (1.0, 1.0), "damping_scale": (1.0, 1.0), "floor_friction": None, "delay_ticks": None}


def _range(name: str, value, low: float = 0.0, integer: str | None = None):
    """``[lo, hi]`` of ``randomize.<name>`` checked (lo <= hi, lo >= ``low``; ``integer``: whole, in
    those units), or None."""
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"randomize.{name} must be [low, high], got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and low <= lo <= hi):
        raise ValueError(f"randomize.{name} must be [low, high] with {low:g} <= low <= high, got {list(value)}")
    if integer and (lo != int(lo) or hi != int(hi)):
        raise ValueError(f"randomize.{name} must be whole {integer}, got {list(value)}")
    return (int(lo), int(hi)) if integer else (lo, hi)


def _noise(node, scale) -> dict[str, float]:
    """``randomize.obs_noise`` checked: {group: std >= 0}, every group of :data:`NOISE_GROUPS`
    present (missing: 0), each multiplied by ``obs_noise_scale``."""
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise ValueError(f"randomize.obs_noise_scale must be a number >= 0, got {scale!r}") from None
    if not (math.isfinite(scale) and scale >= 0):
        raise ValueError(f"randomize.obs_noise_scale must be a number >= 0, got {scale}")
    node = dict(node or {})
    out = {}
    for group, value in node.items():
        if group not in NOISE_GROUPS:
            raise ValueError(f"unknown randomize.obs_noise group {group!r}; valid: {', '.join(NOISE_GROUPS)}")
        try:
            std = float(0.0 if value is None else value)
        except (TypeError, ValueError):
            raise ValueError(f"randomize.obs_noise.{group} must be a std >= 0 ({NOISE_GROUPS[group]}), "
                             f"got {value!r}") from None
        if not (math.isfinite(std) and std >= 0):
            raise ValueError(f"randomize.obs_noise.{group} must be a std >= 0 ({NOISE_GROUPS[group]}), got {value}")
        out[group] = std
    return {g: out.get(g, 0.0) * scale for g in NOISE_GROUPS}


@dataclass
class RandomizeConfig:
    """The ``randomize`` node of the configuration (``conf/randomize/*.yaml``)."""

    name: str = "none"
    push_force_max: float = 0.0  # N; 0 = no pushes
    push_duration: float = 0.1  # s
    push_time: tuple = (0.5, 3.0)  # s after the episode's start: where a push may begin
    push_interval: float | None = None  # s between the starts of an episode's pushes; None = one push
    mass_scale: tuple = (1.0, 1.0)  # per body, mass and inertia
    damping_scale: tuple = (1.0, 1.0)  # per joint
    floor_friction: tuple | None = None  # the floor's sliding friction; None = the model's
    delay_ticks: tuple | None = None  # actuator delay (2 kHz ticks); None = sim.actuator's
    obs_noise: dict | None = None  # sensor noise: std per NOISE_GROUPS group; None or 0 = perfect sensors
    obs_noise_scale: float = 1.0  # multiplies every obs_noise std (the sweep's 0, 1, 2, 4x)
    obs_delay: tuple | None = None  # [low, high] 2 kHz ticks the observation is late, per episode; None = 0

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
        if self.push_interval is not None:
            iv = float(self.push_interval)
            if not (math.isfinite(iv) and iv >= float(self.push_duration)):
                raise ValueError(f"randomize.push_interval must be null (one push per episode) or s >= "
                                 f"push_duration ({self.push_duration}), got {self.push_interval}")
            self.push_interval = iv
        self.mass_scale = _range("mass_scale", self.mass_scale, 0.01)
        self.damping_scale = _range("damping_scale", self.damping_scale, 0.0)
        self.floor_friction = _range("floor_friction", self.floor_friction, 1e-3)
        self.delay_ticks = _range("delay_ticks", self.delay_ticks, 0.0, integer="ticks")
        self.noise_stds = _noise(self.obs_noise, self.obs_noise_scale)
        if isinstance(self.obs_delay, (int, float)) and not isinstance(self.obs_delay, bool):
            self.obs_delay = (self.obs_delay, self.obs_delay)  # one value: every episode's
        self.obs_delay = _range("obs_delay", self.obs_delay, 0.0, integer="ticks")
        if self.obs_delay is not None and self.obs_delay[1] > TICKS:
            raise ValueError(f"randomize.obs_delay must be at most {TICKS} ticks (one policy step), "
                             f"got {list(self.obs_delay)}")
        if self.obs_delay == (0, 0):
            self.obs_delay = None
        if self.mass_scale is None or self.damping_scale is None:
            raise ValueError("randomize.mass_scale and randomize.damping_scale must be [low, high] ([1, 1]: off)")

    @classmethod
    def from_config(cls, node: dict | None) -> "RandomizeConfig":
        """From a plain ``randomize`` node (runs saved before the group or its keys: none)."""
        node = dict(node or {})
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in node.items()})

    @property
    def pushes(self) -> bool:
        return self.push_force_max > 0

    @property
    def sensor_noise(self) -> bool:
        """Whether the policy and the controller read a noisy estimate of the state."""
        return any(v > 0 for v in self.noise_stds.values())

    @property
    def masses(self) -> bool:
        return self.mass_scale != (1.0, 1.0)

    @property
    def dynamics(self) -> bool:
        """Whether any model quantity is drawn per episode."""
        return (self.masses or self.damping_scale != (1.0, 1.0) or self.floor_friction is not None
                or self.delay_ticks is not None)


def first_step_at(t: float, step_dt: float) -> int:
    """The first policy step (of ``step_dt`` s) that starts at or after ``t`` s: where a push
    at ``t`` begins (training's and the evaluation's pushes alike)."""
    return math.ceil(t / step_dt - 1e-9)


def last_step_by(t: float, step_dt: float) -> int:
    """The last policy step that starts at or before ``t`` s."""
    return math.floor(t / step_dt + 1e-9)


def push_steps(duration: float, step_dt: float) -> int:
    """Whole policy steps a push of ``duration`` s lasts: the nearest, at least one."""
    return max(1, round(duration / step_dt))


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
    """Random pushes on the pelvis, per episode and simulation (``randomize=push``): the first
    begins at a step drawn in ``push_time``; with ``push_interval`` another begins every
    ``push_interval`` s after it (whole steps), each with its own magnitude and direction."""

    def __init__(self, cfg: RandomizeConfig, loop, seed: int, step_dt: float):
        self.cfg, self.loop, self.body = cfg, loop, pelvis_body(loop)
        self.rng = np.random.default_rng([int(seed), 0x9057])  # its own stream: the episodes' draws are unchanged
        self.n_steps = push_steps(cfg.push_duration, step_dt)
        self.first = (first_step_at(cfg.push_time[0], step_dt), last_step_by(cfg.push_time[1], step_dt))
        self.interval = None if cfg.push_interval is None else push_steps(cfg.push_interval, step_dt)
        n = loop.n
        self.start = np.full(n, -1, np.int64)  # episode step at which the next push begins
        self.until = np.full(n, -1, np.int64)  # episode step at which the push under way ends
        self.force_heading = np.zeros((n, 3))  # the next push's force
        self.force_world = np.zeros((n, 3))  # the push under way's force

    def _force(self, e: int) -> None:
        mag, ang = self.rng.uniform(0.0, self.cfg.push_force_max), self.rng.uniform(0.0, 2 * np.pi)
        self.force_heading[e] = (mag * np.cos(ang), mag * np.sin(ang), 0.0)

    def draw(self, envs) -> None:
        """New pushes for the episodes starting in the simulations ``envs``."""
        for e in np.asarray(envs, np.int64):
            self.start[e] = self.rng.integers(self.first[0], self.first[1] + 1)
            self._force(e)
            self.until[e] = -1

    def apply(self, episode_step: np.ndarray) -> int:
        """Set the pelvis forces for the coming policy step; returns how many pushes begin."""
        begin = episode_step == self.start
        if begin.any():
            self.force_world[begin] = heading_forces_to_world(self.loop, self.force_heading)[begin]
            self.until[begin] = episode_step[begin] + self.n_steps
            if self.interval is not None:  # the next push of these episodes
                for e in np.flatnonzero(begin):
                    self.start[e] += self.interval
                    self._force(e)
        active = episode_step < self.until
        set_pelvis_forces(self.loop, self.body, self.force_world * active[:, None])
        return int(begin.sum())


FLOOR = "floor"
DYNAMICS_COLUMNS = ("mass_kg", "floor_friction", "damping_scale", "delay_ticks")


def model_values(loop, e: int, damping_scale: float = 1.0) -> np.ndarray:
    """What simulation ``e`` of ``loop`` runs with, as :data:`DYNAMICS_COLUMNS`: total mass
    (kg), the floor's sliding friction, the mean damping scale over the damped joints
    (given: the model keeps no nominal), actuator delay (ticks)."""
    m = loop.models[e]
    return np.array([float(m.body_mass.sum()), float(m.geom_friction[m.geom(FLOOR).id, 0]), float(damping_scale),
                     float(loop.lengths[e] - 1)])


def dynamics_of(env) -> list[dict[str, float]]:
    """Per simulation of ``env`` (a :class:`~tsloco.env.cassie_env.CassieVecEnv`), its
    dynamics now (:func:`model_values`, the draws with ``randomize=dynamics``)."""
    dyn = getattr(env, "dynamics", None)
    rows = [dyn.values(e) if dyn is not None else model_values(env.loop, e) for e in range(env.loop.n)]
    return [dict(zip(DYNAMICS_COLUMNS, map(float, r))) for r in rows]


class EpisodeDynamics:
    """Each simulation's masses, damping, floor friction and actuator delay, drawn per
    episode (``randomize=dynamics``); they write into the loop's per-simulation models."""

    def __init__(self, cfg: RandomizeConfig, loop, seed: int):
        import mujoco

        self.cfg, self.loop, self.mujoco = cfg, loop, mujoco
        self.rng = np.random.default_rng([int(seed), 0xD7A])  # its own stream, like the pushes'
        m = loop.m
        loop.own_models(controller_nominal=cfg.masses)
        self.mass0, self.inertia0 = m.body_mass.copy(), m.body_inertia.copy()
        self.damping0 = m.dof_damping.copy()
        self.floor = m.geom(FLOOR).id  # every simulation variant has the floor (hung and held above it)
        self.friction0 = float(m.geom_friction[self.floor, 0])
        if cfg.floor_friction is not None:
            for mi in loop.models:
                mi.geom_priority[self.floor] = max(1, int(m.geom_priority[self.floor]))
        if cfg.delay_ticks is not None:
            loop.set_delays(np.arange(loop.n), np.full(loop.n, cfg.delay_ticks[1]))  # the buffers' capacity
        n = loop.n
        self.mass_scale = np.ones((n, m.nbody))
        self.damping_scale = np.ones((n, m.nv))
        self.friction = np.full(n, self.friction0)
        self.drawn: list[np.ndarray] = []  # rows (DYNAMICS_COLUMNS) of the episodes drawn since :meth:`summary`

    def draw(self, envs) -> None:
        """New dynamics for the episodes about to start in the simulations ``envs`` (before
        their initial states are written: ``mj_forward`` there uses the new model)."""
        cfg, loop = self.cfg, self.loop
        envs = np.asarray(envs, np.int64)
        for e in envs:
            mi = loop.models[e]
            self.mass_scale[e, 1:] = self.rng.uniform(*cfg.mass_scale, self.mass0.size - 1)
            self.damping_scale[e] = self.rng.uniform(*cfg.damping_scale, self.damping0.size)
            if cfg.floor_friction is not None:
                self.friction[e] = self.rng.uniform(*cfg.floor_friction)
            if cfg.delay_ticks is not None:  # the loop's line length is the one record of it
                loop.set_delays([e], [self.rng.integers(cfg.delay_ticks[0], cfg.delay_ticks[1] + 1)])
            if cfg.masses:
                mi.body_mass[:] = self.mass0 * self.mass_scale[e]
                mi.body_inertia[:] = self.inertia0 * self.mass_scale[e][:, None]
                self.mujoco.mj_setConst(mi, loop.datas[e])  # subtree masses, …; the data is reset next
            mi.dof_damping[:] = self.damping0 * self.damping_scale[e]
            if cfg.floor_friction is not None:
                mi.geom_friction[self.floor, 0] = self.friction[e]
            self.drawn.append(self.values(e))

    def values(self, e: int) -> np.ndarray:
        """Simulation ``e``'s current draw as :data:`DYNAMICS_COLUMNS` (:func:`model_values`)."""
        damped = self.damping0 > 0
        return model_values(self.loop, e, float(self.damping_scale[e, damped].mean()) if damped.any() else 1.0)

    def summary(self) -> dict[str, float]:
        """Mean, min and max of each value over the episodes drawn since the last call
        (``metrics.csv``'s ``dyn_*`` columns); empty when none was drawn."""
        if not self.drawn:
            return {}
        rows, self.drawn = np.array(self.drawn), []
        out = {}
        for j, c in enumerate(DYNAMICS_COLUMNS):
            out.update({f"dyn_{c}_mean": float(rows[:, j].mean()), f"dyn_{c}_min": float(rows[:, j].min()),
                        f"dyn_{c}_max": float(rows[:, j].max())})
        return out
