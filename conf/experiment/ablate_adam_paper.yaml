# @package _global_
# Arm e1, the first half of arm e: the paper's Adam step alone, 1e-4 throughout (ppo=paper),
# with the walking recipe's tilt termination kept. Only this differs from +experiment=walk.
#   python -m tsloco.train +experiment=ablate_adam_paper action=task,joint seed=0
defaults:
  - walk
  - override /ppo: paper
experiment_name: ablate_adam_paper
experiment_spaces: [task, joint]  # the action spaces this arm is for (analysis/ablations.py)
