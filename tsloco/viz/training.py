"""``train.rrd``: training in the rerun viewer (docs/evaluation.md, "rerun recordings").

:class:`TrainingRecorder` is a :class:`~tsloco.training.runner.TslocoRunner`
callback (``runner.callbacks``): after every iteration it logs that iteration's
metrics row (the columns of ``metrics.csv``) as scalar series — one entity
``metrics/<group>`` per group of like-scaled columns, the columns as its named
series — on the time lines ``iteration`` and ``samples`` (buffered: written every
20 iterations, before each 3D rollout and at the end); every
``rollout_every`` iterations (0 = never) it runs one deterministic evaluation
episode of the current policy (commanded ``rollout_speed``, ``env.episode_steps``
steps, on a separate one-simulation environment built from the run's
configuration) and logs it in 3D under ``rollouts/it_<iteration>``
(:func:`tsloco.viz.rollout.log_episode`, with the ``iteration`` time line set too).

Resume: rerun cannot append to an .rrd file, so an existing ``train.rrd`` is read
back and re-sent into the new recording first, and scalars it lacks (iterations
still buffered when a run crashed) are rebuilt from ``metrics.csv``; if it cannot be
read at all, all scalars come from ``metrics.csv`` (its 3D rollouts are then lost,
with a warning). Resuming from a checkpoint (``resume_iteration``): the scalars all
come from ``metrics.csv`` (already cut back to the checkpoint) and 3D rollouts of
later iterations are dropped, so nothing past the checkpoint survives.

Blueprint (:func:`training_blueprint`): the file opens on its learning
curves against ``samples`` — a tab "learning curves" with mean episode reward, mean
episode length, fall rate and mean speed error, the eleven ``r_<term>`` series, the
losses and the throughput; a tab "optimizer" with action σ, learning rate, counts and
times; then one tab per 3D rollout (``it <N>``: the scene, its plots and summary;
switch the time line to ``sim_time`` to play it). The blueprint is sent when the
file is opened (a resumed run's rollouts included), again once the series names are
known (to hide ``mean_step_reward`` among the terms) and after every rollout; the
viewer opens on the last one.
"""

from __future__ import annotations

import csv
import os
import time
import warnings

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from tsloco.viz.rollout import follow_eye, log_episode, open_recording

# metrics.csv column -> entity metrics/<group>: one multi-series entity per group of like-scaled
# values (one chunk per group and flush keeps the file small: ~1 KB per iteration)
GROUPS = {"mean_reward": "return", "mean_episode_length": "episode_length", "mean_step_reward": "step_reward",
          "fall_rate": "fall_rate", "tilt_rate": "fall_rate", "mean_speed_error": "speed_error", "episodes": "counts",
          "nan_actions": "counts", "diverged": "counts", "action_std": "action_std",
          "learning_rate": "learning_rate", "samples_per_s": "throughput", "wall_time_s": "time",
          "iteration_time_s": "time", "collect_time_s": "time", "learn_time_s": "time"}
TIME_LINES = ("iteration", "samples")
FLUSH_ROWS, FLUSH_SECONDS = 20, 300.0  # buffered scalars are written every 20 iterations or 5 minutes
# the blueprint's views of metrics/<group>: (group, title), the headline curves first
CURVES = (("return", "mean episode reward"), ("episode_length", "mean episode length"), ("fall_rate", "fall rate"),
          ("speed_error", "mean speed error (m/s)"))
OPTIMIZER = (("action_std", "action σ"), ("learning_rate", "learning rate"), ("counts", "episodes, NaN actions, "
             "divergences"), ("time", "times (s)"), ("other", "other"))


def metric_group(name: str) -> str:
    """The ``metrics/<group>`` entity holding a metrics.csv column (``r_*`` with the step reward)."""
    if name.startswith("r_"):
        return "step_reward"
    if name.startswith("loss_"):
        return "loss"
    return GROUPS.get(name, "other")


def episode_tab(prefix: str, name: str, summary: bool = False) -> rrb.Horizontal:
    """One rollout (``log_episode``'s layout under ``prefix``) as a tab: 3D scene, plots, summary text."""
    plots = [rrb.TimeSeriesView(origin=f"{prefix}/plots/{k}", name=k)
             for k in ("base_vx", "base_z", "phi", "grf_z", "reward", "action")]
    right = [rrb.TextDocumentView(origin=f"{prefix}/summary", name="summary")] if summary else []
    view = rrb.Spatial3DView(origin=f"{prefix}/world", name="3D", eye_controls=follow_eye(f"{prefix}/world"))
    return rrb.Horizontal(view, rrb.Vertical(*plots[:3]),
                          rrb.Vertical(*right, *plots[3:], row_shares=[1, 3, 3, 3] if summary else None),
                          column_shares=[3, 2, 2], name=name)


