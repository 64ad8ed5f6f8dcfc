"""Shared helpers of the analysis scripts (Duan et al., ICRA 2021, "Experiments").

The training configuration ``conf/train.yaml`` (:func:`tsloco.config.compose`), run
directories (:mod:`tsloco.runs`: discovery, ``metrics.csv``, ``.hydra/config.yaml``), output files
(figures with the Agg backend, JSON, CSV) and input errors that name what is wrong.
"""

from __future__ import annotations

import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:  # `python analysis/<script>.py` from anywhere
    sys.path.insert(0, ROOT)
from tsloco.robot.state import heading_yaw  # noqa: E402

FIGURES = os.path.join("outputs", "figures")
SPACES = ("task", "joint")
SPACE_COLORS = {"task": "tab:blue", "joint": "tab:red"}


def space_order(space: str):
    """Sort key of action spaces: the paper's (task, joint) first, any other after, by name."""
    return (SPACES.index(space) if space in SPACES else len(SPACES), space)


class AnalysisError(ValueError):
    """Bad input to an analysis script; the message says what and where."""


def fail(exc: Exception) -> None:
    """Exit with ``error: <message>`` (status 2), as argparse does for bad arguments."""
    print(f"error: {exc}", file=sys.stderr)
    raise SystemExit(2)


def cli(parse_args, run, report, argv=None):
    """Every script's ``main``: parse, run, print the report; bad input exits with ``error: …``."""
    from tsloco.robot.model import ModelNotFoundError

    a = parse_args(argv)
    try:
        res = run(a)
    except (AnalysisError, ModelNotFoundError) as exc:  # bad input, or no Cassie model (offline)
        fail(exc)
    report(res)
    return res


# --- configuration --------------------------------------------------------------------
def train_config(overrides: list[str]):
    """The training configuration ``conf/train.yaml`` with Hydra overrides (no run dir)."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from tsloco.config import compose, compose_error

    try:
        return compose("train", overrides)
    except (HydraException, OmegaConfBaseException) as exc:
        raise AnalysisError(f"configuration {overrides}: {compose_error(exc)}") from None


def make_env(overrides: list[str], seed: int):
    """A ``CassieVecEnv`` built from the training configuration (validated first)."""
    from tsloco.config import ConfigError, make_env as _make_env, validate

    cfg = train_config(overrides)
    try:
        validate(cfg)
    except ConfigError as exc:
        raise AnalysisError(f"invalid configuration {overrides}: {exc}") from None
    return _make_env(cfg, seed=seed), cfg


# --- run directories (tsloco.runs) -------------------------------------------------------
def find_runs(paths: list[str]) -> list[str]:
    """Run directories (holding ``metrics.csv``) from run dirs, ``pretrained:<name>`` and sweep
    dirs (searched 2 deep); sweep members without metrics.csv yet are left out."""
    from tsloco.runs import RunError, find_runs as _find_runs

    try:
        return _find_runs(paths)[0]
    except RunError as exc:
        raise AnalysisError(str(exc)) from None


def run_info(run: str) -> dict:
    """action space, seed and horizon of a training run."""
    from tsloco.runs import RunError, run_summary

    try:
        info = run_summary(run)
    except RunError as exc:
        raise AnalysisError(str(exc)) from None
    if info["horizon"] is None:  # a run without env.episode_steps: the training default
        from tsloco.defaults import conf_values

        info["horizon"] = int(conf_values("train.yaml", "env")["episode_steps"])
    horizon = info["horizon"]
    return {"run": run, "space": info["action"], "seed": info["seed"], "horizon": horizon}


def load_metrics(run: str, required=("iteration", "samples", "wall_time_s", "mean_reward")) -> pd.DataFrame:
    from tsloco.runs import MetricsError, read_metrics

    try:
        return read_metrics(run, required)
    except MetricsError as exc:
        raise AnalysisError(str(exc)) from None


# --- outputs --------------------------------------------------------------------------
def checkpoint_position(ckpt: str) -> dict:
    """A checkpoint's file name, training iteration and samples (bad file: AnalysisError)."""
    from tsloco.runs import CheckpointError, load_checkpoint

    try:
        state = load_checkpoint(ckpt)
    except CheckpointError as exc:
        raise AnalysisError(str(exc)) from None
    return {"checkpoint": os.path.basename(ckpt), "iteration": int(state.get("iter", 0)),
            "samples": int((state.get("infos") or {}).get("samples", 0))}


def out_dir(path: str | None, name: str) -> str:
    path = path or os.path.join(FIGURES, name)
    os.makedirs(path, exist_ok=True)
    return path


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    return obj


def write_json(obj, path: str) -> str:
    with open(path, "w") as f:
        json.dump(_clean(obj), f, indent=2)
    return path


def save_figure(fig, path: str, dpi: int = 130) -> str:
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def parse_floats(text: str, name: str) -> list[float]:
    """``"0,0.5,1"`` or ``"0:2:0.5"`` (start:stop:step, stop included) as a list of floats."""
    try:
        if ":" in text:
            lo, hi, step = (float(v) for v in text.split(":"))
            if step <= 0 or hi < lo:
                raise ValueError
            return [round(v, 6) for v in np.arange(lo, hi + step / 2, step)]
        vals = [float(v) for v in text.split(",") if v.strip()]
        if not vals or not all(math.isfinite(v) for v in vals):
            raise ValueError
        return vals
    except ValueError:
        raise AnalysisError(f"{name}: expected numbers like '0,0.5,1' or 'start:stop:step', got {text!r}") from None


