"""rsl-rl's ``OnPolicyRunner`` with tsloco's run files and progress reporting.

The learning loop is rsl-rl's (act → env.step → process_env_step → compute_returns
→ update, its TensorBoard logger); this subclass adds what a run directory needs
(conventions.md, "Files of a run"): ``metrics.csv`` (one row per iteration,
appended on resume), atomic checkpoints ``checkpoints/model_<it>.pt`` and
``checkpoints/latest.pt`` (rsl-rl's format; ``iter`` = completed iterations) every
``save_interval`` iterations and every ``save_every_min`` minutes, and a tqdm bar
with reward and samples/s.

Interruptions: SIGINT (Ctrl-C) and SIGTERM (job schedulers, shutdowns) save a
checkpoint of the last *completed* iteration — a copy of the learner's state taken
after each update, so an update cut short is never saved — and end the run with
:class:`TrainingInterrupted`. A SIGKILL loses the iterations since the last
checkpoint; ``resume=`` then cuts metrics.csv (and TensorBoard, through
``purge_step``) back to the checkpoint, so a learning curve never holds a row twice.
"""

from __future__ import annotations

import contextlib
import copy
import io
import os
import signal
import statistics
import threading
import time

import numpy as np
import torch
from rsl_rl.runners import OnPolicyRunner
from tqdm import tqdm

from tsloco.env.rewards import TERMS
from tsloco.training.run_files import MetricsCSV, atomic_torch_save


class TrainingInterrupted(Exception):
    """SIGINT or SIGTERM during training; a checkpoint of the last completed iteration was saved."""

    def __init__(self, signum: int, checkpoint: str | None = None):
        self.signum, self.checkpoint = signum, checkpoint
        super().__init__(f"{signal.Signals(signum).name}")


def apply_learning_rate(alg, lr: float) -> None:
    """Set a PPO's Adam step (a loaded optimizer state carries the saved one)."""
    alg.learning_rate = float(lr)
    for group in alg.optimizer.param_groups:
        group["lr"] = float(lr)


def scheduled_learning_rate(steps, samples: int) -> float | None:
    """``ppo.learning_rate_steps``' rate for an iteration starting with ``samples``
    collected (None before the first step: the configured rate stands)."""
    lr = None
    for at, rate in steps:
        if samples >= at:
            lr = rate
    return lr


