"""Rollouts of a policy in :class:`~tsloco.env.CassieVecEnv` and their table.

:func:`rollout` steps the environment (one simulation per episode, all in parallel)
and keeps, per policy step, the compiled loop's per-tick logs — state at the start
of each 2 kHz tick, reference row, measured GRF, foot targets — read through a tap on
``env.loop.run`` (the environment itself is unchanged; an episode's data end before
the environment's automatic reset). :func:`episode_table` turns an
:class:`Episode` into rows, one per policy step (``rate="policy"``) or per tick
(``rate="control"``). Row semantics (docs/evaluation.md, "rollouts.parquet"):

* instantaneous quantities (``t``, ``phase``, φ, base, feet, targets, x_ref) are
  those at the row's first tick (policy rate: the state the policy observed);
* feet, targets and x_ref are in the heading frame H whatever the controller's frame
  (``action.frame=pelvis`` targets, x_ref and F_ref are rotated from the pelvis frame);
* ``grf_*`` (measured contact force on the robot, world frame) and ``fref_*`` (F_ref,
  heading frame) are means over the step's 50 ticks (control rate: that tick's);
* ``action_*`` (policy output a ∈ [−1, 1], residual = scale ⊙ a), ``reward``,
  ``r_<term>`` belong to the step; ``terminated`` / ``time_out`` mark the episode's
  last step (control rate: its last tick);
* ``push_x/y/z``: the push on the pelvis during the step (world frame, N; zero without one,
  :mod:`tsloco.eval.perturb`);
* ``period``: the gait period (s) the phase advanced with in the step, T(v_cmd), or
  T(v_cmd) / (1 + clock · a_c) with the clock action (``action.clock``), whose output
  a_c is ``action_clock`` (NaN without it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import torch
from tensordict import TensorDict
from tqdm import tqdm

from tsloco.env.cassie_env import ACT_DIM, sanitize_actions
from tsloco.env.rewards import TERMS
from tsloco.references.table import F_REF, PHI, X_REF
from tsloco.sim.batch import FOOT_ACTIONS
from tsloco.robot.state import frame_to_heading
from tsloco.viz.robot import Kinematics

_XYZ = ("x", "y", "z")
_FEET = [f"{p}_{s}_{c}" for p in ("foot", "target", "xref") for s in "lr" for c in _XYZ]
_FORCES = [f"{p}_{s}_{c}" for p in ("grf", "fref") for s in "lr" for c in _XYZ]
COLUMNS = (["episode", "step", "tick", "t", "cmd_vx", "phase", "phi_l", "phi_r",
            "base_x", "base_y", "base_z", "base_vx", "base_vy", "base_vz", "base_qw", "base_qx", "base_qy", "base_qz"]
           + _FEET + _FORCES + [f"action_{i}" for i in range(ACT_DIM)] + ["reward"] + [f"r_{k}" for k in TERMS]
           + ["terminated", "time_out", "push_x", "push_y", "push_z", "period", "action_clock"])
TASK_ACTION_NAMES = ("left_foot_x", "left_foot_y", "left_foot_z", "right_foot_x", "right_foot_y", "right_foot_z",
                     "left_hip_yaw", "left_foot_pitch", "right_hip_yaw", "right_foot_pitch")
JOINT_ACTION_NAMES = tuple(f"{s}_{j}" for s in ("left", "right")
                           for j in ("hip_roll", "hip_yaw", "hip_pitch", "knee", "foot"))


def action_names(action: str, clock: bool = False) -> tuple[str, ...]:
    """Action order of conventions.md ("Actions") for ``task`` (and ``task_ik``) or ``joint``;
    ``clock``: the clock action's ``phase_rate`` last (``action.clock``)."""
    names = TASK_ACTION_NAMES if action in FOOT_ACTIONS else JOINT_ACTION_NAMES
    return names + ("phase_rate",) if clock else names


