# @package _global_
# Ablation arm a: task-space hip-yaw and foot-pitch targets from the reference's IK angles
# (q_motor) plus the residual, instead of the paper's constant neutral angles. Only this differs
# from +experiment=walk. Joint space is unaffected (it always gets the IK angles).
#   python -m tsloco.train +experiment=ablate_orient_ref action=task seed=0..2
defaults:
  - walk
gains:
  orient_target: reference
experiment_name: ablate_orient_ref
experiment_spaces: [task]     # the action spaces this arm is for (analysis/ablations.py)
