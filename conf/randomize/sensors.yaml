# @package randomize
# Sensor noise and latency alone (tsloco/env/sensors.py), at the anchors' levels: the policy and the
# controller read the state through the noise; the dynamics are nominal and nothing pushes.
# The robust recipe's sensors (randomize=robust has the same obs_noise and obs_delay).
#   python -m tsloco.eval checkpoint=pretrained:task randomize=sensors
defaults:
  - none
  - _self_
name: sensors
obs_noise:                   # std, held over a policy step: half legged_gym's per-step noise (uniform +-a), a/(2 sqrt 3),
  base_orient: 0.015         # rad   (gravity 0.05)  since here the 2 kHz controller reads it too (legged_gym's PD reads
  base_angvel: 0.05          # rad/s (ang_vel 0.2)   the truth); above the MJCF's per-sample sensor noise (gyro 5e-4
  base_linvel: 0.025         # m/s   (lin_vel 0.1)   rad/s, shin/tarsus encoders 2e-4 rad), within osudrl's +-0.05 rad
  motor_pos: 0.003           # rad   (dof_pos 0.01)  encoder noise
  motor_vel: 0.45            # rad/s (dof_vel 1.5)
  passive_pos: 0.003         # rad
  passive_vel: 0.45          # rad/s
obs_noise_scale: 1.0         # the sweep: analysis/robustness.py --vary randomize.obs_noise_scale=0,1,2,4
obs_delay: [0, 20]           # 2 kHz ticks the observation is late, per episode: 0-10 ms (with the actuator's 0-6 ms)
