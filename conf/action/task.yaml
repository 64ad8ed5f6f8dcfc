# @package action
# Task-space actions (paper): residual foot positions (m) relative to the pelvis in the
# heading frame (L x y z, R x y z) + hip yaw / foot pitch residuals (rad) (L yaw, L foot, R yaw, R foot).
name: task
scale: 1.0        # residual = scale * a, a in [-1, 1]; 1 keeps the paper's sigma physical (m / rad)
log_std: -2.5     # fixed (not learned) log sigma of the Gaussian policy
