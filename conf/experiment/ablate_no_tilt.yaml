# @package _global_
# Arm e2, the other half of arm e: the paper's height-only termination alone (no tilt limit),
# with the walking recipe's Adam steps kept (ppo=fast_step). Only this differs from +experiment=walk.
#   python -m tsloco.train +experiment=ablate_no_tilt action=task,joint seed=0
defaults:
  - walk
env:
  max_tilt_deg: null
experiment_name: ablate_no_tilt
experiment_spaces: [task, joint]  # the action spaces this arm is for (analysis/ablations.py)
