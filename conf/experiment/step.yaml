# @package _global_
# The Adam-step sweep: the walking recipe at the step ppo.learning_rate, with the recipe's drop
# to 0.3x that step from 3.01 M samples (the runs of the same configuration count wherever
# they were trained: 3.68e-4 in task space is arm h, 1e-3 in joint space is +experiment=walk).
#   python -m tsloco.train +experiment=step action=joint ppo.learning_rate=3e-3 seed=0
defaults:
  - walk
ppo:
  learning_rate: 1.0e-3
  learning_rate_steps:
    - [3.01e6, "${tsloco.times:${ppo.learning_rate},0.3}"]
experiment_name: step${ppo.learning_rate}
experiment_spaces: [task, joint]  # the action spaces this sweep is for (analysis/ablations.py)
