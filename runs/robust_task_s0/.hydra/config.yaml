action:
  name: task
  scale: 1.0
  log_std: -2.5
  frame: pelvis
  clock: null
gains:
  kp_swing:
  - 300.0
  - 150.0
  - 400.0
  kd_swing:
  - 10.0
  - 3.0
  - 10.0
  kp_stance:
  - 300.0
  - 150.0
  - 400.0
  kd_stance:
  - 10.0
  - 3.0
  - 10.0
  kp_orient:
  - 100.0
  - 50.0
  kd_orient:
  - 10.0
  - 5.0
  orient_neutral:
  - 0.0
  - -1.5968
  kp_joint:
  - 100.0
  - 100.0
  - 88.0
  - 96.0
  - 50.0
  kd_joint:
  - 10.0
  - 10.0
  - 8.0
  - 9.6
  - 5.0
reward:
  weights:
    lfoot: 0.1
    rfoot: 0.1
    base_xvel: 0.4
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
  swing_height: 0.15
  swing_velocity_weight: false
reference:
  path: null
  phi_ramp: 0.075
  swing_height: 0.15
  robot_mass: null
ppo:
  samples_per_iteration: 5000
  minibatch_size: 1024
  epochs: 8
  learning_rate: 0.0001
  schedule: fixed
  desired_kl: 0.01
  gamma: 0.99
  lam: 0.95
  clip: 0.2
  max_grad_norm: 0.05
  entropy_coef: 0.0
  value_loss_coef: 1.0
  hidden_dims:
  - 256
  activation: relu
  obs_normalization: true
  learning_rate_steps: []
  mirror_loss_coeff: 0.5
sim:
  name: floor
  weld_height: null
  weld_solref:
  - 0.001
  - 1.0
  actuator:
    delay_ticks: 6
    speed_limit: true
seed: 0
resume: null
env:
  num_envs: 32
  workers: 1
  episode_steps: 150
  speed_range:
  - 0.0
  - 2.0
  fall_height: 0.6
  max_tilt_deg: 30
  init_base_vel_std:
  - 0.1
  - 0.05
  - 0.05
  - 0.1
  - 0.1
  - 0.1
  init_joint_vel: reference
train:
  iterations: 1600
  save_interval: 10
  save_every_min: 10
  device: cpu
  torch_threads: 1
log:
  tensorboard: true
  rerun: true
  rerun_rollout_every: 0
  rerun_rollout_speed: 1.0
  rerun_hz: 200
randomize:
  damping_scale:
  - 0.5
  - 1.5
  delay_ticks:
  - 0
  - 12
  floor_friction:
  - 0.4
  - 1.25
  mass_scale:
  - 0.85
  - 1.15
  name: robust
  obs_delay:
  - 0
  - 20
  obs_noise:
    base_angvel: 0.05
    base_linvel: 0.025
    base_orient: 0.015
    motor_pos: 0.003
    motor_vel: 0.45
    passive_pos: 0.003
    passive_vel: 0.45
  obs_noise_scale: 1.0
  push_duration: 0.1
  push_force_max: 300.0
  push_interval: 1.0
  push_time:
  - 0.5
  - 1.5
