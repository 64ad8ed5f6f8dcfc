# @package _global_
# Ablation arm d: initial joint velocities from the reference's motion (the stance foot starts at
# rest) instead of joints at rest, for both spaces. Only this differs from +experiment=walk.
#   python -m tsloco.train +experiment=ablate_init_ref action=task,joint seed=0..2
defaults:
  - walk
env:
  init_joint_vel: reference
experiment_name: ablate_init_ref
experiment_spaces: [task, joint]  # the action spaces this arm is for (analysis/ablations.py)
