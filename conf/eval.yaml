# python -m tsloco.eval [overrides]: evaluation rollouts -> rollouts.parquet, rollout.rrd, eval.yaml
# (docs/evaluation.md). Composes conf/train.yaml: its groups (action, gains, reward,
# reference, ppo, sim) and env node are what policy=zero uses without a checkpoint; with
# checkpoint=<run> the run's own .hydra/config.yaml replaces them, except sim, seed and workers.
defaults:
  - train
  - _self_

checkpoint: null    # a training run directory (its checkpoints/latest.pt) or a checkpoint .pt file
policy: checkpoint  # checkpoint | zero (all residuals 0: the controller following the references alone)
speeds: [0.5, 1.0]  # commanded forward speeds (m/s); `episodes` episodes at each
seconds: 5.0        # per episode (may exceed a training episode); ends earlier at a fall
episodes: 1         # per speed; initial phase and base velocity drawn as in training (seeded)
seed: 0
rate: policy        # policy: one row per 40 Hz policy step | control: one row per 2 kHz tick
phase: null         # initial gait phase in [0, 1); null = random per episode
init_noise: true    # random initial base velocity (env.init_base_vel_std); false = the reference's
init_joint_vel: null  # initial joint velocities: null = as the run was trained (env.init_joint_vel); reference | zero
stochastic: false   # sample the Gaussian policy instead of using its mean (tanh of the MLP)
tag: null           # eval directory name under <run>/eval/; null = it<iteration>_<policy>_<sim>_<time>
workers: 1          # threads stepping the simulations (one per episode); null = all cores

perturb:            # a push on the pelvis (tsloco/eval/perturb.py); a zero force = none
  push_force: [0.0, 0.0, 0.0]  # N, in each robot's heading frame at the push's start (x forward, y left, z up)
  push_time: 1.0               # s after the episode's start (from the first 40 Hz step starting then)
  push_duration: 0.1           # s (whole 25 ms policy steps, at least one)

log:
  rerun: true       # write rollout.rrd
  rerun_hz: 200     # 3D frames per second in rollout.rrd (2000 = every 2 kHz tick)
  rerun_layout: plots  # each episode's tab: plots (the 3D scene beside its time series) | 3d (the scene alone)
  rerun_open: start    # the viewer plays from the start | end: opens on the last frame (an episode cut mid-push, for a picture)
  rerun_eye: side      # the 3D view follows the pelvis from: side (the right, a little ahead) | behind (lateral sway, pushes)
  progress: true    # tqdm bar over the policy steps

hydra:
  help:  # python -m tsloco.eval --help
    app_name: tsloco.eval
    template: |
      python -m tsloco.eval [KEY=VALUE ...]: evaluation rollouts of a trained policy (or of the
      controller alone, policy=zero) at the commanded speeds. Writes rollouts.parquet, rollout.rrd
      (rerun) and eval.yaml (options, a summary per episode, the walking bar) into
      <run>/eval/<tag>/, and prints the walking bar. With a checkpoint, the run's own
      configuration is used; sim, seed and workers come from here.

      Config groups (GROUP=CHOICE; without a checkpoint they configure policy=zero):
      $APP_CONFIG_GROUPS
      Common keys:
        checkpoint=RUN          a run directory, a .pt, or pretrained:task / pretrained:joint
        policy=checkpoint|zero  zero: every residual 0
        speeds=[0.5,1.0]        commanded forward speeds (m/s)
        seconds=5.0             per episode (ends earlier at a fall)
        episodes=1              per speed
        rate=policy|control     one row per 40 Hz policy step or per 2 kHz tick
        sim=floor|hung|held     the simulator variant
        log.rerun=true          write rollout.rrd
        log.rerun_layout=3d     the 3D scene alone in each episode's tab (default: beside its plots)
        log.rerun_open=end      open on the last frame (default: play from the start)
        log.rerun_eye=behind    the 3D view follows the pelvis from behind (default: side)
        perturb.push_force=[0,200,0] perturb.push_time=1.0   a 0.1 s push on the pelvis (N, heading frame)

      Examples:
        python -m tsloco.eval checkpoint=pretrained:task 'speeds=[0.0,0.5,1.0,1.5,2.0]' seconds=10 episodes=4
        python -m tsloco.eval policy=zero 'speeds=[0.5]' seconds=2

      --cfg job prints the composed configuration; --hydra-help lists Hydra's own flags.
  run:
    dir: outputs/eval/${now:%Y-%m-%d_%H-%M-%S}_${policy}_${sim.name}
  job:
    name: eval
    chdir: false
