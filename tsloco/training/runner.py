"""rsl-rl's ``OnPolicyRunner`` with tsloco's run files and progress reporting.

The learning loop is rsl-rl's (act → env.step → process_env_step → compute_returns
→ update, its TensorBoard logger); this subclass adds what a run directory needs
(conventions.md, "Files of a run"): ``metrics.csv`` (one row per iteration,
appended on resume), atomic checkpoints ``checkpoints/model_<it>.pt`` and
``checkpoints/latest.pt`` (rsl-rl's format; ``iter`` = completed iterations), a
tqdm bar with reward and samples/s, and a checkpoint on Ctrl-C.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import statistics
import time

import numpy as np
import torch
from rsl_rl.runners import OnPolicyRunner
from tqdm import tqdm

from tsloco.env.rewards import TERMS


def atomic_torch_save(obj, path: str) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    torch.save(obj, tmp)
    os.replace(tmp, path)


class MetricsCSV:
    """metrics.csv with a fixed column set; appends (resume) keep the header."""

    def __init__(self, path: str):
        self.path = path
        self.fields = None
        if os.path.exists(path) and os.path.getsize(path) > 0:
            with open(path, newline="") as f:
                self.fields = next(csv.reader(f))

    def write(self, row: dict) -> None:
        new = self.fields is None
        if new:
            self.fields = list(row)
        with open(self.path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self.fields, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow(row)
            f.flush()
            os.fsync(f.fileno())


class TslocoRunner(OnPolicyRunner):
    def __init__(self, env, train_cfg: dict, run_dir: str, device: str = "cpu", callbacks=()):
        self.run_dir = run_dir
        self.ckpt_dir = os.path.join(run_dir, "checkpoints")
        os.makedirs(self.ckpt_dir, exist_ok=True)
        with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the model summary
            super().__init__(env, train_cfg, log_dir=run_dir, device=device)
        self.metrics = MetricsCSV(os.path.join(run_dir, "metrics.csv"))
        self.samples = 0
        self.wall_time = 0.0
        self.callbacks = list(callbacks)  # f(runner, row) after every iteration

    # --- checkpoints ------------------------------------------------------------------
    def save(self, path: str, infos: dict | None = None) -> None:
        saved = self.alg.save()
        saved["iter"] = self.current_learning_iteration
        saved["infos"] = {"samples": self.samples, "wall_time_s": self.wall_time, **(infos or {})}
        atomic_torch_save(saved, path)

    def save_checkpoint(self) -> str:
        it = self.current_learning_iteration
        path = os.path.join(self.ckpt_dir, f"model_{it}.pt")
        self.save(path)
        self.save(os.path.join(self.ckpt_dir, "latest.pt"))
        return path

    def load(self, path: str, load_cfg=None, strict: bool = True, map_location=None) -> dict:
        infos = super().load(path, load_cfg, strict, map_location) or {}
        self.samples = int(infos.get("samples", 0))
        self.wall_time = float(infos.get("wall_time_s", 0.0))
        return infos

    # --- learning ---------------------------------------------------------------------
    def learn(self, num_learning_iterations: int, init_at_random_ep_len: bool = False) -> None:
        env, alg = self.env, self.alg
        obs = env.get_observations().to(self.device)
        alg.train_mode()
        with contextlib.redirect_stdout(io.StringIO()):
            self.logger.init_logging_writer()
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
                loss = alg.update()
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
                       "mean_reward": statistics.mean(rew) if rew else float("nan"),
                       "mean_episode_length": statistics.mean(self.logger.lenbuffer) if rew else float("nan"),
                       "mean_step_reward": float(np.mean(step_rewards)),
                       **{f"r_{k}": float(np.mean(v)) for k, v in terms.items()},
                       "episodes": ended,
                       # episodes ended by termination (fall, divergence, NaN action) ÷ episodes ended
                       "fall_rate": (env.stats["terminated"] - stats0["terminated"]) / ended if ended else 0.0,
                       "mean_speed_error": float(np.mean(speed_err)),
                       "nan_actions": env.stats["nan_actions"] - stats0["nan_actions"],
                       "diverged": env.stats["diverged"] - stats0["diverged"],
                       **{f"loss_{k}": float(v) for k, v in loss.items()},
                       "action_std": float(alg.get_policy().output_std.mean()),
                       "learning_rate": float(alg.learning_rate)}
                self.metrics.write(row)
                for cb in self.callbacks:
                    cb(self, row)
                bar.set_postfix(reward=f"{row['mean_reward']:.2f}", samples_s=f"{row['samples_per_s']:.0f}",
                                fall=f"{row['fall_rate']:.2f}")
                if (it + 1) % self.cfg["save_interval"] == 0:
                    self.save_checkpoint()
        except KeyboardInterrupt:
            bar.close()
            path = self.save_checkpoint()
            print(f"\ninterrupted: checkpoint saved to {path} (resume with resume={self.run_dir})")
            raise
        bar.close()
        self.save_checkpoint()
        if self.logger.writer is not None:
            self.logger.writer.flush()
