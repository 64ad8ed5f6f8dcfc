# @package action
# Task-space actions (paper): residual foot positions (m) relative to the pelvis
# (L x y z, R x y z) + hip yaw / foot pitch residuals (rad) (L yaw, L foot, R yaw, R foot).
name: task
scale: 1.0        # residual = scale * a, a in [-1, 1]; 1 keeps the paper's sigma physical (m / rad)
log_std: -2.5     # fixed (not learned) log sigma of the Gaussian policy
# Frame of x, x_ref, the residuals, F_ref, J and Lambda in the controller: pelvis (the paper's
# x = FK(q) relative to the base, read literally: the stance impedance then also resists pelvis
# pitch/roll) or heading (pelvis yaw only). Zero residuals from the training initial states,
# 40 episodes: pelvis 48.8 steps, 20 % of steps tilted > 30 deg; heading 37.6 steps, 75 % (docs/training.md, "Deviations and open choices").
frame: pelvis
# The clock action (tsloco's option; null = the paper's 10 actions): with a number c in (0, 1) the
# policy has an 11th output a_c in [-1, 1] that sets the phase rate of its step,
# dphase/dt = (1 + c * a_c) / T(v_cmd) (PMTG, Iscen et al. 2018). `resume=... action.clock=c`
# widens a 10-output policy with a zero row (the same gait at first).
clock: null