# --- speed sweeps (shared by speed_tracking.py and grf.py) --------------------------------
def to_heading(df: pd.DataFrame, xcol: str, ycol: str) -> tuple[np.ndarray, np.ndarray]:
    """World-frame columns (``xcol``, ``ycol``) of a rollout table rotated into the heading frame."""
    psi = heading_yaw(df[["base_qw", "base_qx", "base_qy", "base_qz"]].to_numpy())
    c, s = np.cos(psi), np.sin(psi)
    x, y = df[xcol].to_numpy(), df[ycol].to_numpy()
    return c * x + s * y, -s * x + c * y


def resolve_policy(value: str, space: str) -> dict:
    """``--task`` / ``--joint`` argument: a training run (dir or .pt) of that space, or ``zero``."""
    if value == "zero":
        return {"space": space, "policy": "zero", "run": None, "checkpoint": None, "label": f"{space} (zero residual)"}
    from tsloco.runs import CheckpointError, open_run

    try:
        run = open_run(value)
    except CheckpointError as exc:
        raise AnalysisError(f"--{space}: {exc}") from None
    trained = str(run.config.action.name)
    if trained != space:
        raise AnalysisError(f"--{space}: {run.run_dir} is a {trained}-space run")
    return {"space": space, "policy": "checkpoint", "run": run.run_dir, "checkpoint": run.checkpoint,
            "iteration": run.iteration, "label": f"{space} ({os.path.basename(run.run_dir)})",
            "seed": int(run.config.get("seed", 0))}


def speed_sweep(pol: dict, speeds, seconds: float, episodes: int, seed: int, out: str, fresh: bool = False,
                sim: str = "floor") -> tuple[pd.DataFrame, str]:
    """2 kHz rollouts of one policy at each commanded speed (``tsloco.eval.run_eval``, rate=control).

    Written to ``<run>/eval/speed_sweep_<key>/`` (``<out>/eval_zero_<space>/...`` for ``zero``)
    and reused when that directory's ``eval.yaml`` shows the same options and checkpoint
    iteration, unless ``fresh``. No rerun recording is written.
    """
    import hashlib

    from omegaconf import OmegaConf

    from tsloco.eval import EvalError, run_eval
    from tsloco.runs import CheckpointError

    opts = {"speeds": [float(v) for v in speeds], "seconds": float(seconds), "episodes": int(episodes),
            "seed": int(seed), "sim": sim, "rate": "control", "policy": pol["policy"]}
    key = hashlib.sha1(json.dumps(opts, sort_keys=True).encode()).hexdigest()[:8]
    tag = f"speed_sweep_{key}"
    it = None
    if pol["run"]:
        it = pol["iteration"]
        from tsloco.runs import output_dir

        target = os.path.join(output_dir(pol["run"]), "eval", f"{tag}_it{it}")
    else:
        target = os.path.join(out, f"eval_zero_{pol['space']}", tag)
    table, meta = os.path.join(target, "rollouts.parquet"), os.path.join(target, "eval.yaml")
    if not fresh and os.path.isfile(table) and os.path.isfile(meta):
        doc = OmegaConf.to_container(OmegaConf.load(meta), resolve=True)
        ev = doc.get("eval", {})
        same = all(ev.get(k) == v for k, v in opts.items() if k != "speeds") and \
            [float(v) for v in ev.get("speeds", [])] == opts["speeds"] and doc.get("checkpoint_iteration") == it
        if same and doc.get("action") == pol["space"]:
            return pd.read_parquet(table), target
    try:
        df, target = run_eval(checkpoint=pol["checkpoint"], policy=pol["policy"], speeds=opts["speeds"],
                              seconds=seconds, episodes=episodes, sim=sim, seed=seed, rate="control",
                              out_dir=target, rerun=False, overrides=[f"action={pol['space']}"]
                              if pol["policy"] == "zero" else [])
    except (EvalError, CheckpointError) as exc:
        raise AnalysisError(f"--{pol['space']}: evaluation failed: {exc}") from None
    return df, target


def sweep_args(p, default_out: str) -> None:
    """The command-line options shared by speed_tracking.py and grf.py."""
    p.add_argument("--task", required=True, help="task-space training run (dir or .pt), or 'zero' (a = 0)")
    p.add_argument("--joint", required=True, help="joint-space training run (dir or .pt), or 'zero' (a = 0)")
    p.add_argument("--speeds", default="0:2:0.25", help="commanded speeds (m/s): '0,0.5,1' or 'start:stop:step'")
    p.add_argument("--seconds", type=float, default=8.0, help="seconds per episode")
    p.add_argument("--episodes", type=int, default=1, help="episodes per speed")
    p.add_argument("--settle", type=float, default=2.0, help="seconds discarded at the start (transient)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--fresh", action="store_true", help="evaluate again even if a matching sweep exists")
    p.add_argument("--out", default=None, help=f"output directory (default outputs/figures/{default_out})")


def check_sweep_args(p, a) -> None:
    try:
        a.speeds = parse_floats(a.speeds, "--speeds")
    except AnalysisError as exc:
        p.error(str(exc))
    if any(v < 0 for v in a.speeds):
        p.error("--speeds must be >= 0 m/s")
    if not a.seconds > 0 or a.episodes < 1 or not 0 <= a.settle < a.seconds:
        p.error("need --seconds > 0, --episodes >= 1 and 0 <= --settle < --seconds")


def load_sweeps(a, out: str) -> dict:
    """{space: (policy info, rollout table, eval dir)} for ``--task`` and ``--joint``."""
    res = {}
    for space in SPACES:
        pol = resolve_policy(getattr(a, space), space)
        df, where = speed_sweep(pol, a.speeds, a.seconds, a.episodes, a.seed, out, a.fresh)
        res[space] = (pol, df, where)
    return res