@dataclass
class Episode:
    """One episode's per-step, per-tick data (S steps × T = 50 ticks)."""

    index: int
    cmd_vx: float
    action: str  # action space: task | joint
    dt: float  # tick (s)
    period: float  # gait period at cmd_vx (s), T(v_cmd)
    phase0: np.ndarray  # (S,) phase at each step's first tick
    qpos: np.ndarray  # (S, T, nq) at the start of each tick
    qvel: np.ndarray  # (S, T, nv)
    ref: np.ndarray  # (S, T, N_CHANNELS) reference rows (tsloco.references.table channels), x_ref and F_ref in H
    grf: np.ndarray  # (S, T, 6) measured GRF of each tick, world, L xyz R xyz
    x_target: np.ndarray  # (S, T, 6) x_ref + residual in H (task space; zeros for joint)
    actions: np.ndarray  # (S, 10), or (S, 11) with the clock action, as applied (cassie_env.sanitize_actions)
    reward: np.ndarray  # (S,)
    terms: dict = field(default_factory=dict)  # r_<term> (S,) each
    terminated: np.ndarray = None  # (S,) bool
    time_out: np.ndarray = None  # (S,) bool
    push: np.ndarray = None  # (S, 3) the push on the pelvis in each step, world frame (N); None: no push
    step_period: np.ndarray = None  # (S,) the period (s) the phase advanced with in each step; None: `period`

    @property
    def steps(self) -> int:
        return len(self.reward)


class LoopTap:
    """Context manager: ``env.loop.run`` keeps its per-tick logs in ``self.last``."""

    def __init__(self, loop):
        self.loop, self.last = loop, None

    def __enter__(self):
        run = self.loop.run

        def tapped(*args, **kwargs):
            kwargs["log"] = True
            self.last = run(*args, **kwargs)

        self.loop.run = tapped
        return self

    def __exit__(self, *exc):
        del self.loop.run  # the class's method again


def rollout(env, policy, n_steps: int, progress: bool = True, desc: str = "eval", push=None) -> list[Episode]:
    """Run every simulation of ``env`` (already reset) for up to ``n_steps`` policy steps.

    ``policy(obs (N, 47)) -> actions (N, env.num_actions)``. A simulation's episode ends at its first
    termination (fall, divergence, non-finite action) or time-out. ``push``: a
    :class:`~tsloco.eval.perturb.Push` on every simulation's pelvis (None: none).
    """
    from tsloco.eval.perturb import PushApplier

    n, loop = env.num_envs, env.loop
    alive = np.ones(n, bool)
    length = np.full(n, n_steps)
    keys = ("qpos", "qvel", "ref", "grf", "x_target")
    buf = {k: [] for k in keys + ("phase0", "actions", "reward", "terminated", "time_out", "period")}
    terms = {k: [] for k in TERMS}
    speed, period = loop.speed.copy(), loop.period.copy()
    obs = env.observation_array()
    pusher = PushApplier(loop, push) if push is not None else None
    forces = []
    with LoopTap(loop) as tap, torch.inference_mode():
        for i in tqdm(range(n_steps), desc=desc, unit="step", disable=not progress, leave=False):
            buf["phase0"].append(loop.phase.copy())
            if pusher is not None:
                forces.append(pusher.before_step(i, alive))
            a, _ = sanitize_actions(policy(obs), n, env.num_actions)
            obs, reward, term, tout, info = env.step_numpy(a)
            for k in keys:
                buf[k].append(tap.last[k].copy())
            buf["actions"].append(a)
            buf["reward"].append(reward)
            buf["terminated"].append(term)
            buf["time_out"].append(tout)
            buf["period"].append(info["period"])
            for k in TERMS:
                terms[k].append(info["terms"][k])
            ended = alive & (term | tout)
            length[ended] = i + 1
            alive &= ~ended
            if not alive.any():
                break
    if pusher is not None:
        pusher.clear()
    arr = {k: np.stack(v, axis=1) for k, v in buf.items()}  # (N, S, ...)
    pushes = np.stack(forces, axis=1) if forces else None  # (N, S, 3)
    frame = getattr(loop, "frame", "heading")
    if env.action in FOOT_ACTIONS and frame != "heading":  # the controller's frame -> the heading frame H
        quat = arr["qpos"][..., 3:7]
        arr["x_target"] = frame_to_heading(quat, arr["x_target"], frame)
        for ch in (X_REF, F_REF):
            arr["ref"][..., ch] = frame_to_heading(quat, arr["ref"][..., ch], frame)
    tarr = {k: np.stack(v, axis=1) for k, v in terms.items()}
    out = []
    for e in range(n):
        S = int(length[e])
        term, tout = arr["terminated"][e, :S].astype(bool), arr["time_out"][e, :S].astype(bool)
        tout[-1] |= not term[-1]  # reached n_steps: the episode's end is a time-out
        out.append(Episode(e, float(speed[e]), env.action, loop.dt, float(period[e]), arr["phase0"][e, :S],
                           *(arr[k][e, :S] for k in keys), arr["actions"][e, :S], arr["reward"][e, :S],
                           {k: v[e, :S] for k, v in tarr.items()}, term, tout,
                           None if pushes is None else pushes[e, :S], arr["period"][e, :S]))
    return out


