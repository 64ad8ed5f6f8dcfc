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
