"""Sensor noise and latency (``randomize.obs_noise``, ``obs_noise_scale``, ``obs_delay``).

On the robot the policy and the 2 kHz controller read one state estimator. With
``obs_noise`` both read the simulator's state plus an estimator error (:mod:`tsloco.sim.estimate`):
a Gaussian draw per simulation and policy step, from its own seeded stream, with one std
per group of :data:`~tsloco.env.randomize.NOISE_GROUPS`:

- ``base_orient`` (rad): a rotation of the pelvis frame, its rotation vector ~ N(0, σ² I);
- ``base_angvel`` (rad/s), ``base_linvel`` (m/s): added to the base velocities;
- ``motor_pos``, ``motor_vel``, ``passive_pos``, ``passive_vel``: added to the encoders'
  positions (rad) and velocities (rad/s), motors and shin/tarsus.

The error is **held for the policy step** (50 ticks), not drawn per tick:

- the policy's observation is then exactly the estimate the controller acts on at the step's first tick;
- at the same σ, a white draw per tick would be averaged by the controller over the step's 50 ticks
  (√50 ≈ 7× less effect): the held draw is the harder of the two, and its σ is an
  estimator's error over 25 ms, the scale of the anchors (legged_gym draws its observation
  noise once per policy step too);
- no random numbers in the compiled loop, whose results then do not depend on how the
  simulations are shared among threads.

The feet positions in the observation are the forward kinematics of the estimate, as on
the robot.

``obs_delay`` ([low, high] policy steps, one draw per episode from another stream): the
policy sees the estimated state that many steps late; the commanded speed and the phase
clock are the policy's own and current. The controller reads the current estimate: its
latency is the actuator's (``sim.actuator.delay_ticks``, ``randomize.delay_ticks``).

Rewards, terminations and logs read the true state.
"""

from __future__ import annotations

import numpy as np

from tsloco.env.observation import CMD, OBS_DIM, PHASE
from tsloco.env.randomize import NOISE_GROUPS

# the columns of one simulation's draw, in NOISE_GROUPS order
WIDTHS = {"base_orient": 3, "base_angvel": 3, "base_linvel": 3, "motor_pos": 10, "motor_vel": 10,
          "passive_pos": 4, "passive_vel": 4}


def rotvec_quats(v: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4) w x y z of rotation vectors (N, 3); a zero vector gives (1, 0, 0, 0) exactly."""
    angle = np.linalg.norm(v, axis=1)
    q = np.empty((v.shape[0], 4))
    q[:, 0] = np.cos(0.5 * angle)
    q[:, 1:] = 0.5 * np.sinc(angle / (2 * np.pi))[:, None] * v  # sin(θ/2)/θ · v
    return q


class SensorNoise:
    """The estimator error of every simulation of ``loop``, drawn every policy step
    (:meth:`draw`) with the stds ``stds`` ({group: σ}) from the stream of ``seed``."""

    def __init__(self, stds: dict[str, float], loop, seed: int):
        self.loop, self.est = loop, loop.use_estimate()
        self.rng = np.random.default_rng([int(seed), 0x5E45])  # its own stream: the episodes' draws are unchanged
        self.stds = {g: float(stds.get(g, 0.0)) for g in NOISE_GROUPS}
        self.std = np.concatenate([np.full(WIDTHS[g], self.stds[g]) for g in NOISE_GROUPS])
        ends = np.cumsum([0] + [WIDTHS[g] for g in NOISE_GROUPS])
        self.cols = {g: slice(int(ends[i]), int(ends[i + 1])) for i, g in enumerate(NOISE_GROUPS)}

    def draw(self) -> None:
        """A new error for every simulation, written into the controller's ``mjData`` with the
        estimate of the current state (:meth:`~tsloco.sim.batch.BatchLoop.write_estimates`)."""
        loop, est, c = self.loop, self.est, self.cols
        z = self.rng.standard_normal((loop.n, self.std.size)) * self.std
        idx = loop.idx
        est.dq[:, idx.motor_qpos] = z[:, c["motor_pos"]]
        est.dq[:, idx.passive_qpos] = z[:, c["passive_pos"]]
        est.dv[:, 0:3] = z[:, c["base_linvel"]]
        est.dv[:, 3:6] = z[:, c["base_angvel"]]
        est.dv[:, idx.motor_dof] = z[:, c["motor_vel"]]
        est.dv[:, idx.passive_dof] = z[:, c["passive_vel"]]
        est.rot[:] = rotvec_quats(z[:, c["base_orient"]])
        loop.write_estimates()


class ObsDelay:
    """The policy's observation ``d`` policy steps late, ``d`` drawn per episode uniform in
    ``steps`` ([low, high]) from the stream of ``seed``; ``v_cmd`` and the phase are current."""

    def __init__(self, steps: tuple[int, int], n: int, seed: int):
        self.lo, self.hi = (int(v) for v in steps)
        self.rng = np.random.default_rng([int(seed), 0xDE1A])
        self.history = np.zeros((n, self.hi + 1, OBS_DIM))
        self.steps = np.zeros(n, np.int64)  # each simulation's delay this episode
        self.fresh = np.ones(n, bool)  # an episode just began: its history is its first observation
        self.t = 0

    def restart(self, envs) -> None:
        """New episodes in the simulations ``envs``: a new delay each."""
        envs = np.asarray(envs, np.int64)
        self.steps[envs] = self.rng.integers(self.lo, self.hi + 1, envs.size)
        self.fresh[envs] = True

    def apply(self, obs: np.ndarray) -> np.ndarray:
        """The observations the policy sees, given this step's ``obs`` (N, OBS_DIM)."""
        h = self.history.shape[1]
        slot = self.t % h
        self.t += 1
        self.history[:, slot] = obs
        if self.fresh.any():
            self.history[self.fresh] = obs[self.fresh][:, None]
            self.fresh[:] = False
        out = self.history[np.arange(obs.shape[0]), (slot - self.steps) % h]
        out[:, CMD] = obs[:, CMD]
        out[:, PHASE:PHASE + 2] = obs[:, PHASE:PHASE + 2]
        return out
