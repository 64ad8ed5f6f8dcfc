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

``obs_delay`` ([low, high] 2 kHz ticks, at most a policy step's 50; one draw per episode
from another stream): the policy sees the estimate of the state that many ticks before the
step's end; the commanded speed and the phase clock are the policy's own and current. The
controller reads the current estimate: its latency is the actuator's
(``sim.actuator.delay_ticks``, ``randomize.delay_ticks``).

Rewards, terminations and logs read the true state.
"""

from __future__ import annotations

import numpy as np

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


class Sensors:
    """What the policy and the controller of ``loop`` read: the estimator error of every
    simulation, drawn every policy step (:meth:`read`) with the stds ``stds`` ({group: σ}),
    and the observation's latency in ticks, drawn per episode uniform in ``late`` ([low, high]
    or None), each from its own stream of ``seed`` (the episodes' draws are unchanged)."""

    def __init__(self, stds: dict[str, float], late: tuple[int, int] | None, loop, seed: int):
        self.loop, self.est = loop, loop.use_estimate()
        self.rng = np.random.default_rng([int(seed), 0x5E45])
        self.late_rng = np.random.default_rng([int(seed), 0xDE1A])
        self.late = late
        self.stds = {g: float(stds.get(g, 0.0)) for g in NOISE_GROUPS}
        self.noise = any(v > 0 for v in self.stds.values())
        self.std = np.concatenate([np.full(WIDTHS[g], self.stds[g]) for g in NOISE_GROUPS])
        ends = np.cumsum([0] + [WIDTHS[g] for g in NOISE_GROUPS])
        self.cols = {g: slice(int(ends[i]), int(ends[i + 1])) for i, g in enumerate(NOISE_GROUPS)}

    def restart(self, envs) -> None:
        """New episodes in the simulations ``envs`` (their initial state written): a latency
        each; until a step has run, what they observe is their initial state."""
        if self.late is None:
            return  # no latency: the observation reads the current state, never the kept one
        envs = np.asarray(envs, np.int64)
        self.est.late[envs] = self.late_rng.integers(self.late[0], self.late[1] + 1, envs.size)
        for e in envs:
            self.est.seen_q[e], self.est.seen_v[e] = self.loop.datas[e].qpos, self.loop.datas[e].qvel

    def read(self) -> None:
        """A new error for every simulation (with noise), and the estimate the observation reads
        written into the controller's ``mjData`` (:meth:`~tsloco.sim.batch.BatchLoop.write_estimates`)."""
        if self.noise:
            self._draw()
        self.loop.write_estimates()

    def _draw(self) -> None:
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