def episode_table(ep: Episode, kin: Kinematics, rate: str = "policy") -> pd.DataFrame:
    """The rows of one episode (see the module docstring); columns :data:`COLUMNS`."""
    S, T = ep.qpos.shape[:2]
    step_period = np.full(S, ep.period) if ep.step_period is None else np.asarray(ep.step_period, float)
    if rate == "policy":
        pick = lambda a: a[:, 0]  # noqa: E731  (the step's first tick)
        step, tick = np.arange(S), np.arange(S) * T
        phase = ep.phase0
        grf, fref = ep.grf.mean(axis=1), ep.ref[:, :, F_REF].mean(axis=1)
        per_step = lambda a: a  # noqa: E731
        last = lambda flags: flags  # noqa: E731
    elif rate == "control":
        pick = lambda a: a.reshape(S * T, *a.shape[2:])  # noqa: E731
        step, tick = np.repeat(np.arange(S), T), np.arange(S * T)
        phase = (ep.phase0[:, None] + np.arange(T)[None, :] * ep.dt / step_period[:, None]).reshape(-1) % 1.0
        grf, fref = pick(ep.grf), pick(ep.ref[:, :, F_REF])
        per_step = lambda a: np.repeat(a, T, axis=0)  # noqa: E731
        last = lambda flags: np.repeat(flags, T) & (np.arange(S * T) % T == T - 1)  # noqa: E731
    else:
        raise ValueError(f"rate must be 'policy' or 'control', got {rate!r}")
    qpos, qvel, ref = pick(ep.qpos), pick(ep.qvel), pick(ep.ref)
    cols = {"episode": np.full(len(tick), ep.index), "step": step, "tick": tick, "t": tick * ep.dt,
            "cmd_vx": np.full(len(tick), ep.cmd_vx), "phase": phase, "phi_l": ref[:, PHI][:, 0],
            "phi_r": ref[:, PHI][:, 1]}
    for i, c in enumerate(_XYZ):
        cols[f"base_{c}"] = qpos[:, i]
    for i, c in enumerate(_XYZ):
        cols[f"base_v{c}"] = qvel[:, i]
    for i, c in enumerate("wxyz"):
        cols[f"base_q{c}"] = qpos[:, 3 + i]
    target = pick(ep.x_target) if ep.action in FOOT_ACTIONS else np.full((len(tick), 6), np.nan)
    for name, v in (("foot", kin.feet_in_heading(qpos).reshape(-1, 6)), ("target", target),
                    ("xref", ref[:, X_REF]), ("grf", grf), ("fref", fref)):
        for j, side in enumerate("lr"):
            for i, c in enumerate(_XYZ):
                cols[f"{name}_{side}_{c}"] = v[:, 3 * j + i]
    acts = per_step(ep.actions)
    for i in range(ACT_DIM):
        cols[f"action_{i}"] = acts[:, i]
    cols["period"] = per_step(step_period)
    cols["action_clock"] = acts[:, ACT_DIM] if acts.shape[1] > ACT_DIM else np.full(len(tick), np.nan)
    cols["reward"] = per_step(ep.reward)
    for k in TERMS:
        cols[f"r_{k}"] = per_step(ep.terms[k])
    cols["terminated"], cols["time_out"] = last(ep.terminated), last(ep.time_out)
    push = per_step(ep.push if ep.push is not None else np.zeros((S, 3)))
    for i, c in enumerate(_XYZ):
        cols[f"push_{c}"] = push[:, i]
    return pd.DataFrame(cols, columns=COLUMNS)


def policy_fn(actor, stochastic: bool = False):
    """``policy(obs ndarray) -> actions ndarray`` of an rsl-rl actor."""

    def policy(obs: np.ndarray) -> np.ndarray:
        o = TensorDict({"policy": torch.as_tensor(obs, dtype=torch.float32)}, batch_size=[len(obs)])
        with torch.inference_mode():
            return actor(o, stochastic_output=stochastic).numpy().astype(float)

    return policy
