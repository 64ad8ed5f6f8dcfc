"""Cassie as an rsl-rl ``VecEnv``: N simulations on the compiled 2 kHz loop.

Paper, "RL problem": policy at 40 Hz (50 ticks of the controller per step),
observation of 47 values, action of 10 values in [−1, 1] scaled to residuals,
150-step episodes, termination when the base is below 0.6 m (and, as a named
deviation, when ``max_tilt_deg`` is set and the pelvis tilts more), commanded speed
sampled per episode, randomized initial phase and base velocity.

The observation's layout and assembly: :mod:`tsloco.env.observation`.

The clock action (``action.clock``, a tsloco option; null = the paper): an 11th action
a_c in [−1, 1] sets the phase rate for its policy step, dφ/dt = (1 + clock · a_c) / T(v_cmd),
as Policies Modulating Trajectory Generators (Iscen et al. 2018) let a policy set its
generator's frequency: a step can be shortened or lengthened, e.g. to catch a push.

Sensor noise and latency (``randomize.obs_noise``, ``obs_delay``): :mod:`tsloco.env.sensors`.

Bad input: a non-finite action ends that episode (flag ``nan_action``, counter
``stats["nan_actions"]``); a diverging simulation ends it too (``diverged``);
training goes on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from tsloco.sim.actuator import ActuatorConfig
from tsloco.control.gains import Gains
from tsloco.defaults import conf_values
from tsloco.sim import tick_sums
from tsloco.env.init_state import INIT_JOINT_VEL, InitialStates
from tsloco.env.rewards import TERMS, RewardConfig, reward_terms, total_reward
from tsloco.sim.batch import ACTIONS, TICKS, BatchLoop
from tsloco.env.warmup import ensure_compiled
from tsloco.env.observation import OBS_DIM, OBS_LAYOUT, base_pose, observe
from tsloco.robot.model import SimVariant
from tsloco.references.table import RefTable
from tsloco.robot.state import check_frame, pelvis_tilt_deg

ACT_DIM = 10
TICK_DT = 0.0005  # s: the MJCF's timestep (2 kHz); a policy step is TICKS ticks (40 Hz)


def sanitize_actions(actions, n: int | None = None, dim: int = ACT_DIM) -> tuple[np.ndarray, np.ndarray]:
    """What a policy step applies: ``(actions (N, dim), non-finite rows (N,) bool)``, the
    non-finite rows set to 0 and everything clipped to [−1, 1]. ``n``: the expected N;
    ``dim``: 10, or 11 with the clock action."""
    a = np.array(actions, dtype=float)
    if a.size % dim or (n is not None and a.size != n * dim):
        raise ValueError(f"actions of shape {a.shape}: expected {'N' if n is None else n} rows of {dim} values")
    a = a.reshape(-1 if n is None else n, dim)
    bad = ~np.all(np.isfinite(a), axis=1)
    a[bad] = 0.0
    return np.clip(a, -1.0, 1.0), bad


def num_actions(clock: float | None) -> int:
    """The policy's outputs: 10 residuals, plus the clock action when ``action.clock`` is set."""
    return ACT_DIM + (clock is not None)


def _train_env(name: str):
    """A field whose default is the ``env`` node of ``conf/train.yaml`` (:mod:`tsloco.defaults`)."""
    return field(default_factory=lambda: conf_values("train.yaml", "env")[name])


@dataclass
class EnvConfig:
    """``env`` of ``conf/train.yaml`` (the defaults are its values) plus the action's
    ``scale`` and ``frame``."""

    num_envs: int = _train_env("num_envs")
    workers: int | None = _train_env("workers")  # threads stepping the simulations; None = all cores
    episode_steps: int = _train_env("episode_steps")
    speed_range: tuple = _train_env("speed_range")
    fall_height: float = _train_env("fall_height")
    init_base_vel_std: tuple = _train_env("init_base_vel_std")
    max_tilt_deg: float | None = _train_env("max_tilt_deg")  # also end on pelvis tilt (deviation; paper: height)
    init_joint_vel: str = _train_env("init_joint_vel")  # reference | zero (env/init_state.py)
    action_scale: list = field(default_factory=lambda: [1.0] * ACT_DIM)
    task_frame: str = "heading"  # frame of the task-space controller and its residuals (action.frame)
    clock: float | None = None  # action.clock: the phase-rate action's range (None: no such action, the paper)

    def __post_init__(self):
        if int(self.num_envs) < 1:
            raise ValueError(f"env.num_envs must be >= 1, got {self.num_envs}")
        if self.workers is not None and int(self.workers) < 1:
            raise ValueError(f"env.workers must be >= 1 (or null for all cores), got {self.workers}")
        if int(self.episode_steps) < 1:
            raise ValueError("env.episode_steps must be >= 1")
        lo, hi = self.speed_range
        if not (0.0 <= lo <= hi):
            raise ValueError(f"env.speed_range must satisfy 0 <= low <= high, got {self.speed_range}")
        scale = np.asarray(self.action_scale, float).reshape(-1)
        if scale.size == 1:
            scale = np.full(ACT_DIM, scale[0])
        if scale.size != ACT_DIM or np.any(~np.isfinite(scale)) or np.any(scale < 0):
            raise ValueError(f"action scale must be 1 or {ACT_DIM} non-negative numbers")
        self.action_scale = scale
        if self.max_tilt_deg is not None and not 0.0 < float(self.max_tilt_deg) <= 180.0:
            raise ValueError(f"env.max_tilt_deg must be in (0, 180] or null, got {self.max_tilt_deg}")
        check_frame(self.task_frame)
        if self.clock is not None and not 0.0 < float(self.clock) < 1.0:
            raise ValueError(f"action.clock must be in (0, 1) (the phase rate's relative range) or null, "
                             f"got {self.clock}")
        if self.init_joint_vel not in INIT_JOINT_VEL:
            raise ValueError(f"unknown env.init_joint_vel {self.init_joint_vel!r}; valid: {', '.join(INIT_JOINT_VEL)}")

    @property
    def num_actions(self) -> int:
        return num_actions(self.clock)


