# @package randomize
# Both: the dynamics of randomize=dynamics and the pushes of randomize=push in every episode.
# The recipe of the robust policies (pretrained:task_robust, pretrained:joint_robust).
#   python -m tsloco.train +experiment=walk randomize=dynamics_push action=task
name: dynamics_push
push_force_max: 300.0        # N: 30 N s at most, about 0.9 m/s on 33 kg (legged_gym: up to 1 m/s); the sweep pushes 100-300 N
push_duration: 0.1           # s
push_time: [0.5, 3.0]        # s
push_interval: null          # s between an episode's push starts; null = one push per episode
mass_scale: [0.85, 1.15]
damping_scale: [0.5, 1.5]
floor_friction: [0.4, 1.25]
delay_ticks: [0, 12]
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
