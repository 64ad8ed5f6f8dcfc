"""rerun (.rrd) logging: Cassie rollouts in 3D and training scalars.

One ``.rrd`` file per run, written through a ``rerun.FileSink`` (no viewer needed);
open it with ``rerun <file>.rrd``. Modules:

* :mod:`tsloco.viz.robot` — the robot's Menagerie meshes, per-frame body poses, the
  heading frame → world conversion;
* :mod:`tsloco.viz.rollout` — one episode in 3D (bodies, floor, feet / targets /
  references, GRF and F_ref arrows) plus its time series, on the time lines
  ``sim_time`` and ``step``;
* :mod:`tsloco.viz.training` — ``train.rrd``: every iteration's metrics on the time
  lines ``iteration`` and ``samples``, and every k iterations one 3D evaluation
  episode under ``rollouts/it_<k>``; its blueprint opens on the learning curves;
* :mod:`tsloco.viz.browse` — ``python -m tsloco.viz.browse <run or sweep dirs…>``: the
  runs' metrics.csv curves overlaid in one ``.rrd``, with the mean ± std over seeds per
  action space and their eval rollouts as tabs.
"""

from tsloco.viz.rollout import log_episode, open_recording

__all__ = ["log_episode", "open_recording"]
