# @package action
# Task-space residuals through differential IK (ablation arm g): the task action's residual
# foot positions (m, L x y z, R x y z) and hip yaw / foot pitch residuals (rad), turned into
# joint targets q_ref + J(q)^+ residual every 2 kHz tick and fed to the joint-space baseline's
# PD (no Lambda, no F_ref). It separates the parameterization from the inverse-dynamics
# controller: the paper's noise scale and frame, the joint baseline's controller.
name: task_ik
scale: 1.0
log_std: -2.5     # the task space's (the residuals are in metres)
frame: pelvis     # the frame of the residuals and of J (as action=task)
clock: null       # the clock action, an 11th output setting the phase rate (see task.yaml); null = the paper
