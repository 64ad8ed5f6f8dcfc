# @package randomize
# The robust recipe's randomization (conf/experiment/robust.yaml): randomize=dynamics_push with a push
# every second, and randomize=sensors' noise and latency.
#   python -m tsloco.train +experiment=robust action=task resume=pretrained:task fork=runs/task_robust_s0
defaults:
  - dynamics_push
  - _self_
name: robust
push_time: [0.5, 1.5]        # s: the first push begins here, then one every push_interval (3 per episode)
push_interval: 1.0           # s between an episode's push starts (MuJoCo Playground: 5-10 s; legged_gym: 15 s)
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
