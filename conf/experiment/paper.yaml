# @package _global_
# Ablation arm e: the paper's own recipe: Adam 1e-4 throughout (ppo=paper) and the paper's
# height-only termination (no tilt limit). Everything else as +experiment=walk.
#   python -m tsloco.train +experiment=paper action=task,joint seed=0
defaults:
  - walk
  - override /ppo: paper
env:
  max_tilt_deg: null
experiment_name: paper
experiment_spaces: [task, joint]  # the action spaces this arm is for (analysis/ablations.py)
