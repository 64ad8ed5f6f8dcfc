# @package _global_
# Arm h (task space): the walking recipe's Adam steps scaled by sigma_task / sigma_joint = e^-1
# (1e-3 -> 3.68e-4, and 3e-4 -> 1.10e-4 from 3.01 M samples). Why: one Adam step moves the
# policy mean by a similar amount in action units in both spaces, so with task space's 2.7x
# smaller sigma the same step is a 4-5x larger policy change in KL per 10 iterations
# (python analysis/policy_steps.py, docs/results.md). With the step proportional to sigma, the
# rule "Adam step = 1e-3 x sigma / 0.223" is the walking recipe itself in joint space, so the
# five joint seeds of +experiment=walk are this arm's joint side.
#   python -m tsloco.train +experiment=ablate_adam_per_sigma action=task seed=0
defaults:
  - walk
ppo:
  learning_rate: 3.68e-4
  learning_rate_steps:
    - [3.01e6, 1.10e-4]
experiment_name: ablate_adam_per_sigma
experiment_spaces: [task]  # the action space this arm is for (analysis/ablations.py)
