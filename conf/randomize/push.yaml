# @package randomize
# Random pushes in training (tsloco/env/randomize.py): every episode of every simulation gets one
# push on the pelvis, its start uniform in push_time, its magnitude uniform in [0, push_force_max],
# its direction uniform in the heading frame's horizontal plane. 200 N x 0.1 s = 20 N s, about
# 0.6 m/s on Cassie's 33 kg; legged_gym pushes up to 1 m/s.
#   python -m tsloco.train +experiment=walk randomize=push action=task
name: push
push_force_max: 200.0  # N
push_duration: 0.1     # s
push_time: [0.5, 3.0]  # s after an episode's start (episodes last 3.75 s)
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