class TslocoRunner(OnPolicyRunner):
    def __init__(self, env, train_cfg: dict, run_dir: str, device: str = "cpu", callbacks=(),
                 save_every_min: float = 10.0, purge_step: int | None = None, update_threads: int | None = None):
        self.run_dir = run_dir
        self.update_threads = update_threads  # torch threads for the PPO update (None: as collecting)
        self.save_every_s = float(save_every_min) * 60.0 if save_every_min else float("inf")
        self.purge_step = purge_step  # resume: TensorBoard drops events at steps >= this
        self.ckpt_dir = os.path.join(run_dir, "checkpoints")
        os.makedirs(self.ckpt_dir, exist_ok=True)
        with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the model summary
            super().__init__(env, train_cfg, log_dir=run_dir, device=device)
        self.metrics = MetricsCSV(os.path.join(run_dir, "metrics.csv"))
        self.samples = 0
        self.wall_time = 0.0
        self.callbacks = list(callbacks)  # f(runner, row) after every iteration
        self.learning_rate_steps = list(train_cfg.get("learning_rate_steps") or [])

    # --- checkpoints ------------------------------------------------------------------
    def state(self) -> dict:
        """The learner's state as rsl-rl saves it, plus ``iter`` and tsloco's counters."""
        saved = self.alg.save()
        saved["iter"] = self.current_learning_iteration
        saved["infos"] = {"samples": self.samples, "wall_time_s": self.wall_time}
        return saved

    def save(self, path: str, infos: dict | None = None) -> None:
        saved = self.state()
        saved["infos"].update(infos or {})
        atomic_torch_save(saved, path)

    def save_checkpoint(self, state: dict | None = None) -> str:
        """``model_<it>.pt`` and ``latest.pt`` of ``state`` (default: now)."""
        state = self.state() if state is None else state
        path = os.path.join(self.ckpt_dir, f"model_{state['iter']}.pt")
        atomic_torch_save(state, path)
        atomic_torch_save(state, os.path.join(self.ckpt_dir, "latest.pt"))
        self._last_save = time.monotonic()
        return path

    def load(self, path: str, load_cfg=None, strict: bool = True, map_location=None) -> dict:
        infos = super().load(path, load_cfg, strict, map_location) or {}
        self._load_counters(infos)
        return infos

    def load_state(self, state: dict) -> dict:
        """Continue from checkpoint contents already read (:func:`tsloco.runs.open_resume`):
        what :meth:`load` does, without reading the file a second time."""
        if self.alg.load(state, None, True):
            self.current_learning_iteration = state["iter"]
        infos = state.get("infos") or {}
        self._load_counters(infos)
        return infos

    def _load_counters(self, infos: dict) -> None:
        self.samples = int(infos.get("samples", 0))
        self.wall_time = float(infos.get("wall_time_s", 0.0))

    # --- learning ---------------------------------------------------------------------
    def _init_writer(self) -> None:
        with contextlib.redirect_stdout(io.StringIO()):
            self.logger.init_logging_writer()
        w = self.logger.writer
        if self.purge_step is not None and w is not None and type(w).__name__ == "SummaryWriter":
            from torch.utils.tensorboard import SummaryWriter

            w.close()  # reopen so that TensorBoard discards what a killed run logged past the checkpoint
            self.logger.writer = SummaryWriter(log_dir=self.run_dir, flush_secs=10, purge_step=self.purge_step)

    def learn(self, num_learning_iterations: int, init_at_random_ep_len: bool = False) -> None:
        """``num_learning_iterations`` more iterations; SIGINT/SIGTERM save the last completed
        one and raise :class:`TrainingInterrupted`."""
        self._defer, self._pending, self._completed = False, None, None
        main = threading.current_thread() is threading.main_thread()  # signals reach the main thread only
        handlers = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)} if main else {}
        try:
            self._learn(num_learning_iterations)
        except (KeyboardInterrupt, TrainingInterrupted) as exc:
            for s in handlers:  # a second signal must not cut the checkpoint short
                signal.signal(s, signal.SIG_IGN)
            path = self.save_checkpoint(self._completed)
            signum = exc.signum if isinstance(exc, TrainingInterrupted) else signal.SIGINT
            raise TrainingInterrupted(signum, path) from None
        finally:
            for s, h in handlers.items():
                signal.signal(s, h)

    def _update(self) -> dict:
        """PPO's update on ``update_threads`` torch threads: the envs' threads are idle then
        (measured, 32 envs: 0.26 → 0.23 s per update with 2 threads instead of 1)."""
        n, before = self.update_threads, torch.get_num_threads()
        if not n or n == before:
            return self.alg.update()
        torch.set_num_threads(int(n))
        try:
            return self.alg.update()
        finally:
            torch.set_num_threads(before)

    def _on_signal(self, signum, frame) -> None:
        if self._defer:  # between a metrics row and its snapshot: finish both first
            self._pending = signum
        else:
            raise TrainingInterrupted(signum)

    def _learn(self, num_learning_iterations: int) -> None:
        env, alg = self.env, self.alg
        self._completed = copy.deepcopy(self.state())  # what an interruption saves: the last completed iteration
        self._last_save = time.monotonic()
        obs = env.get_observations().to(self.device)
        alg.train_mode()
        self._init_writer()
        steps = self.cfg["num_steps_per_env"]
        start = self.current_learning_iteration
        bar = tqdm(range(start, start + num_learning_iterations), desc="training", unit="it",
                   initial=0, total=num_learning_iterations, dynamic_ncols=True)
        try:
            for it in bar:
                t0 = time.time()
                stats0 = dict(env.stats)
                terms = {k: [] for k in TERMS}
                step_rewards, speed_err = [], []
                with torch.inference_mode():
                    for _ in range(steps):
                        actions = alg.act(obs)
                        obs, rewards, dones, extras = env.step(actions.to(env.device))
                        obs, rewards, dones = obs.to(self.device), rewards.to(self.device), dones.to(self.device)
                        alg.process_env_step(obs, rewards, dones, extras)
                        self.logger.process_env_step(rewards, dones, extras, None)
                        for k in TERMS:
                            terms[k].append(extras["log"][f"/reward/r_{k}"])
                        step_rewards.append(float(rewards.mean()))
                        speed_err.append(extras["log"]["/metrics/speed_error"])
                    collect = time.time() - t0
                    alg.compute_returns(obs)
                t1 = time.time()
                lr = scheduled_learning_rate(self.learning_rate_steps, self.samples)
                if lr is not None and lr != alg.learning_rate:
                    apply_learning_rate(alg, lr)
                loss = self._update()
                learn = time.time() - t1
                self.current_learning_iteration = it + 1
                n = steps * env.num_envs
                self.samples += n
                self.wall_time += collect + learn
                with contextlib.redirect_stdout(io.StringIO()):
                    self.logger.log(it=it, start_it=start, total_it=start + num_learning_iterations,
                                    collect_time=collect, learn_time=learn, loss_dict=loss,
                                    learning_rate=alg.learning_rate, action_std=alg.get_policy().output_std,
                                    rnd_weight=None)
                ended = env.stats["episodes"] - stats0["episodes"]
                rew = self.logger.rewbuffer
                row = {"iteration": it + 1, "samples": self.samples, "wall_time_s": round(self.wall_time, 3),
                       "iteration_time_s": round(collect + learn, 3), "samples_per_s": round(n / (collect + learn), 1),
                       "collect_time_s": round(collect, 3), "learn_time_s": round(learn, 3),
                       "mean_reward": statistics.mean(rew) if rew else float("nan"),
                       "mean_episode_length": statistics.mean(self.logger.lenbuffer) if rew else float("nan"),
                       "mean_step_reward": float(np.mean(step_rewards)),
                       **{f"r_{k}": float(np.mean(v)) for k, v in terms.items()},
                       "episodes": ended,
                       # episodes ended by termination (fall, divergence, NaN action) ÷ episodes ended
                       "fall_rate": (env.stats["terminated"] - stats0["terminated"]) / ended if ended else 0.0,
                       # of those, ended by env.max_tilt_deg (0 when that termination is off)
                       "tilt_rate": (env.stats.get("tilted", 0) - stats0.get("tilted", 0)) / ended if ended else 0.0,
                       "mean_speed_error": float(np.mean(speed_err)),
                       "nan_actions": env.stats["nan_actions"] - stats0["nan_actions"],
                       "diverged": env.stats["diverged"] - stats0["diverged"],
                       **{f"loss_{k}": float(v) for k, v in loss.items()},
                       "action_std": float(alg.get_policy().output_std.mean()),
                       "learning_rate": float(alg.learning_rate)}
                if "pushes" in env.stats:  # randomize=push: pushes begun in this iteration
                    row["pushes"] = env.stats["pushes"] - stats0.get("pushes", 0)
                if getattr(env, "dynamics", None) is not None:  # randomize=dynamics: this iteration's draws
                    row.update(env.dynamics.summary())
                self._defer = True  # the row and the state saved on interruption stay in step
                self.metrics.write(row)
                self._completed = copy.deepcopy(self.state())
                self._defer = False
                if self._pending is not None:
                    raise TrainingInterrupted(self._pending)
                for cb in self.callbacks:
                    cb(self, row)
                bar.set_postfix(reward=f"{row['mean_reward']:.2f}", samples_s=f"{row['samples_per_s']:.0f}",
                                fall=f"{row['fall_rate']:.2f}")
                if (it + 1) % self.cfg["save_interval"] == 0 or time.monotonic() - self._last_save >= self.save_every_s:
                    self.save_checkpoint(self._completed)
        finally:
            bar.close()
        self.save_checkpoint(self._completed)
        if self.logger.writer is not None:
            self.logger.writer.flush()
