"""Arithmetic that recipes in ``conf/`` write as interpolations (OmegaConf resolvers).

- ``${tsloco.sigma_step:STEP,LOG_STD_AT}``: the Adam step ``STEP``, written for a policy
  of log σ ``LOG_STD_AT``, scaled to this configuration's ``action.log_std``:
  STEP · σ / e^LOG_STD_AT. One Adam step moves the policy mean by about the same amount in
  action units whatever σ is, so the KL of a step grows as 1/σ² (KL ≈ Δμ² / 2σ²); with the
  step proportional to σ, a step moves a policy of any σ about as far in KL
  (``python analysis/policy_steps.py``; the matched rule, ``+experiment=matched``).
- ``${tsloco.times:A,B}``: A · B (a rate drop written as a fraction of the rate).

Results are rounded to three significant figures, the precision recipes write steps with,
so that the matched rule gives the same configuration as the runs written by hand
(3.68e-4 and 1.10e-4 for task space's log σ −2.5 against −1.5). Registered on import of
:mod:`tsloco.config`, which every command, analysis script and run loader imports.
"""

from __future__ import annotations

import math

from omegaconf import OmegaConf


def _sig3(x: float) -> float:
    return float(f"{x:.3g}")


def _number(value, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if not math.isfinite(x) or isinstance(value, bool):
        raise ValueError(f"{what} must be a finite number, got {value!r}")
    return x


def sigma_step(step, log_std_at, *, _root_) -> float:
    """``step`` (at log σ ``log_std_at``) scaled by σ / e^log_std_at, σ = e^``action.log_std``."""
    log_std = OmegaConf.select(_root_, "action.log_std", default=None)
    if log_std is None:
        raise ValueError("action.log_std is missing: the matched Adam step (tsloco.sigma_step) is "
                         "scaled by the action's sigma, so the action group must give its log_std")
    log_std = _number(log_std, "action.log_std")
    step = _number(step, "the Adam step of tsloco.sigma_step")
    if step <= 0:
        raise ValueError(f"the Adam step of tsloco.sigma_step must be > 0, got {step}")
    return _sig3(step * math.exp(log_std - _number(log_std_at, "the log std of tsloco.sigma_step")))


def times(a, b) -> float:
    return _sig3(_number(a, "tsloco.times' first factor") * _number(b, "tsloco.times' second factor"))


def register() -> None:
    OmegaConf.register_new_resolver("tsloco.sigma_step", sigma_step, replace=True)
    OmegaConf.register_new_resolver("tsloco.times", times, replace=True)


register()
