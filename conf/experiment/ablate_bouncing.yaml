# @package _global_
# Ablation arm f: the reference shape. The bouncing library (reference=bouncing: the authors' CoM
# bounce and mid-stance unloading, docs/references.md) instead of the effort-minimal default, for
# both spaces: it changes F_ref, x_ref and the joint references, and the reward's targets. Only
# this differs from +experiment=walk.
#   python -m tsloco.train +experiment=ablate_bouncing action=task,joint seed=0..2
defaults:
  - walk
  - override /reference: bouncing
experiment_name: ablate_bouncing
experiment_spaces: [task, joint]  # the action spaces this arm is for (analysis/ablations.py)
