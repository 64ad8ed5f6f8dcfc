# @package _global_
# Ablation arm b, second step: task-space log sigma -1.5 (22 cm / 0.22 rad, the joint space's value).
# Only this differs from +experiment=walk.
#   python -m tsloco.train +experiment=ablate_logstd-1.5 action=task seed=0..2
defaults:
  - walk
action:
  log_std: -1.5
experiment_name: ablate_logstd-1.5
experiment_spaces: [task]     # the action spaces this arm is for (analysis/ablations.py)
