# @package _global_
# The walking recipe of the five seeds per space (docs/results.md, claim 1; docs/training.md), one name:
#   python -m tsloco.train +experiment=walk action=task seed=0..4
# = ppo=fast_step env.max_tilt_deg=30 env.init_joint_vel=zero env.workers=1 train.save_interval=10.
# It is also the baseline every ablation arm (conf/experiment/ablate_*.yaml) differs from in one thing.
defaults:
  - override /ppo: fast_step   # Adam 1e-3, then 3e-4 from 3.01 M samples
env:
  max_tilt_deg: 30             # end an episode when the pelvis tilts past 30 deg (the paper: height only)
  init_joint_vel: zero         # what the ten seed runs used (the default is now `reference`)
  workers: 1                   # one core per run: two runs side by side on a 2-core machine
train:
  iterations: 1600             # 8.04 M samples, the ablations' cap; stop earlier once the bar holds
  save_interval: 10            # the walking bar is evaluated on every 20th checkpoint
experiment_name: walk          # names the run directory
experiment_spaces: [task, joint]  # the action spaces an arm is for (analysis/ablations.py)
hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${experiment_name}_${action.name}_s${seed}
  sweep:
    subdir: ${hydra.job.num}_${experiment_name}_${action.name}_s${seed}
