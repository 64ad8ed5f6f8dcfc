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
# The clock action (tsloco's option; null = the paper's 10 actions): with a number c in (0, 1) the
# policy has an 11th output a_c in [-1, 1] that sets the phase rate of its step,
# dphase/dt = (1 + c * a_c) / T(v_cmd) (PMTG, Iscen et al. 2018). `resume=... action.clock=c`
# widens a 10-output policy with a zero row (the same gait at first).
clock: null
