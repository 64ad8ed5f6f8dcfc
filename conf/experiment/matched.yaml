# @package _global_
# The matched rule: the walking recipe with its Adam steps scaled by sigma / sigma_joint, sigma
# read from action.log_std (tsloco/resolvers.py). At joint space's log sigma -1.5 it is
# +experiment=walk itself (1e-3, then 3e-4 from 3.01 M samples); at task space's -2.5 it is
# 3.68e-4, then 1.10e-4 (ablation arm h). A new sigma or action space gets its step by the
# same rule, so one Adam step moves every policy about as far in KL (docs/results.md, claim 1).
#   python -m tsloco.train +experiment=matched action=task seed=0
defaults:
  - walk
ppo:
  learning_rate: ${tsloco.sigma_step:1.0e-3,-1.5}
  learning_rate_steps:
    - [3.01e6, "${tsloco.sigma_step:3.0e-4,-1.5}"]
experiment_name: matched
experiment_spaces: [task, joint]  # the action spaces this recipe is for (analysis/ablations.py)
