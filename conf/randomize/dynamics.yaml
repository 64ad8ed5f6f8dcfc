# @package randomize
# Dynamics randomization in training (tsloco/env/randomize.py): every episode of every
# simulation draws its own masses and inertias (a scale per body), joint damping (a scale
# per joint), floor friction and actuator delay, each uniform in its range; the controller
# keeps the nominal model. The ranges bracket what the push sweep varies
# (analysis/robustness.py --vary sim.floor_friction, sim.actuator.delay_ticks).
#   python -m tsloco.train +experiment=walk randomize=dynamics action=task
name: dynamics
push_force_max: 0.0          # N; 0 = no pushes
push_duration: 0.1           # s
push_time: [0.5, 3.0]        # s
push_interval: null          # s between an episode's push starts; null = one push per episode
mass_scale: [0.85, 1.15]     # per body: mass and inertia (Cassie 33 kg: about ±1.5 kg in all)
damping_scale: [0.5, 1.5]    # per joint, of the MJCF's damping
floor_friction: [0.4, 1.25]  # the floor's sliding friction (nominal 1.0)
delay_ticks: [0, 12]         # actuator delay, 2 kHz ticks (nominal 6 = 3 ms)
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