def curve_view(origin: str, name: str, **kw) -> rrb.TimeSeriesView:
    """A time series view whose x axis spans the whole time line (the viewer's default is a window
    around the time cursor)."""
    everything = rr.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())
    return rrb.TimeSeriesView(origin=origin, name=name, axis_x=rrb.TimeAxis(view_range=everything), **kw)


def training_blueprint(step_reward_names: list[str] | None = None, rollouts=()) -> rrb.Blueprint:
    """``train.rrd``'s layout: the learning curves on ``samples``, then one tab per rollout iteration.

    ``step_reward_names``: the series of ``metrics/step_reward`` in order (when known, the
    terms view hides ``mean_step_reward``).
    """
    def view(group, title, **kw):
        return curve_view(f"metrics/{group}", title, **kw)

    terms = {}
    if step_reward_names:
        terms["overrides"] = {"metrics/step_reward": rr.SeriesLines.from_fields(
            visible_series=[n.startswith("r_") for n in step_reward_names]).visualizer()}
    curves = rrb.Vertical(rrb.Horizontal(*(view(g, t) for g, t in CURVES)),
                          rrb.Horizontal(view("step_reward", "reward terms r_<term> (unweighted)", **terms),
                                         view("loss", "losses"), view("throughput", "samples / s"),
                                         column_shares=[2, 1, 1]), row_shares=[1, 1], name="learning curves")
    optimizer = rrb.Grid(*(view(g, t) for g, t in OPTIMIZER), name="optimizer")
    tabs = [episode_tab(f"rollouts/it_{it:06d}", f"it {it}", summary=True) for it in sorted(set(rollouts))]
    return rrb.Blueprint(rrb.Tabs(curves, optimizer, *tabs, active_tab=0),
                         rrb.TimePanel(timeline="samples", play_state="paused", state="collapsed"),
                         rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"))


class TrainingRecorder:
    """Callback ``f(runner, row)`` writing ``<run_dir>/train.rrd``; :meth:`close` at the end."""

    def __init__(self, run_dir: str, cfg=None, rollout_every: int = 0, rollout_speed: float = 1.0,
                 hz: float = 200.0, resume_iteration: int | None = None):
        if int(rollout_every) < 0:
            raise ValueError(f"log.rerun_rollout_every must be >= 0 (0 = off), got {rollout_every}")
        if rollout_every and cfg is None:
            raise ValueError("3D rollouts during training need the run's configuration")
        self.path = os.path.join(run_dir, "train.rrd")
        self.run_dir, self.cfg = run_dir, cfg
        self.every, self.speed, self.hz = int(rollout_every), float(rollout_speed), float(hz)
        self._env = None
        self.rollout_seconds = 0.0  # wall time spent in 3D rollouts (logging overhead report)
        self.log_seconds = 0.0  # wall time spent logging scalars
        self._rows, self._series, self._last_flush = [], None, time.monotonic()
        resumed = os.path.exists(self.path)
        old = self._read_previous()
        if old is not None and resume_iteration is not None:
            old = [c for c in old if not c.entity_path.startswith("/metrics/")
                   and self._rollout_iteration(c.entity_path) <= resume_iteration]
        self._rollouts = sorted({i for c in old or [] if (i := self._rollout_iteration(c.entity_path)) >= 0})
        self.rec = open_recording(self.path, "tsloco_train", recording_id=os.path.basename(os.path.abspath(run_dir)),
                                  blueprint=training_blueprint(rollouts=self._rollouts))
        if old is not None:
            self.rec.send_chunks(old)
        if resumed:
            after = 0 if resume_iteration is not None else self._last_iteration(old or [])
            self._relog_metrics_csv(after=after)
            self.flush()
            os.remove(self.path + ".prev")

    def _read_previous(self):
        if not os.path.exists(self.path):
            return None
        os.replace(self.path, self.path + ".prev")
        try:
            from rerun.chunk import RrdReader

            return [c for c in RrdReader(self.path + ".prev").stream().to_chunks()
                    if not c.entity_path.startswith("/__properties")]
        except Exception as exc:  # a file without footer, another rerun version, …
            warnings.warn(f"could not read the previous {self.path} ({exc}); rebuilding its scalars from "
                          "metrics.csv (its 3D rollouts are lost)", stacklevel=3)
            return None

    @staticmethod
    def _rollout_iteration(entity_path: str) -> int:
        """N of an entity under ``/rollouts/it_N``; -1 for any other entity."""
        parts = entity_path.strip("/").split("/")
        if len(parts) >= 2 and parts[0] == "rollouts" and parts[1].startswith("it_") and parts[1][3:].isdigit():
            return int(parts[1][3:])
        return -1

    @staticmethod
    def _last_iteration(chunks) -> int:
        """The last iteration with scalars in an old file's chunks (0 if none)."""
        last = 0
        for c in chunks:
            if c.entity_path.startswith("/metrics/"):
                rb = c.to_record_batch()
                if "iteration" in rb.schema.names and rb.num_rows:
                    last = max(last, max(rb.column("iteration").to_pylist()))
        return last

    def _relog_metrics_csv(self, after: int = 0) -> None:
        """Scalars of metrics.csv rows past iteration ``after`` (lost by a crash, or no old file)."""
        path = os.path.join(self.run_dir, "metrics.csv")
        if os.path.isfile(path):
            with open(path, newline="") as f:
                for row in csv.DictReader(f):
                    if int(row["iteration"]) > after:
                        self.log_metrics({k: float(v) for k, v in row.items() if v not in ("", None)})

    # --- scalars --------------------------------------------------------------------------
    def log_metrics(self, row: dict) -> None:
        """Buffer one metrics row (iteration, samples, values); written by :meth:`flush`."""
        t0 = time.perf_counter()
        values = {}
        for name, value in row.items():
            if name in TIME_LINES:
                continue
            try:
                values[name] = float(value)
            except (TypeError, ValueError):
                continue
        self._rows.append((int(row["iteration"]), int(row["samples"]), values))
        if len(self._rows) >= FLUSH_ROWS or time.monotonic() - self._last_flush > FLUSH_SECONDS:
            self.flush()
        self.log_seconds += time.perf_counter() - t0

    def flush(self) -> None:
        """Write the buffered rows: one ``send_columns`` chunk per group."""
        self._last_flush = time.monotonic()
        if not self._rows:
            return
        rows, self._rows = self._rows, []
        if self._series is None:  # metrics.csv's column set is fixed for a run
            self._series = {}
            for name in rows[0][2]:
                self._series.setdefault(metric_group(name), []).append(name)
            for group, names in self._series.items():
                self.rec.log(f"metrics/{group}", rr.SeriesLines(names=names), static=True)
            self.send_blueprint()
        times = [rr.TimeColumn("iteration", sequence=[r[0] for r in rows]),
                 rr.TimeColumn("samples", sequence=[r[1] for r in rows])]
        for group, names in self._series.items():
            vals = np.array([[r[2].get(n, np.nan) for n in names] for r in rows], float)
            self.rec.send_columns(f"metrics/{group}", indexes=times, columns=rr.Scalars.columns(scalars=vals))

    def send_blueprint(self) -> None:
        """(Re)send :func:`training_blueprint` for the series and rollouts logged so far."""
        self.rec.send_blueprint(training_blueprint((self._series or {}).get("step_reward"), self._rollouts))

    def __call__(self, runner, row: dict) -> None:
        self.log_metrics(row)
        it = int(row["iteration"])
        if self.every and it % self.every == 0:
            t0 = time.perf_counter()
            self.flush()
            self.log_rollout(runner.alg.get_policy(), it, int(row["samples"]))
            self.rollout_seconds += time.perf_counter() - t0

    # --- 3D rollouts ----------------------------------------------------------------------
    def _rollout_env(self):
        if self._env is None:
            from omegaconf import OmegaConf

            from tsloco.config import make_env

            cfg = OmegaConf.create(OmegaConf.to_container(self.cfg, resolve=True))
            cfg.env.num_envs, cfg.env.workers = 1, 1
            self._env = make_env(cfg, seed=int(cfg.seed) + 10_000)
        return self._env

    def log_rollout(self, actor, iteration: int, samples: int | None = None):
        """Run and log one episode of ``actor`` (an rsl-rl model) under ``rollouts/it_<iteration>``."""
        from tsloco.eval.rollout import action_names, policy_fn, rollout

        env = self._rollout_env()
        env.rng = np.random.default_rng(int(self.cfg.seed) + 10_000)  # the same start every time
        env.reset_all([self.speed], [0.0])
        ep = rollout(env, policy_fn(actor), env.max_episode_length, progress=False)[0]
        times = {"iteration": iteration, **({"samples": samples} if samples is not None else {})}
        log_episode(self.rec, env.loop.m, ep, f"rollouts/it_{iteration:06d}", self.hz, action_names(env.action, env.cfg.clock is not None),
                    extra_times=times, floor=env.loop.variant.name != "hung")
        self.rec.log(f"rollouts/it_{iteration:06d}/summary", rr.TextDocument(
            f"iteration {iteration}: {ep.steps} steps, {'fell' if ep.terminated[-1] else 'time-out'}, "
            f"mean reward {np.mean(ep.reward):.3f} at {self.speed} m/s"), static=True)
        self._rollouts.append(iteration)
        self.send_blueprint()
        return ep

    def close(self) -> None:
        self.flush()
        self.rec.flush()
        self.rec.disconnect()


def from_config(run_dir: str, cfg, resume_iteration: int | None = None) -> TrainingRecorder | None:
    """The recorder ``cfg.log`` asks for (``log.rerun``), or None."""
    log = cfg.get("log", {}) or {}
    if not log.get("rerun", False):
        return None
    return TrainingRecorder(run_dir, cfg, int(log.get("rerun_rollout_every", 0) or 0),
                            float(log.get("rerun_rollout_speed", 1.0)), float(log.get("rerun_hz", 200.0)),
                            resume_iteration=resume_iteration)
