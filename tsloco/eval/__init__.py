"""``python -m tsloco.eval``: evaluation rollouts as tables and rerun recordings.

Runs a policy in the simulator — ``checkpoint=<run dir or .pt>`` (an rsl-rl
checkpoint; the run's own ``.hydra/config.yaml`` is reloaded so the action space,
gains, references and reward match) or ``policy=zero`` (all residuals 0: the
model-based controller following the references alone, the baseline) — at each of
``speeds`` for ``seconds`` (``episodes`` per speed, all simulated in parallel), and
writes into the eval directory (default ``<run>/eval/<tag>/`` for a checkpoint,
``outputs/eval/<time>_<policy>_<sim>/`` otherwise; ``hydra.run.dir`` overrides it):

* ``rollouts.parquet``: one row per policy step (40 Hz) or, with ``rate=control``,
  per 2 kHz tick; columns :data:`COLUMNS` (docs/evaluation.md, "rollouts.parquet");
* ``rollout.rrd``: every episode in 3D with its time series (:mod:`tsloco.viz`),
  unless ``log.rerun=false``;
* ``eval.yaml``: the options, the configuration used and a summary per episode.

Examples::

    python -m tsloco.eval policy=zero speeds=[0.5] seconds=2
    python -m tsloco.eval checkpoint=outputs/runs/<run> speeds=[0.5,1.0,1.5] seconds=10 sim=hung

From Python: ``df, out_dir = run_eval(checkpoint=..., speeds=[0.5])``.
Modules: :mod:`~tsloco.eval.api` (options, configuration, :func:`run_eval`),
:mod:`~tsloco.eval.rollout` (stepping, per-tick logs, the table),
:mod:`~tsloco.eval.__main__` (the Hydra command line).
"""

from tsloco.eval.api import EvalError, evaluate, run_eval
from tsloco.eval.rollout import COLUMNS, Episode, episode_table, rollout

__all__ = ["COLUMNS", "EvalError", "Episode", "episode_table", "evaluate", "rollout", "run_eval"]
