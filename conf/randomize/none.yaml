# @package randomize
# No randomization: the paper's nominal simulator (tsloco/env/randomize.py).
name: none
push_force_max: 0.0  # N; 0 = no pushes
push_duration: 0.1   # s
push_time: [0.5, 3.0]  # s after an episode's start where its push may begin
push_interval: null    # s between an episode's push starts; null = one push per episode
mass_scale: [1.0, 1.0]     # dynamics off (randomize=dynamics draws them)
damping_scale: [1.0, 1.0]
floor_friction: null
delay_ticks: null
obs_noise:                   # sensor noise, std per group, drawn every policy step (tsloco/env/sensors.py); 0 = perfect
  base_orient: 0.0           # rad, a rotation of the pelvis frame
  base_angvel: 0.0           # rad/s
  base_linvel: 0.0           # m/s, the estimator's
  motor_pos: 0.0             # rad
  motor_vel: 0.0             # rad/s
  passive_pos: 0.0           # rad, shin and tarsus
  passive_vel: 0.0           # rad/s
obs_noise_scale: 1.0         # multiplies every obs_noise std
obs_delay: null              # [low, high] 2 kHz ticks (at most 50) the observation is late, per episode; null = none
