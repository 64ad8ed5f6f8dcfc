# @package ppo
# ppo=fast (Adam 1e-3) and then Adam 3e-4 from 3.01 M samples (iteration 601 at 5024 samples per
# iteration): a named deviation (docs/training.md, "Deviations and open choices"). Measured, seed 0, both spaces, resumed from
# iteration 600 at 3e-4 (runs/task_fast_step_s0, runs/joint_fast_step_s0) against 1e-3 throughout
# (runs/task_fast_s0, runs/joint_fast_s0): see docs/results.md, claim 1.
defaults:
  - fast
learning_rate_steps:
  - [3.01e6, 3.0e-4]
