# python -m tsloco.train [overrides]; groups: action, gains, reward, reference, ppo, sim.
defaults:
  - action: task
  - gains: paper
  - reward: paper
  - reference: default
  - ppo: paper
  - sim: floor
  - randomize: none
  - _self_

seed: 0
resume: null           # a run directory or a checkpoint (.pt): continue its iteration count
fork: null             # with resume: continue it in this new run directory instead (a copy at its checkpoint; pretrained:NAME needs it)

env:
  num_envs: 32         # parallel simulations (5000 samples / 32 = 157 steps each per iteration)
  workers: null        # threads stepping them; null = all cores
  episode_steps: 150   # 3.75 s at 40 Hz
  speed_range: [0.0, 2.0]
  fall_height: 0.6     # terminate when the base is below this (m)
  max_tilt_deg: null   # also terminate when the pelvis tilts more than this (deg); null = the paper's height-only rule
  # initial joint velocities: reference = the reference's motion (the stance foot starts at rest);
  # zero = joints at rest, every foot moving with the pelvis (slides at the base speed). Paper: silent.
  init_joint_vel: reference
  init_base_vel_std: [0.1, 0.05, 0.05, 0.1, 0.1, 0.1]  # disturbance on the reference base velocity (vx vy vz wx wy wz)

train:
  iterations: 3        # a short default; the paper's curves need ~10^4 iterations (docs/training.md, "Scale")
  save_interval: 50    # checkpoint every this many iterations ...
  save_every_min: 10   # ... and at least every this many minutes (0 = off); SIGINT/SIGTERM save too
  device: cpu
  torch_threads: 1     # torch threads while collecting (the policy's forward passes between the 2 kHz steps)
  update_threads: null # torch threads for the PPO update, when the envs' threads are idle; null = env.workers

log:
  tensorboard: true
  rerun: true              # train.rrd in the run directory: every iteration's metrics (tsloco.viz.training)
  rerun_rollout_every: 0   # every k iterations one evaluation episode in 3D in train.rrd; 0 = off
  rerun_rollout_speed: 1.0 # its commanded speed (m/s); the episode lasts env.episode_steps steps
  rerun_hz: 200            # 3D frames per second of those episodes

hydra:
  help:  # python -m tsloco.train --help
    app_name: tsloco.train
    template: |
      python -m tsloco.train [KEY=VALUE ...]: train a PPO policy (rsl-rl) for Cassie with task-space
      or joint-space residual actions (Duan et al., ICRA 2021). Writes a run directory,
      outputs/runs/<date>_<action>_s<seed>/: checkpoints/, metrics.csv, train.rrd, manifest.json,
      .hydra/config.yaml. The configuration is checked before anything is written.

      Config groups (GROUP=CHOICE; +experiment=NAME adds a named recipe):
      $APP_CONFIG_GROUPS
      Common keys:
        action=task|joint|task_ik     action space (task: foot setpoints + inverse dynamics)
        seed=0                        one seed; seed=0..4 runs seeds 0-4 as a multirun
        train.iterations=3            PPO iterations (5000 samples each; 1600 = 8 M samples)
        train.save_interval=50        a checkpoint every this many iterations
        env.workers=null              threads stepping the simulations (null = all cores)
        env.num_envs=32               parallel simulations
        resume=RUN                    continue RUN (a run directory or .pt) for train.iterations more
        hydra/launcher=local|slurm    where a multirun's jobs run (joblib here, SLURM on a cluster)

      Examples:
        python -m tsloco.train +experiment=walk action=task seed=0..4
        python -m tsloco.train resume=runs/task_fast_step_s0 train.iterations=100

      --cfg job prints the composed configuration; --hydra-help lists Hydra's own flags.
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${action.name}_s${seed}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${action.name}_s${seed}
  job:
    chdir: false
