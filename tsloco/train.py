"""``python -m tsloco.train``: PPO (rsl-rl) on Cassie with task or joint actions.

Paper, "RL problem" / "PPO hyperparameters". Examples::

    python -m tsloco.train action=task seed=0..4      # 5 seeds as a Hydra multirun
    python -m tsloco.train -m 'seed=range(5)' action=task,joint
    python -m tsloco.train action=joint train.iterations=30 env.num_envs=32 env.workers=2
    python -m tsloco.train resume=outputs/runs/<run> train.iterations=10

``key=A..B`` (integers, inclusive) is turned into a multirun over A..B — Hydra alone
would take it as the string 'A..B'. The configuration is composed and validated
before Hydra creates any run directory; invalid values exit with a message.
"""

from __future__ import annotations

import os
import re
import sys

import hydra
from omegaconf import DictConfig

INFO_FLAGS = {"--cfg", "-c", "--help", "-h", "--hydra-help", "--info", "-i", "--resolve"}  # Hydra runs no task
_RANGE = re.compile(r"^([\w.]+)=(-?\d+)\.\.(-?\d+)$")


def _given(argv: list[str], key: str) -> str | None:
    """The value of the command line's ``key=…``; None if absent or null."""
    values = [a.split("=", 1)[1] for a in argv if a.startswith(key + "=")]
    return values[0] if values and values[0] not in ("null", "None", "") else None


def rewrite_argv(argv: list[str]) -> list[str]:
    """Expand ``key=A..B`` into Hydra's ``key=range(A,B+1)`` and switch to multirun;
    ``resume=RUN`` writes into that run directory."""
    out, multirun = [], any(a in ("-m", "--multirun") for a in argv)
    for a in argv:
        m = _RANGE.match(a)
        if m:
            k, lo, hi = m.group(1), int(m.group(2)), int(m.group(3))
            if hi < lo:
                raise SystemExit(f"error: empty range in {a!r}")
            out.append(f"{k}=range({lo},{hi + 1})")
            multirun = True
        else:
            out.append(a)
    if multirun and not any(a in ("-m", "--multirun") for a in out):
        out.insert(0, "-m")
    resume, fork = _given(out, "resume"), _given(out, "fork")
    if fork and not resume:
        raise SystemExit("error: fork=<new run dir> continues a run: give resume=<run or pretrained:NAME> too")
    if resume and not any(a.startswith("hydra.run.dir=") for a in out):
        from tsloco.runs import CheckpointError, is_shipped, resolve

        try:
            run_dir, _ = resolve(resume)
        except CheckpointError as exc:
            raise SystemExit(f"error: resume: {exc}") from None
        if fork is None and is_shipped(run_dir):
            raise SystemExit(f"error: resume: {resume} is a shipped policy (read-only); continue it in a new "
                             f"run directory with fork=<dir>, e.g. resume={resume} fork=runs/<name>")
        at = next(i for i, a in enumerate(out) if a.startswith("resume=")) + 1  # beside it: before any flag
        out[at:at] = [f"hydra.run.dir={os.path.abspath(fork) if fork else run_dir}",
                      "hydra.output_subdir=.hydra_resume"]
    return out


def start_fork(argv: list[str]) -> list[str]:
    """``resume=<run> fork=<dir>``: make the new run directory (:func:`fork_run`) and resume
    there instead (after the overrides were validated)."""
    fork = _given(argv, "fork")
    if not fork or INFO_FLAGS.intersection(argv):
        return argv  # nothing to fork, or Hydra only prints (--cfg job, --help, ...): no directory made
    from tsloco.runs import CheckpointError
    from tsloco.training.run_files import fork_run

    source = _given(argv, "resume")
    try:
        dst = fork_run(source, fork)
    except CheckpointError as exc:
        raise SystemExit(f"error: {exc}") from None
    print(f"fork: {source} -> {dst}", file=sys.stderr)
    return [f"resume={dst}" if a.startswith("resume=") else a for a in argv]


def _sweep_values(value: str) -> list[str]:
    """The values of one swept override: ``range(stop)``, ``range(start, stop[, step])``
    (Hydra's, integers), ``a,b,c``; anything else is one value."""
    m = re.match(r"^range\(\s*(-?\d+)\s*(?:,\s*(-?\d+)\s*)?(?:,\s*(-?\d+)\s*)?\)$", value)
    if m:
        a, b, step = (int(g) if g is not None else None for g in m.groups())
        args = (0, a) if b is None else (a, b) if step is None else (a, b, step)
        return [str(v) for v in range(*args)]
    return value.split(",") if "," in value and not value.startswith("[") else [value]


def validate_overrides(argv: list[str]) -> None:
    """Compose every swept value's configuration and validate it (no directories made)."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from tsloco.config import ConfigError, compose, compose_error, overrides_only, validate

    overrides = [a for a in overrides_only(argv) if not a.startswith("hydra")]
    sweeps = {i: _sweep_values(a.split("=", 1)[1]) for i, a in enumerate(overrides) if "=" in a}
    base = [a.split("=", 1)[0] + "=" + sweeps[i][0] if i in sweeps else a for i, a in enumerate(overrides)]
    variants = [base] + [base[:i] + [overrides[i].split("=", 1)[0] + "=" + v] + base[i + 1:]
                         for i, vals in sweeps.items() for v in vals[1:]]
    for ov in variants:
        try:
            cfg = compose("train", overrides=ov)
            if cfg.resume:  # the resumed run's own configuration, with what may change on resume
                from tsloco.runs import CheckpointError, resolve, saved_config
                from tsloco.training.resume import override_keys, resumed_config

                try:
                    saved = saved_config(resolve(cfg.resume)[0])
                except CheckpointError as exc:
                    raise SystemExit(f"error: resume: {exc}") from None
                cfg = resumed_config(saved, cfg, override_keys(ov))[0]
            validate(cfg)
        except (HydraException, OmegaConfBaseException) as exc:
            raise SystemExit(f"error: {compose_error(exc)}") from None
        except ConfigError as exc:
            raise SystemExit(f"error: invalid configuration: {exc}") from None


@hydra.main(config_path="conf", config_name="train", version_base=None)
def _train(cfg: DictConfig) -> None:
    from tsloco.training.train_run import train

    train(cfg)


def main() -> None:
    from tsloco.env.warmup import prestart

    prestart(sys.argv[1:])  # a checkout's first run: its compile starts beside the imports
    argv = rewrite_argv(sys.argv[1:])
    validate_overrides(argv)
    argv = start_fork(argv)
    sys.argv = [sys.argv[0]] + argv
    _train()


if __name__ == "__main__":
    main()
