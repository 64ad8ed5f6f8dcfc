# @package _global_
# Ablation arm g: task-space actions without the model-based controller. The same foot residuals
# (the task space's log sigma -2.5 and pelvis frame) turned into joint targets by the leg's
# differential IK each tick, q_ref + J(q)^+ residual, and fed to the joint baseline's PD
# (action=task_ik). Everything else as +experiment=walk. Compared with both spaces' walk runs:
# like task space, the parameterization is the cause; like joint space, the controller is.
#   python -m tsloco.train +experiment=ablate_task_ik seed=0..2
defaults:
  - walk
  - override /action: task_ik
experiment_name: ablate_task_ik
experiment_spaces: [task_ik]  # the action spaces this arm is for (analysis/ablations.py)
