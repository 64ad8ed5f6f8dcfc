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
