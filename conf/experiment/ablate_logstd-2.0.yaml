# @package _global_
# Ablation arm b: wider task-space exploration noise, log sigma -2.0 (sigma 13.5 cm / 0.135 rad)
# instead of the paper's -2.5 (8.2 cm). Only this differs from +experiment=walk.
#   python -m tsloco.train +experiment=ablate_logstd-2.0 action=task seed=0..2
defaults:
  - walk
action:
  log_std: -2.0
experiment_name: ablate_logstd-2.0
experiment_spaces: [task]     # the action spaces this arm is for (analysis/ablations.py)
