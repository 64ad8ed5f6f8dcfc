# @package ppo
# The paper's PPO settings with a larger Adam step (a named deviation; docs/training.md, "Deviations and open choices").
# Measured, task space, seed 0, same recipe otherwise (action.frame=pelvis, env.max_tilt_deg=30):
# mean episode length over iterations 36-40 (200k samples) 31.3 steps at 1e-4 (paper),
# 33.5 at 3e-4, 40.9 at 1e-3; the paper-lr run needed ~480k samples to reach 41.
defaults:
  - paper
learning_rate: 1.0e-3
