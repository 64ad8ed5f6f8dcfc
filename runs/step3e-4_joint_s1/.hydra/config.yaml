action:
  name: joint
  scale: 1.0
  log_std: -1.5
  frame: heading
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
  xd_ref_swing: 0.0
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
  orient_target: neutral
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
  swing_height: 0.15
  swing_velocity_weight: false
reference:
  library: default
  path: null
  phi_ramp: 0.075
  swing_height: 0.15
  robot_mass: null
ppo:
  samples_per_iteration: 5000
  minibatch_size: 1024
  epochs: 8
  learning_rate: 0.0003
  schedule: fixed
  learning_rate_steps:
  - - 3010000.0
    - ${tsloco.times:${ppo.learning_rate},0.3}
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
  mirror_loss_coeff: 0.0
  mirror_augment: false
sim:
  name: floor
  weld_height: null
  weld_solref:
  - 0.001
  - 1.0
  floor_friction: null
  actuator:
    delay_ticks: 6
    speed_limit: true
randomize:
  name: none
  push_force_max: 0.0
  push_duration: 0.1
  push_time:
  - 0.5
  - 3.0
  push_interval: null
  mass_scale:
  - 1.0
  - 1.0
  damping_scale:
  - 1.0
  - 1.0
  floor_friction: null
  delay_ticks: null
seed: 1
resume: null
fork: null
env:
  num_envs: 32
  workers: 1
  episode_steps: 150
  speed_range:
  - 0.0
  - 2.0
  fall_height: 0.6
  max_tilt_deg: 30
  init_joint_vel: zero
  init_base_vel_std:
  - 0.1
  - 0.05
  - 0.05
  - 0.1
  - 0.1
  - 0.1
train:
  iterations: 1194
  save_interval: 10
  save_every_min: 10
  device: cpu
  torch_threads: 1
  update_threads: null
log:
  tensorboard: true
  rerun: true
  rerun_rollout_every: 0
  rerun_rollout_speed: 1.0
  rerun_hz: 200
experiment_name: step${ppo.learning_rate}
experiment_spaces:
- task
- joint
