# @package _global_
# Ablation arm c: swing damping toward the reference's foot velocity, K_D (xd_ref - xd), instead
# of the paper's K_D (0 - xd), which leaves a swing foot ~17 cm behind x_ref at 2 m/s.
# Only this differs from +experiment=walk.
#   python -m tsloco.train +experiment=ablate_vref_swing action=task seed=0..2
defaults:
  - walk
gains:
  xd_ref_swing: 1.0
experiment_name: ablate_vref_swing
experiment_spaces: [task]     # the action spaces this arm is for (analysis/ablations.py)
