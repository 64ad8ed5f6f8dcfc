# @package reward
# The paper's reward table: R = sum_term weight * r_term, r_term = exp(-mean_ticks f) in (0, 1].
# Open choices made here (see tsloco/sim/tick_sums.py and tsloco/env/rewards.py):
#  - foot height: the sole site's world z (floor at 0); foot velocity: its world linear velocity;
#  - base terms in the world frame (walking along world x); base-xvel/zvel/zpos against the
#    reference library's pelvis velocity/height at the current phase;
#  - quaternion similarity |<q, (1,0,0,0)>| (q and -q are one rotation); foot-orientation uses the
#    sole sites' world orientation, mean of both feet;
#  - base linear acceleration: the free joint's world acceleration (gravity excluded);
#  - feet: r_foot = phi_mean * r_stance + (1 - phi_mean) * r_swing with phi from the reference library.
weights:
  lfoot: 0.1
  rfoot: 0.1
  base_xvel: 0.15
  base_zvel: 0.1
  base_zpos: 0.1
  base_orientation: 0.1
  base_straight: 0.15
  foot_orientation: 0.05
  base_linear_accel: 0.025
  base_angular_vel: 0.025
  action_smooth: 0.1
scales:
  foot_swing: 40.0
  base_xvel: 3.0
  base_zvel: 3.0
  base_zpos: 3.0
  base_orientation: 50.0
  base_straight_pos: 5.0
  base_straight_vel: 3.0
  foot_orientation: 30.0
  action_smooth: 3.0
swing_height: 0.15           # h in the foot-swing term (m)
swing_velocity_weight: false # the paper's text weights the swing term by the foot speed, its table does not