class CassieVecEnv(VecEnv):
    def __init__(self, action: str, reference: RefTable, cfg: EnvConfig | None = None,
                 gains: Gains | None = None, reward: RewardConfig | None = None,
                 sim: SimVariant | str = "floor", actuator: ActuatorConfig | None = None,
                 seed: int = 0, device: str = "cpu", randomize=None):
        if action not in ACTIONS:
            raise ValueError(f"unknown action space {action!r}; valid: {', '.join(ACTIONS)}")
        self.action = action
        self.cfg = cfg or EnvConfig()
        self.reward_cfg = reward or RewardConfig()
        self.num_envs, self.num_actions = int(self.cfg.num_envs), self.cfg.num_actions
        self.max_episode_length = int(self.cfg.episode_steps)
        self.device = device
        self.loop = BatchLoop(self.num_envs, action, sim, gains, actuator, reference, self.cfg.workers,
                              frame=self.cfg.task_frame)
        self.reference = reference
        self.init = InitialStates(self.loop.m, reference, self.cfg.init_base_vel_std,
                                  on_floor=self.loop.variant.name == "floor", joint_vel=self.cfg.init_joint_vel)
        self.rng = np.random.default_rng(seed)
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long)
        self.prev_action = np.zeros((self.num_envs, self.num_actions))
        self.last_terms: dict[str, np.ndarray] = {}
        self.last_features = np.zeros((self.num_envs, tick_sums.N_FEATURES))
        self.stats = dict(episodes=0, terminated=0, falls=0, tilted=0, nan_actions=0, diverged=0, timeouts=0)
        self.pushes = None  # randomize=push: tsloco.env.randomize.EpisodePushes
        self.dynamics = None  # randomize=dynamics: tsloco.env.randomize.EpisodeDynamics
        if randomize is not None and randomize.pushes:
            from tsloco.env.randomize import EpisodePushes

            self.pushes = EpisodePushes(randomize, self.loop, seed, TICKS * TICK_DT)
            self.stats["pushes"] = 0
        if randomize is not None and randomize.dynamics:
            from tsloco.env.randomize import EpisodeDynamics

            self.dynamics = EpisodeDynamics(randomize, self.loop, seed)
        self.sensors = None  # randomize.obs_noise / obs_delay: tsloco.env.sensors.Sensors
        if randomize is not None and (randomize.sensor_noise or randomize.obs_delay is not None):
            from tsloco.env.sensors import Sensors  # after the dynamics: they may own the models

            self.sensors = Sensors(randomize.noise_stds, randomize.obs_delay, self.loop, seed)
        ensure_compiled(self.loop, self.init)  # a checkout's first run: say what compiles, and show it
        self._reset_envs(np.arange(self.num_envs))
        self._obs = self._observe()

    # --- episodes --------------------------------------------------------------------
    def _reset_envs(self, envs, speeds=None, phases=None) -> None:
        """New episodes for the simulations ``envs``: per env, in order, a commanded speed,
        a phase (each uniform unless given) and the base-velocity disturbance are drawn;
        then (``randomize``) their dynamics and pushes from their own streams, and all their
        initial states are written at once (compiled, in parallel)."""
        lo, hi = self.cfg.speed_range
        envs = np.asarray(envs, np.int64)
        sp, ph, noise = np.empty(len(envs)), np.empty(len(envs)), np.empty((len(envs), 6))
        for j in range(len(envs)):
            sp[j] = self.rng.uniform(lo, hi) if speeds is None else float(speeds[j])
            ph[j] = self.rng.uniform(0.0, 1.0) if phases is None else float(phases[j])
            noise[j] = self.init.draw(self.rng)
        if self.dynamics is not None:  # before the initial states: their mj_forward uses the new models
            self.dynamics.draw(envs)
        self.init.reset_envs(self.loop, envs, sp, ph, noise)
        self.loop.restart(envs, sp, ph)
        if self.pushes is not None:
            self.pushes.draw(envs)
        if self.sensors is not None:
            self.sensors.restart(envs)
        self.episode_length_buf[torch.as_tensor(envs)] = 0
        self.prev_action[envs] = 0.0

    def reset_all(self, speeds=None, phases=None) -> TensorDict:
        self._reset_envs(np.arange(self.num_envs), speeds, phases)
        self._obs = self._observe()
        return self.get_observations()

    # --- observation -------------------------------------------------------------------
    def observation_array(self) -> np.ndarray:
        return self._obs.copy()

    def _observe(self) -> np.ndarray:
        """The policy's observation now: of the true state, or (``randomize.obs_noise``,
        ``obs_delay``) of the estimate, this step's error drawn first and held for the
        controller's ticks, of the state some ticks late."""
        if self.sensors is not None:
            self.sensors.read()
        return observe(self.loop, estimated=self.sensors is not None)

    def tilt_deg(self) -> np.ndarray:
        """Angle (deg) between each pelvis's z axis and the world's: cos = 1 − 2(x² + y²)."""
        return pelvis_tilt_deg(base_pose(self.loop)[:, 3:7])

    def get_observations(self) -> TensorDict:
        t = torch.as_tensor(self._obs, dtype=torch.float32)
        return TensorDict({"policy": t}, batch_size=[self.num_envs])

    # --- step --------------------------------------------------------------------------
    def step_numpy(self, actions: np.ndarray):
        """One policy step on numpy arrays: (obs, reward, terminated, time_out, info)."""
        a, bad = sanitize_actions(actions, self.num_envs, self.num_actions)
        reward_cfg = self.reward_cfg
        if self.pushes is not None:
            self.stats["pushes"] += self.pushes.apply(self.episode_length_buf.numpy())
        period = self.step_period(a)
        if self.cfg.clock is not None:
            self.loop.period[:] = period
        self.loop.run(self.cfg.action_scale * a[:, :ACT_DIM], TICKS, swing_height=reward_cfg.swing_height,
                      swing_vel_weight=reward_cfg.swing_velocity_weight)
        feat = self.loop.features.copy()
        terms = reward_terms(feat, TICKS, a, self.prev_action, reward_cfg)
        reward = total_reward(terms, reward_cfg)
        self.prev_action = a
        self.episode_length_buf += 1
        pose = base_pose(self.loop)
        diverged = ~self.loop.alive
        fell = (pose[:, 2] < self.cfg.fall_height) & ~diverged
        tilted = np.zeros(self.num_envs, bool)
        if self.cfg.max_tilt_deg is not None:
            tilted = (pelvis_tilt_deg(pose[:, 3:7]) > float(self.cfg.max_tilt_deg)) & ~diverged & ~fell
        terminated = fell | tilted | diverged | bad
        time_out = (self.episode_length_buf.numpy() >= self.max_episode_length) & ~terminated
        reward = np.where(diverged | bad, 0.0, reward)
        vx = feat[:, tick_sums.VX] / TICKS
        info = {"terms": terms, "features": feat, "speed_error": np.abs(vx - self.loop.speed),
                "cmd_vx": self.loop.speed.copy(), "nan_action": bad, "diverged": diverged, "fell": fell,
                "tilted": tilted, "period": period}
        done = terminated | time_out
        self.stats["episodes"] += int(done.sum())
        self.stats["terminated"] += int(terminated.sum())
        self.stats["falls"] += int(fell.sum())
        self.stats["tilted"] += int(tilted.sum())
        self.stats["nan_actions"] += int(bad.sum())
        self.stats["diverged"] += int(diverged.sum())
        self.stats["timeouts"] += int(time_out.sum())
        self.last_terms, self.last_features = terms, feat
        if done.any():
            self._reset_envs(np.flatnonzero(done))
        self._obs = self._observe()
        return self._obs.copy(), reward, terminated, time_out, info

    def step_period(self, a: np.ndarray) -> np.ndarray:
        """The gait period (s) each simulation's phase advances with in a step of actions
        ``a``: the loop's (T(v_cmd) of the reference library) or, with the clock action,
        T(v_cmd) / (1 + clock · a_c)."""
        if self.cfg.clock is None:
            return self.loop.period.copy()
        return self.reference.period(self.loop.speed) / (1.0 + float(self.cfg.clock) * a[:, ACT_DIM])

    def step(self, actions: torch.Tensor):
        obs, reward, terminated, time_out, info = self.step_numpy(actions.detach().cpu().numpy())
        log = {f"/reward/r_{k}": float(v.mean()) for k, v in info["terms"].items()}
        log["/metrics/speed_error"] = float(info["speed_error"].mean())
        extras = {"time_outs": torch.as_tensor(time_out), "log": log}
        dones = torch.as_tensor(terminated | time_out, dtype=torch.long)
        return (TensorDict({"policy": torch.as_tensor(obs, dtype=torch.float32)}, batch_size=[self.num_envs]),
                torch.as_tensor(reward, dtype=torch.float32), dones, extras)


__all__ = ["CassieVecEnv", "EnvConfig", "OBS_DIM", "OBS_LAYOUT", "TERMS", "TICKS", "TICK_DT", "sanitize_actions"]
